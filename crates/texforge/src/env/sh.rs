//! The 9 spherical-harmonic coefficients (bands 0-2) of an environment map,
//! summed with exact texel solid angles, and the irradiance coefficients of
//! Ramamoorthi & Hanrahan (2001): E_lm = A_l L_lm with A_0 = pi,
//! A_1 = 2 pi / 3, A_2 = pi / 4, so that E(n) = sum E_lm Y_lm(n).

use std::f64::consts::PI;

use glam::DVec3;
use rayon::prelude::*;

use super::EnvMap;
use super::dir::{Face, Projection, cube_dir, cube_texel_solid_angle, equirect_texel_solid_angle};

/// The (l, m) of each coefficient, in storage order.
pub const SH9_ORDER: [(i32, i32); 9] = [(0, 0), (1, -1), (1, 0), (1, 1), (2, -2), (2, -1), (2, 0), (2, 1), (2, 2)];

/// The real SH basis Y_lm(d) for bands 0-2 at unit `d`, in [`SH9_ORDER`]:
/// 0.282095; 0.488603 (y, z, x); 1.092548 (xy, yz), 0.315392 (3z^2 - 1),
/// 1.092548 xz, 0.546274 (x^2 - y^2) (the constants in closed form).
#[must_use]
pub fn sh9_basis(d: DVec3) -> [f64; 9] {
    let c0 = 0.5 * (1.0 / PI).sqrt();
    let c1 = (3.0 / (4.0 * PI)).sqrt();
    let c2 = 0.5 * (15.0 / PI).sqrt();
    let c20 = 0.25 * (5.0 / PI).sqrt();
    let c22 = 0.25 * (15.0 / PI).sqrt();
    let (x, y, z) = (d.x, d.y, d.z);
    [c0, c1 * y, c1 * z, c1 * x, c2 * x * y, c2 * y * z, c20 * (3.0 * z * z - 1.0), c2 * x * z, c22 * (x * x - y * y)]
}

/// The convolution factor A_l of the clamped cosine for band l.
#[must_use]
pub fn cosine_lobe(l: i32) -> f64 {
    match l {
        0 => PI,
        1 => 2.0 * PI / 3.0,
        2 => PI / 4.0,
        _ => 0.0,
    }
}

/// Per channel (up to 3 colour channels), the 9 radiance coefficients
/// L_lm = sum over texels of L Y_lm(texel centre) Omega(texel).
#[must_use]
pub fn sh9_radiance(env: &EnvMap) -> Vec<[f64; 9]> {
    let channels = env.channels().min(3);
    let add = |acc: &mut Vec<[f64; 9]>, d: DVec3, omega: f64, texel: &[f32]| {
        let y = sh9_basis(d);
        for (c, a) in acc.iter_mut().enumerate() {
            for (k, v) in a.iter_mut().enumerate() {
                *v += texel[c] as f64 * y[k] * omega;
            }
        }
    };
    // one partial sum per row, added in row order (deterministic)
    let rows: Vec<Vec<[f64; 9]>> = match env {
        EnvMap::Cube(cube) => {
            let n = cube.size();
            (0..6 * n)
                .into_par_iter()
                .map(|r| {
                    let (f, y) = (Face::from_index((r / n) as usize), r % n);
                    let mut acc = vec![[0.0; 9]; channels];
                    for x in 0..n {
                        let d = cube_dir(f, (x as f32 + 0.5) / n as f32, (y as f32 + 0.5) / n as f32).as_dvec3();
                        add(&mut acc, d.normalize(), cube_texel_solid_angle(n, x, y), cube.face(f).texel(x, y));
                    }
                    acc
                })
                .collect()
        }
        EnvMap::Panorama { projection, image } => {
            let (w, h) = (image.width(), image.height());
            (0..h)
                .into_par_iter()
                .map(|y| {
                    let mut acc = vec![[0.0; 9]; channels];
                    for x in 0..w {
                        let texel = image.texel(x, y);
                        let (u, v) = ((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                        if *projection == Projection::Sphere {
                            // equal-area: 4 x the texel's area inside the unit disc
                            const K: u32 = 8;
                            let mut inside = 0u32;
                            let mut centroid = (0.0f32, 0.0f32);
                            for j in 0..K {
                                for i in 0..K {
                                    let su = (x as f32 + (i as f32 + 0.5) / K as f32) / w as f32;
                                    let sv = (y as f32 + (j as f32 + 0.5) / K as f32) / h as f32;
                                    if projection.inside(su, sv) {
                                        inside += 1;
                                        centroid = (centroid.0 + su, centroid.1 + sv);
                                    }
                                }
                            }
                            if inside == 0 {
                                continue;
                            }
                            let (cu, cv) = if inside == K * K {
                                (u, v)
                            } else {
                                (centroid.0 / inside as f32, centroid.1 / inside as f32)
                            };
                            let area = 4.0 / (w as f64 * h as f64) * inside as f64 / (K * K) as f64;
                            add(&mut acc, projection.dir(cu, cv).as_dvec3().normalize(), 4.0 * area, texel);
                        } else {
                            let d = projection.dir(u, v).as_dvec3().normalize();
                            add(&mut acc, d, equirect_texel_solid_angle(w, h, y), texel);
                        }
                    }
                    acc
                })
                .collect()
        }
    };
    let mut total = vec![[0.0; 9]; channels];
    for r in rows {
        for (t, a) in total.iter_mut().zip(r) {
            for k in 0..9 {
                t[k] += a[k];
            }
        }
    }
    total
}

/// The irradiance coefficients E_lm = A_l L_lm, per channel.
#[must_use]
pub fn sh9_irradiance(radiance: &[[f64; 9]]) -> Vec<[f64; 9]> {
    radiance.iter().map(|l| std::array::from_fn(|k| cosine_lobe(SH9_ORDER[k].0) * l[k])).collect()
}

/// Irradiance at normal `n` from irradiance coefficients of one channel.
#[must_use]
pub fn eval_sh9(coeffs: &[f64; 9], n: DVec3) -> f64 {
    sh9_basis(n).iter().zip(coeffs).map(|(y, c)| y * c).sum()
}

/// The JSON document of `--irradiance`.
#[must_use]
pub fn irradiance_json(env: &EnvMap) -> serde_json::Value {
    let radiance = sh9_radiance(env);
    let irradiance = sh9_irradiance(&radiance);
    let per_coeff = |v: &[[f64; 9]]| -> Vec<Vec<f64>> { (0..9).map(|k| v.iter().map(|c| c[k]).collect()).collect() };
    serde_json::json!({
        "basis": "real spherical harmonics, bands 0-2, in the map's directions (x, y, z) (texforge's docs/conventions.md): Y00 = 0.282095, Y1-1 = 0.488603 y, Y10 = 0.488603 z, Y11 = 0.488603 x, Y2-2 = 1.092548 xy, Y2-1 = 1.092548 yz, Y20 = 0.315392 (3z^2 - 1), Y21 = 1.092548 xz, Y22 = 0.546274 (x^2 - y^2)",
        "order": SH9_ORDER.iter().map(|(l, m)| format!("{l},{m}")).collect::<Vec<_>>(),
        "channels": radiance.len(),
        "radiance": per_coeff(&radiance),
        "irradiance": per_coeff(&irradiance),
        "irradiance_note": "E(n) = sum_k irradiance[k] * Y_k(n); E_lm = A_l L_lm with A = (pi, 2 pi / 3, pi / 4) (Ramamoorthi & Hanrahan 2001); radiance[k] = sum over texels of L * Y_k(texel centre) * exact texel solid angle",
    })
}
