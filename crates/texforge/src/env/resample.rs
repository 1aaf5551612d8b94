//! Resampling between layouts by integrating the source over each output
//! texel's footprint on the sphere. The footprint's extent in source texels
//! comes from the Jacobian of the source's texel coordinates applied to the
//! output texel's edges. The default takes n_x x n_y midpoint-stratified
//! bilinear lookups over the footprint (counts from the extent, so
//! minification integrates every source texel and magnification is one
//! smooth lookup), each weighted by the output map's area element dOmega.
//! From a lat-long or Blinn-Newell source to a cube face, a small footprint
//! away from the poles places its samples by its affine map in the source
//! (within 1/200 texel of projecting each, tested) rather than by two
//! arctangents per sample.
//! `Area` (the default) integrates the source's reconstruction exactly over
//! each footprint polygon (see [`super::remap`]); `Linear` reads the same
//! limited linear function per texel (see [`super::linear`]) and integrates
//! it exactly over boxes with the footprint's extent; `Point` is one
//! bilinear lookup per texel. Lookups are
//! seamless across cube faces, wrap in longitude and continue over the poles.

use glam::Vec3;
use rayon::prelude::*;

use super::cube::{BorderedCube, CubeMap};
use super::dir::{Face, Projection};
use super::linear::Linear;
use super::remap::{CubeRemap, Interfaces, MAX_SEGMENTS, Remap, Scratch};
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
    /// reconstruction (see [`super::linear`]): one box up to an extent of 2
    /// source texels, else ceil(scale x extent) boxes per axis (at most
    /// `max`), each integrated exactly over the source texels it overlaps.
    /// Sharper than `Footprint` (below bilinear point sampling's RMS error
    /// on most conversions of the benchmark) but slower, and energy is kept
    /// only closely where footprints turn against the source's axes. Sphere
    /// map sources, which have no such reconstruction, take `Footprint`.
    Linear { scale: f32, max: u32 },
    /// The default: the exact integral of the source's reconstruction over
    /// each footprint polygon cut along the source texels' edges (see
    /// [`super::remap`]), from lat-long, Blinn-Newell and cube sources to
    /// cube and panorama targets; `Linear` (with the same `scale` and `max`)
    /// for sphere map targets and footprints at a panorama's poles,
    /// `Footprint` for sphere map sources.
    Area { scale: f32, max: u32 },
}

impl Default for Sampling {
    fn default() -> Self {
        Sampling::Area { scale: 1.0, max: 32 }
    }
}

/// A map to read from: a cube (with its seamless border) or a panorama.
pub enum Source<'a> {
    Cube(BorderedCube),
    Panorama { image: &'a Image, projection: Projection },
}

impl<'a> Source<'a> {
    pub fn cube(cube: &CubeMap) -> Source<'static> {
        Source::Cube(BorderedCube::new(cube))
    }
    pub fn panorama(image: &'a Image, projection: Projection) -> Self {
        Source::Panorama { image, projection }
    }

    pub fn channels(&self) -> usize {
        match self {
            Source::Cube(b) => b.channels(),
            Source::Panorama { image, .. } => image.channels(),
        }
    }

    /// Bilinear value in direction `d` (any non-zero length), `channels` values into `out`.
    #[inline]
    pub fn sample(&self, d: Vec3, out: &mut [f32]) {
        match self {
            Source::Cube(b) => b.sample(d, out),
            Source::Panorama { image, projection } => sample_panorama(image, *projection, d, out),
        }
    }

    /// J e: the change of the source's texel coordinates (x, y) for the small
    /// displacement `e` at direction `d` (unit); for a cube, in the face of `d`.
    pub fn texel_step(&self, d: Vec3, e: Vec3) -> (f32, f32) {
        match self {
            Source::Cube(b) => {
                let f = Face::of(d);
                let (m, s, t) = f.basis();
                let ma = d.dot(m);
                let (a, bb) = (d.dot(s) / ma, d.dot(t) / ma);
                let em = e.dot(m);
                let da = (e.dot(s) - a * em) / ma;
                let db = (e.dot(t) - bb * em) / ma;
                let k = 0.5 * b.size() as f32;
                (k * da, k * db)
            }
            Source::Panorama { image, projection } => {
                let (w, h) = (image.width() as f32, image.height() as f32);
                match projection {
                    Projection::LatLong | Projection::BlinnNewell => {
                        // frame (p, q, z): longitude atan2(p, q), colatitude atan2(|pq|, z)
                        let (p, q, z, ep, eq, ez) = if *projection == Projection::LatLong {
                            (d.x, d.z, d.y, e.x, e.z, e.y)
                        } else {
                            (d.y, d.x, -d.z, e.y, e.x, -e.z)
                        };
                        let r2 = p * p + q * q;
                        if r2 <= 1e-12 {
                            return (f32::INFINITY, 0.0);
                        }
                        let r = r2.sqrt();
                        let du = (q * ep - p * eq) / r2 / std::f32::consts::TAU * w;
                        let dr = (p * ep + q * eq) / r;
                        let dv = (z * dr - r * ez) / (r2 + z * z) / std::f32::consts::PI * h;
                        (du, dv)
                    }
                    Projection::Sphere => {
                        let (u0, v0) = projection.uv((d - 0.5 * e).normalize());
                        let (u1, v1) = projection.uv((d + 0.5 * e).normalize());
                        ((u1 - u0) * w, (v1 - v0) * h)
                    }
                }
            }
        }
    }
}

