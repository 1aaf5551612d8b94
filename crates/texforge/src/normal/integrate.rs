//! Normal map -> height field: the least-squares height whose differences
//! best match the slopes the normals imply (a discrete Poisson equation).
//!
//! The slopes come from n = normalize(-s gx, s grow, 1): gx = -nx / (s nz),
//! grow = ny / (s nz) in height units per texel. Each pair of neighbours
//! (p, q = p + one texel) gets the target h(q) - h(p) = mean of the two
//! texels' slopes, and the heights minimize the sum of squared misses. The
//! normal equations are L h = b with L the graph Laplacian of the texel grid
//! (4 - 2 cos - 2 cos on the Fourier modes when it wraps).
//!
//! - wrap: periodic grid, solved exactly with 2D FFTs (rustfft, f64)
//! - mirror: the even extension (2w x 2h) is periodic, so the same FFT solves
//!   the Neumann problem (no pairs across the border)
//! - clamp: the same Neumann problem by conjugate gradients with a multigrid
//!   V-cycle preconditioner (cell-centred, piecewise-constant transfer, Galerkin
//!   coarse operators), an independent solver that the tests check against
//!   the mirrored FFT.
//!
//! Heights are unique up to a constant: the result is shifted so its minimum is 0.

use rayon::prelude::*;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex64;

use crate::filter::Address;
use crate::image::{Image, Semantic};

/// How to solve the Poisson equation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Solver {
    /// Periodic grid, exact by FFT.
    FftWrap,
    /// Neumann border, exact by FFT of the mirrored extension.
    FftMirror,
    /// Neumann border, multigrid-preconditioned conjugate gradients.
    MultigridCg,
}

impl Solver {
    /// The solver for an address mode: wrap -> FFT, mirror -> mirrored FFT, clamp -> multigrid CG.
    #[must_use]
    pub fn for_address(address: Address) -> Self {
        match address {
            Address::Wrap => Solver::FftWrap,
            Address::Mirror => Solver::FftMirror,
            // (a height field has no border: NormalParams::check refuses it; solved as clamp)
            Address::Clamp | Address::Border(_) => Solver::MultigridCg,
        }
    }
}

/// Smallest |nz| used for slopes: normals closer to the horizon than this
/// (0.057 degrees) are read as that steep, so slopes stay finite.
pub const MIN_NZ: f64 = 1e-3;

/// Slopes (d/dx, d/drow) in height units per texel of unit normals (3
/// channels, +Y up), for gradient scale `scale`.
pub fn slopes_from_normals(normals: &Image, scale: f64) -> (Vec<f64>, Vec<f64>) {
    assert_eq!(normals.channels(), 3, "normals are 3-channel images");
    normals
        .data()
        .chunks_exact(3)
        .map(|n| {
            let nz = (n[2] as f64).max(MIN_NZ);
            (-(n[0] as f64) / (nz * scale), n[1] as f64 / (nz * scale))
        })
        .unzip()
}

/// Convergence of the conjugate-gradient solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CgReport {
    pub iterations: usize,
    /// |b - L h| / |b| at the end.
    pub relative_residual: f64,
}

/// The height field (1 channel, minimum 0, in the height units of `scale`)
/// of unit normals (3 channels, +Y up); `scale` is the forward gradient
/// scale, so that [`super::normals`] with the same scale gives the normals back.
pub fn to_height(normals: &Image, scale: f64, solver: Solver) -> (Image, Option<CgReport>) {
    let (w, h) = (normals.width() as usize, normals.height() as usize);
    let (gx, grow) = slopes_from_normals(normals, scale);
    let (mut heights, report) = match solver {
        Solver::FftWrap => (solve_periodic_fft(w, h, &gx, &grow), None),
        Solver::FftMirror => {
            // even extension: heights mirror, so x-slopes flip sign in the
            // mirrored copies along x and row-slopes in those along y
            let (w2, h2) = (2 * w, 2 * h);
            let mut ex = vec![0.0; w2 * h2];
            let mut ey = vec![0.0; w2 * h2];
            for y in 0..h2 {
                let sy = Address::Mirror.index(y as i64, h);
                for x in 0..w2 {
                    let sx = Address::Mirror.index(x as i64, w);
                    let i = sy * w + sx;
                    ex[y * w2 + x] = if x >= w { -gx[i] } else { gx[i] };
                    ey[y * w2 + x] = if y >= h { -grow[i] } else { grow[i] };
                }
            }
            let full = solve_periodic_fft(w2, h2, &ex, &ey);
            let crop = (0..h).flat_map(|y| full[y * w2..y * w2 + w].to_vec()).collect();
            (crop, None)
        }
        Solver::MultigridCg => {
            let b = neumann_rhs(w, h, &gx, &grow);
            let (x, rep) = solve_neumann_cg(w, h, &b, 1e-9, 1000);
            (x, Some(rep))
        }
    };
    let min = heights.iter().copied().fold(f64::INFINITY, f64::min);
    for v in &mut heights {
        *v -= min;
    }
    let mut out = Image::from_vec(w as u32, h as u32, 1, heights.iter().map(|&v| v as f32).collect());
    out.semantic = Semantic::Height;
    (out, report)
}

