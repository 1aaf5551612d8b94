//! OpenEXR through the `exr` crate: scanline and tiled files, half / float /
//! uint samples, single, MIPMAP and RIPMAP levels.
//!
//! # Reading
//! - **Which layer.** A file may hold several layers: parts of a multi-part
//!   file, and "legacy" layers inside one part whose channels share a
//!   `prefix.` (`diffuse.R`, `diffuse.G`, ...). A file with one layer reads
//!   that layer; otherwise the unnamed (default) layer wins if it holds colour
//!   (R,G,B or Y), else the only layer with R,G,B; if none of these decides,
//!   the read is refused with a line listing every layer's name and channels.
//! - **Which channels** (names match exactly, else ASCII case-insensitively):
//!   R,G,B(,A) -> RGB / RGBA; Y(,A) -> gray / gray+alpha (colour); R,G without
//!   B -> two channels of RG data (alpha `None`, semantic `Data`), or RGBA with
//!   B = 0 when A is present; a layer of exactly one channel (any name: `Z`,
//!   `R`, `mask`) -> one channel of `Data`. Other channels in the chosen layer
//!   (e.g. a `Z` beside R,G,B,A) are ignored; any other set is refused, naming
//!   the channels. Luminance/chroma images (RY, BY), subsampled channels and
//!   deep data are refused.
//! - **Samples.** half and float convert to f32 exactly; uint samples convert
//!   exactly up to 2^24 and the read is refused above (an ID that f32 cannot
//!   hold would silently change). `SourceInfo::encoding` is "half", "float",
//!   "uint", or for mixed types e.g. "mixed (R,G,B half; A float)";
//!   `bits_per_channel` is the widest type (16 for half, else 32).
//! - **Colour.** OpenEXR data is linear light by definition: the image is
//!   [`ColorSpace::Linear`] and `ReadOptions::assume` is ignored (an EXR that
//!   holds sRGB-encoded values breaks the format's own rule).
//! - **Alpha.** OpenEXR stores colour premultiplied by alpha, so images with
//!   an alpha channel come back [`AlphaMode::Premultiplied`].
//! - **Levels.** Every level is read: scanline and ONE_LEVEL tiled files give
//!   `Levels::Singular`, MIPMAP `Levels::Mip`, RIPMAP `Levels::Rip` (level
//!   (i, j) at `j * x_count + i`, as OpenEXR stores them). texforge's level
//!   sizes are ROUND_DOWN (max(1, n >> l)); a ROUND_UP file is read when its
//!   sizes are the same (power-of-two sides), and `encoding` then says
//!   "ROUND_UP levels"; otherwise it is refused with both size lists.
//! - **Sizes.** The data window is the image; its offset and the display
//!   window are not kept. `ReadOptions::limits` is checked from the header,
//!   before any pixel is decoded, on the base size and on the decoded f32
//!   bytes of all levels (and on the exr crate's own buffer of the part).
//! - **Bad files** (truncated, corrupt, empty) give `Error::Decode` naming the
//!   file. The exr crate can panic on some malformed inputs; the decode runs
//!   under `catch_unwind` (with the panic message silenced for those threads
//!   only) and a panic becomes a decode error. Blocks are decompressed on
//!   texforge's rayon pool (panics there propagate to the caller), not on the
//!   crate's own thread pool, where a panic would abort the process.
//!
//! # Writing
//! - One 2D image with its levels: a single level as scanlines, mip and rip
//!   chains as tiles (64 x 64, or the image's size rounded up to a power of
//!   two when smaller) in OpenEXR's own MIPMAP / RIPMAP level modes with
//!   ROUND_DOWN. OpenEXR stores full chains only, so the level structure must
//!   be complete and exact: mip level l is max(1, w >> l) x max(1, h >> l) with
//!   floor(log2(max(w, h))) + 1 levels, rip level (i, j) is max(1, w >> i) x
//!   max(1, h >> j). Cube maps and arrays (faces or layers > 1) are refused:
//!   KTX2 holds those. A one-layer "array" is written as a plain 2D image.
//! - Compression ZIP (deflate over 16 scanlines, or per tile) by default:
//!   lossless, the best general ratio for float as well as half data, fast to
//!   decode, and read by every OpenEXR implementation. PIZ (wavelet) wins on
//!   noisy half photographs but decodes slower and gains little on float or
//!   smooth data. [`set_exr_compression`](super::set_exr_compression) picks
//!   PIZ, RLE or none instead (all lossless).
//! - Channels by count: 1 -> Y; 2 -> Y,A (R,G when the image's alpha mode is
//!   `None`, i.e. RG data); 3 -> R,G,B; 4 -> R,G,B,A.
//! - Straight alpha is premultiplied on the way out (colour x alpha, rounded
//!   once in f32, then to half if asked), so the file follows the OpenEXR
//!   convention; premultiplied images are stored as they are. So a
//!   premultiplied or alpha-free image round-trips bit-exactly in float (and
//!   in half when its values are half-representable); a straight image comes
//!   back premultiplied, and dividing by alpha restores it exactly where the
//!   products are exact (alpha 1, or a power of two without underflow).
//! - half: finite values beyond +-65504 saturate to +-65504 instead of
//!   overflowing to infinity; others round to nearest even; NaN / Inf stay.
//!   A 4-channel image whose alpha mode is `None` is stored as it is.
//! - Line order INCREASING: the exr crate then writes blocks in file order
//!   whatever its threads do, so the bytes are the same on every run and
//!   thread count. Compression runs on the exr crate's own thread pool (all
//!   cores), or sequentially when texforge runs on one thread (`--threads 1`).

