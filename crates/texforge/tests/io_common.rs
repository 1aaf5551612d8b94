//! PNG / JPEG / TGA / HDR: every channel layout round-trips bit-exactly
//! through texforge's reader and writer; the other codecs decode to the values
//! the image crate's own encoder wrote.

use std::path::Path;

use texforge::image::{AlphaMode, ColorSpace, Image, Semantic, Texture, srgb};
use texforge::io::{self, Encoding, ReadOptions};

/// Deterministic pseudo-random codes.
fn codes(n: usize, seed: u32) -> Vec<u32> {
    let mut s = seed.wrapping_mul(747_796_405).wrapping_add(2_891_336_453);
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s
        })
        .collect()
}

fn image_from_codes(w: u32, h: u32, c: u8, bits: u8, space: ColorSpace, raw: &[u32]) -> Image {
    let max = if bits == 8 { 255 } else { 65535 };
    let alpha = c == 2 || c == 4;
    let data = raw
        .iter()
        .enumerate()
        .map(|(i, &r)| {
            let code = r % (max + 1);
            let is_alpha = alpha && i % c as usize == c as usize - 1;
            match (space, bits, is_alpha) {
                (ColorSpace::Srgb, 8, false) => srgb::decode_u8(code as u8),
                (ColorSpace::Srgb, 16, false) => srgb::decode_u16(code as u16),
                _ => code as f32 / max as f32,
            }
        })
        .collect();
    let mut img = Image::from_vec(w, h, c, data);
    img.color_space = space;
    if space == ColorSpace::Linear {
        // linear PNG codes are data (colour is written with the sRGB curve)
        img.semantic = Semantic::Data;
    }
    img
}

#[test]
fn png_round_trips_every_layout_and_depth_bit_exactly() {
    let dir = tempfile::tempdir().unwrap();
    for bits in [8u8, 16] {
        for c in 1..=4u8 {
            for space in [ColorSpace::Srgb, ColorSpace::Linear] {
                let (w, h) = (13, 7);
                let img = image_from_codes(w, h, c, bits, space, &codes((w * h) as usize * c as usize, c as u32));
                let p = dir.path().join(format!("t{bits}-{c}-{space:?}.png"));
                io::write(&p, &Texture::single(img.clone()), Encoding::Png { bits }).unwrap();
                let opts = ReadOptions { assume: Some(space), ..Default::default() };
                let back = io::read(&p, &opts).unwrap();
                assert_eq!(back.source.bits_per_channel, bits);
                let b = back.texture.base();
                assert_eq!((b.width(), b.height(), b.channels()), (w, h, c as usize));
                assert_eq!(b.data(), img.data(), "{bits}-bit {c} channels {space:?}");
                // and the file bytes are stable: write what was read, get the same file
                let p2 = dir.path().join("again.png");
                io::write(&p2, &back.texture, Encoding::Png { bits }).unwrap();
                assert_eq!(std::fs::read(&p).unwrap(), std::fs::read(&p2).unwrap());
            }
        }
    }
}

#[test]
fn png_rows_decoded_in_bands_are_the_codes_written() {
    // io::read decodes a PNG's rows in bands of about 1 MiB: 700 x 401 RGBA16 rows (5600 bytes)
    // make bands of 187 rows and a last one of 27, gray16 and RGB8 one band each
    let dir = tempfile::tempdir().unwrap();
    for (bits, c) in [(16u8, 4u8), (16, 1), (8, 3)] {
        for space in [ColorSpace::Srgb, ColorSpace::Linear] {
            let (w, h) = (700, 401);
            let img = image_from_codes(w, h, c, bits, space, &codes((w * h) as usize * c as usize, 7 + c as u32));
            let p = dir.path().join(format!("big{bits}-{c}-{space:?}.png"));
            io::write(&p, &Texture::single(img.clone()), Encoding::Png { bits }).unwrap();
            let opts = ReadOptions { assume: Some(space), ..Default::default() };
            let back = io::read(&p, &opts).unwrap();
            assert!(back.texture.base().data() == img.data(), "{bits}-bit {c} channels {space:?}");
        }
    }
}

