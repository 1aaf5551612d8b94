//! `texforge mip` through the real binary: every output kind read back and
//! compared with the library's chain, and the bad inputs.

use crate::common;

use std::path::Path;

use common::{assert_fails, files_in, texforge};
use texforge::filter::{Address, Kernel};
use texforge::image::{ColorSpace, Image, Levels, Semantic, Texture, srgb};
use texforge::io::{self, Encoding, ReadOptions};
use texforge::mip::{self, MipOptions};

fn write_png(path: &Path, img: &Image, bits: u8) {
    io::write(path, &Texture::single(img.clone()), Encoding::Png { bits }).unwrap();
}

fn rgba_srgb(w: u32, h: u32) -> Image {
    let mut img = Image::from_fn(w, h, 4, |x, y, c| match c {
        0 => ((x * 37 + y * 11) % 256) as f32 / 255.0,
        1 => ((x * y) % 256) as f32 / 255.0,
        2 => 0.5 + 0.4 * (x as f32 * 0.3).sin(),
        _ => {
            if (x + y) % 5 == 0 {
                0.0
            } else {
                ((x * 13 + y * 7) % 256) as f32 / 255.0
            }
        }
    });
    img.color_space = ColorSpace::Srgb;
    img
}

fn read(path: &Path) -> Texture {
    io::read(path, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}")).texture
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn checkerboard_gives_188_at_level_1() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("checker.png");
    let mut img = Image::from_fn(16, 16, 1, |x, y, _| ((x + y) % 2) as f32);
    img.color_space = ColorSpace::Srgb;
    write_png(&input, &img, 8);
    let out = dir.path().join("c_{level}.png");
    let (code, _, err) = texforge(&["mip", p(&input), "-o", p(&out), "--filter", "box"]);
    assert_eq!(code, 0, "{err}");
    for l in 1..5 {
        let t = read(&dir.path().join(format!("c_{l}.png")));
        assert_eq!(t.base().width(), 16 >> l);
        assert!(t.base().data().iter().all(|&v| srgb::encode_u8(v) == 188), "level {l}");
    }
}

#[test]
fn ktx2_holds_the_library_chain() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    let img = rgba_srgb(37, 20);
    write_png(&input, &img, 8);
    let decoded = read(&input).base().clone();
    let out = dir.path().join("out.ktx2");
    let (code, _, err) = texforge(&["mip", p(&input), "-o", p(&out)]);
    assert_eq!(code, 0, "{err}");
    let t = read(&out);
    let Levels::Mip(levels) = &t.levels else { panic!("mip levels, got {:?}", t.levels.len()) };
    let chain = mip::build_mip_chain(&decoded, &MipOptions::default()).unwrap();
    assert_eq!(levels.len(), chain.len());
    for (l, (got, want)) in levels.iter().zip(&chain).enumerate() {
        let got = &got[0];
        assert_eq!((got.width(), got.height()), (want.width(), want.height()));
        // KTX2 RGBA8 sRGB: the same codes as encoding the library's level
        for (i, (&a, &b)) in got.data().iter().zip(want.data()).enumerate() {
            let (ca, cb) = if i % 4 == 3 {
                (srgb::unorm_u8(a), srgb::unorm_u8(b))
            } else {
                (srgb::encode_u8(a), srgb::encode_u8(b))
            };
            assert_eq!(ca, cb, "level {l} value {i}");
        }
    }
}

