//! `cargo bench -p texforge-bench --bench sample [-- --quick] [--only FILTER]
//! [--size N] [--cpu portable|avx2]`: lookups per second of the 2-D sampler
//! on a receding ground plane (a camera 1 unit above an
//! infinite textured plane, looking 15 degrees down, the horizon inside the
//! frame): per-pixel uv and derivatives, precomputed, so that only
//! `Lookup::sample_many` is timed. One thread, best of several runs, for
//! every CPU extension this machine supports (they give the same bits,
//! checked here too).

use std::hint::black_box;

use texforge::CpuExtensions;
use texforge::Image;
use texforge::mip::MipOptions;
use texforge::sample::{Query, SampledTexture, Sampler};

/// A high-frequency RGBA texture: two sine gratings and a fine checker.
fn texture_image(n: u32) -> Image {
    Image::from_fn(n, n, 4, |x, y, c| {
        let (fx, fy) = (x as f32 / n as f32, y as f32 / n as f32);
        let checker = ((x / 4 + y / 4) % 2) as f32;
        match c {
            0 => 0.5 + 0.5 * (fx * 97.0 * std::f32::consts::TAU).sin(),
            1 => 0.5 + 0.5 * ((fx + fy) * 61.0 * std::f32::consts::TAU).sin(),
            2 => checker,
            _ => 1.0,
        }
    })
}

/// The ground plane's queries, row by row, for the pixels that see the ground
/// (and whose right and lower neighbours do: the derivatives are their differences).
fn ground_plane(width: u32, height: u32) -> Vec<Query> {
    let (pitch, fov) = (15f64.to_radians(), 60f64.to_radians());
    let tan = (0.5 * fov).tan();
    let aspect = width as f64 / height as f64;
    let (sp, cp) = pitch.sin_cos();
    // world (x right, y up, z forward); camera at (0, 1, 0); 4 world units per texture repeat
    let uv = |px: f64, py: f64| -> Option<[f64; 2]> {
        let sx = (2.0 * px / width as f64 - 1.0) * tan * aspect;
        let sy = (1.0 - 2.0 * py / height as f64) * tan;
        // forward = (0, -sp, cp), up = (0, cp, sp), right = (1, 0, 0)
        let d = [sx, -sp + sy * cp, cp + sy * sp];
        (d[1] < -1e-9).then(|| {
            let t = -1.0 / d[1];
            [t * d[0] / 4.0, t * d[2] / 4.0]
        })
    };
    let mut out = vec![];
    for y in 0..height {
        for x in 0..width {
            let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
            if let (Some(c), Some(r), Some(d)) = (uv(px, py), uv(px + 1.0, py), uv(px, py + 1.0)) {
                let dx = [(r[0] - c[0]) as f32, (r[1] - c[1]) as f32];
                let dy = [(d[0] - c[0]) as f32, (d[1] - c[1]) as f32];
                out.push(Query { uv: c, duv_dx: dx, duv_dy: dy });
            }
        }
    }
    out
}

/// This thread's CPU time in seconds (the machine is shared: wall time would count other processes' turns).
#[cfg(all(target_os = "linux", target_pointer_width = "64"))]
fn thread_time() -> f64 {
    #[repr(C)]
    struct Timespec {
        sec: i64,
        nsec: i64,
    }
    unsafe extern "C" {
        fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
    }
    const CLOCK_THREAD_CPUTIME_ID: i32 = 3;
    let mut ts = Timespec { sec: 0, nsec: 0 };
    // SAFETY: `ts` is a valid timespec (64-bit Linux layout).
    let rc = unsafe { clock_gettime(CLOCK_THREAD_CPUTIME_ID, &raw mut ts) };
    assert_eq!(rc, 0, "clock_gettime");
    ts.sec as f64 + ts.nsec as f64 * 1e-9
}

/// Elsewhere, wall time since the first call.
#[cfg(not(all(target_os = "linux", target_pointer_width = "64")))]
fn thread_time() -> f64 {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START.get_or_init(std::time::Instant::now).elapsed().as_secs_f64()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let quick = args.iter().any(|a| a == "--quick");
    // `--only NAME`: one filter (for a profiler)
    let only = args.iter().position(|a| a == "--only").and_then(|k| args.get(k + 1)).cloned();
    let (n, w, h, reps) = if quick { (256, 320, 180, 2) } else { (1024, 1280, 720, 5) };
    // `--size N`: an N x N texture instead
    let n = args
        .iter()
        .position(|a| a == "--size")
        .and_then(|k| args.get(k + 1))
        .map_or(n, |s| s.parse().expect("--size N"));
    let image = texture_image(n);
    let opts = MipOptions::for_image(&image);
    let mips = SampledTexture::with_mips(&image, &opts).expect("mip chain");
    let rips = SampledTexture::with_rips(&image, &opts).expect("rip levels");
    let queries = ground_plane(w, h);
    let mut out = vec![[0f32; 4]; queries.len()];
    println!(
        "sample: {n}x{n} RGBA texture, {w}x{h} ground plane ({} lookups), one thread, CPU time, best of {reps}",
        queries.len()
    );
    println!("| filter | extension | Msamples/s | ns/sample | x trilinear time |");
    println!("|---|---|---|---|---|");
    let filters: Vec<(&str, Sampler, &SampledTexture)> = vec![
        ("nearest", Sampler::nearest(), &mips),
        ("bilinear", Sampler::bilinear(), &mips),
        ("trilinear", Sampler::trilinear(), &mips),
        ("rip", Sampler::rip(), &rips),
        ("aniso 2", Sampler::aniso(2.0), &mips),
        ("aniso 4", Sampler::aniso(4.0), &mips),
        ("aniso 8", Sampler::aniso(8.0), &mips),
        ("aniso 16", Sampler::aniso(16.0), &mips),
    ];
    // `--cpu NAME`: one extension
    let one_cpu = args.iter().position(|a| a == "--cpu").and_then(|k| args.get(k + 1)).cloned();
    for cpu in CpuExtensions::supported().into_iter().filter(|c| one_cpu.as_ref().is_none_or(|n| n == c.name())) {
        let mut trilinear = None;
        for (name, sampler, texture) in &filters {
            if only.as_ref().is_some_and(|o| o != name) {
                continue;
            }
            let sampler = Sampler { cpu, ..*sampler };
            let mut lookup = texture.lookup(&sampler).expect("lookup");
            let mut best = f64::INFINITY;
            for _ in 0..reps {
                let t = thread_time();
                lookup.sample_many(black_box(&queries), &mut out);
                best = best.min(thread_time() - t);
                black_box(&out);
            }
            let per = best / queries.len() as f64;
            if *name == "trilinear" {
                trilinear = Some(per);
            }
            let ratio = trilinear.map_or(String::from("-"), |t| format!("{:.1}", per / t));
            println!("| {name} | {} | {:.1} | {:.2} | {ratio} |", cpu.name(), 1e-6 / per, per * 1e9);
            // every extension gives the portable bits
            if cpu != CpuExtensions::None {
                let mut portable = texture.lookup(&Sampler { cpu: CpuExtensions::None, ..sampler }).expect("lookup");
                let mut want = vec![[0f32; 4]; queries.len()];
                portable.sample_many(&queries, &mut want);
                let same = want.iter().flatten().zip(out.iter().flatten()).all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "{name}: {} differs from portable", cpu.name());
            }
        }
    }
}
