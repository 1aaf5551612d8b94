//! A normal map on a lit ball (docs/preview.md): the ball's coverage from a
//! tessellated sphere through the rasterizer, its shading from the exact
//! ball under each sample's ray: the spherical mapping's (u, v) there, the
//! normal map's tangent-space normal turned into the ball's tangent frame,
//! and Blinn-Phong under one directional light.

use glam::DVec3;

use super::Shot;
use super::mirror::Ball;
use crate::error::{Error, Result};
use crate::raster::{self, Camera, Fragment, RenderOptions, Shader};
use crate::sample::{Kind, Lookup, SampledTexture, Sampler};

/// The lit-ball view: a unit ball at the origin seen along -Z, lit from the
/// upper left front; its normal map wraps twice around and once from pole
/// to pole (square texels at the equator).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LitView {
    pub width: u32,
    pub height: u32,
    pub ssaa: u32,
    /// The DirectX convention: the map's +Y points down the image (green flipped).
    pub y_down: bool,
}

impl Default for LitView {
    fn default() -> Self {
        LitView { width: 1280, height: 720, ssaa: 1, y_down: false }
    }
}

/// The light and the material (linear RGB, the same in every channel).
pub const LIGHT: [f64; 3] = [-0.45, 0.6, 0.66];
pub const ALBEDO: f64 = 0.6;
pub const AMBIENT: f64 = 0.08;
pub const SPECULAR: f64 = 0.25;
pub const SHININESS: f64 = 48.0;
/// The background, linear grey.
pub const BACKGROUND: f32 = 0.1;

impl LitView {
    /// The mirror ball's perspective camera: 3.2 units out on +Z, 45 degrees of vertical view.
    #[must_use]
    pub fn camera(&self) -> Camera {
        super::MirrorView { orthographic: false, ..super::MirrorView::default() }.camera()
    }
}

/// The ball's spherical mapping at unit point p: u = phi / 2 pi around +Y
/// (p = (sin theta cos phi, cos theta, -sin theta sin phi), u = 0 on +X,
/// u = 1/4 facing +Z), v = theta / pi from the +Y pole; and the tangent
/// frame there: T along +u (east), B up the image (north), T x B = p.
#[must_use]
pub fn ball_frame(p: DVec3) -> ([f64; 2], DVec3, DVec3) {
    let phi = (-p.z).atan2(p.x).rem_euclid(std::f64::consts::TAU);
    let theta = p.y.clamp(-1.0, 1.0).acos();
    let (sp, cp) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let t = DVec3::new(-sp, 0.0, -cp);
    let b = DVec3::new(-ct * cp, st, ct * sp);
    ([phi / std::f64::consts::TAU, theta / std::f64::consts::PI], t, b)
}

/// Blinn-Phong of normal `n` (unit) seen along `e` (unit, from the eye), under [`LIGHT`]:
/// albedo (ambient + max(0, n.l)) + specular max(0, n.h)^shininess where the
/// geometric normal `g` faces the light.
#[must_use]
pub fn blinn_phong(n: DVec3, g: DVec3, e: DVec3) -> f64 {
    let l = DVec3::from(LIGHT).normalize();
    let h = (l - e).normalize();
    let diffuse = n.dot(l).max(0.0);
    let specular = if g.dot(l) > 0.0 { n.dot(h).max(0.0).powf(SHININESS) } else { 0.0 };
    ALBEDO * (AMBIENT + diffuse) + SPECULAR * specular
}

