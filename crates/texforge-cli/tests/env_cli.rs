//! `texforge env` through the real binary: every layout's orientation
//! texel by texel on a labelled face pattern, exact round trips where no
//! resampling happens, irradiance JSON, and bad input (one line, exit 1, no
//! output file).

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

use texforge::image::{ColorSpace, Image, Semantic, Texture};
use texforge::io::{self, Encoding, ReadOptions};

const TOKENS: [&str; 6] = ["px", "nx", "py", "ny", "pz", "nz"];

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_texforge"))
}

fn write_png16(path: &Path, img: &Image) {
    let mut img = img.clone();
    img.color_space = ColorSpace::Linear;
    img.semantic = Semantic::Data; // a labelled pattern: plain codes, not sRGB colour
    io::write(path, &Texture::single(img), Encoding::Png { bits: 16 }).unwrap();
}

fn read_linear(path: &Path) -> Image {
    let opts = ReadOptions { assume: Some(ColorSpace::Linear), ..Default::default() };
    io::read(path, &opts).unwrap().texture.base().clone()
}

fn q16(v: f64) -> f32 {
    ((v.clamp(0.0, 1.0) * 65535.0).round() / 65535.0) as f32
}

/// The labelled pattern: R = s, G = (face + 1) / 8, B = t of the texel centre.
fn pattern(face: usize, n: u32) -> Image {
    Image::from_fn(n, n, 3, |x, y, c| match c {
        0 => q16((x as f64 + 0.5) / n as f64),
        1 => q16((face + 1) as f64 / 8.0),
        _ => q16((y as f64 + 0.5) / n as f64),
    })
}

fn write_faces(dir: &Path, n: u32) -> PathBuf {
    for (i, t) in TOKENS.iter().enumerate() {
        write_png16(&dir.join(format!("face_{t}.png")), &pattern(i, n));
    }
    dir.join("face_{face}.png")
}

