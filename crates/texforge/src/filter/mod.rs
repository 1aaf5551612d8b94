//! Resampling filters: continuous kernels ([`Kernel`]), the correspondence
//! function for indices outside the image ([`Address`], docs/texture-mapping.md §2), polyphase
//! weight tables for any size ratio ([`Polyphase`]), and the separable f32
//! passes that apply them.
//!
//! Each weight is the kernel integrated over its source texel's footprint
//! (never point-sampled), and the weights of each output texel are
//! normalized to sum 1. The kernel is scaled by the size ratio r = src / dst,
//! with output texel j centred at (j + 1/2) r in source texels, so any ratio
//! (odd sizes included) is exact: 2n+1 -> n under the box kernel gives the
//! 3-tap (n-x, n, 1+x) / (2n+1).

mod kernel;
mod pass;

#[cfg(test)]
use kernel::bessel_i0;
pub use kernel::{KAISER_DEFAULT, Kernel};
pub(crate) use pass::{horizontal_dyn, resample_2d, rows_first, rows_per_task, vertical_blocked, vertical_row};

/// The colour a [`Address::BORDER`] axis reads outside the image: Vulkan's
/// three `VkBorderColor` constants, or any RGBA (`VK_EXT_custom_border_color`).
/// Straight (unassociated) alpha, linear light, like every texel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Border {
    /// (0, 0, 0, 0): what the filters read outside the image unless told otherwise.
    #[default]
    TransparentBlack,
    /// (0, 0, 0, 1).
    OpaqueBlack,
    /// (1, 1, 1, 1).
    OpaqueWhite,
    /// Any colour.
    Rgba([f32; 4]),
}

impl Border {
    /// The colour as RGBA.
    #[must_use]
    pub fn rgba(self) -> [f32; 4] {
        match self {
            Border::TransparentBlack => [0.0; 4],
            Border::OpaqueBlack => [0.0, 0.0, 0.0, 1.0],
            Border::OpaqueWhite => [1.0; 4],
            Border::Rgba(c) => c,
        }
    }

    /// True for transparent black, the border the passes get without a fix-up.
    #[must_use]
    pub fn is_zero(self) -> bool {
        self.rgba() == [0.0; 4]
    }
}

/// What an index outside [0, n) reads (docs/texture-mapping.md §2, per axis).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Address {
    /// Tile: i mod n.
    Wrap,
    /// Repeat mirrored every other period (edge texels repeated: ... 1 0 | 0 1 ... n-1 | n-1 ...).
    #[default]
    Mirror,
    /// Clamp to the edge texel.
    Clamp,
    /// A fixed border colour (clamp to border): out-of-range taps read it.
    /// The separable passes drop those taps (weight 0, so they read
    /// transparent black); [`Polyphase::base`] tells how much weight the
    /// border has, for adding another colour.
    Border(Border),
}

impl Address {
    /// Clamp to a border of transparent black (the common case, for short).
    pub const BORDER: Address = Address::Border(Border::TransparentBlack);

    /// The border colour, when this is a border mode.
    #[must_use]
    pub fn border(self) -> Option<Border> {
        match self {
            Address::Border(b) => Some(b),
            _ => None,
        }
    }

    /// The source texel that index `i` reads in an axis of `n` texels; None for the border.
    #[must_use]
    pub fn map(self, i: i64, n: usize) -> Option<usize> {
        let n = n as i64;
        if (0..n).contains(&i) {
            return Some(i as usize);
        }
        Some(match self {
            Address::Wrap => i.rem_euclid(n),
            Address::Mirror => {
                let m = i.rem_euclid(2 * n);
                if m < n { m } else { 2 * n - 1 - m }
            }
            Address::Clamp => i.clamp(0, n - 1),
            Address::Border(_) => return None,
        } as usize)
    }

    /// The source texel that index `i` reads, the border read as the edge
    /// (for what has no border value: height fields, whose
    /// `NormalParams::check` refuses it).
    #[inline]
    pub(crate) fn index(self, i: i64, n: usize) -> usize {
        self.map(i, n).unwrap_or_else(|| i.clamp(0, n as i64 - 1) as usize)
    }