/// floor(x) as an integer without a libm call (the x86-64 baseline has no
/// rounding instruction); exact for |x| < 2^31.
#[inline]
pub(crate) fn floor_i32(x: f32) -> i32 {
    let i = x as i32;
    if (i as f32) > x { i - 1 } else { i }
}

/// Bilinear lookup in a panorama: longitude wraps, and a row beyond a pole
/// continues over it (the row at the pole, half a turn away) when the width
/// is even; the sphere map clamps to its edges.
#[inline]
fn sample_panorama(image: &Image, projection: Projection, d: Vec3, out: &mut [f32]) {
    let (u, v) = projection.uv_fast(d);
    bilinear_panorama(image, projection, u * image.width() as f32 - 0.5, v * image.height() as f32 - 0.5, out)
}

/// [`sample_panorama`] at continuous coordinates (x, y) in texels, texel
/// centres at integers; x may lie less than a turn (w) beyond either side
/// (it wraps once).
#[inline]
fn bilinear_panorama(image: &Image, projection: Projection, x: f32, y: f32, out: &mut [f32]) {
    let (w, h) = (image.width() as i32, image.height() as i32);
    let x = if projection == Projection::Sphere {
        x
    } else if x < -0.5 {
        x + w as f32
    } else if x >= w as f32 - 0.5 {
        x - w as f32
    } else {
        x
    };
    let (xi, yi) = (floor_i32(x), floor_i32(y));
    let (fx, fy) = (x - xi as f32, y - yi as f32);
    let (xi, yi) = (xi.clamp(-1, w - 1), yi.clamp(-1, h - 1));
    let (cols, rows) = if projection == Projection::Sphere {
        ([xi.max(0), (xi + 1).min(w - 1)], [yi.max(0), (yi + 1).min(h - 1)])
    } else {
        ([if xi < 0 { w - 1 } else { xi }, if xi + 1 >= w { 0 } else { xi + 1 }], [yi, yi + 1])
    };
    let half = if w % 2 == 0 { w / 2 } else { 0 };
    let c = image.channels();
    let data = image.data();
    // index of (column, row), continuing over the poles
    let at = |col: i32, row: i32| -> usize {
        let (col, row) = if row < 0 {
            ((col + half) % w, 0)
        } else if row >= h {
            ((col + half) % w, h - 1)
        } else {
            (col, row)
        };
        (row as usize * w as usize + col as usize) * c
    };
    let (i00, i10, i01, i11) = (at(cols[0], rows[0]), at(cols[1], rows[0]), at(cols[0], rows[1]), at(cols[1], rows[1]));
    for (k, o) in out.iter_mut().enumerate().take(c) {
        let top = data[i00 + k] + (data[i10 + k] - data[i00 + k]) * fx;
        let bot = data[i01 + k] + (data[i11 + k] - data[i01 + k]) * fx;
        *o = top + (bot - top) * fy;
    }
}

/// An output surface: one cube face (with its basis), or a whole panorama.
#[derive(Debug, Clone, Copy)]
enum Target {
    Face { n: u32, m: Vec3, s: Vec3, t: Vec3 },
    Panorama { projection: Projection, w: u32, h: u32 },
}

impl Target {
    fn face(face: Face, n: u32) -> Target {
        let (m, s, t) = face.basis();
        Target::Face { n, m, s, t }
    }

    fn size(self) -> (u32, u32) {
        match self {
            Target::Face { n, .. } => (n, n),
            Target::Panorama { w, h, .. } => (w, h),
        }
    }

    /// Direction at continuous texel coordinates (x, y), not normalized.
    #[inline]
    fn point(self, x: f32, y: f32) -> Vec3 {
        match self {
            Target::Face { n, m, s, t } => {
                let k = 2.0 / n as f32;
                m + (x * k - 1.0) * s + (y * k - 1.0) * t
            }
            Target::Panorama { projection, w, h } => projection.dir(x / w as f32, y / h as f32),
        }
    }

