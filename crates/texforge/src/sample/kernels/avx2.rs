//! The AVX2 kernels, reached only through [`Avx2`](super::Avx2): the 2 x 2
//! block as two 256-bit rows (t00 | t10 and t01 | t11, adjacent in storage)
//! weighted in 256-bit lanes; the anisotropic loop computing eight
//! probes' coordinates, fractions and weights at once, accumulating in a
//! register; and batches of eight lookups planned in lanes (`Stage`:
//! queries, level of detail, levels, texel offsets and weights), read lane
//! by lane. The portable kernels' operations, in their order (tested).

use std::arch::x86_64::*;

use super::{
    Addressed, AnisoPlans, Avx2, Axis, Block, Iso, IsoLanes, LOG2_C, LOG2_SCALE, Levels, Lod, Texel, iso_prepare,
    portable,
};
use crate::sample::footprint::Chain;
use crate::sample::lookup::Query;
use crate::sample::state::Rho;
use crate::sample::state::{MipMode, Sampler};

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

/// (w0 t00 + w2 t01) + (w1 t10 + w3 t11), per channel, for weights `w01` = (w0 x 4 | w1 x 4) and `w23`.
#[target_feature(enable = "avx2")]
#[inline]
fn weighted(r0: &[Texel; 2], r1: &[Texel; 2], w01: __m256, w23: __m256) -> __m128 {
    // SAFETY: each row is 8 contiguous f32.
    let (t0, t1) = unsafe { (_mm256_loadu_ps(r0.as_ptr().cast()), _mm256_loadu_ps(r1.as_ptr().cast())) };
    rows(t0, t1, w01, w23)
}

/// `weighted` of rows loaded: t0 = t00 | t10, t1 = t01 | t11; the two rows
/// added (columns w0 t00 + w2 t01 | w1 t10 + w3 t11), then the columns.
#[target_feature(enable = "avx2")]
#[inline]
fn rows(t0: __m256, t1: __m256, w01: __m256, w23: __m256) -> __m128 {
    let s = _mm256_add_ps(_mm256_mul_ps(w01, t0), _mm256_mul_ps(w23, t1));
    _mm_add_ps(_mm256_castps256_ps128(s), _mm256_extractf128_ps::<1>(s))
}

/// Lane j's weights `w` = (w0, w1, w2, w3) as (w0 x 4 | w1 x 4) and (w2 x 4 | w3 x 4).
#[target_feature(enable = "avx2")]
#[inline]
fn spread(w: &[f32; 4]) -> (__m256, __m256) {
    // SAFETY: `w` is 4 f32.
    let w = unsafe { _mm_loadu_ps(w.as_ptr()) };
    let w = _mm256_setr_m128(w, w);
    (
        _mm256_permutevar_ps(w, _mm256_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1)),
        _mm256_permutevar_ps(w, _mm256_setr_epi32(2, 2, 2, 2, 3, 3, 3, 3)),
    )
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
        let (x0, y0, w) = corner(pu, pv, _mm256_set1_ps(t.level.w as f32), _mm256_set1_ps(t.level.h as f32));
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
        if taps::<U, V>() {
            // the probes' taps (unless a wrapped index reaches 2^23: then `Lanes`)
            let size =
                |l: &Addressed<'_, U, V>| (_mm256_set1_epi32(l.level.w as i32), _mm256_set1_epi32(l.level.h as i32));
            let fine = size(&levels.hi);
            let mut taps_hi = Taps::default();
            let mut ok = taps_hi.sized::<U, V, true>(pu, pv, fine.0, fine.1);
            let mut taps_lo = Taps::default();
            if let Some((t, _)) = &levels.lo {
                let coarse = size(t);
                ok &= taps_lo.sized::<U, V, true>(pu, pv, coarse.0, coarse.1);
            }
            if ok {
                let t_hi = levels.hi.level.texels.as_ptr().cast::<f32>();
                match &levels.lo {
                    None => {
                        for j in 0..m {
                            sum = _mm_add_ps(sum, taps_hi.probe_at(t_hi, j));
                        }
                    }
                    Some((t, delta)) => {
                        let t_lo = t.level.texels.as_ptr().cast::<f32>();
                        let (e, d) = (_mm_set1_ps(1.0 - delta), _mm_set1_ps(*delta));
                        for j in 0..m {
                            let (a, b) = (taps_hi.probe_at(t_hi, j), taps_lo.probe_at(t_lo, j));
                            sum = _mm_add_ps(sum, _mm_add_ps(_mm_mul_ps(e, a), _mm_mul_ps(d, b)));
                        }
                    }
                }
                i += 8;
                continue;
            }
        }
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

