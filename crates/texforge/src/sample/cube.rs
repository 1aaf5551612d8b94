//! Cube-map lookups: Greene's faces (docs/conventions.md, "Cube maps"), the
//! face coordinates' screen derivatives by the chain rule, and a [`Texels`]
//! source per face that reads the neighbouring faces past its edges, so that
//! every footprint filter is seamless across them.
//!
//! Past an edge a texel is the neighbour's texel under the centre's point on
//! the face's extended plane (central projection: the plane point
//! `M + a S + b T` is a direction, which selects a face and a texel of it,
//! the nearest). For the one-texel border that is the neighbour's texel
//! just across the edge, as `env::BorderedCube` fills it. A texel past both
//! edges of a corner, diagonally next to the face, is the average of the three
//! texels that meet at the cube's vertex (the face's corner texel and the two
//! across its edges), as `BorderedCube` and Vulkan's seamless filtering do;
//! texels farther out past both edges (wide footprints only) follow the
//! central projection again. The sampler's address modes do not apply.

use glam::Vec3;

use super::direction::clamp_derivative;
use super::footprint::{Chain, Texels, quad_by_texels};
use super::lookup::filter;
use super::state::Sampler;
use super::texture::{Level, Plane, SampledTexture};
use crate::env::Face;

type V3 = [f64; 3];

#[inline]
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The face's (M, S, T) of `Face::basis` in f64 (unit axis vectors: exact).
#[inline]
fn axes(face: Face) -> (V3, V3, V3) {
    let (m, s, t) = face.basis();
    let f = |v: Vec3| v.to_array().map(f64::from);
    (f(m), f(s), f(t))
}

/// The face that `d` selects, by `Face::of` (major axis, ties z over y over x).
#[inline]
fn face_of(d: V3) -> Face {
    Face::of(Vec3::new(d[0] as f32, d[1] as f32, d[2] as f32))
}

/// The filtered lookup of direction `dir` (non-zero, finite; f32 values
/// widened) with derivatives `dx`, `dy`: s = (sc / |rc| + 1) / 2 and t
/// likewise, ds/dx = (dsc/dx |rc| - sc d|rc|/dx) / (2 rc^2) (Vulkan's
/// cube-map derivatives), then the sampler's footprint in that face's texels.
pub(crate) fn sample(texture: &SampledTexture, chain: &Chain, s: &Sampler, dir: V3, dx: V3, dy: V3) -> [f32; 4] {
    let face = face_of(dir);
    let (m, sa, ta) = axes(face);
    // |rc| = d . M > 0: the major component of a non-zero direction
    let rc = dot(dir, m);
    let (sc, tc) = (dot(dir, sa), dot(dir, ta));
    let (u, v) = (0.5 * (sc / rc + 1.0), 0.5 * (tc / rc + 1.0));
    // f64 holds every quotient of f32 inputs; only the cast to f32 can overflow
    let deriv = |d: V3| {
        let (dsc, dtc, drc) = (dot(d, sa), dot(d, ta), dot(d, m));
        let r2 = rc * rc;
        [clamp_derivative(0.5 * (dsc * rc - sc * drc) / r2), clamp_derivative(0.5 * (dtc * rc - tc * drc) / r2)]
    };
    let texels = FaceTexels { texture, face };
    filter(&texels, chain, s, (u, v), deriv(dx), deriv(dy))
}

/// One face of a cube texture, every level, with its neighbours past the edges.
pub(crate) struct FaceTexels<'a> {
    pub texture: &'a SampledTexture,
    pub face: Face,
}

impl FaceTexels<'_> {
    #[inline]
    fn plane(&self, level: Level) -> &Plane {
        self.texture.plane(level, self.face.index())
    }

    /// Texel (x, y) of the face's extended plane at `level`: the nearest
    /// texel of the face its centre's direction selects.
    fn projected(&self, level: Level, x: i64, y: i64) -> [f32; 4] {
        let p = self.plane(level);
        let a = 2.0 * (x as f64 + 0.5) / f64::from(p.w) - 1.0;
        let b = 2.0 * (y as f64 + 0.5) / f64::from(p.h) - 1.0;
        let (m, sa, ta) = axes(self.face);
        let d: V3 = std::array::from_fn(|k| m[k] + a * sa[k] + b * ta[k]);
        let g = face_of(d);
        let (gm, gs, gt) = axes(g);
        let rc = dot(d, gm);
        let q = self.texture.plane(level, g.index());
        let (w, h) = (f64::from(q.w), f64::from(q.h));
        let gx = (0.5 * (dot(d, gs) / rc + 1.0) * w).floor().clamp(0.0, w - 1.0);
        let gy = (0.5 * (dot(d, gt) / rc + 1.0) * h).floor().clamp(0.0, h - 1.0);
        q.at(gx as usize, gy as usize)
    }
}

impl Texels for FaceTexels<'_> {
    #[inline]
    fn size(&self, level: Level) -> (u32, u32) {
        let p = self.plane(level);
        (p.w, p.h)
    }

    fn texel(&self, level: Level, x: i64, y: i64) -> [f32; 4] {
        let p = self.plane(level);
        let (w, h) = (i64::from(p.w), i64::from(p.h));
        let (in_x, in_y) = ((0..w).contains(&x), (0..h).contains(&y));
        if in_x && in_y {
            return p.at(x as usize, y as usize);
        }
        if in_x || in_y || !(x == -1 || x == w) || !(y == -1 || y == h) {
            return self.projected(level, x, y);
        }
        // the corner texel: the three texels meeting at the cube's vertex, averaged
        let (cx, cy) = (x.clamp(0, w - 1), y.clamp(0, h - 1));
        let (own, across_x, across_y) =
            (p.at(cx as usize, cy as usize), self.projected(level, x, cy), self.projected(level, cx, y));
        std::array::from_fn(|k| (own[k] + across_x[k] + across_y[k]) / 3.0)
    }

    #[inline]
    fn quad(&self, level: Level, x0: i64, y0: i64) -> [[f32; 4]; 4] {
        self.plane(level).block(x0, y0).unwrap_or_else(|| quad_by_texels(self, level, x0, y0))
    }
}
