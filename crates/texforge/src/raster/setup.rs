//! Triangle setup after clipping: the divide, the viewport transform to
//! fixed point with 8 sub-pixel bits, edge functions with the top-left fill
//! rule, and the f64 plane equations that attributes and their derivatives
//! are evaluated from (docs/raster.md).

use super::clip::ClipVertex;

/// Sub-pixel bits of the fixed-point screen coordinates.
pub(crate) const SUBPIXEL_BITS: u32 = 8;
const ONE: f64 = (1 << SUBPIXEL_BITS) as f64;

/// One edge function `E(x, y) = a x + b y + c` over fixed-point sample
/// positions, positive inside; `min` is 0 on a top or left edge (a sample
/// exactly on it is inside) and 1 elsewhere.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Edge {
    a: i64,
    b: i64,
    c: i64,
    min: i64,
}

impl Edge {
    /// The edge from `p` to `q` of a triangle wound so that its inside is positive.
    fn new(p: [i64; 2], q: [i64; 2]) -> Edge {
        let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
        // E(s) = dx (s.y - p.y) - dy (s.x - p.x): with y down, a top edge runs
        // right (dy = 0, dx > 0) and a left edge runs up (dy < 0)
        let top_left = dy < 0 || (dy == 0 && dx > 0);
        Edge { a: -dy, b: dx, c: dy * p[0] - dx * p[1], min: i64::from(!top_left) }
    }

    #[inline]
    pub fn at(&self, x: i64, y: i64) -> i64 {
        self.a * x + self.b * y + self.c
    }

    /// The change of `at` from one sample centre to the next along x.
    #[inline]
    pub fn step_x(&self) -> i64 {
        self.a << SUBPIXEL_BITS
    }

    #[inline]
    pub fn covers(&self, e: i64) -> bool {
        e >= self.min
    }
}

/// A triangle ready to rasterize and shade.
#[derive(Debug, Clone)]
pub(crate) struct Setup<const A: usize> {
    /// The input triangle it came from.
    pub triangle: u32,
    pub front: bool,
    pub edges: [Edge; 3],
    /// Bounding box in samples, inclusive, clamped to the target.
    pub bbox: [u32; 4],
    /// Depth (z / w) as a plane over sample positions: z = z[0] x + z[1] y + z[2].
    pub z: [f64; 3],
    /// Screen-space barycentric planes from the unsnapped positions:
    /// lambda_i(x, y) = l[i][0] x + l[i][1] y + l[i][2].
    pub l: [[f64; 3]; 3],
    pub attrs: [[f64; A]; 3],
    /// The planes of 1 / w and of each attrs / w over sample positions
    /// (sum_i lambda_i / w_i, sum_i lambda_i a_i / w_i) about `origin`, the
    /// centre of the (clamped) bounding box: value = c[0] (x - origin x) +
    /// c[1] (y - origin y) + c[2], with c[2] the value there from the
    /// barycentric planes (so no large constant cancels against the slopes
    /// over the screen, as it would at u = 1e5 about the screen's corner).
    /// Of attrs - `base` (the first vertex's attrs), so a large common
    /// offset (u = 1e5) is added back once instead of cancelling in the slopes.
    pub origin: [f64; 2],
    pub q: [f64; 3],
    /// By coefficient (x, y, constant), then attribute: loops over the attributes vectorize.
    pub qa: [[f64; A]; 3],
    pub base: [f64; A],
}

/// What became of a triangle at setup (consumed at once, never stored: no box).
#[allow(clippy::large_enum_variant)]
pub(crate) enum Outcome<const A: usize> {
    Drawn(Setup<A>),
    /// Zero area in fixed point, or not finite after the divide.
    Degenerate,
    /// Facing away, with back faces culled.
    Culled,
    /// Covers no sample centre's box (outside the target).
    Outside,
}

