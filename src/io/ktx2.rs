//! KTX 2.0 (placeholder: being written).

use std::path::Path;

use super::{Loaded, PixelFormat, ReadOptions};
use crate::error::{Error, Result};
use crate::image::{ColorSpace, Image, Texture};

/// Decode a KTX2 file held in `bytes` (`path` names it in errors).
pub fn read(path: &Path, _bytes: &[u8], _opts: &ReadOptions) -> Result<Loaded> {
    Err(Error::unsupported(path, "KTX2 reading is not implemented yet"))
}

/// Encode `texture` as KTX2 in `format`.
pub fn write(path: &Path, _texture: &Texture, _format: PixelFormat) -> Result<Vec<u8>> {
    Err(Error::unsupported(path, "KTX2 writing is not implemented yet"))
}

/// The default texel format for an image: RGBA16F for float sources, else
/// RGBA8 (sRGB for sRGB colour), R8 / R8G8 for 1 / 2 channels.
pub fn default_format(image: &Image, source_float: bool) -> PixelFormat {
    if source_float {
        return PixelFormat::R16G16B16A16_SFLOAT;
    }
    match (image.channels(), image.color_space) {
        (1, ColorSpace::Srgb) => PixelFormat::R8_SRGB,
        (1, _) => PixelFormat::R8_UNORM,
        (2, _) => PixelFormat::R8G8_UNORM,
        (_, ColorSpace::Srgb) => PixelFormat::R8G8B8A8_SRGB,
        _ => PixelFormat::R8G8B8A8_UNORM,
    }
}
