//! The KTX2 reader: the header checked against the limits and the layout
//! rules, then every level, face and layer decoded to linear f32; and the
//! header summary that `info` shows for files whose texels are not decoded.

use ktx2::dfd::DataFormatFlags;
use ktx2::{Format, Header, LevelIndex};
use rayon::prelude::*;

use super::format::{
    PARALLEL_SAMPLES, Samples, decode_row, from_vk, level_alignment, samples, source_info, stored_levels,
    texel_block_size,
};
use crate::error::{Error, Result};
use crate::image::{AlphaMode, ColorSpace, Image, Semantic, Texture, full_chain_len, level_size};
use crate::io::{FileFormat, Loaded, PixelFormat, ReadOptions};

fn describe_vk(value: u32) -> String {
    match Format::new(value) {
        Some(f) => format!("{f:?} ({value})"),
        None => "UNDEFINED (0)".to_string(),
    }
}

/// The name `ktx info` gives a Data Format Descriptor colour model.
fn color_model_name(model: u8) -> String {
    let name = match model {
        0 => "KHR_DF_MODEL_UNSPECIFIED",
        1 => "KHR_DF_MODEL_RGBSDA",
        2 => "KHR_DF_MODEL_YUVSDA",
        128 => "KHR_DF_MODEL_BC1A",
        129 => "KHR_DF_MODEL_BC2",
        130 => "KHR_DF_MODEL_BC3",
        131 => "KHR_DF_MODEL_BC4",
        132 => "KHR_DF_MODEL_BC5",
        133 => "KHR_DF_MODEL_BC6H",
        134 => "KHR_DF_MODEL_BC7",
        160 => "KHR_DF_MODEL_ETC1",
        161 => "KHR_DF_MODEL_ETC2",
        162 => "KHR_DF_MODEL_ASTC",
        163 => "KHR_DF_MODEL_ETC1S",
        164 => "KHR_DF_MODEL_PVRTC",
        165 => "KHR_DF_MODEL_PVRTC2",
        166 => "KHR_DF_MODEL_UASTC",
        _ => return format!("colour model {model}"),
    };
    format!("{name} ({model})")
}

/// The name `ktx info` gives a supercompression scheme.
fn supercompression_name(scheme: u32) -> String {
    let name = match scheme {
        0 => "KTX_SS_NONE",
        1 => "KTX_SS_BASIS_LZ",
        2 => "KTX_SS_ZSTD",
        3 => "KTX_SS_ZLIB",
        _ => return format!("scheme {scheme}"),
    };
    format!("{name} ({scheme})")
}

/// What a KTX2 header says, read from the raw bytes: enough for `info` to
/// describe files whose texels texforge does not decode (block-compressed,
/// supercompressed, UASTC, integer formats).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct HeaderSummary {
    /// The vkFormat by name, e.g. "VK_FORMAT_BC7_UNORM_BLOCK (145)"; for
    /// VK_FORMAT_UNDEFINED with the DFD's colour model, e.g.
    /// "VK_FORMAT_UNDEFINED (0), KHR_DF_MODEL_UASTC (166)".
    pub encoding: String,
    pub width: u32,
    pub height: u32,
    pub depth: u32,
    pub layers: u32,
    pub faces: u32,
    pub levels: u32,
    /// e.g. "KTX_SS_ZSTD (2)".
    pub supercompression: String,
}

/// The header of a KTX2 file, or None when even the header is cut off.
#[must_use]
pub fn header_summary(bytes: &[u8]) -> Option<HeaderSummary> {
    if bytes.len() < Header::LENGTH || !bytes.starts_with(&[0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB]) {
        return None;
    }
    let u32_at = |i: usize| u32::from_le_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    let vk = u32_at(12);
    let format = match Format::new(vk) {
        Some(f) => format!("VK_FORMAT_{f:?} ({vk})"),
        None => {
            // the DFD's first Basic block: u32 total size, two u32 words, then the colour model byte
            let dfd = u32_at(48) as usize;
            match bytes.get(dfd + 12) {
                Some(&model) => format!("VK_FORMAT_UNDEFINED ({vk}), {}", color_model_name(model)),
                None => format!("VK_FORMAT_UNDEFINED ({vk})"),
            }
        }
    };
    Some(HeaderSummary {
        encoding: format,
        width: u32_at(20),
        height: u32_at(24),
        depth: u32_at(28),
        layers: u32_at(32),
        faces: u32_at(36),
        levels: u32_at(40),
        supercompression: supercompression_name(u32_at(44)),
    })
}

