//! The sRGB transfer functions of IEC 61966-2-1 (the piecewise curve, never a
//! 2.2 power), exact in f64, and table-driven 8-bit / 16-bit codecs that give
//! exactly the same codes as the exact functions with round-to-nearest.

use std::sync::LazyLock;

/// sRGB-encoded value in [0, 1] -> linear light, exact (IEC 61966-2-1).
#[must_use]
pub fn decode_exact(c: f64) -> f64 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// Linear light in [0, 1] -> sRGB-encoded value, exact (IEC 61966-2-1).
#[must_use]
pub fn encode_exact(l: f64) -> f64 {
    if l <= 0.003_130_8 { l * 12.92 } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 }
}

/// f32 convenience over [`decode_exact`].
#[must_use]
pub fn decode(c: f32) -> f32 {
    decode_exact(c as f64) as f32
}

/// f32 convenience over [`encode_exact`].
#[must_use]
pub fn encode(l: f32) -> f32 {
    encode_exact(l as f64) as f32
}

/// Quantize an encoded value in [0, 1] to an n-bit code, round to nearest;
/// NaN and negatives give 0, values above 1 give the top code.
fn quantize(v: f64, max: f64) -> f64 {
    if v.is_nan() || v <= 0.0 {
        0.0
    } else if v >= 1.0 {
        max
    } else {
        // v * max + 0.5 is positive here, so truncation is the floor (and
        // takes no libm call: the x86-64 baseline has no rounding instruction)
        ((v * max + 0.5) as u64) as f64
    }
}

/// The reference 8-bit encoder: exact curve, round to nearest.
#[must_use]
pub fn encode_u8_exact(l: f32) -> u8 {
    quantize(encode_exact(l as f64), 255.0) as u8
}

/// The reference 16-bit encoder: exact curve, round to nearest.
#[must_use]
pub fn encode_u16_exact(l: f32) -> u16 {
    quantize(encode_exact(l as f64), 65535.0) as u16
}

static DECODE_U8: LazyLock<[f32; 256]> =
    LazyLock::new(|| std::array::from_fn(|c| decode_exact(c as f64 / 255.0) as f32));

static DECODE_U16: LazyLock<Vec<f32>> =
    LazyLock::new(|| (0..65536).map(|c| decode_exact(c as f64 / 65535.0) as f32).collect());

/// 8-bit sRGB code -> linear light (table lookup).
#[inline]
#[must_use]
pub fn decode_u8(c: u8) -> f32 {
    DECODE_U8[c as usize]
}

/// The whole 8-bit decode table, for loops that index it directly.
#[must_use]
pub fn decode_u8_table() -> &'static [f32; 256] {
    &DECODE_U8
}

/// 16-bit sRGB code -> linear light (table lookup).
#[inline]
#[must_use]
pub fn decode_u16(c: u16) -> f32 {
    DECODE_U16[c as usize]
}

/// Table-driven 8-bit encoder. Each f32 in [2^-13, 1) falls into a bucket
/// (its exponent and top 8 mantissa bits); the table holds the code at the
/// bucket's start, and the exact thresholds (the smallest f32 that rounds up
/// to each code, found by bisection on the exact encoder) finish the job. So
/// it returns exactly [`encode_u8_exact`] for every f32, at table speed.
pub struct EncodeU8Table {
    /// thresholds[k] = smallest f32 whose exact code is >= k (k = 1..=255); [0] = 0.
    thresholds: [f32; 256],
    /// code at the start of each bucket.
    bucket_code: Vec<u8>,
}

/// Bucket of an f32: its bit pattern from [`MIN_EXP_BITS`] shifted by this (exponent + 8 mantissa bits).
pub(crate) const BUCKET_SHIFT: u32 = 15;
/// The bit pattern of 2^-13: below it every code is 0.
pub(crate) const MIN_EXP_BITS: u32 = (127 - 13) << 23;

impl EncodeU8Table {
    fn build() -> Self {
        let mut thresholds = [0f32; 256];
        for (k, t) in thresholds.iter_mut().enumerate().skip(1) {
            // bisection on the bit pattern of positive floats in [0, 1]
            let (mut lo, mut hi) = (0u32, 1f32.to_bits());
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if (encode_u8_exact(f32::from_bits(mid)) as usize) >= k { hi = mid } else { lo = mid + 1 }
            }
            *t = f32::from_bits(lo);
        }
        let buckets = ((1f32.to_bits() - MIN_EXP_BITS) >> BUCKET_SHIFT) as usize;
        let bucket_code = (0..buckets)
            .map(|b| encode_u8_exact(f32::from_bits(MIN_EXP_BITS + ((b as u32) << BUCKET_SHIFT))))
            .collect();
        EncodeU8Table { thresholds, bucket_code }
    }

    /// Linear light -> 8-bit sRGB code, identical to [`encode_u8_exact`].
    #[inline]
    #[must_use]
    pub fn encode(&self, l: f32) -> u8 {
        let bits = l.to_bits();
        // negatives have the sign bit set (large as u32), NaN is above 1.0's bits
        if bits < MIN_EXP_BITS {
            return 0;
        }
        if bits >= 1f32.to_bits() {
            return if l.is_nan() || l.is_sign_negative() { 0 } else { 255 };
        }
        let mut code = self.bucket_code[((bits - MIN_EXP_BITS) >> BUCKET_SHIFT) as usize];
        while code < 255 && l >= self.thresholds[code as usize + 1] {
            code += 1;
        }
        code
    }

    /// The code at each bucket's start (the mip path's branch-free encoder shares it).
    pub(crate) fn bucket_codes(&self) -> &[u8] {
        &self.bucket_code
    }

    /// The exact decision thresholds (the smallest f32 of each code).
    #[must_use]
    pub fn thresholds(&self) -> &[f32; 256] {
        &self.thresholds
    }
}

