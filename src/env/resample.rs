//! Resampling between layouts by integrating the source over each output
//! texel's footprint on the sphere: n_x x n_y midpoint-stratified sub-texel
//! samples, each weighted by the output map's area element dOmega, each a
//! bilinear lookup in the source (seamless across cube faces, wrapping in
//! longitude and continuing over the poles). The counts come from the
//! footprint's extent in source texels, so minification integrates every
//! source texel (no aliasing) and magnification is one smooth bilinear lookup.

use glam::Vec3;
use rayon::prelude::*;

use super::cube::{BorderedCube, CubeMap};
use super::dir::{Face, Projection};
use crate::image::Image;

/// How many samples each output texel takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sampling {
    /// One bilinear lookup at the texel centre (aliases when minifying: the
    /// baseline the benchmark compares against).
    Point,
    /// Stratified over the footprint: per axis ceil(scale x extent in source
    /// texels) samples, at least 1, at most `max`.
    Footprint { scale: f32, max: u32 },
}

impl Default for Sampling {
    fn default() -> Self {
        Sampling::Footprint { scale: 1.0, max: 32 }
    }
}

/// A map to read from: a cube (with its seamless border) or a panorama.
pub enum Source<'a> {
    Cube(BorderedCube),
    Panorama { image: &'a Image, projection: Projection },
}

impl<'a> Source<'a> {
    pub fn cube(cube: &CubeMap) -> Source<'static> {
        Source::Cube(BorderedCube::new(cube))
    }
    pub fn panorama(image: &'a Image, projection: Projection) -> Self {
        Source::Panorama { image, projection }
    }

    pub fn channels(&self) -> usize {
        match self {
            Source::Cube(b) => b.channels(),
            Source::Panorama { image, .. } => image.channels(),
        }
    }

    /// Bilinear value in direction `d` (unit), `channels` values into `out`.
    #[inline]
    pub fn sample(&self, d: Vec3, out: &mut [f32]) {
        match self {
            Source::Cube(b) => b.sample(d, out),
            Source::Panorama { image, projection } => sample_panorama(image, *projection, d, out),
        }
    }

    /// How many source texels the small displacement `e` at direction `d`
    /// (unit) spans: |J e| with J the Jacobian of the source's texel coordinates.
    pub fn texels_along(&self, d: Vec3, e: Vec3) -> f32 {
        match self {
            Source::Cube(b) => {
                let f = Face::of(d);
                let (m, s, t) = f.basis();
                let ma = d.dot(m);
                let (a, bb) = (d.dot(s) / ma, d.dot(t) / ma);
                let em = e.dot(m);
                let da = (e.dot(s) - a * em) / ma;
                let db = (e.dot(t) - bb * em) / ma;
                0.5 * b.size() as f32 * da.hypot(db)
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
                            return f32::INFINITY;
                        }
                        let r = r2.sqrt();
                        let du = (q * ep - p * eq) / r2 / std::f32::consts::TAU * w;
                        let dr = (p * ep + q * eq) / r;
                        let dv = (z * dr - r * ez) / (r2 + z * z) / std::f32::consts::PI * h;
                        du.hypot(dv)
                    }
                    Projection::Sphere => {
                        let (u0, v0) = projection.uv((d - 0.5 * e).normalize());
                        let (u1, v1) = projection.uv((d + 0.5 * e).normalize());
                        ((u1 - u0) * w).hypot((v1 - v0) * h)
                    }
                }
            }
        }
    }
}

/// Bilinear lookup in a panorama: longitude wraps, and a row beyond a pole
/// continues over it (the row at the pole, half a turn away) when the width
/// is even; the sphere map clamps to its edges.
#[inline]
fn sample_panorama(image: &Image, projection: Projection, d: Vec3, out: &mut [f32]) {
    let (u, v) = projection.uv(d);
    let (w, h) = (image.width() as i64, image.height() as i64);
    let x = u * w as f32 - 0.5;
    let y = v * h as f32 - 0.5;
    let (x0f, y0f) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0f, y - y0f);
    let (x0, y0) = (x0f as i64, y0f as i64);
    let at = |xi: i64, yi: i64| -> (u32, u32) {
        if projection == Projection::Sphere {
            return (xi.clamp(0, w - 1) as u32, yi.clamp(0, h - 1) as u32);
        }
        let half = if w % 2 == 0 { w / 2 } else { 0 };
        let (xi, yi) = if yi < 0 {
            (xi + half, 0)
        } else if yi >= h {
            (xi + half, h - 1)
        } else {
            (xi, yi)
        };
        (xi.rem_euclid(w) as u32, yi as u32)
    };
    let (a, b, c, e) = (at(x0, y0), at(x0 + 1, y0), at(x0, y0 + 1), at(x0 + 1, y0 + 1));
    let (t00, t10, t01, t11) =
        (image.texel(a.0, a.1), image.texel(b.0, b.1), image.texel(c.0, c.1), image.texel(e.0, e.1));
    for k in 0..out.len().min(image.channels()) {
        let top = t00[k] + (t10[k] - t00[k]) * fx;
        let bot = t01[k] + (t11[k] - t01[k]) * fx;
        out[k] = top + (bot - top) * fy;
    }
}