/// Each level's byteOffset must be where the KTX 2.0 layout puts it (as
/// `ktx validate` checks, errors 4003 and 4004): the first (smallest) level
/// right after the last metadata section, rounded up to lcm(texel block size,
/// 4), every larger level after the one before it, rounded up the same way.
/// Data at any other offset would be decoded from shifted bytes.
fn check_level_offsets(
    header: &Header,
    bytes: &[u8],
    format: PixelFormat,
    level_count: u32,
    images: u64,
) -> std::result::Result<(), String> {
    let align = level_alignment(format) as u64;
    let index_end = (Header::LENGTH + level_count as usize * LevelIndex::LENGTH) as u64;
    let ix = &header.index;
    let sections_end = if ix.sgd_byte_length != 0 {
        ix.sgd_byte_offset.saturating_add(ix.sgd_byte_length)
    } else if ix.kvd_byte_length != 0 {
        ix.kvd_byte_offset as u64 + ix.kvd_byte_length as u64
    } else if ix.dfd_byte_length != 0 {
        ix.dfd_byte_offset as u64 + ix.dfd_byte_length as u64
    } else {
        index_end
    };
    let (width, height) = (header.pixel_width, header.pixel_height.max(1));
    let mut expected = sections_end.next_multiple_of(align);
    for l in (0..level_count).rev() {
        let at = Header::LENGTH + l as usize * LevelIndex::LENGTH;
        let Some(entry) = bytes.get(at..at + 8) else { return Ok(()) }; // the crate reports the truncation
        let offset = u64::from_le_bytes(entry.try_into().expect("8 bytes"));
        if offset % align != 0 {
            return Err(format!(
                "level {l} byteOffset {offset} is not a multiple of lcm(texel block size, 4) = {align} (expected {expected})"
            ));
        }
        if offset != expected {
            return Err(format!("level {l} byteOffset {offset} is not where the KTX2 layout puts it ({expected})"));
        }
        let bytes = super::format::image_bytes(format, level_size(width, l).into(), level_size(height, l).into());
        expected = expected.saturating_add(bytes.saturating_mul(images)).next_multiple_of(align);
    }
    Ok(())
}

/// Walk the DFD blocks the way `ktx2::Reader::new` will, and refuse a Basic
/// block with a texel block dimension byte of 255: the crate (0.5.0) adds 1 to
/// it in a `u8` and panics. Everything else malformed is left to the crate,
/// which reports it as an error.
fn precheck_dfd(bytes: &[u8]) -> std::result::Result<(), String> {
    let u32_at = |b: &[u8], i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    if bytes.len() < Header::LENGTH {
        return Ok(());
    }
    let (offset, length) = (u32_at(bytes, 48) as usize, u32_at(bytes, 52) as usize);
    let Some(end) = offset.checked_add(length) else { return Ok(()) };
    if length < 4 || end >= bytes.len() {
        return Ok(());
    }
    let mut data = &bytes[offset + 4..end];
    while data.len() >= 8 {
        let first = u32_at(data, 0);
        let (vendor, kind) = (first & 0x1ffff, first >> 17);
        let version = u16::from_le_bytes([data[4], data[5]]);
        let size = u16::from_le_bytes([data[6], data[7]]) as usize;
        if size == 0 || size > data.len() {
            break;
        }
        if (vendor, kind, version) == (0, 0, 2) && size >= 16 && data[12..16].contains(&255) {
            return Err("data format descriptor has a texel block dimension of 256 (corrupt)".to_string());
        }
        data = &data[size..];
    }
    Ok(())
}

