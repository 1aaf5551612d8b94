//! The bench's own sphere geometry, written from the conventions rather than
//! taken from `texforge::env`, so that the references cannot inherit a
//! mistake of the code they check: the cube-face table of Vulkan / KTX2
//! (layers +X -X +Y -Y +Z -Z; major axis ma, face coordinates sc and tc,
//! s = (sc / |ma| + 1) / 2 to the right, t = (tc / |ma| + 1) / 2 down), the
//! lat-long map (+Y up, the centre looking along +Z) and the exact solid
//! angles of a cube texel and of a lat-long texel, all in f64. The unit test
//! below is the one place where they meet the library's.

use std::f64::consts::{PI, TAU};

use glam::DVec3;

/// (M, S, T) of each cube layer: the major axis and the directions whose
/// dot products with d are sc and tc, from the Vulkan table
/// (+X: -rz, -ry; -X: +rz, -ry; +Y: +rx, +rz; -Y: +rx, -rz; +Z: +rx, -ry; -Z: -rx, -ry).
pub(crate) const FACE_AXES: [(DVec3, DVec3, DVec3); 6] = [
    (DVec3::X, DVec3::NEG_Z, DVec3::NEG_Y),
    (DVec3::NEG_X, DVec3::Z, DVec3::NEG_Y),
    (DVec3::Y, DVec3::X, DVec3::Z),
    (DVec3::NEG_Y, DVec3::X, DVec3::NEG_Z),
    (DVec3::Z, DVec3::X, DVec3::NEG_Y),
    (DVec3::NEG_Z, DVec3::NEG_X, DVec3::NEG_Y),
];

/// The unit direction through (s, t) of cube layer `face` (s, t may lie outside [0, 1]).
pub(crate) fn cube_dir(face: usize, s: f64, t: f64) -> DVec3 {
    let (m, sa, ta) = FACE_AXES[face];
    (m + (2.0 * s - 1.0) * sa + (2.0 * t - 1.0) * ta).normalize()
}

/// The layer and (s, t) that `d` hits: the largest |component| picks the
/// face, ties to z over y over x, a zero component counting as positive.
pub(crate) fn cube_coords(d: DVec3) -> (usize, f64, f64) {
    let (ax, ay, az) = (d.x.abs(), d.y.abs(), d.z.abs());
    let face = if az >= ay && az >= ax {
        if d.z >= 0.0 { 4 } else { 5 }
    } else if ay >= ax {
        if d.y >= 0.0 { 2 } else { 3 }
    } else if d.x >= 0.0 {
        0
    } else {
        1
    };
    let (m, s, t) = FACE_AXES[face];
    let ma = d.dot(m);
    (face, (d.dot(s) / ma + 1.0) * 0.5, (d.dot(t) / ma + 1.0) * 0.5)
}

/// The direction of lat-long (u, v): longitude 2 pi (u - 0.5) from +Z towards
/// +X, latitude pi (0.5 - v) towards +Y.
pub(crate) fn latlong_dir(u: f64, v: f64) -> DVec3 {
    let (sp, cp) = (TAU * (u - 0.5)).sin_cos();
    let (st, ct) = (PI * (0.5 - v)).sin_cos();
    DVec3::new(ct * sp, st, ct * cp)
}

/// The exact solid angle of [x0, x1] x [y0, y1] (texel units) of a cube
/// face of n texels: the plane rectangle at distance 1 seen from the centre,
/// A(x1, y1) - A(x0, y1) - A(x1, y0) + A(x0, y0) with A(a, b) = atan2(ab, sqrt(1 + a^2 + b^2)).
pub(crate) fn plane_rect_solid_angle(n: u32, x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    let f = |x: f64, y: f64| {
        let (a, b) = (2.0 * x / n as f64 - 1.0, 2.0 * y / n as f64 - 1.0);
        (a * b).atan2((1.0 + a * a + b * b).sqrt())
    };
    f(x1, y1) - f(x0, y1) - f(x1, y0) + f(x0, y0)
}

/// The exact solid angle of texel (x, y) of a cube face of n^2 texels.
pub(crate) fn cube_texel_solid_angle(n: u32, x: u32, y: u32) -> f64 {
    plane_rect_solid_angle(n, x as f64, x as f64 + 1.0, y as f64, y as f64 + 1.0)
}

