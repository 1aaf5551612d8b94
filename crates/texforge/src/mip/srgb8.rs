//! The 8-bit sRGB fast path: codes in, codes out, never a full f32 copy of
//! the base. Source rows are decoded (table) and premultiplied only where an
//! output row needs them, filtered with the same f32 passes, and each level
//! is encoded (table) straight from its f32 data. Every operation is the one
//! the f32 path does (io decode, `build_mip_chain`, PNG/KTX2 encode), in the
//! same order, so the bytes are identical; `tests/mip_srgb8.rs` proves it.

use std::sync::LazyLock;

use rayon::prelude::*;

use super::{MipOptions, Source, mip_level_count};
use crate::filter::{
    Polyphase, horizontal_dyn, resample_2d, rows_first, rows_per_task, vertical_blocked, vertical_row,
};
use crate::image::{Image, level_size, srgb};

/// c / 255 for every code: the value io decodes linear alpha to (a table, not a division).
static ALPHA: LazyLock<[f32; 256]> = LazyLock::new(|| std::array::from_fn(|c| c as f32 / 255.0));

/// The sRGB decode table, then [`ALPHA`]: one gather decodes a texel's colour
/// codes and its alpha code (offset by 256) together.
#[cfg(target_arch = "x86_64")]
static DECODE_RGBA: LazyLock<[f32; 512]> =
    LazyLock::new(|| std::array::from_fn(|k| if k < 256 { srgb::decode_u8_table()[k] } else { ALPHA[k - 256] }));

/// Linear light -> 8-bit sRGB code without a data-dependent branch: the
/// bucket of the value (exponent and top 8 mantissa bits) gives the code at
/// the bucket's start, and one comparison with the next code's exact
/// threshold finishes (a bucket is far narrower than a code, so it holds at
/// most one threshold). Built from the shared table's exact thresholds, so
/// it returns what [`srgb::encode_u8`] does for every f32 (tested).
struct Encoder {
    /// thresholds[k] = smallest f32 of code >= k, k = 1..=255; [256] = +inf.
    next: [f32; 257],
    bucket: Vec<u8>,
    /// Per bucket, for the wide encoder's one gather: its code | (where the
    /// next code's threshold lies in the bucket, as an offset of bit
    /// patterns from the bucket's start, or 2^SHIFT when not in it) << 8.
    /// For positive floats the order of bit patterns is the order of values,
    /// so `offset(x) >= that` is `x >= next[code + 1]`.
    #[cfg(target_arch = "x86_64")]
    packed: Vec<i32>,
}

const SHIFT: u32 = 15;
const LOW: u32 = (127 - 13) << 23; // below 2^-13 every code is 0

static ENCODER: LazyLock<Encoder> = LazyLock::new(|| {
    let t = srgb::encode_u8_table().thresholds();
    let mut next = [f32::INFINITY; 257];
    next[..256].copy_from_slice(t);
    let code_of = |v: f32| t[1..].iter().take_while(|&&x| x <= v).count() as u8;
    let buckets = ((1f32.to_bits() - LOW) >> SHIFT) as usize;
    let bucket: Vec<u8> = (0..buckets).map(|b| code_of(f32::from_bits(LOW + ((b as u32) << SHIFT)))).collect();
    Encoder {
        next,
        #[cfg(target_arch = "x86_64")]
        packed: bucket
            .iter()
            .enumerate()
            .map(|(b, &c)| {
                let start = LOW + ((b as u32) << SHIFT);
                let offset = next[c as usize + 1].to_bits().wrapping_sub(start).min(1 << SHIFT);
                debug_assert!(offset > 0, "the bucket's code is that of its start");
                c as i32 | (offset as i32) << 8
            })
            .collect(),
        bucket,
    }
});

impl Encoder {
    #[inline]
    fn encode(&self, l: f32) -> u8 {
        let bits = l.to_bits();
        if bits < LOW {
            return 0; // zero, tiny, and (as their bit patterns are below) nothing else
        }
        if bits >= 1f32.to_bits() {
            return if l.is_nan() || l.is_sign_negative() { 0 } else { 255 };
        }
        let code = self.bucket[((bits - LOW) >> SHIFT) as usize];
        code + (l >= self.next[code as usize + 1]) as u8
    }
}

/// The same code as `srgb::unorm_u8` (round half up of v * 255 in f64, clamped), inlined.
#[inline]
fn alpha_code(v: f32) -> u8 {
    if v > 0.0 {
        if v >= 1.0 { 255 } else { (v as f64 * 255.0 + 0.5) as u8 }
    } else {
        0 // also NaN
    }
}

/// Decode one row of codes (sRGB colour, linear alpha) to linear f32, alpha premultiplied.
fn decode_row(codes: &[u8], out: &mut [f32], channels: usize) {
    let t = srgb::decode_u8_table();
    let alpha = &*ALPHA;
    match channels {
        4 => {
            for (o, p) in out.chunks_exact_mut(4).zip(codes.chunks_exact(4)) {
                let a = alpha[p[3] as usize];
                o[0] = t[p[0] as usize] * a;
                o[1] = t[p[1] as usize] * a;
                o[2] = t[p[2] as usize] * a;
                o[3] = a;
            }
        }
        2 => {
            for (o, p) in out.chunks_exact_mut(2).zip(codes.chunks_exact(2)) {
                let a = alpha[p[1] as usize];
                o[0] = t[p[0] as usize] * a;
                o[1] = a;
            }
        }
        _ => {
            for (o, &c) in out.iter_mut().zip(codes) {
                *o = t[c as usize];
            }
        }
    }
}

