//! The separable f32 passes. Each output row is computed by one task from
//! its inputs alone, in a fixed order of operations, so the result does not
//! depend on the number of threads. Rows are filtered horizontally first,
//! then combined vertically. Inner loops are plain slices the compiler
//! vectorizes (the vertical pass runs along whole rows), or AVX2 code
//! chosen at run time that equals its portable twin bit for bit.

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

/// Values per register block of the vertical pass: four AVX2 accumulators
/// stay in registers while every tap row streams past them once.
const LANES: usize = 32;

/// Taps the register-blocked vertical pass takes at once; longer filters
/// (very strong minification from the base) run tap by tap.
const MAX_FUSED: usize = 64;

/// out = sum_k w_k (s_k - centre) + b centre, element by element, the taps
/// in the order given: per element, an accumulator starts at zero, adds
/// each tap's w (s - centre) in turn, then b centre. Blocking (in registers,
/// or tap by tap for very long filters) never changes these operations.
#[inline]
pub(crate) fn vertical_blocked<'a>(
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
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2 (checked just above).
        return unsafe { vertical_fused_avx2(out, centre, &fused[..count], b) };
    }
    vertical_fused_portable(out, centre, &fused[..count], b)
}

/// The register-blocked vertical pass in portable code: the reference the
/// AVX2 build of the same loop must equal bit for bit (the same IEEE
/// operations in the same order, only wider; Rust never fuses a multiply
/// and an add on its own).
#[inline(always)]
pub(crate) fn vertical_fused_portable(out: &mut [f32], centre: &[f32], taps: &[(&[f32], f32)], b: f32) {
    let n = out.len();
    let whole = n - n % LANES;
    let mut i = 0;
    while i < whole {
        let c: &[f32; LANES] = centre[i..i + LANES].try_into().expect("block");
        let mut acc = [0f32; LANES];
        for &(s, w) in taps {
            let s: &[f32; LANES] = s[i..i + LANES].try_into().expect("block");
            for l in 0..LANES {
                acc[l] += w * (s[l] - c[l]);
            }
        }
        let o: &mut [f32; LANES] = (&mut out[i..i + LANES]).try_into().expect("block");
        for l in 0..LANES {
            o[l] = acc[l] + b * c[l];
        }
        i += LANES;
    }
    for i in whole..n {
        let c = centre[i];
        let mut acc = 0f32;
        for &(s, w) in taps {
            acc += w * (s[i] - c);
        }
        out[i] = acc + b * c;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn vertical_fused_avx2(out: &mut [f32], centre: &[f32], taps: &[(&[f32], f32)], b: f32) {
    vertical_fused_portable(out, centre, taps, b)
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

/// The RGBA horizontal pass with two taps per instruction (even taps in the
/// low 128-bit half, odd taps in the high) and four output texels at a time
/// (four independent sums keep the adders busy): lane for lane the
/// operations of `horizontal_one::<4>`, in the same order, so the results are
/// the same bits (tested). Where an output's taps read consecutive texels
/// (everywhere but at edges an address mode folds) each pair of taps is one
/// 256-bit load.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn horizontal4_avx2(out: &mut [f32], src: &[f32], px: &Polyphase) {
    use std::arch::x86_64::*;
    let (taps, n) = (px.taps, px.dst_len);
    assert!(out.len() == n * 4 && src.len() == px.src_len * 4, "row sizes");
    assert!(px.index.len() == n * taps && px.weight.len() == n * taps && px.centre.len() == n && px.base.len() == n);
    assert!(px.run.len() == n, "run flags");
    // every index and centre is below src_len (Polyphase::new maps them through the address mode)
    debug_assert!(px.index.iter().chain(&px.centre).all(|&i| (i as usize) < px.src_len));
    let last = px.src_len - 1;
    let sp = src.as_ptr();
    let texel = |i: u32| {
        let i = (i as usize).min(last) * 4; // never out of bounds, even for a corrupt table
        // SAFETY: i + 4 <= src.len() by the clamp and the assert above.
        unsafe { _mm_loadu_ps(sp.add(i)) }
    };
    let pairs = taps / 2;
    // [0 0 0 0 1 1 1 1]: two adjacent weights to the two halves
    let spread = _mm256_set_epi32(1, 1, 1, 1, 0, 0, 0, 0);
    let weights = |j: usize, p: usize| {
        // SAFETY: taps 2p and 2p + 1 of output j exist (p < taps / 2, j < n); an unaligned 8-byte load.
        let w2 = _mm_castpd_ps(unsafe { _mm_load_sd(px.weight.as_ptr().add(j * taps + 2 * p).cast()) });
        _mm256_permutevar8x32_ps(_mm256_castps128_ps256(w2), spread)
    };
    // one phase: the weight vectors once per row
    const HOISTED: usize = 32;
    let mut hoisted = [_mm256_setzero_ps(); HOISTED];
    let hoist = px.uniform && pairs <= HOISTED && n > 0;
    if hoist {
        for (p, h) in hoisted.iter_mut().enumerate().take(pairs) {
            *h = weights(0, p);
        }
    }
    // sum of the odd taps, the even ones (tail tap included), centre and base -> texel j
    let finish = |out: &mut [f32], j: usize, acc: __m256, c4: __m128| {
        let mut even = _mm256_castps256_ps128(acc);
        if taps % 2 == 1 {
            let k = j * taps + taps - 1;
            let d = _mm_sub_ps(texel(px.index[k]), c4);
            even = _mm_add_ps(even, _mm_mul_ps(_mm_set1_ps(px.weight[k]), d));
        }
        let odd = _mm256_extractf128_ps::<1>(acc);
        let o = _mm_add_ps(_mm_add_ps(even, odd), _mm_mul_ps(_mm_set1_ps(px.base[j]), c4));
        let dst: &mut [f32; 4] = (&mut out[j * 4..j * 4 + 4]).try_into().expect("one texel");
        // SAFETY: dst holds exactly 4 floats.
        unsafe { _mm_storeu_ps(dst.as_mut_ptr(), o) };
    };
    // one output texel, any taps (folded edges included)
    let one = |out: &mut [f32], j: usize| {
        let idx = &px.index[j * taps..][..taps];
        let c4 = texel(px.centre[j]);
        let c = _mm256_set_m128(c4, c4);
        let mut acc = _mm256_setzero_ps();
        for p in 0..pairs {
            let s = _mm256_set_m128(texel(idx[2 * p + 1]), texel(idx[2 * p]));
            acc = _mm256_add_ps(acc, _mm256_mul_ps(weights(j, p), _mm256_sub_ps(s, c)));
        }
        finish(out, j, acc, c4);
    };
    let mut j = 0;
    // four consecutive-tap outputs at once
    while j + 4 <= n {
        let ok = px.run[j..j + 4].iter().all(|&r| r)
            && (0..4).all(|q| px.index[(j + q) * taps] as usize + taps <= px.src_len);
        if !ok {
            one(out, j);
            j += 1;
            continue;
        }
        let c4: [__m128; 4] = std::array::from_fn(|q| texel(px.centre[j + q]));
        let c: [__m256; 4] = std::array::from_fn(|q| _mm256_set_m128(c4[q], c4[q]));
        // SAFETY: first + taps <= src_len (checked above), so every pair load lies in src.
        let first: [*const f32; 4] = std::array::from_fn(|q| unsafe { sp.add(px.index[(j + q) * taps] as usize * 4) });
        let mut acc = [_mm256_setzero_ps(); 4];
        #[allow(clippy::needless_range_loop)] // p also steps through the source and the weight table
        for p in 0..pairs {
            for q in 0..4 {
                // SAFETY: texels first + 2p and first + 2p + 1 are below first + taps <= src_len.
                let s = unsafe { _mm256_loadu_ps(first[q].add(8 * p)) };
                let w = if hoist { hoisted[p] } else { weights(j + q, p) };
                acc[q] = _mm256_add_ps(acc[q], _mm256_mul_ps(w, _mm256_sub_ps(s, c[q])));
            }
        }
        for q in 0..4 {
            finish(out, j + q, acc[q], c4[q]);
        }
        j += 4;
    }
    while j < n {
        one(out, j);
        j += 1;
    }
}

/// Output texel j of the horizontal pass, portable: even and odd taps
/// accumulate apart (as the wide pass holds them, in two halves of one
/// register), each from zero in tap order, then (even + odd) + base centre.
#[inline]
fn horizontal_one<const C: usize>(o: &mut [f32], src: &[f32], px: &Polyphase, j: usize) {
    let taps = px.taps;
    let r = px.centre[j] as usize;
    let centre: [f32; C] = std::array::from_fn(|c| src[r * C + c]);
    let mut even = [0f32; C];
    let mut odd = [0f32; C];
    let idx = &px.index[j * taps..][..taps];
    let wts = &px.weight[j * taps..][..taps];
    for (k, (&i, &w)) in idx.iter().zip(wts).enumerate() {
        let s = &src[i as usize * C..][..C];
        let acc = if k % 2 == 0 { &mut even } else { &mut odd };
        for c in 0..C {
            acc[c] += w * (s[c] - centre[c]);
        }
    }
    let b = px.base[j];
    for c in 0..C {
        o[c] = (even[c] + odd[c]) + b * centre[c];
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
pub fn resample_2d(src: &[f32], channels: usize, px: &Polyphase, py: &Polyphase) -> Vec<f32> {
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
                    vertical_row(out_row, src_rows, py, j); // (x is the identity)
                } else if px.is_identity() {
                    out_row.copy_from_slice(src_rows(j));
                } else {
                    horizontal_dyn(out_row, src_rows(j), px, channels);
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
                vertical_row(&mut scratch, src_rows, py, t * per + k);
                horizontal_dyn(out_row, &scratch, px, channels);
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
            horizontal_dyn(f, src_rows(i as usize), px, channels);
        }
        let row = |i: usize| {
            let k = needed.binary_search(&(i as u32)).expect("filtered row");
            &filtered[k * dst_row..][..dst_row]
        };
        for (k, out_row) in chunk.chunks_exact_mut(dst_row).enumerate() {
            vertical_row(out_row, row, py, j0 + k);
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
        let c: Vec<f32> = (0..n).map(|k| val(k, 5)).collect();
        // 13 taps (register-blocked) and 70 (beyond MAX_FUSED: tap by tap)
        for count in [1usize, 13, 70] {
            let rows: Vec<Vec<f32>> = (0..count).map(|t| (0..n).map(|k| val(k, 7 + 2 * t as u64)).collect()).collect();
            let taps: Vec<(&[f32], f32)> =
                rows.iter().enumerate().map(|(t, r)| (&r[..], 0.173_913_04 - t as f32 * 0.01)).collect();
            let mut a = vec![f32::NAN; n];
            let mut b = vec![f32::NAN; n];
            let mut d = vec![f32::NAN; n];
            vertical_blocked(&mut a, &c, taps.iter().copied(), 0.999_999_9);
            vertical_fused_portable(&mut b, &c, &taps, 0.999_999_9);
            vertical_tap_by_tap(&mut d, &c, taps.iter().copied(), 0.999_999_9);
            assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{count} taps");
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
