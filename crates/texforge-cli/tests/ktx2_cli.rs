//! KTX2 through the real binary: `convert` to and from KTX2, `info --json`,
//! and bad KTX2 input (one line on stderr naming the file, exit 1, no output).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn texforge(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_texforge")).args(args).output().expect("run texforge")
}

fn ok(args: &[&str]) -> Output {
    let out = texforge(args);
    assert!(out.status.success(), "texforge {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    out
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// A 7x5 RGBA PNG with every channel varying, alpha included.
fn rgba_png(dir: &Path) -> (PathBuf, Vec<u8>) {
    let img = image::RgbaImage::from_fn(7, 5, |x, y| {
        image::Rgba([(x * 37) as u8, (y * 61) as u8, (x * y * 9) as u8, 255 - x as u8 * 20])
    });
    let path = dir.join("in.png");
    img.save(&path).unwrap();
    (path, img.into_raw())
}

fn info_json(path: &Path) -> serde_json::Value {
    let out = ok(&["info", p(path), "--json"]);
    serde_json::from_slice(&out.stdout).expect("info --json prints JSON")
}

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes(b[i..i + 4].try_into().unwrap())
}

#[test]
fn png_to_ktx2_rgba8_srgb_and_back() {
    let dir = tempfile::tempdir().unwrap();
    let (png, pixels) = rgba_png(dir.path());
    let ktx = dir.path().join("out.ktx2");
    ok(&["convert", p(&png), "-o", p(&ktx), "--format", "rgba8-srgb"]);
    let bytes = std::fs::read(&ktx).unwrap();
    assert_eq!(u32_at(&bytes, 12), 43, "VK_FORMAT_R8G8B8A8_SRGB");
    // the stored codes are the PNG's codes (sRGB decode then encode is exact)
    let reader = ktx2::Reader::new(&bytes[..]).unwrap();
    assert_eq!(reader.levels().next().unwrap().data, &pixels[..]);

    let j = info_json(&ktx);
    assert_eq!(j["format"], "ktx2");
    assert_eq!(j["encoding"], "R8G8B8A8_SRGB");
    assert_eq!((j["width"].as_u64(), j["height"].as_u64()), (Some(7), Some(5)));
    assert_eq!(j["channels"], 4);
    assert_eq!(j["bits_per_channel"], 8);
    assert_eq!(j["float"], false);
    assert_eq!(j["color_space"], "srgb");
    assert_eq!(j["alpha"], "straight");
    assert_eq!(j["level_mode"], "singular");
    assert_eq!(j["levels"], serde_json::json!([[7, 5]]));
    assert_eq!((j["faces"].as_u64(), j["layers"].as_u64(), j["is_array"].as_bool()), (Some(1), Some(1), Some(false)));
    // alpha is linear: codes 255 - 20x for x = 0..6 -> [135/255, 1]
    let alpha: Vec<f32> = j["range"][3].as_array().unwrap().iter().map(|v| v.as_f64().unwrap() as f32).collect();
    assert_eq!(alpha, [135.0f32 / 255.0, 1.0]);
    assert_eq!(j["nan_count"], 0);

    // and back to PNG: the same pixels
    let back = dir.path().join("back.png");
    ok(&["convert", p(&ktx), "-o", p(&back)]);
    assert_eq!(image::open(&back).unwrap().to_rgba8().into_raw(), pixels);
}

#[test]
fn default_formats_and_float_formats() {
    let dir = tempfile::tempdir().unwrap();
    let (png, _) = rgba_png(dir.path());
    let ktx = dir.path().join("default.ktx2");
    ok(&["convert", p(&png), "-o", p(&ktx)]);
    assert_eq!(info_json(&ktx)["encoding"], "R8G8B8A8_SRGB", "sRGB colour defaults to RGBA8 sRGB");
    let gray = dir.path().join("gray.png");
    image::GrayImage::from_fn(3, 3, |x, y| image::Luma([(x * 80 + y) as u8])).save(&gray).unwrap();
    let ktx = dir.path().join("gray.ktx2");
    ok(&["convert", p(&gray), "-o", p(&ktx)]);
    assert_eq!(info_json(&ktx)["encoding"], "R8_SRGB");
    for (name, vk, bits) in [("rgba16f", "R16G16B16A16_SFLOAT", 16), ("rgb9e5", "E5B9G9R9_UFLOAT_PACK32", 9)] {
        let out = dir.path().join(format!("{name}.ktx2"));
        ok(&["convert", p(&png), "-o", p(&out), "--format", name]);
        let j = info_json(&out);
        assert_eq!(j["encoding"], vk);
        assert_eq!(j["bits_per_channel"], bits);
        assert_eq!(j["float"], true);
        assert_eq!(j["color_space"], "linear");
        // a float KTX2 converts to KTX2 again in its own format by default
        let again = dir.path().join(format!("{name}-again.ktx2"));
        ok(&["convert", p(&out), "-o", p(&again)]);
        assert_eq!(info_json(&again)["encoding"], vk);
    }
    // a Vulkan name works as --format too
    let out = dir.path().join("vk.ktx2");
    ok(&["convert", p(&png), "-o", p(&out), "--format", "VK_FORMAT_R16G16B16A16_UNORM"]);
    assert_eq!(info_json(&out)["encoding"], "R16G16B16A16_UNORM");
}

/// Runs `info` and `convert` on a bad file: exit 1, one stderr line naming the
/// file and containing `reason`, and no output file left.
fn refused(dir: &Path, bad: &Path, reason: &str) {
    let out = texforge(&["info", p(bad)]);
    assert_eq!(out.status.code(), Some(1), "info on {}", bad.display());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(p(bad)) && err.contains(reason), "{err}");
    assert!(out.stdout.is_empty());

    let target = dir.join("never.png");
    let before: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    let out = texforge(&["convert", p(bad), "-o", p(&target)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(reason), "{err}");
    assert!(!target.exists(), "no output file");
    let after: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(before, after, "no temporary file left");
}

/// A well-formed KTX2 file texforge does not decode: `info` describes its
/// header and says why the texels were not decoded, `convert` is refused.
fn undecoded(dir: &Path, file: &Path, reason: &str) {
    let out = ok(&["info", p(file)]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("not decoded") && text.contains(reason), "{text}");
    let target = dir.join("never.png");
    let out = texforge(&["convert", p(file), "-o", p(&target)]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    assert!(err.contains(reason), "{err}");
    assert!(!target.exists(), "no output file");
}

#[test]
fn bad_ktx2_files_are_refused_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let (png, _) = rgba_png(dir.path());
    let good = dir.path().join("good.ktx2");
    ok(&["convert", p(&png), "-o", p(&good), "--format", "rgba8"]);
    let bytes = std::fs::read(&good).unwrap();
    let bad = dir.path().join("bad.ktx2");

    // truncated, at several places
    for n in [20, 90, bytes.len() - 10] {
        std::fs::write(&bad, &bytes[..n]).unwrap();
        refused(dir.path(), &bad, "cannot decode: KTX2 truncated");
    }
    // a corrupted header: faceCount 0, then a DFD offset past the end, then a level count too large
    for (at, v) in [(36usize, 0u32), (48, 0x00ff_ffff), (40, 30)] {
        let mut b = bytes.clone();
        b[at..at + 4].copy_from_slice(&v.to_le_bytes());
        std::fs::write(&bad, &b).unwrap();
        refused(dir.path(), &bad, "cannot decode");
    }
    // supercompressed with ZLIB (texforge reads Zstandard, not ZLIB)
    let mut b = bytes.clone();
    b[44..48].copy_from_slice(&3u32.to_le_bytes());
    std::fs::write(&bad, &b).unwrap();
    undecoded(dir.path(), &bad, "supercompression KTX_SS_ZLIB");
    // flagged Zstandard over levels that are not Zstandard frames: a decode error
    let mut b = bytes.clone();
    b[44..48].copy_from_slice(&2u32.to_le_bytes());
    std::fs::write(&bad, &b).unwrap();
    refused(dir.path(), &bad, "Zstandard");
    // block-compressed in a format texforge does not decode
    let mut b = bytes.clone();
    b[12..16].copy_from_slice(&153u32.to_le_bytes());
    std::fs::write(&bad, &b).unwrap();
    undecoded(dir.path(), &bad, "EAC_R11_UNORM_BLOCK");
    // an empty file
    std::fs::write(&bad, b"").unwrap();
    refused(dir.path(), &bad, "empty");
}

#[test]
fn decoded_size_limit_applies_to_ktx2() {
    let dir = tempfile::tempdir().unwrap();
    let (png, _) = rgba_png(dir.path());
    let ktx = dir.path().join("x.ktx2");
    ok(&["convert", p(&png), "-o", p(&ktx), "--format", "r8"]);
    // 7 x 5 x 1 channel x 4 bytes = 140 bytes decoded
    let out = texforge(&["info", p(&ktx), "--max-bytes", "139"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--max-bytes"));
    ok(&["info", p(&ktx), "--max-bytes", "140"]);
}

#[test]
fn info_describes_cube_maps_arrays_and_non_finite_values() {
    use texforge::image::{Image, Levels, Texture, level_size};
    use texforge::io::{self, Encoding, PixelFormat};
    let dir = tempfile::tempdir().unwrap();
    // a cube map array (2 layers) of 3 mip levels, RGBA16F, one NaN and one Inf in the smallest level
    let mut levels: Vec<Vec<Image>> = (0..3)
        .map(|l| {
            let n = level_size(4, l);
            (0..12)
                .map(|i| Image::from_fn(n, n, 4, |x, y, c| (i * 40 + l * 10 + x + y) as f32 + c as f32 * 0.25))
                .collect()
        })
        .collect();
    levels[2][5].data_mut()[0] = f32::NAN;
    levels[2][7].data_mut()[1] = f32::INFINITY;
    let t = Texture { faces: 6, layers: 2, is_array: true, levels: Levels::Mip(levels) };
    let ktx = dir.path().join("cube.ktx2");
    io::write(&ktx, &t, Encoding::Ktx2(PixelFormat::R16G16B16A16_SFLOAT)).unwrap();
    let j = info_json(&ktx);
    assert_eq!(j["level_mode"], "mip");
    assert_eq!(j["levels"], serde_json::json!([[4, 4], [2, 2], [1, 1]]));
    assert_eq!((j["faces"].as_u64(), j["layers"].as_u64(), j["is_array"].as_bool()), (Some(6), Some(2), Some(true)));
    assert_eq!((j["nan_count"].as_u64(), j["inf_count"].as_u64()), (Some(1), Some(1)));
    // min of R over finite values is image 0 level 0 texel (0, 0); max of A is image 11 level 2 + 0.75 (all exact in half)
    assert_eq!(j["range"][0][0], 0.0);
    assert_eq!(j["range"][3][1], 460.75);
    let text = String::from_utf8(ok(&["info", p(&ktx)]).stdout).unwrap();
    assert!(text.contains("6 (cube map)") && text.contains("2 (array)"), "{text}");

    // convert refuses non-finite values by default (exit 1, no output), repairs them on request
    let out = dir.path().join("out.ktx2");
    let r = texforge(&["convert", p(&ktx), "-o", p(&out)]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("non-finite"));
    assert!(!out.exists());
    ok(&["convert", p(&ktx), "-o", p(&out), "--nonfinite", "zero"]);
    let j = info_json(&out);
    assert_eq!((j["nan_count"].as_u64(), j["inf_count"].as_u64()), (Some(0), Some(0)));
    assert_eq!(j["encoding"], "R16G16B16A16_SFLOAT");
    assert_eq!((j["faces"].as_u64(), j["layers"].as_u64()), (Some(6), Some(2)));
}

#[test]
fn ktx2_mip_chain_through_openexr_and_back_keeps_every_sample() {
    use texforge::image::{Image, Texture, level_size};
    use texforge::io::{self, Encoding, PixelFormat};
    let dir = tempfile::tempdir().unwrap();
    // half-exact values, alpha 1 (premultiplying by it changes nothing), 9x5 full chain
    let levels: Vec<Image> = (0..4)
        .map(|l| {
            Image::from_fn(level_size(9, l), level_size(5, l), 4, |x, y, c| {
                if c == 3 { 1.0 } else { (x * 8 + y * 3 + c as u32 + l * 50) as f32 * 0.125 - 4.0 }
            })
        })
        .collect();
    let ktx = dir.path().join("a.ktx2");
    io::write(&ktx, &Texture::mip(levels), Encoding::Ktx2(PixelFormat::R16G16B16A16_SFLOAT)).unwrap();
    let exr = dir.path().join("a.exr");
    ok(&["convert", p(&ktx), "-o", p(&exr)]);
    let j = info_json(&exr);
    assert_eq!(j["level_mode"], "mip");
    assert_eq!(j["levels"], serde_json::json!([[9, 5], [4, 2], [2, 1], [1, 1]]));
    let back = dir.path().join("b.ktx2");
    ok(&["convert", p(&exr), "-o", p(&back)]);
    assert_eq!(info_json(&back)["encoding"], "R16G16B16A16_SFLOAT", "float input stays RGBA16F");
    // OpenEXR holds premultiplied colour, so the second KTX2 says so in its DFD
    // flags (alpha is 1: the values are the same); every other byte is identical
    let (a, mut b) = (std::fs::read(&ktx).unwrap(), std::fs::read(&back).unwrap());
    let flags = u32_at(&a, 48) as usize + 15;
    assert_eq!((a[flags], b[flags]), (0, 1), "KHR_DF_FLAG_ALPHA_PREMULTIPLIED after EXR");
    b[flags] = 0;
    assert!(a == b, "KTX2 -> EXR -> KTX2 is otherwise byte-identical");
}

/// `convert` of an 8-bit sRGB PNG to 8-bit sRGB KTX2 (the codes, never f32)
/// writes the bytes the f32 path writes (decoded, then encoded, through the
/// library here), for gray, gray + alpha, RGB and RGBA, default and stated formats.
#[test]
fn converting_8_bit_png_to_ktx2_matches_the_f32_path() {
    use texforge::io::{self, Encoding, FileFormat, ReadOptions};
    let dir = tempfile::tempdir().unwrap();
    let (rgba, _) = rgba_png(dir.path());
    let img = image::open(&rgba).unwrap();
    let inputs = [
        ("l.png", image::DynamicImage::ImageLuma8(img.to_luma8())),
        ("la.png", image::DynamicImage::ImageLumaA8(img.to_luma_alpha8())),
        ("rgb.png", image::DynamicImage::ImageRgb8(img.to_rgb8())),
        ("rgba.png", img.clone()),
    ];
    for (name, im) in inputs {
        let input = dir.path().join(name);
        im.save(&input).unwrap();
        for format in [None, Some("rgba8-srgb"), Some("rgb8-srgb"), Some("r8-srgb")] {
            let out = dir.path().join("out.ktx2");
            let mut args = vec!["convert", p(&input), "-o", p(&out), "-q"];
            if let Some(f) = format {
                args.extend(["--format", f]);
            }
            ok(&args);
            let loaded = io::read(&input, &ReadOptions::default()).unwrap();
            let encoding = match format {
                Some(f) => Encoding::parse(f, FileFormat::Ktx2).unwrap(),
                None => Encoding::default_for(FileFormat::Ktx2, loaded.texture.base(), &loaded.source).unwrap(),
            };
            let want = io::encode(&loaded.texture, encoding).unwrap();
            assert!(std::fs::read(&out).unwrap() == want, "{name} as {format:?}");
        }
    }
}
