//! Gradient operators and the height -> normal step, twice: a scalar f64
//! reference that reads every tap through the address mode, and the fast
//! path (padded rows in a ring buffer per band of rows, fixed-size blocks the
//! compiler vectorizes (`portable.rs`) or explicit AVX2 (`avx2.rs`), chosen
//! by [`NormalParams::cpu`], rayon over bands) that tests compare with it.
//!
//! Every operator is a list of [`Pair`]s of taps, the same list for both
//! directions (the operators are symmetric under transposition):
//! d/dx gets w * (h(x + along, y + across) - h(x - along, y + across)),
//! d/drow gets w * (h(x + across, y + along) - h(x + across, y - along)),
//! and the sum times `norm` is the slope in height units per texel. The
//! weights are small integers and `norm` makes a ramp of slope 1 give 1:
//! sum over pairs of 2 * along * w = 1 / norm. Powers of two where the
//! operator allows it, so ramps come out exact.

#[cfg(target_arch = "x86_64")]
mod avx2;
mod portable;

use rayon::prelude::*;

use super::{NormalParams, Operator};
use crate::filter::Address;
use crate::image::{Image, Semantic};

/// Two taps on opposite sides of the centre, `along` texels away in the
/// derivative direction and `across` texels off the axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    pub along: usize,
    pub across: i64,
    pub w: f32,
}

/// The pairs of an operator and the factor that makes its ramp response 1.
pub fn stencil(op: Operator) -> (Vec<Pair>, f64) {
    let sep = |smooth: &[f32], derivative: &[(usize, f32)], spacing: usize, scale: f32, out: &mut Vec<Pair>| {
        let half = (smooth.len() / 2) as i64;
        for (j, &a) in smooth.iter().enumerate() {
            for &(along, d) in derivative {
                let across = (j as i64 - half) * spacing as i64;
                out.push(Pair { along: along * spacing, across, w: a * d * scale });
            }
        }
    };
    let mut p = Vec::new();
    let norm = match op {
        Operator::Central => {
            p.push(Pair { along: 1, across: 0, w: 1.0 });
            1.0 / 2.0
        }
        Operator::Sobel => {
            sep(&[1.0, 2.0, 1.0], &[(1, 1.0)], 1, 1.0, &mut p);
            1.0 / 8.0
        }
        Operator::Scharr => {
            sep(&[3.0, 10.0, 3.0], &[(1, 1.0)], 1, 1.0, &mut p);
            1.0 / 32.0
        }
        Operator::Prewitt => {
            sep(&[1.0, 1.0, 1.0], &[(1, 1.0)], 1, 1.0, &mut p);
            1.0 / 6.0
        }
        Operator::Sobel5 => {
            sep(&[1.0, 4.0, 6.0, 4.0, 1.0], &[(1, 2.0), (2, 1.0)], 1, 1.0, &mut p);
            1.0 / 128.0
        }
        Operator::Multiscale => {
            // Sobel at spacing s has ramp response 8 s; weights 1/2, 1/4, 1/4
            // over the common factor 1/128 are 8, 2 and 1.
            for (s, m) in [(1, 8.0), (2, 2.0), (4, 1.0)] {
                sep(&[1.0, 2.0, 1.0], &[(1, 1.0)], s, m, &mut p);
            }
            1.0 / 128.0
        }
    };
    (p, norm)
}

/// The unit normal of slopes (sx, srow) in height units per texel, in f64,
/// safe for any finite slope (the vector is scaled by its largest component first).
fn normal_f64(gx: f64, grow: f64, p: &NormalParams) -> [f64; 3] {
    let nx = -p.scale * gx;
    let ny = if p.y_down { -p.scale * grow } else { p.scale * grow };
    let m = nx.abs().max(ny.abs()).max(1.0);
    let (a, b, c) = (nx / m, ny / m, 1.0 / m);
    let len = (a * a + b * b + c * c).sqrt();
    [a / len, b / len, c / len]
}

