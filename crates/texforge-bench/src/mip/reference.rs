//! The f64 reference for the mip section, written apart from `filter` and
//! `mip`: its own kernel formulas, its own integration (adaptive Simpson to
//! 1e-13 on each piece between breakpoints), its own address mapping
//! (mirrored repeat), its own sRGB curve ([`crate::srgb::exact`]), and
//! straightforward separable loops in f64 (rows first, then columns: the
//! other order from the fast path).

use rayon::prelude::*;

use crate::srgb::exact;

/// The kernels by name, as the issue defines them.
#[derive(Debug, Clone, Copy)]
pub enum RefKernel {
    Box,
    Tent,
    Kaiser { w: f64, a: f64, s: f64 },
    Lanczos3,
    Mitchell,
}

fn i0(x: f64) -> f64 {
    // sum_k ((x/2)^k / k!)^2
    let mut sum = 0.0;
    let mut term = 1.0;
    for k in 0..200 {
        if k > 0 {
            term *= (x / 2.0) / k as f64;
        }
        sum += term * term;
        if term * term < 1e-18 * sum {
            break;
        }
    }
    sum
}

fn sinc_pi(x: f64) -> f64 {
    if x == 0.0 { 1.0 } else { (std::f64::consts::PI * x).sin() / (std::f64::consts::PI * x) }
}

impl RefKernel {
    fn radius(self) -> f64 {
        match self {
            RefKernel::Box => 0.5,
            RefKernel::Tent => 1.0,
            RefKernel::Kaiser { w, .. } => w,
            RefKernel::Lanczos3 => 3.0,
            RefKernel::Mitchell => 2.0,
        }
    }

    fn at(self, x: f64) -> f64 {
        let t = x.abs();
        match self {
            RefKernel::Box => (t < 0.5) as u8 as f64,
            RefKernel::Tent => (1.0 - t).max(0.0),
            RefKernel::Kaiser { w, a, s } => {
                if t >= w {
                    0.0
                } else {
                    sinc_pi(x * s) * i0(a * (1.0 - (x / w) * (x / w)).sqrt()) / i0(a)
                }
            }
            RefKernel::Lanczos3 => {
                if t >= 3.0 {
                    0.0
                } else {
                    sinc_pi(x) * sinc_pi(x / 3.0)
                }
            }
            RefKernel::Mitchell => {
                // (1/6) [ (12-9B-6C)|x|^3 + (-18+12B+6C)|x|^2 + (6-2B) ] etc., B = C = 1/3
                if t < 1.0 {
                    (7.0 * t * t * t - 12.0 * t * t + 16.0 / 3.0) / 6.0
                } else if t < 2.0 {
                    (-7.0 / 3.0 * t * t * t + 12.0 * t * t - 20.0 * t + 32.0 / 3.0) / 6.0
                } else {
                    0.0
                }
            }
        }
    }

    /// The integral over [a, b], split where the kernel has kinks or jumps.
    fn integral(self, a: f64, b: f64) -> f64 {
        let r = self.radius();
        let (a, b) = (a.max(-r), b.min(r));
        if a >= b {
            return 0.0;
        }
        let mut cuts = vec![a];
        let step = 0.5; // every half-integer covers the breakpoints of all five kernels
        let mut c = (a / step).floor() * step + step;
        while c < b {
            cuts.push(c);
            c += step;
        }
        cuts.push(b);
        cuts.windows(2).map(|p| simpson(&|x| self.at(x), p[0], p[1], 1e-13, 40)).sum()
    }
}

/// Adaptive Simpson on [a, b] to tolerance `tol` (Richardson-corrected).
fn simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, tol: f64, depth: u32) -> f64 {
    // (a, b) with f at a, mid, b, and the panel's Simpson estimate
    struct Panel {
        a: f64,
        b: f64,
        fa: f64,
        fm: f64,
        fb: f64,
        whole: f64,
    }
    fn rec(f: &dyn Fn(f64) -> f64, p: Panel, tol: f64, depth: u32) -> f64 {
        let m = 0.5 * (p.a + p.b);
        let (lm, rm) = (0.5 * (p.a + m), 0.5 * (m + p.b));
        let (flm, frm) = (f(lm), f(rm));
        let left = (m - p.a) / 6.0 * (p.fa + 4.0 * flm + p.fm);
        let right = (p.b - m) / 6.0 * (p.fm + 4.0 * frm + p.fb);
        if depth == 0 || (left + right - p.whole).abs() <= 15.0 * tol {
            left + right + (left + right - p.whole) / 15.0
        } else {
            rec(f, Panel { a: p.a, b: m, fa: p.fa, fm: flm, fb: p.fm, whole: left }, tol / 2.0, depth - 1)
                + rec(f, Panel { a: m, b: p.b, fa: p.fm, fm: frm, fb: p.fb, whole: right }, tol / 2.0, depth - 1)
        }
    }
    let (fa, fb, fm) = (f(a), f(b), f(0.5 * (a + b)));
    let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    rec(f, Panel { a, b, fa, fm, fb, whole }, tol, depth)
}

