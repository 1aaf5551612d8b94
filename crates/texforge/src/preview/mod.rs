//! Preview renders of what texforge makes, on the [`raster`]
//! rasterizer and the [`sample`](crate::sample) sampler (docs/preview.md).
//! So far: a colour texture on a floor receding to the horizon, with any
//! filter, and the level-of-detail and anisotropy debug views; an
//! environment map as a mirror ball in front of its own background; a
//! normal map on a lit ball.
//!
//! ```
//! use texforge::preview::{self, FloorView};
//! use texforge::sample::{SampledTexture, Sampler};
//! use texforge::{Image, mip::MipOptions};
//!
//! # fn main() -> texforge::Result<()> {
//! let image = Image::from_fn(64, 64, 3, |x, y, _| ((x / 8 + y / 8) % 2) as f32);
//! let texture = SampledTexture::with_mips(&image, &MipOptions::for_image(&image))?;
//! let view = FloorView { width: 64, height: 36, ..FloorView::default() };
//! let shot = preview::floor(&texture, &Sampler::aniso(16.0), &view)?;
//! assert_eq!((shot.image.width(), shot.image.height()), (64, 36));
//! # Ok(())
//! # }
//! ```

mod lit;
mod mirror;
mod scene;
mod sheet;

pub use lit::{ALBEDO, AMBIENT, BACKGROUND, LIGHT, LitView, SHININESS, SPECULAR, Surface, lit, lit_plane};
pub use mirror::{MirrorView, mirror};
pub use scene::{MAX_TESSELLATED, MAX_TESSELLATION, SceneView, bake_light_maps, default_camera, environment, scene};
pub use sheet::contact_sheet;

use glam::{DVec3, DVec4};

use crate::error::{Error, Result};
use crate::image::Image;
use crate::raster::{self, Camera, Derivatives, Fragment, Interpolation, Projection, RenderOptions, Shader, Vertex};
use crate::sample::{Lookup, Query, SampledTexture, Sampler};

/// A filter by the name the command line uses: `nearest`, `bilinear`,
/// `trilinear`, `rip`, `aniso` or `anisoN` (N probes at most, 16 without
/// N), `ewa` or `ewaN` (eccentricity up to N, 16 without).
///
/// # Errors
/// `Error::Parameter` (`filter`) for another name or an N out of [1, 1024].
pub fn sampler_named(name: &str) -> Result<Sampler> {
    let n = |rest: &str| -> Result<f32> {
        if rest.is_empty() {
            return Ok(16.0);
        }
        match rest.parse::<f32>() {
            Ok(v) if (1.0..=crate::sample::MAX_ANISOTROPY).contains(&v) => Ok(v),
            _ => Err(Error::parameter(
                "filter",
                format!("aniso or ewa with N in [1, {}]", crate::sample::MAX_ANISOTROPY),
                name,
            )),
        }
    };
    Ok(match name {
        "nearest" => Sampler::nearest(),
        "bilinear" => Sampler::bilinear(),
        "trilinear" => Sampler::trilinear(),
        "rip" => Sampler::rip(),
        _ if numbered(name, "aniso") => Sampler::aniso(n(&name[5..])?),
        _ if numbered(name, "ewa") => Sampler::ewa(n(&name[3..])?),
        _ => {
            return Err(Error::parameter("filter", "nearest, bilinear, trilinear, rip, aniso[N] or ewa[N]", name));
        }
    })
}

/// Whether `name` is `prefix` and a number (or nothing).
fn numbered(name: &str, prefix: &str) -> bool {
    name.strip_prefix(prefix).is_some_and(|rest| rest.chars().all(|c| c.is_ascii_digit() || c == '.'))
}

/// What a preview pixel shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Show {
    /// The filtered texture.
    #[default]
    Color,
    /// The isotropic level of detail the sampler takes (lambda), as a colour
    /// per mip level: level 0 red, then orange, yellow, green, cyan, blue,
    /// violet, magenta, and 8 and beyond white; fractions blend towards the next level.
    Lod,
    /// The footprint's anisotropy (longer over shorter axis, in texels):
    /// 1 blue, 2 cyan, 4 green, 8 yellow, 16 and beyond red.
    Aniso,
}

/// The floor view: the texture repeated once per metre on an endless-looking
/// floor, seen from 1 m up, the horizon a quarter of the way down.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorView {
    pub width: u32,
    pub height: u32,
    pub ssaa: u32,
    pub interpolation: Interpolation,
    pub derivatives: Derivatives,
    pub show: Show,
}

