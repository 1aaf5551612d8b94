//! The analytic scene: a level pinhole camera over the plane z = 0, the
//! horizon just above the image, and two separable textures whose
//! continuous forms [`exact`](super::exact) integrates.
//!
//! Screen coordinates (x_s, y_s) are pixels from the principal point, y_s
//! down from the horizon. A camera `alpha` tiles above the plane with focal
//! length `f` pixels sees the plane point u = alpha x_s / y_s, v = alpha f /
//! y_s (plus offsets), in tiles (normalized texture units; the texture wraps).

use texforge::Image;
use texforge::sample::Query;

/// The camera and the screen.
#[derive(Debug, Clone, Copy)]
pub struct Scene {
    /// Screen size in pixels.
    pub w: u32,
    pub h: u32,
    /// Focal length in pixels.
    pub f: f64,
    /// The top row's upper edge, in pixels below the horizon (> 0: every pixel sees the plane).
    pub y_top: f64,
    /// Camera height over the plane, in tiles of the texture.
    pub alpha: f64,
    /// Offsets added to u and v, so that no cell edge sits on the screen's axis.
    pub u0: f64,
    pub v0: f64,
}

impl Scene {
    /// `w` x `w / 2` pixels, horizontal field of view 2 atan(1/2) = 53 degrees,
    /// the horizon `w / 128` pixels above the top row: grazing angles of
    /// 0.45 degrees at the top to 27 degrees at the bottom.
    #[must_use]
    pub fn new(w: u32) -> Self {
        Scene { w, h: w / 2, f: w as f64, y_top: w as f64 / 128.0, alpha: 0.25, u0: 0.123, v0: 0.377 }
    }

    /// The screen box of pixel (px, py): x_s in [x0, x0 + 1], y_s in [y0, y0 + 1].
    #[must_use]
    pub fn pixel_box(&self, px: u32, py: u32) -> (f64, f64) {
        (px as f64 - self.w as f64 / 2.0, py as f64 + self.y_top)
    }

    #[inline]
    #[must_use]
    pub fn u(&self, x: f64, y: f64) -> f64 {
        self.alpha * x / y + self.u0
    }

    #[inline]
    #[must_use]
    pub fn v(&self, y: f64) -> f64 {
        self.alpha * self.f / y + self.v0
    }

    /// The lookup at the centre of pixel (px, py) with its exact derivatives.
    #[must_use]
    pub fn query(&self, px: u32, py: u32) -> Query {
        let (x0, y0) = self.pixel_box(px, py);
        let (x, y) = (x0 + 0.5, y0 + 0.5);
        let c = self.alpha * self.f;
        Query {
            uv: [self.u(x, y), self.v(y)],
            duv_dx: [(self.alpha / y) as f32, 0.0],
            duv_dy: [(-self.alpha * x / (y * y)) as f32, (-c / (y * y)) as f32],
        }
    }

    /// Every pixel's query, row by row.
    #[must_use]
    pub fn queries(&self) -> Vec<Query> {
        (0..self.h).flat_map(|py| (0..self.w).map(move |px| self.query(px, py))).collect()
    }
}

/// A point located on a [`Factor`]'s axis: for the square wave t = u cells; for the linear
/// interpolant the texel `i` at or before it, the fraction `t` past it, and whole `periods`.
#[derive(Debug, Clone, Copy)]
pub struct At {
    t: f64,
    periods: f64,
    i: usize,
}

/// A periodic function of one normalized coordinate (period 1): one factor of a separable texture.
#[derive(Debug, Clone)]
pub enum Factor {
    /// The square wave sq(u cells): +1 on even cells, -1 on odd ones (`cells` even).
    Square { cells: f64 },
    /// The linear interpolation of `n` values at texel centres (i + 1/2) / n, wrapping:
    /// what bilinear filtering reconstructs along one axis. `prefix[i]` = the integral
    /// of the interpolant over texel coordinates [0, i] (s = u n - 1/2).
    Linear { values: Vec<f64>, prefix: Vec<f64> },
}

