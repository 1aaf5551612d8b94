//! The source as a limited piecewise-linear function, integrated exactly
//! over small boxes: what `Sampling::Linear` reads.
//!
//! Each source texel holds its own average over its own region, so the
//! source is treated as one linear function per texel, c + sx (x - xc) +
//! sy (y - yc), anchored at the texel's solid-angle centroid (xc, yc): its
//! integral over the whole texel is exactly c times the texel's solid angle
//! (energy is kept), and it reaches no further than the texel (light never
//! leaks beyond the texels a footprint overlaps). The slopes are central
//! differences of the neighbours, scaled down together (Barth-Jespersen) so
//! that the function stays inside the range of the texel's 3 x 3
//! neighbourhood: no new extremes, so nothing rings below zero or above the
//! local maximum, and at a sharp edge the light of a partly covered texel
//! leans towards its bright side. On smooth content the slopes are not
//! limited and the reconstruction has no first-order error and no blur of
//! its own: over any whole texel it integrates to the texel's value.
//!
//! A lookup integrates this function over an axis-aligned box in the
//! source's texel coordinates: the pieces of each overlapped texel, weighted
//! by the source's area element to second order along each axis (as a
//! product of the two axes: the cube's small cross term is left out).

use std::f64::consts::PI as PI64;

use glam::Vec3;
use rayon::prelude::*;

use super::cube::BorderedCube;
use super::dir::{Projection, cube_coords};
use super::source::floor_i32;
use crate::image::Image;

/// The most texels one box spans per axis; wider boxes are shrunk to this
/// (the resampler's boxes span about 2 texels or less, except near a
/// panorama's poles for footprints over about 350 texels).
const MAX_PIECES: usize = 12;

/// The reconstruction of a cube (with a one-texel border from the
/// neighbouring faces) or of a lat-long / Blinn-Newell panorama.
pub struct Linear {
    kind: Kind,
    channels: usize,
    /// Per texel: `channels` values, then `channels` x-slopes, then `channels` y-slopes.
    data: Vec<f32>,
}

enum Kind {
    /// Faces of n, stored with their border: (n + 2)^2 texels per face.
    Cube { n: u32 },
    /// w x h; `ybar[k]`: the solid-angle centroid of row k in texel units
    /// (row k spans [k, k + 1]); `projection` is LatLong or BlinnNewell.
    Panorama { w: u32, h: u32, projection: Projection, ybar: Vec<f32> },
}

/// One texel's share of a box along one axis: its index (already wrapped or
/// reflected), the piece's weight and its first moment about the texel's
/// centroid, and the sign of the texel's slope in the box's frame.
#[derive(Clone, Copy, Default)]
struct Piece {
    k: i32,
    w: f32,
    m: f32,
    /// across a pole: the row is read from the other side (column + w/2, slope reversed)
    flip: bool,
}

/// Barth-Jespersen: scale (sx, sy) so that v + the largest deviation `reach`
/// stays within [lo, hi].
#[inline]
fn limit(v: f32, sx: f32, sy: f32, rx: f32, ry: f32, lo: f32, hi: f32) -> (f32, f32) {
    let reach = sx.abs() * rx + sy.abs() * ry;
    if reach <= 0.0 {
        return (0.0, 0.0);
    }
    let (up, down) = (hi - v, v - lo);
    let room = if up < down { up } else { down };
    let room = if room > 0.0 { room } else { 0.0 };
    if room >= reach {
        (sx, sy)
    } else {
        let a = room / reach;
        (sx * a, sy * a)
    }
}

