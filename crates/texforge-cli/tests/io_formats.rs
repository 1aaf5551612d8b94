//! I/O on real-asset shapes: R,G data, PNG colour chunks, defaults that keep
//! every stored bit, --nonfinite clamp, truncated files, KTX2 level offsets
//! and headers of files texforge does not decode, size-limit messages.

use crate::common;

use std::path::Path;

use common::{arg, assert_fails, files_in, texforge};
use texforge::image::{AlphaMode, ColorSpace, Image, Semantic, Texture, srgb};
use texforge::io::{self, Encoding, NonFinite, PixelFormat, ReadOptions};

fn ok(args: &[&str]) -> String {
    let (code, out, err) = texforge(args);
    assert_eq!(code, 0, "texforge {args:?}: {err}");
    out
}

fn info_json(path: &str) -> serde_json::Value {
    serde_json::from_str(&ok(&["info", path, "--json"])).expect("info --json prints JSON")
}

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes(b[i..i + 4].try_into().unwrap())
}

fn u64_at(b: &[u8], i: usize) -> u64 {
    u64::from_le_bytes(b[i..i + 8].try_into().unwrap())
}

/// The IEC 61966-2-1 encode, in f64, written out apart from the library.
fn srgb_encode_f64(v: f64) -> f64 {
    if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 }
}

/// The raw bytes of level `l` of a KTX2 file.
fn ktx2_level(bytes: &[u8], l: usize) -> &[u8] {
    let at = 80 + 24 * l;
    let (off, len) = (u64_at(bytes, at) as usize, u64_at(bytes, at + 8) as usize);
    &bytes[off..off + len]
}

/// PNG chunk types in file order.
fn png_chunks(bytes: &[u8]) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 8;
    while i + 8 <= bytes.len() {
        let len = u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap()) as usize;
        out.push(String::from_utf8_lossy(&bytes[i + 4..i + 8]).into_owned());
        i += 12 + len;
    }
    out
}

/// A PNG of raw 8-bit samples, with a gAMA chunk when `gamma` is given.
fn png_with_gamma(path: &Path, w: u32, h: u32, colour: png::ColorType, raw: &[u8], gamma: Option<u32>) {
    let mut out = Vec::new();
    let mut enc = png::Encoder::new(&mut out, w, h);
    enc.set_color(colour);
    enc.set_depth(png::BitDepth::Eight);
    if let Some(g) = gamma {
        enc.set_source_gamma(png::ScaledFloat::from_scaled(g));
    }
    let mut wr = enc.write_header().unwrap();
    wr.write_image_data(raw).unwrap();
    wr.finish().unwrap();
    std::fs::write(path, out).unwrap();
}

// --- item 1: two channels are R and G --------------------------------------

#[test]
fn rg_ktx2_formats_read_as_red_green_and_go_to_exr_as_r_g() {
    let dir = tempfile::tempdir().unwrap();
    // texel (0,0) R = 1, G = 0 (as Khronos' rg_reference_u.ktx2), (1,0) R = 0, G = 1
    let mut rg = Image::from_vec(2, 1, 2, vec![1.0, 0.0, 0.0, 1.0]);
    rg.alpha = AlphaMode::None;
    for (name, pf) in [
        ("rg8", PixelFormat::R8G8_UNORM),
        ("rg16", PixelFormat::R16G16_UNORM),
        ("rg16f", PixelFormat::R16G16_SFLOAT),
        ("rg32f", PixelFormat::R32G32_SFLOAT),
    ] {
        let ktx = arg(dir.path(), &format!("{name}.ktx2"));
        io::write(&ktx, &Texture::single(rg.clone()), Encoding::Ktx2(pf)).unwrap();
        let text = ok(&["info", &ktx]);
        assert!(text.contains("channels:    2 (alpha: None)"), "{name}: {text}");
        assert!(text.contains("range:       R [0, 1]  G [0, 1]"), "{name}: {text}");
        let loaded = io::read(&ktx, &ReadOptions::default()).unwrap();
        assert_eq!(loaded.texture.base().alpha, AlphaMode::None, "{name}");
        // to EXR and back: two data channels R, G with the same values
        let exr = arg(dir.path(), &format!("{name}.exr"));
        ok(&["convert", &ktx, "-o", &exr]);
        let back = io::read(&exr, &ReadOptions::default()).unwrap();
        let b = back.texture.base();
        assert_eq!((b.channels(), b.alpha), (2, AlphaMode::None), "{name}");
        assert_eq!(b.data(), &[1.0, 0.0, 0.0, 1.0], "{name}");
        let bytes = std::fs::read(&exr).unwrap();
        let has = |s: &[u8]| bytes.windows(s.len()).any(|w| w == s);
        assert!(has(b"R\0") && has(b"G\0") && !has(b"Y\0"), "{name}: EXR channels are R, G");
    }
}

