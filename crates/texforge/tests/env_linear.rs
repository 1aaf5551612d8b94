//! The samplings that read the limited piecewise-linear reconstruction,
//! `--sampling linear` (integrated over boxes) and `area` (the default,
//! integrated over footprint polygons), against answers computed here
//! independently: constants, whole-texel area-weighted means with exact
//! solid angles, and no light beyond the texels a footprint overlaps.

use glam::Vec3;
use texforge::env;
use texforge::env::*;

use texforge::image::Image;

const LINEAR: Sampling = Sampling::Linear { scale: 1.0, max: 32 };
const AREA: Sampling = Sampling::Area { scale: 1.0, max: 32 };

/// A fixed pseudo-random value in [0.5, 4.5) for texel index `i`.
fn value(i: u64) -> f32 {
    let mut z = i.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    0.5 + 4.0 * ((z >> 40) as f32 / (1u64 << 24) as f32)
}

fn values(map: &EnvMap) -> Vec<f32> {
    match map {
        EnvMap::Cube(c) => c.faces().iter().flat_map(|f| f.data().to_vec()).collect(),
        EnvMap::Panorama { image, .. } => image.data().to_vec(),
    }
}

#[test]
fn a_constant_map_stays_exactly_constant() {
    let v = 0.7f32;
    let cube = CubeMap::from_fn(12, 3, |_, _, _, _| v);
    let ll = Image::from_fn(48, 24, 3, |_, _, _| v);
    let bn = Image::from_fn(48, 24, 3, |_, _, _| v);
    let sources = [
        EnvMap::Cube(cube),
        EnvMap::Panorama { projection: Projection::LatLong, image: ll },
        EnvMap::Panorama { projection: Projection::BlinnNewell, image: bn },
    ];
    // magnifying, about the same density and minifying, to cubes and panoramas
    for sampling in [LINEAR, AREA] {
        for src in &sources {
            for to in [Layout::Cube, Layout::Panorama(Projection::LatLong), Layout::Panorama(Projection::BlinnNewell)] {
                for size in [3u32, 7, 12, 25, 40] {
                    let out = src.convert(to, size, sampling);
                    let bad: Vec<f32> = values(&out).into_iter().filter(|&x| x != v).collect();
                    assert!(
                        bad.is_empty(),
                        "{sampling:?} {} {size}: {} texels not {v}, e.g. {:?}",
                        to.name(),
                        bad.len(),
                        &bad[..1]
                    );
                }
            }
        }
    }
}

#[test]
fn whole_source_texels_give_the_area_weighted_mean() {
    for (sampling, cube_tolerance) in [(LINEAR, 1e-4), (AREA, 2e-5)] {
        whole_texels(sampling, cube_tolerance);
    }
}

fn whole_texels(sampling: Sampling, cube_tolerance: f64) {
    // values constant per source texel; every output texel covers k x k whole
    // source texels, so its exact average is sum(v Omega) / sum(Omega) of them
    let (w, h, k) = (256u32, 128u32, 4u32);
    let ll = Image::from_fn(w, h, 1, |x, y, _| value((y * w + x) as u64));
    let src = Source::panorama(&ll, Projection::LatLong);
    let out = env::to_panorama(&src, Projection::LatLong, w / k, h / k, sampling);
    let mut worst = 0.0f64;
    for oy in 0..h / k {
        for ox in 0..w / k {
            let (mut num, mut den) = (0.0f64, 0.0f64);
            for y in oy * k..(oy + 1) * k {
                let omega = equirect_texel_solid_angle(w, h, y);
                for x in ox * k..(ox + 1) * k {
                    num += ll.texel(x, y)[0] as f64 * omega;
                    den += omega;
                }
            }
            let want = num / den;
            worst = worst.max((out.texel(ox, oy)[0] as f64 - want).abs() / want);
        }
    }
    assert!(worst < 2e-5, "{sampling:?} lat-long: worst relative error {worst}");

    // linear: the cube's area element enters separably, to second order along
    // each axis; its cross term is left out, an error of about (2 / n)^2 a b / 10
    let n = 64u32;
    let cube = CubeMap::from_fn(n, 1, |f, x, y, _| value(((f.index() as u32 * n + y) * n + x) as u64));
    let out = env::to_cube(&Source::cube(&cube), n / k, sampling);
    let mut worst = 0.0f64;
    for f in Face::ALL {
        for oy in 0..n / k {
            for ox in 0..n / k {
                let (mut num, mut den) = (0.0f64, 0.0f64);
                for y in oy * k..(oy + 1) * k {
                    for x in ox * k..(ox + 1) * k {
                        let omega = cube_texel_solid_angle(n, x, y);
                        num += cube.face(f).texel(x, y)[0] as f64 * omega;
                        den += omega;
                    }
                }
                let want = num / den;
                worst = worst.max((out.face(f).texel(ox, oy)[0] as f64 - want).abs() / want);
            }
        }
    }
    assert!(worst < cube_tolerance, "{sampling:?} cube: worst relative error {worst}");
}

