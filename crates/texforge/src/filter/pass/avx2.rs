//! The AVX2 kernels of the separable passes, reached only through
//! [`CpuExtensions`](crate::CpuExtensions) (the dispatch in `pass.rs`); each
//! equals its portable twin bit for bit (tested).

use super::super::Polyphase;
use super::portable;

#[target_feature(enable = "avx2")]
pub(crate) unsafe fn vertical_fused(out: &mut [f32], centre: &[f32], taps: &[(&[f32], f32)], b: f32) {
    portable::vertical_fused(out, centre, taps, b)
}

/// The RGBA horizontal pass with two taps per instruction (even taps in the
/// low 128-bit half, odd taps in the high) and four output texels at a time
/// (four independent sums keep the adders busy): lane for lane the
/// operations of `horizontal_one::<4>`, in the same order, so the results are
/// the same bits (tested). Where an output's taps read consecutive texels
/// (everywhere but at edges an address mode folds) each pair of taps is one
/// 256-bit load.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn horizontal4(out: &mut [f32], src: &[f32], px: &Polyphase) {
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

/// The RGB horizontal pass: [`horizontal4`]'s scheme on texels of three
/// values (a fourth lane of zeros, loaded with a mask and never stored), lane
/// for lane the operations of `horizontal_one::<3>`, in the same order (tested).
/// Where an output's taps read consecutive texels, a pair of taps is one
/// 256-bit load spread by a permute into the two halves.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn horizontal3(out: &mut [f32], src: &[f32], px: &Polyphase) {
    use std::arch::x86_64::*;
    let (taps, n) = (px.taps, px.dst_len);
    assert!(out.len() == n * 3 && src.len() == px.src_len * 3, "row sizes");
    assert!(px.index.len() == n * taps && px.weight.len() == n * taps && px.centre.len() == n && px.base.len() == n);
    assert!(px.run.len() == n, "run flags");
    let last = px.src_len - 1;
    let sp = src.as_ptr();
    let rgb = _mm_set_epi32(0, -1, -1, -1);
    let texel = |i: u32| {
        let i = (i as usize).min(last) * 3; // never out of bounds, even for a corrupt table
        // SAFETY: the mask reads lanes 0-2 only, i + 3 <= src.len() by the clamp and the assert above.
        unsafe { _mm_maskload_ps(sp.add(i), rgb) }
    };
    let pairs = taps / 2;
    let spread = _mm256_set_epi32(1, 1, 1, 1, 0, 0, 0, 0);
    let weights = |j: usize, p: usize| {
        // SAFETY: taps 2p and 2p + 1 of output j exist (p < taps / 2, j < n); an unaligned 8-byte load.
        let w2 = _mm_castpd_ps(unsafe { _mm_load_sd(px.weight.as_ptr().add(j * taps + 2 * p).cast()) });
        _mm256_permutevar8x32_ps(_mm256_castps128_ps256(w2), spread)
    };
    const HOISTED: usize = 32;
    let mut hoisted = [_mm256_setzero_ps(); HOISTED];
    let hoist = px.uniform && pairs <= HOISTED && n > 0;
    if hoist {
        for (p, h) in hoisted.iter_mut().enumerate().take(pairs) {
            *h = weights(0, p);
        }
    }
    let finish = |out: &mut [f32], j: usize, acc: __m256, c4: __m128| {
        let mut even = _mm256_castps256_ps128(acc);
        if taps % 2 == 1 {
            let k = j * taps + taps - 1;
            let d = _mm_sub_ps(texel(px.index[k]), c4);
            even = _mm_add_ps(even, _mm_mul_ps(_mm_set1_ps(px.weight[k]), d));
        }
        let odd = _mm256_extractf128_ps::<1>(acc);
        let o = _mm_add_ps(_mm_add_ps(even, odd), _mm_mul_ps(_mm_set1_ps(px.base[j]), c4));
        let dst: &mut [f32; 3] = (&mut out[j * 3..j * 3 + 3]).try_into().expect("one texel");
        // SAFETY: the mask writes lanes 0-2 only, which dst holds.
        unsafe { _mm_maskstore_ps(dst.as_mut_ptr(), rgb, o) };
    };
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
    // [r0 g0 b0 r1 | g1 b1 r2 g2] -> [r0 g0 b0 _ | r1 g1 b1 _] (lane 3 and 7 are then
    // garbage: they are never stored, and lanes do not mix)
    let apart = _mm256_set_epi32(5, 5, 4, 3, 2, 2, 1, 0);
    let mut j = 0;
    while j + 4 <= n {
        // a pair load reads 8 values from texel first + 2p: 2 beyond the pair
        let ok = px.run[j..j + 4].iter().all(|&r| r)
            && (0..4).all(|q| (px.index[(j + q) * taps] as usize + taps) * 3 + 2 <= src.len());
        if !ok {
            one(out, j);
            j += 1;
            continue;
        }
        let c4: [__m128; 4] = std::array::from_fn(|q| texel(px.centre[j + q]));
        let c: [__m256; 4] = std::array::from_fn(|q| _mm256_set_m128(c4[q], c4[q]));
        // SAFETY: (first + taps) * 3 + 2 <= src.len() (checked above), so every pair load lies in src.
        let first: [*const f32; 4] = std::array::from_fn(|q| unsafe { sp.add(px.index[(j + q) * taps] as usize * 3) });
        let mut acc = [_mm256_setzero_ps(); 4];
        #[allow(clippy::needless_range_loop)] // p also steps through the source and the weight table
        for p in 0..pairs {
            for q in 0..4 {
                // SAFETY: values up to 3 (first + 2p) + 8 <= 3 (first + taps) + 2 lie in src.
                let s = _mm256_permutevar8x32_ps(unsafe { _mm256_loadu_ps(first[q].add(6 * p)) }, apart);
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
