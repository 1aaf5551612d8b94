//! Light-map UV space: which triangles touch which texels (conservative:
//! any overlap of positive area counts, not only the texel centre), and
//! sample points inside each texel's intersection with its triangles.
//!
//! Texel (x, y) is the square [x, x + 1] x [y, y + 1] in pixel coordinates
//! (u W, v H): texel centres at +0.5, row 0 at the top (v = 0).

use glam::Vec2;

use super::sample::{Rng, stratum};
use super::trace::inset;

/// A convex polygon of at most 9 vertices (a triangle clipped by a square).
#[derive(Debug, Clone, Copy)]
pub struct Poly {
    pub v: [Vec2; 9],
    pub n: usize,
}

impl Poly {
    fn triangle(t: [Vec2; 3]) -> Self {
        let mut v = [Vec2::ZERO; 9];
        v[..3].copy_from_slice(&t);
        Poly { v, n: 3 }
    }
    pub fn area(&self) -> f32 {
        let mut a = 0.0;
        for i in 0..self.n {
            a += self.v[i].perp_dot(self.v[(i + 1) % self.n]);
        }
        (a * 0.5).abs()
    }
    /// Keep the part where `inside(p) >= 0` (`inside` linear).
    fn clip(&self, inside: impl Fn(Vec2) -> f32) -> Poly {
        let mut out = Poly { v: [Vec2::ZERO; 9], n: 0 };
        for i in 0..self.n {
            let (a, b) = (self.v[i], self.v[(i + 1) % self.n]);
            let (da, db) = (inside(a), inside(b));
            if da >= 0.0 && out.n < 9 {
                out.v[out.n] = a;
                out.n += 1;
            }
            if (da >= 0.0) != (db >= 0.0) && out.n < 9 {
                let t = da / (da - db);
                out.v[out.n] = a + (b - a) * t;
                out.n += 1;
            }
        }
        out
    }
    /// Clip to the texel square at (x, y).
    pub fn clip_to_texel(&self, x: u32, y: u32) -> Poly {
        let (x0, y0) = (x as f32, y as f32);
        self.clip(|p| p.x - x0).clip(|p| x0 + 1.0 - p.x).clip(|p| p.y - y0).clip(|p| y0 + 1.0 - p.y)
    }
}

/// Barycentrics of `p` in the 2D triangle `t`, or None if `t` has no area.
pub fn barycentric(t: &[Vec2; 3], p: Vec2) -> Option<[f32; 3]> {
    let area = (t[1] - t[0]).perp_dot(t[2] - t[0]);
    if area == 0.0 || !area.is_finite() {
        return None;
    }
    let b1 = (p - t[0]).perp_dot(t[2] - t[0]) / area;
    let b2 = (t[1] - t[0]).perp_dot(p - t[0]) / area;
    Some([1.0 - b1 - b2, b1, b2])
}

/// Which mesh triangles cover each texel, as compressed rows.
#[derive(Debug, Clone)]
pub struct Coverage {
    pub width: u32,
    /// Triangles of texel i are `tris[offsets[i]..offsets[i + 1]]`, ascending.
    pub offsets: Vec<u32>,
    pub tris: Vec<u32>,
}

impl Coverage {
    /// Rasterize the UV triangles `uv_tris` (pixel coordinates) conservatively.
    pub fn new(uv_tris: &[[Vec2; 3]], width: u32, height: u32) -> Coverage {
        let mut pairs: Vec<(u32, u32)> = vec![];
        for (ti, t) in uv_tris.iter().enumerate() {
            let lo = t[0].min(t[1]).min(t[2]);
            let hi = t[0].max(t[1]).max(t[2]);
            if !lo.is_finite() || !hi.is_finite() || barycentric(t, lo).is_none() {
                continue; // zero UV area: nothing to bake
            }
            let x0 = lo.x.floor().max(0.0) as u32;
            let y0 = lo.y.floor().max(0.0) as u32;
            let x1 = (hi.x.ceil().min(width as f32) as u32).min(width);
            let y1 = (hi.y.ceil().min(height as f32) as u32).min(height);
            let poly = Poly::triangle(*t);
            for y in y0..y1 {
                for x in x0..x1 {
                    if poly.clip_to_texel(x, y).area() > 0.0 {
                        pairs.push((y * width + x, ti as u32));
                    }
                }
            }
        }
        pairs.sort_unstable();
        let mut offsets = vec![0u32; (width * height) as usize + 1];
        for &(texel, _) in &pairs {
            offsets[texel as usize + 1] += 1;
        }
        for i in 1..offsets.len() {
            offsets[i] += offsets[i - 1];
        }
        Coverage { width, offsets, tris: pairs.into_iter().map(|(_, t)| t).collect() }
    }

