//! The AVX2 kernels of the fast path, reached only through
//! [`CpuExtensions`](crate::CpuExtensions) (the dispatch in `mod.rs`).
//!
//! The fused 3x3 row with explicit 256-bit vectors: the same operations in
//! the same order as `portable::row_3x3` and `Finish::block` (IEEE sqrt and
//! division, no FMA), so the same bits; the gain is the xyz interleave done
//! with shuffles instead of scalar stores.

use std::arch::x86_64::*;

use super::{BLOCK, Finish, NormalParams, Pair, portable};
use crate::image::Image;

/// Eight texels' (x, y, z) from three vectors into 24 interleaved floats.
#[inline]
#[target_feature(enable = "avx2")]
fn store_xyz(x: __m256, y: __m256, z: __m256, out: &mut [f32; 24]) {
    let rxy = _mm256_shuffle_ps::<0b10_00_10_00>(x, y); // x0 x2 y0 y2
    let ryz = _mm256_shuffle_ps::<0b11_01_11_01>(y, z); // y1 y3 z1 z3
    let rzx = _mm256_shuffle_ps::<0b11_01_10_00>(z, x); // z0 z2 x1 x3
    let r03 = _mm256_shuffle_ps::<0b10_00_10_00>(rxy, rzx); // x0 y0 z0 x1
    let r14 = _mm256_shuffle_ps::<0b11_01_10_00>(ryz, rxy); // y1 z1 x2 y2
    let r25 = _mm256_shuffle_ps::<0b11_01_11_01>(rzx, ryz); // z2 x3 y3 z3
    let p = out.as_mut_ptr();
    // SAFETY: `out` holds 24 floats; unaligned stores
    unsafe {
        _mm256_storeu_ps(p, _mm256_permute2f128_ps::<0x20>(r03, r14));
        _mm256_storeu_ps(p.add(8), _mm256_permute2f128_ps::<0x30>(r25, r03));
        _mm256_storeu_ps(p.add(16), _mm256_permute2f128_ps::<0x31>(r14, r25));
    }
}

#[inline]
#[target_feature(enable = "avx2")]
fn load(s: &[f32], i: usize) -> __m256 {
    let s: &[f32; 8] = s[i..i + 8].try_into().expect("8 lanes");
    // SAFETY: 8 floats, unaligned load
    unsafe { _mm256_loadu_ps(s.as_ptr()) }
}

/// `portable::row_3x3` for CPUs with AVX2.
#[target_feature(enable = "avx2")]
pub(super) fn row_3x3(rows: &[&[f32]], a0: f32, a1: f32, fin: &Finish, out: &mut [f32]) {
    let w = out.len() / 3;
    let (pm, p0, pp) = (rows[0], rows[1], rows[2]);
    let full = w / BLOCK * BLOCK;
    let (va0, va1) = (_mm256_set1_ps(a0), _mm256_set1_ps(a1));
    let (kx, ky, one, max) =
        (_mm256_set1_ps(fin.kx), _mm256_set1_ps(fin.ky), _mm256_set1_ps(1.0), _mm256_set1_ps(f32::MAX));
    for (bi, out_block) in out[..3 * full].chunks_exact_mut(3 * BLOCK).enumerate() {
        let x0 = bi * BLOCK;
        let m = &pm[x0..x0 + BLOCK + 2];
        let c = &p0[x0..x0 + BLOCK + 2];
        let q = &pp[x0..x0 + BLOCK + 2];
        let mut n = [[_mm256_setzero_ps(); 3]; BLOCK / 8];
        let mut sums = [[_mm256_setzero_ps(); 2]; BLOCK / 8];
        let mut steep = _mm256_setzero_ps();
        for (k, (nk, sk)) in n.iter_mut().zip(sums.iter_mut()).enumerate() {
            let i = 8 * k;
            let (m0, m1, m2) = (load(m, i), load(m, i + 1), load(m, i + 2));
            let (c0, c2) = (load(c, i), load(c, i + 2));
            let (q0, q1, q2) = (load(q, i), load(q, i + 1), load(q, i + 2));
            // a0 (m2 - m0) + a1 (c2 - c0) + a0 (q2 - q0), left to right
            let sx = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(va0, _mm256_sub_ps(m2, m0)), _mm256_mul_ps(va1, _mm256_sub_ps(c2, c0))),
                _mm256_mul_ps(va0, _mm256_sub_ps(q2, q0)),
            );
            let sy = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(va0, _mm256_sub_ps(q0, m0)), _mm256_mul_ps(va1, _mm256_sub_ps(q1, m1))),
                _mm256_mul_ps(va0, _mm256_sub_ps(q2, m2)),
            );
            let a = _mm256_mul_ps(kx, sx);
            let b = _mm256_mul_ps(ky, sy);
            let l2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(a, a), _mm256_mul_ps(b, b)), one);
            let inv = _mm256_div_ps(one, _mm256_sqrt_ps(l2));
            steep = _mm256_or_ps(steep, _mm256_cmp_ps::<_CMP_GT_OQ>(l2, max));
            *nk = [_mm256_mul_ps(a, inv), _mm256_mul_ps(b, inv), inv];
            *sk = [sx, sy];
        }
        let out_block: &mut [f32; 3 * BLOCK] = out_block.try_into().expect("block");
        if _mm256_movemask_ps(steep) != 0 {
            // the rare steep block: the scalar finish decides for all 32 texels, as in the baseline
            let (mut sx, mut sy) = ([0.0f32; BLOCK], [0.0f32; BLOCK]);
            for (k, sk) in sums.iter().enumerate() {
                // SAFETY: 8 floats at 8 k within a 32-float array
                unsafe {
                    _mm256_storeu_ps(sx.as_mut_ptr().add(8 * k), sk[0]);
                    _mm256_storeu_ps(sy.as_mut_ptr().add(8 * k), sk[1]);
                }
            }
            fin.block(&sx, &sy, out_block);
            continue;
        }
        for (nk, dst) in n.iter().zip(out_block.chunks_exact_mut(24)) {
            store_xyz(nk[0], nk[1], nk[2], dst.try_into().expect("8 texels"));
        }
    }
    if full < w {
        // the tail, fewer than BLOCK texels: the portable code on the last texels
        let rows_tail: Vec<&[f32]> = rows.iter().map(|r| &r[full..]).collect();
        portable::row_3x3(&rows_tail, a0, a1, fin, &mut out[3 * full..]);
    }
}

/// `band` compiled for AVX2 (8 lanes instead of SSE2's 4), its 3x3 rows
/// through [`row_3x3`]. No FMA, so every operation rounds as in the baseline build.
#[target_feature(enable = "avx2")]
pub(super) unsafe fn band(height: &Image, p: &NormalParams, pairs: &[Pair], fin: &Finish, y0: usize, out: &mut [f32]) {
    super::band(height, p, pairs, fin, y0, out, true)
}
