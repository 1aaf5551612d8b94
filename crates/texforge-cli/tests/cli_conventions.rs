//! The command-line conventions every subcommand shares, through the real
//! binary: exit codes (2 for arguments, 1 for a failed job), argument checks
//! before any read, output limits, `wrote ...` lines and `--quiet`, output
//! sets that appear whole, `{level}` / `{face}` patterns and face naming
//! schemes, level / face / layer selection, and the normal map's notes.

use crate::common;

use std::path::Path;

use common::{arg, assert_fails, files_in, texforge};
use texforge::image::{Image, Texture, full_chain_len, level_size};
use texforge::io::{self, Encoding, ReadOptions};

/// An RGBA PNG of w x h with distinct texels.
fn rgba_png(dir: &Path, name: &str, w: u32, h: u32) -> String {
    let p = dir.join(name);
    image::RgbaImage::from_fn(w, h, |x, y| image::Rgba([(x * 7) as u8, (y * 11) as u8, (x ^ y) as u8, 255]))
        .save(&p)
        .unwrap();
    p.to_string_lossy().into_owned()
}

/// A float lat-long (2:1) of w x w/2, written as OpenEXR.
fn latlong_exr(dir: &Path, name: &str, w: u32) -> String {
    let p = dir.join(name);
    let img = Image::from_fn(w, w / 2, 3, |x, y, c| 0.1 + (x as f32 * 0.37 + y as f32 * 0.11 + c as f32).sin().abs());
    io::write(&p, &Texture::single(img), Encoding::Exr { half: false }).unwrap();
    p.to_string_lossy().into_owned()
}

fn read(p: &str) -> Texture {
    io::read(Path::new(p), &ReadOptions::default()).unwrap().texture
}

/// Same size, channels and samples (the metadata may differ between containers).
fn same(a: &Image, b: &Image) -> bool {
    (a.width(), a.height(), a.channels()) == (b.width(), b.height(), b.channels()) && a.data() == b.data()
}

