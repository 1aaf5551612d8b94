//! What the resampling reads: a cube (with its seamless border) or a
//! panorama, looked up bilinearly in any direction (seamless across cube
//! faces, wrapping in longitude, continuing over the poles), and the
//! Jacobian of its texel coordinates that sizes each footprint.

use glam::Vec3;

use super::cube::{BorderedCube, CubeMap};
use super::dir::{Face, Projection};
use crate::image::Image;

/// A map to read from: a cube (with its seamless border) or a panorama.
pub enum Source<'a> {
    Cube(BorderedCube),
    Panorama { image: &'a Image, projection: Projection },
}

impl<'a> Source<'a> {
    #[must_use]
    pub fn cube(cube: &CubeMap) -> Source<'static> {
        Source::Cube(BorderedCube::new(cube))
    }
    #[must_use]
    pub fn panorama(image: &'a Image, projection: Projection) -> Self {
        Source::Panorama { image, projection }
    }

    #[must_use]
    pub fn channels(&self) -> usize {
        match self {
            Source::Cube(b) => b.channels(),
            Source::Panorama { image, .. } => image.channels(),
        }
    }

    /// Bilinear value in direction `d` (any non-zero length), `channels` values into `out`.
    #[inline]
    pub fn sample(&self, d: Vec3, out: &mut [f32]) {
        match self {
            Source::Cube(b) => b.sample(d, out),
            Source::Panorama { image, projection } => sample_panorama(image, *projection, d, out),
        }
    }

    /// J e: the change of the source's texel coordinates (x, y) for the small
    /// displacement `e` at direction `d` (unit); for a cube, in the face of `d`.
    #[must_use]
    pub fn texel_step(&self, d: Vec3, e: Vec3) -> (f32, f32) {
        match self {
            Source::Cube(b) => {
                let f = Face::of(d);
                let (m, s, t) = f.basis();
                let ma = d.dot(m);
                let (a, bb) = (d.dot(s) / ma, d.dot(t) / ma);
                let em = e.dot(m);
                let da = (e.dot(s) - a * em) / ma;
                let db = (e.dot(t) - bb * em) / ma;
                let k = 0.5 * b.size() as f32;
                (k * da, k * db)
            }
            Source::Panorama { image, projection } => {
                let (w, h) = (image.width() as f32, image.height() as f32);
                match projection {
                    Projection::LatLong | Projection::BlinnNewell => {
                        // frame (p, q, z): longitude atan2(p, q), colatitude atan2(|pq|, z)
                        let (p, q, z, ep, eq, ez) = if *projection == Projection::LatLong {
                            (d.x, d.z, d.y, e.x, e.z, e.y)
                        } else {
                            (d.y, d.x, -d.z, e.y, e.x, -e.z)
                        };
                        let r2 = p * p + q * q;
                        if r2 <= 1e-12 {
                            return (f32::INFINITY, 0.0);
                        }
                        let r = r2.sqrt();
                        let du = (q * ep - p * eq) / r2 / std::f32::consts::TAU * w;
                        let dr = (p * ep + q * eq) / r;
                        let dv = (z * dr - r * ez) / (r2 + z * z) / std::f32::consts::PI * h;
                        (du, dv)
                    }
                    Projection::Sphere => {
                        let (u0, v0) = projection.uv((d - 0.5 * e).normalize());
                        let (u1, v1) = projection.uv((d + 0.5 * e).normalize());
                        ((u1 - u0) * w, (v1 - v0) * h)
                    }
                }
            }
        }
    }
}

/// floor(x) as an integer without a libm call (the x86-64 baseline has no
/// rounding instruction); exact for |x| < 2^31.
#[inline]
pub(crate) fn floor_i32(x: f32) -> i32 {
    let i = x as i32;
    if (i as f32) > x { i - 1 } else { i }
}

/// Bilinear lookup in a panorama: longitude wraps, and a row beyond a pole
/// continues over it (the row at the pole, half a turn away) when the width
/// is even; the sphere map clamps to its edges.
#[inline]
pub(super) fn sample_panorama(image: &Image, projection: Projection, d: Vec3, out: &mut [f32]) {
    let (u, v) = projection.uv_fast(d);
    bilinear_panorama(image, projection, u * image.width() as f32 - 0.5, v * image.height() as f32 - 0.5, out)
}

/// [`sample_panorama`] at continuous coordinates (x, y) in texels, texel
/// centres at integers; x may lie less than a turn (w) beyond either side
/// (it wraps once).
#[inline]
pub(super) fn bilinear_panorama(image: &Image, projection: Projection, x: f32, y: f32, out: &mut [f32]) {
    let (w, h) = (image.width() as i32, image.height() as i32);
    let x = if projection == Projection::Sphere {
        x
    } else if x < -0.5 {
        x + w as f32
    } else if x >= w as f32 - 0.5 {
        x - w as f32
    } else {
        x
    };
    let (xi, yi) = (floor_i32(x), floor_i32(y));
    let (fx, fy) = (x - xi as f32, y - yi as f32);
    let (xi, yi) = (xi.clamp(-1, w - 1), yi.clamp(-1, h - 1));
    let (cols, rows) = if projection == Projection::Sphere {
        ([xi.max(0), (xi + 1).min(w - 1)], [yi.max(0), (yi + 1).min(h - 1)])
    } else {
        ([if xi < 0 { w - 1 } else { xi }, if xi + 1 >= w { 0 } else { xi + 1 }], [yi, yi + 1])
    };
    let half = if w % 2 == 0 { w / 2 } else { 0 };
    let c = image.channels();
    let data = image.data();
    // index of (column, row), continuing over the poles
    let at = |col: i32, row: i32| -> usize {
        let (col, row) = if row < 0 {
            ((col + half) % w, 0)
        } else if row >= h {
            ((col + half) % w, h - 1)
        } else {
            (col, row)
        };
        (row as usize * w as usize + col as usize) * c
    };
    let (i00, i10, i01, i11) = (at(cols[0], rows[0]), at(cols[1], rows[0]), at(cols[0], rows[1]), at(cols[1], rows[1]));
    for (k, o) in out.iter_mut().enumerate().take(c) {
        let top = data[i00 + k] + (data[i10 + k] - data[i00 + k]) * fx;
        let bot = data[i01 + k] + (data[i11 + k] - data[i01 + k]) * fx;
        *o = top + (bot - top) * fy;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_floor_matches_std() {
        for k in -4000..4000 {
            let x = k as f32 * 0.00137 - 0.5;
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
        }
    }
}
