//! Directions <-> texture coordinates: the docs/conventions.md conventions, poles,
//! seams, cube ties, and exact texel solid angles.

use glam::Vec3;
use texforge::env::*;

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).length() <= tol
}

/// Directions spread over the sphere (a Fibonacci lattice).
fn directions(n: usize) -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - y * y).sqrt();
            let a = golden * i as f32;
            Vec3::new(r * a.cos(), y, r * a.sin())
        })
        .collect()
}

#[test]
fn latlong_follows_design_conventions() {
    // centre looks along +Z, u = 0.75 along +X, u = 0.25 along -X, row 0 up
    assert!(close(latlong_dir(0.5, 0.5), Vec3::Z, 1e-6));
    assert!(close(latlong_dir(0.75, 0.5), Vec3::X, 1e-6));
    assert!(close(latlong_dir(0.25, 0.5), Vec3::NEG_X, 1e-6));
    assert!(close(latlong_dir(0.0, 0.5), Vec3::NEG_Z, 1e-6));
    assert!(close(latlong_dir(0.3, 0.0), Vec3::Y, 1e-6));
    assert!(close(latlong_dir(0.3, 1.0), Vec3::NEG_Y, 1e-6));
    let (u, v) = latlong_uv(Vec3::X);
    assert!((u - 0.75).abs() < 1e-6 && (v - 0.5).abs() < 1e-6);
}

#[test]
fn latlong_poles_have_longitude_zero_whatever_the_sign_of_zero() {
    for (x, z) in [(0.0f32, 0.0f32), (-0.0, 0.0), (0.0, -0.0), (-0.0, -0.0)] {
        assert_eq!(latlong_uv(Vec3::new(x, 1.0, z)), (0.5, 0.0), "({x}, {z})");
        assert_eq!(latlong_uv(Vec3::new(x, -1.0, z)), (0.5, 1.0), "({x}, {z})");
    }
}

#[test]
fn latlong_seam_maps_into_zero_one() {
    // exactly on the seam (looking along -Z) u is 0 for both signs of x
    assert_eq!(latlong_uv(Vec3::new(0.0, 0.0, -1.0)).0, 0.0);
    assert_eq!(latlong_uv(Vec3::new(-0.0, 0.0, -1.0)).0, 0.0);
    // just either side: west of the seam (x < 0) just above 0, east just
    // below 1 (or exactly 0 where f32 rounds it up to 1), never 1
    let (u_east, _) = latlong_uv(Vec3::new(1e-7, 0.0, -1.0).normalize());
    let (u_west, _) = latlong_uv(Vec3::new(-1e-7, 0.0, -1.0).normalize());
    assert!(u_west > 0.0 && u_west < 1e-6, "{u_west}");
    assert!(u_east == 0.0 || (u_east < 1.0 && u_east > 1.0 - 1e-6), "{u_east}");
    let (u_east, _) = latlong_uv(Vec3::new(1e-3, 0.0, -1.0).normalize());
    assert!(u_east < 1.0 && u_east > 1.0 - 1e-3, "{u_east}");
}

#[test]
fn blinn_newell_follows_the_notes() {
    // phi = atan2(ry, rx), rho = arccos(-rz): row 0 looks along -Z
    assert!(close(blinn_newell_dir(0.0, 0.5), Vec3::X, 1e-6));
    assert!(close(blinn_newell_dir(0.25, 0.5), Vec3::Y, 1e-6));
    assert!(close(blinn_newell_dir(0.5, 0.5), Vec3::NEG_X, 1e-6));
    assert!(close(blinn_newell_dir(0.1, 0.0), Vec3::NEG_Z, 1e-6));
    assert!(close(blinn_newell_dir(0.1, 1.0), Vec3::Z, 1e-6));
    let (u, v) = blinn_newell_uv(Vec3::NEG_Y);
    assert!((u - 0.75).abs() < 1e-6 && (v - 0.5).abs() < 1e-6, "{u} {v}");
    for (x, y) in [(0.0f32, 0.0f32), (-0.0, 0.0), (0.0, -0.0), (-0.0, -0.0)] {
        assert_eq!(blinn_newell_uv(Vec3::new(x, y, -1.0)), (0.0, 0.0));
        assert_eq!(blinn_newell_uv(Vec3::new(x, y, 1.0)), (0.0, 1.0));
    }
    // the seam phi = 0 / 2 pi (along +X): u in [0, 1)
    let (u, _) = blinn_newell_uv(Vec3::new(1.0, -1e-7, 0.0).normalize());
    assert!(u == 0.0 || (u < 1.0 && u > 1.0 - 1e-6), "{u}");
    let (u, _) = blinn_newell_uv(Vec3::new(1.0, -1e-3, 0.0).normalize());
    assert!(u < 1.0 && u > 1.0 - 1e-3, "{u}");
}