#[test]
fn exr_mipmap_and_ripmap_stay_float() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("hdr.exr");
    // HDR: a spike far above 1 and smooth values, stored as float
    let mut img = Image::from_fn(24, 10, 3, |x, y, c| 0.01 * (x + y + c as u32) as f32);
    img.texel_mut(5, 5).copy_from_slice(&[60000.0, 2.0, 1e-3]);
    io::write(&input, &Texture::single(img.clone()), Encoding::Exr { half: false }).unwrap();
    let mip_out = dir.path().join("m.exr");
    let (code, _, err) = texforge(&["mip", p(&input), "-o", p(&mip_out), "--format", "float", "--filter", "box"]);
    assert_eq!(code, 0, "{err}");
    let t = read(&mip_out);
    let Levels::Mip(levels) = &t.levels else { panic!("MIPMAP") };
    let o = MipOptions { kernel: Kernel::Box, ..Default::default() };
    let chain = mip::build_mip_chain(&img, &o).unwrap();
    assert_eq!(levels.len(), 5);
    for (got, want) in levels.iter().zip(&chain) {
        assert_eq!(got[0].data(), want.data(), "float EXR holds the f32 levels exactly");
    }
    assert!(levels[1][0].data().iter().any(|&v| v > 1000.0), "HDR values stay above 1");

    let rip_out = dir.path().join("r.exr");
    let (code, _, err) =
        texforge(&["mip", p(&input), "-o", p(&rip_out), "--rip", "--format", "float", "--filter", "box"]);
    assert_eq!(code, 0, "{err}");
    let t = read(&rip_out);
    let Levels::Rip { x_count, y_count, levels } = &t.levels else { panic!("RIPMAP") };
    assert_eq!((*x_count, *y_count), (5, 4));
    let Levels::Rip { levels: want, .. } = mip::build_rip_levels(&img, &o).unwrap() else { panic!() };
    for (got, want) in levels.iter().zip(&want) {
        assert_eq!(got[0].data(), want.data());
    }
}

#[test]
fn rip_pattern_writes_every_level() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    write_png(&input, &rgba_srgb(9, 5), 8);
    let out = dir.path().join("r_{x}_{y}.png");
    let (code, _, err) = texforge(&["mip", p(&input), "-o", p(&out), "--rip"]);
    assert_eq!(code, 0, "{err}");
    for j in 0..3u32 {
        for i in 0..4u32 {
            let t = read(&dir.path().join(format!("r_{i}_{j}.png")));
            assert_eq!((t.base().width(), t.base().height()), ((9 >> i).max(1), (5 >> j).max(1)));
        }
    }
    assert_eq!(files_in(dir.path()).len(), 1 + 12);
}

#[test]
fn output_is_byte_identical_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    write_png(&input, &rgba_srgb(130, 67), 8);
    let mut bytes = vec![];
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("t{threads}.ktx2"));
        let (code, _, err) = texforge(&["--threads", threads, "mip", p(&input), "-o", p(&out), "--address", "wrap"]);
        assert_eq!(code, 0, "{err}");
        bytes.push(std::fs::read(&out).unwrap());
    }
    assert!(bytes[0] == bytes[1]);
}

#[test]
fn options_reach_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.png");
    let img = rgba_srgb(20, 12);
    write_png(&input, &img, 16);
    let decoded = read(&input).base().clone();
    let out = dir.path().join("o_{level}.png");
    let args = [
        "mip",
        p(&input),
        "-o",
        p(&out),
        "--filter",
        "kaiser",
        "--kaiser-width",
        "2",
        "--kaiser-alpha",
        "6",
        "--kaiser-stretch",
        "0.9",
        "--from",
        "base",
        "--address-u",
        "wrap",
        "--address-v",
        "clamp",
        "--levels",
        "3",
        "--format",
        "16",
        "--coverage",
        "0.4",
    ];
    let (code, _, err) = texforge(&args);
    assert_eq!(code, 0, "{err}");
    let o = MipOptions {
        kernel: Kernel::Kaiser { width: 2.0, alpha: 6.0, stretch: 0.9 },
        from: mip::Source::Base,
        address_u: Address::Wrap,
        address_v: Address::Clamp,
        max_levels: Some(3),
        coverage: Some(0.4),
        ..Default::default()
    };
    let chain = mip::build_mip_chain(&decoded, &o).unwrap();
    assert_eq!(chain.len(), 3);
    assert!(!dir.path().join("o_3.png").exists());
    for (l, want) in chain.iter().enumerate() {
        let got = read(&dir.path().join(format!("o_{l}.png")));
        for (i, (&a, &b)) in got.base().data().iter().zip(want.data()).enumerate() {
            let (ca, cb) = if i % 4 == 3 {
                (srgb::unorm_u16(a), srgb::unorm_u16(b))
            } else {
                (srgb::encode_u16(a), srgb::encode_u16(b))
            };
            assert_eq!(ca, cb, "level {l} value {i}");
        }
    }
}

