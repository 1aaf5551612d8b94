//! The exact footprint integral: the mean of a [`Separable`] texture's
//! continuous form over a pixel's screen box, in f64.
//!
//! At fixed y_s, u is linear in x_s, so the integral over x_s of f(u) is a
//! difference of f's antiderivative (the triangle wave for the square wave,
//! a piecewise quadratic for the linear interpolant). What remains is one
//! integral over y_s, smooth between known points: where v(y_s) crosses a
//! break of g, and where u at either x edge crosses a break of f. Gauss-
//! Legendre on every piece between them is exact to rounding (the pieces'
//! nearest singularity, y_s = 0, is far from each piece compared with its width).

use super::scene::{Scene, Separable};

/// Gauss-Legendre nodes and weights on [-1, 1] (Newton on the Legendre recurrence).
#[must_use]
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                let step = p1 / dp;
                x -= step;
                if step.abs() < 1e-16 {
                    break;
                }
            }
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// Push every y in (y0, y1) where `t(y)` = `scale / y + shift` crosses a
/// lattice point (j + offset) spacing. `t` is monotonic in y.
fn crossings(out: &mut Vec<f64>, (y0, y1): (f64, f64), scale: f64, shift: f64, (spacing, offset): (f64, f64)) {
    if scale == 0.0 {
        return;
    }
    let (ta, tb) = (scale / y0 + shift, scale / y1 + shift);
    let (lo, hi) = (ta.min(tb), ta.max(tb));
    let first = (lo / spacing - offset).ceil() as i64;
    let last = (hi / spacing - offset).floor() as i64;
    for j in first..=last {
        let t = (j as f64 + offset) * spacing;
        let y = scale / (t - shift);
        if y > y0 && y < y1 {
            out.push(y);
        }
    }
}

/// The rules a piece may use: Gauss-Legendre sets of increasing size (`gauss_rules`).
pub type Rules = Vec<Vec<(f64, f64)>>;

/// Gauss-Legendre rules of 2, 3, 4, 6 and `most` nodes (`most` > 6).
#[must_use]
pub fn gauss_rules(most: usize) -> Rules {
    [2, 3, 4, 6, most].into_iter().map(gauss_legendre).collect()
}

/// The smallest rule for a piece of half-width `h` at distance `y` from the singularity y = 0:
/// n nodes err by about (h / 2y)^(2n) relative; the largest rule when none gets below 1e-17.
fn nodes(rules: &Rules, h_over_y: f64) -> &[(f64, f64)] {
    let q = (0.5 * h_over_y).powi(2);
    rules.iter().find(|r| q.powi(r.len() as i32) < 1e-17).unwrap_or(&rules[rules.len() - 1])
}

/// The mean of `tex` over pixel (px, py)'s screen box, RGB, each piece by the smallest rule of `gl` that suffices.
#[must_use]
pub fn pixel_mean(scene: &Scene, tex: &Separable, gl: &Rules, px: u32, py: u32) -> [f64; 3] {
    let (x0, y0) = scene.pixel_box(px, py);
    let (x1, y1) = (x0 + 1.0, y0 + 1.0);
    let a = scene.alpha;
    let mut cuts = vec![y0, y1];
    let (f_breaks, g_breaks) = (tex.terms[0].1.breaks(), tex.terms[0].2.breaks());
    crossings(&mut cuts, (y0, y1), a * scene.f, scene.v0, g_breaks);
    for e in [x0, x1] {
        crossings(&mut cuts, (y0, y1), a * e, scene.u0, f_breaks);
    }
    cuts.sort_by(f64::total_cmp);
    let (f0, g0) = (&tex.terms[0].1, &tex.terms[0].2);
    let mut acc = [0f64; 3];
    for piece in cuts.windows(2) {
        let (mid, half) = (0.5 * (piece[0] + piece[1]), 0.5 * (piece[1] - piece[0]));
        if half <= 0.0 {
            continue;
        }
        for &(t, wgt) in nodes(gl, half / mid) {
            let y = mid + half * t;
            let (at0, at1, atv) = (f0.at(scene.u(x0, y)), f0.at(scene.u(x1, y)), g0.at(scene.v(y)));
            for (w, f, g) in &tex.terms {
                // the integral over x_s in [x0, x1] of f(a x / y + u0)
                let across = y / a * (f.integral_at(at1) - f.integral_at(at0));
                let p = wgt * half * g.value_at(atv) * across;
                for c in 0..3 {
                    acc[c] += w[c] * p;
                }
            }
        }
    }
    // the box has area 1
    std::array::from_fn(|c| tex.base[c] + acc[c])
}

#[cfg(test)]
mod tests {
    use super::super::scene::{Factor, Scene, Separable};
    use super::*;

