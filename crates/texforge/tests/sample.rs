//! The 2-D sampler against an f64 reference written apart from it
//! (tests/sample_reference: the Vulkan texture chapter's equations,
//! VK_EXT_texture_filter_anisotropic, the EWA contract), and the hard cases
//! of issue 14: level switches, tiny textures, address modes at awkward
//! coordinates, far coordinates, border bleeding, degenerate and non-finite
//! derivatives, anisotropy ratios, sRGB, refused states, determinism.

use crate::sample_reference;

use sample_reference::{self as reference, RefLevel, RefTexture};
use texforge::Error;
use texforge::image::{ColorSpace, Image, Levels, Texture};
use texforge::io::{self, Encoding, ReadOptions};
use texforge::mip::{self, CpuExtensions, MipOptions};
use texforge::sample::{Address, Border, Filter, Footprint, MipMode, Query, Rho, SampledTexture, Sampler};

/// SplitMix64: seeded, the same numbers everywhere.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn f(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f()
    }
    /// True one time in n.
    fn one_in(&mut self, n: u64) -> bool {
        self.next().is_multiple_of(n)
    }
    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[(self.next() % items.len() as u64) as usize]
    }
}

fn random_image(w: u32, h: u32, channels: u8, seed: u64) -> Image {
    let mut rng = Rng(seed);
    Image::from_fn(w, h, channels, |_, _, _| rng.f() as f32)
}

const BORDERS: [Border; 4] =
    [Border::TransparentBlack, Border::OpaqueBlack, Border::OpaqueWhite, Border::Rgba([0.2, 0.7, 0.4, 0.6])];

fn addresses() -> Vec<Address> {
    let mut a = vec![Address::Wrap, Address::Mirror, Address::Clamp];
    a.extend(BORDERS.map(Address::Border));
    a
}

/// A library texture and the reference's, from the same chain.
struct Pair {
    name: String,
    lib: SampledTexture,
    reference: RefTexture,
    rip_lib: SampledTexture,
    rip_reference: RefTexture,
}

fn pair(w: u32, h: u32, channels: u8, seed: u64) -> Pair {
    let image = random_image(w, h, channels, seed);
    let opts = MipOptions::for_image(&image);
    let chain = mip::build_mip_chain(&image, &opts).unwrap();
    let rips = mip::build_rip_levels(&image, &opts).unwrap();
    let rip_lib =
        SampledTexture::new(&Texture { faces: 1, layers: 1, is_array: false, levels: rips.clone().map(|i| vec![i]) })
            .unwrap();
    Pair {
        name: format!("{w}x{h}x{channels}"),
        lib: SampledTexture::new(&Texture::mip(chain.clone())).unwrap(),
        reference: RefTexture::mips(&chain),
        rip_lib,
        rip_reference: RefTexture::rips(&rips),
    }
}

/// NPOT, non-square, a row, a single texel, and every channel mapping (RGBA, RGB, gray, gray + alpha).
fn textures() -> Vec<Pair> {
    vec![pair(37, 13, 4, 1), pair(64, 1, 3, 2), pair(1, 1, 4, 3), pair(16, 16, 1, 4), pair(5, 24, 2, 5)]
}

/// A random query: uv over several periods (negative too), sometimes far away or on an edge;
/// derivatives from 1/32 to 1024 texels per pixel, anisotropy up to 64, any angles.
fn random_query(rng: &mut Rng, w: u32, h: u32) -> Query {
    let coord = |rng: &mut Rng| match rng.next() % 10 {
        0..=5 => rng.range(-2.0, 3.0),
        6 => rng.range(-50.0, 50.0),
        7 => (rng.next() % 5) as f64 - 2.0 + rng.range(-1e-3, 1e-3),
        _ => rng.pick(&[-1.0, 1.0]) * rng.range(1e3, 1e5),
    };
    let uv = [coord(rng), coord(rng)];
    let zero = rng.one_in(20);
    let major = if zero { 0.0 } else { rng.range(-5.0, 10.0).exp2() };
    // ratio 1 exactly now and then (N = 1 or 2 then hangs on rounding, so the aniso footprints skip it)
    let ratio = if rng.one_in(20) { 1.0 } else { rng.range(0.0, 6.0).exp2() };
    let a = rng.range(0.0, std::f64::consts::TAU);
    // the minor side perpendicular most of the time (a screen-aligned ellipse), else at any angle
    let b = if rng.one_in(4) { rng.range(0.0, std::f64::consts::TAU) } else { a + std::f64::consts::FRAC_PI_2 };
    let (w, h) = (f64::from(w), f64::from(h));
    let mut dx = [(major * a.cos() / w) as f32, (major * a.sin() / h) as f32];
    let mut dy = [(major / ratio * b.cos() / w) as f32, (major / ratio * b.sin() / h) as f32];
    if rng.one_in(2) {
        std::mem::swap(&mut dx, &mut dy);
    }
    Query { uv, duv_dx: dx, duv_dy: dy }
}

