//! The 8-bit sRGB fast path: codes in, codes out, never a full f32 copy of
//! the base. Source rows are decoded (table) and premultiplied only where an
//! output row needs them, filtered with the same f32 passes, and each level
//! is encoded (table) straight from its f32 data. Every operation is the one
//! the f32 path does (io decode, `build_mip_chain`, PNG/KTX2 encode), in the
//! same order, so the bytes are identical; `tests/mip_srgb8.rs` proves it.
//!
//! - `codec`: alpha values, decoded rows, the branch-free sRGB encoder
//! - `rows`: the row cache; `bands`: the band scheduler of the streamed chain
//! - `kernels`: the per-extension kernels (`portable.rs`, `avx2.rs`) and their dispatch

mod bands;
mod codec;
mod kernels;
mod rows;

use rayon::prelude::*;

use super::{MipOptions, Source, mip_level_count};
use crate::filter::{Polyphase, horizontal_dyn, rows_first, rows_per_task, vertical_row};
use crate::image::{ArrivingRows, Image, level_size};
use crate::simd::CpuExtensions;
use codec::decode_row;
use kernels::encode_row;

/// A 2:1 table along both axes whose output j reads exactly source texels
/// 2j and 2j+1 (the latter its centre) with the same weights for every j:
/// (first tap's weight, second tap's weight, base) per axis.
#[derive(Clone, Copy)]
pub(crate) struct Pair {
    pub(crate) x: (f32, f32, f32),
    pub(crate) y: (f32, f32, f32),
}

impl Pair {
    /// The weights of `p` when it is such a pair table.
    fn axis(p: &Polyphase) -> Option<(f32, f32, f32)> {
        if p.taps != 2 || p.src_len != 2 * p.dst_len || p.dst_len == 0 {
            return None;
        }
        let w = (p.weight[0], p.weight[1], p.base[0]);
        // a zero first weight would be skipped by the vertical pass: not mirrored here
        let ok = w.0 != 0.0
            && (0..p.dst_len).all(|j| {
                p.index[2 * j] as usize == 2 * j
                    && p.index[2 * j + 1] as usize == 2 * j + 1
                    && p.centre[j] as usize == 2 * j + 1
                    && (p.weight[2 * j], p.weight[2 * j + 1], p.base[j]) == w
            });
        ok.then_some(w)
    }

    pub(crate) fn of((px, py): &(Polyphase, Polyphase)) -> Option<Pair> {
        Some(Pair { x: Pair::axis(px)?, y: Pair::axis(py)? })
    }
}

/// A whole level encoded, in parallel chunks.
fn encode_level(cpu: CpuExtensions, data: &[f32], channels: usize) -> Vec<u8> {
    let mut out = vec![0u8; data.len()];
    let n = channels * 4096;
    out.par_chunks_mut(n).zip(data.par_chunks(n)).for_each(|(o, d)| encode_row(cpu, d, o, channels));
    out
}

/// One level straight from the codes of the base (decoding rows as needed,
/// filtered along x first as [`resample_2d`] does).
fn level_from_codes(cpu: CpuExtensions, codes: &[u8], channels: usize, px: &Polyphase, py: &Polyphase) -> Vec<f32> {
    let (sw, dw, dh) = (px.src_len, px.dst_len, py.dst_len);
    let src_row = sw * channels;
    let dst_row = dw * channels;
    let mut out = vec![0f32; dst_row * dh];
    let per = rows_per_task(dst_row).max(4);
    out.par_chunks_mut(dst_row * per).enumerate().for_each(|(t, chunk)| {
        let j0 = t * per;
        let j1 = j0 + chunk.len() / dst_row;
        // the distinct source rows this task reads, decoded once each
        let needed = py.reads(j0, j1);
        let mut scratch = vec![0f32; src_row];
        if !rows_first(px, py) {
            // columns first (as resample_2d does for strong reductions): the needed rows decoded
            let mut decoded = vec![0f32; needed.len() * src_row];
            for (d, &i) in decoded.chunks_exact_mut(src_row).zip(&needed) {
                decode_row(&codes[i as usize * src_row..][..src_row], d, channels);
            }
            let row = |i: usize| {
                let k = needed.binary_search(&(i as u32)).expect("decoded row");
                &decoded[k * src_row..][..src_row]
            };
            for (k, out_row) in chunk.chunks_exact_mut(dst_row).enumerate() {
                let v: &[f32] = if py.is_identity() {
                    row(j0 + k)
                } else {
                    vertical_row(cpu, &mut scratch, row, py, j0 + k);
                    &scratch
                };
                if px.is_identity() {
                    out_row.copy_from_slice(v);
                } else {
                    horizontal_dyn(cpu, out_row, v, px, channels);
                }
            }
            return;
        }
        // each decoded (into one scratch row) and filtered along x at once
        let mut filtered = vec![0f32; needed.len() * dst_row];
        for (k, &i) in needed.iter().enumerate() {
            let i = i as usize;
            decode_row(&codes[i * src_row..][..src_row], &mut scratch, channels);
            let f = &mut filtered[k * dst_row..][..dst_row];
            if px.is_identity() {
                f.copy_from_slice(&scratch);
            } else {
                horizontal_dyn(cpu, f, &scratch, px, channels);
            }
        }
        let row = |i: usize| {
            let k = needed.binary_search(&(i as u32)).expect("filtered row");
            &filtered[k * dst_row..][..dst_row]
        };
        for (k, out_row) in chunk.chunks_exact_mut(dst_row).enumerate() {
            let j = j0 + k;
            if py.is_identity() {
                out_row.copy_from_slice(row(j));
            } else {
                vertical_row(cpu, out_row, row, py, j);
            }
        }
    });
    out
}

