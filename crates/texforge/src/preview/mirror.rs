//! An environment map as a mirror ball in front of its own background
//! (docs/preview.md): the ball's coverage from a tessellated sphere through
//! the rasterizer, its shading from the exact sphere under each sample's ray
//! (the tessellation lies inside the ball, so every covered ray meets it):
//! the reflected ray r = e - 2 (n . e) n looks the map up with its own
//! footprint (texture-mapping.md §4).

use glam::{DMat4, DVec3, DVec4};

use super::Shot;
use crate::error::{Error, Result};
use crate::raster::{self, Camera, Fragment, Projection, RenderOptions, Shader, Vertex};
use crate::sample::{Kind, Lookup, SampledTexture, Sampler};

/// The mirror-ball view: a unit ball at the origin seen along -Z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MirrorView {
    pub width: u32,
    pub height: u32,
    pub ssaa: u32,
    /// Seen orthographically from +Z with the ball filling the image's
    /// height: pixel (x, y) of a square image then reflects exactly the
    /// direction the sphere-map layout gives texel (x, y) (`env::sphere_dir`).
    pub orthographic: bool,
}

impl Default for MirrorView {
    fn default() -> Self {
        MirrorView { width: 1280, height: 720, ssaa: 1, orthographic: false }
    }
}

impl MirrorView {
    /// 3.2 units out on +Z with 45 degrees of vertical view, or orthographic 2 units tall.
    #[must_use]
    pub fn camera(&self) -> Camera {
        let projection = if self.orthographic {
            Projection::Orthographic { height: 2.0 }
        } else {
            Projection::Perspective { fov_y: 45.0 }
        };
        Camera {
            position: DVec3::new(0.0, 0.0, 3.2),
            target: DVec3::ZERO,
            up: DVec3::Y,
            projection,
            near: 0.1,
            far: 10.0,
        }
    }
}

/// A unit sphere of `rings` x `segments` quads, wound counter-clockwise
/// seen from outside (front faces).
pub(super) fn sphere(rings: u32, segments: u32) -> (Vec<DVec3>, Vec<[u32; 3]>) {
    let mut points = Vec::new();
    for i in 0..=rings {
        let theta = std::f64::consts::PI * f64::from(i) / f64::from(rings);
        for j in 0..=segments {
            let phi = std::f64::consts::TAU * f64::from(j) / f64::from(segments);
            points.push(DVec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin()));
        }
    }
    let at = |i: u32, j: u32| i * (segments + 1) + j;
    let mut triangles = Vec::new();
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    (points, triangles)
}

/// What the ball views share: the unit ball's tessellation in clip space
/// (its coverage), and each sample's ray and where it meets the exact ball.
pub(super) struct Ball {
    clip_to_world: DMat4,
    size: (f64, f64),
    /// One sample step, in pixels.
    pub step: f64,
}

impl Ball {
    /// The ball seen by `camera` in a `width x height` image with `ssaa`, and its triangles.
    pub(super) fn new(
        camera: &Camera,
        (width, height): (u32, u32),
        ssaa: u32,
    ) -> (Ball, Vec<Vertex<0>>, Vec<[u32; 3]>) {
        let size = (f64::from(width), f64::from(height));
        let vp = camera.view_projection(size.0 / size.1);
        let (points, triangles) = sphere(96, 192);
        let vertices = points.iter().map(|p| Vertex { clip: (vp * p.extend(1.0)).to_array(), attrs: [] }).collect();
        (Ball { clip_to_world: vp.inverse(), size, step: 1.0 / f64::from(ssaa) }, vertices, triangles)
    }

    /// The ray through (x, y): origin and unit direction.
    pub(super) fn ray(&self, (x, y): (f64, f64)) -> (DVec3, DVec3) {
        let ndc = (2.0 * x / self.size.0 - 1.0, 1.0 - 2.0 * y / self.size.1);
        let at = |z: f64| {
            let p = self.clip_to_world * DVec4::new(ndc.0, ndc.1, z, 1.0);
            p.truncate() / p.w
        };
        let a = at(0.0);
        (a, (at(1.0) - a).normalize())
    }

