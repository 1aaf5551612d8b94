//! The `Area` sampling (the default): the exact integral of the source's
//! reconstruction over each output texel's footprint polygon, cut along the
//! source texels' edges (see [`super::remap`]), from lat-long, Blinn-Newell
//! and cube sources. Its fallbacks are the `Linear` sampling's boxes
//! ([`LinearSampler`]): for a whole sphere map target, and per texel where a
//! footprint is not a polygon in the source's coordinates (it reaches a
//! panorama's pole rows or spans more than a quarter turn).

use glam::Vec3;
use rayon::prelude::*;

use super::boxes::LinearSampler;
use super::dir::Projection;
use super::interfaces::Interfaces;
use super::remap::{CubeRemap, MAX_SEGMENTS, Remap, Scratch};
use super::source::Source;
use super::target::Target;

/// The `Area` sampling of one source: the `Linear` sampling it falls back
/// to (whose reconstruction it integrates too) and the source's interface
/// texels.
pub(super) struct AreaSampler {
    pub(super) linear: LinearSampler,
    pub(super) interfaces: Interfaces,
}

impl AreaSampler {
    /// The area sampling of `src` over the reconstruction of `linear`.
    pub(super) fn new(src: &Source, linear: LinearSampler) -> AreaSampler {
        let interfaces = match src {
            Source::Panorama { image, .. } => Interfaces::panorama(image),
            Source::Cube(b) => Interfaces::cube(b),
        };
        AreaSampler { linear, interfaces }
    }

    /// Every texel of `target`: footprint polygons, the boxes where a
    /// footprint is not one and for a sphere map target.
    pub(super) fn render(&self, src: &Source, target: Target) -> Vec<f32> {
        let (lin, interfaces) = (&self.linear.lin, &self.interfaces);
        if matches!(target, Target::Panorama { projection: Projection::Sphere, .. }) {
            return self.linear.render(src, target);
        }
        // the source's texels per radian, where they are largest
        let source_density = match src {
            Source::Panorama { image, .. } => image.height() as f32 / std::f32::consts::PI,
            Source::Cube(b) => 0.5 * b.size() as f32,
        };
        match src {
            Source::Panorama { projection, .. } => {
                let Some(remap) = Remap::new(lin, interfaces, *projection) else {
                    return self.linear.render(src, target);
                };
                render_footprints(
                    target,
                    src.channels(),
                    source_density,
                    |d| remap.position(d),
                    |points, scratch, out| remap.mean(points, scratch, out),
                    |xf, yf, out| self.linear.texel(src, target, xf, yf, out),
                )
            }
            Source::Cube(_) => {
                let Some(remap) = CubeRemap::new(lin, interfaces) else {
                    return self.linear.render(src, target);
                };
                render_footprints(
                    target,
                    src.channels(),
                    source_density,
                    |d| d,
                    |dirs, scratch, out| remap.mean(dirs, scratch, out),
                    |xf, yf, out| self.linear.texel(src, target, xf, yf, out),
                )
            }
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