#[test]
fn rgb_to_rg_keeps_red_and_green() {
    let dir = tempfile::tempdir().unwrap();
    let png = arg(dir.path(), "normal.png");
    image::RgbImage::from_pixel(2, 2, image::Rgb([125, 129, 254])).save(&png).unwrap();
    // as data: the codes themselves
    let ktx = arg(dir.path(), "n.ktx2");
    ok(&["convert", &png, "-o", &ktx, "--format", "rg8", "--color", "linear"]);
    let bytes = std::fs::read(&ktx).unwrap();
    assert_eq!(u32_at(&bytes, 12), 16, "VK_FORMAT_R8G8_UNORM");
    assert_eq!(&ktx2_level(&bytes, 0)[..2], &[125, 129]);
    // as sRGB colour: R and G in linear light, as UNORM says
    ok(&["convert", &png, "-o", &ktx, "--format", "rg8"]);
    let bytes = std::fs::read(&ktx).unwrap();
    let code = |c: u8| (srgb::decode_u8(c) as f64 * 255.0 + 0.5).floor() as u8;
    assert_eq!(&ktx2_level(&bytes, 0)[..2], &[code(125), code(129)]);
    // gray + alpha to rg8: gray in R, alpha in G
    let la = arg(dir.path(), "la.png");
    image::GrayAlphaImage::from_pixel(1, 1, image::LumaA([40, 200])).save(&la).unwrap();
    ok(&["convert", &la, "-o", &ktx, "--format", "rg8", "--color", "linear"]);
    assert_eq!(ktx2_level(&std::fs::read(&ktx).unwrap(), 0), &[40, 200]);
}

#[test]
fn rg_data_is_not_premultiplied_by_green() {
    let dir = tempfile::tempdir().unwrap();
    // R = 1 and 0.5 where G = 0: a box level 1 is their mean, 0.75 (code 191)
    let mut rg = Image::from_vec(2, 2, 2, vec![1.0, 0.0, 0.5, 0.0, 1.0, 0.0, 0.5, 0.0]);
    rg.alpha = AlphaMode::None;
    let ktx = arg(dir.path(), "rg.ktx2");
    io::write(&ktx, &Texture::single(rg), Encoding::Ktx2(PixelFormat::R8G8_UNORM)).unwrap();
    let out = arg(dir.path(), "mips.ktx2");
    ok(&["mip", &ktx, "-o", &out, "--filter", "box"]);
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(u32_at(&bytes, 12), 16, "stays R8G8_UNORM");
    assert_eq!(ktx2_level(&bytes, 1), &[191, 0]);
}

// --- item 2: PNG colour ----------------------------------------------------