impl Default for FloorView {
    fn default() -> Self {
        FloorView {
            width: 1280,
            height: 720,
            ssaa: 1,
            interpolation: Interpolation::Perspective,
            derivatives: Derivatives::Analytic,
            show: Show::Color,
        }
    }
}

/// Half the floor's side and the far plane, in metres (the floor's edge
/// lies 0.03 degrees below the horizon from 1 m up).
const FLOOR: f64 = 2000.0;

impl FloorView {
    /// The camera: 1 m above the floor, tilted 15 degrees down, 60 degrees of vertical view.
    #[must_use]
    pub fn camera(&self) -> Camera {
        let tilt = 15f64.to_radians();
        Camera {
            position: DVec3::new(0.0, 1.0, 0.0),
            target: DVec3::new(0.0, 1.0 - tilt.tan(), -1.0),
            up: DVec3::Y,
            projection: Projection::Perspective { fov_y: 60.0 },
            near: 0.05,
            far: 1.5 * FLOOR,
        }
    }

    fn render_options(&self) -> RenderOptions {
        RenderOptions {
            width: self.width,
            height: self.height,
            ssaa: self.ssaa,
            cull_back: false,
            interpolation: self.interpolation,
            derivatives: self.derivatives,
        }
    }
}

/// A rendered preview and what went into it.
#[derive(Debug, Clone)]
pub struct Shot {
    /// Linear RGB.
    pub image: Image,
    pub raster: raster::Stats,
    /// Lookups made (and refused: not finite).
    pub lookups: crate::sample::Stats,
}

/// The sky behind the floor: linear RGB by the elevation of the ray
/// through (x, y): `rays` holds the world direction through the image's
/// top-left corner and its change per pixel across and down (a pinhole's
/// rays are linear in the image before they are normalized).
fn sky(rays: &[DVec3; 3], (x, y): (f64, f64)) -> [f32; 4] {
    let d = (rays[0] + x * rays[1] + y * rays[2]).normalize();
    let t = d.y.clamp(0.0, 1.0).sqrt() as f32;
    let (horizon, zenith) = ([0.62f32, 0.70, 0.78], [0.16f32, 0.30, 0.62]);
    let c = |k: usize| horizon[k] + t * (zenith[k] - horizon[k]);
    [c(0), c(1), c(2), 1.0]
}

/// `texture` on the floor through `sampler`.
///
/// # Errors
/// `Error::Parameter` from the view's sizes or the sampler
/// ([`Sampler::check`]); what [`SampledTexture::lookup`] refuses (a
/// footprint the texture's levels cannot serve).
pub fn floor(texture: &SampledTexture, sampler: &Sampler, view: &FloorView) -> Result<Shot> {
    let opts = view.render_options();
    opts.check()?;
    let lookup = texture.lookup(sampler)?;
    let camera = view.camera();
    let size = (f64::from(view.width), f64::from(view.height));
    let vp = camera.view_projection(size.0 / size.1);
    let corners = [(-FLOOR, FLOOR), (FLOOR, FLOOR), (FLOOR, -FLOOR), (-FLOOR, -FLOOR)];
    let vertices: Vec<Vertex<2>> = corners
        .iter()
        .map(|&(x, z)| Vertex { clip: (vp * DVec4::new(x, 0.0, z, 1.0)).to_array(), attrs: [x, z] })
        .collect();
    let shader = FloorShader {
        lookup,
        show: view.show,
        texels: [texture.width() as f32, texture.height() as f32],
        levels: texture.mip_levels(),
        rays: pinhole_rays(&camera, size),
        stats: std::sync::Mutex::new(crate::sample::Stats::default()),
    };
    let (image, raster) = raster::render_opaque(&vertices, &[[0, 1, 2], [0, 2, 3]], &opts, &shader)?;
    let lookups = *shader.stats.lock().map_err(|_| Error::invalid("a preview tile failed"))?;
    Ok(Shot { image, raster, lookups })
}

/// [`sky`]'s rays of a perspective `camera` for a `size` image: the
/// direction through pixel corner (0, 0), and its change per pixel across and down.
fn pinhole_rays(camera: &Camera, size: (f64, f64)) -> [DVec3; 3] {
    let inv = camera.view_projection(size.0 / size.1).inverse();
    let dir = |x: f64, y: f64| {
        let ndc = (2.0 * x / size.0 - 1.0, 1.0 - 2.0 * y / size.1);
        let at = |z: f64| {
            let p = inv * DVec4::new(ndc.0, ndc.1, z, 1.0);
            p.truncate() / p.w
        };
        // a direction of depth 1 along the view axis
        let d = at(1.0) - at(0.0);
        d / d.dot((camera.target - camera.position).normalize())
    };
    let o = dir(0.0, 0.0);
    [o, dir(1.0, 0.0) - o, dir(0.0, 1.0) - o]
}