impl Factor {
    #[must_use]
    pub fn linear(values: Vec<f64>) -> Self {
        let n = values.len();
        let mut prefix = Vec::with_capacity(n + 1);
        prefix.push(0.0);
        for i in 0..n {
            prefix.push(prefix[i] + 0.5 * (values[i] + values[(i + 1) % n]));
        }
        Factor::Linear { values, prefix }
    }

    /// The value stored in texel `i` of an `n`-texel axis (the texel centre's value).
    #[must_use]
    pub fn texel(&self, i: usize, n: usize) -> f64 {
        match self {
            Factor::Square { .. } => self.value((i as f64 + 0.5) / n as f64),
            Factor::Linear { values, .. } => values[i],
        }
    }

    /// Where `u` falls: what [`value_at`](Self::value_at) and [`integral_at`](Self::integral_at)
    /// need, shared by every factor of the same kind and size (the reference locates once per point).
    #[inline]
    #[must_use]
    pub fn at(&self, u: f64) -> At {
        match self {
            Factor::Square { cells } => At { t: u * cells, periods: 0.0, i: 0 },
            Factor::Linear { values, .. } => {
                let n = values.len() as f64;
                // texel coordinate s = u n - 1/2: texel centres at integers
                let s = u * n - 0.5;
                let periods = (s / n).floor();
                let within = s - periods * n;
                let i = (within.floor() as usize).min(values.len() - 1);
                At { t: within - i as f64, periods, i }
            }
        }
    }

    /// The continuous function at `u`.
    #[must_use]
    pub fn value(&self, u: f64) -> f64 {
        self.value_at(self.at(u))
    }

    /// An antiderivative in u (differences of it are integrals).
    #[must_use]
    pub fn integral(&self, u: f64) -> f64 {
        self.integral_at(self.at(u))
    }

    #[inline]
    #[must_use]
    pub fn value_at(&self, at: At) -> f64 {
        match self {
            Factor::Square { .. } => {
                if at.t.floor().rem_euclid(2.0) == 0.0 {
                    1.0
                } else {
                    -1.0
                }
            }
            Factor::Linear { values, .. } => {
                let r = at.t;
                values[at.i] * (1.0 - r) + values[(at.i + 1) % values.len()] * r
            }
        }
    }

    #[inline]
    #[must_use]
    pub fn integral_at(&self, at: At) -> f64 {
        match self {
            Factor::Square { cells } => {
                // the square wave's antiderivative is the triangle wave of period 2 (cells)
                let r = at.t - 2.0 * (0.5 * at.t).floor();
                (if r < 1.0 { r } else { 2.0 - r }) / cells
            }
            Factor::Linear { values, prefix } => {
                let n = values.len();
                let (a, b, r) = (values[at.i], values[(at.i + 1) % n], at.t);
                (at.periods * prefix[n] + prefix[at.i] + a * r + 0.5 * (b - a) * r * r) / n as f64
            }
        }
    }

    /// Where the function or its derivative jumps: u = (j + offset) spacing for integers j.
    #[must_use]
    pub fn breaks(&self) -> (f64, f64) {
        match self {
            Factor::Square { cells } => (1.0 / cells, 0.0),
            Factor::Linear { values, .. } => (1.0 / values.len() as f64, 0.5),
        }
    }
}

/// A texture base + sum of w_k f_k(u) g_k(v), per RGB channel: its texels
/// are the functions at texel centres, and its continuous form is the
/// functions themselves.
#[derive(Debug, Clone)]
pub struct Separable {
    /// Texels per side (square).
    pub n: usize,
    pub base: [f64; 3],
    /// (weight per channel, f in u, g in v); every f and every g is the same kind and size
    /// (so that they share their breaks and where a point falls).
    pub terms: Vec<([f64; 3], Factor, Factor)>,
}

fn hash(i: u64) -> f64 {
    let mut v = i.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    v = (v ^ (v >> 31)).wrapping_mul(0x7FB5_D329_728E_A185);
    v = (v ^ (v >> 27)).wrapping_mul(0x81DA_DEF4_BC2D_D44D);
    (v >> 11) as f64 / (1u64 << 53) as f64
}