    /// Lower-case name, as the command line spells it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Address::Wrap => "wrap",
            Address::Mirror => "mirror",
            Address::Clamp => "clamp",
            Address::Border(_) => "border",
        }
    }
}

/// The weights that take an axis of `src_len` texels to `dst_len`: for
/// output j, `taps` (index, weight) pairs, indices already through the
/// address mode (border taps have weight 0, so a border output sums to
/// less than 1: the border is transparent black).
///
/// The passes evaluate output j as `base[j] * s[r] + sum_k w_k (s[i_k] - s[r])`
/// with r = `centre[j]` (its largest tap) and `base[j]` = the sum of its
/// in-image weights (1 unless border taps were dropped): the same value as
/// `sum_k w_k s[i_k]`, but a constant input gives exactly that constant.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyphase {
    pub src_len: usize,
    pub dst_len: usize,
    pub taps: usize,
    /// dst_len * taps source indices.
    pub index: Vec<u32>,
    /// dst_len * taps weights.
    pub weight: Vec<f32>,
    /// Per output: the reference source index (the largest tap).
    pub centre: Vec<u32>,
    /// Per output: the sum of the weights of taps inside the image.
    pub base: Vec<f32>,
    /// Per output: its taps read consecutive texels (`index[k + 1] = index[k] + 1`),
    /// as everywhere but where an address mode folds an edge.
    pub run: Vec<bool>,
    /// Every output has the same weights (one phase: ratio 2, say).
    pub uniform: bool,
}

impl Polyphase {
    /// The f64 weights before rounding to f32, as (first source index before
    /// addressing, weights): output j reads source `start + k` with weight `w[k]`.
    #[must_use]
    pub fn weights_f64(kernel: &Kernel, src_len: usize, dst_len: usize) -> Vec<(i64, Vec<f64>)> {
        assert!(src_len > 0 && dst_len > 0);
        let r = src_len as f64 / dst_len as f64;
        // downsampling scales the kernel to the output texel; upsampling keeps it at the source texel
        let scale = r.max(1.0);
        let support = kernel.support() * scale;
        // texel edge i relative to output j's centre, in kernel units, from integers:
        // (i - (j + 1/2) r) / scale = (2 dst i - (2j + 1) src) / den, one rounding,
        // so footprint edges that meet the kernel's breakpoints meet them exactly
        let den = 2.0 * if r >= 1.0 { src_len } else { dst_len } as f64;
        let (s2, d2) = (src_len as i64, 2 * dst_len as i64);
        // the weights depend only on the phase: the integer offset of the centre from
        // the first tap, (2j + 1) src - 2 dst first, which also fixes the tap count
        // (ratio 2 has a single phase, so its table is integrated once)
        let mut phases: std::collections::HashMap<i64, (i64, Vec<f64>)> = std::collections::HashMap::new();
        (0..dst_len)
            .map(|j| {
                let centre = (j as f64 + 0.5) * r;
                let first = (centre - support).floor() as i64;
                let last = (centre + support).ceil() as i64; // exclusive
                let phase = (2 * j as i64 + 1) * s2 - d2 * first;
                let (lead, w) = phases
                    .entry(phase)
                    .or_insert_with(|| {
                        let edge = |i: i64| (d2 * i - (2 * j as i64 + 1) * s2) as f64 / den;
                        let mut w: Vec<f64> = (first..last).map(|i| kernel.integrate(edge(i), edge(i + 1))).collect();
                        let sum: f64 = w.iter().sum();
                        for v in &mut w {
                            *v /= sum;
                        }
                        // drop zero taps at both ends so the table stays tight
                        let lead = w.iter().take_while(|v| **v == 0.0).count();
                        let trail = w.iter().rev().take_while(|v| **v == 0.0).count();
                        (lead as i64, w[lead..w.len() - trail].to_vec())
                    })
                    .clone();
                (first + lead, w)
            })
            .collect()
    }

