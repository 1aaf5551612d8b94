//! Interface texels for the area sampling: at sharp edges of high contrast
//! (the rim of a sun), a texel is read as two levels, its neighbourhood's low
//! and high, split by a straight line whose normal comes from the neighbours
//! (Youngs' stencil) and whose position keeps the texel's mean, as in the
//! interface reconstruction of multi-material remaps. Taken only at clean
//! edges (most neighbours near one of the two levels), not in noise.

use rayon::prelude::*;

use super::cube::BorderedCube;
use super::polygon::Poly;
use super::remap::{face_weight, row_angle, row_weights, sin_weight};
use crate::image::Image;

/// An interface texel: the two levels of each channel, split by the line
/// nx x + ny y = k[channel] in the texel's own coordinates ([0, 1]^2), the
/// high level where nx x + ny y >= k.
#[derive(Clone, Copy)]
pub(super) struct Interface {
    pub(super) nx: f32,
    pub(super) ny: f32,
    pub(super) k: [f32; 4],
    pub(super) lo: [f32; 4],
    pub(super) hi: [f32; 4],
}

/// Contrast (high over low of the 3 x 3 neighbourhood, summed over the
/// channels) from which a texel is read as an interface.
const INTERFACE_CONTRAST: f32 = 4.0;

/// The interface texels of a grid of `rows` rows of `w` texels, `c`
/// channels: `at(row, x, dy, dx)` is texel (x + dx, row + dy)'s values for
/// dx, dy in -1..=1 (x + dx in -1..=w) and `row_of(row, dy)` the texels 0..w
/// of row + dy together; `has_neighbours(row)` is false where a row has
/// none (a panorama's pole rows); `weight(row, x, (u, v))` is the area element
/// at (u, v) in texel x's own coordinates, as the integrator takes it.
fn find_interfaces<'a>(
    rows: usize,
    w: usize,
    c: usize,
    has_neighbours: impl Fn(usize) -> bool + Sync,
    at: impl Fn(usize, isize, isize, isize) -> &'a [f32] + Sync,
    row_of: impl Fn(usize, isize) -> &'a [f32] + Sync,
    weight: impl Fn(usize, usize, (f32, f32)) -> f32 + Sync,
) -> (Vec<u32>, Vec<(u32, Interface)>) {
    let found: Vec<Vec<(u32, Interface)>> = (0..rows)
        .into_par_iter()
        .map(|y| {
            let mut found = vec![];
            let mut cut = UnitCut::new();
            if !has_neighbours(y) {
                return found;
            }
            // the channel sums of the three rows (x from -1 to w), their vertical and then 3 x 3 range
            let sums: [Vec<f32>; 3] = std::array::from_fn(|r| {
                let dy = r as isize - 1;
                let (left, right) = (at(y, -1, dy, 0).iter().sum(), at(y, w as isize, dy, 0).iter().sum());
                let mut v = Vec::with_capacity(w + 2);
                v.push(left);
                v.extend(row_of(y, dy).chunks_exact(c).map(|t| t.iter().sum::<f32>()));
                v.push(right);
                v
            });
            // (plain comparisons: f32::min and max handle NaN, at a cost; a NaN texel is never an interface)
            let min3 = |a: f32, b: f32, d: f32| {
                let m = if a < b { a } else { b };
                if d < m { d } else { m }
            };
            let max3 = |a: f32, b: f32, d: f32| {
                let m = if a > b { a } else { b };
                if d > m { d } else { m }
            };
            let vmin: Vec<f32> = (0..w + 2).map(|x| min3(sums[0][x], sums[1][x], sums[2][x])).collect();
            let vmax: Vec<f32> = (0..w + 2).map(|x| max3(sums[0][x], sums[1][x], sums[2][x])).collect();
            for x in 0..w {
                // (index x + 1 is texel x)
                let lo = min3(vmin[x], vmin[x + 1], vmin[x + 2]);
                let hi = max3(vmax[x], vmax[x + 1], vmax[x + 2]);
                let mid = sums[1][x + 1];
                if !(lo >= 0.0 && hi > INTERFACE_CONTRAST * lo && mid > lo && mid < hi) {
                    continue;
                }
                // Youngs' normal: the gradient of the fractions, towards the high side
                let f: [[f32; 3]; 3] =
                    std::array::from_fn(|dy| std::array::from_fn(|dx| (sums[dy][x + dx] - lo) / (hi - lo)));
                let clean = f.iter().flatten().filter(|&&v| !(0.25..=0.75).contains(&v)).count();
                // (the texel itself, between the levels, is not among them)
                let mid_clean = !(0.25..=0.75).contains(&f[1][1]) as usize;
                if clean - mid_clean < TWO_LEVEL_NEIGHBOURS {
                    continue;
                }
                let nx = (f[0][2] + 2.0 * f[1][2] + f[2][2]) - (f[0][0] + 2.0 * f[1][0] + f[2][0]);
                let ny = (f[2][0] + 2.0 * f[2][1] + f[2][2]) - (f[0][0] + 2.0 * f[0][1] + f[0][2]);
                let len = (nx * nx + ny * ny).sqrt();
                if len <= 1e-6 {
                    continue;
                }
                let (nx, ny) = (nx / len, ny / len);
                let mut it = Interface { nx, ny, k: [0.0; 4], lo: [0.0; 4], hi: [0.0; 4] };
                let xi = x as isize;
                for q in 0..c {
                    let (mut l, mut u) = (f32::INFINITY, f32::NEG_INFINITY);
                    for dy in -1..=1 {
                        for dx in -1..=1 {
                            let v = at(y, xi, dy, dx)[q];
                            l = l.min(v);
                            u = u.max(v);
                        }
                    }
                    let v = at(y, xi, 0, 0)[q];
                    if u - l <= 1e-6 * u.abs() {
                        (it.lo[q], it.hi[q], it.k[q]) = (v, v, 0.0);
                        continue;
                    }
                    // the weighted fraction of the texel the high level covers
                    let wt = |u: f32, v: f32| weight(y, x, (u, v));
                    let whole = wt(0.5, 0.5);
                    let frac = ((v - l) / (u - l)).clamp(0.0, 1.0) * whole;
                    // the line's offset by bisection: the cut falls as k grows
                    let (mut a, mut b) = (nx.min(0.0) + ny.min(0.0), nx.max(0.0) + ny.max(0.0));
                    for _ in 0..40 {
                        let m = 0.5 * (a + b);
                        let at_end = m == a || m == b;
                        if cut.weight(nx, ny, m, &wt) > frac {
                            a = m;
                        } else {
                            b = m;
                        }
                        // a and b are neighbouring floats (or equal): no later step changes them
                        if at_end {
                            break;
                        }
                    }
                    // the high level that keeps the texel's (weighted) mean with the cut's actual share
                    let share = cut.weight(nx, ny, 0.5 * (a + b), &wt);
                    it.k[q] = 0.5 * (a + b);
                    it.lo[q] = l;
                    it.hi[q] = if share > 0.0 { l + (v - l) * whole / share } else { v };
                }
                found.push((x as u32, it));
            }
            found
        })
        .collect();
    let mut row_start = Vec::with_capacity(rows + 1);
    let mut list = vec![];
    row_start.push(0);
    for row in found {
        list.extend(row);
        row_start.push(list.len() as u32);
    }
    (row_start, list)
}

