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
//! reconstruction is the limited linear one of [`super::linear`], except at
//! interface texels (see [`super::interfaces`]), where a partly covered
//! texel on the rim of a sun gives its light to the side the sun is on.
//!
//! Footprints that reach a pole row or wrap more than a quarter turn take
//! the box integration of `Linear` instead (a polygon there is not a good
//! footprint in the map's coordinates).

use glam::Vec3;

use super::dir::Projection;
use super::interfaces::{Interface, Interfaces};
use super::linear::Linear;
use super::polygon::Poly;
use super::source::floor_i32;

/// The most segments per footprint edge.
pub const MAX_SEGMENTS: usize = 4;

/// Working polygons for [`Remap::mean`], kept across calls (clearing them
/// each time cost more than the rest of the work on small footprints).
pub struct Scratch(pub(super) [Poly; 6]);

impl Default for Scratch {
    fn default() -> Self {
        Scratch([Poly::empty(); 6])
    }
}

/// Per row of a panorama of height h: sin and cos of pi (y + 1/2) / h.
pub(super) fn row_weights(h: u32) -> Vec<(f32, f32)> {
    (0..h).map(|j| (std::f32::consts::PI * (j as f32 + 0.5) / h as f32).sin_cos()).collect()
}

/// The angle a panorama's row spans, pi / h.
pub(super) fn row_angle(h: u32) -> f32 {
    std::f32::consts::PI / h as f32
}

/// A panorama's area element sin(pi y / h), to second order about the middle
/// of row j (which holds y), and its derivative; `k` is the row angle
/// ([`row_angle`]), computed once by the caller.
#[inline]
pub(super) fn sin_weight(rows: &[(f32, f32)], k: f32, y: f32, j: i32) -> (f32, f32) {
    let (s0, c0) = rows[j as usize];
    let t = k * (y - j as f32 - 0.5);
    (s0 * (1.0 - 0.5 * t * t) + c0 * t, k * (c0 - s0 * t))
}

/// A cube face's area element (1 + a^2 + b^2)^(-3/2) at a = 2 x / n - 1,
/// b = 2 y / n - 1, and its gradient.
#[inline]
pub(super) fn face_weight(n: u32, x: f32, y: f32) -> (f32, f32, f32) {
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
    /// pi / h
    row_angle: f32,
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
        let (w, dy) = sin_weight(&self.rows, self.row_angle, y, j);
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
        Some(Remap { lin, projection, w, h, interfaces, rows, row_angle: row_angle(h) })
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