    /// Direction at continuous texel coordinates (x, y), not normalized, and
    /// the area element dOmega / dx dy up to a constant (0 outside the map).
    #[inline]
    fn dir_weight(self, x: f32, y: f32) -> (Vec3, f32) {
        match self {
            Target::Face { n, m, s, t } => {
                let k = 2.0 / n as f32;
                let p = m + (x * k - 1.0) * s + (y * k - 1.0) * t;
                let q = p.length_squared();
                (p, 1.0 / (q * q.sqrt()))
            }
            Target::Panorama { projection, w, h } => {
                let (u, v) = (x / w as f32, y / h as f32);
                let wgt = if projection.inside(u, v) { projection.area_weight(u, v) } else { 0.0 };
                (projection.dir(u, v), wgt)
            }
        }
    }

    /// True where (x, y) is part of the map (everywhere but outside the sphere map's disc).
    #[inline]
    fn covers(self, x: f32, y: f32) -> bool {
        match self {
            Target::Face { .. } => true,
            Target::Panorama { projection, w, h } => projection.inside(x / w as f32, y / h as f32),
        }
    }

    /// The unit direction at the centre of texel (xf, yf) and the changes of
    /// the unit direction across the texel along x and along y.
    #[inline]
    fn axes(self, xf: f32, yf: f32) -> (Vec3, Vec3, Vec3) {
        match self {
            Target::Face { n, m, s, t } => {
                let k = 2.0 / n as f32;
                let p = m + ((xf + 0.5) * k - 1.0) * s + ((yf + 0.5) * k - 1.0) * t;
                let inv = 1.0 / p.length();
                let d = p * inv;
                // d(p / |p|) = (dp - d (d . dp)) / |p|, with dp = k s or k t
                let ex = (s - d * d.dot(s)) * (inv * k);
                let ey = (t - d * d.dot(t)) * (inv * k);
                (d, ex, ey)
            }
            Target::Panorama { projection, w, h } => {
                // chords across the texel (the bilinear footprint's counts)
                let at = |x: f32, y: f32| projection.dir(x / w as f32, y / h as f32);
                let ex = at(xf + 1.0, yf + 0.5) - at(xf, yf + 0.5);
                let ey = at(xf + 0.5, yf + 1.0) - at(xf + 0.5, yf);
                (at(xf + 0.5, yf + 0.5), ex, ey)
            }
        }
    }

    /// The mean of the area element over a part of 1/nx x 1/ny texel around
    /// (x, y), relative to its value there, to second order (the first-order
    /// terms cancel; for the panoramas the factor is the same everywhere).
    #[inline]
    fn part_mean(self, x: f32, y: f32, nx: u32, ny: u32) -> f32 {
        match self {
            Target::Face { n, .. } => {
                let k = 2.0 / n as f32;
                let (a, b) = (x * k - 1.0, y * k - 1.0);
                let q = 1.0 + a * a + b * b;
                let k2 = k * k / q;
                let (gx2, gy2) = (k2 * (-1.5 + 7.5 * a * a / q), k2 * (-1.5 + 7.5 * b * b / q));
                1.0 + (gx2 / (nx * nx) as f32 + gy2 / (ny * ny) as f32) / 12.0
            }
            Target::Panorama { .. } => 1.0,
        }
    }

    /// At continuous texel coordinates (x, y): the unit direction, its
    /// changes per texel along x and y (derivatives; chords for the sphere
    /// map), and the area element as in `dir_weight`.
    #[inline]
    fn frame(self, x: f32, y: f32) -> (Vec3, Vec3, Vec3, f32) {
        match self {
            Target::Face { n, m, s, t } => {
                let k = 2.0 / n as f32;
                let p = m + (x * k - 1.0) * s + (y * k - 1.0) * t;
                let inv = 1.0 / p.length();
                let d = p * inv;
                // d(p / |p|) = (dp - d (d . dp)) / |p|, with dp = k s or k t
                let ex = (s - d * d.dot(s)) * (inv * k);
                let ey = (t - d * d.dot(t)) * (inv * k);
                (d, ex, ey, inv * inv * inv)
            }
            Target::Panorama { projection: Projection::LatLong, w, h } => {
                // the tangents of phi = 2 pi (u - 1/2) and theta = pi (1/2 - v), times the texel's steps
                let (u, v) = (x / w as f32, y / h as f32);
                let (sp, cp) = (std::f32::consts::TAU * (u - 0.5)).sin_cos();
                let (st, ct) = (std::f32::consts::PI * (0.5 - v)).sin_cos();
                let (kx, ky) = (std::f32::consts::TAU / w as f32, std::f32::consts::PI / h as f32);
                let d = Vec3::new(ct * sp, st, ct * cp);
                (d, Vec3::new(ct * cp, 0.0, -ct * sp) * kx, Vec3::new(st * sp, -ct, st * cp) * ky, ct.max(0.0))
            }
            Target::Panorama { projection: Projection::BlinnNewell, w, h } => {
                // phi = 2 pi u, rho = pi v
                let (u, v) = (x / w as f32, y / h as f32);
                let (sp, cp) = (std::f32::consts::TAU * u).sin_cos();
                let (sr, cr) = (std::f32::consts::PI * v).sin_cos();
                let (kx, ky) = (std::f32::consts::TAU / w as f32, std::f32::consts::PI / h as f32);
                let d = Vec3::new(sr * cp, sr * sp, -cr);
                (d, Vec3::new(-sr * sp, sr * cp, 0.0) * kx, Vec3::new(cr * cp, cr * sp, sr) * ky, sr.max(0.0))
            }
            Target::Panorama { projection, w, h } => {
                let at = |x: f32, y: f32| projection.dir(x / w as f32, y / h as f32);
                let ex = at(x + 0.5, y) - at(x - 0.5, y);
                let ey = at(x, y + 0.5) - at(x, y - 0.5);
                let (_, wgt) = self.dir_weight(x, y);
                (at(x, y), ex, ey, wgt)
            }
        }
    }
}