#[test]
fn png_8bit_codes_are_the_srgb_codes() {
    // An independent check of the encoder: linear 0.5 is sRGB code 188 (0.7354 * 255).
    let dir = tempfile::tempdir().unwrap();
    let mut img = Image::from_vec(2, 1, 3, vec![0.5, 0.0, 1.0, 0.215_860_5, 0.5, 0.5]);
    img.color_space = ColorSpace::Srgb;
    let p = dir.path().join("half.png");
    io::write(&p, &Texture::single(img), Encoding::Png { bits: 8 }).unwrap();
    let raw = image::open(&p).unwrap().to_rgb8().into_raw();
    assert_eq!(raw, vec![188, 0, 255, 128, 188, 188]);
}

#[test]
fn premultiplied_images_are_written_straight() {
    let dir = tempfile::tempdir().unwrap();
    let mut img = Image::from_vec(1, 1, 4, vec![0.25, 0.125, 0.0, 0.5]);
    img.alpha = AlphaMode::Premultiplied;
    let p = dir.path().join("pm.png");
    io::write(&p, &Texture::single(img), Encoding::Png { bits: 8 }).unwrap();
    // straight colour (0.5, 0.25, 0), sRGB-encoded: round(255 * (1.055 v^(1/2.4) - 0.055))
    let code = |v: f64| (255.0 * (1.055 * v.powf(1.0 / 2.4) - 0.055)).round() as u8;
    let raw = image::open(&p).unwrap().to_rgba8().into_raw();
    assert_eq!(raw, vec![code(0.5), code(0.25), 0, 128]);
}

fn write_with_image_crate(path: &Path, img: &image::DynamicImage) {
    img.save(path).unwrap();
}

#[test]
fn tga_decodes_to_the_codes_written() {
    let dir = tempfile::tempdir().unwrap();
    let raw: Vec<u8> = codes(9 * 5 * 4, 3).into_iter().map(|c| c as u8).collect();
    let src = image::RgbaImage::from_raw(9, 5, raw.clone()).unwrap();
    let p = dir.path().join("x.tga");
    write_with_image_crate(&p, &image::DynamicImage::ImageRgba8(src));
    let back = io::read(&p, &ReadOptions { assume: Some(ColorSpace::Linear), ..Default::default() }).unwrap();
    let got: Vec<u8> = back.texture.base().data().iter().map(|&v| (v * 255.0).round() as u8).collect();
    assert_eq!(got, raw);
    assert_eq!(back.source.color_space, ColorSpace::Linear);
    // default: TGA is sRGB colour, alpha linear
    let back = io::read(&p, &ReadOptions::default()).unwrap();
    assert_eq!(back.texture.base().data()[0], srgb::decode_u8(raw[0]));
    assert_eq!(back.texture.base().data()[3], raw[3] as f32 / 255.0);
}

#[test]
fn hdr_decodes_linear_float() {
    let dir = tempfile::tempdir().unwrap();
    // RGBE holds 8-bit mantissas with a shared exponent: powers of two are exact
    let vals = vec![1.0f32, 0.5, 0.25, 1024.0, 2.0, 0.0, 0.0, 0.0, 0.0];
    let src = image::Rgb32FImage::from_raw(3, 1, vals.clone()).unwrap();
    let p = dir.path().join("x.hdr");
    write_with_image_crate(&p, &image::DynamicImage::ImageRgb32F(src));
    let back = io::read(&p, &ReadOptions::default()).unwrap();
    assert!(back.source.float);
    assert_eq!(back.source.color_space, ColorSpace::Linear);
    let got = back.texture.base().data();
    assert_eq!(got[0..3], vals[0..3]);
    assert_eq!(got[6..9], vals[6..9]);
    assert!((got[3] - 1024.0).abs() < 1e-3 && got[5] == 0.0);
}

#[test]
fn jpeg_of_a_flat_colour_decodes_to_that_colour() {
    let dir = tempfile::tempdir().unwrap();
    let src = image::RgbImage::from_pixel(16, 16, image::Rgb([200, 100, 50]));
    let p = dir.path().join("x.jpg");
    write_with_image_crate(&p, &image::DynamicImage::ImageRgb8(src));
    let back = io::read(&p, &ReadOptions::default()).unwrap();
    assert_eq!(back.source.format, io::FileFormat::Jpeg);
    let px = back.texture.base().texel(8, 8);
    for (v, code) in px.iter().zip([200u8, 100, 50]) {
        let got = srgb::encode_u8(*v);
        assert!(got.abs_diff(code) <= 2, "{got} vs {code}");
    }
}

// --- Reader, read_bytes, encode: one decoder behind every entry point ----------