#[test]
fn sphere_map_is_a_mirror_ball_seen_from_plus_z() {
    assert!(close(sphere_dir(0.5, 0.5).unwrap(), Vec3::Z, 1e-6));
    // the normal at 45 degrees reflects the view ray to +X / +Y
    let h = std::f32::consts::FRAC_1_SQRT_2;
    assert!(close(sphere_dir((h + 1.0) / 2.0, 0.5).unwrap(), Vec3::X, 1e-5));
    assert!(close(sphere_dir(0.5, (1.0 - h) / 2.0).unwrap(), Vec3::Y, 1e-5));
    assert!(close(sphere_dir(1.0, 0.5).unwrap(), Vec3::NEG_Z, 1e-6));
    assert!(sphere_dir(0.0, 0.0).is_none());
    assert_eq!(sphere_uv(Vec3::NEG_Z), (1.0, 0.5));
    assert_eq!(sphere_uv(Vec3::new(-0.0, 0.0, -1.0)), (1.0, 0.5));
}

#[test]
fn every_projection_round_trips() {
    for d in directions(2000) {
        for p in [Projection::LatLong, Projection::BlinnNewell, Projection::Sphere] {
            let (u, v) = p.uv(d);
            assert!((0.0..1.0).contains(&u) && (0.0..=1.0).contains(&v), "{p:?} {d}");
            let back = p.dir(u, v);
            assert!(close(back, d, 2e-4), "{p:?}: {d} -> ({u}, {v}) -> {back}");
        }
        let (f, s, t) = cube_coords(d);
        assert!((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t));
        assert!(close(cube_dir(f, s, t), d, 1e-5), "{d}");
    }
}

#[test]
fn cube_face_corners_follow_the_major_axis_table() {
    // direction of texel corner (s, t) = (0, 0) (top left) of each face, from
    // the table of docs/conventions.md: s grows with sc, t with tc
    let top_left = [
        (Face::PosX, Vec3::new(1.0, 1.0, 1.0)),
        (Face::NegX, Vec3::new(-1.0, 1.0, -1.0)),
        (Face::PosY, Vec3::new(-1.0, 1.0, -1.0)),
        (Face::NegY, Vec3::new(-1.0, -1.0, 1.0)),
        (Face::PosZ, Vec3::new(-1.0, 1.0, 1.0)),
        (Face::NegZ, Vec3::new(1.0, 1.0, -1.0)),
    ];
    for (f, d) in top_left {
        assert!(close(cube_dir(f, 0.0, 0.0), d.normalize(), 1e-6), "{f:?}");
    }
    for (f, d) in [
        (Face::PosX, Vec3::X),
        (Face::NegX, Vec3::NEG_X),
        (Face::PosY, Vec3::Y),
        (Face::NegY, Vec3::NEG_Y),
        (Face::PosZ, Vec3::Z),
        (Face::NegZ, Vec3::NEG_Z),
    ] {
        assert_eq!(cube_coords(d), (f, 0.5, 0.5));
    }
    // +X: s grows towards -Z, t towards -Y
    let (f, s, t) = cube_coords(Vec3::new(1.0, -0.5, -0.5));
    assert_eq!(f, Face::PosX);
    assert!(s > 0.5 && t > 0.5);
}

