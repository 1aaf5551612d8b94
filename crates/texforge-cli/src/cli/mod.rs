//! Command-line definitions (clap derive), one file per subcommand. Nothing
//! here computes anything: arguments become library calls.

/// A line to stdout: a closed pipe (`texforge info f | head`) ends the output
/// quietly, as it ends the reader's interest in it (println! would panic).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

mod bench;
mod build;
mod convert;
mod demo;
mod env;
mod info;
mod lightmap;
mod memory;
mod mip;
mod normal;
mod preview;
mod preview_scene;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Args, Parser, Subcommand, ValueEnum};

use texforge::image::{ColorSpace, Texture};
use texforge::io::{self, Encoding, FileFormat, Limits, NonFinite, ReadOptions};

/// texforge: turns source textures into GPU-ready assets (normal maps, mip and
/// rip chains, environment maps, light maps, previews).
#[derive(Debug, Parser)]
#[command(name = "texforge", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// Worker threads (default: all cores). Output is byte-identical for any count.
    #[arg(long, global = true, value_name = "N")]
    pub threads: Option<usize>,

    /// Print nothing on success: no `wrote ...` lines, notes, warnings or progress (errors still go to stderr).
    #[arg(long, short, global = true)]
    pub quiet: bool,

    /// How PNG outputs are compressed (the same pixels either way): fast is about 20x faster with files 10-20% larger than balanced; high is about 3x slower than balanced for files a few per cent smaller.
    #[arg(long, global = true, value_enum, default_value_t = PngCompressionArg::Balanced)]
    pub png_compression: PngCompressionArg,

    /// How OpenEXR outputs are compressed, all lossless: zip (deflate, the best general ratio), piz (wavelet: faster to write, often smaller on noisy half data), rle, none.
    #[arg(long, global = true, value_enum, default_value_t = ExrCompressionArg::Zip)]
    pub exr_compression: ExrCompressionArg,

    /// How hard block-compressed outputs (--format bc7, astc4x4, uastc, etc1s, ...) are searched: fast for iteration, normal, best for shipping.
    #[arg(long, global = true, value_enum, default_value_t = QualityArg::Normal)]
    pub quality: QualityArg,

    /// Supercompress KTX2 outputs with Zstandard at this level (1-22; KTX_SS_ZSTD, each level on its own): smaller files with the same texels, which texforge and libktx inflate on load. 3 is zstd's default; 19 and above are slow.
    #[arg(long, global = true, value_name = "LEVEL", value_parser = clap::value_parser!(i32).range(1..=22))]
    pub zstd: Option<i32>,

    /// Also write a Make/Ninja depfile here: the files written, then every file the job read (a scene's meshes, buffers, textures and sky map included), for make, ninja and Bazel to track. Written atomically after the outputs, only on success.
    #[arg(long, global = true, value_name = "FILE")]
    pub depfile: Option<PathBuf>,

    /// With --depfile: the one target the depfile names instead of the files written (a build system's stamp file).
    #[arg(long, global = true, value_name = "PATH", requires = "depfile")]
    pub depfile_target: Option<PathBuf>,

    /// Also write the job's own figures as JSON here (levels, coverage, slopes, energy error, light-map texel counts): what `texforge build --report` lists per job.
    #[arg(long, global = true, value_name = "FILE", hide = true)]
    pub figures: Option<PathBuf>,

    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PngCompressionArg {
    Fast,
    Balanced,
    High,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum QualityArg {
    Fast,
    Normal,
    Best,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExrCompressionArg {
    Zip,
    Piz,
    Rle,
    None,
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
    /// Render a texture on a floor receding to the horizon, through any filter or several side by side.
    Preview(preview::PreviewArgs),
    /// Build a manifest of assets: every step's outputs, in parallel, skipping what is up to date.
    Build(build::BuildArgs),
    /// Make demo inputs and build every kind of output from them, with previews and a contact sheet.
    Demo(demo::DemoArgs),
    /// Measure speed against accuracy and print (or write) the BENCHMARKS.md tables.
    Bench(bench::BenchArgs),
}

/// Why the binary stops. The rule, in [`CliError::exit_code`]: an error the
/// command line alone shows (an option's value, a combination of options, an
/// output path) is `Usage`, exit 2, and is found before any input is read;
/// an error that needs a file's content (or the bake / write itself) is
/// `Job`, exit 1. Both print one line after [`ERROR_PREFIX`]. A library
/// [`Error::Parameter`] is a usage error whatever the path: [`CliError::from`]
/// is the one place that turns parameter names into flag names.
#[derive(Debug)]
pub enum CliError {
    Usage(String),
    Job(texforge::Error),
    /// Failures already printed (a build's failed jobs): exit 1, nothing more to say.
    Failed,
}

/// What every error line starts with (clap's own errors included).
pub const ERROR_PREFIX: &str = "texforge: error: ";

/// The flag that sets the library parameter (an options field) `name`.
pub fn flag_for(name: &str) -> String {
    match name {
        "kernel" => "--filter".into(),
        "max_levels" => "--levels".into(),
        "normal_map" => "--normal-map".into(),
        "scale" => "--strength".into(),
        other => format!("--{}", other.replace('_', "-")),
    }
}

impl CliError {
    /// A library error about an argument (an output path, an option value): exit 2.
    pub fn arg(e: texforge::Error) -> CliError {
        CliError::Usage(message(&e))
    }

    /// The process exit code: 2 for bad arguments, 1 for a failed job.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Usage(_) => 2,
            CliError::Job(_) | CliError::Failed => 1,
        }
    }
}

