//! Block compression: each codec within a stated error of the original on a
//! smooth image and on noise, any size (padding never leaks), the same bytes
//! on any thread count, and the measures against closed forms.

use super::*;
use crate::image::{AlphaMode, ColorSpace, Image, Semantic};

/// A smooth image: sines of a period of 48 texels, the channels a little
/// out of phase (as colour channels correlate), values in [0.05, 0.95].
fn smooth(w: u32, h: u32, c: u8) -> Image {
    let mut img = Image::new(w, h, c);
    img.alpha = if c == 4 { AlphaMode::Straight } else { AlphaMode::None };
    for y in 0..h {
        for x in 0..w {
            for k in 0..c as usize {
                let (u, v) = (x as f32 / 48.0, y as f32 / 48.0);
                let t = 0.5 + 0.45 * ((u + k as f32 * 0.15) * std::f32::consts::TAU).sin() * (v * 0.7 + 0.3).cos();
                img.data_mut()[((y * w + x) as usize) * c as usize + k] = t;
            }
        }
    }
    img
}

fn psnr(codec: Codec, img: &Image, srgb: bool) -> f64 {
    let blocks = compress(img, codec, Quality::Normal, srgb);
    let back = decompress(&blocks, img.width(), img.height(), codec, srgb, img.channels() == 4).expect("sizes");
    let c = match codec {
        Codec::Bc4 => 1,
        Codec::Bc5 => 2,
        _ => img.channels().min(4),
    };
    measure(img, &back, c, false).psnr_db
}

#[test]
fn every_ldr_codec_keeps_a_smooth_image_within_its_bound() {
    // PSNR floors 3 dB under what this encoder gave (41.1, 42.0, 47.6, 47.6, 48.0 dB): BC1's
    // RGB565 endpoints and 4 levels, BC3 the same plus 8-level alpha, BC4 and BC5 8 levels of
    // one channel from 8-bit endpoints, BC7 the finest
    let mut got = vec![];
    for (codec, c, floor) in [
        (Codec::Bc1, 3, 38.0),
        (Codec::Bc3, 4, 39.0),
        (Codec::Bc4, 1, 44.0),
        (Codec::Bc5, 2, 44.0),
        (Codec::Bc7, 4, 45.0),
    ] {
        let img = smooth(64, 48, c);
        let p = psnr(codec, &img, false);
        assert!(p > floor, "{codec:?}: PSNR {p:.2} dB, expected above {floor}");
        got.push(p);
    }
    assert!(got[4] > got[0] + 3.0, "BC7 well above BC1: {got:?}");
    // a longer search does no worse
    let img = smooth(64, 48, 4);
    let at = |q| {
        let back = decompress(&compress(&img, Codec::Bc7, q, false), 64, 48, Codec::Bc7, false, true).unwrap();
        measure(&img, &back, 4, false).psnr_db
    };
    assert!(at(Quality::Best) >= at(Quality::Fast) - 0.05, "{} {}", at(Quality::Best), at(Quality::Fast));
}

#[test]
fn srgb_formats_encode_the_curve_and_decode_it_back() {
    let mut img = smooth(32, 32, 4);
    img.color_space = ColorSpace::Srgb;
    // stored through the sRGB curve, the dark values keep more precision than UNORM would
    let p_srgb = psnr(Codec::Bc7, &img, true);
    assert!(p_srgb > 38.0, "{p_srgb}");
    let blocks = compress(&img, Codec::Bc7, Quality::Normal, true);
    let back = decompress(&blocks, 32, 32, Codec::Bc7, true, true).unwrap();
    assert_eq!(back.color_space, ColorSpace::Srgb);
    // the decoded values are linear: near the original linear values, not their sRGB codes
    let d = back.data()[0] - img.data()[0];
    assert!(d.abs() < 0.02, "{d}");
}

#[test]
fn odd_sizes_keep_their_texels_and_padding_never_shows() {
    for (w, h) in [(1, 1), (3, 5), (5, 3), (17, 9), (4, 4), (8, 1)] {
        let img = smooth(w, h, 4);
        for codec in [
            Codec::Bc1,
            Codec::Bc3,
            Codec::Bc4,
            Codec::Bc5,
            Codec::Bc6h,
            Codec::Bc7,
            Codec::Astc { width: 4, height: 4 },
            Codec::Astc { width: 6, height: 6 },
            Codec::Astc { width: 8, height: 8 },
            Codec::Astc { width: 10, height: 5 },
            Codec::Astc { width: 12, height: 12 },
            Codec::Etc2Rgb,
            Codec::Etc2Rgba,
        ] {
            let blocks = compress(&img, codec, Quality::Fast, false);
            let (bx, by) = codec.blocks(w.into(), h.into());
            assert_eq!(blocks.len() as u64, bx * by * codec.block_bytes() as u64, "{codec:?} {w}x{h}");
            let back = decompress(&blocks, w, h, codec, false, true).unwrap();
            assert_eq!((back.width(), back.height()), (w, h));
            let c = back.channels().min(3);
            // (ASTC 12x12 has 0.89 bits a texel: a block spans most of this image's gradients)
            let bound = if codec.block_size().0 > 8 { 0.2 } else { 0.1 };
            for (a, b) in img.data().chunks_exact(4).zip(back.data().chunks_exact(back.channels())) {
                for k in 0..c.min(if codec == Codec::Bc4 { 1 } else { 3 }) {
                    assert!((a[k] - b[k]).abs() < bound, "{codec:?} {w}x{h}: {} vs {}", a[k], b[k]);
                }
            }
        }
    }
    // the wrong number of bytes is refused, not read past
    assert!(decompress(&[0u8; 15], 4, 4, Codec::Bc7, false, true).is_none());
}

