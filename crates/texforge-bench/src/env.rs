//! Environment-map conversions: speed against error on an analytic sky whose
//! per-texel averages are known. The sky is a sum of real spherical
//! harmonics up to band 4 (in the lat-long frame: colatitude from +Y,
//! longitude atan2(x, z)) plus a small bright disc (a "sun"). Reference
//! texel averages are computed here in f64, independently of `env`:
//! lat-long texels separably (Gauss-Legendre in colatitude times the closed
//! form in longitude), cube texels by 2x2 Gauss-Legendre with the exact
//! area element, and the disc by subdividing the texels its rim crosses
//! (exact solid angles of the parts, down to 2^-12 texel).

use std::f64::consts::{PI, TAU};

use glam::DVec3;
use rayon::prelude::*;

use super::{BenchConfig, Table, on_threads, sig, time_best};
use texforge::env::{Face, cube_coords, cube_dir, cube_texel_solid_angle, equirect_texel_solid_angle};
use texforge::env::{self as resample, Sampling, Source};
use texforge::env::{self as mips, CubeMap, Projection};
use texforge::image::Image;

/// The analytic environment.
struct Sky {
    /// (l, m, c_lm) of the band-limited part.
    coeffs: Vec<(i32, i32, f64)>,
    /// (l, m, c_lm K_lm): the coefficients times the normalization
    scaled: Vec<(usize, i32, f64)>,
    sun: DVec3,
    sun_cos: f64,
    sun_radiance: f64,
}

/// Channel gains: the three channels are the same sky scaled (the errors are
/// measured on channel 0, the time is that of real RGB data).
const GAINS: [f64; 3] = [1.0, 0.8, 0.6];

impl Sky {
    fn new() -> Self {
        let mut coeffs = vec![(0, 0, 3.0)];
        // fixed pseudo-random coefficients, small enough that L > 0 everywhere
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        for l in 1..=4 {
            for m in -l..=l {
                seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                let r = ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
                coeffs.push((l, m, 0.35 * r / l as f64));
            }
        }
        let radius = 2.0f64.to_radians();
        let scaled = coeffs.iter().map(|&(l, m, c)| (l as usize, m, c * Self::norm(l, m))).collect();
        Sky {
            coeffs,
            scaled,
            sun: DVec3::new(0.55, 0.62, -0.35).normalize(),
            sun_cos: radius.cos(),
            sun_radiance: 200.0,
        }
    }

    /// Q_l^m(z) = P_l^m(z) / (1 - z^2)^(m/2) (no Condon-Shortley phase), m >= 0.
    fn q(l: i32, m: i32, z: f64) -> f64 {
        let mut pmm = 1.0;
        for k in 0..m {
            pmm *= (2 * k + 1) as f64;
        }
        if l == m {
            return pmm;
        }
        let mut p1 = z * (2 * m + 1) as f64 * pmm;
        let mut p0 = pmm;
        for ll in m + 2..=l {
            let p2 = ((2 * ll - 1) as f64 * z * p1 - (ll + m - 1) as f64 * p0) / (ll - m) as f64;
            p0 = p1;
            p1 = p2;
        }
        p1
    }

    fn norm(l: i32, m: i32) -> f64 {
        let m = m.abs();
        let mut ratio = 1.0;
        for k in (l - m + 1)..=(l + m) {
            ratio /= k as f64;
        }
        let k = ((2 * l + 1) as f64 / (4.0 * PI) * ratio).sqrt();
        if m == 0 { k } else { k * 2f64.sqrt() }
    }

    /// The band-limited part at unit d: Y_lm as polynomials in (x, y, z),
    /// r^m cos(m phi) = Re (z + i x)^m, r^m sin(m phi) = Im (z + i x)^m.
    fn harmonics(&self, d: DVec3) -> f64 {
        let mut pw = [(1.0f64, 0.0f64); 5];
        for m in 1..5 {
            let (re, im) = pw[m - 1];
            pw[m] = (re * d.z - im * d.x, re * d.x + im * d.z);
        }
        // q[l][m] = Q_l^m(y) by the same recurrence as Sky::q
        let mut q = [[0.0f64; 5]; 5];
        let mut pmm = 1.0;
        for m in 0..5usize {
            q[m][m] = pmm;
            pmm *= (2 * m + 1) as f64;
            if m < 4 {
                q[m + 1][m] = d.y * (2 * m + 1) as f64 * q[m][m];
            }
            for l in m + 2..5 {
                q[l][m] = ((2 * l - 1) as f64 * d.y * q[l - 1][m] - (l + m - 1) as f64 * q[l - 2][m]) / (l - m) as f64;
            }
        }
        self.scaled
            .iter()
            .map(|&(l, m, cn)| {
                let (re, im) = pw[m.unsigned_abs() as usize];
                cn * q[l][m.unsigned_abs() as usize] * if m >= 0 { re } else { im }
            })
            .sum()
    }

