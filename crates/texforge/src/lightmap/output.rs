//! Writing baked maps through `io`, with what the values mean stored beside
//! them (an OpenEXR text attribute, a KTX2 key/value pair).

use std::path::Path;

use crate::error::Result;
use crate::image::{Image, Texture};
use crate::io::{self, Encoding, FileFormat};

/// The metadata key that says what a light map stores.
pub const EXR_ATTRIBUTE: &str = "texforgeLightmap";

/// The encoding for a map written to `path`: `name` parsed as for `convert
/// --format`, else EXR half, KTX2 RGBA16F, PNG 16-bit. Err: a usage message.
///
/// # Errors
/// A usage message for an unknown extension or an encoding the format does not take.
pub fn encoding_for(path: &Path, name: Option<&str>) -> std::result::Result<Encoding, String> {
    let format = FileFormat::from_path(path).map_err(|e| e.to_string())?;
    if !matches!(format, FileFormat::Exr | FileFormat::Ktx2 | FileFormat::Png) {
        return Err(format!("{}: light maps are written as .exr, .ktx2 or .png", path.display()));
    }
    match name {
        Some(n) => Encoding::parse(n, format),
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