#[test]
fn cube_ties_go_z_over_y_over_x() {
    let cases = [
        (Vec3::new(1.0, 1.0, 1.0), Face::PosZ),
        (Vec3::new(-1.0, -1.0, -1.0), Face::NegZ),
        (Vec3::new(1.0, 0.0, 1.0), Face::PosZ),
        (Vec3::new(0.0, 1.0, -1.0), Face::NegZ),
        (Vec3::new(1.0, 1.0, 0.0), Face::PosY),
        (Vec3::new(1.0, -1.0, 0.0), Face::NegY),
        (Vec3::new(-1.0, 1.0, 0.5), Face::PosY),
        (Vec3::new(-1.0, 0.5, 0.5), Face::NegX),
    ];
    for (d, f) in cases {
        assert_eq!(Face::of(d), f, "{d}");
        let (g, s, t) = cube_coords(d.normalize());
        assert_eq!(g, f);
        // a tie lies on the chosen face's edge (or corner)
        let on_edge = |v: f32| v == 0.0 || v == 1.0;
        let ties = [d.x.abs(), d.y.abs(), d.z.abs()].iter().filter(|&&a| a == d.abs().max_element()).count();
        if ties >= 2 {
            assert!(on_edge(s) || on_edge(t), "{d}: ({s}, {t})");
        }
        if ties == 3 {
            assert!(on_edge(s) && on_edge(t), "{d}: ({s}, {t})");
        }
    }
    // the edge point is the same direction seen from both faces
    let d = Vec3::new(1.0, 0.3, 1.0).normalize();
    let (f, s, t) = cube_coords(d);
    assert_eq!((f, s), (Face::PosZ, 1.0));
    assert!(close(cube_dir(Face::PosX, 0.0, t), d, 1e-6));
}

#[test]
fn cube_texel_solid_angles_are_exact() {
    // against a fine midpoint integration of dA / (1 + a^2 + b^2)^(3/2)
    for (n, x, y) in [(1u32, 0u32, 0u32), (4, 0, 0), (4, 1, 2), (7, 6, 3)] {
        let k = 400;
        let h = 2.0 / (n as f64 * k as f64);
        let mut num = 0.0;
        for j in 0..k {
            for i in 0..k {
                let a = -1.0 + 2.0 * x as f64 / n as f64 + (i as f64 + 0.5) * h;
                let b = -1.0 + 2.0 * y as f64 / n as f64 + (j as f64 + 0.5) * h;
                num += h * h / (1.0 + a * a + b * b).powf(1.5);
            }
        }
        let exact = cube_texel_solid_angle(n, x, y);
        assert!((exact - num).abs() < 1e-5 * exact, "{n} ({x}, {y}): {exact} vs {num}");
    }
    assert!((cube_texel_solid_angle(1, 0, 0) - 4.0 * std::f64::consts::PI / 6.0).abs() < 1e-14);
    let (w, h) = (16u32, 8u32);
    let total: f64 = (0..h).map(|y| w as f64 * equirect_texel_solid_angle(w, h, y)).sum();
    assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-12);
}

#[test]
fn fast_atan2_and_uv_match_the_std_reference() {
    for d in directions(20000) {
        for p in [Projection::LatLong, Projection::BlinnNewell, Projection::Sphere] {
            let (u, v) = p.uv(d);
            // the fast path takes directions of any length
            let (uf, vf) = p.uv_fast(d * 3.7);
            let du = (u - uf).abs().min(1.0 - (u - uf).abs()); // circular in longitude
            assert!(du < 1e-6 && (v - vf).abs() < 1e-6, "{p:?} {d}: ({u}, {v}) vs ({uf}, {vf})");
        }
    }
    for (y, x) in [(0.0f32, 0.0f32), (1.0, 0.0), (-1.0, 0.0), (0.0, -1.0), (-0.0, -1.0), (1e-30, 1.0), (3.0, -4.0)] {
        let want = if x == 0.0 && y == 0.0 { 0.0 } else { y.atan2(x) };
        let got = atan2_fast(y, x);
        // atan2(-0, -1) is -pi in std and +pi here: the same longitude
        let diff = (want - got).abs();
        assert!(diff < 3e-7 || (diff - std::f32::consts::TAU).abs() < 3e-7, "atan2({y}, {x}): {got} vs {want}");
    }
    // the poles stay at longitude 0 on the fast path too
    assert_eq!(Projection::LatLong.uv_fast(Vec3::new(-0.0, 2.0, -0.0)), (0.5, 0.0));
    assert_eq!(Projection::BlinnNewell.uv_fast(Vec3::new(0.0, -0.0, -1.0)), (0.0, 0.0));
}
