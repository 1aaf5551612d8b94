//! `texforge convert IN -o OUT [--format F] [--level L] [--face F] [--layer N]`,
//! OUT optionally a pattern with `{level}`, `{face}`, `{layer}`.

use std::path::PathBuf;

use clap::Args;

use super::{CliError, FACE_TOKEN, FaceNames, InputArgs, Outputs, fill, has_token, parse_face, usage};
use texforge::Error;
use texforge::error::ResultExt;
use texforge::image::{ArrivingRows, Image, Levels, Texture};
use texforge::io::{self, FileFormat};

#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// The texture to read (.png .jpg .tga .hdr .exr .ktx2).
    pub input: PathBuf,
    /// Output file; its extension picks the format (.png, .exr, .ktx2). It may
    /// hold `{level}`, `{face}` and `{layer}`: one file per level, face or
    /// array layer of the input.
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    /// Output encoding. PNG: 8 | 16. OpenEXR: half | float. KTX2: r8, rg8, rgb8,
    /// rgba8, r8-srgb, rgb8-srgb, rgba8-srgb, r16, rg16, rgba16, r16f, rg16f,
    /// rgba16f, r32f, rg32f, rgba32f, rgb9e5 (or a VK_FORMAT name), and
    /// block-compressed: bc1, bc3, bc4, bc5, bc6h, bc7, astcWxH (every ASTC
    /// block size: 4x4, 5x4, 5x5, 6x5, 6x6, 8x5, 8x6, 8x8, 10x5, 10x6, 10x8,
    /// 10x10, 12x10, 12x12), etc2 (RGB), etc2a (RGBA), each colour one also
    /// -srgb; or auto: BC7 for colour, BC5 for normal maps, BC6H for float
    /// input, BC4 / BC5 for one- and two-channel data. DDS takes the formats
    /// DXGI has (no ASTC, ETC2 or 3-channel 8-bit). Default: PNG 8-bit (16
    /// from float input), EXR half, KTX2 and DDS RGBA8 sRGB for sRGB colour,
    /// RGBA8 for linear, RGBA16F for float input.
    #[arg(long, value_name = "F")]
    pub format: Option<String>,
    /// Take only this mip level (0 is the largest; rip levels count in storage order).
    #[arg(long, value_name = "L")]
    pub level: Option<usize>,
    /// Take only this cube face: 0-5, +x -x +y -y +z -z, px nx ..., posx negx ..., right left ...
    #[arg(long, value_name = "F", value_parser = parse_face, allow_hyphen_values = true)]
    pub face: Option<usize>,
    /// Take only this array layer (0 is the first).
    #[arg(long, value_name = "N")]
    pub layer: Option<usize>,
    /// The names `{face}` becomes in -o, +X -X +Y -Y +Z -Z.
    #[arg(long, value_enum, default_value_t = FaceNames::Px)]
    pub face_names: FaceNames,
    #[command(flatten)]
    pub input_args: InputArgs,
}

const LEVEL: &str = "{level}";
const LAYER: &str = "{layer}";

