//! Ray casting against all scene triangles: an obvhs CWBVH (8-wide
//! compressed BVH, PLOC build) for traversal, and our own watertight
//! ray-triangle test (Woop, Benthin, Wald 2013, as in pbrt) so rays cannot
//! slip through shared edges, which obvhs' Moller-Trumbore test allows.
//!
//! Ray origins are offset off the surface by a bound on the floating-point
//! error of the point (pbrt's `OffsetRayOrigin`), not by a fixed epsilon, so
//! the same scene at scale 1e-3 or 1e4 behaves the same.

use std::time::Duration;

use glam::{Vec3, Vec3A};
use obvhs::{BvhBuildParams, cwbvh::CwBvh, ray::Ray, triangle::Triangle};

/// gamma(n) = n eps / (1 - n eps), eps = 2^-24 (pbrt's error-bound factor).
pub fn gamma(n: i32) -> f32 {
    let e = f32::EPSILON * 0.5 * n as f32;
    e / (1.0 - e)
}

/// The point b0 p0 + b1 p1 + b2 p2 and a bound on its absolute rounding error per axis.
pub fn interpolate_point(p: &[Vec3; 3], b: [f32; 3]) -> (Vec3, Vec3) {
    let terms = [p[0] * b[0], p[1] * b[1], p[2] * b[2]];
    let point = terms[0] + terms[1] + terms[2];
    let err = (terms[0].abs() + terms[1].abs() + terms[2].abs()) * gamma(7);
    (point, err)
}

/// Barycentrics moved towards the centroid by `e` of the triangle. A point
/// exactly on a triangle's edge can sit on the crease of a closed mesh: its
/// origin is offset off its own face but still lies in the neighbour's
/// plane, and rays leak out through the crease. Texel sample points use 1e-5
/// (a position bias far below the noise), path vertices 1e-4 (they are
/// random anyway, and hits crowd towards creases).
pub fn inset(b: [f32; 3], e: f32) -> [f32; 3] {
    b.map(|w| w.max(0.0) * (1.0 - 3.0 * e) + e)
}

fn next_up(v: f32) -> f32 {
    v.next_up()
}
fn next_down(v: f32) -> f32 {
    v.next_down()
}

/// Move `p` (with per-axis error bound `err`) along the unit geometric normal
/// `ng` to the side `w` points to, far enough that a ray leaving along `w`
/// cannot re-hit the surface it starts on, then round away once more.
pub fn offset_origin(p: Vec3, err: Vec3, ng: Vec3, w: Vec3) -> Vec3 {
    let d = ng.abs().dot(err);
    let mut off = ng * d;
    if w.dot(ng) < 0.0 {
        off = -off;
    }
    let mut po = p + off;
    for i in 0..3 {
        if off[i] > 0.0 {
            po[i] = next_up(po[i]);
        } else if off[i] < 0.0 {
            po[i] = next_down(po[i]);
        }
    }
    po
}

/// The first intersection along a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Index into the triangle list the tracer was built from.
    pub triangle: u32,
    pub t: f32,
    /// Barycentrics of the hit (weights of vertices 0, 1, 2).
    pub bary: [f32; 3],
}

/// A ray prepared for the watertight test: permuted axes and shear.
struct Prepared {
    origin: Vec3A,
    k: [usize; 3],
    shear: Vec3A,
}

impl Prepared {
    fn new(origin: Vec3, dir: Vec3) -> Self {
        let a = dir.abs();
        let kz = if a.x > a.y {
            if a.x > a.z { 0 } else { 2 }
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let kx = (kz + 1) % 3;
        let ky = (kx + 1) % 3;
        let dz = dir[kz];
        Prepared { origin: origin.into(), k: [kx, ky, kz], shear: Vec3A::new(-dir[kx] / dz, -dir[ky] / dz, 1.0 / dz) }
    }

    /// Watertight intersection with (p0, p1, p2) in (0, tmax); returns (t, barycentrics).
    #[inline(always)]
    fn intersect(&self, tri: &[Vec3A; 3], tmax: f32) -> Option<(f32, [f32; 3])> {
        let [kx, ky, kz] = self.k;
        let s = self.shear;
        let rel = tri.map(|p| p - self.origin);
        let px = rel.map(|p| p[kx] + s.x * p[kz]);
        let py = rel.map(|p| p[ky] + s.y * p[kz]);
        let mut e0 = px[1] * py[2] - py[1] * px[2];
        let mut e1 = px[2] * py[0] - py[2] * px[0];
        let mut e2 = px[0] * py[1] - py[0] * px[1];
        if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
            // exactly on an edge in f32: decide in f64 so neighbours agree
            let (x, y) = (px.map(f64::from), py.map(f64::from));
            e0 = (x[1] * y[2] - y[1] * x[2]) as f32;
            e1 = (x[2] * y[0] - y[2] * x[0]) as f32;
            e2 = (x[0] * y[1] - y[0] * x[1]) as f32;
        }
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 {
            return None;
        }
        let pz = rel.map(|p| s.z * p[kz]);
        let t_scaled = e0 * pz[0] + e1 * pz[1] + e2 * pz[2];
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < tmax * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > tmax * det) {
            return None;
        }
        let inv = 1.0 / det;
        let t = t_scaled * inv;
        if t >= tmax || t <= 0.0 {
            return None;
        }
        Some((t, [e0 * inv, e1 * inv, e2 * inv]))
    }
}