/// `super::log2` in eight lanes, for lanes `>= 0` and not NaN.
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn log2(x: __m256) -> __m256 {
    let ps = _mm256_set1_ps;
    let zero = _mm256_cmp_ps::<_CMP_EQ_OQ>(x, _mm256_setzero_ps());
    let inf = _mm256_cmp_ps::<_CMP_EQ_OQ>(x, ps(f32::INFINITY));
    let sub = _mm256_cmp_ps::<_CMP_LT_OQ>(x, ps(f32::MIN_POSITIVE));
    let x = _mm256_blendv_ps(x, _mm256_mul_ps(x, ps(8_388_608.0)), sub);
    let e0 = _mm256_and_si256(_mm256_castps_si256(sub), _mm256_set1_epi32(-23));
    let bits = _mm256_castps_si256(x);
    let e = _mm256_add_epi32(_mm256_sub_epi32(_mm256_srli_epi32::<23>(bits), _mm256_set1_epi32(127)), e0);
    let m = _mm256_castsi256_ps(_mm256_or_si256(
        _mm256_and_si256(bits, _mm256_set1_epi32(0x007f_ffff)),
        _mm256_set1_epi32(0x3f80_0000),
    ));
    let big = _mm256_cmp_ps::<_CMP_GT_OQ>(m, ps(std::f32::consts::SQRT_2));
    let m = _mm256_blendv_ps(m, _mm256_mul_ps(m, ps(0.5)), big);
    // a lane of all ones is -1: e + 1 where m was halved
    let e = _mm256_sub_epi32(e, _mm256_castps_si256(big));
    let f = _mm256_sub_ps(m, ps(1.0));
    let s = _mm256_div_ps(f, _mm256_add_ps(ps(2.0), f));
    let z = _mm256_mul_ps(s, s);
    let mut p = _mm256_add_ps(_mm256_mul_ps(z, ps(LOG2_C[4])), ps(LOG2_C[3]));
    p = _mm256_add_ps(_mm256_mul_ps(p, z), ps(LOG2_C[2]));
    p = _mm256_add_ps(_mm256_mul_ps(p, z), ps(LOG2_C[1]));
    p = _mm256_add_ps(_mm256_mul_ps(p, z), ps(LOG2_C[0]));
    p = _mm256_add_ps(_mm256_mul_ps(p, z), ps(1.0));
    let r = _mm256_add_ps(_mm256_cvtepi32_ps(e), _mm256_mul_ps(_mm256_mul_ps(s, p), ps(LOG2_SCALE)));
    let r = _mm256_blendv_ps(r, ps(f32::NEG_INFINITY), zero);
    _mm256_blendv_ps(r, ps(f32::INFINITY), inf)
}

/// `f32::clamp(x, lo, hi)` in lanes (`x` not NaN, lo <= hi): the bounds where x is strictly beyond them.
#[target_feature(enable = "avx2")]
#[inline]
fn clamp(x: __m256, lo: __m256, hi: __m256) -> __m256 {
    let x = _mm256_blendv_ps(x, lo, _mm256_cmp_ps::<_CMP_LT_OQ>(x, lo));
    _mm256_blendv_ps(x, hi, _mm256_cmp_ps::<_CMP_GT_OQ>(x, hi))
}

/// `super::log2` of eight values (for tests).
#[cfg(test)]
#[target_feature(enable = "avx2")]
pub(super) fn log2_lanes(x: [f32; 8]) -> [f32; 8] {
    let mut out = [0f32; 8];
    // SAFETY: both arrays hold 8 f32.
    unsafe { _mm256_storeu_ps(out.as_mut_ptr(), log2(_mm256_loadu_ps(x.as_ptr()))) };
    out
}

/// `super::iso_lambda` in lanes.
#[target_feature(enable = "avx2")]
#[inline]
fn iso_lambda(lod: &Lod, d: [__m256; 4]) -> __m256 {
    let base = match lod.rho {
        Rho::Exact => {
            let sq = |a: __m256, b: __m256| _mm256_add_ps(_mm256_mul_ps(a, a), _mm256_mul_ps(b, b));
            _mm256_mul_ps(_mm256_set1_ps(0.5), log2(_mm256_max_ps(sq(d[0], d[1]), sq(d[2], d[3]))))
        }
        Rho::MaxAxis => {
            let abs = |a: __m256| _mm256_andnot_ps(_mm256_set1_ps(-0.0), a);
            let m = _mm256_max_ps(_mm256_max_ps(abs(d[0]), abs(d[1])), _mm256_max_ps(abs(d[2]), abs(d[3])));
            log2(m)
        }
    };
    let x = _mm256_add_ps(base, _mm256_set1_ps(lod.bias));
    clamp(x, _mm256_set1_ps(lod.min), _mm256_set1_ps(lod.max))
}

/// `super::bilinear`'s coordinate arithmetic in lanes, for levels `w x h`
/// texels by lane: the block's corner (x0, y0) and the weights (1-a)(1-b),
/// a(1-b), (1-a)b, ab.
#[target_feature(enable = "avx2")]
#[inline]
fn corner(u: __m256, v: __m256, w: __m256, h: __m256) -> (__m256, __m256, [__m256; 4]) {
    let half = _mm256_set1_ps(0.5);
    let x = _mm256_sub_ps(_mm256_mul_ps(u, w), half);
    let y = _mm256_sub_ps(_mm256_mul_ps(v, h), half);
    // `clamp(-f32::MAX, f32::MAX)` (no NaN here: the same result)
    let (lo, hi) = (_mm256_set1_ps(-f32::MAX), _mm256_set1_ps(f32::MAX));
    let x = _mm256_min_ps(_mm256_max_ps(x, lo), hi);
    let y = _mm256_min_ps(_mm256_max_ps(y, lo), hi);
    let (x0, y0) = (_mm256_floor_ps(x), _mm256_floor_ps(y));
    let (a, b) = (_mm256_sub_ps(x, x0), _mm256_sub_ps(y, y0));
    let one = _mm256_set1_ps(1.0);
    let (ia, ib) = (_mm256_sub_ps(one, a), _mm256_sub_ps(one, b));
    (x0, y0, [_mm256_mul_ps(ia, ib), _mm256_mul_ps(a, ib), _mm256_mul_ps(ia, b), _mm256_mul_ps(a, b)])
}

/// A corner as an index, its float held in [-2, 2^30] first (the same texels under every
/// address mode: beyond, clamp and border read the same; a NaN, of a refused lane, gives -2).
#[target_feature(enable = "avx2")]
#[inline]
fn block_index(c: __m256) -> __m256i {
    _mm256_cvttps_epi32(_mm256_min_ps(_mm256_max_ps(c, _mm256_set1_ps(-2.0)), _mm256_set1_ps(1_073_741_824.0)))
}

/// Each lane's `level`'s size in a chain whose level 0 is `w0 x h0`: max(1, n >> level).
#[target_feature(enable = "avx2")]
#[inline]
fn level_sizes(level: __m256i, (w0, h0): (u32, u32)) -> (__m256i, __m256i) {
    let size = |n: u32| _mm256_max_epi32(_mm256_srlv_epi32(_mm256_set1_epi32(n as i32), level), _mm256_set1_epi32(1));
    (size(w0), size(h0))
}

