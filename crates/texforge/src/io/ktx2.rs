//! KTX 2.0: read through the `ktx2` crate's `Reader`, written by us on the
//! crate's header, level-index and DFD types (the crate only reads).
//!
//! File layout written (KTX 2.0 specification, section 3): the 80-byte header,
//! the level index (24 bytes a level), the Data Format Descriptor (its u32
//! total size, then one Basic block from the crate's builder), the key/value
//! data (`KTXorientation` = "rd", `KTXwriter` = "texforge <version>", sorted by
//! key, NUL-terminated values, each entry padded to 4), no supercompression
//! global data, then the levels smallest first, each starting at a multiple of
//! lcm(texel block size, 4), zero padding between. Inside a level: layer, face,
//! row, texel, tightly packed, little-endian.
//!
//! Samples: the image holds linear light; `*_SRGB` formats encode colour
//! channels with the sRGB curve (alpha stays linear), UNORM rounds to nearest
//! with clamping, half saturates finite values to +-65504, E5B9G9R9 follows the
//! shared-exponent formula of the Vulkan / OpenGL specifications.
//!
//! Reading: every level, face and layer of those formats, after checking the
//! header against the limits; sRGB formats decode to linear; a 2D file whose
//! `KTXorientation` is not "rd" is flipped into it. Supercompressed,
//! block-compressed, 3D and other formats are refused as unsupported.

use std::borrow::Cow;
use std::path::Path;

use ktx2::dfd::{Basic, Block, DataFormatFlags};
use ktx2::{Format, Header, Index, LevelIndex};
use rayon::prelude::*;

use super::{FileFormat, Loaded, PixelFormat, ReadOptions, SourceInfo};
use crate::error::{Error, Result};
use crate::image::{AlphaMode, ColorSpace, Image, Levels, Semantic, Texture, full_chain_len, level_size, srgb};

/// The value of the `KTXwriter` key.
pub const WRITER: &str = concat!("texforge ", env!("CARGO_PKG_VERSION"));

/// The value of the `KTXorientation` key: row 0 at the top, x to the right.
pub const ORIENTATION: &str = "rd";

/// How the samples of a format are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Samples {
    Unorm8,
    Srgb8,
    Unorm16,
    Half,
    Float,
    Rgb9e5,
}

fn samples(format: PixelFormat) -> Samples {
    use PixelFormat::*;
    match format {
        R8_UNORM | R8G8_UNORM | R8G8B8_UNORM | R8G8B8A8_UNORM => Samples::Unorm8,
        R8_SRGB | R8G8B8_SRGB | R8G8B8A8_SRGB => Samples::Srgb8,
        R16_UNORM | R16G16_UNORM | R16G16B16A16_UNORM => Samples::Unorm16,
        R16_SFLOAT | R16G16_SFLOAT | R16G16B16A16_SFLOAT => Samples::Half,
        R32_SFLOAT | R32G32_SFLOAT | R32G32B32A32_SFLOAT => Samples::Float,
        E5B9G9R9_UFLOAT_PACK32 => Samples::Rgb9e5,
    }
}

/// The Vulkan `VkFormat` of a texel format.
pub fn vk_format(format: PixelFormat) -> Format {
    use PixelFormat::*;
    match format {
        R8_UNORM => Format::R8_UNORM,
        R8G8_UNORM => Format::R8G8_UNORM,
        R8G8B8_UNORM => Format::R8G8B8_UNORM,
        R8G8B8A8_UNORM => Format::R8G8B8A8_UNORM,
        R8_SRGB => Format::R8_SRGB,
        R8G8B8_SRGB => Format::R8G8B8_SRGB,
        R8G8B8A8_SRGB => Format::R8G8B8A8_SRGB,
        R16_UNORM => Format::R16_UNORM,
        R16G16_UNORM => Format::R16G16_UNORM,
        R16G16B16A16_UNORM => Format::R16G16B16A16_UNORM,
        R16_SFLOAT => Format::R16_SFLOAT,
        R16G16_SFLOAT => Format::R16G16_SFLOAT,
        R16G16B16A16_SFLOAT => Format::R16G16B16A16_SFLOAT,
        R32_SFLOAT => Format::R32_SFLOAT,
        R32G32_SFLOAT => Format::R32G32_SFLOAT,
        R32G32B32A32_SFLOAT => Format::R32G32B32A32_SFLOAT,
        E5B9G9R9_UFLOAT_PACK32 => Format::E5B9G9R9_UFLOAT_PACK32,
    }
}

/// The texel format of a `VkFormat` value, if texforge handles it.
pub fn from_vk(value: u32) -> Option<PixelFormat> {
    PixelFormat::ALL.into_iter().find(|&f| vk_format(f).value() == value)
}

