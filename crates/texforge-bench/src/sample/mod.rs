//! Texture sampling: speed (1 thread, all threads) and error of every
//! footprint filter on an analytic scene ([`scene`]: a plane receding to the
//! horizon under a level camera, seen at grazing angles), against the exact
//! mean of the continuous texture over each pixel's screen box ([`exact`],
//! f64, written apart from the library). Both textures are separable, so
//! the reference is a closed form in x and Gauss-Legendre in y for both: the
//! high-frequency image's continuous form is its level 0 reconstructed
//! bilinearly (wrap), the checkerboard's the ideal checker.

pub mod exact;
pub mod scene;

use std::time::Instant;

use rayon::prelude::*;

use super::{BenchConfig, Table, on_threads, sig, time_best};
use scene::{Scene, Separable};
use texforge::filter::Address;
use texforge::mip::MipOptions;
use texforge::sample::{MipMode, Query, SampledTexture, Sampler};

/// Lookups per rayon task: one screen row of the full scene.
const CHUNK: usize = 4096;

/// The filters of the main table: name, sampler, whether it reads rip levels.
fn filters() -> Vec<(&'static str, Sampler, bool)> {
    vec![
        ("nearest", Sampler::nearest(), false),
        ("bilinear", Sampler::bilinear(), false),
        ("trilinear", Sampler::trilinear(), false),
        ("rip", Sampler::rip(), true),
        ("aniso 2", Sampler::aniso(2.0), false),
        ("aniso 4", Sampler::aniso(4.0), false),
        ("aniso 8", Sampler::aniso(8.0), false),
        ("aniso 16", Sampler::aniso(16.0), false),
        ("EWA 16", Sampler::ewa(16.0), false),
    ]
}

/// The textures of one image: mip chain and rip levels, both by `MipOptions::for_image` with wrap.
struct Textures {
    mips: SampledTexture,
    rips: SampledTexture,
    kernel: texforge::filter::Kernel,
}

impl Textures {
    fn of(tex: &Separable) -> Self {
        let image = tex.image();
        let opts = MipOptions { address_u: Address::Wrap, address_v: Address::Wrap, ..MipOptions::for_image(&image) };
        Textures {
            mips: SampledTexture::with_mips(&image, &opts).expect("mip chain"),
            rips: SampledTexture::with_rips(&image, &opts).expect("rip levels"),
            kernel: opts.kernel,
        }
    }
    fn for_filter(&self, rip: bool) -> &SampledTexture {
        if rip { &self.rips } else { &self.mips }
    }
}

/// Every query through `sampler`, in parallel over chunks on the current pool.
fn pass(texture: &SampledTexture, sampler: &Sampler, queries: &[Query], out: &mut [[f32; 4]]) {
    out.par_chunks_mut(CHUNK).zip(queries.par_chunks(CHUNK)).for_each(|(o, q)| {
        texture.lookup(sampler).expect("a valid sampler").sample_many(q, o);
    });
}

/// Seconds per call of `work` on a pool of `threads`: best of `reps` runs of
/// enough calls to last `min_run` seconds (one call calibrates).
fn seconds_per_call(threads: usize, reps: usize, min_run: f64, mut work: impl FnMut() + Send) -> f64 {
    on_threads(threads, || {
        let t = Instant::now();
        work();
        let first = t.elapsed().as_secs_f64();
        let calls = ((min_run / first).ceil() as usize).clamp(1, 10_000);
        // a slow filter (EWA) is timed fewer times: its runs are long enough to be stable
        let reps = if first > 0.25 { reps.min(2) } else { reps };
        let (best, ()) = time_best(reps, || (0..calls).for_each(|_| work()));
        best / calls as f64
    })
}

/// RMS and max |difference| over RGB of every pixel.
fn errors(out: &[[f32; 4]], exact: &[[f64; 3]]) -> (f64, f64) {
    let (mut sq, mut max) = (0f64, 0f64);
    for (o, e) in out.iter().zip(exact) {
        for c in 0..3 {
            let d = o[c] as f64 - e[c];
            sq += d * d;
            max = max.max(d.abs());
        }
    }
    ((sq / (3 * out.len()).max(1) as f64).sqrt(), max)
}

