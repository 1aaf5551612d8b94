//! Light-map baking: error against closed forms (point light over a plane,
//! constant sky over an open plane, rectangle light over a parallel plane,
//! closed furnace box) as samples per texel grow; an HDR sky with a small
//! sun, cosine-sampled and importance-sampled; a realistic room (window,
//! sky and sun, boxes) against a converged bake; and the ray caster itself.
//! The closed forms here are f64 and written independently of the baker.

use std::f64::consts::PI;
use std::time::Instant;

use glam::{Vec2, Vec3};

use super::{BenchConfig, Table, on_threads, sig, time_best};
use texforge::env::{EnvMap, Projection};
use texforge::image::Image;
use texforge::lightmap::{
    BakeOptions, Light, MeshLightmap, Resolution, Scene, SceneMesh, Settings, SkySampling, Tracer, bake,
};
use texforge::mesh::Mesh;

/// CPU time (user + system) this process has used, from /proc/self/stat
/// (Linux; clock ticks taken as 100 Hz, the USER_HZ of every Linux ABI).
/// On a shared machine wall time counts other people's work; CPU time does not.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // fields after the ")" that ends the command name: utime is the 12th, stime the 13th
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    Some((f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?) / 100.0)
}

/// Wall and CPU seconds of one run of `f`.
fn timed<R>(f: impl FnOnce() -> R) -> (f64, Option<f64>, R) {
    let (c0, t0) = (cpu_seconds(), Instant::now());
    let r = f();
    let wall = t0.elapsed().as_secs_f64();
    let cpu = cpu_seconds().zip(c0).map(|(a, b)| a - b);
    (wall, cpu, r)
}

fn per_cpu(rays: u64, cpu: Option<f64>) -> String {
    match cpu {
        Some(c) if c >= 0.05 => sig(rays as f64 / c / 1e6, 3),
        _ => "-".into(),
    }
}

/// Append the quad `o + s eu + t ev` (front side eu x ev), UVs (s, t) -> [uv0, uv1].
fn quad(m: &mut Mesh, o: Vec3, eu: Vec3, ev: Vec3, uv0: Vec2, uv1: Vec2) {
    let base = m.positions.len() as u32;
    for (s, t) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
        m.positions.push(o + eu * s + ev * t);
        m.uvs.push(uv0 + (uv1 - uv0) * Vec2::new(s, t));
    }
    m.triangles.push([base, base + 1, base + 2]);
    m.triangles.push([base, base + 2, base + 3]);
}

fn empty(name: &str) -> Mesh {
    Mesh {
        name: name.into(),
        positions: vec![],
        normals: None,
        uvs: vec![],
        material_uvs: None,
        tangents: None,
        triangles: vec![],
    }
}

/// The plane y = 0 over [-1, 1]^2 facing +y; u along +x, v along +z.
fn plane() -> Mesh {
    let mut m = empty("plane");
    quad(&mut m, Vec3::new(-1.0, 0.0, -1.0), Vec3::new(0.0, 0.0, 2.0), Vec3::new(2.0, 0.0, 0.0), Vec2::ZERO, Vec2::ONE);
    // s runs along z (-> v), t along x (-> u)
    for (uv, p) in m.uvs.iter_mut().zip(&m.positions) {
        *uv = Vec2::new((p.x + 1.0) / 2.0, (p.z + 1.0) / 2.0);
    }
    m
}

/// Axis-aligned box [lo, hi], faces outward (or inward), each face a chart of a 3 x 2 atlas cell
/// inside [uv0, uv1].
fn cuboid(m: &mut Mesh, lo: Vec3, hi: Vec3, inward: bool, uv0: Vec2, uv1: Vec2) {
    let d = hi - lo;
    let cell = (uv1 - uv0) / Vec2::new(3.0, 2.0);
    let margin = cell * 0.04;
    let mut k = 0;
    for axis in 0..3 {
        for high in [false, true] {
            let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut o = lo;
            if high {
                o[axis] = hi[axis];
            }
            let (mut eu, mut ev) = (Vec3::ZERO, Vec3::ZERO);
            eu[a1] = d[a1];
            ev[a2] = d[a2];
            // eu x ev points along +axis; outward on the high face
            if high == inward {
                std::mem::swap(&mut eu, &mut ev);
            }
            let c0 = uv0 + cell * Vec2::new((k % 3) as f32, (k / 3) as f32);
            quad(m, o, eu, ev, c0 + margin, c0 + cell - margin);
            k += 1;
        }
    }
}

