//! Irradiance at a surface point: direct light from point, spot,
//! directional and rectangle lights by next-event estimation (shadow rays),
//! sky and emissive surfaces by cosine-sampled rays, and N diffuse bounces
//! by path tracing with the same next-event estimation at every vertex.
//! An environment-map sky is also sampled by its own distribution (`sky`)
//! with a shadow ray at every vertex; that sample and the cosine ray's miss
//! are weighed by the power heuristic, so a small bright sun converges like
//! a directional light and the mean stays the same.
//!
//! With cosine sampling (pdf cos / pi) one direction w estimates
//! E = pi L_in(w); at a diffuse hit x, L_in = Le(x) + rho(x) / pi E(x), so a
//! path carries throughput rho per bounce and
//! E(p) = D(p) + pi L_sky (miss) or pi Le(x) + rho(x) E(x) (hit).
//! Rectangle lights are not geometry: only next-event estimation sees them,
//! so nothing is counted twice.

use glam::{Vec2, Vec3};

use super::sample::{Rng, SphericalRect, cosine_hemisphere};
use super::sky::{SkyDistribution, SkySampling, power_heuristic};
use super::trace::{Tracer, inset, interpolate_point, offset_origin};
use crate::scene::{Light, Scene, SceneMesh};

/// Shadow rays stop this fraction short of the light, so geometry that
/// touches a light does not shadow it (relative, so scale-free).
const SHADOW_SHORTEN: f32 = 1e-4;

/// All scene triangles in world space with their materials.
pub struct World<'a> {
    pub tracer: Tracer,
    pub pos: Vec<[Vec3; 3]>,
    /// Unit geometric normal (zero for a degenerate triangle).
    pub ng: Vec<Vec3>,
    /// Vertex normals (the geometric one three times when the mesh has none).
    pub ns: Vec<[Vec3; 3]>,
    /// Scene mesh of each triangle.
    pub mesh: Vec<u32>,
    /// First world triangle of each scene mesh.
    pub first: Vec<u32>,
    /// The scene meshes, for their materials.
    pub meshes: &'a [SceneMesh],
    pub two_sided: Vec<bool>,
    pub lights: Vec<Light>,
    pub sky: Vec3,
    /// The sky's environment map, scaled by `sky`.
    pub sky_map: Option<crate::env::Source<'a>>,
    /// Importance sampling of `sky_map` (None: cosine rays only).
    pub sky_distribution: Option<SkyDistribution>,
    pub bounces: u32,
}

