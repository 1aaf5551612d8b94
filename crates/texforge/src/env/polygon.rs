//! Convex polygons in a source's texel coordinates, as the area sampling
//! cuts footprints: clipping against a line, splitting along a texel edge,
//! and the exact area, centroid and second moments (shoelace sums), in one
//! pass where a split and its moments go together.

use super::remap::MAX_SEGMENTS;

/// The most vertices a clipped footprint may have (4 edges of at most
/// `MAX_SEGMENTS` segments, plus one per cut, with room for the extra ones
/// a slightly concave footprint can take).
pub(super) const MAX_VERTS: usize = 4 * MAX_SEGMENTS + 16;

/// A convex polygon in the source's texel coordinates.
#[derive(Clone, Copy)]
pub(super) struct Poly {
    pub(super) n: usize,
    p: [(f32, f32); MAX_VERTS],
}

impl Poly {
    pub(super) fn empty() -> Poly {
        Poly { n: 0, p: [(0.0, 0.0); MAX_VERTS] }
    }

    #[inline]
    pub(super) fn push(&mut self, q: (f32, f32)) {
        if self.n < MAX_VERTS {
            self.p[self.n] = q;
            self.n += 1;
        }
    }

    /// The part where a x + b y >= k (Sutherland-Hodgman against one line), into `out`.
    #[inline]
    pub(super) fn clip_into(&self, a: f32, b: f32, k: f32, out: &mut Poly) {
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
    pub(super) fn split<const Y: bool, const M: bool, const X: bool>(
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
    pub(super) fn bounds(&self) -> (f32, f32, f32, f32) {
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
    pub(super) fn moments<const X: bool>(&self, o: (f32, f32)) -> Moments {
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

/// A polygon's area, centroid and second moments.
pub(super) struct Moments {
    pub(super) area: f32,
    pub(super) cx: f32,
    pub(super) cy: f32,
    /// second moments about the centroid, signed like `area` (ixx and ixy
    /// only where asked for)
    pub(super) ixx: f32,
    pub(super) ixy: f32,
    pub(super) iyy: f32,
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
}
