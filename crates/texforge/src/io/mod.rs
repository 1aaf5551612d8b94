//! Reading and writing files. Pixels are decoded here, once, into linear f32
//! [`Image`]s and encoded here again; nothing else in the crate touches bytes.
//!
//! - `reader`: [`Reader`] on any `BufRead + Seek`, [`read`] (a file), [`read_bytes`] (memory)
//! - `writer`: [`encode`] / [`write_to`] by the [`Encoding`] alone, [`write`](fn@write) (a file, atomically)
//! - `common`: PNG, JPEG, TGA, Radiance HDR through the `image` and `png` crates
//! - `exr`: OpenEXR through `exr` (single, mip and rip levels)
//! - `ktx2`: KTX 2.0, read with the `ktx2` crate, written by us on its types
//! - `probe`: [`probe`], a file's sizes and samples from its header alone
//! - `reads`: [`record_reads`], the input files a process opened (for depfiles)
//! - `atomic`: write to a temporary file beside the target, then rename ([`OutputSet`] for several)
//!
//! The decoders and encoders work on memory and name no file; [`read`] and
//! [`write`](fn@write) wrap their errors in [`Error::At`] with the path.

pub(crate) mod atomic;
mod common;
mod dds;
mod exr;
mod ktx2;
mod probe;
mod reader;
mod reads;
mod writer;

pub use atomic::{OutputSet, check_parent, staged_path, write_bytes as write_file};
pub use common::Srgb8Rows;
pub use ktx2::{
    HeaderSummary as Ktx2HeaderSummary, decode_rgb9e5, encode_rgb9e5, header_summary as ktx2_header_summary,
    set_zstd as set_ktx2_zstd, zstd as ktx2_zstd,
};
pub use probe::{Probe, probe};
pub use reader::{Reader, open_keeping_srgb8, read, read_bytes, read_keeping_srgb8};
pub(crate) use reads::note_read;
pub use reads::{record_reads, recorded_reads};
pub use writer::{
    encode, write, write_ktx2_encoded, write_ktx2_encoded_arriving, write_png_linear8, write_png_srgb8, write_to,
    write_to_with_metadata, write_with_metadata,
};

use std::path::Path;

use crate::error::{Error, Limit, Result};
use crate::image::{ColorSpace, Image, Semantic, Texture};

/// The largest finite half value.
const HALF_MAX: f32 = 65504.0;

/// f32 -> IEEE half, round to nearest even; finite values beyond the half
/// range saturate to +-65504 instead of overflowing to infinity (an asset
/// pipeline should not turn a bright texel into Inf). Inf and NaN stay.
/// Shared by the KTX2 and OpenEXR writers: every value of `src` into `out`,
/// a chunk at a time by `half`'s slice conversion (F16C, eight lanes at once,
/// where the CPU has it; its portable conversion elsewhere).
pub(crate) fn halves_saturating(src: &[f32], out: &mut [half::f16]) {
    use half::slice::HalfFloatSliceExt;
    const CHUNK: usize = 256;
    let mut clamped = [0f32; CHUNK];
    for (s, o) in src.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
        let c = &mut clamped[..s.len()];
        for (c, &v) in c.iter_mut().zip(s) {
            *c = half_clamp(v);
        }
        o.convert_from_f32_slice(c);
    }
}

#[inline]
fn half_clamp(v: f32) -> f32 {
    if v.is_finite() { v.clamp(-HALF_MAX, HALF_MAX) } else { v }
}

/// One value as [`halves_saturating`] converts it, a value at a time (the
/// reference the slice conversion is tested against).
#[cfg(test)]
pub(crate) fn half_saturating(v: f32) -> u16 {
    half::f16::from_f32(half_clamp(v)).to_bits()
}

/// The container formats texforge knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FileFormat {
    Png,
    Jpeg,
    Tga,
    Hdr,
    Exr,
    Ktx2,
    Dds,
}