/// Target differences along x (pair (x, y)-(x+1, y)) and along rows (pair
/// (x, y)-(x, y+1)), wrapping at the far border.
fn targets(w: usize, h: usize, gx: &[f64], grow: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut tx = vec![0.0; w * h];
    let mut ty = vec![0.0; w * h];
    for y in 0..h {
        let yn = (y + 1) % h;
        for x in 0..w {
            let xn = (x + 1) % w;
            tx[y * w + x] = 0.5 * (gx[y * w + x] + gx[y * w + xn]);
            ty[y * w + x] = 0.5 * (grow[y * w + x] + grow[yn * w + x]);
        }
    }
    (tx, ty)
}

/// b of L h = b on the periodic grid: targets into a texel minus targets out of it.
fn periodic_rhs(w: usize, h: usize, gx: &[f64], grow: &[f64]) -> Vec<f64> {
    let (tx, ty) = targets(w, h, gx, grow);
    let mut b = vec![0.0; w * h];
    for y in 0..h {
        let yp = (y + h - 1) % h;
        for x in 0..w {
            let xp = (x + w - 1) % w;
            b[y * w + x] = tx[y * w + xp] - tx[y * w + x] + ty[yp * w + x] - ty[y * w + x];
        }
    }
    b
}

/// b of L h = b with no pairs across the border (Neumann).
pub fn neumann_rhs(w: usize, h: usize, gx: &[f64], grow: &[f64]) -> Vec<f64> {
    let (tx, ty) = targets(w, h, gx, grow);
    let mut b = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let mut v = 0.0;
            if x > 0 {
                v += tx[i - 1];
            }
            if x + 1 < w {
                v -= tx[i];
            }
            if y > 0 {
                v += ty[i - w];
            }
            if y + 1 < h {
                v -= ty[i];
            }
            b[i] = v;
        }
    }
    b
}

/// In-place 2D DFT (forward or inverse, unnormalized) of a w x h grid.
fn fft2(w: usize, h: usize, data: &mut [Complex64], inverse: bool) {
    let mut planner = FftPlanner::<f64>::new();
    let (fw, fh) = if inverse {
        (planner.plan_fft_inverse(w), planner.plan_fft_inverse(h))
    } else {
        (planner.plan_fft_forward(w), planner.plan_fft_forward(h))
    };
    data.par_chunks_mut(w).for_each(|row| fw.process(row));
    let mut t = vec![Complex64::new(0.0, 0.0); w * h];
    transpose(w, h, data, &mut t);
    t.par_chunks_mut(h).for_each(|col| fh.process(col));
    transpose(h, w, &t, data);
}

/// dst (h x w) = transpose of src (w x h), in tiles for the cache.
fn transpose(w: usize, h: usize, src: &[Complex64], dst: &mut [Complex64]) {
    const T: usize = 32;
    for y0 in (0..h).step_by(T) {
        for x0 in (0..w).step_by(T) {
            for y in y0..(y0 + T).min(h) {
                for x in x0..(x0 + T).min(w) {
                    dst[x * h + y] = src[y * w + x];
                }
            }
        }
    }
}

