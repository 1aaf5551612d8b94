//! Blocks back into an image, through `bcdec_rs`.

use rayon::prelude::*;

use super::Codec;
use crate::image::{AlphaMode, ColorSpace, Image, srgb};

/// The image `blocks` hold (`w` x `h` texels of `codec`, row-major blocks as
/// [`compress`](super::compress) writes them), in linear f32: RGBA for BC1,
/// BC3 and BC7 (`srgb_curve`: RGB decoded through the sRGB curve; `alpha`:
/// the alpha channel kept, else RGB), one channel for BC4, two for BC5, RGB
/// for BC6H. None when `blocks` is not the size `w` x `h` needs.
#[must_use]
pub fn decompress(blocks: &[u8], w: u32, h: u32, codec: Codec, srgb_curve: bool, alpha: bool) -> Option<Image> {
    let (wu, hu) = (w as usize, h as usize);
    let (bw, bh) = (wu.div_ceil(4), hu.div_ceil(4));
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
    image.data_mut().par_chunks_mut(wu * c * 4).zip(blocks.par_chunks(bw * bytes)).for_each(|(rows, row_blocks)| {
        let n = rows.len() / (wu * c);
        for (bx, block) in row_blocks.chunks_exact(bytes).enumerate() {
            // one block's texels, as decoded
            let mut out = [0f32; 64];
            match codec {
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
                for x in 0..4 {
                    let px = bx * 4 + x;
                    if px < wu {
                        let o = (y * wu + px) * c;
                        rows[o..o + c].copy_from_slice(&out[(y * 4 + x) * 4..(y * 4 + x) * 4 + c]);
                    }
                }
            }
        }
    });
    Some(image)
}