/// Bytes of one texel (the texel block of these uncompressed formats).
pub fn texel_block_size(format: PixelFormat) -> usize {
    let per_sample = match samples(format) {
        Samples::Unorm8 | Samples::Srgb8 => 1,
        Samples::Unorm16 | Samples::Half => 2,
        Samples::Float => 4,
        Samples::Rgb9e5 => return 4,
    };
    per_sample * format.channels()
}

/// Bits per channel as stored (9 for E5B9G9R9's mantissas).
fn bits_per_channel(format: PixelFormat) -> u8 {
    match samples(format) {
        Samples::Unorm8 | Samples::Srgb8 => 8,
        Samples::Unorm16 | Samples::Half => 16,
        Samples::Float => 32,
        Samples::Rgb9e5 => 9,
    }
}

fn is_float(format: PixelFormat) -> bool {
    matches!(samples(format), Samples::Half | Samples::Float | Samples::Rgb9e5)
}

/// The alignment of every level's offset: lcm(texel block size, 4).
pub fn level_alignment(format: PixelFormat) -> usize {
    let b = texel_block_size(format);
    b / gcd(b, 4) * 4
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// True where channel `i` of a `channels`-channel texel is alpha (always
/// linear): the 4th. KTX2's 2-channel formats are R,G, never gray + alpha.
fn is_alpha(i: usize, channels: usize) -> bool {
    channels == 4 && i == 3
}

/// The default texel format for an image, from the source it was read from,
/// so that every stored bit survives:
/// - a KTX2 source's own format, while it still fits the image (same channel
///   count, same transfer);
/// - else by the source's samples: 8-bit -> R8 / RG8 / RGBA8 (`_SRGB` for
///   sRGB colour); 16-bit linear -> R16 / RG16 / RGBA16 UNORM; 16-bit sRGB ->
///   R32F / RGBA32F (KTX2 has no 16-bit sRGB format; UNORM16 merges up to 13
///   dark codes, half up to 14 bright ones, f32 holds each decoded code);
///   half, 9-bit (E5B9G9R9) and Radiance HDR (8-bit mantissas) -> R16F / RG16F
///   / RGBA16F; 32-bit float or uint -> R32F / RG32F / RGBA32F.
///
/// RGB becomes RGBA (no 3-channel float formats here; RGBA8 is what GPUs
/// sample), and gray + alpha becomes RGBA (gray in R, G and B), which keeps
/// its alpha; two channels without alpha are R,G.
pub fn default_format(image: &Image, source: &SourceInfo) -> PixelFormat {
    use PixelFormat::*;
    let srgb = image.color_space == ColorSpace::Srgb;
    let own = (source.format == FileFormat::Ktx2).then(|| PixelFormat::from_name(&source.encoding)).flatten();
    if let Some(own) = own
        && own.channels() == image.channels()
        && own.is_srgb() == srgb
    {
        return own;
    }
    let c = match image.channels() {
        2 if image.has_alpha() => 4,
        3 => 4,
        c => c,
    };
    let bits = if source.format == FileFormat::Hdr { 16 } else { source.bits_per_channel };
    let pick = |formats: [PixelFormat; 3]| match c {
        1 => formats[0],
        2 => formats[1],
        _ => formats[2],
    };
    if source.float || bits > 16 {
        if bits <= 16 {
            pick([R16_SFLOAT, R16G16_SFLOAT, R16G16B16A16_SFLOAT])
        } else {
            pick([R32_SFLOAT, R32G32_SFLOAT, R32G32B32A32_SFLOAT])
        }
    } else if bits > 8 {
        if srgb {
            pick([R32_SFLOAT, R32G32_SFLOAT, R32G32B32A32_SFLOAT])
        } else {
            pick([R16_UNORM, R16G16_UNORM, R16G16B16A16_UNORM])
        }
    } else if srgb {
        pick([R8_SRGB, R8G8_UNORM, R8G8B8A8_SRGB])
    } else {
        pick([R8_UNORM, R8G8_UNORM, R8G8B8A8_UNORM])
    }
}

// ---------------------------------------------------------------------------
// Sample codecs

/// Images of fewer samples are converted on the calling thread: handing tiny
/// images to the thread pool costs more than it saves (mip tails, cube faces).
const PARALLEL_SAMPLES: usize = 1 << 15;

/// The largest finite half value.
const HALF_MAX: f32 = 65504.0;

/// f32 -> IEEE half bits, round to nearest even; finite values beyond the
/// half range saturate to +-65504 instead of overflowing to infinity (an
/// asset pipeline should not turn a bright texel into Inf). Inf and NaN stay.
pub fn half_saturating(v: f32) -> u16 {
    let v = if v.is_finite() { v.clamp(-HALF_MAX, HALF_MAX) } else { v };
    half::f16::from_f32(v).to_bits()
}

const RGB9E5_MANTISSA_BITS: i32 = 9;
const RGB9E5_BIAS: i32 = 15;
const RGB9E5_MAX_EXP: i32 = 31;

/// Linear RGB -> E5B9G9R9_UFLOAT_PACK32, exactly the shared-exponent
/// conversion of the Vulkan specification ("Shared exponent conversion",
/// after EXT_texture_shared_exponent): channels clamped to [0, sharedexp_max]
/// (negatives and NaN to 0), the exponent from the largest channel, and
/// bumped by one when that channel's mantissa rounds up to 2^9. Computed in
/// f64, where every step is exact.
pub fn encode_rgb9e5(rgb: [f32; 3]) -> u32 {
    let (n, b) = (RGB9E5_MANTISSA_BITS, RGB9E5_BIAS);
    let sharedexp_max = (511.0 / 512.0) * f64::from(1u32 << (RGB9E5_MAX_EXP - b)); // 65408
    // `v > 0` is false for NaN, so NaN goes to 0 with the negatives
    let c = rgb.map(|v| if v > 0.0 { (v as f64).min(sharedexp_max) } else { 0.0 });
    let max_c = c[0].max(c[1]).max(c[2]);
    // floor(log2(max_c)), exact from the bits; below 2^-16 the max(-B-1, ..) clamp wins
    let floor_log2 = if max_c < pow2(-b - 1) { -b - 1 } else { ((max_c.to_bits() >> 52) & 0x7ff) as i32 - 1023 };
    let mut exp = floor_log2.max(-b - 1) + 1 + b;
    // v / 2^(exp - B - N), as an exact multiplication by the inverse power of two
    let inv_scale = |e: i32| pow2(b + n - e);
    let max_s = (max_c * inv_scale(exp) + 0.5).floor();
    if max_s >= f64::from(1u32 << n) {
        exp += 1;
    }
    let s = c.map(|v| (v * inv_scale(exp) + 0.5).floor() as u32);
    s[0] | (s[1] << 9) | (s[2] << 18) | ((exp as u32) << 27)
}

/// 2^k for a normal f64 exponent, built from its bits.
fn pow2(k: i32) -> f64 {
    f64::from_bits(((k + 1023) as u64) << 52)
}

/// E5B9G9R9_UFLOAT_PACK32 -> RGB: mantissa x 2^(exp - 15 - 9), exact in f32.
pub fn decode_rgb9e5(packed: u32) -> [f32; 3] {
    let exp = (packed >> 27) as i32;
    // 2^(exp - 24) for exp in 0..=31 is a normal f32: build it from its bits
    let scale = f32::from_bits(((exp - RGB9E5_BIAS - RGB9E5_MANTISSA_BITS + 127) as u32) << 23);
    [packed & 0x1ff, (packed >> 9) & 0x1ff, (packed >> 18) & 0x1ff].map(|m| m as f32 * scale)
}

/// Encode one row of linear samples (`channels` interleaved) into `out`.
fn encode_row(src: &[f32], channels: usize, kind: Samples, out: &mut [u8]) {
    match kind {
        Samples::Unorm8 => {
            for (o, &v) in out.iter_mut().zip(src) {
                *o = srgb::unorm_u8(v);
            }
        }
        Samples::Srgb8 => {
            let table = srgb::encode_u8_table();
            for (i, (o, &v)) in out.iter_mut().zip(src).enumerate() {
                *o = if is_alpha(i % channels, channels) { srgb::unorm_u8(v) } else { table.encode(v) };
            }
        }
        Samples::Unorm16 => {
            for (o, &v) in out.chunks_exact_mut(2).zip(src) {
                o.copy_from_slice(&srgb::unorm_u16(v).to_le_bytes());
            }
        }
        Samples::Half => {
            for (o, &v) in out.chunks_exact_mut(2).zip(src) {
                o.copy_from_slice(&half_saturating(v).to_le_bytes());
            }
        }
        Samples::Float => {
            for (o, &v) in out.chunks_exact_mut(4).zip(src) {
                o.copy_from_slice(&v.to_le_bytes());
            }
        }
        Samples::Rgb9e5 => {
            for (o, px) in out.chunks_exact_mut(4).zip(src.chunks_exact(3)) {
                o.copy_from_slice(&encode_rgb9e5([px[0], px[1], px[2]]).to_le_bytes());
            }
        }
    }
}

/// Decode one row of stored samples into linear f32 (`channels` interleaved).
/// `srgb_colour` applies the sRGB curve to colour channels.
fn decode_row(src: &[u8], channels: usize, kind: Samples, srgb_colour: bool, out: &mut [f32]) {
    let curve = |i: usize| srgb_colour && !is_alpha(i % channels, channels);
    match kind {
        Samples::Unorm8 | Samples::Srgb8 => {
            let table = srgb::decode_u8_table();
            for (i, (o, &c)) in out.iter_mut().zip(src).enumerate() {
                *o = if curve(i) { table[c as usize] } else { c as f32 / 255.0 };
            }
        }
        Samples::Unorm16 => {
            for (i, (o, c)) in out.iter_mut().zip(src.chunks_exact(2)).enumerate() {
                let c = u16::from_le_bytes([c[0], c[1]]);
                *o = if curve(i) { srgb::decode_u16(c) } else { c as f32 / 65535.0 };
            }
        }
        Samples::Half | Samples::Float | Samples::Rgb9e5 => {
            match kind {
                Samples::Half => {
                    for (o, c) in out.iter_mut().zip(src.chunks_exact(2)) {
                        *o = half::f16::from_bits(u16::from_le_bytes([c[0], c[1]])).to_f32();
                    }
                }
                Samples::Float => {
                    for (o, c) in out.iter_mut().zip(src.chunks_exact(4)) {
                        *o = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
                    }
                }
                _ => {
                    for (o, c) in out.chunks_exact_mut(3).zip(src.chunks_exact(4)) {
                        o.copy_from_slice(&decode_rgb9e5(u32::from_le_bytes([c[0], c[1], c[2], c[3]])));
                    }
                }
            }
            if srgb_colour {
                for (i, v) in out.iter_mut().enumerate() {
                    if curve(i) {
                        *v = srgb::decode(*v);
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Writer

/// The shape of a texture that KTX2 can hold, checked before encoding.
struct Shape<'a> {
    width: u32,
    height: u32,
    levels: &'a [Vec<Image>],
}

fn check_shape<'a>(path: &Path, texture: &'a Texture) -> Result<Shape<'a>> {
    let levels = match &texture.levels {
        Levels::Rip { .. } => {
            return Err(Error::unsupported(
                "KTX2 has no rip levels (each mip level halves both sides); write OpenEXR (.exr), which holds rip maps",
            )
            .at(path));
        }
        levels => levels.as_slice(),
    };
    if texture.faces != 1 && texture.faces != 6 {
        return Err(
            Error::invalid(format!("a KTX2 texture has 1 face or 6 (a cube map), not {}", texture.faces)).at(path)
        );
    }
    if texture.layers == 0 {
        return Err(Error::invalid("texture has 0 layers").at(path));
    }
    let per_level = texture.faces as usize * texture.layers as usize;
    let Some(base) = levels.first().and_then(|l| l.first()) else {
        return Err(Error::invalid("texture has no images").at(path));
    };
    let (width, height) = (base.width(), base.height());
    if width == 0 || height == 0 {
        return Err(Error::invalid(format!("image is {width}x{height}: zero-sized images hold no texels")).at(path));
    }
    if texture.is_cube() && width != height {
        return Err(Error::invalid(format!("cube map faces must be square, level 0 is {width}x{height}")).at(path));
    }
    let max_levels = full_chain_len(width, height) as usize;
    if levels.len() > max_levels {
        return Err(Error::invalid(format!(
            "{} levels, but a {width}x{height} mip chain has at most {max_levels}",
            levels.len()
        ))
        .at(path));
    }
    for (l, level) in levels.iter().enumerate() {
        if level.len() != per_level {
            return Err(Error::invalid(format!(
                "level {l} holds {} images, expected {} layer(s) x {} face(s) = {per_level}",
                level.len(),
                texture.layers,
                texture.faces
            ))
            .at(path));
        }
        let (w, h) = (level_size(width, l as u32), level_size(height, l as u32));
        for (i, img) in level.iter().enumerate() {
            if (img.width(), img.height()) != (w, h) {
                let (layer, face) = (i / texture.faces as usize, i % texture.faces as usize);
                return Err(Error::invalid(format!(
                        "level {l} layer {layer} face {face} is {}x{}, expected {w}x{h} (max(1, n >> {l}) of {width}x{height})",
                        img.width(),
                        img.height()
                    )).at(path));
            }
        }
    }
    Ok(Shape { width, height, levels })
}

/// The key/value data: entries sorted by key (byte order), each
/// `u32 length, key NUL value NUL`, padded to a multiple of 4 with zeros.
/// `metadata` adds the caller's own pairs (keys starting with "KTX" are
/// reserved by the specification, so they are refused before this point).
fn key_value_data(metadata: &[(&str, &str)]) -> Vec<u8> {
    let mut entries = vec![("KTXorientation", ORIENTATION), ("KTXwriter", WRITER)];
    entries.extend_from_slice(metadata);
    entries.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    let mut out = Vec::new();
    for (key, value) in entries {
        let len = key.len() + 1 + value.len() + 1;
        out.extend_from_slice(&(len as u32).to_le_bytes());
        out.extend_from_slice(key.as_bytes());
        out.push(0);
        out.extend_from_slice(value.as_bytes());
        out.push(0);
        out.resize(out.len().next_multiple_of(4), 0);
    }
    out
}

/// Encode `texture` as KTX2 in `format` (`path` names the target in errors).
/// `metadata` pairs go into the key/value data (keys must not start with "KTX").
pub fn write(path: &Path, texture: &Texture, format: PixelFormat, metadata: &[(&str, &str)]) -> Result<Vec<u8>> {
    if let Some((key, _)) = metadata.iter().find(|(k, _)| k.starts_with("KTX") || k.is_empty() || k.contains('\0')) {
        return Err(Error::invalid(format!(
            "metadata key '{key}' is reserved or malformed (KTX2 reserves keys starting with 'KTX')"
        ))
        .at(path));
    }
    let shape = check_shape(path, texture)?;
    let vk = vk_format(format);
    let kind = samples(format);
    let channels = format.channels();
    let block = texel_block_size(format);
    let align = level_alignment(format);
    let level_count = shape.levels.len();

    let premultiplied = channels == 4 && texture.base().alpha == AlphaMode::Premultiplied;
    let (basic, type_size) = Basic::from_format_with(vk, premultiplied, None, None, None)
        .map_err(|e| Error::encode(format!("data format descriptor for {}: {e}", format.vk_name())).at(path))?;
    let dfd_block = Block::Basic(basic).to_vec();
    let dfd_len = 4 + dfd_block.len();
    let kvd = key_value_data(metadata);

    // Section offsets: header, level index, DFD, KVD (all 4-aligned by size).
    let dfd_offset = Header::LENGTH + level_count * LevelIndex::LENGTH;
    let kvd_offset = dfd_offset + dfd_len;
    let images_per_level = texture.faces as u64 * texture.layers as u64;
    let level_bytes = |l: usize| {
        let (w, h) = (level_size(shape.width, l as u32) as u64, level_size(shape.height, l as u32) as u64);
        w * h * block as u64 * images_per_level
    };
    // Levels go into the file smallest first, each at a multiple of `align`.
    let mut index = vec![LevelIndex { byte_offset: 0, byte_length: 0, uncompressed_byte_length: 0 }; level_count];
    let mut end = (kvd_offset + kvd.len()) as u64;
    for l in (0..level_count).rev() {
        end = end.next_multiple_of(align as u64);
        let len = level_bytes(l);
        index[l] = LevelIndex { byte_offset: end, byte_length: len, uncompressed_byte_length: len };
        end += len;
    }
    let total = usize::try_from(end).map_err(|_| Error::encode("texture too large for this machine").at(path))?;

    let header = Header {
        format: Some(vk),
        type_size,
        pixel_width: shape.width,
        pixel_height: shape.height,
        pixel_depth: 0,
        layer_count: if texture.is_array || texture.layers > 1 { texture.layers } else { 0 },
        face_count: texture.faces,
        level_count: level_count as u32,
        supercompression_scheme: None,
        index: Index {
            dfd_byte_offset: dfd_offset as u32,
            dfd_byte_length: dfd_len as u32,
            kvd_byte_offset: kvd_offset as u32,
            kvd_byte_length: kvd.len() as u32,
            sgd_byte_offset: 0,
            sgd_byte_length: 0,
        },
    };

    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&header.as_bytes());
    for entry in &index {
        out.extend_from_slice(&entry.as_bytes());
    }
    out.extend_from_slice(&(dfd_len as u32).to_le_bytes());
    out.extend_from_slice(&dfd_block);
    out.extend_from_slice(&kvd);
    for l in (0..level_count).rev() {
        out.resize(index[l].byte_offset as usize, 0); // zero mip padding
        for img in &shape.levels[l] {
            let img: Cow<'_, Image> =
                if img.channels() == channels { Cow::Borrowed(img) } else { Cow::Owned(img.to_channels(channels)) };
            let start = out.len();
            let row_bytes = img.width() as usize * block;
            out.resize(start + row_bytes * img.height() as usize, 0);
            let encode = |(y, row): (usize, &mut [u8])| encode_row(img.row(y as u32), channels, kind, row);
            if img.texel_count() * channels < PARALLEL_SAMPLES {
                out[start..].chunks_mut(row_bytes).enumerate().for_each(encode);
            } else {
                out[start..].par_chunks_mut(row_bytes).enumerate().for_each(encode);
            }
        }
    }
    debug_assert_eq!(out.len(), total);
    Ok(out)
}

// ---------------------------------------------------------------------------
// Reader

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
    let block = texel_block_size(format) as u64;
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
        let texels = level_size(width, l) as u64 * level_size(height, l) as u64;
        expected = expected.saturating_add(texels.saturating_mul(block).saturating_mul(images)).next_multiple_of(align);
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

/// Decode a KTX2 file held in `bytes` (`path` names it in errors).
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    precheck_dfd(bytes).map_err(|e| Error::decode(format!("KTX2: {e}")).at(path))?;
    let reader = ktx2::Reader::new(bytes).map_err(|e| Error::decode(parse_error(e)).at(path))?;
    let header = reader.header();
    let summary = header_summary(bytes);
    let format_name =
        summary.as_ref().map_or_else(|| describe_vk(header.format.map_or(0, |f| f.value())), |s| s.encoding.clone());
    if let Some(scheme) = header.supercompression_scheme {
        return Err(Error::unsupported(format!(
            "KTX2 supercompression {} ({format_name}): texforge reads uncompressed KTX2 only",
            supercompression_name(scheme.value())
        ))
        .at(path));
    }
    let vk_value = header.format.map_or(0, |f| f.value());
    let Some(format) = from_vk(vk_value) else {
        let what = if vk_value == 0 {
            "is a transcodable or custom encoding (no vkFormat)"
        } else if format_name.contains("_BLOCK") {
            "is block-compressed"
        } else {
            "is not one texforge reads"
        };
        let known: Vec<String> = PixelFormat::ALL.iter().map(|f| f.vk_name()).collect();
        return Err(Error::unsupported(format!(
            "KTX2 {format_name} {what} (uncompressed formats read: {})",
            known.join(", ")
        ))
        .at(path));
    };
    if header.pixel_depth > 0 {
        return Err(Error::unsupported(format!(
            "KTX2 3D texture (pixelDepth {}) is not supported",
            header.pixel_depth
        ))
        .at(path));
    }
    let (width, height) = (header.pixel_width, header.pixel_height.max(1)); // height 0: a 1D texture
    let faces = header.face_count;
    if faces != 1 && faces != 6 {
        return Err(Error::decode(format!("KTX2 faceCount is {faces}, must be 1 or 6")).at(path));
    }
    if faces == 6 && width != height {
        return Err(Error::decode(format!("KTX2 cube map of {width}x{height}: faces must be square")).at(path));
    }
    let layers = header.layer_count.max(1);
    let level_count = header.level_count.max(1); // 0: only the base is stored
    let max_levels = full_chain_len(width, height);
    if level_count > max_levels {
        return Err(Error::decode(format!(
            "KTX2 levelCount {level_count} exceeds the {max_levels} levels of a {width}x{height} chain"
        ))
        .at(path));
    }
    let expected_type_size = match samples(format) {
        Samples::Unorm8 | Samples::Srgb8 => 1,
        Samples::Unorm16 | Samples::Half => 2,
        Samples::Float | Samples::Rgb9e5 => 4,
    };
    if header.type_size != expected_type_size {
        return Err(Error::decode(format!(
            "KTX2 typeSize is {}, {} needs {expected_type_size}",
            header.type_size,
            format.vk_name()
        ))
        .at(path));
    }

    // Limits, from the header alone: the decoded f32 size of every level, face and layer.
    let channels = format.channels();
    let images = faces as u64 * layers as u64;
    let total_f32_bytes = (0..level_count).fold(0u64, |acc, l| {
        let texels = level_size(width, l) as u64 * level_size(height, l) as u64;
        acc.saturating_add(texels.saturating_mul(channels as u64 * 4).saturating_mul(images))
    });
    opts.limits.check(path, width as u64, height as u64, total_f32_bytes)?;
    check_level_offsets(&header, bytes, format, level_count, images)
        .map_err(|e| Error::decode(format!("KTX2 {e}")).at(path))?;

    let Some(dfd) = reader.basic_dfd() else {
        return Err(Error::decode("KTX2 has no basic data format descriptor block").at(path));
    };
    let premultiplied = dfd.flags.contains(DataFormatFlags::ALPHA_PREMULTIPLIED);

    let implied = if format.is_srgb() { ColorSpace::Srgb } else { ColorSpace::Linear };
    let color_space = opts.assume.unwrap_or(implied);
    let srgb_colour = color_space == ColorSpace::Srgb;
    let kind = samples(format);
    let block = texel_block_size(format);

    let mut levels = Vec::with_capacity(level_count as usize);
    for (l, level) in reader.levels().enumerate() {
        let (w, h) = (level_size(width, l as u32), level_size(height, l as u32));
        let image_bytes = w as usize * h as usize * block;
        let expected = image_bytes as u64 * images;
        if level.data.len() as u64 != expected || level.uncompressed_byte_length != expected {
            return Err(Error::decode(format!(
                "KTX2 level {l} holds {} bytes ({} uncompressed), {w}x{h} x {images} image(s) of {} needs {expected}",
                level.data.len(),
                level.uncompressed_byte_length,
                format.vk_name()
            ))
            .at(path));
        }
        let level_images: Vec<Image> = level
            .data
            .chunks_exact(image_bytes)
            .map(|src| {
                let row_src = w as usize * block;
                let row_len = w as usize * channels;
                let mut data = vec![0f32; row_len * h as usize];
                let decode = |(out, row): (&mut [f32], &[u8])| decode_row(row, channels, kind, srgb_colour, out);
                if data.len() < PARALLEL_SAMPLES {
                    data.chunks_mut(row_len).zip(src.chunks(row_src)).for_each(decode);
                } else {
                    data.par_chunks_mut(row_len).zip(src.par_chunks(row_src)).for_each(decode);
                }
                let mut img = Image::from_vec(w, h, channels as u8, data);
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
        levels.push(level_images);
    }
    // Our images have row 0 at the top, x to the right ("rd"); a 2D file that
    // declares another orientation is flipped into it. (Cube faces have a
    // fixed orientation in KTX2, whatever the key says.)
    if faces == 1 {
        let (flip_x, flip_y) = orientation_flips(&reader);
        if flip_x || flip_y {
            levels.iter_mut().flatten().for_each(|img| flip(img, flip_x, flip_y));
        }
    }
    let levels =
        if levels.len() == 1 { Levels::Singular(levels.pop().expect("one level")) } else { Levels::Mip(levels) };
    let texture = Texture { faces, layers, is_array: header.layer_count > 0, levels };
    let source = SourceInfo {
        format: FileFormat::Ktx2,
        encoding: format.vk_name(),
        bits_per_channel: bits_per_channel(format),
        float: is_float(format),
        color_space,
        color_source: None,
    };
    Ok(Loaded { texture, source })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::Limits;

    /// The spec's decode, in f64, written out separately: m * 2^(e - 15 - 9).
    fn rgb9e5_f64(p: u32) -> [f64; 3] {
        let e = (p >> 27) as i32;
        [p & 0x1ff, (p >> 9) & 0x1ff, (p >> 18) & 0x1ff].map(|m| m as f64 * 2f64.powi(e - 24))
    }

    #[test]
    fn rgb9e5_known_values() {
        // 1.0: exponent 16 (2^(16-24) * 256 = 1), mantissa 256
        assert_eq!(encode_rgb9e5([1.0, 0.0, 0.0]), 256 | (16 << 27));
        assert_eq!(decode_rgb9e5(256 | (16 << 27)), [1.0, 0.0, 0.0]);
        // negatives and NaN -> 0, +Inf and huge -> sharedexp_max = 511 * 2^7 = 65408
        assert_eq!(encode_rgb9e5([-1.0, f32::NAN, 0.0]), 0);
        let max = encode_rgb9e5([f32::INFINITY, 1e30, 65408.0]);
        assert_eq!(rgb9e5_f64(max), [65408.0; 3]);
        // the exponent bump: 511.75 * 2^-8 rounds to mantissa 512 at exponent 16, so it takes 17
        let v = (511.75 / 256.0) as f32;
        let p = encode_rgb9e5([v, 0.0, 0.0]);
        assert_eq!(p >> 27, 17);
        assert_eq!(p & 0x1ff, 256);
        assert_eq!(rgb9e5_f64(p)[0], 2.0);
        // just below the bump threshold stays at exponent 16, mantissa 511
        let p = encode_rgb9e5([(511.25 / 256.0) as f32, 0.0, 0.0]);
        assert_eq!((p >> 27, p & 0x1ff), (16, 511));
        // tiny values share the smallest exponent: 2^-24 is mantissa 1 at exponent 0
        assert_eq!(encode_rgb9e5([2f32.powi(-24), 0.0, 0.0]), 1);
        assert_eq!(encode_rgb9e5([2f32.powi(-26), 0.0, 0.0]), 0);
    }

    #[test]
    fn rgb9e5_decode_is_exact_and_canonical_codes_round_trip() {
        for e in 0..32u32 {
            for m in [0u32, 1, 17, 255, 256, 300, 511] {
                for (g, b) in [(0u32, 0u32), (m / 2, m / 3), (m, m)] {
                    let p = m | (g << 9) | (b << 18) | (e << 27);
                    let d = decode_rgb9e5(p);
                    assert_eq!(d.map(f64::from), rgb9e5_f64(p), "decode {p:#x}");
                    // the encoder picks the smallest exponent whose mantissas fit, so a
                    // code round-trips when its largest mantissa is >= 256 (or exponent 0)
                    let canonical = e == 0 || m.max(g).max(b) >= 256;
                    if canonical && m > 0 {
                        assert_eq!(encode_rgb9e5(d), p, "encode(decode({p:#x}))");
                    }
                }
            }
        }
    }

    #[test]
    fn half_saturates_finite_values() {
        assert_eq!(half::f16::from_bits(half_saturating(1e6)).to_f32(), 65504.0);
        assert_eq!(half::f16::from_bits(half_saturating(-70000.0)).to_f32(), -65504.0);
        assert_eq!(half::f16::from_bits(half_saturating(65519.0)).to_f32(), 65504.0);
        assert!(half::f16::from_bits(half_saturating(f32::INFINITY)).to_f32().is_infinite());
        assert!(half::f16::from_bits(half_saturating(f32::NAN)).to_f32().is_nan());
        assert_eq!(half_saturating(0.5), 0x3800);
    }

    #[test]
    fn alignment_is_lcm_of_block_and_4() {
        assert_eq!(level_alignment(PixelFormat::R8_UNORM), 4);
        assert_eq!(level_alignment(PixelFormat::R8G8B8_UNORM), 12);
        assert_eq!(level_alignment(PixelFormat::R16G16B16A16_SFLOAT), 8);
        assert_eq!(level_alignment(PixelFormat::R32G32B32A32_SFLOAT), 16);
        assert_eq!(level_alignment(PixelFormat::E5B9G9R9_UFLOAT_PACK32), 4);
    }

    #[test]
    fn key_value_data_is_sorted_padded_and_nul_terminated() {
        let kvd = key_value_data(&[("texforgeLightmap", "irradiance / pi"), ("Author", "x")]);
        assert_eq!(kvd.len() % 4, 0);
        let pairs: Vec<(String, Vec<u8>)> =
            ktx2::KeyValueDataIterator::new(&kvd).map(|(k, v)| (k.to_string(), v.to_vec())).collect();
        // byte order: upper case sorts before lower case
        assert_eq!(pairs[0], ("Author".to_string(), b"x\0".to_vec()));
        assert_eq!(pairs[1], ("KTXorientation".to_string(), b"rd\0".to_vec()));
        assert_eq!(pairs[2], ("KTXwriter".to_string(), format!("{WRITER}\0").into_bytes()));
        assert_eq!(pairs[3], ("texforgeLightmap".to_string(), b"irradiance / pi\0".to_vec()));
    }

    #[test]
    fn reserved_metadata_keys_are_refused() {
        let t = Texture::single(Image::new(2, 2, 4));
        let err = write(Path::new("t.ktx2"), &t, PixelFormat::R8G8B8A8_UNORM, &[("KTXmine", "v")]).unwrap_err();
        assert!(err.to_string().contains("'KTXmine' is reserved"), "{err}");
    }

    fn sample_file() -> Vec<u8> {
        let levels = (0..3).map(|l| Image::from_fn(4 >> l, 4 >> l, 4, |x, y, c| (x + y + c as u32) as f32 / 10.0));
        write(Path::new("t.ktx2"), &Texture::mip(levels.collect()), PixelFormat::R8G8B8A8_UNORM, &[]).unwrap()
    }

    #[test]
    fn every_truncation_is_an_error_not_a_panic() {
        let bytes = sample_file();
        let opts = ReadOptions::default();
        assert!(read(Path::new("t.ktx2"), &bytes, &opts).is_ok());
        for n in 0..bytes.len() {
            let r = read(Path::new("t.ktx2"), &bytes[..n], &opts);
            assert!(r.is_err(), "prefix of {n} of {} bytes was accepted", bytes.len());
        }
    }

    #[test]
    fn corrupted_bytes_never_panic() {
        let bytes = sample_file();
        let opts = ReadOptions::default();
        // every single byte of the header, index, DFD and KVD set to each of a few values
        let meta_end = u32::from_le_bytes(bytes[56..60].try_into().unwrap()) as usize
            + u32::from_le_bytes(bytes[60..64].try_into().unwrap()) as usize;
        for i in 0..meta_end {
            for v in [0u8, 1, 3, 6, 0x7f, 0x80, 0xfe, 0xff] {
                let mut b = bytes.clone();
                b[i] = v;
                let _ = read(Path::new("t.ktx2"), &b, &opts);
            }
        }
        // deterministic xorshift; corrupt 1-3 bytes of the header, index or DFD at a time
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        for _ in 0..3000 {
            let mut b = bytes.clone();
            for _ in 0..1 + next() % 3 {
                let i = (next() % bytes.len() as u64) as usize;
                b[i] = next() as u8;
            }
            let _ = read(Path::new("t.ktx2"), &b, &opts);
        }
    }

    #[test]
    fn limits_are_checked_from_the_header() {
        let bytes = sample_file();
        // 4x4 + 2x2 + 1x1 texels x 4 channels x 4 bytes = 336 bytes decoded
        let mut opts = ReadOptions { limits: Limits { max_bytes: 335, ..Limits::default() }, ..Default::default() };
        assert!(matches!(
            read(Path::new("t.ktx2"), &bytes, &opts).map_err(Error::into_cause),
            Err(Error::Limits { .. })
        ));
        opts.limits.max_bytes = 336;
        assert!(read(Path::new("t.ktx2"), &bytes, &opts).is_ok());
        opts.limits = Limits { max_side: 3, ..Limits::default() };
        assert!(matches!(
            read(Path::new("t.ktx2"), &bytes, &opts).map_err(Error::into_cause),
            Err(Error::Limits { .. })
        ));
    }
}
