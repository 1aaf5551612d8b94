//! Whole commands as a user times them: `texforge mip` on a photograph-like
//! 8-bit RGBA PNG, the process's wall time, CPU time and peak memory, against
//! the time to decode the same file (the floor no command can beat).
//!
//! The input is made here (no fetched files): smooth structure at several
//! scales plus per-pixel grain, so that it compresses like a photograph (2
//! to 3 bytes a pixel) rather than like a flat test pattern. The commands run
//! as child processes of the running `texforge` binary; peak memory is the
//! child's own high-water mark, which it reports at exit.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use super::{BenchConfig, Table, sig, time_best};

pub(crate) fn hash(x: u32, y: u32, k: u32) -> u32 {
    let mut h = x.wrapping_mul(0x9E37_79B1) ^ y.wrapping_mul(0x85EB_CA77) ^ k.wrapping_mul(0xC2B2_AE3D);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h
}

/// A hash as a number in [0, 1).
pub(crate) fn unit(h: u32) -> f64 {
    f64::from(h >> 8) / f64::from(1u32 << 24)
}

/// Bilinear (smoothstep) value noise of cells of `cell` pixels, in [0, 1), stream `k`.
fn noise(x: u32, y: u32, cell: u32, k: u32) -> f64 {
    let (cx, cy) = (x / cell, y / cell);
    let (fx, fy) = (f64::from(x % cell) / f64::from(cell), f64::from(y % cell) / f64::from(cell));
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let v = |i: u32, j: u32| unit(hash(cx + i, cy + j, k));
    let top = v(0, 0) + sx * (v(1, 0) - v(0, 0));
    let bottom = v(0, 1) + sx * (v(1, 1) - v(0, 1));
    top + sy * (bottom - top)
}

/// Five octaves of [`noise`] (cells of 512 to 2 pixels, amplitudes falling by
/// 0.55), about [0, 1], stream `k`.
pub(crate) fn octaves(x: u32, y: u32, k: u32) -> f64 {
    let mut v = 0.0;
    let mut amp = 0.5;
    for (o, cell) in [512u32, 128, 32, 8, 2].into_iter().enumerate() {
        v += amp * noise(x, y, cell, k * 8 + o as u32);
        amp *= 0.55;
    }
    v / 1.05
}

/// `n x n` RGBA codes: value noise at five octaves in each channel, grain
/// of +-12 codes, alpha a smooth field (so that it filters as alpha does).
pub(crate) fn photo(n: u32) -> Vec<u8> {
    let mut out = vec![0u8; n as usize * n as usize * 4];
    use rayon::prelude::*;
    out.par_chunks_mut(n as usize * 4).enumerate().for_each(|(y, row)| {
        let y = y as u32;
        for (x, px) in row.chunks_exact_mut(4).enumerate() {
            let x = x as u32;
            for c in 0..4u32 {
                let grain = if c == 3 { 0.0 } else { (unit(hash(x, y, 100 + c)) - 0.5) * 24.0 };
                px[c as usize] = (octaves(x, y, c) * 255.0 + grain).clamp(0.0, 255.0) as u8;
            }
        }
    });
    out
}

/// An `n x n` 16-bit height map as a gray PNG at `path`: terrain-like
/// octaves of noise over the full range plus grain of +-40 codes (as a
/// scanned or sculpted height map has), stored big-endian as PNG wants.
fn write_height_png(path: &Path, n: u32) -> std::io::Result<()> {
    use rayon::prelude::*;
    let mut bytes = vec![0u8; n as usize * n as usize * 2];
    bytes.par_chunks_mut(n as usize * 2).enumerate().for_each(|(y, row)| {
        let y = y as u32;
        for (x, px) in row.chunks_exact_mut(2).enumerate() {
            let x = x as u32;
            let grain = (unit(hash(x, y, 200)) - 0.5) * 80.0;
            let v = (octaves(x, y, 9) * 65535.0 + grain).clamp(0.0, 65535.0) as u16;
            px.copy_from_slice(&v.to_be_bytes());
        }
    });
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut enc = png::Encoder::new(file, n, n);
    enc.set_color(png::ColorType::Grayscale);
    enc.set_depth(png::BitDepth::Sixteen);
    let mut w = enc.write_header().map_err(std::io::Error::other)?;
    let mut stream = w.stream_writer_with_size(1 << 16).map_err(std::io::Error::other)?;
    std::io::Write::write_all(&mut stream, &bytes)?;
    stream.finish().map_err(std::io::Error::other)
}