static ENCODE_U8: LazyLock<EncodeU8Table> = LazyLock::new(EncodeU8Table::build);

/// The shared 8-bit encode table.
#[must_use]
pub fn encode_u8_table() -> &'static EncodeU8Table {
    &ENCODE_U8
}

/// Linear light -> 8-bit sRGB code (table-driven, exact).
#[inline]
pub fn encode_u8(l: f32) -> u8 {
    ENCODE_U8.encode(l)
}

/// Linear light -> 16-bit sRGB code (exact curve; 16-bit output is rare enough
/// that a table would not pay for its 256 KiB).
#[inline]
#[must_use]
pub fn encode_u16(l: f32) -> u16 {
    encode_u16_exact(l)
}

/// Linear value -> n-bit unorm code, round to nearest, clamped (for linear data).
#[inline]
#[must_use]
pub fn unorm_u8(v: f32) -> u8 {
    unorm(v, 255.0) as u8
}

/// quantize's result without its branches, so that loops of it compile to
/// vector code (tested against quantize): v * max + 0.5 clamped to [0, max]
/// (NaN to 0), then truncated, which is the floor of a positive value.
#[inline(always)]
fn unorm(v: f32, max: f64) -> i32 {
    let t = v as f64 * max + 0.5;
    let t = if t > 0.0 { t } else { 0.0 };
    let t = if t < max { t } else { max };
    // SAFETY: t is in [0, 65535], which i32 holds (the cast takes no saturation steps, which stop vectorizing)
    unsafe { t.to_int_unchecked::<i32>() }
}

/// Linear value -> 16-bit unorm code, round to nearest, clamped.
#[inline]
#[must_use]
pub fn unorm_u16(v: f32) -> u16 {
    unorm(v, 65535.0) as u16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unorm_codes_are_the_branchy_quantizer() {
        // specials, every 4099th f32 bit pattern up to 1.1, and 64 ulps around each rounding boundary
        let mut values = vec![f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.0, 0.0, f32::MIN_POSITIVE, 1.0, -1.0, 2.0];
        values.extend((0..=1.1f32.to_bits()).step_by(4099).map(f32::from_bits));
        let near = |b: f64| (-64..=64).map(move |d: i32| f32::from_bits(((b as f32).to_bits() as i32 + d) as u32));
        let mut v8 = values.clone();
        v8.extend((0..256).flat_map(|k| near((k as f64 + 0.5) / 255.0)));
        for v in v8 {
            assert_eq!(unorm_u8(v), quantize(v as f64, 255.0) as u8, "{v:e}");
        }
        values.extend((0..65536).step_by(7).flat_map(|k| near((k as f64 + 0.5) / 65535.0)));
        for v in values {
            assert_eq!(unorm_u16(v), quantize(v as f64, 65535.0) as u16, "{v:e}");
        }
    }

    #[test]
    fn curve_is_continuous_at_the_breakpoint() {
        // the two pieces meet within the standard's rounding of its constants
        let a = 0.04045 / 12.92;
        let b = ((0.04045f64 + 0.055) / 1.055).powf(2.4);
        assert!((a - b).abs() < 1e-7, "{a} vs {b}");
        assert_eq!(decode_exact(0.0), 0.0);
        assert!((decode_exact(1.0) - 1.0).abs() < 1e-15);
        assert!((encode_exact(1.0) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn every_8bit_code_round_trips() {
        for c in 0..=255u8 {
            assert_eq!(encode_u8_exact(decode_u8(c)), c);
            assert_eq!(encode_u8(decode_u8(c)), c, "table encoder, code {c}");
        }
    }

    #[test]
    fn every_16bit_code_round_trips() {
        for c in 0..=65535u16 {
            assert_eq!(encode_u16(decode_u16(c)), c, "code {c}");
        }
    }

    #[test]
    fn table_encoder_matches_exact_encoder() {
        let table = encode_u8_table();
        // Both encoders are monotone step functions of the f32 input, so they are
        // equal everywhere iff they agree on both sides of every step of either.
        for k in 1..256 {
            let t = table.thresholds()[k];
            for x in [f32::from_bits(t.to_bits() - 1), t, f32::from_bits(t.to_bits() + 1)] {
                assert_eq!(table.encode(x), encode_u8_exact(x), "at {x:e} near code {k}");
            }
            assert_eq!(encode_u8_exact(t) as usize, k);
            assert_eq!(encode_u8_exact(f32::from_bits(t.to_bits() - 1)) as usize, k - 1);
        }
        // and on a dense sweep of every 97th float in [0, 1.5] plus special values
        let mut bits = 0u32;
        while bits <= 1.5f32.to_bits() {
            let x = f32::from_bits(bits);
            assert_eq!(table.encode(x), encode_u8_exact(x), "at {x:e}");
            bits += 97;
        }
        for x in [f32::NAN, -0.0, -1.0, f32::INFINITY, f32::NEG_INFINITY, 1.0, 2.0, f32::MIN_POSITIVE] {
            assert_eq!(table.encode(x), encode_u8_exact(x), "at {x}");
        }
    }
}