#[test]
fn normal_maps_stay_unit_and_toksvig_adds_roughness() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("n.png");
    let img = Image::from_fn(32, 32, 3, |x, y, c| {
        let (a, b) = ((x as f32 * 0.7).sin() * 0.6, (y as f32 * 0.4).cos() * 0.6);
        let z = (1.0 - a * a - b * b).sqrt();
        [a, b, z][c] * 0.5 + 0.5
    });
    let mut img = img;
    img.semantic = Semantic::NormalMap; // data: 16-bit unorm codes, not sRGB colour
    write_png(&input, &img, 16);
    let out = dir.path().join("n_{level}.exr");
    let (code, _, err) = texforge(&[
        "mip",
        p(&input),
        "-o",
        p(&out),
        "--normal-map",
        "--toksvig",
        "--roughness",
        "0.2",
        "--format",
        "float",
    ]);
    assert_eq!(code, 0, "{err}");
    for l in 0..6 {
        let t = read(&dir.path().join(format!("n_{l}.exr")));
        let b = t.base();
        assert_eq!(b.channels(), 4);
        for px in b.data().chunks_exact(4) {
            let n: Vec<f64> = px[..3].iter().map(|&v| v as f64 * 2.0 - 1.0).collect();
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-5, "level {l}: |n| = {len}");
            assert!(px[3] >= 0.2 - 1e-4 && px[3] <= 1.0, "roughness {}", px[3]);
        }
        if l >= 2 {
            assert!(b.data().chunks_exact(4).any(|px| px[3] > 0.21), "level {l}: spread normals raise roughness");
        }
    }
}

#[test]
fn bad_inputs_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let rgb = dir.path().join("rgb.png");
    let gray = dir.path().join("gray.png");
    let mut img = Image::from_fn(8, 8, 3, |x, _, _| x as f32 / 8.0);
    img.color_space = ColorSpace::Srgb;
    write_png(&rgb, &img, 8);
    write_png(&gray, &img.to_channels(1), 8);
    let d = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let before = files_in(dir.path());

    // rips into KTX2: the message names the formats that can hold them
    assert_fails(&["mip", p(&rgb), "-o", &d("x.ktx2"), "--rip"], 2, "x.ktx2", "KTX2 has no rip levels");
    let (_, _, err) = texforge(&["mip", p(&rgb), "-o", &d("x.ktx2"), "--rip"]);
    assert!(err.contains("OpenEXR") && err.contains("{x}") && err.contains("{y}"), "{err}");
    assert_fails(&["mip", p(&rgb), "-o", &d("c.ktx2"), "--coverage", "0.5"], 1, "rgb.png", "coverage needs an alpha");
    assert_fails(&["mip", p(&gray), "-o", &d("n.ktx2"), "--normal-map"], 1, "gray.png", "a normal map needs 2");
    for bad in [["--kaiser-width", "0"], ["--kaiser-width", "-2"], ["--kaiser-alpha", "-1"], ["--kaiser-stretch", "0"]]
    {
        assert_fails(&["mip", p(&rgb), "-o", &d("k.ktx2"), bad[0], bad[1]], 2, "rgb.png", bad[0]);
    }
    assert_fails(
        &["mip", p(&rgb), "-o", &d("k.ktx2"), "--filter", "box", "--kaiser-width", "2"],
        2,
        "rgb.png",
        "--filter kaiser",
    );
    assert_fails(&["mip", p(&rgb), "-o", &d("p.png")], 2, "p.png", "{level}");
    assert_fails(&["mip", p(&rgb), "-o", &d("p_{level}.png"), "--rip"], 2, "p_{level}.png", "{x} and {y}");
    assert_fails(&["mip", p(&rgb), "-o", &d("p_{x}_{y}.png")], 2, "p_{x}_{y}.png", "{level}");
    assert_fails(&["mip", p(&rgb), "-o", &d("l.ktx2"), "--levels", "0"], 2, "rgb.png", "--levels");
    assert_fails(&["mip", p(&rgb), "-o", &d("t.ktx2"), "--toksvig"], 2, "rgb.png", "--toksvig needs --normal-map");
    assert_fails(&["mip", &d("missing.png"), "-o", &d("m.ktx2")], 1, "missing.png", "");
    assert_eq!(files_in(dir.path()), before, "no output left behind");
}