fn scene_of(meshes: Vec<SceneMesh>, lights: Vec<Light>, sky: f32, res: u32, samples: u32, bounces: u32) -> Scene {
    Scene {
        meshes,
        lights,
        sky: Vec3::splat(sky),
        sky_map: None,
        settings: Settings { resolution: Resolution::Fixed(res, res), samples, bounces, ao_distance: None, seed: 1 },
        camera: None,
    }
}

/// Relative RMS and max relative error of the valid texels' red channel.
fn errors(map: &MeshLightmap, reference: impl Fn(u32, u32) -> f64) -> (f64, f64) {
    let (w, h) = (map.light.width(), map.light.height());
    let (mut sq, mut max, mut n) = (0.0, 0.0f64, 0);
    for y in 0..h {
        for x in 0..w {
            if map.mask.data()[(y * w + x) as usize] != 1.0 {
                continue;
            }
            let r = reference(x, y);
            let e = (map.light.texel(x, y)[0] as f64 - r) / r;
            sq += e * e;
            max = max.max(e.abs());
            n += 1;
        }
    }
    ((sq / n.max(1) as f64).sqrt(), max)
}

/// Error of `map` against a converged `reference` bake over the texels valid in
/// both (all channels): RMS error / mean reference, and the max relative
/// error over texels brighter than a tenth of the mean.
fn errors_vs(map: &MeshLightmap, reference: &MeshLightmap) -> (f64, f64) {
    let valid = |m: &MeshLightmap, i: usize| m.mask.data()[i] == 1.0;
    let idx: Vec<usize> = (0..map.mask.data().len()).filter(|&i| valid(map, i) && valid(reference, i)).collect();
    let pairs: Vec<(f64, f64)> = idx
        .iter()
        .flat_map(|&i| {
            (0..3).map(move |c| (map.light.data()[i * 3 + c] as f64, reference.light.data()[i * 3 + c] as f64))
        })
        .collect();
    let mean = pairs.iter().map(|p| p.1).sum::<f64>() / pairs.len().max(1) as f64;
    let rms = (pairs.iter().map(|(v, r)| (v - r) * (v - r)).sum::<f64>() / pairs.len().max(1) as f64).sqrt() / mean;
    let max = pairs.iter().filter(|p| p.1 > 0.1 * mean).map(|(v, r)| ((v - r) / r).abs()).fold(0.0, f64::max);
    (rms, max)
}

/// Mean of f(x, z) over texel (x, y) of a plane map of [-1, 1]^2, by a 16 x 16 midpoint rule.
fn plane_texel_mean(res: u32, x: u32, y: u32, f: &dyn Fn(f64, f64) -> f64) -> f64 {
    let d = 2.0 / res as f64;
    let (x0, z0) = (-1.0 + d * x as f64, -1.0 + d * y as f64);
    let mut s = 0.0;
    for j in 0..16 {
        for i in 0..16 {
            s += f(x0 + d * (i as f64 + 0.5) / 16.0, z0 + d * (j as f64 + 0.5) / 16.0);
        }
    }
    s / 256.0
}

