//! KTX2 texel formats: the Vulkan format of each [`PixelFormat`], its block
//! size and alignment, the default choice for a source, and the sample codecs
//! that pack linear f32 into texels and back (UNORM, sRGB, half, float, E5B9G9R9).

use ktx2::Format;

use super::super::halves_saturating;
use crate::image::{ColorSpace, Image, srgb};
use crate::io::{FileFormat, PixelFormat, SourceInfo};

/// How the samples of a format are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Samples {
    Unorm8,
    Srgb8,
    Unorm16,
    Half,
    Float,
    Rgb9e5,
    /// 4x4 blocks (`compress`), never a row of samples.
    Block,
}

pub(crate) fn samples(format: PixelFormat) -> Samples {
    use PixelFormat::*;
    match format {
        R8_UNORM | R8G8_UNORM | R8G8B8_UNORM | R8G8B8A8_UNORM => Samples::Unorm8,
        R8_SRGB | R8G8B8_SRGB | R8G8B8A8_SRGB => Samples::Srgb8,
        R16_UNORM | R16G16_UNORM | R16G16B16A16_UNORM => Samples::Unorm16,
        R16_SFLOAT | R16G16_SFLOAT | R16G16B16A16_SFLOAT => Samples::Half,
        R32_SFLOAT | R32G32_SFLOAT | R32G32B32A32_SFLOAT => Samples::Float,
        E5B9G9R9_UFLOAT_PACK32 => Samples::Rgb9e5,
        _ => Samples::Block,
    }
}

/// The Vulkan `VkFormat` of a texel format; None for the Basis Universal
/// ones (VK_FORMAT_UNDEFINED, the DFD describes them).
pub(crate) fn vk_format(format: PixelFormat) -> Option<Format> {
    use PixelFormat::*;
    Some(match format {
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
        BC1_RGB_UNORM_BLOCK => Format::BC1_RGB_UNORM_BLOCK,
        BC1_RGB_SRGB_BLOCK => Format::BC1_RGB_SRGB_BLOCK,
        BC3_UNORM_BLOCK => Format::BC3_UNORM_BLOCK,
        BC3_SRGB_BLOCK => Format::BC3_SRGB_BLOCK,
        BC4_UNORM_BLOCK => Format::BC4_UNORM_BLOCK,
        BC5_UNORM_BLOCK => Format::BC5_UNORM_BLOCK,
        BC6H_UFLOAT_BLOCK => Format::BC6H_UFLOAT_BLOCK,
        BC7_UNORM_BLOCK => Format::BC7_UNORM_BLOCK,
        BC7_SRGB_BLOCK => Format::BC7_SRGB_BLOCK,
        ASTC_4x4_UNORM_BLOCK => Format::ASTC_4x4_UNORM_BLOCK,
        ASTC_4x4_SRGB_BLOCK => Format::ASTC_4x4_SRGB_BLOCK,
        ASTC_5x4_UNORM_BLOCK => Format::ASTC_5x4_UNORM_BLOCK,
        ASTC_5x4_SRGB_BLOCK => Format::ASTC_5x4_SRGB_BLOCK,
        ASTC_5x5_UNORM_BLOCK => Format::ASTC_5x5_UNORM_BLOCK,
        ASTC_5x5_SRGB_BLOCK => Format::ASTC_5x5_SRGB_BLOCK,
        ASTC_6x5_UNORM_BLOCK => Format::ASTC_6x5_UNORM_BLOCK,
        ASTC_6x5_SRGB_BLOCK => Format::ASTC_6x5_SRGB_BLOCK,
        ASTC_6x6_UNORM_BLOCK => Format::ASTC_6x6_UNORM_BLOCK,
        ASTC_6x6_SRGB_BLOCK => Format::ASTC_6x6_SRGB_BLOCK,
        ASTC_8x5_UNORM_BLOCK => Format::ASTC_8x5_UNORM_BLOCK,
        ASTC_8x5_SRGB_BLOCK => Format::ASTC_8x5_SRGB_BLOCK,
        ASTC_8x6_UNORM_BLOCK => Format::ASTC_8x6_UNORM_BLOCK,
        ASTC_8x6_SRGB_BLOCK => Format::ASTC_8x6_SRGB_BLOCK,
        ASTC_8x8_UNORM_BLOCK => Format::ASTC_8x8_UNORM_BLOCK,
        ASTC_8x8_SRGB_BLOCK => Format::ASTC_8x8_SRGB_BLOCK,
        ASTC_10x5_UNORM_BLOCK => Format::ASTC_10x5_UNORM_BLOCK,
        ASTC_10x5_SRGB_BLOCK => Format::ASTC_10x5_SRGB_BLOCK,
        ASTC_10x6_UNORM_BLOCK => Format::ASTC_10x6_UNORM_BLOCK,
        ASTC_10x6_SRGB_BLOCK => Format::ASTC_10x6_SRGB_BLOCK,
        ASTC_10x8_UNORM_BLOCK => Format::ASTC_10x8_UNORM_BLOCK,
        ASTC_10x8_SRGB_BLOCK => Format::ASTC_10x8_SRGB_BLOCK,
        ASTC_10x10_UNORM_BLOCK => Format::ASTC_10x10_UNORM_BLOCK,
        ASTC_10x10_SRGB_BLOCK => Format::ASTC_10x10_SRGB_BLOCK,
        ASTC_12x10_UNORM_BLOCK => Format::ASTC_12x10_UNORM_BLOCK,
        ASTC_12x10_SRGB_BLOCK => Format::ASTC_12x10_SRGB_BLOCK,
        ASTC_12x12_UNORM_BLOCK => Format::ASTC_12x12_UNORM_BLOCK,
        ASTC_12x12_SRGB_BLOCK => Format::ASTC_12x12_SRGB_BLOCK,
        ETC2_R8G8B8_UNORM_BLOCK => Format::ETC2_R8G8B8_UNORM_BLOCK,
        ETC2_R8G8B8_SRGB_BLOCK => Format::ETC2_R8G8B8_SRGB_BLOCK,
        ETC2_R8G8B8A8_UNORM_BLOCK => Format::ETC2_R8G8B8A8_UNORM_BLOCK,
        ETC2_R8G8B8A8_SRGB_BLOCK => Format::ETC2_R8G8B8A8_SRGB_BLOCK,
        UASTC_4x4_UNORM | UASTC_4x4_SRGB | ETC1S_UNORM | ETC1S_SRGB => return None,
    })
}