/// How one output axis is sampled: `n` stratified samples spread evenly over
/// the fraction `spread` of the texel (centred).
#[derive(Debug, Clone, Copy)]
struct Axis {
    n: u32,
    spread: f32,
}

/// Samples over the whole texel: ceil(extent x scale) per axis.
fn footprint_axis(extent: f32, scale: f32, max: u32) -> Axis {
    let e = extent * scale;
    let n = if e.is_nan() || e >= max as f32 { max } else { ((-floor_i32(-e)) as u32).max(1) }; // ceil
    Axis { n, spread: 1.0 }
}

/// The sampling of the output texel whose corner is (xf, yf), along x and y
/// (for the bilinear samplings).
#[inline]
fn sample_axes(src: &Source, target: Target, xf: f32, yf: f32, sampling: Sampling) -> (Axis, Axis) {
    let p = sample_plan(src, target, xf, yf, sampling);
    (p.x, p.y)
}

/// How the bilinear samplings sample one output texel: the counts along x
/// and y, and the affine map that places the samples where it is accurate.
struct Plan {
    x: Axis,
    y: Axis,
    affine: Option<Affine>,
}

/// A footprint in a panorama source's texel coordinates (as
/// `bilinear_panorama` takes them): its centre and the changes per output
/// texel along x and y (J ex, J ey).
#[derive(Clone, Copy)]
struct Affine {
    at: (f32, f32),
    jx: (f32, f32),
    jy: (f32, f32),
}

#[inline]
fn sample_plan(src: &Source, target: Target, xf: f32, yf: f32, sampling: Sampling) -> Plan {
    let (scale, max) = match sampling {
        Sampling::Point => return Plan { x: Axis { n: 1, spread: 0.0 }, y: Axis { n: 1, spread: 0.0 }, affine: None },
        Sampling::Footprint { scale, max } => (scale, max),
        Sampling::Linear { .. } | Sampling::Area { .. } => unreachable!("box sampling has its own counts"),
    };
    let (centre, ex, ey) = target.axes(xf, yf);
    let (jx, jy) = (src.texel_step(centre, ex), src.texel_step(centre, ey));
    // (not hypot: a libm call per texel, and these steps neither overflow nor underflow)
    let (ex2, ey2) = (jx.0 * jx.0 + jx.1 * jx.1, jy.0 * jy.0 + jy.1 * jy.1);
    let (x, y) = (footprint_axis(ex2.sqrt(), scale, max), footprint_axis(ey2.sqrt(), scale, max));
    let affine = if x.n * y.n > 1 { affine_footprint(src, target, centre, jx, jy, ex2.max(ey2)) } else { None };
    Plan { x, y, affine }
}

/// For a lat-long or Blinn-Newell source and a cube face target: the
/// footprint centred on `centre` (steps `jx`, `jy`, the larger squared
/// `extent2`) as an affine map, where it is small and away from the poles,
/// so that its stratified samples are placed by the map instead of a
/// projection (two arctangents) each. The map's second-order error, about
/// (extent / 2)^2 2 pi / (w r) texels (r the distance from the pole axis),
/// is kept below 1/200 of a texel (at 1/50 the sky's error doubled at 4:1
/// minification; at 1/200 the map serves about equal densities, where the
/// time goes).
#[inline]
fn affine_footprint(
    src: &Source,
    target: Target,
    centre: Vec3,
    jx: (f32, f32),
    jy: (f32, f32),
    extent2: f32,
) -> Option<Affine> {
    let Source::Panorama { image, projection } = src else { return None };
    let Target::Face { .. } = target else { return None };
    let r2 = match projection {
        Projection::LatLong => centre.x * centre.x + centre.z * centre.z,
        Projection::BlinnNewell => centre.x * centre.x + centre.y * centre.y,
        Projection::Sphere => return None,
    };
    let w = image.width() as f32;
    // (false near the poles, r2 -> 0, and for steps of inf or NaN)
    let accurate = extent2 * 0.25 * std::f32::consts::TAU < 0.005 * w * r2.sqrt();
    if !accurate {
        return None;
    }
    let (u, v) = projection.uv_fast(centre);
    Some(Affine { at: (u * w - 0.5, v * image.height() as f32 - 0.5), jx, jy })
}

