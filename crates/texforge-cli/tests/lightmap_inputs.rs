//! Scene and mesh input handling through the binary: degenerate triangles,
//! non-finite vertices, UVs outside [0, 1], meshes without light-map UVs,
//! glTF UV sets, unknown scene keys, output naming.

use crate::lightmap_util;

use lightmap_util::*;

const SKY: &str = "[sky]\nradiance = 0.75\n";

fn scene(dir: &std::path::Path, text: &str) -> std::path::PathBuf {
    let sp = p(dir, "scene.toml");
    std::fs::write(&sp, text).unwrap();
    sp
}

/// Run expecting failure with exit code `code`; returns stderr, checks no output file.
fn fails(dir: &std::path::Path, sp: &std::path::Path, code: i32) -> String {
    let out = p(dir, "out.exr");
    let r = texforge(&["lightmap", s(sp), "-o", s(&out), "--quiet"]);
    let err = String::from_utf8_lossy(&r.stderr).into_owned();
    assert_eq!(r.status.code(), Some(code), "{err}");
    assert!(!out.exists(), "no output on failure");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    err
}

#[test]
fn degenerate_triangles_are_tolerated() {
    let dir = tempfile::tempdir().unwrap();
    let mut obj = plane(1.0);
    let n = obj.v.len();
    // zero 3D area (collinear) with UV area inside the map, and a triangle with
    // repeated vertex indices
    obj.v.extend([[2.0, 0.0, 2.0], [3.0, 0.0, 2.0], [4.0, 0.0, 2.0]]);
    obj.vt.extend([[0.1, 0.1], [0.3, 0.1], [0.2, 0.3]]);
    obj.f.push([n + 1, n + 2, n + 3]);
    obj.f.push([1, 1, 2]);
    obj.write(&p(dir.path(), "plane.obj"));
    let sp =
        scene(dir.path(), &format!("[settings]\nresolution = 8\nsamples = 16\n[[mesh]]\nfile = \"plane.obj\"\n{SKY}"));
    let out = p(dir.path(), "out.exr");
    bake(&["lightmap", s(&sp), "-o", s(&out), "--format", "float", "--quiet"]);
    let map = Map::read(&out);
    // the real plane still sees the open sky: the map holds L everywhere
    for v in map.channel("R") {
        assert!((v - 0.75).abs() < 1e-3, "{v}");
    }
}

#[test]
fn non_finite_vertices_are_refused_with_mesh_and_index() {
    let dir = tempfile::tempdir().unwrap();
    for bad in ["nan", "inf", "-inf"] {
        let mut text = plane(1.0).text();
        text = text.replacen("v 1e0 0e0 1e0", &format!("v 1e0 {bad} 1e0"), 1);
        assert!(text.contains(bad), "{text}");
        std::fs::write(p(dir.path(), "plane.obj"), text).unwrap();
        let sp = scene(dir.path(), &format!("[[mesh]]\nname = \"floor\"\nfile = \"plane.obj\"\n{SKY}"));
        let err = fails(dir.path(), &sp, 1);
        assert!(err.contains("plane.obj") && err.contains("mesh 'floor': vertex 2 has a non-finite position"), "{err}");
    }
}

#[test]
fn uvs_outside_the_unit_square_are_clipped() {
    let dir = tempfile::tempdir().unwrap();
    let mut obj = plane(1.0);
    for t in &mut obj.vt {
        // [0, 1] -> [-0.5, 1.5]: only the middle half of the plane lands on the map
        *t = t.map(|c| c * 2.0 - 0.5);
    }
    obj.write(&p(dir.path(), "plane.obj"));
    let sp =
        scene(dir.path(), &format!("[settings]\nresolution = 8\nsamples = 16\n[[mesh]]\nfile = \"plane.obj\"\n{SKY}"));
    let (out, mask) = (p(dir.path(), "out.exr"), p(dir.path(), "mask.exr"));
    bake(&["lightmap", s(&sp), "-o", s(&out), "--mask", s(&mask), "--format", "float", "--quiet"]);
    let (map, mask) = (Map::read(&out), Map::read(&mask));
    assert!(mask.channel("Y").iter().all(|&m| m == 1.0));
    assert!(map.channel("G").iter().all(|v| (v - 0.75).abs() < 1e-3));
}

