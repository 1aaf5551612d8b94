//! Conservative remapping (the area sampling) from a lat-long, Blinn-Newell
//! or cube source: each output texel's footprint, as a polygon in the
//! source's texel coordinates (its corners and edge points projected; on a
//! cube, onto each face it touches, where its great-circle edges stay
//! straight, and clipped to the face), is cut along the source texels'
//! edges, and the source's reconstruction is integrated exactly over every
//! piece (area, centroid and second moments of the polygon), weighted by the
//! source's area element (sin(pi y / h) on a panorama, (1 + a^2 + b^2)^(-3/2)
//! on a face) and its gradient.
//!
//! Neighbouring output texels share their edges' points, so the footprints
//! tile the source without gaps or overlaps: every source texel gives all
//! of its light, and only its light, to the output texels over it. The
//! reconstruction is the limited linear one of [`super::linear`], except
//! at sharp edges of high contrast ("interface" texels, as in the
//! interface reconstruction of multi-material remaps): there a texel holds
//! two levels, its neighbourhood's low and high, split by a straight line
//! whose normal comes from the neighbours (Youngs' stencil) and whose
//! position keeps the texel's mean. A partly covered texel on the rim of a
//! sun so gives its light to the side the sun is on, not to a dim
//! neighbour that merely overlaps it. Interfaces are taken only at clean
//! edges (most neighbours near one of the two levels), not in noise.
//!
//! Footprints that reach a pole row or wrap more than a quarter turn take
//! the box integration of `Linear` instead (a polygon there is not a good
//! footprint in the map's coordinates).

use glam::Vec3;
use rayon::prelude::*;

use super::cube::BorderedCube;
use super::dir::Projection;
use super::linear::Linear;
use super::resample::floor_i32;
use crate::image::Image;

/// The most vertices a clipped footprint may have (4 edges of at most
/// `MAX_SEGMENTS` segments, plus one per cut, with room for the extra ones
/// a slightly concave footprint can take).
const MAX_VERTS: usize = 4 * MAX_SEGMENTS + 16;

/// The most segments per footprint edge.
pub const MAX_SEGMENTS: usize = 4;

/// A convex polygon in the source's texel coordinates.
#[derive(Clone, Copy)]
struct Poly {
    n: usize,
    p: [(f32, f32); MAX_VERTS],
}

impl Poly {
    fn empty() -> Poly {
        Poly { n: 0, p: [(0.0, 0.0); MAX_VERTS] }
    }

    #[inline]
    fn push(&mut self, q: (f32, f32)) {
        if self.n < MAX_VERTS {
            self.p[self.n] = q;
            self.n += 1;
        }
    }

    /// The part where a x + b y >= k (Sutherland-Hodgman against one line), into `out`.
    #[inline]
    fn clip_into(&self, a: f32, b: f32, k: f32, out: &mut Poly) {
        out.n = 0;
        if self.n == 0 {
            return;
        }
        let mut prev = self.p[self.n - 1];
        let mut dp = a * prev.0 + b * prev.1 - k;
        for i in 0..self.n {
            let cur = self.p[i];
            let dc = a * cur.0 + b * cur.1 - k;
            if (dc >= 0.0) != (dp >= 0.0) {
                let t = dp / (dp - dc);
                out.push((prev.0 + t * (cur.0 - prev.0), prev.1 + t * (cur.1 - prev.1)));
            }
            if dc >= 0.0 {
                out.push(cur);
            }
            prev = cur;
            dp = dc;
        }
    }

    /// Split at x = k (`Y` false) or y = k (`Y` true): the part below k into
    /// `low`, the rest into `high`; with `M`, also the moments of `low`
    /// about `o` (as [`moments`](Self::moments) gives them, in the same pass).
    #[inline(always)]
    fn split<const Y: bool, const M: bool, const X: bool>(
        &self,
        k: f32,
        o: (f32, f32),
        low: &mut Poly,
        high: &mut Poly,
    ) -> Moments {
        low.n = 0;
        high.n = 0;
        let mut sums = MomentSums::<X>::default();
        if self.n == 0 {
            return sums.finish(o);
        }
        let at = |q: (f32, f32)| if Y { q.1 } else { q.0 };
        let mut prev = self.p[self.n - 1];
        for &cur in &self.p[..self.n] {
            let (a, b) = (at(prev), at(cur));
            if (b >= k) != (a >= k) {
                let t = (k - a) / (b - a);
                let q = if Y { (prev.0 + t * (cur.0 - prev.0), k) } else { (k, prev.1 + t * (cur.1 - prev.1)) };
                low.push(q);
                high.push(q);
                if M {
                    sums.add((q.0 - o.0, q.1 - o.1));
                }
            }
            if b >= k {
                high.push(cur);
            } else {
                low.push(cur);
                if M {
                    sums.add((cur.0 - o.0, cur.1 - o.1));
                }
            }
            prev = cur;
        }
        sums.finish(o)
    }