pub fn run(args: ConvertArgs) -> Result<(), CliError> {
    let out = &args.output;
    let out_format = super::output_format(out)?;
    // every refusal the command line shows comes before the read
    let choice = super::format_arg(args.format.as_deref(), out_format, out)?;
    let encoding = choice.given();
    for (token, picked, option) in [
        (LEVEL, args.level.is_some(), "--level"),
        (FACE_TOKEN, args.face.is_some(), "--face"),
        (LAYER, args.layer.is_some(), "--layer"),
    ] {
        if picked && has_token(out, token) {
            return Err(usage(out, format!("{option} takes one, {token} writes each: give one of them")));
        }
    }
    if out.parent().is_some_and(|p| !p.to_string_lossy().contains('{')) {
        super::check_output(out)?;
    }

    let read = args.input_args.read_options();
    // an 8-bit sRGB PNG into an 8-bit sRGB KTX2: the codes, never f32
    let whole = out_format == FileFormat::Ktx2
        && choice != super::FormatChoice::Auto
        && args.level.is_none()
        && args.face.is_none()
        && args.layer.is_none()
        && ![LEVEL, FACE_TOKEN, LAYER].iter().any(|t| has_token(out, t));
    super::memory::check(&args.input, super::memory::Job::Convert { codes: whole }, &read)?;
    let loaded = if whole && let Some(rows) = io::open_keeping_srgb8(&args.input, &read)? {
        // (decoded on a thread of its own; rows in the format's channels go to the file as they arrive)
        let (w, h, channels) = (rows.width, rows.height, rows.channels);
        let source = rows.source.clone();
        let arriving = ArrivingRows::new(h as usize, w as usize * channels);
        match super::srgb8_ktx2_format(encoding, channels, &source) {
            Some(format) if format.channels() == channels => {
                return super::write_arriving_ktx2(&args.input, out, rows, &arriving, format, 1, || Ok(vec![]));
            }
            format => {
                rows.decode_into(arriving.writer()).at(&args.input)?;
                let codes = arriving.into_vec();
                if let Some(format) = format {
                    return super::write_srgb8_ktx2(out, format, channels, (w, h), vec![codes]);
                }
                io::Srgb8 { width: w, height: h, channels, codes, source }.into_loaded()
            }
        }
    } else if whole {
        match io::read_keeping_srgb8(&args.input, &read)? {
            io::Decoded::Srgb8(src) => match super::srgb8_ktx2_format(encoding, src.channels, &src.source) {
                Some(format) => {
                    let (size, channels) = ((src.width, src.height), src.channels);
                    return super::write_srgb8_ktx2(out, format, channels, size, vec![src.codes]);
                }
                None => src.into_loaded(),
            },
            io::Decoded::Texture(loaded) => loaded,
        }
    } else {
        io::read(&args.input, &read)?
    };
    let t = &loaded.texture;
    let input = &args.input;
    let n_levels = t.levels.len();
    let (faces, layers) = (t.faces as usize, t.layers as usize);
    check_picks(t, input, args.level, args.face, args.layer)?;

    // each dimension is picked (one), split (a pattern), or kept in the file
    let split = |token| has_token(out, token);
    let level_sel: Vec<Option<usize>> = match args.level {
        Some(l) => vec![Some(l)],
        None if split(LEVEL) => (0..n_levels).map(Some).collect(),
        None => vec![None],
    };
    let face_sel: Vec<Option<usize>> = match args.face {
        Some(f) => vec![Some(f)],
        None if split(FACE_TOKEN) => (0..faces).map(Some).collect(),
        None => vec![None],
    };
    let layer_sel: Vec<Option<usize>> = match args.layer {
        Some(l) => vec![Some(l)],
        None if split(LAYER) => (0..layers).map(Some).collect(),
        None => vec![None],
    };
    let kept_levels = if level_sel[0].is_some() { 1 } else { n_levels };
    let kept_faces = if face_sel[0].is_some() { 1 } else { faces };
    let kept_layers = if layer_sel[0].is_some() { 1 } else { layers };
    let mut holds = vec![];
    if kept_levels > 1 && out_format == FileFormat::Png {
        holds.push(format!("{kept_levels} levels (pick one with --level N, or write each with {LEVEL} in -o)"));
    }
    if kept_faces > 1 && !matches!(out_format, FileFormat::Ktx2 | FileFormat::Dds) {
        holds.push(format!("6 faces (pick one with --face px, or write each with {FACE_TOKEN} in -o)"));
    }
    if kept_layers > 1 && !matches!(out_format, FileFormat::Ktx2 | FileFormat::Dds) {
        holds.push(format!("{kept_layers} layers (pick one with --layer N, or write each with {LAYER} in -o)"));
    }
    if !holds.is_empty() {
        let can = if out_format == FileFormat::Png { "one image" } else { "one 2D image and its levels" };
        return Err(Error::unsupported(format!(
            "the file holds {}; {} holds {can}",
            holds.join(" and "),
            out_format.name()
        ))
        .at(input)
        .into());
    }

    let mut jobs: Vec<(PathBuf, Texture)> = vec![];
    // nothing picked or split: the texture is written as it was read
    let as_read = [&level_sel, &face_sel, &layer_sel].iter().all(|s| s[..] == [None]);
    for &l in level_sel.iter().filter(|_| !as_read) {
        for &f in &face_sel {
            for &a in &layer_sel {
                let mut path = out.clone();
                if let Some(l) = l.filter(|_| split(LEVEL)) {
                    path = fill(&path, LEVEL, &l.to_string());
                }
                if let Some(f) = f.filter(|_| split(FACE_TOKEN)) {
                    path = fill(&path, FACE_TOKEN, args.face_names.names()[f]);
                }
                if let Some(a) = a.filter(|_| split(LAYER)) {
                    path = fill(&path, LAYER, &a.to_string());
                }
                jobs.push((path, select(t, l, f, a)));
            }
        }
    }
    if as_read {
        // (moved, not copied)
        jobs.push((out.clone(), loaded.texture));
    }
    for (path, _) in &jobs {
        super::check_output(path)?;
    }
    let encoding = choice.resolve(out_format, jobs[0].1.base(), &loaded.source);
    let mut outputs = Outputs::begin();
    for (path, tex) in &jobs {
        outputs.write(path, tex, encoding)?;
    }
    outputs.finish()
}

