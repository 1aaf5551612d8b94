//! The kernels against the portable ones (bit for bit), the exact `floor`
//! against the standard library's, and the whole 2-D fast path against the
//! footprint filters' generic definitions over a plain `Texels` source.

use super::super::footprint::{Chain, Texels};
use super::super::lookup::{self, Lookup};
use super::super::texture::{Level, SampledTexture};
use super::super::{Border, Footprint, Query, Sampler};
use super::*;
use crate::Image;
use crate::mip::MipOptions;
use crate::simd::against_portable;

/// A deterministic stream of numbers (splitmix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn same(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Floats where floor is delicate: signed zeros, halves, integers near 2^23 and 2^31, the extremes, NaN.
fn floor_cases() -> Vec<f32> {
    let mut xs = vec![0.0, 0.5, 1.0, 1.5, 2.0, 0.999_999_94, 1e-45, 1e-38, 8_388_607.5, 8_388_608.0, 8_388_609.0];
    xs.extend([16_777_216.0, 2_147_483_520.0, 2_147_483_648.0, 1e20, f32::MAX, f32::INFINITY]);
    let mut rng = Rng(7);
    xs.extend((0..20_000).map(|_| f32::from_bits(rng.next() as u32)));
    xs.extend((0..20_000).map(|_| rng.range(-3e7, 3e7) as f32));
    let mut all: Vec<f32> = xs.iter().flat_map(|&x| [x, -x]).collect();
    all.push(f32::NAN);
    all
}

#[test]
fn floor_ceil_are_the_standard_ones_bit_for_bit() {
    for x in floor_cases() {
        assert_eq!(floor(x).to_bits(), x.floor().to_bits(), "floor({x:e})");
        assert_eq!(ceil(x).to_bits(), x.ceil().to_bits(), "ceil({x:e})");
        let d = f64::from(x) * 1.000_000_1;
        assert_eq!(floor64(d).to_bits(), d.floor().to_bits(), "floor64({d:e})");
    }
    for d in [4_503_599_627_370_495.5, 4_503_599_627_370_496.0, -4_503_599_627_370_495.5, -0.0, 9.3e18, -9.3e18] {
        assert_eq!(floor64(d).to_bits(), d.floor().to_bits(), "floor64({d:e})");
    }
}

/// The wide floor against the portable one.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn floor_of<K: Kernels>(xs: &[f32]) -> Vec<f32> {
    xs.iter().map(|&x| K::floor(x)).collect()
}

#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn weigh_of<K: Kernels>(cases: &[([Texel; 4], f32, f32)]) -> Vec<f32> {
    cases.iter().flat_map(|(t, a, b)| K::weigh(&[t[0], t[1]], &[t[2], t[3]], *a, *b)).collect()
}

/// Texels and fractions: random, the ends 0 and 1, just below 1, negative and huge texels, NaN in a texel.
fn weigh_cases() -> Vec<([Texel; 4], f32, f32)> {
    let mut rng = Rng(11);
    let texel = |rng: &mut Rng| -> Texel {
        std::array::from_fn(|_| match rng.next() % 8 {
            0 => 0.0,
            1 => -0.0,
            2 => rng.range(-1e30, 1e30) as f32,
            3 => 1.0,
            _ => rng.range(-2.0, 2.0) as f32,
        })
    };
    let fractions = [0.0, 1.0, 0.999_999_94, 0.5, 1e-8];
    let mut cases = vec![];
    for k in 0..4000 {
        let t = [texel(&mut rng), texel(&mut rng), texel(&mut rng), texel(&mut rng)];
        let a = if k % 3 == 0 { fractions[k % 5] } else { rng.range(0.0, 1.0) as f32 };
        let b = if k % 5 == 0 { fractions[k % 4] } else { rng.range(0.0, 1.0) as f32 };
        cases.push((t, a, b));
    }
    cases.push(([[f32::NAN, 1.0, 2.0, 3.0], [1.0; 4], [2.0; 4], [3.0; 4]], 0.25, 0.75));
    cases
}

#[test]
fn portable_weigh_is_lerp2() {
    for (t, a, b) in weigh_cases() {
        let want = super::super::footprint::lerp2(&t, a, b);
        assert!(same(&Portable::weigh(&[t[0], t[1]], &[t[2], t[3]], a, b), &want), "{t:?} {a} {b}");
    }
}