impl<'a> World<'a> {
    pub fn new(scene: &'a Scene, sky_sampling: SkySampling) -> World<'a> {
        let (mut pos, mut ng, mut ns, mut mesh, mut first) = (vec![], vec![], vec![], vec![], vec![]);
        for (mi, m) in scene.meshes.iter().enumerate() {
            first.push(pos.len() as u32);
            for t in &m.mesh.triangles {
                let p = t.map(|i| m.mesh.positions[i as usize]);
                let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
                let vn = match &m.mesh.normals {
                    Some(vn) => t.map(|i| vn[i as usize]),
                    None => [n; 3],
                };
                pos.push(p);
                ng.push(n);
                ns.push(vn);
                mesh.push(mi as u32);
            }
        }
        let sky_map = scene.sky_map.as_ref().map(|m| m.source());
        let sky_distribution = match (&sky_map, sky_sampling) {
            (Some(src), SkySampling::Mis) => SkyDistribution::new(src, scene.sky),
            _ => None,
        };
        World {
            tracer: Tracer::new(&pos),
            pos,
            ng,
            ns,
            mesh,
            first,
            meshes: &scene.meshes,
            two_sided: scene.meshes.iter().map(|m| m.two_sided).collect(),
            lights: scene.lights.clone(),
            sky: scene.sky,
            sky_map,
            sky_distribution,
            bounces: scene.settings.bounces,
        }
    }

    /// Sky radiance arriving from direction `w` (travelling along -w).
    pub fn sky_radiance(&self, w: Vec3) -> Vec3 {
        let Some(src) = &self.sky_map else { return self.sky };
        let mut px = [0f32; 4];
        let c = src.channels().min(4);
        src.sample(w, &mut px[..c]);
        let rgb = if c < 3 { Vec3::splat(px[0]) } else { Vec3::new(px[0], px[1], px[2]) };
        if rgb.is_finite() { rgb * self.sky } else { Vec3::ZERO }
    }

    /// Diffuse albedo of scene mesh `m` at barycentrics `b` of world triangle `t`.
    pub fn albedo_at(&self, m: usize, t: u32, b: [f32; 3]) -> Vec3 {
        self.meshes[m].albedo_at((t - self.first[m]) as usize, b)
    }

    /// Emitted radiance of scene mesh `m` at barycentrics `b` of world triangle `t`.
    pub fn emission_at(&self, m: usize, t: u32, b: [f32; 3]) -> Vec3 {
        self.meshes[m].emission_at((t - self.first[m]) as usize, b)
    }

    /// A surface point on world triangle `t` at barycentrics `b`, facing `toward`
    /// (for two-sided surfaces: the side a ray came from), or None if degenerate.
    pub fn surface(&self, t: u32, b: [f32; 3], toward: Option<Vec3>) -> Option<Surface> {
        let ti = t as usize;
        let mut ng = self.ng[ti];
        if ng == Vec3::ZERO {
            return None;
        }
        let (p, err) = interpolate_point(&self.pos[ti], b);
        let n = &self.ns[ti];
        let mut ns = (n[0] * b[0] + n[1] * b[1] + n[2] * b[2]).normalize_or_zero();
        if let Some(w) = toward
            && w.dot(ng) < 0.0
        {
            ng = -ng;
            ns = -ns;
        }
        // a shading normal bent past the surface is not usable
        if ns.dot(ng) <= 0.0 {
            ns = ng;
        }
        Some(Surface { p, err, ng, ns })
    }

    /// Direct irradiance at `s` from the lights (not sky or emitters), with
    /// one sample point per rectangle light drawn from `rect_u` (in [0, 1)^2).
    pub fn direct(&self, s: &Surface, rect_u: &mut dyn FnMut(usize) -> Vec2, rays: &mut u64) -> Vec3 {
        let mut e = Vec3::ZERO;
        for (k, light) in self.lights.iter().enumerate() {
            let c = match *light {
                Light::Point { position, intensity } => {
                    self.point(s, position, rays).map(|(cos, r2)| intensity * cos / r2)
                }
                Light::Spot { position, direction, intensity, inner, outer } => {
                    self.point(s, position, rays).and_then(|(cos, r2)| {
                        let l = (position - s.p).normalize();
                        let f = spot_falloff(-l.dot(direction), inner, outer);
                        (f > 0.0).then(|| intensity * (f * cos / r2))
                    })
                }
                Light::Directional { direction, irradiance } => {
                    let l = -direction;
                    let cos = s.ns.dot(l);
                    if cos <= 0.0 || s.ng.dot(l) <= 0.0 {
                        None
                    } else {
                        *rays += 1;
                        let o = offset_origin(s.p, s.err, s.ng, l);
                        (!self.tracer.occluded(o, l, f32::INFINITY)).then(|| irradiance * cos)
                    }
                }
                Light::Rect { corner, edge_u, edge_v, radiance, two_sided } => {
                    let u = rect_u(k);
                    let cross = edge_u.cross(edge_v);
                    let area = cross.length();
                    let nl = cross / area;
                    // uniform in solid angle when the rectangle allows it, else by area
                    let sr = SphericalRect::new(corner, edge_u, edge_v, s.p);
                    let q = match &sr {
                        Some(sr) => sr.sample(u),
                        None => corner + edge_u * u.x + edge_v * u.y,
                    };
                    let d = q - s.p;
                    let r2 = d.length_squared();
                    let dist = r2.sqrt();
                    let l = d / dist;
                    let cos = s.ns.dot(l);
                    let mut cos_l = -nl.dot(l);
                    if two_sided {
                        cos_l = cos_l.abs();
                    }
                    if r2 > 0.0 && r2.is_finite() && cos > 0.0 && s.ng.dot(l) > 0.0 && cos_l > 0.0 {
                        *rays += 1;
                        let o = offset_origin(s.p, s.err, s.ng, l);
                        let tmax = (q - o).length() * (1.0 - SHADOW_SHORTEN);
                        // pdf 1 / solid angle, or 1 / area with the area-to-solid-angle term
                        let g = match &sr {
                            Some(sr) => cos * sr.solid_angle as f32,
                            None => cos * cos_l / r2 * area,
                        };
                        (!self.tracer.occluded(o, l, tmax)).then(|| radiance * g)
                    } else {
                        None
                    }
                }
            };
            if let Some(c) = c
                && c.is_finite()
            {
                e += c;
            }
        }
        e
    }

    /// The sky-distribution half of the sky estimate at `s` from `u`: L cos / pdf
    /// for an unshadowed direction, times its power-heuristic weight against the
    /// cosine lobe (whose half is the weighted miss of the hemisphere ray).
    fn sky_sample(&self, s: &Surface, dist: &SkyDistribution, u: Vec2, rays: &mut u64) -> Vec3 {
        let smp = dist.sample(u);
        let w = smp.w;
        let cos = s.ns.dot(w);
        if cos <= 0.0 || s.ng.dot(w) <= 0.0 || smp.pdf <= 0.0 || !smp.pdf.is_finite() {
            return Vec3::ZERO;
        }
        *rays += 1;
        let o = offset_origin(s.p, s.err, s.ng, w);
        if self.tracer.occluded(o, w, f32::INFINITY) {
            return Vec3::ZERO;
        }
        let weight = power_heuristic(smp.pdf, cos / std::f32::consts::PI);
        let c = self.sky_radiance(w) * (cos * weight / smp.pdf);
        if c.is_finite() { c } else { Vec3::ZERO }
    }

    /// (cos at the surface, r^2) for an unshadowed point light at `position`.
    fn point(&self, s: &Surface, position: Vec3, rays: &mut u64) -> Option<(f32, f32)> {
        let d = position - s.p;
        let r2 = d.length_squared();
        if r2 == 0.0 || !r2.is_finite() {
            return None; // the light sits on the point: cos is 0 there
        }
        let l = d / r2.sqrt();
        let cos = s.ns.dot(l);
        if cos <= 0.0 || s.ng.dot(l) <= 0.0 {
            return None;
        }
        *rays += 1;
        let o = offset_origin(s.p, s.err, s.ng, l);
        let tmax = (position - o).length() * (1.0 - SHADOW_SHORTEN);
        (!self.tracer.occluded(o, l, tmax)).then_some((cos, r2))
    }

    /// Irradiance estimate at `s` from one path: `first_dir` and `rect_u` give
    /// the first vertex's (stratified) numbers, `rng` the rest.
    pub fn irradiance(
        &self,
        s: &Surface,
        first_dir: Vec2,
        rect_u: &mut dyn FnMut(usize) -> Vec2,
        rng: &mut Rng,
        ao_distance: f32,
        rays: &mut u64,
    ) -> PathResult {
        let mut out = PathResult { e: Vec3::ZERO, back_face: false, occluded: false };
        let mut e = Vec3::ZERO;
        let mut throughput = Vec3::ONE;
        let mut s = *s;
        let mut depth = 0;
        let sky_key = self.lights.len();
        loop {
            e += throughput
                * if depth == 0 { self.direct(&s, rect_u, rays) } else { self.direct(&s, &mut |_| rng.vec2(), rays) };
            if let Some(dist) = &self.sky_distribution {
                let u = if depth == 0 { rect_u(sky_key) } else { rng.vec2() };
                e += throughput * self.sky_sample(&s, dist, u, rays);
            }
            let u = if depth == 0 { first_dir } else { rng.vec2() };
            let w = cosine_hemisphere(s.ns, u);
            if w.dot(s.ng) <= 0.0 {
                break; // below the true surface: no light from there
            }
            *rays += 1;
            let o = offset_origin(s.p, s.err, s.ng, w);
            let Some(hit) = self.tracer.closest(o, w, f32::INFINITY) else {
                let weight = match &self.sky_distribution {
                    Some(dist) => power_heuristic(s.ns.dot(w).max(0.0) / std::f32::consts::PI, dist.pdf(w)),
                    None => 1.0,
                };
                let c = throughput * (std::f32::consts::PI * weight) * self.sky_radiance(w);
                if c.is_finite() {
                    e += c;
                }
                break;
            };
            let ti = hit.triangle as usize;
            let m = self.mesh[ti] as usize;
            if depth == 0 && hit.t < ao_distance {
                out.occluded = true;
            }
            let back = self.ng[ti].dot(w) > 0.0;
            if back && !self.two_sided[m] {
                if depth == 0 {
                    out.back_face = true;
                }
                break; // back faces are black
            }
            e += throughput * std::f32::consts::PI * self.emission_at(m, hit.triangle, hit.bary);
            if depth == self.bounces {
                break;
            }
            throughput *= self.albedo_at(m, hit.triangle, hit.bary);
            if throughput == Vec3::ZERO {
                break;
            }
            let Some(next) = self.surface(hit.triangle, inset(hit.bary, 1e-4), Some(-w)) else { break };
            s = next;
            depth += 1;
        }
        out.e = e;
        out
    }
}

/// What one path found.
#[derive(Debug, Clone, Copy)]
pub struct PathResult {
    /// Irradiance estimate (W/m^2).
    pub e: Vec3,
    /// The first hemisphere ray hit a back face.
    pub back_face: bool,
    /// The first hemisphere ray hit something within the AO distance.
    pub occluded: bool,
}

/// A shading point.
#[derive(Debug, Clone, Copy)]
pub struct Surface {
    pub p: Vec3,
    /// Per-axis bound on the rounding error of `p`.
    pub err: Vec3,
    /// Unit geometric normal, on the side being lit.
    pub ng: Vec3,
    /// Unit shading normal, same side as `ng`.
    pub ns: Vec3,
}

/// Spot-light factor for a direction `cos_axis` off the axis: 1 inside the
/// inner cone, 0 outside the outer, smoothstep in cos between.
pub fn spot_falloff(cos_axis: f32, inner: f32, outer: f32) -> f32 {
    let (ci, co) = (inner.cos(), outer.cos());
    if cos_axis >= ci {
        return 1.0;
    }
    if cos_axis <= co || ci <= co {
        return 0.0;
    }
    let t = (cos_axis - co) / (ci - co);
    t * t * (3.0 - 2.0 * t)
}