#[test]
fn mesh_without_light_map_uvs_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(p(dir.path(), "bare.obj"), "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 3 2\n").unwrap();
    let sp = scene(dir.path(), &format!("[[mesh]]\nfile = \"bare.obj\"\n{SKY}"));
    let err = fails(dir.path(), &sp, 1);
    assert!(err.contains("bare.obj") && err.contains("mesh 'bare' has no light-map UVs"), "{err}");
    assert!(err.contains("(use --unwrap to generate them)"), "{err}");

    // glTF with only TEXCOORD_0: the default light-map set is TEXCOORD_1
    let pos = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
    let uv0 = vec![[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]];
    std::fs::write(p(dir.path(), "tri.gltf"), gltf(&pos, &[0, 1, 2], std::slice::from_ref(&uv0))).unwrap();
    let sp = scene(dir.path(), &format!("[[mesh]]\nfile = \"tri.gltf\"\n{SKY}"));
    let err = fails(dir.path(), &sp, 1);
    assert!(err.contains("has no TEXCOORD_1") && err.contains("uv_set = 0"), "{err}");

    // choosing TEXCOORD_0 by name bakes it
    let sp = scene(
        dir.path(),
        &format!(
            "[settings]\nresolution = 4\nsamples = 16\n[[mesh]]\nfile = \"tri.gltf\"\nuv_set = \"TEXCOORD_0\"\n{SKY}"
        ),
    );
    let out = p(dir.path(), "out.exr");
    bake(&["lightmap", s(&sp), "-o", s(&out), "--format", "float", "--quiet"]);
    assert!((Map::read(&out).channel("B")[0] - 0.75).abs() < 1e-3);
}

#[test]
fn gltf_light_map_set_is_texcoord_1_by_default() {
    let dir = tempfile::tempdir().unwrap();
    // TEXCOORD_0 maps the triangle onto the top-left half, TEXCOORD_1 onto the bottom-right
    let pos = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0]];
    let uv0 = vec![[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]];
    let uv1 = vec![[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
    std::fs::write(p(dir.path(), "tri.gltf"), gltf(&pos, &[0, 1, 2], &[uv0, uv1])).unwrap();
    let sp =
        scene(dir.path(), &format!("[settings]\nresolution = 8\nsamples = 16\n[[mesh]]\nfile = \"tri.gltf\"\n{SKY}"));
    let (out, mask) = (p(dir.path(), "out.exr"), p(dir.path(), "mask.exr"));
    bake(&["lightmap", s(&sp), "-o", s(&out), "--mask", s(&mask), "--padding", "0", "--quiet"]);
    let m = Map::read(&mask);
    let y = m.channel("Y");
    // bottom-right corner texel (x + y > 7) covered, top-left (x + y < 7) empty
    assert_eq!(y[7 * 8 + 7], 1.0);
    assert_eq!(y[0], 0.0);
}

#[test]
fn unknown_scene_key_names_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "plane.obj"));
    let sp = scene(dir.path(), "[settings]\nsamples = 8\n\n[[mesh]]\nfile = \"plane.obj\"\nalbedoo = 0.5\n");
    let err = fails(dir.path(), &sp, 1);
    assert!(err.contains("scene.toml") && err.contains("line 6") && err.contains("albedoo"), "{err}");
    let sp = scene(
        dir.path(),
        "[[mesh]]\nfile = \"plane.obj\"\n[[light]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = 1\nradius = 2\n",
    );
    let err = fails(dir.path(), &sp, 1);
    assert!(err.contains("line 7") && err.contains("radius"), "{err}");
    let sp = scene(dir.path(), "[[mesh]]\nfile = \"plane.obj\"\n[[light]]\ntype = \"point\"\nirradiance = 1\n");
    let err = fails(dir.path(), &sp, 1);
    assert!(err.contains("line 4") && err.contains("light 0 (point): missing key 'position'"), "{err}");
}

#[test]
fn several_meshes_need_a_mesh_pattern() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "plane.obj"));
    let two = format!(
        "[settings]\nresolution = 4\nsamples = 4\n[[mesh]]\nname = \"a\"\nfile = \"plane.obj\"\n[[mesh]]\nname = \"b\"\nfile = \"plane.obj\"\ntransform = {{ translate = [0, 1, 0] }}\n{SKY}"
    );
    let sp = scene(dir.path(), &two);
    let err = fails(dir.path(), &sp, 2);
    assert!(err.contains("{mesh}"), "{err}");
    let pattern = p(dir.path(), "lm_{mesh}.exr");
    bake(&["lightmap", s(&sp), "-o", s(&pattern), "--quiet"]);
    assert!(p(dir.path(), "lm_a.exr").exists() && p(dir.path(), "lm_b.exr").exists());
}