impl FileFormat {
    /// The format named by the path's extension (case-insensitive).
    ///
    /// # Errors
    /// [`Error::Unsupported`] about `path` for an extension texforge does not know.
    pub fn from_path(path: &Path) -> Result<Self> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        Ok(match ext.as_deref() {
            Some("png") => FileFormat::Png,
            Some("jpg" | "jpeg") => FileFormat::Jpeg,
            Some("tga") => FileFormat::Tga,
            Some("hdr") => FileFormat::Hdr,
            Some("exr") => FileFormat::Exr,
            Some("ktx2") => FileFormat::Ktx2,
            Some("dds") => FileFormat::Dds,
            Some(other) => {
                return Err(Error::unsupported(format!(
                    "unknown extension '.{other}' (known: .png .jpg .jpeg .tga .hdr .exr .ktx2 .dds)"
                ))
                .at(path));
            }
            None => {
                return Err(Error::unsupported(
                    "no file extension to tell the format (.png .jpg .tga .hdr .exr .ktx2)",
                )
                .at(path));
            }
        })
    }

    /// The format that a file's first bytes announce, if any.
    #[must_use]
    pub fn sniff(bytes: &[u8]) -> Option<Self> {
        if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
            Some(FileFormat::Png)
        } else if bytes.starts_with(&[0xFF, 0xD8, 0xFF]) {
            Some(FileFormat::Jpeg)
        } else if bytes.starts_with(b"#?RADIANCE") || bytes.starts_with(b"#?RGBE") {
            Some(FileFormat::Hdr)
        } else if bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
            Some(FileFormat::Exr)
        } else if bytes.starts_with(&[0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A]) {
            Some(FileFormat::Ktx2)
        } else if bytes.starts_with(b"DDS ") {
            Some(FileFormat::Dds)
        } else {
            None // TGA has no magic number
        }
    }

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            FileFormat::Png => "PNG",
            FileFormat::Jpeg => "JPEG",
            FileFormat::Tga => "TGA",
            FileFormat::Hdr => "Radiance HDR",
            FileFormat::Exr => "OpenEXR",
            FileFormat::Ktx2 => "KTX2",
            FileFormat::Dds => "DDS",
        }
    }
}

/// Size limits checked from the header, before any pixel is decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Largest width or height, in texels.
    pub max_side: u32,
    /// Largest width x height of one image, in texels.
    pub max_pixels: u64,
    /// Largest decoded size of the whole file (all levels, faces, layers) as f32 texels, in bytes.
    pub max_bytes: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { max_side: 32768, max_pixels: 32768 * 32768, max_bytes: 2 << 30 }
    }
}

impl Limits {
    /// Refuse an image of w x h x channels before decoding it; `total_bytes`
    /// is the decoded f32 size of everything the file holds.
    ///
    /// # Errors
    /// [`Error::Limits`] naming the limit exceeded; [`Error::InvalidInput`] for a zero size.
    pub fn check(&self, w: u64, h: u64, total_bytes: u64) -> Result<()> {
        if w == 0 || h == 0 {
            return Err(Error::invalid(format!("image is {w}x{h}: zero-sized images hold no texels")));
        }
        if w > self.max_side as u64 || h > self.max_side as u64 {
            return Err(Error::limits(
                Limit::MaxSide(self.max_side),
                format!("{w}x{h} exceeds the limit of {} texels per side", self.max_side),
            ));
        }
        if w * h > self.max_pixels {
            return Err(Error::limits(
                Limit::MaxPixels(self.max_pixels),
                format!("{w}x{h} = {} texels exceeds the limit of {} texels", w * h, self.max_pixels),
            ));
        }
        if total_bytes > self.max_bytes {
            return Err(Error::limits(
                Limit::MaxBytes(self.max_bytes),
                format!(
                    "decoded size {} exceeds the limit of {} ({} bytes)",
                    human_bytes(total_bytes),
                    human_bytes(self.max_bytes),
                    self.max_bytes
                ),
            ));
        }
        Ok(())
    }
}

/// Bytes as "1.5 GiB" for messages.
#[must_use]
pub fn human_bytes(b: u64) -> String {
    const UNITS: [&str; 4] = ["B", "KiB", "MiB", "GiB"];
    let mut v = b as f64;
    let mut u = 0;
    while v >= 1024.0 && u < UNITS.len() - 1 {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 { format!("{b} B") } else { format!("{v:.1} {}", UNITS[u]) }
}

/// What to do with NaN and infinite values in float inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum NonFinite {
    /// Refuse the file, naming the count and the first position (the default).
    #[default]
    Refuse,
    /// Keep them (for `info`, which reports them).
    Allow,
    /// NaN -> 0, +Inf -> the channel's largest finite value in the file,
    /// -Inf -> its smallest (0 where the channel holds none).
    Clamp,
    /// NaN and +-Inf -> 0.
    Zero,
}

/// How to read a file.
#[derive(Debug, Clone, Copy, Default)]
pub struct ReadOptions {
    pub limits: Limits,
    pub nonfinite: NonFinite,
    /// Override the colour space the file implies (e.g. a PNG that holds a
    /// normal map or a height field is linear data, not sRGB colour).
    pub assume: Option<ColorSpace>,
}