/// A `w x h` level of random texels.
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn level(w: u32, h: u32, seed: u64) -> Vec<Texel> {
    let mut rng = Rng(seed);
    (0..w * h).map(|_| std::array::from_fn(|_| rng.range(-0.5, 1.5) as f32)).collect()
}

/// `K::line` over both levels (blended by `delta`, or the finer alone) for probe counts 1..=19
/// and lines short and long (past the level's edges many times over).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn lines_of<K: Kernels, U: Axis, V: Axis>(u: U, v: V) -> Vec<f32> {
    let (fine, coarse) = (level(13, 7, 1), level(7, 4, 2));
    let border = [0.25, 0.5, 0.75, 1.0];
    fn at<'a, U, V>(texels: &'a [Texel], w: u32, h: u32, (u, v): (U, V), border: &'a Texel) -> Addressed<'a, U, V> {
        Addressed { level: View { texels, w, h }, u, v, border }
    }
    let mut rng = Rng(3);
    let mut out = vec![];
    for k in 0..600 {
        let n = 1 + k % 19;
        let (pu, pv) = (rng.range(-1.5, 2.5) as f32, rng.range(-1.5, 2.5) as f32);
        let reach = [0.01, 0.5, 3.0, 40.0][k % 4];
        let axis = [rng.range(-reach, reach) as f32, rng.range(-reach, reach) as f32];
        let delta = [0.0, 0.3, 1.0, rng.range(0.0, 1.0) as f32][k % 4];
        let lo = (k % 3 != 0).then(|| (at(&coarse, 7, 4, (u, v), &border), delta));
        let levels = Levels { hi: at(&fine, 13, 7, (u, v), &border), lo };
        out.extend(K::line(&levels, (pu, pv), axis, n));
        // a 1 x 1 level: every corner is the same texel (or border)
        let one = [[0.1, 0.2, 0.3, 0.4]];
        out.extend(K::line(&Levels { hi: at(&one, 1, 1, (u, v), &border), lo: None }, (pu, pv), axis, n));
    }
    out
}

#[cfg(target_arch = "x86_64")]
fn avx2() -> Avx2 {
    match kernels(CpuExtensions::Avx2) {
        Chosen::Avx2(k) => k,
        Chosen::Portable(_) => unreachable!("against_portable runs only where the CPU has AVX2"),
    }
}

#[cfg(target_arch = "x86_64")]
against_portable!(
    fn wide_floor_and_weigh_match_the_portable_ones(|cpu| {
    assert_eq!(cpu, CpuExtensions::Avx2);
    let _ = avx2();
    // (NaN stays NaN, its payload aside: `roundss` quiets a signalling NaN; no NaN reaches a floor in a lookup)
    let xs: Vec<f32> = floor_cases().into_iter().filter(|x| !x.is_nan()).collect();
    assert!(same(&floor_of::<Avx2>(&xs), &floor_of::<Portable>(&xs)));
    assert!(Avx2::floor(f32::NAN).is_nan() && Portable::floor(f32::NAN).is_nan());
    for d in xs.iter().map(|&x| f64::from(x) * 1.000_000_1).chain([4_503_599_627_370_495.5, -0.0, 9.3e18, -9.3e18]) {
        assert_eq!(Avx2::floor64(d).to_bits(), Portable::floor64(d).to_bits(), "{d:e}");
    }
    let cases = weigh_cases();
    assert!(same(&weigh_of::<Avx2>(&cases), &weigh_of::<Portable>(&cases)));
})
);

#[cfg(target_arch = "x86_64")]
against_portable!(
    fn wide_line_matches_the_portable_one(|cpu| {
    assert_eq!(cpu, CpuExtensions::Avx2);
    let _ = avx2();
    assert!(same(&lines_of::<Avx2, _, _>(WrapAxis, WrapAxis), &lines_of::<Portable, _, _>(WrapAxis, WrapAxis)));
    assert!(same(&lines_of::<Avx2, _, _>(ClampAxis, ClampAxis), &lines_of::<Portable, _, _>(ClampAxis, ClampAxis)));
    let (m, b) = (AnyAxis(Address::Mirror), AnyAxis(Address::Border(Border::OpaqueWhite)));
    assert!(same(&lines_of::<Avx2, _, _>(m, b), &lines_of::<Portable, _, _>(m, b)));
})
);