/// The mean-zero least-squares heights on the periodic grid.
fn solve_periodic_fft(w: usize, h: usize, gx: &[f64], grow: &[f64]) -> Vec<f64> {
    let b = periodic_rhs(w, h, gx, grow);
    let mut data: Vec<Complex64> = b.iter().map(|&v| Complex64::new(v, 0.0)).collect();
    fft2(w, h, &mut data, false);
    let cx: Vec<f64> = (0..w).map(|u| 2.0 - 2.0 * (std::f64::consts::TAU * u as f64 / w as f64).cos()).collect();
    let cy: Vec<f64> = (0..h).map(|v| 2.0 - 2.0 * (std::f64::consts::TAU * v as f64 / h as f64).cos()).collect();
    data.par_chunks_mut(w).enumerate().for_each(|(v, row)| {
        for (u, z) in row.iter_mut().enumerate() {
            let lambda = cx[u] + cy[v];
            // lambda is 0 only for the constant mode (and modes of a 1-texel
            // side, where b has no component): those get 0
            *z = if lambda > 1e-300 { *z / lambda } else { Complex64::new(0.0, 0.0) };
        }
    });
    fft2(w, h, &mut data, true);
    let n = (w * h) as f64;
    data.iter().map(|z| z.re / n).collect()
}

/// One grid of the multigrid hierarchy: the Neumann graph Laplacian with
/// weight `ex[y]` on every pair along x in row y and `ey[x]` on every pair
/// along y in column x (Galerkin coarsening keeps this form).
struct Level {
    w: usize,
    h: usize,
    ex: Vec<f64>,
    ey: Vec<f64>,
}

impl Level {
    fn fine(w: usize, h: usize) -> Self {
        Level { w, h, ex: vec![1.0; h], ey: vec![1.0; w] }
    }

    /// P^T L P for P constant on 2x2 blocks: pairs between blocks add up.
    fn coarse(&self) -> Self {
        let (w, h) = (self.w.div_ceil(2), self.h.div_ceil(2));
        let ex = (0..h).map(|y| self.ex[2 * y] + self.ex.get(2 * y + 1).copied().unwrap_or(0.0)).collect();
        let ey = (0..w).map(|x| self.ey[2 * x] + self.ey.get(2 * x + 1).copied().unwrap_or(0.0)).collect();
        Level { w, h, ex, ey }
    }

    fn diag(&self, x: usize, y: usize) -> f64 {
        let nx = (x > 0) as usize + (x + 1 < self.w) as usize;
        let ny = (y > 0) as usize + (y + 1 < self.h) as usize;
        self.ex[y] * nx as f64 + self.ey[x] * ny as f64
    }

    /// out = L u.
    fn apply(&self, u: &[f64], out: &mut [f64]) {
        let (w, h) = (self.w, self.h);
        out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
            let c = &u[y * w..][..w];
            for (x, o) in row.iter_mut().enumerate() {
                let mut v = 0.0;
                if x > 0 {
                    v += self.ex[y] * (c[x] - c[x - 1]);
                }
                if x + 1 < w {
                    v += self.ex[y] * (c[x] - c[x + 1]);
                }
                if y > 0 {
                    v += self.ey[x] * (c[x] - u[(y - 1) * w + x]);
                }
                if y + 1 < h {
                    v += self.ey[x] * (c[x] - u[(y + 1) * w + x]);
                }
                *o = v;
            }
        });
    }

    /// z += omega D^-1 (r - L z), `steps` times.
    fn jacobi(&self, r: &[f64], z: &mut [f64], steps: usize) {
        const OMEGA: f64 = 0.8;
        let mut lz = vec![0.0; z.len()];
        for _ in 0..steps {
            self.apply(z, &mut lz);
            z.par_chunks_mut(self.w).enumerate().for_each(|(y, row)| {
                for (x, v) in row.iter_mut().enumerate() {
                    let d = self.diag(x, y);
                    if d > 0.0 {
                        let i = y * self.w + x;
                        *v += OMEGA * (r[i] - lz[i]) / d;
                    }
                }
            });
        }
    }
}

/// One symmetric V-cycle from zero: an approximation of L^-1 r (a
/// symmetric positive operator, as conjugate gradients needs).
fn v_cycle(levels: &[Level], r: &[f64]) -> Vec<f64> {
    let l = &levels[0];
    let mut z = vec![0.0; r.len()];
    if levels.len() == 1 {
        l.jacobi(r, &mut z, 40);
        return z;
    }
    const SMOOTH: usize = 2;
    l.jacobi(r, &mut z, SMOOTH);
    let mut lz = vec![0.0; r.len()];
    l.apply(&z, &mut lz);
    let c = &levels[1];
    // restriction P^T: sum of the residual over each 2x2 block
    let mut rc = vec![0.0; c.w * c.h];
    for y in 0..l.h {
        for x in 0..l.w {
            let i = y * l.w + x;
            rc[(y / 2) * c.w + x / 2] += r[i] - lz[i];
        }
    }
    let zc = v_cycle(&levels[1..], &rc);
    for y in 0..l.h {
        for x in 0..l.w {
            z[y * l.w + x] += zc[(y / 2) * c.w + x / 2];
        }
    }
    l.jacobi(r, &mut z, SMOOTH);
    z
}