/// How the samples were stored in the file.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct SourceInfo {
    pub format: FileFormat,
    /// The stored encoding in the file's own terms, e.g. "RGBA8", "R16G16B16A16_SFLOAT", "half".
    pub encoding: String,
    /// Bits per channel as stored (9 for E5B9G9R9's mantissa, 16 for half).
    pub bits_per_channel: u8,
    /// True when the stored samples are floating point.
    pub float: bool,
    /// The colour space the file declares or implies.
    pub color_space: ColorSpace,
    /// What in the file decided the colour space, where the format has a
    /// choice (PNG: "sRGB chunk", "gAMA 1.0 (linear)", "no colour chunk ...").
    pub color_source: Option<String>,
}

/// A decoded file: the texture, and how it was stored.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub texture: Texture,
    pub source: SourceInfo,
}

/// An 8-bit image whose colour channels are sRGB-encoded, as its codes:
/// what [`read`](fn@read) decodes through the sRGB table (colour) and /255
/// (alpha, straight), kept as bytes (one a sample instead of four).
#[derive(Debug, Clone)]
pub struct Srgb8 {
    pub width: u32,
    pub height: u32,
    /// 1 to 4; the last of 2 or 4 is alpha.
    pub channels: usize,
    /// Row by row, `width * height * channels` bytes.
    pub codes: Vec<u8>,
    pub source: SourceInfo,
}

impl Srgb8 {
    /// The image [`read`](fn@read) would have given: linear f32.
    #[must_use]
    pub fn into_loaded(self) -> Loaded {
        common::srgb8_loaded(self)
    }
}

/// What [`read_keeping_srgb8`] gives.
#[derive(Debug, Clone)]
pub enum Decoded {
    /// An 8-bit sRGB file, as its codes.
    Srgb8(Srgb8),
    /// Any other file, as [`read`](fn@read) decodes it.
    Texture(Loaded),
}

/// Texel formats of the KTX2 writer (Vulkan names) that texforge writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[allow(non_camel_case_types)]
pub enum PixelFormat {
    R8_UNORM,
    R8G8_UNORM,
    R8G8B8_UNORM,
    R8G8B8A8_UNORM,
    R8_SRGB,
    R8G8B8_SRGB,
    R8G8B8A8_SRGB,
    R16_UNORM,
    R16G16_UNORM,
    R16G16B16A16_UNORM,
    R16_SFLOAT,
    R16G16_SFLOAT,
    R16G16B16A16_SFLOAT,
    R32_SFLOAT,
    R32G32_SFLOAT,
    R32G32B32A32_SFLOAT,
    E5B9G9R9_UFLOAT_PACK32,
    // block-compressed (`compress`; 4x4 texels a block but for ASTC's larger ones)
    BC1_RGB_UNORM_BLOCK,
    BC1_RGB_SRGB_BLOCK,
    BC3_UNORM_BLOCK,
    BC3_SRGB_BLOCK,
    BC4_UNORM_BLOCK,
    BC5_UNORM_BLOCK,
    BC6H_UFLOAT_BLOCK,
    BC7_UNORM_BLOCK,
    BC7_SRGB_BLOCK,
    ASTC_4x4_UNORM_BLOCK,
    ASTC_4x4_SRGB_BLOCK,
    ASTC_5x4_UNORM_BLOCK,
    ASTC_5x4_SRGB_BLOCK,
    ASTC_5x5_UNORM_BLOCK,
    ASTC_5x5_SRGB_BLOCK,
    ASTC_6x5_UNORM_BLOCK,
    ASTC_6x5_SRGB_BLOCK,
    ASTC_6x6_UNORM_BLOCK,
    ASTC_6x6_SRGB_BLOCK,
    ASTC_8x5_UNORM_BLOCK,
    ASTC_8x5_SRGB_BLOCK,
    ASTC_8x6_UNORM_BLOCK,
    ASTC_8x6_SRGB_BLOCK,
    ASTC_8x8_UNORM_BLOCK,
    ASTC_8x8_SRGB_BLOCK,
    ASTC_10x5_UNORM_BLOCK,
    ASTC_10x5_SRGB_BLOCK,
    ASTC_10x6_UNORM_BLOCK,
    ASTC_10x6_SRGB_BLOCK,
    ASTC_10x8_UNORM_BLOCK,
    ASTC_10x8_SRGB_BLOCK,
    ASTC_10x10_UNORM_BLOCK,
    ASTC_10x10_SRGB_BLOCK,
    ASTC_12x10_UNORM_BLOCK,
    ASTC_12x10_SRGB_BLOCK,
    ASTC_12x12_UNORM_BLOCK,
    ASTC_12x12_SRGB_BLOCK,
    ETC2_R8G8B8_UNORM_BLOCK,
    ETC2_R8G8B8_SRGB_BLOCK,
    ETC2_R8G8B8A8_UNORM_BLOCK,
    ETC2_R8G8B8A8_SRGB_BLOCK,
    // Basis Universal (no vkFormat: KTX2's DFD names them): UASTC 4x4 blocks,
    // and ETC1S with BasisLZ supercompression (codebooks shared by every image)
    UASTC_4x4_UNORM,
    UASTC_4x4_SRGB,
    ETC1S_UNORM,
    ETC1S_SRGB,
}

