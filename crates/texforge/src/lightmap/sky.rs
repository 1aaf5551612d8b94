//! Importance sampling of an environment-map sky: a piecewise-constant
//! distribution over the cells of the map (texels, or blocks of texels for
//! very large maps), proportional to luminance x exact cell solid angle,
//! stored as a marginal CDF over rows and a conditional CDF over each row's
//! columns. A sample picks a cell, then a direction inside it; its density
//! in solid angle is known exactly, so the baker can weigh it against the
//! cosine lobe by multiple importance sampling.
//!
//! A cell's weight is the largest luminance among the texels that bilinear
//! lookups inside it read (its texels and their neighbours), so the density
//! never falls far below radiance x cosine where the sky is bright, and a
//! one-texel sun cannot hide in the neighbour of a dark cell.
//!
//! The weights are compensated (Karlik et al. 2019, "MIS compensation"):
//! the map's solid-angle mean luminance is subtracted and negatives clamp to
//! zero. The cosine rays already serve the smooth part of the sky well; the
//! map samples go where it is brighter than average (a sun), and a uniform
//! sky has no distribution at all, so it is sampled exactly as before.

use std::f32::consts::PI;

use glam::{Vec2, Vec3};

use crate::env::BorderedCube;
use crate::env::Source;
use crate::env::{Face, Projection, cube_coords, cube_dir, cube_texel_solid_angle, equirect_texel_solid_angle};

/// Most cells a distribution holds (larger maps are pooled into blocks).
const MAX_CELLS: u64 = 1 << 22;

/// How the sky term of the irradiance is estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SkySampling {
    /// Cosine-weighted hemisphere rays only.
    Cosine,
    /// Cosine rays and environment-map samples, combined by the power heuristic.
    #[default]
    Mis,
}

#[derive(Debug, Clone, Copy)]
enum Grid {
    /// gw x gh cells of a lat-long or Blinn-Newell map: equal steps in u and in v.
    Equirect { projection: Projection, gw: u32, gh: u32 },
    /// g x g cells on each cube face; rows are face-major (face f, row j is row f g + j).
    Cube { g: u32 },
}

/// The sampling distribution of a sky map.
pub struct SkyDistribution {
    grid: Grid,
    cols: usize,
    /// rows + 1 values from 0 to 1.
    marginal: Vec<f32>,
    /// Per row, cols + 1 values from 0 to 1 (a row of zero weight is uniform).
    conditional: Vec<f32>,
}

/// One direction drawn from the sky distribution.
#[derive(Debug, Clone, Copy)]
pub struct SkySample {
    pub w: Vec3,
    /// Density in solid angle at `w`.
    pub pdf: f32,
}

fn luminance(px: &[f32], scale: Vec3) -> f32 {
    let rgb = if px.len() < 3 { Vec3::splat(px[0]) } else { Vec3::new(px[0], px[1], px[2]) };
    let l = (rgb * scale).dot(Vec3::new(0.2126, 0.7152, 0.0722));
    if l.is_finite() { l.max(0.0) } else { 0.0 }
}

/// A normalized CDF of `weights` (length n + 1), or None when they sum to zero.
fn cdf(weights: impl Iterator<Item = f64>) -> (Vec<f32>, f64) {
    let mut acc = vec![0.0f64];
    for w in weights {
        acc.push(acc.last().unwrap() + w);
    }
    let total = *acc.last().unwrap();
    let n = acc.len() - 1;
    let out = if total > 0.0 {
        acc.iter().map(|&a| (a / total) as f32).collect()
    } else {
        (0..=n).map(|i| i as f32 / n as f32).collect()
    };
    (out, total)
}

/// Index i with cdf[i] <= u < cdf[i + 1] (skipping empty bins), and u rescaled into [0, 1) inside it.
fn invert(cdf: &[f32], u: f32) -> (usize, f32) {
    let n = cdf.len() - 1;
    let i = cdf.partition_point(|&c| c <= u).clamp(1, n) - 1;
    let (a, b) = (cdf[i], cdf[i + 1]);
    let r = if b > a { ((u - a) / (b - a)).clamp(0.0, 1.0 - f32::EPSILON) } else { 0.5 };
    (i, r)
}