/// Eight lookups' bilinear blocks in one level per lane: where the block
/// lies inside its level, its rows' offsets; each lane's four weights together.
struct Corners {
    /// The block's corner, its float clamped to [-2, 2^30] (the same texels
    /// under every address mode: beyond, clamp and border read the same, and
    /// wrap's and mirror's reduced coordinates never get there).
    x0: [i32; 8],
    y0: [i32; 8],
    /// Texel offsets of the block's two rows, where `inside` has the lane's bit.
    row0: [i32; 8],
    row1: [i32; 8],
    inside: u32,
    /// Lane j's (1-a)(1-b), a(1-b), (1-a)b, ab.
    w: [[f32; 4]; 8],
}

impl Default for Corners {
    fn default() -> Corners {
        Corners { x0: [0; 8], y0: [0; 8], row0: [0; 8], row1: [0; 8], inside: 0, w: [[0.0; 4]; 8] }
    }
}

impl Corners {
    /// Lane j's bilinear value where its block lies inside its level `l`, whose texels start at `bases[l]`.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn inside_probe(&self, bases: &[*const f32; 32], l: i32, j: usize) -> __m128 {
        let (w01, w23) = spread(&self.w[j]);
        let t = bases[(l & 31) as usize];
        // SAFETY: inside, 0 <= x0 < w - 1 and 0 <= y0 < h - 1 of level l (`Corners::set`, whose
        // sizes are the level's: `Iso::levels`), so both rows' two texels lie in its w * h; the
        // offsets are below 2^31 (`Iso::levels`); a level index past the chain (none is) would
        // read level 0, larger than every other (`iso_batch`).
        let (r0, r1) = unsafe {
            (_mm256_loadu_ps(t.add(4 * self.row0[j] as usize)), _mm256_loadu_ps(t.add(4 * self.row1[j] as usize)))
        };
        rows(r0, r1, w01, w23)
    }

    /// `super::bilinear`'s arithmetic at (u, v) in each lane's `level` of a
    /// chain whose level 0 is `w0 x h0`, into `self`.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn set(&mut self, u: __m256, v: __m256, level: __m256i, (w0, h0): (u32, u32)) {
        let one = _mm256_set1_epi32(1);
        let (wl, hl) = level_sizes(level, (w0, h0));
        let (x0, y0, w) = corner(u, v, _mm256_cvtepi32_ps(wl), _mm256_cvtepi32_ps(hl));
        let (xi, yi) = (block_index(x0), block_index(y0));
        let minus = _mm256_set1_epi32(-1);
        let inside = _mm256_and_si256(
            _mm256_and_si256(_mm256_cmpgt_epi32(xi, minus), _mm256_cmpgt_epi32(_mm256_sub_epi32(wl, one), xi)),
            _mm256_and_si256(_mm256_cmpgt_epi32(yi, minus), _mm256_cmpgt_epi32(_mm256_sub_epi32(hl, one), yi)),
        );
        let row0 = _mm256_add_epi32(_mm256_mullo_epi32(yi, wl), xi);
        let row1 = _mm256_add_epi32(row0, wl);
        // the weights by lane: (w0, w1, w2, w3) of lanes j and j + 4 in by_lane[j]
        let (t0, t1) = (_mm256_unpacklo_ps(w[0], w[1]), _mm256_unpackhi_ps(w[0], w[1]));
        let (t2, t3) = (_mm256_unpacklo_ps(w[2], w[3]), _mm256_unpackhi_ps(w[2], w[3]));
        let by_lane = [
            _mm256_shuffle_ps::<0x44>(t0, t2),
            _mm256_shuffle_ps::<0xEE>(t0, t2),
            _mm256_shuffle_ps::<0x44>(t1, t3),
            _mm256_shuffle_ps::<0xEE>(t1, t3),
        ];
        self.inside = _mm256_movemask_ps(_mm256_castsi256_ps(inside)) as u32;
        // SAFETY: every array holds 8 lanes.
        unsafe {
            _mm256_storeu_si256(self.x0.as_mut_ptr().cast(), xi);
            _mm256_storeu_si256(self.y0.as_mut_ptr().cast(), yi);
            _mm256_storeu_si256(self.row0.as_mut_ptr().cast(), row0);
            _mm256_storeu_si256(self.row1.as_mut_ptr().cast(), row1);
            for (j, v) in by_lane.into_iter().enumerate() {
                _mm_storeu_ps(self.w[j].as_mut_ptr(), _mm256_castps256_ps128(v));
                _mm_storeu_ps(self.w[j + 4].as_mut_ptr(), _mm256_extractf128_ps::<1>(v));
            }
        }
    }
}