fn ok(args: &[&str]) -> (String, String) {
    let (code, out, err) = texforge(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    (out, err)
}

// item 15: one rule for exit codes, one prefix

#[test]
fn exit_codes_follow_one_rule_with_one_prefix() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let png = rgba_png(d, "in.png", 16, 16);
    let corrupt = arg(d, "corrupt.png");
    std::fs::write(&corrupt, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    let out = |n: &str| arg(d, n);
    let no_dir = arg(d, "no/such/dir/x.exr");
    // (command, expected exit code): command-line mistakes 2, failed jobs 1
    let table: Vec<(Vec<String>, i32)> = vec![
        (vec!["mip".into(), png.clone(), "-o".into(), out("m.exr"), "--levels".into(), "3".into()], 2),
        (vec!["mip".into(), png.clone(), "-o".into(), out("m.png")], 2),
        (vec!["mip".into(), png.clone(), "-o".into(), out("m.ktx2"), "--kaiser-width".into(), "-1".into()], 2),
        (vec!["convert".into(), png.clone(), "-o".into(), out("x.bmp")], 2),
        (vec!["convert".into(), png.clone(), "-o".into(), out("x.jpg")], 2),
        (vec!["env".into(), png.clone(), "-o".into(), no_dir.clone(), "--to".into(), "latlong".into()], 2),
        (vec!["normal".into(), png.clone(), "-o".into(), out("n.png"), "--size".into(), "-2".into()], 2),
        (vec!["bogus".into()], 2),
        (vec!["mip".into(), png.clone()], 2),
        (vec!["convert".into(), corrupt.clone(), "-o".into(), out("c.png")], 1),
        (vec!["mip".into(), corrupt.clone(), "-o".into(), out("c.ktx2")], 1),
        (vec!["env".into(), corrupt.clone(), "-o".into(), out("c.exr"), "--to".into(), "latlong".into()], 1),
        (vec!["normal".into(), corrupt.clone(), "-o".into(), out("c.png")], 1),
        (vec!["info".into(), corrupt.clone()], 1),
        // an option the input's content cannot take: the job fails
        (vec!["mip".into(), arg(d, "gray.png"), "-o".into(), out("g.ktx2"), "--coverage".into(), "0.5".into()], 1),
    ];
    image::GrayImage::from_fn(8, 8, |x, _| image::Luma([x as u8 * 30])).save(d.join("gray.png")).unwrap();
    for (args, code) in &table {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (c, _, err) = texforge(&a);
        assert_eq!(c, *code, "{a:?}: {err}");
        assert!(err.starts_with("texforge: error: "), "{a:?}: {err}");
        assert!(!err.contains("panicked"), "{a:?}: {err}");
    }
    assert_eq!(files_in(d), ["corrupt.png", "gray.png", "in.png"]);
}

// item 13: refusals the command line shows come before the input is read

#[test]
fn argument_refusals_come_before_the_read() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // the input does not exist: a refusal that depends only on the
    // arguments must still be the error (exit 2), not the missing file (1)
    let absent = arg(d, "absent.exr");
    let out = |n: &str| arg(d, n);
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "env".into(),
                absent.clone(),
                "-o".into(),
                out("s.exr"),
                "--to".into(),
                "sphere".into(),
                "--mips".into(),
            ],
            "--mips",
        ),
        (
            vec![
                "env".into(),
                absent.clone(),
                "-o".into(),
                out("l.png"),
                "--to".into(),
                "latlong".into(),
                "--mips".into(),
                "--size".into(),
                "8".into(),
            ],
            "{level}",
        ),
        (
            vec![
                "env".into(),
                absent.clone(),
                "-o".into(),
                out("l.exr"),
                "--to".into(),
                "latlong".into(),
                "--format".into(),
                "12".into(),
            ],
            "12",
        ),
        (
            vec!["env".into(), absent.clone(), "-o".into(), out("l_{level}.exr"), "--to".into(), "latlong".into()],
            "--mips",
        ),
        (
            vec!["convert".into(), absent.clone(), "-o".into(), out("c.ktx2"), "--format".into(), "bogus".into()],
            "bogus",
        ),
        (
            vec!["convert".into(), absent.clone(), "-o".into(), out("c_{level}.png"), "--level".into(), "1".into()],
            "--level",
        ),
        (vec!["mip".into(), absent.clone(), "-o".into(), out("m.exr"), "--levels".into(), "3".into()], "full chains"),
        (
            vec![
                "normal".into(),
                absent.clone(),
                "-o".into(),
                out("h.exr"),
                "--to-height".into(),
                "--strength".into(),
                "0".into(),
            ],
            "--strength",
        ),
        (
            vec!["normal".into(), absent.clone(), "-o".into(), out("n.png"), "--texel-size".into(), "0".into()],
            "--texel-size",
        ),
    ];
    for (args, says) in &cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (c, _, err) = texforge(&a);
        assert_eq!(c, 2, "{a:?}: {err}");
        assert!(err.contains(says), "{a:?} should say {says}: {err}");
        assert!(!err.contains("absent.exr: No such file"), "{a:?} read the input first: {err}");
    }
    assert!(files_in(d).is_empty());
}

// item 10: output sizes checked against the input limits, before any work

#[test]
fn env_output_sizes_are_checked_first() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let absent = arg(d, "absent.exr");
    let o = arg(d, "o.ktx2");
    assert_fails(&["env", &absent, "-o", &o, "--to", "cube", "--size", "200000"], 2, "--size 200000", "--max-side");
    let o = arg(d, "o.exr");
    assert_fails(
        &["env", &absent, "-o", &o, "--to", "latlong", "--size", "4000000000"],
        2,
        "8000000000x4000000000",
        "--max-side",
    );
    assert_fails(
        &["env", &absent, "-o", &o, "--to", "latlong", "--size", "10000", "--max-pixels", "1000000"],
        2,
        "20000x10000",
        "--max-pixels",
    );
    // 3 channels known after the read: 128 x 64 x 3 x 4 bytes = 98304 > 50000,
    // though one channel (32768 bytes) would fit
    let sky = latlong_exr(d, "sky.exr", 16);
    let o = arg(d, "big.exr");
    assert_fails(
        &["env", &sky, "-o", &o, "--to", "latlong", "--size", "64", "--max-bytes", "50000"],
        2,
        "--size 64",
        "--max-bytes",
    );
    // the whole job, input side included, needs more than its output: refused once the size is known
    assert_fails(
        &["env", &sky, "-o", &o, "--to", "latlong", "--size", "64", "--max-bytes", "120000"],
        1,
        "the env job needs about",
        "--max-bytes",
    );
    ok(&["env", &sky, "-o", &o, "--to", "latlong", "--size", "64", "--max-bytes", "250000"]);
    assert_eq!(read(&o).base().width(), 128);
}