/// (flip x, flip y) to bring a file's `KTXorientation` to "rd"; a missing or
/// malformed key means the default "rd".
fn orientation_flips<D: AsRef<[u8]>>(reader: &ktx2::Reader<D>) -> (bool, bool) {
    let Some((_, value)) = reader.key_value_data().find(|(k, _)| *k == "KTXorientation") else {
        return (false, false);
    };
    let value = value.strip_suffix(&[0]).unwrap_or(value);
    match value {
        [x, y, ..] if matches!(x, b'r' | b'l') && matches!(y, b'd' | b'u') => (*x == b'l', *y == b'u'),
        _ => (false, false),
    }
}

/// Our images have row 0 at the top, x to the right ("rd"); the levels of a
/// 2D file that declares another orientation are flipped into it. (Cube
/// faces have a fixed orientation in KTX2, whatever the key says.)
fn orient<D: AsRef<[u8]>>(levels: &mut [Vec<Image>], reader: &ktx2::Reader<D>, faces: u32) {
    if faces != 1 {
        return;
    }
    let (flip_x, flip_y) = orientation_flips(reader);
    if flip_x || flip_y {
        levels.iter_mut().flatten().for_each(|img| flip(img, flip_x, flip_y));
    }
}

fn flip(img: &mut Image, flip_x: bool, flip_y: bool) {
    let (w, h, c) = (img.width() as usize, img.height() as usize, img.channels());
    let data = img.data_mut();
    if flip_y {
        for y in 0..h / 2 {
            let (top, bottom) = data.split_at_mut((h - 1 - y) * w * c);
            top[y * w * c..(y + 1) * w * c].swap_with_slice(&mut bottom[..w * c]);
        }
    }
    if flip_x {
        for row in data.chunks_exact_mut(w * c) {
            for x in 0..w / 2 {
                for k in 0..c {
                    row.swap(x * c + k, (w - 1 - x) * c + k);
                }
            }
        }
    }
}

/// The `ktx2` crate's parse errors, in words that say what to look for.
fn parse_error(e: ktx2::ParseError) -> String {
    use ktx2::ParseError as P;
    match e {
        P::UnexpectedEnd => "KTX2 truncated or corrupt: a section or level lies past the end of the file".into(),
        P::BadMagic => "not a KTX2 file (bad identifier)".into(),
        P::ZeroWidth => "KTX2 pixelWidth is 0".into(),
        P::ZeroFaceCount => "KTX2 faceCount is 0".into(),
        P::InvalidSampleBitLength => "KTX2 data format descriptor has an invalid sample bit length".into(),
        other => format!("KTX2: {other}"),
    }
}

/// Decode a KTX2 file held in `bytes`.
/// One image of a block format, decoded (its size checked by the caller).
fn decoded_blocks(
    src: &[u8],
    (w, h): (u32, u32),
    codec: crate::compress::Codec,
    format: PixelFormat,
    color_space: ColorSpace,
    premultiplied: bool,
) -> Image {
    let channels = format.channels();
    let srgb_colour = color_space == ColorSpace::Srgb;
    let mut img = crate::compress::decompress(src, w, h, codec, srgb_colour, channels == 4)
        .expect("the level's size was checked");
    img.color_space = color_space;
    img.semantic = if channels == 2 { Semantic::Data } else { Semantic::Color };
    if channels == 4 && premultiplied {
        img.alpha = AlphaMode::Premultiplied;
    }
    img
}

/// A Zstandard level inflated to exactly the `expected` bytes its size and
/// format hold (sized by the header, within the limits already checked).
fn inflated_level<'a>(level: &ktx2::Level<'_>, l: u32, expected: u64) -> Result<std::borrow::Cow<'a, [u8]>> {
    if level.uncompressed_byte_length != expected {
        return Err(Error::decode(format!(
            "KTX2 level {l} uncompressedByteLength is {}, its size and format need {expected}",
            level.uncompressed_byte_length
        )));
    }
    let expected = usize::try_from(expected).map_err(|_| Error::decode(format!("KTX2 level {l} is too large")))?;
    let bytes = super::inflate(level.data, expected).map_err(|e| Error::decode(format!("KTX2 level {l}: {e}")))?;
    Ok(std::borrow::Cow::Owned(bytes))
}

/// What the DFD of a file with no vkFormat says of a Basis Universal encoding.
#[derive(Debug, Clone, Copy)]
struct BasisModel {
    uastc: bool,
    srgb: bool,
    /// The first sample's channel: UASTC RGBA (3) rather than RGB (0).
    alpha: bool,
}

