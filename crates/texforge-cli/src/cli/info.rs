//! `texforge info FILE [--json]`.

use std::path::PathBuf;

use clap::Args;
use serde::Serialize;

use super::{CliError, InputArgs};
use texforge::image::{AlphaMode, ColorSpace, Levels};
use texforge::io::{self, NonFinite};

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The texture to describe.
    pub file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Describe only this mip level (0 is the largest).
    #[arg(long, value_name = "L")]
    pub level: Option<usize>,
    /// Describe only this cube face (as for `convert --face`).
    #[arg(long, value_name = "F", value_parser = super::parse_face, allow_hyphen_values = true)]
    pub face: Option<usize>,
    /// Describe only this array layer.
    #[arg(long, value_name = "N")]
    pub layer: Option<usize>,
    #[command(flatten)]
    pub input: InputArgs,
}

/// Everything `info` reports.
#[derive(Debug, Serialize)]
pub struct Report {
    pub file: String,
    pub format: io::FileFormat,
    pub encoding: String,
    pub width: u32,
    pub height: u32,
    pub channels: usize,
    pub bits_per_channel: u8,
    pub float: bool,
    pub color_space: ColorSpace,
    /// What in the file decided the colour space (PNG chunks), where it has a choice.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub color_source: Option<String>,
    pub alpha: AlphaMode,
    /// "singular", "mip" or "rip".
    pub level_mode: &'static str,
    /// [width, height] of every level.
    pub levels: Vec<[u32; 2]>,
    pub faces: u32,
    pub layers: u32,
    pub is_array: bool,
    /// Per channel [min, max] over finite values (null when a channel has none).
    pub range: Vec<Option<[f32; 2]>>,
    pub nan_count: usize,
    pub inf_count: usize,
}

pub fn report(args: &InfoArgs) -> Result<Report, CliError> {
    let mut opts = args.input.read_options();
    opts.nonfinite = NonFinite::Allow; // info reports them instead
    let loaded = io::read(&args.file, &opts)?;
    let picked;
    let t = if args.level.is_some() || args.face.is_some() || args.layer.is_some() {
        super::convert::check_picks(&loaded.texture, &args.file, args.level, args.face, args.layer)?;
        picked = super::convert::select(&loaded.texture, args.level, args.face, args.layer);
        &picked
    } else {
        &loaded.texture
    };
    let base = t.base();
    let mut range: Vec<Option<[f32; 2]>> = vec![None; base.channels()];
    let (mut nan_count, mut inf_count) = (0, 0);
    for img in t.images() {
        for (r, ir) in range.iter_mut().zip(img.channel_ranges()) {
            if let Some((lo, hi)) = ir {
                *r = Some(match *r {
                    None => [lo, hi],
                    Some([a, b]) => [a.min(lo), b.max(hi)],
                });
            }
        }
        nan_count += img.data().iter().filter(|v| v.is_nan()).count();
        inf_count += img.data().iter().filter(|v| v.is_infinite()).count();
    }
    let level_mode = match t.levels {
        Levels::Singular(_) => "singular",
        Levels::Mip(_) => "mip",
        Levels::Rip { .. } => "rip",
    };
    Ok(Report {
        file: args.file.display().to_string(),
        format: loaded.source.format,
        encoding: loaded.source.encoding.clone(),
        width: base.width(),
        height: base.height(),
        channels: base.channels(),
        bits_per_channel: loaded.source.bits_per_channel,
        float: loaded.source.float,
        color_space: loaded.source.color_space,
        color_source: loaded.source.color_source.clone(),
        alpha: base.alpha,
        level_mode,
        levels: t.levels.as_slice().iter().map(|l| [l[0].width(), l[0].height()]).collect(),
        faces: t.faces,
        layers: t.layers,
        is_array: t.is_array,
        range,
        nan_count,
        inf_count,
    })
}

