//! Command-line definitions (clap derive), one file per subcommand. Nothing
//! here computes anything: arguments become library calls.

mod bench;
mod convert;
mod env;
mod info;
mod lightmap;
mod mip;
mod normal;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

use crate::image::ColorSpace;
use crate::io::{Limits, NonFinite, ReadOptions};

/// texforge: turns source textures into GPU-ready assets (normal maps, mip and
/// rip chains, environment maps, light maps, previews).
#[derive(Debug, Parser)]
#[command(name = "texforge", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// Worker threads (default: all cores). Output is byte-identical for any count.
    #[arg(long, global = true, value_name = "N")]
    pub threads: Option<usize>,

    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Describe a texture file: format, size, levels, faces, layers, value ranges.
    Info(info::InfoArgs),
    /// Re-encode a texture in another format (PNG, OpenEXR, KTX2).
    Convert(convert::ConvertArgs),
    /// Build a gamma-correct mip chain or rip levels (KTX2, OpenEXR, or one PNG/EXR per level).
    Mip(mip::MipArgs),
    /// Height map -> tangent-space normal map (or back, with --to-height).
    Normal(normal::NormalArgs),
    /// Convert environment maps between cube, faces, crosses, strips, lat-long, Blinn-Newell and sphere layouts.
    Env(env::EnvArgs),
    /// Bake light maps (irradiance / pi) for the static meshes of a TOML scene.
    Lightmap(lightmap::LightmapArgs),
    /// Measure speed against accuracy and print (or write) the BENCHMARKS.md tables.
    Bench(bench::BenchArgs),
}

/// Why the binary stops: bad arguments (exit 2) or a failed job (exit 1).
#[derive(Debug)]
pub enum CliError {
    Usage(String),
    Job(crate::Error),
}

impl From<crate::Error> for CliError {
    fn from(e: crate::Error) -> Self {
        CliError::Job(e)
    }
}

impl Cli {
    pub fn run(self) -> Result<(), CliError> {
        if let Some(n) = self.threads {
            if n == 0 {
                return Err(CliError::Usage("--threads must be at least 1".into()));
            }
            // fails only if a pool already exists, which cannot happen this early
            let _ = rayon::ThreadPoolBuilder::new().num_threads(n).build_global();
        }
        match self.command {
            Command::Info(a) => info::run(a),
            Command::Convert(a) => convert::run(a),
            Command::Env(a) => env::run(a),
            Command::Bench(a) => bench::run(a),
            Command::Mip(a) => mip::run(a),
            Command::Normal(a) => normal::run(a),
            Command::Lightmap(a) => lightmap::run(a),
        }
    }
}

/// What to do with NaN / Inf in float inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum NonFiniteArg {
    /// Refuse the file (default), naming the count and the first position.
    Refuse,
    /// NaN -> 0, +-Inf -> the largest finite f32 of that sign.
    Clamp,
    /// NaN and +-Inf -> 0.
    Zero,
}

/// How to interpret the input's colour values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ColorArg {
    /// Follow the file: PNG, JPEG, TGA are sRGB; EXR and HDR linear; KTX2 by its format.
    Auto,
    /// The stored values are sRGB-encoded.
    Srgb,
    /// The stored values are linear (data, normal maps, height fields).
    Linear,
}

impl ColorArg {
    pub fn assume(self) -> Option<ColorSpace> {
        match self {
            ColorArg::Auto => None,
            ColorArg::Srgb => Some(ColorSpace::Srgb),
            ColorArg::Linear => Some(ColorSpace::Linear),
        }
    }
}

/// Options shared by every command that reads a texture.
#[derive(Debug, Clone, Args)]
pub struct InputArgs {
    /// Refuse images wider or taller than this many texels.
    #[arg(long, value_name = "N", default_value_t = Limits::default().max_side)]
    pub max_side: u32,
    /// Refuse images of more texels (width x height) than this.
    #[arg(long, value_name = "N", default_value_t = Limits::default().max_pixels)]
    pub max_pixels: u64,
    /// Refuse files whose decoded size (f32 per channel, all levels) is above this many bytes.
    #[arg(long, value_name = "BYTES", default_value_t = Limits::default().max_bytes)]
    pub max_bytes: u64,
    /// NaN / Inf in float inputs: refuse, or repair by clamping or zeroing.
    #[arg(long, value_enum, default_value_t = NonFiniteArg::Refuse)]
    pub nonfinite: NonFiniteArg,
    /// Colour space of the input values.
    #[arg(long, value_enum, default_value_t = ColorArg::Auto)]
    pub color: ColorArg,
}

impl InputArgs {
    pub fn read_options(&self) -> ReadOptions {
        ReadOptions {
            limits: Limits { max_side: self.max_side, max_pixels: self.max_pixels, max_bytes: self.max_bytes },
            nonfinite: match self.nonfinite {
                NonFiniteArg::Refuse => NonFinite::Refuse,
                NonFiniteArg::Clamp => NonFinite::Clamp,
                NonFiniteArg::Zero => NonFinite::Zero,
            },
            assume: self.color.assume(),
        }
    }
}

/// An output path argument, shared so every command says the same.
#[derive(Debug, Clone, Args)]
pub struct OutputArg {
    /// Output file; its extension picks the format (.png, .exr, .ktx2).
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
}