/// Pooling factor so that `cells(k)` stays within [`MAX_CELLS`].
fn block(texels: u64) -> u32 {
    let mut k = 1u32;
    while texels / (k as u64 * k as u64) > MAX_CELLS {
        k *= 2;
    }
    k
}

/// Texel range [lo, hi) of n texels that cell i of g covers, widened by one texel each side.
fn span(i: u32, g: u32, n: u32) -> (i64, i64) {
    let lo = (i as u64 * n as u64 / g as u64) as i64;
    let hi = ((i as u64 + 1) * n as u64).div_ceil(g as u64) as i64;
    (lo - 1, hi + 1)
}

impl SkyDistribution {
    /// The distribution of `source` scaled by `scale`, or None for a sky map
    /// that is black everywhere or a sphere map (those stay cosine-sampled).
    pub fn new(source: &Source, scale: Vec3) -> Option<SkyDistribution> {
        let (grid, rows, cols, lum, omega): (Grid, usize, usize, Vec<f64>, Vec<f64>) = match source {
            Source::Panorama { image, projection } => {
                if *projection == Projection::Sphere {
                    return None;
                }
                let (w, h) = (image.width(), image.height());
                let k = block(w as u64 * h as u64);
                let (gw, gh) = (w.div_ceil(k), h.div_ceil(k));
                let (mut lum, mut omegas) = (Vec::with_capacity(gw as usize * gh as usize), vec![]);
                for j in 0..gh {
                    let omega = equirect_texel_solid_angle(gw, gh, j);
                    let (y0, y1) = span(j, gh, h);
                    for i in 0..gw {
                        let (x0, x1) = span(i, gw, w);
                        let mut m = 0.0f32;
                        for y in y0..y1 {
                            // over a pole, lookups continue half a turn round: take the whole edge row
                            let (yy, xs) = if y < 0 || y >= h as i64 {
                                (y.clamp(0, h as i64 - 1), 0..w as i64)
                            } else {
                                (y, x0..x1)
                            };
                            for x in xs {
                                let px = image.texel(x.rem_euclid(w as i64) as u32, yy as u32);
                                m = m.max(luminance(px, scale));
                            }
                        }
                        lum.push(m as f64);
                        omegas.push(omega);
                    }
                }
                (Grid::Equirect { projection: *projection, gw, gh }, gh as usize, gw as usize, lum, omegas)
            }
            Source::Cube(b) => {
                let n = b.size();
                let k = block(6 * n as u64 * n as u64);
                let g = n.div_ceil(k);
                let (mut lum, mut omegas) = (Vec::with_capacity(6 * g as usize * g as usize), vec![]);
                for f in Face::ALL {
                    for j in 0..g {
                        let (y0, y1) = span(j, g, n);
                        for i in 0..g {
                            let (x0, x1) = span(i, g, n);
                            let mut m = 0.0f32;
                            // the bordered cube holds the neighbour faces' texels at -1 and n
                            for y in y0.max(-1)..y1.min(n as i64 + 1) {
                                for x in x0.max(-1)..x1.min(n as i64 + 1) {
                                    m = m.max(luminance(cube_texel(b, f, x, y), scale));
                                }
                            }
                            lum.push(m as f64);
                            omegas.push(cube_texel_solid_angle(g, i, j));
                        }
                    }
                }
                (Grid::Cube { g }, 6 * g as usize, g as usize, lum, omegas)
            }
        };
        let mean = lum.iter().zip(&omega).map(|(l, o)| l * o).sum::<f64>() / omega.iter().sum::<f64>();
        // a millionth of the mean is rounding in that mean, not sky
        let weight: Vec<f64> =
            lum.iter().zip(&omega).map(|(l, o)| if l - mean > 1e-6 * mean { (l - mean) * o } else { 0.0 }).collect();
        let row_sums: Vec<f64> = weight.chunks(cols).map(|r| r.iter().sum()).collect();
        let (marginal, total) = cdf(row_sums.iter().copied());
        if total <= 0.0 || !total.is_finite() {
            return None;
        }
        let mut conditional = Vec::with_capacity(rows * (cols + 1));
        for r in weight.chunks(cols) {
            conditional.extend(cdf(r.iter().copied()).0);
        }
        Some(SkyDistribution { grid, cols, marginal, conditional })
    }

