//! An image into blocks. The image is cut into bands of block rows, each
//! padded to whole blocks by repeating its last column and row (what the
//! padding texels hold is never sampled) and encoded on its own, in
//! parallel: the blocks are the same bytes on any thread count. The
//! encoders: `intel_tex_2` for BC (Intel's ISPC texture compressor, compiled
//! for SSE2 to AVX-512 and chosen at run time by the CPU), Arm's astcenc for
//! ASTC (`ctt-astcenc`: SSE2 / SSE4.1 / AVX2 builds, chosen at run time; it
//! splits the image between threads itself, block by block, so its blocks
//! too are the same on any thread count) and etcpak for ETC2 (`ctt-etcpak`).

use intel_tex_2::{RSurface, RgSurface, RgbaSurface, bc1, bc3, bc4, bc5, bc6h, bc7};
use rayon::prelude::*;

use super::{Codec, Quality};
use crate::image::{Image, srgb};

/// Block rows per parallel task.
const BAND_BLOCK_ROWS: usize = 4;

/// A texel of `image` as the encoder's RGBA input, its alpha as stored
/// (the KTX2 writer flags premultiplied alpha); absent channels as
/// `Image::to_channels` fills them (gray to RGB, alpha opaque), and the
/// two channels of a normal or data map as R and G.
pub(super) fn rgba(image: &Image, x: u32, y: u32) -> [f32; 4] {
    let c = image.channels();
    let t = &image.row(y)[x as usize * c..x as usize * c + c];
    match c {
        1 => [t[0], t[0], t[0], 1.0],
        2 if image.has_alpha() => [t[0], t[0], t[0], t[1]],
        2 => [t[0], t[1], 0.0, 1.0],
        3 => [t[0], t[1], t[2], 1.0],
        _ => [t[0], t[1], t[2], t[3]],
    }
}

/// The blocks of `image` (row-major, `codec.block_bytes()` each): LDR codecs
/// take its values as UNORM, through the sRGB curve where `srgb_curve`; BC6H
/// takes RGB as unsigned half floats (negatives as 0, above 65504 as 65504).
#[must_use]
pub fn compress(image: &Image, codec: Codec, quality: Quality, srgb_curve: bool) -> Vec<u8> {
    if let Codec::Astc { width, height } = codec {
        return astc(image, (width, height), quality, srgb_curve);
    }
    if codec == Codec::Uastc {
        return super::basis::uastc_blocks(image, quality, srgb_curve);
    }
    let (w, h) = (image.width() as usize, image.height() as usize);
    let (bw, bh) = (w.div_ceil(4), h.div_ceil(4));
    let alpha = image.has_alpha();
    let row_bytes = bw * codec.block_bytes();
    let mut blocks = vec![0u8; row_bytes * bh];
    let table = srgb::encode_u8_table();
    blocks.par_chunks_mut(row_bytes * BAND_BLOCK_ROWS).enumerate().for_each(|(band, out)| {
        let rows = out.len() / row_bytes * 4;
        let (pw, y0) = (bw * 4, band * BAND_BLOCK_ROWS * 4);
        // the band's texels, padded to whole blocks with its last column and row
        let at = |x: usize, y: usize| rgba(image, x.min(w - 1) as u32, (y0 + y).min(h - 1) as u32);
        // the band as intel_tex_2 takes it: width, height and row stride in bytes
        let size = |bytes: usize| (pw as u32, rows as u32, (pw * bytes) as u32);
        if codec == Codec::Bc6h {
            let mut texels = vec![0u8; pw * rows * 8];
            for y in 0..rows {
                for x in 0..pw {
                    let t = at(x, y);
                    let px = &mut texels[(y * pw + x) * 8..(y * pw + x) * 8 + 8];
                    for k in 0..3 {
                        px[k * 2..k * 2 + 2]
                            .copy_from_slice(&half::f16::from_f32(t[k].clamp(0.0, 65504.0)).to_le_bytes());
                    }
                    px[6..8].copy_from_slice(&half::f16::ONE.to_le_bytes());
                }
            }
            let (width, height, stride) = size(8);
            let settings = match quality {
                Quality::Fast => bc6h::very_fast_settings(),
                Quality::Normal => bc6h::basic_settings(),
                Quality::Best => bc6h::slow_settings(),
            };
            bc6h::compress_blocks_into(&settings, &RgbaSurface { data: &texels, width, height, stride }, out);
            return;
        }
        // the codes the uncompressed formats store (`rgba8`, `rgba8-srgb`), as many channels as the codec takes
        let n = match codec {
            Codec::Bc4 => 1,
            Codec::Bc5 => 2,
            _ => 4,
        };
        // (BC4 and BC5 take the stored channels as they are: R, or R and G, whatever the alpha mode says)
        let c = image.channels();
        let raw = |x: usize, y: usize| {
            let (x, y) = (x.min(w - 1), (y0 + y).min(h - 1) as u32);
            let t = &image.row(y)[x * c..x * c + c];
            [t[0], t[1.min(c - 1)], 0.0, 0.0]
        };
        let mut texels = vec![0u8; pw * rows * n];
        for y in 0..rows {
            for x in 0..pw {
                let t = if n < 4 { raw(x, y) } else { at(x, y) };
                let px = &mut texels[(y * pw + x) * n..(y * pw + x) * n + n];
                for (k, p) in px.iter_mut().enumerate() {
                    *p = if srgb_curve && k < 3 { table.encode(t[k]) } else { srgb::unorm_u8(t[k]) };
                }
            }
        }
        let (width, height, stride) = size(n);
        match codec {
            Codec::Bc4 => bc4::compress_blocks_into(&RSurface { data: &texels, width, height, stride }, out),
            Codec::Bc5 => bc5::compress_blocks_into(&RgSurface { data: &texels, width, height, stride }, out),
            _ => {
                let surface = RgbaSurface { data: &texels, width, height, stride };
                match codec {
                    Codec::Bc1 => bc1::compress_blocks_into(&surface, out),
                    Codec::Bc3 => bc3::compress_blocks_into(&surface, out),
                    Codec::Etc2Rgb | Codec::Etc2Rgba => {
                        // etcpak takes BGRA; its heuristic mode choice is the fast setting
                        for px in texels.chunks_exact_mut(4) {
                            px.swap(0, 2);
                        }
                        let surface = ctt_etcpak::Surface::new(&texels, width, height);
                        let heuristics = quality == Quality::Fast;
                        if codec == Codec::Etc2Rgb {
                            ctt_etcpak::etc2_rgb::compress_blocks_into(&surface, heuristics, out);
                        } else {
                            ctt_etcpak::etc2_rgba::compress_blocks_into(&surface, heuristics, out);
                        }
                    }
                    _ => {
                        let settings = match (quality, alpha) {
                            (Quality::Fast, false) => bc7::opaque_ultra_fast_settings(),
                            (Quality::Normal, false) => bc7::opaque_basic_settings(),
                            (Quality::Best, false) => bc7::opaque_slow_settings(),
                            (Quality::Fast, true) => bc7::alpha_ultra_fast_settings(),
                            (Quality::Normal, true) => bc7::alpha_basic_settings(),
                            (Quality::Best, true) => bc7::alpha_slow_settings(),
                        };
                        bc7::compress_blocks_into(&settings, &surface, out);
                    }
                }
            }
        }
    });
    blocks
}