/// Encode premultiplied linear f32 texels to codes: divide alpha out, sRGB table, alpha unorm.
fn encode_row(data: &[f32], out: &mut [u8], channels: usize) {
    #[cfg(target_arch = "x86_64")]
    if channels == 4 && std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { encode_rgba_avx2(data, out) };
    }
    encode_row_portable(data, out, channels)
}

/// [`encode_row`] in portable code (the reference of the AVX2 encoder).
fn encode_row_portable(data: &[f32], out: &mut [u8], channels: usize) {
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

/// RGBA premultiplied f32 -> codes, eight texels per step, without a branch
/// on the values (real images mix dark, bright, translucent and transparent
/// texels, and the portable encoder's branches mispredict there): the same
/// IEEE quotients, the bucket encoder with its two table reads as one gather
/// (`packed`) on colour values only (the texels transposed to one vector per
/// channel), and the alpha codes in f64 as the portable encoder makes them.
/// The same bytes (tested).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn encode_rgba_avx2(data: &[f32], out: &mut [u8]) {
    use std::arch::x86_64::*;
    let enc = &*ENCODER;
    assert!(data.len() == out.len() && data.len().is_multiple_of(4), "row sizes");
    let whole = data.len() / 32 * 32;
    let low = _mm256_set1_epi32(LOW as i32);
    let one = _mm256_set1_epi32(1f32.to_bits() as i32);
    let below_one = _mm256_set1_epi32(1f32.to_bits() as i32 - 1);
    let ones = _mm256_set1_ps(1.0);
    let zero = _mm256_setzero_ps();
    let c255 = _mm256_set1_epi32(255);
    let packed = enc.packed.as_ptr();
    let low_bits = _mm256_set1_epi32((1 << SHIFT) - 1);
    let code_bits = _mm256_set1_epi32(0xFF);
    // one channel's quotients (x) -> codes, 8 lanes
    let encode8 = |x: __m256| {
        let bits = _mm256_castps_si256(x);
        // below 2^-13 (negative values included: their bits are negative) -> 0; 1 and above -> 255; NaN -> 0
        let inside = _mm256_and_si256(
            _mm256_cmpgt_epi32(bits, _mm256_sub_epi32(low, _mm256_set1_epi32(1))),
            _mm256_cmpgt_epi32(one, bits),
        );
        let from_low = _mm256_sub_epi32(_mm256_min_epi32(_mm256_max_epi32(bits, low), below_one), low);
        let idx = _mm256_srli_epi32::<{ SHIFT as i32 }>(from_low);
        // SAFETY: idx < packed.len() (clamped to [LOW, 1.0) above).
        let entry = unsafe { _mm256_i32gather_epi32::<4>(packed, idx) };
        // past the next code's threshold: the offset in the bucket >= the threshold's
        let past = _mm256_cmpgt_epi32(
            _mm256_add_epi32(_mm256_and_si256(from_low, low_bits), _mm256_set1_epi32(1)),
            _mm256_srli_epi32::<8>(entry),
        );
        let code = _mm256_sub_epi32(_mm256_and_si256(entry, code_bits), past);
        let high = _mm256_and_si256(_mm256_castps_si256(_mm256_cmp_ps::<_CMP_GE_OQ>(x, ones)), c255);
        _mm256_blendv_epi8(high, code, inside)
    };
    // alpha: round half up of a * 255 in f64, clamped to [0, 255] (NaN -> 0)
    let alpha4 = |a: __m128| {
        let x = _mm256_add_pd(_mm256_mul_pd(_mm256_cvtps_pd(a), _mm256_set1_pd(255.0)), _mm256_set1_pd(0.5));
        let x = _mm256_min_pd(_mm256_max_pd(x, _mm256_setzero_pd()), _mm256_set1_pd(255.0));
        _mm256_cvttpd_epi32(x)
    };
    let mut i = 0;
    while i < whole {
        // texels 2k and 2k + 1 in v[k]; SAFETY: i + 32 <= data.len().
        let v: [__m256; 4] = std::array::from_fn(|k| unsafe { _mm256_loadu_ps(data.as_ptr().add(i + 8 * k)) });
        // transpose: lane m of each channel vector is texel [0, 2, 4, 6, 1, 3, 5, 7][m]
        let t0 = _mm256_unpacklo_ps(v[0], v[1]); // r0 r2 g0 g2 | r1 r3 g1 g3
        let t1 = _mm256_unpacklo_ps(v[2], v[3]); // r4 r6 g4 g6 | ...
        let t2 = _mm256_unpackhi_ps(v[0], v[1]); // b0 b2 a0 a2 | ...
        let t3 = _mm256_unpackhi_ps(v[2], v[3]);
        let a = _mm256_shuffle_ps::<0xEE>(t2, t3);
        let covered = _mm256_cmp_ps::<_CMP_GT_OQ>(a, zero);
        if _mm256_movemask_ps(covered) == 0 {
            // every texel transparent (alpha 0, or below or NaN): every code is 0
            out[i..i + 32].fill(0);
            i += 32;
            continue;
        }
        // a quotient by a <= 0 or NaN is discarded (0), as the portable encoder does
        let quotient = |x: __m256| _mm256_and_ps(_mm256_div_ps(x, a), covered);
        let r = quotient(_mm256_shuffle_ps::<0x44>(t0, t1));
        let g = quotient(_mm256_shuffle_ps::<0xEE>(t0, t1));
        let b = quotient(_mm256_shuffle_ps::<0x44>(t2, t3));
        let alpha = _mm256_set_m128i(alpha4(_mm256_extractf128_ps::<1>(a)), alpha4(_mm256_castps256_ps128(a)));
        let codes = _mm256_or_si256(
            _mm256_or_si256(encode8(r), _mm256_slli_epi32::<8>(encode8(g))),
            _mm256_or_si256(_mm256_slli_epi32::<16>(encode8(b)), _mm256_slli_epi32::<24>(alpha)),
        );
        // back to texel order
        let codes = _mm256_permutevar8x32_epi32(codes, _mm256_set_epi32(7, 3, 6, 2, 5, 1, 4, 0));
        let o: &mut [u8; 32] = (&mut out[i..i + 32]).try_into().expect("eight texels");
        // SAFETY: o holds exactly 32 bytes.
        unsafe { _mm256_storeu_si256(o.as_mut_ptr().cast(), codes) };
        i += 32;
    }
    encode_row_portable(&data[whole..], &mut out[whole..], 4);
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

fn encode_level(data: &[f32], channels: usize) -> Vec<u8> {
    let mut out = vec![0u8; data.len()];
    let n = channels * 4096;
    out.par_chunks_mut(n).zip(data.par_chunks(n)).for_each(|(o, d)| encode_row(d, o, channels));
    out
}

/// A few rows of one level, least recently used evicted first. Slots are
/// stable: a row stays where it is until it is evicted.
struct RowCache {
    slots: Vec<(usize, u64, Vec<f32>)>,
    cap: usize,
    clock: u64,
}

impl RowCache {
    fn find(&mut self, row: usize) -> Option<usize> {
        self.clock += 1;
        let k = self.slots.iter().position(|s| s.0 == row)?;
        self.slots[k].1 = self.clock;
        Some(k)
    }
    /// A slot and its buffer of `len` values for a new row (the least recently used one's, when full).
    fn take(&mut self, len: usize) -> (usize, Vec<f32>) {
        if self.slots.len() < self.cap {
            self.slots.push((usize::MAX, 0, Vec::new()));
            return (self.slots.len() - 1, vec![0f32; len]);
        }
        let k = (0..self.slots.len()).min_by_key(|&k| self.slots[k].1).expect("cap >= 1");
        self.slots[k].0 = usize::MAX;
        (k, std::mem::take(&mut self.slots[k].2))
    }
    fn insert(&mut self, slot: usize, row: usize, data: Vec<f32>) -> usize {
        self.clock += 1;
        self.slots[slot] = (row, self.clock, data);
        slot
    }
}

/// The chain from the previous level, streamed: row i of level l is computed
/// on demand from the rows of level l-1 it needs, filtered along x first
/// (decoded codes for level 0),
/// and each level keeps only the rows its successor is still reading. Every
/// row is a pure function of the base, so bands of rows can be streamed
/// independently (in parallel) and rows recomputed where bands meet.
struct Stream<'a> {
    codes: &'a [u8],
    channels: usize,
    /// Texels across, per level.
    widths: Vec<usize>,
    /// Axis weights from level l-1 to level l, at index l-1.
    axes: &'a [(Polyphase, Polyphase)],
    /// Rows of each level.
    caches: Vec<RowCache>,
    /// At index l: rows of level l-1 filtered along x (level l's width).
    filtered: Vec<RowCache>,
    /// At index l-1: level l straight from pairs of rows of level l-1 (codes
    /// for level 1), when both axes of its table are pairs.
    pairs: Vec<Option<Pair>>,
}

