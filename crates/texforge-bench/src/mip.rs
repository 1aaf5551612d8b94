//! Mip chains: wall time of the whole chain (1 thread and all threads) for
//! every filter, from the base and from the previous level, on an 8-bit
//! sRGB RGBA image (the 8-bit fast path: codes in, codes out) and an RGBA
//! float image (the f32 path), with the error of every level against an f64
//! reference ([`reference`]) that integrates the same kernels independently.

mod reference;

use reference::RefKernel;

use super::{BenchConfig, Table, on_threads, sig, time_best};
use texforge::filter::{KAISER_DEFAULT, Kernel};
use texforge::image::{Image, full_chain_len, srgb};
use texforge::mip::{self, MipOptions, Source};

const FILTERS: [(&str, Kernel, RefKernel); 5] = [
    ("box", Kernel::Box, RefKernel::Box),
    ("tent", Kernel::Tent, RefKernel::Tent),
    ("kaiser", KAISER_DEFAULT, RefKernel::Kaiser { w: 3.0, a: 4.0, s: 1.0 }),
    ("lanczos3", Kernel::Lanczos3, RefKernel::Lanczos3),
    ("mitchell", Kernel::Mitchell, RefKernel::Mitchell),
];

fn hash(x: u32, y: u32, c: u32) -> f32 {
    let mut v = (x as u64) << 32 | (y as u64) << 8 | c as u64;
    v = (v ^ (v >> 31)).wrapping_mul(0x7FB5_D329_728E_A185);
    v = (v ^ (v >> 27)).wrapping_mul(0x81DA_DEF4_BC2D_D44D);
    ((v >> 40) as f32) / (1u64 << 24) as f32
}

/// A photo-like RGBA8 test image: gradients, hard edges, fine noise, and an
/// alpha channel with opaque, transparent and soft regions.
#[must_use]
pub fn test_rgba8(n: u32) -> Vec<u8> {
    let mut out = Vec::with_capacity(n as usize * n as usize * 4);
    let f = n as f32;
    for y in 0..n {
        for x in 0..n {
            let (u, v) = (x as f32 / f, y as f32 / f);
            let edge = if (x / 97 + y / 61) % 2 == 0 { 0.8 } else { 0.1 };
            let r = 0.5 + 0.5 * (u * 23.0).sin() * (v * 7.0).cos();
            let g = edge * 0.7 + 0.3 * hash(x, y, 1);
            let b = (u * v + 0.2 * hash(x, y, 2)).min(1.0);
            let a = (((u - 0.5).powi(2) + (v - 0.5).powi(2)).sqrt() * 3.0 - 0.6).clamp(0.0, 1.0);
            for (k, c) in [r, g, b, a].into_iter().enumerate() {
                out.push(if k < 3 { srgb::encode_u8(c) } else { (c * 255.0 + 0.5) as u8 });
            }
        }
    }
    out
}

/// An HDR RGBA float test image: values over five decades, straight alpha in [0.25, 1].
#[must_use]
pub fn test_rgba_f32(n: u32) -> Image {
    Image::from_fn(n, n, 4, |x, y, c| {
        if c == 3 {
            return 0.25 + 0.75 * hash(x, y, 3);
        }
        let (u, v) = (x as f32 / n as f32, y as f32 / n as f32);
        (10f32).powf(4.0 * (u * 5.0 + c as f32).sin().abs() * (v * 3.0).cos().abs() - 1.0)
            * (0.5 + hash(x, y, c as u32))
    })
}

fn opts(kernel: Kernel, from: Source) -> MipOptions {
    MipOptions { kernel, from, ..Default::default() }
}

/// Max and RMS difference in codes of levels 1.. (`fast`) against the f64 reference.
fn code_error(fast: &[Vec<u8>], codes: &[u8], n: u32, k: RefKernel, from: Source) -> (u32, f64) {
    let t: Vec<f64> = (0..256).map(|c| crate::srgb::exact::decode(c as f64 / 255.0)).collect();
    let base: Vec<f64> =
        codes.iter().enumerate().map(|(i, &c)| if i % 4 == 3 { c as f64 / 255.0 } else { t[c as usize] }).collect();
    let levels = reference::chain_len(n as usize);
    let reference = reference::chain(&base, n as usize, n as usize, 4, k, from == Source::Base, levels);
    let (mut max, mut sq, mut count) = (0u32, 0f64, 0usize);
    for (f, r) in fast.iter().zip(reference.iter().skip(1)) {
        for (i, (&a, &b)) in f.iter().zip(r).enumerate() {
            let d = a.abs_diff(reference::code(b, i % 4 != 3)) as u32;
            max = max.max(d);
            sq += (d * d) as f64;
            count += 1;
        }
    }
    (max, (sq / count.max(1) as f64).sqrt())
}

/// Largest |difference| relative to the level's peak, and RMS difference relative to the level's RMS.
fn float_error(fast: &[Image], image: &Image, k: RefKernel, from: Source) -> (f64, f64) {
    let n = image.width() as usize;
    let base: Vec<f64> = image.data().iter().map(|&v| v as f64).collect();
    let reference = reference::chain(&base, n, n, 4, k, from == Source::Base, reference::chain_len(n));
    let (mut max, mut rms) = (0f64, 0f64);
    for (f, r) in fast.iter().zip(&reference).skip(1) {
        let peak = r.iter().fold(0f64, |m, v| m.max(v.abs()));
        let (mut d2, mut r2) = (0f64, 0f64);
        for (&a, &b) in f.data().iter().zip(r) {
            max = max.max((a as f64 - b).abs() / peak);
            d2 += (a as f64 - b).powi(2);
            r2 += b * b;
        }
        rms = rms.max((d2 / r2).sqrt());
    }
    (max, rms)
}