/// A `2n x n` lat-long HDR panorama as a half-float EXR at `path`: a sky of
/// noise over three decades (exp of the octaves), grain, and a sun (a disc
/// of 0.5 degrees, 20000 times the sky) with its rim partly covering texels.
fn write_panorama_exr(path: &Path, n: u32) -> texforge::Result<()> {
    texforge::io::write(path, &texforge::Texture::single(panorama(n)), texforge::io::Encoding::Exr { half: true })
}

/// The panorama of [`write_panorama_exr`], as an f32 RGB image.
pub(crate) fn panorama(n: u32) -> texforge::Image {
    use rayon::prelude::*;
    let (w, h) = (2 * n, n);
    let mut data = vec![0.0f32; w as usize * h as usize * 3];
    let sun = (f64::from(w) * 0.7, f64::from(h) * 0.3);
    let radius = f64::from(h) / 360.0;
    data.par_chunks_mut(w as usize * 3).enumerate().for_each(|(y, row)| {
        let y = y as u32;
        for (x, px) in row.chunks_exact_mut(3).enumerate() {
            let x = x as u32;
            // the sun's share of the texel, by 4 x 4 sub-samples
            let mut cover = 0.0;
            for k in 0..16u32 {
                let (dx, dy) =
                    (f64::from(x) + (f64::from(k % 4) + 0.5) / 4.0, f64::from(y) + (f64::from(k / 4) + 0.5) / 4.0);
                cover += f64::from(u8::from((dx - sun.0).hypot(dy - sun.1) < radius)) / 16.0;
            }
            for (c, v) in px.iter_mut().enumerate() {
                let sky = (6.9 * (octaves(x, y, 20 + c as u32) - 0.5)).exp()
                    * (1.0 + 0.1 * (unit(hash(x, y, 300 + c as u32)) - 0.5));
                *v = (sky * (1.0 - cover) + 20000.0 * cover) as f32;
            }
        }
    });
    texforge::Image::from_vec(w, h, 3, data)
}

/// `tile` (`t x t` RGBA codes) repeated to `n x n` (a multiple of t), every
/// other copy mirrored across and down, so that no row repeats within zlib's
/// 32 KiB window (a plain repeat 16 KiB back would compress like no photograph).
fn mirrored(tile: &[u8], t: u32, n: u32) -> Vec<u8> {
    let (t, n) = (t as usize, n as usize);
    let mut out = vec![0u8; n * n * 4];
    for (y, row) in out.chunks_exact_mut(n * 4).enumerate() {
        let (ty, flip_y) = (y % t, (y / t) % 2 == 1);
        let src = &tile[(if flip_y { t - 1 - ty } else { ty }) * t * 4..][..t * 4];
        for (k, dst) in row.chunks_exact_mut(t * 4).enumerate() {
            if k % 2 == 0 {
                dst.copy_from_slice(src);
            } else {
                for (d, s) in dst.chunks_exact_mut(4).zip(src.chunks_exact(4).rev()) {
                    d.copy_from_slice(s);
                }
            }
        }
    }
    out
}