/// Levels 1.. of the mip chain of 8-bit sRGB codes (`channels` 1-4; the last
/// of 2 or 4 is straight linear alpha), as codes per level (level 0 is the
/// input itself); the same bytes as decoding to an [`Image`],
/// [`build_mip_chain`](super::build_mip_chain) and encoding each level to
/// 8-bit sRGB. Coverage and normal maps are not on this path (they are
/// refused here: use the f32 path).
///
/// # Errors
/// As [`MipOptions::validate`](super::MipOptions::validate); [`Error::Unsupported`](crate::Error::Unsupported) for coverage or normal-map options.
///
/// # Panics
/// When `channels` is not 1-4 or `codes` does not hold `w x h x channels` bytes.
pub fn build_mip_levels_srgb8(
    codes: &[u8],
    w: u32,
    h: u32,
    channels: usize,
    opts: &MipOptions,
) -> crate::Result<Vec<Vec<u8>>> {
    assert!((1..=4).contains(&channels) && codes.len() == w as usize * h as usize * channels, "codes size");
    build(Codes::Ready(codes), w, h, channels, opts)
}

/// [`build_mip_levels_srgb8`] of codes that are still arriving (a decoder
/// filling `rows` on another thread, `h` rows of `w x channels` bytes):
/// each band of the chain starts on its first rows as soon as they are
/// there, so the work overlaps the decoding. The same bytes.
///
/// # Errors
/// As [`build_mip_levels_srgb8`].
///
/// # Panics
/// When `channels` is not 1-4.
pub fn build_mip_levels_srgb8_arriving(
    rows: &ArrivingRows,
    w: u32,
    h: u32,
    channels: usize,
    opts: &MipOptions,
) -> crate::Result<Vec<Vec<u8>>> {
    assert!((1..=4).contains(&channels), "1-4 channels");
    build(Codes::Arriving { rows, len: w as usize * h as usize * channels }, w, h, channels, opts)
}

/// The codes of level 0, whole or arriving.
#[derive(Clone, Copy)]
pub(crate) enum Codes<'a> {
    Ready(&'a [u8]),
    Arriving { rows: &'a ArrivingRows, len: usize },
}

impl<'a> Codes<'a> {
    /// Rows `first..first + count` of `row_len` bytes each, once they are there.
    fn rows(self, first: usize, count: usize, row_len: usize) -> &'a [u8] {
        let all = match self {
            Codes::Ready(codes) => codes,
            Codes::Arriving { rows, .. } => rows.wait(first + count),
        };
        &all[first * row_len..][..count * row_len]
    }

    /// Every code (waiting for them all).
    fn all(self) -> &'a [u8] {
        match self {
            Codes::Ready(codes) => codes,
            Codes::Arriving { rows, len } => &rows.wait(usize::MAX)[..len],
        }
    }
}

fn build(codes: Codes<'_>, w: u32, h: u32, channels: usize, opts: &MipOptions) -> crate::Result<Vec<Vec<u8>>> {
    if opts.coverage.is_some() || opts.normal_map {
        return Err(crate::Error::unsupported("the 8-bit sRGB path has no coverage or normal-map handling"));
    }
    if [opts.address_u, opts.address_v].iter().any(|a| a.border().is_some_and(|b| !b.is_zero())) {
        return Err(crate::Error::unsupported("the 8-bit sRGB path has no border colour but transparent black"));
    }
    opts.validate(&Image::new(1, 1, channels as u8))?;
    let count = mip_level_count(w, h, opts);
    if opts.from == Source::Previous {
        return Ok(bands::stream_chain(codes, channels, w, h, count, opts));
    }
    let codes = codes.all();
    let mut out = Vec::with_capacity(count as usize - 1);
    for l in 1..count {
        let (lw, lh) = (level_size(w, l), level_size(h, l));
        let px = Polyphase::new(&opts.kernel, w as usize, lw as usize, opts.address_u);
        let py = Polyphase::new(&opts.kernel, h as usize, lh as usize, opts.address_v);
        out.push(encode_level(opts.cpu, &level_from_codes(opts.cpu, codes, channels, &px, &py), channels));
    }
    Ok(out)
}