/// One small file of each format, as (file name, bytes): texforge writes PNG,
/// OpenEXR and KTX2, the image crate TGA, HDR and JPEG.
fn one_of_each(dir: &Path) -> Vec<(&'static str, Vec<u8>, io::FileFormat)> {
    use io::FileFormat as F;
    let raw = codes(6 * 4 * 4, 21);
    let img = image_from_codes(6, 4, 4, 8, ColorSpace::Srgb, &raw);
    let t = Texture::single(img);
    let mut files = vec![
        ("a.png", io::encode(&t, Encoding::Png { bits: 8 }).unwrap(), F::Png),
        ("a.exr", io::encode(&t, Encoding::Exr { half: true }).unwrap(), F::Exr),
        ("a.ktx2", io::encode(&t, Encoding::Ktx2(io::PixelFormat::R8G8B8A8_SRGB)).unwrap(), F::Ktx2),
    ];
    let rgba: Vec<u8> = raw.iter().map(|&c| c as u8).collect();
    let by_image_crate = [
        ("a.tga", image::DynamicImage::ImageRgba8(image::RgbaImage::from_raw(6, 4, rgba).unwrap()), F::Tga),
        (
            "a.hdr",
            image::DynamicImage::ImageRgb32F(
                image::Rgb32FImage::from_raw(2, 1, vec![0.5, 1.0, 2.0, 4.0, 0.25, 8.0]).unwrap(),
            ),
            F::Hdr,
        ),
        (
            "a.jpg",
            image::DynamicImage::ImageRgb8(image::RgbImage::from_pixel(8, 8, image::Rgb([200, 100, 50]))),
            F::Jpeg,
        ),
    ];
    for (name, dynamic, format) in by_image_crate {
        let p = dir.join(name);
        write_with_image_crate(&p, &dynamic);
        files.push((name, std::fs::read(&p).unwrap(), format));
    }
    files
}

#[test]
fn read_read_bytes_and_reader_decode_the_same_bytes_alike() {
    let dir = tempfile::tempdir().unwrap();
    let opts = ReadOptions::default();
    for (name, bytes, format) in one_of_each(dir.path()) {
        let p = dir.path().join(name);
        std::fs::write(&p, &bytes).unwrap();
        let from_file = io::read(&p, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
        let from_reader = io::Reader::new(std::io::Cursor::new(&bytes)).with_format(format).read(&opts).unwrap();
        assert_eq!(from_file.texture, from_reader.texture, "{name}");
        assert_eq!(from_file.source, from_reader.source, "{name}");
        assert_eq!(from_file.source.format, format, "{name}");
        if format != io::FileFormat::Tga {
            let from_bytes = io::read_bytes(&bytes, &opts).unwrap();
            assert_eq!(from_file.texture, from_bytes.texture, "{name}");
            assert_eq!(from_file.source, from_bytes.source, "{name}");
            let guessed = io::Reader::new(std::io::Cursor::new(&bytes)).with_guessed_format().unwrap();
            assert_eq!(guessed.format(), Some(format), "{name}");
            assert_eq!(guessed.read(&opts).unwrap().texture, from_file.texture, "{name}");
        }
    }
}

#[test]
fn formats_are_guessed_from_magic_bytes_and_the_position_is_kept() {
    use std::io::{Cursor, Read, Seek, SeekFrom};
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes, format) in one_of_each(dir.path()) {
        // the reader starts mid-stream (a file inside a larger one): guessing reads from there and rewinds
        let mut data = b"prefix".to_vec();
        data.extend_from_slice(&bytes);
        let mut cursor = Cursor::new(data);
        cursor.seek(SeekFrom::Start(6)).unwrap();
        let reader = io::Reader::new(cursor).with_guessed_format().unwrap();
        let expected = if format == io::FileFormat::Tga { None } else { Some(format) };
        assert_eq!(reader.format(), expected, "{name}");
        // TGA has no magic number: a stated format stays when guessing finds none
        let mut cursor = Cursor::new(bytes.clone());
        let kept = io::Reader::new(&mut cursor).with_format(io::FileFormat::Tga).with_guessed_format().unwrap();
        assert_eq!(kept.format(), Some(format), "{name}");
        let mut rest = vec![];
        cursor.read_to_end(&mut rest).unwrap();
        assert_eq!(rest, bytes, "{name}: the position is restored");
    }
}