/// Eight queries, wrap x wrap, all finite: the portable `iso_prepare` in
/// lanes (the derivatives only where `D`, else zeros); `None` when one is
/// not finite (then `iso_prepare` refuses it).
#[target_feature(enable = "avx2")]
#[inline]
fn prepare_wrap<const D: bool>(queries: &[Query; 8], scale: [f32; 2]) -> Option<(__m256, __m256, [__m256; 4])> {
    let q = queries.as_ptr().cast::<f64>();
    // SAFETY: a `Query` is 32 bytes (`repr(C)`): uv (2 f64), then 4 f32 of derivatives.
    let uv = |k: usize| unsafe { _mm_loadu_pd(q.add(4 * k)) };
    // SAFETY: as above.
    let dd = |k: usize| unsafe { _mm_loadu_ps(q.add(4 * k + 2).cast::<f32>()) };
    let pair_uv = |k: usize| _mm256_setr_m128d(uv(k), uv(k + 1));
    let pair_d = |k: usize| _mm256_setr_m128(dd(k), dd(k + 1));
    let (p01, p23, p45, p67) = (pair_uv(0), pair_uv(2), pair_uv(4), pair_uv(6));
    let (d01, d23, d45, d67) = (pair_d(0), pair_d(2), pair_d(4), pair_d(6));
    // finite: x * 0 is 0, else NaN
    let z64 = _mm256_setzero_pd();
    let n64 = _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(p01, z64), _mm256_mul_pd(p23, z64)),
        _mm256_add_pd(_mm256_mul_pd(p45, z64), _mm256_mul_pd(p67, z64)),
    );
    let z32 = _mm256_setzero_ps();
    let n32 = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(d01, z32), _mm256_mul_ps(d23, z32)),
        _mm256_add_ps(_mm256_mul_ps(d45, z32), _mm256_mul_ps(d67, z32)),
    );
    let bad = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_UNORD_Q>(n64, n64))
        | _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_UNORD_Q>(n32, n32));
    if bad != 0 {
        return None;
    }
    // wrap: t - floor t, in f64, then f32; [u0 v0 u1 v1] pairs, then u and v apart
    let wrap = |t: __m256d| {
        _mm256_cvtpd_ps(_mm256_sub_pd(t, _mm256_round_pd::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(t)))
    };
    let a = _mm256_setr_m128(wrap(p01), wrap(p23));
    let b = _mm256_setr_m128(wrap(p45), wrap(p67));
    // [u0 u1 u4 u5 | u2 u3 u6 u7], in order by 64-bit pairs
    let order = |x: __m256| _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(x)));
    let u = order(_mm256_shuffle_ps::<0x88>(a, b));
    let v = order(_mm256_shuffle_ps::<0xDD>(a, b));
    if !D {
        return Some((u, v, [_mm256_setzero_ps(); 4]));
    }
    // derivatives: two queries' [dx0 dx1 dy0 dy1] per vector, transposed to lanes
    let (t0, t1) = (_mm256_unpacklo_ps(d01, d23), _mm256_unpackhi_ps(d01, d23));
    let (t2, t3) = (_mm256_unpacklo_ps(d45, d67), _mm256_unpackhi_ps(d45, d67));
    // lanes come out in the order 0 2 4 6 1 3 5 7
    let fix = |x: __m256| _mm256_permutevar8x32_ps(x, _mm256_setr_epi32(0, 4, 1, 5, 2, 6, 3, 7));
    let (sw, sh) = (_mm256_set1_ps(scale[0]), _mm256_set1_ps(scale[1]));
    let d = [
        _mm256_mul_ps(fix(_mm256_shuffle_ps::<0x44>(t0, t2)), sw),
        _mm256_mul_ps(fix(_mm256_shuffle_ps::<0xEE>(t0, t2)), sh),
        _mm256_mul_ps(fix(_mm256_shuffle_ps::<0x44>(t1, t3)), sw),
        _mm256_mul_ps(fix(_mm256_shuffle_ps::<0xEE>(t1, t3)), sh),
    ];
    Some((u, v, d))
}

/// Eight lookups' bilinear taps in one level per lane, for axes that wrap
/// or clamp (both of them, or `Corners`): the four texels' offsets in the
/// level, mapped in lanes (every tap inside the level, no border), and the weights.
#[derive(Default)]
struct Taps {
    /// Offsets of t00, t10, t01, t11 by lane, in f32 (4 per texel: below 2^31, `Iso::levels`).
    o: [[i32; 8]; 4],
    /// (1-a)(1-b), a(1-b), (1-a)b, ab by lane.
    w: [[f32; 8]; 4],
}