/// Values where log2 is delicate: zero, subnormals, powers of two and their
/// neighbours, the mantissa's split at sqrt 2, the largest finite, infinity, random bits.
fn log2_cases() -> Vec<f32> {
    let mut xs = vec![0.0, f32::MIN_POSITIVE, 1e-45, 1e-40, f32::MAX, f32::INFINITY, std::f32::consts::SQRT_2];
    for e in -149..=127 {
        let p = pow2(e);
        xs.extend([p, f32::from_bits(p.to_bits() + 1), f32::from_bits(p.to_bits().saturating_sub(1))]);
        xs.push(p * std::f32::consts::SQRT_2);
    }
    let mut rng = Rng(17);
    xs.extend((0..50_000).map(|_| f32::from_bits(rng.next() as u32 & 0x7fff_ffff)).filter(|x| !x.is_nan()));
    xs.extend((0..50_000).map(|_| rng.range(0.5, 2.0) as f32));
    xs
}

/// 2^e exactly, subnormals included (`powi` underflows by the way).
fn pow2(e: i32) -> f32 {
    if e >= -126 { f32::from_bits(((e + 127) as u32) << 23) } else { f32::from_bits(1 << (e + 149)) }
}

/// log2 to 1.5e-7 absolute plus one ulp of the result against f64's, exact at powers of two.
#[test]
fn log2_is_close_and_exact_at_powers_of_two() {
    assert_eq!(log2(0.0), f32::NEG_INFINITY);
    assert_eq!(log2(f32::INFINITY), f32::INFINITY);
    for e in -149..=127 {
        assert_eq!(log2(pow2(e)), e as f32, "2^{e}");
    }
    let mut worst = 0f64;
    for x in log2_cases().into_iter().filter(|x| x.is_finite() && *x > 0.0) {
        let (got, want) = (f64::from(log2(x)), f64::from(x).log2());
        let err = (got - want).abs();
        let ulp = f64::from(f32::EPSILON) * want.abs();
        assert!(err <= 1.5e-7 + ulp, "log2({x:e}) = {got} (f64 {want}): {err:e}");
        worst = worst.max(err - ulp);
    }
    eprintln!("log2: worst error beyond one ulp {worst:e}");
}

#[cfg(target_arch = "x86_64")]
against_portable!(
    fn wide_log2_matches_the_portable_one(|cpu| {
    assert_eq!(cpu, CpuExtensions::Avx2);
    let _ = avx2();
    for chunk in log2_cases().chunks(8) {
        let mut x = [1.0f32; 8];
        x[..chunk.len()].copy_from_slice(chunk);
        // SAFETY: `avx2()` proved the CPU has AVX2.
        let got = unsafe { avx2::log2_lanes(x) };
        assert!(same(&got, &x.map(log2)), "{x:?}: {got:?}");
    }
})
);

/// The axis types map indices as `Address::map` does.
#[test]
fn axis_types_are_address_map() {
    for n in [1u32, 2, 5, 16] {
        for i in (-40i64..40).chain([i64::MIN, i64::MIN + 1, i64::MAX, -1 << 40, 1 << 40]) {
            assert_eq!(WrapAxis.map(i, n), Address::Wrap.map(i, n as usize), "wrap {i} {n}");
            assert_eq!(ClampAxis.map(i, n), Address::Clamp.map(i, n as usize), "clamp {i} {n}");
            assert_eq!(AnyAxis(Address::Mirror).map(i, n), Address::Mirror.map(i, n as usize), "mirror {i} {n}");
        }
    }
}

/// Texels through the address modes and nothing else: the trait's default
/// `quad`, `probe_level` and `probe_line`, i.e. the footprint filters' definitions.
struct Plain<'a> {
    texture: &'a SampledTexture,
    u: Address,
    v: Address,
    border: [f32; 4],
}

impl Texels for Plain<'_> {
    fn size(&self, level: Level) -> (u32, u32) {
        let p = self.texture.plane(level, 0);
        (p.w, p.h)
    }
    fn texel(&self, level: Level, x: i64, y: i64) -> [f32; 4] {
        let p = self.texture.plane(level, 0);
        match (self.u.map(x, p.w as usize), self.v.map(y, p.h as usize)) {
            (Some(x), Some(y)) => p.texels[y * p.w as usize + x],
            _ => self.border,
        }
    }
}