/// A 2:1 table along both axes whose output j reads exactly source texels
/// 2j and 2j+1 (the latter its centre) with the same weights for every j:
/// (first tap's weight, second tap's weight, base) per axis.
#[derive(Clone, Copy)]
struct Pair {
    x: (f32, f32, f32),
    y: (f32, f32, f32),
}

impl Pair {
    /// The weights of `p` when it is such a pair table.
    fn axis(p: &Polyphase) -> Option<(f32, f32, f32)> {
        if p.taps != 2 || p.src_len != 2 * p.dst_len || p.dst_len == 0 {
            return None;
        }
        let w = (p.weight[0], p.weight[1], p.base[0]);
        // a zero first weight would be skipped by the vertical pass: not mirrored here
        let ok = w.0 != 0.0
            && (0..p.dst_len).all(|j| {
                p.index[2 * j] as usize == 2 * j
                    && p.index[2 * j + 1] as usize == 2 * j + 1
                    && p.centre[j] as usize == 2 * j + 1
                    && (p.weight[2 * j], p.weight[2 * j + 1], p.base[j]) == w
            });
        ok.then_some(w)
    }

    fn of((px, py): &(Polyphase, Polyphase)) -> Option<Pair> {
        Some(Pair { x: Pair::axis(px)?, y: Pair::axis(py)? })
    }
}