#[test]
fn hdr_to_png_holds_srgb_codes_of_the_exact_curve_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    // powers of two within 8 bits of their texel's largest channel are exact in RGBE
    let vals = [0.5f32, 0.25, 0.125, 0.0625, 0.031_25, 0.001_953_125];
    let hdr = arg(dir.path(), "sky.hdr");
    image::DynamicImage::ImageRgb32F(image::Rgb32FImage::from_raw(2, 1, vals.to_vec()).unwrap()).save(&hdr).unwrap();
    for (bits, max) in [("8", 255.0), ("16", 65535.0)] {
        let png = arg(dir.path(), &format!("sky{bits}.png"));
        ok(&["convert", &hdr, "-o", &png, "--format", bits]);
        let bytes = std::fs::read(&png).unwrap();
        assert!(png_chunks(&bytes).contains(&"sRGB".to_string()), "{:?}", png_chunks(&bytes));
        let expect: Vec<u32> = vals.iter().map(|&v| (srgb_encode_f64(v as f64) * max + 0.5).floor() as u32).collect();
        let got: Vec<u32> = match image::open(&png).unwrap() {
            image::DynamicImage::ImageRgb8(b) => b.into_raw().into_iter().map(u32::from).collect(),
            image::DynamicImage::ImageRgb16(b) => b.into_raw().into_iter().map(u32::from).collect(),
            other => panic!("{:?}", other.color()),
        };
        assert_eq!(got, expect, "{bits}-bit");
        let j = info_json(&png);
        assert_eq!(j["color_space"], "srgb");
        assert_eq!(j["color_source"], "sRGB chunk");
    }
    // float sources default to 16-bit PNG
    let png = arg(dir.path(), "default.png");
    ok(&["convert", &hdr, "-o", &png]);
    assert_eq!(info_json(&png)["bits_per_channel"], 16);
}

#[test]
fn png_exr_png_round_trips_a_colour_image_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let src =
        image::RgbaImage::from_fn(9, 7, |x, y| image::Rgba([(x * 29) as u8, (y * 37) as u8, (x * y * 5) as u8, 255]));
    let png = arg(dir.path(), "in.png");
    src.save(&png).unwrap();
    let exr = arg(dir.path(), "mid.exr");
    let back = arg(dir.path(), "back.png");
    ok(&["convert", &png, "-o", &exr, "--format", "float"]);
    ok(&["convert", &exr, "-o", &back, "--format", "8"]);
    assert_eq!(image::open(&back).unwrap().to_rgba8().into_raw(), src.into_raw());
}

#[test]
fn png_gamma_chunks_are_honoured_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let raw = [0u8, 64, 128, 255];
    // gAMA 1.0: linear codes
    let lin = dir.path().join("linear.png");
    png_with_gamma(&lin, 4, 1, png::ColorType::Grayscale, &raw, Some(100_000));
    let loaded = io::read(&lin, &ReadOptions::default()).unwrap();
    assert_eq!(loaded.source.color_space, ColorSpace::Linear);
    assert_eq!(loaded.texture.base().data(), &raw.map(|c| c as f32 / 255.0));
    assert_eq!(info_json(lin.to_str().unwrap())["color_source"], "gAMA 1.0 (linear)");
    // gAMA 0.45455 is sRGB, no chunk is sRGB
    let g = dir.path().join("g45.png");
    png_with_gamma(&g, 4, 1, png::ColorType::Grayscale, &raw, Some(45_455));
    let loaded = io::read(&g, &ReadOptions::default()).unwrap();
    assert_eq!(loaded.texture.base().data(), &raw.map(srgb::decode_u8));
    let none = dir.path().join("none.png");
    png_with_gamma(&none, 4, 1, png::ColorType::Grayscale, &raw, None);
    let loaded = io::read(&none, &ReadOptions::default()).unwrap();
    assert_eq!(loaded.source.color_space, ColorSpace::Srgb);
    // gAMA 0.5: v^2
    let g5 = dir.path().join("g50.png");
    png_with_gamma(&g5, 4, 1, png::ColorType::Grayscale, &raw, Some(50_000));
    let loaded = io::read(&g5, &ReadOptions::default()).unwrap();
    for (v, c) in loaded.texture.base().data().iter().zip(raw) {
        assert!((*v as f64 - (c as f64 / 255.0).powi(2)).abs() < 1e-6);
    }
}

