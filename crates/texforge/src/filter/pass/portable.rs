//! The portable kernels of the separable passes: the references every
//! extension's kernels equal bit for bit.

use super::super::Polyphase;
use super::LANES;

/// The register-blocked vertical pass in portable code: the reference the
/// AVX2 build of the same loop must equal bit for bit (the same IEEE
/// operations in the same order, only wider; Rust never fuses a multiply
/// and an add on its own).
#[inline(always)]
pub(crate) fn vertical_fused(out: &mut [f32], centre: &[f32], taps: &[(&[f32], f32)], b: f32) {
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

/// Horizontal resampling of one row of `C` channels (portable).
#[inline]
pub(crate) fn horizontal_row<const C: usize>(out: &mut [f32], src: &[f32], px: &Polyphase) {
    for (j, o) in out.chunks_exact_mut(C).enumerate() {
        horizontal_one::<C>(o, src, px, j);
    }
}

/// Output texel j of the horizontal pass, portable: even and odd taps
/// accumulate apart (as the wide pass holds them, in two halves of one
/// register), each from zero in tap order, then (even + odd) + base centre.
#[inline]
pub(crate) fn horizontal_one<const C: usize>(o: &mut [f32], src: &[f32], px: &Polyphase, j: usize) {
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