/// The exact means of every pixel (all threads), and the reference's own error: the largest
/// change on every 64th pixel when every piece takes 12 Gauss-Legendre nodes instead of the
/// fewest that its width allows.
fn reference(scene: &Scene, tex: &Separable) -> (Vec<[f64; 3]>, f64) {
    let (adaptive, twelve) = (exact::gauss_rules(8), vec![exact::gauss_legendre(12)]);
    let w = scene.w as usize;
    let at = |i: usize, gl: &exact::Rules| exact::pixel_mean(scene, tex, gl, (i % w) as u32, (i / w) as u32);
    let all: Vec<[f64; 3]> = (0..w * scene.h as usize).into_par_iter().map(|i| at(i, &adaptive)).collect();
    let own = (0..all.len())
        .into_par_iter()
        .step_by(64)
        .map(|i| {
            let r = at(i, &twelve);
            (0..3).map(|c| (r[c] - all[i][c]).abs()).fold(0f64, f64::max)
        })
        .reduce(|| 0.0, f64::max);
    (all, own)
}

/// The mean probe count of `VK_EXT_texture_filter_anisotropic` with `max` probes over the
/// queries (exact rho, texels of an `n`-texel square), computed here from the spec's formula.
fn mean_probes(queries: &[Query], n: f64, max: f64) -> f64 {
    let total: f64 = queries
        .iter()
        .map(|q| {
            let px = (q.duv_dx[0] as f64 * n).hypot(q.duv_dx[1] as f64 * n);
            let py = (q.duv_dy[0] as f64 * n).hypot(q.duv_dy[1] as f64 * n);
            let (pmax, pmin) = (px.max(py), px.min(py));
            if pmax <= 1.0 { 1.0 } else { (pmax / pmin).ceil().min(max.floor()) }
        })
        .sum();
    total / queries.len() as f64
}

/// What the issue asks of a filter's one-thread rate, and whether it is met.
fn target(name: &str, rate: f64, trilinear: f64) -> String {
    let floor = |want: f64| {
        format!("≥ {want} Msamples/s: {} ({}x)", if rate >= want { "met" } else { "not met" }, sig(rate / want, 2))
    };
    match name {
        "bilinear" => floor(200.0),
        "trilinear" => floor(100.0),
        "aniso 16" => {
            let slower = trilinear / rate;
            format!("≤ 12x trilinear's time: {} ({}x)", if slower <= 12.0 { "met" } else { "not met" }, sig(slower, 3))
        }
        _ => "-".into(),
    }
}

/// One filter's figures: Msamples/s on 1 and all threads, (RMS, max) error per texture.
struct Row {
    name: &'static str,
    r1: f64,
    rn: f64,
    img: (f64, f64),
    chk: (f64, f64),
    identical: bool,
    /// RMS error (image, checker) in each of [`bands`].
    bands: [(f64, f64); 3],
}

/// Rows [a, b) of the screen: the far eighth, the middle three eighths, the near half.
fn bands(h: usize) -> [(usize, usize); 3] {
    [(0, h / 8), (h / 8, h / 2), (h / 2, h)]
}