    /// The f32 table for `kernel` from `src_len` to `dst_len` texels under `address`.
    /// Equal sizes give the identity (one tap of weight 1): a level that does
    /// not shrink along an axis is not filtered along it.
    #[must_use]
    pub fn new(kernel: &Kernel, src_len: usize, dst_len: usize, address: Address) -> Self {
        if src_len == dst_len {
            return Polyphase {
                src_len,
                dst_len,
                taps: 1,
                index: (0..src_len as u32).collect(),
                weight: vec![1.0; src_len],
                centre: (0..src_len as u32).collect(),
                base: vec![1.0; src_len],
                run: vec![true; src_len],
                uniform: true,
            };
        }
        let rows = Self::weights_f64(kernel, src_len, dst_len);
        let taps = rows.iter().map(|(_, w)| w.len()).max().unwrap_or(1).max(1);
        let mut index = Vec::with_capacity(dst_len * taps);
        let mut weight = Vec::with_capacity(dst_len * taps);
        let mut centre = Vec::with_capacity(dst_len);
        let mut base = Vec::with_capacity(dst_len);
        for (start, w) in rows {
            // the weights are rounded to f32 once, then made to sum to 1 in f32 by
            // putting the rounding residue on the largest tap (so constants stay exact)
            let mut wf: Vec<f32> = w.iter().map(|&v| v as f32).collect();
            let big = (0..wf.len()).max_by(|&a, &b| wf[a].abs().total_cmp(&wf[b].abs())).unwrap_or(0);
            let rest: f32 = wf.iter().enumerate().filter(|(k, _)| *k != big).map(|(_, v)| *v).sum();
            wf[big] = 1.0 - rest;
            // the centre tap is inside the image for every address mode (the
            // output's centre lies in the image); fall back to the nearest texel
            let r = address
                .map(start + big as i64, src_len)
                .unwrap_or_else(|| (start + big as i64).clamp(0, src_len as i64 - 1) as usize);
            centre.push(r as u32);
            let mut inside = 0f32;
            for k in 0..taps {
                match (k < wf.len()).then(|| address.map(start + k as i64, src_len)).flatten() {
                    Some(i) => {
                        index.push(i as u32);
                        weight.push(wf[k]);
                        inside += wf[k];
                    }
                    None => {
                        // padding, or a border tap: reads the centre with weight 0
                        index.push(r as u32);
                        weight.push(0.0);
                    }
                }
            }
            base.push(if address.border().is_some() { inside } else { 1.0 });
        }
        let run = index.chunks_exact(taps).map(|t| t.windows(2).all(|p| p[1] == p[0].wrapping_add(1))).collect();
        let uniform = weight.chunks_exact(taps).all(|w| w == &weight[..taps]);
        Polyphase { src_len, dst_len, taps, index, weight, centre, base, run, uniform }
    }

    /// True when every output is its own source texel (equal sizes).
    #[must_use]
    pub fn is_identity(&self) -> bool {
        self.src_len == self.dst_len && self.taps == 1
    }

    /// The distinct source indices that outputs j0..j1 read (their taps and
    /// centres), ascending: the rows a band of output rows needs.
    #[must_use]
    pub fn reads(&self, j0: usize, j1: usize) -> Vec<u32> {
        let mut needed: Vec<u32> = self.index[j0 * self.taps..j1 * self.taps].to_vec();
        needed.extend(&self.centre[j0..j1]);
        needed.sort_unstable();
        needed.dedup();
        needed
    }

