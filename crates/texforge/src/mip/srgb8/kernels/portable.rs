//! The portable kernels of the 8-bit path: the references the extensions'
//! kernels equal bit for bit.

use super::super::Pair;
use super::super::codec::{ALPHA, ENCODER, alpha_code};
use crate::image::srgb;

/// `encode_row` in portable code (the reference of the AVX2 encoder).
pub(crate) fn encode_row(data: &[f32], out: &mut [u8], channels: usize) {
    let enc = &*ENCODER;
    if channels == 4 {
        for (op, px) in out.chunks_exact_mut(4).zip(data.chunks_exact(4)) {
            let a = px[3];
            // the three divisions in one SSE division, lane for lane the same IEEE quotients
            // (computed whatever a is; a quotient by a <= 0 or NaN is discarded just below)
            let q = quotients(px, a);
            for k in 0..3 {
                op[k] = enc.encode(if a > 0.0 { q[k] } else { 0.0 });
            }
            op[3] = alpha_code(a);
        }
    } else if channels == 2 {
        for (op, px) in out.chunks_exact_mut(channels).zip(data.chunks_exact(channels)) {
            let a = px[channels - 1];
            for k in 0..channels - 1 {
                let v = if a > 0.0 { px[k] / a } else { 0.0 };
                op[k] = enc.encode(v);
            }
            op[channels - 1] = alpha_code(a);
        }
    } else {
        for (op, &v) in out.iter_mut().zip(data) {
            *op = enc.encode(v);
        }
    }
}

/// px[k] / a for k = 0..4 (the last lane unused).
#[inline(always)]
fn quotients(px: &[f32], a: f32) -> [f32; 4] {
    let px: &[f32; 4] = px.try_into().expect("one RGBA texel");
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        let mut q = [0f32; 4];
        // SAFETY: SSE is part of the x86_64 baseline; both pointers address 4 floats.
        unsafe { _mm_storeu_ps(q.as_mut_ptr(), _mm_div_ps(_mm_loadu_ps(px.as_ptr()), _mm_set1_ps(a))) };
        q
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        px.map(|v| v / a)
    }
}

/// One texel of codes, decoded as `decode_row` does.
#[inline(always)]
pub(crate) fn decode_texel<const C: usize>(p: &[u8]) -> [f32; C] {
    let t = srgb::decode_u8_table();
    match C {
        2 | 4 => {
            let a = ALPHA[p[C - 1] as usize];
            std::array::from_fn(|k| if k == C - 1 { a } else { t[p[k] as usize] * a })
        }
        _ => std::array::from_fn(|k| t[p[k] as usize]),
    }
}

/// A row of level l from rows 2i (`a`) and 2i+1 (`b`) of level l-1, for a
/// [`Pair`] table, `texel(row, t)` giving texel t of row a (0) or b (1): per
/// value, the operations of `horizontal_one` on each row (the even and the
/// odd tap each from zero, their sum, then the base) and then of
/// `vertical_blocked` (the tap from zero, the centre row `b`'s difference
/// skipped, then the base), in the same order, so the bits are those of
/// running the two passes.
#[inline(always)]
pub(crate) fn pair_row_with<const C: usize>(out: &mut [f32], pair: Pair, texel: impl Fn(usize, usize) -> [f32; C]) {
    let (wy, _, by) = pair.y;
    let (wx0, wx1, bx) = pair.x;
    // the centre is the second texel: its own tap's difference is computed (zero) as the pass does
    #[allow(clippy::eq_op)]
    let horizontal = |s0: [f32; C], s1: [f32; C]| -> [f32; C] {
        std::array::from_fn(|k| ((0.0 + wx0 * (s0[k] - s1[k])) + (0.0 + wx1 * (s1[k] - s1[k]))) + bx * s1[k])
    };
    for (j, o) in out.chunks_exact_mut(C).enumerate() {
        let ha = horizontal(texel(0, 2 * j), texel(0, 2 * j + 1));
        let hb = horizontal(texel(1, 2 * j), texel(1, 2 * j + 1));
        for k in 0..C {
            o[k] = (0.0 + wy * (ha[k] - hb[k])) + by * hb[k];
        }
    }
}

/// [`pair_row_with`] from two rows of codes (decoded as `decode_row` does).
pub(crate) fn pair_row<const C: usize>(out: &mut [f32], a: &[u8], b: &[u8], pair: Pair) {
    assert!(a.len() >= 2 * out.len() && b.len() >= 2 * out.len(), "row sizes");
    pair_row_with::<C>(out, pair, |r, t| decode_texel::<C>(&[a, b][r][t * C..][..C]))
}

/// [`pair_row_with`] from two rows of linear premultiplied values.
pub(crate) fn pair_row_linear<const C: usize>(out: &mut [f32], a: &[f32], b: &[f32], pair: Pair) {
    assert!(a.len() >= 2 * out.len() && b.len() >= 2 * out.len(), "row sizes");
    pair_row_with::<C>(out, pair, |r, t| std::array::from_fn(|k| [a, b][r][t * C + k]))
}
