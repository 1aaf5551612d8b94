//! Height -> normal: speed of each operator (1 thread, all threads) and its
//! angular error against analytic normals, on height fields whose gradients
//! are known in closed form, at several resolutions of the same surface.
//!
//! The surfaces live on the unit square (world units), sampled at texel
//! centres ((x + 0.5) / n, (y + 0.5) / n) with v growing down the image; the
//! texture is 1 world unit wide (`--size 1`), so the gradient scale is n and
//! every resolution should give the same normals. The analytic normal is
//! normalize(-dh/du, +dh/dv, 1) (+Y up = -v), evaluated in f64 here,
//! independently of the operators. The "fast vs reference" column checks the
//! fast path against [`reference`], the operators written from their
//! definitions in f64.

mod reference;

use std::f64::consts::TAU;

use rayon::prelude::*;

use super::{BenchConfig, Table, on_threads, sig, time_best};
use texforge::filter::Address;
use texforge::image::Image;
use texforge::normal::{self, NormalParams, Operator, angle_deg};

/// An analytic height field: h(u, v) and its gradient (dh/du, dh/dv).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Field {
    /// Four products of sines, frequencies 1 to 17 per unit (tiles).
    Sines,
    /// exp(-r^2 / 2 sigma^2), sigma = 0.08, amplitude 0.1.
    Bump,
    /// 0.1 max(0, 1 - r / 0.3): a kink at the apex and at the rim.
    Cone,
    /// 0.05 on u in [0.25, 0.75), else 0: two discontinuities (normals are
    /// (0, 0, 1) everywhere the derivative exists).
    Step,
}

const FIELDS: [Field; 4] = [Field::Sines, Field::Bump, Field::Cone, Field::Step];

/// (f, g, amplitude) of A sin(2 pi f u) cos(2 pi g v).
const SINES: [(f64, f64, f64); 4] = [(1.0, 2.0, 0.06), (3.0, 5.0, 0.02), (8.0, 7.0, 0.006), (17.0, 13.0, 0.002)];

impl Field {
    fn name(self) -> &'static str {
        match self {
            Field::Sines => "sum of sines",
            Field::Bump => "Gaussian bump",
            Field::Cone => "cone (kinks)",
            Field::Step => "step",
        }
    }

    fn height(self, u: f64, v: f64) -> f64 {
        match self {
            Field::Sines => SINES.iter().map(|&(f, g, a)| a * (TAU * f * u).sin() * (TAU * g * v).cos()).sum(),
            Field::Bump => {
                let r2 = (u - 0.5).powi(2) + (v - 0.5).powi(2);
                0.1 * (-r2 / (2.0 * 0.08f64.powi(2))).exp()
            }
            Field::Cone => {
                let r = ((u - 0.5).powi(2) + (v - 0.5).powi(2)).sqrt();
                0.1 * (1.0 - r / 0.3).max(0.0)
            }
            Field::Step => {
                if (0.25..0.75).contains(&u) {
                    0.05
                } else {
                    0.0
                }
            }
        }
    }

    fn gradient(self, u: f64, v: f64) -> (f64, f64) {
        match self {
            Field::Sines => SINES.iter().fold((0.0, 0.0), |(du, dv), &(f, g, a)| {
                (
                    du + a * TAU * f * (TAU * f * u).cos() * (TAU * g * v).cos(),
                    dv - a * TAU * g * (TAU * f * u).sin() * (TAU * g * v).sin(),
                )
            }),
            Field::Bump => {
                let s2 = 0.08f64.powi(2);
                let h = self.height(u, v);
                (-h * (u - 0.5) / s2, -h * (v - 0.5) / s2)
            }
            Field::Cone => {
                let (du, dv) = (u - 0.5, v - 0.5);
                let r = (du * du + dv * dv).sqrt();
                if r >= 0.3 || r == 0.0 { (0.0, 0.0) } else { (-0.1 / 0.3 * du / r, -0.1 / 0.3 * dv / r) }
            }
            Field::Step => (0.0, 0.0),
        }
    }

    /// The analytic unit normal, +Y up.
    fn normal(self, u: f64, v: f64) -> [f64; 3] {
        let (du, dv) = self.gradient(u, v);
        let len = (du * du + dv * dv + 1.0).sqrt();
        [-du / len, dv / len, 1.0 / len]
    }

    fn sample(self, n: usize) -> Image {
        let mut data = vec![0.0f32; n * n];
        data.par_chunks_mut(n).enumerate().for_each(|(y, row)| {
            let v = (y as f64 + 0.5) / n as f64;
            for (x, h) in row.iter_mut().enumerate() {
                *h = self.height((x as f64 + 0.5) / n as f64, v) as f32;
            }
        });
        Image::from_vec(n as u32, n as u32, 1, data)
    }
}