/// A BVH over a fixed triangle list.
///
/// obvhs' node test clamps the entry distance to an absolute 1e-4
/// (`max(EPSILON)`), which drops hits closer than that: at scale 1e-3 that is
/// most hits, and even at scale 1 rays leaving a corner escape through it.
/// So the BVH lives in a copy of the scene scaled by a power of two that
/// brings its largest coordinate near 2^22; scaling by 2^k is exact in
/// floating point, so every test gives the same answer as in world space,
/// while 1e-4 there is ~1e-11 of the scene's size.
pub struct Tracer {
    bvh: CwBvh,
    /// Triangles (scaled) in BVH primitive order, for locality.
    tris: Vec<[Vec3A; 3]>,
    scale: f32,
}

impl Tracer {
    /// Build over `tris` (any order; degenerate triangles are kept and never hit).
    pub fn new(tris: &[[Vec3; 3]]) -> Self {
        let largest = tris.iter().flatten().map(|p| p.abs().max_element()).fold(0.0f32, f32::max);
        let exp = if largest > 0.0 { 22 - largest.log2().ceil() as i32 } else { 0 };
        let scale = 2f32.powi(exp.clamp(-100, 100));
        let tris: Vec<[Vec3; 3]> = tris.iter().map(|t| t.map(|p| p * scale)).collect();
        let obvhs_tris: Vec<Triangle> =
            tris.iter().map(|t| Triangle { v0: t[0].into(), v1: t[1].into(), v2: t[2].into() }).collect();
        if obvhs_tris.is_empty() {
            return Tracer { bvh: CwBvh::default(), tris: vec![], scale };
        }
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            &obvhs_tris,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let tris = bvh.primitive_indices.iter().map(|&i| tris[i as usize].map(Vec3A::from)).collect();
        Tracer { bvh, tris, scale }
    }