/// Worst |library - reference| over random queries for every footprint, mip mode,
/// rho, address (u: each mode; v: a random one) and texture, filters random.
///
/// Bound: 2e-5 on premultiplied values in [0, 1]. The library works in f32 after an
/// exact f64 reduction of the coordinate: a probe position carries an error of a few
/// f32 ulps of its reduced coordinate (|u| <= 3, times the texture size <= 64, plus the
/// probe offset), ~1e-5 texels, and a bilinear value moves by at most the step between
/// neighbouring texels (<= 1) per texel; lambda carries ~1e-6 of f32 log2 error, which
/// moves a level blend by as much; each weighted sum of <= 16 probes adds a few ulps.
/// Where f32 rounding may flip a discontinuity (within 1e-4 texel of a nearest edge, 1e-4
/// of a nearest-level or mag/min switch, a step of N) the query is skipped and counted.
const BOUND: f64 = 2e-5;

#[test]
fn fast_path_matches_the_reference() {
    let mut rng = Rng(0x5EED);
    let footprints = [
        (Footprint::Isotropic, 1.0),
        (Footprint::Rip, 1.0),
        (Footprint::Aniso, 2.0),
        (Footprint::Aniso, 4.0),
        (Footprint::Aniso, 16.0),
        (Footprint::Ewa, 8.0),
    ];
    let filters = [Filter::Nearest, Filter::Linear];
    let (mut total, mut skipped, mut ewa_wide) = (0usize, 0usize, 0usize);
    let mut why = std::collections::BTreeMap::new();
    let mut wide_worst = 0.0f64;
    let mut worst = vec![(0.0f64, String::new()); footprints.len()];
    for tex in textures() {
        for (fi, &(footprint, max_aniso)) in footprints.iter().enumerate() {
            let (lib, reference) = if footprint == Footprint::Rip {
                (&tex.rip_lib, &tex.rip_reference)
            } else {
                (&tex.lib, &tex.reference)
            };
            for mip in [MipMode::None, MipMode::Nearest, MipMode::Linear] {
                for rho in [Rho::Exact, Rho::MaxAxis] {
                    for address_u in addresses() {
                        let mut s = Sampler {
                            mag: rng.pick(&filters),
                            min: rng.pick(&filters),
                            mip,
                            address_u,
                            address_v: rng.pick(&addresses()),
                            max_anisotropy: max_aniso,
                            footprint,
                            rho,
                            ..Sampler::default()
                        };
                        // a bias and an LOD range now and then
                        if rng.one_in(3) {
                            s.lod_bias = rng.range(-1.5, 1.5) as f32;
                        }
                        if rng.one_in(4) {
                            s.min_lod = rng.range(-1.0, 1.5) as f32;
                            s.max_lod = s.min_lod + rng.range(0.0, 3.0) as f32;
                        }
                        let mut look = lib.lookup(&s).unwrap();
                        for _ in 0..8 {
                            let q = random_query(&mut rng, lib.width(), lib.height());
                            let (dx, dy) = (reference::wide(q.duv_dx), reference::wide(q.duv_dy));
                            if footprint == Footprint::Ewa && reference::ewa_window(reference, &s, dx, dy) > 2e5 {
                                continue; // keeps the reference's exact window affordable
                            }
                            total += 1;
                            let got = look.sample(q.uv, q.duv_dx, q.duv_dy);
                            let (want, trace) = reference::sample(reference, &s, q.uv, dx, dy);
                            if trace.fragile {
                                skipped += 1;
                                *why.entry(trace.why).or_insert(0usize) += 1;
                                continue;
                            }
                            let diff = (0..4).map(|c| (f64::from(got[c]) - want[c]).abs()).fold(0.0, f64::max);
                            if trace.ewa_wide {
                                // the library truncates EWA windows wider than twice the level (see
                                // Trace::ewa_wide): counted and measured apart, not bounded
                                ewa_wide += 1;
                                wide_worst = wide_worst.max(diff);
                                continue;
                            }
                            let what = format!("{} {s:?} {q:?}: got {got:?}, reference {want:?}", tex.name);
                            assert!(diff <= BOUND, "|library - reference| = {diff:e} > {BOUND:e} (bound): {what}");
                            if diff > worst[fi].0 {
                                worst[fi] = (diff, what);
                            }
                        }
                    }
                }
            }
        }
    }
    for ((footprint, n), (diff, _)) in footprints.iter().zip(&worst) {
        eprintln!("{footprint:?} {n}: max |library - reference| = {diff:.3e}");
    }
    eprintln!(
        "{total} queries, {skipped} skipped near a discontinuity {why:?}, {ewa_wide} EWA windows wider than the level (max difference there {wide_worst:.3e})"
    );
    // skipping is rare (fragile queries are a thin set): a guard against a reference that skips everything
    assert!(total > 5000 && skipped * 20 < total, "{skipped} of {total} queries skipped (at most 5 % expected)");
}

