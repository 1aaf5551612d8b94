//! Resampling between layouts by integrating the source over each output
//! texel's footprint on the sphere: n_x x n_y midpoint-stratified sub-texel
//! samples, each weighted by the output map's area element dOmega, each a
//! bilinear lookup in the source (seamless across cube faces, wrapping in
//! longitude and continuing over the poles). The counts come from the
//! footprint's extent in source texels (the Jacobian of the source's texel
//! coordinates applied to the output texel's edges), so minification
//! integrates every source texel (no aliasing) and magnification is one
//! smooth bilinear lookup.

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
    /// The footprint integral: ceil(scale x extent in source texels)
    /// stratified samples per axis (at most `max`) on a uniform grid over the
    /// whole footprint, so nothing aliases and small bright sources keep
    /// their energy. The default, with scale 1.
    Footprint { scale: f32, max: u32 },
    /// Less blur at about the same density (see `sharp_axis`): one lookup up
    /// to a footprint of sqrt(3) source texels, the footprint integral beyond.
    Sharp { scale: f32, max: u32 },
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

    /// Bilinear value in direction `d` (any non-zero length), `channels` values into `out`.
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
                0.5 * b.size() as f32 * (da * da + db * db).sqrt()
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
                        (du * du + dv * dv).sqrt()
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
fn sample_panorama(image: &Image, projection: Projection, d: Vec3, out: &mut [f32]) {
    let (u, v) = projection.uv_fast(d);
    let (w, h) = (image.width() as i32, image.height() as i32);
    let x = u * w as f32 - 0.5;
    let y = v * h as f32 - 0.5;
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

/// An output surface: one cube face (with its basis), or a whole panorama.
#[derive(Debug, Clone, Copy)]
enum Target {
    Face { n: u32, m: Vec3, s: Vec3, t: Vec3 },
    Panorama { projection: Projection, w: u32, h: u32 },
}

impl Target {
    fn face(face: Face, n: u32) -> Target {
        let (m, s, t) = face.basis();
        Target::Face { n, m, s, t }
    }

    fn size(self) -> (u32, u32) {
        match self {
            Target::Face { n, .. } => (n, n),
            Target::Panorama { w, h, .. } => (w, h),
        }
    }

    /// Direction at continuous texel coordinates (x, y), not normalized, and
    /// the area element dOmega / dx dy up to a constant (0 outside the map).
    #[inline]
    fn dir_weight(self, x: f32, y: f32) -> (Vec3, f32) {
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

    /// The unit direction at the centre of texel (xf, yf) and the changes of
    /// the unit direction across the texel along x and along y.
    #[inline]
    fn axes(self, xf: f32, yf: f32) -> (Vec3, Vec3, Vec3) {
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
                let at = |x: f32, y: f32| projection.dir(x / w as f32, y / h as f32);
                let ex = at(xf + 1.0, yf + 0.5) - at(xf, yf + 0.5);
                let ey = at(xf + 0.5, yf + 1.0) - at(xf + 0.5, yf);
                (at(xf + 0.5, yf + 0.5), ex, ey)
            }
        }
    }
}

/// How one output axis is sampled: `n` stratified samples spread evenly over
/// the fraction `spread` of the texel (centred).
#[derive(Debug, Clone, Copy)]
struct Axis {
    n: u32,
    spread: f32,
}

/// The samples along one axis of an output texel spanning `extent` source
/// texels. Up to a footprint of sqrt(3) source texels one bilinear lookup
/// is the closest positive estimate of the texel's average: the source
/// texels are box averages (variance 1/12 texel^2) and the bilinear tent adds
/// 1/6, together already the variance e^2 / 12 of the footprint box at e =
/// sqrt(3), so any spread of samples would only blur. Beyond it, the
/// footprint integral. The price: between 1 and sqrt(3) the lookups are up to
/// 1.7 source texels apart, so a source feature of a texel or two can gain or
/// lose a few per cent of its energy.
fn sharp_axis(extent: f32, scale: f32, max: u32) -> Axis {
    if extent.is_nan() || extent * extent <= 3.0 {
        return Axis { n: 1, spread: 0.0 };
    }
    footprint_axis(extent, scale, max)
}