// items 14 and 18: {level} patterns in env and convert, --level/--face/--layer

#[test]
fn level_patterns_write_each_level() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sky = latlong_exr(d, "sky.exr", 32);
    // the pattern the mip-chain advice names works
    let (_, err) = ok(&["env", &sky, "-o", &arg(d, "e_{level}.exr"), "--to", "latlong", "--mips", "--size", "8"]);
    assert!(!err.contains("error"), "{err}");
    let chain = arg(d, "e.exr");
    ok(&["env", &sky, "-o", &chain, "--to", "latlong", "--mips", "--size", "8"]);
    let whole = read(&chain);
    assert_eq!(whole.levels.len() as u32, full_chain_len(16, 8));
    for (l, level) in whole.levels.as_slice().iter().enumerate() {
        let one = read(&arg(d, &format!("e_{l}.exr")));
        assert_eq!(one.levels.len(), 1);
        assert!(same(one.base(), &level[0]), "level {l}");
    }
    assert!(!Path::new(&arg(d, &format!("e_{}.exr", whole.levels.len()))).exists());

    // convert splits a KTX2 chain into PNGs that equal mip's own per-level PNGs
    let png = rgba_png(d, "card.png", 24, 20);
    ok(&["mip", &png, "-o", &arg(d, "m.ktx2")]);
    ok(&["mip", &png, "-o", &arg(d, "m_{level}.png")]);
    ok(&["convert", &arg(d, "m.ktx2"), "-o", &arg(d, "c_{level}.png")]);
    let n = full_chain_len(24, 20);
    for l in 0..n {
        let (a, b) = (
            std::fs::read(arg(d, &format!("m_{l}.png"))).unwrap(),
            std::fs::read(arg(d, &format!("c_{l}.png"))).unwrap(),
        );
        assert_eq!(a, b, "level {l}");
    }
    // one level picked, and the refusal's advice
    ok(&["convert", &arg(d, "m.ktx2"), "-o", &arg(d, "pick.png"), "--level", "2"]);
    let picked = read(&arg(d, "pick.png"));
    assert_eq!((picked.base().width(), picked.base().height()), (level_size(24, 2), level_size(20, 2)));
    assert_eq!(std::fs::read(arg(d, "pick.png")).unwrap(), std::fs::read(arg(d, "m_2.png")).unwrap());
    let (code, _, err) = texforge(&["convert", &arg(d, "m.ktx2"), "-o", &arg(d, "all.png")]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("--level N") && err.contains("{level}"), "{err}");
    assert_fails(&["convert", &arg(d, "m.ktx2"), "-o", &arg(d, "x.png"), "--level", "9"], 1, "m.ktx2", "0 to 4");
}