/// A chain built by hand whose level l is the constant l / 10 (gray, opaque): lambda is readable
/// from the result.
fn level_valued(w: u32, h: u32) -> (SampledTexture, RefTexture) {
    let n = texforge::image::full_chain_len(w, h);
    let levels: Vec<Image> = (0..n)
        .map(|l| {
            let (lw, lh) = (texforge::image::level_size(w, l), texforge::image::level_size(h, l));
            Image::from_fn(lw, lh, 1, |_, _, _| l as f32 / 10.0)
        })
        .collect();
    (SampledTexture::new(&Texture::mip(levels.clone())).unwrap(), RefTexture::mips(&levels))
}

// Bound 1e-6: a blend of two constant levels in f32 (a few ulps of values <= 1).
#[test]
fn lambda_at_integer_levels() {
    let (lib, reference) = level_valued(16, 16);
    // one texel per pixel: rho = 1 exactly, lambda = the bias exactly
    let (dx, dy) = ([1.0 / 16.0, 0.0], [0.0, 1.0 / 16.0]);
    let cases = [
        // (mip mode, bias, expected value = level / 10 blend)
        (MipMode::Nearest, 0.5, 0.0), // d = 1/2: ceil(d + 1/2) - 1 = 0
        (MipMode::Nearest, 0.501, 0.1),
        (MipMode::Nearest, 1.5, 0.1),
        (MipMode::Nearest, 1.501, 0.2),
        (MipMode::Nearest, 0.499, 0.0),
        (MipMode::Linear, 1.0, 0.1), // an integer: level 1 alone
        (MipMode::Linear, 2.0, 0.2),
        (MipMode::Linear, 1.25, 0.125),
        (MipMode::Linear, 4.0, 0.4),  // the last level, q = 4
        (MipMode::Linear, 9.0, 0.4),  // beyond q: clamped to the last level
        (MipMode::None, 3.0, 0.0),    // level 0 whatever lambda says
        (MipMode::Linear, -2.0, 0.0), // magnified: level 0
    ];
    for (mip, bias, want) in cases {
        let s = Sampler { mip, lod_bias: bias, ..Sampler::default() };
        let mut look = lib.lookup(&s).unwrap();
        // lambda = bias at rho = 1, clamped to [min_lod, max_lod] = [0, 1000]
        assert_eq!(look.lambda(dx, dy), bias.max(0.0), "lambda at rho = 1, bias {bias}");
        let got = look.sample([0.3, 0.6], dx, dy)[0];
        let (r, _) = reference::sample(&reference, &s, [0.3, 0.6], reference::wide(dx), reference::wide(dy));
        assert!((f64::from(got) - want).abs() < 1e-6, "{mip:?} bias {bias}: {got}, want {want} (bound 1e-6)");
        assert!((r[0] - want).abs() < 1e-6, "reference {mip:?} bias {bias}: {}, want {want} (bound 1e-6)", r[0]);
    }
}

// Bound: exact for the magnified (nearest) side, 2e-5 against the reference for the minified side.
#[test]
fn magnification_minification_switch() {
    let image = random_image(16, 16, 3, 9);
    let chain = mip::build_mip_chain(&image, &MipOptions::for_image(&image)).unwrap();
    let lib = SampledTexture::new(&Texture::mip(chain.clone())).unwrap();
    let reference = RefTexture::mips(&chain);
    let (dx, dy) = ([1.0 / 16.0, 0.0], [0.0, 1.0 / 16.0]);
    // off texel centres, so nearest and linear differ: texel (5, 9) at (5.3, 9.8)
    let uv = [5.3 / 16.0, 9.8 / 16.0];
    let texel = image.texel(5, 9)[0];
    for (mag, min) in [(Filter::Nearest, Filter::Linear), (Filter::Linear, Filter::Nearest)] {
        for bias in [0.0f32, -1e-3, 1e-3, 0.25] {
            // min_lod below 0, or the clamp would take a negative lambda to 0
            let s = Sampler { mag, min, lod_bias: bias, min_lod: -1.0, ..Sampler::default() };
            let got = lib.lookup(&s).unwrap().sample(uv, dx, dy);
            let (want, trace) = reference::sample(&reference, &s, uv, reference::wide(dx), reference::wide(dy));
            assert!(!trace.fragile || bias == 0.0, "{mag:?}/{min:?} bias {bias}: {trace:?}");
            // lambda <= 0: the magnification filter, level 0
            let filter = if bias <= 0.0 { mag } else { min };
            if filter == Filter::Nearest && bias <= 0.0 {
                assert_eq!(got[0], texel, "lambda {bias}: mag nearest reads texel (5, 9) exactly");
            }
            assert!(
                (f64::from(got[0]) - want[0]).abs() < BOUND,
                "{mag:?}/{min:?} bias {bias}: {} vs reference {} (bound {BOUND})",
                got[0],
                want[0]
            );
        }
        // the two sides differ here, so the test sees the switch
        let at = |b: f32| {
            lib.lookup(&Sampler { mag, min, lod_bias: b, ..Sampler::default() }).unwrap().sample(uv, dx, dy)[0]
        };
        assert!((at(0.0) - at(1e-3)).abs() > 1e-2, "mag and min filters should differ at {uv:?}");
    }
}