impl Taps {
    /// `super::bilinear`'s arithmetic at (u, v) in each lane's `level` of a
    /// chain whose level 0 is `w0 x h0`, the indices mapped as `WrapAxis` /
    /// `ClampAxis` map them (`U` and `V` are one or the other).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn set<U: Axis, V: Axis>(&mut self, u: __m256, v: __m256, level: __m256i, (w0, h0): (u32, u32)) {
        let (wl, hl) = level_sizes(level, (w0, h0));
        // (reduced coordinates: a wrapped index is at most one period out)
        let within = self.sized::<U, V, false>(u, v, wl, hl);
        debug_assert!(within, "reduced coordinates");
    }

    /// [`Taps::set`] in levels of `wl x hl` texels by lane. Wrapped indices
    /// one period out at most (`ANY` false: `Taps::set`'s reduced
    /// coordinates), or any number below 2^23 (`ANY`); whether every lane's
    /// were (else the offsets are not its texels, though inside the level: unused).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn sized<U: Axis, V: Axis, const ANY: bool>(&mut self, u: __m256, v: __m256, wl: __m256i, hl: __m256i) -> bool {
        let one = _mm256_set1_epi32(1);
        let (x0, y0, w) = corner(u, v, _mm256_cvtepi32_ps(wl), _mm256_cvtepi32_ps(hl));
        // an index and the next on an axis of n texels: wrap takes a reduced coordinate's -1 to
        // n - 1 and n to 0 (`WrapAxis::map` one period out); clamp holds [0, n - 1]; either
        // way held in [0, n - 1], so that every tap lies in the level whatever the coordinate
        let pair = |i: __m256i, n: __m256i, wrap: bool| {
            let last = _mm256_sub_epi32(n, one);
            let j = _mm256_add_epi32(i, one);
            let (i, j) = if wrap {
                let i = _mm256_add_epi32(i, _mm256_and_si256(_mm256_cmpgt_epi32(_mm256_setzero_si256(), i), n));
                (i, _mm256_sub_epi32(j, _mm256_and_si256(_mm256_cmpgt_epi32(j, last), n)))
            } else {
                (i, j)
            };
            let hold = |k: __m256i| _mm256_min_epi32(_mm256_max_epi32(k, _mm256_setzero_si256()), last);
            (hold(i), hold(j))
        };
        debug_assert!(U::WRAP || U::CLAMP, "Taps is for wrap and clamp axes");
        let (mut xi, mut yi) = (block_index(x0), block_index(y0));
        let mut ok = _mm256_set1_epi32(-1);
        if ANY {
            // any number of periods out (`ANY`): i - n floor(i / n), exact in f32 for |i|, n
            // below 2^23 (else not ok), one step up or down where the quotient rounded
            let limit = _mm256_set1_ps(8_388_608.0);
            let modulo = |i: __m256, n: __m256i, ok: &mut __m256i| {
                let small = _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_andnot_ps(_mm256_set1_ps(-0.0), i), limit),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_cvtepi32_ps(n), limit),
                );
                *ok = _mm256_and_si256(*ok, _mm256_castps_si256(small));
                let nf = _mm256_cvtepi32_ps(n);
                let r = _mm256_sub_ps(i, _mm256_mul_ps(nf, _mm256_floor_ps(_mm256_div_ps(i, nf))));
                let r = _mm256_blendv_ps(r, _mm256_add_ps(r, nf), _mm256_cmp_ps::<_CMP_LT_OQ>(r, _mm256_setzero_ps()));
                let r = _mm256_blendv_ps(r, _mm256_sub_ps(r, nf), _mm256_cmp_ps::<_CMP_GE_OQ>(r, nf));
                _mm256_cvttps_epi32(r)
            };
            if U::WRAP {
                xi = modulo(x0, wl, &mut ok);
            }
            if V::WRAP {
                yi = modulo(y0, hl, &mut ok);
            }
        } else {
            // wrap's one period out: -1 <= i <= n - 1
            let within = |i: __m256i, n: __m256i| {
                _mm256_and_si256(_mm256_cmpgt_epi32(i, _mm256_set1_epi32(-2)), _mm256_cmpgt_epi32(n, i))
            };
            if U::WRAP {
                ok = _mm256_and_si256(ok, within(xi, wl));
            }
            if V::WRAP {
                ok = _mm256_and_si256(ok, within(yi, hl));
            }
        }
        let (xa, xb) = pair(xi, wl, U::WRAP);
        let (ya, yb) = pair(yi, hl, V::WRAP);
        let (r0, r1) = (_mm256_mullo_epi32(ya, wl), _mm256_mullo_epi32(yb, wl));
        let f32s = |t: __m256i| _mm256_slli_epi32::<2>(t);
        let o = [
            f32s(_mm256_add_epi32(r0, xa)),
            f32s(_mm256_add_epi32(r0, xb)),
            f32s(_mm256_add_epi32(r1, xa)),
            f32s(_mm256_add_epi32(r1, xb)),
        ];
        // SAFETY: every array holds 8 lanes.
        unsafe {
            for k in 0..4 {
                _mm256_storeu_si256(self.o[k].as_mut_ptr().cast(), o[k]);
                _mm256_storeu_ps(self.w[k].as_mut_ptr(), w[k]);
            }
        }
        _mm256_movemask_ps(_mm256_castsi256_ps(ok)) == 0xff
    }

    /// Lane j's bilinear value in level `l`, whose texels start at `bases[l]`:
    /// (w0 t00 + w2 t01) + (w1 t10 + w3 t11), as `portable::weigh`.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn probe(&self, bases: &[*const f32; 32], l: i32, j: usize) -> __m128 {
        self.probe_at(bases[(l & 31) as usize], j)
    }

    /// Lane j's bilinear value in the level whose texels start at `t` (the level `Taps` was made for).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn probe_at(&self, t: *const f32, j: usize) -> __m128 {
        // SAFETY: every offset is 4 (y w + x) with x, y held in the level (`Taps::set`, whose sizes
        // are the level's: `Iso::levels`), below 2^31 f32 (`Iso::levels`); a level index past the
        // chain (none is) would read level 0, larger than every other (`iso_batch`).
        let tap = |k: usize| unsafe { _mm_loadu_ps(t.add(self.o[k][j] as usize)) };
        let w = |k: usize| _mm_broadcast_ss(&self.w[k][j]);
        let a = _mm_add_ps(_mm_mul_ps(w(0), tap(0)), _mm_mul_ps(w(2), tap(2)));
        let b = _mm_add_ps(_mm_mul_ps(w(1), tap(1)), _mm_mul_ps(w(3), tap(3)));
        _mm_add_ps(a, b)
    }
}

/// Whether both axes wrap or clamp, so that [`Taps`] read every texel.
const fn taps<U: Axis, V: Axis>() -> bool {
    (U::WRAP || U::CLAMP) && (V::WRAP || V::CLAMP)
}

/// One chunk of eight lookups worked out up to the texel reads, a stage at a time.
#[derive(Default)]
struct Stage {
    /// The chunk's queries as lanes.
    query: IsoLanes,
    fine: Corners,
    coarse: Corners,
    /// In place of the corners where both axes wrap or clamp.
    fine_taps: Taps,
    coarse_taps: Taps,
    /// Each lane's finer and coarser level and the coarser's weight.
    hi: [i32; 8],
    lo: [i32; 8],
    delta: [f32; 8],
    /// 1 - delta.
    keep: [f32; 8],
    blends: u32,
    refused: u32,
}