#[test]
fn bc6h_keeps_hdr_values_to_a_relative_error() {
    let mut img = smooth(64, 32, 3);
    for v in img.data_mut().iter_mut() {
        // three decades: 0.05 to 50
        *v = 10f32.powf(*v * 3.0 - 1.3);
    }
    let blocks = compress(&img, Codec::Bc6h, Quality::Normal, false);
    let back = decompress(&blocks, 64, 32, Codec::Bc6h, false, false).unwrap();
    let m = measure(&img, &back, 3, true);
    assert!(m.rms_relative < 0.03, "{m:?}");
    // negatives are stored as 0 (UFLOAT)
    let mut neg = Image::new(4, 4, 3);
    neg.data_mut().fill(-2.0);
    let back = decompress(&compress(&neg, Codec::Bc6h, Quality::Fast, false), 4, 4, Codec::Bc6h, false, false).unwrap();
    assert!(back.data().iter().all(|&v| v == 0.0));
}

#[test]
fn the_blocks_are_the_same_bytes_on_any_thread_count() {
    let img = smooth(128, 96, 4);
    let on = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
        pool.install(|| compress(&img, Codec::Bc7, Quality::Fast, true))
    };
    assert_eq!(on(1), on(3));
    let on6 = |n: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
        pool.install(|| compress(&img, Codec::Bc6h, Quality::Fast, false))
    };
    assert_eq!(on6(1), on6(4));
    for codec in [Codec::Astc { width: 6, height: 6 }, Codec::Etc2Rgba] {
        let on = |n: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
            pool.install(|| compress(&img, codec, Quality::Normal, true))
        };
        assert_eq!(on(1), on(3), "{codec:?}");
    }
}

#[test]
fn measures_match_closed_forms() {
    let a = smooth(16, 16, 3);
    // identical: infinite PSNR, no error
    let m = measure(&a, &a, 3, false);
    assert!(m.psnr_db.is_infinite() && m.max_error == 0.0);
    // every value off by 0.01: MSE 1e-4, PSNR 40 dB
    let mut b = a.clone();
    b.data_mut().iter_mut().for_each(|v| *v += 0.01);
    let m = measure(&a, &b, 3, false);
    assert!((m.psnr_db - 40.0).abs() < 1e-3 && (m.max_error - 0.01).abs() < 1e-6, "{m:?}");
    // normal maps: +Z against a normal tilted by 30 degrees about Y, stored n * 0.5 + 0.5
    let mut flat = Image::new(2, 2, 3);
    flat.semantic = Semantic::NormalMap;
    let mut tilted = flat.clone();
    let t = 30f32.to_radians();
    for px in flat.data_mut().chunks_exact_mut(3) {
        px.copy_from_slice(&[0.5, 0.5, 1.0]);
    }
    for px in tilted.data_mut().chunks_exact_mut(3) {
        px.copy_from_slice(&[t.sin() * 0.5 + 0.5, 0.5, t.cos() * 0.5 + 0.5]);
    }
    let m = measure(&flat, &tilted, 3, false);
    assert!((m.mean_angle_deg - 30.0).abs() < 1e-3 && (m.max_angle_deg - 30.0).abs() < 1e-3, "{m:?}");
    // two channels (BC5): z rebuilt from x and y gives the same angle
    let mut xy = Image::new(2, 2, 2);
    for px in xy.data_mut().chunks_exact_mut(2) {
        px.copy_from_slice(&[t.sin() * 0.5 + 0.5, 0.5]);
    }
    let m = measure(&flat, &xy, 2, false);
    assert!((m.mean_angle_deg - 30.0).abs() < 1e-3, "{m:?}");
}