/// A 7 x 1 texture of values k / 8 (k = texel index): nearest readings name the texel.
fn ramp7() -> (SampledTexture, RefTexture) {
    let image = Image::from_fn(7, 1, 1, |x, _, _| x as f32 / 8.0);
    (SampledTexture::new(&Texture::single(image.clone())).unwrap(), RefTexture::mips(&[image]))
}

// Exact for nearest (hand-computed texel indices); bilinear within 2e-5 of the reference.
#[test]
fn address_modes_at_awkward_coordinates() {
    let (lib, reference) = ramp7();
    let border = Address::Border(Border::OpaqueWhite);
    // texel index read by nearest at u, per mode (None: the border), worked by hand from x = 7 u
    let table: [(f64, [Option<usize>; 4]); 6] = [
        (-1e-7, [Some(6), Some(0), Some(0), None]),         // x just below 0: index -1
        (1.0 - 1e-7, [Some(6), Some(6), Some(6), Some(6)]), // x just below 7
        (1.0, [Some(0), Some(6), Some(6), None]),           // index 7: wrap 0, mirror 6
        (2.5, [Some(3), Some(3), Some(6), None]),           // index 17: 17 mod 7 = 3; mirror 17 mod 14 = 3
        (-1e5, [Some(0), Some(0), Some(0), None]),          // index -700000: a multiple of 7 and 14
        (1e5, [Some(0), Some(0), Some(6), None]),           // index 700000
    ];
    for (u, want) in table {
        for (k, address) in [Address::Wrap, Address::Mirror, Address::Clamp, border].into_iter().enumerate() {
            let s = Sampler::nearest().with_address(address);
            let got = lib.lookup(&s).unwrap().sample([u, 0.5], [0.0; 2], [0.0; 2]);
            let expect = want[k].map_or(1.0, |i| i as f32 / 8.0);
            assert_eq!(got[0], expect, "nearest {address:?} at u = {u}: texel {:?}", want[k]);
            let (r, _) = reference::sample(&reference, &s, [u, 0.5], [0.0; 2], [0.0; 2]);
            assert_eq!(r[0] as f32, expect, "reference nearest {address:?} at u = {u}");
            let s = Sampler::bilinear().with_address(address);
            let got = lib.lookup(&s).unwrap().sample([u, 0.5], [0.0; 2], [0.0; 2]);
            let (r, _) = reference::sample(&reference, &s, [u, 0.5], [0.0; 2], [0.0; 2]);
            assert!((f64::from(got[0]) - r[0]).abs() < BOUND, "bilinear {address:?} at u = {u}: {got:?} vs {r:?}");
        }
    }
}

// 1x1 and 1xN: every mode reads the one texel (or its column), the border mode the colour outside.
// Bound: exact (nearest), 1e-6 (bilinear: weights summing to 1 in f32).
#[test]
fn tiny_textures() {
    for (w, h) in [(1u32, 1u32), (1, 9), (9, 1)] {
        let image = random_image(w, h, 4, 17);
        let lib = SampledTexture::new(&Texture::single(image.clone())).unwrap();
        let reference = RefTexture::mips(std::slice::from_ref(&image));
        for address in addresses() {
            for u in [-1e-7, 1.0 - 1e-7, 1.0, 2.5, -1e5, 1e5, 0.5] {
                // along the axis of length 1 (u when w = 1; v when h = 1)
                let uv = if w == 1 { [u, 0.55] } else { [0.55, u] };
                for s in [Sampler::nearest(), Sampler::bilinear()] {
                    let s = s.with_address(address);
                    let got = lib.lookup(&s).unwrap().sample(uv, [0.0; 2], [0.0; 2]);
                    let (want, _) = reference::sample(&reference, &s, uv, [0.0; 2], [0.0; 2]);
                    for c in 0..4 {
                        assert!(
                            (f64::from(got[c]) - want[c]).abs() < 1e-6,
                            "{w}x{h} {s:?} at {uv:?}: {got:?} vs reference {want:?} (bound 1e-6)"
                        );
                    }
                    // by hand, nearest: the length-1 axis has one index, the other reads floor(0.55 n)
                    let inside = (0.0..1.0).contains(&u);
                    if s.mag == Filter::Nearest {
                        let t = if address.border().is_some() && !inside {
                            reference::border_colour(&s)
                        } else if w == 1 {
                            reference.levels[0].t[(0.55 * f64::from(h)) as usize]
                        } else {
                            reference.levels[0].t[(0.55 * f64::from(w)) as usize]
                        };
                        assert_eq!(
                            got.map(f64::from),
                            t.map(|v| f64::from(v as f32)),
                            "{w}x{h} nearest {address:?} at {uv:?}"
                        );
                    }
                }
            }
        }
        // the 1x1 case by hand: any mode but border reads the texel anywhere
        if (w, h) == (1, 1) {
            let t = reference.levels[0].t[0];
            for address in [Address::Wrap, Address::Mirror, Address::Clamp] {
                for uv in [[-1e5, 1e5], [2.5, -1e-7], [1.0, 1.0 - 1e-7]] {
                    let got =
                        lib.lookup(&Sampler::bilinear().with_address(address)).unwrap().sample(uv, [0.0; 2], [0.0; 2]);
                    for c in 0..4 {
                        assert!((f64::from(got[c]) - t[c]).abs() < 1e-6, "1x1 {address:?} at {uv:?}: {got:?} vs {t:?}");
                    }
                }
            }
        }
    }
}

