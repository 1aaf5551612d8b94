//! Mip chains of environment maps. Each level is a tent filter of radius one
//! output texel over the level above, every tap weighted by its texel's exact
//! solid angle: on the cube the taps beyond a face edge read the neighbouring
//! face (through the seamless border), so no seam appears at any level; on
//! lat-long maps the taps wrap in longitude and continue over the poles, and
//! the solid angle is the integral of cos(latitude) over the texel's row.

use rayon::prelude::*;

use super::cube::{BorderedCube, CubeMap};
use super::dir::{Face, cube_texel_solid_angle, equirect_texel_solid_angle};
use crate::image::{Image, full_chain_len, level_size};

/// Tent taps (parent index, weight) for output texel `i` when `n` texels become `m`.
fn taps(i: u32, n: u32, m: u32) -> Vec<(i64, f32)> {
    let r = n as f64 / m as f64;
    let c = (i as f64 + 0.5) * r;
    let lo = (c - r - 0.5).ceil() as i64;
    let hi = (c + r - 0.5).floor() as i64;
    (lo..=hi)
        .filter_map(|k| {
            let w = 1.0 - ((k as f64 + 0.5) - c).abs() / r;
            (w > 0.0).then_some((k, w as f32))
        })
        .collect()
}

/// The full chain of a cube map, level 0 first (a 1x1 face has one level).
#[must_use]
pub fn cube_mips(cube: &CubeMap) -> Vec<CubeMap> {
    let mut levels = vec![cube.clone()];
    for l in 1..full_chain_len(cube.size(), cube.size()) {
        let next = downsample_cube(levels.last().expect("level"), level_size(cube.size(), l));
        levels.push(next);
    }
    levels
}

fn downsample_cube(parent: &CubeMap, m: u32) -> CubeMap {
    let n = parent.size();
    let c = parent.channels();
    let bordered = BorderedCube::new(parent);
    // a border texel has the solid angle of the edge texel it mirrors
    let omega: Vec<f32> = (0..n * n).map(|k| cube_texel_solid_angle(n, k % n, k / n) as f32).collect();
    let om = |x: i64, y: i64| omega[(y.clamp(0, n as i64 - 1) * n as i64 + x.clamp(0, n as i64 - 1)) as usize];
    let tap_table: Vec<Vec<(i64, f32)>> =
        (0..m).map(|i| taps(i, n, m).into_iter().filter(|&(k, _)| (-1..=n as i64).contains(&k)).collect()).collect();
    let faces = Face::ALL
        .iter()
        .map(|&f| {
            let mut data = vec![0.0f32; (m * m) as usize * c];
            data.par_chunks_mut(m as usize * c).enumerate().for_each(|(j, row)| {
                for i in 0..m as usize {
                    let mut acc = [0.0f32; 4];
                    let mut wsum = 0.0f32;
                    for &(ky, wy) in &tap_table[j] {
                        for &(kx, wx) in &tap_table[i] {
                            let w = wx * wy * om(kx, ky);
                            let t = bordered.texel(f, kx as i32, ky as i32);
                            for k in 0..c {
                                acc[k] += w * t[k];
                            }
                            wsum += w;
                        }
                    }
                    for k in 0..c {
                        row[i * c + k] = acc[k] / wsum;
                    }
                }
            });
            Image::from_vec(m, m, c as u8, data).with_meta_of(parent.face(f))
        })
        .collect();
    CubeMap::from_faces(faces)
}

/// The full chain of a lat-long (or Blinn-Newell) map, level 0 first.
#[must_use]
pub fn equirect_mips(image: &Image) -> Vec<Image> {
    let (w, h) = (image.width(), image.height());
    let mut levels = vec![image.clone()];
    for l in 1..full_chain_len(w, h) {
        let next = downsample_equirect(levels.last().expect("level"), level_size(w, l), level_size(h, l));
        levels.push(next);
    }
    levels
}

fn downsample_equirect(parent: &Image, mw: u32, mh: u32) -> Image {
    let (w, h, c) = (parent.width(), parent.height(), parent.channels());
    let omega: Vec<f32> = (0..h).map(|y| equirect_texel_solid_angle(w, h, y) as f32).collect();
    let half = if w % 2 == 0 { w as i64 / 2 } else { 0 };
    // (row, column shift) of a row index, continuing over the poles
    let row_of = |k: i64| -> (u32, i64) {
        if k < 0 {
            ((-k - 1).min(h as i64 - 1) as u32, half)
        } else if k >= h as i64 {
            ((2 * h as i64 - 1 - k).max(0) as u32, half)
        } else {
            (k as u32, 0)
        }
    };
    let xt: Vec<Vec<(i64, f32)>> = (0..mw).map(|i| taps(i, w, mw)).collect();
    let yt: Vec<Vec<(i64, f32)>> = (0..mh).map(|j| taps(j, h, mh)).collect();
    let mut data = vec![0.0f32; (mw * mh) as usize * c];
    data.par_chunks_mut(mw as usize * c).enumerate().for_each(|(j, row)| {
        for i in 0..mw as usize {
            let mut acc = [0.0f32; 4];
            let mut wsum = 0.0f32;
            for &(ky, wy) in &yt[j] {
                let (ry, shift) = row_of(ky);
                let wr = wy * omega[ry as usize];
                for &(kx, wx) in &xt[i] {
                    let t = parent.texel((kx + shift).rem_euclid(w as i64) as u32, ry);
                    let w = wx * wr;
                    for k in 0..c {
                        acc[k] += w * t[k];
                    }
                    wsum += w;
                }
            }
            for k in 0..c {
                row[i * c + k] = acc[k] / wsum;
            }
        }
    });
    Image::from_vec(mw, mh, c as u8, data).with_meta_of(parent)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn even_sizes_give_the_1_3_3_1_tent() {
        let t = taps(3, 16, 8);
        assert_eq!(t.iter().map(|&(k, _)| k).collect::<Vec<_>>(), [5, 6, 7, 8]);
        let w: Vec<f32> = t.iter().map(|&(_, w)| w).collect();
        assert_eq!(w, [0.25, 0.75, 0.75, 0.25]);
    }
}