/// A library error's message in the command line's words: parameters by
/// their flags, limits with the flag that sets them.
fn message(e: &texforge::Error) -> String {
    match e {
        texforge::Error::At { path, source } => format!("{}: {}", path.display(), message(source)),
        texforge::Error::Parameter(p) => p.message_as(&flag_for),
        texforge::Error::Limits { limit, .. } => format!("{e} (set by {})", flag_for(limit.name())),
        texforge::Error::InvalidInput(r) | texforge::Error::Decode(r) if r.hint().is_some() => r.message_as(&flag_for),
        e => e.to_string(),
    }
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CliError::Usage(m) => write!(f, "{ERROR_PREFIX}{m}"),
            CliError::Job(e) => write!(f, "{ERROR_PREFIX}{}", message(e)),
            CliError::Failed => Ok(()),
        }
    }
}

impl From<texforge::Error> for CliError {
    fn from(e: texforge::Error) -> Self {
        if matches!(e.cause(), texforge::Error::Parameter(_)) { CliError::arg(e) } else { CliError::Job(e) }
    }
}

/// A usage error about `path` (an input or output argument).
pub(crate) fn usage(path: &Path, msg: impl std::fmt::Display) -> CliError {
    CliError::Usage(format!("{}: {msg}", path.display()))
}

static QUIET: AtomicBool = AtomicBool::new(false);

/// True with `--quiet`: nothing but errors is printed.
pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// A progress bar of `len` steps on stderr in `template` (indicatif's), hidden
/// with `--quiet` or when stderr is not a terminal.
pub(crate) fn progress_bar(len: u64, template: &str) -> indicatif::ProgressBar {
    if quiet() || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(len);
    b.set_style(indicatif::ProgressStyle::with_template(template).expect("valid template"));
    b
}

static NOTES: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

/// The job's own figures, for `--figures`.
static FIGURES: std::sync::Mutex<Option<serde_json::Map<String, serde_json::Value>>> = std::sync::Mutex::new(None);

/// Whether `--figures` asks for the job's figures (worth computing only then, or when printed).
pub(crate) fn figures_wanted() -> bool {
    FIGURES.lock().expect("figures").is_some()
}

/// One figure of the job (kept only with `--figures`).
pub(crate) fn figure(key: &str, value: impl Into<serde_json::Value>) {
    if let Some(map) = FIGURES.lock().expect("figures").as_mut() {
        map.insert(key.to_string(), value.into());
    }
}

/// Every file this run put in place (output sets committed), for `--depfile`.
static WRITTEN: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

/// A path as a Make / Ninja depfile writes it: spaces and `#` escaped with
/// a backslash, `$` doubled (what GNU make and ninja both read back).
fn depfile_path(p: &Path) -> String {
    let mut out = String::new();
    for c in p.to_string_lossy().chars() {
        match c {
            ' ' | '#' | '\\' => {
                out.push('\\');
                out.push(c);
            }
            '$' => out.push_str("$$"),
            c => out.push(c),
        }
    }
    out
}