// Bound: nearest reads the same texel (exact); bilinear within 1e-6 (the f64 reduction leaves
// an error of ulp(1e5) ~ 1.5e-11 in u). In f32, 1e5 + 0.3 / 37 would be 0.29 texel off.
#[test]
fn far_coordinates_keep_the_texel_grid() {
    let tex = pair(37, 13, 4, 21);
    for s in [Sampler::nearest(), Sampler::bilinear(), Sampler::trilinear(), Sampler::aniso(4.0), Sampler::ewa(4.0)] {
        let s = s.with_address(Address::Wrap);
        let mut look = tex.lib.lookup(&s).unwrap();
        let (dx, dy) = ([0.5 / 37.0, 0.0], [0.0, 2.0 / 13.0]);
        for base in [0.3 / 37.0, 0.41, 0.77] {
            let near = look.sample([base, 0.4], dx, dy);
            for k in [1e5, -1e5, 12345.0, 1e7] {
                let far = look.sample([k + base, 0.4], dx, dy);
                for c in 0..4 {
                    assert!(
                        (near[c] - far[c]).abs() <= 1e-6,
                        "{:?} wrap at u = {k} + {base}: {far:?}, at {base}: {near:?} (bound 1e-6)",
                        s.footprint
                    );
                }
            }
        }
    }
    // and u = 1e5 + 0.3 / w reads texel 0 of a nearest lookup, as 0.3 / w does
    let (lib, _) = ramp7();
    let got = lib.lookup(&Sampler::nearest()).unwrap().sample([1e5 + 0.3 / 7.0, 0.5], [0.0; 2], [0.0; 2]);
    assert_eq!(got[0], 0.0, "texel 0");
    let got = lib.lookup(&Sampler::nearest()).unwrap().sample([1e5 + 1.3 / 7.0, 0.5], [0.0; 2], [0.0; 2]);
    assert_eq!(got[0], 1.0 / 8.0, "texel 1");
}

/// A constant (0.25, 0.5, 0.75, 1) chain: any footprint over it, clamped, gives that colour.
fn constant_chain(w: u32, h: u32) -> (SampledTexture, RefTexture) {
    let c = [0.25f32, 0.5, 0.75, 1.0];
    let n = texforge::image::full_chain_len(w, h);
    let levels: Vec<Image> = (0..n)
        .map(|l| {
            let (lw, lh) = (texforge::image::level_size(w, l), texforge::image::level_size(h, l));
            Image::from_fn(lw, lh, 4, |_, _, k| c[k])
        })
        .collect();
    (SampledTexture::new(&Texture::mip(levels.clone())).unwrap(), RefTexture::mips(&levels))
}

