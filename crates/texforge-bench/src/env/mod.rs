//! Environment-map conversions: speed against error on an analytic sky whose
//! per-texel averages are known ([`sky`]). The references are bench code:
//! the sky's texel averages, and the directions and exact solid angles they
//! and the error measures use ([`geometry`]), are written apart from `env`;
//! the library's types hold the pixels (`Image`, `CubeMap`, faces addressed
//! by `Face` in KTX2 layer order).

mod geometry;
mod sky;

use std::f64::consts::PI;

use geometry::{cube_coords, cube_dir, cube_texel_solid_angle, latlong_dir, latlong_texel_solid_angle};
use sky::Sky;

use super::{BenchConfig, Table, on_threads, sig, time_best};
use texforge::env::{CubeMap, Face, Projection};
use texforge::env::{Sampling, Source, cube_mips, mean_samples, to_cube, to_panorama};
use texforge::image::Image;

/// Channel gains: the three channels are the same sky scaled (the errors are
/// measured on channel 0, the time is that of real RGB data).
const GAINS: [f64; 3] = [1.0, 0.8, 0.6];

fn rgb_image(w: u32, h: u32, values: &[f64]) -> Image {
    Image::from_fn(w, h, 3, |x, y, c| (values[(y * w + x) as usize] * GAINS[c]) as f32)
}

fn rgb_cube(n: u32, faces: &[Vec<f64>]) -> CubeMap {
    CubeMap::from_fn(n, 3, |f, x, y, c| (faces[f.index()][(y * n + x) as usize] * GAINS[c]) as f32)
}

/// Per-texel errors of `out` (channel 0) against `reference`, with texel
/// solid angles `omega` and whether each texel is away from the disc.
struct Errors {
    /// RMS of |out - ref| / ref over all texels, and over those away from the disc.
    rms: f64,
    rms_sky: f64,
    max: f64,
    /// (sum out Omega - sum ref Omega) / sum ref Omega.
    energy: f64,
}

fn errors(out: impl Iterator<Item = f64>, reference: &[f64], omega: impl Iterator<Item = (f64, bool)>) -> Errors {
    let (mut sq, mut sq_sky, mut n_sky, mut max, mut e_out, mut e_ref) =
        (0.0f64, 0.0f64, 0usize, 0.0f64, 0.0f64, 0.0f64);
    for ((o, &r), (w, far)) in out.zip(reference).zip(omega) {
        let rel = (o - r).abs() / r.abs().max(1e-12);
        sq += rel * rel;
        if far {
            sq_sky += rel * rel;
            n_sky += 1;
        }
        max = max.max(rel);
        e_out += o * w;
        e_ref += r * w;
    }
    Errors {
        rms: (sq / reference.len() as f64).sqrt(),
        rms_sky: if n_sky == 0 { f64::NAN } else { (sq_sky / n_sky as f64).sqrt() },
        max,
        energy: (e_out - e_ref) / e_ref,
    }
}

fn cube_errors(out: &CubeMap, reference: &[Vec<f64>], sky: &Sky) -> Errors {
    let n = out.size();
    let flat: Vec<f64> = reference.iter().flatten().copied().collect();
    let vals = out.faces().iter().flat_map(|f| f.data().chunks_exact(3).map(|t| t[0] as f64));
    let omega = Face::ALL.iter().flat_map(|&f| {
        (0..n * n).map(move |k| {
            let (x, y) = (k % n, k / n);
            let c = cube_dir(f.index(), (x as f64 + 0.5) / n as f64, (y as f64 + 0.5) / n as f64);
            (cube_texel_solid_angle(n, x, y), !sky.near_sun(c, (8.0 / n as f64).min(0.2)))
        })
    });
    errors(vals, &flat, omega)
}