/// What `Lookup::sample` does, through `Plain`.
fn plain_sample(l: &Lookup<'_>, q: &Query) -> [f32; 4] {
    let s = l.sampler;
    let t = Plain { texture: l.texture, u: s.address_u, v: s.address_v, border: l.border };
    let (dx, dy) = (q.duv_dx, q.duv_dy);
    let reach = 2.0
        + 4.0 * f64::from(s.max_anisotropy) * f64::from(dx[0].abs().max(dx[1].abs()) + dy[0].abs().max(dy[1].abs()));
    let u = lookup::reduce(q.uv[0], s.address_u, reach);
    let v = lookup::reduce(q.uv[1], s.address_v, reach);
    let chain: &Chain = &l.chain;
    lookup::filter(&t, chain, &s, (u, v), dx, dy)
}

/// Queries over a few periods, magnified to minified 1000 times, isotropic to 1e3:1, some far out.
fn queries(count: usize, seed: u64) -> Vec<Query> {
    let mut rng = Rng(seed);
    (0..count)
        .map(|k| {
            let scale = 10f64.powf(rng.range(-4.0, 0.5));
            let ratio = 10f64.powf(rng.range(0.0, 3.0));
            let angle = rng.range(0.0, std::f64::consts::TAU);
            let (s, c) = angle.sin_cos();
            let duv_dx = [(c * scale) as f32, (s * scale) as f32];
            let duv_dy = [(-s * scale / ratio) as f32, (c * scale / ratio) as f32];
            let far = if k % 50 == 0 { 1e5 } else { 1.0 };
            let uv = [rng.range(-2.0, 3.0) * far, rng.range(-2.0, 3.0)];
            match k % 97 {
                0 => Query { uv, duv_dx: [0.0; 2], duv_dy: [0.0; 2] },
                1 => Query { uv, duv_dx: [1e6, 0.0], duv_dy: [0.0, 1e6] },
                // refused: a NaN or infinite coordinate or derivative
                2 => Query { uv: [f64::NAN, uv[1]], duv_dx, duv_dy },
                3 => Query { uv: [uv[0], f64::INFINITY], duv_dx, duv_dy },
                4 => Query { uv, duv_dx: [duv_dx[0], f32::NAN], duv_dy },
                5 => Query { uv, duv_dx, duv_dy: [f32::NEG_INFINITY, duv_dy[1]] },
                _ => Query { uv, duv_dx, duv_dy },
            }
        })
        .collect()
}

fn samplers() -> Vec<Sampler> {
    let mut out = vec![];
    let addresses = [
        (Address::Wrap, Address::Wrap),
        (Address::Clamp, Address::Clamp),
        (Address::Mirror, Address::Border(Border::Rgba([0.2, 0.4, 0.6, 0.5]))),
    ];
    for (u, v) in addresses {
        for s in [
            Sampler::nearest(),
            Sampler::bilinear(),
            Sampler::trilinear(),
            Sampler { mip: super::super::MipMode::Nearest, ..Sampler::trilinear() },
            Sampler { rho: super::super::Rho::MaxAxis, lod_bias: -0.3, ..Sampler::trilinear() },
            Sampler { min_lod: 1.5, max_lod: 2.25, ..Sampler::trilinear() },
            Sampler { min: super::super::Filter::Nearest, ..Sampler::aniso(8.0) },
            Sampler { lod_bias: 0.7, ..Sampler::aniso(2.0) },
            Sampler::aniso(16.0),
            Sampler::rip(),
            Sampler::ewa(8.0),
        ] {
            out.push(Sampler { address_u: u, address_v: v, ..s });
        }
    }
    out
}

