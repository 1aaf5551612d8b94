//! PNG, JPEG, TGA and Radiance HDR through the `image` crate. 8- and 16-bit
//! codes become linear f32 through the sRGB tables (or /255, /65535 for
//! linear data); alpha is always linear.

use std::io::Cursor;
use std::path::Path;

use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader};

use super::{FileFormat, Loaded, ReadOptions, SourceInfo};
use crate::error::{Error, Result};
use crate::image::{AlphaMode, ColorSpace, Image, Semantic, Texture, srgb};

fn image_format(format: FileFormat) -> ImageFormat {
    match format {
        FileFormat::Png => ImageFormat::Png,
        FileFormat::Jpeg => ImageFormat::Jpeg,
        FileFormat::Tga => ImageFormat::Tga,
        FileFormat::Hdr => ImageFormat::Hdr,
        FileFormat::Exr | FileFormat::Ktx2 => unreachable!("not an image-crate format"),
    }
}

fn decode_error(path: &Path, format: FileFormat, e: image::ImageError) -> Error {
    match e {
        image::ImageError::Limits(l) => Error::limits(path, l),
        e => Error::decode(path, format!("{} decoder: {e}", format.name())),
    }
}

pub(super) fn read(path: &Path, bytes: &[u8], format: FileFormat, opts: &ReadOptions) -> Result<Loaded> {
    let mut reader = ImageReader::with_format(Cursor::new(bytes), image_format(format));
    // Our own check below names the limit that was hit; the decoder's own
    // allocation cap is only a second line of defence.
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(opts.limits.max_bytes);
    reader.limits(limits);
    // dimensions first: refuse absurd sizes before any pixel is decoded
    let decoder = reader.into_decoder().map_err(|e| decode_error(path, format, e))?;
    let (w, h) = decoder.dimensions();
    let channels = decoder.color_type().channel_count() as u64;
    opts.limits.check(path, w as u64, h as u64, w as u64 * h as u64 * channels * 4)?;
    let dynamic = DynamicImage::from_decoder(decoder).map_err(|e| decode_error(path, format, e))?;

    let float = matches!(dynamic, DynamicImage::ImageRgb32F(_) | DynamicImage::ImageRgba32F(_));
    let implied = if float { ColorSpace::Linear } else { ColorSpace::Srgb };
    let color_space = opts.assume.unwrap_or(implied);
    let (image, encoding, bits) = to_linear(dynamic, color_space)?;
    let source = SourceInfo { format, encoding, bits_per_channel: bits, float, color_space };
    Ok(Loaded { texture: Texture::single(image), source })
}

/// Decode the integer or float samples of `dynamic` into linear f32.
fn to_linear(dynamic: DynamicImage, color_space: ColorSpace) -> Result<(Image, String, u8)> {
    let (w, h) = (dynamic.width(), dynamic.height());
    let srgb_colour = color_space == ColorSpace::Srgb;
    let (channels, bits, data): (u8, u8, Vec<f32>) = match dynamic {
        DynamicImage::ImageLuma8(b) => (1, 8, decode8(b.as_raw(), 1, srgb_colour)),
        DynamicImage::ImageLumaA8(b) => (2, 8, decode8(b.as_raw(), 2, srgb_colour)),
        DynamicImage::ImageRgb8(b) => (3, 8, decode8(b.as_raw(), 3, srgb_colour)),
        DynamicImage::ImageRgba8(b) => (4, 8, decode8(b.as_raw(), 4, srgb_colour)),
        DynamicImage::ImageLuma16(b) => (1, 16, decode16(b.as_raw(), 1, srgb_colour)),
        DynamicImage::ImageLumaA16(b) => (2, 16, decode16(b.as_raw(), 2, srgb_colour)),
        DynamicImage::ImageRgb16(b) => (3, 16, decode16(b.as_raw(), 3, srgb_colour)),
        DynamicImage::ImageRgba16(b) => (4, 16, decode16(b.as_raw(), 4, srgb_colour)),
        DynamicImage::ImageRgb32F(b) => (3, 32, float_samples(b.into_raw(), 3, srgb_colour)),
        DynamicImage::ImageRgba32F(b) => (4, 32, float_samples(b.into_raw(), 4, srgb_colour)),
        // the enum is non-exhaustive; convert anything newer to RGBA float
        other => (4, 32, float_samples(other.into_rgba32f().into_raw(), 4, srgb_colour)),
    };
    let names = ["", "L", "LA", "RGB", "RGBA"];
    let encoding = if bits == 32 {
        format!("{}32F", names[channels as usize])
    } else {
        format!("{}{bits}", names[channels as usize])
    };
    let mut image = Image::from_vec(w, h, channels, data);
    image.color_space = color_space;
    image.alpha = if image.has_alpha() { AlphaMode::Straight } else { AlphaMode::None };
    image.semantic = Semantic::Color;
    Ok((image, encoding, bits))
}