/// The scalar reference: every tap read through the address mode, sums in
/// f64. Slow; for tests and the benchmark's checks.
#[must_use]
pub fn normals_reference(height: &Image, p: &NormalParams) -> Image {
    assert_eq!(height.channels(), 1, "height fields have one channel");
    let (w, h) = (height.width() as usize, height.height() as usize);
    let (pairs, norm) = stencil(p.operator);
    let at = |x: i64, y: i64| height.data()[p.address.index(y, h) * w + p.address.index(x, w)] as f64;
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let (mut sx, mut srow) = (0.0, 0.0);
            for q in &pairs {
                let (a, c, w) = (q.along as i64, q.across, q.w as f64);
                sx += w * (at(x + a, y + c) - at(x - a, y + c));
                srow += w * (at(x + c, y + a) - at(x + c, y - a));
            }
            let n = normal_f64(sx * norm, srow * norm, p);
            data.extend(n.iter().map(|&v| v as f32));
        }
    }
    let mut out = Image::from_vec(w as u32, h as u32, 3, data);
    out.semantic = Semantic::Data;
    out
}

/// What the per-texel finish needs: the factors from the sums to the
/// tangent-space components.
#[derive(Debug, Clone, Copy)]
pub(super) struct Finish {
    pub(super) kx: f32,
    pub(super) ky: f32,
    /// 1 / (scale * norm): the z component of the unscaled vector in the steep path.
    kz: f32,
    sx_sign: f32,
    sy_sign: f32,
}

impl Finish {
    fn new(p: &NormalParams, norm: f64) -> Self {
        let k = p.scale * norm;
        let ky_sign = if p.y_down { -1.0 } else { 1.0 };
        // the steep path divides the vector by |k|: the signs carry k's
        let sign = if k < 0.0 { -1.0 } else { 1.0 };
        Finish {
            kx: (-k) as f32,
            ky: (k * ky_sign) as f32,
            kz: (1.0 / k.abs()) as f32,
            sx_sign: -sign as f32,
            sy_sign: (ky_sign * sign) as f32,
        }
    }

    /// Normals of a block of sums (one per texel) into `out` (3 values per texel).
    #[inline(always)]
    pub(super) fn block(&self, sx: &[f32; BLOCK], sy: &[f32; BLOCK], out: &mut [f32]) {
        const N: usize = BLOCK;
        let out: &mut [f32; 3 * N] = (&mut out[..3 * N]).try_into().expect("block");
        let (mut nx, mut ny, mut nz) = ([0.0f32; N], [0.0f32; N], [0.0f32; N]);
        let mut l2max = 0.0f32;
        for i in 0..N {
            let a = self.kx * sx[i];
            let b = self.ky * sy[i];
            let l2 = a * a + b * b + 1.0;
            let inv = 1.0 / l2.sqrt();
            nx[i] = a * inv;
            ny[i] = b * inv;
            nz[i] = inv;
            l2max = if l2 > l2max { l2 } else { l2max };
        }
        if l2max > f32::MAX {
            // a slope beyond ~1e19 (or k * sum overflowed): (sign sx, sign sy,
            // 1 / k) is parallel to the normal and never overflows; scale by
            // its largest component before squaring. Divisions, not a
            // reciprocal: the largest component becomes exactly 1.
            for i in 0..N {
                let (a, b, c) = (self.sx_sign * sx[i], self.sy_sign * sy[i], self.kz);
                let m = a.abs().max(b.abs()).max(c);
                let (a, b, c) = (a / m, b / m, c / m);
                let inv = 1.0 / (a * a + b * b + c * c).sqrt();
                nx[i] = a * inv;
                ny[i] = b * inv;
                nz[i] = c * inv;
            }
        }
        for i in 0..N {
            out[3 * i] = nx[i];
            out[3 * i + 1] = ny[i];
            out[3 * i + 2] = nz[i];
        }
    }
}

/// Texels per block in the fast path.
pub(super) const BLOCK: usize = 32;