/// The RMS error of every filter in each band of rows, with the band's footprints.
fn by_distance(scene: &Scene, queries: &[Query], n: usize, rows: &[Row]) -> Table {
    let w = scene.w as usize;
    let mut headers = vec!["filter".to_string()];
    let mut ranges = vec![];
    for (a, b) in bands(scene.h as usize) {
        // the longer derivative in texels and its ratio to the shorter, over the band's lookups
        let (mut lo, mut hi, mut ratio) = (f64::INFINITY, 0f64, 0f64);
        for q in &queries[a * w..b * w] {
            let px = (q.duv_dx[0] as f64 * n as f64).hypot(q.duv_dx[1] as f64 * n as f64);
            let py = (q.duv_dy[0] as f64 * n as f64).hypot(q.duv_dy[1] as f64 * n as f64);
            lo = lo.min(px.max(py));
            hi = hi.max(px.max(py));
            ratio = ratio.max(px.max(py) / px.min(py));
        }
        ranges.push(format!(
            "rows {a}-{}: {} to {} texels per pixel along the longer axis, anisotropy up to {}",
            b - 1,
            sig(lo, 2),
            sig(hi, 2),
            sig(ratio, 2)
        ));
        headers.push(format!("rows {a}-{} image", b - 1));
        headers.push(format!("rows {a}-{} checker", b - 1));
    }
    let headers: Vec<&str> = headers.iter().map(String::as_str).collect();
    let mut t = Table::new(
        "Error by distance (RMS, same lookups as above)",
        format!("The RMS error of the first table in bands of screen rows, far to near: {}.", ranges.join("; ")),
        &headers,
    );
    for r in rows {
        let mut cells = vec![r.name.to_string()];
        for (img, chk) in r.bands {
            cells.push(sig(img, 2));
            cells.push(sig(chk, 2));
        }
        t.row(cells);
    }
    t
}