use std::cell::Cell;
use std::io::{Cursor, Seek, Write};
use std::panic::{self, AssertUnwindSafe};
use std::sync::Once;

use exr::block::UncompressedBlock;
use exr::block::chunk::Chunk;
use exr::block::reader::ChunksReader;
use exr::image::read::layers::{ChannelsReader, ReadChannels};
use exr::image::{AnyChannel, AnyChannels, Blocks, FlatSamples, Layer, RipMaps};
use exr::math::{RoundingMode, Vec2};
use exr::meta::attribute::{AttributeValue, LevelMode, SampleType, Text};
use exr::meta::header::{Header, LayerAttributes};
use exr::meta::{BlockDescription, compute_level_count, mip_map_levels, rip_map_levels};
use exr::prelude::{Compression, LineOrder, WritableImage, f16};
use rayon::prelude::*;

use super::{FileFormat, Loaded, ReadOptions, SourceInfo};
use crate::error::{Error, Result};
use crate::image::{AlphaMode, ColorSpace, Image, Levels, Semantic, Texture, full_chain_len, level_size};

/// Every integer up to 2^24 converts to f32 exactly; larger u32 samples are refused.
const F32_EXACT_INT: u32 = 1 << 24;

/// Compressed blocks decompressed per parallel batch, per worker thread (bounds
/// the memory held at once while keeping every thread busy).
const BLOCKS_PER_THREAD: usize = 4;

// ---------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------

/// Decode an OpenEXR file held in `bytes`. See the
/// module documentation for the layer, channel, alpha and level rules.
pub(crate) fn read(bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    if bytes.is_empty() {
        return Err(Error::decode("file is empty"));
    }
    match quietly(|| decode(bytes, opts)) {
        Ok(result) => result,
        Err(payload) => Err(Error::decode(format!(
            "malformed OpenEXR data (the exr decoder panicked: {})",
            panic_message(&*payload)
        ))),
    }
}

/// One candidate layer: a part of the file, or a `prefix.` group of channels within a part.
#[derive(Debug)]
struct LayerInfo {
    part: usize,
    /// Part name and channel prefix joined by '.'; empty for the default layer.
    name: String,
    /// (channel name without the prefix, index in the part's channel list).
    channels: Vec<(String, usize)>,
}

impl LayerInfo {
    fn describe(&self) -> String {
        let names: Vec<&str> = self.channels.iter().map(|(n, _)| n.as_str()).collect();
        let name = if self.name.is_empty() { "(default)" } else { &self.name };
        format!("'{name}' ({})", names.join(","))
    }

    /// The index of channel `name`: exact match first, then ASCII case-insensitive.
    fn find(&self, name: &str) -> Option<usize> {
        let exact = self.channels.iter().find(|(n, _)| n == name);
        exact.or_else(|| self.channels.iter().find(|(n, _)| n.eq_ignore_ascii_case(name))).map(|&(_, i)| i)
    }

    fn has_rgb(&self) -> bool {
        self.find("R").is_some() && self.find("G").is_some() && self.find("B").is_some()
    }

    fn has_colour(&self) -> bool {
        self.has_rgb() || self.find("Y").is_some()
    }
}

/// Every layer of the file, part by part, channel prefixes in order of appearance.
fn layers_of(headers: &[Header]) -> Vec<LayerInfo> {
    let mut layers: Vec<LayerInfo> = Vec::new();
    for (part, header) in headers.iter().enumerate() {
        let part_name = header.own_attributes.layer_name.as_ref().map(|t| t.to_string()).unwrap_or_default();
        let first = layers.len();
        for (index, channel) in header.channels.list.iter().enumerate() {
            let full = channel.name.to_string();
            let (prefix, base) = match full.rfind('.') {
                Some(dot) => (&full[..dot], &full[dot + 1..]),
                None => ("", full.as_str()),
            };
            let name = match (part_name.is_empty(), prefix.is_empty()) {
                (_, true) => part_name.clone(),
                (true, false) => prefix.to_string(),
                (false, false) => format!("{part_name}.{prefix}"),
            };
            match layers[first..].iter_mut().find(|l| l.name == name) {
                Some(layer) => layer.channels.push((base.to_string(), index)),
                None => layers.push(LayerInfo { part, name, channels: vec![(base.to_string(), index)] }),
            }
        }
    }
    layers
}

