//! `texforge normal` through the real binary: encodings, conventions, 16-bit
//! precision, --to-height, --mips, and bad input (one line, exit code, no output).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use texforge::image::{Image, Texture};
use texforge::io::{self, Encoding, ReadOptions};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_texforge"))
}

fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("run texforge")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A gray PNG of `bits` bits from code values.
fn gray_png(path: &Path, w: u32, h: u32, bits: u8, code: impl Fn(u32, u32) -> u16) {
    match bits {
        8 => image::GrayImage::from_fn(w, h, |x, y| image::Luma([code(x, y) as u8])).save(path).unwrap(),
        _ => image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(w, h, |x, y| image::Luma([code(x, y)]))
            .save(path)
            .unwrap(),
    }
}

fn read_raw8(path: &Path) -> (u32, u32, Vec<u8>, u8) {
    let img = image::open(path).unwrap();
    let c = img.color().channel_count();
    (img.width(), img.height(), img.into_bytes(), c)
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn flat_height_encodes_to_exactly_128_128_255_for_every_operator() {
    let dir = tmp();
    for (w, h) in [(1, 1), (5, 3)] {
        let input = dir.path().join(format!("flat{w}.png"));
        gray_png(&input, w, h, 8, |_, _| 77);
        for op in ["central", "sobel", "scharr", "prewitt", "sobel5", "multiscale"] {
            let out = dir.path().join(format!("n_{op}_{w}.png"));
            let o = run(&[
                "normal",
                s(&input),
                "-o",
                s(&out),
                "--operator",
                op,
                "--height-range",
                "50",
                "--address",
                "clamp",
            ]);
            assert!(o.status.success(), "{}", stderr(&o));
            let (_, _, bytes, c) = read_raw8(&out);
            assert_eq!(c, 3);
            assert!(bytes.chunks_exact(3).all(|p| p == [128, 128, 255]), "{op}: {:?}", &bytes[..3]);
        }
    }
}

#[test]
fn green_points_up_the_image_unless_y_down() {
    let dir = tmp();
    // heights rising down the image: the surface falls towards the top (+Y)
    let input = dir.path().join("ramp.png");
    gray_png(&input, 8, 8, 8, |_, y| (y * 20) as u16);
    let up = dir.path().join("up.png");
    let down = dir.path().join("down.png");
    let o = run(&["normal", s(&input), "-o", s(&up), "--address", "clamp", "--height-range", "12.75"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = run(&["normal", s(&input), "-o", s(&down), "--address", "clamp", "--height-range", "12.75", "--y-down"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (w, _, a, _) = read_raw8(&up);
    let (_, _, b, _) = read_raw8(&down);
    // interior texel (3, 3): slope 20/255 * 12.75 = 1 per texel -> 45 degrees
    let i = ((3 * w + 3) * 3) as usize;
    assert_eq!(&a[i..i + 3], &[128, 218, 218], "y up: green above 128");
    assert_eq!(&b[i..i + 3], &[128, 37, 218], "y down: green below 128");
}

/// Angle (degrees) of the stored rg16 normal at column x against the analytic
/// normal of h(x) = 0.5 + 0.4 sin(2 pi x / 256) under height range 40.
fn worst_error_rg16(out: &Path) -> f64 {
    let img = image::open(out).unwrap().into_luma_alpha16();
    let mut worst = 0.0f64;
    for (x, y, p) in img.enumerate_pixels() {
        if !(2..14).contains(&y) {
            continue;
        }
        let nx = p[0] as f64 / 65535.0 * 2.0 - 1.0;
        let ny = p[1] as f64 / 65535.0 * 2.0 - 1.0;
        let nz = (1.0 - nx * nx - ny * ny).max(0.0).sqrt();
        let slope = 40.0 * 0.4 * std::f64::consts::TAU / 256.0 * (std::f64::consts::TAU * x as f64 / 256.0).cos();
        let len = (slope * slope + 1.0).sqrt();
        let exact = [-slope / len, 0.0, 1.0 / len];
        let dot = (nx * exact[0] + ny * exact[1] + nz * exact[2]).clamp(-1.0, 1.0);
        worst = worst.max(dot.acos().to_degrees());
    }
    worst
}

#[test]
fn sixteen_bit_input_keeps_its_precision() {
    let dir = tmp();
    let h = |x: u32| 0.5 + 0.4 * (std::f64::consts::TAU * x as f64 / 256.0).sin();
    let in16 = dir.path().join("h16.png");
    let in8 = dir.path().join("h8.png");
    gray_png(&in16, 256, 16, 16, |x, _| (h(x) * 65535.0).round() as u16);
    gray_png(&in8, 256, 16, 8, |x, _| (h(x) * 255.0).round() as u16);
    let (o16, o8) = (dir.path().join("n16.png"), dir.path().join("n8.png"));
    for (i, o) in [(&in16, &o16), (&in8, &o8)] {
        let r =
            run(&["normal", s(i), "-o", s(o), "--operator", "central", "--height-range", "40", "--encoding", "rg16"]);
        assert!(r.status.success(), "{}", stderr(&r));
    }
    let (e16, e8) = (worst_error_rg16(&o16), worst_error_rg16(&o8));
    // 16-bit codes: a few thousandths of a degree; 8-bit codes give degree-sized steps
    // bound: 16-bit rounding 0.5 / 65535 x 40 = 3.1e-4 rad (0.018 deg), rg16 output 0.001, truncation 0.002
    assert!(e16 < 0.025, "16-bit input: {e16} deg");
    assert!(e8 > 1.0, "the 8-bit control should show steps: {e8} deg");
}

#[test]
fn to_height_round_trips_a_smooth_normal_map() {
    let dir = tmp();
    let (w, h) = (64u32, 48u32);
    let field = |x: u32, y: u32| {
        let (u, v) = (x as f64 / w as f64, y as f64 / h as f64);
        0.5 + 0.2 * (std::f64::consts::TAU * u).sin() * (std::f64::consts::TAU * v).cos()
    };
    let input = dir.path().join("h.png");
    gray_png(&input, w, h, 16, |x, y| (field(x, y) * 65535.0).round() as u16);
    let normals = dir.path().join("n.png");
    let back = dir.path().join("h2.png");
    let again = dir.path().join("n2.png");
    let common = ["--height-range", "20", "--operator", "central"];
    let mut a = vec!["normal", s(&input), "-o", s(&normals), "--encoding", "rg16"];
    a.extend(common);
    assert!(run(&a).status.success());
    let mut a = vec!["normal", "--to-height", s(&normals), "-o", s(&back)];
    a.extend(common);
    let o = run(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut a = vec!["normal", s(&back), "-o", s(&again), "--encoding", "rg16"];
    a.extend(common);
    assert!(run(&a).status.success());
    let n1 = image::open(&normals).unwrap().into_luma_alpha16();
    let n2 = image::open(&again).unwrap().into_luma_alpha16();
    let worst = n1.pixels().zip(n2.pixels()).map(|(p, q)| p[0].abs_diff(q[0]).max(p[1].abs_diff(q[1]))).max().unwrap();
    // within 0.002 in x and y (about 0.15 degrees) on slopes up to 30 degrees
    assert!(worst <= 66, "round trip differs by {worst} codes");
}

#[test]
fn mips_in_both_modes_through_ktx2() {
    let dir = tmp();
    let input = dir.path().join("h.png");
    gray_png(&input, 32, 16, 16, |x, y| (((x * 7 + y * 3) % 32) * 2000) as u16);
    for mode in ["average", "height"] {
        let out = dir.path().join(format!("m_{mode}.ktx2"));
        let o = run(&[
            "normal",
            s(&input),
            "-o",
            s(&out),
            "--mips",
            "--mip-mode",
            mode,
            "--toksvig",
            "--roughness",
            "0.2",
            "--encoding",
            "rgba16f",
        ]);
        assert!(o.status.success(), "{mode}: {}", stderr(&o));
        let loaded = io::read(&out, &ReadOptions::default()).unwrap();
        let levels: Vec<&Image> = loaded.texture.images().collect();
        assert_eq!(levels.len(), 6, "32x16 has 6 levels");
        for l in &levels {
            for px in l.data().chunks_exact(4) {
                let len = (px[0] * px[0] + px[1] * px[1] + px[2] * px[2]).sqrt();
                assert!((len - 1.0).abs() < 2e-3 && px[2] > 0.0, "{mode}: {px:?}");
                assert!((0.2..=1.0).contains(&(px[3] + 1e-3)), "roughness {}", px[3]);
            }
        }
    }
}

fn assert_refused(args: &[&str], code: i32, needle: &str, out: &Path) {
    let o = run(args);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {}", stderr(&o));
    let e = stderr(&o);
    // clap's own argument errors add a usage hint; ours are one line
    if !e.contains("For more information") {
        assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    }
    assert!(e.contains(needle), "{args:?}: '{e}' lacks '{needle}'");
    assert!(!out.exists(), "no output on failure");
}

#[test]
fn bad_input_is_refused_with_one_line_and_no_output() {
    let dir = tmp();
    let good = dir.path().join("good.png");
    gray_png(&good, 4, 4, 8, |x, _| x as u16 * 10);
    let out = dir.path().join("out.png");
    let (g, o) = (s(&good), s(&out));
    let missing = dir.path().join("missing.png");
    assert_refused(&["normal", s(&missing), "-o", o], 1, "missing.png", &out);
    let corrupt = dir.path().join("corrupt.png");
    std::fs::write(&corrupt, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    assert_refused(&["normal", s(&corrupt), "-o", o], 1, "corrupt.png", &out);
    assert_refused(&["normal", g, "-o", o, "--height-range", "0"], 2, "--height-range", &out);
    assert_refused(&["normal", g, "-o", o, "--height-range", "nan"], 2, "--height-range", &out);
    assert_refused(&["normal", g, "-o", o, "--size", "-3"], 2, "--size", &out);
    assert_refused(&["normal", g, "-o", o, "--texel-size", "inf"], 2, "--texel-size", &out);
    assert_refused(&["normal", g, "-o", o, "--strength", "1e40", "--height-range", "1e10"], 2, "1e30", &out);
    assert_refused(&["normal", g, "-o", o, "--channel", "a"], 1, "no alpha", &out);
    assert_refused(&["normal", g, "-o", o, "--encoding", "rgba16f"], 2, "PNG holds unorm", &out);
    assert_refused(&["normal", g, "-o", o, "--mips"], 2, ".ktx2 or .exr", &out);
    assert_refused(&["normal", g, "-o", o, "--operator", "laplace"], 2, "laplace", &out);
    let exr_out = dir.path().join("out.exr");
    assert_refused(&["normal", g, "-o", s(&exr_out), "--encoding", "rg8"], 2, "float encodings", &exr_out);
    let txt = dir.path().join("out.txt");
    assert_refused(&["normal", g, "-o", s(&txt)], 2, "unknown extension", &txt);
}

#[test]
fn non_finite_float_heights_are_refused() {
    let dir = tmp();
    let input: PathBuf = dir.path().join("nan.exr");
    let mut img = Image::from_fn(6, 5, 1, |x, _, _| x as f32 * 0.1);
    img.texel_mut(4, 2)[0] = f32::NAN;
    img.texel_mut(1, 3)[0] = f32::INFINITY;
    io::write(&input, &Texture::single(img), Encoding::Exr { half: false }).unwrap();
    let out = dir.path().join("n.png");
    assert_refused(&["normal", s(&input), "-o", s(&out)], 1, "non-finite", &out);
    // repaired on request, a float height map works
    let o = run(&["normal", s(&input), "-o", s(&out), "--nonfinite", "zero"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn float_exr_heights_give_float_normals() {
    let dir = tmp();
    let input = dir.path().join("h.exr");
    // a float plane of slope exactly 1 per texel: 45 degrees everywhere inside
    io::write(&input, &Texture::single(Image::from_fn(9, 7, 1, |x, _, _| x as f32)), Encoding::Exr { half: false })
        .unwrap();
    let out = dir.path().join("n.exr");
    let o = run(&["normal", s(&input), "-o", s(&out), "--address", "clamp", "--encoding", "rgba32f"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let loaded = io::read(&out, &ReadOptions::default()).unwrap();
    let n = loaded.texture.base();
    let t = n.texel(4, 3);
    assert_eq!(t[0], -t[2]);
    assert_eq!(t[1], 0.0);
    assert!((t[2] - std::f32::consts::FRAC_1_SQRT_2).abs() <= f32::EPSILON);
}

#[test]
fn bench_normal_quick_runs_every_operator() {
    let o = run(&["bench", "--quick", "normal"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let md = String::from_utf8_lossy(&o.stdout);
    for title in ["Height -> normal map: speed", "angular error against analytic normals", "Resolution independence"] {
        assert!(md.contains(title), "missing table '{title}'");
    }
    for op in ["central", "sobel", "scharr", "prewitt", "sobel5", "multiscale"] {
        assert!(md.contains(&format!("| {op} |")), "missing {op}");
    }
}

#[test]
fn the_8_bit_outputs_are_the_f32_paths_bytes() {
    use texforge::io::PixelFormat;
    use texforge::normal::{self, HeightChannel, MipMode, NormalEncoding, NormalParams, Operator};
    let dir = tmp();
    let input = dir.path().join("h.png");
    // 67 x 45: bands of rows that do not divide the height, texel noise over a slope
    gray_png(&input, 67, 45, 16, |x, y| ((x * 900 + y * 700 + (x * 7919 + y * 104_729) % 5000) % 65536) as u16);
    let cases: [(&str, NormalEncoding, &[&str]); 6] = [
        ("ktx2", NormalEncoding::Rgba8, &[]),
        ("ktx2", NormalEncoding::Rgb8, &["--encoding", "rgb8", "--operator", "sobel5"]),
        ("ktx2", NormalEncoding::Rg8, &["--encoding", "rg8", "--address", "clamp"]),
        ("png", NormalEncoding::Rgb8, &["--operator", "multiscale"]),
        ("png", NormalEncoding::Rg8, &["--encoding", "rg8", "--address", "mirror"]),
        ("ktx2", NormalEncoding::Rgba8, &["--mips"]),
    ];
    for (k, (ext, encoding, extra)) in cases.iter().enumerate() {
        let out = dir.path().join(format!("n{k}.{ext}"));
        let mut args = vec!["normal", s(&input), "-o", s(&out), "-q"];
        args.extend_from_slice(extra);
        let o = run(&args);
        assert!(o.status.success(), "{extra:?}: {}", stderr(&o));

        // the f32 path, written apart from the CLI: normals, their f32 encoding, the writer's quantization
        let opts = ReadOptions { assume: Some(texforge::image::ColorSpace::Linear), ..ReadOptions::default() };
        let loaded = io::read(&input, &opts).unwrap();
        let height = normal::height_channel(loaded.texture.base(), HeightChannel::Luma).unwrap();
        let has = |flag: &str| extra.iter().position(|a| *a == flag).map(|i| extra[i + 1]);
        let operator = match has("--operator") {
            Some("sobel5") => Operator::Sobel5,
            Some("multiscale") => Operator::Multiscale,
            _ => Operator::Sobel,
        };
        let address = match has("--address") {
            Some("clamp") => texforge::filter::Address::Clamp,
            Some("mirror") => texforge::filter::Address::Mirror,
            _ => texforge::filter::Address::Wrap,
        };
        let params = NormalParams { address, ..NormalParams::new(operator) };
        let texture = if extra.contains(&"--mips") {
            let levels = normal::normal_mips(&height, &params, MipMode::Average, None).unwrap();
            Texture::mip(levels.iter().map(|l| normal::encode(&l.normals, *encoding)).collect())
        } else {
            Texture::single(normal::encode(&normal::normals(&height, &params), *encoding))
        };
        let encoding = match (*ext, encoding) {
            ("png", _) => Encoding::Png { bits: 8 },
            (_, NormalEncoding::Rgb8) => Encoding::Ktx2(PixelFormat::R8G8B8_UNORM),
            (_, NormalEncoding::Rg8) => Encoding::Ktx2(PixelFormat::R8G8_UNORM),
            _ => Encoding::Ktx2(PixelFormat::R8G8B8A8_UNORM),
        };
        let reference = dir.path().join(format!("r{k}.{ext}"));
        io::write(&reference, &texture, encoding).unwrap();
        assert!(std::fs::read(&out).unwrap() == std::fs::read(&reference).unwrap(), "{ext} {extra:?}: bytes differ");
    }
}