/// A dot product whose summation order does not depend on threads.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    const CHUNK: usize = 4096;
    let partial: Vec<f64> =
        a.par_chunks(CHUNK).zip(b.par_chunks(CHUNK)).map(|(x, y)| x.iter().zip(y).map(|(p, q)| p * q).sum()).collect();
    partial.iter().sum()
}

fn remove_mean(v: &mut [f64]) {
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    for x in v {
        *x -= mean;
    }
}

/// Solve L h = b (Neumann Laplacian of a w x h grid, b of zero sum) to
/// relative residual `tol` by multigrid-preconditioned conjugate gradients;
/// the mean-zero solution.
pub fn solve_neumann_cg(w: usize, h: usize, b: &[f64], tol: f64, max_iter: usize) -> (Vec<f64>, CgReport) {
    let mut levels = vec![Level::fine(w, h)];
    while levels.last().is_some_and(|l| l.w.max(l.h) > 2) {
        let c = levels.last().expect("level").coarse();
        levels.push(c);
    }
    let mut b = b.to_vec();
    remove_mean(&mut b);
    let bnorm = dot(&b, &b).sqrt();
    let mut x = vec![0.0; w * h];
    if bnorm == 0.0 {
        return (x, CgReport { iterations: 0, relative_residual: 0.0 });
    }
    let mut r = b;
    let mut z = v_cycle(&levels, &r);
    remove_mean(&mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut ap = vec![0.0; w * h];
    let mut rel = 1.0;
    for it in 1..=max_iter {
        levels[0].apply(&p, &mut ap);
        let alpha = rz / dot(&p, &ap);
        x.par_iter_mut().zip(&p).for_each(|(x, p)| *x += alpha * p);
        r.par_iter_mut().zip(&ap).for_each(|(r, a)| *r -= alpha * a);
        rel = dot(&r, &r).sqrt() / bnorm;
        if rel <= tol {
            remove_mean(&mut x);
            return (x, CgReport { iterations: it, relative_residual: rel });
        }
        z = v_cycle(&levels, &r);
        remove_mean(&mut z);
        let rz_new = dot(&r, &z);
        let beta = rz_new / rz;
        rz = rz_new;
        p.par_iter_mut().zip(&z).for_each(|(p, z)| *p = z + beta * *p);
    }
    remove_mean(&mut x);
    (x, CgReport { iterations: max_iter, relative_residual: rel })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cg_matches_the_mirrored_fft_on_the_same_problem() {
        let (w, h) = (37, 20);
        let gx: Vec<f64> = (0..w * h).map(|i| ((i * 7919) % 97) as f64 / 97.0 - 0.5).collect();
        let grow: Vec<f64> = (0..w * h).map(|i| ((i * 104_729) % 89) as f64 / 89.0 - 0.5).collect();
        let b = neumann_rhs(w, h, &gx, &grow);
        let (cg, rep) = solve_neumann_cg(w, h, &b, 1e-12, 500);
        assert!(rep.relative_residual <= 1e-12, "{rep:?}");
        // the mirrored FFT on the same slopes
        let mut n = Image::new(w as u32, h as u32, 3);
        for (i, px) in n.data_mut().chunks_exact_mut(3).enumerate() {
            let v = [-gx[i], grow[i], 1.0];
            let len = (v[0] * v[0] + v[1] * v[1] + 1.0f64).sqrt();
            px.copy_from_slice(&[(v[0] / len) as f32, (v[1] / len) as f32, (1.0 / len) as f32]);
        }
        let (gx2, grow2) = slopes_from_normals(&n, 1.0);
        let (fft, _) = to_height(&n, 1.0, Solver::FftMirror);
        let (cg2, _) = to_height(&n, 1.0, Solver::MultigridCg);
        let max = fft.data().iter().zip(cg2.data()).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        assert!(max < 1e-4, "FFT and CG differ by {max}");
        // and the CG residual equation holds for the direct solve
        let b2 = neumann_rhs(w, h, &gx2, &grow2);
        let mut lx = vec![0.0; w * h];
        Level::fine(w, h).apply(&cg, &mut lx);
        let err = lx.iter().zip(&b).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(err < 1e-9 && b2.len() == b.len(), "{err}");
    }
}