impl Linear {
    /// The reconstruction of a bordered cube.
    pub fn cube(b: &BorderedCube) -> Linear {
        let n = b.size() as usize;
        let c = b.channels();
        let stride = n + 2;
        let src = b.data();
        let mut data = vec![0.0f32; 6 * stride * stride * 3 * c];
        // the centroid lies within 1 / (4 n) texel of the texel's centre
        let reach = 0.5 + 0.25 / n as f32;
        data.par_chunks_mut(stride * 3 * c).enumerate().for_each(|(row, out)| {
            let (face, y) = (row / stride, row % stride);
            let at = |x: usize, y: usize| (face * stride + y) * stride + x;
            for x in 0..stride {
                // neighbours inside the bordered face (one-sided at its outer ring)
                let (xl, xr) = (x.saturating_sub(1), (x + 1).min(stride - 1));
                let (yu, yd) = (y.saturating_sub(1), (y + 1).min(stride - 1));
                let kx = if xr - xl == 2 { 0.5 } else { 1.0 };
                let ky = if yd - yu == 2 { 0.5 } else { 1.0 };
                let o = &mut out[x * 3 * c..(x + 1) * 3 * c];
                for k in 0..c {
                    let v = src[at(x, y) * c + k];
                    let sx = kx * (src[at(xr, y) * c + k] - src[at(xl, y) * c + k]);
                    let sy = ky * (src[at(x, yd) * c + k] - src[at(x, yu) * c + k]);
                    let (mut lo, mut hi) = (v, v);
                    for yy in [yu, y, yd] {
                        for xx in [xl, x, xr] {
                            let u = src[at(xx, yy) * c + k];
                            lo = if u < lo { u } else { lo };
                            hi = if u > hi { u } else { hi };
                        }
                    }
                    let (sx, sy) = limit(v, sx, sy, reach, reach, lo, hi);
                    o[k] = v;
                    o[c + k] = sx;
                    o[2 * c + k] = sy;
                }
            }
        });
        Linear { kind: Kind::Cube { n: n as u32 }, channels: c, data }
    }

    /// The reconstruction of a lat-long or Blinn-Newell panorama (longitude
    /// wraps; a row beyond a pole continues over it, half a turn away, when
    /// the width is even). None for other projections.
    pub fn panorama(image: &Image, projection: Projection) -> Option<Linear> {
        if projection == Projection::Sphere {
            return None;
        }
        let (w, h, c) = (image.width() as usize, image.height() as usize, image.channels());
        let half = if w % 2 == 0 { w / 2 } else { 0 };
        // the centroid of row k under the weight sin(pi y / h), in texel units
        let a = PI64 / h as f64;
        let ybar: Vec<f32> = (0..h)
            .map(|k| {
                let (y0, y1) = (k as f64, k as f64 + 1.0);
                let mass = ((a * y0).cos() - (a * y1).cos()) / a;
                let moment =
                    ((a * y1).sin() - (a * y0).sin()) / (a * a) - (y1 * (a * y1).cos() - y0 * (a * y0).cos()) / a;
                if mass > 0.0 { (moment / mass) as f32 } else { k as f32 + 0.5 }
            })
            .collect();
        let src = image.data();
        let mut data = vec![0.0f32; w * h * 3 * c];
        let wrap = |x: usize| if x >= w { x - w } else { x };
        data.par_chunks_mut(w * 3 * c).enumerate().for_each(|(y, out)| {
            let yc = ybar[y];
            let ry = (yc - y as f32).max(y as f32 + 1.0 - yc);
            // the rows above and below (over a pole: the same row, half a turn away) and their centroids
            let (up, up_shift, pu) = if y == 0 { (0, half, -ybar[0]) } else { (y - 1, 0, ybar[y - 1]) };
            let (down, down_shift, pd) =
                if y + 1 == h { (h - 1, half, 2.0 * h as f32 - ybar[h - 1]) } else { (y + 1, 0, ybar[y + 1]) };
            let inv_dy = 1.0 / (pd - pu);
            // a row's texel x (over a pole: half a turn away)
            let row = |r: usize, shift: usize| {
                let s = &src[r * w * c..(r + 1) * w * c];
                move |x: usize| {
                    let x = x + shift;
                    let x = if x >= w { x - w } else { x };
                    &s[x * c..(x + 1) * c]
                }
            };
            let (ur, dr) = (row(up, up_shift), row(down, down_shift));
            let cur = &src[y * w * c..(y + 1) * w * c];
            let mut vmin = vec![0.0f32; w * c];
            let mut vmax = vec![0.0f32; w * c];
            let mut slope_y = vec![0.0f32; w * c];
            // the vertical min and max of the three rows, then across three columns
            for x in 0..w {
                let (u, d) = (ur(x), dr(x));
                for k in 0..c {
                    let i = x * c + k;
                    let (a, b, e) = (u[k], cur[i], d[k]);
                    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                    vmin[i] = if e < lo { e } else { lo };
                    vmax[i] = if e > hi { e } else { hi };
                    slope_y[i] = (e - a) * inv_dy;
                }
            }
            for x in 0..w {
                let (xl, xr) = (if x == 0 { w - 1 } else { x - 1 }, wrap(x + 1));
                let o = &mut out[x * 3 * c..(x + 1) * 3 * c];
                for k in 0..c {
                    let (i, il, ir) = (x * c + k, xl * c + k, xr * c + k);
                    let v = cur[i];
                    let sx = 0.5 * (cur[ir] - cur[il]);
                    // (plain comparisons: f32::min and max, which handle NaN, cost more here)
                    let (a, b, d) = (vmin[il], vmin[i], vmin[ir]);
                    let lo = if a < b { a } else { b };
                    let lo = if d < lo { d } else { lo };
                    let (a, b, d) = (vmax[il], vmax[i], vmax[ir]);
                    let hi = if a > b { a } else { b };
                    let hi = if d > hi { d } else { hi };
                    let (sx, sy) = limit(v, sx, slope_y[i], 0.5, ry, lo, hi);
                    o[k] = v;
                    o[c + k] = sx;
                    o[2 * c + k] = sy;
                }
            }
        });
        Some(Linear { kind: Kind::Panorama { w: w as u32, h: h as u32, projection, ybar }, channels: c, data })
    }

