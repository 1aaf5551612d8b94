//! The portable row kernels of the fast path (the compiler vectorizes their
//! fixed-size blocks); `avx2.rs` builds the same code for AVX2.

use super::{BLOCK, Finish, Pair};

/// One output row from padded rows (each `w + 2r` long, texel x at x + r),
/// `rows[r + d]` being image row y + d.
#[inline(always)]
pub(super) fn row_general(rows: &[&[f32]], r: usize, pairs: &[Pair], fin: &Finish, out: &mut [f32]) {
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
pub(super) fn row_3x3(rows: &[&[f32]], a0: f32, a1: f32, fin: &Finish, out: &mut [f32]) {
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