/// The layer to read, or a message listing them all.
fn choose_layer(layers: &[LayerInfo]) -> std::result::Result<usize, String> {
    if layers.len() == 1 {
        return Ok(0);
    }
    let defaults: Vec<usize> =
        (0..layers.len()).filter(|&i| layers[i].name.is_empty() && layers[i].has_colour()).collect();
    if defaults.len() == 1 {
        return Ok(defaults[0]);
    }
    let rgb: Vec<usize> = (0..layers.len()).filter(|&i| layers[i].has_rgb()).collect();
    if rgb.len() == 1 {
        return Ok(rgb[0]);
    }
    let list: Vec<String> = layers.iter().map(LayerInfo::describe).collect();
    Err(format!(
        "{} layers and no single default or RGB layer to pick: {}; texforge reads one layer (extract it first)",
        layers.len(),
        list.join(", ")
    ))
}

/// Which file channels make the image's channels, and what they mean.
#[derive(Debug)]
struct ChannelMap {
    /// Per image channel: the part's channel index, or None for a constant 0.
    sources: Vec<Option<usize>>,
    alpha: AlphaMode,
    semantic: Semantic,
}

fn map_channels(layer: &LayerInfo) -> Option<ChannelMap> {
    let (r, g, b, a, y) = (layer.find("R"), layer.find("G"), layer.find("B"), layer.find("A"), layer.find("Y"));
    let premultiplied = if a.is_some() { AlphaMode::Premultiplied } else { AlphaMode::None };
    let colour =
        |sources: Vec<Option<usize>>| Some(ChannelMap { sources, alpha: premultiplied, semantic: Semantic::Color });
    match (r, g, b, y) {
        (Some(r), Some(g), Some(b), _) => colour([Some(r), Some(g), Some(b)].into_iter().chain(a.map(Some)).collect()),
        (_, _, _, Some(y)) => colour([Some(y)].into_iter().chain(a.map(Some)).collect()),
        (Some(r), Some(g), None, None) => match a {
            Some(a) => colour(vec![Some(r), Some(g), None, Some(a)]),
            None => {
                Some(ChannelMap { sources: vec![Some(r), Some(g)], alpha: AlphaMode::None, semantic: Semantic::Data })
            }
        },
        _ if layer.channels.len() == 1 => Some(ChannelMap {
            sources: vec![Some(layer.channels[0].1)],
            alpha: AlphaMode::None,
            semantic: Semantic::Data,
        }),
        _ => None,
    }
}

/// The level structure of a part, in OpenEXR's storage order.
#[derive(Debug, Clone, PartialEq)]
struct Geometry {
    mode: LevelMode,
    round_up: bool,
    /// Rip level counts (1 x n for mip chains, 1 x 1 for a single level).
    x_count: usize,
    y_count: usize,
    sizes: Vec<(usize, usize)>,
}

fn geometry(header: &Header) -> Geometry {
    let size = header.layer_size;
    let single =
        Geometry { mode: LevelMode::Singular, round_up: false, x_count: 1, y_count: 1, sizes: vec![(size.0, size.1)] };
    let BlockDescription::Tiles(tiles) = header.blocks else { return single };
    let round = tiles.rounding_mode;
    let round_up = round == RoundingMode::Up;
    match tiles.level_mode {
        LevelMode::Singular => single,
        LevelMode::MipMap => {
            let sizes: Vec<_> = mip_map_levels(round, size).map(|(_, s)| (s.0, s.1)).collect();
            Geometry { mode: LevelMode::MipMap, round_up, x_count: 1, y_count: sizes.len(), sizes }
        }
        LevelMode::RipMap => Geometry {
            mode: LevelMode::RipMap,
            round_up,
            x_count: compute_level_count(round, size.0),
            y_count: compute_level_count(round, size.1),
            sizes: rip_map_levels(round, size).map(|(_, s)| (s.0, s.1)).collect(),
        },
    }
}

