//! Alpha-test coverage preservation: filtering shrinks the fraction of
//! texels that pass an alpha test (foliage thins out with distance); each
//! level's alpha is scaled so that the fraction above the threshold matches
//! level 0's, the scale found by bisection (as NVIDIA Texture Tools and
//! DirectXTex do).

use crate::image::{AlphaMode, Image};

/// The fraction of texels whose alpha, times `scale` and clamped to 1, is above `threshold`.
#[must_use]
pub fn alpha_coverage(image: &Image, threshold: f32, scale: f32) -> f64 {
    let c = image.channels();
    let passing = image.data().chunks_exact(c).filter(|px| (px[c - 1] * scale).min(1.0) > threshold).count();
    passing as f64 / image.texel_count().max(1) as f64
}

/// The alpha scale (in [0, 1024]) whose coverage is closest to `target`;
/// coverage is a non-decreasing step function of the scale, so bisection
/// on "coverage < target" finds the step, and the better side of it wins.
pub fn coverage_scale(image: &Image, threshold: f32, target: f64) -> f32 {
    let (mut lo, mut hi) = (0f32, 1024f32);
    if alpha_coverage(image, threshold, hi) < target {
        return hi;
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if alpha_coverage(image, threshold, mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    // hi reaches the target, lo falls short: take whichever is nearer
    let (cl, ch) = (alpha_coverage(image, threshold, lo), alpha_coverage(image, threshold, hi));
    if (target - cl).abs() < (ch - target).abs() { lo } else { hi }
}

/// Scale the alpha of `image` so its coverage at `threshold` is nearest `target`.
pub(super) fn keep_coverage(image: &mut Image, threshold: f32, target: f64) {
    let scale = coverage_scale(image, threshold, target);
    let c = image.channels();
    let premultiplied = image.alpha == AlphaMode::Premultiplied;
    for px in image.data_mut().chunks_exact_mut(c) {
        let a = px[c - 1];
        let scaled = (a * scale).min(1.0);
        if premultiplied && a > 0.0 {
            let k = scaled / a;
            for v in &mut px[..c - 1] {
                *v *= k;
            }
        }
        px[c - 1] = scaled;
    }
}