#[test]
fn convert_picks_faces_and_levels_of_a_cube_chain() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sky = latlong_exr(d, "sky.exr", 32);
    let cube = arg(d, "cube.ktx2");
    ok(&["env", &sky, "-o", &cube, "--to", "cube", "--mips", "--format", "rgba32f"]);
    let t = read(&cube);
    assert_eq!(t.faces, 6);
    // face -Z (index 5) at level 1, by any of its names
    for name in ["nz", "-z", "5", "negz", "back"] {
        let o = arg(d, &format!("f_{name}.exr"));
        ok(&["convert", &cube, "-o", &o, "--face", name, "--level", "1", "--format", "float"]);
        assert!(same(read(&o).base(), &t.levels.as_slice()[1][5]), "{name}");
    }
    // every face, each its whole chain
    ok(&["convert", &cube, "-o", &arg(d, "all_{face}.exr"), "--format", "float"]);
    for (i, n) in ["px", "nx", "py", "ny", "pz", "nz"].iter().enumerate() {
        let f = read(&arg(d, &format!("all_{n}.exr")));
        assert_eq!(f.levels.len(), t.levels.len());
        assert!(same(f.base(), &t.levels.as_slice()[0][i]), "{n}");
    }
    // info describes the part picked
    let (json, _) = ok(&["info", &cube, "--face", "back", "--level", "1", "--json"]);
    let r: serde_json::Value = serde_json::from_str(&json).unwrap();
    let img = &t.levels.as_slice()[1][5];
    assert_eq!((r["width"].as_u64(), r["faces"].as_u64()), (Some(level_size(8, 1) as u64), Some(1)));
    assert_eq!(r["levels"].as_array().unwrap().len(), 1);
    for (c, range) in img.channel_ranges().iter().enumerate() {
        let (lo, hi) = range.unwrap();
        assert_eq!(r["range"][c][0].as_f64().map(|v| v as f32), Some(lo));
        assert_eq!(r["range"][c][1].as_f64().map(|v| v as f32), Some(hi));
    }
    assert_fails(&["info", &cube, "--level", "4"], 1, "cube.ktx2", "0 to 3");
    // a cube into an EXR names both ways out
    let (code, _, err) = texforge(&["convert", &cube, "-o", &arg(d, "one.exr")]);
    assert_eq!(code, 1);
    assert!(err.contains("--face px") && err.contains("{face}"), "{err}");
    assert_fails(&["convert", &sky, "-o", &arg(d, "x.exr"), "--face", "px"], 1, "sky.exr", "not a cube map");
    assert_fails(&["convert", &sky, "-o", &arg(d, "x.exr"), "--layer", "1"], 1, "sky.exr", "1 layer(s)");
}

// item 16: face naming schemes on input and output, the sphere guess

#[test]
fn face_patterns_take_every_common_naming_scheme() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let sky = latlong_exr(d, "sky.exr", 32);
    let mut outputs = vec![];
    for (scheme, first) in [("px", "px"), ("posx", "posx"), ("right-left", "right")] {
        let faces = arg(d, &format!("{scheme}_{{face}}.exr"));
        ok(&["env", &sky, "-o", &faces, "--to", "faces", "--face-names", scheme, "--format", "float"]);
        assert!(Path::new(&arg(d, &format!("{scheme}_{first}.exr"))).exists());
        let back = arg(d, &format!("back_{scheme}.exr"));
        let (_, err) = ok(&["env", &faces, "-o", &back, "--to", "hcross", "--format", "float"]);
        assert!(err.contains(&format!("read as {first}")), "{scheme}: {err}");
        outputs.push(std::fs::read(&back).unwrap());
    }
    assert!(outputs.iter().all(|o| *o == outputs[0]), "the three schemes give different cubes");
    // right = +X ... back = -Z: the same files as px .. nz
    for (a, b) in ["px", "nx", "py", "ny", "pz", "nz"].iter().zip(["right", "left", "top", "bottom", "front", "back"]) {
        assert!(same(
            read(&arg(d, &format!("px_{a}.exr"))).base(),
            read(&arg(d, &format!("right-left_{b}.exr"))).base()
        ));
    }
    // a missing face names the scheme it was looking for
    std::fs::remove_file(arg(d, "posx_negy.exr")).unwrap();
    assert_fails(
        &["env", &arg(d, "posx_{face}.exr"), "-o", &arg(d, "x.exr"), "--to", "hcross"],
        1,
        "posx_negy.exr",
        "missing",
    );
}