/// The depfile text: `targets: inputs`, one path a line after the first.
pub(crate) fn depfile_text(targets: &[PathBuf], inputs: &[PathBuf]) -> String {
    let mut text = targets.iter().map(|p| depfile_path(p)).collect::<Vec<_>>().join(" ");
    text.push(':');
    for input in inputs {
        text.push_str(" \\\n  ");
        text.push_str(&depfile_path(input));
    }
    text.push('\n');
    text
}

/// Write `--depfile FILE` after a successful run: what it wrote (or `target`), what it read.
fn write_depfile(file: &Path, target: Option<&Path>) -> Result<(), CliError> {
    let mut targets = std::mem::take(&mut *WRITTEN.lock().expect("written"));
    if let Some(t) = target {
        targets = vec![t.to_path_buf()];
    }
    let inputs = io::recorded_reads();
    io::write_file(file, depfile_text(&targets, &inputs).as_bytes())?;
    Ok(())
}

/// A warning or note for stderr, printed once the command has succeeded
/// (a failed run prints its one error line only), unless `--quiet`.
pub(crate) fn note(msg: impl std::fmt::Display) {
    NOTES.lock().expect("notes").push(format!("texforge: {msg}"));
}

/// What `--format` asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum FormatChoice {
    /// No `--format`: the format's default for the source ([`Encoding::default_for`]).
    Default,
    /// `--format auto`: the block format by the image's kind ([`Encoding::auto`]).
    Auto,
    Given(Encoding),
}

impl FormatChoice {
    /// The encoding named on the command line, if one was.
    pub fn given(self) -> Option<Encoding> {
        match self {
            FormatChoice::Given(e) => Some(e),
            _ => None,
        }
    }

    /// The encoding to write `image` (read from `source`) into a `format` file.
    pub fn resolve(self, format: FileFormat, image: &texforge::Image, source: &io::SourceInfo) -> Encoding {
        match self {
            FormatChoice::Given(e) => e,
            FormatChoice::Auto => Encoding::auto(format, image, source).expect("auto is checked for KTX2 and DDS"),
            FormatChoice::Default => Encoding::default_for(format, image, source).expect("writable format"),
        }
    }
}

/// The encoding `--format` names for an output of `format` at `out`: a
/// name the format does not take is exit 2, as is `auto` for a PNG or EXR.
pub(crate) fn format_arg(name: Option<&str>, format: FileFormat, out: &Path) -> Result<FormatChoice, CliError> {
    match name {
        None => Ok(FormatChoice::Default),
        Some(n) if n.eq_ignore_ascii_case("auto") => {
            if matches!(format, FileFormat::Ktx2 | FileFormat::Dds) {
                Ok(FormatChoice::Auto)
            } else {
                Err(usage(
                    out,
                    format!("--format auto picks a block format: write .ktx2 or .dds, not {}", format.name()),
                ))
            }
        }
        Some(n) => Encoding::parse(n, format).map(FormatChoice::Given).map_err(|e| CliError::arg(e.at(out))),
    }
}

/// The output file format from its extension, which texforge must be able to write (exit 2 otherwise).
pub(crate) fn output_format(path: &Path) -> Result<FileFormat, CliError> {
    let f = FileFormat::from_path(path).map_err(CliError::arg)?;
    if !matches!(f, FileFormat::Png | FileFormat::Exr | FileFormat::Ktx2 | FileFormat::Dds) {
        return Err(usage(path, format!("texforge writes .png, .exr, .ktx2 and .dds, not {}", f.name())));
    }
    Ok(f)
}

/// The output's folder must exist: checked before the work (exit 2 otherwise).
pub(crate) fn check_output(path: &Path) -> Result<(), CliError> {
    io::check_parent(path).map_err(CliError::arg)
}

/// How one written file is described: `PNG 8-bit RGB`, `OpenEXR half RGBA`,
/// `KTX2 R8G8B8A8_SRGB`.
pub fn format_label(texture: &Texture, encoding: Encoding) -> String {
    let base = texture.base();
    let c = base.channels();
    match encoding {
        Encoding::Png { bits } => png_label(bits, c),
        Encoding::Exr { half } => {
            let ch = match c {
                1 => "Y",
                2 if base.has_alpha() => "YA",
                2 => "RG",
                3 => "RGB",
                _ => "RGBA",
            };
            format!("OpenEXR {} {ch}", if half { "half" } else { "float" })
        }
        Encoding::Ktx2(pf) => ktx2_label(pf),
        Encoding::Dds(pf) => format!("DDS {}", pf.vk_name()),
    }
}

