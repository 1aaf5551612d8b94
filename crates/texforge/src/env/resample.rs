//! Resampling between layouts by integrating the source over each output
//! texel's footprint on the sphere, by one of four samplings, each a type of
//! its own: `Point` and `Footprint` (bilinear lookups, [`super::lookups`]),
//! `Linear` (boxes over the limited linear reconstruction,
//! [`super::boxes`]) and `Area` (footprint polygons, [`super::area`]).
//! [`Sampler::new`] says, in one place, which sampling serves which source.

use rayon::prelude::*;

use super::area::AreaSampler;
use super::boxes::{LinearSampler, box_samples};
use super::cube::CubeMap;
use super::dir::{Face, Projection};
use super::linear::Linear;
use super::lookups::{FootprintSampler, PointSampler};
use super::source::Source;
use super::target::Target;
use crate::error::{Error, Result};
use crate::image::Image;

/// How many samples each output texel takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sampling {
    /// One bilinear lookup at the texel centre (aliases when minifying: the
    /// baseline the benchmark compares against).
    Point,
    /// The footprint integral of the bilinear reconstruction:
    /// ceil(scale x extent in source texels) stratified bilinear lookups per
    /// axis (at most `max`) on a uniform grid over the whole footprint, so
    /// nothing aliases and small bright sources keep their energy; it blurs
    /// by about a source texel.
    Footprint { scale: f32, max: u32 },
    /// The footprint integral of the source's limited piecewise-linear
    /// reconstruction (see `env::linear`): one box up to an extent of 2
    /// source texels, else ceil(scale x extent) boxes per axis (at most
    /// `max`), each integrated exactly over the source texels it overlaps.
    /// Sharper than `Footprint` (below bilinear point sampling's RMS error
    /// on most conversions of the benchmark) but slower, and energy is kept
    /// only closely where footprints turn against the source's axes. Sphere
    /// map sources, which have no such reconstruction, take `Footprint`.
    Linear { scale: f32, max: u32 },
    /// The default: the exact integral of the source's reconstruction over
    /// each footprint polygon cut along the source texels' edges (see
    /// `env::remap`), from lat-long, Blinn-Newell and cube sources to
    /// cube and panorama targets; `Linear` (with the same `scale` and `max`)
    /// for sphere map targets and footprints at a panorama's poles,
    /// `Footprint` for sphere map sources.
    Area { scale: f32, max: u32 },
}

impl Sampling {
    /// A scale above 0 (finite) and at least one sample per axis.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming `scale` or `max`.
    pub fn check(&self) -> Result<()> {
        match *self {
            Sampling::Point => Ok(()),
            Sampling::Footprint { scale, max } | Sampling::Linear { scale, max } | Sampling::Area { scale, max } => {
                if !(scale.is_finite() && scale > 0.0) {
                    return Err(Error::parameter("scale", "finite and above 0", scale));
                }
                if max == 0 {
                    return Err(Error::parameter("max", "at least 1", max));
                }
                Ok(())
            }
        }
    }
}

impl Default for Sampling {
    fn default() -> Self {
        Sampling::Area { scale: 1.0, max: 32 }
    }
}

/// A [`Sampling`] made ready for one source (its reconstruction built).
enum Sampler {
    Point(PointSampler),
    Footprint(FootprintSampler),
    Linear(LinearSampler),
    Area(AreaSampler),
}