/// The same structure with texforge's ROUND_DOWN sizes.
fn round_down_sizes(g: &Geometry, w: usize, h: usize) -> Vec<(usize, usize)> {
    let (w32, h32) = (w as u32, h as u32);
    let size = |i: u32, j: u32| (level_size(w32, i) as usize, level_size(h32, j) as usize);
    match g.mode {
        LevelMode::Singular => vec![(w, h)],
        LevelMode::MipMap => (0..full_chain_len(w32, h32)).map(|l| size(l, l)).collect(),
        LevelMode::RipMap => {
            (0..full_chain_len(1, h32)).flat_map(|j| (0..full_chain_len(w32, 1)).map(move |i| size(i, j))).collect()
        }
    }
}

fn sizes_text(sizes: &[(usize, usize)]) -> String {
    let shown: Vec<String> = sizes.iter().take(6).map(|(w, h)| format!("{w}x{h}")).collect();
    if sizes.len() > 6 { format!("{}, ...", shown.join(", ")) } else { shown.join(", ") }
}

fn exr_error(e: exr::error::Error) -> Error {
    match e {
        exr::error::Error::NotSupported(what) => Error::unsupported(format!("OpenEXR feature: {what}")),
        exr::error::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::decode("truncated OpenEXR file (unexpected end of data)")
        }
        other => Error::decode(format!("OpenEXR: {other}")),
    }
}

fn type_name(t: SampleType) -> &'static str {
    match t {
        SampleType::F16 => "half",
        SampleType::F32 => "float",
        SampleType::U32 => "uint",
    }
}

/// How the chosen channels are stored, for `info`: "half", or "mixed (R,G half; A float)", and the level rounding.
fn storage_description(types: &[(String, SampleType)], geo: &Geometry) -> String {
    let mut encoding = if types.iter().all(|(_, t)| *t == types[0].1) {
        type_name(types[0].1).to_string()
    } else {
        let mut groups: Vec<(Vec<&str>, SampleType)> = Vec::new();
        for (name, t) in types {
            match groups.iter_mut().find(|(_, g)| g == t) {
                Some((names, _)) => names.push(name),
                None => groups.push((vec![name], *t)),
            }
        }
        let parts: Vec<String> = groups.iter().map(|(n, t)| format!("{} {}", n.join(","), type_name(*t))).collect();
        format!("mixed ({})", parts.join("; "))
    };
    if geo.round_up && geo.mode != LevelMode::Singular {
        encoding.push_str(", ROUND_UP levels");
    }
    encoding
}

