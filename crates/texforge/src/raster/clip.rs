//! Clipping in homogeneous clip space, before the divide: against the near
//! plane (z >= 0, so w >= near > 0 for a perspective camera and no vertex
//! reaches w = 0), the far plane (z <= w), and a guard band |x|, |y| <= g w
//! well outside the screen, which bounds the fixed-point screen coordinates
//! without ever putting a clipped edge on screen (docs/raster.md).

/// A clip-space vertex and its attributes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ClipVertex<const A: usize> {
    pub clip: [f64; 4],
    pub attrs: [f64; A],
}

/// The six planes as `p . v >= 0` for a guard band of `g` (>= 1).
fn planes(g: f64) -> [[f64; 4]; 6] {
    [
        [0.0, 0.0, 1.0, 0.0],  // near: z >= 0
        [0.0, 0.0, -1.0, 1.0], // far: z <= w
        [1.0, 0.0, 0.0, g],    // x >= -g w
        [-1.0, 0.0, 0.0, g],   // x <= g w
        [0.0, 1.0, 0.0, g],    // y >= -g w
        [0.0, -1.0, 0.0, g],   // y <= g w
    ]
}

fn dot(p: &[f64; 4], v: &[f64; 4]) -> f64 {
    p[0] * v[0] + p[1] * v[1] + p[2] * v[2] + p[3] * v[3]
}

/// The point where the edge from `inside` to `outside` crosses the plane.
/// Always computed from the inside end, so that the two triangles sharing
/// an edge get the same point whichever way each walks it.
fn cross<const A: usize>(inside: &ClipVertex<A>, di: f64, outside: &ClipVertex<A>, dout: f64) -> ClipVertex<A> {
    let t = di / (di - dout);
    let lerp = |a: f64, b: f64| a + t * (b - a);
    ClipVertex {
        clip: std::array::from_fn(|k| lerp(inside.clip[k], outside.clip[k])),
        attrs: std::array::from_fn(|k| lerp(inside.attrs[k], outside.attrs[k])),
    }
}

/// The triangle clipped to the planes, as a convex polygon (empty when
/// nothing is left; the input itself when nothing is cut), into `out`.
pub(crate) fn clip<const A: usize>(tri: [ClipVertex<A>; 3], g: f64, out: &mut Vec<ClipVertex<A>>) {
    out.clear();
    let planes = planes(g);
    if tri.iter().all(|v| planes.iter().all(|p| dot(p, &v.clip) >= 0.0)) {
        out.extend_from_slice(&tri);
        return;
    }
    let mut poly: Vec<ClipVertex<A>> = tri.to_vec();
    let mut next = Vec::with_capacity(9);
    for p in &planes {
        next.clear();
        for (i, a) in poly.iter().enumerate() {
            let b = &poly[(i + 1) % poly.len()];
            let (da, db) = (dot(p, &a.clip), dot(p, &b.clip));
            if da >= 0.0 {
                next.push(*a);
                if db < 0.0 {
                    next.push(cross(a, da, b, db));
                }
            } else if db >= 0.0 {
                next.push(cross(b, db, a, da));
            }
        }
        std::mem::swap(&mut poly, &mut next);
        if poly.len() < 3 {
            return;
        }
    }
    out.extend_from_slice(&poly);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64, w: f64) -> ClipVertex<1> {
        ClipVertex { clip: [x, y, z, w], attrs: [x] }
    }

    #[test]
    fn inside_triangles_pass_unchanged_and_outside_ones_vanish() {
        let tri = [v(0.0, 0.0, 0.5, 1.0), v(0.5, 0.0, 0.5, 1.0), v(0.0, 0.5, 0.5, 1.0)];
        let mut out = Vec::new();
        clip(tri, 2.0, &mut out);
        assert_eq!(out, tri.to_vec());
        // entirely behind the camera (z < 0)
        clip([v(0.0, 0.0, -0.5, 1.0), v(0.5, 0.0, -0.5, 1.0), v(0.0, 0.5, -0.1, 1.0)], 2.0, &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn every_clipped_vertex_lies_inside_every_plane() {
        // a triangle through the near plane and far past the guard band
        let tri = [v(-50.0, 0.0, -1.0, 0.5), v(30.0, 20.0, 2.0, 3.0), v(0.0, -40.0, 0.5, 1.0)];
        let mut out = Vec::new();
        clip(tri, 4.0, &mut out);
        assert!(out.len() >= 3);
        for c in &out {
            for p in planes(4.0) {
                assert!(dot(&p, &c.clip) >= -1e-12 * (1.0 + c.clip[3].abs()), "{c:?}");
            }
            assert!(c.clip[3] > 0.0);
            // attributes move with the position (here the attribute is x itself)
            assert!((c.attrs[0] - c.clip[0]).abs() < 1e-12);
        }
    }

    #[test]
    fn a_shared_edge_is_cut_at_the_same_point_from_both_sides() {
        let (a, b) = (v(0.3, 0.1, -0.7, 0.2), v(-0.2, 0.4, 0.9, 2.0));
        let (c, d) = (v(0.5, 0.5, 0.5, 1.0), v(-0.5, -0.5, 0.5, 1.0));
        let (mut one, mut two) = (Vec::new(), Vec::new());
        clip([a, b, c], 2.0, &mut one);
        clip([b, a, d], 2.0, &mut two);
        let new =
            |p: &Vec<ClipVertex<1>>| p.iter().filter(|q| ![a, b, c, d].contains(q)).map(|q| q.clip).collect::<Vec<_>>();
        let (x, y) = (new(&one), new(&two));
        assert!(x.iter().any(|p| y.contains(p)), "{x:?} vs {y:?}");
    }
}
