//! Gradient operators and the height -> normal step, twice: a scalar f64
//! reference that reads every tap through the address mode, and the fast
//! path (padded rows in a ring buffer per band of rows, fixed-size blocks the
//! compiler vectorizes, rayon over bands) that tests compare with it.
//!
//! Every operator is a list of [`Pair`]s of taps, the same list for both
//! directions (the operators are symmetric under transposition):
//! d/dx gets w * (h(x + along, y + across) - h(x - along, y + across)),
//! d/drow gets w * (h(x + across, y + along) - h(x + across, y - along)),
//! and the sum times `norm` is the slope in height units per texel. The
//! weights are small integers and `norm` makes a ramp of slope 1 give 1:
//! sum over pairs of 2 * along * w = 1 / norm. Powers of two where the
//! operator allows it, so ramps come out exact.

use rayon::prelude::*;

use super::{Address, NormalParams, Operator};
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
struct Finish {
    kx: f32,
    ky: f32,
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
    fn block(&self, sx: &[f32; BLOCK], sy: &[f32; BLOCK], out: &mut [f32]) {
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
const BLOCK: usize = 32;

/// One output row from padded rows (each `w + 2r` long, texel x at x + r),
/// `rows[r + d]` being image row y + d.
#[inline(always)]
fn row_general(rows: &[&[f32]], r: usize, pairs: &[Pair], fin: &Finish, out: &mut [f32]) {
    let w = out.len() / 3;
    let mut x0 = 0;
    while x0 < w {
        let n = BLOCK.min(w - x0);
        let (mut sx, mut sy) = ([0.0f32; BLOCK], [0.0f32; BLOCK]);
        for q in pairs {
            let a = q.along;
            let row = rows[(r as i64 + q.across) as usize];
            let (plus, minus) = (&row[x0 + r + a..][..n], &row[x0 + r - a..][..n]);
            for i in 0..n {
                sx[i] += q.w * (plus[i] - minus[i]);
            }
            let col = (x0 as i64 + r as i64 + q.across) as usize;
            let (plus, minus) = (&rows[r + a][col..][..n], &rows[r - a][col..][..n]);
            for i in 0..n {
                sy[i] += q.w * (plus[i] - minus[i]);
            }
        }
        if n == BLOCK {
            fin.block(&sx, &sy, &mut out[3 * x0..]);
        } else {
            let mut tmp = [0.0f32; 3 * BLOCK];
            fin.block(&sx, &sy, &mut tmp);
            out[3 * x0..3 * (x0 + n)].copy_from_slice(&tmp[..3 * n]);
        }
        x0 += n;
    }
}

/// The 3x3 operators fused: smoothing (a0, a1, a0) across, [-1 0 1] along,
/// all six differences in registers (about twice as fast as term passes).
#[inline(always)]
fn row_3x3(rows: &[&[f32]], a0: f32, a1: f32, fin: &Finish, out: &mut [f32]) {
    let w = out.len() / 3;
    let (pm, p0, pp) = (rows[0], rows[1], rows[2]);
    let mut x0 = 0;
    while x0 < w {
        let n = BLOCK.min(w - x0);
        let (mut sx, mut sy) = ([0.0f32; BLOCK], [0.0f32; BLOCK]);
        if n == BLOCK {
            let m: &[f32; BLOCK + 2] = pm[x0..x0 + BLOCK + 2].try_into().expect("row");
            let c: &[f32; BLOCK + 2] = p0[x0..x0 + BLOCK + 2].try_into().expect("row");
            let q: &[f32; BLOCK + 2] = pp[x0..x0 + BLOCK + 2].try_into().expect("row");
            for i in 0..BLOCK {
                sx[i] = a0 * (m[i + 2] - m[i]) + a1 * (c[i + 2] - c[i]) + a0 * (q[i + 2] - q[i]);
                sy[i] = a0 * (q[i] - m[i]) + a1 * (q[i + 1] - m[i + 1]) + a0 * (q[i + 2] - m[i + 2]);
            }
            fin.block(&sx, &sy, &mut out[3 * x0..]);
        } else {
            for i in 0..n {
                let j = x0 + i;
                sx[i] = a0 * (pm[j + 2] - pm[j]) + a1 * (p0[j + 2] - p0[j]) + a0 * (pp[j + 2] - pp[j]);
                sy[i] = a0 * (pp[j] - pm[j]) + a1 * (pp[j + 1] - pm[j + 1]) + a0 * (pp[j + 2] - pm[j + 2]);
            }
            let mut tmp = [0.0f32; 3 * BLOCK];
            fin.block(&sx, &sy, &mut tmp);
            out[3 * x0..3 * (x0 + n)].copy_from_slice(&tmp[..3 * n]);
        }
        x0 += n;
    }
}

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
            // SAFETY: `wide` is only set by `band_avx2`, which runs only on CPUs with AVX2
            Some((a0, a1)) if wide => unsafe { avx2::row_3x3(&rows, a0, a1, fin, out_row) },
            Some((a0, a1)) => row_3x3(&rows, a0, a1, fin, out_row),
            None => row_general(&rows, r, pairs, fin, out_row),
        }
    }
}

