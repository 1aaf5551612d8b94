//! The block codecs and the Vulkan format each writes.

use crate::io::PixelFormat;

/// A block-compression scheme.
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
    /// ASTC LDR, 16 bytes a block of `width` x `height` texels (every 2D size, 4x4 to 12x12):
    /// 8 to 0.89 bits a texel, RGBA, what mobile and Apple GPUs sample.
    Astc { width: u8, height: u8 },
    /// ETC2 RGB, 8 bytes (OpenGL ES 3 and Vulkan on mobile).
    Etc2Rgb,
    /// ETC2 RGB with EAC alpha, 16 bytes.
    Etc2Rgba,
    /// Basis Universal UASTC, 16 bytes: RGBA, transcoded on load to the
    /// GPU's own format (BC7, ASTC, ETC2...).
    Uastc,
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
    /// Bytes of one block.
    #[must_use]
    pub fn block_bytes(self) -> usize {
        match self {
            Codec::Bc1 | Codec::Bc4 | Codec::Etc2Rgb => 8,
            _ => 16,
        }
    }

    /// Texels of one block across and down.
    #[must_use]
    pub fn block_size(self) -> (u32, u32) {
        match self {
            Codec::Astc { width, height } => (u32::from(width), u32::from(height)),
            _ => (4, 4),
        }
    }

    /// Blocks across and down a `w` x `h` image (partial blocks count whole).
    #[must_use]
    pub fn blocks(self, w: u64, h: u64) -> (u64, u64) {
        let (bw, bh) = self.block_size();
        (w.div_ceil(u64::from(bw)), h.div_ceil(u64::from(bh)))
    }

    /// True where the codec stores an alpha channel.
    #[must_use]
    pub fn has_alpha(self) -> bool {
        matches!(self, Codec::Bc3 | Codec::Bc7 | Codec::Astc { .. } | Codec::Etc2Rgba | Codec::Uastc)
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
            ASTC_4x4_UNORM_BLOCK | ASTC_4x4_SRGB_BLOCK => Codec::Astc { width: 4, height: 4 },
            ASTC_5x4_UNORM_BLOCK | ASTC_5x4_SRGB_BLOCK => Codec::Astc { width: 5, height: 4 },
            ASTC_5x5_UNORM_BLOCK | ASTC_5x5_SRGB_BLOCK => Codec::Astc { width: 5, height: 5 },
            ASTC_6x5_UNORM_BLOCK | ASTC_6x5_SRGB_BLOCK => Codec::Astc { width: 6, height: 5 },
            ASTC_6x6_UNORM_BLOCK | ASTC_6x6_SRGB_BLOCK => Codec::Astc { width: 6, height: 6 },
            ASTC_8x5_UNORM_BLOCK | ASTC_8x5_SRGB_BLOCK => Codec::Astc { width: 8, height: 5 },
            ASTC_8x6_UNORM_BLOCK | ASTC_8x6_SRGB_BLOCK => Codec::Astc { width: 8, height: 6 },
            ASTC_8x8_UNORM_BLOCK | ASTC_8x8_SRGB_BLOCK => Codec::Astc { width: 8, height: 8 },
            ASTC_10x5_UNORM_BLOCK | ASTC_10x5_SRGB_BLOCK => Codec::Astc { width: 10, height: 5 },
            ASTC_10x6_UNORM_BLOCK | ASTC_10x6_SRGB_BLOCK => Codec::Astc { width: 10, height: 6 },
            ASTC_10x8_UNORM_BLOCK | ASTC_10x8_SRGB_BLOCK => Codec::Astc { width: 10, height: 8 },
            ASTC_10x10_UNORM_BLOCK | ASTC_10x10_SRGB_BLOCK => Codec::Astc { width: 10, height: 10 },
            ASTC_12x10_UNORM_BLOCK | ASTC_12x10_SRGB_BLOCK => Codec::Astc { width: 12, height: 10 },
            ASTC_12x12_UNORM_BLOCK | ASTC_12x12_SRGB_BLOCK => Codec::Astc { width: 12, height: 12 },
            ETC2_R8G8B8_UNORM_BLOCK | ETC2_R8G8B8_SRGB_BLOCK => Codec::Etc2Rgb,
            ETC2_R8G8B8A8_UNORM_BLOCK | ETC2_R8G8B8A8_SRGB_BLOCK => Codec::Etc2Rgba,
            UASTC_4x4_UNORM | UASTC_4x4_SRGB => Codec::Uastc,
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