struct FloorShader<'a> {
    lookup: Lookup<'a>,
    show: Show,
    /// Level 0's size, for the anisotropy view.
    texels: [f32; 2],
    levels: usize,
    rays: [DVec3; 3],
    stats: std::sync::Mutex<crate::sample::Stats>,
}

impl Shader<2> for FloorShader<'_> {
    fn shade(&self, fragments: &[Fragment<2>], out: &mut [[f32; 4]]) {
        let query = |f: &Fragment<2>| Query {
            uv: f.attrs,
            duv_dx: [f.ddx[0] as f32, f.ddx[1] as f32],
            duv_dy: [f.ddy[0] as f32, f.ddy[1] as f32],
        };
        match self.show {
            Show::Color => {
                let queries: Vec<Query> = fragments.iter().map(query).collect();
                let mut lookup = self.lookup.clone();
                lookup.sample_many(&queries, out);
                // the floor is opaque: what the texture leaves uncovered is grey
                for o in out.iter_mut() {
                    let rest = 1.0 - o[3];
                    *o = [o[0] + 0.5 * rest, o[1] + 0.5 * rest, o[2] + 0.5 * rest, 1.0];
                }
                if let Ok(mut s) = self.stats.lock() {
                    let got = lookup.stats();
                    s.samples += got.samples;
                    s.nonfinite += got.nonfinite;
                }
            }
            Show::Lod => {
                for (f, o) in fragments.iter().zip(out) {
                    let q = query(f);
                    let lambda = self.lookup.lambda(q.duv_dx, q.duv_dy).clamp(0.0, (self.levels - 1) as f32);
                    *o = lod_colour(lambda);
                }
            }
            Show::Aniso => {
                for (f, o) in fragments.iter().zip(out) {
                    let q = query(f);
                    let len = |d: [f32; 2]| f64::from(d[0] * self.texels[0]).hypot(f64::from(d[1] * self.texels[1]));
                    let (a, b) = (len(q.duv_dx), len(q.duv_dy));
                    let ratio = if a.min(b) > 0.0 { a.max(b) / a.min(b) } else { f64::INFINITY };
                    *o = aniso_colour(ratio);
                }
            }
        }
    }

    fn background(&self, x: f64, y: f64) -> [f32; 4] {
        sky(&self.rays, (x, y))
    }
}

/// The debug colour of mip level `lambda` (>= 0).
fn lod_colour(lambda: f32) -> [f32; 4] {
    const LEVELS: [[f32; 3]; 9] = [
        [1.0, 0.0, 0.0],
        [1.0, 0.5, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 1.0, 1.0],
        [0.0, 0.0, 1.0],
        [0.5, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
    ];
    let l = lambda.floor().min(8.0);
    let t = (lambda - l).min(1.0);
    let (a, b) = (LEVELS[l as usize], LEVELS[(l as usize + 1).min(8)]);
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]), 1.0]
}

/// The debug colour of an anisotropy ratio (>= 1, or infinite).
fn aniso_colour(ratio: f64) -> [f32; 4] {
    const STOPS: [[f32; 3]; 5] = [[0.0, 0.0, 1.0], [0.0, 1.0, 1.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 0.0]];
    let x = (ratio.max(1.0).log2().min(4.0)) as f32;
    let k = (x.floor() as usize).min(3);
    let t = x - k as f32;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]), 1.0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debug_colours_are_the_documented_ones() {
        assert_eq!(lod_colour(0.0), [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(lod_colour(3.0), [0.0, 1.0, 0.0, 1.0]);
        assert_eq!(lod_colour(8.0), [1.0, 1.0, 1.0, 1.0]);
        assert_eq!(lod_colour(12.5), [1.0, 1.0, 1.0, 1.0]);
        assert_eq!(lod_colour(0.5), [1.0, 0.25, 0.0, 1.0]);
        assert_eq!(aniso_colour(1.0), [0.0, 0.0, 1.0, 1.0]);
        assert_eq!(aniso_colour(4.0), [0.0, 1.0, 0.0, 1.0]);
        assert_eq!(aniso_colour(16.0), [1.0, 0.0, 0.0, 1.0]);
        assert_eq!(aniso_colour(f64::INFINITY), [1.0, 0.0, 0.0, 1.0]);
    }
}