/// Boxes per axis for an output texel spanning `extent` source texels: one
/// up to 2, beyond that ceil(scale x extent) (boxes of at most a texel at
/// scale 1). The boxes are axis-aligned in the source, so where a footprint
/// is turned against the source's axes they cover it only approximately:
/// energy errors that grow with the box's size against the output texel (a
/// 5-degree sun into 16x8 Blinn-Newell texels: -4.9% with one box per texel,
/// +2.5% with boxes of 2 texels, -1.0% with boxes of 1, -0.24% of half a
/// texel). Near equal density one box is enough and keeps the lookups few.
#[inline]
fn box_count(extent: f32, scale: f32, max: u32) -> u32 {
    if extent <= 2.0 {
        return 1;
    }
    let e = extent * scale;
    if e.is_nan() || e >= max as f32 { max } else { ((-floor_i32(-e)) as u32).max(1) }
}

/// The output texel at corner (xf, yf) for the box sampling: its centre, the
/// steps of its two edges in the source's texel coordinates (J ex, J ey) and
/// the box counts along x and y.
#[inline]
fn box_axes(src: &Source, target: Target, xf: f32, yf: f32, scale: f32, max: u32) -> BoxAxes {
    let (centre, ex, ey, _) = target.frame(xf + 0.5, yf + 0.5);
    let (sx, sy) = (src.texel_step(centre, ex), src.texel_step(centre, ey));
    let len = |(a, b): (f32, f32)| (a * a + b * b).sqrt();
    let (nx, ny) = (box_count(len(sx), scale, max), box_count(len(sy), scale, max));
    BoxAxes { centre, sx, sy, nx, ny }
}

struct BoxAxes {
    centre: Vec3,
    sx: (f32, f32),
    sy: (f32, f32),
    nx: u32,
    ny: u32,
}

/// The half-widths along the source's axes of the box standing for a part
/// with source steps `a` and `b`: the root of the summed squares (the box
/// with the part's second moments along each axis).
#[inline]
fn half_widths(a: (f32, f32), b: (f32, f32)) -> (f32, f32) {
    (0.5 * (a.0 * a.0 + b.0 * b.0).sqrt(), 0.5 * (a.1 * a.1 + b.1 * b.1).sqrt())
}

/// The sampling a source can take: the box sampling needs a reconstruction
/// (every layout but the sphere map has one).
fn effective(src: &Source, sampling: Sampling) -> Sampling {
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
pub fn mean_samples(src: &Source, panorama: Option<Projection>, size: u32, sampling: Sampling) -> f64 {
    let sampling = effective(src, sampling);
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
                        // (the area sampling takes no samples; its fallback, the boxes, are counted)
                        if let Sampling::Linear { scale, max } | Sampling::Area { scale, max } = sampling {
                            let b = box_axes(src, t, xf, yf, scale, max);
                            return (b.nx * b.ny) as u64;
                        }
                        let (ax, ay) = sample_axes(src, t, xf, yf, sampling);
                        (ax.n * ay.n) as u64
                    })
                    .sum()
            })
            .collect();
        total += per_row.iter().sum::<u64>();
        texels += w as u64 * h as u64;
    }
    total as f64 / texels as f64
}

/// What the box and area samplings read: the source's reconstruction, and
/// for the area sampling its interface texels.
struct Reconstruction {
    lin: Linear,
    interfaces: Option<Interfaces>,
}

/// The reconstruction `sampling` reads, when it needs one.
fn reconstruction(src: &Source, sampling: Sampling) -> Option<Reconstruction> {
    let lin = match (effective(src, sampling), src) {
        (Sampling::Linear { .. } | Sampling::Area { .. }, Source::Cube(b)) => Linear::cube(b),
        (Sampling::Linear { .. } | Sampling::Area { .. }, Source::Panorama { image, projection }) => {
            Linear::panorama(image, *projection)?
        }
        _ => return None,
    };
    let interfaces = match (sampling, src) {
        (Sampling::Area { .. }, Source::Panorama { image, .. }) => Some(Interfaces::panorama(image)),
        (Sampling::Area { .. }, Source::Cube(b)) => Some(Interfaces::cube(b)),
        _ => None,
    };
    Some(Reconstruction { lin, interfaces })
}