/// The section's tables, in BENCHMARKS.md order.
#[must_use]
pub fn run(cfg: &BenchConfig) -> Vec<Table> {
    let (screen, n, k) = if cfg.quick { (128, 128, 4) } else { (512, 512, 8) };
    // many short runs, in rounds over all the filters: the best is the one least disturbed on a
    // shared machine, whose slow spells last seconds
    let (reps, min_run, rounds) = if cfg.quick { (1, 0.0, 1) } else { (5, 0.02, 3) };
    let scene = Scene::new(screen);
    let queries = scene.queries();
    let count = queries.len() as f64;
    let busy = Separable::busy(n);
    let checker = Separable::checker(n, k);
    let t = Instant::now();
    let ((busy_exact, busy_own), (checker_exact, checker_own)) =
        on_threads(cfg.threads, || (reference(&scene, &busy), reference(&scene, &checker)));
    let reference_s = t.elapsed().as_secs_f64();
    let (busy_tex, checker_tex) = (Textures::of(&busy), Textures::of(&checker));

    let mut main = Table::new(
        format!("Texture sampling of a plane receding to the horizon ({}x{} pixels, {n}² textures)", scene.w, scene.h),
        format!(
            "A level camera {} tiles above the plane, focal length {} px, the horizon {} px above the top row (grazing angles {:.2}° to {:.0}°): up to {} texels per pixel across and {} down in the top row, {:.2} at the bottom; the texture repeats {:.0} times across the top row. One lookup per pixel at its centre with the exact derivatives. Textures: a high-frequency RGB image (three rank-1 terms of sinusoids up to 0.94 Nyquist plus white noise, values in [0, 1], linear) and a checkerboard of {k}-texel cells (0 and 1). Levels by MipOptions::for_image (for a colour image: {:?}) with wrap; rip levels likewise. Msamples/s: only the lookups (Lookup::sample_many over precomputed queries, {CHUNK} per rayon task), best of {} runs of at least {} ms ({rounds} rounds over the filters, {reps} runs each; EWA one round of 2 runs), on the image; all threads = {}. Error: RGB of every pixel against the exact mean of the continuous texture over the pixel's screen box (image: level 0 reconstructed bilinearly with wrap; checker: sharp edges), a closed form in x and Gauss-Legendre between the breaks in y (2 to 8 nodes per piece by its width; the reference's own error, against 12 nodes on every piece of every 64th pixel: image {}, checker {}; computed in {:.1} s on all threads). Identical: the image's output on 1 and all threads has the same bits.",
            scene.alpha,
            scene.f,
            scene.y_top,
            (scene.y_top / scene.f).atan().to_degrees(),
            ((scene.y_top + scene.h as f64) / scene.f).atan().to_degrees(),
            sig(n as f64 * f64::from(queries[0].duv_dx[0]), 3),
            sig(n as f64 * f64::from(queries[0].duv_dy[1]).abs(), 3),
            n as f64 * f64::from(queries[queries.len() - 1].duv_dx[0]),
            queries[scene.w as usize - 1].uv[0] - queries[0].uv[0],
            busy_tex.kernel,
            rounds * reps,
            min_run * 1e3,
            cfg.threads,
            sig(busy_own, 2),
            sig(checker_own, 2),
            reference_s
        ),
        &[
            "filter",
            "1 thread Msamples/s",
            "all threads Msamples/s",
            "target (1 thread)",
            "image RMS err",
            "image max err",
            "checker RMS err",
            "checker max err",
            "identical",
        ],
    );
    let mut one_thread = std::collections::HashMap::new();
    let mut out1 = vec![[0f32; 4]; queries.len()];
    let mut outn = vec![[0f32; 4]; queries.len()];
    let mut rows = vec![];
    let mut best = vec![(f64::INFINITY, f64::INFINITY); filters().len()];
    for _ in 1..rounds {
        for ((name, sampler, rip), best) in filters().into_iter().zip(&mut best) {
            // EWA's runs are long enough to be stable: one round
            if name.starts_with("EWA") {
                continue;
            }
            let tex = busy_tex.for_filter(rip);
            let s1 = seconds_per_call(1, reps, min_run, || pass(tex, &sampler, &queries, &mut out1));
            let sn = seconds_per_call(cfg.threads, reps, min_run, || pass(tex, &sampler, &queries, &mut outn));
            *best = (best.0.min(s1), best.1.min(sn));
        }
    }
    for ((name, sampler, rip), (b1, bn)) in filters().into_iter().zip(best) {
        let tex = busy_tex.for_filter(rip);
        let s1 = seconds_per_call(1, reps, min_run, || pass(tex, &sampler, &queries, &mut out1)).min(b1);
        let sn = seconds_per_call(cfg.threads, reps, min_run, || pass(tex, &sampler, &queries, &mut outn)).min(bn);
        let (img_rms, img_max) = errors(&out1, &busy_exact);
        let identical = out1 == outn;
        on_threads(cfg.threads, || pass(checker_tex.for_filter(rip), &sampler, &queries, &mut outn));
        let (chk_rms, chk_max) = errors(&outn, &checker_exact);
        let w = scene.w as usize;
        let bands = bands(scene.h as usize).map(|(a, b)| {
            (
                errors(&out1[a * w..b * w], &busy_exact[a * w..b * w]).0,
                errors(&outn[a * w..b * w], &checker_exact[a * w..b * w]).0,
            )
        });
        one_thread.insert(name, s1);
        rows.push(Row {
            name,
            r1: count / s1 / 1e6,
            rn: count / sn / 1e6,
            img: (img_rms, img_max),
            chk: (chk_rms, chk_max),
            identical,
            bands,
        });
    }
    let trilinear_rate = count / one_thread["trilinear"] / 1e6;
    let distance = by_distance(&scene, &queries, n, &rows);
    for r in rows {
        main.row(vec![
            r.name.into(),
            sig(r.r1, 3),
            sig(r.rn, 3),
            target(r.name, r.r1, trilinear_rate),
            sig(r.img.0, 2),
            sig(r.img.1, 2),
            sig(r.chk.0, 2),
            sig(r.chk.1, 2),
            if r.identical { "yes" } else { "NO" }.into(),
        ]);
    }
    vec![main, distance, where_the_time_goes(cfg, &busy_tex.mips, &queries, n, &one_thread)]
}