/// The Basis Universal model of a file with vkFormat 0 (UASTC 166 or ETC1S
/// 163 in its first DFD block), read from the bytes.
fn basis_model(bytes: &[u8], vk: u32) -> Option<BasisModel> {
    if vk != 0 {
        return None;
    }
    let dfd = u32::from_le_bytes(bytes.get(48..52)?.try_into().ok()?) as usize;
    let model = *bytes.get(dfd.checked_add(12)?)?;
    let transfer = *bytes.get(dfd + 14)?;
    let channel = *bytes.get(dfd + 31)? & 0x0F;
    match model {
        166 => Some(BasisModel { uastc: true, srgb: transfer == 2, alpha: channel == 3 }),
        163 => Some(BasisModel { uastc: false, srgb: transfer == 2, alpha: false }),
        _ => None,
    }
}

/// An ETC1S file (BasisLZ), transcoded to RGBA8 by `basisu` (the pure-Rust
/// port of the reference transcoder), image by image.
fn read_etc1s(bytes: &[u8], reader: &ktx2::Reader<&[u8]>, srgb: bool, opts: &ReadOptions) -> Result<Loaded> {
    let header = reader.header();
    if header.supercompression_scheme.map(|s| s.value()) != Some(1) {
        return Err(Error::decode("KTX2 ETC1S without BasisLZ supercompression"));
    }
    let (width, height) = (header.pixel_width, header.pixel_height.max(1));
    let faces = header.face_count;
    let layers = header.layer_count.max(1);
    let level_count = header.level_count.max(1);
    if width == 0 || (faces != 1 && faces != 6) || level_count > full_chain_len(width, height) {
        return Err(Error::decode(format!("KTX2 ETC1S of {width}x{height}, {faces} faces, {level_count} levels")));
    }
    let images = u64::from(faces) * u64::from(layers);
    let total_f32_bytes = (0..level_count).fold(0u64, |acc, l| {
        let texels = u64::from(level_size(width, l)) * u64::from(level_size(height, l));
        acc.saturating_add(texels.saturating_mul(16).saturating_mul(images))
    });
    opts.limits.check(width.into(), height.into(), total_f32_bytes)?;
    let t = basisu::Transcoder::new(bytes).map_err(|e| Error::decode(format!("KTX2 ETC1S: {e:?}")))?;
    let alpha = t.has_alpha();
    let premultiplied = reader.basic_dfd().is_some_and(|d| d.flags.contains(DataFormatFlags::ALPHA_PREMULTIPLIED));
    let color_space = opts.assume.unwrap_or(if srgb { ColorSpace::Srgb } else { ColorSpace::Linear });
    let table = crate::image::srgb::decode_u8_table();
    let mut levels = Vec::with_capacity(level_count as usize);
    for l in 0..level_count {
        let (w, h) = (level_size(width, l), level_size(height, l));
        let mut level = Vec::new();
        for layer in 0..layers {
            for face in 0..faces {
                let rgba =
                    t.transcode_image(l, layer, face, basisu::TargetFormat::Rgba32, basisu::DecodeFlags::NONE)
                        .map_err(|e| Error::decode(format!("KTX2 ETC1S level {l} layer {layer} face {face}: {e:?}")))?;
                if rgba.len() != w as usize * h as usize * 4 {
                    return Err(Error::decode(format!("KTX2 ETC1S level {l}: {} bytes for {w}x{h}", rgba.len())));
                }
                let c: u8 = if alpha { 4 } else { 3 };
                let data: Vec<f32> = rgba
                    .chunks_exact(4)
                    .flat_map(|px| {
                        (0..usize::from(c)).map(move |k| {
                            if color_space == ColorSpace::Srgb && k < 3 {
                                table[px[k] as usize]
                            } else {
                                f32::from(px[k]) / 255.0
                            }
                        })
                    })
                    .collect();
                let mut img = Image::from_vec(w, h, c, data);
                img.color_space = color_space;
                img.alpha = match (alpha, premultiplied) {
                    (true, true) => AlphaMode::Premultiplied,
                    (true, false) => AlphaMode::Straight,
                    (false, _) => AlphaMode::None,
                };
                level.push(img);
            }
        }
        levels.push(level);
    }
    orient(&mut levels, reader, faces);
    let format = if srgb { PixelFormat::ETC1S_SRGB } else { PixelFormat::ETC1S_UNORM };
    let levels = stored_levels(levels);
    let texture = Texture { faces, layers, is_array: header.layer_count > 0, levels };
    let source = source_info(FileFormat::Ktx2, format, color_space);
    Ok(Loaded { texture, source })
}