/// How hard the PNG writer compresses: the same pixels at every level, in
/// files of different sizes written at different speeds. Measured on a
/// 4096² photograph-like RGBA image and a 4096² normal map (AMD EPYC, one
/// thread): `Fast` 0.19 s / 0.09 s for 0.65 / 0.35 bytes a pixel,
/// `Balanced` 3.3 s / 2.2 s for 0.59 / 0.29, `High` 9.8 s / 7.3 s for 0.57 / 0.28.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PngCompression {
    /// fdeflate's PNG-tuned encoder: about 20x faster than `Balanced`, files 10-20% larger.
    Fast,
    /// zlib's default trade-off (miniz_oxide): the files texforge has always written.
    #[default]
    Balanced,
    /// Slow, a few per cent smaller than `Balanced`.
    High,
}

static PNG_COMPRESSION: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(1);

/// Set how every PNG this process writes from now on is compressed (a
/// process-wide choice, as a command line makes it once; `Balanced` unless set).
pub fn set_png_compression(c: PngCompression) {
    PNG_COMPRESSION.store(c as u8, std::sync::atomic::Ordering::Relaxed);
}

/// The compression [`set_png_compression`] chose.
#[must_use]
pub fn png_compression() -> PngCompression {
    match PNG_COMPRESSION.load(std::sync::atomic::Ordering::Relaxed) {
        0 => PngCompression::Fast,
        2 => PngCompression::High,
        _ => PngCompression::Balanced,
    }
}

/// The lossless compression of OpenEXR outputs (the same values at every
/// choice; see BENCHMARKS.md and the README for their speed and size).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ExrCompression {
    /// Deflate over 16 scanlines (or per tile): the best general ratio,
    /// read everywhere; the files texforge has always written.
    #[default]
    Zip,
    /// Wavelet and Huffman: faster to write than ZIP, often smaller on noisy half data.
    Piz,
    /// Run lengths: fast, large on photographic data.
    Rle,
    /// Stored as they are.
    None,
}

static EXR_COMPRESSION: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

/// Set how every OpenEXR file this process writes from now on is compressed
/// (a process-wide choice, as [`set_png_compression`]; `Zip` unless set).
pub fn set_exr_compression(c: ExrCompression) {
    EXR_COMPRESSION.store(c as u8, std::sync::atomic::Ordering::Relaxed);
}

/// The compression [`set_exr_compression`] chose.
#[must_use]
pub fn exr_compression() -> ExrCompression {
    match EXR_COMPRESSION.load(std::sync::atomic::Ordering::Relaxed) {
        1 => ExrCompression::Piz,
        2 => ExrCompression::Rle,
        3 => ExrCompression::None,
        _ => ExrCompression::Zip,
    }
}

/// How to encode the output file's samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// PNG of 8 or 16 bits per channel; sRGB curve if the image's colour space is sRGB.
    Png { bits: u8 },
    /// OpenEXR, half (16-bit) or full float samples.
    Exr { half: bool },
    /// KTX2 in the given texel format.
    Ktx2(PixelFormat),
    /// DDS (DX10 header) in the given texel format (one that has a DXGI format).
    Dds(PixelFormat),
}