/// One thread's time per lookup, split: the level of detail alone, one level, the second level, the probes.
fn where_the_time_goes(
    cfg: &BenchConfig,
    tex: &SampledTexture,
    queries: &[Query],
    n: usize,
    measured: &std::collections::HashMap<&str, f64>,
) -> Table {
    // as the main table: rounds of short runs, the best of all
    let (reps, min_run, rounds) = if cfg.quick { (1, 0.0, 1) } else { (5, 0.02, 3) };
    let count = queries.len() as f64;
    let mut out = vec![[0f32; 4]; queries.len()];
    let mut time = |s: Sampler| seconds_per_call(1, reps, min_run, || pass(tex, &s, queries, &mut out));
    let (mut lambda_only, mut tri_nearest, mut aniso_level0, mut aniso_nearest) =
        (f64::INFINITY, f64::INFINITY, f64::INFINITY, f64::INFINITY);
    for _ in 0..rounds {
        lambda_only = lambda_only.min(seconds_per_call(1, reps, min_run, || {
            let l = tex.lookup(&Sampler::trilinear()).expect("trilinear");
            let sum: f32 = queries.iter().map(|q| l.lambda(q.duv_dx, q.duv_dy)).sum();
            std::hint::black_box(sum);
        }));
        tri_nearest = tri_nearest.min(time(Sampler { mip: MipMode::Nearest, ..Sampler::trilinear() }));
        aniso_level0 = aniso_level0.min(time(Sampler { mip: MipMode::None, ..Sampler::aniso(16.0) }));
        aniso_nearest = aniso_nearest.min(time(Sampler { mip: MipMode::Nearest, ..Sampler::aniso(16.0) }));
    }
    let probes = mean_probes(queries, n as f64, 16.0);
    let ns = |s: f64| s / count * 1e9;
    let rows: Vec<(&str, f64, Option<f64>)> = vec![
        ("Lookup::lambda alone (the level of detail, one query at a time)", lambda_only, None),
        ("nearest (one texel of level 0)", measured["nearest"], None),
        ("bilinear (MipMode::None: level 0)", measured["bilinear"], None),
        ("isotropic, MipMode::Nearest (one level)", tri_nearest, None),
        ("trilinear (two levels)", measured["trilinear"], None),
        ("aniso 16, MipMode::None (N bilinear probes of level 0)", aniso_level0, Some(probes)),
        ("aniso 16, MipMode::Nearest (N probes, one level each)", aniso_nearest, Some(probes)),
        ("aniso 16 (N trilinear probes)", measured["aniso 16"], Some(probes)),
        ("EWA 16", measured["EWA 16"], None),
    ];
    let (tri, one_level, bil) = (ns(measured["trilinear"]), ns(tri_nearest), ns(measured["bilinear"]));
    let a16 = ns(measured["aniso 16"]);
    let mut t = Table::new(
        "Where a lookup's time goes (1 thread, the image)",
        format!(
            "The same queries and timing as above, with parts of the work removed. Trilinear takes {} ns: the level of detail alone {} ns (Lookup::lambda, a query at a time: a batch computes it for eight in lanes), one bilinear level at that LOD {} ns (bilinear, MipMode::None: level 0 and no level of detail, mag and min being one filter, {} ns), the second level and the blend {} ns more. Aniso 16 takes {} ns for {} probes on average (the EXT formula on these derivatives, computed here): {} ns per probe, {}x one trilinear lookup; with level 0 only (no level choice, one level per probe) it takes {} ns per probe, {}% of the full time.",
            sig(tri, 3),
            sig(ns(lambda_only), 2),
            sig(one_level, 3),
            sig(bil, 3),
            sig(tri - one_level, 2),
            sig(a16, 3),
            sig(probes, 3),
            sig(a16 / probes, 3),
            sig(a16 / probes / tri, 2),
            sig(ns(aniso_level0) / probes, 3),
            sig(100.0 * aniso_level0 / measured["aniso 16"], 2),
        ),
        &["lookup", "ns/sample", "Msamples/s", "probes/sample", "ns/probe"],
    );
    for (name, s, p) in rows {
        t.row(vec![
            name.into(),
            sig(ns(s), 3),
            sig(count / s / 1e6, 3),
            p.map_or("-".into(), |p| sig(p, 3)),
            p.map_or("-".into(), |p| sig(ns(s) / p, 3)),
        ]);
    }
    t
}
