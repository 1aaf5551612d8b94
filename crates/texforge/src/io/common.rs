//! PNG, JPEG, TGA and Radiance HDR. PNG goes through the `png` crate (its
//! colour chunks decide the transfer function), the others through the
//! `image` crate. 8- and 16-bit codes become linear f32 through the sRGB
//! tables (or /255, /65535 for linear data); alpha is always linear.
//!
//! PNG colour, in the order PNG (third edition) ranks the chunks: cICP with
//! transfer 13 (sRGB) or 8 (linear); iCCP (not interpreted: read as sRGB,
//! and `info` says so); sRGB; gAMA (1.0 is linear, 0.45455 is read as the
//! sRGB curve, any other g as v^(1/g)); none of them: sRGB, as PNG specifies.
//! An integer image read as linear (gAMA 1.0, cICP 8, or `--color linear`)
//! holds data, not colour ([`Semantic::Data`]).
//!
//! Writing PNG: colour (semantic colour, or sRGB-encoded values) is encoded
//! with the sRGB curve and marked with the sRGB chunk; linear data (normal
//! maps, heights, masks) is stored as plain codes and marked gAMA 1.0, so
//! that it reads back as linear.
//!
//! Truncated or corrupt files are errors: PNG is read to its IEND chunk,
//! JPEG must end its last scan with an EOI marker, TGA and HDR must hold
//! every texel their header promises.

use std::io::Cursor;

use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader};
use rayon::prelude::*;

use super::{FileFormat, Loaded, ReadOptions, SourceInfo, Srgb8};
use crate::error::{Error, Limit, Result};
use crate::image::{AlphaMode, ColorSpace, Image, RowWriter, Semantic, Texture, srgb};

fn image_format(format: FileFormat) -> ImageFormat {
    match format {
        FileFormat::Png => ImageFormat::Png,
        FileFormat::Jpeg => ImageFormat::Jpeg,
        FileFormat::Tga => ImageFormat::Tga,
        FileFormat::Hdr => ImageFormat::Hdr,
        FileFormat::Exr | FileFormat::Ktx2 | FileFormat::Dds => unreachable!("not an image-crate format"),
    }
}

fn decode_error(format: FileFormat, opts: &ReadOptions, e: image::ImageError) -> Error {
    match e {
        image::ImageError::Limits(l) => Error::limits(
            Limit::MaxBytes(opts.limits.max_bytes),
            format!(
                "the {} decoder's buffers exceed the limit of {} bytes ({l})",
                format.name(),
                opts.limits.max_bytes
            ),
        ),
        e => Error::decode(format!("{} decoder: {e}", format.name())),
    }
}

pub(super) fn read(bytes: &[u8], format: FileFormat, opts: &ReadOptions) -> Result<Loaded> {
    if format == FileFormat::Png {
        return read_png(bytes, opts);
    }
    if format == FileFormat::Jpeg {
        check_jpeg_complete(bytes)?;
    }
    let mut reader = ImageReader::with_format(Cursor::new(bytes), image_format(format));
    // Our own check below names the limit that was hit; the decoder's own
    // allocation cap is only a second line of defence.
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(opts.limits.max_bytes);
    reader.limits(limits);
    // dimensions first: refuse absurd sizes before any pixel is decoded
    let decoder = reader.into_decoder().map_err(|e| decode_error(format, opts, e))?;
    let (w, h) = decoder.dimensions();
    let channels = decoder.color_type().channel_count() as u64;
    opts.limits.check(w as u64, h as u64, w as u64 * h as u64 * channels * 4)?;
    if format == FileFormat::Tga {
        check_tga_complete(bytes)?;
    }
    let dynamic = DynamicImage::from_decoder(decoder).map_err(|e| decode_error(format, opts, e))?;

    let float = matches!(dynamic, DynamicImage::ImageRgb32F(_) | DynamicImage::ImageRgba32F(_));
    let implied = if float { ColorSpace::Linear } else { ColorSpace::Srgb };
    let color_space = opts.assume.unwrap_or(implied);
    let (mut image, encoding, bits) = to_linear(dynamic, color_space)?;
    if !float && color_space == ColorSpace::Linear {
        image.semantic = Semantic::Data;
    }
    let source = SourceInfo { format, encoding, bits_per_channel: bits, float, color_space, color_source: None };
    Ok(Loaded { texture: Texture::single(image), source })
}

