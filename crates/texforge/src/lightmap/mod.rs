//! Light-map baking for static meshes.
//!
//! The scene it bakes is [`crate::scene`]'s, shared with the preview renderer.
//!
//! - `raster`: UV-space coverage and sample points per texel
//! - `seams`: least-squares seam stitching between charts that meet in 3D
//! - `trace`: BVH ray casting with error-bounded ray origins ([`Tracer`])
//! - `integrate`: direct light, sky, emitters, diffuse bounces
//! - `sky`: importance sampling of an environment-map sky
//! - `output`: writing maps (EXR with a metadata attribute)
//! - `sample`: deterministic hashing, strata, hemisphere sampling
//!
//! The stored value is irradiance / pi (W/(m^2 sr)): the outgoing radiance of
//! a diffuse surface is albedo x light-map value. Texels are baked row by
//! row in parallel; every random number comes from a hash of (seed, mesh,
//! texel, sample), so output is byte-identical on any thread count.

mod integrate;
mod output;
mod raster;
mod sample;
mod seams;
mod sky;
mod trace;

use std::sync::atomic::{AtomicU64, Ordering};

use glam::{Vec2, Vec3};
use rayon::prelude::*;

pub use crate::scene::{Light, Resolution, Scene, SceneMesh, SceneOptions, Settings};
pub(crate) use integrate::spot_falloff;
pub use output::{EXR_ATTRIBUTE, encoding_for, write_map};
pub use sky::SkySampling;
/// BVH ray casting, public for the bench's ray-throughput table.
pub use trace::{Hit, Tracer};

use crate::error::{Error, Result};
use crate::image::{Image, Semantic};
use integrate::World;
use raster::{Coverage, texel_samples};
use sample::{Rng, stratum};

/// What the light map stores, for file metadata and documentation.
pub const VALUE_MEANING: &str =
    "irradiance / pi in W/(m^2 sr), linear RGB: diffuse outgoing radiance = albedo x light-map value";

/// Bake choices that are not part of the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BakeOptions {
    /// Dilation passes filling invalid and empty texels from valid neighbours.
    pub padding: u32,
    /// Also produce an ambient-occlusion map.
    pub ao: bool,
    /// Stitch seams between charts that share an edge in 3D (after dilation).
    pub stitch: bool,
    /// How an environment-map sky is sampled (a constant sky is always cosine-sampled).
    pub sky_sampling: SkySampling,
}

impl BakeOptions {
    /// Check the parameters before any input is read.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the field (`padding`: at most the largest map side).
    pub fn check(&self) -> Result<()> {
        // more passes than a map side has texels change nothing
        if self.padding > MAX_PADDING {
            return Err(Error::parameter("padding", format!("at most {MAX_PADDING}"), self.padding));
        }
        Ok(())
    }
}

/// The most dilation passes: the largest light-map side.
const MAX_PADDING: u32 = 16384;

impl Default for BakeOptions {
    fn default() -> Self {
        BakeOptions { padding: 4, ao: false, stitch: false, sky_sampling: SkySampling::Mis }
    }
}

/// True when nothing in `scene` gives light: no light of non-zero power, no
/// sky (or a sky map that is black everywhere) and no emissive mesh, so every
/// light map bakes black.
#[must_use]
pub fn emits_nothing(scene: &Scene) -> bool {
    let positive = |c: Vec3| c.max_element() > 0.0;
    let lights = scene.lights.iter().any(|l| match *l {
        Light::Point { intensity, .. } | Light::Spot { intensity, .. } => positive(intensity),
        Light::Directional { irradiance, .. } => positive(irradiance),
        Light::Rect { radiance, .. } => positive(radiance),
    });
    let sky = positive(scene.sky)
        && match &scene.sky_map {
            None => true,
            Some(crate::env::EnvMap::Cube(c)) => c.faces().iter().any(|f| f.data().iter().any(|v| *v > 0.0)),
            Some(crate::env::EnvMap::Panorama { image, .. }) => image.data().iter().any(|v| *v > 0.0),
        };
    let emission = scene.meshes.iter().any(|m| positive(m.emission));
    !(lights || sky || emission)
}

/// What seam stitching did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeamReport {
    /// Seam edges found.
    pub edges: usize,
    /// Mean |bilinear A - bilinear B| along the seams (red channel) before and after.
    pub before: f64,
    pub after: f64,
}

/// The state of a texel before dilation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TexelState {
    /// No triangle covers it.
    Empty,
    /// Most of its samples see back faces (inside geometry, under a wall).
    Invalid,
    Valid,
}

impl TexelState {
    /// The value in the mask image: 1 valid, 0.5 invalid, 0 empty.
    #[must_use]
    pub fn mask_value(self) -> f32 {
        match self {
            TexelState::Empty => 0.0,
            TexelState::Invalid => 0.5,
            TexelState::Valid => 1.0,
        }
    }
}

/// Counts for one light map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BakeStats {
    pub valid: u64,
    pub invalid: u64,
    pub empty: u64,
    /// Invalid or empty texels that dilation filled.
    pub filled: u64,
    /// Texels where two triangles' light-map UVs overlap.
    pub overlapping: u64,
    pub samples: u64,
    pub rays: u64,
}