/// What perturbs the lit ball's normals.
#[derive(Debug, Clone, Copy)]
pub enum Surface<'a> {
    /// The ball's own normals.
    Plain,
    /// A tangent-space normal map, n * 0.5 + 0.5 in RGB.
    Normals(&'a SampledTexture),
    /// Bump mapping at render time (Blinn 1978) from a height map in its
    /// first channel: the tangent-space normal normalize(-s dh/dx, -s dh/dy, 1)
    /// with dh/dx, dh/dy central differences of the map's own lookups one
    /// texel either side (x right, y up the image), `slope` (s) as
    /// `normal::NormalParams::scale` means it: the normals `texforge normal
    /// --operator central` stores.
    Heights { map: &'a SampledTexture, slope: f64 },
}

/// `surface` on the lit ball through `sampler`.
///
/// # Errors
/// `Error::Parameter` from the view's sizes or the sampler, or a slope
/// that is not finite; `Error::InvalidInput` for a cube map or panorama.
pub fn lit(surface: Surface<'_>, sampler: &Sampler, view: &LitView) -> Result<Shot> {
    let opts = RenderOptions {
        width: view.width,
        height: view.height,
        ssaa: view.ssaa,
        cull_back: true,
        ..Default::default()
    };
    opts.check()?;
    let map = match surface {
        Surface::Plain => None,
        Surface::Normals(t) => Some(t),
        Surface::Heights { map, slope } => {
            if !slope.is_finite() {
                return Err(Error::parameter("slope", "a finite number", slope));
            }
            Some(map)
        }
    };
    if map.is_some_and(|t| t.kind() != Kind::Plane) {
        return Err(Error::invalid("a normal or height map is a 2-D texture, not a cube map or panorama"));
    }
    let lookup = map.map(|t| t.lookup(sampler)).transpose()?;
    let bump = match surface {
        Surface::Heights { map, slope } => Some((slope, [1.0 / f64::from(map.width()), 1.0 / f64::from(map.height())])),
        _ => None,
    };
    let (ball, vertices, triangles) = Ball::new(&view.camera(), (view.width, view.height), view.ssaa);
    let shader = LitShader {
        lookup,
        ball,
        y_down: view.y_down,
        bump,
        stats: std::sync::Mutex::new(crate::sample::Stats::default()),
    };
    let (image, raster) = raster::render_opaque(&vertices, &triangles, &opts, &shader)?;
    let lookups = *shader.stats.lock().map_err(|_| Error::invalid("a preview tile failed"))?;
    Ok(Shot { image, raster, lookups })
}

struct LitShader<'a> {
    lookup: Option<Lookup<'a>>,
    ball: Ball,
    y_down: bool,
    /// Bump mapping: the slope scale and one texel in (u, v).
    bump: Option<(f64, [f64; 2])>,
    stats: std::sync::Mutex<crate::sample::Stats>,
}

impl LitShader<'_> {
    /// The map's (u, v) at (x, y): twice around, once pole to pole.
    fn uv(&self, p: (f64, f64)) -> Option<[f64; 2]> {
        self.ball.hit(p).map(|(n, _)| {
            let ([u, v], _, _) = ball_frame(n);
            [2.0 * u, v]
        })
    }

    fn colour(&self, lookup: Option<&mut Lookup<'_>>, p: (f64, f64)) -> [f32; 4] {
        let Some((g, e)) = self.ball.hit(p) else { return [BACKGROUND, BACKGROUND, BACKGROUND, 1.0] };
        let n = match lookup {
            None => g,
            Some(lookup) => {
                let ([u, v], t, b) = ball_frame(g);
                let uv = [2.0 * u, v];
                // derivatives per sample step by central differences of the mapping, across
                // the seam at u = 0 by the shorter way round (no smear over the whole map)
                let h = 1e-3 * self.ball.step;
                let diff = |dx: f64, dy: f64| {
                    let (a, c) = (self.uv((p.0 - dx, p.1 - dy)), self.uv((p.0 + dx, p.1 + dy)));
                    let d = |a: [f64; 2], c: [f64; 2], s: f64| {
                        let du = (c[0] - a[0] + 1.0).rem_euclid(2.0) - 1.0;
                        [(du / s * self.ball.step) as f32, ((c[1] - a[1]) / s * self.ball.step) as f32]
                    };
                    match (a, c) {
                        (Some(a), Some(c)) => d(a, c, 2.0 * h),
                        (None, Some(c)) => d(uv, c, h),
                        (Some(a), None) => d(a, uv, h),
                        (None, None) => [0.0; 2],
                    }
                };
                let (dx, dy) = (diff(h, 0.0), diff(0.0, h));
                let y = if self.y_down { -1.0 } else { 1.0 };
                let m = match self.bump {
                    None => {
                        let c = lookup.sample(uv, dx, dy);
                        DVec3::new(
                            2.0 * f64::from(c[0]) - 1.0,
                            y * (2.0 * f64::from(c[1]) - 1.0),
                            2.0 * f64::from(c[2]) - 1.0,
                        )
                    }
                    Some((slope, texel)) => {
                        let mut at = |du: f64, dv: f64| f64::from(lookup.sample([uv[0] + du, uv[1] + dv], dx, dy)[0]);
                        let sx = (at(texel[0], 0.0) - at(-texel[0], 0.0)) * 0.5 * slope;
                        // y up the image: rows (v) grow downwards
                        let sy = (at(0.0, -texel[1]) - at(0.0, texel[1])) * 0.5 * slope;
                        // (a height map has no Y convention: y_down is the normal maps')
                        DVec3::new(-sx, -sy, 1.0)
                    }
                };
                (m.x * t + m.y * b + m.z * g).try_normalize().unwrap_or(g)
            }
        };
        let v = blinn_phong(n, g, e) as f32;
        [v, v, v, 1.0]
    }
}