    fn cell_probability(&self, row: usize, col: usize) -> f32 {
        let c = &self.conditional[row * (self.cols + 1)..];
        (self.marginal[row + 1] - self.marginal[row]) * (c[col + 1] - c[col])
    }

    /// A direction from `u` in [0, 1)^2 (stratified numbers stay stratified).
    pub fn sample(&self, u: Vec2) -> SkySample {
        let (row, ry) = invert(&self.marginal, u.x);
        let (col, rx) = invert(&self.conditional[row * (self.cols + 1)..(row + 1) * (self.cols + 1)], u.y);
        let p = self.cell_probability(row, col);
        match self.grid {
            Grid::Equirect { projection, gw, gh } => {
                // uniform in solid angle: u linear, cos(pi v) linear across the cell
                let uu = (col as f32 + rx) / gw as f32;
                let (c0, c1) = ((PI * row as f32 / gh as f32).cos(), (PI * (row + 1) as f32 / gh as f32).cos());
                let v = (c0 + ry * (c1 - c0)).clamp(-1.0, 1.0).acos() / PI;
                let omega = equirect_texel_solid_angle(gw, gh, row as u32) as f32;
                SkySample { w: projection.dir(uu, v), pdf: p / omega }
            }
            Grid::Cube { g } => {
                let f = Face::from_index(row / g as usize);
                let j = row % g as usize;
                let (s, t) = ((col as f32 + rx) / g as f32, (j as f32 + ry) / g as f32);
                SkySample { w: cube_dir(f, s, t), pdf: p * cube_density(g, s, t) }
            }
        }
    }

    /// The density in solid angle with which [`sample`](Self::sample) draws the unit direction `w`.
    pub fn pdf(&self, w: Vec3) -> f32 {
        match self.grid {
            Grid::Equirect { projection, gw, gh } => {
                let (u, v) = projection.uv(w);
                let col = ((u * gw as f32) as usize).min(gw as usize - 1);
                let row = ((v * gh as f32) as usize).min(gh as usize - 1);
                self.cell_probability(row, col) / equirect_texel_solid_angle(gw, gh, row as u32) as f32
            }
            Grid::Cube { g } => {
                let (f, s, t) = cube_coords(w);
                let col = ((s * g as f32) as usize).min(g as usize - 1);
                let j = ((t * g as f32) as usize).min(g as usize - 1);
                self.cell_probability(f.index() * g as usize + j, col) * cube_density(g, s, t)
            }
        }
    }
}

/// Cells of a cube face are sampled uniformly in face coordinates (a, b) in
/// [-1, 1]^2 of side 2 / g; dOmega = da db / (1 + a^2 + b^2)^(3/2).
fn cube_density(g: u32, s: f32, t: f32) -> f32 {
    let (a, b) = (2.0 * s - 1.0, 2.0 * t - 1.0);
    let side = 2.0 / g as f32;
    (1.0 + a * a + b * b).powf(1.5) / (side * side)
}

fn cube_texel(b: &BorderedCube, f: Face, x: i64, y: i64) -> &[f32] {
    b.texel(f, x as i32, y as i32)
}

