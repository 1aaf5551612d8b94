//! Bad input through the real binary: one line on stderr naming the file and
//! the reason, exit 1 (2 for bad arguments), and no output file left behind.

use crate::common;

use common::{arg, assert_fails, files_in, texforge};

fn good_png(dir: &std::path::Path) -> String {
    let src = image::RgbaImage::from_fn(100, 60, |x, y| image::Rgba([x as u8, y as u8, 7, 255]));
    let p = dir.join("good.png");
    src.save(&p).unwrap();
    p.to_string_lossy().into_owned()
}

/// A PNG signature and IHDR claiming w x h, then a tiny IDAT and IEND (all
/// with valid CRCs): the header of a decompression bomb.
fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    let mut ihdr = b"IHDR".to_vec();
    ihdr.extend_from_slice(&w.to_be_bytes());
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 6, 0, 0, 0]); // 8-bit RGBA
    let crc = crc32(&ihdr);
    let mut v = b"\x89PNG\r\n\x1a\n".to_vec();
    v.extend_from_slice(&13u32.to_be_bytes());
    v.extend_from_slice(&ihdr);
    v.extend_from_slice(&crc.to_be_bytes());
    for (kind, data) in [(&b"IDAT"[..], &[0x78u8, 0x9c, 0x03, 0x00][..]), (&b"IEND"[..], &[][..])] {
        let mut chunk = kind.to_vec();
        chunk.extend_from_slice(data);
        v.extend_from_slice(&(data.len() as u32).to_be_bytes());
        v.extend_from_slice(&chunk);
        v.extend_from_slice(&crc32(&chunk).to_be_bytes());
    }
    v
}