impl Stage {
    /// `qs` (at most 8) prepared: (u, v) reduced and the derivatives in texels, into `self`.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn prepare<U: Axis, V: Axis>(&mut self, p: &Iso<'_, U, V>, qs: &[Query]) {
        let wide = match <&[Query; 8]>::try_from(qs) {
            // (no level of detail: no derivatives to transpose)
            Ok(qs) if U::WRAP && V::WRAP && p.lod.is_some() => prepare_wrap::<true>(qs, p.scale),
            Ok(qs) if U::WRAP && V::WRAP => prepare_wrap::<false>(qs, p.scale),
            _ => None,
        };
        let st = |dst: &mut [f32; 8], v: __m256| {
            // SAFETY: `dst` holds 8 f32.
            unsafe { _mm256_storeu_ps(dst.as_mut_ptr(), v) }
        };
        match wide {
            Some((u, v, d)) => {
                self.refused = 0;
                st(&mut self.query.u, u);
                st(&mut self.query.v, v);
                for (dst, d) in self.query.d.iter_mut().zip(d) {
                    st(dst, d);
                }
            }
            None => {
                self.refused = iso_prepare::<U, V, Avx2>(p, qs, &mut self.query);
            }
        }
    }

    /// The level of detail and the levels of the prepared lanes.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn levels<U: Axis, V: Axis>(&mut self, p: &Iso<'_, U, V>) {
        // SAFETY: every array holds 8 f32.
        let ld = |a: &[f32; 8]| unsafe { _mm256_loadu_ps(a.as_ptr()) };
        let q = &self.query;
        let zero = _mm256_setzero_si256();
        let (hi, lo, delta) = match &p.lod {
            None => (zero, zero, _mm256_setzero_ps()),
            Some(lod) => {
                let mip = if lod.linear { MipMode::Linear } else { MipMode::Nearest };
                let d = [ld(&q.d[0]), ld(&q.d[1]), ld(&q.d[2]), ld(&q.d[3])];
                select(mip, iso_lambda(lod, d), p.levels.len())
            }
        };
        // lanes that blend: delta != 0 and hi != lo
        let same = _mm256_castsi256_ps(_mm256_cmpeq_epi32(hi, lo));
        let still = _mm256_cmp_ps::<_CMP_EQ_OQ>(delta, _mm256_setzero_ps());
        self.blends = !(_mm256_movemask_ps(_mm256_or_ps(same, still)) as u32) & 0xff;
        // SAFETY: every array holds 8 lanes.
        unsafe {
            _mm256_storeu_si256(self.hi.as_mut_ptr().cast(), hi);
            _mm256_storeu_si256(self.lo.as_mut_ptr().cast(), lo);
            _mm256_storeu_ps(self.delta.as_mut_ptr(), delta);
            _mm256_storeu_ps(self.keep.as_mut_ptr(), _mm256_sub_ps(_mm256_set1_ps(1.0), delta));
        }
    }

    /// The blocks' corners (or taps) and weights in the lanes' levels.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn corners<U: Axis, V: Axis>(&mut self, p: &Iso<'_, U, V>) {
        // SAFETY: every array holds 8 lanes.
        let ld = |a: &[f32; 8]| unsafe { _mm256_loadu_ps(a.as_ptr()) };
        let ldi = |a: &[i32; 8]| unsafe { _mm256_loadu_si256(a.as_ptr().cast()) };
        let (u, v) = (ld(&self.query.u), ld(&self.query.v));
        let (hi, lo) = (ldi(&self.hi), ldi(&self.lo));
        let base = (p.levels[0].w, p.levels[0].h);
        if taps::<U, V>() {
            self.fine_taps.set::<U, V>(u, v, hi, base);
            if self.blends != 0 {
                self.coarse_taps.set::<U, V>(u, v, lo, base);
            }
        } else {
            self.fine.set(u, v, hi, base);
            if self.blends != 0 {
                self.coarse.set(u, v, lo, base);
            }
        }
    }

    /// The texel reads: lane j's lookup into `os[j]`.
    #[target_feature(enable = "avx2")]
    #[inline]
    fn read<U: Axis, V: Axis>(&self, p: &Iso<'_, U, V>, bases: &[*const f32; 32], os: &mut [Texel]) {
        if taps::<U, V>() {
            for (j, o) in os.iter_mut().enumerate() {
                let a = self.fine_taps.probe(bases, self.hi[j], j);
                let r = if self.blends & (1 << j) != 0 {
                    let b = self.coarse_taps.probe(bases, self.lo[j], j);
                    let (keep, t) = (_mm_broadcast_ss(&self.keep[j]), _mm_broadcast_ss(&self.delta[j]));
                    _mm_add_ps(_mm_mul_ps(keep, a), _mm_mul_ps(t, b))
                } else {
                    a
                };
                // SAFETY: `o` is 4 f32.
                unsafe { _mm_storeu_ps(o.as_mut_ptr(), r) };
            }
            if self.refused != 0 {
                for (j, o) in os.iter_mut().enumerate() {
                    if self.refused & (1 << j) != 0 {
                        *o = *p.border;
                    }
                }
            }
            return;
        }
        if let Ok(os) = <&mut [Texel; 8]>::try_from(&mut *os)
            && self.refused == 0
            && self.fine.inside == 0xff
        {
            // every block inside its level: no branch per lane
            if self.blends == 0 {
                for (j, o) in os.iter_mut().enumerate() {
                    let a = self.fine.inside_probe(bases, self.hi[j], j);
                    // SAFETY: `o` is 4 f32.
                    unsafe { _mm_storeu_ps(o.as_mut_ptr(), a) };
                }
                return;
            }
            if self.blends == 0xff && self.coarse.inside == 0xff {
                for (j, o) in os.iter_mut().enumerate() {
                    let a = self.fine.inside_probe(bases, self.hi[j], j);
                    let b = self.coarse.inside_probe(bases, self.lo[j], j);
                    let t = self.delta[j];
                    let r = _mm_add_ps(_mm_mul_ps(_mm_set1_ps(1.0 - t), a), _mm_mul_ps(_mm_set1_ps(t), b));
                    // SAFETY: `o` is 4 f32.
                    unsafe { _mm_storeu_ps(o.as_mut_ptr(), r) };
                }
                return;
            }
        }
        // lane j's bilinear value in level l (written here: a function would not inline into this one)
        macro_rules! probe {
            ($c:expr, $l:expr, $j:expr) => {{
                let (c, j, l): (&Corners, usize, usize) = (&$c, $j, $l);
                let (w01, w23) = spread(&c.w[j]);
                let level = &p.levels[l];
                if c.inside & (1 << j) != 0 {
                    let t = level.texels.as_ptr().cast::<f32>();
                    // SAFETY: inside, 0 <= x0 < w - 1 and 0 <= y0 < h - 1 of this level (`Corners::set`,
                    // whose sizes are the level's: `Iso::levels`), so both rows' two texels lie in its
                    // w * h; the offsets are below 2^31 (`Iso::levels`).
                    let (r0, r1) = unsafe {
                        (_mm256_loadu_ps(t.add(4 * c.row0[j] as usize)), _mm256_loadu_ps(t.add(4 * c.row1[j] as usize)))
                    };
                    rows(r0, r1, w01, w23)
                } else {
                    let t = Addressed { level: *level, u: p.u, v: p.v, border: p.border };
                    match t.block(i64::from(c.x0[j]), i64::from(c.y0[j])) {
                        Block::Inside(r0, r1) => weighted(r0, r1, w01, w23),
                        Block::Edge(r0, r1) => weighted(&r0, &r1, w01, w23),
                    }
                }
            }};
        }
        for (j, o) in os.iter_mut().enumerate() {
            let a = probe!(self.fine, self.hi[j] as usize, j);
            let r = if self.blends & (1 << j) != 0 {
                let b = probe!(self.coarse, self.lo[j] as usize, j);
                let t = self.delta[j];
                _mm_add_ps(_mm_mul_ps(_mm_set1_ps(1.0 - t), a), _mm_mul_ps(_mm_set1_ps(t), b))
            } else {
                a
            };
            let r = if self.refused & (1 << j) != 0 {
                // SAFETY: a texel is 4 f32.
                unsafe { _mm_loadu_ps(p.border.as_ptr()) }
            } else {
                r
            };
            // SAFETY: `o` is 4 f32.
            unsafe { _mm_storeu_ps(o.as_mut_ptr(), r) };
        }
    }
}