/// The interface texels of a panorama (few: the rims of bright sources),
/// row by row.
pub(super) struct Interfaces {
    /// per row: where its texels start in `list` (and, last, the end)
    pub(super) row_start: Vec<u32>,
    /// (column, interface), by row, then column
    list: Vec<(u32, Interface)>,
    /// one bit per texel, set at interfaces, `row_words` words a row: most
    /// lookups are of plain texels, and a photograph has many interfaces a
    /// row, which a binary search alone pays for on every piece
    mask: Vec<u64>,
    row_words: usize,
}

impl Interfaces {
    fn new(w: usize, row_start: Vec<u32>, list: Vec<(u32, Interface)>) -> Interfaces {
        let row_words = w.div_ceil(64);
        let mut mask = vec![0u64; row_words * (row_start.len() - 1)];
        for (y, span) in row_start.windows(2).enumerate() {
            for &(x, _) in &list[span[0] as usize..span[1] as usize] {
                mask[y * row_words + x as usize / 64] |= 1 << (x % 64);
            }
        }
        Interfaces { row_start, list, mask, row_words }
    }

    /// The interface texels of a panorama, away from its pole rows
    /// (longitude wraps).
    pub(super) fn panorama(image: &Image) -> Interfaces {
        let (w, h, c) = (image.width() as usize, image.height() as usize, image.channels());
        let (rows, k) = (row_weights(h as u32), row_angle(h as u32));
        let src = image.data();
        let (row_start, list) = find_interfaces(
            h,
            w,
            c,
            |y| y > 0 && y + 1 < h,
            |y, x, dy, dx| {
                // (x + dx is within one texel of the map)
                let x = x + dx;
                let x = if x < 0 {
                    x + w as isize
                } else if x >= w as isize {
                    x - w as isize
                } else {
                    x
                } as usize;
                let y = (y as isize + dy) as usize;
                &src[(y * w + x) * c..(y * w + x + 1) * c]
            },
            |y, dy| {
                let y = (y as isize + dy) as usize;
                &src[y * w * c..(y + 1) * w * c]
            },
            |y, _, (_, v)| sin_weight(&rows, k, y as f32 + v, y as i32).0,
        );
        Interfaces::new(w, row_start, list)
    }

