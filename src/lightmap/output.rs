//! Writing baked maps. OpenEXR goes through the `exr` crate here rather than
//! `io::write`, because the file must carry what the values mean (an EXR
//! text attribute) and `io::write` has no metadata hook; the layout follows
//! io's EXR writer (channels Y or R G B, ZIP16 scanlines, linear). Other
//! formats (.ktx2, .png) go through `io::write` unchanged.

use std::path::Path;

use exr::prelude::{AnyChannel, AnyChannels, AttributeValue, FlatSamples, Layer, LayerAttributes, Text};

use crate::error::{Error, Result};
use crate::image::{Image, Texture};
use crate::io::{self, Encoding, FileFormat};

/// The EXR attribute that says what a light map stores.
pub const EXR_ATTRIBUTE: &str = "texforgeLightmap";

/// The encoding for a map written to `path`: `name` parsed as for `convert
/// --format`, else EXR half, KTX2 RGBA16F, PNG 16-bit. Err: a usage message.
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

/// Write `image` to `path` in `encoding`; for OpenEXR, `meaning` goes into
/// the text attribute [`EXR_ATTRIBUTE`].
pub fn write_map(path: &Path, image: &Image, meaning: &str, encoding: Encoding) -> Result<()> {
    match encoding {
        Encoding::Exr { half } if FileFormat::from_path(path)? == FileFormat::Exr => {
            io::atomic::write_with(path, |tmp| write_exr(path, tmp, image, meaning, half))
        }
        e => io::write(path, &Texture::single(image.clone()), e),
    }
}

fn write_exr(path: &Path, tmp: &Path, image: &Image, meaning: &str, half: bool) -> Result<()> {
    let c = image.channels();
    let names: &[&str] = if c == 1 { &["Y"] } else { &["R", "G", "B", "A"][..c] };
    let list = names
        .iter()
        .enumerate()
        .map(|(ch, name)| {
            let values = image.data().chunks_exact(c).map(|px| px[ch]);
            let samples = if half {
                FlatSamples::F16(values.map(|v| half::f16::from_f32(v.min(65504.0))).collect())
            } else {
                FlatSamples::F32(values.collect())
            };
            AnyChannel::new(*name, samples)
        })
        .collect();
    let mut attributes = LayerAttributes { software_name: Some("texforge".into()), ..Default::default() };
    attributes.other.insert(Text::from(EXR_ATTRIBUTE), AttributeValue::Text(Text::from(meaning)));
    let encoding = exr::image::Encoding {
        compression: exr::compression::Compression::ZIP16,
        blocks: exr::image::Blocks::ScanLines,
        line_order: exr::meta::attribute::LineOrder::Increasing,
    };
    let size = exr::math::Vec2(image.width() as usize, image.height() as usize);
    let layer = Layer::new(size, attributes, encoding, AnyChannels::sort(list));
    use exr::prelude::WritableImage;
    exr::image::Image::from_layer(layer).write().to_file(tmp).map_err(|e| Error::encode(path, format!("OpenEXR: {e}")))
}