// --border-color reaches the library: the EXR chain equals the library's with
// that colour (every float bit), and differs from the transparent-black one
// (the border enters where the kernel reaches past the edge). A bad colour is
// refused as a bad argument.
#[test]
fn border_colour_reaches_the_library() {
    use texforge::filter::Border;
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.exr");
    let img = Image::from_fn(21, 10, 3, |x, y, c| ((x * 3 + y * 5 + c as u32) % 7) as f32 / 7.0);
    io::write(&input, &Texture::single(img.clone()), Encoding::Exr { half: false }).unwrap();
    let out = dir.path().join("o.exr");
    let args = ["mip", p(&input), "-o", p(&out), "--address", "border", "--border-color", "0.25,1,0.5,1"];
    let (code, _, err) = texforge(&args);
    assert_eq!(code, 0, "{err}");
    let with = |b: Border| {
        let o =
            MipOptions { address_u: Address::Border(b), address_v: Address::Border(b), ..MipOptions::for_image(&img) };
        mip::build_mip_chain(&img, &o).unwrap()
    };
    let want = with(Border::Rgba([0.25, 1.0, 0.5, 1.0]));
    let got = read(&out);
    let Levels::Mip(levels) = &got.levels else { panic!("a mip chain") };
    assert_eq!(levels.len(), want.len());
    for (l, (g, w)) in levels.iter().zip(&want).enumerate() {
        assert_eq!(g[0].data(), w.data(), "level {l}");
    }
    assert_ne!(want[1].data(), with(Border::TransparentBlack)[1].data());
    // clap's own message (with its "try --help" line): exit 2, the flag and the reason named
    let (code, _, err) = texforge(&["mip", p(&input), "-o", p(&out), "--border-color", "1,2,3"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--border-color") && err.contains("four finite numbers"), "{err}");
}

/// The 8-bit path (an 8-bit sRGB PNG into an 8-bit sRGB KTX2, codes in and
/// out) writes the same bytes as the f32 path computed here through the
/// library: decode to f32, `build_mip_chain`, encode; for gray, gray + alpha,
/// RGB and RGBA inputs, an odd size, default and stated texel formats, and
/// options that change the chain.
#[test]
fn the_8_bit_path_writes_the_f32_paths_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let base = rgba_srgb(37, 22);
    let cases: [(usize, &[&str]); 6] = [
        (4, &[]),
        (3, &[]),
        (2, &["--filter", "box"]),
        (1, &["--address", "wrap"]),
        (4, &["--format", "rgb8-srgb", "--from", "base"]),
        (3, &["--filter", "lanczos3", "--levels", "3"]),
    ];
    for (k, (channels, extra)) in cases.iter().enumerate() {
        let mut img = base.to_channels(*channels);
        img.color_space = ColorSpace::Srgb;
        let input = dir.path().join(format!("in{k}.png"));
        write_png(&input, &img, 8);
        let out = dir.path().join(format!("out{k}.ktx2"));
        let mut args = vec!["mip", p(&input), "-o", p(&out), "-q"];
        args.extend_from_slice(extra);
        let (code, _, err) = texforge(&args);
        assert_eq!(code, 0, "{err}");

        // the f32 path, written apart from the CLI
        let loaded = io::read(&input, &ReadOptions::default()).unwrap();
        let has = |flag: &str| extra.iter().position(|a| *a == flag).map(|i| extra[i + 1]);
        let opts = MipOptions {
            kernel: match has("--filter") {
                Some("box") => Kernel::Box,
                Some("lanczos3") => Kernel::Lanczos3,
                _ => texforge::filter::KAISER_DEFAULT,
            },
            from: if has("--from") == Some("base") { mip::Source::Base } else { mip::Source::Previous },
            address_u: if has("--address") == Some("wrap") { Address::Wrap } else { Address::Mirror },
            address_v: if has("--address") == Some("wrap") { Address::Wrap } else { Address::Mirror },
            max_levels: has("--levels").map(|n| n.parse().unwrap()),
            ..MipOptions::default()
        };
        let chain = mip::build_mip_chain(loaded.texture.base(), &opts).unwrap();
        let encoding = match has("--format") {
            Some(f) => Encoding::parse(f, io::FileFormat::Ktx2).unwrap(),
            None => Encoding::default_for(io::FileFormat::Ktx2, &chain[0], &loaded.source).unwrap(),
        };
        let texture = Texture { faces: 1, layers: 1, is_array: false, levels: Levels::Mip(chain).map(|i| vec![i]) };
        let want = io::encode(&texture, encoding).unwrap();
        let got = std::fs::read(&out).unwrap();
        assert!(got == want, "case {k} ({channels} channels, {extra:?}): {} bytes vs {}", got.len(), want.len());
    }
}

/// A truncated 8-bit PNG fails by name on the 8-bit path, leaving no output.
#[test]
fn a_truncated_8_bit_png_fails_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("cut.png");
    write_png(&input, &rgba_srgb(64, 64), 8);
    let bytes = std::fs::read(&input).unwrap();
    std::fs::write(&input, &bytes[..bytes.len() / 2]).unwrap();
    let out = dir.path().join("out.ktx2");
    assert_fails(&["mip", p(&input), "-o", p(&out)], 1, "cut.png", "truncated");
    assert!(files_in(dir.path()) == ["cut.png"], "{:?}", files_in(dir.path()));
}

