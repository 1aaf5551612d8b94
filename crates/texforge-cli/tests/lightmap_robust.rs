//! Hard cases through the binary: lights touching the surface, the same
//! scene at scale 1e-3 and 1e4, a thin wall between a lit and a dark room,
//! a texel split between two triangles of different normals, and
//! byte-identical output on 1 and 2 threads.

use crate::lightmap_util;

use std::f64::consts::PI;
use std::path::Path;

use lightmap_util::*;

fn write_scene(dir: &Path, text: &str) -> std::path::PathBuf {
    let sp = p(dir, "scene.toml");
    std::fs::write(&sp, text).unwrap();
    sp
}

fn bake_map(dir: &Path, text: &str, extra: &[&str]) -> Map {
    let sp = write_scene(dir, text);
    let out = p(dir, "out.exr");
    let mut args = vec!["lightmap", s(&sp), "-o", s(&out), "--format", "float", "--quiet"];
    args.extend(extra);
    bake(&args);
    Map::read(&out)
}

#[test]
fn lights_touching_the_surface_stay_finite() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "plane.obj"));
    // a point light on the plane at a texel corner, one a hair above a texel
    // centre, and a rectangle light lying in the plane
    let scene = "[settings]\nresolution = 8\nsamples = 16\n[[mesh]]\nfile = \"plane.obj\"\n\
        [[light]]\ntype = \"point\"\nposition = [0, 0, 0]\nintensity = 1\n\
        [[light]]\ntype = \"point\"\nposition = [0.375, 1e-30, 0.375]\nintensity = 1\n\
        [[light]]\ntype = \"spot\"\nposition = [-0.5, 0, 0.5]\ndirection = [0, -1, 0]\nintensity = 1\ninner_angle_deg = 10\nouter_angle_deg = 90\n\
        [[light]]\ntype = \"rect\"\ncorner = [-1, 0, -1]\nedge_u = [1, 0, 0]\nedge_v = [0, 0, 1]\nradiance = 1\ntwo_sided = true\n";
    let map = bake_map(dir.path(), scene, &[]);
    for c in ["R", "G", "B"] {
        assert!(map.channel(c).iter().all(|v| v.is_finite() && *v >= 0.0), "{:?}", map.channel(c));
    }
    // the lifted light does light its neighbourhood
    assert!(map.rgb(5, 5)[0] > 0.0);
}

/// A plane, a floating occluder box and a point light, all scaled by `k`
/// (the intensity by k^2 so that irradiance stays the same).
fn scaled_scene(dir: &Path, k: f64) -> Map {
    let mut occluder = inward_cube(0.25, 0.02);
    // turn the inward cube outward: swap winding
    for f in &mut occluder.f {
        f.swap(1, 2);
    }
    for v in &mut occluder.v {
        *v = [v[0] * k, (v[1] + 0.5) * k, v[2] * k];
    }
    occluder.write(&p(dir, "box.obj"));
    let mut floor = plane(1.0);
    for v in &mut floor.v {
        *v = v.map(|c| c * k);
    }
    floor.write(&p(dir, "plane.obj"));
    let scene = format!(
        "[settings]\nresolution = 12\nsamples = 64\nbounces = 2\n[[mesh]]\nfile = \"plane.obj\"\nalbedo = 0.7\n\
         [[mesh]]\nfile = \"box.obj\"\nbake = false\nalbedo = 0.9\n\
         [[light]]\ntype = \"point\"\nposition = [{}, {}, {}]\nintensity = {}\n[sky]\nradiance = 0.2\n",
        0.2 * k,
        1.5 * k,
        0.1 * k,
        3.0 * k * k
    );
    bake_map(dir, &scene, &[])
}