/// Render `target` from `src` (with its reconstruction `rec` for the box and
/// area samplings) into w x h x channels texels, in parallel.
fn render(src: &Source, rec: Option<&Reconstruction>, target: Target, sampling: Sampling) -> Vec<f32> {
    match (effective(src, sampling), rec) {
        (Sampling::Linear { scale, max }, Some(rec)) => render_boxes(src, &rec.lin, target, scale, max),
        (Sampling::Area { scale, max }, Some(rec)) => render_area(src, rec, target, scale, max),
        (Sampling::Area { scale, max }, None) => render_lookups(src, target, Sampling::Footprint { scale, max }),
        (Sampling::Linear { scale, max }, None) => render_lookups(src, target, Sampling::Footprint { scale, max }),
        (s, _) => render_lookups(src, target, s),
    }
}

/// The box sampling: each output texel split into nx x ny parts, each part
/// the exact integral of the reconstruction over a box in the source of the
/// part's size (its extent along each source axis, J e), weighted by the
/// output's area element.
fn render_boxes(src: &Source, lin: &Linear, target: Target, scale: f32, max: u32) -> Vec<f32> {
    render_texels(target, src.channels(), |xf, yf, out| box_texel(src, lin, target, xf, yf, scale, max, out))
}

/// The area sampling: exact footprint polygons from a panorama source, the
/// box sampling where a footprint is not one (at the poles) and for other
/// sources and sphere map targets.
fn render_area(src: &Source, rec: &Reconstruction, target: Target, scale: f32, max: u32) -> Vec<f32> {
    let lin = &rec.lin;
    let (Some(interfaces), false) =
        (&rec.interfaces, matches!(target, Target::Panorama { projection: Projection::Sphere, .. }))
    else {
        return render_boxes(src, lin, target, scale, max);
    };
    // the source's texels per radian, where they are largest
    let source_density = match src {
        Source::Panorama { image, .. } => image.height() as f32 / std::f32::consts::PI,
        Source::Cube(b) => 0.5 * b.size() as f32,
    };
    match src {
        Source::Panorama { projection, .. } => {
            let Some(remap) = Remap::new(lin, interfaces, *projection) else {
                return render_boxes(src, lin, target, scale, max);
            };
            render_footprints(
                target,
                src.channels(),
                source_density,
                |d| remap.position(d),
                |points, scratch, out| remap.mean(points, scratch, out),
                |xf, yf, out| box_texel(src, lin, target, xf, yf, scale, max, out),
            )
        }
        Source::Cube(_) => {
            let Some(remap) = CubeRemap::new(lin, interfaces) else {
                return render_boxes(src, lin, target, scale, max);
            };
            render_footprints(
                target,
                src.channels(),
                source_density,
                |d| d,
                |dirs, scratch, out| remap.mean(dirs, scratch, out),
                |xf, yf, out| box_texel(src, lin, target, xf, yf, scale, max, out),
            )
        }
    }
}

/// The area sampling's loop: each output texel's footprint as the points
/// around it (`point` of the directions at its corners and along its
/// edges; neighbours share them, so each is computed once), `mean` of
/// them, or `fallback` where `mean` cannot take the footprint.
fn render_footprints<P: Copy + Default + Send + Sync>(
    target: Target,
    c: usize,
    source_density: f32,
    point: impl Fn(Vec3) -> P + Sync,
    mean: impl Fn(&[P], &mut Scratch, &mut [f32]) -> bool + Sync,
    fallback: impl Fn(f32, f32, &mut [f32]) + Sync,
) -> Vec<f32> {
    // edges of several segments where footprints are large, so that they follow the curved edges
    let (w, h) = target.size();
    let texels_per_radian = match target {
        Target::Face { n, .. } => 0.5 * n as f32,
        Target::Panorama { h, .. } => h as f32 / std::f32::consts::PI,
    };
    let extent = source_density / texels_per_radian;
    let seg = (1 + (extent * 0.25) as usize).min(MAX_SEGMENTS);
    let gw = w as usize * seg + 1;
    let mut grid = vec![P::default(); gw * (h as usize * seg + 1)];
    grid.par_chunks_mut(gw).enumerate().for_each(|(gy, row)| {
        let t = 1.0 / seg as f32;
        for (gx, p) in row.iter_mut().enumerate() {
            *p = point(target.point(gx as f32 * t, gy as f32 * t));
        }
    });
    // bands of rows, each walked in tiles of TILE x TILE texels: a tile's footprints
    // lie together in the source, which stays in cache (rows of a polar face sweep it)
    const TILE: usize = 16;
    let (wu, hu) = (w as usize, h as usize);
    let mut data = vec![0.0f32; wu * hu * c];
    data.par_chunks_mut(TILE * wu * c).enumerate().for_each(|(band, rows)| {
        let mut scratch = Scratch::default();
        let mut points = [P::default(); 4 * MAX_SEGMENTS];
        let band_rows = rows.len() / (wu * c);
        for x0 in (0..wu).step_by(TILE) {
            for dy in 0..band_rows {
                let yi = band * TILE + dy;
                for xi in x0..(x0 + TILE).min(wu) {
                    let out = &mut rows[(dy * wu + xi) * c..(dy * wu + xi + 1) * c];
                    let (x, y) = (xi * seg, yi * seg);
                    for k in 0..seg {
                        points[k] = grid[y * gw + x + k];
                        points[seg + k] = grid[(y + k) * gw + x + seg];
                        points[2 * seg + k] = grid[(y + seg) * gw + x + seg - k];
                        points[3 * seg + k] = grid[(y + seg - k) * gw + x];
                    }
                    let (xf, yf) = (xi as f32, yi as f32);
                    if target.covers(xf + 0.5, yf + 0.5) && !mean(&points[..4 * seg], &mut scratch, out) {
                        fallback(xf, yf, out);
                    }
                }
            }
        }
    });
    data
}