/// Chunks of eight worked out before their texels are read ([`iso_batch`]).
const STAGES: usize = 8;

/// The portable `iso_batch` (`super::iso_lane` of every lane), eight queries
/// at a time: [`STAGES`] chunks prepared, then their levels, then their
/// taps, then their texels read (docs/sampling.md, "Batches"). One loop a
/// stage lets the core overlap the chunks' long level-of-detail chains;
/// one chunk taken through every stage in turn waited for each (a trilinear
/// lookup 10.0 ns against 8.8 on this 2-vCPU Zen 4 VM).
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn iso_batch<U: Axis, V: Axis>(p: &Iso<'_, U, V>, queries: &[Query], out: &mut [Texel]) -> u64 {
    let mut stages: [Stage; STAGES] = std::array::from_fn(|_| Stage::default());
    // each level's texels (level 0's past the chain, which holds at most 32 levels: `Iso::levels`)
    let level0 = p.levels[0].texels.as_ptr().cast::<f32>();
    let bases: [*const f32; 32] =
        std::array::from_fn(|l| p.levels.get(l).map_or(level0, |v| v.texels.as_ptr().cast::<f32>()));
    let mut refused = 0;
    for (qs, os) in queries.chunks(8 * STAGES).zip(out.chunks_mut(8 * STAGES)) {
        for (stage, qs) in stages.iter_mut().zip(qs.chunks(8)) {
            stage.prepare(p, qs);
            refused += u64::from(stage.refused.count_ones());
        }
        for stage in stages.iter_mut().take(qs.len().div_ceil(8)) {
            stage.levels(p);
        }
        for stage in stages.iter_mut().take(qs.len().div_ceil(8)) {
            stage.corners(p);
        }
        for (stage, os) in stages.iter().zip(os.chunks_mut(8)) {
            stage.read(p, &bases, os);
        }
    }
    refused
}

/// The portable `nearest_batch`: eight queries prepared at a time (in lanes
/// where both axes wrap), and where both axes wrap or clamp the texel
/// indices in lanes, one load a lookup.
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn nearest_batch<U: Axis, V: Axis>(p: &Iso<'_, U, V>, queries: &[Query], out: &mut [Texel]) -> u64 {
    let mut lanes = IsoLanes::default();
    let level = p.levels[0];
    let texels = level.texels.as_ptr().cast::<f32>();
    let (w, h) = (_mm256_set1_epi32(level.w as i32), _mm256_set1_epi32(level.h as i32));
    // (the sizes as f32 are exact: below 2^24, `Iso::levels`)
    let (wf, hf) = (_mm256_set1_ps(level.w as f32), _mm256_set1_ps(level.h as f32));
    let mut refused_all = 0;
    for (qs, os) in queries.chunks(8).zip(out.chunks_mut(8)) {
        let wide = match <&[Query; 8]>::try_from(qs) {
            Ok(qs) if U::WRAP && V::WRAP => prepare_wrap::<false>(qs, p.scale),
            _ => None,
        };
        let (u, v, refused) = match wide {
            Some((u, v, _)) => (u, v, 0),
            None => {
                let refused = iso_prepare::<U, V, Avx2>(p, qs, &mut lanes);
                // SAFETY: both arrays hold 8 f32.
                unsafe { (_mm256_loadu_ps(lanes.u.as_ptr()), _mm256_loadu_ps(lanes.v.as_ptr()), refused) }
            }
        };
        refused_all += u64::from(refused.count_ones());
        if !taps::<U, V>() {
            for (j, o) in os.iter_mut().enumerate() {
                *o = if refused & (1 << j) != 0 {
                    *p.border
                } else {
                    super::nearest::<U, V, Avx2>(&p.level(0), lanes.u[j], lanes.v[j])
                };
            }
            continue;
        }
        // `super::nearest`: floor(u w), floor(v h), mapped as `WrapAxis` / `ClampAxis` map them
        let x = nearest_index::<U>(block_index(_mm256_floor_ps(_mm256_mul_ps(u, wf))), w);
        let y = nearest_index::<V>(block_index(_mm256_floor_ps(_mm256_mul_ps(v, hf))), h);
        let mut offsets = [0i32; 8];
        // SAFETY: `offsets` holds 8 i32.
        unsafe {
            let at = _mm256_slli_epi32::<2>(_mm256_add_epi32(_mm256_mullo_epi32(y, w), x));
            _mm256_storeu_si256(offsets.as_mut_ptr().cast(), at);
        }
        for (j, o) in os.iter_mut().enumerate() {
            // SAFETY: the offset is 4 (y w + x) with x, y held in the level (`nearest_index`), below
            // 2^31 f32 (`Iso::levels`); `o` is 4 f32.
            unsafe { _mm_storeu_ps(o.as_mut_ptr(), _mm_loadu_ps(texels.add(offsets[j] as usize))) };
            if refused & (1 << j) != 0 {
                *o = *p.border;
            }
        }
    }
    refused_all
}

