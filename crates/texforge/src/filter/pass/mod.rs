//! The separable f32 passes. Each output row is computed by one task from
//! its inputs alone, in a fixed order of operations, so the result does not
//! depend on the number of threads. Rows are filtered horizontally first,
//! then combined vertically. Inner loops are the kernels of `portable.rs` / `avx2.rs`
//! (portable slices the compiler vectorizes, or AVX2 code that equals its
//! portable twin bit for bit), chosen by the [`CpuExtensions`] passed in.

use rayon::prelude::*;

use super::Polyphase;
use crate::simd::CpuExtensions;

#[cfg(target_arch = "x86_64")]
mod avx2;
mod portable;

/// Output rows per parallel task: enough work to amortize scheduling.
pub(crate) fn rows_per_task(row_len: usize) -> usize {
    (16384 / row_len.max(1)).clamp(1, 64)
}

/// Vertical combination of source rows into `out` (one output row, `j`);
/// `row(i)` is source row i.
#[inline]
pub(crate) fn vertical_row<'a>(
    cpu: CpuExtensions,
    out: &mut [f32],
    row: impl Fn(usize) -> &'a [f32],
    py: &Polyphase,
    j: usize,
) {
    let r = py.centre[j] as usize;
    // the centre tap's difference is zero: skipped
    let taps: Vec<(&[f32], f32)> =
        py.taps_of(j).filter(|&(i, w)| w != 0.0 && i != r).map(|(i, w)| (row(i), w)).collect();
    vertical_blocked(cpu, out, row(r), taps.iter().copied(), py.base[j]);
}

/// Values per register block of the vertical pass: four AVX2 accumulators
/// stay in registers while every tap row streams past them once.
pub(crate) const LANES: usize = 32;

/// Taps the register-blocked vertical pass takes at once; longer filters
/// (very strong minification from the base) run tap by tap.
const MAX_FUSED: usize = 64;

/// out = sum_k w_k (s_k - centre) + b centre, element by element, the taps
/// in the order given: per element, an accumulator starts at zero, adds
/// each tap's w (s - centre) in turn, then b centre. Blocking (in registers,
/// or tap by tap for very long filters) never changes these operations.
#[inline]
pub(crate) fn vertical_blocked<'a>(
    cpu: CpuExtensions,
    out: &mut [f32],
    centre: &[f32],
    taps: impl Iterator<Item = (&'a [f32], f32)> + Clone,
    b: f32,
) {
    let mut fused: [(&[f32], f32); MAX_FUSED] = [(&[], 0.0); MAX_FUSED];
    let mut count = 0;
    for t in taps.clone() {
        if count == MAX_FUSED {
            return vertical_tap_by_tap(out, centre, taps, b);
        }
        fused[count] = t;
        count += 1;
    }
    let n = out.len();
    assert!(centre.len() == n && fused[..count].iter().all(|(s, _)| s.len() == n), "row lengths");
    #[cfg(target_arch = "x86_64")]
    if cpu.avx2() {
        // SAFETY: `avx2()` says the CPU has AVX2.
        return unsafe { avx2::vertical_fused(out, centre, &fused[..count], b) };
    }
    portable::vertical_fused(out, centre, &fused[..count], b)
}

/// The vertical pass one tap at a time over blocks of the row (for filters
/// longer than [`MAX_FUSED`] taps): the same operations per element.
fn vertical_tap_by_tap<'a>(
    out: &mut [f32],
    centre: &[f32],
    taps: impl Iterator<Item = (&'a [f32], f32)> + Clone,
    b: f32,
) {
    const BLOCK: usize = 2048;
    let n = out.len();
    let mut start = 0;
    while start < n {
        let end = (start + BLOCK).min(n);
        let o = &mut out[start..end];
        let c = &centre[start..end];
        o.fill(0.0);
        for (s, w) in taps.clone() {
            for ((o, &a), &c) in o.iter_mut().zip(&s[start..end]).zip(c) {
                *o += w * (a - c);
            }
        }
        for (o, &c) in o.iter_mut().zip(c) {
            *o += b * c;
        }
        start = end;
    }
}

/// Horizontal resampling of one row of `channels` (1-4) interleaved values, through `cpu`'s kernels.
pub(crate) fn horizontal_dyn(cpu: CpuExtensions, out: &mut [f32], src: &[f32], px: &Polyphase, channels: usize) {
    match channels {
        1 => portable::horizontal_row::<1>(out, src, px),
        2 => portable::horizontal_row::<2>(out, src, px),
        3 => {
            #[cfg(target_arch = "x86_64")]
            if cpu.avx2() {
                // SAFETY: `avx2()` says the CPU has AVX2.
                return unsafe { avx2::horizontal3(out, src, px) };
            }
            portable::horizontal_row::<3>(out, src, px)
        }
        4 => {
            #[cfg(target_arch = "x86_64")]
            if cpu.avx2() {
                // SAFETY: `avx2()` says the CPU has AVX2.
                return unsafe { avx2::horizontal4(out, src, px) };
            }
            portable::horizontal_row::<4>(out, src, px)
        }
        _ => unreachable!("1-4 channels"),
    }
}

