//! The preview renderer: the floor view (`texforge::preview::floor`) at
//! 1920x1080 for every filter, ms per frame on one thread and on all, and
//! the error against a 16 x 16-supersampled EWA reference of the same view.
//!
//! The reference does not go through the rasterizer: each of its samples is
//! the exact ray-floor intersection of the camera's ray (a closed form), its
//! derivatives central differences of that closed form, looked up with EWA.
//! It is computed on every 16th pixel across and down whose samples all
//! land on the floor nearer than the far plane. A second table times the
//! README's shapes scene (`texforge::preview::scene`).

use rayon::prelude::*;

use super::sample::scene::Separable;
use super::{BenchConfig, Table, on_threads, sig, time_best};
use texforge::filter::Address;
use texforge::mip::MipOptions;
use texforge::preview::{self, FloorView};
use texforge::raster::Camera;
use texforge::sample::{Footprint, Query, SampledTexture, Sampler};

/// The floor's (u, v) under screen point p (pixels of a `size` image), if the ray meets it
/// nearer than `far` along the view axis.
fn floor_uv(cam: &Camera, p: (f64, f64), size: (f64, f64)) -> Option<[f64; 2]> {
    let (o, d) = cam.ray(p, size);
    if d.y >= 0.0 {
        return None;
    }
    let hit = o - o.y / d.y * d;
    let depth = (hit - cam.position).dot((cam.target - cam.position).normalize());
    (depth < 0.99 * cam.far).then_some([hit.x, hit.z])
}

/// The reference colour (linear RGB) of pixel (x, y): the mean of `n x n` EWA lookups at
/// ((i + 1/2) / n, (j + 1/2) / n) with each sample's own footprint; `None` off the floor.
fn reference_pixel(
    tex: &SampledTexture,
    cam: &Camera,
    (x, y): (u32, u32),
    size: (f64, f64),
    n: u32,
) -> Option<[f64; 3]> {
    let mut lookup = tex.lookup(&Sampler::ewa(16.0)).expect("EWA on mips");
    let step = 1.0 / f64::from(n);
    let h = 1e-3 * step;
    let mut sum = [0f64; 3];
    for j in 0..n {
        for i in 0..n {
            let p = (f64::from(x) + (f64::from(i) + 0.5) * step, f64::from(y) + (f64::from(j) + 0.5) * step);
            let uv = floor_uv(cam, p, size)?;
            // d(uv) per sample step, by central differences of the closed form
            let d = |dx: f64, dy: f64| -> Option<[f32; 2]> {
                let (a, b) = (floor_uv(cam, (p.0 - dx, p.1 - dy), size)?, floor_uv(cam, (p.0 + dx, p.1 + dy), size)?);
                Some([((b[0] - a[0]) / (2.0 * h) * step) as f32, ((b[1] - a[1]) / (2.0 * h) * step) as f32])
            };
            let q = Query { uv, duv_dx: d(h, 0.0)?, duv_dy: d(0.0, h)? };
            let c = lookup.sample(q.uv, q.duv_dx, q.duv_dy);
            // the floor is opaque over grey (the preview's rule)
            let rest = 1.0 - f64::from(c[3]);
            for k in 0..3 {
                sum[k] += f64::from(c[k]) + 0.5 * rest;
            }
        }
    }
    let inv = 1.0 / f64::from(n * n);
    Some(sum.map(|s| s * inv))
}

/// The filters of the table: name, command-line name.
const FILTERS: [(&str, &str); 9] = [
    ("nearest", "nearest"),
    ("bilinear", "bilinear"),
    ("trilinear", "trilinear"),
    ("rip", "rip"),
    ("aniso 2", "aniso2"),
    ("aniso 4", "aniso4"),
    ("aniso 8", "aniso8"),
    ("aniso 16", "aniso16"),
    ("EWA 16", "ewa16"),
];

/// What the issue asks of a filter's frame time on all threads.
fn target(name: &str, ms: f64) -> String {
    let under =
        |want: f64| format!("< {want} ms: {} ({}x)", if ms < want { "met" } else { "not met" }, sig(ms / want, 2));
    match name {
        "trilinear" => under(30.0),
        "aniso 16" => under(100.0),
        _ => "-".into(),
    }
}

