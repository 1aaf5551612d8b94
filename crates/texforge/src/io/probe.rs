//! What a file holds, from its header alone: sizes, channels and sample
//! type, read without decoding a texel, so that a job can state (and check)
//! the memory it will need before it starts.

use std::io::Read;
use std::path::Path;

use super::{FileFormat, ReadOptions};
use crate::error::{Error, Result, ResultExt};
use crate::image::{full_chain_len, level_size};

/// A file's header, as [`probe`] reads it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Probe {
    pub format: FileFormat,
    /// Level 0's size, in texels.
    pub width: u32,
    pub height: u32,
    /// Channels as the readers return them (a palette PNG is RGB or RGBA).
    pub channels: usize,
    /// Bits per stored sample (8, 16 or 32).
    pub bits: u8,
    /// Whether the samples are floating point.
    pub float: bool,
    /// An 8-bit PNG read as sRGB colour (by its chunks or `ReadOptions::assume`):
    /// what the 8-bit paths keep as codes.
    pub srgb8: bool,
    /// Texels of every level, face and layer the file holds.
    pub texels: u64,
    /// The file's size in bytes.
    pub file_bytes: u64,
}

impl Probe {
    /// The decoded f32 size of everything the file holds (what the readers check against `Limits::max_bytes`).
    #[must_use]
    pub fn f32_bytes(&self) -> u64 {
        self.texels.saturating_mul(self.channels as u64 * 4)
    }
}

/// The header of the file at `path` (the chunks before the image data for
/// PNG, the first bytes for KTX2, the decoders' header parsers for the
/// others), read as `opts` would read it (its `assume`).
///
/// # Errors
/// [`Error::At`] with the path: the file cannot be opened, its format is not
/// known, or its header is cut off or malformed.
pub fn probe(path: impl AsRef<Path>, opts: &ReadOptions) -> Result<Probe> {
    let path = path.as_ref();
    probe_file(path, opts).at(path)
}