/// One mesh's bake.
#[derive(Debug, Clone)]
pub struct MeshLightmap {
    pub name: String,
    /// RGB, irradiance / pi, dilated.
    pub light: Image,
    /// One channel, cosine-weighted unoccluded fraction within the AO distance, dilated.
    pub ao: Option<Image>,
    /// One channel, [`TexelState::mask_value`] before dilation.
    pub mask: Image,
    pub stats: BakeStats,
    /// Set when stitching was asked for.
    pub seams: Option<SeamReport>,
}

/// Light-map size of scene mesh `m`.
#[must_use]
pub fn resolution_of(scene: &Scene, m: &SceneMesh) -> (u32, u32) {
    if let Some(r) = m.resolution {
        return r;
    }
    match scene.settings.resolution {
        Resolution::Fixed(w, h) => (w, h),
        Resolution::TexelsPerUnit(t) => {
            let uv = m.mesh.uv_area();
            let side = if uv > 0.0 { (t as f64 * (m.mesh.area() / uv).sqrt()).ceil() } else { 1.0 };
            let side = side.clamp(1.0, 8192.0) as u32;
            (side, side)
        }
    }
}

/// Total texel rows to bake (for a progress bar).
#[must_use]
pub fn total_rows(scene: &Scene) -> u64 {
    scene.meshes.iter().filter(|m| m.bake).map(|m| resolution_of(scene, m).1 as u64).sum()
}

/// Bake every mesh with `bake = true`; `progress(rows)` is called as rows finish.
///
/// # Errors
/// A scene that breaks one of the baker's invariants ([`Scene::validate`])
/// or options out of range ([`BakeOptions::check`]), before any work.
pub fn bake(scene: &Scene, opts: &BakeOptions, progress: &(dyn Fn(u64) + Sync)) -> Result<Vec<MeshLightmap>> {
    opts.check()?;
    scene.validate()?;
    let world = World::new(scene, opts.sky_sampling);
    let ao_distance = scene.settings.ao_distance.unwrap_or_else(|| {
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for t in &world.pos {
            for p in t {
                lo = lo.min(*p);
                hi = hi.max(*p);
            }
        }
        ((hi - lo).length() * 0.1).max(f32::MIN_POSITIVE)
    });
    let mut out = vec![];
    for (mi, m) in scene.meshes.iter().enumerate() {
        if !m.bake {
            continue;
        }
        let (w, h) = resolution_of(scene, m);
        out.push(bake_mesh(&world, scene, mi, w, h, ao_distance, opts, progress));
    }
    Ok(out)
}

struct TexelResult {
    rgb: Vec3,
    ao: f32,
    state: TexelState,
    overlap: bool,
    samples: u32,
}