// Clamp never shows the border colour, even when the sampler's other axis has one (and the
// footprint stays inside along that axis); border shows it. Bound 1e-6 (f32 weights).
#[test]
fn border_colour_never_bleeds_into_clamp() {
    let (lib, reference) = constant_chain(32, 16);
    let c = [0.25, 0.5, 0.75, 1.0];
    let white = Address::Border(Border::OpaqueWhite);
    let footprints = [
        Sampler::nearest(),
        Sampler::bilinear(),
        Sampler::trilinear(),
        Sampler::aniso(16.0),
        Sampler::ewa(16.0),
        Sampler { mip: MipMode::Nearest, ..Sampler::aniso(4.0) },
    ];
    for base in footprints {
        // u clamped, v bordered white: footprints long along u (across the edges), short along v
        let s = Sampler { address_u: Address::Clamp, address_v: white, ..base };
        let mut look = lib.lookup(&s).unwrap();
        for u in [0.0, 1.0, -0.01, 1.01, -3.0, 7.5, 1e5] {
            for du in [0.0, 0.01, 0.3, 2.0] {
                let got = look.sample([u, 0.5], [du, 0.0], [0.0, 0.5 / 16.0]);
                for k in 0..4 {
                    assert!(
                        (f64::from(got[k]) - c[k]).abs() < 1e-6,
                        "{:?} clamp at u = {u}, du = {du}: {got:?}, the texels are {c:?} (bound 1e-6)",
                        s.footprint
                    );
                }
            }
        }
        // the border axis shows the colour: beyond v's edge nearest reads white, bilinear on the edge half
        let s = Sampler { address_u: white, address_v: Address::Clamp, ..base };
        let mut look = lib.lookup(&s).unwrap();
        let got = look.sample([-0.5, 0.5], [0.0; 2], [0.0; 2]);
        assert_eq!(got, [1.0; 4], "{:?} border beyond the edge", s.footprint);
        let got = look.sample([0.0, 0.5], [0.0; 2], [0.0; 2]);
        let (want, _) = reference::sample(&reference, &s, [0.0, 0.5], [0.0; 2], [0.0; 2]);
        for k in 0..4 {
            assert!(
                (f64::from(got[k]) - want[k]).abs() < 1e-6,
                "{:?} on the border edge: {got:?} vs {want:?}",
                s.footprint
            );
        }
        if base.mag == Filter::Linear && base.footprint != Footprint::Ewa {
            // x = 0: half the edge texel, half the border
            assert!((got[0] - 0.625).abs() < 1e-6, "bilinear at the border edge: {got:?}, want 0.625 in red");
        }
    }
}

// Zero derivatives: magnification, level 0 at min_lod. 1e6: the last (1x1) level, whatever the
// footprint (bound 1e-6). NaN / infinite: the border colour (premultiplied) or zero, counted.
#[test]
fn degenerate_and_nonfinite_derivatives() {
    let tex = pair(37, 13, 4, 33);
    let image = random_image(37, 13, 4, 33);
    let last = RefLevel::of(&mip::build_mip_chain(&image, &MipOptions::for_image(&image)).unwrap().pop().unwrap()).t[0];
    let rips = mip::build_rip_levels(&image, &MipOptions::for_image(&image)).unwrap();
    let last_rip = match &rips {
        Levels::Rip { levels, .. } => RefLevel::of(levels.last().unwrap()).t[0],
        _ => unreachable!(),
    };
    for s in [Sampler::trilinear(), Sampler::rip(), Sampler::aniso(16.0), Sampler::ewa(16.0), Sampler::aniso(2.0)] {
        let (lib, one) = if s.footprint == Footprint::Rip { (&tex.rip_lib, last_rip) } else { (&tex.lib, last) };
        let mut look = lib.lookup(&s.with_address(Address::Wrap)).unwrap();
        // a texel centre, magnified: exactly the texel (bilinear weights 1, 0, 0, 0)
        let centre = [(10.5) / 37.0, (3.5) / 13.0];
        let got = look.sample(centre, [0.0; 2], [0.0; 2]);
        let t = if s.footprint == Footprint::Ewa {
            // the EWA keeps its reconstruction Gaussian (1/6 texel^2) at a point footprint
            reference::sample(&tex.reference, &s.with_address(Address::Wrap), centre, [0.0; 2], [0.0; 2]).0
        } else {
            tex.reference.levels[0].t[3 * 37 + 10]
        };
        for c in 0..4 {
            assert!(
                (f64::from(got[c]) - t[c]).abs() < 1e-6,
                "{:?} zero derivatives: {got:?} vs texel {t:?}",
                s.footprint
            );
        }
        assert_eq!(look.lambda([0.0; 2], [0.0; 2]), 0.0, "rho = 0: lambda = min_lod");
        for d in [[1e6f32, 0.0], [1e6, 1e6], [0.0, 1e6]] {
            let got = look.sample([0.3, 0.7], d, [-d[1], d[0]]);
            for c in 0..4 {
                assert!(
                    (f64::from(got[c]) - one[c]).abs() < 1e-6,
                    "{:?} derivatives {d:?}: {got:?}, the 1x1 level is {one:?} (bound 1e-6)",
                    s.footprint
                );
            }
        }
    }
    let colour = Border::Rgba([0.5, 0.25, 1.0, 0.5]);
    for address in [Address::Wrap, Address::Border(colour)] {
        let mut look = tex.lib.lookup(&Sampler::ewa(8.0).with_address(address)).unwrap();
        let want = if address == Address::Wrap { [0.0; 4] } else { [0.25, 0.125, 0.5, 0.5] };
        let bad: [([f64; 2], [f32; 2], [f32; 2]); 5] = [
            ([f64::NAN, 0.5], [0.01, 0.0], [0.0, 0.01]),
            ([0.5, f64::INFINITY], [0.01, 0.0], [0.0, 0.01]),
            ([0.5, 0.5], [f32::NAN, 0.0], [0.0, 0.01]),
            ([0.5, 0.5], [0.01, 0.0], [0.0, f32::INFINITY]),
            ([0.5, 0.5], [f32::NEG_INFINITY, f32::NAN], [0.0, 0.01]),
        ];
        for (uv, dx, dy) in bad {
            assert_eq!(look.sample(uv, dx, dy), want, "{address:?} non-finite {uv:?} {dx:?} {dy:?}");
        }
        look.sample([0.5, 0.5], [0.01, 0.0], [0.0, 0.01]);
        let stats = look.stats();
        assert_eq!(
            (stats.samples, stats.nonfinite),
            (6, 5),
            "{address:?}: every lookup counted, the 5 bad ones as such"
        );
    }
}

