//! The separable f32 passes. Each output row is computed by one task from
//! its inputs alone, in a fixed order of operations, so the result does not
//! depend on the number of threads. Inner loops are plain slices the
//! compiler vectorizes (the vertical pass runs along whole rows).

use rayon::prelude::*;

use super::Polyphase;

/// Output rows per parallel task: enough work to amortize scheduling.
pub(crate) fn rows_per_task(row_len: usize) -> usize {
    (16384 / row_len.max(1)).clamp(1, 64)
}

/// Vertical combination of source rows into `out` (one output row, `j`);
/// `row(i)` is source row i.
#[inline]
pub(crate) fn vertical_row<'a>(out: &mut [f32], row: impl Fn(usize) -> &'a [f32], py: &Polyphase, j: usize) {
    let r = py.centre[j] as usize;
    let centre = row(r);
    out.fill(0.0);
    for (i, w) in py.taps_of(j) {
        if w == 0.0 || i == r {
            continue; // the centre tap's difference is zero
        }
        let s = row(i);
        for ((o, &a), &c) in out.iter_mut().zip(s).zip(centre) {
            *o += w * (a - c);
        }
    }
    let b = py.base[j];
    for (o, &c) in out.iter_mut().zip(centre) {
        *o += b * c;
    }
}

/// Horizontal resampling of one row of `C` channels.
#[inline]
fn horizontal_row<const C: usize>(out: &mut [f32], src: &[f32], px: &Polyphase) {
    let taps = px.taps;
    for (j, o) in out.chunks_exact_mut(C).enumerate() {
        let r = px.centre[j] as usize;
        let centre: [f32; C] = std::array::from_fn(|c| src[r * C + c]);
        let mut acc = [0f32; C];
        let idx = &px.index[j * taps..][..taps];
        let wts = &px.weight[j * taps..][..taps];
        for (&i, &w) in idx.iter().zip(wts) {
            let s = &src[i as usize * C..][..C];
            for c in 0..C {
                acc[c] += w * (s[c] - centre[c]);
            }
        }
        let b = px.base[j];
        for c in 0..C {
            o[c] = acc[c] + b * centre[c];
        }
    }
}

pub(crate) fn horizontal_dyn(out: &mut [f32], src: &[f32], px: &Polyphase, channels: usize) {
    match channels {
        1 => horizontal_row::<1>(out, src, px),
        2 => horizontal_row::<2>(out, src, px),
        3 => horizontal_row::<3>(out, src, px),
        4 => horizontal_row::<4>(out, src, px),
        _ => unreachable!("1-4 channels"),
    }
}

/// Resample an image of `px.src_len` x `py.src_len` texels of `channels`
/// interleaved values to `px.dst_len` x `py.dst_len`: for each output row,
/// the vertical pass first (whole rows, vectorized), then the horizontal pass.
/// An identity axis is skipped (copied exactly).
pub fn resample_2d(src: &[f32], channels: usize, px: &Polyphase, py: &Polyphase) -> Vec<f32> {
    let (sw, sh, dw, dh) = (px.src_len, py.src_len, px.dst_len, py.dst_len);
    assert_eq!(src.len(), sw * sh * channels, "source size");
    let src_row = sw * channels;
    let dst_row = dw * channels;
    let mut out = vec![0f32; dst_row * dh];
    let per = rows_per_task(dst_row);
    out.par_chunks_mut(dst_row * per).enumerate().for_each(|(t, chunk)| {
        let mut scratch = if py.is_identity() { Vec::new() } else { vec![0f32; src_row] };
        for (k, out_row) in chunk.chunks_exact_mut(dst_row).enumerate() {
            let j = t * per + k;
            let row: &[f32] = if py.is_identity() {
                &src[j * src_row..][..src_row]
            } else {
                vertical_row(&mut scratch, |i| &src[i * src_row..][..src_row], py, j);
                &scratch
            };
            if px.is_identity() {
                out_row.copy_from_slice(row);
            } else {
                horizontal_dyn(out_row, row, px, channels);
            }
        }
    });
    out
}

/// Horizontal pass only: every row from `px.src_len` to `px.dst_len` texels.
pub fn resample_rows(src: &[f32], channels: usize, rows: usize, px: &Polyphase) -> Vec<f32> {
    let identity = Polyphase::new(&super::Kernel::Box, rows, rows, super::Address::Clamp);
    resample_2d(src, channels, px, &identity)
}

/// Vertical pass only: `py.src_len` rows of `width` texels to `py.dst_len` rows.
pub fn resample_cols(src: &[f32], channels: usize, width: usize, py: &Polyphase) -> Vec<f32> {
    let identity = Polyphase::new(&super::Kernel::Box, width, width, super::Address::Clamp);
    resample_2d(src, channels, &identity, py)
}