/// Copy image row `q` (any integer, through the address mode) into `dst`,
/// padded with `r` addressed texels on each side.
fn fill_padded(height: &Image, address: Address, q: i64, r: usize, dst: &mut [f32]) {
    let (w, h) = (height.width() as usize, height.height() as usize);
    let src = height.row(address.index(q, h) as u32);
    dst[r..r + w].copy_from_slice(src);
    for i in 1..=r {
        dst[r - i] = src[address.index(-(i as i64), w)];
        dst[r + w - 1 + i] = src[address.index((w - 1 + i) as i64, w)];
    }
}

/// Rows [y0, y0 + out.len() / (3 w)) of the normal map.
#[inline(always)]
fn band(height: &Image, p: &NormalParams, pairs: &[Pair], fin: &Finish, y0: usize, out: &mut [f32], wide: bool) {
    let _ = wide; // only read on x86_64
    let w = height.width() as usize;
    let r = p.operator.radius();
    let taps = 2 * r + 1;
    let mut ring = vec![vec![0.0f32; w + 2 * r]; taps];
    let slot = |q: i64| q.rem_euclid(taps as i64) as usize;
    let y0 = y0 as i64;
    for q in y0 - r as i64..=y0 + r as i64 {
        fill_padded(height, p.address, q, r, &mut ring[slot(q)]);
    }
    let three = match p.operator {
        Operator::Central => Some((0.0, 1.0)),
        Operator::Sobel => Some((1.0, 2.0)),
        Operator::Scharr => Some((3.0, 10.0)),
        Operator::Prewitt => Some((1.0, 1.0)),
        Operator::Sobel5 | Operator::Multiscale => None,
    };
    for (i, out_row) in out.chunks_exact_mut(3 * w).enumerate() {
        let y = y0 + i as i64;
        if i > 0 {
            let q = y + r as i64;
            fill_padded(height, p.address, q, r, &mut ring[slot(q)]);
        }
        let rows: Vec<&[f32]> = (-(r as i64)..=r as i64).map(|d| ring[slot(y + d)].as_slice()).collect();
        match three {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `wide` is only set by `avx2::band`, which runs only on CPUs with AVX2
            Some((a0, a1)) if wide => unsafe { avx2::row_3x3(&rows, a0, a1, fin, out_row) },
            Some((a0, a1)) => portable::row_3x3(&rows, a0, a1, fin, out_row),
            None => portable::row_general(&rows, r, pairs, fin, out_row),
        }
    }
}

/// Unit normals (3 channels, signed, +Y up unless `p.y_down`) of a 1-channel
/// height field, the fast path. Height values and `p.scale` must be finite
/// (readers refuse NaN / Inf); any finite slope gives a finite unit vector.
/// Byte-identical for any number of threads.
#[must_use]
pub fn normals(height: &Image, p: &NormalParams) -> Image {
    let mut out = Image::new(height.width(), height.height(), 3);
    normals_into(height, p, &mut out);
    out.semantic = Semantic::Data;
    out
}

/// [`normals`] into an existing 3-channel image of the same size (no allocation).
/// The kernels are `p.cpu`'s; every extension gives the same bits (no fused
/// multiply-add), which a test checks.
pub fn normals_into(height: &Image, p: &NormalParams, out: &mut Image) {
    assert_eq!(height.channels(), 1, "height fields have one channel");
    assert_eq!((out.width(), out.height(), out.channels()), (height.width(), height.height(), 3), "output size");
    let (w, h) = (height.width() as usize, height.height() as usize);
    let (pairs, norm) = stencil(p.operator);
    let fin = Finish::new(p, norm);
    let avx2 = p.cpu.avx2();
    // bands of rows: enough for load balance, few enough that refilling the
    // ring at each band start costs nothing
    let rows_per_band = h.div_ceil(256).max(4);
    out.data_mut().par_chunks_mut(rows_per_band * w * 3).enumerate().for_each(|(b, chunk)| {
        let y0 = b * rows_per_band;
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: `avx2()` says the CPU has AVX2
            unsafe { avx2::band(height, p, &pairs, &fin, y0, chunk) };
            return;
        }
        band(height, p, &pairs, &fin, y0, chunk, false)
    });
}