/// `codes` as an RGBA 8-bit PNG at `path` (zlib's default level, as photographs are stored).
fn write_png(path: &Path, n: u32, codes: &[u8]) -> std::io::Result<()> {
    let file = std::io::BufWriter::new(std::fs::File::create(path)?);
    let mut enc = png::Encoder::new(file, n, n);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut w = enc.write_header().map_err(std::io::Error::other)?;
    // IDAT chunks of 64 KiB, as libpng and Pillow write them (one chunk of the whole
    // stream is legal, but a decoder may hold all of it)
    let mut stream = w.stream_writer_with_size(1 << 16).map_err(std::io::Error::other)?;
    std::io::Write::write_all(&mut stream, codes)?;
    stream.finish().map_err(std::io::Error::other)
}

/// A finished child: wall seconds, CPU seconds (user + system), peak
/// resident bytes, and the memory the job stated it needs before starting.
struct Run {
    wall: f64,
    cpu: f64,
    peak: u64,
    estimate: u64,
}

/// Run `cmd` (a texforge command) to its end: the wall time, the CPU time
/// from `wait4` (where the system has it), and the peak memory the process
/// reports itself (`TEXFORGE_REPORT_PEAK_MEMORY`: on Linux a parent's
/// rusage of its child also counts the parent's resident set at the spawn).
fn run(cmd: &mut Command) -> Run {
    cmd.env("TEXFORGE_REPORT_PEAK_MEMORY", "1").stderr(std::process::Stdio::piped());
    let t = Instant::now();
    let mut child = cmd.spawn().expect("start texforge");
    let mut stderr = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().expect("piped stderr"), &mut stderr).expect("stderr");
    let (ok, cpu) = reap(&mut child);
    let wall = t.elapsed().as_secs_f64();
    assert!(ok, "texforge failed: {cmd:?}: {stderr}");
    let peak = stderr
        .lines()
        .find_map(|l| l.strip_prefix("texforge: peak resident memory ")?.strip_suffix(" bytes")?.parse().ok())
        .unwrap_or(0);
    let estimate = stderr
        .lines()
        .find_map(|l| l.strip_prefix("texforge: estimated memory ")?.strip_suffix(" bytes")?.parse().ok())
        .unwrap_or(0);
    Run { wall, cpu, peak, estimate }
}

/// Wait for `child`: whether it succeeded, and its CPU seconds (user + system).
#[cfg(unix)]
fn reap(child: &mut std::process::Child) -> (bool, f64) {
    let mut status = 0;
    // SAFETY: rusage is plain data (all zeros is valid).
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    let pid = libc::pid_t::try_from(child.id()).expect("a pid");
    // SAFETY: `status` and `ru` outlive the call; the child is ours and not yet reaped.
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut ru) };
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    (r == pid && libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0, secs(ru.ru_utime) + secs(ru.ru_stime))
}

#[cfg(not(unix))]
fn reap(child: &mut std::process::Child) -> (bool, f64) {
    (child.wait().is_ok_and(|s| s.success()), f64::NAN)
}

/// A row of the end-to-end tables: the job, its input, threads, the run's
/// figures against the decode-only seconds, and the target's cell.
fn row(job: &str, input: &str, threads: usize, r: &Run, decode: f64, target: String) -> Vec<String> {
    vec![
        job.into(),
        input.into(),
        threads.to_string(),
        sig(r.wall, 3),
        sig(r.cpu, 3),
        sig(r.peak as f64 / 1048576.0, 3),
        // the estimate is meant as an upper bound of the images' memory: say so where a run went
        // past it by more than the program itself takes (about 10 MiB: code, stacks, allocator)
        if r.estimate + (16 << 20) >= r.peak {
            sig(r.estimate as f64 / 1048576.0, 3)
        } else {
            format!("{} (below the peak)", sig(r.estimate as f64 / 1048576.0, 3))
        },
        sig(decode, 3),
        sig(r.wall / decode, 3),
        target,
    ]
}

/// The columns of both whole-command tables.
const COLUMNS: &[&str] = &[
    "job",
    "input",
    "threads",
    "wall s",
    "CPU s",
    "peak MiB",
    "estimate MiB",
    "decode-only s",
    "wall / decode",
    "target",
];