impl Sampler {
    /// The sampler `sampling` takes from `src`. Every fallback in one place:
    /// - `Linear` and `Area` from a sphere map source (which has no linear
    ///   reconstruction) take `Footprint` with the same `scale` and `max`
    ///   ([`resolve`]);
    /// - `Area` takes `Linear`'s boxes for a sphere map target and, texel by
    ///   texel, where a footprint reaches a panorama's pole rows or spans more
    ///   than a quarter turn (see [`AreaSampler::render`]).
    fn new(src: &Source, sampling: Sampling) -> Sampler {
        let resolved = resolve(src, sampling);
        let (scale, max) = match resolved {
            Sampling::Point => return Sampler::Point(PointSampler),
            Sampling::Footprint { scale, max } => return Sampler::Footprint(FootprintSampler { scale, max }),
            Sampling::Linear { scale, max } | Sampling::Area { scale, max } => (scale, max),
        };
        let lin = match src {
            Source::Cube(b) => Some(Linear::cube(b)),
            Source::Panorama { image, projection } => Linear::panorama(image, *projection),
        };
        let Some(lin) = lin else { return Sampler::Footprint(FootprintSampler { scale, max }) };
        let linear = LinearSampler { lin, scale, max };
        if let Sampling::Area { .. } = resolved {
            Sampler::Area(AreaSampler::new(src, linear))
        } else {
            Sampler::Linear(linear)
        }
    }

    /// Render `target` from `src` into w x h x channels texels, in parallel.
    fn render(&self, src: &Source, target: Target) -> Vec<f32> {
        match self {
            Sampler::Point(s) => s.render(src, target),
            Sampler::Footprint(s) => s.render(src, target),
            Sampler::Linear(s) => s.render(src, target),
            Sampler::Area(s) => s.render(src, target),
        }
    }
}

/// The sampling a source can take: the box and area samplings need a
/// linear reconstruction, which every layout but the sphere map has.
fn resolve(src: &Source, sampling: Sampling) -> Sampling {
    match (sampling, src) {
        (
            Sampling::Linear { scale, max } | Sampling::Area { scale, max },
            Source::Panorama { projection: Projection::Sphere, .. },
        ) => Sampling::Footprint { scale, max },
        _ => sampling,
    }
}

/// The mean number of samples per output texel that converting `src` to a
/// cube of `size` (or, with `panorama`, to that projection of height `size`) takes.
#[must_use]
pub fn mean_samples(src: &Source, panorama: Option<Projection>, size: u32, sampling: Sampling) -> f64 {
    let sampling = resolve(src, sampling);
    let targets: Vec<Target> = match panorama {
        None => Face::ALL.iter().map(|&face| Target::face(face, size)).collect(),
        Some(projection) => {
            let w = if projection == Projection::Sphere { size } else { 2 * size };
            vec![Target::Panorama { projection, w, h: size }]
        }
    };
    let mut total = 0u64;
    let mut texels = 0u64;
    for t in targets {
        let (w, h) = t.size();
        let per_row: Vec<u64> = (0..h)
            .into_par_iter()
            .map(|y| {
                (0..w)
                    .map(|x| {
                        let (xf, yf) = (x as f32, y as f32);
                        match sampling {
                            // (the area sampling takes no samples; its fallback, the boxes, are counted)
                            Sampling::Linear { scale, max } | Sampling::Area { scale, max } => {
                                box_samples(src, t, xf, yf, scale, max)
                            }
                            Sampling::Footprint { scale, max } => {
                                FootprintSampler { scale, max }.samples(src, t, xf, yf)
                            }
                            Sampling::Point => 1,
                        }
                    })
                    .sum()
            })
            .collect();
        total += per_row.iter().sum::<u64>();
        texels += w as u64 * h as u64;
    }
    total as f64 / texels as f64
}

/// A cube of `size`^2 faces resampled from `src`.
#[must_use]
pub fn to_cube(src: &Source, size: u32, sampling: Sampling) -> CubeMap {
    let c = src.channels() as u8;
    let sampler = Sampler::new(src, sampling);
    let faces = Face::ALL
        .iter()
        .map(|&face| Image::from_vec(size, size, c, sampler.render(src, Target::face(face, size))))
        .collect();
    CubeMap::from_faces(faces)
}

/// A `width` x `height` panorama in `projection` resampled from `src`.
#[must_use]
pub fn to_panorama(src: &Source, projection: Projection, width: u32, height: u32, sampling: Sampling) -> Image {
    let sampler = Sampler::new(src, sampling);
    let data = sampler.render(src, Target::Panorama { projection, w: width, h: height });
    Image::from_vec(width, height, src.channels() as u8, data)
}