    /// True if a texel around `c` of angular radius `r` may touch the disc.
    fn near_sun(&self, c: DVec3, r: f64) -> bool {
        c.dot(self.sun).clamp(-1.0, 1.0).acos() <= self.sun_cos.acos() + r
    }

    /// The solid angle of the disc inside the texel region `r` = [x0, x1] x
    /// [y0, y1], by subdivision: `cell` gives a region's centre, a bound on
    /// its angular radius about the centre, and its exact solid angle.
    /// Regions inside or outside the disc count whole; those its rim
    /// crosses split in four, down to 2^-12 texel, where the centre decides
    /// (an error of about 1e-6 of the texel's solid angle: the 32 x 32
    /// midpoint grid this replaces was off by up to 1e-2 on rims that run
    /// along its rows, a relative error of order 1 on a dim texel beside a
    /// sun 235 times as bright).
    fn disc_cover(&self, cell: &dyn Fn(f64, f64, f64, f64) -> (DVec3, f64, f64), r: [f64; 4], depth: u32) -> f64 {
        let (c, reach, omega) = cell(r[0], r[1], r[2], r[3]);
        let (dist, radius) = (c.dot(self.sun).clamp(-1.0, 1.0).acos(), self.sun_cos.acos());
        if dist + reach <= radius {
            return omega;
        }
        if dist - reach >= radius {
            return 0.0;
        }
        if depth == 12 {
            return if dist <= radius { omega } else { 0.0 };
        }
        let (xm, ym) = (0.5 * (r[0] + r[1]), 0.5 * (r[2] + r[3]));
        [[r[0], xm, r[2], ym], [xm, r[1], r[2], ym], [r[0], xm, ym, r[3]], [xm, r[1], ym, r[3]]]
            .iter()
            .map(|&q| self.disc_cover(cell, q, depth + 1))
            .sum()
    }

    /// The solid angle of the disc inside texel (x, y) of face `f` of n^2 texels.
    fn face_disc_cover(&self, f: Face, n: u32, x: u32, y: u32) -> f64 {
        let (m, s, t) = f.basis();
        let (m, s, t) = (m.as_dvec3(), s.as_dvec3(), t.as_dvec3());
        // [x0, x1] x [y0, y1] of the face plane at distance 1 (texel units)
        let cell = |x0: f64, x1: f64, y0: f64, y1: f64| {
            let p =
                |px: f64, py: f64| (m + (2.0 * px / n as f64 - 1.0) * s + (2.0 * py / n as f64 - 1.0) * t).normalize();
            let c = p(0.5 * (x0 + x1), 0.5 * (y0 + y1));
            // the region lies inside the cap through its farthest corner (its edges are great circles)
            let reach = [p(x0, y0), p(x1, y0), p(x0, y1), p(x1, y1)]
                .iter()
                .map(|k| k.dot(c).clamp(-1.0, 1.0).acos())
                .fold(0.0, f64::max);
            (c, reach, plane_rect_solid_angle(n, x0, x1, y0, y1))
        };
        self.disc_cover(&cell, [x as f64, x as f64 + 1.0, y as f64, y as f64 + 1.0], 0)
    }