/// The `e2e` section.
#[must_use]
pub fn run_section(cfg: &BenchConfig) -> Vec<Table> {
    let exe = std::env::current_exe().ok().filter(|p| p.file_stem().is_some_and(|s| s == "texforge"));
    let sizes: &[u32] = if cfg.quick { &[512] } else { &[4096, 16384] };
    let mut table = Table::new("Whole commands (8-bit RGBA PNG in)", "", COLUMNS);
    let Some(exe) = exe else {
        table.note = "Not measured: these jobs run the texforge binary, and this is another program.".into();
        return vec![table];
    };
    let dir = tempfile::tempdir().expect("a temporary folder");
    let reps = if cfg.quick { 1 } else { 3 };
    let mut made = vec![];
    for &n in sizes {
        let input = dir.path().join(format!("photo{n}.png"));
        let t = Instant::now();
        let base = n.min(4096);
        let codes = if n == base { photo(n) } else { mirrored(&photo(base), base, n) };
        write_png(&input, n, &codes).expect("write the input");
        drop(codes);
        let png_bytes = std::fs::metadata(&input).map(|m| m.len()).unwrap_or(0);
        made.push(format!(
            "{n}² {:.1} MB ({:.2} bytes a pixel, made in {:.0} s)",
            png_bytes as f64 / 1e6,
            png_bytes as f64 / f64::from(n) / f64::from(n),
            t.elapsed().as_secs_f64()
        ));
        let output = dir.path().join("out.ktx2");
        // 16k: one run each (a run takes seconds and its figures are stable)
        let reps = if n > 4096 { 1 } else { reps };
        let jobs = [
            ("mip, box chain -> KTX2", "mip", "box"),
            ("mip, Kaiser chain -> KTX2", "mip", "kaiser"),
            ("convert -> KTX2", "convert", "-"),
        ];
        let runs: Vec<(&str, &str, &str, usize)> = jobs
            .iter()
            .flat_map(|&(job, command, filter)| [1, cfg.threads].map(|t| (job, command, filter, t)))
            .collect();
        // rounds over every job and the decode: the host's slow spells last seconds, and a job
        // timed three times inside one would read slow
        let mut decode = f64::INFINITY;
        let mut bests: Vec<Option<Run>> = runs.iter().map(|_| None).collect();
        for _ in 0..reps {
            let (d, _) = time_best(1, || {
                texforge::io::read_keeping_srgb8(&input, &texforge::io::ReadOptions::default()).expect("decode")
            });
            decode = decode.min(d);
            for (&(_, command, filter, threads), best) in runs.iter().zip(&mut bests) {
                let mut cmd = Command::new(&exe);
                cmd.args(["--threads", &threads.to_string(), "-q", command]).arg(&input).arg("-o").arg(&output);
                if command == "mip" {
                    cmd.args(["--filter", filter]);
                }
                let r = run(&mut cmd);
                if best.as_ref().is_none_or(|b| r.wall < b.wall) {
                    *best = Some(r);
                }
            }
        }
        for (&(job, _, filter, threads), r) in runs.iter().zip(bests) {
            let r = r.expect("at least one round");
            let ratio = r.wall / decode;
            let target = match (filter, n) {
                _ if threads != cfg.threads => "-".to_string(),
                ("box", 4096) => format!(
                    "< 0.7 s and < 1.3x decode: {}",
                    if r.wall < 0.7 && ratio < 1.3 { "met" } else { "not met" }
                ),
                ("box", 16384) => format!(
                    "< 12 s, < 2 GB: {}",
                    if r.wall < 12.0 && r.peak < 2_000_000_000 { "met" } else { "not met" }
                ),
                _ => format!("< 1.3x decode: {}", if ratio < 1.3 { "met" } else { "not met" }),
            };
            table.row(row(job, &format!("{n}²"), threads, &r, decode, target));
        }
    }
    table.note = format!(
        "`texforge --threads T -q mip IN -o OUT.ktx2 --filter F` (and `convert IN -o OUT.ktx2`) as a child process of this binary: wall time, CPU time (user + system, from wait4) and peak resident memory of the process (its own VmHWM, which it reports with TEXFORGE_REPORT_PEAK_MEMORY set) beside the memory the job stated its images need, from the input's header before it started (the estimate --max-bytes is checked against: README, Memory; the peak also counts the program itself, about 10 MiB, and a cell says so where the peak passes the estimate by more than 16 MiB), best of {reps} by wall time, in {reps} rounds over the jobs, each round every job once and the decode-only once (one run at 16384²). The input is made here: a photograph-like RGBA image (value noise at five scales and per-pixel grain, alpha smooth; 16384² is the 4096² image mirrored across and down), written as an sRGB PNG at zlib's default level: {}. Decode-only: `io::read_keeping_srgb8` of the same file in this process (the 8-bit path's decode, codes out), best of the rounds, on one thread (PNG inflation is serial). Every job takes the 8-bit path (an 8-bit sRGB PNG into R8G8B8A8_SRGB, codes in and out).",
        made.join("; ")
    );
    let other = other_inputs(cfg, &exe, reps);
    // the decoders on the first table's photograph, a height map as the second's, and a synthetic image
    let n = sizes[0];
    let photo = dir.path().join(format!("photo{n}.png"));
    let height = dir.path().join("height.png");
    write_height_png(&height, n).expect("write the height map");
    let synthetic = dir.path().join("synthetic.png");
    write_png(&synthetic, n, &crate::png_decoders::synthetic(n)).expect("write the synthetic image");
    let (photo_label, height_label, synthetic_label) =
        (format!("photograph RGBA8 {n}²"), format!("height map L16 {n}²"), format!("synthetic RGBA8 {n}²"));
    let decoders = crate::png_decoders::table(
        cfg,
        &[
            (&photo_label, &photo, 4, false),
            (&height_label, &height, 1, true),
            (&synthetic_label, &synthetic, 4, false),
        ],
    );
    vec![table, other, decoders]
}