    /// The closest hit along `dir` (unit) from `origin` within (0, tmax).
    #[must_use]
    pub fn closest(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<Hit> {
        if self.tris.is_empty() {
            return None;
        }
        let (origin, tmax) = (origin * self.scale, tmax * self.scale);
        let prep = Prepared::new(origin, dir);
        let mut best: Option<(u32, f32, [f32; 3])> = None;
        let ray = Ray::new(origin.into(), dir.into(), 0.0, tmax);
        let mut hit = obvhs::ray::RayHit::none();
        self.bvh.ray_traverse(ray, &mut hit, |r, id| match prep.intersect(&self.tris[id], r.tmax) {
            Some((t, b)) => {
                best = Some((id as u32, t, b));
                t
            }
            None => f32::INFINITY,
        });
        best.map(|(id, t, bary)| Hit { triangle: self.bvh.primitive_indices[id as usize], t: t / self.scale, bary })
    }

    /// The closest hit by testing every triangle (a reference for the BVH).
    #[must_use]
    pub fn closest_brute(&self, origin: Vec3, dir: Vec3, tmax: f32) -> Option<Hit> {
        let (origin, mut tmax) = (origin * self.scale, tmax * self.scale);
        let prep = Prepared::new(origin, dir);
        let mut best: Option<Hit> = None;
        for (id, t) in self.tris.iter().enumerate() {
            if let Some((t, bary)) = prep.intersect(t, tmax) {
                tmax = t;
                best = Some(Hit { triangle: self.bvh.primitive_indices[id], t: t / self.scale, bary });
            }
        }
        best
    }

    /// Whether anything lies along `dir` (unit) from `origin` within (0, tmax).
    #[must_use]
    pub fn occluded(&self, origin: Vec3, dir: Vec3, tmax: f32) -> bool {
        if self.tris.is_empty() {
            return false;
        }
        let (origin, tmax) = (origin * self.scale, tmax * self.scale);
        let prep = Prepared::new(origin, dir);
        let ray = Ray::new(origin.into(), dir.into(), 0.0, tmax);
        !self.bvh.ray_traverse_miss(ray, |r, id| match prep.intersect(&self.tris[id], r.tmax) {
            Some((t, _)) => t,
            None => f32::INFINITY,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rays aimed exactly at the shared edge and vertex of a fan never pass through.
    #[test]
    fn watertight_on_shared_edges() {
        let c = Vec3::new(0.0, 0.0, 0.0);
        let ring: Vec<Vec3> = (0..8)
            .map(|i| (i as f32 * std::f32::consts::TAU / 8.0).sin_cos())
            .map(|(s, c)| Vec3::new(c, s, 0.0))
            .collect();
        let tris: Vec<[Vec3; 3]> = (0..8).map(|i| [c, ring[i], ring[(i + 1) % 8]]).collect();
        let tracer = Tracer::new(&tris);
        for i in 0..8 {
            for target in [c, ring[i] * 0.5, (ring[i] + ring[(i + 1) % 8]) * 0.25] {
                let origin = Vec3::new(0.3, -0.2, 2.0);
                let dir = (target - origin).normalize();
                let hit = tracer.closest(origin, dir, f32::INFINITY).expect("hit");
                let p = origin + dir * hit.t;
                assert!((p - target).length() < 1e-5, "{p} vs {target}");
                assert!(tracer.occluded(origin, dir, f32::INFINITY));
            }
        }
    }

    #[test]
    fn offset_origin_escapes_own_triangle_at_any_scale() {
        for scale in [1e-3f32, 1.0, 1e4] {
            let tri =
                [Vec3::new(0.1, 0.2, 0.3), Vec3::new(1.3, 0.25, 0.1), Vec3::new(0.2, 1.1, 0.7)].map(|p| p * scale);
            let ng = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
            let tracer = Tracer::new(&[tri]);
            for k in 0..200 {
                let b1 = (k as f32 * 0.618_034).fract() * 0.9;
                let b2 = (k as f32 * 0.414_213).fract() * (0.95 - b1);
                let (p, err) = interpolate_point(&tri, [1.0 - b1 - b2, b1, b2]);
                // grazing directions, both sides
                for side in [1.0f32, -1.0] {
                    let w = ((tri[1] - tri[0]).normalize() + ng * side * 1e-3).normalize();
                    let o = offset_origin(p, err, ng, w);
                    assert!(tracer.closest(o, w, f32::INFINITY).is_none(), "scale {scale} sample {k}");
                }
            }
        }
    }

    /// Rays from points near the edges of a closed box (hits at tiny t)
    /// always hit, and the BVH agrees with testing every triangle, at any scale.
    #[test]
    fn bvh_matches_brute_force_inside_a_box() {
        use crate::lightmap::sample::{Rng, cosine_hemisphere};
        for scale in [1e-3f32, 1.0, 1e4] {
            let mut tris = vec![];
            for axis in 0..3 {
                for sign in [-1.0f32, 1.0] {
                    let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
                    let corner = |s: f32, t: f32| {
                        let mut p = Vec3::ZERO;
                        p[axis] = sign;
                        p[a1] = s;
                        p[a2] = t;
                        p * scale
                    };
                    let (a, b, c, d) = (corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0));
                    tris.push([a, b, c]);
                    tris.push([a, c, d]);
                }
            }
            let tracer = Tracer::new(&tris);
            let mut rng = Rng::new(&[7]);
            for (ti, tri) in tris.iter().enumerate() {
                let ng0 = (tri[1] - tri[0]).cross(tri[2] - tri[0]).normalize();
                for _ in 0..3000 {
                    // points crowded towards the edges, but not on them (an
                    // edge point is on the neighbour face too, and may see out)
                    let mut crowd = || if rng.f32() < 0.5 { rng.f32().powi(8) } else { 1.0 - rng.f32().powi(8) };
                    let b1 = 1e-4 + (1.0 - 3e-4) * crowd();
                    let b2 = 1e-4 + (1.0 - 2e-4 - b1) * crowd();
                    let (p, err) = interpolate_point(tri, [1.0 - b1 - b2, b1, b2]);
                    // inwards: towards the centre
                    let ng = if ng0.dot(-p) > 0.0 { ng0 } else { -ng0 };
                    let w = cosine_hemisphere(ng, rng.vec2());
                    let o = offset_origin(p, err, ng, w);
                    let hit = tracer.closest(o, w, f32::INFINITY);
                    let brute = tracer.closest_brute(o, w, f32::INFINITY);
                    assert!(hit.is_some(), "scale {scale} triangle {ti}: ray from {p} along {w} escaped");
                    assert_eq!(hit.map(|h| h.t), brute.map(|h| h.t), "scale {scale}");
                    assert_ne!(hit.unwrap().triangle as usize, ti);
                }
            }
        }
    }
}