/// Channels that carry colour (the sRGB curve applies) vs alpha (always linear).
fn is_colour(i: usize, channels: usize) -> bool {
    !(channels == 2 || channels == 4) || i % channels != channels - 1
}

fn decode8(raw: &[u8], channels: usize, srgb_colour: bool) -> Vec<f32> {
    let table = srgb::decode_u8_table();
    raw.iter()
        .enumerate()
        .map(|(i, &c)| if srgb_colour && is_colour(i, channels) { table[c as usize] } else { c as f32 / 255.0 })
        .collect()
}

fn decode16(raw: &[u16], channels: usize, srgb_colour: bool) -> Vec<f32> {
    raw.iter()
        .enumerate()
        .map(|(i, &c)| if srgb_colour && is_colour(i, channels) { srgb::decode_u16(c) } else { c as f32 / 65535.0 })
        .collect()
}

fn float_samples(mut raw: Vec<f32>, channels: usize, srgb_colour: bool) -> Vec<f32> {
    if srgb_colour {
        for (i, v) in raw.iter_mut().enumerate() {
            if is_colour(i, channels) {
                *v = srgb::decode(*v);
            }
        }
    }
    raw
}

/// `image` with straight alpha (premultiplied colour is divided by alpha).
fn straight(image: &Image) -> std::borrow::Cow<'_, Image> {
    if image.alpha == AlphaMode::Premultiplied && image.has_alpha() {
        std::borrow::Cow::Owned(image.to_straight())
    } else {
        std::borrow::Cow::Borrowed(image)
    }
}

/// Encode the single image of `texture` as an 8- or 16-bit PNG.
pub(super) fn encode_png(path: &Path, texture: &Texture, bits: u8) -> Result<Vec<u8>> {
    let count = texture.images().count();
    if count != 1 {
        return Err(Error::unsupported(
            path,
            format!("PNG holds one image, this texture has {count} (use KTX2 or EXR, or a {{level}} pattern)"),
        ));
    }
    let image = texture.base();
    let (w, h, c) = (image.width(), image.height(), image.channels());
    let srgb_colour = image.color_space == ColorSpace::Srgb;
    let straight = straight(image);
    let samples = straight.data();
    let dynamic = match bits {
        8 => {
            let enc = srgb::encode_u8_table();
            let raw: Vec<u8> = samples
                .iter()
                .enumerate()
                .map(|(i, &v)| if srgb_colour && is_colour(i, c) { enc.encode(v) } else { srgb::unorm_u8(v) })
                .collect();
            match c {
                1 => DynamicImage::ImageLuma8(image::ImageBuffer::from_raw(w, h, raw).expect("size")),
                2 => DynamicImage::ImageLumaA8(image::ImageBuffer::from_raw(w, h, raw).expect("size")),
                3 => DynamicImage::ImageRgb8(image::ImageBuffer::from_raw(w, h, raw).expect("size")),
                _ => DynamicImage::ImageRgba8(image::ImageBuffer::from_raw(w, h, raw).expect("size")),
            }
        }
        16 => {
            let raw: Vec<u16> = samples
                .iter()
                .enumerate()
                .map(|(i, &v)| if srgb_colour && is_colour(i, c) { srgb::encode_u16(v) } else { srgb::unorm_u16(v) })
                .collect();
            match c {
                1 => DynamicImage::ImageLuma16(image::ImageBuffer::from_raw(w, h, raw).expect("size")),
                2 => DynamicImage::ImageLumaA16(image::ImageBuffer::from_raw(w, h, raw).expect("size")),
                3 => DynamicImage::ImageRgb16(image::ImageBuffer::from_raw(w, h, raw).expect("size")),
                _ => DynamicImage::ImageRgba16(image::ImageBuffer::from_raw(w, h, raw).expect("size")),
            }
        }
        other => return Err(Error::unsupported(path, format!("PNG has 8 or 16 bits per channel, not {other}"))),
    };
    let mut out = Cursor::new(Vec::new());
    dynamic.write_to(&mut out, ImageFormat::Png).map_err(|e| Error::encode(path, e))?;
    Ok(out.into_inner())
}