/// `PNG 8-bit RGBA` and the like.
pub fn png_label(bits: u8, channels: usize) -> String {
    format!("PNG {bits}-bit {}", ["Gray", "Gray+alpha", "RGB", "RGBA"][channels.clamp(1, 4) - 1])
}

/// `KTX2 R8G8B8A8_SRGB` and the like.
pub fn ktx2_label(format: io::PixelFormat) -> String {
    format!("KTX2 {}", format.vk_name().trim_start_matches("VK_FORMAT_"))
}

/// `wrote PATH (FORMAT, WxH, N level[s][, 6 faces][, L layers])`.
pub fn wrote_line(path: &Path, format: &str, texture: &Texture) -> String {
    let base = texture.base();
    let mut s = wrote_plain(path, format, (base.width(), base.height()), texture.levels.len());
    s.pop();
    if texture.faces == 6 {
        s += ", 6 faces";
    }
    if texture.is_array || texture.layers > 1 {
        s += &format!(", {} layer{}", texture.layers, if texture.layers == 1 { "" } else { "s" });
    }
    s + ")"
}

/// [`wrote_line`] of one 2-D image with `levels` levels: `wrote PATH (FORMAT, WxH, N level[s])`.
pub fn wrote_plain(path: &Path, format: &str, (w, h): (u32, u32), levels: usize) -> String {
    format!("wrote {} ({format}, {w}x{h}, {levels} level{})", path.display(), if levels == 1 { "" } else { "s" })
}

/// The error of a block-compressed output, measured on the file as written
/// (read back through texforge's reader and decoder) against the texture
/// that went in: per level the worst face or layer, as a note and figures.
fn report_compression(path: &Path, texture: &Texture, format: io::PixelFormat) -> Result<(), CliError> {
    use texforge::compress::measure;
    let staged = io::staged_path(path);
    let opts = ReadOptions { nonfinite: NonFinite::Allow, ..ReadOptions::default() };
    // (from memory: the temporary file is not an input of the job, for --depfile)
    let bytes = std::fs::read(&staged).map_err(|e| CliError::Job(texforge::Error::Io(e).at(path)))?;
    let back = io::read_bytes(&bytes, &opts).map_err(|e| CliError::Job(e.at(path)))?.texture;
    let hdr = format == io::PixelFormat::BC6H_UFLOAT_BLOCK;
    let normal = texture.base().semantic == texforge::image::Semantic::NormalMap;
    let mut per_level = vec![];
    for (l, (a, b)) in texture.levels.as_slice().iter().zip(back.levels.as_slice()).enumerate() {
        let worst = a
            .iter()
            .zip(b)
            .map(|(a, b)| {
                // against what the file holds: the channels the format takes, as the writer converts them
                let fc = format.channels();
                if a.channels() == fc || fc == 4 {
                    measure(a, b, fc, hdr)
                } else {
                    measure(&a.to_channels(fc), b, fc, hdr)
                }
            })
            .reduce(|x, y| {
                if (x.psnr_db, -x.max_angle_deg, -x.rms_relative) <= (y.psnr_db, -y.max_angle_deg, -y.rms_relative) {
                    x
                } else {
                    y
                }
            })
            .unwrap_or_default();
        per_level.push((l, worst));
    }
    let figures: Vec<serde_json::Value> = per_level
        .iter()
        .map(|(l, m)| {
            let mut v = serde_json::to_value(m).unwrap_or_default();
            v["level"] = (*l).into();
            if m.psnr_db.is_infinite() {
                v["psnr_db"] = serde_json::Value::Null;
            }
            v
        })
        .collect();
    figure(&format!("compression {}", path.display()), figures);
    if texture.base().has_alpha() && format.channels() == 3 {
        note(format!(
            "warning: {}: {} holds no alpha: the input's alpha is dropped (bc3, bc7, etc2a and astc keep it)",
            path.display(),
            format.vk_name()
        ));
    }
    let Some((_, m)) = per_level.first() else { return Ok(()) };
    let what = if normal {
        format!("mean angle {:.3} degrees, max {:.2}", m.mean_angle_deg, m.max_angle_deg)
    } else if hdr {
        format!("RMS relative error {:.4}, max error {:.4}", m.rms_relative, m.max_error)
    } else {
        format!("PSNR {:.2} dB, max error {:.4} (linear light)", m.psnr_db, m.max_error)
    };
    let more = if per_level.len() > 1 {
        format!(" ({} smaller levels measured too: texforge build --report lists each)", per_level.len() - 1)
    } else {
        String::new()
    };
    note(format!("{}: {} level 0: {what}{more}", path.display(), format.vk_name()));
    Ok(())
}

