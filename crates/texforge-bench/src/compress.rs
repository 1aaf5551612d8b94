//! Block compression: for each format and quality, Mpixel/s on one thread
//! and all, and the error the way the texture is used (`compress::measure`:
//! colour PSNR and max error in linear light, normal angles, HDR relative
//! error), on a photograph-like albedo, a normal map and an HDR sky. Peers
//! (`ktx`, `basisu`, `nvcompress`, `compressonatorcli`) are looked for on
//! PATH and named where found.

use super::{BenchConfig, Table, on_threads, sig, time_best};
use texforge::compress::{Codec, Quality, compress, decompress, measure};
use texforge::image::{AlphaMode, ColorSpace, Image, Semantic, srgb};

/// An `n x n` photograph-like sRGB albedo (the end-to-end bench's value noise and grain), opaque RGB.
fn albedo(n: u32) -> Image {
    let codes = super::e2e::photo(n);
    let mut img = Image::new(n, n, 3);
    img.color_space = ColorSpace::Srgb;
    img.alpha = AlphaMode::None;
    for (px, c) in img.data_mut().chunks_exact_mut(3).zip(codes.chunks_exact(4)) {
        for k in 0..3 {
            px[k] = srgb::decode_u8(c[k]);
        }
    }
    img
}

/// An `n x n` tangent-space normal map (n * 0.5 + 0.5) of a terrain-like height field.
fn normal_map(n: u32) -> Image {
    let mut height = Image::new(n, n, 1);
    for (i, v) in height.data_mut().iter_mut().enumerate() {
        *v = super::e2e::octaves(i as u32 % n, i as u32 / n, 9) as f32;
    }
    let mut params = texforge::normal::NormalParams::new(texforge::normal::Operator::Sobel);
    // slopes of a few tens of degrees at most, as a terrain or stone map has
    params.scale = 8.0;
    let normals = texforge::normal::normals(&height, &params);
    let mut stored = Image::new(n, n, 3);
    for (o, v) in stored.data_mut().iter_mut().zip(normals.data()) {
        *o = v * 0.5 + 0.5;
    }
    stored.semantic = Semantic::NormalMap;
    stored.alpha = AlphaMode::None;
    stored
}

fn peers() -> String {
    let path = std::env::var_os("PATH").unwrap_or_default();
    let found: Vec<&str> = ["ktx", "basisu", "nvcompress", "compressonatorcli"]
        .into_iter()
        .filter(|tool| std::env::split_paths(&path).any(|d| d.join(tool).is_file()))
        .collect();
    if found.is_empty() {
        "none of ktx, basisu, nvcompress or compressonatorcli is on PATH here, so no peer rows".into()
    } else {
        format!("on PATH: {} (not yet timed side by side)", found.join(", "))
    }
}

#[must_use]
pub fn run(cfg: &BenchConfig) -> Vec<Table> {
    let n = if cfg.quick { 64 } else { 1024 };
    let (photo, normals, sky) = (albedo(n), normal_map(n), super::e2e::panorama(n / 2));
    let mut table = Table::new(
        "Block compression: speed against error",
        format!(
            "Inputs made here: a {n}² photograph-like sRGB albedo (value noise at five octaves and grain, as the end-to-end bench's), a {n}² normal map of a terrain-like height field (Sobel), and a {}x{} HDR sky (noise over three decades and a sun 20000 times brighter, as the end-to-end bench's panorama). Encoder: intel_tex_2 (Intel's ISPC kernels, the CPU's widest instruction set); decoder: bcdec_rs. Mpixel/s: `compress::compress` of the whole image (bands of block rows in parallel), best of {} runs; all threads = {}. Error of the decoded image against the input: colour PSNR and largest error in linear light (of values clamped to [0, 1]), normal maps the mean and largest angle between normals (BC5's z rebuilt), HDR the RMS relative error. BC1, BC3, BC4 and BC5 have one setting (quality does not apply). Peers: {}.",
            n,
            n / 2,
            if cfg.quick { 1 } else { 3 },
            cfg.threads,
            peers()
        ),
        &["texture", "format", "quality", "1 thread Mpixel/s", "all threads Mpixel/s", "error", "max error"],
    );
    let reps = if cfg.quick { 1 } else { 3 };
    let cases: Vec<(&str, &Image, Codec, bool, Vec<Quality>)> = vec![
        ("albedo", &photo, Codec::Bc1, true, vec![Quality::Normal]),
        ("albedo", &photo, Codec::Bc3, true, vec![Quality::Normal]),
        ("albedo", &photo, Codec::Bc7, true, vec![Quality::Fast, Quality::Normal, Quality::Best]),
        ("normal map", &normals, Codec::Bc5, false, vec![Quality::Normal]),
        ("normal map", &normals, Codec::Bc7, false, vec![Quality::Fast, Quality::Normal]),
        ("HDR sky", &sky, Codec::Bc6h, false, vec![Quality::Fast, Quality::Normal, Quality::Best]),
    ];
    for (name, img, codec, srgb_curve, qualities) in cases {
        // BC5 holds the normal map's x and y
        let src = if codec == Codec::Bc5 {
            let mut s = Image::new(img.width(), img.height(), 2);
            for (o, t) in s.data_mut().chunks_exact_mut(2).zip(img.data().chunks_exact(3)) {
                o.copy_from_slice(&t[..2]);
            }
            s.semantic = Semantic::NormalMap;
            s
        } else {
            img.clone()
        };
        for q in qualities {
            let px = f64::from(src.width()) * f64::from(src.height());
            let time = |threads| {
                on_threads(threads, || {
                    time_best(if q == Quality::Best { 1 } else { reps }, || compress(&src, codec, q, srgb_curve))
                })
            };
            let (one, blocks) = time(1);
            let (all, _) = time(cfg.threads);
            let back = decompress(&blocks, src.width(), src.height(), codec, srgb_curve, false).expect("sizes");
            let hdr = codec == Codec::Bc6h;
            let m = measure(img, &back, back.channels(), hdr);
            let (error, max) = if img.semantic == Semantic::NormalMap {
                (format!("mean {}°", sig(m.mean_angle_deg, 3)), format!("{}°", sig(m.max_angle_deg, 3)))
            } else if hdr {
                (format!("RMS relative {}", sig(m.rms_relative, 3)), sig(m.max_error, 3))
            } else {
                (format!("PSNR {} dB", sig(m.psnr_db, 3)), sig(m.max_error, 3))
            };
            let format = match (codec, srgb_curve) {
                (Codec::Bc1, true) => "bc1-srgb",
                (Codec::Bc3, true) => "bc3-srgb",
                (Codec::Bc7, true) => "bc7-srgb",
                (Codec::Bc7, false) => "bc7",
                (Codec::Bc5, _) => "bc5",
                (Codec::Bc6h, _) => "bc6h",
                _ => "bc",
            };
            let quality = match (codec, q) {
                (Codec::Bc1 | Codec::Bc3 | Codec::Bc4 | Codec::Bc5, _) => "-",
                (_, Quality::Fast) => "fast",
                (_, Quality::Normal) => "normal",
                (_, Quality::Best) => "best",
            };
            table.row(vec![
                name.into(),
                format.into(),
                quality.into(),
                sig(px / one / 1e6, 3),
                sig(px / all / 1e6, 3),
                error,
                max,
            ]);
        }
    }
    vec![table]
}
