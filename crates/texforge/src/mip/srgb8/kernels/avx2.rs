//! The AVX2 kernels of the 8-bit path, reached only through
//! [`CpuExtensions`](crate::CpuExtensions) (the dispatch in `kernels/mod.rs`).

use std::sync::LazyLock;

use super::super::Pair;
use super::super::codec::{ALPHA, ENCODER};
use super::portable;
use crate::image::srgb::{self, BUCKET_SHIFT as SHIFT, MIN_EXP_BITS as LOW};

/// The sRGB decode table, then [`ALPHA`]: one gather decodes a texel's colour
/// codes and its alpha code (offset by 256) together.
static DECODE_RGBA: LazyLock<[f32; 512]> =
    LazyLock::new(|| std::array::from_fn(|k| if k < 256 { srgb::decode_u8_table()[k] } else { ALPHA[k - 256] }));

/// RGBA premultiplied f32 -> codes, eight texels per step, without a branch
/// on the values (real images mix dark, bright, translucent and transparent
/// texels, and the portable encoder's branches mispredict there): the same
/// IEEE quotients, the bucket encoder with its two table reads as one gather
/// (`packed`) on colour values only (the texels transposed to one vector per
/// channel), and the alpha codes in f64 as the portable encoder makes them.
/// The same bytes (tested).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn encode_rgba(data: &[f32], out: &mut [u8]) {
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
    portable::encode_row(&data[whole..], &mut out[whole..], 4);
}

/// The RGBA pair row two output texels per step; `texels(row, k)` gives the
/// two texels at value k of row a (0) or b (1), as premultiplied f32, and
/// `transparent(k)` says that all four texels at value k of both rows have
/// alpha 0 (so all their premultiplied values are +0, and so is the result).
/// The operations of `pair_row_with`, lane for lane. Returns the output
/// texels done (an even count; the caller finishes the last one).
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn pair_rows4(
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

/// `pair_row::<4>` two output texels per step: one gather decodes two
/// texels (colour and alpha codes through [`DECODE_RGBA`]). The same bits
/// (tested).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn pair_row4(out: &mut [f32], a: &[u8], b: &[u8], pair: Pair) {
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
    // SAFETY: this function runs only where AVX2 is (its caller's contract).
    let j = unsafe { pair_rows4(out, pair, texels, transparent) };
    if j < n {
        portable::pair_row::<4>(&mut out[4 * j..], &a[8 * j..], &b[8 * j..], pair);
    }
}

/// `pair_row_linear::<4>` two output texels per step. The same bits (tested).
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn pair_row_linear4(out: &mut [f32], a: &[f32], b: &[f32], pair: Pair) {
    use std::arch::x86_64::*;
    let n = out.len() / 4;
    assert!(a.len() == 8 * n && b.len() == 8 * n, "row sizes");
    let texels = |r: usize, k: usize| {
        let v: &[f32; 8] = [a, b][r][k..k + 8].try_into().expect("two texels");
        // SAFETY: v holds 8 floats.
        unsafe { _mm256_loadu_ps(v.as_ptr()) }
    };
    // (premultiplied values with alpha 0 need not be 0 after filtering: no shortcut)
    // SAFETY: as above.
    let j = unsafe { pair_rows4(out, pair, texels, |_| false) };
    if j < n {
        portable::pair_row_linear::<4>(&mut out[4 * j..], &a[8 * j..], &b[8 * j..], pair);
    }
}