    /// (x min, x max, y min, y max); NaN coordinates make the bounds NaN
    /// or infinite, which the callers refuse.
    #[inline]
    fn bounds(&self) -> (f32, f32, f32, f32) {
        let (mut x0, mut x1, mut y0, mut y1) = (f32::INFINITY, f32::NEG_INFINITY, f32::INFINITY, f32::NEG_INFINITY);
        for &(x, y) in &self.p[..self.n] {
            // (plain comparisons: f32::min and max handle NaN, at a cost)
            x0 = if x < x0 { x } else { x0 };
            x1 = if x > x1 { x } else { x1 };
            y0 = if y < y0 { y } else { y0 };
            y1 = if y > y1 { y } else { y1 };
            if x.is_nan() || y.is_nan() {
                return (f32::NAN, f32::NAN, f32::NAN, f32::NAN);
            }
        }
        (x0, x1, y0, y1)
    }

    /// Area, centroid and the second moments about the centroid (those
    /// with x only with `X`), with coordinates taken relative to `o` (for
    /// precision); the area has the polygon's orientation as its sign.
    #[inline(always)]
    fn moments<const X: bool>(&self, o: (f32, f32)) -> Moments {
        let mut sums = MomentSums::<X>::default();
        for &(x, y) in &self.p[..self.n] {
            sums.add((x - o.0, y - o.1));
        }
        sums.finish(o)
    }
}

/// The shoelace sums of a polygon's moments, vertex by vertex (those with
/// x in the second moments only with `X`).
#[derive(Default)]
struct MomentSums<const X: bool> {
    n: usize,
    first: (f32, f32),
    prev: (f32, f32),
    a2: f32,
    mx: f32,
    my: f32,
    mxx: f32,
    mxy: f32,
    myy: f32,
}

impl<const X: bool> MomentSums<X> {
    #[inline]
    fn edge(&mut self, p: (f32, f32), q: (f32, f32)) {
        let cross = p.0 * q.1 - q.0 * p.1;
        self.a2 += cross;
        self.mx += (p.0 + q.0) * cross;
        self.my += (p.1 + q.1) * cross;
        self.myy += (p.1 * p.1 + p.1 * q.1 + q.1 * q.1) * cross;
        if X {
            self.mxx += (p.0 * p.0 + p.0 * q.0 + q.0 * q.0) * cross;
            self.mxy += (p.0 * q.1 + 2.0 * p.0 * p.1 + 2.0 * q.0 * q.1 + q.0 * p.1) * cross;
        }
    }

    #[inline]
    fn add(&mut self, v: (f32, f32)) {
        if self.n == 0 {
            self.first = v;
        } else {
            self.edge(self.prev, v);
        }
        self.prev = v;
        self.n += 1;
    }

    /// The moments, the polygon closed; `o` the origin the vertices were taken about.
    #[inline]
    fn finish(mut self, o: (f32, f32)) -> Moments {
        let none = Moments { area: 0.0, cx: o.0, cy: o.1, ixx: 0.0, ixy: 0.0, iyy: 0.0 };
        if self.n < 3 {
            return none;
        }
        self.edge(self.prev, self.first);
        let a2 = self.a2;
        if a2 == 0.0 {
            return none;
        }
        let (cx, cy) = (self.mx / (3.0 * a2), self.my / (3.0 * a2));
        // about the origin: m / 12 (m / 24 for xy; a2 is twice the area); about the centroid: less A c c
        let area = 0.5 * a2;
        let (ixx, ixy) =
            if X { (self.mxx / 12.0 - area * cx * cx, self.mxy / 24.0 - area * cx * cy) } else { (0.0, 0.0) };
        let iyy = self.myy / 12.0 - area * cy * cy;
        Moments { area, cx: cx + o.0, cy: cy + o.1, ixx, ixy, iyy }
    }
}

