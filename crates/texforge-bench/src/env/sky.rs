//! The analytic sky of the environment-map tables: real spherical harmonics
//! up to band 4 (in the lat-long frame: colatitude from +Y, longitude
//! atan2(x, z)) plus a small bright disc (a "sun"), and its exact per-texel
//! averages, computed here in f64 apart from `env`: lat-long texels
//! separably (Gauss-Legendre in colatitude times the closed form in
//! longitude), cube texels by 2x2 Gauss-Legendre with the exact area
//! element, and the disc by subdividing the texels its rim crosses (exact
//! solid angles of the parts, down to 2^-12 texel). Directions and solid
//! angles are the bench's own ([`super::geometry`]).

use std::f64::consts::{PI, TAU};

use glam::DVec3;
use rayon::prelude::*;

use super::geometry::{FACE_AXES, latlong_dir, latlong_texel_solid_angle, plane_rect_solid_angle};

/// The analytic environment.
pub(crate) struct Sky {
    /// (l, m, c_lm) of the band-limited part.
    coeffs: Vec<(i32, i32, f64)>,
    /// (l, m, c_lm K_lm): the coefficients times the normalization
    scaled: Vec<(usize, i32, f64)>,
    sun: DVec3,
    sun_cos: f64,
    sun_radiance: f64,
}

impl Sky {
    pub(crate) fn new() -> Self {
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
    pub(crate) fn near_sun(&self, c: DVec3, r: f64) -> bool {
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
    fn face_disc_cover(&self, face: usize, n: u32, x: u32, y: u32) -> f64 {
        let (m, s, t) = FACE_AXES[face];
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
    pub(crate) fn latlong(&self, w: u32, h: u32) -> Vec<f64> {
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
            let omega = latlong_texel_solid_angle(w, h, y as u32);
            for (x, o) in row.iter_mut().enumerate() {
                let sh: f64 = rows[y].iter().zip(&cols[x]).map(|(a, b)| a * b).sum();
                let (uc, vc) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
                let rad = 2.0 * (PI / h as f64).hypot(TAU / w as f64 * (PI * vc).sin());
                let mut sun = 0.0;
                if self.near_sun(latlong_dir(uc, vc), rad) {
                    // texel [phi0, phi1] x [rho0, rho1] (rho: colatitude from +Y)
                    let cell = |u0: f64, u1: f64, v0: f64, v1: f64| {
                        let (r0, r1) = (PI * v0 / h as f64, PI * v1 / h as f64);
                        let omega = TAU * (u1 - u0) / w as f64 * (r0.cos() - r1.cos());
                        // a path along the meridian, then along the parallel, bounds the distance
                        let widest = if r0 < 0.5 * PI && r1 > 0.5 * PI { 1.0 } else { r0.sin().max(r1.sin()) };
                        let reach = 0.5 * ((r1 - r0) + TAU * (u1 - u0) / w as f64 * widest);
                        (latlong_dir(0.5 * (u0 + u1) / w as f64, 0.5 * (v0 + v1) / h as f64), reach, omega)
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
    pub(crate) fn cube(&self, n: u32) -> Vec<Vec<f64>> {
        const G2: [f64; 2] = [-0.577_350_269_189_625_8, 0.577_350_269_189_625_8];
        FACE_AXES
            .iter()
            .enumerate()
            .map(|(f, &(m, s, t))| {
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

#[cfg(test)]
mod tests {
    use super::super::geometry::cube_texel_solid_angle;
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
        for f in 0..6 {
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
            .map(|k| (ll[k as usize] - plain[k as usize]) * latlong_texel_solid_angle(w, h, k / w))
            .sum::<f64>()
            / sky.sun_radiance;
        assert!((disc - exact).abs() < 5e-6 * exact, "lat-long: {disc} vs {exact}");
    }

    #[test]
    fn reference_texel_averages_agree_between_layouts() {
        // the 1x1-face cube and a lat-long hold the same total energy
        let sky = Sky::new();
        let ll = sky.latlong(64, 32);
        let e_ll: f64 = (0..64 * 32).map(|k| ll[k as usize] * latlong_texel_solid_angle(64, 32, k / 64)).sum();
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
