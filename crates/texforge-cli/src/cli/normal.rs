//! `texforge normal HEIGHT -o OUT [options]` and `texforge normal --to-height NORMALMAP -o HEIGHT`.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};

use super::{CliError, ColorArg, InputArgs, OutputArg, Outputs, usage};
use texforge::Error;
use texforge::filter::Address;
use texforge::image::{ColorSpace, Image, Texture};
use texforge::io::{self, Encoding, FileFormat, PixelFormat};
use texforge::normal::{self, HeightChannel, MipMode, NormalEncoding, NormalParams, Operator, Solver, Units};

#[derive(Debug, Args)]
pub struct NormalArgs {
    /// The height map (or, with --to-height, the normal map) to read.
    pub input: PathBuf,
    #[command(flatten)]
    pub out: OutputArg,
    /// Gradient estimate; each is normalized so a linear ramp gives its exact slope.
    #[arg(long, value_enum, default_value_t = OperatorArg::Sobel)]
    pub operator: OperatorArg,
    /// World units spanned by the full input range (height value 0 to 1; for
    /// float input, a value of 1).
    #[arg(long, value_name = "H", default_value_t = 1.0, allow_negative_numbers = true)]
    pub height_range: f64,
    /// World units per texel (default 1, unless --size is given).
    #[arg(long, value_name = "T", conflicts_with = "size", allow_negative_numbers = true)]
    pub texel_size: Option<f64>,
    /// World width of the whole texture: texel size = W / width. Gives the
    /// same normals for the same surface at any resolution.
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub size: Option<f64>,
    /// Plain multiplier of the slopes (1 = physical).
    #[arg(long, value_name = "S", default_value_t = 1.0, allow_negative_numbers = true)]
    pub strength: f64,
    /// DirectX convention: tangent +Y points down the image (green flipped).
    #[arg(long)]
    pub y_down: bool,
    /// Which channel holds the height.
    #[arg(long, value_enum, default_value_t = ChannelArg::Luma)]
    pub channel: ChannelArg,
    /// Texels beyond the border: wrap (tiling textures), clamp to edge, mirrored repeat.
    #[arg(long, value_enum, default_value_t = AddressArg::Wrap)]
    pub address: AddressArg,
    /// Stored encoding. Default: rgb8 for .png, rgba8 for .ktx2, rgba16f for .exr.
    /// PNG takes rgb8 rgba8 rg8 rg16 (rg as gray + alpha); EXR rgba16f rgba32f.
    #[arg(long, value_enum)]
    pub encoding: Option<EncodingArg>,
    /// Integrate a normal map back to a height map (least squares: FFT for
    /// wrap and mirror, multigrid conjugate gradients for clamp); the units
    /// options mean what they mean forwards.
    #[arg(long)]
    pub to_height: bool,
    /// Write the full mip chain (KTX2 or OpenEXR output).
    #[arg(long)]
    pub mips: bool,
    /// average: filter the normals and renormalize; height: filter the height
    /// map to each level and take its normals (the smoothed surface).
    #[arg(long, value_enum, default_value_t = MipModeArg::Average, requires = "mips")]
    pub mip_mode: MipModeArg,
    /// With --mips: each level's Toksvig roughness in the 4th channel (rgba encodings).
    #[arg(long, requires = "mips")]
    pub toksvig: bool,
    /// Level-0 roughness (GGX alpha) for --toksvig.
    #[arg(long, value_name = "R", default_value_t = 0.0, requires = "toksvig", allow_negative_numbers = true)]
    pub roughness: f32,
    #[command(flatten)]
    pub input_args: InputArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OperatorArg {
    Central,
    Sobel,
    Scharr,
    Prewitt,
    Sobel5,
    Multiscale,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MipModeArg {
    Average,
    Height,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ChannelArg {
    R,
    G,
    B,
    A,
    Luma,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AddressArg {
    Wrap,
    Clamp,
    Mirror,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EncodingArg {
    Rgb8,
    Rgba8,
    Rg8,
    Rg16,
    Rgba16f,
    Rgba32f,
}

impl From<AddressArg> for Address {
    fn from(a: AddressArg) -> Address {
        match a {
            AddressArg::Wrap => Address::Wrap,
            AddressArg::Clamp => Address::Clamp,
            AddressArg::Mirror => Address::Mirror,
        }
    }
}

pub fn run(args: NormalArgs) -> Result<(), CliError> {
    let input = args.input.as_path();
    let out = args.out.output.as_path();
    let out_format = super::output_format(out)?;

    let units = Units {
        strength: args.strength,
        height_range: args.height_range,
        texel_size: args.texel_size,
        size: args.size,
        roughness: args.mips.then_some(args.roughness),
    };
    units.check().map_err(|e| CliError::from(e.at(input)))?;
    let height_range = units.height_range;
    let address = Address::from(args.address);
    if args.to_height && args.encoding.is_some() {
        return Err(usage(input, "--encoding is for normal maps; --to-height writes one height channel"));
    }
    let encoding = if args.to_height { None } else { Some(pick_encoding(out, out_format, args.encoding)?) };
    if args.mips {
        if args.to_height {
            return Err(usage(input, "--mips makes normal-map chains; --to-height writes one height level"));
        }
        if out_format == FileFormat::Png {
            return Err(usage(out, "a PNG holds one image: write the mip chain to .ktx2 or .exr"));
        }
        if args.toksvig && encoding.is_some_and(|e| e.channels() != 4) {
            return Err(usage(
                out,
                "--toksvig writes roughness into the 4th channel: use --encoding rgba8, rgba16f or rgba32f",
            ));
        }
    }

    if args.to_height && args.strength == 0.0 {
        return Err(usage(input, "--strength 0 flattens everything: no heights to integrate"));
    }
    super::check_output(out)?;
    let mut opts = args.input_args.read_options();
    // height fields and normal maps are data: linear unless --color says otherwise
    if args.input_args.color == ColorArg::Auto {
        opts.assume = Some(ColorSpace::Linear);
    }
    if let Some(e) = encoding {
        let unorm8 = !args.mips && out_format != FileFormat::Exr && e.bits() == 8;
        super::memory::check(input, super::memory::Job::Normal { unorm8, mips: args.mips }, &opts)?;
    }
    let loaded = io::read(input, &opts)?;
    let count = loaded.texture.images().count();
    if count != 1 {
        return Err(Error::invalid(format!("expected one 2D image, the file holds {count} (levels, faces or layers)"))
            .at(input)
            .into());
    }
    let image = loaded.texture.base();
    // --size and the image's width together: the scale is known once the file is read
    let scale = units.scale(image.width());
    let params = NormalParams { address, scale, y_down: args.y_down, ..NormalParams::new(operator(args.operator)) };
    params.check().map_err(|e| CliError::from(e.at(input)))?;

    if args.to_height {
        if scale == 0.0 {
            return Err(usage(input, "--strength 0 flattens everything: no heights to integrate"));
        }
        let normals =
            normal::decode(image, loaded.source.float, args.y_down).map_err(|m| Error::invalid(m).at(input))?;
        let (height, report) = normal::to_height(&normals, scale, Solver::for_address(address));
        if let Some(r) = report
            && r.relative_residual > 1e-6
        {
            return Err(Error::invalid(format!(
                "the height solve did not converge ({} iterations, residual {:e})",
                r.iterations, r.relative_residual
            ))
            .at(input)
            .into());
        }
        return write_height(out, out_format, height, height_range);
    }

    // (moved: a gray height map is its own height field)
    let height = normal::into_height_channel(loaded.texture.into_base(), channel(args.channel))
        .map_err(|m| Error::invalid(m).at(input))?;
    if let Some((lo, hi)) = height.channel_ranges()[0]
        && (hi as f64 - lo as f64) * 256.0 >= f32::MAX as f64
    {
        return Err(Error::invalid(format!("height values span {lo:e} to {hi:e}: too wide for f32 slopes"))
            .at(input)
            .into());
    }
    let encoding = encoding.expect("forward pass has an encoding");
    if address == Address::Wrap
        && let Some(seam) = wrap_seam(&height)
    {
        super::note(format!(
            "warning: {}: --address wrap (the default) joins the {seam}; for a map that does not tile pass --address clamp or mirror",
            input.display()
        ));
    }
    let mut outputs = Outputs::begin();
    if args.mips {
        let mode = match args.mip_mode {
            MipModeArg::Average => MipMode::Average,
            MipModeArg::Height => MipMode::Height,
        };
        let levels = normal::normal_mips(&height, &params, mode, args.toksvig.then_some(args.roughness))
            .map_err(|e| e.at(input))?;
        let (w, h) = (height.width(), height.height());
        drop(height);
        if let Some(codes) = unorm8_levels(&levels, encoding, out_format) {
            write_codes(outputs, out, out_format, encoding, (w, h), &codes)?;
            report_slopes(input, &levels[0].normals);
            return Ok(());
        }
        let images =
            levels.iter().map(|l| normal::encode_with_alpha(&l.normals, encoding, l.roughness.as_deref())).collect();
        outputs.write(out, &Texture::mip(images), io_encoding(encoding, out_format))?;
        outputs.finish()?;
        report_slopes(input, &levels[0].normals);
        return Ok(());
    }
    if out_format != FileFormat::Exr && encoding.bits() == 8 {
        let (codes, slopes) = normal_codes(&height, &params, encoding);
        let size = (height.width(), height.height());
        drop(height);
        write_codes(outputs, out, out_format, encoding, size, &[codes])?;
        if let Some(figures) = slopes {
            report_slope_figures(input, figures);
        }
        return Ok(());
    }
    let normals = normal::normals(&height, &params);
    drop(height);
    let stored = normal::encode(&normals, encoding);
    outputs.write(out, &Texture::single(stored), io_encoding(encoding, out_format))?;
    outputs.finish()?;
    report_slopes(input, &normals);
    Ok(())
}

/// The 8-bit codes of every level, where the encoding is 8-bit unorm with
/// no roughness channel and the file not EXR.
fn unorm8_levels(levels: &[normal::NormalLevel], encoding: NormalEncoding, format: FileFormat) -> Option<Vec<Vec<u8>>> {
    if format == FileFormat::Exr || levels.iter().any(|l| l.roughness.is_some()) {
        return None;
    }
    levels.iter().map(|l| normal::encode_unorm8(&l.normals, encoding)).collect()
}

/// Levels of 8-bit unorm codes (level 0 first; one for PNG) written as the
/// f32 path writes the encoded image: the same bytes, without the f32 copy.
fn write_codes(
    mut outputs: Outputs,
    out: &Path,
    format: FileFormat,
    encoding: NormalEncoding,
    size: (u32, u32),
    levels: &[Vec<u8>],
) -> Result<(), CliError> {
    let c = encoding.channels();
    let label = match io_encoding(encoding, format) {
        Encoding::Ktx2(pf) => {
            let refs: Vec<&[u8]> = levels.iter().map(Vec::as_slice).collect();
            io::write_ktx2_encoded(out, size, pf, &refs)?;
            super::ktx2_label(pf)
        }
        _ => {
            io::write_png_linear8(out, size, c, &levels[0])?;
            super::png_label(8, c)
        }
    };
    outputs.wrote(super::wrote_plain(out, &label, size, levels.len()));
    outputs.finish()
}

/// The 8-bit codes of the normal map of `height` in `encoding`, made band by
/// band (no full-size f32 normals: 192 MiB at 4096^2), and the slope figures
/// of [`report_slopes`] unless `--quiet`.
fn normal_codes(height: &Image, params: &NormalParams, encoding: NormalEncoding) -> (Vec<u8>, Option<(f64, f64)>) {
    use rayon::prelude::*;
    // (a band's normals stay in the core's cache until they are encoded)
    const ROWS: usize = 8;
    let (w, h, c) = (height.width() as usize, height.height() as usize, encoding.channels());
    let slopes = !super::quiet() || super::figures_wanted();
    let mut codes = vec![0u8; w * h * c];
    let sums: Vec<(f64, f64)> = codes
        .par_chunks_mut(ROWS * w * c)
        .enumerate()
        .map(|(band, out)| {
            let mut normals = vec![0.0f32; out.len() / c * 3];
            normal::normals_rows(height, params, band * ROWS, &mut normals);
            normal::encode_unorm8_into(&normals, encoding, out);
            if slopes { slope_sums(&normals) } else { (0.0, 0.0) }
        })
        .collect();
    (codes, slopes.then(|| slope_figures(sums, w * h)))
}

/// The largest slope angle (degrees from flat) of a run of unit normals, and their sum.
fn slope_sums(normals: &[f32]) -> (f64, f64) {
    let (mut max, mut sum) = (0f64, 0f64);
    for n in normals.chunks_exact(3) {
        let a = (n[2] as f64).clamp(-1.0, 1.0).acos().to_degrees();
        max = max.max(a);
        sum += a;
    }
    (max, sum)
}

/// (max, mean) of the slope angles from [`slope_sums`] of runs in order (the
/// same figures on any thread count) of `count` normals in all.
fn slope_figures(runs: Vec<(f64, f64)>, count: usize) -> (f64, f64) {
    let (max, sum) = runs.into_iter().fold((0f64, 0f64), |(m, s), (rm, rs)| (m.max(rm), s + rs));
    (max, sum / count.max(1) as f64)
}

/// One line on stderr saying how steep the map came out, so a nearly flat
/// result (8-bit heights at the default units) shows at once.
fn report_slopes(input: &Path, normals: &Image) {
    use rayon::prelude::*;
    if super::quiet() && !super::figures_wanted() {
        return;
    }
    let runs = normals.data().par_chunks(3 << 16).map(slope_sums).collect();
    report_slope_figures(input, slope_figures(runs, normals.texel_count()));
}

fn report_slope_figures(input: &Path, (max, mean): (f64, f64)) {
    super::figure("slope_max_deg", max);
    super::figure("slope_mean_deg", mean);
    let hint = if max < 5.0 { " (nearly flat: raise --height-range or lower --texel-size / --size)" } else { "" };
    super::note(format!("{}: slopes up to {max:.2} degrees, mean {mean:.2}{hint}", input.display()));
}

/// Where wrap joins borders unlike the map's own neighbour steps: the median
/// jump across the left-right (top-bottom) seam above the 99th percentile of
/// the horizontal (vertical) steps inside the map. A tiling map's seam is a
/// step like any other; a non-tiling one jumps by about its whole range.
fn wrap_seam(height: &Image) -> Option<String> {
    let (w, h) = (height.width() as usize, height.height() as usize);
    if w < 3 || h < 3 {
        return None;
    }
    let d = height.data();
    let at = |x: usize, y: usize| d[y * w + x] as f64;
    // at most about a million steps per axis, on a fixed grid (deterministic)
    let (sx, sy) = ((w / 1024).max(1), (h / 1024).max(1));
    let percentile = |mut v: Vec<f64>, q: f64| -> f64 {
        let k = ((v.len() - 1) as f64 * q).round() as usize;
        *v.select_nth_unstable_by(k, f64::total_cmp).1
    };
    let mut seams = vec![];
    let across: Vec<f64> = (0..h).map(|y| (at(0, y) - at(w - 1, y)).abs()).collect();
    let steps: Vec<f64> =
        (0..h).step_by(sy).flat_map(|y| (0..w - 1).step_by(sx).map(move |x| (at(x + 1, y) - at(x, y)).abs())).collect();
    let (jump, p99) = (percentile(across, 0.5), percentile(steps, 0.99));
    if jump > p99 {
        seams.push(format!("left and right borders (median jump {jump:.3}, 99% of steps inside are at most {p99:.3})"));
    }
    let down: Vec<f64> = (0..w).map(|x| (at(x, 0) - at(x, h - 1)).abs()).collect();
    let steps: Vec<f64> =
        (0..h - 1).step_by(sy).flat_map(|y| (0..w).step_by(sx).map(move |x| (at(x, y + 1) - at(x, y)).abs())).collect();
    let (jump, p99) = (percentile(down, 0.5), percentile(steps, 0.99));
    if jump > p99 {
        seams.push(format!("top and bottom borders (median jump {jump:.3}, 99% of steps inside are at most {p99:.3})"));
    }
    (!seams.is_empty()).then(|| seams.join(" and the "))
}

fn operator(a: OperatorArg) -> Operator {
    match a {
        OperatorArg::Central => Operator::Central,
        OperatorArg::Sobel => Operator::Sobel,
        OperatorArg::Scharr => Operator::Scharr,
        OperatorArg::Prewitt => Operator::Prewitt,
        OperatorArg::Sobel5 => Operator::Sobel5,
        OperatorArg::Multiscale => Operator::Multiscale,
    }
}

fn channel(a: ChannelArg) -> HeightChannel {
    match a {
        ChannelArg::R => HeightChannel::R,
        ChannelArg::G => HeightChannel::G,
        ChannelArg::B => HeightChannel::B,
        ChannelArg::A => HeightChannel::A,
        ChannelArg::Luma => HeightChannel::Luma,
    }
}

/// The normal encoding for the output file, checked against what the container holds.
fn pick_encoding(out: &Path, format: FileFormat, arg: Option<EncodingArg>) -> Result<NormalEncoding, CliError> {
    let enc = match arg {
        Some(EncodingArg::Rgb8) => NormalEncoding::Rgb8,
        Some(EncodingArg::Rgba8) => NormalEncoding::Rgba8,
        Some(EncodingArg::Rg8) => NormalEncoding::Rg8,
        Some(EncodingArg::Rg16) => NormalEncoding::Rg16,
        Some(EncodingArg::Rgba16f) => NormalEncoding::Rgba16f,
        Some(EncodingArg::Rgba32f) => NormalEncoding::Rgba32f,
        None => match format {
            FileFormat::Exr => NormalEncoding::Rgba16f,
            FileFormat::Ktx2 | FileFormat::Dds => NormalEncoding::Rgba8,
            _ => NormalEncoding::Rgb8,
        },
    };
    match (format, enc.is_float()) {
        (FileFormat::Png, true) => Err(usage(
            out,
            format!("PNG holds unorm encodings (rgb8 rgba8 rg8 rg16), not {}: write .exr or .ktx2", enc.name()),
        )),
        (FileFormat::Exr, false) => {
            Err(usage(out, format!("OpenEXR holds float encodings (rgba16f rgba32f), not {}", enc.name())))
        }
        _ => Ok(enc),
    }
}

fn io_encoding(enc: NormalEncoding, format: FileFormat) -> Encoding {
    match format {
        FileFormat::Exr => Encoding::Exr { half: enc == NormalEncoding::Rgba16f },
        FileFormat::Ktx2 | FileFormat::Dds => {
            let pf = match enc {
                NormalEncoding::Rgb8 => PixelFormat::R8G8B8_UNORM,
                NormalEncoding::Rgba8 => PixelFormat::R8G8B8A8_UNORM,
                NormalEncoding::Rg8 => PixelFormat::R8G8_UNORM,
                NormalEncoding::Rg16 => PixelFormat::R16G16_UNORM,
                NormalEncoding::Rgba16f => PixelFormat::R16G16B16A16_SFLOAT,
                NormalEncoding::Rgba32f => PixelFormat::R32G32B32A32_SFLOAT,
            };
            if format == FileFormat::Dds { Encoding::Dds(pf) } else { Encoding::Ktx2(pf) }
        }
        _ => Encoding::Png { bits: enc.bits() },
    }
}

/// Heights in units of --height-range: PNG (16-bit) and KTX2 R16 need them in
/// [0, 1]; EXR takes any (full float).
fn write_height(out: &Path, format: FileFormat, height: Image, height_range: f64) -> Result<(), CliError> {
    let max = height.channel_ranges()[0].map_or(0.0, |r| r.1) as f64;
    let encoding = match format {
        FileFormat::Exr => Encoding::Exr { half: false },
        FileFormat::Ktx2 => Encoding::Ktx2(PixelFormat::R32_SFLOAT),
        FileFormat::Dds => Encoding::Dds(PixelFormat::R32_SFLOAT),
        _ => {
            if max > 1.0 {
                return Err(Error::invalid(format!(
                        "the heights span {max:.6} x --height-range, more than a PNG's 0..1: pass --height-range {} or more, or write .exr",
                        sig_up(max * height_range)
                    )).at(out)
                .into());
            }
            Encoding::Png { bits: 16 }
        }
    };
    let mut outputs = Outputs::begin();
    outputs.write(out, &Texture::single(height), encoding)?;
    outputs.finish()
}

/// A value rounded up to 3 significant digits, for messages.
fn sig_up(v: f64) -> f64 {
    let m = 10f64.powi(v.abs().log10().floor() as i32 - 2);
    (v / m).ceil() * m
}
