//! `texforge env IN... -o OUT --to LAYOUT [--from LAYOUT] [--size N] [--mips]
//! [--irradiance FILE] [--force]`: environment maps between layouts.

use std::path::{Path, PathBuf};

use clap::Args;

use super::{CliError, InputArgs, OutputArg};
use crate::env::{self, CubeMap, EnvMap, Face, Layout, Sampling};
use crate::error::Error;
use crate::io::{self, Encoding, FileFormat, Loaded};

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
    /// +Z -Z, or one path with `{face}` standing for px nx py ny pz nz.
    #[arg(required = true, value_name = "IN")]
    pub inputs: Vec<PathBuf>,
    #[command(flatten)]
    pub out: OutputArg,
    /// Output layout: cube (KTX2 cube map), faces (-o with `{face}`), hcross,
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
    /// Output encoding, as for `convert` (PNG 8 | 16, EXR half | float, KTX2 rgba16f, rgba32f, rgb9e5, ...).
    #[arg(long, value_name = "F")]
    pub format: Option<String>,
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

const FACE_TOKEN: &str = "{face}";

fn with_face(pattern: &Path, face: Face) -> PathBuf {
    PathBuf::from(pattern.to_string_lossy().replace(FACE_TOKEN, face.token()))
}

fn has_face_token(p: &Path) -> bool {
    p.to_string_lossy().contains(FACE_TOKEN)
}

pub fn run(args: EnvArgs) -> Result<(), CliError> {
    let out = &args.out.output;
    // the output file(s), checked before the (possibly long) read
    let outputs: Vec<PathBuf> = if args.to == Layout::Faces {
        if !has_face_token(out) {
            return Err(CliError::Usage(format!(
                "{}: --to faces writes six files: put {FACE_TOKEN} in -o (it becomes px nx py ny pz nz)",
                out.display()
            )));
        }
        Face::ALL.iter().map(|&f| with_face(out, f)).collect()
    } else {
        vec![out.clone()]
    };
    let out_format = FileFormat::from_path(&outputs[0])?;
    if !matches!(out_format, FileFormat::Png | FileFormat::Exr | FileFormat::Ktx2) {
        return Err(CliError::Usage(format!(
            "{}: texforge writes .png, .exr and .ktx2, not {}",
            out.display(),
            out_format.name()
        )));
    }
    if args.to == Layout::Cube && out_format != FileFormat::Ktx2 {
        return Err(CliError::Usage(format!(
            "{}: --to cube writes a KTX2 cube map (.ktx2); for one image use hcross, vcross, hstrip or vstrip",
            out.display()
        )));
    }
    if args.size == Some(0) {
        return Err(CliError::Usage("--size must be at least 1".into()));
    }
    for o in &outputs {
        io::atomic::check_parent(o)?;
    }
    if let Some(p) = &args.irradiance {
        io::atomic::check_parent(p)?;
    }

    let opts = args.input_args.read_options();
    let (map, source) = read_map(&args, &opts)?;

    let size = args.size.unwrap_or_else(|| map.default_size(args.to));
    let sampling = match args.sampling {
        SamplingArg::Area => Sampling::default(),
        SamplingArg::Footprint => Sampling::Footprint { scale: 1.0, max: 32 },
        SamplingArg::Linear => Sampling::Linear { scale: 1.0, max: 32 },
        SamplingArg::Point => Sampling::Point,
    };
    let converted = map.convert(args.to, size, sampling);
    let levels = if args.mips { converted.mips(out)? } else { vec![converted] };
    let irradiance = args.irradiance.as_ref().map(|_| env::sh::irradiance_json(&map));

    let textures: Vec<crate::image::Texture> = if args.to == Layout::Faces {
        Face::ALL.iter().map(|&f| env::face_texture(&levels, f)).collect()
    } else {
        vec![env::to_texture(&levels, args.to)]
    };
    let encoding = match &args.format {
        Some(name) => Encoding::parse(name, out_format).map_err(CliError::Usage)?,
        None => Encoding::default_for(out_format, textures[0].base(), &source).expect("writable format"),
    };
    for (path, tex) in outputs.iter().zip(&textures) {
        io::write(path, tex, encoding)?;
    }
    if let (Some(path), Some(json)) = (&args.irradiance, irradiance) {
        let text = serde_json::to_string_pretty(&json).expect("json") + "\n";
        io::atomic::write_bytes(path, text.as_bytes())?;
    }
    Ok(())
}

/// Read the input file(s) into a map, and how the samples were stored (of
/// six faces: the widest, which the default output encoding must hold).
fn read_map(args: &EnvArgs, opts: &io::ReadOptions) -> Result<(EnvMap, io::SourceInfo), CliError> {
    let inputs: Vec<PathBuf> = match args.inputs.as_slice() {
        [one] if has_face_token(one) => Face::ALL.iter().map(|&f| with_face(one, f)).collect(),
        v => v.to_vec(),
    };
    if let Some(from) = args.from
        && ((from == Layout::Faces) != (inputs.len() == 6))
    {
        return Err(Error::invalid(
            &inputs[0],
            format!(
                "--from {} takes {}, got {} file(s)",
                from.name(),
                if from == Layout::Faces { "six face files (or one path with {face})" } else { "one file" },
                inputs.len()
            ),
        )
        .into());
    }
    match inputs.len() {
        6 => {
            let mut faces = Vec::with_capacity(6);
            let mut widest: Option<io::SourceInfo> = None;
            for (p, f) in inputs.iter().zip(Face::ALL) {
                let loaded = io::read(p, opts)?;
                if loaded.texture.is_cube() {
                    return Err(Error::invalid(p, format!("face {} is a whole cube map, not one face", f.label())).into());
                }
                let wider = |w: &io::SourceInfo| (loaded.source.float, loaded.source.bits_per_channel) > (w.float, w.bits_per_channel);
                if widest.as_ref().is_none_or(wider) {
                    widest = Some(loaded.source.clone());
                }
                faces.push(loaded.texture.base().clone());
            }
            let names: Vec<&Path> = inputs.iter().map(PathBuf::as_path).collect();
            Ok((EnvMap::Cube(CubeMap::new(faces, &names)?), widest.expect("six faces")))
        }
        1 => {
            let path = &inputs[0];
            let Loaded { texture, source } = io::read(path, opts)?;
            Ok((EnvMap::from_texture(&texture, args.from, args.force, path)?, source))
        }
        n => Err(Error::invalid(
            &inputs[0],
            format!("got {n} input files: give one map, or six faces in the order +X -X +Y -Y +Z -Z (or a path with {{face}})"),
        )
        .into()),
    }
}