#[test]
fn bc4_and_bc5_take_the_stored_channels_whatever_the_alpha_mode() {
    // a two-channel image flagged gray + alpha: BC5 still stores channel 0 and channel 1
    let mut img = smooth(16, 16, 2);
    img.alpha = AlphaMode::Straight;
    for px in img.data_mut().chunks_exact_mut(2) {
        px[1] = 1.0 - px[0];
    }
    let back =
        decompress(&compress(&img, Codec::Bc5, Quality::Normal, false), 16, 16, Codec::Bc5, false, false).unwrap();
    for (a, b) in img.data().chunks_exact(2).zip(back.data().chunks_exact(2)) {
        assert!((a[0] - b[0]).abs() < 0.02 && (a[1] - b[1]).abs() < 0.02, "{a:?} {b:?}");
    }
}

#[test]
fn astc_and_etc2_keep_a_smooth_image_within_their_bounds() {
    // PSNR floors 3 dB under what these encoders gave on this image (ASTC 4x4, 6x6, 8x8,
    // 10x10, 12x12 at 8, 3.56, 2, 1.28 and 0.89 bits a texel: 47.9, 42.8, 38.3, 35.4, 32.6 dB;
    // ETC2 RGBA 46.9, RGB 46.6; sRGB ASTC 4x4 47.0, ETC2 RGBA 45.1): fewer bits, lower floors
    let img = smooth(64, 48, 4);
    let mut got = vec![];
    for (codec, floor) in [
        (Codec::Astc { width: 4, height: 4 }, 44.9),
        (Codec::Astc { width: 6, height: 6 }, 39.8),
        (Codec::Astc { width: 8, height: 8 }, 35.3),
        (Codec::Astc { width: 10, height: 10 }, 32.4),
        (Codec::Astc { width: 12, height: 12 }, 29.6),
        (Codec::Etc2Rgba, 43.9),
    ] {
        let p = psnr(codec, &img, false);
        assert!(p > floor, "{codec:?}: PSNR {p:.2} dB, expected above {floor}");
        got.push(p);
    }
    assert!(got[..5].is_sorted_by(|a, b| a > b), "more bits a texel, less error: {got:?}");
    let rgb = smooth(64, 48, 3);
    let p = psnr(Codec::Etc2Rgb, &rgb, false);
    assert!(p > 43.6, "ETC2 RGB: {p:.2} dB");
    // sRGB: decoded back to linear values near the originals
    let mut s = img.clone();
    s.color_space = ColorSpace::Srgb;
    for (codec, floor) in [(Codec::Astc { width: 4, height: 4 }, 44.0), (Codec::Etc2Rgba, 42.0)] {
        let p = psnr(codec, &s, true);
        assert!(p > floor, "{codec:?} sRGB: {p:.2} dB");
    }
}

/// Two ASTC decoders that share no code, Arm's (the encoder's own) and
/// texture2ddecoder's (the one texforge measures with), agree on every texel
/// of every block size within one 8-bit code (the LDR decode rounds from
/// 16-bit interpolation to 8 bits).
#[test]
fn the_astc_decoder_agrees_with_arms() {
    use ctt_astcenc as astcenc;
    let img = smooth(37, 23, 4);
    // every 2D block size ASTC has
    for (bw, bh) in [
        (4u8, 4u8),
        (5, 4),
        (5, 5),
        (6, 5),
        (6, 6),
        (8, 5),
        (8, 6),
        (8, 8),
        (10, 5),
        (10, 6),
        (10, 8),
        (10, 10),
        (12, 10),
        (12, 12),
    ] {
        for quality in [Quality::Fast, Quality::Normal] {
            let codec = Codec::Astc { width: bw, height: bh };
            let blocks = compress(&img, codec, quality, false);
            let ours = decompress(&blocks, 37, 23, codec, false, true).unwrap();
            let config = astcenc::config_init(
                astcenc::Profile::Ldr,
                bw.into(),
                bh.into(),
                1,
                astcenc::Preset::Fast,
                astcenc::Flags::DECOMPRESS_ONLY,
            )
            .unwrap();
            let mut context = astcenc::Context::new(&config).unwrap();
            let mut texels = vec![0u8; 37 * 23 * 4];
            let mut data = texels.as_mut_ptr().cast::<std::ffi::c_void>();
            let mut out = astcenc::bindings::astcenc_image {
                dim_x: 37,
                dim_y: 23,
                dim_z: 1,
                data_type: astcenc::bindings::astcenc_type_ASTCENC_TYPE_U8,
                data: &raw mut data,
            };
            context.decompress(&blocks, &mut out, astcenc::Swizzle::IDENTITY).unwrap();
            let worst =
                ours.data().iter().zip(&texels).map(|(&a, &b)| (a * 255.0 - f32::from(b)).abs()).fold(0f32, f32::max);
            assert!(worst <= 1.0 + 1e-3, "ASTC {bw}x{bh} {quality:?}: decoders differ by {worst} codes");
        }
    }
}