// N observable: nearest, level 0 only, random texels, so each probe count averages different texels.
// Bound 1e-6 against the reference at the expected N; the reference at N - 1 or N + 1 differs by
// more than 1e-3 (so the test would see a wrong N).
#[test]
fn anisotropy_ratios() {
    let (w, h) = (1024u32, 64u32);
    let image = random_image(w, h, 1, 77);
    let lib = SampledTexture::new(&Texture::single(image.clone())).unwrap();
    let reference = RefTexture::mips(&[image]);
    let pmax = 64.0f64; // texels per pixel along u
    // (ratio Pmax / Pmin, expected N with max_anisotropy 16)
    for (ratio, n) in [(1.0, 1usize), (1.0001, 2), (3.5, 4), (16.0, 16), (1e4, 16)] {
        let s = Sampler { mag: Filter::Nearest, min: Filter::Nearest, mip: MipMode::None, ..Sampler::aniso(16.0) };
        let dx = [(pmax / f64::from(w)) as f32, 0.0];
        let dy = [0.0, (pmax / ratio / f64::from(h)) as f32];
        let uv = [(300.25) / f64::from(w), 20.5 / f64::from(h)];
        let got = lib.lookup(&s).unwrap().sample(uv, dx, dy)[0];
        let (want, trace) = reference::sample(&reference, &s, uv, reference::wide(dx), reference::wide(dy));
        assert_eq!(trace.n, n, "reference N at ratio {ratio}");
        assert!((f64::from(got) - want[0]).abs() < 1e-6, "ratio {ratio}: {got} vs reference {} (N = {n})", want[0]);
        for other in [n.saturating_sub(1).max(1), n + 1] {
            if other == n {
                continue;
            }
            // the same footprint with the probe count forced: cap it lower, or raise it by a narrower Pmin
            let alt = if other < n {
                reference::sample(
                    &reference,
                    &Sampler { max_anisotropy: other as f32, ..s },
                    uv,
                    reference::wide(dx),
                    reference::wide(dy),
                )
            } else {
                let dy2 = [0.0, pmax / (other as f64 - 0.5) / f64::from(h)];
                reference::sample(&reference, &Sampler { max_anisotropy: 64.0, ..s }, uv, reference::wide(dx), dy2)
            };
            assert_eq!(alt.1.n, other);
            assert!(
                (alt.0[0] - f64::from(got)).abs() > 1e-3,
                "ratio {ratio}: N = {other} would give {}, too close to {got}",
                alt.0[0]
            );
        }
    }
    // at ratio 1e4, lambda = log2(Pmax / N) = log2(256 / 16) = 4: level 4 of a level-valued chain
    let (lib, reference) = level_valued(256, 256);
    let s = Sampler::aniso(16.0);
    let dx = [1.0f32, 0.0]; // 256 texels
    let dy = [0.0, (1.0 / 1e4) as f32];
    let got = lib.lookup(&s).unwrap().sample([0.5, 0.5], dx, dy)[0];
    let (want, trace) = reference::sample(&reference, &s, [0.5, 0.5], reference::wide(dx), reference::wide(dy));
    assert_eq!(trace.n, 16);
    assert!((trace.lambda - 4.0).abs() < 1e-12, "reference lambda {}", trace.lambda);
    assert!(
        (f64::from(got) - 0.4).abs() < 1e-6 && (want[0] - 0.4).abs() < 1e-6,
        "aniso 1e4: {got}, want level 4 (0.4)"
    );
    // the isotropic lambda would be 8 (the 1x1 level)
    assert!((lib.lookup(&Sampler::trilinear()).unwrap().lambda(dx, dy) - 8.0).abs() < 1e-6);
}

// Filtering after decode (*_SRGB): half-way between a black and a white texel is 0.5 linear,
// not the decode of sRGB 0.5 (0.214). Bound 1e-6.
#[test]
fn srgb_texture_filters_in_linear_light() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bw.png");
    let mut image = Image::from_fn(2, 1, 3, |x, _, _| x as f32);
    image.color_space = ColorSpace::Srgb;
    io::write(&path, &Texture::single(image), Encoding::Png { bits: 8 }).unwrap();
    let back = io::read(&path, &ReadOptions::default()).unwrap().texture;
    assert_eq!(back.base().color_space, ColorSpace::Srgb);
    let lib = SampledTexture::new(&back).unwrap();
    let got =
        lib.lookup(&Sampler::bilinear().with_address(Address::Clamp)).unwrap().sample([0.5, 0.5], [0.0; 2], [0.0; 2]);
    for c in 0..3 {
        assert!(
            (got[c] - 0.5).abs() < 1e-6,
            "linear half-way: {got:?}, want 0.5 (0.214 would be filtering sRGB codes)"
        );
    }
    assert_eq!(got[3], 1.0);
}