/// Refuse a --level / --face / --layer the file does not have.
pub(super) fn check_picks(
    t: &Texture,
    input: &std::path::Path,
    level: Option<usize>,
    face: Option<usize>,
    layer: Option<usize>,
) -> Result<(), CliError> {
    let n_levels = t.levels.len();
    let layers = t.layers as usize;
    if let Some(l) = level
        && l >= n_levels
    {
        let msg = format!("--level {l}: the file has {n_levels} level(s), 0 to {}", n_levels - 1);
        return Err(Error::invalid(msg).at(input).into());
    }
    if let Some(f) = face
        && t.faces != 6
    {
        return Err(Error::invalid(format!("--face {f}: the file is not a cube map")).at(input).into());
    }
    if let Some(l) = layer
        && l >= layers
    {
        let msg = format!("--layer {l}: the file has {layers} layer(s), 0 to {}", layers - 1);
        return Err(Error::invalid(msg).at(input).into());
    }
    Ok(())
}

/// The part of `t` at one level, face and layer (None: all of them).
pub(super) fn select(t: &Texture, level: Option<usize>, face: Option<usize>, layer: Option<usize>) -> Texture {
    let faces = t.faces as usize;
    let keep = |images: &Vec<Image>| -> Vec<Image> {
        images
            .iter()
            .enumerate()
            .filter(|(i, _)| face.is_none_or(|f| i % faces == f) && layer.is_none_or(|a| i / faces == a))
            .map(|(_, img)| img.clone())
            .collect()
    };
    let levels = match level {
        Some(l) => Levels::Singular(keep(&t.levels.as_slice()[l])),
        None => match &t.levels {
            Levels::Singular(images) => Levels::Singular(keep(images)),
            Levels::Mip(levels) => Levels::Mip(levels.iter().map(keep).collect()),
            Levels::Rip { x_count, y_count, levels } => {
                Levels::Rip { x_count: *x_count, y_count: *y_count, levels: levels.iter().map(keep).collect() }
            }
        },
    };
    Texture {
        faces: if face.is_some() { 1 } else { t.faces },
        layers: if layer.is_some() { 1 } else { t.layers },
        is_array: layer.is_none() && t.is_array,
        levels,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn select_picks_level_face_layer() {
        // 2 layers x 6 faces, 2 levels; texel value = 100 level + 10 layer + face
        let level = |l: u32| -> Vec<Image> {
            (0..12)
                .map(|i| Image::from_fn(4 >> l, 4 >> l, 1, |_, _, _| (100 * l + 10 * (i / 6) + i % 6) as f32))
                .collect()
        };
        let t = Texture { faces: 6, layers: 2, is_array: true, levels: Levels::Mip(vec![level(0), level(1)]) };
        let one = select(&t, Some(1), Some(4), Some(1));
        assert_eq!((one.faces, one.layers, one.is_array, one.levels.len()), (1, 1, false, 1));
        assert_eq!(one.base().data()[0], 114.0);
        assert_eq!(one.base().width(), 2);
        let faces = select(&t, None, None, Some(0));
        assert_eq!((faces.faces, faces.layers, faces.levels.len()), (6, 1, 2));
        assert_eq!(faces.levels.as_slice()[1][5].data()[0], 105.0);
    }
}