    /// Reference lat-long of w x h: per-texel averages.
    fn latlong(&self, w: u32, h: u32) -> Vec<f64> {
        const G: [(f64, f64); 4] = [
            (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
            (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
            (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
            (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
        ];
        // row integrals of K Q(cos rho) sin^m(rho) sin(rho) d rho, two 4-point panels per row
        let rows: Vec<Vec<f64>> = (0..h)
            .into_par_iter()
            .map(|y| {
                let (r0, r1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
                self.coeffs
                    .iter()
                    .map(|&(l, m, c)| {
                        let mut s = 0.0;
                        for p in 0..2 {
                            let (a, b) = (r0 + (r1 - r0) * p as f64 / 2.0, r0 + (r1 - r0) * (p + 1) as f64 / 2.0);
                            for &(x, wg) in &G {
                                let rho = 0.5 * (a + b) + 0.5 * (b - a) * x;
                                let (sr, cr) = rho.sin_cos();
                                s += 0.5 * (b - a) * wg * Self::q(l, m.abs(), cr) * sr.powi(m.abs()) * sr;
                            }
                        }
                        c * Self::norm(l, m) * s
                    })
                    .collect()
            })
            .collect();
        let cols: Vec<Vec<f64>> = (0..w)
            .map(|x| {
                let (p0, p1) = (TAU * (x as f64 / w as f64 - 0.5), TAU * ((x + 1) as f64 / w as f64 - 0.5));
                self.coeffs
                    .iter()
                    .map(|&(_, m, _)| {
                        let mf = m.abs() as f64;
                        match m {
                            0 => p1 - p0,
                            m if m > 0 => ((mf * p1).sin() - (mf * p0).sin()) / mf,
                            _ => -((mf * p1).cos() - (mf * p0).cos()) / mf,
                        }
                    })
                    .collect()
            })
            .collect();
        let mut out = vec![0.0; (w * h) as usize];
        out.par_chunks_mut(w as usize).enumerate().for_each(|(y, row)| {
            let omega = equirect_texel_solid_angle(w, h, y as u32);
            for (x, o) in row.iter_mut().enumerate() {
                let sh: f64 = rows[y].iter().zip(&cols[x]).map(|(a, b)| a * b).sum();
                let dir = |u: f64, v: f64| {
                    let (sp, cp) = (TAU * (u - 0.5)).sin_cos();
                    let (st, ct) = (PI * (0.5 - v)).sin_cos();
                    DVec3::new(ct * sp, st, ct * cp)
                };
                let (uc, vc) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
                let rad = 2.0 * (PI / h as f64).hypot(TAU / w as f64 * (PI * vc).sin());
                let mut sun = 0.0;
                if self.near_sun(dir(uc, vc), rad) {
                    // texel [phi0, phi1] x [rho0, rho1] (rho: colatitude from +Y)
                    let cell = |u0: f64, u1: f64, v0: f64, v1: f64| {
                        let (r0, r1) = (PI * v0 / h as f64, PI * v1 / h as f64);
                        let omega = TAU * (u1 - u0) / w as f64 * (r0.cos() - r1.cos());
                        // a path along the meridian, then along the parallel, bounds the distance
                        let widest = if r0 < 0.5 * PI && r1 > 0.5 * PI { 1.0 } else { r0.sin().max(r1.sin()) };
                        let reach = 0.5 * ((r1 - r0) + TAU * (u1 - u0) / w as f64 * widest);
                        (dir(0.5 * (u0 + u1) / w as f64, 0.5 * (v0 + v1) / h as f64), reach, omega)
                    };
                    sun = self.sun_radiance
                        * self.disc_cover(&cell, [x as f64, x as f64 + 1.0, y as f64, y as f64 + 1.0], 0)
                        / omega;
                }
                *o = sh / omega + sun;
            }
        });
        out
    }

    /// Reference cube of n^2 faces: per-texel averages, faces in order.
    fn cube(&self, n: u32) -> Vec<Vec<f64>> {
        const G2: [f64; 2] = [-0.577_350_269_189_625_8, 0.577_350_269_189_625_8];
        Face::ALL
            .iter()
            .map(|&f| {
                let (m, s, t) = f.basis();
                let (m, s, t) = (m.as_dvec3(), s.as_dvec3(), t.as_dvec3());
                let mut out = vec![0.0; (n * n) as usize];
                out.par_chunks_mut(n as usize).enumerate().for_each(|(y, row)| {
                    for (x, o) in row.iter_mut().enumerate() {
                        let at = |px: f64, py: f64| {
                            let (a, b) = (2.0 * px / n as f64 - 1.0, 2.0 * py / n as f64 - 1.0);
                            let q = 1.0 + a * a + b * b;
                            ((m + a * s + b * t).normalize(), 1.0 / (q * q.sqrt()))
                        };
                        let (mut acc, mut wsum) = (0.0, 0.0);
                        for gy in G2 {
                            for gx in G2 {
                                let (d, wgt) = at(x as f64 + 0.5 + 0.5 * gx, y as f64 + 0.5 + 0.5 * gy);
                                acc += wgt * self.harmonics(d);
                                wsum += wgt;
                            }
                        }
                        let mut v = acc / wsum;
                        let (c, _) = at(x as f64 + 0.5, y as f64 + 0.5);
                        if self.near_sun(c, 4.0 / n as f64) {
                            let omega = plane_rect_solid_angle(n, x as f64, x as f64 + 1.0, y as f64, y as f64 + 1.0);
                            v += self.sun_radiance * self.face_disc_cover(f, n, x as u32, y as u32) / omega;
                        }
                        *o = v;
                    }
                });
                out
            })
            .collect()
    }
}

/// The exact solid angle of [x0, x1] x [y0, y1] (texel units) of a cube
/// face of n texels: the plane rectangle at distance 1 seen from the centre.
fn plane_rect_solid_angle(n: u32, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    let f = |x: f64, y: f64| {
        let (a, b) = (2.0 * x / n as f64 - 1.0, 2.0 * y / n as f64 - 1.0);
        (a * b).atan2((1.0 + a * a + b * b).sqrt())
    };
    f(x1, y1) - f(x0, y1) - f(x1, y0) + f(x0, y0)
}

fn rgb_image(w: u32, h: u32, values: &[f64]) -> Image {
    Image::from_fn(w, h, 3, |x, y, c| (values[(y * w + x) as usize] * GAINS[c]) as f32)
}

fn rgb_cube(n: u32, faces: &[Vec<f64>]) -> CubeMap {
    CubeMap::from_fn(n, 3, |f, x, y, c| (faces[f.index()][(y * n + x) as usize] * GAINS[c]) as f32)
}

/// (RMS relative error, max relative error, relative total-energy error) of
/// `out` (channel 0 of interleaved RGB) against `reference`, with the
/// texel solid angles `omega`.
/// Per-texel errors of `out` (channel 0) against `reference`, with texel
/// solid angles `omega` and whether each texel is away from the disc.
struct Errors {
    /// RMS of |out - ref| / ref over all texels, and over those away from the disc.
    rms: f64,
    rms_sky: f64,
    max: f64,
    /// (sum out Omega - sum ref Omega) / sum ref Omega.
    energy: f64,
}

fn errors(out: impl Iterator<Item = f64>, reference: &[f64], omega: impl Iterator<Item = (f64, bool)>) -> Errors {
    let (mut sq, mut sq_sky, mut n_sky, mut max, mut e_out, mut e_ref) =
        (0.0f64, 0.0f64, 0usize, 0.0f64, 0.0f64, 0.0f64);
    for ((o, &r), (w, far)) in out.zip(reference).zip(omega) {
        let rel = (o - r).abs() / r.abs().max(1e-12);
        sq += rel * rel;
        if far {
            sq_sky += rel * rel;
            n_sky += 1;
        }
        max = max.max(rel);
        e_out += o * w;
        e_ref += r * w;
    }
    Errors {
        rms: (sq / reference.len() as f64).sqrt(),
        rms_sky: if n_sky == 0 { f64::NAN } else { (sq_sky / n_sky as f64).sqrt() },
        max,
        energy: (e_out - e_ref) / e_ref,
    }
}

fn cube_errors(out: &CubeMap, reference: &[Vec<f64>], sky: &Sky) -> Errors {
    let n = out.size();
    let flat: Vec<f64> = reference.iter().flatten().copied().collect();
    let vals = out.faces().iter().flat_map(|f| f.data().chunks_exact(3).map(|t| t[0] as f64));
    let omega = Face::ALL.iter().flat_map(|&f| {
        (0..n * n).map(move |k| {
            let (x, y) = (k % n, k / n);
            let c = cube_dir(f, (x as f32 + 0.5) / n as f32, (y as f32 + 0.5) / n as f32).as_dvec3();
            (cube_texel_solid_angle(n, x, y), !sky.near_sun(c, (8.0 / n as f64).min(0.2)))
        })
    });
    errors(vals, &flat, omega)
}

fn latlong_errors(out: &Image, reference: &[f64], sky: &Sky) -> Errors {
    let (w, h) = (out.width(), out.height());
    let vals = out.data().chunks_exact(3).map(|t| t[0] as f64);
    let omega = (0..w * h).map(|k| {
        let (x, y) = (k % w, k / w);
        let c = texforge::env::latlong_dir((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32).as_dvec3();
        (equirect_texel_solid_angle(w, h, y), !sky.near_sun(c, (4.0 * PI / h as f64).min(0.2)))
    });
    errors(vals, reference, omega)
}

/// The largest error in the jump between neighbouring texels, relative to
/// their mean, across the 12 cube edges and inside the faces (both away from
/// the disc, whose rim makes large jumps of its own).
fn seam_errors(out: &CubeMap, reference: &[Vec<f64>], sky: &Sky) -> (f64, f64) {
    let n = out.size();
    let o = |f: Face, x: u32, y: u32| out.face(f).texel(x, y)[0] as f64;
    let r = |f: Face, x: u32, y: u32| reference[f.index()][(y * n + x) as usize];
    let far = |f: Face, x: u32, y: u32| {
        let c = cube_dir(f, (x as f32 + 0.5) / n as f32, (y as f32 + 0.5) / n as f32).as_dvec3();
        !sky.near_sun(c, 12.0 / n as f64)
    };
    let jump = |a: (Face, u32, u32), b: (Face, u32, u32)| {
        let (jo, jr) = (o(a.0, a.1, a.2) - o(b.0, b.1, b.2), r(a.0, a.1, a.2) - r(b.0, b.1, b.2));
        (jo - jr).abs() / (0.5 * (r(a.0, a.1, a.2) + r(b.0, b.1, b.2))).abs().max(1e-12)
    };
    let (mut edge, mut inner) = (0.0f64, 0.0f64);
    for &f in &Face::ALL {
        for i in 0..n {
            // the texel across each of the four edges, found by direction
            for (x, y, s, t) in [
                (0, i, -0.5, i as f32 + 0.5),
                (n - 1, i, n as f32 + 0.5, i as f32 + 0.5),
                (i, 0, i as f32 + 0.5, -0.5),
                (i, n - 1, i as f32 + 0.5, n as f32 + 0.5),
            ] {
                let (g, gs, gt) = cube_coords(cube_dir(f, s / n as f32, t / n as f32));
                let (gx, gy) = (((gs * n as f32) as u32).min(n - 1), ((gt * n as f32) as u32).min(n - 1));
                if far(f, x, y) {
                    edge = edge.max(jump((f, x, y), (g, gx, gy)));
                }
            }
        }
        for y in 0..n {
            for x in 0..n {
                if !far(f, x, y) {
                    continue;
                }
                if x + 1 < n {
                    inner = inner.max(jump((f, x, y), (f, x + 1, y)));
                }
                if y + 1 < n {
                    inner = inner.max(jump((f, x, y), (f, x, y + 1)));
                }
            }
        }
    }
    (edge, inner)
}

fn sampling_name(s: Sampling) -> String {
    match s {
        Sampling::Point => "bilinear point".into(),
        Sampling::Footprint { scale: 1.0, .. } => "footprint".into(),
        Sampling::Footprint { scale, .. } => format!("footprint x{scale}"),
        Sampling::Linear { scale: 1.0, .. } => "linear".into(),
        Sampling::Linear { scale, .. } => format!("linear x{scale}"),
        Sampling::Area { scale: 1.0, .. } => "area".into(),
        Sampling::Area { scale, .. } => format!("area x{scale}"),
    }
}

/// The samples per texel column: none for the area sampling, which takes no samples.
fn samples(s: Sampling, count: impl FnOnce() -> f64) -> Option<f64> {
    if matches!(s, Sampling::Area { .. }) { None } else { Some(count()) }
}

fn cells(e: &Errors) -> Vec<String> {
    vec![sig(e.rms, 3), sig(e.rms_sky, 3), sig(e.max, 3), sig(e.energy, 2)]
}

fn score_cube(c: &CubeMap, reference: &[Vec<f64>], sky: &Sky) -> Vec<String> {
    let (edge, inner) = seam_errors(c, reference, sky);
    let mut v = cells(&cube_errors(c, reference, sky));
    v.push(format!("{} / {}", sig(edge, 2), sig(inner, 2)));
    v
}

fn score_ll(l: &Image, reference: &[f64], sky: &Sky) -> Vec<String> {
    let mut v = cells(&latlong_errors(l, reference, sky));
    v.push("-".into());
    v
}

const LINEAR: Sampling = Sampling::Linear { scale: 1.0, max: 32 };
const POINT: Sampling = Sampling::Point;
const AREA: Sampling = Sampling::Area { scale: 1.0, max: 32 };
const FOOTPRINT: Sampling = Sampling::Footprint { scale: 1.0, max: 32 };

/// One measured conversion, as a table row.
struct Row<'a> {
    table: &'a mut Table,
    threads: usize,
    reps: usize,
}

impl Row<'_> {
    /// Time `f` on 1 and on all threads (or all only), and add the row.
    fn add<R: Send>(
        &mut self,
        name: String,
        s: Sampling,
        spt: Option<f64>,
        one: bool,
        f: impl Fn() -> R + Sync,
        score: impl Fn(&R) -> Vec<String>,
    ) {
        let t1 = if one { Some(on_threads(1, || time_best(self.reps, &f)).0) } else { None };
        let (tn, r) = on_threads(self.threads, || time_best(self.reps, &f));
        let mut cells = vec![
            name,
            sampling_name(s),
            spt.map_or("-".into(), |v| sig(v, 3)),
            t1.map_or("-".into(), |v| sig(v, 3)),
            sig(tn, 3),
        ];
        cells.extend(score(&r));
        self.table.row(cells);
    }
}

pub fn run(cfg: &BenchConfig) -> Vec<Table> {
    let sky = Sky::new();
    let sizes: &[u32] = if cfg.quick { &[16, 32] } else { &[128, 256, 512, 1024] };
    let reps = if cfg.quick { 1 } else { 3 };
    let threads_col = format!("{} threads (s)", cfg.threads);
    let headers = [
        "conversion",
        "sampling",
        "samples / texel",
        "1 thread (s)",
        threads_col.as_str(),
        "RMS rel. error",
        "RMS rel. error, sky",
        "max rel. error",
        "energy error",
        "max jump error: cube edges / inside faces",
    ];
    let note = format!(
        "Analytic sky: real SH to band 4 plus a 2-degree disc of radiance 200 over a sky of about 0.85 (RGB f32). Inputs are the exact per-texel averages (the disc's share of a texel by subdivision with exact solid angles, to 2^-12 texel); errors are per texel against the exact averages of the output texels (channel 0): RMS and max of |out - ref| / ref (over all texels, where the disc's rim dominates: a filter of the source texels spreads the light of the rim's partly covered texels into the dim texels beside them, while a point sample mostly misses it; and over the sky away from the disc), the total energy sum(L Omega) with exact solid angles, and the largest error of the jump between neighbouring texels (relative to their value) across the 12 cube edges vs inside faces, away from the disc. Times: best of {reps}; area's and linear's include building their reconstruction. \"area\" (the default) cuts each output texel's footprint polygon (corners projected into the source; shared by neighbours, so footprints tile the sphere) along the source texels' edges and integrates the source's reconstruction exactly over every piece: one linear function per texel, c + s . (x - centroid), its slopes the central differences scaled down (Barth-Jespersen) to stay within the 3x3 neighbours' range, or, at clean edges of high contrast (high/low of the 3x3 at least 4, at least 6 of the 8 neighbours near one level), two levels split by a line (Youngs' normal, placed to keep the texel's mean), so the light of a partly covered texel on the disc's rim stays on the disc's side; it takes no samples. \"footprint\" integrates the bilinear reconstruction over the footprint, ceil(extent in source texels) stratified samples per axis, so light spreads a source texel beyond the footprint; \"linear\" (`--sampling linear`) integrates the limited linear reconstruction (no two-level texels) exactly over axis-aligned boxes with the footprint's second moments: one box while the footprint spans at most 2 source texels, else ceil(extent) boxes per axis (energy is kept closely: a footprint turned against the source's axes is covered only approximately); \"bilinear point\" is one lookup at the texel centre."
    );
    let mut t = Table::new("Environment maps: lat-long <-> cube at the same texel density", note.clone(), &headers);
    let mut minify = Table::new(
        "Environment maps: minifying conversions",
        "The largest inputs above (a 4096x2048 lat-long, a 1024^2 cube) to smaller outputs: here point sampling aliases. Same measures as above.",
        &headers,
    );
    let mut largest: Option<(Image, CubeMap)> = None;
    for &n in sizes {
        let h = 2 * n;
        let ref_ll = sky.latlong(2 * h, h);
        let ref_cube = sky.cube(n);
        let src_ll = rgb_image(2 * h, h, &ref_ll);
        let src_cube = rgb_cube(n, &ref_cube);
        let ll_source = Source::panorama(&src_ll, Projection::LatLong);
        let cube_source = Source::cube(&src_cube);
        let last = n == *sizes.last().expect("sizes");
        let mut row = Row { table: &mut t, threads: cfg.threads, reps };
        for s in [AREA, FOOTPRINT, LINEAR, POINT] {
            let spt = samples(s, || resample::mean_samples(&ll_source, None, n, s));
            row.add(
                format!("latlong {}x{h} -> cube {n}^2", 2 * h),
                s,
                spt,
                true,
                || resample::to_cube(&ll_source, n, s),
                |c: &CubeMap| score_cube(c, &ref_cube, &sky),
            );
            let spt = samples(s, || resample::mean_samples(&cube_source, Some(Projection::LatLong), h, s));
            row.add(
                format!("cube {n}^2 -> latlong {}x{h}", 2 * h),
                s,
                spt,
                true,
                || resample::to_panorama(&cube_source, Projection::LatLong, 2 * h, h, s),
                |l: &Image| score_ll(l, &ref_ll, &sky),
            );
            if last || (!cfg.quick && n != 256) {
                continue; // round trips at one size keep the full run short
            }
            row.add(
                format!("latlong {}x{h} -> cube {n}^2 -> latlong", 2 * h),
                s,
                None,
                false,
                || {
                    let c = resample::to_cube(&ll_source, n, s);
                    resample::to_panorama(&Source::cube(&c), Projection::LatLong, 2 * h, h, s)
                },
                |l: &Image| score_ll(l, &ref_ll, &sky),
            );
            row.add(
                format!("cube {n}^2 -> latlong -> cube"),
                s,
                None,
                false,
                || {
                    let l = resample::to_panorama(&cube_source, Projection::LatLong, 2 * h, h, s);
                    resample::to_cube(&Source::panorama(&l, Projection::LatLong), n, s)
                },
                |c: &CubeMap| score_cube(c, &ref_cube, &sky),
            );
        }
        if last {
            largest = Some((src_ll, src_cube));
        }
    }

    let (src_ll, src_cube) = largest.expect("a largest size");
    let (big_n, big_h) = (src_cube.size(), src_ll.height());
    let ll_source = Source::panorama(&src_ll, Projection::LatLong);
    let cube_source = Source::cube(&src_cube);
    let mut row = Row { table: &mut minify, threads: cfg.threads, reps };
    for div in [4u32, 16] {
        let (n, h) = (big_n / div, big_h / div);
        let (ref_cube, ref_ll) = (sky.cube(n), sky.latlong(2 * h, h));
        for s in [AREA, FOOTPRINT, LINEAR, POINT] {
            let spt = samples(s, || resample::mean_samples(&ll_source, None, n, s));
            row.add(
                format!("latlong {}x{big_h} -> cube {n}^2", 2 * big_h),
                s,
                spt,
                false,
                || resample::to_cube(&ll_source, n, s),
                |c: &CubeMap| score_cube(c, &ref_cube, &sky),
            );
            let spt = samples(s, || resample::mean_samples(&cube_source, Some(Projection::LatLong), h, s));
            row.add(
                format!("cube {big_n}^2 -> latlong {}x{h}", 2 * h),
                s,
                spt,
                false,
                || resample::to_panorama(&cube_source, Projection::LatLong, 2 * h, h, s),
                |l: &Image| score_ll(l, &ref_ll, &sky),
            );
        }
    }

    // mip chains against the exact averages of each level
    let n0 = if cfg.quick { 32 } else { 512 };
    let base = rgb_cube(n0, &sky.cube(n0));
    let (tm, chain) = on_threads(cfg.threads, || time_best(1, || mips::cube_mips(&base)));
    let mut m = Table::new(
        "Environment maps: cube mip chain",
        format!(
            "The analytic sky's cube of {n0}^2 faces, mipped (tent over the level above, taps weighted by exact solid angle, reading across face edges); each level against the exact per-texel averages of that level. Whole chain: {} s on {} threads.",
            sig(tm, 3),
            cfg.threads
        ),
        &[
            "level",
            "face",
            "RMS rel. error",
            "RMS rel. error, sky",
            "max rel. error",
            "energy error",
            "max jump error: cube edges / inside faces",
        ],
    );
    for (l, level) in chain.iter().enumerate().skip(1) {
        let n = level.size();
        if n < 4 {
            break;
        }
        let reference = sky.cube(n);
        let mut row = vec![l.to_string(), format!("{n}^2")];
        row.extend(score_cube(level, &reference, &sky));
        m.row(row);
    }
    vec![t, minify, m]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonics_table_matches_the_recurrence() {
        let sky = Sky::new();
        for d in [DVec3::new(0.3, -0.5, 0.2).normalize(), DVec3::Y, DVec3::new(-0.9, 0.1, -0.3).normalize()] {
            let direct: f64 = sky
                .coeffs
                .iter()
                .map(|&(l, m, c)| {
                    let (rho, phi) = (d.y.acos(), d.x.atan2(d.z));
                    let trig = if m >= 0 { (m as f64 * phi).cos() } else { (-m as f64 * phi).sin() };
                    c * Sky::norm(l, m) * Sky::q(l, m.abs(), d.y) * rho.sin().powi(m.abs()) * trig
                })
                .sum();
            assert!((sky.harmonics(d) - direct).abs() < 1e-12, "{d}");
        }
    }

    #[test]
    fn the_discs_texel_shares_add_up_to_its_solid_angle() {
        // the subdivision's shares over every texel of a cube and of a lat-long
        // against the cap's 2 pi (1 - cos r): to 5e-6 (the midpoint rule on the
        // 2^-12 texel leaves; the 32 x 32 grid it replaced was off by up to 1.6%
        // of a texel's area on a rim texel)
        let sky = Sky::new();
        let exact = TAU * (1.0 - sky.sun_cos);
        let n = 48u32;
        let mut cube = 0.0;
        for f in Face::ALL {
            for y in 0..n {
                for x in 0..n {
                    cube += sky.face_disc_cover(f, n, x, y);
                }
            }
        }
        assert!((cube - exact).abs() < 5e-6 * exact, "cube: {cube} vs {exact}");
        // the lat-long reference: texel averages back to a total, the band-limited part removed
        let (w, h) = (96u32, 48u32);
        let ll = sky.latlong(w, h);
        let plain = Sky { sun_radiance: 0.0, ..Sky::new() }.latlong(w, h);
        let disc: f64 = (0..w * h)
            .map(|k| (ll[k as usize] - plain[k as usize]) * equirect_texel_solid_angle(w, h, k / w))
            .sum::<f64>()
            / sky.sun_radiance;
        assert!((disc - exact).abs() < 5e-6 * exact, "lat-long: {disc} vs {exact}");
    }

    #[test]
    fn reference_texel_averages_agree_between_layouts() {
        // the 1x1-face cube and a lat-long hold the same total energy
        let sky = Sky::new();
        let ll = sky.latlong(64, 32);
        let e_ll: f64 = (0..64 * 32).map(|k| ll[k as usize] * equirect_texel_solid_angle(64, 32, k / 64)).sum();
        let cube = sky.cube(16);
        let e_cube: f64 = cube
            .iter()
            .flat_map(|f| {
                f.iter().enumerate().map(|(k, v)| v * cube_texel_solid_angle(16, k as u32 % 16, k as u32 / 16))
            })
            .sum();
        // the band-limited part integrates to c00 sqrt(4 pi); the disc to 2 pi (1 - cos r) K
        let exact = 3.0 * (4.0 * PI).sqrt() + TAU * (1.0 - sky.sun_cos) * sky.sun_radiance;
        assert!((e_ll - exact).abs() < 1e-3 * exact, "{e_ll} vs {exact}");
        assert!((e_cube - exact).abs() < 1e-3 * exact, "{e_cube} vs {exact}");
    }
}