impl Shader<0> for LitShader<'_> {
    fn shade(&self, fragments: &[Fragment<0>], out: &mut [[f32; 4]]) {
        let mut lookup = self.lookup.clone();
        for (f, o) in fragments.iter().zip(out) {
            *o = self.colour(lookup.as_mut(), (f.x, f.y));
        }
        if let (Some(l), Ok(mut s)) = (lookup, self.stats.lock()) {
            s.samples += l.stats().samples;
            s.nonfinite += l.stats().nonfinite;
        }
    }

    fn background(&self, _: f64, _: f64) -> [f32; 4] {
        [BACKGROUND, BACKGROUND, BACKGROUND, 1.0]
    }
}

/// `surface` on a lit plane: the 2 x 2 plane of `mesh::Shape::Plane` (the
/// map once across it) seen from (0, 1.6, 2.6) looking at its centre with
/// 45 degrees of view, under [`LIGHT`] with the lit ball's material, drawn by
/// the scene renderer ([`super::scene`]): a height map is bump-mapped with
/// the same `slope` (the plane's texel is 2 / width units wide).
///
/// # Errors
/// As [`lit`].
pub fn lit_plane(surface: Surface<'_>, sampler: &Sampler, view: &LitView) -> Result<Shot> {
    use std::sync::Arc;

    use glam::Vec3;

    use crate::scene::{HeightMap, Light, Scene, SceneMesh, Texels, TextureSlot};
    let slot = |t: &SampledTexture| {
        if t.kind() != Kind::Plane {
            return Err(Error::invalid("a normal or height map is a 2-D texture, not a cube map or panorama"));
        }
        Ok(TextureSlot { texels: Texels::Image(Arc::new(t.clone())), sampler: *sampler })
    };
    let mut m = SceneMesh::new(crate::mesh::Shape::Plane.mesh("plane"));
    m.albedo = Vec3::splat(ALBEDO as f32);
    m.shading.specular = Vec3::splat(SPECULAR as f32);
    m.shading.shininess = SHININESS as f32;
    m.shading.y_down = view.y_down;
    match surface {
        Surface::Plain => {}
        Surface::Normals(t) => m.shading.normal_map = Some(slot(t)?),
        Surface::Heights { map, slope } => {
            if !slope.is_finite() {
                return Err(Error::parameter("slope", "a finite number", slope));
            }
            let scale = (slope * 2.0 / f64::from(map.width())) as f32;
            m.shading.height_map = Some(HeightMap { slot: slot(map)?, scale, displace: false });
        }
    }
    let light = Light::Directional {
        direction: -DVec3::from(LIGHT).normalize().as_vec3(),
        // E / pi = 1: the ball's unit light
        irradiance: Vec3::splat(std::f32::consts::PI),
    };
    let camera = Camera::perspective(DVec3::new(0.0, 1.6, 2.6), DVec3::ZERO, 45.0);
    let scene = Scene {
        meshes: vec![m],
        lights: vec![light],
        sky: Vec3::splat(AMBIENT as f32),
        camera: Some(Camera { near: 0.1, far: 10.0, ..camera }),
        ..Scene::default()
    };
    let scene_view = super::SceneView {
        width: view.width,
        height: view.height,
        ssaa: view.ssaa,
        shadows: false,
        ..super::SceneView::default()
    };
    super::scene(&scene, &scene_view)
}