    /// The mean of the continuous texture over the pixel box by the midpoint rule on m x m points.
    fn supersample(scene: &Scene, tex: &Separable, px: u32, py: u32, m: usize) -> [f64; 3] {
        let (x0, y0) = scene.pixel_box(px, py);
        let mut acc = [0f64; 3];
        for j in 0..m {
            let y = y0 + (j as f64 + 0.5) / m as f64;
            for i in 0..m {
                let x = x0 + (i as f64 + 0.5) / m as f64;
                let t = tex.value(scene.u(x, y), scene.v(y));
                for c in 0..3 {
                    acc[c] += t[c];
                }
            }
        }
        acc.map(|s| s / (m * m) as f64)
    }

    #[test]
    fn gauss_legendre_integrates_polynomials_of_degree_2n_minus_1() {
        let gl = gauss_legendre(6);
        for d in 0..12 {
            let q: f64 = gl.iter().map(|&(x, w)| w * x.powi(d)).sum();
            let exact = if d % 2 == 0 { 2.0 / (d + 1) as f64 } else { 0.0 };
            assert!((q - exact).abs() < 1e-14, "degree {d}: {q} vs {exact}");
        }
    }

    #[test]
    fn antiderivatives_match_the_functions() {
        let tex = Separable::busy(16);
        let checker = Separable::checker(16, 2);
        for f in [&tex.terms[0].1, &tex.terms[1].2, &checker.terms[0].1] {
            // the integral over [a, b] against a fine midpoint rule, across period boundaries and below 0
            for (a, b) in [(-1.3, -0.2), (0.01, 0.97), (0.4, 2.7)] {
                let m = 200_000;
                let h = (b - a) / m as f64;
                let mid: f64 = (0..m).map(|i| f.value(a + (i as f64 + 0.5) * h)).sum::<f64>() * h;
                let exact = f.integral(b) - f.integral(a);
                // the midpoint rule errs by at most h at each jump of the square wave, by O(h^2) at a kink
                let tol = match f {
                    Factor::Square { cells } => ((b - a) * cells + 2.0) * h,
                    Factor::Linear { .. } => 1e-9,
                };
                assert!((mid - exact).abs() < tol, "[{a}, {b}]: midpoint {mid}, antiderivative {exact}");
            }
        }
    }

    #[test]
    fn closed_form_matches_supersampling() {
        let scene = Scene::new(128);
        let gl = gauss_rules(8);
        // near (magnified), middle, and far to the side (minified, sheared), for both textures
        for tex in [Separable::checker(64, 4), Separable::busy(64)] {
            for (px, py) in [(70, 60), (5, 30), (120, 8)] {
                let exact = pixel_mean(&scene, &tex, &gl, px, py);
                let brute = supersample(&scene, &tex, px, py, 1024);
                for c in 0..3 {
                    // the midpoint rule's error on the checker's edges is ~ edge length / m^2 per cell
                    assert!(
                        (exact[c] - brute[c]).abs() < 2e-4,
                        "pixel ({px}, {py}) channel {c}: closed form {}, supersampled {}",
                        exact[c],
                        brute[c]
                    );
                }
            }
        }
    }

    #[test]
    fn splitting_and_rule_choice_make_the_quadrature_converged() {
        // a missed break leaves a kink inside a piece, a rule chosen too small a smooth piece
        // underresolved: either would differ from 12 nodes everywhere by far more than 1e-11
        let scene = Scene::new(128);
        let (adaptive, twelve) = (gauss_rules(8), vec![gauss_legendre(12)]);
        for tex in [Separable::checker(64, 4), Separable::busy(64)] {
            for py in (0..scene.h).step_by(7) {
                for px in (0..scene.w).step_by(13) {
                    let a = pixel_mean(&scene, &tex, &adaptive, px, py);
                    let b = pixel_mean(&scene, &tex, &twelve, px, py);
                    for c in 0..3 {
                        assert!((a[c] - b[c]).abs() < 1e-11, "pixel ({px}, {py}): {} vs {}", a[c], b[c]);
                    }
                }
            }
        }
    }

    #[test]
    fn library_bilinear_reconstructs_the_separable_form() {
        use texforge::sample::{SampledTexture, Sampler};
        let tex = Separable::busy(32);
        let sampled = SampledTexture::new(&texforge::image::Texture::single(tex.image())).unwrap();
        let mut lookup = sampled.lookup(&Sampler::bilinear()).unwrap();
        for i in 0..200 {
            let (u, v) = (-3.0 + i as f64 * 0.0371, 5.0 - i as f64 * 0.0193);
            let got = lookup.sample([u, v], [0.0; 2], [0.0; 2]);
            let want = tex.value(u, v);
            for c in 0..3 {
                assert!((got[c] as f64 - want[c]).abs() < 1e-5, "({u}, {v}) channel {c}: {} vs {}", got[c], want[c]);
            }
        }
    }
}