/// Rows `y0..` of [`normals`] (as many as `out` holds: a multiple of
/// 3 x width values), the same bits as those rows of the whole image: a
/// caller that consumes the normals band by band (encoding them) needs no
/// full-size f32 image.
pub fn normals_rows(height: &Image, p: &NormalParams, y0: usize, out: &mut [f32]) {
    assert_eq!(height.channels(), 1, "height fields have one channel");
    let w = height.width() as usize;
    assert!(
        out.len().is_multiple_of(3 * w) && y0 + out.len() / (3 * w) <= height.height() as usize,
        "rows of the image"
    );
    let (pairs, norm) = stencil(p.operator);
    let fin = Finish::new(p, norm);
    #[cfg(target_arch = "x86_64")]
    if p.cpu.avx2() {
        // SAFETY: `avx2()` says the CPU has AVX2
        unsafe { avx2::band(height, p, &pairs, &fin, y0, out) };
        return;
    }
    band(height, p, &pairs, &fin, y0, out, false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::{CpuExtensions, against_portable};

    /// Smooth shape plus texel noise: every operator term matters.
    fn field(w: u32, h: u32) -> Image {
        Image::from_fn(w, h, 1, |x, y, _| {
            let (u, v) = (x as f32 / w as f32, y as f32 / h as f32);
            let noise = (x.wrapping_mul(0x9E37_79B9) ^ y.wrapping_mul(0x85EB_CA6B)) >> 8;
            0.3 * (6.0 * u).sin() * (4.0 * v + 1.0).cos() + 0.05 * (noise as f32 / (1u32 << 24) as f32)
        })
    }

    /// The normals of `height` through `cpu`'s kernels.
    fn normals_on(cpu: CpuExtensions, height: &Image, p: &NormalParams) -> Image {
        let mut out = Image::new(height.width(), height.height(), 3);
        normals_into(height, &NormalParams { cpu, ..*p }, &mut out);
        out
    }

    against_portable!(
        fn wide_vector_path_gives_the_same_bits_as_the_baseline(|cpu| {
            let f = field(67, 23);
            let same = |a: &Image, b: &Image| a.data().iter().zip(b.data()).all(|(x, y)| x.to_bits() == y.to_bits());
            for op in Operator::ALL {
                for scale in [3.0, 1e22] {
                    let p = NormalParams { address: Address::Mirror, scale, ..NormalParams::new(op) };
                    assert!(same(&normals_on(cpu, &f, &p), &normals_on(CpuExtensions::None, &f, &p)), "{op:?}");
                }
                // one spike, steep enough to overflow f32 squares: the block around it
                // takes the steep path and the rest of the row does not, in both paths
                let mut spike = Image::new(101, 9, 1);
                spike.data_mut()[4 * 101 + 40] = 1.0;
                let p = NormalParams { address: Address::Wrap, scale: 1e30, y_down: true, ..NormalParams::new(op) };
                let a = normals_on(cpu, &spike, &p);
                assert!(same(&a, &normals_on(CpuExtensions::None, &spike, &p)), "{op:?} spike");
                assert!(a.data().chunks_exact(3).any(|n| n[2] < 1e-10), "{op:?}: the spike is steep");
                assert!(a.data().chunks_exact(3).filter(|n| n == &[0.0, 0.0, 1.0]).count() > 101 * 9 / 2);
            }
        })
    );

    #[test]
    fn every_operator_has_ramp_response_one() {
        for op in Operator::ALL {
            let (pairs, norm) = stencil(op);
            let ramp: f64 = pairs.iter().map(|q| 2.0 * q.along as f64 * q.w as f64).sum();
            assert_eq!(ramp * norm, 1.0, "{op:?}");
            let transverse: f64 = pairs.iter().map(|q| q.across as f64 * q.w as f64).sum();
            assert_eq!(transverse, 0.0, "{op:?} is symmetric across");
            assert!(
                pairs
                    .iter()
                    .all(|q| q.along >= 1 && q.along <= op.radius() && q.across.unsigned_abs() as usize <= op.radius())
            );
        }
    }
}
