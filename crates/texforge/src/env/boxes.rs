//! The `Linear` sampling: each output texel split into nx x ny parts, each
//! part the exact integral of the source's limited piecewise-linear
//! reconstruction (see [`super::linear`]) over a box in the source of the
//! part's size (its extent along each source axis, J e), weighted by the
//! output's area element. Also the fallback of the area sampling (see
//! [`super::area`]).

use super::linear::Linear;
use super::source::{Source, floor_i32};
use super::target::{Target, render_texels};
use glam::Vec3;

/// The `Linear` sampling of one source: its reconstruction, and the box
/// counts' `scale` and `max`.
pub(super) struct LinearSampler {
    pub(super) lin: Linear,
    pub(super) scale: f32,
    pub(super) max: u32,
}

impl LinearSampler {
    /// Every texel of `target`.
    pub(super) fn render(&self, src: &Source, target: Target) -> Vec<f32> {
        render_texels(target, src.channels(), |xf, yf, out| self.texel(src, target, xf, yf, out))
    }

    /// One output texel of the box sampling: split into nx x ny parts, each
    /// part the exact integral of the reconstruction over a box in the source
    /// of the part's size (its extent along each source axis, J e), weighted by
    /// the output's area element.
    pub(super) fn texel(&self, src: &Source, target: Target, xf: f32, yf: f32, out: &mut [f32]) {
        let (lin, scale, max) = (&self.lin, self.scale, self.max);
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
}

/// The boxes the texel at corner (xf, yf) takes (for the sample counts;
/// no reconstruction needed).
pub(super) fn box_samples(src: &Source, target: Target, xf: f32, yf: f32, scale: f32, max: u32) -> u64 {
    let b = box_axes(src, target, xf, yf, scale, max);
    (b.nx * b.ny) as u64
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_counts_are_one_up_to_two_texels_then_the_ceiling() {
        for (e, n) in [(0.3f32, 1u32), (2.0, 1), (2.01, 3), (7.5, 8), (40.0, 32), (f32::INFINITY, 32)] {
            assert_eq!(box_count(e, 1.0, 32), n, "{e}");
        }
    }
}