#[test]
fn data_png_is_plain_codes_marked_linear_and_reads_back_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = Image::from_fn(5, 3, 3, |x, y, c| ((x * 50 + y * 3 + c as u32) % 256) as f32 / 255.0);
    img.semantic = Semantic::NormalMap;
    let p = dir.path().join("n.png");
    io::write(&p, &Texture::single(img.clone()), Encoding::Png { bits: 8 }).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    assert!(png_chunks(&bytes).contains(&"gAMA".to_string()));
    assert!(!png_chunks(&bytes).contains(&"sRGB".to_string()));
    let raw = image::open(&p).unwrap().to_rgb8().into_raw();
    let expect: Vec<u8> = img.data().iter().map(|&v| (v * 255.0).round() as u8).collect();
    assert_eq!(raw, expect);
    let back = io::read(&p, &ReadOptions::default()).unwrap();
    assert_eq!(back.source.color_space, ColorSpace::Linear);
    assert_eq!(back.texture.base().data(), img.data());
}

// --- item 3: defaults keep every bit ----------------------------------------

#[test]
fn sixteen_bit_png_to_ktx2_keeps_every_code() {
    let dir = tempfile::tempdir().unwrap();
    // every 16-bit code that matters most: the darkest and brightest 300, and a stride through the rest
    let codes: Vec<u16> = (0..300).chain((300..65235).step_by(97)).chain(65235..=65535).collect();
    let n = codes.len().div_ceil(4) * 4;
    let raw: Vec<u16> = (0..n).map(|i| codes[i % codes.len()]).collect();
    let w = (n / 4) as u32;
    let png = arg(dir.path(), "rgba16.png");
    image::ImageBuffer::<image::Rgba<u16>, _>::from_raw(w, 1, raw.clone()).unwrap().save(&png).unwrap();
    let ktx = arg(dir.path(), "out.ktx2");
    ok(&["convert", &png, "-o", &ktx]);
    assert_eq!(info_json(&ktx)["encoding"], "R32G32B32A32_SFLOAT");
    let back = arg(dir.path(), "back.png");
    // the float file holds linear light; PNG colour is sRGB again: the same codes
    ok(&["convert", &ktx, "-o", &back]);
    let got = image::open(&back).unwrap().to_rgba16().into_raw();
    assert_eq!(got, raw);
    // gray 16-bit: R32_SFLOAT; as linear data: R16_UNORM, RGBA16 UNORM
    let gray = arg(dir.path(), "l16.png");
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, 1, raw[..w as usize].to_vec()).unwrap().save(&gray).unwrap();
    ok(&["convert", &gray, "-o", &ktx]);
    assert_eq!(info_json(&ktx)["encoding"], "R32_SFLOAT");
    ok(&["convert", &gray, "-o", &ktx, "--color", "linear"]);
    assert_eq!(info_json(&ktx)["encoding"], "R16_UNORM");
    ok(&["convert", &png, "-o", &ktx, "--color", "linear"]);
    assert_eq!(info_json(&ktx)["encoding"], "R16G16B16A16_UNORM");
    let level = std::fs::read(&ktx).unwrap();
    let stored: Vec<u16> = ktx2_level(&level, 0).chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
    assert_eq!(stored, raw);
}

#[test]
fn ktx2_to_ktx2_keeps_the_source_format() {
    let dir = tempfile::tempdir().unwrap();
    for pf in [
        PixelFormat::R16_UNORM,
        PixelFormat::R16G16_UNORM,
        PixelFormat::R16G16B16A16_UNORM,
        PixelFormat::R32_SFLOAT,
        PixelFormat::R32G32B32A32_SFLOAT,
        PixelFormat::E5B9G9R9_UFLOAT_PACK32,
        PixelFormat::R8G8B8_UNORM,
    ] {
        let c = pf.channels() as u8;
        let mut img = Image::from_fn(5, 3, c, |x, y, ch| (x * 7 + y * 13 + ch as u32 * 3) as f32 / 64.0 + 1e-4);
        img.alpha = AlphaMode::None;
        if c == 4 {
            img.alpha = AlphaMode::Straight;
        }
        let src = arg(dir.path(), &format!("{}.ktx2", pf.short_name()));
        io::write(&src, &Texture::single(img), Encoding::Ktx2(pf)).unwrap();
        let out = arg(dir.path(), &format!("{}-again.ktx2", pf.short_name()));
        ok(&["convert", &src, "-o", &out]);
        let (a, b) = (std::fs::read(&src).unwrap(), std::fs::read(&out).unwrap());
        assert_eq!(u32_at(&b, 12), u32_at(&a, 12), "{pf:?} keeps its vkFormat");
        assert_eq!(ktx2_level(&a, 0), ktx2_level(&b, 0), "{pf:?} keeps every texel");
    }
}