    /// The interface texels of a cube (rows face by face), with the
    /// neighbouring faces' texels across its edges.
    pub(super) fn cube(b: &BorderedCube) -> Interfaces {
        let (n, c) = (b.size() as usize, b.channels());
        let stride = n + 2;
        let src = b.data();
        let (row_start, list) = find_interfaces(
            6 * n,
            n,
            c,
            |_| true,
            |row, x, dy, dx| {
                let (face, y) = (row / n, row % n);
                let at = (face * stride + (y as isize + 1 + dy) as usize) * stride + (x + 1 + dx) as usize;
                &src[at * c..(at + 1) * c]
            },
            |row, dy| {
                let (face, y) = (row / n, row % n);
                let at = (face * stride + (y as isize + 1 + dy) as usize) * stride + 1;
                &src[at * c..(at + n) * c]
            },
            |row, x, (u, v)| face_weight(n as u32, x as f32 + u, (row % n) as f32 + v).0,
        );
        Interfaces::new(n, row_start, list)
    }

    /// The interface of row `y`, column `x`, if that texel is one.
    #[inline]
    pub(super) fn get(&self, x: usize, y: usize) -> Option<&Interface> {
        if self.mask[y * self.row_words + x / 64] & (1 << (x % 64)) == 0 {
            return None;
        }
        let (a, b) = (self.row_start[y] as usize, self.row_start[y + 1] as usize);
        if a == b {
            return None;
        }
        let row = &self.list[a..b];
        row.binary_search_by_key(&(x as u32), |e| e.0).ok().map(|i| &row[i].1)
    }
}

/// [`UnitCut::weight`] of a fresh square.
#[cfg(test)]
fn cut_weight(nx: f32, ny: f32, k: f32, weight: &impl Fn(f32, f32) -> f32) -> f32 {
    UnitCut::new().weight(nx, ny, k, weight)
}

/// The unit square and room for its cut, made once for the many cuts of a
/// bisection (a polygon is a few hundred bytes to fill).
struct UnitCut {
    square: Poly,
    cut: Poly,
}

impl UnitCut {
    fn new() -> UnitCut {
        let mut square = Poly::empty();
        for q in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            square.push(q);
        }
        UnitCut { square, cut: Poly::empty() }
    }

    /// The part of the unit square where nx x + ny y >= k, weighted by the
    /// area element as the integrator weighs a piece: its area times
    /// `weight` at its centroid.
    fn weight(&mut self, nx: f32, ny: f32, k: f32, weight: &impl Fn(f32, f32) -> f32) -> f32 {
        self.square.clip_into(nx, ny, k, &mut self.cut);
        let m = self.cut.moments::<false>((0.0, 0.0));
        if m.area > 0.0 { m.area * weight(m.cx, m.cy) } else { 0.0 }
    }
}

/// The fraction of an interface texel's neighbours that must lie near its
/// low or its high level (within a quarter of the step): a clean edge, not
/// noise (on a sun's rim most neighbours are all sky or all sun).
const TWO_LEVEL_NEIGHBOURS: usize = 6;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::remap::row_angle;

    #[test]
    fn an_interface_texel_keeps_its_mean_and_finds_a_straight_edge() {
        // a lat-long of 1 with 101 beyond the line x - 0.4 y = 20.3 (texel units), texel
        // averages by 64 x 64 midpoint sub-texels (the weight's variation left out: it is
        // taken the same way below)
        let (w, h) = (64u32, 32u32);
        let bright = |x: f32, y: f32| x - 0.4 * y >= 20.3;
        let img = Image::from_fn(w, h, 1, |x, y, _| {
            let mut n = 0;
            for j in 0..64 {
                for i in 0..64 {
                    n += bright(x as f32 + (i as f32 + 0.5) / 64.0, y as f32 + (j as f32 + 0.5) / 64.0) as u32;
                }
            }
            1.0 + 100.0 * n as f32 / 4096.0
        });
        let found = Interfaces::panorama(&img);
        let rows = row_weights(h);
        let mut seen = 0;
        for y in 4..28u32 {
            for x in 0..w {
                let Some(it) = found.get(x as usize, y as usize) else { continue };
                seen += 1;
                let v = img.texel(x, y)[0];
                // the whole texel: low over the rest, high over the cut, weighted as the integrator weighs them
                let wt = |_u: f32, t: f32| sin_weight(&rows, row_angle(h), y as f32 + t, y as i32).0;
                let share = cut_weight(it.nx, it.ny, it.k[0], &wt) / wt(0.5, 0.5);
                let mean = it.lo[0] + (it.hi[0] - it.lo[0]) * share;
                assert!((mean - v).abs() < 1e-4 * v, "({x}, {y}): {mean} vs {v}");
                // the levels are the two sides', the normal the edge's (1, -0.4) / |.|
                assert!((it.lo[0] - 1.0).abs() < 1e-3 && (it.hi[0] - 101.0).abs() < 2.0, "{} {}", it.lo[0], it.hi[0]);
                let n = (1.0f32, -0.4f32);
                let len = (n.0 * n.0 + n.1 * n.1).sqrt();
                assert!((it.nx * n.0 + it.ny * n.1) / len > 0.995, "({x}, {y}): normal {} {}", it.nx, it.ny);
            }
        }
        // every texel the edge crosses, away from the poles, is an interface
        assert!(seen >= 24, "{seen}");
    }
}