#[test]
fn scale_1e_minus_3_and_1e4_give_the_same_map() {
    let a = scaled_scene(tempfile::tempdir().unwrap().path(), 1e-3);
    let b = scaled_scene(tempfile::tempdir().unwrap().path(), 1e4);
    let one = scaled_scene(tempfile::tempdir().unwrap().path(), 1.0);
    let pairs: Vec<(f64, f64)> =
        a.channel("R").iter().zip(b.channel("R")).map(|(&x, &y)| (x as f64, y as f64)).collect();
    let (rms, max) = rel_errors(&pairs);
    assert!(rms < 0.002 && max < 0.02, "1e-3 vs 1e4: rms {rms} max {max}");
    let pairs: Vec<(f64, f64)> =
        one.channel("R").iter().zip(b.channel("R")).map(|(&x, &y)| (x as f64, y as f64)).collect();
    let (rms, _) = rel_errors(&pairs);
    assert!(rms < 0.002, "1 vs 1e4: rms {rms}");
    // the occluder's shadow is there (the centre is darker than the corners)
    let centre = one.rgb(6, 6)[0];
    let corner = one.rgb(0, 0)[0];
    assert!(centre < corner, "shadow: centre {centre} corner {corner}");
}

#[test]
fn thin_wall_between_lit_and_dark_room_does_not_leak() {
    let dir = tempfile::tempdir().unwrap();
    // floor [-2, 2] x [-1, 1] (u along x, v along z), one light-map texel = 0.25 wide
    let mut floor = Obj::new();
    floor.quad([-2.0, 0.0, -1.0], [0.0, 0.0, 2.0], [4.0, 0.0, 0.0], [0.0, 0.0], [1.0, 1.0]);
    // quad maps s (along eu = +z) to u and t (along ev = +x) to v: swap to u along x
    for (vt, v) in floor.vt.iter_mut().zip(&floor.v) {
        *vt = [(v[0] + 2.0) / 4.0, 1.0 - (v[2] + 1.0) / 2.0];
    }
    floor.write(&p(dir.path(), "floor.obj"));
    // the shell: ceiling and four outer walls meeting the floor at y = 0 (two-sided, so winding is free)
    let mut shell = Obj::new();
    let uv = ([0.0, 0.0], [1.0, 1.0]);
    shell.quad([-2.0, 1.0, -1.0], [4.0, 0.0, 0.0], [0.0, 0.0, 2.0], uv.0, uv.1);
    shell.quad([-2.0, 0.0, -1.0], [0.0, 1.0, 0.0], [4.0, 0.0, 0.0], uv.0, uv.1);
    shell.quad([-2.0, 0.0, 1.0], [4.0, 0.0, 0.0], [0.0, 1.0, 0.0], uv.0, uv.1);
    shell.quad([-2.0, 0.0, -1.0], [0.0, 0.0, 2.0], [0.0, 1.0, 0.0], uv.0, uv.1);
    shell.quad([2.0, 0.0, -1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0], uv.0, uv.1);
    shell.write(&p(dir.path(), "shell.obj"));
    // the wall between the rooms: zero thickness, two-sided, floor to ceiling at x = 0
    let mut wall = Obj::new();
    wall.quad([0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 2.0], uv.0, uv.1);
    wall.write(&p(dir.path(), "wall.obj"));
    let scene = "[settings]\nresolution = [16, 8]\nsamples = 64\nbounces = 3\n\
        [[mesh]]\nfile = \"floor.obj\"\nalbedo = 0.8\n\
        [[mesh]]\nfile = \"shell.obj\"\nbake = false\nalbedo = 0.8\ntwo_sided = true\n\
        [[mesh]]\nfile = \"wall.obj\"\nbake = false\nalbedo = 0.8\ntwo_sided = true\n\
        [[light]]\ntype = \"point\"\nposition = [-1, 0.5, 0]\nintensity = 5\n\
        [sky]\nradiance = 3\n";
    let map = bake_map(dir.path(), scene, &["--padding", "0"]);
    for y in 0..8 {
        for x in 0..16 {
            let v = map.rgb(x, y)[0];
            if x < 8 {
                assert!(v > 0.01, "lit room texel {x},{y}: {v}");
            } else {
                // texels entirely in the dark room (x >= 0) get nothing: no light
                // through the wall, under it, or in from the sky outside the shell
                assert_eq!(v, 0.0, "dark room texel {x},{y}");
            }
        }
    }
}