fn probe_file(path: &Path, opts: &ReadOptions) -> Result<Probe> {
    super::note_read(path);
    let file_bytes = std::fs::metadata(path)?.len();
    let mut head = Vec::with_capacity(512);
    std::fs::File::open(path)?.take(512).read_to_end(&mut head)?;
    let format = match FileFormat::sniff(&head) {
        Some(f) => f,
        None => FileFormat::from_path(path)?,
    };
    let short = || Error::decode(format!("{} header is cut off", format.name()));
    let mut srgb = false;
    let (width, height, channels, bits, float, texels) = match format {
        FileFormat::Png => {
            let file = std::io::BufReader::new(std::fs::File::open(path)?);
            let (w, h, channels, bits, is_srgb) = super::common::png_probe(file, opts.assume)?;
            srgb = is_srgb;
            (w, h, channels, bits, false, u64::from(w) * u64::from(h))
        }
        FileFormat::Ktx2 => {
            let summary = super::ktx2_header_summary(&head).ok_or_else(short)?;
            let vk = u32::from_le_bytes([head[12], head[13], head[14], head[15]]);
            let (channels, bits, float) = match super::PixelFormat::from_vk_value(vk) {
                Some(f) => {
                    let name = f.vk_name();
                    let bits = if name.contains("32") || name.contains("E5B9") {
                        32
                    } else if name.contains("16") {
                        16
                    } else {
                        8
                    };
                    (f.channels(), bits, name.contains("FLOAT") || name.contains("UFLOAT"))
                }
                // block-compressed and transcodable files are refused by the reader; count them as RGBA f32
                None => (4, 32, true),
            };
            let (w, h) = (summary.width.max(1), summary.height.max(1));
            let levels = summary.levels.clamp(1, full_chain_len(w, h));
            let images = u64::from(summary.faces.max(1)) * u64::from(summary.layers.max(1));
            let texels: u64 =
                (0..levels).map(|l| u64::from(level_size(w, l)) * u64::from(level_size(h, l))).sum::<u64>() * images;
            (w, h, channels, bits, float, texels)
        }
        FileFormat::Dds => {
            let word = |at: usize| head.get(at..at + 4).map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")));
            let (h, w, mips) = (word(12).ok_or_else(short)?, word(16).ok_or_else(short)?, word(28).ok_or_else(short)?);
            let dx10 = head.get(84..88) == Some(b"DX10");
            let (channels, bits, float, images) = if dx10 {
                let format = super::dds::from_dxgi_value(word(128).ok_or_else(short)?);
                let cube = word(136).ok_or_else(short)? & 4 != 0;
                let images = u64::from(word(140).ok_or_else(short)?.max(1)) * if cube { 6 } else { 1 };
                match format {
                    Some(f) => (
                        f.channels(),
                        super::ktx2::format::bits_per_channel(f),
                        super::ktx2::format::is_float(f),
                        images,
                    ),
                    None => (4, 32, true, images),
                }
            } else {
                (4, 8, false, 1)
            };
            let (w, h) = (w.max(1), h.max(1));
            let levels = mips.clamp(1, full_chain_len(w, h));
            let texels: u64 =
                (0..levels).map(|l| u64::from(level_size(w, l)) * u64::from(level_size(h, l))).sum::<u64>() * images;
            (w, h, channels, bits, float, texels)
        }
        FileFormat::Exr => {
            let meta = ::exr::meta::MetaData::read_from_file(path, false)
                .map_err(|e| Error::decode(format!("OpenEXR header: {e}")))?;
            // the largest part: the one a job would need most memory for
            let mut best = None::<(u32, u32, usize, bool, u64)>;
            for h in &meta.headers {
                let (w, ht) = (h.layer_size.0 as u32, h.layer_size.1 as u32);
                let texels: u64 = match h.blocks {
                    ::exr::meta::BlockDescription::Tiles(t) => match t.level_mode {
                        ::exr::meta::attribute::LevelMode::Singular => u64::from(w) * u64::from(ht),
                        ::exr::meta::attribute::LevelMode::MipMap => (0..full_chain_len(w, ht))
                            .map(|l| u64::from(level_size(w, l)) * u64::from(level_size(ht, l)))
                            .sum(),
                        ::exr::meta::attribute::LevelMode::RipMap => {
                            let across: u64 = (0..full_chain_len(w, 1)).map(|l| u64::from(level_size(w, l))).sum();
                            let down: u64 = (0..full_chain_len(1, ht)).map(|l| u64::from(level_size(ht, l))).sum();
                            across * down
                        }
                    },
                    ::exr::meta::BlockDescription::ScanLines => u64::from(w) * u64::from(ht),
                };
                let channels = h.channels.list.len().clamp(1, 4);
                let float = h.channels.list.iter().any(|c| c.sample_type != ::exr::meta::attribute::SampleType::U32);
                if best.is_none_or(|b| texels * channels as u64 > b.4 * b.2 as u64) {
                    best = Some((w, ht, channels, float, texels));
                }
            }
            let (w, h, channels, float, texels) = best.ok_or_else(|| Error::decode("OpenEXR file has no parts"))?;
            let bits =
                if meta.headers.iter().any(|h| h.channels.list.iter().any(|c| c.sample_type.bytes_per_sample() == 4)) {
                    32
                } else {
                    16
                };
            (w, h, channels, bits, float, texels)
        }
        FileFormat::Jpeg | FileFormat::Tga | FileFormat::Hdr => {
            use image::ImageDecoder;
            let format_of = match format {
                FileFormat::Jpeg => image::ImageFormat::Jpeg,
                FileFormat::Tga => image::ImageFormat::Tga,
                _ => image::ImageFormat::Hdr,
            };
            let reader =
                image::ImageReader::with_format(std::io::BufReader::new(std::fs::File::open(path)?), format_of);
            let decoder = reader.into_decoder().map_err(|e| Error::decode(format!("{} header: {e}", format.name())))?;
            let (w, h) = decoder.dimensions();
            let colour = decoder.color_type();
            let channels = usize::from(colour.channel_count());
            let bits = (colour.bytes_per_pixel() / colour.channel_count()) * 8;
            (w, h, channels, bits, format == FileFormat::Hdr, u64::from(w) * u64::from(h))
        }
    };
    if width == 0 || height == 0 {
        return Err(Error::invalid(format!("image is {width}x{height}: zero-sized images hold no texels")));
    }
    Ok(Probe { format, width, height, channels, bits, float, srgb8: srgb && bits == 8, texels, file_bytes })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::Image;
    use crate::io::{Encoding, write};

    #[test]
    fn probes_state_what_the_readers_decode() {
        let dir = tempfile::tempdir().expect("tempdir");
        let image = Image::from_fn(37, 21, 3, |x, y, c| ((x + 2 * y + c as u32) % 7) as f32 / 7.0);
        for (name, encoding, channels, bits, float) in [
            ("a.png", Encoding::Png { bits: 8 }, 3, 8, false),
            ("b.png", Encoding::Png { bits: 16 }, 3, 16, false),
            ("c.exr", Encoding::Exr { half: true }, 3, 16, true),
            ("d.exr", Encoding::Exr { half: false }, 3, 32, true),
            ("e.ktx2", Encoding::Ktx2(crate::io::PixelFormat::R16G16B16A16_SFLOAT), 4, 16, true),
            ("f.ktx2", Encoding::Ktx2(crate::io::PixelFormat::R8G8B8_SRGB), 3, 8, false),
        ] {
            let path = dir.path().join(name);
            write(&path, &crate::image::Texture::single(image.clone()), encoding).expect("write");
            let p = probe(&path, &crate::io::ReadOptions::default()).expect("probe");
            let loaded = crate::io::read(&path, &crate::io::ReadOptions::default()).expect("read");
            assert_eq!((p.width, p.height), (37, 21), "{name}");
            assert_eq!(p.channels, loaded.texture.base().channels() as usize, "{name}");
            assert_eq!((p.bits, p.float), (bits, float), "{name}");
            assert_eq!(p.channels, channels, "{name}");
            assert_eq!(p.texels, 37 * 21, "{name}");
            assert_eq!(p.srgb8, loaded.source.format == FileFormat::Png && bits == 8, "{name}");
            assert_eq!(p.file_bytes, std::fs::metadata(&path).expect("size").len(), "{name}");
        }
        // the formats the `image` crate reads, written by it
        let rgb = image::RgbImage::from_fn(19, 11, |x, y| image::Rgb([x as u8 * 9, y as u8 * 20, 7]));
        let gray = image::GrayAlphaImage::from_fn(19, 11, |x, y| image::LumaA([x as u8 * 9, y as u8 * 20]));
        let hdr = image::Rgb32FImage::from_fn(19, 11, |x, y| image::Rgb([x as f32, y as f32 * 0.25, 3.0]));
        for (name, channels, bits, float) in
            [("g.jpg", 3, 8, false), ("h.tga", 3, 8, false), ("i.tga", 2, 8, false), ("j.hdr", 3, 32, true)]
        {
            let path = dir.path().join(name);
            match name {
                "i.tga" => gray.save(&path),
                "j.hdr" => hdr.save(&path),
                _ => rgb.save(&path),
            }
            .expect("save");
            let p = probe(&path, &crate::io::ReadOptions::default()).expect("probe");
            let loaded = crate::io::read(&path, &crate::io::ReadOptions::default()).expect("read");
            assert_eq!((p.width, p.height, p.texels), (19, 11, 19 * 11), "{name}");
            assert_eq!(p.channels, loaded.texture.base().channels() as usize, "{name}");
            assert_eq!((p.channels, p.bits, p.float, p.srgb8), (channels, bits, float, false), "{name}");
        }
        // a mip chain counts every level
        let chain = crate::mip::build_mip_chain(&image, &crate::mip::MipOptions::default()).expect("chain");
        let texels = chain.iter().map(|l| u64::from(l.width()) * u64::from(l.height())).sum::<u64>();
        let path = dir.path().join("k.ktx2");
        let half = Encoding::Ktx2(crate::io::PixelFormat::R16G16B16A16_SFLOAT);
        write(&path, &crate::image::Texture::mip(chain), half).expect("write");
        assert_eq!(probe(&path, &crate::io::ReadOptions::default()).expect("probe").texels, texels);
        // a header cut off is an error naming the file, not a panic
        let cut = dir.path().join("cut.png");
        std::fs::write(&cut, &std::fs::read(dir.path().join("a.png")).expect("a.png")[..20]).expect("write");
        let e = probe(&cut, &crate::io::ReadOptions::default()).expect_err("cut off");
        assert!(e.to_string().contains("cut.png"), "{e}");
    }
}