/// The 8-bit path into one PNG a level writes the f32 path's files: each
/// level decoded, chained and encoded through the library here.
#[test]
fn the_8_bit_path_writes_the_f32_paths_pngs() {
    let dir = tempfile::tempdir().unwrap();
    for channels in [1, 2, 3, 4] {
        let mut img = rgba_srgb(29, 18).to_channels(channels);
        img.color_space = ColorSpace::Srgb;
        let input = dir.path().join(format!("in{channels}.png"));
        write_png(&input, &img, 8);
        let pattern = dir.path().join(format!("c{channels}_{{level}}.png"));
        let (code, out, err) = texforge(&["mip", p(&input), "-o", p(&pattern), "--filter", "box"]);
        assert_eq!(code, 0, "{err}");
        let loaded = io::read(&input, &ReadOptions::default()).unwrap();
        let opts = MipOptions { kernel: Kernel::Box, ..MipOptions::default() };
        let chain = mip::build_mip_chain(loaded.texture.base(), &opts).unwrap();
        assert_eq!(out.lines().count(), chain.len(), "one line a level: {out}");
        for (l, level) in chain.iter().enumerate() {
            let want = io::encode(&Texture::single(level.clone()), Encoding::Png { bits: 8 }).unwrap();
            let got = std::fs::read(dir.path().join(format!("c{channels}_{l}.png"))).unwrap();
            assert!(got == want, "{channels} channels, level {l}");
        }
    }
}