/// Working polygons for [`Remap::mean`], kept across calls (clearing them
/// each time cost more than the rest of the work on small footprints).
pub struct Scratch([Poly; 6]);

impl Default for Scratch {
    fn default() -> Self {
        Scratch([Poly::empty(); 6])
    }
}

struct Moments {
    area: f32,
    cx: f32,
    cy: f32,
    /// second moments about the centroid, signed like `area` (ixx and ixy
    /// only where asked for)
    ixx: f32,
    ixy: f32,
    iyy: f32,
}

/// An interface texel: the two levels of each channel, split by the line
/// nx x + ny y = k[channel] in the texel's own coordinates ([0, 1]^2), the
/// high level where nx x + ny y >= k.
#[derive(Clone, Copy)]
struct Interface {
    nx: f32,
    ny: f32,
    k: [f32; 4],
    lo: [f32; 4],
    hi: [f32; 4],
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
                        if cut_weight(nx, ny, m, &wt) > frac {
                            a = m;
                        } else {
                            b = m;
                        }
                    }
                    // the high level that keeps the texel's (weighted) mean with the cut's actual share
                    let share = cut_weight(nx, ny, 0.5 * (a + b), &wt);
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
pub struct Interfaces {
    /// per row: where its texels start in `list` (and, last, the end)
    row_start: Vec<u32>,
    /// (column, interface), by row, then column
    list: Vec<(u32, Interface)>,
}

impl Interfaces {
    /// The interface texels of a panorama, away from its pole rows
    /// (longitude wraps).
    pub fn panorama(image: &Image) -> Interfaces {
        let (w, h, c) = (image.width() as usize, image.height() as usize, image.channels());
        let rows = row_weights(h as u32);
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
            |y, _, (_, v)| sin_weight(&rows, h as u32, y as f32 + v, y as i32).0,
        );
        Interfaces { row_start, list }
    }

    /// The interface texels of a cube (rows face by face), with the
    /// neighbouring faces' texels across its edges.
    pub fn cube(b: &BorderedCube) -> Interfaces {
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
        Interfaces { row_start, list }
    }

    /// The interface of row `y`, column `x`, if that texel is one.
    #[inline]
    fn get(&self, x: usize, y: usize) -> Option<&Interface> {
        let (a, b) = (self.row_start[y] as usize, self.row_start[y + 1] as usize);
        if a == b {
            return None;
        }
        let row = &self.list[a..b];
        row.binary_search_by_key(&(x as u32), |e| e.0).ok().map(|i| &row[i].1)
    }
}

/// The part of the unit square where nx x + ny y >= k, weighted by the area
/// element as the integrator weighs a piece: its area times `weight` at its
/// centroid.
fn cut_weight(nx: f32, ny: f32, k: f32, weight: &impl Fn(f32, f32) -> f32) -> f32 {
    let mut sq = Poly::empty();
    for q in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
        sq.push(q);
    }
    let mut cut = Poly::empty();
    sq.clip_into(nx, ny, k, &mut cut);
    let m = cut.moments::<false>((0.0, 0.0));
    if m.area > 0.0 { m.area * weight(m.cx, m.cy) } else { 0.0 }
}

/// The fraction of an interface texel's neighbours that must lie near its
/// low or its high level (within a quarter of the step): a clean edge, not
/// noise (on a sun's rim most neighbours are all sky or all sun).
const TWO_LEVEL_NEIGHBOURS: usize = 6;

/// Per row of a panorama of height h: sin and cos of pi (y + 1/2) / h.
fn row_weights(h: u32) -> Vec<(f32, f32)> {
    (0..h).map(|j| (std::f32::consts::PI * (j as f32 + 0.5) / h as f32).sin_cos()).collect()
}

/// A panorama's area element sin(pi y / h), to second order about the middle
/// of row j (which holds y), and its derivative.
#[inline]
fn sin_weight(rows: &[(f32, f32)], h: u32, y: f32, j: i32) -> (f32, f32) {
    let (s0, c0) = rows[j as usize];
    let k = std::f32::consts::PI / h as f32;
    let t = k * (y - j as f32 - 0.5);
    (s0 * (1.0 - 0.5 * t * t) + c0 * t, k * (c0 - s0 * t))
}