// --- item 4: --nonfinite clamp ----------------------------------------------

#[test]
fn nonfinite_clamp_uses_the_channels_finite_range() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = Image::from_vec(3, 2, 1, vec![1.0, 2.0, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, -0.5]);
    img.alpha = AlphaMode::None;
    let p = dir.path().join("inf.exr");
    io::write(&p, &Texture::single(img), Encoding::Exr { half: false }).unwrap();
    let loaded = io::read(&p, &ReadOptions { nonfinite: NonFinite::Clamp, ..Default::default() }).unwrap();
    assert_eq!(loaded.texture.base().data(), &[1.0, 2.0, 2.0, -0.5, 0.0, -0.5]);

    // a constant 3 with one +Inf: every Kaiser level is 3 again, nothing rings to -65504
    let mut flat = Image::from_fn(16, 16, 3, |_, _, _| 3.0);
    flat.texel_mut(5, 9)[1] = f32::INFINITY;
    let p = arg(dir.path(), "flat.exr");
    io::write(&p, &Texture::single(flat), Encoding::Exr { half: false }).unwrap();
    let out = arg(dir.path(), "mips.ktx2");
    ok(&["mip", &p, "-o", &out, "--nonfinite", "clamp", "--format", "rgba16f"]);
    let back = io::read(&out, &ReadOptions::default()).unwrap();
    for img in back.texture.images() {
        for (i, v) in img.data().iter().enumerate() {
            let want = if i % 4 == 3 { 1.0 } else { 3.0 };
            assert!((v - want).abs() < 3e-3, "{v}");
        }
    }
}

// --- item 11: truncated files -----------------------------------------------

#[test]
fn truncated_files_of_every_format_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let rgb = image::RgbImage::from_fn(64, 48, |x, y| image::Rgb([(x * 4) as u8, (y * 5) as u8, ((x ^ y) * 3) as u8]));
    let hdr = image::DynamicImage::ImageRgb32F(image::DynamicImage::ImageRgb8(rgb.clone()).to_rgb32f());
    let mut files = Vec::new();
    for ext in ["png", "jpg", "tga"] {
        let p = arg(dir.path(), &format!("full.{ext}"));
        rgb.save(&p).unwrap();
        files.push((ext, p));
    }
    let p = arg(dir.path(), "full.hdr");
    hdr.save(&p).unwrap();
    files.push(("hdr", p));
    let img = Image::from_fn(64, 48, 3, |x, y, c| (x + y + c as u32) as f32 / 100.0);
    for (ext, enc) in [("exr", Encoding::Exr { half: false }), ("ktx2", Encoding::Ktx2(PixelFormat::R8G8B8A8_UNORM))] {
        let p = arg(dir.path(), &format!("full.{ext}"));
        io::write(&p, &Texture::single(img.clone()), enc).unwrap();
        files.push((ext, p));
    }
    for (ext, full) in &files {
        ok(&["info", full]);
        let bytes = std::fs::read(full).unwrap();
        for cut in [bytes.len() / 2, bytes.len() - 3] {
            let name = format!("cut{cut}.{ext}");
            let p = arg(dir.path(), &name);
            std::fs::write(&p, &bytes[..cut]).unwrap();
            let out = arg(dir.path(), "out.png");
            assert_fails(&["convert", &p, "-o", &out], 1, &name, "");
            assert!(!files_in(dir.path()).contains(&"out.png".to_string()));
        }
    }
}

// --- item 12: KTX2 level offsets and headers of other formats ----------------

