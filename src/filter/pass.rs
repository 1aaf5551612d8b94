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
    // the centre tap's difference is zero: skipped
    let taps: Vec<(&[f32], f32)> =
        py.taps_of(j).filter(|&(i, w)| w != 0.0 && i != r).map(|(i, w)| (row(i), w)).collect();
    vertical_blocked(out, row(r), taps.iter().copied(), py.base[j]);
}

/// Values per block of the vertical pass: the accumulator stays in L1 while
/// every tap row streams through it.
const BLOCK: usize = 2048;

/// out = sum_k w_k (s_k - centre) + b centre, element by element, the taps
/// in the order given; computed in blocks along the row (the same operations
/// on each element whatever the blocking).
#[inline]
pub(crate) fn vertical_blocked<'a>(
    out: &mut [f32],
    centre: &[f32],
    taps: impl Iterator<Item = (&'a [f32], f32)> + Clone,
    b: f32,
) {
    let n = out.len();
    let mut start = 0;
    while start < n {
        let end = (start + BLOCK).min(n);
        let o = &mut out[start..end];
        let c = &centre[start..end];
        o.fill(0.0);
        for (s, w) in taps.clone() {
            vertical_tap(o, &s[start..end], c, w);
        }
        vertical_finish(o, c, b);
        start = end;
    }
}

/// One tap of the vertical pass: out += w (s - centre).
#[inline]
pub(crate) fn vertical_tap(out: &mut [f32], s: &[f32], centre: &[f32], w: f32) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { vertical_tap_avx2(out, s, centre, w) };
    }
    vertical_tap_portable(out, s, centre, w)
}

/// The vertical tap in portable code: the reference the AVX2 build of the
/// same loop must equal bit for bit (the same IEEE operations in the same
/// order, only wider; Rust never fuses a multiply and an add on its own).
#[inline(always)]
pub(crate) fn vertical_tap_portable(out: &mut [f32], s: &[f32], centre: &[f32], w: f32) {
    for ((o, &a), &c) in out.iter_mut().zip(s).zip(centre) {
        *o += w * (a - c);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn vertical_tap_avx2(out: &mut [f32], s: &[f32], centre: &[f32], w: f32) {
    vertical_tap_portable(out, s, centre, w)
}

/// The end of the vertical pass: out += b centre.
#[inline]
pub(crate) fn vertical_finish(out: &mut [f32], centre: &[f32], b: f32) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { vertical_finish_avx2(out, centre, b) };
    }
    vertical_finish_portable(out, centre, b)
}

#[inline(always)]
pub(crate) fn vertical_finish_portable(out: &mut [f32], centre: &[f32], b: f32) {
    for (o, &c) in out.iter_mut().zip(centre) {
        *o += b * c;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn vertical_finish_avx2(out: &mut [f32], centre: &[f32], b: f32) {
    vertical_finish_portable(out, centre, b)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wide_vertical_pass_equals_the_portable_one_bit_for_bit() {
        let n = 1027;
        let val = |k: usize, m: u64| {
            let v = (k as u64 + 1).wrapping_mul(m).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            ((v >> 40) as f32 / (1u64 << 24) as f32 - 0.3) * 1e3f32.powf((v & 7) as f32 - 3.0)
        };
        let s: Vec<f32> = (0..n).map(|k| val(k, 3)).collect();
        let c: Vec<f32> = (0..n).map(|k| val(k, 5)).collect();
        let mut a: Vec<f32> = (0..n).map(|k| val(k, 7)).collect();
        let mut b = a.clone();
        vertical_tap(&mut a, &s, &c, 0.173_913_04);
        vertical_tap_portable(&mut b, &s, &c, 0.173_913_04);
        vertical_finish(&mut a, &c, 0.999_999_9);
        vertical_finish_portable(&mut b, &c, 0.999_999_9);
        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}