/// One texel of codes, decoded as `decode_row` does.
#[inline(always)]
fn decode_texel<const C: usize>(p: &[u8]) -> [f32; C] {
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
fn pair_row_with<const C: usize>(out: &mut [f32], pair: Pair, texel: impl Fn(usize, usize) -> [f32; C]) {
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

/// [`pair_row`] for `c` channels (AVX2 for RGBA where the CPU has it).
fn pair_row_dyn(out: &mut [f32], a: &[u8], b: &[u8], pair: Pair, c: usize) {
    match c {
        1 => pair_row::<1>(out, a, b, pair),
        2 => pair_row::<2>(out, a, b, pair),
        3 => pair_row::<3>(out, a, b, pair),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX2 (checked in the guard).
        _ if std::is_x86_feature_detected!("avx2") => unsafe { pair_row4_avx2(out, a, b, pair) },
        _ => pair_row::<4>(out, a, b, pair),
    }
}

/// [`pair_row_linear`] for `c` channels (AVX2 for RGBA where the CPU has it).
fn pair_row_linear_dyn(out: &mut [f32], a: &[f32], b: &[f32], pair: Pair, c: usize) {
    match c {
        1 => pair_row_linear::<1>(out, a, b, pair),
        2 => pair_row_linear::<2>(out, a, b, pair),
        3 => pair_row_linear::<3>(out, a, b, pair),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX2 (checked in the guard).
        _ if std::is_x86_feature_detected!("avx2") => unsafe { pair_row_linear4_avx2(out, a, b, pair) },
        _ => pair_row_linear::<4>(out, a, b, pair),
    }
}

/// [`pair_row_with`] from two rows of codes (decoded as `decode_row` does).
fn pair_row<const C: usize>(out: &mut [f32], a: &[u8], b: &[u8], pair: Pair) {
    assert!(a.len() >= 2 * out.len() && b.len() >= 2 * out.len(), "row sizes");
    pair_row_with::<C>(out, pair, |r, t| decode_texel::<C>(&[a, b][r][t * C..][..C]))
}

/// [`pair_row_with`] from two rows of linear premultiplied values.
fn pair_row_linear<const C: usize>(out: &mut [f32], a: &[f32], b: &[f32], pair: Pair) {
    assert!(a.len() >= 2 * out.len() && b.len() >= 2 * out.len(), "row sizes");
    pair_row_with::<C>(out, pair, |r, t| std::array::from_fn(|k| [a, b][r][t * C + k]))
}

/// The RGBA pair row two output texels per step; `texels(row, k)` gives the
/// two texels at value k of row a (0) or b (1), as premultiplied f32, and
/// `transparent(k)` says that all four texels at value k of both rows have
/// alpha 0 (so all their premultiplied values are +0, and so is the result).
/// The operations of [`pair_row_with`], lane for lane. Returns the output
/// texels done (an even count; the caller finishes the last one).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn pair_rows4_avx2(
    out: &mut [f32],
    pair: Pair,
    texels: impl Fn(usize, usize) -> std::arch::x86_64::__m256,
    transparent: impl Fn(usize) -> bool,
) -> usize {
    use std::arch::x86_64::*;
    let n = out.len() / 4;
    let (wx0, wx1, bx) = (_mm256_set1_ps(pair.x.0), _mm256_set1_ps(pair.x.1), _mm256_set1_ps(pair.x.2));
    let (wy, by) = (_mm256_set1_ps(pair.y.0), _mm256_set1_ps(pair.y.2));
    let zero = _mm256_setzero_ps();
    let horizontal = |t01: __m256, t23: __m256| {
        // source texels 2j (s0) and 2j + 1 (s1, the centre) of two outputs
        let s0 = _mm256_permute2f128_ps::<0x20>(t01, t23);
        let s1 = _mm256_permute2f128_ps::<0x31>(t01, t23);
        let even = _mm256_add_ps(zero, _mm256_mul_ps(wx0, _mm256_sub_ps(s0, s1)));
        let odd = _mm256_add_ps(zero, _mm256_mul_ps(wx1, _mm256_sub_ps(s1, s1)));
        _mm256_add_ps(_mm256_add_ps(even, odd), _mm256_mul_ps(bx, s1))
    };
    let mut j = 0;
    while j + 2 <= n {
        let k = 8 * j;
        if transparent(k) {
            // every source texel transparent: every value is +0 (as the operations give)
            out[4 * j..4 * j + 8].fill(0.0);
            j += 2;
            continue;
        }
        let ha = horizontal(texels(0, k), texels(0, k + 8));
        let hb = horizontal(texels(1, k), texels(1, k + 8));
        let o = _mm256_add_ps(_mm256_add_ps(zero, _mm256_mul_ps(wy, _mm256_sub_ps(ha, hb))), _mm256_mul_ps(by, hb));
        let dst: &mut [f32; 8] = (&mut out[4 * j..4 * j + 8]).try_into().expect("two texels");
        // SAFETY: dst holds exactly 8 floats.
        unsafe { _mm256_storeu_ps(dst.as_mut_ptr(), o) };
        j += 2;
    }
    j
}

/// [`pair_row::<4>`] two output texels per step: one gather decodes two
/// texels (colour and alpha codes through [`DECODE_RGBA`]). The same bits
/// (tested).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pair_row4_avx2(out: &mut [f32], a: &[u8], b: &[u8], pair: Pair) {
    use std::arch::x86_64::*;
    let n = out.len() / 4;
    assert!(a.len() == 8 * n && b.len() == 8 * n, "row sizes");
    let table = DECODE_RGBA.as_ptr();
    let offset = _mm256_set_epi32(256, 0, 0, 0, 256, 0, 0, 0);
    let ones = _mm256_set1_ps(1.0);
    // two texels of codes at byte k of a row, decoded and premultiplied as decode_texel does
    let texels = |r: usize, k: usize| {
        let codes: &[u8; 8] = [a, b][r][k..k + 8].try_into().expect("two texels");
        let idx = _mm256_add_epi32(_mm256_cvtepu8_epi32(_mm_set_epi64x(0, i64::from_le_bytes(*codes))), offset);
        // SAFETY: every index is below 512 = DECODE_RGBA.len() (a code plus 0 or 256).
        let v = unsafe { _mm256_i32gather_ps::<4>(table, idx) };
        // colour x alpha, alpha x 1 (exact)
        let alpha = _mm256_blend_ps::<0x88>(_mm256_permute_ps::<0xFF>(v), ones);
        _mm256_mul_ps(v, alpha)
    };
    // alpha codes of 0: their premultiplied colour is t[c] x 0 = +0 (t >= 0)
    const ALPHA_BYTES: u128 = 0xFF00_0000_FF00_0000_FF00_0000_FF00_0000;
    let transparent = |k: usize| {
        let codes = |r: &[u8]| u128::from_le_bytes(r[k..k + 16].try_into().expect("four texels"));
        (codes(a) | codes(b)) & ALPHA_BYTES == 0
    };
    let j = pair_rows4_avx2(out, pair, texels, transparent);
    if j < n {
        pair_row::<4>(&mut out[4 * j..], &a[8 * j..], &b[8 * j..], pair);
    }
}

