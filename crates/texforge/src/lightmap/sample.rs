//! Deterministic randomness and sample placement: a counter-based generator
//! seeded by a hash of (seed, mesh, texel, sample), equal-area 2D strata,
//! and the hemisphere mapping.

use glam::{Vec2, Vec3};

/// SplitMix64 finalizer: a good 64-bit mix for hashing keys.
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A small generator whose whole state comes from a key, so every texel and
/// sample draws the same numbers on any thread count.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(key: &[u64]) -> Self {
        let mut h = 0x9e37_79b9_7f4a_7c15u64;
        for &k in key {
            h = mix64(h ^ k).wrapping_add(0x9e37_79b9_7f4a_7c15);
        }
        Rng(h)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.0)
    }
    /// Uniform in [0, 1): 24 random bits.
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
    pub fn vec2(&mut self) -> Vec2 {
        Vec2::new(self.f32(), self.f32())
    }
    /// Uniform in 0..n.
    pub fn below(&mut self, n: u32) -> u32 {
        (((self.next_u64() >> 32) * n as u64) >> 32) as u32
    }
    /// A random permutation of 0..n.
    pub fn permutation(&mut self, n: u32) -> Vec<u32> {
        let mut p: Vec<u32> = (0..n).collect();
        for i in (1..n).rev() {
            let j = self.below(i + 1);
            p.swap(i as usize, j as usize);
        }
        p
    }
}

/// Stratum `j` of `n` equal-area cells of the unit square, jittered by `xi`.
/// Rows: floor(sqrt n); row r holds c_r cells and is c_r / n tall, so every
/// cell has area 1 / n whatever n is (unequal cells would bias the estimate).
pub fn stratum(j: u32, n: u32, xi: Vec2) -> Vec2 {
    let rows = (n as f64).sqrt().floor().max(1.0) as u32;
    // row r covers strata [floor(n r / rows), floor(n (r + 1) / rows))
    let row_start = |r: u32| (n as u64 * r as u64 / rows as u64) as u32;
    let mut r = (j as u64 * rows as u64 / n as u64) as u32;
    while r + 1 < rows && row_start(r + 1) <= j {
        r += 1;
    }
    while r > 0 && row_start(r) > j {
        r -= 1;
    }
    let (start, end) = (row_start(r), row_start(r + 1));
    let count = end - start;
    let y0 = start as f32 / n as f32;
    let h = count as f32 / n as f32;
    let x = ((j - start) as f32 + xi.x) / count as f32;
    Vec2::new(x.min(1.0 - f32::EPSILON * 0.5), (y0 + xi.y * h).min(1.0 - f32::EPSILON * 0.5))
}

/// An orthonormal basis (t, b) with t x b = n, for a unit n (Duff et al. 2017).
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// A cosine-distributed direction about the unit `n` from `u` in [0, 1)^2
/// (concentric disk, then lifted to the hemisphere); pdf = cos / pi.
pub fn cosine_hemisphere(n: Vec3, u: Vec2) -> Vec3 {
    let o = u * 2.0 - Vec2::ONE;
    let d = if o == Vec2::ZERO {
        Vec2::ZERO
    } else if o.x.abs() > o.y.abs() {
        let t = std::f32::consts::FRAC_PI_4 * (o.y / o.x);
        Vec2::new(t.cos(), t.sin()) * o.x
    } else {
        let t = std::f32::consts::FRAC_PI_2 - std::f32::consts::FRAC_PI_4 * (o.x / o.y);
        Vec2::new(t.cos(), t.sin()) * o.y
    };
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    let (t, b) = basis(n);
    (t * d.x + b * d.y + n * z).normalize()
}

/// Uniform sampling of the solid angle a rectangle subtends from a point
/// (Urena, Fajardo, King 2013, "An Area-Preserving Parametrization for
/// Spherical Rectangles"), in f64: the estimate of a constant-radiance light
/// then only varies with the receiver's cosine.
#[derive(Debug, Clone, Copy)]
pub struct SphericalRect {
    o: glam::DVec3,
    x: glam::DVec3,
    y: glam::DVec3,
    z: glam::DVec3,
    z0: f64,
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
    b0: f64,
    b1: f64,
    k: f64,
    /// The solid angle (sr).
    pub solid_angle: f64,
}

impl SphericalRect {
    /// The rectangle `corner + s eu + t ev` (eu, ev orthogonal) seen from `o`;
    /// None when it is degenerate from there (edges not orthogonal, or `o`
    /// (nearly) in its plane, where the solid angle vanishes).
    pub fn new(corner: Vec3, eu: Vec3, ev: Vec3, o: Vec3) -> Option<Self> {
        let (eu, ev, c, o) = (eu.as_dvec3(), ev.as_dvec3(), corner.as_dvec3(), o.as_dvec3());
        let (lu, lv) = (eu.length(), ev.length());
        if lu == 0.0 || lv == 0.0 || eu.dot(ev).abs() > 1e-5 * lu * lv {
            return None;
        }
        let (x, y) = (eu / lu, ev / lv);
        let mut z = x.cross(y);
        let d = c - o;
        let mut z0 = d.dot(z);
        if z0 > 0.0 {
            z = -z;
            z0 = -z0;
        }
        if z0.abs() < 1e-7 * (lu + lv) {
            return None;
        }
        let (x0, y0) = (d.dot(x), d.dot(y));
        let (x1, y1) = (x0 + lu, y0 + lv);
        let v00 = glam::DVec3::new(x0, y0, z0);
        let v01 = glam::DVec3::new(x0, y1, z0);
        let v10 = glam::DVec3::new(x1, y0, z0);
        let v11 = glam::DVec3::new(x1, y1, z0);
        let n0 = v00.cross(v10).normalize();
        let n1 = v10.cross(v11).normalize();
        let n2 = v11.cross(v01).normalize();
        let n3 = v01.cross(v00).normalize();
        let g0 = (-n0.dot(n1)).clamp(-1.0, 1.0).acos();
        let g1 = (-n1.dot(n2)).clamp(-1.0, 1.0).acos();
        let g2 = (-n2.dot(n3)).clamp(-1.0, 1.0).acos();
        let g3 = (-n3.dot(n0)).clamp(-1.0, 1.0).acos();
        let k = std::f64::consts::TAU - g2 - g3;
        let solid_angle = g0 + g1 - k;
        if solid_angle.is_nan() || solid_angle <= 1e-12 || !solid_angle.is_finite() {
            return None;
        }
        Some(SphericalRect { o, x, y, z, z0, x0, y0, x1, y1, b0: n0.z, b1: n2.z, k, solid_angle })
    }

