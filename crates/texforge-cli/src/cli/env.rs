//! `texforge env IN... -o OUT --to LAYOUT [--from LAYOUT] [--size N] [--mips]
//! [--irradiance FILE] [--force]`: environment maps between layouts.

use std::path::{Path, PathBuf};

use clap::Args;

use super::{CliError, FACE_TOKEN, FaceNames, InputArgs, OutputArg, Outputs, fill, has_token, usage};
use texforge::env::{self, ConvertOptions, CubeMap, EnvMap, Face, Layout, Net, Projection, Sampling};
use texforge::error::{Error, ResultExt};
use texforge::io::{self, FileFormat, Loaded};

fn parse_layout(s: &str) -> Result<Layout, String> {
    Layout::parse(s).ok_or_else(|| {
        let names: Vec<_> = Layout::ALL.iter().map(|l| l.name()).collect();
        format!("unknown layout '{s}' (known: {})", names.join(", "))
    })
}

#[derive(Debug, Args)]
pub struct EnvArgs {
    /// The map: one file (a KTX2 cube map, a cross, a strip, a lat-long,
    /// Blinn-Newell or sphere map), six face files in the order +X -X +Y -Y
    /// +Z -Z, or one path with `{face}` standing for px nx py ny pz nz, posx
    /// negx ... or right left top bottom front back (+X -X +Y -Y +Z -Z).
    #[arg(required = true, value_name = "IN")]
    pub inputs: Vec<PathBuf>,
    #[command(flatten)]
    pub out: OutputArg,
    /// Output layout: cube (KTX2 cube map), faces (-o with `{face}`; add `{level}` with --mips for one file per level), hcross,
    /// vcross, hstrip, vstrip, latlong, blinn-newell, sphere.
    #[arg(long, value_name = "LAYOUT", value_parser = parse_layout)]
    pub to: Layout,
    /// Input layout, when its shape does not tell (Blinn-Newell is 2:1 like lat-long).
    #[arg(long, value_name = "LAYOUT", value_parser = parse_layout)]
    pub from: Option<Layout>,
    /// Face size (cube layouts), height (latlong, blinn-newell) or diameter
    /// (sphere). Default: the input's texel density (a lat-long of height 2n
    /// <-> faces of n).
    #[arg(long, value_name = "N")]
    pub size: Option<u32>,
    /// Write the full mip chain: solid-angle weighted, seamless across cube edges.
    #[arg(long)]
    pub mips: bool,
    /// Also write the 9 SH radiance and irradiance coefficients of the input map as JSON.
    #[arg(long, value_name = "FILE")]
    pub irradiance: Option<PathBuf>,
    /// Accept a lat-long / Blinn-Newell map that is not 2:1, or a sphere map that is not square.
    #[arg(long)]
    pub force: bool,
    /// area (default): integrate the source exactly over each output
    /// texel's footprint polygon, the source taken as one limited linear
    /// function per texel, or two levels split by a line at sharp edges of
    /// high contrast such as a sun's rim (no aliasing, no ringing, no blur
    /// of its own, energy kept, seamless); footprint: stratified bilinear
    /// lookups over the footprint (faster, blurs by a source texel); linear:
    /// the limited linear function over axis-aligned boxes (energy kept
    /// closely); point: one bilinear lookup per texel (aliases when
    /// minifying). See BENCHMARKS.md for their speed and error.
    #[arg(long, value_enum, default_value_t = SamplingArg::Area)]
    pub sampling: SamplingArg,
    /// Output encoding, as for `convert` (PNG 8 | 16, EXR half | float, KTX2 and
    /// DDS rgba16f, rgba32f, rgb9e5, bc6h, auto, ...).
    #[arg(long, value_name = "F")]
    pub format: Option<String>,
    /// The names `{face}` becomes in -o (--to faces), +X -X +Y -Y +Z -Z. On
    /// input every scheme is tried.
    #[arg(long, value_enum, default_value_t = FaceNames::Px)]
    pub face_names: FaceNames,
    #[command(flatten)]
    pub input_args: InputArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SamplingArg {
    Area,
    Footprint,
    Linear,
    Point,
}

const LEVEL: &str = "{level}";

/// Output texture dimensions of layout `to` at `size`: (width, height, images per level).
fn output_shape(to: Layout, size: u32) -> (u64, u64, u64) {
    let n = size as u64;
    match to {
        Layout::Cube | Layout::Faces => (n, n, 6),
        Layout::Net(Net::HCross) => (4 * n, 3 * n, 1),
        Layout::Net(Net::VCross) => (3 * n, 4 * n, 1),
        Layout::Net(Net::HStrip) => (6 * n, n, 1),
        Layout::Net(Net::VStrip) => (n, 6 * n, 1),
        Layout::Panorama(Projection::Sphere) => (n, n, 1),
        Layout::Panorama(_) => (2 * n, n, 1),
    }
}

/// The output's size against the input limits (--max-side, --max-pixels,
/// --max-bytes as f32 texels, every level), before anything is allocated.
fn check_output_size(args: &EnvArgs, size: u32, channels: usize, default: bool) -> Result<u64, CliError> {
    let limits = args.input_args.read_options().limits;
    let (w, h, count) = output_shape(args.to, size);
    let what =
        if default { format!("the default size {size} (the input's density)") } else { format!("--size {size}") };
    let out = &args.out.output;
    let fix = "pass a smaller --size";
    if w.max(h) > limits.max_side as u64 {
        return Err(usage(
            out,
            format!("{what} makes {w}x{h} images, over {} texels per side (--max-side): {fix}", limits.max_side),
        ));
    }
    if w * h > limits.max_pixels {
        return Err(usage(
            out,
            format!("{what} makes {w}x{h} = {} texels, over {} (--max-pixels): {fix}", w * h, limits.max_pixels),
        ));
    }
    let levels = if args.mips { texforge::image::full_chain_len(w as u32, h as u32) } else { 1 };
    let texels: u64 = (0..levels)
        .map(|l| texforge::image::level_size(w as u32, l) as u64 * texforge::image::level_size(h as u32, l) as u64)
        .sum();
    let bytes = texels * count * channels as u64 * 4;
    if bytes > limits.max_bytes {
        return Err(usage(
            out,
            format!(
                "{what} makes {} of output ({count} x {w}x{h}, {channels} f32 channel(s){}), over {} (--max-bytes): {fix}",
                io::human_bytes(bytes),
                if args.mips { ", all levels" } else { "" },
                io::human_bytes(limits.max_bytes)
            ),
        ));
    }
    Ok(bytes)
}

/// A mip chain of more than one level does not fit a PNG: refused before
/// any work (once the size is known) with the two ways out.
fn check_png_chain(args: &EnvArgs, size: u32) -> Result<(), CliError> {
    let out = &args.out.output;
    let (w, h) = match args.to {
        Layout::Panorama(_) => (output_shape(args.to, size).0, size as u64),
        _ => (size as u64, size as u64),
    };
    let levels = texforge::image::full_chain_len(w as u32, h as u32);
    if args.mips && levels > 1 && !has_token(out, LEVEL) && FileFormat::from_path(out).ok() == Some(FileFormat::Png) {
        return Err(usage(
            out,
            format!(
                "a PNG holds one image, the chain has {levels} levels: write it to .ktx2 or .exr, or put {LEVEL} in -o (one PNG per level)"
            ),
        ));
    }
    Ok(())
}

pub fn run(args: EnvArgs) -> Result<(), CliError> {
    let out = &args.out.output;
    // every refusal the command line shows comes before the read
    let (face_pattern, level_pattern) = (has_token(out, FACE_TOKEN), has_token(out, LEVEL));
    if args.to == Layout::Faces && !face_pattern {
        return Err(usage(
            out,
            format!(
                "--to faces writes six files: put {FACE_TOKEN} in -o (it becomes px nx py ny pz nz, see --face-names)"
            ),
        ));
    }
    if args.to != Layout::Faces && face_pattern {
        return Err(usage(out, format!("{FACE_TOKEN} in -o is for --to faces")));
    }
    if level_pattern && !args.mips {
        return Err(usage(out, format!("{LEVEL} in -o writes one file per mip level: add --mips")));
    }
    let out_format = super::output_format(out)?;
    if args.to == Layout::Cube && !matches!(out_format, FileFormat::Ktx2 | FileFormat::Dds) {
        return Err(usage(
            out,
            "--to cube writes a KTX2 or DDS cube map (.ktx2, .dds); for one image use hcross, vcross, hstrip or vstrip",
        ));
    }
    if args.mips && !args.to.has_mips() {
        return Err(usage(out, "--mips of a sphere map: write --to cube or --to latlong with --mips"));
    }
    let sampling = match args.sampling {
        SamplingArg::Area => Sampling::default(),
        SamplingArg::Footprint => Sampling::Footprint { scale: 1.0, max: 32 },
        SamplingArg::Linear => Sampling::Linear { scale: 1.0, max: 32 },
        SamplingArg::Point => Sampling::Point,
    };
    let convert = ConvertOptions { to: args.to, size: args.size, sampling };
    convert.check()?;
    let choice = super::format_arg(args.format.as_deref(), out_format, out)?;
    if let Some(n) = args.size {
        // the channel count is not known yet: one channel is the least the output holds
        check_output_size(&args, n, 1, false)?;
        check_png_chain(&args, n)?;
    }
    if out.parent().is_some_and(|p| !p.to_string_lossy().contains('{')) {
        super::check_output(out)?;
    }
    if let Some(p) = &args.irradiance {
        super::check_output(p)?;
    }

    let opts = args.input_args.read_options();
    let (map, source, input_side) = read_map(&args, &opts)?;

    let size = convert.size_for(&map);
    let output_bytes = check_output_size(&args, size, map.channels(), args.size.is_none())?;
    super::memory::check_env(&args.inputs[0], input_side, output_bytes, &opts)?;
    check_png_chain(&args, size)?;
    let converted = map.convert(args.to, size, sampling);
    let levels = if args.mips { converted.mips().at(out)? } else { vec![converted] };
    let irradiance = args.irradiance.as_ref().map(|_| env::irradiance_json(&map));
    if super::figures_wanted() {
        // the energy error: the mean radiance (SH band 0) of the output against the input's, per channel
        let (a, b) = (env::sh9_radiance(&map), env::sh9_radiance(&levels[0]));
        let error = a.iter().zip(&b).map(|(a, b)| if a[0] == 0.0 { 0.0 } else { (b[0] - a[0]) / a[0] });
        super::figure("energy_error", error.map(|e: f64| serde_json::json!(e)).collect::<Vec<_>>());
        super::figure("levels", levels.len());
    }

    // one texture per face (--to faces) and per level ({level}), each with its path
    let mut jobs: Vec<(PathBuf, texforge::image::Texture)> = vec![];
    if args.to == Layout::Faces {
        let per_level: Vec<(Option<usize>, &[EnvMap])> = if level_pattern {
            (0..levels.len()).map(|l| (Some(l), std::slice::from_ref(&levels[l]))).collect()
        } else {
            vec![(None, levels.as_slice())]
        };
        for (l, chain) in per_level {
            let path = l.map_or_else(|| out.clone(), |l| fill(out, LEVEL, &l.to_string()));
            for f in Face::ALL {
                jobs.push((fill(&path, FACE_TOKEN, args.face_names.names()[f.index()]), env::face_texture(chain, f)));
            }
        }
    } else if level_pattern {
        for (l, level) in levels.into_iter().enumerate() {
            jobs.push((fill(out, LEVEL, &l.to_string()), env::to_texture(vec![level], args.to)));
        }
    } else {
        jobs.push((out.clone(), env::to_texture(levels, args.to)));
    }
    for (p, _) in &jobs {
        super::check_output(p)?;
    }
    let encoding = choice.resolve(out_format, jobs[0].1.base(), &source);
    let mut outputs = Outputs::begin();
    for (path, tex) in &jobs {
        outputs.write(path, tex, encoding)?;
    }
    if let (Some(path), Some(json)) = (&args.irradiance, irradiance) {
        let text = serde_json::to_string_pretty(&json).expect("json") + "\n";
        io::write_file(path, text.as_bytes())?;
        outputs.wrote(format!("wrote {} (JSON, 9 SH coefficients x {} channel(s))", path.display(), map.channels()));
    }
    outputs.finish()
}

/// The six files a `{face}` input pattern names, under whichever naming
/// scheme has all six on disk.
fn face_files(pattern: &Path) -> Result<Vec<PathBuf>, CliError> {
    let schemes: Vec<(FaceNames, Vec<PathBuf>, usize)> = FaceNames::ALL
        .iter()
        .map(|&names| {
            let paths: Vec<PathBuf> = names.names().iter().map(|n| fill(pattern, FACE_TOKEN, n)).collect();
            let present = paths.iter().filter(|p| p.is_file()).count();
            (names, paths, present)
        })
        .collect();
    let list = |n: FaceNames| n.names().join(" ");
    let complete: Vec<&(FaceNames, Vec<PathBuf>, usize)> = schemes.iter().filter(|s| s.2 == 6).collect();
    match complete.as_slice() {
        [(names, paths, _)] => {
            super::note(format!("{}: {FACE_TOKEN} read as {} (+X -X +Y -Y +Z -Z)", pattern.display(), list(*names)));
            Ok(paths.clone())
        }
        [] => {
            let best = schemes.iter().max_by_key(|s| s.2).expect("three schemes");
            if best.2 == 0 {
                let all: Vec<String> = FaceNames::ALL.iter().map(|&n| list(n)).collect();
                return Err(Error::invalid(format!(
                    "no face file found: {FACE_TOKEN} was tried as {}",
                    all.join("; as ")
                ))
                .at(pattern)
                .into());
            }
            let missing: Vec<String> =
                best.1.iter().filter(|p| !p.is_file()).map(|p| p.display().to_string()).collect();
            Err(Error::invalid(format!("{FACE_TOKEN} as {}: missing {}", list(best.0), missing.join(", ")))
                .at(pattern)
                .into())
        }
        several => {
            let names: Vec<String> = several.iter().map(|s| list(s.0)).collect();
            Err(Error::invalid(format!(
                "{FACE_TOKEN} names two complete sets of faces ({}): keep one",
                names.join("; and ")
            ))
            .at(pattern)
            .into())
        }
    }
}

/// Read the input file(s) into a map, and how the samples were stored (of
/// six faces: the widest, which the default output encoding must hold).
fn read_map(args: &EnvArgs, opts: &io::ReadOptions) -> Result<(EnvMap, io::SourceInfo, u64), CliError> {
    let inputs: Vec<PathBuf> = match args.inputs.as_slice() {
        [one] if has_token(one, FACE_TOKEN) => face_files(one)?,
        v => v.to_vec(),
    };
    if let Some(from) = args.from
        && ((from == Layout::Faces) != (inputs.len() == 6))
    {
        return Err(Error::invalid(format!(
            "--from {} takes {}, got {} file(s)",
            from.name(),
            if from == Layout::Faces { "six face files (or one path with {face})" } else { "one file" },
            inputs.len()
        ))
        .at(&inputs[0])
        .into());
    }
    let paths: Vec<&std::path::Path> = inputs.iter().map(PathBuf::as_path).collect();
    let input_side = super::memory::check_all(&paths, super::memory::Job::Env, opts)?;
    match inputs.len() {
        6 => {
            let mut faces = Vec::with_capacity(6);
            let mut widest: Option<io::SourceInfo> = None;
            for (p, f) in inputs.iter().zip(Face::ALL) {
                let loaded = io::read(p, opts)?;
                if loaded.texture.is_cube() {
                    return Err(Error::invalid(format!("face {} is a whole cube map, not one face", f.label()))
                        .at(p)
                        .into());
                }
                let wider = |w: &io::SourceInfo| {
                    (loaded.source.float, loaded.source.bits_per_channel) > (w.float, w.bits_per_channel)
                };
                if widest.as_ref().is_none_or(wider) {
                    widest = Some(loaded.source.clone());
                }
                faces.push(loaded.texture.base().clone());
            }
            if let Some((i, e)) = CubeMap::faulty_face(&faces) {
                return Err(e.at(&inputs[i]).into());
            }
            Ok((EnvMap::Cube(CubeMap::new(faces)?), widest.expect("six faces"), input_side))
        }
        1 => {
            let path = &inputs[0];
            let Loaded { texture, source } = io::read(path, opts)?;
            let (w, h) = (texture.base().width(), texture.base().height());
            if args.from.is_none()
                && !texture.is_cube()
                && Layout::detect(w, h) == Some(Layout::Panorama(Projection::Sphere))
            {
                super::note(format!(
                    "warning: {}: a square {w}x{h} image is read as a mirror-ball (sphere) map; if it is one cube face, give all six (or a path with {FACE_TOKEN}); --from sphere says it is one",
                    path.display()
                ));
            }
            // the library's refusals, with the flags that answer them
            if !texture.is_cube() {
                match args.from {
                    None if Layout::detect(w, h).is_none() => {
                        return Err(Error::invalid(format!(
                            "cannot tell the layout of a {w}x{h} image ({}): name it with --from",
                            Layout::SHAPES
                        ))
                        .at(path)
                        .into());
                    }
                    Some(from @ Layout::Panorama(p)) if !args.force && !from.fits(w, h) => {
                        let want = if p == Projection::Sphere { "square" } else { "2:1 (twice as wide as tall)" };
                        return Err(Error::invalid(format!(
                            "{w}x{h} is not {want}, as a {} map must be (--force uses it as it is)",
                            from.name()
                        ))
                        .at(path)
                        .into());
                    }
                    _ => {}
                }
            }
            Ok((EnvMap::from_texture_owned(texture, args.from, args.force).at(path)?, source, input_side))
        }
        n => Err(Error::invalid(format!(
            "got {n} input files: give one map, or six faces in the order +X -X +Y -Y +Z -Z (or a path with {{face}})"
        ))
        .at(&inputs[0])
        .into()),
    }
}