/// The outputs of one command, written as one set (see
/// [`io::OutputSet`]) and reported once they are all in place.
pub(crate) struct Outputs {
    set: Option<io::OutputSet>,
    lines: Vec<String>,
}

impl Outputs {
    pub fn begin() -> Outputs {
        Outputs { set: Some(io::OutputSet::begin()), lines: vec![] }
    }

    /// Write one texture of the set; a block-compressed one is read back
    /// and its error stated (a note, and the job's figures).
    pub fn write(&mut self, path: &Path, texture: &Texture, encoding: Encoding) -> Result<(), CliError> {
        io::write(path, texture, encoding)?;
        self.lines.push(wrote_line(path, &format_label(texture, encoding), texture));
        if let Encoding::Ktx2(format) = encoding
            && format.is_etc1s()
            && io::ktx2_zstd().is_some()
        {
            note(format!("{}: --zstd does not apply to ETC1S, which BasisLZ supercompresses", path.display()));
        }
        if let Encoding::Ktx2(format) | Encoding::Dds(format) = encoding
            && (format.codec().is_some() || format.is_etc1s())
        {
            report_compression(path, texture, format)?;
        }
        Ok(())
    }

    /// Record a file written by other means (a writer of its own, through the atomic module).
    pub fn wrote(&mut self, line: String) {
        self.lines.push(line);
    }

    /// Put every file in place, then print one line for each (unless `--quiet`).
    pub fn finish(mut self) -> Result<(), CliError> {
        let written = self.set.take().expect("open set").commit()?;
        WRITTEN.lock().expect("written").extend(written);
        if !quiet() {
            use std::io::Write;
            // the files are in place: a closed pipe (`| head`) is no failure
            let mut out = std::io::stdout().lock();
            for l in &self.lines {
                let _ = writeln!(out, "{l}");
            }
        }
        Ok(())
    }
}