/// [`pair_row_linear::<4>`] two output texels per step. The same bits (tested).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn pair_row_linear4_avx2(out: &mut [f32], a: &[f32], b: &[f32], pair: Pair) {
    use std::arch::x86_64::*;
    let n = out.len() / 4;
    assert!(a.len() == 8 * n && b.len() == 8 * n, "row sizes");
    let texels = |r: usize, k: usize| {
        let v: &[f32; 8] = [a, b][r][k..k + 8].try_into().expect("two texels");
        // SAFETY: v holds 8 floats.
        unsafe { _mm256_loadu_ps(v.as_ptr()) }
    };
    // (premultiplied values with alpha 0 need not be 0 after filtering: no shortcut)
    let j = pair_rows4_avx2(out, pair, texels, |_| false);
    if j < n {
        pair_row_linear::<4>(&mut out[4 * j..], &a[8 * j..], &b[8 * j..], pair);
    }
}

impl Stream<'_> {
    fn new<'a>(codes: &'a [u8], channels: usize, widths: Vec<usize>, axes: &'a [(Polyphase, Polyphase)]) -> Stream<'a> {
        let count = widths.len();
        // full rows are filtered along x as soon as they are made, so a few suffice
        let caches = (0..count).map(|_| RowCache { slots: vec![], cap: 3, clock: 0 }).collect();
        // rows filtered along x, read by every vertical tap of the level below
        let filtered = (0..count)
            .map(|l| RowCache { slots: vec![], cap: l.checked_sub(1).map_or(1, |a| axes[a].1.taps) + 4, clock: 0 })
            .collect();
        let pairs = axes.iter().map(Pair::of).collect();
        Stream { codes, channels, widths, axes, caches, filtered, pairs }
    }

    /// Row r of level l-1 filtered along x to level l's width, cached; its slot in `filtered[l]`.
    fn ensure_filtered(&mut self, l: usize, r: usize) -> usize {
        if let Some(k) = self.filtered[l].find(r) {
            return k;
        }
        let c = self.channels;
        let (slot, mut buf) = self.filtered[l].take(self.widths[l] * c);
        let k = self.ensure(l - 1, r);
        let row = &self.caches[l - 1].slots[k].2;
        let px = &self.axes[l - 1].0;
        if px.is_identity() {
            buf.copy_from_slice(row);
        } else {
            horizontal_dyn(&mut buf, row, px, c);
        }
        self.filtered[l].insert(slot, r, buf)
    }

    /// Row i of level l, cached; returns its slot in `caches[l]`.
    fn ensure(&mut self, l: usize, i: usize) -> usize {
        if let Some(k) = self.caches[l].find(i) {
            return k;
        }
        let c = self.channels;
        let len = self.widths[l] * c;
        let (slot, mut buf) = self.caches[l].take(len);
        if l == 0 {
            decode_row(&self.codes[i * len..][..len], &mut buf, c);
        } else if let Some(pair) = self.pairs[l - 1] {
            if l == 1 {
                let src_len = self.widths[0] * c;
                let (a, b) = self.codes[2 * i * src_len..][..2 * src_len].split_at(src_len);
                pair_row_dyn(&mut buf, a, b, pair, c);
            } else {
                // both rows resident at once (the cache holds 3)
                let ka = self.ensure(l - 1, 2 * i);
                let kb = self.ensure(l - 1, 2 * i + 1);
                debug_assert!(self.caches[l - 1].slots[ka].0 == 2 * i, "row evicted");
                let rows = &self.caches[l - 1].slots;
                pair_row_linear_dyn(&mut buf, &rows[ka].2, &rows[kb].2, pair, c);
            }
        } else {
            let py = &self.axes[l - 1].1;
            if py.is_identity() {
                let k = self.ensure_filtered(l, i);
                buf.copy_from_slice(&self.filtered[l].slots[k].2);
            } else {
                // every filtered row resident at once (the cache holds taps + 4 rows, and
                // only this level's cache is touched below), then the same blocked
                // arithmetic as `vertical_row`
                let r = py.centre[i] as usize;
                let centre = self.ensure_filtered(l, r);
                let mut taps: Vec<(usize, f32)> = Vec::with_capacity(py.taps);
                for t in 0..py.taps {
                    let (si, w) = (py.index[i * py.taps + t] as usize, py.weight[i * py.taps + t]);
                    if w == 0.0 || si == r {
                        continue;
                    }
                    taps.push((self.ensure_filtered(l, si), w));
                }
                debug_assert!(self.filtered[l].slots[centre].0 == r, "centre row evicted");
                let rows = &self.filtered[l].slots;
                vertical_blocked(&mut buf, &rows[centre].2, taps.iter().map(|&(k, w)| (&rows[k].2[..], w)), py.base[i]);
            }
        }
        self.caches[l].insert(slot, i, buf)
    }
}