fn decode(bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let reader = exr::block::read(Cursor::new(bytes), false).map_err(exr_error)?;
    let headers = reader.headers().to_vec();
    let layers = layers_of(&headers);
    if layers.is_empty() {
        return Err(Error::decode("OpenEXR file has no channels"));
    }
    let chosen = &layers[choose_layer(&layers).map_err(Error::unsupported)?];
    if chosen.find("RY").is_some() || chosen.find("BY").is_some() {
        // taking Y alone would silently drop the colour
        return Err(Error::unsupported(format!("layer {}: luminance/chroma (Y, RY, BY) images", chosen.describe())));
    }
    let map = map_channels(chosen).ok_or_else(|| {
        Error::unsupported(format!(
            "layer {}: texforge reads R,G,B(,A), Y(,A), R,G, or a single channel",
            chosen.describe()
        ))
    })?;
    let part = chosen.part;
    let header = &headers[part];
    if header.deep {
        return Err(Error::unsupported("deep OpenEXR data (several samples per texel)"));
    }
    if let Some(c) = header.channels.list.iter().find(|c| c.sampling != Vec2(1, 1)) {
        return Err(Error::unsupported(format!(
            "channel '{}' is subsampled {}x{} (luminance/chroma images)",
            c.name, c.sampling.0, c.sampling.1
        )));
    }

    // sizes and limits, from the header only
    let (w, h) = (header.layer_size.0 as u64, header.layer_size.1 as u64);
    opts.limits.check(w, h, 0)?;
    let geo = geometry(header);
    let texels: u64 = geo.sizes.iter().map(|&(w, h)| w as u64 * h as u64).sum();
    opts.limits.check(w, h, texels * map.sources.len() as u64 * 4)?;
    let native: u64 =
        header.channels.list.iter().map(|c| c.sample_type.bytes_per_sample() as u64).sum::<u64>() * texels;
    opts.limits.check(w, h, native)?;
    if geo.round_up && geo.sizes != round_down_sizes(&geo, w as usize, h as usize) {
        return Err(Error::unsupported(format!(
            "ROUND_UP levels ({}) differ from texforge's ROUND_DOWN levels ({})",
            sizes_text(&geo.sizes),
            sizes_text(&round_down_sizes(&geo, w as usize, h as usize))
        )));
    }

    // decompress the chosen part's blocks in parallel batches, insert them in file order
    let spec = exr::prelude::read().no_deep_data().all_resolution_levels().all_channels();
    let mut collector = spec.create_channels_reader(header).map_err(exr_error)?;
    let mut chunks = reader.filter_chunks(false, |_, _, block| block.layer == part).map_err(exr_error)?;
    let meta = chunks.meta_data().clone();
    let batch_len = BLOCKS_PER_THREAD * rayon::current_num_threads().max(1);
    loop {
        let batch: Vec<Chunk> =
            chunks.by_ref().take(batch_len).collect::<exr::error::Result<_>>().map_err(exr_error)?;
        if batch.is_empty() {
            break;
        }
        let blocks: Vec<exr::error::Result<UncompressedBlock>> = batch
            .into_par_iter()
            .map(|chunk| quiet_thread(|| UncompressedBlock::decompress_chunk(chunk, &meta, false)))
            .collect();
        for block in blocks {
            let block = block.map_err(exr_error)?;
            collector.read_block(header, block).map_err(exr_error)?;
        }
    }
    let channels = collector.into_channels();

    // interleave the chosen channels, level by level
    let mut sample_levels: Vec<Option<&[FlatSamples]>> = Vec::with_capacity(map.sources.len());
    for source in &map.sources {
        sample_levels.push(match source {
            None => None,
            Some(i) => {
                let name = &header.channels.list[*i].name;
                let channel = channels
                    .list
                    .iter()
                    .find(|c| &c.name == name)
                    .ok_or_else(|| Error::decode(format!("channel '{name}' missing from the decoded data")))?;
                Some(channel.sample_data.levels_as_slice())
            }
        });
    }
    let c = map.sources.len();
    let mut images = Vec::with_capacity(geo.sizes.len());
    for (level, &(lw, lh)) in geo.sizes.iter().enumerate() {
        let n = lw * lh;
        let mut planes: Vec<Option<&FlatSamples>> = Vec::with_capacity(c);
        for (ch, levels) in sample_levels.iter().enumerate() {
            let Some(levels) = levels else {
                planes.push(None);
                continue;
            };
            let samples = levels.get(level).ok_or_else(|| Error::decode(format!("level {level} is missing")))?;
            if samples.len() != n {
                return Err(Error::decode(format!(
                    "level {level} holds {} samples, its size {lw}x{lh} needs {n}",
                    samples.len()
                )));
            }
            if let FlatSamples::U32(v) = samples
                && let Some(&big) = v.iter().find(|&&s| s > F32_EXACT_INT)
            {
                let name = &header.channels.list[map.sources[ch].expect("source")].name;
                return Err(Error::unsupported(format!(
                    "uint channel '{name}' holds {big}, above 2^24: f32 cannot hold it exactly"
                )));
            }
            planes.push(Some(samples));
        }
        let data = interleave(&planes, lw, lh);
        let mut image = Image::from_vec(lw as u32, lh as u32, c as u8, data);
        image.color_space = ColorSpace::Linear;
        image.alpha = map.alpha;
        image.semantic = map.semantic;
        images.push(vec![image]);
    }
    let levels = match geo.mode {
        LevelMode::Singular => Levels::Singular(images.pop().expect("one level")),
        LevelMode::MipMap => Levels::Mip(images),
        LevelMode::RipMap => Levels::Rip { x_count: geo.x_count, y_count: geo.y_count, levels: images },
    };

    // how the samples were stored
    let types: Vec<(String, SampleType)> = map
        .sources
        .iter()
        .flatten()
        .map(|&i| {
            let ch = &header.channels.list[i];
            (ch.name.to_string(), ch.sample_type)
        })
        .collect();
    let encoding = storage_description(&types, &geo);
    let bits = if types.iter().all(|(_, t)| *t == SampleType::F16) { 16 } else { 32 };
    let float = types.iter().any(|(_, t)| *t != SampleType::U32);
    let source = SourceInfo {
        format: FileFormat::Exr,
        encoding,
        bits_per_channel: bits,
        float,
        color_space: ColorSpace::Linear,
        color_source: None,
    };
    let texture = Texture { faces: 1, layers: 1, is_array: false, levels };
    Ok(Loaded { texture, source })
}

/// Interleave planar channels (None: a constant 0) into `lw * lh` texels,
/// row by row in parallel (each output value depends on one input only).
fn interleave(planes: &[Option<&FlatSamples>], lw: usize, lh: usize) -> Vec<f32> {
    use half::slice::HalfFloatSliceExt;
    let c = planes.len();
    let mut data = vec![0.0f32; lw * lh * c];
    data.par_chunks_mut(lw * c).enumerate().for_each(|(y, row)| {
        let mut line = vec![0.0f32; lw];
        for (ch, plane) in planes.iter().enumerate() {
            let Some(plane) = plane else { continue };
            let span = y * lw..(y + 1) * lw;
            match plane {
                FlatSamples::F16(v) => v[span].convert_to_f32_slice(&mut line),
                FlatSamples::F32(v) => line.copy_from_slice(&v[span]),
                FlatSamples::U32(v) => line.iter_mut().zip(&v[span]).for_each(|(d, s)| *d = *s as f32),
            }
            for (px, v) in row.chunks_exact_mut(c).zip(&line) {
                px[ch] = *v;
            }
        }
    });
    data
}