/// An output surface: one cube face, or a whole panorama.
#[derive(Debug, Clone, Copy)]
enum Target {
    Face { face: Face, n: u32 },
    Panorama { projection: Projection, w: u32, h: u32 },
}

impl Target {
    fn size(self) -> (u32, u32) {
        match self {
            Target::Face { n, .. } => (n, n),
            Target::Panorama { w, h, .. } => (w, h),
        }
    }

    /// Unit direction at continuous texel coordinates (x, y).
    #[inline]
    fn dir(self, x: f32, y: f32) -> Vec3 {
        match self {
            Target::Face { face, n } => {
                let (m, s, t) = face.basis();
                let (a, b) = (2.0 * x / n as f32 - 1.0, 2.0 * y / n as f32 - 1.0);
                (m + a * s + b * t).normalize()
            }
            Target::Panorama { projection, w, h } => projection.dir(x / w as f32, y / h as f32),
        }
    }

    /// The area element dOmega / dx dy up to a constant; 0 outside the map.
    #[inline]
    fn weight(self, x: f32, y: f32) -> f32 {
        match self {
            Target::Face { n, .. } => {
                let (a, b) = (2.0 * x / n as f32 - 1.0, 2.0 * y / n as f32 - 1.0);
                let q = 1.0 + a * a + b * b;
                1.0 / (q * q.sqrt())
            }
            Target::Panorama { projection, w, h } => {
                let (u, v) = (x / w as f32, y / h as f32);
                if projection.inside(u, v) { projection.area_weight(u, v) } else { 0.0 }
            }
        }
    }
}

fn count(extent: f32, scale: f32, max: u32) -> u32 {
    let n = (extent * scale).ceil();
    if n.is_nan() || n >= max as f32 { max } else { (n as u32).max(1) }
}

/// Render `target` from `src` into w x h x channels texels, rows in parallel.
fn render(src: &Source, target: Target, sampling: Sampling) -> Vec<f32> {
    let (w, h) = target.size();
    let c = src.channels();
    let mut data = vec![0.0f32; w as usize * h as usize * c];
    data.par_chunks_mut(w as usize * c).enumerate().for_each(|(y, row)| {
        let yf = y as f32;
        let mut val = [0.0f32; 4];
        for x in 0..w as usize {
            let xf = x as f32;
            let out = &mut row[x * c..(x + 1) * c];
            let (nx, ny) = match sampling {
                Sampling::Point => (1, 1),
                Sampling::Footprint { scale, max } => {
                    let centre = target.dir(xf + 0.5, yf + 0.5);
                    let ex = target.dir(xf + 1.0, yf + 0.5) - target.dir(xf, yf + 0.5);
                    let ey = target.dir(xf + 0.5, yf + 1.0) - target.dir(xf + 0.5, yf);
                    (count(src.texels_along(centre, ex), scale, max), count(src.texels_along(centre, ey), scale, max))
                }
            };
            let mut acc = [0.0f32; 4];
            let mut wsum = 0.0f32;
            for j in 0..ny {
                let sy = yf + (j as f32 + 0.5) / ny as f32;
                for i in 0..nx {
                    let sx = xf + (i as f32 + 0.5) / nx as f32;
                    let wgt = target.weight(sx, sy);
                    if wgt <= 0.0 {
                        continue;
                    }
                    src.sample(target.dir(sx, sy), &mut val[..c]);
                    for k in 0..c {
                        acc[k] += wgt * val[k];
                    }
                    wsum += wgt;
                }
            }
            if wsum > 0.0 {
                for k in 0..c {
                    out[k] = acc[k] / wsum;
                }
            }
        }
    });
    data
}

/// A cube of `size`^2 faces resampled from `src`.
pub fn to_cube(src: &Source, size: u32, sampling: Sampling) -> CubeMap {
    let c = src.channels() as u8;
    let faces = Face::ALL
        .iter()
        .map(|&face| Image::from_vec(size, size, c, render(src, Target::Face { face, n: size }, sampling)))
        .collect();
    CubeMap::from_faces(faces)
}

/// A `width` x `height` panorama in `projection` resampled from `src`.
pub fn to_panorama(src: &Source, projection: Projection, width: u32, height: u32, sampling: Sampling) -> Image {
    let data = render(src, Target::Panorama { projection, w: width, h: height }, sampling);
    Image::from_vec(width, height, src.channels() as u8, data)
}