/// A JPEG's last scan must be followed by its EOI marker; decoders fill a
/// cut-off scan with grey and report success. Inside entropy-coded data every
/// 0xFF is followed by 0x00 or a restart marker, so FF D9 after the last SOS
/// (FF DA) is the end of the image.
fn check_jpeg_complete(bytes: &[u8]) -> Result<()> {
    let last_sos = bytes.windows(2).rposition(|w| w == [0xFF, 0xDA]);
    let complete = last_sos.is_some_and(|i| bytes[i..].windows(2).any(|w| w == [0xFF, 0xD9]));
    if complete {
        Ok(())
    } else {
        Err(Error::decode("JPEG truncated or corrupt: no end-of-image marker after the last scan"))
    }
}

/// An uncompressed TGA must hold every texel its header promises (the
/// decoder pads a short file); RLE files are checked by the decoder.
fn check_tga_complete(bytes: &[u8]) -> Result<()> {
    if bytes.len() < 18 {
        return Err(Error::decode("TGA truncated: shorter than its 18-byte header"));
    }
    let image_type = bytes[2];
    if !matches!(image_type, 1..=3) {
        return Ok(()); // RLE (9-11) or no image data
    }
    let id_len = bytes[0] as u64;
    let map_len = u16::from_le_bytes([bytes[5], bytes[6]]) as u64;
    let map_bits = bytes[7] as u64;
    let map_bytes = if bytes[1] != 0 { map_len * map_bits.div_ceil(8) } else { 0 };
    let (w, h, bits) = (
        u16::from_le_bytes([bytes[12], bytes[13]]) as u64,
        u16::from_le_bytes([bytes[14], bytes[15]]) as u64,
        bytes[16] as u64,
    );
    let pixel_bytes = w * h * bits.div_ceil(8);
    let needed = 18 + id_len + map_bytes + pixel_bytes;
    if (bytes.len() as u64) < needed {
        return Err(Error::decode(format!(
            "TGA truncated: {w}x{h} texels of {bits} bits need {needed} bytes, the file has {}",
            bytes.len()
        )));
    }
    Ok(())
}

/// The transfer function a PNG's chunks declare, and what was found.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Transfer {
    Srgb,
    Linear,
    /// gAMA g (neither 1.0 nor sRGB's 0.45455): linear = v^(1/g).
    Gamma(f32),
}

fn png_transfer(info: &png::Info) -> (Transfer, String) {
    if let Some(cicp) = &info.coding_independent_code_points {
        match cicp.transfer_function {
            13 => return (Transfer::Srgb, "cICP transfer 13 (sRGB)".into()),
            8 => return (Transfer::Linear, "cICP transfer 8 (linear)".into()),
            _ => {} // a transfer texforge does not model: fall back to the other chunks
        }
    }
    if info.icc_profile.is_some() {
        return (Transfer::Srgb, "iCCP profile (not interpreted; read as sRGB)".into());
    }
    if info.srgb.is_some() {
        return (Transfer::Srgb, "sRGB chunk".into());
    }
    if let Some(g) = info.gama_chunk {
        let scaled = g.into_scaled();
        return match scaled {
            100_000 => (Transfer::Linear, "gAMA 1.0 (linear)".into()),
            // 1/2.2 as encoders write it for sRGB content (45455), give or take rounding
            45_000..=46_000 => (Transfer::Srgb, format!("gAMA {:.5} (read as sRGB)", scaled as f64 / 1e5)),
            0 => (Transfer::Srgb, "gAMA 0 (invalid; read as sRGB)".into()),
            _ => {
                let g = scaled as f32 / 1e5;
                (Transfer::Gamma(g), format!("gAMA {:.5} (decoded as v^(1/{:.5}))", g, g))
            }
        };
    }
    (Transfer::Srgb, "no colour chunk (sRGB, as PNG specifies)".into())
}

