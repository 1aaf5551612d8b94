//! The per-texel codec of the 8-bit path: alpha codes to values (a table),
//! rows of codes decoded and premultiplied, and the branch-free sRGB encoder
//! built on [`srgb`]'s table (its bucket layout, codes and exact thresholds).

use std::sync::LazyLock;

use crate::image::srgb::{self, BUCKET_SHIFT as SHIFT, MIN_EXP_BITS as LOW};

/// c / 255 for every code: the value io decodes linear alpha to (a table, not a division).
pub(crate) static ALPHA: LazyLock<[f32; 256]> = LazyLock::new(|| std::array::from_fn(|c| c as f32 / 255.0));

/// Linear light -> 8-bit sRGB code without a data-dependent branch: the
/// bucket of the value (exponent and top 8 mantissa bits) gives the code at
/// the bucket's start, and one comparison with the next code's exact
/// threshold finishes (a bucket is far narrower than a code, so it holds at
/// most one threshold). Built from the shared table's exact thresholds, so
/// it returns what [`srgb::encode_u8`] does for every f32 (tested).
pub(crate) struct Encoder {
    /// thresholds[k] = smallest f32 of code >= k, k = 1..=255; [256] = +inf.
    pub(crate) next: [f32; 257],
    /// The code at each bucket's start: the shared table's.
    bucket: &'static [u8],
    /// Per bucket, for the wide encoder's one gather: its code | (where the
    /// next code's threshold lies in the bucket, as an offset of bit
    /// patterns from the bucket's start, or 2^SHIFT when not in it) << 8.
    /// For positive floats the order of bit patterns is the order of values,
    /// so `offset(x) >= that` is `x >= next[code + 1]`.
    #[cfg(target_arch = "x86_64")]
    pub(crate) packed: Vec<i32>,
}

pub(crate) static ENCODER: LazyLock<Encoder> = LazyLock::new(|| {
    let table = srgb::encode_u8_table();
    let mut next = [f32::INFINITY; 257];
    next[..256].copy_from_slice(table.thresholds());
    let bucket = table.bucket_codes();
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
    pub(crate) fn encode(&self, l: f32) -> u8 {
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
pub(crate) fn alpha_code(v: f32) -> u8 {
    if v > 0.0 {
        if v >= 1.0 { 255 } else { (v as f64 * 255.0 + 0.5) as u8 }
    } else {
        0 // also NaN
    }
}

/// Decode one row of codes (sRGB colour, linear alpha) to linear f32, alpha premultiplied.
pub(crate) fn decode_row(codes: &[u8], out: &mut [f32], channels: usize) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