#[test]
fn overlapping_light_map_uvs_are_reported_with_a_count() {
    let dir = tempfile::tempdir().unwrap();
    // two planes, one above the other, both mapped onto the whole map
    let mut obj = plane(1.0);
    let other = plane(1.0);
    let n = obj.v.len();
    obj.v.extend(other.v.iter().map(|v| [v[0], v[1] - 1.0, v[2]]));
    obj.vt.extend(other.vt.iter().copied());
    obj.f.extend(other.f.iter().map(|f| f.map(|i| i + n)));
    obj.write(&p(dir.path(), "plane.obj"));
    let sp =
        scene(dir.path(), &format!("[settings]\nresolution = 4\nsamples = 16\n[[mesh]]\nfile = \"plane.obj\"\n{SKY}"));
    let out = p(dir.path(), "out.exr");
    let r = texforge(&["lightmap", s(&sp), "-o", s(&out)]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(r.status.success(), "{err}");
    assert!(err.contains("mesh 'plane': 16 texels have overlapping light-map UVs"), "{err}");
    // --quiet silences it
    let r = texforge(&["lightmap", s(&sp), "-o", s(&out), "--quiet"]);
    assert!(r.stderr.is_empty());
}

/// Run texforge with a deadline: a hang is a failure, not a stuck test.
fn run_within(args: &[&str], secs: u64) -> std::process::Output {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_texforge"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed().as_secs() > secs {
            child.kill().unwrap();
            panic!("texforge {args:?} did not finish within {secs} s");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn gltf_node_cycles_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let pos = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
    let uv = vec![[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]];
    let text = gltf(&pos, &[0, 1, 2], &[uv.clone(), uv]);
    let one = "\"nodes\":[{\"mesh\":0}]";
    assert!(text.contains(one));
    for (file, nodes) in [
        ("self.gltf", "\"nodes\":[{\"mesh\":0,\"children\":[0]}]"),
        ("pair.gltf", "\"nodes\":[{\"mesh\":0,\"children\":[1]},{\"children\":[0]}]"),
    ] {
        std::fs::write(p(dir.path(), file), text.replace(one, nodes)).unwrap();
        let sp = scene(dir.path(), &format!("[[mesh]]\nfile = \"{file}\"\n{SKY}"));
        let out = p(dir.path(), "out.exr");
        let r = run_within(&["lightmap", s(&sp), "-o", s(&out)], 30);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(1), "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(file) && err.contains("cycle in the node hierarchy"), "{err}");
        assert!(!out.exists());
    }
}

/// The shared read options reach the sky: `--nonfinite`, `--color`, `--max-*`.
#[test]
fn lightmap_takes_the_shared_read_options() {
    use texforge::image::{Image, Texture};
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "floor.obj"));
    let settings = "[settings]\nresolution = 4\nsamples = 16\nbounces = 0\n";
    let out = p(dir.path(), "out.exr");

    // a 2:1 sky of 1.0 with one NaN texel in the bottom (unseen) half
    let sky = Image::from_fn(8, 4, 3, |x, y, _| if (x, y) == (3, 3) { f32::NAN } else { 1.0 });
    let exr = p(dir.path(), "sky.exr");
    texforge::io::write(&exr, &Texture::single(sky), texforge::io::Encoding::Exr { half: false }).unwrap();
    let sp =
        scene(dir.path(), &format!("{settings}[[mesh]]\nfile = \"floor.obj\"\n[sky]\nenvironment = \"sky.exr\"\n"));
    let err = fails(dir.path(), &sp, 1);
    assert!(err.contains("sky.exr") && err.contains("--nonfinite"), "{err}");
    bake(&["lightmap", s(&sp), "-o", s(&out), "--format", "float", "--nonfinite", "zero"]);
    // an upward floor sees only the upper half: L = 1 exactly
    assert!(Map::read(&out).channel("R").iter().all(|&v| (v - 1.0).abs() < 1e-5));
    let r = texforge(&["lightmap", s(&sp), "-o", s(&out), "--nonfinite", "zero", "--max-side", "4"]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("sky.exr"));

    // an 8-bit PNG sky of code 128: sRGB by default, 128 / 255 with --color linear
    let png = p(dir.path(), "sky.png");
    image::RgbImage::from_pixel(8, 4, image::Rgb([128, 128, 128])).save(&png).unwrap();
    let sp =
        scene(dir.path(), &format!("{settings}[[mesh]]\nfile = \"floor.obj\"\n[sky]\nenvironment = \"sky.png\"\n"));
    let srgb = ((128.0f64 / 255.0 + 0.055) / 1.055).powf(2.4);
    for (color, expect) in [("auto", srgb), ("linear", 128.0 / 255.0)] {
        bake(&["lightmap", s(&sp), "-o", s(&out), "--format", "float", "--color", color]);
        let v = Map::read(&out).channel("G")[5] as f64;
        assert!((v - expect).abs() < 1e-4, "--color {color}: {v} vs {expect}");
    }
}

#[test]
fn sky_of_unknown_shape_names_the_scene_key() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "floor.obj"));
    let png = p(dir.path(), "sky.png");
    image::RgbImage::from_pixel(6, 5, image::Rgb([128, 128, 128])).save(&png).unwrap();
    let sp = scene(dir.path(), "[[mesh]]\nfile = \"floor.obj\"\n[sky]\nenvironment = \"sky.png\"\n");
    let err = fails(dir.path(), &sp, 1);
    assert!(err.contains("sky.png") && err.contains("layout = ") && err.contains("[sky]"), "{err}");
    assert!(!err.contains("--from"), "{err}");
}

#[test]
fn padding_out_of_range_is_a_usage_error_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    // the scene does not exist: the parameter is checked first
    let sp = p(dir.path(), "missing.toml");
    let out = p(dir.path(), "out.exr");
    let r = texforge(&["lightmap", s(&sp), "-o", s(&out), "--padding", "16385", "--quiet"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("--padding must be at most 16384, got 16385"), "{err}");
    assert!(!err.contains("missing.toml"), "{err}");
}
