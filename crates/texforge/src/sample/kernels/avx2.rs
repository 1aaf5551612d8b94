//! The AVX2 kernels, reached only through [`Avx2`](super::Avx2): the 2 x 2
//! block as two 256-bit rows (t00 | t10 and t01 | t11, adjacent in storage)
//! weighted in 256-bit lanes, and the anisotropic loop computing eight
//! probes' coordinates, fractions and weights at once, accumulating in a
//! register. The portable kernels' operations, in their order (tested).

use std::arch::x86_64::*;

use super::{Addressed, Avx2, Axis, Block, Levels, Texel, portable};

/// `floor`: `roundss` (SSE4.1, which AVX2 implies), exact like the portable one.
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn floor(x: f32) -> f32 {
    x.floor()
}

/// `floor64`: `roundsd`.
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn floor64(x: f64) -> f64 {
    x.floor()
}

/// `portable::weigh`: the weights in scalar code (the same expressions), the products and sums in lanes.
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn weigh(r0: &[Texel; 2], r1: &[Texel; 2], a: f32, b: f32) -> Texel {
    let w = [(1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b];
    let w01 = _mm256_setr_m128(_mm_set1_ps(w[0]), _mm_set1_ps(w[1]));
    let w23 = _mm256_setr_m128(_mm_set1_ps(w[2]), _mm_set1_ps(w[3]));
    store(weighted(r0, r1, w01, w23))
}

/// ((w0 t00 + w1 t10) + w2 t01) + w3 t11, per channel, for weights `w01` = (w0 x 4 | w1 x 4) and `w23`.
#[target_feature(enable = "avx2")]
#[inline]
fn weighted(r0: &[Texel; 2], r1: &[Texel; 2], w01: __m256, w23: __m256) -> __m128 {
    // SAFETY: each row is 8 contiguous f32.
    let (t0, t1) = unsafe { (_mm256_loadu_ps(r0.as_ptr().cast()), _mm256_loadu_ps(r1.as_ptr().cast())) };
    let p = _mm256_mul_ps(w01, t0);
    let q = _mm256_mul_ps(w23, t1);
    let s = _mm_add_ps(_mm256_castps256_ps128(p), _mm256_extractf128_ps::<1>(p));
    let s = _mm_add_ps(s, _mm256_castps256_ps128(q));
    _mm_add_ps(s, _mm256_extractf128_ps::<1>(q))
}

#[target_feature(enable = "avx2")]
#[inline]
fn store(v: __m128) -> Texel {
    let mut out = [0f32; 4];
    // SAFETY: `out` holds 4 f32.
    unsafe { _mm_storeu_ps(out.as_mut_ptr(), v) };
    out
}

/// Eight probes' texel corners and bilinear weights in one level.
struct Lanes {
    x0: [f32; 8],
    y0: [f32; 8],
    /// (1-a)(1-b), a(1-b), (1-a)b, ab
    w: [[f32; 8]; 4],
}

impl Lanes {
    /// `bilinear`'s coordinate arithmetic for probes at (pu, pv) of `t`'s level.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn new<U: Axis, V: Axis>(t: &Addressed<'_, U, V>, pu: __m256, pv: __m256) -> Lanes {
        let half = _mm256_set1_ps(0.5);
        let x = _mm256_sub_ps(_mm256_mul_ps(pu, _mm256_set1_ps(t.level.w as f32)), half);
        let y = _mm256_sub_ps(_mm256_mul_ps(pv, _mm256_set1_ps(t.level.h as f32)), half);
        // `clamp(-f32::MAX, f32::MAX)` (no NaN here: the same result)
        let (lo, hi) = (_mm256_set1_ps(-f32::MAX), _mm256_set1_ps(f32::MAX));
        let x = _mm256_min_ps(_mm256_max_ps(x, lo), hi);
        let y = _mm256_min_ps(_mm256_max_ps(y, lo), hi);
        let (x0, y0) = (_mm256_floor_ps(x), _mm256_floor_ps(y));
        let (a, b) = (_mm256_sub_ps(x, x0), _mm256_sub_ps(y, y0));
        let one = _mm256_set1_ps(1.0);
        let (ia, ib) = (_mm256_sub_ps(one, a), _mm256_sub_ps(one, b));
        let w = [_mm256_mul_ps(ia, ib), _mm256_mul_ps(a, ib), _mm256_mul_ps(ia, b), _mm256_mul_ps(a, b)];
        let mut lanes = Lanes { x0: [0.0; 8], y0: [0.0; 8], w: [[0.0; 8]; 4] };
        // SAFETY: every array holds 8 f32.
        unsafe {
            _mm256_storeu_ps(lanes.x0.as_mut_ptr(), x0);
            _mm256_storeu_ps(lanes.y0.as_mut_ptr(), y0);
            for (dst, v) in lanes.w.iter_mut().zip(w) {
                _mm256_storeu_ps(dst.as_mut_ptr(), v);
            }
        }
        lanes
    }

    /// Probe `j`'s bilinear value.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn probe<U: Axis, V: Axis>(&self, t: &Addressed<'_, U, V>, j: usize) -> __m128 {
        let w = &self.w;
        let w01 = _mm256_setr_m128(_mm_set1_ps(w[0][j]), _mm_set1_ps(w[1][j]));
        let w23 = _mm256_setr_m128(_mm_set1_ps(w[2][j]), _mm_set1_ps(w[3][j]));
        match t.block(self.x0[j] as i64, self.y0[j] as i64) {
            Block::Inside(r0, r1) => weighted(r0, r1, w01, w23),
            Block::Edge(r0, r1) => weighted(&r0, &r1, w01, w23),
        }
    }
}

/// `portable::line`, eight probes' arithmetic at a time.
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn line<U: Axis, V: Axis>(levels: &Levels<'_, U, V>, (u, v): (f32, f32), axis: [f32; 2], n: usize) -> Texel {
    if n >= 1 << 24 {
        // (probe indices past f32's integers: not worth lanes)
        return portable::line::<U, V, Avx2>(levels, (u, v), axis, n);
    }
    let count = _mm256_set1_ps((n + 1) as f32);
    let (au, av) = (_mm256_set1_ps(axis[0]), _mm256_set1_ps(axis[1]));
    let (uu, vv) = (_mm256_set1_ps(u), _mm256_set1_ps(v));
    let mut sum = _mm_setzero_ps();
    let mut i = 1;
    while i <= n {
        let m = (n + 1 - i).min(8);
        let k = _mm256_add_epi32(_mm256_set1_epi32(i as i32), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
        let off = _mm256_sub_ps(_mm256_div_ps(_mm256_cvtepi32_ps(k), count), _mm256_set1_ps(0.5));
        let pu = _mm256_add_ps(_mm256_mul_ps(off, au), uu);
        let pv = _mm256_add_ps(_mm256_mul_ps(off, av), vv);
        let hi = Lanes::new(&levels.hi, pu, pv);
        match &levels.lo {
            None => {
                for j in 0..m {
                    sum = _mm_add_ps(sum, hi.probe(&levels.hi, j));
                }
            }
            Some((t, delta)) => {
                let lo = Lanes::new(t, pu, pv);
                let (e, d) = (_mm_set1_ps(1.0 - delta), _mm_set1_ps(*delta));
                for j in 0..m {
                    let (a, b) = (hi.probe(&levels.hi, j), lo.probe(t, j));
                    sum = _mm_add_ps(sum, _mm_add_ps(_mm_mul_ps(e, a), _mm_mul_ps(d, b)));
                }
            }
        }
        i += 8;
    }
    store(sum)
}