/// A cube face's area element (1 + a^2 + b^2)^(-3/2) at a = 2 x / n - 1,
/// b = 2 y / n - 1, and its gradient.
#[inline]
fn face_weight(n: u32, x: f32, y: f32) -> (f32, f32, f32) {
    let k = 2.0 / n as f32;
    let (a, b) = (x * k - 1.0, y * k - 1.0);
    let q = 1.0 + a * a + b * b;
    let w = 1.0 / (q * q.sqrt());
    let g = -3.0 * w / q * k;
    (w, g * a, g * b)
}

/// A source texel grid as the integrator reads it.
trait Grid {
    /// Texel (i, j)'s values, x-slopes and y-slopes (`channels` each) and
    /// the centroid they are anchored at; (i, j) under the footprint.
    fn cell(&self, i: i32, j: i32) -> (&[f32], (f32, f32));
    /// The area element at (x, y) (up to a constant) and its gradient; y
    /// lies in row `j` (or on its edges).
    fn weight(&self, x: f32, y: f32, j: i32) -> (f32, f32, f32);
    fn interface(&self, i: i32, j: i32) -> Option<&Interface>;
}

/// Adds the integral of the reconstruction over `polys[0]` (the
/// footprint, in the grid's texel coordinates; the other polygons are
/// working space) times the area element to `acc` (relative to the values
/// `r`), and the integral of the area element to `wsum`. `X`: whether the
/// area element varies along x (on a cube face; a panorama's depends on y
/// only).
#[inline]
fn integrate<G: Grid, const C: usize, const X: bool>(
    grid: &G,
    polys: &mut [Poly; 6],
    r: &[f32; 4],
    acc: &mut [f32; 4],
    wsum: &mut f32,
) {
    let [poly, below, strip0, piece, rest0, high] = polys;
    let (_, _, y0, y1) = poly.bounds();
    // (swapped by reference: a polygon is a few hundred bytes)
    let (mut left, mut under, mut strip, mut rest, mut piece) = (poly, below, strip0, rest0, piece);
    // rows from the top: each strip split off what is left of the footprint (the last is all of it)
    let last_row = floor_i32(y1);
    for j in floor_i32(y0)..=last_row {
        let jf = j as f32;
        if j < last_row {
            left.split::<true, false, false>(jf + 1.0, (0.0, 0.0), strip, under);
            std::mem::swap(&mut left, &mut under);
        } else {
            std::mem::swap(&mut strip, &mut left);
        }
        if strip.n < 3 {
            continue;
        }
        let (sx0, sx1, _, _) = strip.bounds();
        let last_col = floor_i32(sx1);
        for i in floor_i32(sx0)..=last_col {
            let o = (i as f32, jf);
            let m = if i < last_col {
                let m = strip.split::<false, true, X>((i + 1) as f32, o, piece, rest);
                std::mem::swap(&mut strip, &mut rest);
                m
            } else {
                std::mem::swap(&mut piece, &mut strip);
                piece.moments::<X>(o)
            };
            if m.area == 0.0 {
                continue;
            }
            let (cell, (xc, yc)) = grid.cell(i, j);
            let cell = &cell[..3 * C];
            let (wc, gx, gy) = grid.weight(m.cx, m.cy, j);
            let wgt = m.area * wc;
            *wsum += wgt;
            if let Some(it) = grid.interface(i, j) {
                // the high part, in the texel's own coordinates
                let mut last_k = f32::NAN;
                let mut wh = 0.0f32;
                for q in 0..C {
                    if it.k[q] != last_k {
                        last_k = it.k[q];
                        piece.clip_into(it.nx, it.ny, it.k[q] + it.nx * o.0 + it.ny * o.1, high);
                        let hm = high.moments::<false>(o);
                        wh = hm.area * grid.weight(hm.cx, hm.cy, j).0;
                    }
                    acc[q] += wgt * (it.lo[q] - r[q]) + wh * (it.hi[q] - it.lo[q]);
                }
                continue;
            }
            // the linear function at the centroid, and the area element's gradient against the slopes
            let (dx, dy) = (m.cx - xc, m.cy - yc);
            for q in 0..C {
                let (v, sx, sy) = (cell[q], cell[C + q], cell[2 * C + q]);
                let mut t = wgt * (v - r[q] + sx * dx + sy * dy) + gy * (sx * m.ixy + sy * m.iyy);
                if X {
                    t += gx * (sx * m.ixx + sy * m.ixy);
                }
                acc[q] += t;
            }
        }
    }
}