impl Encoding {
    /// The default encoding for an image written to `format`, from what the
    /// source stored, so that no bit is dropped without `--format`: KTX2 see
    /// `ktx2::default_format`; PNG 16-bit for 16-bit, float and linear-colour
    /// sources (which 8-bit sRGB codes would merge), else 8-bit; OpenEXR float
    /// for 32-bit float and 16-bit integer sources (half holds 11 bits), else half.
    #[must_use]
    pub fn default_for(format: FileFormat, image: &Image, source: &SourceInfo) -> Option<Self> {
        let wide = source.bits_per_channel > 8 && source.format != FileFormat::Hdr;
        match format {
            FileFormat::Png => {
                let linear_colour = image.semantic == Semantic::Color && image.color_space == ColorSpace::Linear;
                Some(Encoding::Png { bits: if wide || source.float || linear_colour { 16 } else { 8 } })
            }
            FileFormat::Exr => {
                let half = !wide || (source.float && source.bits_per_channel <= 16);
                Some(Encoding::Exr { half })
            }
            FileFormat::Ktx2 => Some(Encoding::Ktx2(ktx2::default_format(image, source))),
            // (KTX2's default where DXGI has it; the sRGB gray and 3-channel ones become RGBA8)
            FileFormat::Dds => Some(Encoding::Dds(match ktx2::default_format(image, source) {
                f if dds::dxgi_format(f).is_some() => f,
                f if f.is_srgb() => PixelFormat::R8G8B8A8_SRGB,
                _ => PixelFormat::R8G8B8A8_UNORM,
            })),
            _ => None,
        }
    }
}

impl PixelFormat {
    /// Every format, for `--help` and tests.
    pub const ALL: [PixelFormat; 62] = [
        PixelFormat::R8_UNORM,
        PixelFormat::R8G8_UNORM,
        PixelFormat::R8G8B8_UNORM,
        PixelFormat::R8G8B8A8_UNORM,
        PixelFormat::R8_SRGB,
        PixelFormat::R8G8B8_SRGB,
        PixelFormat::R8G8B8A8_SRGB,
        PixelFormat::R16_UNORM,
        PixelFormat::R16G16_UNORM,
        PixelFormat::R16G16B16A16_UNORM,
        PixelFormat::R16_SFLOAT,
        PixelFormat::R16G16_SFLOAT,
        PixelFormat::R16G16B16A16_SFLOAT,
        PixelFormat::R32_SFLOAT,
        PixelFormat::R32G32_SFLOAT,
        PixelFormat::R32G32B32A32_SFLOAT,
        PixelFormat::E5B9G9R9_UFLOAT_PACK32,
        PixelFormat::BC1_RGB_UNORM_BLOCK,
        PixelFormat::BC1_RGB_SRGB_BLOCK,
        PixelFormat::BC3_UNORM_BLOCK,
        PixelFormat::BC3_SRGB_BLOCK,
        PixelFormat::BC4_UNORM_BLOCK,
        PixelFormat::BC5_UNORM_BLOCK,
        PixelFormat::BC6H_UFLOAT_BLOCK,
        PixelFormat::BC7_UNORM_BLOCK,
        PixelFormat::BC7_SRGB_BLOCK,
        PixelFormat::ASTC_4x4_UNORM_BLOCK,
        PixelFormat::ASTC_4x4_SRGB_BLOCK,
        PixelFormat::ASTC_5x4_UNORM_BLOCK,
        PixelFormat::ASTC_5x4_SRGB_BLOCK,
        PixelFormat::ASTC_5x5_UNORM_BLOCK,
        PixelFormat::ASTC_5x5_SRGB_BLOCK,
        PixelFormat::ASTC_6x5_UNORM_BLOCK,
        PixelFormat::ASTC_6x5_SRGB_BLOCK,
        PixelFormat::ASTC_6x6_UNORM_BLOCK,
        PixelFormat::ASTC_6x6_SRGB_BLOCK,
        PixelFormat::ASTC_8x5_UNORM_BLOCK,
        PixelFormat::ASTC_8x5_SRGB_BLOCK,
        PixelFormat::ASTC_8x6_UNORM_BLOCK,
        PixelFormat::ASTC_8x6_SRGB_BLOCK,
        PixelFormat::ASTC_8x8_UNORM_BLOCK,
        PixelFormat::ASTC_8x8_SRGB_BLOCK,
        PixelFormat::ASTC_10x5_UNORM_BLOCK,
        PixelFormat::ASTC_10x5_SRGB_BLOCK,
        PixelFormat::ASTC_10x6_UNORM_BLOCK,
        PixelFormat::ASTC_10x6_SRGB_BLOCK,
        PixelFormat::ASTC_10x8_UNORM_BLOCK,
        PixelFormat::ASTC_10x8_SRGB_BLOCK,
        PixelFormat::ASTC_10x10_UNORM_BLOCK,
        PixelFormat::ASTC_10x10_SRGB_BLOCK,
        PixelFormat::ASTC_12x10_UNORM_BLOCK,
        PixelFormat::ASTC_12x10_SRGB_BLOCK,
        PixelFormat::ASTC_12x12_UNORM_BLOCK,
        PixelFormat::ASTC_12x12_SRGB_BLOCK,
        PixelFormat::ETC2_R8G8B8_UNORM_BLOCK,
        PixelFormat::ETC2_R8G8B8_SRGB_BLOCK,
        PixelFormat::ETC2_R8G8B8A8_UNORM_BLOCK,
        PixelFormat::ETC2_R8G8B8A8_SRGB_BLOCK,
        PixelFormat::UASTC_4x4_UNORM,
        PixelFormat::UASTC_4x4_SRGB,
        PixelFormat::ETC1S_UNORM,
        PixelFormat::ETC1S_SRGB,
    ];

