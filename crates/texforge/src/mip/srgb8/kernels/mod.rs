//! The kernels of the 8-bit path, one file per CPU extension, and the only
//! way to them: these dispatchers, given a [`CpuExtensions`].

#[cfg(target_arch = "x86_64")]
mod avx2;
mod portable;

use super::Pair;
use crate::simd::CpuExtensions;

/// Encode premultiplied linear f32 texels to codes: divide alpha out, sRGB table, alpha unorm.
pub(crate) fn encode_row(cpu: CpuExtensions, data: &[f32], out: &mut [u8], channels: usize) {
    #[cfg(target_arch = "x86_64")]
    if channels == 4 && cpu.avx2() {
        // SAFETY: `avx2()` says the CPU has AVX2.
        return unsafe { avx2::encode_rgba(data, out) };
    }
    let _ = cpu; // (only read on x86_64)
    portable::encode_row(data, out, channels)
}

/// `pair_row` (from two rows of codes) for `c` channels.
pub(crate) fn pair_row_dyn(cpu: CpuExtensions, out: &mut [f32], a: &[u8], b: &[u8], pair: Pair, c: usize) {
    match c {
        1 => portable::pair_row::<1>(out, a, b, pair),
        2 => portable::pair_row::<2>(out, a, b, pair),
        3 => portable::pair_row::<3>(out, a, b, pair),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `avx2()` says the CPU has AVX2.
        _ if cpu.avx2() => unsafe { avx2::pair_row4(out, a, b, pair) },
        _ => portable::pair_row::<4>(out, a, b, pair),
    }
}

/// `pair_row_linear` (from two rows of linear premultiplied values) for `c` channels.
pub(crate) fn pair_row_linear_dyn(cpu: CpuExtensions, out: &mut [f32], a: &[f32], b: &[f32], pair: Pair, c: usize) {
    match c {
        1 => portable::pair_row_linear::<1>(out, a, b, pair),
        2 => portable::pair_row_linear::<2>(out, a, b, pair),
        3 => portable::pair_row_linear::<3>(out, a, b, pair),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `avx2()` says the CPU has AVX2.
        _ if cpu.avx2() => unsafe { avx2::pair_row_linear4(out, a, b, pair) },
        _ => portable::pair_row_linear::<4>(out, a, b, pair),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::srgb;
    use crate::simd::against_portable;

    /// Opaque texels whose colours sweep the bit patterns up to 1.5 and hit every
    /// threshold and its neighbours (the packed table's offsets at each edge),
    /// through `cpu`'s encoder, against the exact encoder.
    fn exact_sweep(cpu: CpuExtensions) {
        let t = srgb::encode_u8_table().thresholds();
        let mut colours: Vec<f32> =
            t[1..].iter().flat_map(|x| [x.to_bits() - 1, x.to_bits(), x.to_bits() + 1]).map(f32::from_bits).collect();
        colours.extend((0..=1.5f32.to_bits()).step_by(37).map(f32::from_bits));
        colours.resize(colours.len().next_multiple_of(3), 0.5);
        let data: Vec<f32> = colours.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 1.0]).collect();
        let mut codes = vec![0u8; data.len()];
        encode_row(cpu, &data, &mut codes, 4);
        for (k, (&v, &code)) in data.iter().zip(&codes).enumerate().filter(|(k, _)| k % 4 != 3) {
            assert_eq!(code, srgb::encode_u8_exact(v), "{}: value {k}: {v:e}", cpu.name());
        }
    }

    #[test]
    fn portable_encoder_matches_the_exact_encoder() {
        exact_sweep(CpuExtensions::None);
    }

    against_portable!(
        fn wide_encoder_matches_the_portable_encoder(|cpu| {
        // premultiplied texels: colour = value x alpha, alpha anywhere (0, negative, NaN, > 1 included)
        let t = srgb::encode_u8_table().thresholds();
        let value = |k: usize| {
            let v = (k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 11;
            let th = t[1 + (v >> 8) as usize % 255];
            match v % 6 {
                0 => th,
                1 => f32::from_bits(th.to_bits() - 1),
                2 => f32::from_bits(th.to_bits() + 1),
                3 => [0.0, -0.0, 1.0, -1.0, f32::NAN, 2.0, 1e-30, f32::INFINITY][(v >> 8) as usize % 8],
                _ => (v >> 20) as f32 / (1u64 << 33) as f32 * 1.2 - 0.05,
            }
        };
        let data: Vec<f32> = (0..200_003)
            .flat_map(|k| {
                // (a run of transparent texels: whole steps of the wide encoder skipped)
                let a = if (64..200).contains(&k) {
                    [0.0, -0.0][k % 2]
                } else if k % 7 == 0 {
                    value(k + 1)
                } else {
                    [1.0, 0.5, 0.25, 1.0 / 255.0][k % 4]
                };
                // alpha 1: the colour is the value itself (thresholds hit exactly)
                [value(4 * k), value(4 * k + 2), value(4 * k + 3)].map(|c| c * a).into_iter().chain([a])
            })
            .collect();
        let mut wide = vec![0u8; data.len()];
        let mut portable = vec![1u8; data.len()];
        encode_row(cpu, &data, &mut wide, 4);
        encode_row(CpuExtensions::None, &data, &mut portable, 4);
        assert!(wide == portable);
        exact_sweep(cpu);
    })
    );

    against_portable!(
        fn wide_pair_row_matches_the_portable_one(|cpu| {
        let n = 37; // output texels (odd: the portable tail runs too)
        let code = |k: usize, m: u64| ((k as u64 + 3).wrapping_mul(m).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as u8;
        // alpha 0 in texels 4-19 of both rows (a transparent run), anywhere else by chance
        let a: Vec<u8> =
            (0..8 * n).map(|k| if (16..80).contains(&k) && k % 4 == 3 { 0 } else { code(k, 11) }).collect();
        let b: Vec<u8> = (0..8 * n)
            .map(|k| if k % 13 == 0 || ((16..80).contains(&k) && k % 4 == 3) { 0 } else { code(k, 17) })
            .collect();
        let linear = |k: usize, m: u64| code(k, m) as f32 * 0.37 - 20.0;
        let la: Vec<f32> = (0..8 * n).map(|k| linear(k, 5)).collect();
        let lb: Vec<f32> = (0..8 * n).map(|k| linear(k, 7)).collect();
        for pair in
            [Pair { x: (0.5, 0.5, 1.0), y: (0.5, 0.5, 1.0) }, Pair { x: (0.3, 0.7, 1.0), y: (0.25, 0.75, 0.999_999_9) }]
        {
            let mut wide = vec![0f32; 4 * n];
            let mut portable = vec![1f32; 4 * n];
            pair_row_dyn(cpu, &mut wide, &a, &b, pair, 4);
            pair_row_dyn(CpuExtensions::None, &mut portable, &a, &b, pair, 4);
            assert!(wide.iter().zip(&portable).all(|(x, y)| x.to_bits() == y.to_bits()));
            pair_row_linear_dyn(cpu, &mut wide, &la, &lb, pair, 4);
            pair_row_linear_dyn(CpuExtensions::None, &mut portable, &la, &lb, pair, 4);
            assert!(wide.iter().zip(&portable).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    })
    );
}