/// The previous-level chain of levels 1.. into `out` (one slice per level, rows
/// [lo, hi) of it per band), streamed band by band.
fn stream_chain(codes: &[u8], channels: usize, w: u32, h: u32, count: u32, opts: &MipOptions) -> Vec<Vec<u8>> {
    let widths: Vec<usize> = (0..count).map(|l| level_size(w, l) as usize).collect();
    let heights: Vec<usize> = (0..count).map(|l| level_size(h, l) as usize).collect();
    let axes: Vec<(Polyphase, Polyphase)> = (1..count as usize)
        .map(|l| {
            (
                Polyphase::new(&opts.kernel, widths[l - 1], widths[l], opts.address_u),
                Polyphase::new(&opts.kernel, heights[l - 1], heights[l], opts.address_v),
            )
        })
        .collect();
    // the highest source row each output row reads, per level
    let reach: Vec<Vec<usize>> = axes
        .iter()
        .map(|(_, py)| {
            (0..py.dst_len)
                .map(|j| py.index[j * py.taps..][..py.taps].iter().copied().max().unwrap_or(0) as usize)
                .collect()
        })
        .collect();
    let n = count as usize;
    if n < 2 {
        return vec![];
    }
    // Bands of rows run in parallel down to level `split`, whose f32 rows are
    // kept; the small levels below it follow from those (every band would
    // need all of them). Band edges sit at the same place in every level, so
    // a band recomputes only a filter's reach of rows beyond its edges. Each
    // streamed level trails the one above by its filter's reach, so a band's
    // last rows of level 1 are read again by the deepest streamed level after
    // they have left the caches: stopping the stream at 256 rows per band
    // keeps that to a few per cent.
    let mut bands = rayon::current_num_threads().max(1);
    let deepest = |bands: usize| (1..n).rev().find(|&l| heights[l] >= 256 * bands);
    let split = match deepest(bands) {
        Some(l) => l,
        None => {
            bands = 1;
            deepest(1).unwrap_or(1)
        }
    };
    let bounds = |l: usize, b: usize| {
        if b == bands { heights[l] } else { (b * heights[split] / bands) << (split - l) }
    };
    let mut out: Vec<Vec<u8>> = (1..n).map(|l| vec![0u8; widths[l] * heights[l] * channels]).collect();
    let mut kept = vec![0f32; widths[split] * heights[split] * channels];
    // split the streamed levels' outputs (and the kept level) into the bands' row ranges
    let mut per_band: Vec<(Vec<&mut [u8]>, &mut [f32])> = Vec::with_capacity(bands);
    {
        let mut rests: Vec<&mut [u8]> = out.iter_mut().take(split).map(|v| &mut v[..]).collect();
        let mut kept_rest: &mut [f32] = &mut kept;
        for b in 0..bands {
            let mut slices = Vec::with_capacity(split);
            for (li, rest) in rests.iter_mut().enumerate() {
                let l = li + 1;
                let rows = bounds(l, b + 1) - bounds(l, b);
                let (mine, tail) = std::mem::take(rest).split_at_mut(rows * widths[l] * channels);
                slices.push(mine);
                *rest = tail;
            }
            let rows = bounds(split, b + 1) - bounds(split, b);
            let (mine, tail) = std::mem::take(&mut kept_rest).split_at_mut(rows * widths[split] * channels);
            kept_rest = tail;
            per_band.push((slices, mine));
        }
    }
    per_band.into_par_iter().enumerate().for_each(|(b, (mut slices, kept_rows))| {
        let mut s = Stream::new(codes, channels, widths.clone(), &axes);
        let top = split + 1;
        let lo: Vec<usize> = (0..top).map(|l| bounds(l, b)).collect();
        let hi: Vec<usize> = (0..top).map(|l| bounds(l, b + 1)).collect();
        let mut next = lo.clone();
        let mut emit = |s: &mut Stream, l: usize, j: usize, slices: &mut Vec<&mut [u8]>| {
            let k = s.ensure(l, j);
            let row = widths[l] * channels;
            let data = &s.caches[l].slots[k].2;
            encode_row(data, &mut slices[l - 1][(j - lo[l]) * row..][..row], channels);
            if l == split {
                kept_rows[(j - lo[l]) * row..][..row].copy_from_slice(data);
            } else if s.pairs[l].is_none() {
                // while the row is at hand: the level below reads it filtered along x
                s.ensure_filtered(l + 1, j);
            }
        };
        while next[1] < hi[1] {
            emit(&mut s, 1, next[1], &mut slices);
            next[1] += 1;
            // deeper rows as soon as the rows they read above have been made
            for l in 2..top {
                while next[l] < hi[l] && reach[l - 1][next[l]] < next[l - 1] {
                    emit(&mut s, l, next[l], &mut slices);
                    next[l] += 1;
                }
            }
        }
        for l in 2..top {
            while next[l] < hi[l] {
                emit(&mut s, l, next[l], &mut slices);
                next[l] += 1;
            }
        }
    });
    // the small levels, from the kept one, with the same passes
    let mut prev = kept;
    for l in split + 1..n {
        let (px, py) = &axes[l - 1];
        let level = resample_2d(&prev, channels, px, py);
        out[l - 1] = encode_level(&level, channels);
        prev = level;
    }
    out
}