/// Unit normals (3 channels, signed, +Y up unless `p.y_down`) of a 1-channel
/// height field, the fast path. Height values and `p.scale` must be finite
/// (readers refuse NaN / Inf); any finite slope gives a finite unit vector.
/// Byte-identical for any number of threads.
pub fn normals(height: &Image, p: &NormalParams) -> Image {
    let mut out = Image::new(height.width(), height.height(), 3);
    normals_into(height, p, &mut out);
    out.semantic = Semantic::Data;
    out
}

/// [`normals`] into an existing 3-channel image of the same size (no allocation).
pub fn normals_into(height: &Image, p: &NormalParams, out: &mut Image) {
    normals_impl(height, p, out, true);
}

/// [`normals_into`] with the wider vector units used when the CPU has them
/// (`wide`) or not: both give the same bits (no fused multiply-add), which a
/// test checks.
pub fn normals_impl(height: &Image, p: &NormalParams, out: &mut Image, wide: bool) {
    assert_eq!(height.channels(), 1, "height fields have one channel");
    assert_eq!((out.width(), out.height(), out.channels()), (height.width(), height.height(), 3), "output size");
    let (w, h) = (height.width() as usize, height.height() as usize);
    let (pairs, norm) = stencil(p.operator);
    let fin = Finish::new(p, norm);
    let avx2 = wide && has_avx2();
    // bands of rows: enough for load balance, few enough that refilling the
    // ring at each band start costs nothing
    let rows_per_band = h.div_ceil(256).max(4);
    out.data_mut().par_chunks_mut(rows_per_band * w * 3).enumerate().for_each(|(b, chunk)| {
        let y0 = b * rows_per_band;
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: the CPU has AVX2 (checked at run time just above)
            unsafe { band_avx2(height, p, &pairs, &fin, y0, chunk) };
            return;
        }
        band(height, p, &pairs, &fin, y0, chunk, false)
    });
}

#[cfg(target_arch = "x86_64")]
fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

#[cfg(not(target_arch = "x86_64"))]
fn has_avx2() -> bool {
    false
}

/// [`band`] compiled for AVX2 (8 lanes instead of SSE2's 4). No FMA, so
/// every operation rounds as in the baseline build.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn band_avx2(height: &Image, p: &NormalParams, pairs: &[Pair], fin: &Finish, y0: usize, out: &mut [f32]) {
    band(height, p, pairs, fin, y0, out, true)
}