/// Set up a clipped triangle for a `w x h` sample grid.
pub(crate) fn setup<const A: usize>(
    v: [&ClipVertex<A>; 3],
    triangle: u32,
    (w, h): (u32, u32),
    cull_back: bool,
) -> Outcome<A> {
    // the divide and the viewport: NDC y up, rows down
    let screen = v.map(|v| {
        let [x, y, z, cw] = v.clip;
        let inv = 1.0 / cw;
        [(x * inv + 1.0) * 0.5 * f64::from(w), (1.0 - y * inv) * 0.5 * f64::from(h), z * inv, inv]
    });
    if !screen.iter().flatten().all(|c| c.is_finite()) {
        return Outcome::Degenerate;
    }
    let fixed = screen.map(|s| [(s[0] * ONE).round() as i64, (s[1] * ONE).round() as i64]);
    let cross = |a: [i64; 2], b: [i64; 2], c: [i64; 2]| (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    let area = cross(fixed[0], fixed[1], fixed[2]);
    if area == 0 {
        return Outcome::Degenerate;
    }
    // counter-clockwise in NDC (y up) is clockwise on screen: a negative area here
    let front = area < 0;
    if cull_back && !front {
        return Outcome::Culled;
    }
    let order = if area > 0 { [0, 1, 2] } else { [0, 2, 1] };
    let (p, s) = (order.map(|i| fixed[i]), order.map(|i| screen[i]));
    // edge i is opposite vertex i
    let edges = [Edge::new(p[1], p[2]), Edge::new(p[2], p[0]), Edge::new(p[0], p[1])];
    let (lo_x, hi_x) = (p.iter().map(|q| q[0]).min().unwrap_or(0), p.iter().map(|q| q[0]).max().unwrap_or(0));
    let (lo_y, hi_y) = (p.iter().map(|q| q[1]).min().unwrap_or(0), p.iter().map(|q| q[1]).max().unwrap_or(0));
    // samples k whose centre (k + 1/2) lies in [lo, hi]
    let half = 1 << (SUBPIXEL_BITS - 1);
    let first = |lo: i64| (lo - half + (1 << SUBPIXEL_BITS) - 1).div_euclid(1 << SUBPIXEL_BITS);
    let last = |hi: i64| (hi - half).div_euclid(1 << SUBPIXEL_BITS);
    let (x0, x1) = (first(lo_x).max(0), last(hi_x).min(i64::from(w) - 1));
    let (y0, y1) = (first(lo_y).max(0), last(hi_y).min(i64::from(h) - 1));
    if x0 > x1 || y0 > y1 {
        return Outcome::Outside;
    }
    // barycentric planes from the unsnapped positions (exact interpolation at any sample)
    let det = (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[1][1] - s[0][1]) * (s[2][0] - s[0][0]);
    let plane = |i: usize| {
        let (a, b) = (s[(i + 1) % 3], s[(i + 2) % 3]);
        // lambda_i = cross(b - a, p - a) / det, linear in p
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        [-dy / det, dx / det, (dy * a[0] - dx * a[1]) / det]
    };
    let l = [plane(0), plane(1), plane(2)];
    let inv_w = s.map(|s| s[3]);
    let base = v[order[0]].attrs;
    let aw = order.map(|i| std::array::from_fn::<f64, A, _>(|k| (v[i].attrs[k] - base[k]) * screen[i][3]));
    let origin = [(x0 + x1 + 1) as f64 * 0.5, (y0 + y1 + 1) as f64 * 0.5];
    let at = l.map(|l| l[0] * origin[0] + l[1] * origin[1] + l[2]);
    let slopes = |c: [f64; 3]| -> [f64; 3] {
        let d = |k: usize| l[0][k] * c[0] + l[1][k] * c[1] + l[2][k] * c[2];
        [d(0), d(1), at[0] * c[0] + at[1] * c[1] + at[2] * c[2]]
    };
    Outcome::Drawn(Setup {
        origin,
        base,
        q: slopes(inv_w),
        qa: {
            let by_attr: [[f64; 3]; A] = std::array::from_fn(|a| slopes([aw[0][a], aw[1][a], aw[2][a]]));
            std::array::from_fn(|c| std::array::from_fn(|a| by_attr[a][c]))
        },
        triangle,
        front,
        edges,
        bbox: [x0 as u32, y0 as u32, x1 as u32, y1 as u32],
        z: {
            let (p0, p1, p2) = (plane(0), plane(1), plane(2));
            std::array::from_fn(|k| p0[k] * s[0][2] + p1[k] * s[1][2] + p2[k] * s[2][2])
        },
        l,
        attrs: order.map(|i| v[i].attrs),
    })
}

/// A sample centre's fixed-point coordinate.
#[inline]
pub(crate) fn centre(k: u32) -> i64 {
    (i64::from(k) << SUBPIXEL_BITS) + (1 << (SUBPIXEL_BITS - 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64*: a fixed stream for the random cases.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A vertex at screen position (x, y) of a w x h target (orthographic: w = 1).
    fn at(x: f64, y: f64, (w, h): (u32, u32)) -> ClipVertex<0> {
        ClipVertex { clip: [2.0 * x / f64::from(w) - 1.0, 1.0 - 2.0 * y / f64::from(h), 0.5, 1.0], attrs: [] }
    }

    /// Samples of a `size` grid that `s` covers.
    fn covered(s: &Setup<0>, size: (u32, u32)) -> Vec<u32> {
        let mut hits = vec![0; (size.0 * size.1) as usize];
        let [x0, y0, x1, y1] = s.bbox;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let e = s.edges.map(|e| e.at(centre(x), centre(y)));
                if (0..3).all(|i| s.edges[i].covers(e[i])) {
                    hits[(y * size.0 + x) as usize] += 1;
                }
            }
        }
        hits
    }

    /// Whether the fixed-point point q lies strictly inside the convex
    /// polygon (counter-clockwise or clockwise) `p`, in exact integers.
    fn strictly_inside(p: &[[i64; 2]], q: [i64; 2]) -> bool {
        let side = |a: [i64; 2], b: [i64; 2]| (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]);
        let s: Vec<i64> = (0..p.len()).map(|i| side(p[i], p[(i + 1) % p.len()])).collect();
        s.iter().all(|&v| v > 0) || s.iter().all(|&v| v < 0)
    }

    /// Two triangles sharing an edge (a quad split along a diagonal) cover
    /// every sample of their union exactly once: none twice, none inside
    /// missed, over rotations and sub-pixel offsets (many of which put the
    /// corners, and so the shared edge, exactly through sample centres).
    #[test]
    fn triangles_sharing_an_edge_cover_their_union_exactly_once() {
        let size = (48, 48);
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut on_edge = 0;
        for case in 0..2000 {
            let angle = rng.next() * std::f64::consts::TAU;
            // every 4th case on the fixed-point grid's centres exactly
            let snap = |v: f64| if case % 4 == 0 { (v * 2.0).round() / 2.0 } else { v };
            let (cx, cy) = (snap(24.0 + rng.next()), snap(24.0 + rng.next()));
            let (r0, r1) = (5.0 + 15.0 * rng.next(), 5.0 + 15.0 * rng.next());
            let mut corner = |k: f64, r: f64| {
                let t = angle + k * std::f64::consts::FRAC_PI_2 + 0.3 * (rng.next() - 0.5);
                at(snap(cx + r * t.cos()), snap(cy + r * t.sin()), size)
            };
            let q = [corner(0.0, r0), corner(1.0, r1), corner(2.0, r0), corner(3.0, r1)];
            let one = setup([&q[0], &q[1], &q[2]], 0, size, false);
            let two = setup([&q[0], &q[2], &q[3]], 1, size, false);
            let (Outcome::Drawn(one), Outcome::Drawn(two)) = (one, two) else { panic!("case {case}: not drawn") };
            let (h1, h2) = (covered(&one, size), covered(&two, size));
            let fixed: Vec<[i64; 2]> = q
                .iter()
                .map(|v| {
                    let x = (v.clip[0] + 1.0) * 0.5 * f64::from(size.0);
                    let y = (1.0 - v.clip[1]) * 0.5 * f64::from(size.1);
                    [(x * ONE).round() as i64, (y * ONE).round() as i64]
                })
                .collect();
            for y in 0..size.1 {
                for x in 0..size.0 {
                    let k = (y * size.0 + x) as usize;
                    let n = h1[k] + h2[k];
                    assert!(n <= 1, "case {case}: sample ({x}, {y}) covered {n} times");
                    let c = [centre(x), centre(y)];
                    if strictly_inside(&fixed, c) {
                        assert_eq!(n, 1, "case {case}: sample ({x}, {y}) inside the quad missed");
                    }
                    let d = |a: [i64; 2], b: [i64; 2]| (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
                    if d(fixed[0], fixed[2]) == 0 && strictly_inside(&fixed, c) {
                        on_edge += 1;
                    }
                }
            }
        }
        // the snapped cases did put sample centres exactly on shared edges
        assert!(on_edge > 100, "{on_edge} samples on a shared edge");
    }

    #[test]
    fn the_fill_rule_takes_top_and_left_edges() {
        let size = (8, 8);
        // an axis-aligned square from (2, 2) to (6, 6): its edges pass through no centre; shifted
        // by half a pixel they pass through centres 2.5 and 6.5 (left/top in, right/bottom out)
        let sq = |o: f64| [at(2.0 + o, 2.0 + o, size), at(6.0 + o, 2.0 + o, size), at(6.0 + o, 6.0 + o, size)];
        let Outcome::Drawn(s) = setup(sq(0.5).each_ref(), 0, size, false) else { panic!("not drawn") };
        let hits = covered(&s, size);
        // the triangle (2.5, 2.5), (6.5, 2.5), (6.5, 6.5): the top edge y = 2.5 and the
        // diagonal are in where they run top-left; the right edge x = 6.5 is out
        assert_eq!(hits[(2 * 8 + 3) as usize], 1, "top edge: in");
        assert_eq!(hits[(3 * 8 + 6) as usize], 0, "right edge: out");
    }
}
