//! `texforge convert IN -o OUT [--format F]`.

use std::path::PathBuf;

use clap::Args;

use super::{CliError, InputArgs, OutputArg};
use crate::io::{self, Encoding, FileFormat};

#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// The texture to read (.png .jpg .tga .hdr .exr .ktx2).
    pub input: PathBuf,
    #[command(flatten)]
    pub out: OutputArg,
    /// Output encoding. PNG: 8 | 16. OpenEXR: half | float. KTX2: r8, rg8, rgb8,
    /// rgba8, r8-srgb, rgb8-srgb, rgba8-srgb, r16, rg16, rgba16, r16f, rg16f,
    /// rgba16f, r32f, rg32f, rgba32f, rgb9e5 (or a VK_FORMAT name). Default:
    /// PNG 8-bit (16 from float input), EXR half, KTX2 RGBA8 sRGB for sRGB
    /// colour, RGBA8 for linear, RGBA16F for float input.
    #[arg(long, value_name = "F")]
    pub format: Option<String>,
    #[command(flatten)]
    pub input_args: InputArgs,
}

pub fn run(args: ConvertArgs) -> Result<(), CliError> {
    let out = &args.out.output;
    let out_format = FileFormat::from_path(out)?;
    if !matches!(out_format, FileFormat::Png | FileFormat::Exr | FileFormat::Ktx2) {
        return Err(CliError::Usage(format!(
            "{}: texforge writes .png, .exr and .ktx2, not {}",
            out.display(),
            out_format.name()
        )));
    }
    // the output folder is checked before the (possibly long) read
    io::atomic::check_parent(out)?;
    let loaded = io::read(&args.input, &args.input_args.read_options())?;
    let encoding = match &args.format {
        Some(name) => Encoding::parse(name, out_format).map_err(CliError::Usage)?,
        None => Encoding::default_for(out_format, loaded.texture.base(), &loaded.source).expect("writable format"),
    };
    io::write(out, &loaded.texture, encoding)?;
    Ok(())
}