/// One output texel of the box sampling: split into nx x ny parts, each
/// part the exact integral of the reconstruction over a box in the source
/// of the part's size (its extent along each source axis, J e), weighted by
/// the output's area element.
#[allow(clippy::too_many_arguments)]
fn box_texel(src: &Source, lin: &Linear, target: Target, xf: f32, yf: f32, scale: f32, max: u32, out: &mut [f32]) {
    let c = src.channels();
    {
        let mut val = [0.0f32; 4];
        let BoxAxes { centre, sx: stx, sy: sty, nx, ny } = box_axes(src, target, xf, yf, scale, max);
        let mut reference = [0.0f32; 4];
        let mut acc = [0.0f32; 4];
        let mut wsum = 0.0f32;
        if nx == 1 && ny == 1 {
            if target.covers(xf + 0.5, yf + 0.5) {
                let (hx, hy) = half_widths(stx, sty);
                lin.sample_box(centre, hx, hy, &mut val[..c]);
                out.copy_from_slice(&val[..c]);
            }
            return;
        }
        for j in 0..ny {
            let sy = yf + (j as f32 + 0.5) / ny as f32;
            for i in 0..nx {
                let sx = xf + (i as f32 + 0.5) / nx as f32;
                // the part's own frame: the scale changes across a texel near the poles
                let (d, ex, ey, wgt) = target.frame(sx, sy);
                if wgt <= 0.0 {
                    continue;
                }
                let wgt = wgt * target.part_mean(sx, sy, nx, ny);
                let (ex, ey) = (ex / nx as f32, ey / ny as f32);
                let (hx, hy) = half_widths(src.texel_step(d, ex), src.texel_step(d, ey));
                lin.sample_box(d, hx, hy, &mut val[..c]);
                if wsum == 0.0 {
                    reference = val;
                }
                for k in 0..c {
                    acc[k] += wgt * (val[k] - reference[k]);
                }
                wsum += wgt;
            }
        }
        if wsum > 0.0 {
            // relative to the first part's value, so that a constant stays exact
            for k in 0..c {
                out[k] = reference[k] + acc[k] / wsum;
            }
        }
    }
}

/// Every texel of `target` (`c` values each) from `texel(x, y, out)` at its
/// corner (x, y), rows in parallel; `out` starts at zero.
fn render_texels(target: Target, c: usize, texel: impl Fn(f32, f32, &mut [f32]) + Sync) -> Vec<f32> {
    let (w, h) = target.size();
    let mut data = vec![0.0f32; w as usize * h as usize * c];
    data.par_chunks_mut(w as usize * c).enumerate().for_each(|(y, row)| {
        for (x, out) in row.chunks_exact_mut(c).enumerate() {
            texel(x as f32, y as f32, out);
        }
    });
    data
}

/// The bilinear samplings: stratified bilinear lookups per output texel.
fn render_lookups(src: &Source, target: Target, sampling: Sampling) -> Vec<f32> {
    let c = src.channels();
    render_texels(target, c, |xf, yf, out| {
        let mut val = [0.0f32; 4];
        let Plan { x: ax, y: ay, affine } = sample_plan(src, target, xf, yf, sampling);
        // with an affine map: the source position from it, the face's area element from the plane coordinates
        let mapped = match (affine, target, src) {
            (Some(a), Target::Face { n, .. }, Source::Panorama { image, projection }) => {
                Some((a, 2.0 / n as f32, *image, *projection))
            }
            _ => None,
        };
        let mut acc = [0.0f32; 4];
        let mut wsum = 0.0f32;
        for j in 0..ay.n {
            let fy = ((j as f32 + 0.5) / ay.n as f32 - 0.5) * ay.spread;
            let sy = yf + 0.5 + fy;
            for i in 0..ax.n {
                let fx = ((i as f32 + 0.5) / ax.n as f32 - 0.5) * ax.spread;
                let sx = xf + 0.5 + fx;
                let wgt = if let Some((Affine { at: (x0, y0), jx, jy }, k, image, projection)) = mapped {
                    let (a, b) = (sx * k - 1.0, sy * k - 1.0);
                    let q = 1.0 + a * a + b * b;
                    let (x, y) = (x0 + fx * jx.0 + fy * jy.0, y0 + fx * jx.1 + fy * jy.1);
                    bilinear_panorama(image, projection, x, y, &mut val[..c]);
                    1.0 / (q * q.sqrt())
                } else {
                    let (d, wgt) = target.dir_weight(sx, sy);
                    if wgt <= 0.0 {
                        continue;
                    }
                    src.sample(d, &mut val[..c]);
                    wgt
                };
                for k in 0..c {
                    acc[k] += wgt * val[k];
                }
                wsum += wgt;
            }
        }
        if wsum > 0.0 {
            for k in 0..c {
                out[k] = acc[k] / wsum;
            }
        }
    })
}