fn png_error(opts: &ReadOptions, e: png::DecodingError) -> Error {
    match e {
        png::DecodingError::LimitsExceeded => Error::limits(
            Limit::MaxBytes(opts.limits.max_bytes),
            format!("the PNG decoder's buffers exceed the limit of {} bytes", opts.limits.max_bytes),
        ),
        png::DecodingError::IoError(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
            Error::decode("PNG truncated: the file ends before its IEND chunk")
        }
        e => Error::decode(format!("PNG decoder: {e}")),
    }
}

fn read_png(bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    check_ihdr(bytes, opts)?;
    match decode_png(Cursor::new(bytes), opts, false)? {
        Png::Codes(_) => unreachable!("codes only when asked"),
        Png::Image(loaded) => Ok(loaded),
    }
}

/// The size a PNG's first bytes (`bytes`) announce against the limits, as
/// f32 samples: the IHDR chunk comes first (8-byte signature, length,
/// "IHDR", width, height, depth, colour type), so this comes before the
/// decoder reads (or checks the CRC of) any chunk or sizes any buffer.
pub(super) fn check_ihdr(bytes: &[u8], opts: &ReadOptions) -> Result<()> {
    if bytes.len() >= 26 && &bytes[12..16] == b"IHDR" {
        let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]) as u64;
        let (w, h) = (be(16), be(20));
        let channels = match bytes[25] {
            0 => 1,
            4 => 2,
            2 => 3,
            _ => 4,
        };
        opts.limits.check(w, h, w * h * channels * 4)?;
    }
    Ok(())
}

/// A decoded PNG: its 8-bit sRGB codes (when asked for and the file is
/// such), or the texture.
pub(super) enum Png {
    Codes(Srgb8),
    Image(Loaded),
}

/// A PNG's header as the decoder reads it: the reader at the first row, the
/// size and samples, the transfer that applies (and how it was found), and
/// whether an 8-bit sRGB file stays codes (`keep`), its size checked.
struct PngHeader<R: std::io::BufRead + std::io::Seek> {
    reader: png::Reader<R>,
    w: u32,
    h: u32,
    channels: usize,
    bits: u8,
    transfer: Transfer,
    found: String,
    keep: bool,
}

fn png_header<R: std::io::BufRead + std::io::Seek>(source: R, opts: &ReadOptions, codes: bool) -> Result<PngHeader<R>> {
    let max_alloc = usize::try_from(opts.limits.max_bytes).unwrap_or(usize::MAX);
    let mut decoder = png::Decoder::new_with_limits(source, png::Limits { bytes: max_alloc });
    // palette -> RGB(A), tRNS -> alpha, 1/2/4-bit gray -> 8-bit; 16 bits stay 16
    decoder.set_transformations(png::Transformations::EXPAND);
    let reader = decoder.read_info().map_err(|e| png_error(opts, e))?;
    let (w, h) = (reader.info().width, reader.info().height);
    let (colour_type, depth) = reader.output_color_type();
    let channels = colour_type.samples();
    let (transfer, found) = png_transfer(reader.info());
    let transfer = match opts.assume {
        Some(ColorSpace::Srgb) => Transfer::Srgb,
        Some(ColorSpace::Linear) => Transfer::Linear,
        None => transfer,
    };
    let found = if opts.assume.is_some() { format!("{found}; overridden: read as {transfer:?}") } else { found };
    let bits: u8 = if depth == png::BitDepth::Sixteen { 16 } else { 8 };
    let keep = codes && bits == 8 && transfer == Transfer::Srgb;
    let per_sample = if keep { 1 } else { 4 };
    opts.limits.check(w as u64, h as u64, w as u64 * h as u64 * channels as u64 * per_sample)?;
    Ok(PngHeader { reader, w, h, channels, bits, transfer, found, keep })
}