#[test]
fn a_square_image_read_as_a_sphere_map_is_said() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let face = rgba_png(d, "face.png", 16, 16);
    let o = arg(d, "o.exr");
    let (_, err) = ok(&["env", &face, "-o", &o, "--to", "latlong"]);
    assert!(err.contains("warning") && err.contains("sphere") && err.contains("--from sphere"), "{err}");
    // the advice silences it
    let (_, err) = ok(&["env", &face, "-o", &o, "--to", "latlong", "--from", "sphere"]);
    assert!(err.is_empty(), "{err}");
    let (_, err) = ok(&["env", &face, "-o", &o, "--to", "latlong", "--quiet"]);
    assert!(err.is_empty(), "{err}");
}

// item 17: several output files appear together or not at all

#[test]
fn a_failed_set_leaves_no_partial_set() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let png = rgba_png(d, "in.png", 64, 64);
    std::fs::write(d.join("m_0.png"), b"old level 0").unwrap();
    // the last level's name is taken by a folder: its rename fails last
    let last = full_chain_len(64, 64) - 1;
    std::fs::create_dir(d.join(format!("m_{last}.png"))).unwrap();
    let (code, _, err) = texforge(&["mip", &png, "-o", &arg(d, "m_{level}.png")]);
    assert_eq!(code, 1, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let mut expect = vec!["in.png".to_string(), "m_0.png".into(), format!("m_{last}.png")];
    expect.sort();
    assert_eq!(files_in(d), expect);
    assert_eq!(std::fs::read(d.join("m_0.png")).unwrap(), b"old level 0");

    // the same for the six faces of env
    let sky = latlong_exr(d, "sky.exr", 16);
    std::fs::create_dir(d.join("f_nz.exr")).unwrap();
    let (code, _, err) = texforge(&["env", &sky, "-o", &arg(d, "f_{face}.exr"), "--to", "faces"]);
    assert_eq!(code, 1, "{err}");
    assert!(!d.join("f_px.exr").exists());
}

// item 19: one line per output, --quiet

#[test]
fn every_output_is_reported_once_and_quiet_silences() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let png = rgba_png(d, "in.png", 40, 24);
    let ktx = arg(d, "m.ktx2");
    let (out, err) = ok(&["mip", &png, "-o", &ktx]);
    let n = full_chain_len(40, 24);
    assert_eq!(out, format!("wrote {ktx} (KTX2 R8G8B8A8_SRGB, 40x24, {n} levels)\n"));
    assert!(err.is_empty(), "{err}");
    let (out, _) = ok(&["--quiet", "mip", &png, "-o", &ktx]);
    assert!(out.is_empty(), "{out}");
    let (out, _) = ok(&["mip", &png, "-o", &ktx, "-q"]);
    assert!(out.is_empty(), "{out}");

    let one = arg(d, "c.png");
    let (out, _) = ok(&["convert", &png, "-o", &one]);
    assert_eq!(out, format!("wrote {one} (PNG 8-bit RGBA, 40x24, 1 level)\n"));
    let exr = arg(d, "c.exr");
    let (out, _) = ok(&["convert", &png, "-o", &exr, "--format", "float"]);
    assert_eq!(out, format!("wrote {exr} (OpenEXR float RGBA, 40x24, 1 level)\n"));

    let sky = latlong_exr(d, "sky.exr", 32);
    let cube = arg(d, "cube.ktx2");
    let (out, _) = ok(&["env", &sky, "-o", &cube, "--to", "cube", "--mips", "--size", "8"]);
    // a 32-bit float source keeps 32-bit floats (README, KTX2 defaults)
    assert_eq!(out, format!("wrote {cube} (KTX2 R32G32B32A32_SFLOAT, 8x8, 4 levels, 6 faces)\n"));
    let (out, _) = ok(&["env", &sky, "-o", &arg(d, "f_{face}.png"), "--to", "faces", "--size", "4"]);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 6, "{out}");
    for (line, f) in lines.iter().zip(["px", "nx", "py", "ny", "pz", "nz"]) {
        assert_eq!(*line, format!("wrote {} (PNG 16-bit RGB, 4x4, 1 level)", arg(d, &format!("f_{f}.png"))));
    }

    let n_out = arg(d, "n.png");
    let (out, _) = ok(&["normal", &png, "-o", &n_out]);
    assert_eq!(out, format!("wrote {n_out} (PNG 8-bit RGB, 40x24, 1 level)\n"));
}