/// Every sampler (address pairs, footprints, filters) through the fast path, in a batch and one
/// by one, for every extension this CPU has, against the generic definitions: the same bits.
#[test]
fn fast_path_matches_the_footprint_definitions() {
    let image = Image::from_fn(37, 23, 4, |x, y, c| ((x * 7 + y * 13 + c as u32 * 5) % 11) as f32 / 10.0);
    let opts = MipOptions::for_image(&image);
    let mips = SampledTexture::with_mips(&image, &opts).expect("mips");
    let rips = SampledTexture::with_rips(&image, &opts).expect("rips");
    for sampler in samplers() {
        let texture = if sampler.footprint == Footprint::Rip { &rips } else { &mips };
        let count = if sampler.footprint == Footprint::Ewa { 150 } else { 1500 };
        let qs = queries(count, 5);
        let reference = texture.lookup(&sampler).expect("lookup");
        // (a refused query reads the border colour, zero without a border axis)
        let refused = |q: &Query| {
            !(q.uv.iter().all(|t| t.is_finite()) && q.duv_dx.iter().chain(&q.duv_dy).all(|d| d.is_finite()))
        };
        let want: Vec<[f32; 4]> =
            qs.iter().map(|q| if refused(q) { reference.border } else { plain_sample(&reference, q) }).collect();
        for cpu in CpuExtensions::supported() {
            let mut l = texture.lookup(&Sampler { cpu, ..sampler }).expect("lookup");
            let mut got = vec![[0f32; 4]; qs.len()];
            l.sample_many(&qs, &mut got);
            let one: Vec<[f32; 4]> = qs.iter().map(|q| l.sample(q.uv, q.duv_dx, q.duv_dy)).collect();
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert!(same(g, w), "{} {sampler:?} query {k} {:?}: {g:?} != {w:?}", cpu.name(), qs[k]);
            }
            assert!(same(one.as_flattened(), want.as_flattened()), "{} {sampler:?}: single lookups", cpu.name());
            assert_eq!(l.stats().samples, 2 * qs.len() as u64);
            let refused = qs.iter().filter(|q| refused(q)).count() as u64;
            assert!(refused > 0);
            assert_eq!(l.stats().nonfinite, 2 * refused, "{} {sampler:?}", cpu.name());
        }
    }
}

/// Coherent queries (a grid inside the texture, minified 1.5 times, so that
/// every lane of a chunk lies inside its levels and every lane blends two):
/// the batch paths' whole-chunk branches against the generic definitions.
#[test]
fn coherent_chunks_match_the_footprint_definitions() {
    let image = Image::from_fn(64, 48, 4, |x, y, c| ((x * 5 + y * 11 + c as u32 * 3) % 13) as f32 / 12.0);
    let mips = SampledTexture::with_mips(&image, &MipOptions::for_image(&image)).expect("mips");
    let qs: Vec<Query> = (0..40 * 40)
        .map(|k| {
            let (i, j) = (f64::from(k % 40), f64::from(k / 40));
            Query { uv: [0.3 + 0.01 * i, 0.3 + 0.01 * j], duv_dx: [1.5 / 64.0, 0.0], duv_dy: [0.0, 1.5 / 48.0] }
        })
        .collect();
    for (u, v) in [
        (Address::Wrap, Address::Wrap),
        (Address::Clamp, Address::Clamp),
        (Address::Mirror, Address::Border(Border::OpaqueWhite)),
    ] {
        for s in [Sampler::nearest(), Sampler::bilinear(), Sampler::trilinear(), Sampler::aniso(4.0)] {
            let sampler = Sampler { address_u: u, address_v: v, ..s };
            let reference = mips.lookup(&sampler).expect("lookup");
            let want: Vec<[f32; 4]> = qs.iter().map(|q| plain_sample(&reference, q)).collect();
            for cpu in CpuExtensions::supported() {
                let mut l = mips.lookup(&Sampler { cpu, ..sampler }).expect("lookup");
                let mut got = vec![[0f32; 4]; qs.len()];
                l.sample_many(&qs, &mut got);
                assert!(same(got.as_flattened(), want.as_flattened()), "{} {sampler:?}", cpu.name());
            }
        }
    }
}

/// Batches of every length from 8 to 40 (one to five chunks, the last one
/// short or full): the batch paths' first and last chunks against one lookup at a time.
#[test]
fn batches_of_any_length_match_single_lookups() {
    let image = Image::from_fn(29, 31, 4, |x, y, c| ((x * 3 + y * 7 + c as u32) % 9) as f32 / 8.0);
    let mips = SampledTexture::with_mips(&image, &MipOptions::for_image(&image)).expect("mips");
    let qs = queries(40, 21);
    for s in [Sampler::nearest(), Sampler::bilinear(), Sampler::trilinear(), Sampler::aniso(8.0)] {
        for cpu in CpuExtensions::supported() {
            let mut l = mips.lookup(&Sampler { cpu, ..s }).expect("lookup");
            let one: Vec<[f32; 4]> = qs.iter().map(|q| l.sample(q.uv, q.duv_dx, q.duv_dy)).collect();
            for n in 8..=qs.len() {
                let mut got = vec![[0f32; 4]; n];
                l.sample_many(&qs[..n], &mut got);
                assert!(same(got.as_flattened(), one[..n].as_flattened()), "{} {s:?}: {n} queries", cpu.name());
            }
        }
    }
}