/// The fused 3x3 row with explicit 256-bit vectors: the same operations in
/// the same order as [`row_3x3`] and [`Finish::block`] (IEEE sqrt and
/// division, no FMA), so the same bits; the gain is the xyz interleave done
/// with shuffles instead of scalar stores.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::{BLOCK, Finish};

    /// Eight texels' (x, y, z) from three vectors into 24 interleaved floats.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn store_xyz(x: __m256, y: __m256, z: __m256, out: &mut [f32; 24]) {
        let rxy = _mm256_shuffle_ps::<0b10_00_10_00>(x, y); // x0 x2 y0 y2
        let ryz = _mm256_shuffle_ps::<0b11_01_11_01>(y, z); // y1 y3 z1 z3
        let rzx = _mm256_shuffle_ps::<0b11_01_10_00>(z, x); // z0 z2 x1 x3
        let r03 = _mm256_shuffle_ps::<0b10_00_10_00>(rxy, rzx); // x0 y0 z0 x1
        let r14 = _mm256_shuffle_ps::<0b11_01_10_00>(ryz, rxy); // y1 z1 x2 y2
        let r25 = _mm256_shuffle_ps::<0b11_01_11_01>(rzx, ryz); // z2 x3 y3 z3
        let p = out.as_mut_ptr();
        // SAFETY: `out` holds 24 floats; unaligned stores
        unsafe {
            _mm256_storeu_ps(p, _mm256_permute2f128_ps::<0x20>(r03, r14));
            _mm256_storeu_ps(p.add(8), _mm256_permute2f128_ps::<0x30>(r25, r03));
            _mm256_storeu_ps(p.add(16), _mm256_permute2f128_ps::<0x31>(r14, r25));
        }
    }

    #[inline]
    #[target_feature(enable = "avx2")]
    fn load(s: &[f32], i: usize) -> __m256 {
        let s: &[f32; 8] = s[i..i + 8].try_into().expect("8 lanes");
        // SAFETY: 8 floats, unaligned load
        unsafe { _mm256_loadu_ps(s.as_ptr()) }
    }

    /// [`super::row_3x3`] for CPUs with AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) fn row_3x3(rows: &[&[f32]], a0: f32, a1: f32, fin: &Finish, out: &mut [f32]) {
        let w = out.len() / 3;
        let (pm, p0, pp) = (rows[0], rows[1], rows[2]);
        let full = w / BLOCK * BLOCK;
        let (va0, va1) = (_mm256_set1_ps(a0), _mm256_set1_ps(a1));
        let (kx, ky, one, max) =
            (_mm256_set1_ps(fin.kx), _mm256_set1_ps(fin.ky), _mm256_set1_ps(1.0), _mm256_set1_ps(f32::MAX));
        for (bi, out_block) in out[..3 * full].chunks_exact_mut(3 * BLOCK).enumerate() {
            let x0 = bi * BLOCK;
            let m = &pm[x0..x0 + BLOCK + 2];
            let c = &p0[x0..x0 + BLOCK + 2];
            let q = &pp[x0..x0 + BLOCK + 2];
            let mut n = [[_mm256_setzero_ps(); 3]; BLOCK / 8];
            let mut sums = [[_mm256_setzero_ps(); 2]; BLOCK / 8];
            let mut steep = _mm256_setzero_ps();
            for (k, (nk, sk)) in n.iter_mut().zip(sums.iter_mut()).enumerate() {
                let i = 8 * k;
                let (m0, m1, m2) = (load(m, i), load(m, i + 1), load(m, i + 2));
                let (c0, c2) = (load(c, i), load(c, i + 2));
                let (q0, q1, q2) = (load(q, i), load(q, i + 1), load(q, i + 2));
                // a0 (m2 - m0) + a1 (c2 - c0) + a0 (q2 - q0), left to right
                let sx = _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(va0, _mm256_sub_ps(m2, m0)), _mm256_mul_ps(va1, _mm256_sub_ps(c2, c0))),
                    _mm256_mul_ps(va0, _mm256_sub_ps(q2, q0)),
                );
                let sy = _mm256_add_ps(
                    _mm256_add_ps(_mm256_mul_ps(va0, _mm256_sub_ps(q0, m0)), _mm256_mul_ps(va1, _mm256_sub_ps(q1, m1))),
                    _mm256_mul_ps(va0, _mm256_sub_ps(q2, m2)),
                );
                let a = _mm256_mul_ps(kx, sx);
                let b = _mm256_mul_ps(ky, sy);
                let l2 = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(a, a), _mm256_mul_ps(b, b)), one);
                let inv = _mm256_div_ps(one, _mm256_sqrt_ps(l2));
                steep = _mm256_or_ps(steep, _mm256_cmp_ps::<_CMP_GT_OQ>(l2, max));
                *nk = [_mm256_mul_ps(a, inv), _mm256_mul_ps(b, inv), inv];
                *sk = [sx, sy];
            }
            let out_block: &mut [f32; 3 * BLOCK] = out_block.try_into().expect("block");
            if _mm256_movemask_ps(steep) != 0 {
                // the rare steep block: the scalar finish decides for all 32 texels, as in the baseline
                let (mut sx, mut sy) = ([0.0f32; BLOCK], [0.0f32; BLOCK]);
                for (k, sk) in sums.iter().enumerate() {
                    // SAFETY: 8 floats at 8 k within a 32-float array
                    unsafe {
                        _mm256_storeu_ps(sx.as_mut_ptr().add(8 * k), sk[0]);
                        _mm256_storeu_ps(sy.as_mut_ptr().add(8 * k), sk[1]);
                    }
                }
                fin.block(&sx, &sy, out_block);
                continue;
            }
            for (nk, dst) in n.iter().zip(out_block.chunks_exact_mut(24)) {
                store_xyz(nk[0], nk[1], nk[2], dst.try_into().expect("8 texels"));
            }
        }
        if full < w {
            // the tail, fewer than BLOCK texels: the portable code on the last texels
            let rows_tail: Vec<&[f32]> = rows.iter().map(|r| &r[full..]).collect();
            super::row_3x3(&rows_tail, a0, a1, fin, &mut out[3 * full..]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