/// The texel format of a `VkFormat` value, if texforge handles it.
pub(crate) fn from_vk(value: u32) -> Option<PixelFormat> {
    PixelFormat::ALL.into_iter().find(|&f| vk_format(f).is_some_and(|v| v.value() == value))
}

/// Bytes of one texel block: a texel of the uncompressed formats, a block
/// (4x4 texels, ASTC's up to 12x12) of the block formats.
pub(crate) fn texel_block_size(format: PixelFormat) -> usize {
    let per_sample = match samples(format) {
        Samples::Unorm8 | Samples::Srgb8 => 1,
        Samples::Unorm16 | Samples::Half => 2,
        Samples::Float => 4,
        Samples::Rgb9e5 => return 4,
        Samples::Block => return format.codec().map_or(16, crate::compress::Codec::block_bytes),
    };
    per_sample * format.channels()
}

/// Bytes of one w x h image in `format` (whole blocks for the block formats).
pub(crate) fn image_bytes(format: PixelFormat, w: u64, h: u64) -> u64 {
    let b = texel_block_size(format) as u64;
    match format.codec() {
        Some(codec) => {
            let (bx, by) = codec.blocks(w, h);
            bx * by * b
        }
        None => w * h * b,
    }
}

/// Bits per channel as stored (9 for E5B9G9R9's mantissas).
pub(crate) fn bits_per_channel(format: PixelFormat) -> u8 {
    match samples(format) {
        Samples::Unorm8 | Samples::Srgb8 => 8,
        Samples::Unorm16 | Samples::Half => 16,
        Samples::Float => 32,
        Samples::Rgb9e5 => 9,
        Samples::Block if format == PixelFormat::BC6H_UFLOAT_BLOCK => 16,
        Samples::Block => 8,
    }
}

pub(crate) fn is_float(format: PixelFormat) -> bool {
    matches!(samples(format), Samples::Half | Samples::Float | Samples::Rgb9e5)
        || format == PixelFormat::BC6H_UFLOAT_BLOCK
}

/// How a container (KTX2, DDS) stored texels of `format` in `color_space`:
/// the format's name, bits and sample type.
pub(crate) fn source_info(file: FileFormat, format: PixelFormat, color_space: ColorSpace) -> SourceInfo {
    SourceInfo {
        format: file,
        encoding: format.vk_name(),
        bits_per_channel: bits_per_channel(format),
        float: is_float(format),
        color_space,
        color_source: None,
    }
}