    pub fn channels(&self) -> usize {
        self.channels
    }

    /// (w, h) of a panorama's reconstruction; None for a cube.
    pub(crate) fn panorama_size(&self) -> Option<(u32, u32)> {
        match &self.kind {
            Kind::Panorama { w, h, .. } => Some((*w, *h)),
            Kind::Cube { .. } => None,
        }
    }

    /// The face size of a cube's reconstruction; None for a panorama.
    pub(crate) fn cube_size(&self) -> Option<u32> {
        match &self.kind {
            Kind::Cube { n } => Some(*n),
            Kind::Panorama { .. } => None,
        }
    }

    /// A cube texel's values, x-slopes and y-slopes (`channels` each), x
    /// and y inside the face; they are anchored at its solid-angle centroid.
    #[inline]
    pub(crate) fn cube_texel(&self, face: usize, x: usize, y: usize) -> &[f32] {
        let Kind::Cube { n } = &self.kind else { unreachable!("a cube's reconstruction") };
        let stride = *n as usize + 2;
        let o = ((face * stride + y + 1) * stride + x + 1) * 3 * self.channels;
        &self.data[o..o + 3 * self.channels]
    }

    /// A panorama texel's values, x-slopes and y-slopes (`channels` each),
    /// and the y of its centroid (its x is the column's middle).
    #[inline]
    pub(crate) fn panorama_texel(&self, x: usize, y: usize) -> (&[f32], f32) {
        let Kind::Panorama { w, ybar, .. } = &self.kind else { unreachable!("a panorama's reconstruction") };
        let o = (y * *w as usize + x) * 3 * self.channels;
        (&self.data[o..o + 3 * self.channels], ybar[y])
    }