fn crc32(data: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in data {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

#[test]
fn missing_file() {
    let dir = tempfile::tempdir().unwrap();
    let input = arg(dir.path(), "nope.png");
    let out = arg(dir.path(), "out.ktx2");
    assert_fails(&["convert", &input, "-o", &out], 1, "nope.png", "No such file");
    assert!(files_in(dir.path()).is_empty());
}

#[test]
fn empty_file() {
    let dir = tempfile::tempdir().unwrap();
    let input = arg(dir.path(), "empty.png");
    std::fs::write(&input, b"").unwrap();
    let out = arg(dir.path(), "out.png");
    assert_fails(&["convert", &input, "-o", &out], 1, "empty.png", "empty");
    assert_eq!(files_in(dir.path()), ["empty.png"]);
}

#[test]
fn corrupt_and_truncated_png() {
    let dir = tempfile::tempdir().unwrap();
    let good = good_png(dir.path());
    let bytes = std::fs::read(&good).unwrap();
    let truncated = arg(dir.path(), "truncated.png");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let corrupt = arg(dir.path(), "corrupt.png");
    let mut c = bytes.clone();
    for b in &mut c[40..80] {
        *b ^= 0x5A;
    }
    std::fs::write(&corrupt, &c).unwrap();
    let garbage = arg(dir.path(), "garbage.png");
    std::fs::write(&garbage, b"this is not a png at all").unwrap();
    let out = arg(dir.path(), "out.png");
    assert_fails(&["convert", &truncated, "-o", &out], 1, "truncated.png", "cannot decode");
    assert_fails(&["convert", &corrupt, "-o", &out], 1, "corrupt.png", "cannot decode");
    assert_fails(&["info", &garbage], 1, "garbage.png", "not a PNG file");
    assert!(!files_in(dir.path()).contains(&"out.png".to_string()));
}

#[test]
fn zero_sized_image() {
    let dir = tempfile::tempdir().unwrap();
    let input = arg(dir.path(), "zero.png");
    std::fs::write(&input, png_header_only(0, 16)).unwrap();
    let out = arg(dir.path(), "out.png");
    // the PNG decoder itself rejects a zero width in the header
    let (code, _, err) = texforge(&["convert", &input, "-o", &out]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("zero.png") && err.trim_end().lines().count() == 1, "{err}");
    assert!(err.to_lowercase().contains("zero") || err.to_lowercase().contains("dimension"), "{err}");
    // a TGA header has no such check in its decoder: texforge's own limit check names it
    let tga = arg(dir.path(), "zero.tga");
    let mut header = vec![0u8; 18];
    header[2] = 2; // uncompressed true colour
    header[12..14].copy_from_slice(&0u16.to_le_bytes());
    header[14..16].copy_from_slice(&4u16.to_le_bytes());
    header[16] = 32;
    std::fs::write(&tga, &header).unwrap();
    let (code, _, err) = texforge(&["info", &tga]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("zero.tga") && err.trim_end().lines().count() == 1, "{err}");
    assert!(!files_in(dir.path()).contains(&"out.png".to_string()));
}

#[test]
fn dimensions_over_the_limits() {
    let dir = tempfile::tempdir().unwrap();
    let good = good_png(dir.path());
    let out = arg(dir.path(), "out.png");
    assert_fails(&["convert", &good, "-o", &out, "--max-side", "64"], 1, "good.png", "64 texels per side");
    assert_fails(&["convert", &good, "-o", &out, "--max-pixels", "5000"], 1, "good.png", "--max-pixels");
    assert_fails(&["convert", &good, "-o", &out, "--max-bytes", "1000"], 1, "good.png", "--max-bytes");
    // a decompression bomb: a header claiming 30000 x 30000 RGBA (13 GiB as f32), refused before decoding
    let bomb = arg(dir.path(), "bomb.png");
    std::fs::write(&bomb, png_header_only(30000, 30000)).unwrap();
    assert_fails(&["info", &bomb, "--max-bytes", "8G"], 1, "bomb.png", "over the limit");
    let huge = arg(dir.path(), "huge.png");
    std::fs::write(&huge, png_header_only(40000, 8)).unwrap();
    assert_fails(&["info", &huge], 1, "huge.png", "32768 texels per side");
    assert!(!files_in(dir.path()).contains(&"out.png".to_string()));
}

#[test]
fn a_job_that_needs_more_memory_than_max_bytes_is_refused_before_decoding() {
    let dir = tempfile::tempdir().unwrap();
    // a 16384^2 RGBA8 header: the 8-bit chain needs 0.5x of its 4 GiB as f32 (2 GiB) and the file
    let big = arg(dir.path(), "big.png");
    std::fs::write(&big, png_header_only(16384, 16384)).unwrap();
    let out = arg(dir.path(), "out.ktx2");
    let (code, _, err) = texforge(&["mip", &big, "-o", &out, "--max-bytes", "1G"]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("big.png") && err.contains("the mip job needs about 2.0 GiB") && err.contains("--max-bytes"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    let (code, _, err) = texforge(&["convert", &big, "-o", &out, "--max-bytes", "1G"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("the convert job needs about 1.2 GiB"), "{err}");
    // the f32 path of the same file (a rip chain: KTX2 refuses it, so to EXR) needs 3x its 4 GiB
    let exr = arg(dir.path(), "out.exr");
    let (code, _, err) = texforge(&["mip", &big, "-o", &exr, "--max-bytes", "8G"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("the mip job needs about 12.0 GiB") && err.contains("f32 path"), "{err}");
    // with the default (three quarters of this machine's memory, at least 2 GiB) the job starts,
    // and the missing data stops it
    let (code, _, err) = texforge(&["mip", &big, "-o", &out]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("cannot decode") && !err.contains("over the limit"), "{err}");
    assert!(!files_in(dir.path()).iter().any(|f| f.starts_with("out")));
}

#[test]
fn unknown_extensions() {
    let dir = tempfile::tempdir().unwrap();
    let good = good_png(dir.path());
    let odd = arg(dir.path(), "picture.xyz");
    std::fs::copy(&good, &odd).unwrap(); // a PNG, found by its signature
    let (code, out, _) = texforge(&["info", &odd]);
    assert_eq!(code, 0);
    assert!(out.contains("PNG"));
    let unknown = arg(dir.path(), "data.xyz");
    std::fs::write(&unknown, b"no magic number here").unwrap();
    assert_fails(&["info", &unknown], 1, "data.xyz", "unknown extension '.xyz'");
    let out = arg(dir.path(), "out.bmp");
    assert_fails(&["convert", &good, "-o", &out], 2, "out.bmp", "unknown extension '.bmp'");
    assert!(!files_in(dir.path()).contains(&"out.bmp".to_string()));
}

#[test]
fn output_folder_missing() {
    let dir = tempfile::tempdir().unwrap();
    let good = good_png(dir.path());
    let out = arg(dir.path(), "no/such/folder/out.png");
    assert_fails(&["convert", &good, "-o", &out], 2, "out.png", "does not exist");
    assert_eq!(files_in(dir.path()), ["good.png"]);
}

#[test]
fn bad_arguments_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let good = good_png(dir.path());
    let out = arg(dir.path(), "out.png");
    assert_fails(
        &["convert", &good, "-o", &out, "--format", "12"],
        2,
        "--format must be 8 or 16 for PNG output",
        "got '12'",
    );
    let (code, _, err) = texforge(&["convert", &good]);
    assert_eq!(code, 2, "{err}");
    let (code, _, _) = texforge(&["convert", &good, "-o", &out, "--nonfinite", "maybe"]);
    assert_eq!(code, 2);
    assert_eq!(files_in(dir.path()), ["good.png"]);
}

#[test]
fn convert_png_to_png_16_and_info() {
    let dir = tempfile::tempdir().unwrap();
    let good = good_png(dir.path());
    let out = arg(dir.path(), "out16.png");
    let (code, _, err) = texforge(&["convert", &good, "-o", &out, "--format", "16"]);
    assert_eq!(code, 0, "{err}");
    let (code, json, _) = texforge(&["info", &out, "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["width"], 100);
    assert_eq!(v["height"], 60);
    assert_eq!(v["bits_per_channel"], 16);
    assert_eq!(v["encoding"], "RGBA16");
    assert_eq!(files_in(dir.path()), ["good.png", "out16.png"]);
}

#[test]
fn nonfinite_floats_are_refused_or_repaired() {
    use texforge::image::{Image, Texture};
    use texforge::io::{self, Encoding, NonFinite, ReadOptions};
    let dir = tempfile::tempdir().unwrap();
    let mut img = Image::from_fn(4, 3, 3, |x, y, c| (x + y + c as u32) as f32 * 0.25);
    img.texel_mut(2, 1)[1] = f32::NAN;
    img.texel_mut(3, 2)[0] = f32::INFINITY;
    img.texel_mut(0, 2)[2] = f32::NEG_INFINITY;
    let input = arg(dir.path(), "nan.exr");
    io::write(&input, &Texture::single(img), Encoding::Exr { half: false }).unwrap();
    let out = arg(dir.path(), "out.exr");
    assert_fails(
        &["convert", &input, "-o", &out],
        1,
        "nan.exr",
        "3 non-finite value(s) (NaN or Inf), first at texel (2, 1) channel 1",
    );
    assert_eq!(files_in(dir.path()), ["nan.exr"]);
    // the way out, by its flag on the command line, by its option name in the library
    assert_fails(&["convert", &input, "-o", &out], 1, "nan.exr", "(use --nonfinite clamp|zero to repair them)");
    let e = io::read(&input, &ReadOptions::default()).unwrap_err();
    let texforge::Error::InvalidInput(reason) = e.cause() else { panic!("{e:?}") };
    assert_eq!(reason.hint().map(|h| h.parameter), Some("nonfinite"));
    assert!(!e.to_string().contains("--"), "the library names no flags: {e}");

    let (code, json, _) = texforge(&["info", &input, "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!((v["nan_count"].as_u64(), v["inf_count"].as_u64()), (Some(1), Some(2)));

    let allow = ReadOptions { nonfinite: NonFinite::Allow, ..Default::default() };
    // clamp: +Inf at (3, 2) channel 0 becomes that channel's largest finite value,
    // (x + y + 0) / 4 at x + y = 4: 1.0; -Inf at (0, 2) channel 2 its smallest, (0 + 0 + 2) / 4
    for (mode, nan, inf, neg_inf) in [("clamp", 0.0, 1.0, 0.5), ("zero", 0.0, 0.0, 0.0)] {
        let (code, _, err) = texforge(&["convert", &input, "-o", &out, "--nonfinite", mode, "--format", "float"]);
        assert_eq!(code, 0, "{err}");
        let back = io::read(&out, &allow).unwrap();
        let b = back.texture.base();
        assert_eq!(b.texel(2, 1)[1], nan, "{mode}");
        assert_eq!(b.texel(3, 2)[0], inf, "{mode}");
        assert_eq!(b.texel(0, 2)[2], neg_inf, "{mode}");
        assert_eq!(b.texel(1, 1)[0], 0.5, "{mode}: finite values untouched");
    }
}
