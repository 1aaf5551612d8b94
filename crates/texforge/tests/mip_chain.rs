//! Mip and rip chains through the library: the hard cases of issue 3, each
//! against a value computed independently (closed forms, exact sums, an f64
//! reference written here).

use texforge::Error;
use texforge::filter::{Address, KAISER_DEFAULT, Kernel, Polyphase};
use texforge::image::{AlphaMode, ColorSpace, Image, Levels, Semantic, level_size, srgb};
use texforge::mip::{self, MipOptions, Source, Toksvig};

const KERNELS: [Kernel; 5] = [Kernel::Box, Kernel::Tent, KAISER_DEFAULT, Kernel::Lanczos3, Kernel::Mitchell];

fn opts(kernel: Kernel, from: Source, address: Address) -> MipOptions {
    MipOptions { kernel, from, address_u: address, address_v: address, ..Default::default() }
}

/// A smooth-ish pseudo-random image (hash of the texel), values in [0, 1).
fn noise(w: u32, h: u32, c: u8) -> Image {
    Image::from_fn(w, h, c, |x, y, ch| {
        let mut v = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        v ^= (ch as u64 + 1).wrapping_mul(0x1656_67B1_9E37_79F9);
        v = (v ^ (v >> 29)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        ((v >> 40) as f32) / (1u64 << 24) as f32
    })
}

/// f64 reference of one separable level from `data` (w x h x c, plain
/// values, no alpha handling), with its own loops over the f64 weight table.
fn reference_level(
    data: &[f64],
    (w, h, c): (usize, usize, usize),
    kernel: &Kernel,
    (dw, dh): (usize, usize),
    address: Address,
) -> Vec<f64> {
    let axis = |n: usize, d: usize| -> Vec<Vec<(usize, f64)>> {
        if n == d {
            return (0..n).map(|i| vec![(i, 1.0)]).collect();
        }
        Polyphase::weights_f64(kernel, n, d)
            .into_iter()
            .map(|(start, w)| {
                w.iter().enumerate().filter_map(|(k, &wk)| address.map(start + k as i64, n).map(|i| (i, wk))).collect()
            })
            .collect()
    };
    let (ax, ay) = (axis(w, dw), axis(h, dh));
    let mut out = vec![0f64; dw * dh * c];
    for (y, ty) in ay.iter().enumerate() {
        for (x, tx) in ax.iter().enumerate() {
            for ch in 0..c {
                let mut acc = 0.0;
                for &(sy, wy) in ty {
                    for &(sx, wx) in tx {
                        acc += wy * wx * data[(sy * w + sx) * c + ch];
                    }
                }
                out[(y * dw + x) * c + ch] = acc;
            }
        }
    }
    out
}

/// The f64 reference chain (plain values) under `o`.
fn reference_chain(img: &Image, o: &MipOptions) -> Vec<Vec<f64>> {
    let (w, h, c) = (img.width(), img.height(), img.channels());
    let base: Vec<f64> = img.data().iter().map(|&v| v as f64).collect();
    let mut out = vec![base.clone()];
    for l in 1..mip::mip_level_count(w, h, o) {
        let (sw, sh, src) = match o.from {
            Source::Base => (w, h, &base),
            Source::Previous => (level_size(w, l - 1), level_size(h, l - 1), &out[l as usize - 1]),
        };
        let dst = (level_size(w, l) as usize, level_size(h, l) as usize);
        let lvl = reference_level(src, (sw as usize, sh as usize, c), &o.kernel, dst, o.address_u);
        out.push(lvl);
    }
    out
}

fn max_abs_diff(a: &Image, b: &[f64]) -> f64 {
    a.data().iter().zip(b).map(|(&x, &y)| (x as f64 - y).abs()).fold(0.0, f64::max)
}

#[test]
fn srgb_checkerboard_averages_in_linear_light() {
    // a 50% checkerboard of codes 0 and 255: linear mean 0.5 encodes to 188, not 128
    let mut img = Image::from_fn(8, 8, 3, |x, y, _| ((x + y) % 2) as f32);
    img.color_space = ColorSpace::Srgb;
    for kernel in [Kernel::Box, Kernel::Tent] {
        let chain = mip::build_mip_chain(&img, &opts(kernel, Source::Previous, Address::Wrap)).unwrap();
        assert_eq!(chain.len(), 4);
        for level in &chain[1..] {
            for &v in level.data() {
                assert_eq!(srgb::encode_u8(v), 188, "{kernel}");
            }
        }
    }
}

#[test]
fn hard_sizes_match_the_f64_reference_for_every_kernel() {
    for (w, h) in [(1, 1), (1, 9), (9, 1), (2, 1), (3, 3), (5, 7), (257, 129), (16385, 3)] {
        let img = noise(w, h, 3);
        for kernel in KERNELS {
            for from in [Source::Base, Source::Previous] {
                if (w, h) == (16385, 3) && from == Source::Base && kernel != Kernel::Box {
                    continue; // wide from-base kernels on 16385 texels: covered by the box, keeps the test fast
                }
                let o = opts(kernel, from, Address::Mirror);
                let chain = mip::build_mip_chain(&img, &o).unwrap();
                let reference = reference_chain(&img, &o);
                assert_eq!(chain.len() as u32, texforge::image::full_chain_len(w, h));
                for (l, (level, r)) in chain.iter().zip(&reference).enumerate() {
                    assert_eq!(
                        (level.width(), level.height()),
                        (level_size(w, l as u32), level_size(h, l as u32)),
                        "{w}x{h} level {l} size"
                    );
                    let err = max_abs_diff(level, r);
                    assert!(err < 2e-6, "{w}x{h} {kernel} {from:?} level {l}: max error {err:e}");
                }
            }
        }
    }
}

#[test]
fn constant_images_stay_exactly_constant() {
    for (w, h) in [(1, 1), (2, 1), (3, 3), (5, 7), (64, 16), (33, 65)] {
        for kernel in KERNELS {
            for address in [Address::Wrap, Address::Mirror, Address::Clamp] {
                for from in [Source::Base, Source::Previous] {
                    let value = [0.3f32, 0.7, 1e-3];
                    let img = Image::from_fn(w, h, 3, |_, _, c| value[c]);
                    let chain = mip::build_mip_chain(&img, &opts(kernel, from, address)).unwrap();
                    for (l, level) in chain.iter().enumerate() {
                        for px in level.data().chunks_exact(3) {
                            assert_eq!(px, value, "{w}x{h} {kernel} {address:?} {from:?} level {l}");
                        }
                    }
                }
            }
        }
    }
    // opaque RGBA stays exact too (premultiplying by 1 is exact)
    let img = Image::from_fn(13, 6, 4, |_, _, c| [0.25, 0.5, 0.9, 1.0][c]);
    for level in mip::build_mip_chain(&img, &MipOptions::default()).unwrap() {
        assert!(level.data().chunks_exact(4).all(|p| p == [0.25, 0.5, 0.9, 1.0]));
    }
}

#[test]
fn box_chain_preserves_the_mean() {
    for (w, h) in [(64, 64), (257, 129), (5, 7), (16385, 3)] {
        let img = noise(w, h, 1);
        let mean = |i: &Image| i.data().iter().map(|&v| v as f64).sum::<f64>() / i.texel_count() as f64;
        let m0 = mean(&img);
        for from in [Source::Base, Source::Previous] {
            for level in mip::build_mip_chain(&img, &opts(Kernel::Box, from, Address::Clamp)).unwrap() {
                let m = mean(&level);
                assert!(
                    (m - m0).abs() < 1e-6 * m0,
                    "{w}x{h} {from:?} {}x{}: {m} vs {m0}",
                    level.width(),
                    level.height()
                );
            }
        }
    }
}

#[test]
fn wrap_tiles_at_every_level() {
    // Rolling the input by 8 texels rolls level l by 8 >> l, bit for bit: the
    // seam is treated exactly like the interior, so every level still tiles.
    let (w, h) = (64u32, 32u32);
    let img = noise(w, h, 2);
    let rolled = Image::from_fn(w, h, 2, |x, y, c| img.texel((x + w - 8) % w, (y + h - 8) % h)[c]);
    for kernel in KERNELS {
        for from in [Source::Base, Source::Previous] {
            let o =
                MipOptions { kernel, from, address_u: Address::Wrap, address_v: Address::Wrap, ..Default::default() };
            let (a, b) = (mip::build_mip_chain(&img, &o).unwrap(), mip::build_mip_chain(&rolled, &o).unwrap());
            for l in 0..=3u32 {
                let s = 8 >> l;
                let (lw, lh) = (w >> l, h >> l);
                for y in 0..lh {
                    for x in 0..lw {
                        assert_eq!(
                            a[l as usize].texel(x, y),
                            b[l as usize].texel((x + s) % lw, (y + s) % lh),
                            "{kernel} {from:?} level {l} ({x}, {y})"
                        );
                    }
                }
            }
        }
    }
    // and a sinusoid that tiles stays one sinusoid at every level (only its
    // amplitude shrinks): no seam between the right column and the left one
    let smooth =
        Image::from_fn(64, 64, 1, |x, _, _| (std::f64::consts::TAU * (x as f64 + 0.5) / 64.0).sin() as f32 * 0.5 + 0.5);
    for kernel in KERNELS {
        let chain = mip::build_mip_chain(&smooth, &opts(kernel, Source::Previous, Address::Wrap)).unwrap();
        for level in &chain[1..5] {
            let n = level.width();
            let wave = |x: u32| (std::f64::consts::TAU * (x as f64 + 0.5) / n as f64).sin();
            let gain = (0..n).map(|x| (level.texel(x, 0)[0] as f64 - 0.5) * wave(x)).sum::<f64>()
                / (0..n).map(|x| wave(x).powi(2)).sum::<f64>();
            assert!(gain > 0.2, "{kernel} {n}: gain {gain}");
            for x in 0..n {
                let want = 0.5 + gain * wave(x);
                assert!((level.texel(x, 0)[0] as f64 - want).abs() < 2e-6, "{kernel} {n} column {x}");
            }
        }
    }
}

#[test]
fn kaiser_weights_sum_to_one_for_every_phase() {
    for k in [KAISER_DEFAULT, Kernel::Kaiser { width: 1.5, alpha: 8.0, stretch: 0.8 }] {
        for (src, dst) in [(2, 1), (3, 1), (5, 2), (257, 128), (4096, 2048), (1000, 7), (16385, 8192)] {
            for (j, (_, w)) in Polyphase::weights_f64(&k, src, dst).iter().enumerate() {
                let s: f64 = w.iter().sum();
                assert!((s - 1.0).abs() < 1e-13, "{k} {src}->{dst} phase {j}: {s}");
            }
        }
    }
}

#[test]
fn hdr_spikes_stay_finite_and_keep_their_energy() {
    for spike in [65504f32, 1e30] {
        let mut img = Image::new(64, 64, 3);
        img.texel_mut(37, 21).copy_from_slice(&[spike, spike, spike]);
        let e0 = spike as f64;
        for kernel in KERNELS {
            for address in [Address::Wrap, Address::Mirror] {
                let chain = mip::build_mip_chain(&img, &opts(kernel, Source::Previous, address)).unwrap();
                for (l, level) in chain.iter().enumerate() {
                    assert_eq!(level.nonfinite().0, 0, "{kernel} level {l}");
                    let area = (1u64 << (2 * l)) as f64;
                    let e: f64 = level.data().iter().step_by(3).map(|&v| v as f64).sum::<f64>() * area;
                    assert!(((e - e0) / e0).abs() < 1e-6, "{spike} {kernel} {address:?} level {l}: energy {e} vs {e0}");
                }
            }
        }
    }
}

#[test]
fn transparent_texels_leave_no_colour_fringes() {
    // opaque green on the left, fully transparent (but red) on the right
    let img =
        Image::from_fn(40, 24, 4, |x, _, c| if x < 17 { [0.0, 1.0, 0.0, 1.0][c] } else { [1.0, 0.0, 0.0, 0.0][c] });
    assert_eq!(img.alpha, AlphaMode::Straight);
    for kernel in KERNELS {
        for from in [Source::Base, Source::Previous] {
            for level in &mip::build_mip_chain(&img, &opts(kernel, from, Address::Clamp)).unwrap()[1..] {
                for px in level.data().chunks_exact(4) {
                    assert_eq!(px[0], 0.0, "{kernel} {from:?}: red leaked into {px:?}");
                    if px[3] > 0.01 {
                        assert!((px[1] - 1.0).abs() < 1e-5, "{kernel}: green diluted to {px:?}");
                    }
                }
            }
        }
    }
}

#[test]
fn coverage_is_kept_within_one_percent() {
    // cones of random radius on an 8-texel grid: alpha-tested "foliage" that thins
    // out down a plain chain, with sizes varied enough that coarse levels stay graded
    let cells = noise(32, 32, 1);
    let img = Image::from_fn(256, 256, 4, |x, y, c| {
        if c < 3 {
            return 0.5;
        }
        let r = 1.0 + 3.0 * cells.texel(x / 8, y / 8)[0];
        let (dx, dy) = ((x % 8) as f32 + 0.5 - 4.0, (y % 8) as f32 + 0.5 - 4.0);
        (1.0 - (dx * dx + dy * dy).sqrt() / r).max(0.0)
    });
    let t = 0.5;
    let c0 = mip::alpha_coverage(&img, t, 1.0);
    assert!(c0 > 0.05 && c0 < 0.5, "{c0}");
    let plain = mip::build_mip_chain(&img, &MipOptions::default()).unwrap();
    let kept = mip::build_mip_chain(&img, &MipOptions { coverage: Some(t), ..Default::default() }).unwrap();
    let mut drifted = false;
    for (l, (p, k)) in plain.iter().zip(&kept).enumerate() {
        if p.texel_count() < 256 {
            break; // a level of n texels can only hit coverage in steps of 1/n
        }
        let (cp, ck) = (mip::alpha_coverage(p, t, 1.0), mip::alpha_coverage(k, t, 1.0));
        drifted |= (cp - c0).abs() > 0.01;
        assert!((ck - c0).abs() <= 0.01, "level {l}: coverage {ck} vs {c0}");
    }
    assert!(drifted, "the test image must lose coverage without --coverage");
}

fn random_normals(w: u32, h: u32) -> Image {
    let n = noise(w, h, 2);
    let mut img = Image::from_fn(w, h, 3, |x, y, c| {
        let p = n.texel(x, y);
        let (a, b) = (p[0] * 1.6 - 0.8, p[1] * 1.6 - 0.8);
        let z = (1.0 - a * a - b * b).max(0.0).sqrt();
        let len = (a * a + b * b + z * z).sqrt();
        [a / len, b / len, z / len][c] * 0.5 + 0.5
    });
    img.semantic = Semantic::NormalMap;
    img
}

#[test]
fn normal_map_levels_have_unit_length() {
    let img = random_normals(37, 64);
    for channels in [2, 3, 4] {
        let src = if channels == 3 { img.clone() } else { img.to_channels(channels) };
        let o = MipOptions { normal_map: true, ..MipOptions::for_image(&img) };
        for level in mip::build_mip_chain(&src, &o).unwrap() {
            assert_eq!(level.channels(), channels);
            for px in level.data().chunks_exact(channels) {
                let (x, y) = (px[0] as f64 * 2.0 - 1.0, px[1] as f64 * 2.0 - 1.0);
                let z = if channels >= 3 { px[2] as f64 * 2.0 - 1.0 } else { (1.0 - x * x - y * y).max(0.0).sqrt() };
                let len = (x * x + y * y + z * z).sqrt();
                assert!((len - 1.0).abs() < 1e-5 || channels == 2, "length {len}");
                if channels == 2 {
                    assert!(x * x + y * y <= 1.0 + 1e-5);
                }
            }
        }
    }
}

#[test]
fn toksvig_roughness_follows_the_normal_spread() {
    // columns alternate between normals tilted +-theta about y: a box level 1 averages
    // them to (0, 0, cos theta), so sigma^2 = (1 - cos theta) / cos theta
    let theta = 0.4f64;
    let mut img = Image::from_fn(16, 16, 3, |x, _, c| {
        let s = if x % 2 == 0 { theta.sin() } else { -theta.sin() };
        ([s, 0.0, theta.cos()][c] * 0.5 + 0.5) as f32
    });
    img.semantic = Semantic::NormalMap;
    let base = 0.3f64;
    let o = MipOptions {
        kernel: Kernel::Box,
        normal_map: true,
        toksvig: Some(Toksvig { base_roughness: base as f32 }),
        ..Default::default()
    };
    let chain = mip::build_mip_chain(&img, &o).unwrap();
    // level 0: unit normals keep the base roughness
    assert!(chain[0].data().chunks_exact(4).all(|p| (p[3] as f64 - base).abs() < 1e-6));
    let s = 2.0 / (base * base) - 2.0;
    let sigma2 = (1.0 - theta.cos()) / theta.cos();
    let s_adj = s / (1.0 + s * sigma2);
    let want = (2.0 / (s_adj + 2.0)).sqrt();
    for level in &chain[1..] {
        for p in level.data().chunks_exact(4) {
            assert!((p[3] as f64 - want).abs() < 1e-5, "{} vs {want}", p[3]);
            assert!((p[2] as f64 - 1.0).abs() < 1e-6, "averaged normal renormalized to +z");
        }
    }
}

#[test]
fn rip_levels_are_every_axis_reduction() {
    let img = noise(37, 20, 3);
    for kernel in [Kernel::Box, KAISER_DEFAULT] {
        for from in [Source::Base, Source::Previous] {
            let o = opts(kernel, from, Address::Clamp);
            let Levels::Rip { x_count, y_count, levels } = mip::build_rip_levels(&img, &o).unwrap() else {
                panic!("rip levels")
            };
            assert_eq!((x_count, y_count), (6, 5));
            let base: Vec<f64> = img.data().iter().map(|&v| v as f64).collect();
            // the reference builds each (i, j) on its own: from the base, or along i then j from previous
            let mut row_ref = vec![base.clone()];
            for i in 1..x_count {
                let (sw, src) =
                    if from == Source::Base { (37, &base) } else { (level_size(37, i as u32 - 1), &row_ref[i - 1]) };
                let dst = (level_size(37, i as u32) as usize, 20);
                let r = reference_level(src, (sw as usize, 20, 3), &kernel, dst, Address::Clamp);
                row_ref.push(r);
            }
            for i in 0..x_count {
                let lw = level_size(37, i as u32) as usize;
                let mut prev = row_ref[i].clone();
                for j in 0..y_count {
                    let lh = level_size(20, j as u32) as usize;
                    if j > 0 {
                        let (sh, src) = if from == Source::Base {
                            (20, &row_ref[i])
                        } else {
                            (level_size(20, j as u32 - 1) as usize, &prev)
                        };
                        prev = reference_level(src, (lw, sh, 3), &kernel, (lw, lh), Address::Clamp);
                    }
                    let level = &levels[j * x_count + i];
                    assert_eq!((level.width() as usize, level.height() as usize), (lw, lh));
                    let err = max_abs_diff(level, &prev);
                    assert!(err < 2e-6, "{kernel} {from:?} ({i}, {j}): {err:e}");
                }
            }
        }
    }
}

#[test]
fn levels_and_min_size_stop_early() {
    let img = noise(100, 40, 1);
    let count = |o: MipOptions| mip::build_mip_chain(&img, &o).unwrap().len();
    assert_eq!(count(MipOptions::default()), 7);
    assert_eq!(count(MipOptions { max_levels: Some(3), ..Default::default() }), 3);
    // levels whose longer side is at least 8: 100, 50, 25, 12 (6 is too small)
    assert_eq!(count(MipOptions { min_size: 8, ..Default::default() }), 4);
    let Levels::Rip { x_count, y_count, .. } =
        mip::build_rip_levels(&img, &MipOptions { min_size: 8, ..Default::default() }).unwrap()
    else {
        panic!()
    };
    assert_eq!((x_count, y_count), (4, 3));
}

#[test]
fn bad_options_are_refused_by_name() {
    let rgb = noise(8, 8, 3);
    let gray = noise(8, 8, 1);
    let e = mip::build_mip_chain(&rgb, &MipOptions { coverage: Some(0.5), ..Default::default() }).unwrap_err();
    assert!(matches!(e.cause(), Error::InvalidInput(_)), "{e:?}");
    assert!(e.to_string().contains("coverage needs an alpha channel") && e.to_string().contains("has 3"), "{e}");
    let e = mip::build_mip_chain(&gray, &MipOptions { normal_map: true, ..Default::default() }).unwrap_err();
    assert!(matches!(e.cause(), Error::InvalidInput(_)) && e.to_string().contains("normal map needs 2"), "{e}");
    for (w, a, s) in [(0.0, 4.0, 1.0), (-1.0, 4.0, 1.0), (3.0, -1.0, 1.0), (3.0, 4.0, 0.0), (f64::NAN, 4.0, 1.0)] {
        let k = Kernel::Kaiser { width: w, alpha: a, stretch: s };
        let e = mip::build_mip_chain(&rgb, &MipOptions { kernel: k, ..Default::default() }).unwrap_err();
        let Error::Parameter(p) = &e else { panic!("{e:?}") };
        assert!(p.name.starts_with("kaiser_"), "{e}");
    }
    let e = mip::build_mip_chain(&rgb, &MipOptions { max_levels: Some(0), ..Default::default() }).unwrap_err();
    let Error::Parameter(p) = &e else { panic!("{e:?}") };
    assert_eq!(p.name, "max_levels");
    assert_eq!(p.rule, texforge::error::Rule::Range { expected: "at least 1".into(), value: "0".into() });
    // the library never names command-line flags
    assert!(!e.to_string().contains("--"), "{e}");
}

#[test]
fn output_is_identical_on_one_and_two_threads() {
    let img = noise(301, 77, 4);
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    for kernel in [Kernel::Box, KAISER_DEFAULT] {
        let o = opts(kernel, Source::Previous, Address::Mirror);
        let a = pool(1).install(|| mip::build_mip_chain(&img, &o).unwrap());
        let b = pool(2).install(|| mip::build_mip_chain(&img, &o).unwrap());
        let bits = |c: &Vec<Image>| c.iter().flat_map(|i| i.data().iter().map(|v| v.to_bits())).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
    }
}

// A coloured border reads as that colour: a constant image of c under a
// border of b gives, at each output texel, c times the weight inside the
// image plus b times the weight outside it (closed form from the f64 weights).
#[test]
fn border_colour_enters_as_its_weight_outside_the_image() {
    use texforge::filter::Border;
    let (w, h) = (13u32, 6u32);
    let c = [0.25f32, 0.5, 0.75];
    let img = Image::from_fn(w, h, 3, |_, _, k| c[k]);
    let border = Border::Rgba([1.0, 0.0, 0.5, 1.0]);
    for kernel in [Kernel::Tent, KAISER_DEFAULT] {
        let o =
            MipOptions { kernel, address_u: Address::Border(border), address_v: Address::Clamp, ..Default::default() };
        let chain = mip::build_mip_chain(&img, &o).unwrap();
        let level = &chain[1];
        let inside: Vec<f64> = Polyphase::weights_f64(&kernel, w as usize, level.width() as usize)
            .iter()
            .map(|(start, wts)| {
                wts.iter()
                    .enumerate()
                    .filter(|(k, _)| (0..w as i64).contains(&(start + *k as i64)))
                    .map(|(_, v)| v)
                    .sum()
            })
            .collect();
        assert!(inside.iter().any(|&v| v < 0.999), "{kernel}: the test needs taps outside");
        for y in 0..level.height() {
            for (x, px) in level.row(y).chunks_exact(3).enumerate() {
                for k in 0..3 {
                    let want = inside[x] * c[k] as f64 + (1.0 - inside[x]) * border.rgba()[k] as f64;
                    assert!((px[k] as f64 - want).abs() < 2e-6, "{kernel} ({x},{y}) ch {k}: {} vs {want}", px[k]);
                }
            }
        }
        // rip level (1, 0) halves only x: the same weights along x, full height
        let rips = mip::build_rip_levels(&img, &o).unwrap();
        let r = &rips.as_slice()[1];
        assert_eq!((r.width(), r.height()), (level.width(), h));
        for y in 0..h {
            for (x, px) in r.row(y).chunks_exact(3).enumerate() {
                let want = inside[x] * c[0] as f64 + (1.0 - inside[x]) * border.rgba()[0] as f64;
                assert!((px[0] as f64 - want).abs() < 2e-6, "{kernel} rip ({x},{y}): {} vs {want}", px[0]);
            }
        }
    }
}

/// The chain of an image given away is the chain of the image lent, level 0
/// included (moved instead of copied), for colour with alpha and for normal maps.
#[test]
fn the_owned_chain_is_the_borrowed_chain() {
    let mut colour = Image::from_fn(19, 12, 4, |x, y, c| ((x * 7 + y * 3 + c as u32 * 5) % 17) as f32 / 16.0);
    colour.alpha = AlphaMode::Straight;
    let mut normals = Image::from_fn(16, 9, 3, |x, y, c| [0.2 + 0.03 * x as f32, 0.1 * y as f32 / 9.0, 1.0][c]);
    normals.semantic = Semantic::NormalMap;
    for (image, opts) in
        [(colour, MipOptions::default()), (normals, MipOptions { normal_map: true, ..MipOptions::default() })]
    {
        let lent = mip::build_mip_chain(&image, &opts).unwrap();
        let given = mip::build_mip_chain_owned(image, &opts).unwrap();
        assert_eq!(lent.len(), given.len());
        for (a, b) in lent.iter().zip(&given) {
            assert_eq!((a.width(), a.height(), a.channels()), (b.width(), b.height(), b.channels()));
            assert!(a.data().iter().zip(b.data()).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }
}