/// Angular error (mean, RMS, max, in degrees) of `normals` against the
/// field's, over every `stride`-th row; also the mean tilt from vertical.
fn errors(field: Field, normals: &Image, stride: usize) -> (f64, f64, f64, f64) {
    let n = normals.width() as usize;
    let rows: Vec<(f64, f64, f64, f64, usize)> = (0..n)
        .step_by(stride)
        .collect::<Vec<_>>()
        .par_iter()
        .map(|&y| {
            let v = (y as f64 + 0.5) / n as f64;
            let (mut sum, mut sq, mut max, mut tilt) = (0.0, 0.0, 0.0f64, 0.0);
            for x in 0..n {
                let t = normals.texel(x as u32, y as u32);
                let got = [t[0] as f64, t[1] as f64, t[2] as f64];
                let e = angle_deg(got, field.normal((x as f64 + 0.5) / n as f64, v));
                sum += e;
                sq += e * e;
                max = max.max(e);
                tilt += angle_deg(got, [0.0, 0.0, 1.0]);
            }
            (sum, sq, max, tilt, n)
        })
        .collect();
    // rows summed in row order: the same figures on any thread count
    let (mut sum, mut sq, mut max, mut tilt, mut count) = (0.0, 0.0, 0.0f64, 0.0, 0);
    for r in rows {
        sum += r.0;
        sq += r.1;
        max = max.max(r.2);
        tilt += r.3;
        count += r.4;
    }
    let c = count as f64;
    (sum / c, (sq / c).sqrt(), max, tilt / c)
}

/// The analytic mean tilt of a field at resolution n (same rows as [`errors`]).
fn analytic_tilt(field: Field, n: usize, stride: usize) -> f64 {
    let mut tilt = 0.0;
    let mut count = 0;
    for y in (0..n).step_by(stride) {
        for x in 0..n {
            tilt += angle_deg(field.normal((x as f64 + 0.5) / n as f64, (y as f64 + 0.5) / n as f64), [0.0, 0.0, 1.0]);
            count += 1;
        }
    }
    tilt / count as f64
}