/// The exact solid angle of a texel of row `y` of a w x h lat-long map: the
/// zone between colatitudes rho0 and rho1, (2 pi / w)(cos rho0 - cos rho1).
pub(crate) fn latlong_texel_solid_angle(w: u32, h: u32, y: u32) -> f64 {
    let (r0, r1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
    TAU / w as f64 * (r0.cos() - r1.cos())
}

#[cfg(test)]
mod tests {
    use super::*;
    use texforge::env as lib;
    use texforge::env::Face;

    #[test]
    fn texel_zero_of_each_face_looks_along_the_documented_corner() {
        // the README's table: the direction of texel (0, 0) (the face's top-left corner)
        let corners = [(1, 1, 1), (-1, 1, -1), (-1, 1, -1), (-1, -1, 1), (-1, 1, 1), (1, 1, -1)];
        for (f, &(x, y, z)) in corners.iter().enumerate() {
            let d = cube_dir(f, 0.0, 0.0) * 3f64.sqrt();
            assert!((d - DVec3::new(x as f64, y as f64, z as f64)).length() < 1e-12, "{f}: {d}");
        }
    }

    #[test]
    fn coordinates_invert_directions_and_solid_angles_tile_the_sphere() {
        for f in 0..6 {
            for (s, t) in [(0.1, 0.2), (0.5, 0.5), (0.9, 0.35), (0.02, 0.97)] {
                let (g, gs, gt) = cube_coords(cube_dir(f, s, t));
                assert_eq!(g, f);
                assert!((gs - s).abs() < 1e-12 && (gt - t).abs() < 1e-12);
            }
        }
        for n in [1u32, 3, 16] {
            let cube: f64 = (0..n * n).map(|k| cube_texel_solid_angle(n, k % n, k / n)).sum::<f64>() * 6.0;
            let ll: f64 = (0..n).map(|y| latlong_texel_solid_angle(2 * n, n, y)).sum::<f64>() * (2 * n) as f64;
            assert!((cube - 4.0 * PI).abs() < 1e-12 && (ll - 4.0 * PI).abs() < 1e-12, "{n}: {cube} {ll}");
        }
    }

    /// The one place where the bench's geometry meets the library's: both
    /// follow the same conventions, so they agree (to f32 where the library is f32).
    #[test]
    fn the_benchs_geometry_agrees_with_the_librarys() {
        for (i, axes) in FACE_AXES.iter().enumerate() {
            let (m, s, t) = Face::from_index(i).basis();
            assert_eq!((m.as_dvec3(), s.as_dvec3(), t.as_dvec3()), *axes, "layer {i}");
        }
        let n = 7u32;
        for f in 0..6 {
            for y in 0..n {
                for x in 0..n {
                    let (s, t) = ((x as f64 + 0.5) / n as f64, (y as f64 + 0.5) / n as f64);
                    let ours = cube_dir(f, s, t);
                    let theirs = lib::cube_dir(Face::from_index(f), s as f32, t as f32).as_dvec3();
                    assert!((ours - theirs).length() < 1e-6, "{f} {x} {y}");
                    let (g, gs, gt) = lib::cube_coords(ours.as_vec3());
                    let (h, hs, ht) = cube_coords(ours);
                    assert_eq!(g.index(), h);
                    assert!((gs as f64 - hs).abs() < 1e-6 && (gt as f64 - ht).abs() < 1e-6);
                    let (a, b) = (cube_texel_solid_angle(n, x, y), lib::cube_texel_solid_angle(n, x, y));
                    assert!((a - b).abs() < 1e-14, "{a} {b}");
                }
            }
        }
        let (w, h) = (24u32, 12u32);
        for y in 0..h {
            let (a, b) = (latlong_texel_solid_angle(w, h, y), lib::equirect_texel_solid_angle(w, h, y));
            assert!((a - b).abs() < 1e-15, "{a} {b}");
            for x in 0..w {
                let (u, v) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
                let theirs = lib::latlong_dir(u as f32, v as f32).as_dvec3();
                assert!((latlong_dir(u, v) - theirs).length() < 1e-6, "{x} {y}");
            }
        }
    }
}
