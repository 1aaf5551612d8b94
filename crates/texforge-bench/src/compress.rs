//! Block compression: for each format and quality, Mpixel/s on one thread
//! and all, and the error the way the texture is used (`compress::measure`:
//! colour PSNR and max error in linear light, normal angles, HDR relative
//! error), on a photograph-like albedo, a normal map and an HDR sky. Peers
//! (`ktx`, `basisu`, `nvcompress`, `compressonatorcli`) are looked for on
//! PATH and named where found.

use super::{BenchConfig, Table, on_threads, sig, time_best};
use texforge::compress::{Codec, Quality, compress, decompress, measure};
use texforge::image::{AlphaMode, ColorSpace, Image, Semantic, srgb};
use texforge::io::{self, PixelFormat};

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
        let timed = if found.contains(&"ktx") {
            "ktx create is timed side by side on the albedo (rows marked ktx create), the others are not yet"
        } else {
            "not yet timed side by side"
        };
        format!("on PATH: {} ({timed})", found.join(", "))
    }
}

#[must_use]
pub fn run(cfg: &BenchConfig) -> Vec<Table> {
    let n = if cfg.quick { 64 } else { 1024 };
    let (photo, normals, sky) = (albedo(n), normal_map(n), super::e2e::panorama(n / 2));
    let mut table = Table::new(
        "Block compression: speed against error",
        format!(
            "Inputs made here: a {n}² photograph-like sRGB albedo (value noise at five octaves and grain, as the end-to-end bench's), a {n}² normal map of a terrain-like height field (Sobel), and a {}x{} HDR sky (noise over three decades and a sun 20000 times brighter, as the end-to-end bench's panorama). Encoders: BC intel_tex_2 (Intel's ISPC kernels, the CPU's widest instruction set), ASTC Arm's astcenc (fast, medium and thorough presets), ETC2 etcpak (fast: its mode heuristics), UASTC and ETC1S basisu 1.16 (UASTC levels faster, default, slower; ETC1S quality 64, 128, 255); decoders, apart from the encoders: bcdec_rs (BC), texture2ddecoder (ASTC, ETC2), basisu's pure-Rust transcoder (UASTC, ETC1S). Mpixel/s: `compress::compress` of the whole image (BC and ETC2 in bands of block rows in parallel, astcenc and basisu sharing the image between their own threads), for ETC1S the whole KTX2 file (`io::encode`: BasisLZ's codebooks span the texture), best of {} runs; all threads = {}. Error of the decoded image against the input: colour PSNR and largest error in linear light (of values clamped to [0, 1]), normal maps the mean and largest angle between normals (BC5's z rebuilt), HDR the RMS relative error. BC1, BC3, BC4 and BC5 have one setting (quality does not apply); ETC1S and UASTC are stored as transcodable files, the error being that of their RGBA decode (a GPU format transcoded from them adds its own). Peers: {}.",
            n,
            n / 2,
            if cfg.quick { 1 } else { 3 },
            cfg.threads,
            peers()
        ),
        &["texture", "format", "quality", "1 thread Mpixel/s", "all threads Mpixel/s", "error", "max error"],
    );
    let reps = if cfg.quick { 1 } else { 3 };
    use PixelFormat as F;
    let (all, one_setting) = (vec![Quality::Fast, Quality::Normal, Quality::Best], vec![Quality::Normal]);
    let fast_normal = vec![Quality::Fast, Quality::Normal];
    let cases: Vec<(&str, &Image, PixelFormat, Vec<Quality>)> = vec![
        ("albedo", &photo, F::BC1_RGB_SRGB_BLOCK, one_setting.clone()),
        ("albedo", &photo, F::BC3_SRGB_BLOCK, one_setting.clone()),
        ("albedo", &photo, F::BC7_SRGB_BLOCK, all.clone()),
        ("albedo", &photo, F::ASTC_4x4_SRGB_BLOCK, fast_normal.clone()),
        ("albedo", &photo, F::ASTC_6x6_SRGB_BLOCK, one_setting.clone()),
        ("albedo", &photo, F::ASTC_8x8_SRGB_BLOCK, one_setting.clone()),
        ("albedo", &photo, F::ETC2_R8G8B8_SRGB_BLOCK, fast_normal.clone()),
        ("albedo", &photo, F::UASTC_4x4_SRGB, fast_normal.clone()),
        ("albedo", &photo, F::ETC1S_SRGB, fast_normal.clone()),
        ("normal map", &normals, F::BC5_UNORM_BLOCK, one_setting.clone()),
        ("normal map", &normals, F::BC7_UNORM_BLOCK, fast_normal.clone()),
        ("normal map", &normals, F::ASTC_4x4_UNORM_BLOCK, one_setting.clone()),
        ("normal map", &normals, F::UASTC_4x4_UNORM, one_setting.clone()),
        ("HDR sky", &sky, F::BC6H_UFLOAT_BLOCK, all),
    ];
    for (name, img, format, qualities) in cases {
        // BC5 holds the normal map's x and y
        let src = if format == F::BC5_UNORM_BLOCK {
            let mut s = Image::new(img.width(), img.height(), 2);
            for (o, t) in s.data_mut().chunks_exact_mut(2).zip(img.data().chunks_exact(3)) {
                o.copy_from_slice(&t[..2]);
            }
            s.semantic = Semantic::NormalMap;
            s
        } else {
            img.clone()
        };
        let srgb_curve = format.is_srgb();
        for q in qualities {
            let px = f64::from(src.width()) * f64::from(src.height());
            // block codecs: the image's blocks; ETC1S (whole textures, BasisLZ): the KTX2 file
            let encode = || match format.codec() {
                Some(codec) => compress(&src, codec, q, srgb_curve),
                None => {
                    texforge::compress::set_quality(q);
                    let t = texforge::image::Texture::single(src.clone());
                    io::encode(&t, io::Encoding::Ktx2(format)).expect("ETC1S encodes")
                }
            };
            let time = |threads| on_threads(threads, || time_best(if q == Quality::Best { 1 } else { reps }, encode));
            let (one, bytes) = time(1);
            let (all, _) = time(cfg.threads);
            let back = match format.codec() {
                Some(codec) => decompress(&bytes, src.width(), src.height(), codec, srgb_curve, false).expect("sizes"),
                None => {
                    let opts = io::ReadOptions::default();
                    io::read_bytes(&bytes, &opts).expect("reads back").texture.base().to_channels(3)
                }
            };
            let hdr = format == F::BC6H_UFLOAT_BLOCK;
            let m = measure(img, &back, back.channels(), hdr);
            let (error, max) = if img.semantic == Semantic::NormalMap {
                (format!("mean {}°", sig(m.mean_angle_deg, 3)), format!("{}°", sig(m.max_angle_deg, 3)))
            } else if hdr {
                (format!("RMS relative {}", sig(m.rms_relative, 3)), sig(m.max_error, 3))
            } else {
                (format!("PSNR {} dB", sig(m.psnr_db, 3)), sig(m.max_error, 3))
            };
            let quality = match (format.codec(), q) {
                (Some(Codec::Bc1 | Codec::Bc3 | Codec::Bc4 | Codec::Bc5), _) => "-",
                (_, Quality::Fast) => "fast",
                (_, Quality::Normal) => "normal",
                (_, Quality::Best) => "best",
            };
            table.row(vec![
                name.into(),
                format.short_name().into(),
                quality.into(),
                sig(px / one / 1e6, 3),
                sig(px / all / 1e6, 3),
                error,
                max,
            ]);
        }
    }
    ktx_create_rows(cfg, &photo, &mut table);
    vec![table]
}