/// The section's tables, in BENCHMARKS.md order.
pub fn run(cfg: &BenchConfig) -> Vec<Table> {
    let sizes: &[usize] = if cfg.quick { &[64, 256] } else { &[512, 2048, 8192] };
    let mut speed = Table::new(
        "Height -> normal map: speed",
        format!(
            "f32 height in, 3 x f32 unit normals out (into a reused buffer), wrap addressing, sum-of-sines field; best of several runs. \
             Threads: 1 and {}. The last column compares the fast path with the bench's f64 reference (largest angle between them) at the smallest size: each operator from its definition (derivative along times smoothing across, normalized to a ramp's slope), taps read with wrap addressing from the same f32 height Image (a library type), the normals rounded to f32 like the output.",
            cfg.threads
        ),
        &["operator", "size", "Mpixel/s, 1 thread", "Mpixel/s, all threads", "speed-up", "fast vs reference"],
    );
    let mut error = Table::new(
        "Height -> normal map: angular error against analytic normals",
        "Degrees, mean / RMS / max over the texels (every (n/512)-th row at large sizes). The texture spans 1 world unit \
         (--size 1); smooth fields converge as the grid refines, kinks and the step keep a large max at their few texels.",
        &["field", "size", "central", "sobel", "scharr", "prewitt", "sobel5", "multiscale"],
    );
    let mut independence = Table::new(
        "Resolution independence",
        "Mean tilt from vertical (degrees) of the Gaussian bump computed at each size with --size 1, against the analytic mean tilt: \
         the same surface gives the same normals at any resolution.",
        &["operator", "analytic"].into_iter().chain(sizes.iter().map(|_| "")).collect::<Vec<_>>(),
    );
    for (i, n) in sizes.iter().enumerate() {
        independence.headers[2 + i] = format!("{n}^2");
    }
    let mut tilts = vec![vec![String::new(); sizes.len()]; Operator::ALL.len()];
    let mut analytic = String::new();
    let mut cells: Vec<Vec<String>> = vec![];

    for &n in sizes {
        let stride = (n / 512).max(1);
        let reps = if cfg.quick {
            1
        } else if n <= 512 {
            20
        } else if n <= 2048 {
            4
        } else {
            2
        };
        for field in FIELDS {
            let height = field.sample(n);
            let mut row = vec![field.name().to_string(), format!("{n}^2")];
            for (oi, op) in Operator::ALL.into_iter().enumerate() {
                let params = NormalParams { address: Address::Wrap, scale: n as f64, ..NormalParams::new(op) };
                let normals = if field == Field::Sines {
                    // into a reused buffer: the kernel, not the page faults of a fresh 12n^2-byte allocation
                    let mut out = normal::normals(&height, &params);
                    let (t1, _) =
                        on_threads(1, || time_best(reps, || normal::normals_into(&height, &params, &mut out)));
                    let (tn, _) = on_threads(cfg.threads, || {
                        time_best(reps, || normal::normals_into(&height, &params, &mut out))
                    });
                    let mp = (n * n) as f64 / 1e6;
                    let check = if n == sizes[0] {
                        let reference = reference::normals(height.data(), n, n, op, params.scale);
                        // the reference rounded to f32 like the output it is compared with
                        let max = out
                            .data()
                            .chunks_exact(3)
                            .zip(&reference)
                            .map(|(a, b)| angle_deg(to64(a), b.map(|v| v as f32 as f64)))
                            .fold(0.0, f64::max);
                        format!("{} deg", sig(max, 2))
                    } else {
                        String::new()
                    };
                    speed.row(vec![
                        op.name().into(),
                        format!("{n}^2"),
                        sig(mp / t1, 3),
                        sig(mp / tn, 3),
                        sig(t1 / tn, 2),
                        check,
                    ]);
                    out
                } else {
                    on_threads(cfg.threads, || normal::normals(&height, &params))
                };
                let (mean, rms, max, tilt) = errors(field, &normals, stride);
                row.push(format!("{} / {} / {}", sig(mean, 2), sig(rms, 2), sig(max, 2)));
                if field == Field::Bump {
                    let si = sizes.iter().position(|&s| s == n).expect("size");
                    tilts[oi][si] = sig(tilt, 5);
                    if oi == 0 && si == sizes.len() - 1 {
                        analytic = sig(analytic_tilt(field, n, stride), 5);
                    }
                }
            }
            cells.push(row);
        }
    }
    // error rows grouped by field, sizes ascending
    for field in FIELDS {
        for r in cells.iter().filter(|r| r[0] == field.name()) {
            error.row(r.clone());
        }
    }
    for (oi, op) in Operator::ALL.into_iter().enumerate() {
        let mut row = vec![op.name().to_string(), analytic.clone()];
        row.extend(tilts[oi].iter().cloned());
        independence.row(row);
    }
    vec![speed, error, independence]
}

fn to64(v: &[f32]) -> [f64; 3] {
    [v[0] as f64, v[1] as f64, v[2] as f64]
}