    /// The short name used on the command line: r8, rg8, rgb8, rgba8,
    /// r8-srgb, rgb8-srgb, rgba8-srgb, r16, rg16, rgba16, r16f, rg16f,
    /// rgba16f, r32f, rg32f, rgba32f, rgb9e5; block-compressed: bc1, bc1-srgb
    /// (RGB), bc3, bc3-srgb, bc4, bc5, bc6h, bc7, bc7-srgb, astcWxH for
    /// every ASTC 2D block size (4x4, 5x4, 5x5, 6x5, 6x6, 8x5, 8x6, 8x8,
    /// 10x5, 10x6, 10x8, 10x10, 12x10, 12x12; each also -srgb), etc2, etc2-srgb (RGB), etc2a,
    /// etc2a-srgb (RGBA); Basis Universal: uastc, uastc-srgb, etc1s, etc1s-srgb.
    #[must_use]
    pub fn short_name(self) -> &'static str {
        use PixelFormat::*;
        match self {
            R8_UNORM => "r8",
            R8G8_UNORM => "rg8",
            R8G8B8_UNORM => "rgb8",
            R8G8B8A8_UNORM => "rgba8",
            R8_SRGB => "r8-srgb",
            R8G8B8_SRGB => "rgb8-srgb",
            R8G8B8A8_SRGB => "rgba8-srgb",
            R16_UNORM => "r16",
            R16G16_UNORM => "rg16",
            R16G16B16A16_UNORM => "rgba16",
            R16_SFLOAT => "r16f",
            R16G16_SFLOAT => "rg16f",
            R16G16B16A16_SFLOAT => "rgba16f",
            R32_SFLOAT => "r32f",
            R32G32_SFLOAT => "rg32f",
            R32G32B32A32_SFLOAT => "rgba32f",
            E5B9G9R9_UFLOAT_PACK32 => "rgb9e5",
            BC1_RGB_UNORM_BLOCK => "bc1",
            BC1_RGB_SRGB_BLOCK => "bc1-srgb",
            BC3_UNORM_BLOCK => "bc3",
            BC3_SRGB_BLOCK => "bc3-srgb",
            BC4_UNORM_BLOCK => "bc4",
            BC5_UNORM_BLOCK => "bc5",
            BC6H_UFLOAT_BLOCK => "bc6h",
            BC7_UNORM_BLOCK => "bc7",
            BC7_SRGB_BLOCK => "bc7-srgb",
            ASTC_4x4_UNORM_BLOCK => "astc4x4",
            ASTC_4x4_SRGB_BLOCK => "astc4x4-srgb",
            ASTC_5x4_UNORM_BLOCK => "astc5x4",
            ASTC_5x4_SRGB_BLOCK => "astc5x4-srgb",
            ASTC_5x5_UNORM_BLOCK => "astc5x5",
            ASTC_5x5_SRGB_BLOCK => "astc5x5-srgb",
            ASTC_6x5_UNORM_BLOCK => "astc6x5",
            ASTC_6x5_SRGB_BLOCK => "astc6x5-srgb",
            ASTC_6x6_UNORM_BLOCK => "astc6x6",
            ASTC_6x6_SRGB_BLOCK => "astc6x6-srgb",
            ASTC_8x5_UNORM_BLOCK => "astc8x5",
            ASTC_8x5_SRGB_BLOCK => "astc8x5-srgb",
            ASTC_8x6_UNORM_BLOCK => "astc8x6",
            ASTC_8x6_SRGB_BLOCK => "astc8x6-srgb",
            ASTC_8x8_UNORM_BLOCK => "astc8x8",
            ASTC_8x8_SRGB_BLOCK => "astc8x8-srgb",
            ASTC_10x5_UNORM_BLOCK => "astc10x5",
            ASTC_10x5_SRGB_BLOCK => "astc10x5-srgb",
            ASTC_10x6_UNORM_BLOCK => "astc10x6",
            ASTC_10x6_SRGB_BLOCK => "astc10x6-srgb",
            ASTC_10x8_UNORM_BLOCK => "astc10x8",
            ASTC_10x8_SRGB_BLOCK => "astc10x8-srgb",
            ASTC_10x10_UNORM_BLOCK => "astc10x10",
            ASTC_10x10_SRGB_BLOCK => "astc10x10-srgb",
            ASTC_12x10_UNORM_BLOCK => "astc12x10",
            ASTC_12x10_SRGB_BLOCK => "astc12x10-srgb",
            ASTC_12x12_UNORM_BLOCK => "astc12x12",
            ASTC_12x12_SRGB_BLOCK => "astc12x12-srgb",
            ETC2_R8G8B8_UNORM_BLOCK => "etc2",
            ETC2_R8G8B8_SRGB_BLOCK => "etc2-srgb",
            ETC2_R8G8B8A8_UNORM_BLOCK => "etc2a",
            ETC2_R8G8B8A8_SRGB_BLOCK => "etc2a-srgb",
            UASTC_4x4_UNORM => "uastc",
            UASTC_4x4_SRGB => "uastc-srgb",
            ETC1S_UNORM => "etc1s",
            ETC1S_SRGB => "etc1s-srgb",
        }
    }

    /// The Vulkan name without the VK_FORMAT_ prefix.
    #[must_use]
    pub fn vk_name(self) -> String {
        format!("{self:?}")
    }

    /// Parse a short name or a Vulkan name (with or without VK_FORMAT_), any case.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        let upper = name.to_ascii_uppercase();
        let upper = upper.strip_prefix("VK_FORMAT_").unwrap_or(&upper);
        Self::ALL.into_iter().find(|f| f.short_name().eq_ignore_ascii_case(name) || f.vk_name() == upper)
    }

    /// Channels stored per texel (E5B9G9R9 stores 3; a block format the
    /// channels it decodes to).
    #[must_use]
    pub fn channels(self) -> usize {
        use PixelFormat::*;
        match self {
            R8_UNORM | R8_SRGB | R16_UNORM | R16_SFLOAT | R32_SFLOAT | BC4_UNORM_BLOCK => 1,
            R8G8_UNORM | R16G16_UNORM | R16G16_SFLOAT | R32G32_SFLOAT | BC5_UNORM_BLOCK => 2,
            R8G8B8_UNORM
            | R8G8B8_SRGB
            | E5B9G9R9_UFLOAT_PACK32
            | BC1_RGB_UNORM_BLOCK
            | BC1_RGB_SRGB_BLOCK
            | BC6H_UFLOAT_BLOCK
            | ETC2_R8G8B8_UNORM_BLOCK
            | ETC2_R8G8B8_SRGB_BLOCK => 3,
            _ => 4,
        }
    }

    /// True for the *_SRGB formats.
    #[must_use]
    pub fn is_srgb(self) -> bool {
        use PixelFormat::*;
        matches!(
            self,
            R8_SRGB
                | R8G8B8_SRGB
                | R8G8B8A8_SRGB
                | BC1_RGB_SRGB_BLOCK
                | BC3_SRGB_BLOCK
                | BC7_SRGB_BLOCK
                | ASTC_4x4_SRGB_BLOCK
                | ASTC_5x4_SRGB_BLOCK
                | ASTC_5x5_SRGB_BLOCK
                | ASTC_6x5_SRGB_BLOCK
                | ASTC_6x6_SRGB_BLOCK
                | ASTC_8x5_SRGB_BLOCK
                | ASTC_8x6_SRGB_BLOCK
                | ASTC_8x8_SRGB_BLOCK
                | ASTC_10x5_SRGB_BLOCK
                | ASTC_10x6_SRGB_BLOCK
                | ASTC_10x8_SRGB_BLOCK
                | ASTC_10x10_SRGB_BLOCK
                | ASTC_12x10_SRGB_BLOCK
                | ASTC_12x12_SRGB_BLOCK
                | ETC2_R8G8B8_SRGB_BLOCK
                | ETC2_R8G8B8A8_SRGB_BLOCK
                | UASTC_4x4_SRGB
                | ETC1S_SRGB
        )
    }

    /// True for the Basis Universal formats (UASTC, ETC1S): no vkFormat, a
    /// transcoder reads them on the GPU's side.
    #[must_use]
    pub fn is_basis(self) -> bool {
        use PixelFormat::*;
        matches!(self, UASTC_4x4_UNORM | UASTC_4x4_SRGB | ETC1S_UNORM | ETC1S_SRGB)
    }

    /// True for ETC1S, whose images share BasisLZ codebooks: the whole
    /// texture is encoded at once, so it has no [`codec`](Self::codec).
    #[must_use]
    pub fn is_etc1s(self) -> bool {
        matches!(self, PixelFormat::ETC1S_UNORM | PixelFormat::ETC1S_SRGB)
    }

    /// The block codec of a block-compressed format; None for the others.
    #[must_use]
    pub fn codec(self) -> Option<crate::compress::Codec> {
        crate::compress::Codec::of(self)
    }
}

