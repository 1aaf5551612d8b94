//! `--unwrap`: meshes without light-map UVs get generated charts. Convex
//! shapes under a constant sky see the sky over their whole hemisphere, so
//! every valid texel must hold L, and the charts must not overlap.

mod lightmap_util;

use lightmap_util::*;

/// A UV sphere (no texture coordinates), outward winding.
fn sphere_obj(rings: usize, segments: usize) -> String {
    let mut s = String::new();
    for i in 0..=rings {
        let th = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let ph = std::f64::consts::TAU * j as f64 / segments as f64;
            s += &format!("v {} {} {}\n", th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin());
        }
    }
    let id = |i: usize, j: usize| i * segments + j % segments + 1;
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (id(i, j), id(i, j + 1), id(i + 1, j + 1), id(i + 1, j));
            if i != 0 {
                s += &format!("f {a} {b} {d}\n");
            }
            if i != rings - 1 {
                s += &format!("f {b} {c} {d}\n");
            }
        }
    }
    s
}

/// A cube (no texture coordinates), outward winding.
fn cube_obj() -> String {
    let c = inward_cube(1.0, 0.0);
    let mut s: String = c.v.iter().map(|v| format!("v {} {} {}\n", v[0], v[1], v[2])).collect();
    for f in &c.f {
        s += &format!("f {} {} {}\n", f[0], f[2], f[1]); // swapped: outward
    }
    s
}

fn check(obj: &str, name: &str, charts: Option<usize>) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(p(dir.path(), &format!("{name}.obj")), obj).unwrap();
    let sp = p(dir.path(), "scene.toml");
    std::fs::write(
        &sp,
        format!("[settings]\nresolution = 48\nsamples = 16\n[[mesh]]\nfile = \"{name}.obj\"\n[sky]\nradiance = 0.5\n"),
    )
    .unwrap();
    let (out, mask) = (p(dir.path(), "out.exr"), p(dir.path(), "mask.exr"));
    // without --unwrap: the error points to it
    let r = texforge(&["lightmap", s(&sp), "-o", s(&out)]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--unwrap"));
    let err = bake(&["lightmap", s(&sp), "-o", s(&out), "--mask", s(&mask), "--unwrap", "--format", "float"]);
    assert!(!err.contains("overlapping"), "{err}");
    if let Some(n) = charts {
        assert!(err.contains(&format!("unwrapped into {n} charts")), "{err}");
    }
    let (map, mask) = (Map::read(&out), Map::read(&mask));
    let valid: Vec<usize> = (0..48 * 48).filter(|&i| mask.channel("Y")[i] == 1.0).collect();
    assert!(valid.len() > 48 * 48 / 10, "{} valid texels", valid.len());
    for i in valid {
        let v = map.channel("R")[i];
        assert!((v - 0.5).abs() < 0.01, "texel {i}: {v}");
    }
}

#[test]
fn cube_unwraps_into_six_charts() {
    check(&cube_obj(), "cube", Some(6));
}

#[test]
fn sphere_unwraps_without_overlap() {
    check(&sphere_obj(8, 12), "ball", None);
}