/// A nearest texel's index `i` on an axis of `n` texels as `WrapAxis::map`
/// (a reduced coordinate's index is 0..=n: n is 0) or `ClampAxis::map` maps
/// it, then held in [0, n - 1] whatever it was, so that every read lies in the level.
#[target_feature(enable = "avx2")]
#[inline]
fn nearest_index<A: Axis>(i: __m256i, n: __m256i) -> __m256i {
    let last = _mm256_sub_epi32(n, _mm256_set1_epi32(1));
    let i = if A::WRAP {
        let i = _mm256_add_epi32(i, _mm256_and_si256(_mm256_cmpgt_epi32(_mm256_setzero_si256(), i), n));
        _mm256_sub_epi32(i, _mm256_and_si256(_mm256_cmpgt_epi32(i, last), n))
    } else {
        i
    };
    _mm256_min_epi32(_mm256_max_epi32(i, _mm256_setzero_si256()), last)
}

/// `footprint::aniso_plan` in lanes: rho of each derivative (`Rho::Exact`:
/// the length in f64, rounded once), N, lambda = log2(Pmax / N), the levels.
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn aniso_plans(s: &Sampler, chain: &Chain, lanes: &IsoLanes, plans: &mut AnisoPlans) {
    // SAFETY: every array holds 8 f32.
    let ld = |a: &[f32; 8]| unsafe { _mm256_loadu_ps(a.as_ptr()) };
    let d = [ld(&lanes.d[0]), ld(&lanes.d[1]), ld(&lanes.d[2]), ld(&lanes.d[3])];
    let rho = |a: __m256, b: __m256| match s.rho {
        Rho::Exact => {
            let len = |a: __m128, b: __m128| {
                let (a, b) = (_mm256_cvtps_pd(a), _mm256_cvtps_pd(b));
                _mm256_cvtpd_ps(_mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(a, a), _mm256_mul_pd(b, b))))
            };
            let lo = len(_mm256_castps256_ps128(a), _mm256_castps256_ps128(b));
            _mm256_setr_m128(lo, len(_mm256_extractf128_ps::<1>(a), _mm256_extractf128_ps::<1>(b)))
        }
        Rho::MaxAxis => {
            let abs = |a: __m256| _mm256_andnot_ps(_mm256_set1_ps(-0.0), a);
            _mm256_max_ps(abs(a), abs(b))
        }
    };
    let (px, py) = (rho(d[0], d[1]), rho(d[2], d[3]));
    let (pmax, pmin) = (_mm256_max_ps(px, py), _mm256_min_ps(px, py));
    // N = min(ceil(Pmax / Pmin), cap) (cap where Pmin is 0), at least 1; 1 where Pmax <= 1
    let one = _mm256_set1_ps(1.0);
    let cap = _mm256_set1_ps(super::floor(s.max_anisotropy).max(1.0));
    let zero = _mm256_setzero_ps();
    let ratio =
        _mm256_blendv_ps(cap, _mm256_ceil_ps(_mm256_div_ps(pmax, pmin)), _mm256_cmp_ps::<_CMP_GT_OQ>(pmin, zero));
    let n = _mm256_max_ps(_mm256_min_ps(ratio, cap), one);
    let n = _mm256_blendv_ps(n, one, _mm256_cmp_ps::<_CMP_LE_OQ>(pmax, one));
    let x = _mm256_add_ps(log2(_mm256_div_ps(pmax, n)), _mm256_set1_ps(s.lod_bias));
    let lambda = clamp(x, _mm256_set1_ps(s.min_lod), _mm256_set1_ps(s.max_lod));
    let (hi, lo, delta) = select(s.mip, lambda, chain.mip_levels);
    plans.along_x = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(px, py)) as u32;
    // SAFETY: every array holds 8 lanes.
    unsafe {
        _mm256_storeu_si256(plans.n.as_mut_ptr().cast(), _mm256_cvttps_epi32(n));
        _mm256_storeu_si256(plans.hi.as_mut_ptr().cast(), hi);
        _mm256_storeu_si256(plans.lo.as_mut_ptr().cast(), lo);
        _mm256_storeu_ps(plans.delta.as_mut_ptr(), delta);
    }
}

/// `footprint::select` in lanes: the finer and coarser level and the coarser's weight.
#[target_feature(enable = "avx2")]
#[inline]
fn select(mip: MipMode, lambda: __m256, count: usize) -> (__m256i, __m256i, __m256) {
    let zero = _mm256_setzero_si256();
    let q = _mm256_set1_ps((count - 1) as f32);
    let d = clamp(lambda, _mm256_setzero_ps(), q);
    match mip {
        MipMode::None => (zero, zero, _mm256_setzero_ps()),
        MipMode::Linear => {
            let hi = _mm256_floor_ps(d);
            let lo = _mm256_min_ps(_mm256_add_ps(hi, _mm256_set1_ps(1.0)), q);
            (_mm256_cvttps_epi32(hi), _mm256_cvttps_epi32(lo), _mm256_sub_ps(d, hi))
        }
        MipMode::Nearest => {
            let l = _mm256_ceil_ps(_mm256_add_ps(d, _mm256_set1_ps(0.5)));
            let l = _mm256_cvttps_epi32(_mm256_max_ps(_mm256_sub_ps(l, _mm256_set1_ps(1.0)), _mm256_setzero_ps()));
            (l, l, _mm256_setzero_ps())
        }
    }
}