impl Encoding {
    /// The block format an asset of this kind ships in (`--format auto`),
    /// for KTX2 and DDS outputs (None for others): normal maps BC5 (x and y;
    /// the shader rebuilds z), float sources BC6H (HDR colour), data and
    /// heights BC4 (one channel) or BC5 (two), colour BC7 (`_SRGB` for sRGB
    /// colour). These are the desktop GPU formats every DirectX and Vulkan
    /// driver samples; ASTC or ETC2 for mobile are named with `--format`.
    #[must_use]
    pub fn auto(format: FileFormat, image: &Image, source: &SourceInfo) -> Option<Self> {
        use PixelFormat::*;
        let pf = match image.semantic {
            Semantic::NormalMap => BC5_UNORM_BLOCK,
            Semantic::Data | Semantic::Height if image.channels() == 1 => BC4_UNORM_BLOCK,
            Semantic::Data | Semantic::Height if image.channels() == 2 && !image.has_alpha() => BC5_UNORM_BLOCK,
            _ if source.float => BC6H_UFLOAT_BLOCK,
            Semantic::Data | Semantic::Height => BC7_UNORM_BLOCK,
            Semantic::Color if image.color_space == ColorSpace::Srgb => BC7_SRGB_BLOCK,
            Semantic::Color => BC7_UNORM_BLOCK,
        };
        match format {
            FileFormat::Ktx2 => Some(Encoding::Ktx2(pf)),
            FileFormat::Dds => Some(Encoding::Dds(pf)),
            _ => None,
        }
    }