/// Samples over the whole texel: ceil(extent x scale) per axis.
fn footprint_axis(extent: f32, scale: f32, max: u32) -> Axis {
    let e = extent * scale;
    let n = if e.is_nan() || e >= max as f32 { max } else { ((-floor_i32(-e)) as u32).max(1) }; // ceil
    Axis { n, spread: 1.0 }
}

/// The sampling of the output texel whose corner is (xf, yf), along x and y.
#[inline]
fn sample_axes(src: &Source, target: Target, xf: f32, yf: f32, sampling: Sampling) -> (Axis, Axis) {
    let axis = match sampling {
        Sampling::Point => return (Axis { n: 1, spread: 0.0 }, Axis { n: 1, spread: 0.0 }),
        Sampling::Footprint { .. } => footprint_axis,
        Sampling::Sharp { .. } => sharp_axis,
    };
    let (Sampling::Footprint { scale, max } | Sampling::Sharp { scale, max }) = sampling else { unreachable!() };
    let (centre, ex, ey) = target.axes(xf, yf);
    (axis(src.texels_along(centre, ex), scale, max), axis(src.texels_along(centre, ey), scale, max))
}

/// The mean number of samples per output texel that converting `src` to a
/// cube of `size` (or, with `panorama`, to that projection of height `size`) takes.
pub fn mean_samples(src: &Source, panorama: Option<Projection>, size: u32, sampling: Sampling) -> f64 {
    let targets: Vec<Target> = match panorama {
        None => Face::ALL.iter().map(|&face| Target::face(face, size)).collect(),
        Some(projection) => {
            let w = if projection == Projection::Sphere { size } else { 2 * size };
            vec![Target::Panorama { projection, w, h: size }]
        }
    };
    let mut total = 0u64;
    let mut texels = 0u64;
    for t in targets {
        let (w, h) = t.size();
        let per_row: Vec<u64> = (0..h)
            .into_par_iter()
            .map(|y| {
                (0..w)
                    .map(|x| {
                        let (ax, ay) = sample_axes(src, t, x as f32, y as f32, sampling);
                        (ax.n * ay.n) as u64
                    })
                    .sum()
            })
            .collect();
        total += per_row.iter().sum::<u64>();
        texels += w as u64 * h as u64;
    }
    total as f64 / texels as f64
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
            let (ax, ay) = sample_axes(src, target, xf, yf, sampling);
            let mut acc = [0.0f32; 4];
            let mut wsum = 0.0f32;
            for j in 0..ay.n {
                let sy = yf + 0.5 + ((j as f32 + 0.5) / ay.n as f32 - 0.5) * ay.spread;
                for i in 0..ax.n {
                    let sx = xf + 0.5 + ((i as f32 + 0.5) / ax.n as f32 - 0.5) * ax.spread;
                    let (d, wgt) = target.dir_weight(sx, sy);
                    if wgt <= 0.0 {
                        continue;
                    }
                    src.sample(d, &mut val[..c]);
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
        .map(|&face| Image::from_vec(size, size, c, render(src, Target::face(face, size), sampling)))
        .collect();
    CubeMap::from_faces(faces)
}

/// A `width` x `height` panorama in `projection` resampled from `src`.
pub fn to_panorama(src: &Source, projection: Projection, width: u32, height: u32, sampling: Sampling) -> Image {
    let data = render(src, Target::Panorama { projection, w: width, h: height }, sampling);
    Image::from_vec(width, height, src.channels() as u8, data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_floor_and_counts_match_std() {
        for k in -4000..4000 {
            let x = k as f32 * 0.00137 - 0.5;
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
        }
        for (e, n) in [(0.3f32, 1u32), (1.0, 1), (1.0001, 2), (2.5, 3), (40.0, 32), (f32::INFINITY, 32)] {
            assert_eq!(footprint_axis(e, 1.0, 32).n, n, "{e}");
        }
        assert_eq!(sharp_axis(1.7, 1.0, 32).n, 1);
        assert_eq!(sharp_axis(1.8, 1.0, 32).n, 2);
    }
}