impl Cli {
    pub fn run(self) -> Result<(), CliError> {
        QUIET.store(self.quiet, Ordering::Relaxed);
        io::set_png_compression(match self.png_compression {
            PngCompressionArg::Fast => io::PngCompression::Fast,
            PngCompressionArg::Balanced => io::PngCompression::Balanced,
            PngCompressionArg::High => io::PngCompression::High,
        });
        io::set_ktx2_zstd(self.zstd);
        texforge::compress::set_quality(match self.quality {
            QualityArg::Fast => texforge::compress::Quality::Fast,
            QualityArg::Normal => texforge::compress::Quality::Normal,
            QualityArg::Best => texforge::compress::Quality::Best,
        });
        io::set_exr_compression(match self.exr_compression {
            ExrCompressionArg::Zip => io::ExrCompression::Zip,
            ExrCompressionArg::Piz => io::ExrCompression::Piz,
            ExrCompressionArg::Rle => io::ExrCompression::Rle,
            ExrCompressionArg::None => io::ExrCompression::None,
        });
        if let Some(n) = self.threads {
            if n == 0 {
                return Err(CliError::Usage("--threads must be at least 1".into()));
            }
            // fails only if a pool already exists, which cannot happen this early
            let _ = rayon::ThreadPoolBuilder::new().num_threads(n).build_global();
        }
        if let Some(depfile) = &self.depfile {
            if matches!(self.command, Command::Info(_) | Command::Bench(_) | Command::Demo(_)) {
                return Err(CliError::Usage("--depfile: info, bench and demo take no depfile".into()));
            }
            check_output(depfile)?;
            if !matches!(self.command, Command::Build(_)) {
                io::record_reads();
            }
        }
        if let Some(file) = &self.figures {
            check_output(file)?;
            *FIGURES.lock().expect("figures") = Some(serde_json::Map::new());
        }
        let build = matches!(self.command, Command::Build(_));
        let result = match self.command {
            Command::Build(a) => build::run(a, self.threads, self.depfile.as_deref()),
            Command::Demo(a) => demo::run(a, self.threads),
            Command::Info(a) => info::run(a),
            Command::Convert(a) => convert::run(a),
            Command::Env(a) => env::run(a),
            Command::Bench(a) => bench::run(a),
            Command::Mip(a) => mip::run(a),
            Command::Normal(a) => normal::run(a),
            Command::Lightmap(a) => lightmap::run(a),
            Command::Preview(a) => preview::run(a),
        };
        let result = match (result, &self.depfile) {
            (Ok(()), Some(depfile)) if !build => write_depfile(depfile, self.depfile_target.as_deref()),
            (result, _) => result,
        };
        let result = match (result, &self.figures) {
            (Ok(()), Some(file)) => {
                let map = FIGURES.lock().expect("figures").take().unwrap_or_default();
                let text = serde_json::to_string_pretty(&map).expect("JSON") + "\n";
                io::write_file(file, text.as_bytes()).map_err(CliError::from)
            }
            (result, _) => result,
        };
        let notes = std::mem::take(&mut *NOTES.lock().expect("notes"));
        if result.is_ok() && !self.quiet {
            for n in notes {
                eprintln!("{n}");
            }
        }
        result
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
    /// Refuse a job whose images need more memory than this, and a file whose decoded size (f32 per channel, all levels) is larger: checked from the header, before any texel is decoded (README, Memory). Bytes, or with K, M, G, T (powers of 1024: 512M, 8G); auto: three quarters of this machine's memory.
    #[arg(long, value_name = "BYTES", default_value = "auto", value_parser = memory::parse_max_bytes)]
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

/// How the six files of a cube are told apart in a `{face}` pattern, in the
/// order +X -X +Y -Y +Z -Z. right/left/top/bottom/front/back follow OpenGL's
/// cube targets as most skybox packs do: right = +X, top = +Y, front = +Z.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FaceNames {
    /// px nx py ny pz nz (the default on output).
    Px,
    /// posx negx posy negy posz negz.
    Posx,
    /// right left top bottom front back.
    RightLeft,
}

impl FaceNames {
    pub const ALL: [FaceNames; 3] = [FaceNames::Px, FaceNames::Posx, FaceNames::RightLeft];