/// `n` values in [-1, 1]: sinusoids of frequencies spread up to 0.94 x Nyquist
/// (whole cycles per tile, so the axis wraps seamlessly) and white noise.
fn busy_axis(n: usize, seed: u64) -> Vec<f64> {
    let waves: Vec<(f64, f64)> = (0..12)
        .map(|j| {
            let top = 0.47 * n as f64;
            let freq = (top * (j as f64 / 11.0).powi(2)).round().max(1.0);
            (freq, std::f64::consts::TAU * hash(seed * 1000 + j))
        })
        .collect();
    (0..n)
        .map(|i| {
            let x = i as f64 / n as f64;
            let s: f64 = waves.iter().map(|&(f, p)| (std::f64::consts::TAU * f * x + p).cos()).sum::<f64>();
            0.7 * s / waves.len() as f64 + 0.3 * (2.0 * hash(seed * 1000 + 500 + i as u64) - 1.0)
        })
        .collect()
}

impl Separable {
    /// The high-frequency image: 0.5 + three rank-1 terms of busy axes, different per
    /// channel, within [0, 1]; its continuous form is level 0 reconstructed bilinearly.
    #[must_use]
    pub fn busy(n: usize) -> Self {
        let w = [[0.25, 0.1, 0.15], [0.15, 0.25, 0.1], [0.1, 0.15, 0.25]];
        let terms = (0..3)
            .map(|k| {
                (w[k], Factor::linear(busy_axis(n, 2 * k as u64 + 1)), Factor::linear(busy_axis(n, 2 * k as u64 + 2)))
            })
            .collect();
        Separable { n, base: [0.5; 3], terms }
    }

    /// The checkerboard of `k`-texel cells, 0 and 1: 1/2 - 1/2 sq(u) sq(v), sharp edges.
    #[must_use]
    pub fn checker(n: usize, k: usize) -> Self {
        let cells = (n / k) as f64;
        Separable { n, base: [0.5; 3], terms: vec![([-0.5; 3], Factor::Square { cells }, Factor::Square { cells })] }
    }

    /// Level 0: the texels (RGB, linear).
    #[must_use]
    pub fn image(&self) -> Image {
        let n = self.n;
        let cols: Vec<Vec<f64>> = self.terms.iter().map(|(_, f, _)| (0..n).map(|i| f.texel(i, n)).collect()).collect();
        let rows: Vec<Vec<f64>> = self.terms.iter().map(|(_, _, g)| (0..n).map(|i| g.texel(i, n)).collect()).collect();
        Image::from_fn(n as u32, n as u32, 3, |x, y, c| {
            let mut s = self.base[c];
            for (k, (w, _, _)) in self.terms.iter().enumerate() {
                s += w[c] * cols[k][x as usize] * rows[k][y as usize];
            }
            s as f32
        })
    }

    /// The continuous texture at (u, v).
    #[must_use]
    pub fn value(&self, u: f64, v: f64) -> [f64; 3] {
        let mut out = self.base;
        for (w, f, g) in &self.terms {
            let p = f.value(u) * g.value(v);
            for c in 0..3 {
                out[c] += w[c] * p;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn query_derivatives_are_the_mappings_derivatives() {
        let scene = Scene::new(128);
        let h = 1e-4;
        for (px, py) in [(0, 0), (127, 0), (40, 20), (100, 63)] {
            let q = scene.query(px, py);
            let (x0, y0) = scene.pixel_box(px, py);
            let (x, y) = (x0 + 0.5, y0 + 0.5);
            assert_eq!(q.uv, [scene.u(x, y), scene.v(y)]);
            // central differences of the mapping itself
            let du_dx = (scene.u(x + h, y) - scene.u(x - h, y)) / (2.0 * h);
            let du_dy = (scene.u(x, y + h) - scene.u(x, y - h)) / (2.0 * h);
            let dv_dy = (scene.v(y + h) - scene.v(y - h)) / (2.0 * h);
            for (got, want) in [(q.duv_dx[0], du_dx), (q.duv_dx[1], 0.0), (q.duv_dy[0], du_dy), (q.duv_dy[1], dv_dy)] {
                assert!(
                    (got as f64 - want).abs() <= 1e-6 * want.abs().max(1e-3),
                    "pixel ({px}, {py}): {got} vs {want}"
                );
            }
        }
    }
}