#[test]
fn no_light_reaches_texels_that_do_not_overlap_it() {
    // a bright block of source texels on a sky of 1: an output texel whose
    // footprint stays half a source texel away from the block is exactly 1
    let (w, h) = (120u32, 60u32);
    let (bx, by) = (40..52u32, 20..29u32);
    let ll = Image::from_fn(w, h, 1, |x, y, _| if bx.contains(&x) && by.contains(&y) { 1e3 } else { 1.0 });
    let src = Source::panorama(&ll, Projection::LatLong);
    for (ow, oh) in [(48u32, 24u32), (160, 80), (120, 60)] {
        let (sx, sy) = (w as f32 / ow as f32, h as f32 / oh as f32);
        let near = |o: u32, s: f32, r: &std::ops::Range<u32>| {
            let (a, b) = (o as f32 * s, (o + 1) as f32 * s);
            b > r.start as f32 - 0.5 && a < r.end as f32 + 0.5
        };
        for sampling in [LINEAR, AREA] {
            let out = env::to_panorama(&src, Projection::LatLong, ow, oh, sampling);
            let mut leaks = 0;
            for y in 0..oh {
                for x in 0..ow {
                    if !(near(x, sx, &bx) && near(y, sy, &by)) && out.texel(x, y)[0] != 1.0 {
                        leaks += 1;
                    }
                }
            }
            assert_eq!(leaks, 0, "{sampling:?} {ow}x{oh}: {leaks} texels away from the block are not the sky");
        }
    }
}

#[test]
fn a_suns_rim_gives_no_light_to_the_texels_beside_it() {
    // a 3-degree disc of 1000 on a sky of 1, as exact-enough texel averages (32 x 32
    // sub-texels, weighted by solid angle), minified 4:1 onto a cube: texels that
    // overlap the disc's partly covered rim texels but not the disc itself get
    // (almost) nothing with the area sampling (the rim texels are read as two levels
    // split by a line), while any positive filter of the texels spreads their light
    let (w, h) = (512u32, 256u32);
    let sun = Vec3::new(0.3, 0.5, -0.8).normalize();
    let cos_r = 3.0f32.to_radians().cos();
    let ll = Image::from_fn(w, h, 1, |x, y, _| {
        let (mut acc, mut wsum) = (0.0f64, 0.0f64);
        for j in 0..32 {
            for i in 0..32 {
                let (u, v) =
                    ((x as f32 + (i as f32 + 0.5) / 32.0) / w as f32, (y as f32 + (j as f32 + 0.5) / 32.0) / h as f32);
                let d = latlong_dir(u, v);
                let wgt = (std::f64::consts::PI * v as f64).sin();
                acc += wgt * if d.dot(sun) >= cos_r { 1000.0 } else { 1.0 };
                wsum += wgt;
            }
        }
        (acc / wsum) as f32
    });
    let src = Source::panorama(&ll, Projection::LatLong);
    let n = 32u32; // 4 source texels per face texel at the face centre
    let excess = |s: Sampling| {
        let cube = env::to_cube(&src, n, s);
        let mut worst = 0.0f32;
        for f in Face::ALL {
            for y in 0..n {
                for x in 0..n {
                    // the texel's nearest point to the sun (on a 17 x 17 grid over it), beyond the rim
                    let mut near = f32::MAX;
                    for j in 0..=16 {
                        for i in 0..=16 {
                            let (a, b) =
                                ((x as f32 + i as f32 / 16.0) / n as f32, (y as f32 + j as f32 / 16.0) / n as f32);
                            near = near.min(cube_dir(f, a, b).dot(sun).clamp(-1.0, 1.0).acos());
                        }
                    }
                    let gap = near - cos_r.acos();
                    // off the disc, yet within two source texels of its rim
                    if gap > 1e-3 && gap < 2.0 * std::f32::consts::PI / h as f32 {
                        worst = worst.max(cube.face(f).texel(x, y)[0] - 1.0);
                    }
                }
            }
        }
        worst
    };
    let (area, footprint) = (excess(AREA), excess(Sampling::Footprint { scale: 1.0, max: 32 }));
    assert!(footprint > 1.0, "footprint leaks {footprint}: the test sees the rim");
    assert!(area < 0.05 * footprint && area < 0.5, "area {area} vs footprint {footprint}");
}
