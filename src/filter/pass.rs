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

/// Horizontal resampling of one row of `C` channels (portable).
#[inline]
fn horizontal_row<const C: usize>(out: &mut [f32], src: &[f32], px: &Polyphase) {
    for (j, o) in out.chunks_exact_mut(C).enumerate() {
        horizontal_one::<C>(o, src, px, j);
    }
}

pub(crate) fn horizontal_dyn(out: &mut [f32], src: &[f32], px: &Polyphase, channels: usize) {
    match channels {
        1 => horizontal_row::<1>(out, src, px),
        2 => horizontal_row::<2>(out, src, px),
        3 => horizontal_row::<3>(out, src, px),
        4 => {
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                return unsafe { horizontal4_avx2(out, src, px) };
            }
            horizontal_row::<4>(out, src, px)
        }
        _ => unreachable!("1-4 channels"),
    }
}

/// The RGBA horizontal pass two output texels at a time (one per 128-bit
/// half): lane for lane the operations of `horizontal_row::<4>`, in the same
/// order, so the results are the same bits (tested).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn horizontal4_avx2(out: &mut [f32], src: &[f32], px: &Polyphase) {
    use std::arch::x86_64::*;
    let (taps, n) = (px.taps, px.dst_len);
    assert!(out.len() == n * 4 && src.len() == px.src_len * 4, "row sizes");
    assert!(px.index.len() == n * taps && px.weight.len() == n * taps && px.centre.len() == n && px.base.len() == n);
    // every index and centre is below src_len (Polyphase::new maps them through the address mode)
    debug_assert!(px.index.iter().chain(&px.centre).all(|&i| (i as usize) < px.src_len));
    let sp = src.as_ptr();
    let texel = |i: u32| {
        let i = (i as usize).min(px.src_len - 1) * 4; // never out of bounds, even for a corrupt table
        // SAFETY: i + 4 <= src.len() by the clamp and the assert above.
        unsafe { _mm_loadu_ps(sp.add(i)) }
    };
    let mut j = 0;
    while j + 1 < n {
        let c = _mm256_set_m128(texel(px.centre[j + 1]), texel(px.centre[j]));
        let mut acc = _mm256_setzero_ps();
        let (i0, i1) = (&px.index[j * taps..][..taps], &px.index[(j + 1) * taps..][..taps]);
        let (w0, w1) = (&px.weight[j * taps..][..taps], &px.weight[(j + 1) * taps..][..taps]);
        for k in 0..taps {
            let s = _mm256_set_m128(texel(i1[k]), texel(i0[k]));
            let w = _mm256_set_m128(_mm_set1_ps(w1[k]), _mm_set1_ps(w0[k]));
            acc = _mm256_add_ps(acc, _mm256_mul_ps(w, _mm256_sub_ps(s, c)));
        }
        let b = _mm256_set_m128(_mm_set1_ps(px.base[j + 1]), _mm_set1_ps(px.base[j]));
        let o = _mm256_add_ps(acc, _mm256_mul_ps(b, c));
        let dst = &mut out[j * 4..j * 4 + 8];
        // SAFETY: dst holds exactly 8 floats.
        unsafe { _mm256_storeu_ps(dst.as_mut_ptr(), o) };
        j += 2;
    }
    if j < n {
        horizontal_one::<4>(&mut out[j * 4..j * 4 + 4], src, px, j);
    }
}

/// Output texel j of the horizontal pass, portable.
#[inline]
fn horizontal_one<const C: usize>(o: &mut [f32], src: &[f32], px: &Polyphase, j: usize) {
    let taps = px.taps;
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

    #[test]
    fn wide_horizontal_pass_equals_the_portable_one_bit_for_bit() {
        use super::super::{Address, KAISER_DEFAULT, Kernel};
        for (kernel, src_len, dst_len, address) in [
            (KAISER_DEFAULT, 37, 18, Address::Mirror),
            (KAISER_DEFAULT, 64, 32, Address::Border),
            (Kernel::Box, 9, 4, Address::Clamp),
            (Kernel::Lanczos3, 100, 7, Address::Wrap),
            (Kernel::Mitchell, 3, 1, Address::Mirror),
        ] {
            let px = Polyphase::new(&kernel, src_len, dst_len, address);
            let src: Vec<f32> = (0..src_len * 4).map(|k| ((k * 7919) % 1000) as f32 * 0.37 - 90.0).collect();
            let mut a = vec![0f32; dst_len * 4];
            let mut b = a.clone();
            horizontal_dyn(&mut a, &src, &px, 4);
            horizontal_row::<4>(&mut b, &src, &px);
            assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{kernel} {src_len}->{dst_len}");
        }
    }
}