    pub fn texel(&self, x: u32, y: u32) -> &[u32] {
        let i = (y * self.width + x) as usize;
        &self.tris[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
}

/// A sample point: a mesh triangle and barycentrics on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplePoint {
    /// Which of the `n` strata this point stands for (indexes per-texel permutations).
    pub index: u32,
    pub triangle: u32,
    pub bary: [f32; 3],
}

/// About `n` sample points inside the union of `tris` (covering texel (x, y)).
/// Jittered strata over the texel keep those inside a triangle (the first one
/// in index order, if triangles overlap); when fewer than n / 4 land (a sliver
/// of coverage), all n are drawn by area over the clipped pieces instead.
/// Returns the points and whether some point lay in two triangles (overlap).
pub fn texel_samples(
    uv_tris: &[[Vec2; 3]],
    tris: &[u32],
    x: u32,
    y: u32,
    n: u32,
    rng: &mut Rng,
) -> (Vec<SamplePoint>, bool) {
    let origin = Vec2::new(x as f32, y as f32);
    let mut points = Vec::with_capacity(n as usize);
    let mut overlap = false;
    for j in 0..n {
        let p = origin + stratum(j, n, rng.vec2());
        let mut found: Option<SamplePoint> = None;
        for &t in tris {
            if let Some(b) = barycentric(&uv_tris[t as usize], p)
                && b.iter().all(|&w| w >= 0.0)
            {
                if found.is_some() {
                    overlap = true;
                    break;
                }
                found = Some(SamplePoint { index: j, triangle: t, bary: inset(b, 1e-5) });
            }
        }
        points.extend(found);
    }
    if points.len() * 4 >= n as usize {
        return (points, overlap);
    }
    // area sampling over the fan triangles of the clipped pieces
    let mut pieces: Vec<(u32, [Vec2; 3], f32)> = vec![];
    for &t in tris {
        let poly = Poly::triangle(uv_tris[t as usize]).clip_to_texel(x, y);
        for k in 1..poly.n.saturating_sub(1) {
            let sub = [poly.v[0], poly.v[k], poly.v[k + 1]];
            let a = 0.5 * (sub[1] - sub[0]).perp_dot(sub[2] - sub[0]).abs();
            if a > 0.0 {
                pieces.push((t, sub, a));
            }
        }
    }
    let total: f32 = pieces.iter().map(|p| p.2).sum();
    if pieces.is_empty() || total <= 0.0 {
        return (points, overlap);
    }
    points.clear();
    for j in 0..n {
        let target = (j as f32 + rng.f32()) / n as f32 * total;
        let mut acc = 0.0;
        let mut pick = pieces.len() - 1;
        for (k, p) in pieces.iter().enumerate() {
            acc += p.2;
            if target < acc {
                pick = k;
                break;
            }
        }
        let (t, sub, _) = pieces[pick];
        let u = rng.vec2();
        let su = u.x.sqrt();
        let q = sub[0] * (1.0 - su) + sub[1] * (su * (1.0 - u.y)) + sub[2] * (su * u.y);
        if let Some(b) = barycentric(&uv_tris[t as usize], q) {
            // clamp rounding just outside the triangle back onto it
            let b = b.map(|w| w.max(0.0));
            let s = b[0] + b[1] + b[2];
            points.push(SamplePoint { index: j, triangle: t, bary: inset(b.map(|w| w / s), 1e-5) });
        }
    }
    (points, overlap)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conservative_coverage_and_clipped_area() {
        // a triangle covering half of a 4x4 map along the diagonal
        let t = [Vec2::new(0.0, 0.0), Vec2::new(4.0, 0.0), Vec2::new(0.0, 4.0)];
        let cov = Coverage::new(&[t], 4, 4);
        let mut area = 0.0;
        for y in 0..4 {
            for x in 0..4 {
                let touched = !cov.texel(x, y).is_empty();
                // texels strictly above the anti-diagonal x + y < 4 are touched
                assert_eq!(touched, x + y < 4, "texel {x},{y}");
                if touched {
                    area += Poly::triangle(t).clip_to_texel(x, y).area();
                }
            }
        }
        assert!((area - 8.0).abs() < 1e-5, "{area}");
    }

    #[test]
    fn sliver_texels_still_get_samples() {
        let t = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 0.05)];
        let mut rng = Rng::new(&[3]);
        let (pts, overlap) = texel_samples(&[t], &[0], 0, 0, 16, &mut rng);
        assert_eq!(pts.len(), 16);
        assert!(!overlap);
        for p in pts {
            assert!(p.bary.iter().all(|&w| w >= 0.0) && (p.bary.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn overlap_is_seen() {
        let t = [Vec2::new(0.0, 0.0), Vec2::new(2.0, 0.0), Vec2::new(0.0, 2.0)];
        let mut rng = Rng::new(&[4]);
        let (_, overlap) = texel_samples(&[t, t], &[0, 1], 0, 0, 16, &mut rng);
        assert!(overlap);
    }
}