/// One command of [`other_inputs`]: its row's name, input file and label,
/// which decode-only time is its floor (0 the height map, 1 the panorama),
/// the arguments before `-o`, the output's extension, and a target in
/// seconds (else 1.3x the decode, except for PNG output).
struct Job<'a> {
    name: &'a str,
    input: &'a Path,
    label: &'a str,
    decode: usize,
    args: Vec<&'a str>,
    ext: &'a str,
    seconds: Option<f64>,
}

/// The second table: a 16-bit height map through `normal`, an HDR panorama
/// through `env` and `mip` (the f32 paths).
fn other_inputs(cfg: &BenchConfig, exe: &Path, reps: usize) -> Table {
    let mut table = Table::new("Whole commands (16-bit height map, HDR panorama)", "", COLUMNS);
    let dir = tempfile::tempdir().expect("a temporary folder");
    let n = if cfg.quick { 512 } else { 4096 };
    let height = dir.path().join(format!("height{n}.png"));
    write_height_png(&height, n).expect("write the height map");
    let pano = dir.path().join(format!("panorama{}x{}.exr", n, n / 2));
    write_panorama_exr(&pano, n / 2).expect("write the panorama");
    let sizes = [&height, &pano].map(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0) as f64 / 1e6);
    let face = (n / 4).to_string();
    let (height_label, pano_label) = (format!("{n}² L16"), format!("{}x{} RGB half", n, n / 2));
    let job = |name, input, label, decode, args, ext, seconds| Job { name, input, label, decode, args, ext, seconds };
    let jobs = [
        job("normal -> KTX2 (rgba8)", &*height, &*height_label, 0, vec!["normal"], "ktx2", None),
        job("normal -> PNG (rgb8)", &*height, &*height_label, 0, vec!["normal"], "png", None),
        job(
            "normal -> PNG (rgb8), --png-compression fast",
            &*height,
            &*height_label,
            0,
            vec!["normal", "--png-compression", "fast"],
            "png",
            None,
        ),
        job(
            "env latlong -> cube (area) -> KTX2",
            &*pano,
            &*pano_label,
            1,
            vec!["env", "--to", "cube", "--size", &face],
            "ktx2",
            Some(1.5),
        ),
        job("mip, Kaiser chain -> KTX2 (rgba16f)", &*pano, &*pano_label, 1, vec!["mip"], "ktx2", None),
    ];
    let runs: Vec<(usize, usize)> = (0..jobs.len()).flat_map(|k| [1, cfg.threads].map(|t| (k, t))).collect();
    // rounds over every job and both decodes, as the first table
    let mut decodes = [f64::INFINITY; 2];
    let mut bests: Vec<Option<Run>> = runs.iter().map(|_| None).collect();
    for _ in 0..reps {
        for (d, p) in decodes.iter_mut().zip([&height, &pano]) {
            let (s, _) = time_best(1, || texforge::io::read(p, &texforge::io::ReadOptions::default()).expect("decode"));
            *d = d.min(s);
        }
        for (&(k, threads), best) in runs.iter().zip(&mut bests) {
            let Job { input, args, ext, .. } = &jobs[k];
            let output = dir.path().join(format!("out.{ext}"));
            let mut cmd = Command::new(exe);
            cmd.args(["--threads", &threads.to_string(), "-q"])
                .arg(args[0])
                .arg(input)
                .args(&args[1..])
                .arg("-o")
                .arg(&output);
            let r = run(&mut cmd);
            if best.as_ref().is_none_or(|b| r.wall < b.wall) {
                *best = Some(r);
            }
        }
    }
    for (&(k, threads), r) in runs.iter().zip(bests) {
        let Job { name, label, decode, args, ext, seconds, .. } = &jobs[k];
        let (r, decode) = (r.expect("at least one round"), decodes[*decode]);
        let ratio = r.wall / decode;
        let target = match seconds {
            _ if threads != cfg.threads => "-".to_string(),
            Some(limit) if !cfg.quick => format!("< {limit} s: {}", if r.wall < *limit { "met" } else { "not met" }),
            Some(_) => "-".to_string(),
            None if *ext == "png" && !args.contains(&"fast") => "- (zlib's default level, serial)".to_string(),
            None => format!("< 1.3x decode: {}", if ratio < 1.3 { "met" } else { "not met" }),
        };
        table.row(row(name, label, threads, &r, decode, target));
    }
    table.note = format!(
        "As the table above: `texforge --threads T -q normal IN -o OUT` (default Sobel, wrap, rgba8 for KTX2, rgb8 for PNG), `env IN --to cube --size {face} -o OUT.ktx2` (area sampling, rgba16f) and `mip IN -o OUT.ktx2` (Kaiser, rgba16f), best of {reps} by wall time in {reps} rounds over the jobs (each round every job and both decode-only times once). The inputs are made here: a {n}² 16-bit gray PNG height map (five octaves of value noise over the full range plus grain of +-40 codes; {:.1} MB) and a {}x{} lat-long panorama as a half-float EXR (ZIP; a sky of noise over three decades and a 0.5-degree sun 20000 times brighter, its rim partly covering texels; {:.1} MB). Decode-only: `io::read` of the same file in this process (f32 out, the precision these jobs work in), best of the rounds. The PNG output rows are the same job as the KTX2 one with the output's compression added: at the default `--png-compression balanced` (zlib's default level, serial; not held to the decode) and at `fast` (the same pixels in a file 10-20% larger).",
        sizes[0],
        n,
        n / 2,
        sizes[1]
    );
    table
}
