//! The 8-bit sRGB fast path: codes in, codes out, never a full f32 copy of
//! the base. Source rows are decoded (table) and premultiplied only where an
//! output row needs them, filtered with the same f32 passes, and each level
//! is encoded (table) straight from its f32 data. Every operation is the one
//! the f32 path does (io decode, `build_mip_chain`, PNG/KTX2 encode), in the
//! same order, so the bytes are identical; `tests/mip_srgb8.rs` proves it.

use rayon::prelude::*;

use super::{MipError, MipOptions, Source, mip_level_count};
use crate::filter::{Polyphase, horizontal_dyn, resample_2d, rows_per_task, vertical_row};
use crate::image::{Image, level_size, srgb};

/// Decode one row of codes (sRGB colour, linear alpha) to linear f32, alpha premultiplied.
fn decode_row(codes: &[u8], out: &mut [f32], channels: usize) {
    let t = srgb::decode_u8_table();
    match channels {
        4 => {
            for (o, p) in out.chunks_exact_mut(4).zip(codes.chunks_exact(4)) {
                let a = p[3] as f32 / 255.0;
                o[0] = t[p[0] as usize] * a;
                o[1] = t[p[1] as usize] * a;
                o[2] = t[p[2] as usize] * a;
                o[3] = a;
            }
        }
        2 => {
            for (o, p) in out.chunks_exact_mut(2).zip(codes.chunks_exact(2)) {
                let a = p[1] as f32 / 255.0;
                o[0] = t[p[0] as usize] * a;
                o[1] = a;
            }
        }
        _ => {
            for (o, &c) in out.iter_mut().zip(codes) {
                *o = t[c as usize];
            }
        }
    }
}

/// Encode one level (premultiplied linear f32) to codes: divide alpha out, sRGB table, alpha unorm.
fn encode_level(data: &[f32], channels: usize) -> Vec<u8> {
    let enc = srgb::encode_u8_table();
    let mut out = vec![0u8; data.len()];
    out.par_chunks_mut(channels * 4096).zip(data.par_chunks(channels * 4096)).for_each(|(o, d)| {
        if channels == 2 || channels == 4 {
            for (op, px) in o.chunks_exact_mut(channels).zip(d.chunks_exact(channels)) {
                let a = px[channels - 1];
                for k in 0..channels - 1 {
                    let v = if a > 0.0 { px[k] / a } else { 0.0 };
                    op[k] = enc.encode(v);
                }
                op[channels - 1] = srgb::unorm_u8(a);
            }
        } else {
            for (op, &v) in o.iter_mut().zip(d) {
                *op = enc.encode(v);
            }
        }
    });
    out
}

/// One level straight from the codes of the base (decoding rows as needed).
fn level_from_codes(codes: &[u8], channels: usize, px: &Polyphase, py: &Polyphase) -> Vec<f32> {
    let (sw, dw, dh) = (px.src_len, px.dst_len, py.dst_len);
    let src_row = sw * channels;
    let dst_row = dw * channels;
    let mut out = vec![0f32; dst_row * dh];
    let per = rows_per_task(dst_row).max(4);
    out.par_chunks_mut(dst_row * per).enumerate().for_each(|(t, chunk)| {
        let j0 = t * per;
        let j1 = j0 + chunk.len() / dst_row;
        // the distinct source rows this task reads, decoded once each
        let mut needed: Vec<u32> = (j0..j1).flat_map(|j| py.index[j * py.taps..][..py.taps].iter().copied()).collect();
        needed.extend(&py.centre[j0..j1]);
        needed.sort_unstable();
        needed.dedup();
        let mut decoded = vec![0f32; needed.len() * src_row];
        for (k, &i) in needed.iter().enumerate() {
            let i = i as usize;
            decode_row(&codes[i * src_row..][..src_row], &mut decoded[k * src_row..][..src_row], channels);
        }
        let row = |i: usize| {
            let k = needed.binary_search(&(i as u32)).expect("decoded row");
            &decoded[k * src_row..][..src_row]
        };
        let mut scratch = vec![0f32; src_row];
        for (k, out_row) in chunk.chunks_exact_mut(dst_row).enumerate() {
            let j = j0 + k;
            let v: &[f32] = if py.is_identity() {
                row(j)
            } else {
                vertical_row(&mut scratch, row, py, j);
                &scratch
            };
            if px.is_identity() {
                out_row.copy_from_slice(v);
            } else {
                horizontal_dyn(out_row, v, px, channels);
            }
        }
    });
    out
}

/// The mip chain of 8-bit sRGB codes (`channels` 1-4; the last of 2 or 4 is
/// straight linear alpha), as codes per level; the same bytes as decoding to
/// an [`Image`], [`build_mip_chain`](super::build_mip_chain) and encoding
/// each level to 8-bit sRGB. Coverage and normal maps are not on this path
/// (they are refused here: use the f32 path).
pub fn build_mip_chain_srgb8(
    codes: &[u8],
    w: u32,
    h: u32,
    channels: usize,
    opts: &MipOptions,
) -> Result<Vec<Vec<u8>>, MipError> {
    assert!((1..=4).contains(&channels) && codes.len() == w as usize * h as usize * channels, "codes size");
    if opts.coverage.is_some() || opts.normal_map {
        return Err(MipError::Option("the 8-bit sRGB path has no coverage or normal-map handling".into()));
    }
    opts.validate(&Image::new(1, 1, channels as u8))?;
    let count = mip_level_count(w, h, opts);
    let mut out = vec![codes.to_vec()];
    let mut prev: Option<(Vec<f32>, u32, u32)> = None;
    for l in 1..count {
        let (lw, lh) = (level_size(w, l), level_size(h, l));
        let level = match (&prev, opts.from) {
            (Some((d, pw, ph)), Source::Previous) => {
                let px = Polyphase::new(&opts.kernel, *pw as usize, lw as usize, opts.address_u);
                let py = Polyphase::new(&opts.kernel, *ph as usize, lh as usize, opts.address_v);
                resample_2d(d, channels, &px, &py)
            }
            _ => {
                let px = Polyphase::new(&opts.kernel, w as usize, lw as usize, opts.address_u);
                let py = Polyphase::new(&opts.kernel, h as usize, lh as usize, opts.address_v);
                level_from_codes(codes, channels, &px, &py)
            }
        };
        out.push(encode_level(&level, channels));
        prev = Some((level, lw, lh));
    }
    Ok(out)
}
