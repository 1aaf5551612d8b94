//! The bench's own sRGB curve (IEC 61966-2-1, the piecewise function, in
//! f64) and its round-to-nearest codes: the reference of the sRGB and mip
//! sections, written apart from `texforge::image::srgb`.

/// Encoded value in [0, 1] -> linear light.
pub(crate) fn decode(c: f64) -> f64 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// Linear light in [0, 1] -> encoded value.
pub(crate) fn encode(l: f64) -> f64 {
    if l <= 0.003_130_8 { 12.92 * l } else { 1.055 * l.powf(1.0 / 2.4) - 0.055 }
}

/// The code of `l` (linear) with `max` + 1 levels: the exact curve, clamped
/// to [0, 1], rounded to nearest.
pub(crate) fn code(l: f64, max: f64) -> u32 {
    (encode(l.clamp(0.0, 1.0)) * max + 0.5).floor() as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_curve_is_continuous_and_inverts_itself() {
        // the two pieces meet at the break points (to the standard's 4-digit constants)
        assert!((0.04045 / 12.92 - ((0.04045f64 + 0.055) / 1.055).powf(2.4)).abs() < 1e-7);
        for c in 0..=255 {
            let v = c as f64 / 255.0;
            assert!((encode(decode(v)) - v).abs() < 1e-12, "{c}");
            assert_eq!(code(decode(v), 255.0), c);
        }
        assert_eq!((code(-1.0, 255.0), code(2.0, 65535.0)), (0, 65535));
    }
}
