//! The block codecs and the Vulkan format each writes.

use crate::io::PixelFormat;

/// A block-compression scheme (4x4 texel blocks).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Codec {
    /// RGB in 8 bytes a block (opaque: the encoder makes no punch-through alpha).
    Bc1,
    /// RGB with 8-bit-interpolated alpha, 16 bytes.
    Bc3,
    /// One channel, 8 bytes: data, height, roughness.
    Bc4,
    /// Two channels, 16 bytes: tangent-space normal maps (x, y; the shader rebuilds z).
    Bc5,
    /// HDR RGB (unsigned half floats), 16 bytes.
    Bc6h,
    /// RGB or RGBA at the highest LDR quality, 16 bytes.
    Bc7,
}

/// How long the encoder searches: `Fast` for iteration, `Best` for shipping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Quality {
    Fast,
    #[default]
    Normal,
    Best,
}

impl Codec {
    /// Bytes of one 4x4 block.
    #[must_use]
    pub fn block_bytes(self) -> usize {
        match self {
            Codec::Bc1 | Codec::Bc4 => 8,
            _ => 16,
        }
    }

    /// The codec of a block format; None for an uncompressed one.
    #[must_use]
    pub fn of(format: PixelFormat) -> Option<Codec> {
        use PixelFormat::*;
        Some(match format {
            BC1_RGB_UNORM_BLOCK | BC1_RGB_SRGB_BLOCK => Codec::Bc1,
            BC3_UNORM_BLOCK | BC3_SRGB_BLOCK => Codec::Bc3,
            BC4_UNORM_BLOCK => Codec::Bc4,
            BC5_UNORM_BLOCK => Codec::Bc5,
            BC6H_UFLOAT_BLOCK => Codec::Bc6h,
            BC7_UNORM_BLOCK | BC7_SRGB_BLOCK => Codec::Bc7,
            _ => return None,
        })
    }
}

impl Quality {
    /// Parse fast, normal or best.
    #[must_use]
    pub fn parse(name: &str) -> Option<Quality> {
        match name {
            "fast" => Some(Quality::Fast),
            "normal" => Some(Quality::Normal),
            "best" => Some(Quality::Best),
            _ => None,
        }
    }
}

static QUALITY: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(1);

/// Set the quality every block format this process writes from now on is
/// encoded at (a process-wide choice, as `--quality` makes it once; `Normal` unless set).
pub fn set_quality(q: Quality) {
    QUALITY.store(q as u8, std::sync::atomic::Ordering::Relaxed);
}

/// The quality [`set_quality`] chose.
#[must_use]
pub fn quality() -> Quality {
    match QUALITY.load(std::sync::atomic::Ordering::Relaxed) {
        0 => Quality::Fast,
        2 => Quality::Best,
        _ => Quality::Normal,
    }
}