fn env_ok(args: &[&str]) {
    let out = bin().arg("env").args(args).args(["--color", "linear", "--format", "16"]).output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

/// Runs a failing command: exit 1, exactly one line on stderr, returned.
fn env_fails(args: &[&str]) -> String {
    let out = bin().arg("env").args(args).args(["--color", "linear", "--format", "16"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    err
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Face cells of each net, written out from the README picture: (column, row, turned 180).
fn cells(net: &str) -> [(u32, u32, bool); 6] {
    match net {
        "hcross" => [(2, 1, false), (0, 1, false), (1, 0, false), (1, 2, false), (1, 1, false), (3, 1, false)],
        "vcross" => [(2, 1, false), (0, 1, false), (1, 0, false), (1, 2, false), (1, 1, false), (1, 3, true)],
        "hstrip" => [(0, 0, false), (1, 0, false), (2, 0, false), (3, 0, false), (4, 0, false), (5, 0, false)],
        _ => [(0, 0, false), (0, 1, false), (0, 2, false), (0, 3, false), (0, 4, false), (0, 5, false)],
    }
}

#[test]
fn every_net_places_and_orients_each_face_texel_by_texel_and_round_trips_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let n = 6;
    let faces = write_faces(dir.path(), n);
    for net in ["hcross", "vcross", "hstrip", "vstrip"] {
        let out = dir.path().join(format!("{net}.png"));
        env_ok(&[p(&faces), "-o", p(&out), "--to", net]);
        let img = read_linear(&out);
        let (cols, rows) = match net {
            "hcross" => (4, 3),
            "vcross" => (3, 4),
            "hstrip" => (6, 1),
            _ => (1, 6),
        };
        assert_eq!((img.width(), img.height()), (cols * n, rows * n), "{net}");
        let placed = cells(net);
        for row in 0..rows {
            for col in 0..cols {
                let face = placed.iter().position(|&(c, r, _)| (c, r) == (col, row));
                for y in 0..n {
                    for x in 0..n {
                        let got = img.texel(col * n + x, row * n + y);
                        match face {
                            None => assert_eq!(got, &[0.0, 0.0, 0.0], "{net} empty cell ({col}, {row})"),
                            Some(f) => {
                                let (sx, sy) = if placed[f].2 { (n - 1 - x, n - 1 - y) } else { (x, y) };
                                assert_eq!(got, pattern(f, n).texel(sx, sy), "{net} face {f} ({x}, {y})");
                            }
                        }
                    }
                }
            }
        }
        // net -> faces: the same texels back, detected from the shape
        let back = dir.path().join(format!("back_{net}_{{face}}.png"));
        env_ok(&[p(&out), "-o", p(&back), "--to", "faces"]);
        for (i, t) in TOKENS.iter().enumerate() {
            let f = read_linear(&dir.path().join(format!("back_{net}_{t}.png")));
            assert_eq!(
                f,
                {
                    let mut want = pattern(i, n);
                    want.color_space = ColorSpace::Linear;
                    want.semantic = Semantic::Data;
                    want
                },
                "{net} -> {t}"
            );
        }
        // net -> another net: exact as well
        let other = dir.path().join(format!("{net}_to_hcross.png"));
        env_ok(&[p(&out), "-o", p(&other), "--to", "hcross"]);
        assert_eq!(read_linear(&other), read_linear(&dir.path().join("hcross.png")), "{net} -> hcross");
    }
    // six separate files in order assemble too
    let list: Vec<String> = TOKENS.iter().map(|t| p(&dir.path().join(format!("face_{t}.png"))).to_string()).collect();
    let out = dir.path().join("from_list.png");
    let mut args: Vec<&str> = list.iter().map(String::as_str).collect();
    args.extend(["-o", p(&out), "--to", "hstrip"]);
    env_ok(&args);
    assert_eq!(read_linear(&out), read_linear(&dir.path().join("hstrip.png")));
}

/// Face and (s, t) of a direction, from the major-axis table of docs/conventions.md.
fn face_st(d: [f64; 3]) -> (usize, f64, f64) {
    let [rx, ry, rz] = d;
    let (ax, ay, az) = (rx.abs(), ry.abs(), rz.abs());
    let (f, sc, tc, ma) = if az >= ay && az >= ax {
        if rz >= 0.0 { (4, rx, -ry, az) } else { (5, -rx, -ry, az) }
    } else if ay >= ax {
        if ry >= 0.0 { (2, rx, rz, ay) } else { (3, rx, -rz, ay) }
    } else if rx >= 0.0 {
        (0, -rz, -ry, ax)
    } else {
        (1, rz, -ry, ax)
    };
    (f, (sc / ma + 1.0) / 2.0, (tc / ma + 1.0) / 2.0)
}

/// Checks every panorama texel well inside one face against the face label
/// and its (s, t); returns how many texels were checked.
fn check_panorama(img: &Image, n: u32, dir_of: impl Fn(f64, f64) -> Option<[f64; 3]>) -> usize {
    let (w, h) = (img.width(), img.height());
    let mut checked = 0;
    for y in 0..h {
        for x in 0..w {
            // the texel centre and its corners must all lie well inside one face
            let pts = [(0.5, 0.5), (0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)];
            let mut hits = vec![];
            for (dx, dy) in pts {
                match dir_of((x as f64 + dx) / w as f64, (y as f64 + dy) / h as f64) {
                    Some(d) => hits.push(face_st(d)),
                    None => break,
                }
            }
            let margin = 1.5 / n as f64;
            if hits.len() < pts.len()
                || hits.iter().any(|&(f, s, t)| f != hits[0].0 || s.min(t) < margin || s.max(t) > 1.0 - margin)
            {
                continue;
            }
            let (f, s, t) = hits[0];
            let got = img.texel(x, y);
            assert!(
                (got[1] - (f + 1) as f32 / 8.0).abs() < 1e-4,
                "texel ({x}, {y}): face {} expected {f}",
                got[1] * 8.0 - 1.0
            );
            assert!((got[0] as f64 - s).abs() < 0.25 / n as f64 + 0.02, "({x}, {y}) s {} vs {s}", got[0]);
            assert!((got[2] as f64 - t).abs() < 0.25 / n as f64 + 0.02, "({x}, {y}) t {} vs {t}", got[2]);
            checked += 1;
        }
    }
    checked
}

#[test]
fn panoramas_are_oriented_as_designed_texel_by_texel() {
    let dir = tempfile::tempdir().unwrap();
    let n = 8;
    let faces = write_faces(dir.path(), n);
    let latlong = |u: f64, v: f64| {
        let (phi, theta) = (2.0 * PI * (u - 0.5), PI * (0.5 - v));
        Some([theta.cos() * phi.sin(), theta.sin(), theta.cos() * phi.cos()])
    };
    let blinn_newell = |u: f64, v: f64| {
        let (phi, rho) = (2.0 * PI * u, PI * v);
        Some([rho.sin() * phi.cos(), rho.sin() * phi.sin(), -rho.cos()])
    };
    let sphere = |u: f64, v: f64| {
        let (x, y) = (2.0 * u - 1.0, 1.0 - 2.0 * v);
        let r2 = x * x + y * y;
        // the rim is degenerate (all of it looks along -Z): stay inside
        (r2 < 0.9).then(|| {
            let nz = (1.0 - r2).sqrt();
            [2.0 * nz * x, 2.0 * nz * y, 2.0 * nz * nz - 1.0]
        })
    };
    for (layout, size, expect_w) in [("latlong", 32u32, 64u32), ("blinn-newell", 32, 64), ("sphere", 64, 64)] {
        let out = dir.path().join(format!("{layout}.png"));
        env_ok(&[p(&faces), "-o", p(&out), "--to", layout, "--size", &size.to_string()]);
        let img = read_linear(&out);
        assert_eq!((img.width(), img.height()), (expect_w, size));
        let checked = match layout {
            "latlong" => check_panorama(&img, n, latlong),
            "blinn-newell" => check_panorama(&img, n, blinn_newell),
            _ => check_panorama(&img, n, sphere),
        };
        assert!(checked as u32 > img.width() * img.height() / 5, "{layout}: only {checked} texels checked");
    }
}

#[test]
fn latlong_input_is_read_as_designed() {
    // R = u, B = v of the texel centre; each cube texel must hold its direction's (u, v)
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (128u32, 64u32);
    let ll = Image::from_fn(w, h, 3, |x, y, c| match c {
        0 => q16((x as f64 + 0.5) / w as f64),
        1 => 0.5,
        _ => q16((y as f64 + 0.5) / h as f64),
    });
    let src = dir.path().join("ll.png");
    write_png16(&src, &ll);
    let out = dir.path().join("c_{face}.png");
    env_ok(&[p(&src), "-o", p(&out), "--to", "faces", "--size", "16"]);
    let mut checked = 0;
    for (i, t) in TOKENS.iter().enumerate() {
        let face = read_linear(&dir.path().join(format!("c_{t}.png")));
        assert_eq!((face.width(), face.height()), (16, 16));
        for y in 0..16 {
            for x in 0..16 {
                // direction of the texel centre from the table of docs/conventions.md
                let (a, b) = (2.0 * (x as f64 + 0.5) / 16.0 - 1.0, 2.0 * (y as f64 + 0.5) / 16.0 - 1.0);
                let d = match i {
                    0 => [1.0, -b, -a],
                    1 => [-1.0, -b, a],
                    2 => [a, 1.0, b],
                    3 => [a, -1.0, -b],
                    4 => [a, -b, 1.0],
                    _ => [-a, -b, -1.0],
                };
                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let u = d[0].atan2(d[2]) / (2.0 * PI) + 0.5;
                let v = 0.5 - (d[1] / len).asin() / PI;
                if !(0.1..0.9).contains(&u) || !(0.1..0.9).contains(&v) {
                    continue; // the seam and the poles average across
                }
                let got = face.texel(x, y);
                assert!((got[0] as f64 - u).abs() < 0.01, "{t} ({x}, {y}): u {} vs {u}", got[0]);
                assert!((got[2] as f64 - v).abs() < 0.01, "{t} ({x}, {y}): v {} vs {v}", got[2]);
                checked += 1;
            }
        }
    }
    assert!(checked > 500, "{checked}");
}

#[test]
fn two_by_one_latlong_and_one_texel_faces_work() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("tiny.png");
    write_png16(&src, &Image::from_vec(2, 1, 1, vec![q16(0.2), q16(0.6)]));
    let out = dir.path().join("tiny_cross.png");
    env_ok(&[p(&src), "-o", p(&out), "--to", "hcross"]);
    let img = read_linear(&out);
    assert_eq!((img.width(), img.height()), (4, 3)); // 1x1 faces: the density of a 2x1 lat-long
    let (px, nx) = (img.texel(2, 1)[0], img.texel(0, 1)[0]);
    assert!(px > 0.4 && nx < 0.4, "+X {px} -X {nx}");
    // and back: a 1x1-face cross to a lat-long, a 1x1-face cube mip chain of one level
    let back = dir.path().join("tiny_back.png");
    env_ok(&[p(&out), "-o", p(&back), "--to", "latlong", "--size", "4"]);
    assert_eq!(read_linear(&back).width(), 8);
    let mipped = dir.path().join("tiny_mips.png");
    env_ok(&[p(&out), "-o", p(&mipped), "--to", "hcross", "--mips"]);
    assert_eq!(read_linear(&mipped), img);
}

#[test]
fn irradiance_json_matches_the_closed_form() {
    // L = (1 + y) / 2: E(n) = (pi + 2 pi / 3 n_y) / 2
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (128u32, 64u32);
    let ll = Image::from_fn(w, h, 3, |_, y, _| {
        let theta = PI * (0.5 - (y as f64 + 0.5) / h as f64);
        ((1.0 + theta.sin()) / 2.0) as f32
    });
    let src = dir.path().join("sky.png");
    write_png16(&src, &ll);
    let json = dir.path().join("sh.json");
    let out = dir.path().join("sky_cross.png");
    env_ok(&[p(&src), "-o", p(&out), "--to", "vcross", "--irradiance", p(&json)]);
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let e: Vec<f64> = v["irradiance"].as_array().unwrap().iter().map(|c| c[0].as_f64().unwrap()).collect();
    assert_eq!(e.len(), 9);
    for n in [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.48, 0.6, -0.64]] {
        let [x, y, z] = n;
        let basis = [
            0.282095,
            0.488603 * y,
            0.488603 * z,
            0.488603 * x,
            1.092548 * x * y,
            1.092548 * y * z,
            0.315392 * (3.0 * z * z - 1.0),
            1.092548 * x * z,
            0.546274 * (x * x - y * y),
        ];
        let got: f64 = basis.iter().zip(&e).map(|(b, c)| b * c).sum();
        let want = (PI + 2.0 * PI / 3.0 * y) / 2.0;
        assert!((got - want).abs() < 3e-3, "{n:?}: {got} vs {want}");
    }
}

fn assert_no_output(dir: &Path, keep: &[&str]) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().to_string();
        assert!(keep.iter().any(|k| name.starts_with(k)), "unexpected output {name}");
    }
}

