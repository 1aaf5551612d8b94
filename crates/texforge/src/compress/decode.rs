//! Blocks back into an image: BC through `bcdec_rs`, ASTC and ETC2 through
//! `texture2ddecoder` (both pure Rust, sharing no code with the encoders).

use rayon::prelude::*;

use super::Codec;
use crate::image::{AlphaMode, ColorSpace, Image, srgb};

/// Texels of the largest block (ASTC 12x12).
const MAX_BLOCK_TEXELS: usize = 144;

/// The image `blocks` hold (`w` x `h` texels of `codec`, row-major blocks as
/// [`compress`](super::compress) writes them), in linear f32: RGBA for BC1,
/// BC3, BC7, ASTC and ETC2 (`srgb_curve`: RGB decoded through the sRGB curve;
/// `alpha`: the alpha channel kept, else RGB), one channel for BC4, two for
/// BC5, RGB for BC6H. None when `blocks` is not the size `w` x `h` needs.
#[must_use]
pub fn decompress(blocks: &[u8], w: u32, h: u32, codec: Codec, srgb_curve: bool, alpha: bool) -> Option<Image> {
    let (wu, hu) = (w as usize, h as usize);
    let (tw, th) = codec.block_size();
    let (tw, th) = (tw as usize, th as usize);
    let (bw, bh) = (wu.div_ceil(tw), hu.div_ceil(th));
    let bytes = codec.block_bytes();
    if w == 0 || h == 0 || blocks.len() != bw * bh * bytes {
        return None;
    }
    let c = match codec {
        Codec::Bc4 => 1,
        Codec::Bc5 => 2,
        Codec::Bc6h => 3,
        _ if alpha => 4,
        _ => 3,
    };
    let mut image = Image::new(w, h, c as u8);
    image.color_space = if srgb_curve { ColorSpace::Srgb } else { ColorSpace::Linear };
    image.alpha = if c == 4 { AlphaMode::Straight } else { AlphaMode::None };
    let decode8 = srgb::decode_u8_table();
    image.data_mut().par_chunks_mut(wu * c * th).zip(blocks.par_chunks(bw * bytes)).for_each(|(rows, row_blocks)| {
        let n = rows.len() / (wu * c);
        for (bx, block) in row_blocks.chunks_exact(bytes).enumerate() {
            // one block's texels, as decoded: RGBA, row-major, `tw` a row
            let mut out = [0f32; 4 * MAX_BLOCK_TEXELS];
            match codec {
                Codec::Uastc => {
                    // (an invalid block decodes to magenta, as the reference transcoder does)
                    let t = super::basis::uastc_texels(block).unwrap_or([[255, 0, 255, 255]; 16]);
                    for (i, texel) in t.iter().enumerate() {
                        for (k, &v) in texel.iter().enumerate() {
                            out[i * 4 + k] =
                                if srgb_curve && k != 3 { decode8[v as usize] } else { f32::from(v) / 255.0 };
                        }
                    }
                }
                Codec::Astc { .. } | Codec::Etc2Rgb | Codec::Etc2Rgba => {
                    // texture2ddecoder's texels: u32 holding B, G, R, A from the low byte
                    let mut t = [0u32; MAX_BLOCK_TEXELS];
                    match codec {
                        Codec::Etc2Rgb => texture2ddecoder::decode_etc2_rgb_block(block, &mut t),
                        Codec::Etc2Rgba => texture2ddecoder::decode_etc2_rgba8_block(block, &mut t),
                        _ => texture2ddecoder::decode_astc_block(block, tw, th, &mut t),
                    }
                    for (i, texel) in t[..tw * th].iter().enumerate() {
                        let [b, g, r, a] = texel.to_le_bytes();
                        for (k, v) in [r, g, b, a].into_iter().enumerate() {
                            out[i * 4 + k] =
                                if srgb_curve && k != 3 { decode8[v as usize] } else { f32::from(v) / 255.0 };
                        }
                    }
                }
                Codec::Bc6h => {
                    let mut t = [0f32; 48];
                    bcdec_rs::bc6h_float(block, &mut t, 12, false);
                    for i in 0..16 {
                        out[i * 4..i * 4 + 3].copy_from_slice(&t[i * 3..i * 3 + 3]);
                    }
                }
                Codec::Bc4 => {
                    let mut t = [0u8; 16];
                    bcdec_rs::bc4(block, &mut t, 4, false);
                    for i in 0..16 {
                        out[i * 4] = f32::from(t[i]) / 255.0;
                    }
                }
                Codec::Bc5 => {
                    let mut t = [0u8; 32];
                    bcdec_rs::bc5(block, &mut t, 8, false);
                    for i in 0..16 {
                        out[i * 4] = f32::from(t[i * 2]) / 255.0;
                        out[i * 4 + 1] = f32::from(t[i * 2 + 1]) / 255.0;
                    }
                }
                Codec::Bc1 | Codec::Bc3 | Codec::Bc7 => {
                    let mut t = [0u8; 64];
                    match codec {
                        Codec::Bc1 => bcdec_rs::bc1(block, &mut t, 16),
                        Codec::Bc3 => bcdec_rs::bc3(block, &mut t, 16),
                        _ => bcdec_rs::bc7(block, &mut t, 16),
                    }
                    for i in 0..64 {
                        out[i] =
                            if srgb_curve && i % 4 != 3 { decode8[t[i] as usize] } else { f32::from(t[i]) / 255.0 };
                    }
                }
            }
            for y in 0..n {
                for x in 0..tw {
                    let px = bx * tw + x;
                    if px < wu {
                        let o = (y * wu + px) * c;
                        rows[o..o + c].copy_from_slice(&out[(y * tw + x) * 4..(y * tw + x) * 4 + c]);
                    }
                }
            }
        }
    });
    Some(image)
}
