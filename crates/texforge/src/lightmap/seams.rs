//! Seam stitching: where two charts share an edge in 3D, bilinear lookups on
//! the two sides of the seam should agree. Along every seam we place
//! constraint points (three per texel of edge length); each ties the bilinear
//! value on side A to the one on side B. The stitched map minimises
//! sum (x - x0)^2 + lambda sum_c (A_c x - B_c x)^2
//! (after Iwanicki, "Lighting technology of The Last of Us", 2013), solved
//! per channel by conjugate gradients on the normal equations
//! (I + lambda D^T D) x = x0, in a fixed order (deterministic).

use std::collections::HashMap;

use glam::Vec2;

use crate::image::Image;
use crate::mesh::Mesh;

/// One seam edge: the same 3D edge as (start, end) UV pixel positions on each side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seam {
    pub a: (Vec2, Vec2),
    pub b: (Vec2, Vec2),
}

/// Edges shared by exactly two triangles (welded by exact position) whose
/// light-map UVs differ: chart borders that meet in 3D. `size` is the map size.
pub fn find_seams(mesh: &Mesh, size: Vec2) -> Vec<Seam> {
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    let mut id = |i: u32| {
        let p = mesh.positions[i as usize];
        let n = ids.len() as u32;
        *ids.entry([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).or_insert(n)
    };
    let mut edges: HashMap<(u32, u32), Vec<(Vec2, Vec2)>> = HashMap::new();
    let mut order: Vec<(u32, u32)> = vec![];
    for t in &mesh.triangles {
        for k in 0..3 {
            let (i, j) = (t[k], t[(k + 1) % 3]);
            let (p, q) = (id(i), id(j));
            if p == q {
                continue;
            }
            let (ui, uj) = (mesh.uvs[i as usize] * size, mesh.uvs[j as usize] * size);
            // orient by welded id so both sides list the same 3D endpoint first
            let (key, uvs) = if p < q { ((p, q), (ui, uj)) } else { ((q, p), (uj, ui)) };
            let e = edges.entry(key).or_default();
            if e.is_empty() {
                order.push(key);
            }
            e.push(uvs);
        }
    }
    order
        .into_iter()
        .filter_map(|key| {
            let e = &edges[&key];
            let differ = |a: (Vec2, Vec2), b: (Vec2, Vec2)| (a.0 - b.0).length() > 1e-3 || (a.1 - b.1).length() > 1e-3;
            (e.len() == 2 && differ(e[0], e[1])).then(|| Seam { a: e[0], b: e[1] })
        })
        .collect()
}

/// The four texels and bilinear weights of a lookup at pixel position `p`
/// (texel centres at +0.5, clamped at the borders).
pub fn bilinear_taps(p: Vec2, w: u32, h: u32) -> [(usize, f32); 4] {
    let x = (p.x - 0.5).clamp(0.0, w as f32 - 1.0);
    let y = (p.y - 0.5).clamp(0.0, h as f32 - 1.0);
    let (x0, y0) = (x.floor() as u32, y.floor() as u32);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let i = |x: u32, y: u32| (y * w + x) as usize;
    [
        (i(x0, y0), (1.0 - fx) * (1.0 - fy)),
        (i(x1, y0), fx * (1.0 - fy)),
        (i(x0, y1), (1.0 - fx) * fy),
        (i(x1, y1), fx * fy),
    ]
}

/// Constraint rows: (+taps of side A, -taps of side B).
fn constraints(seams: &[Seam], w: u32, h: u32) -> Vec<[(usize, f32); 8]> {
    let mut rows = vec![];
    for s in seams {
        let len = (s.a.1 - s.a.0).length().max((s.b.1 - s.b.0).length());
        let k = ((len * 3.0).ceil() as usize).max(1);
        for j in 0..k {
            let t = (j as f32 + 0.5) / k as f32;
            let pa = s.a.0.lerp(s.a.1, t);
            let pb = s.b.0.lerp(s.b.1, t);
            let (ta, tb) = (bilinear_taps(pa, w, h), bilinear_taps(pb, w, h));
            let mut row = [(0usize, 0f32); 8];
            for q in 0..4 {
                row[q] = ta[q];
                row[q + 4] = (tb[q].0, -tb[q].1);
            }
            rows.push(row);
        }
    }
    rows
}

/// Stitch `images` (all the same size) along `seams`; returns the mean
/// absolute seam mismatch of the first channel of the first image before
/// and after.
pub fn stitch(images: &mut [&mut Image], seams: &[Seam], lambda: f32, iterations: usize) -> (f64, f64) {
    let (w, h) = (images[0].width(), images[0].height());
    let rows = constraints(seams, w, h);
    if rows.is_empty() {
        return (0.0, 0.0);
    }
    // only texels that some constraint touches can move (the system is the
    // identity elsewhere): solve on those, renumbered compactly
    let mut touched: Vec<usize> = rows.iter().flatten().map(|&(i, _)| i).collect();
    touched.sort_unstable();
    touched.dedup();
    let local: HashMap<usize, usize> = touched.iter().enumerate().map(|(k, &i)| (i, k)).collect();
    let rows: Vec<[(usize, f32); 8]> = rows.iter().map(|r| r.map(|(i, c)| (local[&i], c))).collect();
    let mismatch = |x: &[f32]| {
        rows.iter().map(|r| r.iter().map(|&(i, c)| c * x[i]).sum::<f32>().abs() as f64).sum::<f64>() / rows.len() as f64
    };
    let n = touched.len();
    let (mut before, mut after) = (0.0, 0.0);
    for (k, img) in images.iter_mut().enumerate() {
        let c = img.channels();
        for ch in 0..c {
            let x0: Vec<f32> = touched.iter().map(|&i| img.data()[i * c + ch]).collect();
            // A x = x + lambda D^T (D x)
            let apply = |x: &[f32], out: &mut [f32]| {
                out.copy_from_slice(x);
                for r in &rows {
                    let d: f32 = r.iter().map(|&(i, c)| c * x[i]).sum();
                    for &(i, c) in r {
                        out[i] += lambda * c * d;
                    }
                }
            };
            let mut x = x0.clone();
            let mut ax = vec![0.0; n];
            apply(&x, &mut ax);
            let mut r: Vec<f32> = x0.iter().zip(&ax).map(|(b, a)| b - a).collect();
            let mut p = r.clone();
            let mut rr: f64 = r.iter().map(|v| (*v as f64) * (*v as f64)).sum();
            let scale: f64 = x0.iter().map(|v| (*v as f64) * (*v as f64)).sum::<f64>().max(1e-30);
            let mut ap = vec![0.0; n];
            for _ in 0..iterations {
                if rr <= 1e-14 * scale {
                    break;
                }
                apply(&p, &mut ap);
                let pap: f64 = p.iter().zip(&ap).map(|(a, b)| *a as f64 * *b as f64).sum();
                if pap <= 0.0 {
                    break;
                }
                let alpha = rr / pap;
                for i in 0..n {
                    x[i] += (alpha * p[i] as f64) as f32;
                    r[i] -= (alpha * ap[i] as f64) as f32;
                }
                let rr_new: f64 = r.iter().map(|v| (*v as f64) * (*v as f64)).sum();
                let beta = rr_new / rr;
                rr = rr_new;
                for i in 0..n {
                    p[i] = r[i] + (beta * p[i] as f64) as f32;
                }
            }
            if k == 0 && ch == 0 {
                before = mismatch(&x0);
                after = mismatch(&x);
            }
            for (&i, v) in touched.iter().zip(x) {
                img.data_mut()[i * c + ch] = v;
            }
        }
    }
    (before, after)
}