/// A PNG's channels and bits as the readers return them, and whether its
/// samples are read as sRGB, from the chunks before the image data.
pub(super) fn png_probe<R: std::io::BufRead + std::io::Seek>(
    source: R,
    assume: Option<ColorSpace>,
) -> Result<(u32, u32, usize, u8, bool)> {
    let mut decoder = png::Decoder::new(source);
    decoder.set_transformations(png::Transformations::EXPAND);
    let reader = decoder.read_info().map_err(|e| Error::decode(format!("PNG header: {e}")))?;
    let (w, h) = (reader.info().width, reader.info().height);
    let (colour_type, depth) = reader.output_color_type();
    let srgb = match assume {
        Some(c) => c == ColorSpace::Srgb,
        None => png_transfer(reader.info()).0 == Transfer::Srgb,
    };
    Ok((w, h, colour_type.samples(), if depth == png::BitDepth::Sixteen { 16 } else { 8 }, srgb))
}

/// What a PNG's samples are, for [`Loaded::source`].
fn png_source(channels: usize, bits: u8, transfer: Transfer, found: String) -> SourceInfo {
    let names = ["", "L", "LA", "RGB", "RGBA"];
    SourceInfo {
        format: FileFormat::Png,
        encoding: format!("{}{bits}", names[channels]),
        bits_per_channel: bits,
        float: false,
        color_space: if transfer == Transfer::Srgb { ColorSpace::Srgb } else { ColorSpace::Linear },
        color_source: Some(found),
    }
}

/// An 8-bit PNG read as sRGB (not interlaced), its header read and its rows
/// still to come: the codes [`read_keeping_srgb8`](super::read_keeping_srgb8)
/// gives, decoded row by row into an [`ArrivingRows`](crate::image::ArrivingRows) while other threads
/// already work on the rows that have arrived.
pub struct Srgb8Rows {
    pub width: u32,
    pub height: u32,
    pub channels: usize,
    pub source: SourceInfo,
    reader: png::Reader<std::io::BufReader<std::fs::File>>,
    opts: ReadOptions,
}

impl Srgb8Rows {
    /// The file's header, when it is such a PNG (else None: decode it whole).
    pub(super) fn open(file: std::io::BufReader<std::fs::File>, opts: &ReadOptions) -> Result<Option<Srgb8Rows>> {
        let head = png_header(file, opts, true)?;
        if !head.keep || head.reader.info().interlaced {
            return Ok(None);
        }
        let PngHeader { reader, w, h, channels, bits, transfer, found, .. } = head;
        let source = png_source(channels, bits, transfer, found);
        Ok(Some(Srgb8Rows { width: w, height: h, channels, source, reader, opts: *opts }))
    }

    /// Every row, in order, into `rows` (`height` rows of `width x channels`
    /// bytes), then the rest of the file to its end. On an error the writer is
    /// dropped, which releases every reader (the rows not decoded stay zero).
    ///
    /// # Errors
    /// As [`read_keeping_srgb8`](super::read_keeping_srgb8) (not yet about the path).
    pub fn decode_into(mut self, mut rows: RowWriter<'_>) -> Result<()> {
        let opts = &self.opts;
        for _ in 0..self.height {
            let reader = &mut self.reader;
            rows.push(|row| match reader.read_row(row).map_err(|e| png_error(opts, e))? {
                Some(_) => Ok(()),
                None => Err(Error::decode("the PNG ends before its last row")),
            })?;
        }
        drop(rows);
        self.reader.finish().map_err(|e| png_error(opts, e))
    }
}