/// Power-heuristic weight of a strategy with density `a` against one with density `b`.
pub fn power_heuristic(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 && (a2 + b2).is_finite() {
        a2 / (a2 + b2)
    } else if a > b {
        1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::CubeMap;
    use crate::image::Image;
    use crate::lightmap::sample::Rng;

    /// The density integrates to one over the sphere (midpoint rule in
    /// (longitude, z), which is uniform in solid angle) and agrees with the
    /// density of the samples drawn.
    fn check(d: &SkyDistribution) {
        let n = 1024;
        let mut sum = 0.0f64;
        for i in 0..n {
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - z * z).max(0.0).sqrt();
            for j in 0..n {
                let phi = 2.0 * PI * (j as f32 + 0.5) / n as f32;
                sum += d.pdf(Vec3::new(r * phi.cos(), r * phi.sin(), z)) as f64;
            }
        }
        let integral = sum / (n * n) as f64 * 4.0 * std::f64::consts::PI;
        assert!((integral - 1.0).abs() < 0.01, "integral {integral}");
        let mut rng = Rng::new(&[3]);
        for _ in 0..1000 {
            let s = d.sample(rng.vec2());
            assert!((s.w.length() - 1.0).abs() < 1e-5);
            let p = d.pdf(s.w);
            assert!((p - s.pdf).abs() <= 1e-3 * s.pdf.max(p) || p == 0.0, "{p} vs {}", s.pdf);
        }
    }

    #[test]
    fn latlong_density_is_normalized_and_matches_its_samples() {
        let (w, h) = (64, 32);
        let img = Image::from_fn(w, h, 3, |x, y, _| if (x, y) == (40, 9) { 500.0 } else { 0.2 + y as f32 * 0.01 });
        let src = Source::panorama(&img, Projection::LatLong);
        check(&SkyDistribution::new(&src, Vec3::ONE).unwrap());
        let src = Source::panorama(&img, Projection::BlinnNewell);
        check(&SkyDistribution::new(&src, Vec3::ONE).unwrap());
    }

    #[test]
    fn cube_density_is_normalized_and_matches_its_samples() {
        let cube = CubeMap::from_fn(8, 3, |f, x, y, _| if f == Face::PosY && (x, y) == (2, 5) { 300.0 } else { 0.5 });
        let src = Source::cube(&cube);
        check(&SkyDistribution::new(&src, Vec3::ONE).unwrap());
    }

    #[test]
    fn bright_texel_gets_most_samples() {
        let (w, h) = (64, 32);
        let img = Image::from_fn(w, h, 3, |x, y, _| if (x, y) == (40, 9) { 1e4 } else { 0.1 });
        let d = SkyDistribution::new(&Source::panorama(&img, Projection::LatLong), Vec3::ONE).unwrap();
        let mut rng = Rng::new(&[1]);
        let near = (0..1000)
            .filter(|_| {
                let (u, v) = Projection::LatLong.uv(d.sample(rng.vec2()).w);
                ((u * w as f32) as i32 - 40).abs() <= 1 && ((v * h as f32) as i32 - 9).abs() <= 1
            })
            .count();
        assert!(near > 900, "{near}");
    }

    #[test]
    fn compensation_leaves_a_uniform_sky_to_the_cosine_rays() {
        let img = Image::from_fn(16, 8, 3, |_, _, _| 0.7);
        assert!(SkyDistribution::new(&Source::panorama(&img, Projection::LatLong), Vec3::ONE).is_none());
        // half the sphere at 1, half at 3: mean 2, so only the bright half (and the
        // row beside it, whose lookups read it) is ever sampled
        let img = Image::from_fn(16, 8, 3, |_, y, _| if y < 4 { 3.0 } else { 1.0 });
        let d = SkyDistribution::new(&Source::panorama(&img, Projection::LatLong), Vec3::ONE).unwrap();
        let mut rng = Rng::new(&[2]);
        for _ in 0..1000 {
            let (_, v) = Projection::LatLong.uv(d.sample(rng.vec2()).w);
            assert!(v < 5.0 / 8.0, "v {v}");
        }
        check(&d);
    }

    #[test]
    fn black_map_has_no_distribution() {
        let img = Image::new(8, 4, 3);
        assert!(SkyDistribution::new(&Source::panorama(&img, Projection::LatLong), Vec3::ONE).is_none());
    }
}