    /// The pieces of the box [x - hx, x + hx] along one axis, clamped to
    /// [lo, hi]; the area element varies as 1 + g (t - x) + g2 (t - x)^2
    /// across the box; `centroid(k)`: texel k's index to read, its centroid
    /// in the box's frame and whether its slope is reversed there.
    /// Returns the number of pieces.
    #[inline]
    fn pieces(
        x: f32,
        h: f32,
        (g, g2): (f32, f32),
        (lo, hi): (f32, f32),
        pieces: &mut [Piece; MAX_PIECES],
        centroid: impl Fn(i32) -> (i32, f32, bool),
    ) -> usize {
        let h = h.min(0.5 * (MAX_PIECES - 1) as f32);
        let (a, b) = ((x - h).max(lo), (x + h).min(hi));
        if b - a <= 1e-6 {
            // a point: the value of the texel holding it
            let k = floor_i32(x.clamp(lo, hi - 1e-3));
            let (k, c, flip) = centroid(k);
            pieces[0] = Piece { k, w: 1.0, m: if flip { c - x } else { x - c }, flip };
            return 1;
        }
        let (k0, k1) = (floor_i32(a), floor_i32(b));
        let mut count = 0;
        for k in k0..=k1 {
            let (p0, p1) = (a.max(k as f32), b.min(k as f32 + 1.0));
            let len = p1 - p0;
            if len <= 0.0 {
                continue;
            }
            let mid = 0.5 * (p0 + p1);
            // the area element relative to its value at x: 1 + g t + g2 t^2
            let (t, lin) = (mid - x, 1.0 + g * (mid - x));
            let rel = lin + g2 * t * t;
            let wgt = len * rel.abs();
            // the piece's weighted centroid (the weight's log-slope at mid: g / lin), relative to the texel's
            let (kk, c, flip) = centroid(k);
            let pc = mid + (g + 2.0 * g2 * t) / rel * len * len * (1.0 / 12.0);
            let m = if flip { c - pc } else { pc - c };
            pieces[count] = Piece { k: kk, w: wgt, m: wgt * m, flip };
            count += 1;
        }
        count
    }