/// Whether a 2D resampling filters rows first (then columns), or columns
/// first: rows first where both axes shrink at most about 2:1 (a mip level
/// from the one above: the vertical pass then reads rows of half the width),
/// columns first for stronger reductions (a level from the base), where the
/// pass over the source's full size is better done by the vertical pass,
/// the cheaper per value. Every 2D path follows this rule, so they agree to
/// the bit.
pub(crate) fn rows_first(px: &Polyphase, py: &Polyphase) -> bool {
    px.src_len <= 2 * px.dst_len + 1 && py.src_len <= 2 * py.dst_len + 1
}

/// Resample an image of `px.src_len` x `py.src_len` texels of `channels`
/// interleaved values to `px.dst_len` x `py.dst_len`. Rows first (see
/// [`rows_first`]): for each band of output rows (in parallel), the
/// horizontal pass over the source rows the band reads, then the vertical
/// pass (whole rows, vectorized) per output row; a band's edge rows are
/// filtered again by the next band (the same bits: every row's operations
/// are fixed). Columns first: per output row, the vertical pass over whole
/// source rows, then the horizontal pass. An identity axis is skipped
/// (copied exactly).
pub(crate) fn resample_2d(
    cpu: CpuExtensions,
    src: &[f32],
    channels: usize,
    px: &Polyphase,
    py: &Polyphase,
) -> Vec<f32> {
    let (sw, sh, dw, dh) = (px.src_len, py.src_len, px.dst_len, py.dst_len);
    assert_eq!(src.len(), sw * sh * channels, "source size");
    let src_row = sw * channels;
    let dst_row = dw * channels;
    let src_rows = |i: usize| &src[i * src_row..][..src_row];
    let mut out = vec![0f32; dst_row * dh];
    if px.is_identity() || py.is_identity() {
        let per = rows_per_task(dst_row);
        out.par_chunks_mut(dst_row * per).enumerate().for_each(|(t, chunk)| {
            for (k, out_row) in chunk.chunks_exact_mut(dst_row).enumerate() {
                let j = t * per + k;
                if !py.is_identity() {
                    vertical_row(cpu, out_row, src_rows, py, j); // (x is the identity)
                } else if px.is_identity() {
                    out_row.copy_from_slice(src_rows(j));
                } else {
                    horizontal_dyn(cpu, out_row, src_rows(j), px, channels);
                }
            }
        });
        return out;
    }
    if !rows_first(px, py) {
        // strong reductions: the vertical pass (the cheaper per value) over whole source rows first
        let per = rows_per_task(dst_row);
        out.par_chunks_mut(dst_row * per).enumerate().for_each(|(t, chunk)| {
            let mut scratch = vec![0f32; src_row];
            for (k, out_row) in chunk.chunks_exact_mut(dst_row).enumerate() {
                vertical_row(cpu, &mut scratch, src_rows, py, t * per + k);
                horizontal_dyn(cpu, out_row, &scratch, px, channels);
            }
        });
        return out;
    }
    // bands of output rows long enough that re-filtering their edge rows costs little
    let per = rows_per_task(dst_row).max(32);
    out.par_chunks_mut(dst_row * per).enumerate().for_each(|(t, chunk)| {
        let j0 = t * per;
        let j1 = j0 + chunk.len() / dst_row;
        // the distinct source rows the band reads, each filtered along x once
        let needed = py.reads(j0, j1);
        let mut filtered = vec![0f32; needed.len() * dst_row];
        for (f, &i) in filtered.chunks_exact_mut(dst_row).zip(&needed) {
            horizontal_dyn(cpu, f, src_rows(i as usize), px, channels);
        }
        let row = |i: usize| {
            let k = needed.binary_search(&(i as u32)).expect("filtered row");
            &filtered[k * dst_row..][..dst_row]
        };
        for (k, out_row) in chunk.chunks_exact_mut(dst_row).enumerate() {
            vertical_row(cpu, out_row, row, py, j0 + k);
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::against_portable;

    // the tap-by-tap pass (filters beyond MAX_FUSED taps) against the register-blocked one, and both
    // against the sum in f64: portable code alone
    #[test]
    fn vertical_pass_blocking_keeps_the_operations() {
        let n = 1027;
        let val = |k: usize, m: u64| {
            let v = (k as u64 + 1).wrapping_mul(m).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            ((v >> 40) as f32 / (1u64 << 24) as f32 - 0.3) * 1e3f32.powf((v & 7) as f32 - 3.0)
        };
        let c: Vec<f32> = (0..n).map(|k| val(k, 5)).collect();
        // 13 taps (register-blocked) and 70 (beyond MAX_FUSED: tap by tap)
        for count in [1usize, 13, 70] {
            let rows: Vec<Vec<f32>> = (0..count).map(|t| (0..n).map(|k| val(k, 7 + 2 * t as u64)).collect()).collect();
            let taps: Vec<(&[f32], f32)> =
                rows.iter().enumerate().map(|(t, r)| (&r[..], 0.173_913_04 - t as f32 * 0.01)).collect();
            let mut a = vec![f32::NAN; n];
            let mut d = vec![f32::NAN; n];
            vertical_blocked(CpuExtensions::None, &mut a, &c, taps.iter().copied(), 0.999_999_9);
            vertical_tap_by_tap(&mut d, &c, taps.iter().copied(), 0.999_999_9);
            assert!(a.iter().zip(&d).all(|(x, y)| x.to_bits() == y.to_bits()), "{count} taps");
            // and against the sum written out in f64: close, not bit-equal
            for i in [0, 31, 32, 1026] {
                let want: f64 = taps.iter().map(|&(s, w)| w as f64 * (s[i] as f64 - c[i] as f64)).sum::<f64>()
                    + 0.999_999_9f64 * c[i] as f64;
                let scale: f64 = taps.iter().map(|&(s, _)| s[i].abs() as f64).sum::<f64>() + c[i].abs() as f64;
                assert!((a[i] as f64 - want).abs() <= 1e-5 * scale, "{count} taps at {i}");
            }
        }
    }

    fn vertical_rows(count: usize) -> (Vec<f32>, Vec<Vec<f32>>) {
        let n = 1027;
        let val = |k: usize, m: u64| {
            let v = (k as u64 + 1).wrapping_mul(m).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            ((v >> 40) as f32 / (1u64 << 24) as f32 - 0.3) * 1e3f32.powf((v & 7) as f32 - 3.0)
        };
        let c = (0..n).map(|k| val(k, 5)).collect();
        (c, (0..count).map(|t| (0..n).map(|k| val(k, 7 + 2 * t as u64)).collect()).collect())
    }

    against_portable!(
        fn wide_vertical_pass_equals_the_portable_one_bit_for_bit(|cpu| {
            // 1 and 13 taps (register-blocked) and 70 (beyond MAX_FUSED: tap by tap)
            for count in [1usize, 13, 70] {
                let (c, rows) = vertical_rows(count);
                let taps: Vec<(&[f32], f32)> =
                    rows.iter().enumerate().map(|(t, r)| (&r[..], 0.173_913_04 - t as f32 * 0.01)).collect();
                let mut a = vec![f32::NAN; c.len()];
                let mut b = vec![f32::NAN; c.len()];
                vertical_blocked(cpu, &mut a, &c, taps.iter().copied(), 0.999_999_9);
                vertical_blocked(CpuExtensions::None, &mut b, &c, taps.iter().copied(), 0.999_999_9);
                assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{count} taps");
            }
        })
    );

    against_portable!(
        fn wide_horizontal_pass_equals_the_portable_one_bit_for_bit(|cpu| {
        use super::super::{Address, KAISER_DEFAULT, Kernel};
        for (kernel, src_len, dst_len, address) in [
            (KAISER_DEFAULT, 37, 18, Address::Mirror),
            (KAISER_DEFAULT, 64, 32, Address::BORDER),
            (Kernel::Box, 9, 4, Address::Clamp),
            (Kernel::Lanczos3, 100, 7, Address::Wrap),
            (Kernel::Mitchell, 3, 1, Address::Mirror),
        ] {
            let px = Polyphase::new(&kernel, src_len, dst_len, address);
            for c in [3, 4] {
                let src: Vec<f32> = (0..src_len * c).map(|k| ((k * 7919) % 1000) as f32 * 0.37 - 90.0).collect();
                let mut a = vec![0f32; dst_len * c];
                let mut b = a.clone();
                horizontal_dyn(cpu, &mut a, &src, &px, c);
                horizontal_dyn(CpuExtensions::None, &mut b, &src, &px, c);
                assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{kernel} {src_len}->{dst_len}, {c}");
            }
        }
    })
    );
}