/// The channel count as a constant (the per-piece sums unroll).
macro_rules! by_channels {
    ($c:expr, $f:ident, $($arg:expr),*) => {
        match $c {
            1 => $f::<1>($($arg),*),
            2 => $f::<2>($($arg),*),
            3 => $f::<3>($($arg),*),
            _ => $f::<4>($($arg),*),
        }
    };
}

/// A lat-long or Blinn-Newell source, ready for remapping.
pub struct Remap<'a> {
    lin: &'a Linear,
    projection: Projection,
    w: u32,
    h: u32,
    interfaces: &'a Interfaces,
    /// per row: sin and cos of pi (y + 1/2) / h
    rows: Vec<(f32, f32)>,
}

impl Grid for Remap<'_> {
    #[inline]
    fn cell(&self, i: i32, j: i32) -> (&[f32], (f32, f32)) {
        let (cell, ybar) = self.lin.panorama_texel(self.column(i), j as usize);
        (cell, (i as f32 + 0.5, ybar))
    }

    /// sin(pi y / h), to second order about the middle of y's row.
    #[inline]
    fn weight(&self, _x: f32, y: f32, j: i32) -> (f32, f32, f32) {
        let (w, dy) = sin_weight(&self.rows, self.h, y, j);
        (w, 0.0, dy)
    }

    #[inline]
    fn interface(&self, i: i32, j: i32) -> Option<&Interface> {
        self.interfaces.get(self.column(i), j as usize)
    }
}

impl Remap<'_> {
    /// Column i of the unwrapped footprint, in the map (footprints span at
    /// most a quarter turn, so one wrap is enough).
    #[inline]
    fn column(&self, i: i32) -> usize {
        let w = self.w as i32;
        (if i < 0 {
            i + w
        } else if i >= w {
            i - w
        } else {
            i
        }) as usize
    }
}

impl<'a> Remap<'a> {
    /// None unless `lin` is the reconstruction of a lat-long or Blinn-Newell
    /// panorama and `interfaces` its interfaces.
    pub fn new(lin: &'a Linear, interfaces: &'a Interfaces, projection: Projection) -> Option<Remap<'a>> {
        let (w, h) = lin.panorama_size()?;
        if projection == Projection::Sphere || interfaces.row_start.len() != h as usize + 1 {
            return None;
        }
        let rows = row_weights(h);
        Some(Remap { lin, projection, w, h, interfaces, rows })
    }

    /// The position of direction `d` in the source's texel coordinates.
    #[inline]
    pub fn position(&self, d: Vec3) -> (f32, f32) {
        // (within about 1e-7 of the exact projection; neighbours share each point, so the footprints still tile)
        let (u, v) = self.projection.uv_fast(d);
        (u * self.w as f32, v * self.h as f32)
    }

    /// The mean of the reconstruction over the footprint whose boundary
    /// runs through `points` (source texel coordinates, x in [0, w), in
    /// order around it: at most 4 `MAX_SEGMENTS`), `channels` values into
    /// `out`; false (and `out` untouched) where that is not a polygon
    /// here: it reaches a pole row, or spans more than a quarter turn.
    pub fn mean(&self, points: &[(f32, f32)], scratch: &mut Scratch, out: &mut [f32]) -> bool {
        by_channels!(self.lin.channels(), mean_of, self, points, scratch, out)
    }
}

fn mean_of<const C: usize>(remap: &Remap, points: &[(f32, f32)], scratch: &mut Scratch, out: &mut [f32]) -> bool {
    let (wf, hf) = (remap.w as f32, remap.h as f32);
    let poly = &mut scratch.0[0];
    poly.n = 0;
    let first = points[0].0;
    for &(x, y) in points {
        // unwrapped around the first point
        let x = if x - first > 0.5 * wf {
            x - wf
        } else if first - x > 0.5 * wf {
            x + wf
        } else {
            x
        };
        poly.push((x, y));
    }
    let (x0, x1, y0, y1) = poly.bounds();
    if !(y0 >= 1.0 && y1 <= hf - 1.0 && x1 - x0 <= 0.25 * wf) {
        return false;
    }
    // sums relative to a texel under the footprint, so that a constant stays exact
    let r: [f32; 4] = {
        let (cell, _) = remap.cell(floor_i32(points[0].0).clamp(0, remap.w as i32 - 1), floor_i32(points[0].1));
        std::array::from_fn(|q| if q < C { cell[q] } else { 0.0 })
    };
    let (mut acc, mut wsum) = ([0.0f32; 4], 0.0f32);
    integrate::<_, C, false>(remap, &mut scratch.0, &r, &mut acc, &mut wsum);
    if wsum == 0.0 {
        return false;
    }
    for q in 0..C {
        out[q] = r[q] + acc[q] / wsum;
    }
    true
}