/// Exact rho is the length rounded once from f64: glibc's `hypotf`, bit for bit.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[test]
fn exact_rho_is_hypotf() {
    let s = Sampler::default();
    let mut rng = Rng(13);
    for k in 0..200_000 {
        let big = if k % 2 == 0 { 1e3 } else { 1e30 };
        let d = [rng.range(-big, big) as f32, rng.range(-big, big) as f32];
        let d = if k % 7 == 0 { [d[0], 0.0] } else { d };
        let got = super::super::footprint::rho(&s, d);
        assert_eq!(got.to_bits(), d[0].hypot(d[1]).to_bits(), "{d:?}");
    }
}

/// A coordinate so far out that its texel index saturates at `i64::MAX` (clamp, derivatives near
/// f32's range): the block's second column is the last texel too, not a wrapped-around `i64::MIN`
/// (the left edge) or an overflow panic. Fast path and generic definition alike.
#[test]
fn saturated_indices_read_the_clamped_edge() {
    // left column 0, right column 1
    let image = Image::from_fn(4, 4, 1, |x, _, _| if x == 3 { 1.0 } else { 0.0 });
    let texture = SampledTexture::with_mips(&image, &MipOptions::for_image(&image)).expect("mips");
    let q = Query { uv: [1e30, 0.5], duv_dx: [1e37, 0.0], duv_dy: [0.0, 1e37] };
    // u w overflows to infinity: the fraction is 0 there (it was inf - inf, NaN)
    let inf = Query { uv: [1e38, 0.5], duv_dx: [3e37, 0.0], duv_dy: [0.0, 3e37] };
    for sampler in [Sampler::bilinear(), Sampler::trilinear(), Sampler::aniso(4.0)] {
        let sampler = sampler.with_address(Address::Clamp);
        for (cpu, q) in CpuExtensions::supported().into_iter().flat_map(|c| [(c, q), (c, inf)]) {
            let mut l = texture.lookup(&Sampler { cpu, ..sampler }).expect("lookup");
            let got = l.sample(q.uv, q.duv_dx, q.duv_dy);
            let want = plain_sample(&l, &q);
            let last = texture.plane(Level::mip(texture.mip_levels() - 1), 0).texels[0];
            let edge = if sampler.mip == super::super::MipMode::None { [1.0, 1.0, 1.0, 1.0] } else { last };
            assert!(same(&got, &want), "{} {sampler:?}: {got:?} != {want:?}", cpu.name());
            assert_eq!(got, edge, "{} {sampler:?}", cpu.name());
        }
    }
}

/// Point sampling where the reduced coordinate rounds up to 1 in f32 (u = -1e-9 wraps to
/// 0.999999999, which f32 holds as 1.0): index w, which wrap maps to texel 0, in lanes as in
/// the generic path; and just inside both edges, and far out.
#[test]
fn nearest_lanes_map_a_coordinate_rounded_up_to_one() {
    let image = Image::from_fn(5, 3, 4, |x, y, c| (x * 10 + y * 100 + c as u32) as f32);
    let mips = SampledTexture::with_mips(&image, &MipOptions::for_image(&image)).expect("mips");
    let edge = [-1e-9, 1e-9, 1.0 - 1e-9, 1.0 + 1e-9, 2.0 - 1e-12, -3.0 + 1e-12, 1e5 - 1e-9, -0.5];
    let qs: Vec<Query> = edge
        .iter()
        .flat_map(|&u| edge.iter().map(move |&v| Query { uv: [u, v], duv_dx: [0.1, 0.0], duv_dy: [0.0, 0.1] }))
        .collect();
    for a in [Address::Wrap, Address::Clamp] {
        let s = Sampler { address_u: a, address_v: a, ..Sampler::nearest() };
        for cpu in CpuExtensions::supported() {
            let mut l = mips.lookup(&Sampler { cpu, ..s }).expect("lookup");
            let one: Vec<[f32; 4]> = qs.iter().map(|q| l.sample(q.uv, q.duv_dx, q.duv_dy)).collect();
            let mut got = vec![[0f32; 4]; qs.len()];
            l.sample_many(&qs, &mut got);
            assert!(same(got.as_flattened(), one.as_flattened()), "{} {a:?}", cpu.name());
            // u = -1e-9: wrap reads column 0 (1.0 in f32 is index 5, one period out); clamp column 0
            let x = got[0][0] as usize / 10 % 10;
            assert_eq!(x, 0, "{} {a:?}: {:?}", cpu.name(), got[0]);
        }
    }
}