/// `ktx create` (KTX-Software's tool: astcenc and basisu inside) on the same
/// albedo, where a `ktx` is on PATH: the whole command on an 8-bit sRGB PNG of
/// it (its PNG decode included, a few ms at this size), best of the runs, on
/// one thread and all (`--threads`), and the error of its file as texforge
/// reads it back, measured as texforge's rows are.
fn ktx_create_rows(cfg: &BenchConfig, photo: &Image, table: &mut Table) {
    let path = std::env::var_os("PATH").unwrap_or_default();
    if !std::env::split_paths(&path).any(|d| d.join("ktx").is_file()) {
        return;
    }
    let dir = std::env::temp_dir().join(format!("texforge-bench-ktx-{}", std::process::id()));
    if std::fs::create_dir_all(&dir).is_err() {
        return;
    }
    let png = dir.join("albedo.png");
    let t = texforge::image::Texture::single(photo.clone());
    if io::write(&png, &t, io::Encoding::Png { bits: 8 }).is_err() {
        return;
    }
    let px = f64::from(photo.width()) * f64::from(photo.height());
    let cases: [(&str, &str, &[&str]); 5] = [
        ("astc4x4-srgb", "fast", &["--format", "ASTC_4x4_SRGB_BLOCK", "--astc-quality", "fast"]),
        ("astc4x4-srgb", "medium", &["--format", "ASTC_4x4_SRGB_BLOCK", "--astc-quality", "medium"]),
        ("uastc-srgb", "1", &["--format", "R8G8B8_SRGB", "--encode", "uastc", "--uastc-quality", "1"]),
        ("uastc-srgb", "2", &["--format", "R8G8B8_SRGB", "--encode", "uastc", "--uastc-quality", "2"]),
        ("etc1s-srgb", "qlevel 128", &["--format", "R8G8B8_SRGB", "--encode", "basis-lz"]),
    ];
    let reps = if cfg.quick { 1 } else { 3 };
    for (format, quality, args) in cases {
        let out = dir.join("out.ktx2");
        let run = |threads: usize| {
            let mut best = f64::INFINITY;
            for _ in 0..reps {
                let start = std::time::Instant::now();
                let status = std::process::Command::new("ktx")
                    .arg("create")
                    .args(["--threads", &threads.to_string()])
                    .args(args)
                    .arg(&png)
                    .arg(&out)
                    .stderr(std::process::Stdio::null())
                    .status();
                if !status.is_ok_and(|s| s.success()) {
                    return None;
                }
                best = best.min(start.elapsed().as_secs_f64());
            }
            Some(best)
        };
        let (Some(one), Some(all)) = (run(1), run(cfg.threads)) else { continue };
        let Ok(back) = io::read(&out, &io::ReadOptions::default()) else { continue };
        let m = measure(photo, &back.texture.base().to_channels(3), 3, false);
        table.row(vec![
            "albedo".into(),
            format!("{format} (ktx create)"),
            quality.into(),
            sig(px / one / 1e6, 3),
            sig(px / all / 1e6, 3),
            format!("PSNR {} dB", sig(m.psnr_db, 3)),
            sig(m.max_error, 3),
        ]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