// ---------------------------------------------------------------------------
// Panics of the exr decoder on malformed input
// ---------------------------------------------------------------------------

thread_local! {
    /// True while this thread runs exr decoding code whose panics are caught.
    static QUIET: Cell<bool> = const { Cell::new(false) };
}

/// Install (once) a panic hook that stays silent on threads inside [`quiet_thread`]
/// and defers to the previous hook everywhere else.
fn install_hook() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            if !QUIET.with(Cell::get) {
                previous(info);
            }
        }));
    });
}

/// Run `f` with this thread's panic message silenced (the panic still unwinds).
fn quiet_thread<T>(f: impl FnOnce() -> T) -> T {
    struct Restore(bool);
    impl Drop for Restore {
        fn drop(&mut self) {
            QUIET.with(|q| q.set(self.0));
        }
    }
    let _restore = Restore(QUIET.with(|q| q.replace(true)));
    f()
}

/// Run `f`, turning a panic into `Err` without printing it.
fn quietly<T>(f: impl FnOnce() -> T) -> std::thread::Result<T> {
    install_hook();
    panic::catch_unwind(AssertUnwindSafe(|| quiet_thread(f)))
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    let text = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_string());
    // one line, and short: the crate's assertion messages carry debug dumps
    let line: String = text.replace('\n', " ").chars().take(160).collect();
    line
}

// ---------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------

/// Encode `texture` as OpenEXR into `w`. See the module documentation for the
/// rules. `metadata` pairs become text attributes of the layer.
pub(crate) fn write_to<W: Write + Seek>(w: W, texture: &Texture, half: bool, metadata: &[(&str, &str)]) -> Result<()> {
    let image = build(texture, half, metadata)?;
    let writer = image.write();
    let writer = if rayon::current_num_threads() == 1 { writer.non_parallel() } else { writer };
    writer.to_buffered(w).map_err(|e| match e {
        exr::error::Error::Io(io) => Error::Io(io),
        other => Error::encode(format!("OpenEXR: {other}")),
    })
}

type ExrImage = exr::image::Image<Layer<AnyChannels<exr::image::Levels<FlatSamples>>>>;

