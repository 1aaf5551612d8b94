//! The portable kernels: the definitions the other extensions reproduce bit for bit.

use super::{Axis, Kernels, Levels, Texel, trilinear};

/// Vulkan's bilinear weights, summed by columns first (`footprint::lerp2`'s expression).
#[inline(always)]
pub(super) fn weigh(r0: &[Texel; 2], r1: &[Texel; 2], a: f32, b: f32) -> Texel {
    let w = [(1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b];
    let mut out = [0f32; 4];
    for (c, o) in out.iter_mut().enumerate() {
        *o = (w[0] * r0[0][c] + w[2] * r1[0][c]) + (w[1] * r0[1][c] + w[3] * r1[1][c]);
    }
    out
}

/// The anisotropic probe loop (`footprint::aniso`'s): offsets i / (n + 1) - 1/2 of `axis`, summed in order.
#[inline(always)]
pub(super) fn line<U: Axis, V: Axis, K: Kernels>(
    levels: &Levels<'_, U, V>,
    (u, v): (f32, f32),
    axis: [f32; 2],
    n: usize,
) -> Texel {
    let mut sum = [0f32; 4];
    for i in 1..=n {
        let off = i as f32 / (n + 1) as f32 - 0.5;
        let p = trilinear::<U, V, K>(levels, off * axis[0] + u, off * axis[1] + v);
        for c in 0..4 {
            sum[c] += p[c];
        }
    }
    sum
}