#[test]
fn an_unknown_format_is_a_clear_error_without_a_path() {
    use texforge::Error;
    let opts = ReadOptions::default();
    let garbage = b"definitely not an image".to_vec();
    let e = io::read_bytes(&garbage, &opts).unwrap_err();
    assert!(matches!(e, Error::Unsupported(_)), "{e:?}");
    assert!(e.to_string().contains("unknown format") && e.to_string().contains("no format was given"), "{e}");
    assert!(e.path().is_none(), "errors on memory name no file: {e}");
    // a stated format whose magic number is missing
    let e = io::Reader::new(std::io::Cursor::new(&garbage)).with_format(io::FileFormat::Png).read(&opts).unwrap_err();
    assert!(matches!(e, Error::Decode(_)) && e.to_string().contains("not a PNG file"), "{e}");
    // empty input
    let e = io::read_bytes(&[], &opts).unwrap_err();
    assert!(matches!(e, Error::Decode(_)) && e.to_string().contains("empty"), "{e}");
    // from a file, the same errors name it
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.png");
    std::fs::write(&p, &garbage).unwrap();
    let e = io::read(&p, &opts).unwrap_err();
    assert_eq!(e.path(), Some(p.as_path()));
    assert!(matches!(e.cause(), Error::Decode(_)) && e.to_string().contains("not a PNG file"), "{e}");
    let p = dir.path().join("x.bin");
    std::fs::write(&p, &garbage).unwrap();
    let e = io::read(&p, &opts).unwrap_err();
    assert!(matches!(e.cause(), Error::Unsupported(_)) && e.to_string().contains("unknown extension"), "{e}");
}

#[test]
fn the_encoding_alone_picks_the_codec_and_write_checks_the_extension() {
    use texforge::Error;
    let dir = tempfile::tempdir().unwrap();
    let raw = codes(5 * 3 * 3, 4);
    let t = Texture::single(image_from_codes(5, 3, 3, 16, ColorSpace::Linear, &raw));
    for (name, encoding) in [
        ("o.png", Encoding::Png { bits: 16 }),
        ("o.exr", Encoding::Exr { half: false }),
        ("o.ktx2", Encoding::Ktx2(io::PixelFormat::R16G16B16A16_UNORM)),
    ] {
        let p = dir.path().join(name);
        io::write(&p, &t, encoding).unwrap();
        let bytes = io::encode(&t, encoding).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), bytes, "{name}: write and encode give the same bytes");
        let mut cursor = std::io::Cursor::new(Vec::new());
        io::write_to(&mut cursor, &t, encoding).unwrap();
        assert_eq!(cursor.into_inner(), bytes, "{name}");
        assert_eq!(io::FileFormat::sniff(&bytes), Some(encoding.file_format()), "{name}");
        // an extension that names another format is refused, and nothing is written
        let wrong = dir.path().join(format!("wrong-{name}.tga"));
        let e = io::write(&wrong, &t, encoding).unwrap_err();
        assert!(matches!(e.cause(), Error::Unsupported(_)) && e.path() == Some(wrong.as_path()), "{e}");
        assert!(!wrong.exists());
    }
    // encoder errors name no file; write adds the path
    let e = io::encode(&Texture::mip(vec![t.base().clone(), t.base().clone()]), Encoding::Png { bits: 8 }).unwrap_err();
    assert!(e.path().is_none() && matches!(e, Error::Unsupported(_)), "{e}");
}

#[test]
fn a_streamed_ktx2_write_is_whole_or_absent() {
    let dir = tempfile::tempdir().unwrap();
    let img = Image::from_fn(33, 17, 3, |x, y, c| (x * 3 + y * 5 + c as u32) as f32 / 200.0);
    let t = Texture::single(img);
    let rgba16f = Encoding::Ktx2(io::PixelFormat::R16G16B16A16_SFLOAT);
    // refused metadata: no file, no temporary file
    let bad = dir.path().join("bad.ktx2");
    assert!(io::write_with_metadata(&bad, &t, rgba16f, &[("KTXreserved", "v")]).is_err());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing left behind");
    // the streamed file is the in-memory encoding's bytes
    let good = dir.path().join("good.ktx2");
    io::write(&good, &t, rgba16f).unwrap();
    assert!(std::fs::read(&good).unwrap() == io::encode(&t, rgba16f).unwrap());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}