/// The form factor from a point to the [0, a] x [0, b] rectangle at height h
/// above its corner, parallel (signed in a and b).
fn rect_corner_factor(a: f64, b: f64, h: f64) -> f64 {
    let (x, y) = (a.abs() / h, b.abs() / h);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    a.signum() * b.signum() * (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

struct Analytic {
    name: &'static str,
    scene: Scene,
    reference: Box<dyn Fn(u32, u32) -> f64>,
}

fn analytic_scenes(res: u32, samples: u32) -> Vec<Analytic> {
    let (lx, ly, lz, intensity) = (0.3, 0.8, -0.2, 2.5);
    let point = scene_of(
        vec![SceneMesh::new(plane())],
        vec![Light::Point {
            position: Vec3::new(lx as f32, ly as f32, lz as f32),
            intensity: Vec3::splat(intensity as f32),
        }],
        0.0,
        res,
        samples,
        0,
    );
    let point_ref = move |x, y| {
        plane_texel_mean(res, x, y, &|px, pz| {
            let r2 = (px - lx).powi(2) + ly * ly + (pz - lz).powi(2);
            intensity * ly / (r2 * r2.sqrt()) / PI
        })
    };
    let sky = scene_of(vec![SceneMesh::new(plane())], vec![], 0.75, res, samples, 0);
    let (x0, x1, z0, z1, h, l) = (-0.6, 0.4, -0.3, 0.5, 0.7, 2.0);
    let rect = scene_of(
        vec![SceneMesh::new(plane())],
        vec![Light::Rect {
            corner: Vec3::new(x0 as f32, h as f32, z0 as f32),
            edge_u: Vec3::new((x1 - x0) as f32, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, (z1 - z0) as f32),
            radiance: Vec3::splat(l as f32),
            two_sided: false,
        }],
        0.0,
        res,
        samples,
        0,
    );
    let rect_ref = move |x, y| {
        plane_texel_mean(res, x, y, &|px, pz| {
            let f = |a: f64, b: f64| rect_corner_factor(a, b, h);
            l * (f(x1 - px, z1 - pz) - f(x0 - px, z1 - pz) - f(x1 - px, z0 - pz) + f(x0 - px, z0 - pz))
        })
    };
    let (le, rho, bounces) = (0.8f64, 0.6f64, 3u32);
    let mut boxm = empty("furnace");
    cuboid(&mut boxm, Vec3::splat(-1.0), Vec3::splat(1.0), true, Vec2::ZERO, Vec2::ONE);
    let mut furnace_mesh = SceneMesh::new(boxm);
    furnace_mesh.albedo = Vec3::splat(rho as f32);
    furnace_mesh.emission = Vec3::splat(le as f32);
    let furnace = scene_of(vec![furnace_mesh], vec![], 0.0, res, samples, bounces);
    let furnace_value = le * (1.0 - rho.powi(bounces as i32 + 1)) / (1.0 - rho);
    vec![
        Analytic { name: "point light over plane, E = I cos / r^2", scene: point, reference: Box::new(point_ref) },
        Analytic { name: "constant sky over open plane, E = pi L", scene: sky, reference: Box::new(|_, _| 0.75) },
        Analytic {
            name: "rectangle light over parallel plane (form factor)",
            scene: rect,
            reference: Box::new(rect_ref),
        },
        Analytic {
            name: "closed furnace box, rho 0.6, 3 bounces",
            scene: furnace,
            reference: Box::new(move |_, _| furnace_value),
        },
    ]
}

/// A 4 x 2.5 x 4 room with a window in the +x wall, two boxes, sky and sun.
#[must_use]
pub fn room_scene(res: u32, samples: u32, seed: u64) -> Scene {
    let mut room = empty("room");
    let (w, h) = (2.0f32, 2.5f32);
    // a 4 x 3 atlas of cells: floor, ceiling, 3 walls, 4 window-wall pieces
    let cell = |k: u32| {
        let c = Vec2::new((k % 4) as f32 / 4.0, (k / 4) as f32 / 3.0);
        (c + Vec2::splat(0.01), c + Vec2::new(0.25, 1.0 / 3.0) - Vec2::splat(0.01))
    };
    let q = |m: &mut Mesh, o: Vec3, eu: Vec3, ev: Vec3, k: u32| {
        let (a, b) = cell(k);
        quad(m, o, eu, ev, a, b);
    };
    // facing in: floor up, ceiling down, walls inwards
    q(&mut room, Vec3::new(-w, 0.0, -w), Vec3::new(0.0, 0.0, 2.0 * w), Vec3::new(2.0 * w, 0.0, 0.0), 0);
    q(&mut room, Vec3::new(-w, h, -w), Vec3::new(2.0 * w, 0.0, 0.0), Vec3::new(0.0, 0.0, 2.0 * w), 1);
    q(&mut room, Vec3::new(-w, 0.0, -w), Vec3::new(2.0 * w, 0.0, 0.0), Vec3::new(0.0, h, 0.0), 2); // z = -w, faces +z
    q(&mut room, Vec3::new(-w, 0.0, w), Vec3::new(0.0, h, 0.0), Vec3::new(2.0 * w, 0.0, 0.0), 3); // z = +w, faces -z
    q(&mut room, Vec3::new(-w, 0.0, -w), Vec3::new(0.0, h, 0.0), Vec3::new(0.0, 0.0, 2.0 * w), 4); // x = -w, faces +x
    // x = +w (faces -x: edge along z, then y) with a window y in [0.9, 1.9], z in [-0.8, 0.8]
    let (y0, y1, z0, z1) = (0.9f32, 1.9f32, -0.8f32, 0.8f32);
    let x = w;
    q(&mut room, Vec3::new(x, 0.0, -w), Vec3::new(0.0, 0.0, 2.0 * w), Vec3::new(0.0, y0, 0.0), 5);
    q(&mut room, Vec3::new(x, y1, -w), Vec3::new(0.0, 0.0, 2.0 * w), Vec3::new(0.0, h - y1, 0.0), 6);
    q(&mut room, Vec3::new(x, y0, -w), Vec3::new(0.0, 0.0, z0 + w), Vec3::new(0.0, y1 - y0, 0.0), 7);
    q(&mut room, Vec3::new(x, y0, z1), Vec3::new(0.0, 0.0, w - z1), Vec3::new(0.0, y1 - y0, 0.0), 8);
    let mut boxes = empty("boxes");
    cuboid(&mut boxes, Vec3::new(-1.2, 0.0, -1.0), Vec3::new(-0.2, 0.8, 0.0), false, Vec2::ZERO, Vec2::new(0.5, 1.0));
    cuboid(&mut boxes, Vec3::new(0.4, 0.0, 0.6), Vec3::new(1.0, 1.4, 1.2), false, Vec2::new(0.5, 0.0), Vec2::ONE);
    let mut room_mesh = SceneMesh::new(room);
    room_mesh.albedo = Vec3::new(0.7, 0.65, 0.6);
    let mut box_mesh = SceneMesh::new(boxes);
    box_mesh.albedo = Vec3::new(0.5, 0.3, 0.2);
    box_mesh.bake = false;
    let mut s = scene_of(
        vec![room_mesh, box_mesh],
        vec![Light::Directional {
            direction: Vec3::new(-1.0, -0.7, 0.25).normalize(),
            irradiance: Vec3::new(6.0, 5.5, 5.0),
        }],
        0.8,
        res,
        samples,
        3,
    );
    s.settings.seed = seed;
    s
}

/// The section's tables, in BENCHMARKS.md order.
#[must_use]
pub fn run(cfg: &BenchConfig) -> Vec<Table> {
    let quick = cfg.quick;
    let res = if quick { 8 } else { 32 };
    let counts: &[u32] = if quick { &[16] } else { &[16, 64, 256, 1024] };
    let opts = BakeOptions { padding: 0, ..Default::default() };
    let mut t = Table::new(
        "Light maps against closed forms",
        format!(
            "{res}x{res} maps, {} threads; error of the valid texels (red channel) relative to the closed form averaged over each texel (f64). Default samples per texel: 256.",
            cfg.threads
        ),
        &[
            "scene",
            "samples / texel",
            "bake ms (wall)",
            "Mrays/s (wall)",
            "Mrays per CPU-s",
            "RMS rel. error",
            "max rel. error",
        ],
    );
    for &n in counts {
        for a in analytic_scenes(res, n) {
            let (secs, cpu, maps) =
                on_threads(cfg.threads, || timed(|| bake(&a.scene, &opts, &|_| {}).expect("a valid bench scene")));
            let (rms, max) = errors(&maps[0], &a.reference);
            t.row(vec![
                a.name.into(),
                n.to_string(),
                sig(secs * 1e3, 3),
                sig(maps[0].stats.rays as f64 / secs / 1e6, 3),
                per_cpu(maps[0].stats.rays, cpu),
                sig(rms, 2),
                sig(max, 2),
            ]);
        }
    }

    let room_res = if quick { 12 } else { 48 };
    let ref_samples = if quick { 64 } else { 2048 };
    let (ref_secs, reference) = on_threads(cfg.threads, || {
        time_best(1, || bake(&room_scene(room_res, ref_samples, 99), &opts, &|_| {}).expect("a valid bench scene"))
    });
    let reference = &reference[0];
    let mut r = Table::new(
        "Light maps: a room with a window (sky 0.8, sun, two boxes, 3 bounces)",
        format!(
            "{room_res}x{room_res} atlas of the room, {} triangles; error against a {ref_samples}-sample bake with another seed ({} s on {} threads, which has its own noise): RMS / mean (all channels), max relative over texels above a tenth of the mean.",
            room_scene(room_res, 1, 0).meshes.iter().map(|m| m.mesh.triangles.len()).sum::<usize>(),
            sig(ref_secs, 2),
            cfg.threads
        ),
        &[
            "samples / texel",
            "threads",
            "bake s (wall)",
            "Mrays/s (wall)",
            "CPU s",
            "Mrays per CPU-s",
            "RMS / mean",
            "max rel. error",
        ],
    );
    let room_counts: &[u32] = if quick { &[16] } else { &[16, 64, 256] };
    for &n in room_counts {
        let scene = room_scene(room_res, n, 1);
        for threads in [1, cfg.threads] {
            let (secs, cpu, maps) =
                on_threads(threads, || timed(|| bake(&scene, &opts, &|_| {}).expect("a valid bench scene")));
            let (rms, max) = errors_vs(&maps[0], reference);
            let rays = maps[0].stats.rays;
            r.row(vec![
                n.to_string(),
                threads.to_string(),
                sig(secs, 3),
                sig(rays as f64 / secs / 1e6, 3),
                cpu.map(|c| sig(c, 3)).unwrap_or("-".into()),
                per_cpu(rays, cpu),
                sig(rms, 2),
                sig(max, 2),
            ]);
            if cfg.threads == 1 {
                break;
            }
        }
    }
    vec![t, sun_sky_table(cfg), r, ray_table(cfg)]
}

/// A w x h lat-long sky of radiance `sky` with a disc of radiance `sun` on the
/// texels whose centres lie within `radius` of the unit direction `dir`, and
/// the reference E / pi on a plane facing +y: sky + (sun - sky) sum(Omega cos) / pi
/// over the disc's texels (exact texel solid angles, cos at the texel centre; f64).
fn sun_sky(w: u32, h: u32, dir: [f64; 3], radius: f64, sun: f64, sky: f64) -> (Image, f64) {
    let centre = |x: u32, y: u32| {
        let phi = 2.0 * PI * ((x as f64 + 0.5) / w as f64 - 0.5);
        let theta = PI * (0.5 - (y as f64 + 0.5) / h as f64);
        [theta.cos() * phi.sin(), theta.sin(), theta.cos() * phi.cos()]
    };
    let inside = |x: u32, y: u32| {
        let d = centre(x, y);
        (d[0] * dir[0] + d[1] * dir[1] + d[2] * dir[2]).min(1.0).acos() < radius
    };
    let mut disc = 0.0;
    for y in 0..h {
        let omega = 2.0 * PI / w as f64 * ((PI * y as f64 / h as f64).cos() - (PI * (y + 1) as f64 / h as f64).cos());
        for x in 0..w {
            if inside(x, y) {
                disc += omega * centre(x, y)[1].max(0.0);
            }
        }
    }
    let image = Image::from_fn(w, h, 3, |x, y, _| if inside(x, y) { sun as f32 } else { sky as f32 });
    (image, sky + (sun - sky) * disc / PI)
}

/// An open plane under an HDR sky with a sun: the cosine lobe alone against
/// sampling the map combined with it (multiple importance sampling).
fn sun_sky_table(cfg: &BenchConfig) -> Table {
    let quick = cfg.quick;
    let (res, (mw, mh)) = if quick { (8, (256, 128)) } else { (32, (1024, 512)) };
    let counts: &[u32] = if quick { &[16] } else { &[16, 64, 256, 1024] };
    let norm = (0.45f64 * 0.45 + 0.8 * 0.8 + 0.3 * 0.3).sqrt();
    let dir = [0.45 / norm, 0.8 / norm, -0.3 / norm];
    // a sun of 0.6 degrees radius giving ten times the sky's irradiance
    let (radius, sky) = (0.6f64.to_radians(), 0.5);
    let sun = 10.0 * sky * PI / (2.0 * PI * (1.0 - radius.cos()) * dir[1]);
    let (image, reference) = sun_sky(mw, mh, dir, radius, sun, sky);
    let scene = Scene {
        meshes: vec![SceneMesh::new(plane())],
        lights: vec![],
        sky: Vec3::ONE,
        sky_map: Some(EnvMap::Panorama { projection: Projection::LatLong, image }),
        settings: Settings {
            resolution: Resolution::Fixed(res, res),
            samples: 1,
            bounces: 0,
            ao_distance: None,
            seed: 1,
        },
        camera: None,
    };
    let mut t = Table::new(
        "HDR sun sky: error vs samples",
        format!(
            "{res}x{res} map of an open plane under a {mw}x{mh} lat-long sky of radiance {sky} with a sun disc of {} degrees radius ({} in radiance, ten times the sky's irradiance, {} degrees off the normal); reference E / pi = {} from the exact texel solid angles (f64). `cosine`: hemisphere rays only; `mis`: the map's luminance distribution and the cosine lobe, power heuristic (the default). Fireflies: texels above 20x the median, and above twice the reference. {} threads.",
            sig(radius.to_degrees(), 2),
            sig(sun, 3),
            sig(dir[1].acos().to_degrees(), 3),
            sig(reference, 4),
            cfg.threads
        ),
        &[
            "samples / texel",
            "sky sampling",
            "bake ms (wall)",
            "RMS rel. error",
            "max rel. error",
            "texels > 20x median",
            "texels > 2x reference",
        ],
    );
    for &n in counts {
        for (name, sampling) in [("cosine", SkySampling::Cosine), ("mis", SkySampling::Mis)] {
            let mut s = scene.clone();
            s.settings.samples = n;
            let opts = BakeOptions { padding: 0, sky_sampling: sampling, ..Default::default() };
            let (secs, _, maps) =
                on_threads(cfg.threads, || timed(|| bake(&s, &opts, &|_| {}).expect("a valid bench scene")));
            let (rms, max) = errors(&maps[0], |_, _| reference);
            let values: Vec<f32> = maps[0].light.data().chunks(3).map(|c| c[0]).collect();
            let above = |k: f64| values.iter().filter(|&&v| v as f64 > k).count();
            let mut sorted = values.clone();
            sorted.sort_by(f32::total_cmp);
            let median = sorted[sorted.len() / 2] as f64;
            t.row(vec![
                n.to_string(),
                name.into(),
                sig(secs * 1e3, 3),
                sig(rms, 2),
                sig(max, 2),
                above(20.0 * median).to_string(),
                above(2.0 * reference).to_string(),
            ]);
        }
    }
    t
}

/// The ray caster alone: BVH build and closest-hit / occlusion rays per second
/// on a tessellated height field, one thread.
fn ray_table(cfg: &BenchConfig) -> Table {
    let n = if cfg.quick { 32 } else { 320 };
    let rays = if cfg.quick { 20_000 } else { 1_000_000 };
    let mut tris = vec![];
    let height = |i: u32, j: u32| {
        let (x, z) = (i as f32 / n as f32, j as f32 / n as f32);
        Vec3::new(x, 0.1 * (9.0 * x).sin() * (7.0 * z).cos(), z)
    };
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (height(i, j), height(i + 1, j), height(i + 1, j + 1), height(i, j + 1));
            tris.push([a, c, b]);
            tris.push([a, d, c]);
        }
    }
    let t0 = Instant::now();
    let tracer = Tracer::new(&tris);
    let build = t0.elapsed().as_secs_f64();
    let mut rng = QueryRng::new(5);
    let queries: Vec<(Vec3, Vec3)> = (0..rays)
        .map(|_| {
            let o = Vec3::new(rng.f32(), 0.5, rng.f32());
            let d = Vec3::new(rng.f32() - 0.5, -rng.f32() - 0.05, rng.f32() - 0.5).normalize();
            (o, d)
        })
        .collect();
    let (closest, closest_cpu, hits) =
        timed(|| queries.iter().filter(|(o, d)| tracer.closest(*o, *d, f32::INFINITY).is_some()).count());
    let (occluded, occluded_cpu, _) =
        timed(|| queries.iter().filter(|(o, d)| tracer.occluded(*o, *d, f32::INFINITY)).count());
    let mut t = Table::new(
        "Ray casting (obvhs CWBVH, watertight triangle test), one thread",
        format!("Height field of {} triangles, {rays} incoherent rays from above; {hits} hit.", tris.len()),
        &["operation", "wall time", "Mrays/s (wall)", "Mrays per CPU-s"],
    );
    t.row(vec!["BVH build (PLOC, medium)".into(), format!("{} ms", sig(build * 1e3, 3)), "-".into(), "-".into()]);
    for (name, secs, cpu) in [("closest hit", closest, closest_cpu), ("any hit (shadow)", occluded, occluded_cpu)] {
        t.row(vec![
            name.into(),
            format!("{} ms", sig(secs * 1e3, 3)),
            sig(rays as f64 / secs / 1e6, 3),
            per_cpu(rays as u64, cpu),
        ]);
    }
    t
}

/// The ray queries' generator: SplitMix64 from one key (the numbers the
/// baker's own generator gives for the key [5]; the table's rays stay the same).
struct QueryRng(u64);

impl QueryRng {
    fn mix(mut z: u64) -> u64 {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn new(key: u64) -> Self {
        QueryRng(Self::mix(0x9e37_79b9_7f4a_7c15 ^ key).wrapping_add(0x9e37_79b9_7f4a_7c15))
    }
    /// Uniform in [0, 1): 24 random bits.
    fn f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        (Self::mix(self.0) >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
}