/// The section's tables, in BENCHMARKS.md order.
#[must_use]
pub fn run(cfg: &BenchConfig) -> Vec<Table> {
    let n: u32 = if cfg.quick { 256 } else { 4096 };
    // from-base chains (a wide filter per level, and its f64 reference) run on a smaller image
    let small: u32 = if cfg.quick { 128 } else { 1024 };
    // best of 11: the first runs also pay for first-touching their output pages, and
    // the shared machine's bursts of load outlast a few 40 ms runs
    let reps = if cfg.quick { 1 } else { 11 };
    let reps_f32 = if cfg.quick { 1 } else { 2 };
    let codes = test_rgba8(n);
    let chain_bytes = (0..full_chain_len(n, n)).map(|l| ((n >> l).max(1) as usize).pow(2) * 4).sum::<usize>();
    // the memory-speed yardstick: copying as many bytes as the 8-bit chain reads and writes
    let src = vec![7u8; chain_bytes];
    let mut dst = vec![0u8; chain_bytes];
    let (memcpy_s, _) = time_best(reps.max(3), || {
        dst.copy_from_slice(std::hint::black_box(&src));
        std::hint::black_box(&dst);
    });
    drop((src, dst));

    let mut t8 = Table::new(
        format!(
            "Mip chain of a {n}x{n} RGBA8 sRGB image (8-bit path: decode by table, filter in f32, encode by table)"
        ),
        format!(
            "Whole chain ({} levels at {n}²), best of {reps}; from-base rows on a {small}² image of the same generator (a wide filter per level). Mpix/s counts input texels. A memcpy of the {n}² chain's {} MiB ({:.1} ms, one thread, same run) is the yardstick. Error: codes of levels 1.. against the f64 reference (exact sRGB curve, kernels integrated by adaptive Simpson, written apart from the fast path), max and RMS. Identical: the bytes on 1 and {} threads are equal.",
            full_chain_len(n, n),
            chain_bytes >> 20,
            memcpy_s * 1e3,
            cfg.threads
        ),
        &[
            "filter",
            "from",
            "1 thread ms",
            "x memcpy",
            "Mpix/s",
            "all threads ms",
            "max err (codes)",
            "RMS err",
            "identical",
        ],
    );
    let small_codes = test_rgba8(small);
    for (name, kernel, rk) in FILTERS {
        for from in [Source::Previous, Source::Base] {
            let o = opts(kernel, from);
            // from-base chains run a wide filter per level: they are measured on the smaller image
            let (img, m) = if from == Source::Base { (&small_codes, small) } else { (&codes, n) };
            let run = || mip::build_mip_levels_srgb8(img, m, m, 4, &o).expect("chain");
            let (s1, out1) = on_threads(1, || time_best(reps, run));
            let (sn, outn) = on_threads(cfg.threads, || time_best(reps, run));
            let (max, rms) = code_error(&out1, img, m, rk, from);
            t8.row(vec![
                name.into(),
                format!("{} ({m}²)", format!("{from:?}").to_lowercase()),
                sig(s1 * 1e3, 3),
                if m == n { sig(s1 / memcpy_s, 3) } else { "-".into() },
                sig(m as f64 * m as f64 / s1 / 1e6, 3),
                sig(sn * 1e3, 3),
                max.to_string(),
                sig(rms, 2),
                if out1 == outn { "yes" } else { "NO" }.into(),
            ]);
        }
    }

    let hdr = test_rgba_f32(n);
    let mut tf = Table::new(
        format!("Mip chain of a {n}x{n} RGBA float image (f32 path, HDR values over five decades, straight alpha)"),
        format!(
            "Whole chain (levels as Images, level 0 included), best of {reps_f32}; from-base rows on a {small}² image. Error against the f64 reference over levels 1..: max |difference| / the level's peak value, and RMS difference / the level's RMS (worst level)."
        ),
        &["filter", "from", "1 thread ms", "Mpix/s", "all threads ms", "max rel err", "RMS rel err", "identical"],
    );
    let small_hdr = test_rgba_f32(small);
    for (name, kernel, rk) in FILTERS {
        for from in [Source::Previous, Source::Base] {
            let o = opts(kernel, from);
            let (img, m) = if from == Source::Base { (&small_hdr, small) } else { (&hdr, n) };
            let run = || mip::build_mip_chain(img, &o).expect("chain");
            let (s1, out1) = on_threads(1, || time_best(reps_f32, run));
            let (sn, outn) = on_threads(cfg.threads, || time_best(reps_f32, run));
            let (max, rms) = float_error(&out1, img, rk, from);
            tf.row(vec![
                name.into(),
                format!("{} ({m}²)", format!("{from:?}").to_lowercase()),
                sig(s1 * 1e3, 3),
                sig(m as f64 * m as f64 / s1 / 1e6, 3),
                sig(sn * 1e3, 3),
                sig(max, 2),
                sig(rms, 2),
                if out1 == outn { "yes" } else { "NO" }.into(),
            ]);
        }
    }
    vec![t8, tf]
}
