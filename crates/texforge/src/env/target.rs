//! Where the resampling writes: one cube face or a whole panorama, with the
//! directions, area elements and local frames of its texels.

use glam::Vec3;
use rayon::prelude::*;

use super::dir::{Face, Projection};

/// An output surface: one cube face (with its basis), or a whole panorama.
#[derive(Debug, Clone, Copy)]
pub(super) enum Target {
    Face { n: u32, m: Vec3, s: Vec3, t: Vec3 },
    Panorama { projection: Projection, w: u32, h: u32 },
}

impl Target {
    pub(super) fn face(face: Face, n: u32) -> Target {
        let (m, s, t) = face.basis();
        Target::Face { n, m, s, t }
    }

    pub(super) fn size(self) -> (u32, u32) {
        match self {
            Target::Face { n, .. } => (n, n),
            Target::Panorama { w, h, .. } => (w, h),
        }
    }

    /// Direction at continuous texel coordinates (x, y), not normalized.
    #[inline]
    pub(super) fn point(self, x: f32, y: f32) -> Vec3 {
        match self {
            Target::Face { n, m, s, t } => {
                let k = 2.0 / n as f32;
                m + (x * k - 1.0) * s + (y * k - 1.0) * t
            }
            Target::Panorama { projection, w, h } => projection.dir(x / w as f32, y / h as f32),
        }
    }

    /// Direction at continuous texel coordinates (x, y), not normalized, and
    /// the area element dOmega / dx dy up to a constant (0 outside the map).
    #[inline]
    pub(super) fn dir_weight(self, x: f32, y: f32) -> (Vec3, f32) {
        match self {
            Target::Face { n, m, s, t } => {
                let k = 2.0 / n as f32;
                let p = m + (x * k - 1.0) * s + (y * k - 1.0) * t;
                let q = p.length_squared();
                (p, 1.0 / (q * q.sqrt()))
            }
            Target::Panorama { projection, w, h } => {
                let (u, v) = (x / w as f32, y / h as f32);
                let wgt = if projection.inside(u, v) { projection.area_weight(u, v) } else { 0.0 };
                (projection.dir(u, v), wgt)
            }
        }
    }

    /// True where (x, y) is part of the map (everywhere but outside the sphere map's disc).
    #[inline]
    pub(super) fn covers(self, x: f32, y: f32) -> bool {
        match self {
            Target::Face { .. } => true,
            Target::Panorama { projection, w, h } => projection.inside(x / w as f32, y / h as f32),
        }
    }

    /// The unit direction at the centre of texel (xf, yf) and the changes of
    /// the unit direction across the texel along x and along y.
    #[inline]
    pub(super) fn axes(self, xf: f32, yf: f32) -> (Vec3, Vec3, Vec3) {
        match self {
            Target::Face { n, m, s, t } => {
                let k = 2.0 / n as f32;
                let p = m + ((xf + 0.5) * k - 1.0) * s + ((yf + 0.5) * k - 1.0) * t;
                let inv = 1.0 / p.length();
                let d = p * inv;
                // d(p / |p|) = (dp - d (d . dp)) / |p|, with dp = k s or k t
                let ex = (s - d * d.dot(s)) * (inv * k);
                let ey = (t - d * d.dot(t)) * (inv * k);
                (d, ex, ey)
            }
            Target::Panorama { projection, w, h } => {
                // chords across the texel (the bilinear footprint's counts)
                let at = |x: f32, y: f32| projection.dir(x / w as f32, y / h as f32);
                let ex = at(xf + 1.0, yf + 0.5) - at(xf, yf + 0.5);
                let ey = at(xf + 0.5, yf + 1.0) - at(xf + 0.5, yf);
                (at(xf + 0.5, yf + 0.5), ex, ey)
            }
        }
    }