/// One level straight from the codes of the base (decoding rows as needed,
/// filtered along x first as [`resample_2d`] does).
fn level_from_codes(codes: &[u8], channels: usize, px: &Polyphase, py: &Polyphase) -> Vec<f32> {
    let (sw, dw, dh) = (px.src_len, px.dst_len, py.dst_len);
    let src_row = sw * channels;
    let dst_row = dw * channels;
    let mut out = vec![0f32; dst_row * dh];
    let per = rows_per_task(dst_row).max(4);
    out.par_chunks_mut(dst_row * per).enumerate().for_each(|(t, chunk)| {
        let j0 = t * per;
        let j1 = j0 + chunk.len() / dst_row;
        // the distinct source rows this task reads, decoded once each
        let needed = py.reads(j0, j1);
        let mut scratch = vec![0f32; src_row];
        if !rows_first(px, py) {
            // columns first (as resample_2d does for strong reductions): the needed rows decoded
            let mut decoded = vec![0f32; needed.len() * src_row];
            for (d, &i) in decoded.chunks_exact_mut(src_row).zip(&needed) {
                decode_row(&codes[i as usize * src_row..][..src_row], d, channels);
            }
            let row = |i: usize| {
                let k = needed.binary_search(&(i as u32)).expect("decoded row");
                &decoded[k * src_row..][..src_row]
            };
            for (k, out_row) in chunk.chunks_exact_mut(dst_row).enumerate() {
                let v: &[f32] = if py.is_identity() {
                    row(j0 + k)
                } else {
                    vertical_row(&mut scratch, row, py, j0 + k);
                    &scratch
                };
                if px.is_identity() {
                    out_row.copy_from_slice(v);
                } else {
                    horizontal_dyn(out_row, v, px, channels);
                }
            }
            return;
        }
        // each decoded (into one scratch row) and filtered along x at once
        let mut filtered = vec![0f32; needed.len() * dst_row];
        for (k, &i) in needed.iter().enumerate() {
            let i = i as usize;
            decode_row(&codes[i * src_row..][..src_row], &mut scratch, channels);
            let f = &mut filtered[k * dst_row..][..dst_row];
            if px.is_identity() {
                f.copy_from_slice(&scratch);
            } else {
                horizontal_dyn(f, &scratch, px, channels);
            }
        }
        let row = |i: usize| {
            let k = needed.binary_search(&(i as u32)).expect("filtered row");
            &filtered[k * dst_row..][..dst_row]
        };
        for (k, out_row) in chunk.chunks_exact_mut(dst_row).enumerate() {
            let j = j0 + k;
            if py.is_identity() {
                out_row.copy_from_slice(row(j));
            } else {
                vertical_row(out_row, row, py, j);
            }
        }
    });
    out
}