#[test]
fn sampler_check_refuses_bad_states() {
    let name = |s: Sampler| match s.check() {
        Err(Error::Parameter(p)) => p.name,
        other => panic!("{s:?} should be refused, got {other:?}"),
    };
    let d = Sampler::default();
    assert_eq!(name(Sampler { lod_bias: f32::NAN, ..d }), "lod_bias");
    assert_eq!(name(Sampler { lod_bias: f32::INFINITY, ..d }), "lod_bias");
    assert!(["min_lod", "max_lod"].contains(&name(Sampler { min_lod: 2.0, max_lod: 1.0, ..d })));
    assert!(["min_lod", "max_lod"].contains(&name(Sampler { min_lod: f32::NAN, ..d })));
    assert_eq!(name(Sampler { max_anisotropy: 0.5, ..d }), "max_anisotropy");
    assert_eq!(name(Sampler { max_anisotropy: f32::NAN, ..d }), "max_anisotropy");
    // the cap that bounds a lookup's probes: 1024 is taken, beyond is refused
    assert_eq!(name(Sampler { max_anisotropy: 1e9, ..d }), "max_anisotropy");
    Sampler { max_anisotropy: 1024.0, ..d }.check().unwrap();
    let bad = Address::Border(Border::Rgba([0.0, f32::NAN, 0.0, 1.0]));
    assert_eq!(name(Sampler { address_u: bad, ..d }), "address_u");
    let bad = Address::Border(Border::Rgba([0.0, 0.0, f32::INFINITY, 1.0]));
    assert_eq!(name(Sampler { address_v: bad, ..d }), "address_v");
    // the edges of what is allowed pass
    Sampler { min_lod: 1.0, max_lod: 1.0, max_anisotropy: 1.0, ..d }.check().unwrap();
    Sampler { min_lod: f32::NEG_INFINITY, max_lod: f32::INFINITY, ..d }.check().unwrap();
    // lookup checks too, and the rip footprint needs rip levels
    let tex = pair(8, 8, 3, 1);
    assert!(matches!(tex.lib.lookup(&Sampler { lod_bias: f32::NAN, ..d }), Err(Error::Parameter(_))));
    match tex.lib.lookup(&Sampler::rip()) {
        Err(Error::Parameter(p)) => assert_eq!(p.name, "footprint"),
        other => panic!("rip on a mip chain should be refused, got {:?}", other.map(|_| ())),
    }
    tex.rip_lib.lookup(&Sampler::rip()).unwrap();
}

// Bit-identical results on every supported CPU extension, in sample and sample_many, and on 1 and
// 2 threads (per-thread lookups over chunks).
#[test]
fn deterministic_across_extensions_and_threads() {
    let tex = pair(37, 13, 4, 55);
    let mut rng = Rng(99);
    let queries: Vec<Query> = (0..400).map(|_| random_query(&mut rng, 37, 13)).collect();
    let samplers = [
        Sampler::nearest(),
        Sampler::bilinear(),
        Sampler::trilinear(),
        Sampler::rip(),
        Sampler::aniso(16.0),
        Sampler::ewa(4.0),
    ];
    for base in samplers {
        let lib = if base.footprint == Footprint::Rip { &tex.rip_lib } else { &tex.lib };
        let run = |cpu: CpuExtensions| {
            let mut out = vec![[0f32; 4]; queries.len()];
            lib.lookup(&Sampler { cpu, ..base }).unwrap().sample_many(&queries, &mut out);
            out
        };
        let first = run(CpuExtensions::None);
        let bits = |v: &[[f32; 4]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
        for cpu in CpuExtensions::supported() {
            assert_eq!(bits(&run(cpu)), bits(&first), "{:?} on {}", base.footprint, cpu.name());
        }
        let mut look = lib.lookup(&base).unwrap();
        let single: Vec<[f32; 4]> = queries.iter().map(|q| look.sample(q.uv, q.duv_dx, q.duv_dy)).collect();
        assert_eq!(bits(&single), bits(&first), "{:?}: sample_many = sample", base.footprint);
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut out = vec![[0f32; 4]; queries.len()];
            pool.install(|| {
                use rayon::prelude::*;
                out.par_chunks_mut(37).zip(queries.par_chunks(37)).for_each(|(o, q)| {
                    lib.lookup(&base).unwrap().sample_many(q, o);
                });
            });
            assert_eq!(bits(&out), bits(&first), "{:?} on {threads} thread(s)", base.footprint);
        }
    }
}