    /// The average of the reconstruction over the box of half-widths (hx,
    /// hy) source texels around direction `d` (any length), `channels`
    /// values into `out`.
    pub fn sample_box(&self, d: Vec3, hx: f32, hy: f32, out: &mut [f32]) {
        let c = self.channels;
        let mut px = [Piece::default(); MAX_PIECES];
        let mut py = [Piece::default(); MAX_PIECES];
        let mut acc = [0.0f32; 4];
        match &self.kind {
            Kind::Cube { n } => {
                let (f, s, t) = cube_coords(d);
                let nf = *n as f32;
                let (x, y) = (s * nf, t * nf);
                let (a, b) = (2.0 * s - 1.0, 2.0 * t - 1.0);
                let q = 1.0 + a * a + b * b;
                // the area element (1 + a^2 + b^2)^(-3/2) along each axis, to
                // second order in t texels (a moves by 2 t / n): 1 + g t + g2 t^2
                let k2 = 4.0 / (nf * nf * q);
                let (gx, gy) = (-6.0 * a / (q * nf), -6.0 * b / (q * nf));
                let (gx2, gy2) = (k2 * (-1.5 + 7.5 * a * a / q), k2 * (-1.5 + 7.5 * b * b / q));
                let hi = nf + 1.0;
                // a texel's centroid under the same model of the weight
                let centroid = |g: f32, g2: f32, at: f32| {
                    move |k: i32| {
                        let t = k as f32 + 0.5 - at;
                        (k, k as f32 + 0.5 + (g + 2.0 * g2 * t) / (1.0 + g * t + g2 * t * t) / 12.0, false)
                    }
                };
                let nx = Self::pieces(x, hx, (gx, gx2), (-1.0, hi), &mut px, centroid(gx, gx2, x));
                let ny = Self::pieces(y, hy, (gy, gy2), (-1.0, hi), &mut py, centroid(gy, gy2, y));
                let stride = *n as usize + 2;
                let base = f.index() * stride * stride;
                // sums relative to the first texel's value, so that a constant stays exact
                let first = (base + (py[0].k + 1) as usize * stride + (px[0].k + 1) as usize) * 3 * c;
                let reference: [f32; 4] = std::array::from_fn(|k| if k < c { self.data[first + k] } else { 0.0 });
                let (mut wx, mut wy) = (0.0f32, 0.0f32);
                for p in &px[..nx] {
                    wx += p.w;
                }
                for qy in &py[..ny] {
                    wy += qy.w;
                    let row = base + (qy.k + 1) as usize * stride;
                    for p in &px[..nx] {
                        let o = (row + (p.k + 1) as usize) * 3 * c;
                        let cell = &self.data[o..o + 3 * c];
                        let (w0, w1, w2) = (p.w * qy.w, p.m * qy.w, p.w * qy.m);
                        for k in 0..c {
                            acc[k] += w0 * (cell[k] - reference[k]) + w1 * cell[c + k] + w2 * cell[2 * c + k];
                        }
                    }
                }
                let inv = 1.0 / (wx * wy);
                for k in 0..c {
                    out[k] = reference[k] + acc[k] * inv;
                }
            }
            Kind::Panorama { w, h, projection, ybar } => {
                let (u, v) = projection.uv_fast(d);
                let (wf, hf) = (*w as f32, *h as f32);
                let (x, y) = (u * wf, v * hf);
                // weight sin(pi v): d ln / dy = pi / h cot(pi v), cot = z / r in the map's frame
                let (z, r2) = if *projection == Projection::LatLong {
                    (d.y, d.x * d.x + d.z * d.z)
                } else {
                    (-d.z, d.x * d.x + d.y * d.y)
                };
                let len = (r2 + z * z).sqrt();
                let r = r2.sqrt().max(1e-6 * len);
                let gy = std::f32::consts::PI / hf * z / r;
                let half = if w % 2 == 0 { (w / 2) as i32 } else { 0 };
                let hh = *h as i32;
                let wi = *w as i32;
                let nx =
                    Self::pieces(x, hx.min(0.5 * wf), (0.0, 0.0), (f32::NEG_INFINITY, f32::INFINITY), &mut px, |k| {
                        (
                            if k < 0 {
                                k + wi
                            } else if k >= wi {
                                k - wi
                            } else {
                                k
                            },
                            k as f32 + 0.5,
                            false,
                        )
                    });
                // sin(a + b) / sin(a) = 1 + cot(a) b - b^2 / 2 + ...
                let g2 = -0.5 * (std::f32::consts::PI / hf) * (std::f32::consts::PI / hf);
                let ny = Self::pieces(y, hy.min(0.5 * hf), (gy, g2), (-hf, 2.0 * hf), &mut py, |k| {
                    if k < 0 {
                        (-1 - k, -ybar[(-1 - k) as usize], true)
                    } else if k >= hh {
                        (2 * hh - 1 - k, 2.0 * hf - ybar[(2 * hh - 1 - k) as usize], true)
                    } else {
                        (k, ybar[k as usize], false)
                    }
                });
                let at = |p: &Piece, qy: &Piece| {
                    let col = p.k + if qy.flip { half } else { 0 };
                    let col = if col >= wi { col - wi } else { col } as usize;
                    (qy.k as usize * *w as usize + col) * 3 * c
                };
                let first = at(&px[0], &py[0]);
                let reference: [f32; 4] = std::array::from_fn(|k| if k < c { self.data[first + k] } else { 0.0 });
                let (mut wx, mut wy) = (0.0f32, 0.0f32);
                for p in &px[..nx] {
                    wx += p.w;
                }
                for qy in &py[..ny] {
                    wy += qy.w;
                    for p in &px[..nx] {
                        let o = at(p, qy);
                        let cell = &self.data[o..o + 3 * c];
                        let (w0, w1, w2) = (p.w * qy.w, p.m * qy.w, p.w * qy.m);
                        for k in 0..c {
                            acc[k] += w0 * (cell[k] - reference[k]) + w1 * cell[c + k] + w2 * cell[2 * c + k];
                        }
                    }
                }
                let inv = 1.0 / (wx * wy);
                for k in 0..c {
                    out[k] = reference[k] + acc[k] * inv;
                }
            }
        }
    }
}