#[test]
fn texel_split_between_two_normals() {
    let dir = tempfile::tempdir().unwrap();
    // one texel; the UV square split along its diagonal into a flat triangle
    // and one folded up to normal (-1, 1, -1) / sqrt 3
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 1\nv 0 0 1\n\
               vt 0 1\nvt 1 1\nvt 1 0\nvt 0 0\n\
               f 1/1 4/4 2/2\nf 2/2 4/4 3/3\n";
    std::fs::write(p(dir.path(), "fold.obj"), obj).unwrap();
    let scene = "[settings]\nresolution = 1\n[[mesh]]\nfile = \"fold.obj\"\nalbedo = 0\n\
        [[light]]\ntype = \"directional\"\ndirection = [0, -1, 0]\nirradiance = 2\n";
    let map = bake_map(dir.path(), scene, &[]);
    // half the texel gets E cos 0, half E cos(alpha) = E / sqrt 3; the map holds E / pi
    let expect = 2.0 * (1.0 + 1.0 / 3f64.sqrt()) / 2.0 / PI;
    let v = map.rgb(0, 0)[1] as f64;
    assert!((v - expect).abs() < 0.01 * expect, "{v} vs {expect}");
}

#[test]
fn byte_identical_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    inward_cube(1.0, 0.03).write(&p(dir.path(), "box.obj"));
    let sp = write_scene(
        dir.path(),
        "[settings]\nresolution = 24\nsamples = 32\nbounces = 3\nseed = 9\n[[mesh]]\nfile = \"box.obj\"\nalbedo = 0.7\n\
         [[light]]\ntype = \"point\"\nposition = [0.2, 0.5, -0.3]\nintensity = 2\n\
         [[light]]\ntype = \"rect\"\ncorner = [-0.3, 0.99, -0.3]\nedge_u = [0.6, 0, 0]\nedge_v = [0, 0, 0.6]\nradiance = 4\n",
    );
    let mut files = vec![];
    for threads in ["1", "2"] {
        let (out, ao) = (p(dir.path(), &format!("t{threads}.exr")), p(dir.path(), &format!("ao{threads}.exr")));
        bake(&["--threads", threads, "lightmap", s(&sp), "-o", s(&out), "--ao", s(&ao), "--quiet"]);
        files.push((std::fs::read(&out).unwrap(), std::fs::read(&ao).unwrap()));
    }
    assert!(files[0].0 == files[1].0, "light maps differ between 1 and 2 threads");
    assert!(files[0].1 == files[1].1, "AO maps differ between 1 and 2 threads");
}

#[test]
fn maps_read_back_through_texforge_readers() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "plane.obj"));
    let sp = write_scene(
        dir.path(),
        "[settings]\nresolution = 8\nsamples = 16\n[[mesh]]\nfile = \"plane.obj\"\n\
         [[light]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = 3\n",
    );
    let (exr, ktx) = (p(dir.path(), "lm.exr"), p(dir.path(), "lm.ktx2"));
    bake(&["lightmap", s(&sp), "-o", s(&exr), "--format", "float", "--quiet"]);
    bake(&["lightmap", s(&sp), "-o", s(&ktx), "--format", "rgb9e5", "--quiet"]);
    let ours = Map::read(&exr);
    let opts = texforge::io::ReadOptions::default();
    let a = texforge::io::read(&exr, &opts).unwrap().texture;
    let b = texforge::io::read(&ktx, &opts).unwrap().texture;
    let (a, b) = (a.base(), b.base());
    assert_eq!((a.width(), a.height(), a.channels()), (8, 8, 3));
    for y in 0..8 {
        for x in 0..8 {
            let v = ours.rgb(x, y);
            assert_eq!(&a.texel(x as u32, y as u32)[..3], &v[..]);
            // shared-exponent 9-bit mantissas: within 2^-8 of the channel's scale
            for (&k, &e) in b.texel(x as u32, y as u32).iter().zip(&v) {
                assert!((k - e).abs() <= e / 256.0 + 1e-6, "{k} vs {e}");
            }
        }
    }
}