/// Check the texture's structure and lay it out as exr channels and levels.
fn build(texture: &Texture, half: bool, metadata: &[(&str, &str)]) -> Result<ExrImage> {
    if texture.faces != 1 || texture.layers != 1 {
        return Err(Error::unsupported(format!(
            "OpenEXR holds one 2D image and its levels, this texture has {} face(s) x {} layer(s): write cube maps and arrays as KTX2 (.ktx2)",
            texture.faces, texture.layers
        )));
    }
    let levels = texture.levels.as_slice();
    if levels.is_empty() {
        return Err(Error::invalid("texture has no levels"));
    }
    if let Some((l, level)) = levels.iter().enumerate().find(|(_, level)| level.len() != 1) {
        return Err(Error::invalid(format!("level {l} holds {} images, one expected", level.len())));
    }
    let images: Vec<&Image> = levels.iter().map(|level| &level[0]).collect();
    let base = images[0];
    let (w, h, c) = (base.width(), base.height(), base.channels());
    if w == 0 || h == 0 {
        return Err(Error::invalid(format!("image is {w}x{h}: zero-sized images hold no texels")));
    }
    if let Some((l, img)) = images.iter().enumerate().find(|(_, img)| img.channels() != c) {
        return Err(Error::invalid(format!("level {l} has {} channels, the base level {c}", img.channels())));
    }

    // the level structure OpenEXR implies for this size (ROUND_DOWN, full chains)
    let (expected, x_count, y_count): (Vec<(u32, u32)>, usize, usize) = match &texture.levels {
        Levels::Singular(_) => (vec![(w, h)], 1, 1),
        Levels::Mip(_) => {
            let n = full_chain_len(w, h);
            if levels.len() != n as usize {
                return Err(Error::unsupported(format!(
                    "OpenEXR MIPMAP files hold the full chain ({n} levels for {w}x{h}), this texture has {}: write the full chain, or KTX2 for a partial one",
                    levels.len()
                )));
            }
            ((0..n).map(|l| (level_size(w, l), level_size(h, l))).collect(), 1, n as usize)
        }
        Levels::Rip { x_count, y_count, .. } => {
            let (nx, ny) = (full_chain_len(w, 1) as usize, full_chain_len(1, h) as usize);
            if (*x_count, *y_count) != (nx, ny) || levels.len() != nx * ny {
                return Err(Error::unsupported(format!(
                    "OpenEXR RIPMAP files hold all {nx} x {ny} levels for {w}x{h}, this texture has {x_count} x {y_count} ({} images)",
                    levels.len()
                )));
            }
            let sizes = (0..ny as u32)
                .flat_map(|j| (0..nx as u32).map(move |i| (level_size(w, i), level_size(h, j))))
                .collect();
            (sizes, nx, ny)
        }
    };
    for (l, (img, &(ew, eh))) in images.iter().zip(&expected).enumerate() {
        if (img.width(), img.height()) != (ew, eh) {
            return Err(Error::invalid(format!(
                "level {l} is {}x{}, expected {ew}x{eh} (max(1, size >> level))",
                img.width(),
                img.height()
            )));
        }
    }

    let names: &[&str] = match c {
        1 => &["Y"],
        2 if base.alpha == AlphaMode::None => &["R", "G"],
        2 => &["Y", "A"],
        3 => &["R", "G", "B"],
        _ => &["R", "G", "B", "A"],
    };
    // per image channel, its samples at every level (each level premultiplied by its own alpha mode)
    let mut planes: Vec<Vec<FlatSamples>> = (0..c).map(|_| Vec::with_capacity(images.len())).collect();
    for img in &images {
        let premultiply = img.has_alpha() && img.alpha == AlphaMode::Straight;
        for (ch, plane) in planes.iter_mut().enumerate() {
            plane.push(channel_samples(img, ch, premultiply, half));
        }
    }
    let list = planes
        .into_iter()
        .zip(names)
        .map(|(levels, name)| {
            let data = match &texture.levels {
                Levels::Singular(_) => exr::image::Levels::Singular(levels.into_iter().next().expect("one level")),
                Levels::Mip(_) => exr::image::Levels::Mip { rounding_mode: RoundingMode::Down, level_data: levels },
                Levels::Rip { .. } => exr::image::Levels::Rip {
                    rounding_mode: RoundingMode::Down,
                    level_data: RipMaps { map_data: levels, level_count: Vec2(x_count, y_count) },
                },
            };
            AnyChannel::new(*name, data)
        })
        .collect();
    let blocks = match texture.levels {
        Levels::Singular(_) => Blocks::ScanLines,
        _ => {
            let tile = (w.max(h).next_power_of_two() as usize).min(64);
            Blocks::Tiles(Vec2(tile, tile))
        }
    };
    let compression = match super::exr_compression() {
        super::ExrCompression::Zip => Compression::ZIP16,
        super::ExrCompression::Piz => Compression::PIZ,
        super::ExrCompression::Rle => Compression::RLE,
        super::ExrCompression::None => Compression::Uncompressed,
    };
    let encoding = exr::image::Encoding { compression, blocks, line_order: LineOrder::Increasing };
    let mut attributes = LayerAttributes { software_name: Some("texforge".into()), ..Default::default() };
    for (key, value) in metadata {
        attributes.other.insert(Text::from(*key), AttributeValue::Text(Text::from(*value)));
    }
    let layer = Layer::new(Vec2(w as usize, h as usize), attributes, encoding, AnyChannels::sort(list));
    Ok(exr::image::Image::from_layer(layer))
}

/// Channel `ch` of `img` as planar samples; colour premultiplied by the last
/// (alpha) channel when `premultiply`.
fn channel_samples(img: &Image, ch: usize, premultiply: bool, half: bool) -> FlatSamples {
    let c = img.channels();
    let scale = premultiply && ch != c - 1;
    let values: Vec<f32> =
        img.data().chunks_exact(c).map(|px| if scale { px[ch] * px[c - 1] } else { px[ch] }).collect();
    if half {
        let mut halves = vec![f16::ZERO; values.len()];
        super::halves_saturating(&values, &mut halves);
        FlatSamples::F16(halves)
    } else {
        FlatSamples::F32(values)
    }
}