/// The texel format of a file texforge decodes (UASTC by its DFD), or why
/// it does not, with the format named as `ktx info` names it.
fn texel_format(bytes: &[u8], header: &ktx2::Header, zstd: bool, uastc: Option<BasisModel>) -> Result<PixelFormat> {
    let summary = header_summary(bytes);
    let format_name =
        summary.as_ref().map_or_else(|| describe_vk(header.format.map_or(0, |f| f.value())), |s| s.encoding.clone());
    if let Some(scheme) = header.supercompression_scheme.filter(|_| !zstd) {
        return Err(Error::unsupported(format!(
            "KTX2 supercompression {} ({format_name}): texforge reads uncompressed and Zstandard (KTX_SS_ZSTD) KTX2, and BasisLZ for ETC1S",
            supercompression_name(scheme.value())
        )));
    }
    let vk_value = header.format.map_or(0, |f| f.value());
    from_vk(vk_value)
        .or(uastc.map(|b| if b.srgb { PixelFormat::UASTC_4x4_SRGB } else { PixelFormat::UASTC_4x4_UNORM }))
        .ok_or_else(|| {
            let what = if vk_value == 0 {
                "is a transcodable or custom encoding (no vkFormat)"
            } else if format_name.contains("_BLOCK") {
                "is block-compressed"
            } else {
                "is not one texforge reads"
            };
            let known: Vec<String> = PixelFormat::ALL.iter().map(|f| f.vk_name()).collect();
            Error::unsupported(format!("KTX2 {format_name} {what} (formats read: {})", known.join(", ")))
        })
}