    /// Where the ray through (x, y) first meets the unit ball (its normal
    /// there), and the ray's direction; None where it misses.
    pub(super) fn hit(&self, p: (f64, f64)) -> Option<(DVec3, DVec3)> {
        let (o, e) = self.ray(p);
        let b = o.dot(e);
        let disc = b * b - (o.length_squared() - 1.0);
        (disc >= 0.0).then(|| (o + (-b - disc.sqrt()) * e, e))
    }
}

/// `env` (a cube map or a panorama, [`Kind`]) on the mirror ball and behind it, through `sampler`.
///
/// # Errors
/// `Error::Parameter` from the view's sizes or the sampler; `Error::InvalidInput`
/// for a 2-D texture (not a direction texture).
pub fn mirror(env: &SampledTexture, sampler: &Sampler, view: &MirrorView) -> Result<Shot> {
    let opts = RenderOptions {
        width: view.width,
        height: view.height,
        ssaa: view.ssaa,
        cull_back: true,
        ..Default::default()
    };
    opts.check()?;
    if env.kind() == Kind::Plane {
        return Err(Error::invalid("a mirror ball reflects an environment map: a cube map or a panorama"));
    }
    let lookup = env.lookup(sampler)?;
    let (ball, vertices, triangles) = Ball::new(&view.camera(), (view.width, view.height), view.ssaa);
    let shader = MirrorShader { lookup, ball, stats: std::sync::Mutex::new(crate::sample::Stats::default()) };
    let (image, raster) = raster::render_opaque(&vertices, &triangles, &opts, &shader)?;
    let lookups = *shader.stats.lock().map_err(|_| Error::invalid("a preview tile failed"))?;
    Ok(Shot { image, raster, lookups })
}

struct MirrorShader<'a> {
    lookup: Lookup<'a>,
    ball: Ball,
    stats: std::sync::Mutex<crate::sample::Stats>,
}

impl MirrorShader<'_> {
    /// The direction seen at (x, y): the view ray itself (`ball` false), or
    /// its reflection off the unit ball (None where the ray misses it).
    fn seen(&self, p: (f64, f64), ball: bool) -> Option<DVec3> {
        if !ball {
            return Some(self.ball.ray(p).1);
        }
        self.ball.hit(p).map(|(n, e)| e - 2.0 * n.dot(e) * n)
    }

    /// The lookup at (x, y): the direction and its derivatives per sample
    /// step, by central differences of the closed form (one-sided where
    /// one side misses the ball).
    fn colour(&self, lookup: &mut Lookup<'_>, p: (f64, f64), ball: bool) -> [f32; 4] {
        let Some(d) = self.seen(p, ball) else { return [0.0; 4] };
        let h = 1e-3 * self.ball.step;
        let diff = |dx: f64, dy: f64| {
            let (a, b) = (self.seen((p.0 - dx, p.1 - dy), ball), self.seen((p.0 + dx, p.1 + dy), ball));
            let g = match (a, b) {
                (Some(a), Some(b)) => (b - a) / (2.0 * h),
                (None, Some(b)) => (b - d) / h,
                (Some(a), None) => (d - a) / h,
                (None, None) => DVec3::ZERO,
            };
            (g * self.ball.step).as_vec3().to_array()
        };
        let c = lookup.sample_dir(d.as_vec3().to_array(), diff(h, 0.0), diff(0.0, h));
        [c[0], c[1], c[2], 1.0]
    }
}

impl Shader<0> for MirrorShader<'_> {
    fn shade(&self, fragments: &[Fragment<0>], out: &mut [[f32; 4]]) {
        let mut lookup = self.lookup.clone();
        for (f, o) in fragments.iter().zip(out) {
            *o = self.colour(&mut lookup, (f.x, f.y), true);
        }
        if let Ok(mut s) = self.stats.lock() {
            let got = lookup.stats();
            s.samples += got.samples;
            s.nonfinite += got.nonfinite;
        }
    }

    fn background(&self, x: f64, y: f64) -> [f32; 4] {
        let mut lookup = self.lookup.clone();
        self.colour(&mut lookup, (x, y), false)
    }
}
