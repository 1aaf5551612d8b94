//! An image into blocks. The image is cut into bands of block rows, each
//! padded to whole blocks by repeating its last column and row (what the
//! padding texels hold is never sampled) and encoded on its own, in
//! parallel: the blocks are the same bytes on any thread count.

use block_compression::{BC6HSettings, BC7Settings, CompressionVariant};
use rayon::prelude::*;

use super::{Codec, Quality};
use crate::image::{Image, srgb};

/// Block rows per parallel task.
const BAND_BLOCK_ROWS: usize = 4;

fn variant(codec: Codec, quality: Quality, alpha: bool) -> CompressionVariant {
    match codec {
        Codec::Bc1 => CompressionVariant::BC1,
        Codec::Bc3 => CompressionVariant::BC3,
        Codec::Bc4 => CompressionVariant::BC4,
        Codec::Bc5 => CompressionVariant::BC5,
        Codec::Bc6h => CompressionVariant::BC6H(match quality {
            Quality::Fast => BC6HSettings::very_fast(),
            Quality::Normal => BC6HSettings::basic(),
            Quality::Best => BC6HSettings::slow(),
        }),
        Codec::Bc7 => CompressionVariant::BC7(match (quality, alpha) {
            (Quality::Fast, false) => BC7Settings::opaque_ultra_fast(),
            (Quality::Normal, false) => BC7Settings::opaque_basic(),
            (Quality::Best, false) => BC7Settings::opaque_slow(),
            (Quality::Fast, true) => BC7Settings::alpha_ultrafast(),
            (Quality::Normal, true) => BC7Settings::alpha_basic(),
            (Quality::Best, true) => BC7Settings::alpha_slow(),
        }),
    }
}

/// A texel of `image` as the encoder's RGBA input, its alpha as stored
/// (the KTX2 writer flags premultiplied alpha); absent channels as
/// `Image::to_channels` fills them (gray to RGB, alpha opaque), and the
/// two channels of a normal or data map as R and G.
fn rgba(image: &Image, x: u32, y: u32) -> [f32; 4] {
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
/// take its values as UNORM, through the sRGB curve where `srgb`; BC6H takes
/// RGB as unsigned half floats (negatives as 0, above 65504 as 65504).
#[must_use]
pub fn compress(image: &Image, codec: Codec, quality: Quality, srgb_curve: bool) -> Vec<u8> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let (bw, bh) = (w.div_ceil(4), h.div_ceil(4));
    let alpha = image.has_alpha();
    let v = variant(codec, quality, alpha);
    let row_bytes = bw * codec.block_bytes();
    let mut blocks = vec![0u8; row_bytes * bh];
    blocks.par_chunks_mut(row_bytes * BAND_BLOCK_ROWS).enumerate().for_each(|(band, out)| {
        let rows = out.len() / row_bytes * 4;
        let (pw, y0) = (bw * 4, band * BAND_BLOCK_ROWS * 4);
        let at = |x: usize, y: usize| rgba(image, x.min(w - 1) as u32, (y0 + y).min(h - 1) as u32);
        if codec == Codec::Bc6h {
            let mut texels = vec![half::f16::ZERO; pw * rows * 4];
            for y in 0..rows {
                for x in 0..pw {
                    let t = at(x, y);
                    for k in 0..3 {
                        texels[(y * pw + x) * 4 + k] = half::f16::from_f32(t[k].clamp(0.0, 65504.0));
                    }
                    texels[(y * pw + x) * 4 + 3] = half::f16::ONE;
                }
            }
            block_compression::encode::compress_rgba16(v, &texels, out, pw as u32, rows as u32, (pw * 4) as u32);
        } else {
            let (table, mut texels) = (srgb::encode_u8_table(), vec![0u8; pw * rows * 4]);
            for y in 0..rows {
                for x in 0..pw {
                    let t = at(x, y);
                    let px = &mut texels[(y * pw + x) * 4..(y * pw + x) * 4 + 4];
                    // the codes the uncompressed formats store (`rgba8`, `rgba8-srgb`)
                    for k in 0..3 {
                        px[k] = if srgb_curve { table.encode(t[k]) } else { srgb::unorm_u8(t[k]) };
                    }
                    px[3] = srgb::unorm_u8(t[3]);
                }
            }
            block_compression::encode::compress_rgba8(v, &texels, out, pw as u32, rows as u32, (pw * 4) as u32);
        }
    });
    blocks
}
