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
}