fn latlong_errors(out: &Image, reference: &[f64], sky: &Sky) -> Errors {
    let (w, h) = (out.width(), out.height());
    let vals = out.data().chunks_exact(3).map(|t| t[0] as f64);
    let omega = (0..w * h).map(|k| {
        let (x, y) = (k % w, k / w);
        let c = latlong_dir((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
        (latlong_texel_solid_angle(w, h, y), !sky.near_sun(c, (4.0 * PI / h as f64).min(0.2)))
    });
    errors(vals, reference, omega)
}

/// The largest error in the jump between neighbouring texels, relative to
/// their mean, across the 12 cube edges and inside the faces (both away from
/// the disc, whose rim makes large jumps of its own).
fn seam_errors(out: &CubeMap, reference: &[Vec<f64>], sky: &Sky) -> (f64, f64) {
    let n = out.size();
    let o = |f: Face, x: u32, y: u32| out.face(f).texel(x, y)[0] as f64;
    let r = |f: Face, x: u32, y: u32| reference[f.index()][(y * n + x) as usize];
    let far = |f: Face, x: u32, y: u32| {
        let c = cube_dir(f.index(), (x as f64 + 0.5) / n as f64, (y as f64 + 0.5) / n as f64);
        !sky.near_sun(c, 12.0 / n as f64)
    };
    let jump = |a: (Face, u32, u32), b: (Face, u32, u32)| {
        let (jo, jr) = (o(a.0, a.1, a.2) - o(b.0, b.1, b.2), r(a.0, a.1, a.2) - r(b.0, b.1, b.2));
        (jo - jr).abs() / (0.5 * (r(a.0, a.1, a.2) + r(b.0, b.1, b.2))).abs().max(1e-12)
    };
    let (mut edge, mut inner) = (0.0f64, 0.0f64);
    for &f in &Face::ALL {
        for i in 0..n {
            // the texel across each of the four edges, found by direction
            for (x, y, s, t) in [
                (0, i, -0.5, i as f64 + 0.5),
                (n - 1, i, n as f64 + 0.5, i as f64 + 0.5),
                (i, 0, i as f64 + 0.5, -0.5),
                (i, n - 1, i as f64 + 0.5, n as f64 + 0.5),
            ] {
                let (g, gs, gt) = cube_coords(cube_dir(f.index(), s / n as f64, t / n as f64));
                let (gx, gy) = (((gs * n as f64) as u32).min(n - 1), ((gt * n as f64) as u32).min(n - 1));
                if far(f, x, y) {
                    edge = edge.max(jump((f, x, y), (Face::from_index(g), gx, gy)));
                }
            }
        }
        for y in 0..n {
            for x in 0..n {
                if !far(f, x, y) {
                    continue;
                }
                if x + 1 < n {
                    inner = inner.max(jump((f, x, y), (f, x + 1, y)));
                }
                if y + 1 < n {
                    inner = inner.max(jump((f, x, y), (f, x, y + 1)));
                }
            }
        }
    }
    (edge, inner)
}

fn sampling_name(s: Sampling) -> String {
    match s {
        Sampling::Point => "bilinear point".into(),
        Sampling::Footprint { scale: 1.0, .. } => "footprint".into(),
        Sampling::Footprint { scale, .. } => format!("footprint x{scale}"),
        Sampling::Linear { scale: 1.0, .. } => "linear".into(),
        Sampling::Linear { scale, .. } => format!("linear x{scale}"),
        Sampling::Area { scale: 1.0, .. } => "area".into(),
        Sampling::Area { scale, .. } => format!("area x{scale}"),
    }
}

/// The samples per texel column: none for the area sampling, which takes no samples.
fn samples(s: Sampling, count: impl FnOnce() -> f64) -> Option<f64> {
    if matches!(s, Sampling::Area { .. }) { None } else { Some(count()) }
}

fn cells(e: &Errors) -> Vec<String> {
    vec![sig(e.rms, 3), sig(e.rms_sky, 3), sig(e.max, 3), sig(e.energy, 2)]
}

fn score_cube(c: &CubeMap, reference: &[Vec<f64>], sky: &Sky) -> Vec<String> {
    let (edge, inner) = seam_errors(c, reference, sky);
    let mut v = cells(&cube_errors(c, reference, sky));
    v.push(format!("{} / {}", sig(edge, 2), sig(inner, 2)));
    v
}

fn score_ll(l: &Image, reference: &[f64], sky: &Sky) -> Vec<String> {
    let mut v = cells(&latlong_errors(l, reference, sky));
    v.push("-".into());
    v
}

const LINEAR: Sampling = Sampling::Linear { scale: 1.0, max: 32 };
const POINT: Sampling = Sampling::Point;
const AREA: Sampling = Sampling::Area { scale: 1.0, max: 32 };
const FOOTPRINT: Sampling = Sampling::Footprint { scale: 1.0, max: 32 };

/// One measured conversion, as a table row.
struct Row<'a> {
    table: &'a mut Table,
    threads: usize,
    reps: usize,
}

impl Row<'_> {
    /// Time `f` on 1 and on all threads (or all only), and add the row.
    fn add<R: Send>(
        &mut self,
        name: String,
        s: Sampling,
        spt: Option<f64>,
        one: bool,
        f: impl Fn() -> R + Sync,
        score: impl Fn(&R) -> Vec<String>,
    ) {
        let t1 = if one { Some(on_threads(1, || time_best(self.reps, &f)).0) } else { None };
        let (tn, r) = on_threads(self.threads, || time_best(self.reps, &f));
        let mut cells = vec![
            name,
            sampling_name(s),
            spt.map_or("-".into(), |v| sig(v, 3)),
            t1.map_or("-".into(), |v| sig(v, 3)),
            sig(tn, 3),
        ];
        cells.extend(score(&r));
        self.table.row(cells);
    }
}