/// What `info` says of a KTX2 file whose texels texforge does not decode.
#[derive(Debug, Serialize)]
pub struct HeaderReport {
    pub file: String,
    pub format: io::FileFormat,
    #[serde(flatten)]
    pub header: io::Ktx2HeaderSummary,
    pub decoded: bool,
    /// Why the texels were not decoded.
    pub reason: String,
}

/// The header of an unsupported KTX2 file (BC7, UASTC, Zstandard, integer
/// formats), or None for anything else.
fn header_report(args: &InfoArgs, err: &CliError) -> Option<HeaderReport> {
    let CliError::Job(e) = err else { return None };
    let texforge::Error::Unsupported(reason) = e.cause() else { return None };
    let bytes = std::fs::read(&args.file).ok()?;
    let header = io::ktx2_header_summary(&bytes)?;
    Some(HeaderReport {
        file: args.file.display().to_string(),
        format: io::FileFormat::Ktx2,
        header,
        decoded: false,
        reason: reason.to_string(),
    })
}

pub fn run(args: InfoArgs) -> Result<(), CliError> {
    let r = match report(&args) {
        Ok(r) => r,
        Err(e) => {
            let Some(h) = header_report(&args, &e) else { return Err(e) };
            if args.json {
                outln!("{}", serde_json::to_string_pretty(&h).expect("report serializes"));
                return Ok(());
            }
            let x = &h.header;
            outln!("file:        {}", h.file);
            outln!("format:      KTX2 ({})", x.encoding);
            outln!(
                "size:        {} x {}{}",
                x.width,
                x.height,
                if x.depth > 0 { format!(" x {}", x.depth) } else { String::new() }
            );
            outln!("levels:      {}", x.levels.max(1));
            outln!("faces:       {}{}", x.faces, if x.faces == 6 { " (cube map)" } else { "" });
            outln!("layers:      {}{}", x.layers.max(1), if x.layers > 0 { " (array)" } else { "" });
            outln!("supercompression: {}", x.supercompression);
            outln!("texels:      not decoded: {}", h.reason);
            return Ok(());
        }
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&r).expect("report serializes"));
        return Ok(());
    }
    let names: &[&str] = match (r.channels, r.alpha) {
        (1, _) => &["Y"],
        (2, AlphaMode::None) => &["R", "G"],
        (2, _) => &["Y", "A"],
        (3, _) => &["R", "G", "B"],
        _ => &["R", "G", "B", "A"],
    };
    outln!("file:        {}", r.file);
    outln!("format:      {} ({})", r.format.name(), r.encoding);
    outln!("size:        {} x {}", r.width, r.height);
    outln!("channels:    {} (alpha: {:?})", r.channels, r.alpha);
    outln!("bit depth:   {} ({})", r.bits_per_channel, if r.float { "float" } else { "integer" });
    match &r.color_source {
        Some(found) => outln!("color space: {:?} ({found})", r.color_space),
        None => outln!("color space: {:?}", r.color_space),
    }
    let sizes: Vec<String> = r.levels.iter().map(|[w, h]| format!("{w}x{h}")).collect();
    outln!("levels:      {} {}: {}", r.levels.len(), r.level_mode, sizes.join(" "));
    outln!("faces:       {}{}", r.faces, if r.faces == 6 { " (cube map)" } else { "" });
    outln!("layers:      {}{}", r.layers, if r.is_array { " (array)" } else { "" });
    let ranges: Vec<String> = names
        .iter()
        .zip(&r.range)
        .map(|(n, rg)| match rg {
            Some([lo, hi]) => format!("{n} [{lo}, {hi}]"),
            None => format!("{n} (no finite values)"),
        })
        .collect();
    outln!("range:       {}", ranges.join("  "));
    if r.nan_count + r.inf_count == 0 {
        outln!("non-finite:  none");
    } else {
        outln!("non-finite:  {} NaN, {} Inf", r.nan_count, r.inf_count);
    }
    Ok(())
}