#[test]
fn ktx2_level_offsets_off_the_layout_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let levels = vec![Image::from_fn(4, 4, 4, |x, y, c| (x + y * 4 + c as u32) as f32 / 32.0), Image::new(2, 2, 4)];
    let good = arg(dir.path(), "good.ktx2");
    io::write(&good, &Texture::mip(levels), Encoding::Ktx2(PixelFormat::R8G8B8A8_UNORM)).unwrap();
    ok(&["info", &good]);
    let bytes = std::fs::read(&good).unwrap();
    // level 1 (2x2, first in the file): +1 breaks the 4-byte alignment (ktx validate 4003),
    // +4 is aligned but not where the layout puts it (4004); both still lie inside the file
    for (shift, reason) in [(1u64, "not a multiple of"), (4, "not where the KTX2 layout puts it")] {
        let mut b = bytes.clone();
        let at = 80 + 24;
        let off = u64_at(&b, at) + shift;
        b[at..at + 8].copy_from_slice(&off.to_le_bytes());
        let name = format!("shift{shift}.ktx2");
        let p = arg(dir.path(), &name);
        std::fs::write(&p, &b).unwrap();
        assert_fails(&["info", &p], 1, &name, reason);
    }
}

#[test]
fn info_describes_the_header_of_ktx2_files_it_does_not_decode() {
    let dir = tempfile::tempdir().unwrap();
    let good = arg(dir.path(), "good.ktx2");
    io::write(&good, &Texture::single(Image::new(8, 4, 4)), Encoding::Ktx2(PixelFormat::R8G8B8A8_UNORM)).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let dfd = u32_at(&bytes, 48) as usize;
    // (vkFormat, colour model, supercompression) -> what info names
    for (vk, model, scheme, format, sc) in [
        (153u32, None, 0u32, "VK_FORMAT_EAC_R11_UNORM_BLOCK (153)", "KTX_SS_NONE (0)"),
        (41, None, 0, "VK_FORMAT_R8G8B8A8_UINT (41)", "KTX_SS_NONE (0)"),
        (0, Some(164u8), 0, "VK_FORMAT_UNDEFINED (0), KHR_DF_MODEL_PVRTC (164)", "KTX_SS_NONE (0)"),
        (0, Some(164), 1, "VK_FORMAT_UNDEFINED (0), KHR_DF_MODEL_PVRTC (164)", "KTX_SS_BASIS_LZ (1)"),
        (37, None, 3, "VK_FORMAT_R8G8B8A8_UNORM (37)", "KTX_SS_ZLIB (3)"),
    ] {
        let mut b = bytes.clone();
        b[12..16].copy_from_slice(&vk.to_le_bytes());
        b[44..48].copy_from_slice(&scheme.to_le_bytes());
        if let Some(m) = model {
            b[dfd + 12] = m;
        }
        let p = arg(dir.path(), &format!("x{vk}-{scheme}.ktx2"));
        std::fs::write(&p, &b).unwrap();
        let text = ok(&["info", &p]);
        assert!(text.contains(&format!("format:      KTX2 ({format})")), "{text}");
        assert!(text.contains("size:        8 x 4"), "{text}");
        assert!(text.contains(&format!("supercompression: {sc}")), "{text}");
        assert!(text.contains("not decoded"), "{text}");
        let j = info_json(&p);
        assert_eq!((j["format"].as_str(), j["decoded"].as_bool()), (Some("ktx2"), Some(false)));
        assert_eq!(j["width"], 8);
        // converting is still refused, naming the format
        let out = arg(dir.path(), "out.png");
        assert_fails(&["convert", &p, "-o", &out], 1, "ktx2", format);
    }
}

// --- item 14: the limit that was exceeded, by name and value -----------------