/// f32 -> half, saturating finite values at +-65504 instead of overflowing to infinity.
#[cfg(test)]
fn to_half(v: f32) -> f16 {
    f16::from_bits(super::half_saturating(v))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(part: usize, name: &str, channels: &[&str]) -> LayerInfo {
        let channels = channels.iter().enumerate().map(|(i, c)| (c.to_string(), i)).collect();
        LayerInfo { part, name: name.to_string(), channels }
    }

    #[test]
    fn the_default_colour_layer_wins_then_the_only_rgb_one() {
        let single = [layer(0, "depth", &["Z"])];
        assert_eq!(choose_layer(&single), Ok(0));
        let with_default = [layer(0, "", &["A", "Y"]), layer(0, "normal", &["B", "G", "R"])];
        assert_eq!(choose_layer(&with_default), Ok(0));
        // a default layer without colour does not decide; the only RGB layer does
        let depth_default = [layer(0, "", &["Z"]), layer(1, "beauty", &["A", "B", "G", "R"])];
        assert_eq!(choose_layer(&depth_default), Ok(1));
        let stereo = [layer(0, "left", &["B", "G", "R"]), layer(1, "right", &["B", "G", "R"])];
        let msg = choose_layer(&stereo).unwrap_err();
        assert!(msg.contains("'left' (B,G,R), 'right' (B,G,R)"), "{msg}");
        let two_defaults = [layer(0, "", &["B", "G", "R"]), layer(1, "", &["B", "G", "R"])];
        assert!(choose_layer(&two_defaults).unwrap_err().contains("'(default)' (B,G,R), '(default)' (B,G,R)"));
    }

    #[test]
    fn channel_sets_map_to_image_channels() {
        let m = map_channels(&layer(0, "", &["A", "B", "G", "R"])).unwrap();
        assert_eq!(m.sources, [Some(3), Some(2), Some(1), Some(0)]);
        assert_eq!((m.alpha, m.semantic), (AlphaMode::Premultiplied, Semantic::Color));
        let m = map_channels(&layer(0, "", &["B", "G", "R", "Z"])).unwrap();
        assert_eq!((m.sources, m.alpha), (vec![Some(2), Some(1), Some(0)], AlphaMode::None));
        let m = map_channels(&layer(0, "", &["a", "y"])).unwrap(); // case-insensitive fallback
        assert_eq!(m.sources, [Some(1), Some(0)]);
        let m = map_channels(&layer(0, "", &["G", "R"])).unwrap();
        assert_eq!((m.sources, m.alpha, m.semantic), (vec![Some(1), Some(0)], AlphaMode::None, Semantic::Data));
        let m = map_channels(&layer(0, "", &["A", "G", "R"])).unwrap();
        assert_eq!(m.sources, [Some(2), Some(1), None, Some(0)]);
        let m = map_channels(&layer(0, "", &["Z"])).unwrap();
        assert_eq!((m.sources, m.semantic), (vec![Some(0)], Semantic::Data));
        assert!(map_channels(&layer(0, "", &["U", "V"])).is_none());
        assert!(map_channels(&layer(0, "", &["A", "R"])).is_none());
    }

    #[test]
    fn half_conversion_saturates_and_keeps_non_finite() {
        assert_eq!(to_half(1e6).to_f32(), 65504.0);
        assert_eq!(to_half(-65536.0).to_f32(), -65504.0);
        assert_eq!(to_half(65504.0).to_bits(), 0x7bff);
        assert_eq!(to_half(f32::INFINITY).to_f32(), f32::INFINITY);
        assert!(to_half(f32::NAN).is_nan());
        // the smallest half denormal, 2^-24, and half of it (a tie: rounds to even, 0)
        assert_eq!(to_half(2f32.powi(-24)).to_bits(), 1);
        assert_eq!(to_half(2f32.powi(-25)).to_bits(), 0);
    }

    #[test]
    fn round_down_sizes_follow_the_texture_conventions() {
        let g = |mode| Geometry { mode, round_up: true, x_count: 0, y_count: 0, sizes: vec![] };
        assert_eq!(
            round_down_sizes(&g(LevelMode::MipMap), 37, 20),
            [(37, 20), (18, 10), (9, 5), (4, 2), (2, 1), (1, 1)]
        );
        let rip = round_down_sizes(&g(LevelMode::RipMap), 5, 3);
        assert_eq!(rip, [(5, 3), (2, 3), (1, 3), (5, 1), (2, 1), (1, 1)]);
        // the exr crate agrees for ROUND_DOWN
        let exr: Vec<_> = rip_map_levels(RoundingMode::Down, Vec2(5, 3)).map(|(_, s)| (s.0, s.1)).collect();
        assert_eq!(exr, rip);
    }

    #[test]
    fn panics_become_errors_also_from_worker_threads() {
        let r = quietly(|| -> u32 { panic!("boom\nsecond line") });
        assert_eq!(panic_message(&*r.unwrap_err()), "boom second line");
        let r = quietly(|| {
            (0..64).into_par_iter().map(|i| quiet_thread(|| if i == 37 { panic!("worker") } else { i })).sum::<i32>()
        });
        assert_eq!(panic_message(&*r.unwrap_err()), "worker");
        assert_eq!(quietly(|| 5).unwrap(), 5);
        assert!(!QUIET.with(Cell::get), "the flag is restored");
    }
}
