//! `texforge mip IN -o OUT [options]`: mip chains (KTX2, OpenEXR MIPMAP, or
//! one file per level) and rip levels (OpenEXR RIPMAP, or one file per level).

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::{CliError, ColorArg, InputArgs, Outputs, usage};
use texforge::error::{Error, ResultExt};
use texforge::filter::{Address, Border, Kernel};
use texforge::image::{ArrivingRows, Levels, Semantic, Texture};
use texforge::io::{self, Encoding, FileFormat};
use texforge::mip::{self, MipOptions, Source, Toksvig};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FilterArg {
    /// Average of each output texel's exact footprint.
    Box,
    /// Bilinear (triangle) kernel, one output texel each side.
    Tent,
    /// Kaiser-windowed sinc (see --kaiser-*).
    Kaiser,
    /// Lanczos, 3 lobes.
    Lanczos3,
    /// Mitchell-Netravali cubic, B = C = 1/3.
    Mitchell,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FromArg {
    /// Every level filtered from level 0.
    Base,
    /// Each level filtered from the level above (default).
    Previous,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AddressArg {
    /// Tile (repeat): tiling textures tile at every level.
    Wrap,
    /// Mirrored repeat (default).
    Mirror,
    /// Clamp to the edge texel.
    Clamp,
    /// A border colour outside the image (--border-color; transparent black by default).
    Border,
}

/// `--border-color`: Vulkan's three border colours by name, or any linear RGBA.
fn parse_border(text: &str) -> Result<Border, String> {
    match text {
        "transparent-black" => Ok(Border::TransparentBlack),
        "opaque-black" => Ok(Border::OpaqueBlack),
        "opaque-white" => Ok(Border::OpaqueWhite),
        _ => {
            let v: Vec<f32> =
                text.split(',').map(|c| c.trim().parse::<f32>()).collect::<Result<_, _>>().map_err(|_| {
                    format!(
                        "'{text}' is neither transparent-black, opaque-black, opaque-white nor R,G,B,A (four numbers)"
                    )
                })?;
            match v[..] {
                [r, g, b, a] if v.iter().all(|c| c.is_finite()) => Ok(Border::Rgba([r, g, b, a])),
                _ => Err(format!("'{text}' is not four finite numbers R,G,B,A")),
            }
        }
    }
}

impl AddressArg {
    fn with(self, border: Border) -> Address {
        match self {
            AddressArg::Wrap => Address::Wrap,
            AddressArg::Mirror => Address::Mirror,
            AddressArg::Clamp => Address::Clamp,
            AddressArg::Border => Address::Border(border),
        }
    }
}

#[derive(Debug, Args)]
pub struct MipArgs {
    /// The image to reduce (.png .jpg .tga .hdr .exr .ktx2; a KTX2's level 0 is used).
    pub input: PathBuf,
    /// Output: .ktx2 (mip chain), .exr (MIPMAP, or RIPMAP with --rip), or a
    /// pattern with {level} (mips) or {x} and {y} (rips) for one .png/.exr per level.
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    /// Filter kernel (default: kaiser; box with --data).
    #[arg(long, value_enum)]
    pub filter: Option<FilterArg>,
    /// Kaiser half-width, in output texels.
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub kaiser_width: Option<f64>,
    /// Kaiser window shape (0 = plain truncated sinc).
    #[arg(long, value_name = "A", allow_negative_numbers = true)]
    pub kaiser_alpha: Option<f64>,
    /// Kaiser sinc stretch (below 1 blurs, above 1 sharpens).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub kaiser_stretch: Option<f64>,
    /// Filter each level from the base or from the previous level.
    #[arg(long, value_enum, default_value_t = FromArg::Previous)]
    pub from: FromArg,
    /// Address mode on both axes.
    #[arg(long, value_enum, default_value_t = AddressArg::Mirror)]
    pub address: AddressArg,
    /// Address mode across (overrides --address).
    #[arg(long, value_enum)]
    pub address_u: Option<AddressArg>,
    /// Address mode down (overrides --address).
    #[arg(long, value_enum)]
    pub address_v: Option<AddressArg>,
    /// What a border axis reads outside the image: transparent-black (default),
    /// opaque-black, opaque-white, or R,G,B,A in linear light with straight alpha.
    #[arg(long, value_name = "COLOUR", value_parser = parse_border, default_value = "transparent-black")]
    pub border_color: Border,
    /// Keep the alpha-test coverage at threshold T (alpha > T) of level 0 at every level.
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub coverage: Option<f32>,
    /// RGB (or RG) are unit normals stored as n * 0.5 + 0.5: filter, renormalize, re-encode.
    #[arg(long)]
    pub normal_map: bool,
    /// With --normal-map: write each level's Toksvig roughness into the 4th channel.
    #[arg(long)]
    pub toksvig: bool,
    /// Level-0 roughness for --toksvig when the normal map has no 4th channel.
    #[arg(long, value_name = "R", default_value_t = 0.0, allow_negative_numbers = true)]
    pub roughness: f32,
    /// The values are data, not colour: box filter by default, alpha not premultiplied.
    #[arg(long)]
    pub data: bool,
    /// Build rip levels (every (w >> i) x (h >> j)) instead of a mip chain.
    #[arg(long)]
    pub rip: bool,
    /// At most N levels (per axis with --rip).
    #[arg(long, value_name = "N")]
    pub levels: Option<u32>,
    /// Stop before levels whose longer side (per axis with --rip) is below S.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub min_size: u32,
    /// Output encoding, as for `convert`: PNG 8 | 16, OpenEXR half | float, KTX2
    /// and DDS a texel format, block formats (bc7, astc4x4, ...) or auto.
    #[arg(long, value_name = "F")]
    pub format: Option<String>,
    #[command(flatten)]
    pub input_args: InputArgs,
}

/// Where the levels go.
enum Target {
    /// One file holding every level.
    File(FileFormat),
    /// One file per level, from a pattern.
    Pattern(FileFormat),
}

fn target(args: &MipArgs) -> Result<Target, CliError> {
    let out = &args.output;
    let s = out.to_string_lossy();
    let (has_level, has_x, has_y) = (s.contains("{level}"), s.contains("{x}"), s.contains("{y}"));
    let format = FileFormat::from_path(out).map_err(CliError::arg)?;
    if has_level || has_x || has_y {
        if args.rip && (!has_x || !has_y || has_level) {
            return Err(usage(out, "a rip pattern needs both {x} and {y} (and no {level})"));
        }
        if !args.rip && (!has_level || has_x || has_y) {
            return Err(usage(out, "a mip pattern needs {level} ({x} and {y} are for --rip)"));
        }
        if !matches!(format, FileFormat::Png | FileFormat::Exr) {
            return Err(usage(out, format!("a per-level pattern writes .png or .exr files, not {}", format.name())));
        }
        return Ok(Target::Pattern(format));
    }
    match format {
        FileFormat::Ktx2 | FileFormat::Dds if args.rip => Err(usage(
            out,
            format!(
                "{} has no rip levels; write --rip to OpenEXR (.exr, RIPMAP) or to a per-level pattern such as out_{{x}}_{{y}}.png or .exr",
                format.name()
            ),
        )),
        FileFormat::Exr if args.levels.is_some() || args.min_size > 1 => Err(usage(
            out,
            "OpenEXR MIPMAP / RIPMAP files hold full chains only: drop --levels / --min-size, or write .ktx2 or a pattern such as out_{level}.exr",
        )),
        FileFormat::Ktx2 | FileFormat::Exr | FileFormat::Dds => Ok(Target::File(format)),
        FileFormat::Png => Err(usage(
            out,
            "PNG holds one image: write .ktx2 or .exr, or a pattern such as out_{level}.png (out_{x}_{y}.png with --rip)",
        )),
        other => {
            Err(usage(out, format!("texforge writes .ktx2, .dds, .exr or per-level .png/.exr, not {}", other.name())))
        }
    }
}

fn kernel(args: &MipArgs) -> Result<Kernel, CliError> {
    let kaiser_params = args.kaiser_width.is_some() || args.kaiser_alpha.is_some() || args.kaiser_stretch.is_some();
    let filter = args.filter.unwrap_or(if args.data { FilterArg::Box } else { FilterArg::Kaiser });
    if kaiser_params && filter != FilterArg::Kaiser {
        return Err(usage(&args.input, "--kaiser-width/--kaiser-alpha/--kaiser-stretch need --filter kaiser"));
    }
    let k = match filter {
        FilterArg::Box => Kernel::Box,
        FilterArg::Tent => Kernel::Tent,
        FilterArg::Lanczos3 => Kernel::Lanczos3,
        FilterArg::Mitchell => Kernel::Mitchell,
        FilterArg::Kaiser => {
            let Kernel::Kaiser { width, alpha, stretch } = texforge::filter::KAISER_DEFAULT else { unreachable!() };
            Kernel::Kaiser {
                width: args.kaiser_width.unwrap_or(width),
                alpha: args.kaiser_alpha.unwrap_or(alpha),
                stretch: args.kaiser_stretch.unwrap_or(stretch),
            }
        }
    };
    Ok(k)
}

pub fn run(args: MipArgs) -> Result<(), CliError> {
    let target = target(&args)?;
    let kernel = kernel(&args)?;
    let input = &args.input;
    if args.normal_map && args.data {
        return Err(CliError::from(Error::parameter_excludes("normal_map", "data")));
    }
    // every option is checked (by the library's own rules) before the input is read
    let opts = MipOptions {
        kernel,
        from: match args.from {
            FromArg::Base => Source::Base,
            FromArg::Previous => Source::Previous,
        },
        address_u: args.address_u.unwrap_or(args.address).with(args.border_color),
        address_v: args.address_v.unwrap_or(args.address).with(args.border_color),
        max_levels: args.levels,
        min_size: args.min_size.max(1),
        coverage: args.coverage,
        normal_map: args.normal_map,
        toksvig: args.toksvig.then_some(Toksvig { base_roughness: args.roughness }),
        ..MipOptions::default()
    };
    opts.check().map_err(|e| CliError::from(e.at(input)))?;
    let out_format = match target {
        Target::File(f) | Target::Pattern(f) => f,
    };
    let choice = super::format_arg(args.format.as_deref(), out_format, &args.output)?;
    let encoding = choice.given();
    if !args.output.to_string_lossy().contains('{') || matches!(target, Target::File(_)) {
        super::check_output(&args.output)?;
    }

    // normal maps are linear data unless the user says otherwise
    let mut read = args.input_args.read_options();
    if args.normal_map && args.input_args.color == ColorArg::Auto {
        read.assume = Some(texforge::image::ColorSpace::Linear);
    }
    let eligible = !args.rip
        && choice != super::FormatChoice::Auto
        && matches!(target, Target::File(FileFormat::Ktx2) | Target::Pattern(FileFormat::Png))
        && !args.normal_map
        && !args.data
        && opts.coverage.is_none()
        && [opts.address_u, opts.address_v].iter().all(|a| a.border().is_none_or(|b| b.is_zero()));
    super::memory::check(input, super::memory::Job::Mip { codes: eligible }, &read)?;
    let loaded = if eligible {
        if let Some(rows) = io::open_keeping_srgb8(input, &read)? {
            match srgb8_chain_arriving(&args, &opts, encoding, rows, &target)? {
                None => return Ok(()),
                Some(codes) => codes.into_loaded(),
            }
        } else {
            match io::read_keeping_srgb8(input, &read)? {
                io::Decoded::Srgb8(codes) => match srgb8_chain(&args, &opts, encoding, codes, &target)? {
                    None => return Ok(()),
                    Some(codes) => codes.into_loaded(),
                },
                io::Decoded::Texture(loaded) => loaded,
            }
        }
    } else {
        io::read(input, &read)?
    };
    let count = loaded.texture.faces * loaded.texture.layers;
    if count != 1 {
        return Err(Error::unsupported(format!(
            "texforge mip takes one 2D image; this file holds {count} faces/layers per level"
        ))
        .at(input)
        .into());
    }
    let source = loaded.source;
    // the image itself, not a copy: the f32 path holds enough full-size buffers
    let mut image = loaded.texture.into_base();
    if args.normal_map {
        image.semantic = Semantic::NormalMap;
    } else if args.data {
        image.semantic = Semantic::Data;
    }
    // every level is computed before the first byte is written
    let levels = if args.rip {
        mip::build_rip_levels(&image, &opts).at(input)?
    } else {
        Levels::Mip(mip::build_mip_chain_owned(image, &opts).at(input)?)
    };
    figure_levels(&levels, opts.coverage);
    let encoding = choice.resolve(out_format, levels.base(), &source);
    let out = &args.output;
    let mut outputs = Outputs::begin();
    match target {
        Target::File(_) => {
            let texture = Texture { faces: 1, layers: 1, is_array: false, levels: levels.map(|i| vec![i]) };
            outputs.write(out, &texture, encoding)?;
        }
        Target::Pattern(_) => {
            let pattern = out.to_string_lossy().into_owned();
            let named: Vec<(PathBuf, &texforge::image::Image)> = match &levels {
                Levels::Rip { x_count, levels, .. } => levels
                    .iter()
                    .enumerate()
                    .map(|(k, img)| {
                        let (i, j) = (k % x_count, k / x_count);
                        (PathBuf::from(pattern.replace("{x}", &i.to_string()).replace("{y}", &j.to_string())), img)
                    })
                    .collect(),
                other => other
                    .as_slice()
                    .iter()
                    .enumerate()
                    .map(|(l, img)| (PathBuf::from(pattern.replace("{level}", &l.to_string())), img))
                    .collect(),
            };
            for (path, _) in &named {
                super::check_output(path)?;
            }
            for (path, img) in named {
                outputs.write(&path, &Texture::single(img.clone()), encoding)?;
            }
        }
    }
    outputs.finish()
}

/// The job's figures (`--figures`): the level count, and with `--coverage`
/// each level's alpha-test coverage and the largest drift from level 0's.
fn figure_levels(levels: &Levels<texforge::image::Image>, coverage: Option<f32>) {
    super::figure("levels", levels.as_slice().len());
    if let (Some(t), true) = (coverage, super::figures_wanted()) {
        let per: Vec<f64> = levels.as_slice().iter().map(|l| mip::alpha_coverage(l, t, 1.0)).collect();
        let drift = per.iter().map(|c| (c - per[0]).abs()).fold(0.0, f64::max);
        super::figure("coverage", per);
        super::figure("coverage_drift", drift);
    }
}

/// The 8-bit path: an 8-bit sRGB input into an 8-bit sRGB KTX2 chain or
/// 8-bit PNGs, codes in and codes out ([`mip::build_mip_levels_srgb8`]: the
/// same bytes as the f32 path, a byte a sample instead of sixteen). The
/// codes back when the output's texel format is not one that the codes map
/// onto exactly.
fn srgb8_chain(
    args: &MipArgs,
    opts: &MipOptions,
    encoding: Option<Encoding>,
    src: io::Srgb8,
    target: &Target,
) -> Result<Option<io::Srgb8>, CliError> {
    let Some(ktx2) = srgb8_output(encoding, src.channels, &src.source, target) else {
        return Ok(Some(src));
    };
    let (size, channels) = ((src.width, src.height), src.channels);
    let chain = mip::build_mip_levels_srgb8(&src.codes, size.0, size.1, channels, opts).at(&args.input)?;
    write_srgb8_levels(args, ktx2, channels, size, src.codes, chain)?;
    Ok(None)
}

/// [`srgb8_chain`] of a PNG whose rows are still to be decoded: the decoder
/// runs on a thread of its own beside the chain's bands, which start on the
/// first rows as soon as they arrive (the same bytes).
fn srgb8_chain_arriving(
    args: &MipArgs,
    opts: &MipOptions,
    encoding: Option<Encoding>,
    rows: io::Srgb8Rows,
    target: &Target,
) -> Result<Option<io::Srgb8>, CliError> {
    let (w, h, channels) = (rows.width, rows.height, rows.channels);
    let source = rows.source.clone();
    let arriving = ArrivingRows::new(h as usize, w as usize * channels);
    let Some(ktx2) = srgb8_output(encoding, channels, &source, target) else {
        // not this path: the codes whole, for the f32 path
        rows.decode_into(arriving.writer()).at(&args.input)?;
        return Ok(Some(io::Srgb8 { width: w, height: h, channels, codes: arriving.into_vec(), source }));
    };
    if let Some(format) = ktx2.filter(|f| f.channels() == channels) {
        // level 0 is the input's codes as they are: it goes to the file while the PNG decodes
        let count = mip::mip_level_count(w, h, opts) as usize;
        super::write_arriving_ktx2(&args.input, &args.output, rows, &arriving, format, count, || {
            mip::build_mip_levels_srgb8_arriving(&arriving, w, h, channels, opts)
        })?;
        return Ok(None);
    }
    let chain = std::thread::scope(|s| {
        let decoder = s.spawn(|| rows.decode_into(arriving.writer()));
        s.spawn(|| arriving.prefault());
        let chain = mip::build_mip_levels_srgb8_arriving(&arriving, w, h, channels, opts);
        let decoded = decoder.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        // a decode error first: the chain of a truncated file is of zeros
        decoded.and(chain)
    })
    .at(&args.input)?;
    write_srgb8_levels(args, ktx2, channels, (w, h), arriving.into_vec(), chain)?;
    Ok(None)
}

/// Where the 8-bit path writes: `Some(Some(format))` a KTX2 file in that
/// format, `Some(None)` one 8-bit PNG a level, None when the output is not
/// one that the codes map onto exactly (the f32 path then).
fn srgb8_output(
    encoding: Option<Encoding>,
    channels: usize,
    source: &io::SourceInfo,
    target: &Target,
) -> Option<Option<io::PixelFormat>> {
    match target {
        Target::File(_) => super::srgb8_ktx2_format(encoding, channels, source).map(Some),
        // PNG keeps the input's channels; 8 bits is the default for 8-bit input
        Target::Pattern(_) if matches!(encoding, None | Some(Encoding::Png { bits: 8 })) => Some(None),
        Target::Pattern(_) => None,
    }
}

/// Level 0 (`codes`) and the levels below it (`chain`) into the KTX2 file
/// in `ktx2`'s format, or one PNG a level.
fn write_srgb8_levels(
    args: &MipArgs,
    ktx2: Option<io::PixelFormat>,
    channels: usize,
    size: (u32, u32),
    codes: Vec<u8>,
    chain: Vec<Vec<u8>>,
) -> Result<(), CliError> {
    let mut levels = Vec::with_capacity(chain.len() + 1);
    levels.push(codes);
    levels.extend(chain);
    let Some(format) = ktx2 else {
        let pattern = args.output.to_string_lossy().into_owned();
        let paths: Vec<PathBuf> =
            (0..levels.len()).map(|l| PathBuf::from(pattern.replace("{level}", &l.to_string()))).collect();
        for path in &paths {
            super::check_output(path)?;
        }
        let label = super::png_label(8, channels);
        let mut outputs = Outputs::begin();
        for (l, (path, codes)) in paths.iter().zip(&levels).enumerate() {
            let l = u32::try_from(l).expect("at most 33 levels");
            let (w, h) = (texforge::image::level_size(size.0, l), texforge::image::level_size(size.1, l));
            io::write_png_srgb8(path, (w, h), channels, codes)?;
            outputs.wrote(super::wrote_plain(path, &label, (w, h), 1));
        }
        return outputs.finish();
    };
    super::write_srgb8_ktx2(&args.output, format, channels, size, levels)
}