    /// The encoding called `name` for an output of `format`: PNG `8` / `16`,
    /// EXR `half` / `float`, KTX2 any [`PixelFormat`] name.
    ///
    /// # Errors
    /// [`Error::Parameter`] `format` naming the encodings
    /// `format` takes; [`Error::Unsupported`] for a format texforge does not write.
    pub fn parse(name: &str, format: FileFormat) -> Result<Self> {
        let refuse = |takes: String| Err(crate::Error::parameter("format", takes, format!("'{name}'")));
        let lower = name.to_ascii_lowercase();
        match format {
            FileFormat::Png => match lower.as_str() {
                "8" | "png8" | "u8" => Ok(Encoding::Png { bits: 8 }),
                "16" | "png16" | "u16" => Ok(Encoding::Png { bits: 16 }),
                _ => refuse("8 or 16 for PNG output".into()),
            },
            FileFormat::Exr => match lower.as_str() {
                "half" | "f16" | "16f" => Ok(Encoding::Exr { half: true }),
                "float" | "f32" | "32f" => Ok(Encoding::Exr { half: false }),
                _ => refuse("half or float for OpenEXR output".into()),
            },
            FileFormat::Ktx2 => match PixelFormat::from_name(name) {
                Some(f) => Ok(Encoding::Ktx2(f)),
                None => {
                    let names: Vec<_> = PixelFormat::ALL.iter().map(|f| f.short_name()).collect();
                    refuse(format!("one of {} or a VK_FORMAT name for KTX2 output", names.join(", ")))
                }
            },
            FileFormat::Dds => match PixelFormat::from_name(name).filter(|&f| dds::dxgi_format(f).is_some()) {
                Some(f) => Ok(Encoding::Dds(f)),
                None => {
                    let names: Vec<_> = PixelFormat::ALL
                        .iter()
                        .filter(|&&f| dds::dxgi_format(f).is_some())
                        .map(|f| f.short_name())
                        .collect();
                    refuse(format!(
                        "one of {} for DDS output (DXGI has no ASTC, ETC2 or 3-channel 8-bit)",
                        names.join(", ")
                    ))
                }
            },
            other => Err(crate::Error::unsupported(format!(
                "texforge does not write {} files (write .png, .exr, .ktx2 or .dds)",
                other.name()
            ))),
        }
    }
}
