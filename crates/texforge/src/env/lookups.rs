//! The bilinear samplings, `Point` and `Footprint`: stratified bilinear
//! lookups per output texel, weighted by the output's area element dOmega.
//! `Footprint` takes n_x x n_y midpoint-stratified lookups over the texel's
//! footprint (counts from its extent in source texels, the Jacobian applied
//! to the texel's edges, so minification integrates every source texel and
//! magnification is one smooth lookup). From a lat-long or Blinn-Newell
//! source to a cube face, a small footprint away from the poles places its
//! samples by its affine map in the source (within 1/200 texel of projecting
//! each, tested) rather than by two arctangents per sample. `Point` is one
//! lookup at the texel centre.

use glam::Vec3;

use super::dir::Projection;
use super::source::{Source, bilinear_panorama, floor_i32};
use super::target::{Target, render_texels};

/// The `Point` sampling: one bilinear lookup at each texel centre.
#[derive(Debug, Clone, Copy)]
pub(super) struct PointSampler;

impl PointSampler {
    /// One sample, at the centre.
    const PLAN: Plan = Plan { x: Axis { n: 1, spread: 0.0 }, y: Axis { n: 1, spread: 0.0 }, affine: None };

    /// Every texel of `target`.
    pub(super) fn render(self, src: &Source, target: Target) -> Vec<f32> {
        render_lookups(src, target, |_, _| Self::PLAN)
    }
}

/// The `Footprint` sampling: ceil(scale x extent) stratified lookups per
/// axis (at most `max`) over each texel's footprint.
#[derive(Debug, Clone, Copy)]
pub(super) struct FootprintSampler {
    pub(super) scale: f32,
    pub(super) max: u32,
}

impl FootprintSampler {
    /// Every texel of `target`.
    pub(super) fn render(self, src: &Source, target: Target) -> Vec<f32> {
        render_lookups(src, target, |xf, yf| self.plan(src, target, xf, yf))
    }

    /// The lookups the texel at corner (xf, yf) takes.
    pub(super) fn samples(self, src: &Source, target: Target, xf: f32, yf: f32) -> u64 {
        let p = self.plan(src, target, xf, yf);
        (p.x.n * p.y.n) as u64
    }

    /// The counts along x and y of the texel at corner (xf, yf), and the
    /// affine map that places its samples where it is accurate.
    #[inline]
    fn plan(self, src: &Source, target: Target, xf: f32, yf: f32) -> Plan {
        let (scale, max) = (self.scale, self.max);
        let (centre, ex, ey) = target.axes(xf, yf);
        let (jx, jy) = (src.texel_step(centre, ex), src.texel_step(centre, ey));
        // (not hypot: a libm call per texel, and these steps neither overflow nor underflow)
        let (ex2, ey2) = (jx.0 * jx.0 + jx.1 * jx.1, jy.0 * jy.0 + jy.1 * jy.1);
        let (x, y) = (footprint_axis(ex2.sqrt(), scale, max), footprint_axis(ey2.sqrt(), scale, max));
        let affine = if x.n * y.n > 1 { affine_footprint(src, target, centre, jx, jy, ex2.max(ey2)) } else { None };
        Plan { x, y, affine }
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

/// The bilinear samplings' loop: each texel's lookups as `plan(x, y)` of
/// its corner places them.
fn render_lookups(src: &Source, target: Target, plan: impl Fn(f32, f32) -> Plan + Sync) -> Vec<f32> {
    let c = src.channels();
    render_texels(target, c, |xf, yf, out| {
        let mut val = [0.0f32; 4];
        let Plan { x: ax, y: ay, affine } = plan(xf, yf);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::dir::Face;
    use crate::image::Image;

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
                                let p = FootprintSampler { scale: 1.0, max: 32 }.plan(&src, target, xf, yf);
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
    fn footprint_counts_are_the_ceiling_of_the_extent() {
        for (e, n) in [(0.3f32, 1u32), (1.0, 1), (1.0001, 2), (2.5, 3), (40.0, 32), (f32::INFINITY, 32)] {
            assert_eq!(footprint_axis(e, 1.0, 32).n, n, "{e}");
        }
    }
}