/// The `preview` section.
#[must_use]
pub fn run(cfg: &BenchConfig) -> Vec<Table> {
    // frames are short and the machine is shared: the best of many is the least disturbed
    // rounds over all the filters: the host's slow spells last seconds, and a filter timed
    // only within one of them would read slow
    let (w, h, n, stride, reps, rounds) =
        if cfg.quick { (320, 180, 256, 16, 1, 1) } else { (1920, 1080, 1024, 16, 5, 3) };
    let image = Separable::busy(n).image();
    let opts = MipOptions { address_u: Address::Wrap, address_v: Address::Wrap, ..MipOptions::for_image(&image) };
    let mips = SampledTexture::with_mips(&image, &opts).expect("mip chain");
    let rips = SampledTexture::with_rips(&image, &opts).expect("rip levels");
    let view = FloorView { width: w, height: h, ..FloorView::default() };
    let cam = view.camera();
    let size = (f64::from(w), f64::from(h));
    let t = std::time::Instant::now();
    let pixels: Vec<(u32, u32)> =
        (0..h).step_by(stride).flat_map(|y| (0..w).step_by(stride).map(move |x| (x, y))).collect();
    let reference: Vec<Option<[f64; 3]>> =
        on_threads(cfg.threads, || pixels.par_iter().map(|&p| reference_pixel(&mips, &cam, p, size, 16)).collect());
    let reference_s = t.elapsed().as_secs_f64();
    let on_floor = reference.iter().flatten().count();
    let mut table = Table::new(
        format!("Preview renders of the floor view ({w}x{h}, a {n}² texture)"),
        format!(
            "texforge::preview::floor (the view `texforge preview` renders: 1 m above an endless floor, 15° down, 60° of vertical view, the texture once per metre) of the bench's high-frequency RGB image with Kaiser mips (MipOptions::for_image, wrap), for each filter: ms per frame, whole render (rasterization, lookups in the sampler's batches, resolve), best of {} ({rounds} rounds over the filters, {reps} frames each; EWA one frame), on 1 thread and on all ({}). Error: linear RGB against a 16x16-supersampled EWA 16 reference of the same view, computed apart from the rasterizer (each sample the closed-form ray-floor intersection, its derivatives by central differences) on every {stride}th pixel across and down whose 256 samples all land on the floor ({on_floor} pixels; {:.1} s on all threads).",
            rounds * reps,
            cfg.threads,
            reference_s
        ),
        &["filter", "1 thread ms", "all threads ms", "target (all threads)", "RMS err", "max err", "identical"],
    );
    let samplers: Vec<_> =
        FILTERS.iter().map(|(_, flag)| preview::sampler_named(flag).expect("a filter name")).collect();
    let texture = |s: &texforge::sample::Sampler| if s.footprint == Footprint::Rip { &rips } else { &mips };
    let mut best = vec![(f64::INFINITY, f64::INFINITY); FILTERS.len()];
    // (identical, RMS, max) by filter, from its first round's frames
    let mut quality = vec![];
    for round in 0..rounds {
        for (k, sampler) in samplers.iter().enumerate() {
            // EWA's frame takes seconds: once is enough
            if sampler.footprint == Footprint::Ewa && round > 0 {
                continue;
            }
            let reps = if sampler.footprint == Footprint::Ewa { 1 } else { reps };
            let render = || preview::floor(texture(sampler), sampler, &view).expect("render").image;
            let (s1, one) = on_threads(1, || time_best(reps, render));
            let (sn, all) = on_threads(cfg.threads, || time_best(reps, render));
            best[k] = (best[k].0.min(s1), best[k].1.min(sn));
            if round > 0 {
                continue;
            }
            let identical = one.data().iter().zip(all.data()).all(|(a, b)| a.to_bits() == b.to_bits());
            let (mut sq, mut max, mut count) = (0f64, 0f64, 0usize);
            for (&(x, y), r) in pixels.iter().zip(&reference) {
                let Some(r) = r else { continue };
                let got = one.texel(x, y);
                for k in 0..3 {
                    let d = f64::from(got[k]) - r[k];
                    sq += d * d;
                    max = max.max(d.abs());
                }
                count += 3;
            }
            quality.push((identical, (sq / count.max(1) as f64).sqrt(), max));
        }
    }
    for (((name, _), (identical, rms, max)), (s1, sn)) in FILTERS.iter().zip(quality).zip(best) {
        table.row(vec![
            (*name).into(),
            sig(s1 * 1e3, 3),
            sig(sn * 1e3, 3),
            target(name, sn * 1e3),
            sig(rms, 2),
            sig(max, 2),
            if identical { "yes".into() } else { "NO".into() },
        ]);
    }
    vec![table, scene_table(cfg)]
}

/// The README's shapes scene (fixtures/preview/scene.toml: five shapes with
/// checker, texture, marble, bump and mirror, two lights and an HDR sky) as
/// `texforge preview SCENE.toml` renders it, per light setting.
fn scene_table(cfg: &BenchConfig) -> Table {
    use texforge::preview::SceneView;
    use texforge::scene::Scene;
    let (w, h, reps) = if cfg.quick { (320, 180, 1) } else { (1920, 1080, 3) };
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures/preview/scene.toml"));
    let t = std::time::Instant::now();
    let scene = Scene::load(path).expect("the fixture scene");
    let load_s = t.elapsed().as_secs_f64();
    let mut table = Table::new(
        format!("Preview renders of a scene ({w}x{h})"),
        format!(
            "texforge::preview::scene of fixtures/preview/scene.toml (the README's demo: floor, sphere, cube, cylinder and torus, {} triangles, a point light and a sun, an HDR lat-long sky for background, ambient and reflections; textures with anisotropic x16 filtering): ms per frame (a frame includes building the sky's mip chain and, with shadows, the BVH of the triangles), best of {reps}, on 1 thread and on all ({}), for per-pixel (Phong) and per-vertex (Gouraud) light, with and without shadow rays. Loading the scene (reading the textures, building their mips) took {:.0} ms.",
            scene.meshes.iter().map(|m| m.mesh.triangles.len()).sum::<usize>(),
            cfg.threads,
            load_s * 1e3
        ),
        &["light", "shadows", "1 thread ms", "all threads ms", "identical"],
    );
    for (gouraud, shadows) in [(false, true), (false, false), (true, true)] {
        let view = SceneView { width: w, height: h, gouraud, shadows, ..SceneView::default() };
        let render = || preview::scene(&scene, &view).expect("render").image;
        let (s1, one) = on_threads(1, || time_best(reps, render));
        let (sn, all) = on_threads(cfg.threads, || time_best(reps, render));
        let identical = one.data().iter().zip(all.data()).all(|(a, b)| a.to_bits() == b.to_bits());
        table.row(vec![
            if gouraud { "Gouraud" } else { "Phong" }.into(),
            if shadows { "yes" } else { "no" }.into(),
            sig(s1 * 1e3, 3),
            sig(sn * 1e3, 3),
            if identical { "yes".into() } else { "NO".into() },
        ]);
    }
    table
}