/// The astcenc context last used, kept for the next image of the same
/// settings: allocating one builds the block-mode tables for its block size
/// (milliseconds; a mip chain has a dozen levels, a cube six faces of each).
#[allow(clippy::type_complexity)]
static ASTC_CONTEXT: std::sync::Mutex<Option<((u8, u8, Quality, bool, usize), ctt_astcenc::Context)>> =
    std::sync::Mutex::new(None);

/// ASTC LDR blocks of `image` (RGBA codes, through the sRGB curve where
/// `srgb_curve`, the LDR sRGB profile then), whole image at once: astcenc
/// handles partial blocks and shares the work between rayon's threads.
fn astc(image: &Image, (bw, bh): (u8, u8), quality: Quality, srgb_curve: bool) -> Vec<u8> {
    use ctt_astcenc as astcenc;
    let (w, h) = (image.width() as usize, image.height() as usize);
    let table = srgb::encode_u8_table();
    let mut texels = vec![0u8; w * h * 4];
    texels.par_chunks_mut(w * 4).enumerate().for_each(|(y, row)| {
        for (x, px) in row.chunks_exact_mut(4).enumerate() {
            let t = rgba(image, x as u32, y as u32);
            for (k, p) in px.iter_mut().enumerate() {
                *p = if srgb_curve && k < 3 { table.encode(t[k]) } else { srgb::unorm_u8(t[k]) };
            }
        }
    });
    let (blocks_x, blocks_y) = (w.div_ceil(bw.into()), h.div_ceil(bh.into()));
    let mut out = vec![0u8; blocks_x * blocks_y * 16];
    let threads = rayon::current_num_threads();
    let key = (bw, bh, quality, srgb_curve, threads);
    let mut cached = ASTC_CONTEXT.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    if cached.as_ref().is_none_or(|(k, _)| *k != key) {
        let profile = if srgb_curve { astcenc::Profile::LdrSrgb } else { astcenc::Profile::Ldr };
        let preset = match quality {
            Quality::Fast => astcenc::Preset::Fast,
            Quality::Normal => astcenc::Preset::Medium,
            Quality::Best => astcenc::Preset::Thorough,
        };
        let config =
            astcenc::config_init(profile, bw.into(), bh.into(), 1, preset, astcenc::Flags::SELF_DECOMPRESS_ONLY)
                .expect("a supported ASTC block size and preset");
        *cached = Some((key, astcenc::Context::new_parallel(&config).expect("an astcenc context")));
    }
    let (_, context) = cached.as_mut().expect("set above");
    let mut data = texels.as_mut_ptr().cast::<std::ffi::c_void>();
    let mut surface = astcenc::bindings::astcenc_image {
        dim_x: image.width(),
        dim_y: image.height(),
        dim_z: 1,
        data_type: astcenc::bindings::astcenc_type_ASTCENC_TYPE_U8,
        data: &raw mut data,
    };
    context.compress(&mut surface, astcenc::Swizzle::IDENTITY, &mut out).expect("astcenc compresses a checked image");
    context.compress_reset().expect("astcenc resets");
    out
}