/// Decode a PNG from `source`; with `codes`, an 8-bit file read as sRGB
/// stays codes (its budget one byte a sample, not four).
pub(super) fn decode_png<R: std::io::BufRead + std::io::Seek>(
    source: R,
    opts: &ReadOptions,
    codes: bool,
) -> Result<Png> {
    let PngHeader { mut reader, w, h, channels, bits, transfer, found, keep } = png_header(source, opts, codes)?;
    let source = png_source(channels, bits, transfer, found);
    let interlaced = reader.info().interlaced;
    if keep || interlaced {
        let size = reader.output_buffer_size().ok_or_else(|| Error::decode("PNG too large for this machine"))?;
        let mut buf = vec![0u8; size];
        reader.next_frame(&mut buf).map_err(|e| png_error(opts, e))?;
        reader.finish().map_err(|e| png_error(opts, e))?;
        if keep {
            return Ok(Png::Codes(Srgb8 { width: w, height: h, channels, codes: buf, source }));
        }
        let mut data = vec![0.0f32; buf.len() / usize::from(bits / 8)];
        png_samples(&mut data, &buf, channels, bits, transfer);
        return Ok(Png::Image(png_image(w, h, channels, transfer, data, source)));
    }
    // bands of rows into the samples: the raw rows of a band (about 1 MiB, reused) are converted
    // while they are in cache, and the whole raw image is never held
    let row_samples = w as usize * channels;
    let row_bytes = row_samples * usize::from(bits / 8);
    let band_rows = ((1 << 20) / row_bytes.max(1)).clamp(1, h.max(1) as usize);
    let mut band = vec![0u8; band_rows * row_bytes];
    let mut data = vec![0.0f32; row_samples * h as usize];
    let (addr, len) = (data.as_ptr() as usize, std::mem::size_of_val(&data[..]));
    std::thread::scope(|s| {
        if len >= 1 << 23 {
            // (the samples' pages mapped on a thread of their own while the first rows decode)
            s.spawn(move || crate::image::populate(addr, len));
        }
        for out in data.chunks_mut(band_rows * row_samples) {
            let rows = out.len() / row_samples;
            for row in band[..rows * row_bytes].chunks_exact_mut(row_bytes) {
                if reader.read_row(row).map_err(|e| png_error(opts, e))?.is_none() {
                    return Err(Error::decode("the PNG ends before its last row"));
                }
            }
            png_samples(out, &band[..rows * row_bytes], channels, bits, transfer);
        }
        Ok(())
    })?;
    reader.finish().map_err(|e| png_error(opts, e))?;
    Ok(Png::Image(png_image(w, h, channels, transfer, data, source)))
}

/// A decoded PNG's image: its samples and what they are.
fn png_image(w: u32, h: u32, channels: usize, transfer: Transfer, data: Vec<f32>, source: SourceInfo) -> Loaded {
    let alpha = channels == 2 || channels == 4;
    let mut image = Image::from_vec(w, h, channels as u8, data);
    image.color_space = source.color_space;
    image.alpha = if alpha { AlphaMode::Straight } else { AlphaMode::None };
    image.semantic = if transfer == Transfer::Linear { Semantic::Data } else { Semantic::Color };
    Loaded { texture: Texture::single(image), source }
}

/// A PNG's whole rows of 8- or 16-bit (big-endian) codes in `codes` as
/// linear f32 samples into `data`, through `transfer` (alpha linear).
fn png_samples(data: &mut [f32], codes: &[u8], channels: usize, bits: u8, transfer: Transfer) {
    let alpha = channels == 2 || channels == 4;
    let colour = |i: usize| !(alpha && i % channels == channels - 1);
    let max = if bits == 16 { 65535.0 } else { 255.0 };
    let table = srgb::decode_u8_table();
    let decode = |i: usize, code: u16| -> f32 {
        match transfer {
            Transfer::Srgb if colour(i) => {
                if bits == 16 {
                    srgb::decode_u16(code)
                } else {
                    table[code as usize]
                }
            }
            Transfer::Gamma(g) if colour(i) => (code as f64 / max as f64).powf(1.0 / g as f64) as f32,
            _ => code as f32 / max,
        }
    };
    // runs of whole texels in parallel (i counts samples within a run, which starts on a texel)
    let linear = !matches!(transfer, Transfer::Srgb | Transfer::Gamma(_));
    let run = channels << 14;
    let bytes = usize::from(bits / 8);
    data.par_chunks_mut(run).zip(codes.par_chunks(run * bytes)).for_each(|(out, codes)| {
        if linear {
            // (the common case of data maps, as one loop the compiler can widen)
            if bits == 16 {
                for (o, c) in out.iter_mut().zip(codes.chunks_exact(2)) {
                    *o = f32::from(u16::from_be_bytes([c[0], c[1]])) / max;
                }
            } else {
                for (o, &c) in out.iter_mut().zip(codes) {
                    *o = f32::from(c) / max;
                }
            }
        } else if bits == 16 {
            for (i, (o, c)) in out.iter_mut().zip(codes.chunks_exact(2)).enumerate() {
                *o = decode(i, u16::from_be_bytes([c[0], c[1]]));
            }
        } else {
            for (i, (o, &c)) in out.iter_mut().zip(codes).enumerate() {
                *o = decode(i, u16::from(c));
            }
        }
    });
}

