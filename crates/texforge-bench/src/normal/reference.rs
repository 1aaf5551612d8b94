//! The f64 reference of the height -> normal operators, written from their
//! definitions apart from `normal` (which builds its fast path and its own
//! scalar check from one shared table of taps): each operator is a
//! derivative kernel along the axis times a smoothing kernel across it,
//! divided so that a ramp of slope 1 gives 1, evaluated tap by tap with
//! wrap addressing (the only mode the bench uses), then the normal
//! normalize(-scale dh/dx, +scale dh/drow, 1) (+Y up, rows growing down).

use rayon::prelude::*;

use texforge::normal::Operator;

/// A separable estimate of dh/dx in height units per texel:
/// sum_j smooth[j] sum_k deriv[k] (h(x + k s, y + (j - c) s) - h(x - k s, ...)) / norm.
struct Separable {
    /// Weights across the axis, centred.
    smooth: &'static [f64],
    /// (k, weight of h(x + k) - h(x - k)) along the axis.
    deriv: &'static [(i64, f64)],
    /// The tap spacing in texels.
    spacing: i64,
    /// The ramp response: sum(smooth) * sum(2 k w) * spacing.
    norm: f64,
    /// This estimate's share of the operator's.
    weight: f64,
}

impl Separable {
    const fn new(smooth: &'static [f64], deriv: &'static [(i64, f64)], spacing: i64, weight: f64) -> Self {
        // const fns cannot loop over slices with iterators: the ramp response by hand
        let mut s = 0.0;
        let mut i = 0;
        while i < smooth.len() {
            s += smooth[i];
            i += 1;
        }
        let mut d = 0.0;
        let mut k = 0;
        while k < deriv.len() {
            d += 2.0 * deriv[k].0 as f64 * deriv[k].1;
            k += 1;
        }
        Separable { smooth, deriv, spacing, norm: s * d * spacing as f64, weight }
    }
}

const SOBEL_SMOOTH: &[f64] = &[1.0, 2.0, 1.0];
const CENTRAL: &[(i64, f64)] = &[(1, 1.0)];

/// The operators as sums of separable estimates (Multiscale: Sobel at
/// spacings 1, 2 and 4 weighted 1/2, 1/4, 1/4).
fn parts(op: Operator) -> Vec<Separable> {
    match op {
        Operator::Central => vec![Separable::new(&[1.0], CENTRAL, 1, 1.0)],
        Operator::Sobel => vec![Separable::new(SOBEL_SMOOTH, CENTRAL, 1, 1.0)],
        Operator::Scharr => vec![Separable::new(&[3.0, 10.0, 3.0], CENTRAL, 1, 1.0)],
        Operator::Prewitt => vec![Separable::new(&[1.0, 1.0, 1.0], CENTRAL, 1, 1.0)],
        // derivative [-1 -2 0 2 1], smoothing [1 4 6 4 1]
        Operator::Sobel5 => vec![Separable::new(&[1.0, 4.0, 6.0, 4.0, 1.0], &[(1, 2.0), (2, 1.0)], 1, 1.0)],
        Operator::Multiscale => vec![
            Separable::new(SOBEL_SMOOTH, CENTRAL, 1, 0.5),
            Separable::new(SOBEL_SMOOTH, CENTRAL, 2, 0.25),
            Separable::new(SOBEL_SMOOTH, CENTRAL, 4, 0.25),
        ],
    }
}

/// Unit normals (+Y up) of the w x ht heights `h` (row-major) for `op`
/// with slope factor `scale`, wrap addressing, all in f64.
pub fn normals(h: &[f32], w: usize, ht: usize, op: Operator, scale: f64) -> Vec<[f64; 3]> {
    let parts = parts(op);
    let at = |x: i64, y: i64| h[y.rem_euclid(ht as i64) as usize * w + x.rem_euclid(w as i64) as usize] as f64;
    let mut out = vec![[0.0; 3]; w * ht];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let y = y as i64;
        for (x, o) in row.iter_mut().enumerate() {
            let x = x as i64;
            let (mut dx, mut drow) = (0.0, 0.0);
            for p in &parts {
                let c = (p.smooth.len() / 2) as i64;
                let (mut sx, mut sr) = (0.0, 0.0);
                for (j, &a) in p.smooth.iter().enumerate() {
                    let off = (j as i64 - c) * p.spacing;
                    for &(k, d) in p.deriv {
                        let k = k * p.spacing;
                        sx += a * d * (at(x + k, y + off) - at(x - k, y + off));
                        sr += a * d * (at(x + off, y + k) - at(x + off, y - k));
                    }
                }
                dx += p.weight * sx / p.norm;
                drow += p.weight * sr / p.norm;
            }
            let (nx, ny) = (-scale * dx, scale * drow);
            let len = (nx * nx + ny * ny + 1.0).sqrt();
            *o = [nx / len, ny / len, 1.0 / len];
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_operator_gives_a_ramps_exact_slope() {
        // a ramp does not tile: only texels at least the operator's radius from the edges
        let (w, h) = (24usize, 20usize);
        let heights: Vec<f32> = (0..w * h).map(|i| 0.25 * (i % w) as f32 - 0.5 * (i / w) as f32).collect();
        for op in Operator::ALL {
            let n = normals(&heights, w, h, op, 2.0);
            let expect = {
                let (nx, ny) = (-2.0 * 0.25, 2.0 * -0.5);
                let len: f64 = (nx * nx + ny * ny + 1.0f64).sqrt();
                [nx / len, ny / len, 1.0 / len]
            };
            // how far the taps reach from the centre
            let r = parts(op)
                .iter()
                .map(|p| p.spacing * p.deriv.iter().map(|d| d.0).max().unwrap_or(0).max(p.smooth.len() as i64 / 2))
                .max()
                .unwrap_or(0) as usize;
            assert_eq!(r, op.radius(), "{op:?}");
            for y in r..h - r {
                for x in r..w - r {
                    let got = n[y * w + x];
                    assert!((0..3).all(|c| (got[c] - expect[c]).abs() < 1e-12), "{op:?} at {x},{y}: {got:?}");
                }
            }
        }
    }
}