    /// (index, weight) of output j.
    pub fn taps_of(&self, j: usize) -> impl Iterator<Item = (usize, f32)> + '_ {
        let r = j * self.taps..(j + 1) * self.taps;
        self.index[r.clone()].iter().map(|&i| i as usize).zip(self.weight[r].iter().copied())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odd_box_is_the_exact_three_tap_footprint() {
        for n in [1usize, 2, 3, 7, 50] {
            let p = Polyphase::weights_f64(&Kernel::Box, 2 * n + 1, n);
            for (x, (start, w)) in p.iter().enumerate() {
                assert_eq!(*start, 2 * x as i64);
                let d = (2 * n + 1) as f64;
                let want = [(n - x) as f64 / d, n as f64 / d, (1 + x) as f64 / d];
                assert_eq!(w.len(), 3);
                for (a, b) in w.iter().zip(want) {
                    assert!((a - b).abs() < 1e-15, "n={n} x={x}: {w:?} vs {want:?}");
                }
            }
        }
    }

    #[test]
    fn every_phase_sums_to_one_in_f32() {
        for kernel in [Kernel::Box, Kernel::Tent, KAISER_DEFAULT, Kernel::Lanczos3, Kernel::Mitchell] {
            for (src, dst) in [(4096, 2048), (257, 128), (5, 2), (3, 1), (1024, 1), (7, 3)] {
                let p = Polyphase::new(&kernel, src, dst, Address::Clamp);
                let exact = Polyphase::weights_f64(&kernel, src, dst);
                for (j, (_, ew)) in exact.iter().enumerate() {
                    // f32 weights, summed in f64: 1 up to the rounding of each tap
                    let s: f64 = p.taps_of(j).map(|(_, w)| w as f64).sum();
                    let tol = p.taps as f64 * f32::EPSILON as f64;
                    assert!((s - 1.0).abs() <= tol, "{kernel} {src}->{dst} phase {j}: {s}");
                    let s64: f64 = ew.iter().sum();
                    assert!((s64 - 1.0).abs() < 1e-14, "{kernel} {src}->{dst} phase {j}: f64 sum {s64}");
                }
            }
        }
    }

    #[test]
    fn kaiser_closed_form_points() {
        // at x = 0 the window is 1, at integers the sinc is 0
        assert!((KAISER_DEFAULT.eval(0.0) - 1.0).abs() < 1e-15);
        assert!(KAISER_DEFAULT.eval(1.0).abs() < 1e-15);
        assert_eq!(KAISER_DEFAULT.eval(3.0), 0.0);
        // I0(1) = 1.2660658777520082 (Abramowitz & Stegun table 9.8)
        assert!((bessel_i0(1.0) - 1.266_065_877_752_008_2).abs() < 1e-15);
    }

    #[test]
    fn address_modes_follow_the_correspondence_function() {
        let n = 4;
        let row = |a: Address| (-5..9).map(|i| a.map(i, n).map(|v| v as i64).unwrap_or(-1)).collect::<Vec<_>>();
        assert_eq!(row(Address::Wrap), [3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0]);
        assert_eq!(row(Address::Mirror), [3, 3, 2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0, 0]);
        assert_eq!(row(Address::Clamp), [0, 0, 0, 0, 0, 0, 1, 2, 3, 3, 3, 3, 3, 3]);
        assert_eq!(row(Address::BORDER), [-1, -1, -1, -1, -1, 0, 1, 2, 3, -1, -1, -1, -1, -1]);
    }

    #[test]
    fn kernel_integrals_match_closed_forms() {
        // Mitchell integrates to 1 over its support, exactly (piecewise cubic, Gauss exact)
        assert!((Kernel::Mitchell.integrate(-2.0, 2.0) - 1.0).abs() < 1e-14);
        assert!((Kernel::Tent.integrate(-1.0, 0.5) - 0.875).abs() < 1e-15);
        // Lanczos3 at half-texel intervals against a fine midpoint rule
        let (a, b) = (0.3, 0.8);
        let n = 200_000;
        let mid: f64 = (0..n).map(|k| Kernel::Lanczos3.eval(a + (k as f64 + 0.5) * (b - a) / n as f64)).sum::<f64>()
            * (b - a)
            / n as f64;
        assert!((Kernel::Lanczos3.integrate(a, b) - mid).abs() < 1e-10);
    }
}