/// `codes` decoded as [`decode_png`] decodes an 8-bit sRGB file.
pub(super) fn srgb8_loaded(codes: Srgb8) -> Loaded {
    let Srgb8 { width, height, channels, codes, source } = codes;
    let mut image = Image::from_vec(width, height, channels as u8, decode8(&codes, channels, true));
    image.color_space = ColorSpace::Srgb;
    image.alpha = if channels == 2 || channels == 4 { AlphaMode::Straight } else { AlphaMode::None };
    image.semantic = Semantic::Color;
    Loaded { texture: Texture::single(image), source }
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

/// Encode the single image of `texture` as an 8- or 16-bit PNG: colour with
/// the sRGB curve and the sRGB chunk, linear data as plain codes with gAMA 1.0.
pub(super) fn encode_png(texture: &Texture, bits: u8) -> Result<Vec<u8>> {
    let count = texture.images().count();
    if count != 1 {
        return Err(Error::unsupported(format!(
            "PNG holds one image, this texture has {count} (use KTX2 or EXR, or a {{level}} pattern)"
        )));
    }
    let image = texture.base();
    let (w, h, c) = (image.width(), image.height(), image.channels());
    let srgb_curve = image.color_space == ColorSpace::Srgb || image.semantic == Semantic::Color;
    let alpha = image.has_alpha();
    let colour = |i: usize| !(alpha && i % c == c - 1);
    let straight = straight(image);
    let samples = straight.data();
    let (raw, depth): (Vec<u8>, png::BitDepth) = match bits {
        8 => {
            let enc = srgb::encode_u8_table();
            let raw = samples
                .iter()
                .enumerate()
                .map(|(i, &v)| if srgb_curve && colour(i) { enc.encode(v) } else { srgb::unorm_u8(v) })
                .collect();
            (raw, png::BitDepth::Eight)
        }
        16 => {
            let raw = samples
                .iter()
                .enumerate()
                .flat_map(|(i, &v)| {
                    let code = if srgb_curve && colour(i) { srgb::encode_u16(v) } else { srgb::unorm_u16(v) };
                    code.to_be_bytes()
                })
                .collect();
            (raw, png::BitDepth::Sixteen)
        }
        other => return Err(Error::unsupported(format!("PNG has 8 or 16 bits per channel, not {other}"))),
    };
    png_file(w, h, c, depth, srgb_curve, &raw)
}

/// 8-bit codes as the PNG [`encode_png`] writes of the same image: sRGB
/// codes (`srgb`: colour by the sRGB curve, the last of 2 or 4 channels
/// linear alpha) or linear unorm ones.
pub(super) fn encode_png8(w: u32, h: u32, channels: usize, srgb: bool, codes: &[u8]) -> Result<Vec<u8>> {
    png_file(w, h, channels, png::BitDepth::Eight, srgb, codes)
}

/// The PNG file of `raw` samples: colour type by the channel count, the sRGB
/// chunk for colour (`srgb_curve`), else gAMA 1.0.
fn png_file(w: u32, h: u32, c: usize, depth: png::BitDepth, srgb_curve: bool, raw: &[u8]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(match c {
        1 => png::ColorType::Grayscale,
        2 => png::ColorType::GrayscaleAlpha,
        3 => png::ColorType::Rgb,
        _ => png::ColorType::Rgba,
    });
    encoder.set_depth(depth);
    encoder.set_compression(match super::png_compression() {
        super::PngCompression::Fast => png::Compression::Fast,
        super::PngCompression::Balanced => png::Compression::Balanced,
        super::PngCompression::High => png::Compression::High,
    });
    if srgb_curve {
        encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    } else {
        encoder.set_source_gamma(png::ScaledFloat::from_scaled(100_000));
    }
    let mut writer = encoder.write_header().map_err(Error::encode)?;
    writer.write_image_data(raw).map_err(Error::encode)?;
    writer.finish().map_err(Error::encode)?;
    Ok(out)
}