    /// The mean of the area element over a part of 1/nx x 1/ny texel around
    /// (x, y), relative to its value there, to second order (the first-order
    /// terms cancel; for the panoramas the factor is the same everywhere).
    #[inline]
    pub(super) fn part_mean(self, x: f32, y: f32, nx: u32, ny: u32) -> f32 {
        match self {
            Target::Face { n, .. } => {
                let k = 2.0 / n as f32;
                let (a, b) = (x * k - 1.0, y * k - 1.0);
                let q = 1.0 + a * a + b * b;
                let k2 = k * k / q;
                let (gx2, gy2) = (k2 * (-1.5 + 7.5 * a * a / q), k2 * (-1.5 + 7.5 * b * b / q));
                1.0 + (gx2 / (nx * nx) as f32 + gy2 / (ny * ny) as f32) / 12.0
            }
            Target::Panorama { .. } => 1.0,
        }
    }

    /// At continuous texel coordinates (x, y): the unit direction, its
    /// changes per texel along x and y (derivatives; chords for the sphere
    /// map), and the area element as in `dir_weight`.
    #[inline]
    pub(super) fn frame(self, x: f32, y: f32) -> (Vec3, Vec3, Vec3, f32) {
        match self {
            Target::Face { n, m, s, t } => {
                let k = 2.0 / n as f32;
                let p = m + (x * k - 1.0) * s + (y * k - 1.0) * t;
                let inv = 1.0 / p.length();
                let d = p * inv;
                // d(p / |p|) = (dp - d (d . dp)) / |p|, with dp = k s or k t
                let ex = (s - d * d.dot(s)) * (inv * k);
                let ey = (t - d * d.dot(t)) * (inv * k);
                (d, ex, ey, inv * inv * inv)
            }
            Target::Panorama { projection: Projection::LatLong, w, h } => {
                // the tangents of phi = 2 pi (u - 1/2) and theta = pi (1/2 - v), times the texel's steps
                let (u, v) = (x / w as f32, y / h as f32);
                let (sp, cp) = (std::f32::consts::TAU * (u - 0.5)).sin_cos();
                let (st, ct) = (std::f32::consts::PI * (0.5 - v)).sin_cos();
                let (kx, ky) = (std::f32::consts::TAU / w as f32, std::f32::consts::PI / h as f32);
                let d = Vec3::new(ct * sp, st, ct * cp);
                (d, Vec3::new(ct * cp, 0.0, -ct * sp) * kx, Vec3::new(st * sp, -ct, st * cp) * ky, ct.max(0.0))
            }
            Target::Panorama { projection: Projection::BlinnNewell, w, h } => {
                // phi = 2 pi u, rho = pi v
                let (u, v) = (x / w as f32, y / h as f32);
                let (sp, cp) = (std::f32::consts::TAU * u).sin_cos();
                let (sr, cr) = (std::f32::consts::PI * v).sin_cos();
                let (kx, ky) = (std::f32::consts::TAU / w as f32, std::f32::consts::PI / h as f32);
                let d = Vec3::new(sr * cp, sr * sp, -cr);
                (d, Vec3::new(-sr * sp, sr * cp, 0.0) * kx, Vec3::new(cr * cp, cr * sp, sr) * ky, sr.max(0.0))
            }
            Target::Panorama { projection, w, h } => {
                let at = |x: f32, y: f32| projection.dir(x / w as f32, y / h as f32);
                let ex = at(x + 0.5, y) - at(x - 0.5, y);
                let ey = at(x, y + 0.5) - at(x, y - 0.5);
                let (_, wgt) = self.dir_weight(x, y);
                (at(x, y), ex, ey, wgt)
            }
        }
    }
}

/// Every texel of `target` (`c` values each) from `texel(x, y, out)` at its
/// corner (x, y), rows in parallel; `out` starts at zero.
pub(super) fn render_texels(target: Target, c: usize, texel: impl Fn(f32, f32, &mut [f32]) + Sync) -> Vec<f32> {
    let (w, h) = target.size();
    let mut data = vec![0.0f32; w as usize * h as usize * c];
    data.par_chunks_mut(w as usize * c).enumerate().for_each(|(y, row)| {
        for (x, out) in row.chunks_exact_mut(c).enumerate() {
            texel(x as f32, y as f32, out);
        }
    });
    data
}