/// A cube source, ready for remapping: footprints are cut along the face
/// edges (projected onto each face's plane, where the edges of a footprint
/// stay straight: they are great circles, as the faces' edges are).
pub struct CubeRemap<'a> {
    lin: &'a Linear,
    n: u32,
    interfaces: &'a Interfaces,
}

/// One face of a [`CubeRemap`], as a grid.
struct CubeFace<'r, 'a> {
    remap: &'r CubeRemap<'a>,
    face: usize,
}

impl Grid for CubeFace<'_, '_> {
    #[inline]
    fn cell(&self, i: i32, j: i32) -> (&[f32], (f32, f32)) {
        // (rounding can put a sliver of the clipped footprint just outside the face)
        let n = self.remap.n as i32;
        let (i, j) = (i.clamp(0, n - 1), j.clamp(0, n - 1));
        // the centroid under the area element: the centre moved by its log-gradient / 12
        let (xc, yc) = (i as f32 + 0.5, j as f32 + 0.5);
        let (w, gx, gy) = self.weight(xc, yc, j);
        let cell = self.remap.lin.cube_texel(self.face, i as usize, j as usize);
        (cell, (xc + gx / (12.0 * w), yc + gy / (12.0 * w)))
    }

    /// (1 + a^2 + b^2)^(-3/2) at a = 2 x / n - 1, b = 2 y / n - 1.
    #[inline]
    fn weight(&self, x: f32, y: f32, _j: i32) -> (f32, f32, f32) {
        face_weight(self.remap.n, x, y)
    }

    #[inline]
    fn interface(&self, i: i32, j: i32) -> Option<&Interface> {
        // (as in `cell`: rounding can put a sliver of the clipped footprint just outside the face)
        let n = self.remap.n as i32;
        let (i, j) = (i.clamp(0, n - 1) as usize, j.clamp(0, n - 1) as usize);
        self.remap.interfaces.get(i, self.face * n as usize + j)
    }
}

impl<'a> CubeRemap<'a> {
    /// None unless `lin` is the reconstruction of a cube and `interfaces` its interfaces.
    pub fn new(lin: &'a Linear, interfaces: &'a Interfaces) -> Option<CubeRemap<'a>> {
        let n = lin.cube_size()?;
        if interfaces.row_start.len() != 6 * n as usize + 1 {
            return None;
        }
        Some(CubeRemap { lin, n, interfaces })
    }

    /// The mean of the reconstruction over the footprint whose boundary
    /// runs through the directions `dirs` (any length, in order around it:
    /// at most 4 `MAX_SEGMENTS`), `channels` values into `out`; false where
    /// the footprint spans a quarter turn or more.
    pub fn mean(&self, dirs: &[Vec3], scratch: &mut Scratch, out: &mut [f32]) -> bool {
        by_channels!(self.lin.channels(), cube_mean_of, self, dirs, scratch, out)
    }
}