/// The section's tables, in BENCHMARKS.md order.
#[must_use]
pub fn run(cfg: &BenchConfig) -> Vec<Table> {
    let sky = Sky::new();
    let sizes: &[u32] = if cfg.quick { &[16, 32] } else { &[128, 256, 512, 1024] };
    let reps = if cfg.quick { 1 } else { 3 };
    let threads_col = format!("{} threads (s)", cfg.threads);
    let headers = [
        "conversion",
        "sampling",
        "samples / texel",
        "1 thread (s)",
        threads_col.as_str(),
        "RMS rel. error",
        "RMS rel. error, sky",
        "max rel. error",
        "energy error",
        "max jump error: cube edges / inside faces",
    ];
    let note = format!(
        "Analytic sky: real SH to band 4 plus a 2-degree disc of radiance 200 over a sky of about 0.85 (RGB f32). Inputs are the exact per-texel averages (the disc's share of a texel by subdivision with exact solid angles, to 2^-12 texel); errors are per texel against the exact averages of the output texels (channel 0): RMS and max of |out - ref| / ref (over all texels, where the disc's rim dominates: a filter of the source texels spreads the light of the rim's partly covered texels into the dim texels beside them, while a point sample mostly misses it; and over the sky away from the disc), the total energy sum(L Omega) with exact solid angles, and the largest error of the jump between neighbouring texels (relative to their value) across the 12 cube edges vs inside faces, away from the disc. The references (texel averages, directions, solid angles, the cube-face table) are the bench's own, written apart from the library; its Image and CubeMap only hold the pixels. Times: best of {reps}; area's and linear's include building their reconstruction. \"area\" (the default) cuts each output texel's footprint polygon (corners projected into the source; shared by neighbours, so footprints tile the sphere) along the source texels' edges and integrates the source's reconstruction exactly over every piece: one linear function per texel, c + s . (x - centroid), its slopes the central differences scaled down (Barth-Jespersen) to stay within the 3x3 neighbours' range, or, at clean edges of high contrast (high/low of the 3x3 at least 4, at least 6 of the 8 neighbours near one level), two levels split by a line (Youngs' normal, placed to keep the texel's mean), so the light of a partly covered texel on the disc's rim stays on the disc's side; it takes no samples. \"footprint\" integrates the bilinear reconstruction over the footprint, ceil(extent in source texels) stratified samples per axis, so light spreads a source texel beyond the footprint; \"linear\" (`--sampling linear`) integrates the limited linear reconstruction (no two-level texels) exactly over axis-aligned boxes with the footprint's second moments: one box while the footprint spans at most 2 source texels, else ceil(extent) boxes per axis (energy is kept closely: a footprint turned against the source's axes is covered only approximately); \"bilinear point\" is one lookup at the texel centre."
    );
    let mut t = Table::new("Environment maps: lat-long <-> cube at the same texel density", note.clone(), &headers);
    let mut minify = Table::new(
        "Environment maps: minifying conversions",
        "The largest inputs above (a 4096x2048 lat-long, a 1024^2 cube) to smaller outputs: here point sampling aliases. Same measures as above.",
        &headers,
    );
    let mut largest: Option<(Image, CubeMap)> = None;
    for &n in sizes {
        let h = 2 * n;
        let ref_ll = sky.latlong(2 * h, h);
        let ref_cube = sky.cube(n);
        let src_ll = rgb_image(2 * h, h, &ref_ll);
        let src_cube = rgb_cube(n, &ref_cube);
        let ll_source = Source::panorama(&src_ll, Projection::LatLong);
        let cube_source = Source::cube(&src_cube);
        let last = n == *sizes.last().expect("sizes");
        let mut row = Row { table: &mut t, threads: cfg.threads, reps };
        for s in [AREA, FOOTPRINT, LINEAR, POINT] {
            let spt = samples(s, || mean_samples(&ll_source, None, n, s));
            row.add(
                format!("latlong {}x{h} -> cube {n}^2", 2 * h),
                s,
                spt,
                true,
                || to_cube(&ll_source, n, s),
                |c: &CubeMap| score_cube(c, &ref_cube, &sky),
            );
            let spt = samples(s, || mean_samples(&cube_source, Some(Projection::LatLong), h, s));
            row.add(
                format!("cube {n}^2 -> latlong {}x{h}", 2 * h),
                s,
                spt,
                true,
                || to_panorama(&cube_source, Projection::LatLong, 2 * h, h, s),
                |l: &Image| score_ll(l, &ref_ll, &sky),
            );
            if last || (!cfg.quick && n != 256) {
                continue; // round trips at one size keep the full run short
            }
            row.add(
                format!("latlong {}x{h} -> cube {n}^2 -> latlong", 2 * h),
                s,
                None,
                false,
                || {
                    let c = to_cube(&ll_source, n, s);
                    to_panorama(&Source::cube(&c), Projection::LatLong, 2 * h, h, s)
                },
                |l: &Image| score_ll(l, &ref_ll, &sky),
            );
            row.add(
                format!("cube {n}^2 -> latlong -> cube"),
                s,
                None,
                false,
                || {
                    let l = to_panorama(&cube_source, Projection::LatLong, 2 * h, h, s);
                    to_cube(&Source::panorama(&l, Projection::LatLong), n, s)
                },
                |c: &CubeMap| score_cube(c, &ref_cube, &sky),
            );
        }
        if last {
            largest = Some((src_ll, src_cube));
        }
    }

    let (src_ll, src_cube) = largest.expect("a largest size");
    let (big_n, big_h) = (src_cube.size(), src_ll.height());
    let ll_source = Source::panorama(&src_ll, Projection::LatLong);
    let cube_source = Source::cube(&src_cube);
    let mut row = Row { table: &mut minify, threads: cfg.threads, reps };
    for div in [4u32, 16] {
        let (n, h) = (big_n / div, big_h / div);
        let (ref_cube, ref_ll) = (sky.cube(n), sky.latlong(2 * h, h));
        for s in [AREA, FOOTPRINT, LINEAR, POINT] {
            let spt = samples(s, || mean_samples(&ll_source, None, n, s));
            row.add(
                format!("latlong {}x{big_h} -> cube {n}^2", 2 * big_h),
                s,
                spt,
                false,
                || to_cube(&ll_source, n, s),
                |c: &CubeMap| score_cube(c, &ref_cube, &sky),
            );
            let spt = samples(s, || mean_samples(&cube_source, Some(Projection::LatLong), h, s));
            row.add(
                format!("cube {big_n}^2 -> latlong {}x{h}", 2 * h),
                s,
                spt,
                false,
                || to_panorama(&cube_source, Projection::LatLong, 2 * h, h, s),
                |l: &Image| score_ll(l, &ref_ll, &sky),
            );
        }
    }

    // mip chains against the exact averages of each level
    let n0 = if cfg.quick { 32 } else { 512 };
    let base = rgb_cube(n0, &sky.cube(n0));
    let (tm, chain) = on_threads(cfg.threads, || time_best(1, || cube_mips(&base)));
    let mut m = Table::new(
        "Environment maps: cube mip chain",
        format!(
            "The analytic sky's cube of {n0}^2 faces, mipped (tent over the level above, taps weighted by exact solid angle, reading across face edges); each level against the exact per-texel averages of that level. Whole chain: {} s on {} threads.",
            sig(tm, 3),
            cfg.threads
        ),
        &[
            "level",
            "face",
            "RMS rel. error",
            "RMS rel. error, sky",
            "max rel. error",
            "energy error",
            "max jump error: cube edges / inside faces",
        ],
    );
    for (l, level) in chain.iter().enumerate().skip(1) {
        let n = level.size();
        if n < 4 {
            break;
        }
        let reference = sky.cube(n);
        let mut row = vec![l.to_string(), format!("{n}^2")];
        row.extend(score_cube(level, &reference, &sky));
        m.row(row);
    }
    vec![t, minify, m]
}
