//! Writing baked maps through `io`, with what the values mean stored beside
//! them (an OpenEXR text attribute, a KTX2 key/value pair).

use std::path::Path;

use crate::error::Result;
use crate::image::{Image, Texture};
use crate::io::{self, Encoding, FileFormat};

/// The metadata key that says what a light map stores.
pub const EXR_ATTRIBUTE: &str = "texforgeLightmap";

/// The encoding for a map written to `path`: `name` as [`Encoding::parse`]
/// takes it, else EXR half, KTX2 RGBA16F, PNG 16-bit.
///
/// # Errors
/// As [`Encoding::parse`], about `path`; [`crate::Error::Unsupported`] for an
/// extension that is not .exr, .ktx2 or .png.
pub fn encoding_for(path: &Path, name: Option<&str>) -> Result<Encoding> {
    let format = FileFormat::from_path(path)?;
    if !matches!(format, FileFormat::Exr | FileFormat::Ktx2 | FileFormat::Png) {
        return Err(crate::Error::unsupported("light maps are written as .exr, .ktx2 or .png").at(path));
    }
    match name {
        Some(n) => Encoding::parse(n, format).map_err(|e| e.at(path)),
        None => Ok(match format {
            FileFormat::Exr => Encoding::Exr { half: true },
            FileFormat::Ktx2 => Encoding::Ktx2(io::PixelFormat::R16G16B16A16_SFLOAT),
            _ => Encoding::Png { bits: 16 },
        }),
    }
}

/// Write `image` to `path` in `encoding`; `meaning` goes into the metadata
/// key [`EXR_ATTRIBUTE`] (OpenEXR attribute, KTX2 key/value; PNG has none).
///
/// # Errors
/// As [`io::write_with_metadata`](crate::io::write_with_metadata).
pub fn write_map(path: &Path, image: &Image, meaning: &str, encoding: Encoding) -> Result<()> {
    io::write_with_metadata(path, &Texture::single(image.clone()), encoding, &[(EXR_ATTRIBUTE, meaning)])
}