    /// The point on the rectangle for `u` in [0, 1)^2 (uniform in solid angle).
    pub fn sample(&self, u: Vec2) -> Vec3 {
        let (u, v) = (u.x as f64, u.y as f64);
        let au = u * self.solid_angle + self.k;
        let fu = (au.cos() * self.b0 - self.b1) / au.sin();
        let cu = (1.0 / (fu * fu + self.b0 * self.b0).sqrt()).copysign(fu).clamp(-1.0, 1.0);
        let xu = (-(cu * self.z0) / (1.0 - cu * cu).max(1e-300).sqrt()).clamp(self.x0, self.x1);
        let d = (xu * xu + self.z0 * self.z0).sqrt();
        let h0 = self.y0 / (d * d + self.y0 * self.y0).sqrt();
        let h1 = self.y1 / (d * d + self.y1 * self.y1).sqrt();
        let hv = h0 + v * (h1 - h0);
        let hv2 = hv * hv;
        let yv = if hv2 < 1.0 - 1e-12 { (hv * d / (1.0 - hv2).sqrt()).clamp(self.y0, self.y1) } else { self.y1 };
        (self.o + self.x * xu + self.y * yv + self.z * self.z0).as_vec3()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strata_partition_the_square() {
        for n in [1u32, 2, 3, 5, 7, 16, 17, 64, 100] {
            // the centres of all strata, counted on a fine grid, hit each cell once
            let mut cells = vec![0u32; n as usize];
            let g = 512;
            for gy in 0..g {
                for gx in 0..g {
                    let p = Vec2::new((gx as f32 + 0.5) / g as f32, (gy as f32 + 0.5) / g as f32);
                    let owners: Vec<u32> = (0..n)
                        .filter(|&j| {
                            let lo = stratum(j, n, Vec2::ZERO);
                            let hi = stratum(j, n, Vec2::splat(1.0 - 1e-7));
                            p.x >= lo.x && p.x < hi.x + 1e-6 && p.y >= lo.y && p.y < hi.y + 1e-6
                        })
                        .collect();
                    assert_eq!(owners.len(), 1, "n {n} point {p}");
                    cells[owners[0] as usize] += 1;
                }
            }
            let expect = (g * g) as f64 / n as f64;
            for c in cells {
                assert!((c as f64 - expect).abs() < expect * 0.02 + 2.0 * g as f64, "n {n}: {c} vs {expect}");
            }
        }
    }

    #[test]
    fn cosine_directions_are_unit_and_above() {
        let mut rng = Rng::new(&[1, 2]);
        let n = Vec3::new(0.3, -0.5, 0.81).normalize();
        let mut mean_cos = 0.0;
        for _ in 0..20000 {
            let w = cosine_hemisphere(n, rng.vec2());
            assert!((w.length() - 1.0).abs() < 1e-5 && w.dot(n) >= -1e-6);
            mean_cos += w.dot(n) as f64 / 20000.0;
        }
        // E[cos] under pdf cos/pi is 2/3
        assert!((mean_cos - 2.0 / 3.0).abs() < 0.01, "{mean_cos}");
    }

    /// The solid angle matches the closed form of a rectangle seen from above
    /// its corner, and samples land on the rectangle with uniform solid angle
    /// (checked by estimating the projected solid angle, i.e. the form factor).
    #[test]
    fn spherical_rectangle_sampling() {
        let (a, b, h) = (1.3f64, 0.7f64, 0.9f64);
        let sr = SphericalRect::new(Vec3::new(0.0, 0.0, h as f32), Vec3::X * a as f32, Vec3::Y * b as f32, Vec3::ZERO)
            .unwrap();
        // solid angle of a rectangle at the corner: atan(a b / (h sqrt(h^2 + a^2 + b^2)))
        let omega = (a * b / (h * (h * h + a * a + b * b).sqrt())).atan();
        assert!((sr.solid_angle - omega).abs() < 1e-6 * omega, "{} vs {omega}", sr.solid_angle);
        let x = a / h;
        let y = b / h;
        let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
        let form_factor = (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * std::f64::consts::PI);
        let n = 256u32;
        let mut est = 0.0;
        let mut rng = Rng::new(&[11]);
        for j in 0..n {
            let q = sr.sample(stratum(j, n, rng.vec2()));
            assert!(q.x >= -1e-5 && q.x as f64 <= a + 1e-5 && q.y >= -1e-5 && q.y as f64 <= b + 1e-5, "{q}");
            assert!((q.z as f64 - h).abs() < 1e-5);
            let w = q.normalize();
            est += w.z as f64 * sr.solid_angle / n as f64;
        }
        let est = est / std::f64::consts::PI;
        assert!((est - form_factor).abs() < 1e-3 * form_factor, "{est} vs {form_factor}");
    }
}