    /// The six names, +X -X +Y -Y +Z -Z.
    pub fn names(self) -> [&'static str; 6] {
        match self {
            FaceNames::Px => ["px", "nx", "py", "ny", "pz", "nz"],
            FaceNames::Posx => ["posx", "negx", "posy", "negy", "posz", "negz"],
            FaceNames::RightLeft => ["right", "left", "top", "bottom", "front", "back"],
        }
    }
}

/// The `{face}` placeholder of input and output patterns.
pub const FACE_TOKEN: &str = "{face}";

/// `pattern` with every `token` replaced by `value`.
pub(crate) fn fill(pattern: &Path, token: &str, value: &str) -> PathBuf {
    PathBuf::from(pattern.to_string_lossy().replace(token, value))
}

pub(crate) fn has_token(p: &Path, token: &str) -> bool {
    p.to_string_lossy().contains(token)
}

/// A `--face` value: 0-5, +x / -x ..., or any name of [`FaceNames`].
pub(crate) fn parse_face(s: &str) -> Result<usize, String> {
    let l = s.to_ascii_lowercase();
    if let Ok(i) = l.parse::<usize>()
        && i < 6
    {
        return Ok(i);
    }
    if let Some(i) = ["+x", "-x", "+y", "-y", "+z", "-z"].iter().position(|n| *n == l) {
        return Ok(i);
    }
    for names in FaceNames::ALL {
        if let Some(i) = names.names().iter().position(|n| *n == l) {
            return Ok(i);
        }
    }
    Err(format!(
        "unknown face '{s}' (0-5, +x -x +y -y +z -z, px nx ..., posx negx ..., right left top bottom front back)"
    ))
}

/// The 8-bit sRGB KTX2 texel format that `src`'s codes go into unchanged
/// (`encoding`, or the f32 path's default for such an image), where the
/// channels map without arithmetic (as `Image::to_channels` maps them);
/// `None` for any other output, which the f32 path writes.
pub(crate) fn srgb8_ktx2_format(
    encoding: Option<Encoding>,
    c: usize,
    source: &io::SourceInfo,
) -> Option<io::PixelFormat> {
    let format = match encoding {
        Some(Encoding::Ktx2(f)) => f,
        Some(_) => return None,
        None => {
            // the default for an image of this kind (one texel stands in)
            let mut probe = texforge::Image::new(1, 1, c as u8);
            probe.color_space = ColorSpace::Srgb;
            probe.alpha =
                if c == 2 || c == 4 { texforge::image::AlphaMode::Straight } else { texforge::image::AlphaMode::None };
            match Encoding::default_for(io::FileFormat::Ktx2, &probe, source)? {
                Encoding::Ktx2(f) => f,
                _ => return None,
            }
        }
    };
    let n = format.channels();
    let exact = c == n || matches!((c, n), (3, 4) | (2, 4) | (1, 3) | (1, 4) | (4, 3) | (2, 3));
    (exact && format.is_srgb() && format.texel_block_size() == n).then_some(format)
}

/// Levels of 8-bit sRGB codes of `channels` channels (level 0 first) as the
/// KTX2 file `out` in `format` ([`srgb8_ktx2_format`]'s), channels mapped as
/// `Image::to_channels` maps them; one `wrote` line.
pub(crate) fn write_srgb8_ktx2(
    out: &Path,
    format: io::PixelFormat,
    channels: usize,
    (w, h): (u32, u32),
    mut levels: Vec<Vec<u8>>,
) -> Result<(), CliError> {
    let n = format.channels();
    if n != channels {
        for level in &mut levels {
            *level = to_channels(level, channels, n);
        }
    }
    let refs: Vec<&[u8]> = levels.iter().map(Vec::as_slice).collect();
    figure("levels", levels.len());
    let mut outputs = Outputs::begin();
    io::write_ktx2_encoded(out, (w, h), format, &refs)?;
    outputs.wrote(wrote_plain(out, &ktx2_label(format), (w, h), levels.len()));
    outputs.finish()
}

/// An 8-bit sRGB PNG (`rows`, from `input`) decoded on a thread of its own
/// into `arriving` and written, as its rows arrive, as level 0 of the KTX2
/// file `out` in `format` (the input's channel count), with the `count - 1`
/// levels `chain` makes meanwhile (from `arriving`); a decode error comes
/// first (the chain of a truncated file is of zeros) and nothing is written.
pub(crate) fn write_arriving_ktx2(
    input: &Path,
    out: &Path,
    rows: io::Srgb8Rows,
    arriving: &texforge::image::ArrivingRows,
    format: io::PixelFormat,
    count: usize,
    chain: impl FnOnce() -> texforge::Result<Vec<Vec<u8>>>,
) -> Result<(), CliError> {
    use texforge::error::ResultExt;
    let size = (rows.width, rows.height);
    figure("levels", count);
    let mut outputs = Outputs::begin();
    std::thread::scope(|s| {
        let decoder = s.spawn(|| rows.decode_into(arriving.writer()));
        // (the rows' pages mapped while the decoder fills the first ones)
        s.spawn(|| arriving.prefault());
        io::write_ktx2_encoded_arriving(out, size, format, count, arriving, || {
            let levels = chain();
            let decoded = decoder.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic));
            decoded.at(input).and(levels.at(input))
        })
    })?;
    outputs.wrote(wrote_plain(out, &ktx2_label(format), size, count));
    outputs.finish()
}

/// 8-bit codes of `from` channels as `to` channels, as `Image::to_channels`
/// maps them: gray to R = G = B, a new alpha opaque (255), alpha dropped.
fn to_channels(codes: &[u8], from: usize, to: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(codes.len() / from * to);
    for px in codes.chunks_exact(from) {
        let (rgb, a) = match from {
            1 => ([px[0]; 3], 255),
            2 => ([px[0]; 3], px[1]),
            3 => ([px[0], px[1], px[2]], 255),
            _ => ([px[0], px[1], px[2]], px[3]),
        };
        out.extend_from_slice(&rgb);
        if to == 4 {
            out.push(a);
        }
    }
    out
}