#[test]
fn bad_inputs_fail_with_one_line_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("out.png");

    // faces of different sizes
    for (i, t) in TOKENS.iter().enumerate() {
        write_png16(&d.join(format!("mixed_{t}.png")), &pattern(i, if i == 3 { 4 } else { 8 }));
    }
    let err = env_fails(&[p(&d.join("mixed_{face}.png")), "-o", p(&out), "--to", "hcross"]);
    assert!(err.contains("mixed_ny.png") && err.contains("same size"), "{err}");

    // non-square faces
    for t in TOKENS {
        write_png16(&d.join(format!("wide_{t}.png")), &Image::new(8, 4, 3));
    }
    let err = env_fails(&[p(&d.join("wide_{face}.png")), "-o", p(&out), "--to", "hcross"]);
    assert!(err.contains("wide_px.png") && err.contains("square"), "{err}");

    // a missing face
    for t in &TOKENS[..5] {
        write_png16(&d.join(format!("part_{t}.png")), &Image::new(4, 4, 3));
    }
    let err = env_fails(&[p(&d.join("part_{face}.png")), "-o", p(&out), "--to", "hcross"]);
    assert!(err.contains("part_nz.png"), "{err}");

    // a lat-long that is not 2:1: refused when named, undetectable when not
    let odd = d.join("odd.png");
    write_png16(&odd, &Image::new(30, 20, 3));
    let err = env_fails(&[p(&odd), "-o", p(&out), "--to", "hcross", "--from", "latlong"]);
    assert!(err.contains("odd.png") && err.contains("2:1") && err.contains("--force"), "{err}");
    let err = env_fails(&[p(&odd), "-o", p(&out), "--to", "hcross"]);
    assert!(err.contains("odd.png") && err.contains("--from"), "{err}");

    // a cross with content in a cell that holds no face
    let mut cross = Image::new(16, 12, 3);
    cross.texel_mut(1, 1)[0] = 0.5; // cell (0, 0) of a 4x3 cross is empty
    let bad_cross = d.join("bad_cross.png");
    write_png16(&bad_cross, &cross);
    let err = env_fails(&[p(&bad_cross), "-o", p(&out), "--to", "latlong"]);
    assert!(err.contains("bad_cross.png") && err.contains("column 0, row 0"), "{err}");

    // a file that is no image at all
    let junk = d.join("junk.png");
    std::fs::write(&junk, b"not a png").unwrap();
    env_fails(&[p(&junk), "-o", p(&out), "--to", "hcross"]);

    assert_no_output(d, &["mixed_", "wide_", "part_", "odd.png", "bad_cross.png", "junk.png"]);

    // --force accepts the odd lat-long
    env_ok(&[p(&odd), "-o", p(&out), "--to", "hcross", "--from", "latlong", "--force"]);
    assert_eq!(read_linear(&out).width(), 4 * 8);
}

#[test]
fn bad_arguments_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("ll.png");
    write_png16(&src, &Image::new(8, 4, 3));
    for args in [
        vec![p(&src), "-o", "x.png", "--to", "cube"],
        vec![p(&src), "-o", "x.png", "--to", "faces"],
        vec![p(&src), "-o", "x.png", "--to", "octahedral"],
        vec![p(&src), "-o", "x.png", "--to", "hcross", "--size", "0"],
    ] {
        let out = bin().arg("env").args(&args).current_dir(dir.path()).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
    assert_no_output(dir.path(), &["ll.png"]);
}