pub(crate) fn read(bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    precheck_dfd(bytes).map_err(|e| Error::decode(format!("KTX2: {e}")))?;
    let reader = ktx2::Reader::new(bytes).map_err(|e| Error::decode(parse_error(e)))?;
    let header = reader.header();
    let zstd = header.supercompression_scheme.is_some_and(|s| s.value() == 2);
    let basis = basis_model(bytes, header.format.map_or(0, |f| f.value()));
    if let Some(BasisModel { uastc: false, srgb, .. }) = basis {
        return read_etc1s(bytes, &reader, srgb, opts);
    }
    let uastc = basis.filter(|b| b.uastc);
    let format = texel_format(bytes, &header, zstd, uastc)?;
    if header.pixel_depth > 0 {
        return Err(Error::unsupported(format!(
            "KTX2 3D texture (pixelDepth {}) is not supported",
            header.pixel_depth
        )));
    }
    let (width, height) = (header.pixel_width, header.pixel_height.max(1)); // height 0: a 1D texture
    let faces = header.face_count;
    if faces != 1 && faces != 6 {
        return Err(Error::decode(format!("KTX2 faceCount is {faces}, must be 1 or 6")));
    }
    if faces == 6 && width != height {
        return Err(Error::decode(format!("KTX2 cube map of {width}x{height}: faces must be square")));
    }
    let layers = header.layer_count.max(1);
    let level_count = header.level_count.max(1); // 0: only the base is stored
    let max_levels = full_chain_len(width, height);
    if level_count > max_levels {
        return Err(Error::decode(format!(
            "KTX2 levelCount {level_count} exceeds the {max_levels} levels of a {width}x{height} chain"
        )));
    }
    let expected_type_size = match samples(format) {
        Samples::Unorm8 | Samples::Srgb8 => 1,
        Samples::Unorm16 | Samples::Half => 2,
        Samples::Float | Samples::Rgb9e5 => 4,
        Samples::Block => 1,
    };
    if header.type_size != expected_type_size {
        return Err(Error::decode(format!(
            "KTX2 typeSize is {}, {} needs {expected_type_size}",
            header.type_size,
            format.vk_name()
        )));
    }

    // Limits, from the header alone: the decoded f32 size of every level, face and layer.
    let channels = format.channels();
    let images = faces as u64 * layers as u64;
    let total_f32_bytes = (0..level_count).fold(0u64, |acc, l| {
        let texels = level_size(width, l) as u64 * level_size(height, l) as u64;
        acc.saturating_add(texels.saturating_mul(channels as u64 * 4).saturating_mul(images))
    });
    opts.limits.check(width as u64, height as u64, total_f32_bytes)?;
    if !zstd {
        check_level_offsets(&header, bytes, format, level_count, images)
            .map_err(|e| Error::decode(format!("KTX2 {e}")))?;
    }

    let Some(dfd) = reader.basic_dfd() else {
        return Err(Error::decode("KTX2 has no basic data format descriptor block"));
    };
    let premultiplied = dfd.flags.contains(DataFormatFlags::ALPHA_PREMULTIPLIED);

    let implied = if format.is_srgb() { ColorSpace::Srgb } else { ColorSpace::Linear };
    let color_space = opts.assume.unwrap_or(implied);
    let srgb_colour = color_space == ColorSpace::Srgb;
    let kind = samples(format);
    let block = texel_block_size(format);

    let mut levels = Vec::with_capacity(level_count as usize);
    for (l, level) in (0u32..).zip(reader.levels()) {
        let (w, h) = (level_size(width, l), level_size(height, l));
        // (within the limits checked above, so it fits in memory)
        let image_bytes = usize::try_from(super::format::image_bytes(format, w.into(), h.into()))
            .map_err(|_| Error::decode(format!("KTX2 level {l} is too large for this machine")))?;
        let expected = image_bytes as u64 * images;
        let data = if zstd { inflated_level(&level, l, expected)? } else { std::borrow::Cow::Borrowed(level.data) };
        if data.len() as u64 != expected || level.uncompressed_byte_length != expected {
            return Err(Error::decode(format!(
                "KTX2 level {l} holds {} bytes ({} uncompressed), {w}x{h} x {images} image(s) of {} needs {expected}",
                level.data.len(),
                level.uncompressed_byte_length,
                format.vk_name()
            )));
        }
        let level_images: Vec<Image> = data
            .chunks_exact(image_bytes)
            .map(|src| {
                if let Some(codec) = format.codec() {
                    return decoded_blocks(src, (w, h), codec, format, color_space, premultiplied);
                }
                let row_src = w as usize * block;
                let row_len = w as usize * channels;
                let mut data = vec![0f32; row_len * h as usize];
                let decode = |(out, row): (&mut [f32], &[u8])| decode_row(row, channels, kind, srgb_colour, out);
                if data.len() < PARALLEL_SAMPLES {
                    data.chunks_mut(row_len).zip(src.chunks(row_src)).for_each(decode);
                } else {
                    data.par_chunks_mut(row_len).zip(src.par_chunks(row_src)).for_each(decode);
                }
                let mut img = Image::from_vec(w, h, u8::try_from(channels).expect("1-4 channels"), data);
                img.color_space = color_space;
                // R,G formats hold two data channels (as OpenEXR's R,G), not gray + alpha
                img.semantic = if channels == 2 { Semantic::Data } else { Semantic::Color };
                img.alpha = match (channels, premultiplied) {
                    (4, true) => AlphaMode::Premultiplied,
                    (4, false) => AlphaMode::Straight,
                    _ => AlphaMode::None,
                };
                img
            })
            .collect();
        // UASTC declared RGB: its blocks decode to opaque RGBA, the alpha is not the file's
        let level_images = if uastc.is_some_and(|b| !b.alpha) {
            level_images.iter().map(|i| i.to_channels(3)).collect()
        } else {
            level_images
        };
        levels.push(level_images);
    }
    orient(&mut levels, &reader, faces);
    let levels = stored_levels(levels);
    let texture = Texture { faces, layers, is_array: header.layer_count > 0, levels };
    let source = source_info(FileFormat::Ktx2, format, color_space);
    Ok(Loaded { texture, source })
}