#[test]
fn a_png_claiming_a_huge_side_names_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&(i32::MAX as u32).to_be_bytes());
    ihdr.extend_from_slice(&1u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 6, 0, 0, 0]);
    let mut bytes = b"\x89PNG\r\n\x1a\n".to_vec();
    bytes.extend_from_slice(&13u32.to_be_bytes());
    bytes.extend_from_slice(&ihdr);
    bytes.extend_from_slice(&[0, 0, 0, 0]); // CRC: never looked at, the size is refused first
    let p = dir.path().join("wide.png");
    std::fs::write(&p, &bytes).unwrap();
    match io::read(&p, &ReadOptions::default()) {
        Err(e) if matches!(e.cause(), texforge::Error::Limits { .. }) => {
            let texforge::Error::Limits { limit, .. } = e.cause() else { unreachable!() };
            assert_eq!(*limit, texforge::error::Limit::MaxSide(32768))
        }
        other => panic!("{other:?}"),
    }
    assert_fails(&["info", p.to_str().unwrap()], 1, "wide.png", "the limit of 32768 texels per side");
    assert_fails(&["info", p.to_str().unwrap()], 1, "wide.png", "--max-side");
}

#[test]
fn png_compression_changes_the_file_not_the_pixels() {
    let dir = tempfile::tempdir().unwrap();
    // grain over gradients: something each level compresses differently
    let img = Image::from_fn(96, 64, 4, |x, y, c| {
        let grain = ((x * 7919 + y * 104_729 + c as u32 * 31) % 97) as f32 / 97.0;
        0.6 * (x as f32 / 96.0) + 0.3 * (y as f32 / 64.0) * grain + 0.1 * grain
    });
    let d = dir.path();
    let input = d.join("in.exr");
    io::write(&input, &Texture::single(img), Encoding::Exr { half: false }).unwrap();
    let mut files = vec![];
    for level in ["fast", "balanced", "high"] {
        let out = d.join(format!("{level}.png"));
        ok(&[
            "--png-compression",
            level,
            "convert",
            &arg(d, "in.exr"),
            "-o",
            &arg(d, &format!("{level}.png")),
            "--format",
            "16",
        ]);
        files.push((std::fs::read(&out).unwrap(), io::read(&out, &ReadOptions::default()).unwrap()));
    }
    // the default is balanced
    let default = d.join("default.png");
    ok(&["convert", &arg(d, "in.exr"), "-o", &arg(d, "default.png"), "--format", "16"]);
    assert!(std::fs::read(&default).unwrap() == files[1].0, "the default is balanced");
    for (bytes, loaded) in &files[1..] {
        assert!(loaded.texture.base() == files[0].1.texture.base(), "the same pixels at every level");
        assert!(*bytes != files[0].0, "fast writes another stream than balanced and high");
    }
    assert!(files[0].0.len() > files[2].0.len(), "fast {} bytes, high {}", files[0].0.len(), files[2].0.len());
}

#[test]
fn exr_compression_changes_the_file_not_the_values() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let img = Image::from_fn(80, 48, 3, |x, y, c| {
        let grain = ((x * 7919 + y * 104_729 + c as u32 * 31) % 97) as f32 / 97.0;
        (4.0 * x as f32 / 80.0).exp() * (0.5 + grain) + y as f32 * 0.01
    });
    io::write(d.join("in.exr"), &Texture::single(img), Encoding::Exr { half: false }).unwrap();
    let mut files = vec![];
    for level in ["zip", "piz", "rle", "none"] {
        let name = format!("{level}.exr");
        ok(&["--exr-compression", level, "convert", &arg(d, "in.exr"), "-o", &arg(d, &name), "--format", "half"]);
        files.push((std::fs::read(d.join(&name)).unwrap(), io::read(d.join(&name), &ReadOptions::default()).unwrap()));
    }
    ok(&["convert", &arg(d, "in.exr"), "-o", &arg(d, "default.exr"), "--format", "half"]);
    assert!(std::fs::read(d.join("default.exr")).unwrap() == files[0].0, "the default is zip");
    for (k, (bytes, loaded)) in files.iter().enumerate().skip(1) {
        assert!(loaded.texture.base() == files[0].1.texture.base(), "choice {k}: the same values");
        assert!(*bytes != files[0].0, "choice {k}: another file");
    }
    assert!(files[3].0.len() > files[0].0.len(), "uncompressed is larger than zip");
}