#[test]
fn ambient_occlusion_next_to_a_wall() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "plane.obj"));
    // a wall x = 1.5 facing -x, larger than the AO distance in every direction,
    // so within that distance it is an infinite half-space blocker
    let mut wall = Obj::new();
    wall.quad([1.5, 0.0, -10.0], [0.0, 0.0, 20.0], [0.0, 10.0, 0.0], [0.0, 0.0], [1.0, 1.0]);
    wall.write(&p(dir.path(), "wall.obj"));
    let d_ao = 2.0;
    let scene = format!(
        "[settings]\nresolution = 8\nao_distance = {d_ao}\n[[mesh]]\nfile = \"plane.obj\"\n\
         [[mesh]]\nfile = \"wall.obj\"\nbake = false\n[sky]\nradiance = 1\n"
    );
    let sp = write_scene(dir.path(), &scene);
    let (out, ao) = (p(dir.path(), "out.exr"), p(dir.path(), "ao.exr"));
    bake(&["lightmap", s(&sp), "-o", s(&out), "--ao", s(&ao), "--format", "float", "--quiet"]);
    let ao = Map::read(&ao);
    // cosine-weighted directions project uniformly onto the unit disk; a ray
    // towards +x hits the wall within D when its x component exceeds a = d / D:
    // blocked fraction = (acos a - a sqrt(1 - a^2)) / pi of the disk
    let mut pairs = vec![];
    for y in 0..8 {
        for x in 0..8 {
            let reference = texel_mean(
                |px, _| {
                    let a: f64 = ((1.5 - px) / d_ao).min(1.0);
                    1.0 - (a.acos() - a * (1.0 - a * a).sqrt()) / PI
                },
                -1.0 + 0.25 * x as f64,
                -0.75 + 0.25 * x as f64,
                0.0,
                1.0,
                16,
            );
            pairs.push((ao.channel("Y")[y * 8 + x] as f64, reference));
        }
    }
    let (rms, max) = rel_errors(&pairs);
    assert!(rms < 0.02 && max < 0.05, "rms {rms} max {max}");
}

#[test]
fn back_face_of_a_wall_beside_a_plane_is_black() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "plane.obj"));
    // a one-sided wall x = 1.02, height 1, long enough to be infinite here,
    // facing +x: the plane sees only its back
    let (gap, height) = (1.02, 1.0);
    let mut wall = Obj::new();
    wall.quad([gap, 0.0, -60.0], [0.0, height, 0.0], [0.0, 0.0, 120.0], [0.0, 0.0], [1.0, 1.0]);
    wall.write(&p(dir.path(), "wall.obj"));
    let l = 0.8;
    let scene = format!(
        "[settings]\nresolution = 8\nsamples = 1024\nbounces = 0\n[[mesh]]\nfile = \"plane.obj\"\n\
         [[mesh]]\nfile = \"wall.obj\"\nbake = false\n[sky]\nradiance = {l}\n"
    );
    let sp = write_scene(dir.path(), &scene);
    let (out, mask) = (p(dir.path(), "out.exr"), p(dir.path(), "mask.exr"));
    bake(&["lightmap", s(&sp), "-o", s(&out), "--mask", s(&mask), "--format", "float", "--quiet"]);
    let (map, mask) = (Map::read(&out), Map::read(&mask));
    // 2-D view factor of a horizontal element to an infinite strip seen between
    // angles a1 < a2 from its normal: (sin a2 - sin a1) / 2; the wall spans
    // sin a from d / sqrt(d^2 + h^2) to 1, the rest is open sky
    let open = |x: f64| {
        let d = gap - x;
        1.0 - (1.0 - d / (d * d + height * height).sqrt()) / 2.0
    };
    let mut pairs = vec![];
    for y in 0..8 {
        for x in 0..8 {
            assert_eq!(mask.channel("Y")[y * 8 + x], 1.0, "texel ({x}, {y}) valid");
            let x0 = -1.0 + 0.25 * x as f64;
            let reference = l * texel_mean(|px, _| open(px), x0, x0 + 0.25, 0.0, 1.0, 16);
            pairs.push((map.rgb(x, y)[0] as f64, reference));
        }
    }
    let (rms, max) = rel_errors(&pairs);
    assert!(rms < 0.01 && max < 0.03, "rms {rms} max {max}");
}

#[test]
fn a_scene_without_light_warns_and_succeeds() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "plane.obj"));
    let out = p(dir.path(), "out.exr");
    for (extra, warns) in [("", true), ("[sky]\nradiance = 0\n", true), ("[sky]\nradiance = 1\n", false)] {
        let sp = write_scene(
            dir.path(),
            &format!("[settings]\nresolution = 4\nsamples = 4\n[[mesh]]\nfile = \"plane.obj\"\n{extra}"),
        );
        let r = texforge(&["lightmap", s(&sp), "-o", s(&out)]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(r.status.success(), "{err}");
        assert_eq!(err.contains("warning") && err.contains("no light"), warns, "{extra:?}: {err}");
    }
}