/// A container's levels as read, level 0 first: one level is a singular texture.
pub(crate) fn stored_levels(mut levels: Vec<Vec<Image>>) -> crate::image::Levels<Vec<Image>> {
    if levels.len() == 1 {
        crate::image::Levels::Singular(levels.pop().expect("one level"))
    } else {
        crate::image::Levels::Mip(levels)
    }
}

/// The alignment of every level's offset: lcm(texel block size, 4).
pub(crate) fn level_alignment(format: PixelFormat) -> usize {
    let b = texel_block_size(format);
    b / gcd(b, 4) * 4
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// True where channel `i` of a `channels`-channel texel is alpha (always
/// linear): the 4th. KTX2's 2-channel formats are R,G, never gray + alpha.
pub(crate) fn is_alpha(i: usize, channels: usize) -> bool {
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
pub(crate) fn default_format(image: &Image, source: &SourceInfo) -> PixelFormat {
    use PixelFormat::*;
    let srgb = image.color_space == ColorSpace::Srgb;
    let own = (source.format == FileFormat::Ktx2).then(|| PixelFormat::from_name(&source.encoding)).flatten();
    // (a block-compressed source is not compressed again by default: its decoded texels are kept)
    if let Some(own) = own
        && own.codec().is_none()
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
pub(crate) const PARALLEL_SAMPLES: usize = 1 << 15;

const RGB9E5_MANTISSA_BITS: i32 = 9;
const RGB9E5_BIAS: i32 = 15;
const RGB9E5_MAX_EXP: i32 = 31;

/// Linear RGB -> E5B9G9R9_UFLOAT_PACK32, exactly the shared-exponent
/// conversion of the Vulkan specification ("Shared exponent conversion",
/// after EXT_texture_shared_exponent): channels clamped to [0, sharedexp_max]
/// (negatives and NaN to 0), the exponent from the largest channel, and
/// bumped by one when that channel's mantissa rounds up to 2^9. Computed in
/// f64, where every step is exact.
#[must_use]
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
#[must_use]
pub fn decode_rgb9e5(packed: u32) -> [f32; 3] {
    let exp = (packed >> 27) as i32;
    // 2^(exp - 24) for exp in 0..=31 is a normal f32: build it from its bits
    let scale = f32::from_bits(((exp - RGB9E5_BIAS - RGB9E5_MANTISSA_BITS + 127) as u32) << 23);
    [packed & 0x1ff, (packed >> 9) & 0x1ff, (packed >> 18) & 0x1ff].map(|m| m as f32 * scale)
}

/// Encode one row of linear samples (`channels` interleaved) into `out`.
pub(crate) fn encode_row(src: &[f32], channels: usize, kind: Samples, out: &mut [u8]) {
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
            let mut halves = [half::f16::ZERO; 256];
            for (o, s) in out.chunks_mut(2 * halves.len()).zip(src.chunks(halves.len())) {
                let h = &mut halves[..s.len()];
                halves_saturating(s, h);
                for (o, h) in o.chunks_exact_mut(2).zip(h.iter()) {
                    o.copy_from_slice(&h.to_bits().to_le_bytes());
                }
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
        // (block formats go through `compress` a whole image at a time, never a row)
        Samples::Block => debug_assert!(false, "a row of a block format"),
    }
}

/// Decode one row of stored samples into linear f32 (`channels` interleaved).
/// `srgb_colour` applies the sRGB curve to colour channels.
pub(crate) fn decode_row(src: &[u8], channels: usize, kind: Samples, srgb_colour: bool, out: &mut [f32]) {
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
        // (block formats are decoded by `compress` a whole image at a time, never a row)
        Samples::Block => debug_assert!(false, "a row of a block format"),
    }
}

// ---------------------------------------------------------------------------
// Writer

impl PixelFormat {
    /// The `VkFormat` value of this format, as stored in a KTX2 header.
    #[must_use]
    pub fn vk_value(self) -> u32 {
        vk_format(self).map_or(0, |v| v.value())
    }

    /// The texel format of a `VkFormat` value, if texforge handles it.
    #[must_use]
    pub fn from_vk_value(value: u32) -> Option<Self> {
        from_vk(value)
    }

    /// Bytes of one texel (the texel block of these uncompressed formats).
    #[must_use]
    pub fn texel_block_size(self) -> usize {
        texel_block_size(self)
    }

    /// The alignment of every KTX2 level's offset: lcm(texel block size, 4).
    #[must_use]
    pub fn level_alignment(self) -> usize {
        level_alignment(self)
    }
}