/// A cube of `size`^2 faces resampled from `src`.
pub fn to_cube(src: &Source, size: u32, sampling: Sampling) -> CubeMap {
    let c = src.channels() as u8;
    let lin = reconstruction(src, sampling);
    let faces = Face::ALL
        .iter()
        .map(|&face| Image::from_vec(size, size, c, render(src, lin.as_ref(), Target::face(face, size), sampling)))
        .collect();
    CubeMap::from_faces(faces)
}

/// A `width` x `height` panorama in `projection` resampled from `src`.
pub fn to_panorama(src: &Source, projection: Projection, width: u32, height: u32, sampling: Sampling) -> Image {
    let lin = reconstruction(src, sampling);
    let data = render(src, lin.as_ref(), Target::Panorama { projection, w: width, h: height }, sampling);
    Image::from_vec(width, height, src.channels() as u8, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn affine_sample_positions_match_the_projection() {
        // every sample the affine map places lies within 1/200 texel (plus
        // rounding) of where projecting its direction puts it
        for (w, h) in [(64u32, 32u32), (512, 256), (4096, 2048)] {
            for projection in [Projection::LatLong, Projection::BlinnNewell] {
                let image = Image::new(w, h, 1);
                let src = Source::panorama(&image, projection);
                for n in [8u32, 64, 256, 1024] {
                    let (mut used, mut worst) = (0usize, 0.0f32);
                    for face in Face::ALL {
                        let target = Target::face(face, n);
                        let step = (n / 64).max(1);
                        for y in (0..n).step_by(step as usize) {
                            for x in (0..n).step_by(step as usize) {
                                let (xf, yf) = (x as f32, y as f32);
                                let p = sample_plan(&src, target, xf, yf, Sampling::Footprint { scale: 1.0, max: 32 });
                                let Some(a) = p.affine else { continue };
                                used += 1;
                                for j in 0..p.y.n {
                                    let fy = (j as f32 + 0.5) / p.y.n as f32 - 0.5;
                                    for i in 0..p.x.n {
                                        let fx = (i as f32 + 0.5) / p.x.n as f32 - 0.5;
                                        let (d, _) = target.dir_weight(xf + 0.5 + fx, yf + 0.5 + fy);
                                        let (u, v) = projection.uv_fast(d);
                                        let ax = a.at.0 + fx * a.jx.0 + fy * a.jy.0;
                                        let ay = a.at.1 + fx * a.jx.1 + fy * a.jy.1;
                                        let dx = (ax - (u * w as f32 - 0.5)).rem_euclid(w as f32);
                                        let dx = dx.min(w as f32 - dx);
                                        worst = worst.max(dx.max((ay - (v * h as f32 - 0.5)).abs()));
                                    }
                                }
                            }
                        }
                    }
                    assert!(worst < 0.005 + 2e-6 * w as f32, "{w}x{h} {projection:?} -> {n}: {worst}");
                    // the map serves large sources at equal density (w = 4 n: a face spans a quarter turn)
                    if w >= 512 && w == 4 * n {
                        assert!(used > 0, "{w}x{h} {projection:?} -> {n}: unused");
                    }
                }
            }
        }
    }

    #[test]
    fn integer_floor_and_counts_match_std() {
        for k in -4000..4000 {
            let x = k as f32 * 0.00137 - 0.5;
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
        }
        for (e, n) in [(0.3f32, 1u32), (1.0, 1), (1.0001, 2), (2.5, 3), (40.0, 32), (f32::INFINITY, 32)] {
            assert_eq!(footprint_axis(e, 1.0, 32).n, n, "{e}");
        }
        for (e, n) in [(0.3f32, 1u32), (2.0, 1), (2.01, 3), (7.5, 8), (40.0, 32), (f32::INFINITY, 32)] {
            assert_eq!(box_count(e, 1.0, 32), n, "{e}");
        }
    }
}