/// Mirrored repeat (edge texel repeated), the bench's address mode.
fn mirror(i: i64, n: usize) -> usize {
    let n = n as i64;
    let p = i.rem_euclid(2 * n);
    (if p < n { p } else { 2 * n - 1 - p }) as usize
}

/// For each output texel: (source texel, weight), weights summing to 1.
pub fn taps(k: RefKernel, n: usize, m: usize) -> Vec<Vec<(usize, f64)>> {
    if n == m {
        return (0..n).map(|i| vec![(i, 1.0)]).collect();
    }
    let ratio = n as f64 / m as f64;
    (0..m)
        .into_par_iter()
        .map(|j| {
            let c = (j as f64 + 0.5) * ratio;
            let lo = (c - k.radius() * ratio).floor() as i64 - 1;
            let hi = (c + k.radius() * ratio).ceil() as i64 + 1;
            let mut t: Vec<(usize, f64)> = Vec::new();
            for i in lo..hi {
                let w = k.integral((i as f64 - c) / ratio, (i as f64 + 1.0 - c) / ratio);
                if w != 0.0 {
                    t.push((mirror(i, n), w));
                }
            }
            let s: f64 = t.iter().map(|p| p.1).sum();
            t.iter().map(|&(i, w)| (i, w / s)).collect()
        })
        .collect()
}

/// Separable resampling of w x h x c f64 values to m_w x m_h: rows, then columns.
pub fn resample(src: &[f64], w: usize, h: usize, c: usize, k: RefKernel, mw: usize, mh: usize) -> Vec<f64> {
    let (tx, ty) = (taps(k, w, mw), taps(k, h, mh));
    let mut rows = vec![0f64; mw * h * c];
    rows.par_chunks_mut(mw * c).enumerate().for_each(|(y, out)| {
        for (x, t) in tx.iter().enumerate() {
            for ch in 0..c {
                out[x * c + ch] = t.iter().map(|&(i, wt)| wt * src[(y * w + i) * c + ch]).sum();
            }
        }
    });
    let mut out = vec![0f64; mw * mh * c];
    out.par_chunks_mut(mw * c).enumerate().for_each(|(y, o)| {
        for &(i, wt) in &ty[y] {
            for (v, s) in o.iter_mut().zip(&rows[i * mw * c..(i + 1) * mw * c]) {
                *v += wt * s;
            }
        }
    });
    out
}

/// The levels of a full chain of an n x n image (the GL / Vulkan rule): floor(log2 n) + 1.
pub fn chain_len(n: usize) -> usize {
    (usize::BITS - n.leading_zeros()) as usize
}

/// The reference chain of straight-alpha RGBA (`c` = 4) linear values:
/// premultiplied, resampled from the base or the previous level, divided.
pub fn chain(
    base: &[f64],
    w: usize,
    h: usize,
    c: usize,
    k: RefKernel,
    from_base: bool,
    levels: usize,
) -> Vec<Vec<f64>> {
    let mut pre = base.to_vec();
    for px in pre.chunks_exact_mut(c) {
        let a = px[c - 1];
        for v in &mut px[..c - 1] {
            *v *= a;
        }
    }
    let mut out = vec![base.to_vec()];
    let mut prev = (pre.clone(), w, h);
    for l in 1..levels {
        let (lw, lh) = ((w >> l).max(1), (h >> l).max(1));
        let (src, sw, sh) = if from_base { (&pre, w, h) } else { (&prev.0, prev.1, prev.2) };
        let level = resample(src, sw, sh, c, k, lw, lh);
        let mut straight = level.clone();
        for px in straight.chunks_exact_mut(c) {
            let a = px[c - 1];
            for v in &mut px[..c - 1] {
                *v = if a > 0.0 { *v / a } else { 0.0 };
            }
            px[c - 1] = a.clamp(0.0, 1.0);
        }
        out.push(straight);
        prev = (level, lw, lh);
    }
    out
}

/// 8-bit sRGB code of a linear value, exact curve in f64, round to nearest.
pub fn code(v: f64, colour: bool) -> u8 {
    let e = if colour { exact::encode(v.clamp(0.0, 1.0)) } else { v.clamp(0.0, 1.0) };
    (e * 255.0 + 0.5).floor() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_lengths_follow_the_gl_rule() {
        let lens: Vec<usize> = [1, 2, 3, 4, 255, 256, 4096].into_iter().map(chain_len).collect();
        assert_eq!(lens, [1, 2, 2, 3, 8, 9, 13]);
    }

    #[test]
    fn a_box_halving_averages_pairs_and_keeps_a_constant() {
        let t = taps(RefKernel::Box, 4, 2);
        assert_eq!(t, vec![vec![(0, 0.5), (1, 0.5)], vec![(2, 0.5), (3, 0.5)]]);
        for k in [RefKernel::Tent, RefKernel::Lanczos3, RefKernel::Mitchell] {
            let out = resample(&[0.25; 16 * 4], 16, 4, 1, k, 8, 2);
            assert!(out.iter().all(|v| (v - 0.25).abs() < 1e-12), "{k:?}");
        }
    }
}
