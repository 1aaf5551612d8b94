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