fn cube_mean_of<const C: usize>(remap: &CubeRemap, dirs: &[Vec3], scratch: &mut Scratch, out: &mut [f32]) -> bool {
    let nf = remap.n as f32;
    let (mut acc, mut wsum) = ([0.0f32; 4], 0.0f32);
    let mut r: Option<[f32; 4]> = None;
    let home = super::dir::Face::of(dirs[0]);
    let one_face = dirs.iter().all(|&d| super::dir::Face::of(d) == home);
    for face in super::dir::Face::ALL {
        let (m, s, t) = face.basis();
        // every point in front of the face's plane, or none: a footprint is small
        let ahead = dirs.iter().filter(|d| d.dot(m) > 0.0).count();
        if (one_face && face != home) || ahead == 0 {
            continue;
        }
        if ahead < dirs.len() {
            return false;
        }
        let poly = &mut scratch.0[0];
        poly.n = 0;
        for &d in dirs {
            let dm = d.dot(m);
            poly.push(((d.dot(s) / dm + 1.0) * 0.5 * nf, (d.dot(t) / dm + 1.0) * 0.5 * nf));
        }
        let (x0, x1, y0, y1) = poly.bounds();
        if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite())
            || x1 <= 0.0
            || y1 <= 0.0
            || x0 >= nf
            || y0 >= nf
        {
            continue;
        }
        if x0 < 0.0 || y0 < 0.0 || x1 > nf || y1 > nf {
            // clipped to the face
            let [p, a, ..] = &mut scratch.0;
            p.clip_into(1.0, 0.0, 0.0, a);
            a.clip_into(-1.0, 0.0, -nf, p);
            p.clip_into(0.0, 1.0, 0.0, a);
            a.clip_into(0.0, -1.0, -nf, p);
            if p.n < 3 {
                continue;
            }
        }
        let grid = CubeFace { remap, face: face.index() };
        let r = *r.get_or_insert_with(|| {
            let (x, y, _, _) = scratch.0[0].bounds();
            let (cell, _) = grid.cell(floor_i32(x), floor_i32(y));
            std::array::from_fn(|q| if q < C { cell[q] } else { 0.0 })
        });
        integrate::<_, C, true>(&grid, &mut scratch.0, &r, &mut acc, &mut wsum);
    }
    let Some(r) = r else { return false };
    if wsum == 0.0 {
        return false;
    }
    for q in 0..C {
        out[q] = r[q] + acc[q] / wsum;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn poly(points: &[(f32, f32)]) -> Poly {
        let mut p = Poly::empty();
        for &q in points {
            p.push(q);
        }
        p
    }

    #[test]
    fn polygon_moments_match_closed_forms() {
        // a 2 x 1 rectangle at (1, 3), counter-clockwise: area 2, centroid (2, 3.5),
        // second moments w^3 h / 12, w h^3 / 12, 0
        let r = poly(&[(1.0, 3.0), (3.0, 3.0), (3.0, 4.0), (1.0, 4.0)]);
        let m = r.moments::<true>((1.0, 3.0));
        assert!((m.area - 2.0).abs() < 1e-6 && (m.cx - 2.0).abs() < 1e-6 && (m.cy - 3.5).abs() < 1e-6);
        assert!((m.ixx - 8.0 / 12.0).abs() < 1e-6 && (m.iyy - 2.0 / 12.0).abs() < 1e-6 && m.ixy.abs() < 1e-6);
        // clockwise: the same with the sign of the area
        let cw = poly(&[(1.0, 3.0), (1.0, 4.0), (3.0, 4.0), (3.0, 3.0)]);
        assert!((cw.moments::<false>((0.0, 0.0)).area + 2.0).abs() < 1e-5);
        // the right triangle (0,0) (1,0) (0,1): centroid (1/3, 1/3), Ixy about it -1/72
        let t = poly(&[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]).moments::<true>((0.0, 0.0));
        assert!((t.area - 0.5).abs() < 1e-7 && (t.cx - 1.0 / 3.0).abs() < 1e-6);
        assert!((t.ixy + 1.0 / 72.0).abs() < 1e-6 && (t.iyy - 1.0 / 36.0).abs() < 1e-6, "{} {}", t.ixy, t.iyy);
    }

    #[test]
    fn splits_keep_the_whole_and_the_moments_in_one_pass_agree() {
        let p = poly(&[(0.3, 0.2), (2.7, 0.6), (3.1, 2.9), (1.2, 3.4), (0.1, 1.8)]);
        let whole = p.moments::<true>((0.0, 0.0));
        for (k, y) in [(1.0, false), (2.5, false), (1.5, true), (0.2, true)] {
            let (mut a, mut b) = (Poly::empty(), Poly::empty());
            let m = if y {
                p.split::<true, true, true>(k, (0.0, 0.0), &mut a, &mut b)
            } else {
                p.split::<false, true, true>(k, (0.0, 0.0), &mut a, &mut b)
            };
            let (ma, mb) = (a.moments::<true>((0.0, 0.0)), b.moments::<true>((0.0, 0.0)));
            assert!((m.area - ma.area).abs() < 1e-6 && (m.cx - ma.cx).abs() < 1e-5 && (m.ixy - ma.ixy).abs() < 1e-5);
            assert!((ma.area + mb.area - whole.area).abs() < 1e-5, "{k}");
            let mx = ma.area * ma.cx + mb.area * mb.cx;
            assert!((mx - whole.area * whole.cx).abs() < 1e-4, "{k}");
        }
    }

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
                let wt = |_u: f32, t: f32| sin_weight(&rows, h, y as f32 + t, y as i32).0;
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
