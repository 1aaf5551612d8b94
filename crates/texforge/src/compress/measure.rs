//! The error a compressed texture costs, measured the way it is used:
//! colour in linear light (PSNR and the largest error), normal maps as
//! angles between unit normals (BC5's z rebuilt as a shader does), HDR as
//! relative error.

use crate::image::{Image, Semantic};

/// What [`measure`] found for one image.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Measured {
    /// Colour and data: PSNR in dB of linear values in [0, 1] (infinite when exact).
    pub psnr_db: f64,
    /// Colour and data: the largest absolute error of any channel, linear.
    pub max_error: f64,
    /// Normal maps: mean and largest angle between the normals, degrees.
    pub mean_angle_deg: f64,
    pub max_angle_deg: f64,
    /// HDR: RMS of |decoded - original| / max(original, 1e-3) over RGB.
    pub rms_relative: f64,
}

/// A normal from a texel of a map storing n * 0.5 + 0.5: z rebuilt from x and y
/// where the map has two channels (BC5), then normalized.
fn normal(t: &[f32]) -> [f64; 3] {
    let x = f64::from(t[0]) * 2.0 - 1.0;
    let y = f64::from(t[1]) * 2.0 - 1.0;
    let z = if t.len() >= 3 { f64::from(t[2]) * 2.0 - 1.0 } else { (1.0 - x * x - y * y).max(0.0).sqrt() };
    let len = (x * x + y * y + z * z).sqrt().max(1e-12);
    [x / len, y / len, z / len]
}

/// The error of `decoded` against `original` (same size; the channels both
/// have, the first `channels` of the original): by the original's semantic,
/// and `hdr` for float colour.
#[must_use]
pub fn measure(original: &Image, decoded: &Image, channels: usize, hdr: bool) -> Measured {
    let (co, cd) = (original.channels(), decoded.channels());
    let c = channels.min(co).min(cd);
    let mut m = Measured::default();
    let n = original.texel_count().max(1) as f64;
    if original.semantic == Semantic::NormalMap {
        let (mut sum, mut max) = (0f64, 0f64);
        for (a, b) in original.data().chunks_exact(co).zip(decoded.data().chunks_exact(cd)) {
            let (p, q) = (normal(&a[..co.min(3)]), normal(&b[..cd.min(3)]));
            let dot = (p[0] * q[0] + p[1] * q[1] + p[2] * q[2]).clamp(-1.0, 1.0);
            let angle = dot.acos().to_degrees();
            sum += angle;
            max = max.max(angle);
        }
        m.mean_angle_deg = sum / n;
        m.max_angle_deg = max;
        return m;
    }
    let (mut sq, mut max, mut rel) = (0f64, 0f64, 0f64);
    for (a, b) in original.data().chunks_exact(co).zip(decoded.data().chunks_exact(cd)) {
        for k in 0..c {
            let (x, y) = (f64::from(a[k]), f64::from(b[k]));
            let d = if hdr { y - x } else { y - x.clamp(0.0, 1.0) };
            sq += d * d;
            max = max.max(d.abs());
            if hdr {
                let r = d / x.abs().max(1e-3);
                rel += r * r;
            }
        }
    }
    let mse = sq / (n * c.max(1) as f64);
    m.psnr_db = if mse == 0.0 { f64::INFINITY } else { 10.0 * (1.0 / mse).log10() };
    m.max_error = max;
    if hdr {
        m.rms_relative = (rel / (n * c.max(1) as f64)).sqrt();
    }
    m
}