/// Levels 1.. of the mip chain of 8-bit sRGB codes (`channels` 1-4; the last
/// of 2 or 4 is straight linear alpha), as codes per level (level 0 is the
/// input itself); the same bytes as decoding to an [`Image`],
/// [`build_mip_chain`](super::build_mip_chain) and encoding each level to
/// 8-bit sRGB. Coverage and normal maps are not on this path (they are
/// refused here: use the f32 path).
pub fn build_mip_levels_srgb8(
    codes: &[u8],
    w: u32,
    h: u32,
    channels: usize,
    opts: &MipOptions,
) -> crate::Result<Vec<Vec<u8>>> {
    assert!((1..=4).contains(&channels) && codes.len() == w as usize * h as usize * channels, "codes size");
    if opts.coverage.is_some() || opts.normal_map {
        return Err(crate::Error::unsupported("the 8-bit sRGB path has no coverage or normal-map handling"));
    }
    opts.validate(&Image::new(1, 1, channels as u8))?;
    let count = mip_level_count(w, h, opts);
    if opts.from == Source::Previous {
        return Ok(stream_chain(codes, channels, w, h, count, opts));
    }
    let mut out = Vec::with_capacity(count as usize - 1);
    for l in 1..count {
        let (lw, lh) = (level_size(w, l), level_size(h, l));
        let px = Polyphase::new(&opts.kernel, w as usize, lw as usize, opts.address_u);
        let py = Polyphase::new(&opts.kernel, h as usize, lh as usize, opts.address_v);
        out.push(encode_level(&level_from_codes(codes, channels, &px, &py), channels));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wide_encoder_matches_the_portable_encoder() {
        // premultiplied texels: colour = value x alpha, alpha anywhere (0, negative, NaN, > 1 included)
        let t = srgb::encode_u8_table().thresholds();
        let value = |k: usize| {
            let v = (k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11;
            let th = t[1 + (v >> 8) as usize % 255];
            match v % 6 {
                0 => th,
                1 => f32::from_bits(th.to_bits() - 1),
                2 => f32::from_bits(th.to_bits() + 1),
                3 => [0.0, -0.0, 1.0, -1.0, f32::NAN, 2.0, 1e-30, f32::INFINITY][(v >> 8) as usize % 8],
                _ => (v >> 20) as f32 / (1u64 << 33) as f32 * 1.2 - 0.05,
            }
        };
        let data: Vec<f32> = (0..200_003)
            .flat_map(|k| {
                // (a run of transparent texels: whole steps of the wide encoder skipped)
                let a = if (64..200).contains(&k) {
                    [0.0, -0.0][k % 2]
                } else if k % 7 == 0 {
                    value(k + 1)
                } else {
                    [1.0, 0.5, 0.25, 1.0 / 255.0][k % 4]
                };
                // alpha 1: the colour is the value itself (thresholds hit exactly)
                [value(4 * k), value(4 * k + 2), value(4 * k + 3)].map(|c| c * a).into_iter().chain([a])
            })
            .collect();
        let mut wide = vec![0u8; data.len()];
        let mut portable = vec![1u8; data.len()];
        encode_row(&data, &mut wide, 4);
        encode_row_portable(&data, &mut portable, 4);
        assert!(wide == portable);
        // opaque texels whose colours sweep the bit patterns up to 1.5 and hit every
        // threshold and its neighbours (the packed table's offsets at each edge)
        let mut colours: Vec<f32> =
            t[1..].iter().flat_map(|x| [x.to_bits() - 1, x.to_bits(), x.to_bits() + 1]).map(f32::from_bits).collect();
        colours.extend((0..=1.5f32.to_bits()).step_by(37).map(f32::from_bits));
        colours.resize(colours.len().next_multiple_of(3), 0.5);
        let data: Vec<f32> = colours.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 1.0]).collect();
        let mut wide = vec![0u8; data.len()];
        encode_row(&data, &mut wide, 4);
        for (k, (&v, &code)) in data.iter().zip(&wide).enumerate().filter(|(k, _)| k % 4 != 3) {
            assert_eq!(code, srgb::encode_u8_exact(v), "value {k}: {v:e}");
        }
    }

    #[test]
    fn wide_pair_row_matches_the_portable_one() {
        let n = 37; // output texels (odd: the portable tail runs too)
        let code = |k: usize, m: u64| ((k as u64 + 3).wrapping_mul(m).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as u8;
        // alpha 0 in texels 4-19 of both rows (a transparent run), anywhere else by chance
        let a: Vec<u8> =
            (0..8 * n).map(|k| if (16..80).contains(&k) && k % 4 == 3 { 0 } else { code(k, 11) }).collect();
        let b: Vec<u8> = (0..8 * n)
            .map(|k| if k % 13 == 0 || ((16..80).contains(&k) && k % 4 == 3) { 0 } else { code(k, 17) })
            .collect();
        let linear = |k: usize, m: u64| code(k, m) as f32 * 0.37 - 20.0;
        let la: Vec<f32> = (0..8 * n).map(|k| linear(k, 5)).collect();
        let lb: Vec<f32> = (0..8 * n).map(|k| linear(k, 7)).collect();
        for pair in
            [Pair { x: (0.5, 0.5, 1.0), y: (0.5, 0.5, 1.0) }, Pair { x: (0.3, 0.7, 1.0), y: (0.25, 0.75, 0.999_999_9) }]
        {
            let mut wide = vec![0f32; 4 * n];
            let mut portable = vec![1f32; 4 * n];
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                unsafe { pair_row4_avx2(&mut wide, &a, &b, pair) };
                pair_row::<4>(&mut portable, &a, &b, pair);
                assert!(wide.iter().zip(&portable).all(|(x, y)| x.to_bits() == y.to_bits()));
                // SAFETY: as above.
                unsafe { pair_row_linear4_avx2(&mut wide, &la, &lb, pair) };
                pair_row_linear::<4>(&mut portable, &la, &lb, pair);
                assert!(wide.iter().zip(&portable).all(|(x, y)| x.to_bits() == y.to_bits()));
            }
        }
    }

    #[test]
    fn branchless_encoder_matches_the_exact_encoder() {
        let t = srgb::encode_u8_table().thresholds();
        for &x in &t[1..] {
            for v in [f32::from_bits(x.to_bits() - 1), x, f32::from_bits(x.to_bits() + 1)] {
                assert_eq!(ENCODER.encode(v), srgb::encode_u8_exact(v), "at {v:e}");
            }
        }
        let mut bits = 0u32;
        while bits <= 1.5f32.to_bits() {
            let v = f32::from_bits(bits);
            assert_eq!(ENCODER.encode(v), srgb::encode_u8_exact(v), "at {v:e}");
            bits += 101;
        }
        for v in [f32::NAN, -0.0, -1.0, f32::INFINITY, f32::NEG_INFINITY, 1.0, 2.0, f32::MIN_POSITIVE] {
            assert_eq!(ENCODER.encode(v), srgb::encode_u8_exact(v), "at {v}");
            assert_eq!(alpha_code(v), srgb::unorm_u8(v), "at {v}");
        }
        for k in 0..=100_000 {
            let v = k as f32 / 100_000.0;
            assert_eq!(alpha_code(v), srgb::unorm_u8(v), "at {v}");
        }
    }
}