#[allow(clippy::too_many_arguments)]
fn bake_mesh(
    world: &World,
    scene: &Scene,
    mi: usize,
    w: u32,
    h: u32,
    ao_distance: f32,
    opts: &BakeOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> MeshLightmap {
    let m = &scene.meshes[mi];
    let size = Vec2::new(w as f32, h as f32);
    let uv_tris: Vec<[Vec2; 3]> = m.mesh.triangles.iter().map(|t| t.map(|i| m.mesh.uvs[i as usize] * size)).collect();
    let coverage = Coverage::new(&uv_tris, w, h);
    let n = scene.settings.samples;
    let seed = scene.settings.seed;
    let first = world.first[mi];
    let rays = AtomicU64::new(0);
    let rows: Vec<Vec<TexelResult>> = (0..h)
        .into_par_iter()
        .map(|y| {
            let mut row_rays = 0u64;
            let row = (0..w)
                .map(|x| {
                    let tris = coverage.texel(x, y);
                    let mut r =
                        TexelResult { rgb: Vec3::ZERO, ao: 0.0, state: TexelState::Empty, overlap: false, samples: 0 };
                    if tris.is_empty() {
                        return r;
                    }
                    let texel = (y * w + x) as u64;
                    let mut rng = Rng::new(&[seed, mi as u64, texel]);
                    let (points, overlap) = texel_samples(&uv_tris, tris, x, y, n, &mut rng);
                    r.overlap = overlap;
                    let dir_perm = rng.permutation(n);
                    let light_perm = rng.permutation(n);
                    let (mut sum, mut unoccluded, mut used, mut back) = (Vec3::ZERO, 0u32, 0u32, 0u32);
                    // a path whose first ray meets a one-sided back face still
                    // counts, black from that direction (its direct light stays):
                    // dropping it would weigh the texel towards the open directions
                    for sp in &points {
                        let Some(surface) = world.surface(first + sp.triangle, sp.bary, None) else { continue };
                        let mut srng = Rng::new(&[seed, mi as u64, texel, sp.index as u64]);
                        let first_dir = stratum(dir_perm[sp.index as usize], n, srng.vec2());
                        let mut light_rng = Rng::new(&[seed, mi as u64, texel, sp.index as u64, 1]);
                        let mut rect_u = |k: usize| {
                            let j = light_perm[(sp.index as usize + k * 7919) % n as usize];
                            stratum(j, n, light_rng.vec2())
                        };
                        let res =
                            world.irradiance(&surface, first_dir, &mut rect_u, &mut srng, ao_distance, &mut row_rays);
                        used += 1;
                        back += res.back_face as u32;
                        sum += res.e;
                        if !res.occluded {
                            unoccluded += 1;
                        }
                    }
                    r.samples = used;
                    if used == 0 {
                        return r; // only degenerate triangles here
                    }
                    if back * 2 > used {
                        r.state = TexelState::Invalid;
                        return r;
                    }
                    r.state = TexelState::Valid;
                    r.rgb = sum / (used as f32 * std::f32::consts::PI);
                    r.ao = unoccluded as f32 / used as f32;
                    r
                })
                .collect();
            rays.fetch_add(row_rays, Ordering::Relaxed);
            progress(1);
            row
        })
        .collect();

    let mut stats = BakeStats { rays: rays.into_inner(), ..Default::default() };
    let mut light = Image::new(w, h, 3);
    let mut ao = Image::new(w, h, 1);
    let mut mask = Image::new(w, h, 1);
    let mut state = vec![TexelState::Empty; (w * h) as usize];
    for (y, row) in rows.iter().enumerate() {
        for (x, t) in row.iter().enumerate() {
            let i = y * w as usize + x;
            state[i] = t.state;
            match t.state {
                TexelState::Empty => stats.empty += 1,
                TexelState::Invalid => stats.invalid += 1,
                TexelState::Valid => stats.valid += 1,
            }
            stats.overlapping += t.overlap as u64;
            stats.samples += t.samples as u64;
            light.data_mut()[i * 3..i * 3 + 3].copy_from_slice(&t.rgb.to_array());
            ao.data_mut()[i] = t.ao;
            mask.data_mut()[i] = t.state.mask_value();
        }
    }
    let mut valid: Vec<bool> = state.iter().map(|s| *s == TexelState::Valid).collect();
    stats.filled = dilate(&mut [&mut light, &mut ao], &mut valid, opts.padding);
    let seams = opts.stitch.then(|| {
        let list = seams::find_seams(&m.mesh, size);
        let (before, after) = seams::stitch(&mut [&mut light, &mut ao], &list, 10.0, 200);
        // least squares may undershoot a hair below zero next to black texels
        for v in light.data_mut().iter_mut().chain(ao.data_mut().iter_mut()) {
            *v = v.max(0.0);
        }
        SeamReport { edges: list.len(), before, after }
    });
    for img in [&mut light, &mut ao, &mut mask] {
        img.semantic = Semantic::Data;
    }
    light.semantic = Semantic::Color;
    MeshLightmap { name: m.mesh.name.clone(), light, ao: opts.ao.then_some(ao), mask, stats, seams }
}

/// `passes` rounds of dilation: each texel not yet valid that has a valid
/// 8-neighbour takes their mean (in a fixed order) and becomes valid for the
/// next round. Returns how many texels were filled.
pub(crate) fn dilate(images: &mut [&mut Image], valid: &mut [bool], passes: u32) -> u64 {
    let (w, h) = (images[0].width() as i64, images[0].height() as i64);
    let mut filled = 0;
    for _ in 0..passes {
        let mut newly = vec![];
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                if valid[i] {
                    continue;
                }
                let mut neighbours = vec![];
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (nx, ny) = (x + dx, y + dy);
                        if (dx, dy) != (0, 0) && (0..w).contains(&nx) && (0..h).contains(&ny) {
                            let j = (ny * w + nx) as usize;
                            if valid[j] {
                                neighbours.push(j);
                            }
                        }
                    }
                }
                if !neighbours.is_empty() {
                    newly.push((i, neighbours));
                }
            }
        }
        if newly.is_empty() {
            break;
        }
        for img in images.iter_mut() {
            let c = img.channels();
            let values: Vec<Vec<f32>> = newly
                .iter()
                .map(|(_, nb)| {
                    (0..c).map(|k| nb.iter().map(|&j| img.data()[j * c + k]).sum::<f32>() / nb.len() as f32).collect()
                })
                .collect();
            for ((i, _), v) in newly.iter().zip(values) {
                img.data_mut()[i * c..i * c + c].copy_from_slice(&v);
            }
        }
        for (i, _) in &newly {
            valid[*i] = true;
        }
        filled += newly.len() as u64;
    }
    filled
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dilation_fills_from_valid_neighbours_only() {
        let mut img = Image::from_fn(4, 1, 1, |x, _, _| if x == 0 { 2.0 } else { 99.0 });
        let mut valid = vec![true, false, false, false];
        let filled = dilate(&mut [&mut img], &mut valid, 2);
        assert_eq!(filled, 2);
        assert_eq!(img.data(), &[2.0, 2.0, 2.0, 99.0]);
        assert_eq!(valid, vec![true, true, true, false]);
    }
}
