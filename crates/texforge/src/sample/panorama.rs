//! Panorama lookups: lat-long and Blinn-Newell (u, v) of a direction
//! (docs/conventions.md, "Lat-long ... and Blinn-Newell"), their screen
//! derivatives by the chain rule of the same formulas, and a [`Texels`]
//! source that wraps in longitude and continues over the poles, so that the
//! footprint filters apply unchanged.
//!
//! Both maps are `u = atan2(p, q) / 2 pi + offset` (longitude, in [0, 1))
//! and `v = atan2(hypot(p, q), a) / pi` (the angle from the pole at row 0)
//! of three of the direction's components: (p, q, a) = (x, z, y), offset
//! 1/2, for lat-long; (y, x, -z), offset 0, for Blinn-Newell. atan2(0, 0) is 0.

use std::f64::consts::{PI, TAU};

use super::direction::clamp_derivative;
use super::footprint::{Chain, Texels, quad_by_texels};
use super::lookup::filter;
use super::state::Sampler;
use super::texture::{Level, Plane, SampledTexture};
use crate::env::Projection;

type V3 = [f64; 3];

/// (p, q, a) of `d` for `projection`, and the longitude offset.
#[inline]
fn frame(projection: Projection, d: V3) -> ([f64; 3], f64) {
    match projection {
        Projection::BlinnNewell => ([d[1], d[0], -d[2]], 0.0),
        // the sphere map never becomes a panorama (`into_panorama` refuses it)
        Projection::LatLong | Projection::Sphere => ([d[0], d[2], d[1]], 0.5),
    }
}

/// (u, v) of a direction and the derivatives of (u, v) along `dx` and `dy`, in f64.
///
/// du = (q dp - p dq) / (2 pi r^2) with r = hypot(p, q): it does not see the
/// seam where u jumps from 1 to 0, and it grows without bound at the poles,
/// where a footprint spans every longitude; it is clamped to one turn per
/// pixel (at r = 0 exactly: one turn, or zero when the derivative keeps
/// p = q = 0). dv = (a dr - r da) / (pi |d|^2) with dr = (p dp + q dq) / r,
/// and at r = 0 the rate |(dp, dq)| at which r grows off the pole.
fn coordinates(projection: Projection, dir: V3, dx: V3, dy: V3) -> ((f64, f64), [f32; 2], [f32; 2]) {
    let ([p, q, a], offset) = frame(projection, dir);
    let r2 = p * p + q * q;
    let r = r2.sqrt();
    let longitude = if r2 == 0.0 { 0.0 } else { p.atan2(q) };
    let mut u = longitude / TAU + offset;
    if u < 0.0 {
        u += 1.0;
    }
    if u >= 1.0 {
        u -= 1.0;
    }
    let v = r.atan2(a) / PI;
    let d2 = r2 + a * a;
    let deriv = |d: V3| {
        let ([dp, dq, da], _) = frame(projection, d);
        let du = if r2 > 0.0 {
            ((q * dp - p * dq) / (TAU * r2)).clamp(-1.0, 1.0)
        } else if dp != 0.0 || dq != 0.0 {
            1.0
        } else {
            0.0
        };
        let dr = if r > 0.0 { (p * dp + q * dq) / r } else { dp.hypot(dq) };
        let dv = (a * dr - r * da) / (PI * d2);
        [du as f32, clamp_derivative(dv)]
    };
    ((u, v), deriv(dx), deriv(dy))
}

/// The filtered lookup of direction `dir` (non-zero, finite) of a panorama.
pub(crate) fn sample(
    texture: &SampledTexture,
    chain: &Chain,
    s: &Sampler,
    projection: Projection,
    dir: V3,
    dx: V3,
    dy: V3,
) -> [f32; 4] {
    let (uv, du, dv) = coordinates(projection, dir, dx, dy);
    filter(&PanoramaTexels { texture }, chain, s, uv, du, dv)
}

/// A panorama's texels, any (x, y): x wraps (longitude); a row past the top
/// edge is the row as far below it on the other side of the pole, at the
/// opposite longitude (row -1 - y, column x + w/2), and likewise past the
/// bottom. On a level of odd width the opposite longitude of a texel centre
/// falls on the boundary of two texels: their average (the linear
/// interpolation there) is read.
pub(crate) struct PanoramaTexels<'a> {
    pub texture: &'a SampledTexture,
}

impl PanoramaTexels<'_> {
    #[inline]
    fn plane(&self, level: Level) -> &Plane {
        self.texture.plane(level, 0)
    }
}

impl Texels for PanoramaTexels<'_> {
    #[inline]
    fn size(&self, level: Level) -> (u32, u32) {
        let p = self.plane(level);
        (p.w, p.h)
    }

    fn texel(&self, level: Level, x: i64, y: i64) -> [f32; 4] {
        let p = self.plane(level);
        let (w, h) = (i64::from(p.w), i64::from(p.h));
        let x = x.rem_euclid(w);
        // bands of h rows: the even ones read the map as it is, the odd ones over a pole
        let (band, row) = (y.div_euclid(h), y.rem_euclid(h));
        if band.rem_euclid(2) == 0 {
            return p.at(x as usize, row as usize);
        }
        let row = (h - 1 - row) as usize;
        let x0 = (x + w / 2) % w;
        if w % 2 == 0 {
            return p.at(x0 as usize, row);
        }
        let (a, b) = (p.at(x0 as usize, row), p.at(((x0 + 1) % w) as usize, row));
        std::array::from_fn(|k| 0.5 * (a[k] + b[k]))
    }

    #[inline]
    fn quad(&self, level: Level, x0: i64, y0: i64) -> [[f32; 4]; 4] {
        self.plane(level).block(x0, y0).unwrap_or_else(|| quad_by_texels(self, level, x0, y0))
    }
}
