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

/// Write `image` to `path` (format from the extension); `meaning` goes into
/// the EXR attribute [`EXR_ATTRIBUTE`]; `half` picks 16-bit EXR samples.
pub fn write_map(path: &Path, image: &Image, meaning: &str, half: bool) -> Result<()> {
    match FileFormat::from_path(path)? {
        FileFormat::Exr => io::atomic::write_with(path, |tmp| write_exr(path, tmp, image, meaning, half)),
        format => {
            let encoding = Encoding::default_for(format, image, true)
                .ok_or_else(|| Error::unsupported(path, format!("texforge cannot write {} files", format.name())))?;
            io::write(path, &Texture::single(image.clone()), encoding)
        }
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