#[test]
fn lightmap_reports_its_outputs_and_keeps_its_quiet() {
    let dir = tempfile::tempdir().unwrap();
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/lightmap/scene.toml");
    let o = arg(dir.path(), "l.exr");
    let (code, out, err) = texforge(&["lightmap", scene, "-o", &o, "--quiet"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.is_empty() && err.is_empty(), "{out}{err}");
    let (code, out, err) = texforge(&["lightmap", scene, "-o", &o]);
    assert_eq!(code, 0, "{err}");
    let t = read(&o);
    let (w, h) = (t.base().width(), t.base().height());
    assert!(out.starts_with(&format!("wrote {o} (OpenEXR half ")), "{out}");
    assert!(out.ends_with(&format!(", {w}x{h}, 1 level)\n")), "{out}");
}

// item 20: the slope range, and a warning when wrap joins unlike borders

#[test]
fn normal_reports_slopes_and_warns_on_a_wrap_seam() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // an 8-bit ramp, one code per texel: slope 1/255, atan(1/255) = 0.22 degrees
    let ramp = d.join("ramp.png");
    image::GrayImage::from_fn(64, 16, |x, _| image::Luma([x as u8])).save(&ramp).unwrap();
    let ramp = ramp.to_string_lossy().into_owned();
    let degrees = (1.0f64 / 255.0).atan().to_degrees();
    let (_, err) = ok(&["normal", &ramp, "-o", &arg(d, "n.png"), "--address", "clamp"]);
    assert!(err.contains(&format!("slopes up to {degrees:.2} degrees")), "{err}");
    assert!(err.contains("--height-range"), "{err}");
    assert!(!err.contains("wrap"), "{err}");
    // by default (wrap) the ramp's 63-code jump from right to left is a seam
    let (_, err) = ok(&["normal", &ramp, "-o", &arg(d, "n.png")]);
    assert!(err.contains("warning") && err.contains("left and right") && err.contains("--address clamp"), "{err}");
    assert!(!err.contains("top and bottom"), "{err}");
    // 10x the range gives 10x the slope
    let (_, err) = ok(&["normal", &ramp, "-o", &arg(d, "n.png"), "--address", "clamp", "--height-range", "10"]);
    assert!(err.contains(&format!("slopes up to {:.2} degrees", (10.0f64 / 255.0).atan().to_degrees())), "{err}");

    // a tiling map: no warning
    let tile = d.join("tile.png");
    image::GrayImage::from_fn(64, 64, |x, y| {
        let (a, b) = (std::f64::consts::TAU * x as f64 / 64.0, std::f64::consts::TAU * y as f64 / 32.0);
        image::Luma([(127.5 + 100.0 * a.sin() * b.cos()).round() as u8])
    })
    .save(&tile)
    .unwrap();
    let (_, err) = ok(&["normal", &tile.to_string_lossy(), "-o", &arg(d, "t.png")]);
    assert!(!err.contains("warning"), "{err}");
    assert!(err.contains("slopes up to"), "{err}");
    let (_, err) = ok(&["normal", &tile.to_string_lossy(), "-o", &arg(d, "t.png"), "--quiet"]);
    assert!(err.is_empty(), "{err}");
}

/// Stdout a pipe whose reader is gone (`texforge info f | head` after head
/// has quit): the job still succeeds, with no panic, and its files are written.
#[test]
fn a_closed_stdout_ends_the_output_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let png = rgba_png(dir.path(), "in.png", 8, 8);
    let out = arg(dir.path(), "out.ktx2");
    for args in [vec!["info", png.as_str()], vec!["mip", png.as_str(), "-o", out.as_str()]] {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let r = std::process::Command::new(env!("CARGO_BIN_EXE_texforge"))
            .args(&args)
            .stdout(writer)
            .stderr(std::process::Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(r.status.success() && err.is_empty(), "{args:?}: {:?} {err}", r.status);
    }
    assert!(Path::new(&out).exists());
}
