//! The KTX2 writer: checks that the texture fits the container, then lays out
//! header, level index, DFD, key/value data and the levels (smallest first).

use std::io::{Read, Write};

use ktx2::dfd::{Basic, Block};
use ktx2::{Header, Index, LevelIndex};
use rayon::prelude::*;

use super::format::{PARALLEL_SAMPLES, encode_row, image_bytes, level_alignment, samples, texel_block_size, vk_format};
use super::{ORIENTATION, WRITER};
use crate::error::{Error, Result};
use crate::image::{AlphaMode, Image, Levels, Texture, full_chain_len, level_size};
use crate::io::PixelFormat;

/// The shape of a texture that KTX2 can hold, checked before encoding.
struct Shape<'a> {
    width: u32,
    height: u32,
    levels: &'a [Vec<Image>],
}

fn check_shape(texture: &Texture) -> Result<Shape<'_>> {
    let levels = match &texture.levels {
        Levels::Rip { .. } => {
            return Err(Error::unsupported(
                "KTX2 has no rip levels (each mip level halves both sides); write OpenEXR (.exr), which holds rip maps",
            ));
        }
        levels => levels.as_slice(),
    };
    if texture.faces != 1 && texture.faces != 6 {
        return Err(Error::invalid(format!("a KTX2 texture has 1 face or 6 (a cube map), not {}", texture.faces)));
    }
    if texture.layers == 0 {
        return Err(Error::invalid("texture has 0 layers"));
    }
    let per_level = texture.faces as usize * texture.layers as usize;
    let Some(base) = levels.first().and_then(|l| l.first()) else {
        return Err(Error::invalid("texture has no images"));
    };
    let (width, height) = (base.width(), base.height());
    if width == 0 || height == 0 {
        return Err(Error::invalid(format!("image is {width}x{height}: zero-sized images hold no texels")));
    }
    if texture.is_cube() && width != height {
        return Err(Error::invalid(format!("cube map faces must be square, level 0 is {width}x{height}")));
    }
    let max_levels = full_chain_len(width, height) as usize;
    if levels.len() > max_levels {
        return Err(Error::invalid(format!(
            "{} levels, but a {width}x{height} mip chain has at most {max_levels}",
            levels.len()
        )));
    }
    for (l, level) in levels.iter().enumerate() {
        if level.len() != per_level {
            return Err(Error::invalid(format!(
                "level {l} holds {} images, expected {} layer(s) x {} face(s) = {per_level}",
                level.len(),
                texture.layers,
                texture.faces
            )));
        }
        // at most full_chain_len (33) levels, checked above
        let l32 = u32::try_from(l).expect("at most 33 levels");
        let (w, h) = (level_size(width, l32), level_size(height, l32));
        for (i, img) in level.iter().enumerate() {
            if (img.width(), img.height()) != (w, h) {
                let (layer, face) = (i / texture.faces as usize, i % texture.faces as usize);
                return Err(Error::invalid(format!(
                    "level {l} layer {layer} face {face} is {}x{}, expected {w}x{h} (max(1, n >> {l}) of {width}x{height})",
                    img.width(),
                    img.height()
                )));
            }
        }
    }
    Ok(Shape { width, height, levels })
}

/// The key/value data: entries sorted by key (byte order), each
/// `u32 length, key NUL value NUL`, padded to a multiple of 4 with zeros.
/// `metadata` adds the caller's own pairs (keys starting with "KTX" are
/// reserved by the specification, so they are refused before this point).
pub(super) fn key_value_data(metadata: &[(&str, &str)]) -> Result<Vec<u8>> {
    let mut entries = vec![("KTXorientation", ORIENTATION), ("KTXwriter", WRITER)];
    entries.extend_from_slice(metadata);
    entries.sort_by(|a, b| a.0.as_bytes().cmp(b.0.as_bytes()));
    let mut out = Vec::new();
    for (key, value) in entries {
        let len = u32::try_from(key.len() + 1 + value.len() + 1)
            .map_err(|_| Error::encode(format!("metadata '{key}' is over 4 GiB, more than a KTX2 entry holds")))?;
        out.extend_from_slice(&len.to_le_bytes());
        out.extend_from_slice(key.as_bytes());
        out.push(0);
        out.extend_from_slice(value.as_bytes());
        out.push(0);
        out.resize(out.len().next_multiple_of(4), 0);
    }
    Ok(out)
}

/// A file's layout: everything before the first level (header, level
/// index, DFD, key/value data) and where each level goes.
struct Layout {
    prefix: Vec<u8>,
    index: Vec<LevelIndex>,
    total: u64,
}

/// What the header describes besides the levels' bytes.
struct Describe<'a> {
    width: u32,
    height: u32,
    faces: u32,
    layers: u32,
    is_array: bool,
    level_count: usize,
    format: PixelFormat,
    premultiplied: bool,
    /// The images hold alpha (a Basis Universal DFD says RGB or RGBA).
    alpha: bool,
    metadata: &'a [(&'a str, &'a str)],
}

/// The DFD's Basic block (after dfdTotalSize) of a Basis Universal format, as
/// the Khronos Data Format specification's UASTC (166) and ETC1S (163)
/// models and basisu's own writer lay it out: 4x4 blocks; UASTC one 128-bit
/// sample, RGB (0) or RGBA (3), 16 bytes a block; ETC1S an RGB sample of 64
/// bits and, with alpha, an AAA one (15) after it, bytesPlane0 and 1 the 8
/// bytes of each slice's block (KTX 2.0.4 sizes them; `ktx validate` warns
/// of unsized ones).
fn basis_dfd(format: PixelFormat, alpha: bool, premultiplied: bool) -> Vec<u8> {
    let uastc = !format.is_etc1s();
    let samples: Vec<(u32, u32, u32)> = match (uastc, alpha) {
        (true, false) => vec![(0, 127, 0)],
        (true, true) => vec![(0, 127, 3)],
        (false, false) => vec![(0, 63, 0)],
        (false, true) => vec![(0, 63, 0), (64, 63, 15)],
    };
    let model: u32 = if uastc { 166 } else { 163 };
    let transfer: u32 = if format.is_srgb() { 2 } else { 1 };
    let mut words = vec![
        0,
        2 | ((24 + 16 * u32::try_from(samples.len()).expect("1 or 2 samples")) << 16),
        model | (1 << 8) | (transfer << 16) | (u32::from(premultiplied) << 24),
        3 | (3 << 8),
        match (uastc, alpha) {
            (true, _) => 16,
            (false, false) => 8,
            (false, true) => 8 | (8 << 8),
        },
        0,
    ];
    for (offset, length, channel) in samples {
        words.extend([offset | (length << 16) | (channel << 24), 0, 0, u32::MAX]);
    }
    words.iter().flat_map(|w| w.to_le_bytes()).collect()
}

fn layout(d: &Describe<'_>) -> Result<Layout> {
    if let Some((key, _)) = d.metadata.iter().find(|(k, _)| k.starts_with("KTX") || k.is_empty() || k.contains('\0')) {
        return Err(Error::invalid(format!(
            "metadata key '{key}' is reserved or malformed (KTX2 reserves keys starting with 'KTX')"
        )));
    }
    let vk = vk_format(d.format);
    let align = level_alignment(d.format);
    let (dfd_block, type_size) = match vk {
        Some(vk) => {
            let (basic, type_size) = Basic::from_format_with(vk, d.premultiplied, None, None, None)
                .map_err(|e| Error::encode(format!("data format descriptor for {}: {e}", d.format.vk_name())))?;
            (Block::Basic(basic).to_vec(), type_size)
        }
        None => (basis_dfd(d.format, d.alpha, d.premultiplied), 1),
    };
    let dfd_len = 4 + dfd_block.len();
    let kvd = key_value_data(d.metadata)?;

    // Section offsets: header, level index, DFD, KVD (all 4-aligned by size).
    let dfd_offset = Header::LENGTH + d.level_count * LevelIndex::LENGTH;
    let kvd_offset = dfd_offset + dfd_len;
    let images_per_level = u64::from(d.faces) * u64::from(d.layers);
    let level_bytes = |l: usize| {
        let l32 = u32::try_from(l).expect("at most 33 levels");
        let (w, h) = (u64::from(level_size(d.width, l32)), u64::from(level_size(d.height, l32)));
        image_bytes(d.format, w, h) * images_per_level
    };
    // Levels go into the file smallest first, each at a multiple of `align`.
    let mut index = vec![LevelIndex { byte_offset: 0, byte_length: 0, uncompressed_byte_length: 0 }; d.level_count];
    let mut end = (kvd_offset + kvd.len()) as u64;
    for l in (0..d.level_count).rev() {
        end = end.next_multiple_of(align as u64);
        let len = level_bytes(l);
        index[l] = LevelIndex { byte_offset: end, byte_length: len, uncompressed_byte_length: len };
        end += len;
    }

    let header = Header {
        format: vk,
        type_size,
        pixel_width: d.width,
        pixel_height: d.height,
        pixel_depth: 0,
        layer_count: if d.is_array || d.layers > 1 { d.layers } else { 0 },
        face_count: d.faces,
        level_count: u32_field(d.level_count, "the level count")?,
        supercompression_scheme: None,
        index: Index {
            dfd_byte_offset: u32_field(dfd_offset, "the DFD offset")?,
            dfd_byte_length: u32_field(dfd_len, "the DFD length")?,
            kvd_byte_offset: u32_field(kvd_offset, "the key/value data offset")?,
            kvd_byte_length: u32_field(kvd.len(), "the key/value data length")?,
            sgd_byte_offset: 0,
            sgd_byte_length: 0,
        },
    };
    let mut prefix = Vec::with_capacity(kvd_offset + kvd.len());
    prefix.extend_from_slice(&header.as_bytes());
    for entry in &index {
        prefix.extend_from_slice(&entry.as_bytes());
    }
    prefix.extend_from_slice(&u32_field(dfd_len, "the DFD length")?.to_le_bytes());
    prefix.extend_from_slice(&dfd_block);
    prefix.extend_from_slice(&kvd);
    Ok(Layout { prefix, index, total: end })
}

/// Encode `texture` as KTX2 in `format`.
/// `metadata` pairs go into the key/value data (keys must not start with "KTX").
#[cfg(test)]
pub(crate) fn write(texture: &Texture, format: PixelFormat, metadata: &[(&str, &str)]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    write_to(&mut out, texture, format, metadata)?;
    Ok(out)
}

/// Encode `texture` as KTX2 in `format` into `w` (`metadata` as for
/// `write`), streamed: every check is made before the first byte,
/// then the levels are encoded a band of rows at a time (in parallel) and
/// written, so no encoded copy of the file is held.
pub(crate) fn write_to<W: Write>(
    mut w: W,
    texture: &Texture,
    format: PixelFormat,
    metadata: &[(&str, &str)],
) -> Result<()> {
    let shape = check_shape(texture)?;
    if format.is_etc1s() {
        return write_etc1s(w, texture, &shape, format, metadata);
    }
    let kind = samples(format);
    let channels = format.channels();
    let block = texel_block_size(format);
    let layout = layout(&Describe {
        width: shape.width,
        height: shape.height,
        faces: texture.faces,
        layers: texture.layers,
        is_array: texture.is_array,
        level_count: shape.levels.len(),
        format,
        premultiplied: channels == 4 && texture.base().alpha == AlphaMode::Premultiplied,
        alpha: texture.base().has_alpha(),
        metadata,
    })?;
    usize::try_from(layout.total).map_err(|_| Error::encode("texture too large for this machine"))?;
    w.write_all(&layout.prefix)?;
    let mut at = layout.prefix.len() as u64;
    // bands of about 4 MiB of output: enough rows for every thread, little memory
    let mut band = Vec::new();
    for l in (0..shape.levels.len()).rev() {
        // zero mip padding
        let pad = layout.index[l].byte_offset - at;
        std::io::copy(&mut std::io::repeat(0).take(pad), &mut w)?;
        at += pad;
        for img in &shape.levels[l] {
            if let Some(codec) = format.codec() {
                // a block format: the whole image's blocks (in parallel bands inside), then written
                let converted;
                let src = if img.channels() == channels || channels == 4 && img.channels() == 3 {
                    img
                } else {
                    converted = img.to_channels(channels);
                    &converted
                };
                let blocks = crate::compress::compress(src, codec, crate::compress::quality(), format.is_srgb());
                w.write_all(&blocks)?;
                at += blocks.len() as u64;
                continue;
            }
            let row_bytes = img.width() as usize * block;
            let band_rows = ((4 << 20) / row_bytes.max(1)).max(1);
            // rows of another channel count are converted one at a time (no converted copy of the level)
            let scratch = || vec![0.0f32; if img.channels() == channels { 0 } else { img.width() as usize * channels }];
            let encode = |y0: usize| {
                move |converted: &mut Vec<f32>, (dy, row): (usize, &mut [u8])| {
                    let y = u32::try_from(y0 + dy).expect("a row of the image");
                    if converted.is_empty() {
                        encode_row(img.row(y), channels, kind, row);
                    } else {
                        img.row_to_channels(y, channels, converted);
                        encode_row(converted, channels, kind, row);
                    }
                }
            };
            let height = img.height() as usize;
            for y0 in (0..height).step_by(band_rows) {
                let rows = band_rows.min(height - y0);
                band.clear();
                band.resize(rows * row_bytes, 0);
                if rows * row_bytes < PARALLEL_SAMPLES * block / channels {
                    let mut converted = scratch();
                    let encode = encode(y0);
                    band.chunks_mut(row_bytes).enumerate().for_each(|r| encode(&mut converted, r));
                } else {
                    band.par_chunks_mut(row_bytes).enumerate().for_each_init(scratch, encode(y0));
                }
                w.write_all(&band)?;
                at += band.len() as u64;
            }
        }
    }
    debug_assert_eq!(at, layout.total);
    Ok(())
}

/// ETC1S with BasisLZ supercompression (KTX 2.0 §3.12): the whole texture
/// encoded at once (its codebooks are shared by every image), the global data
/// after the key/value data at a multiple of 8, the levels smallest first,
/// packed (a supercompressed file's levels need no alignment), each with an
/// uncompressed length of 0 as BasisLZ requires.
fn write_etc1s<W: Write>(
    mut w: W,
    texture: &Texture,
    shape: &Shape<'_>,
    format: PixelFormat,
    metadata: &[(&str, &str)],
) -> Result<()> {
    let etc1s = crate::compress::etc1s(shape.levels, crate::compress::quality(), format.is_srgb())
        .map_err(|e| Error::encode(format!("ETC1S: {e}")))?;
    let base = texture.base();
    let dfd_block = basis_dfd(format, etc1s.alpha, base.alpha == AlphaMode::Premultiplied && etc1s.alpha);
    let dfd_len = 4 + dfd_block.len();
    let kvd = key_value_data(metadata)?;
    let level_count = shape.levels.len();
    let dfd_offset = Header::LENGTH + level_count * LevelIndex::LENGTH;
    let kvd_offset = dfd_offset + dfd_len;
    let sgd_offset = (kvd_offset + kvd.len()).next_multiple_of(8);
    let mut index = vec![LevelIndex { byte_offset: 0, byte_length: 0, uncompressed_byte_length: 0 }; level_count];
    let mut end = (sgd_offset + etc1s.global.len()) as u64;
    for l in (0..level_count).rev() {
        let len = etc1s.levels[l].len() as u64;
        index[l] = LevelIndex { byte_offset: end, byte_length: len, uncompressed_byte_length: 0 };
        end += len;
    }
    let header = Header {
        format: None,
        type_size: 1,
        pixel_width: shape.width,
        pixel_height: shape.height,
        pixel_depth: 0,
        layer_count: if texture.is_array || texture.layers > 1 { texture.layers } else { 0 },
        face_count: texture.faces,
        level_count: u32_field(level_count, "the level count")?,
        supercompression_scheme: ktx2::SupercompressionScheme::new(1),
        index: Index {
            dfd_byte_offset: u32_field(dfd_offset, "the DFD offset")?,
            dfd_byte_length: u32_field(dfd_len, "the DFD length")?,
            kvd_byte_offset: u32_field(kvd_offset, "the key/value data offset")?,
            kvd_byte_length: u32_field(kvd.len(), "the key/value data length")?,
            sgd_byte_offset: sgd_offset as u64,
            sgd_byte_length: etc1s.global.len() as u64,
        },
    };
    w.write_all(&header.as_bytes())?;
    for entry in &index {
        w.write_all(&entry.as_bytes())?;
    }
    w.write_all(&u32_field(dfd_len, "the DFD length")?.to_le_bytes())?;
    w.write_all(&dfd_block)?;
    w.write_all(&kvd)?;
    w.write_all(&vec![0u8; sgd_offset - kvd_offset - kvd.len()])?;
    w.write_all(&etc1s.global)?;
    for level in etc1s.levels.iter().rev() {
        w.write_all(level)?;
    }
    Ok(())
}

/// A 2-D mip chain already encoded in `format` (level 0 first, each level's
/// texels row by row, straight alpha), streamed into `w` as a KTX2 file with
/// the same layout as [`write_to`] gives.
pub(crate) fn write_encoded<W: Write>(
    mut w: W,
    (width, height): (u32, u32),
    format: PixelFormat,
    levels: &[&[u8]],
    metadata: &[(&str, &str)],
) -> Result<()> {
    if width == 0 || height == 0 || levels.is_empty() || levels.len() > full_chain_len(width, height) as usize {
        return Err(Error::invalid(format!("{} levels of a {width}x{height} mip chain", levels.len())));
    }
    let block = texel_block_size(format);
    for (l, bytes) in levels.iter().enumerate() {
        let l32 = u32::try_from(l).expect("at most 33 levels");
        let want = level_size(width, l32) as usize * level_size(height, l32) as usize * block;
        if bytes.len() != want {
            return Err(Error::invalid(format!("level {l} holds {} bytes, expected {want}", bytes.len())));
        }
    }
    let layout = chain_layout((width, height), format, levels.len(), metadata)?;
    w.write_all(&layout.prefix)?;
    let mut at = layout.prefix.len() as u64;
    for l in (0..levels.len()).rev() {
        let pad = layout.index[l].byte_offset - at;
        std::io::copy(&mut std::io::repeat(0).take(pad), &mut w)?;
        w.write_all(levels[l])?;
        at = layout.index[l].byte_offset + levels[l].len() as u64;
    }
    debug_assert_eq!(at, layout.total);
    Ok(())
}

/// [`write_encoded`] into `file`, with level 0 arriving (`level0`: its rows
/// in the texel format, `height` of them) while `rest` makes the levels
/// below it: level 0 is written at its place in the file (positional
/// writes) by a thread of its own as its rows arrive, then the header and
/// the smaller levels once `rest` returns them. The same bytes; the gaps
/// between levels are the file's own zeros.
#[cfg(unix)]
pub(crate) fn write_encoded_arriving(
    file: &std::fs::File,
    (width, height): (u32, u32),
    format: PixelFormat,
    level_count: usize,
    level0: &crate::image::ArrivingRows,
    rest: impl FnOnce() -> Result<Vec<Vec<u8>>>,
) -> Result<()> {
    use std::os::unix::fs::FileExt;
    if width == 0 || height == 0 || level_count == 0 || level_count > full_chain_len(width, height) as usize {
        return Err(Error::invalid(format!("{level_count} levels of a {width}x{height} mip chain")));
    }
    let layout = chain_layout((width, height), format, level_count, &[])?;
    let row_bytes = width as usize * texel_block_size(format);
    let at0 = layout.index[0].byte_offset;
    let (written, levels) = std::thread::scope(|s| {
        let writer = s.spawn(|| -> std::io::Result<()> {
            // about 4 MiB a write
            let batch = ((4 << 20) / row_bytes).max(1);
            let h = height as usize;
            let mut done = 0;
            while done < h {
                let next = (done + batch).min(h);
                let rows = level0.wait(next);
                file.write_all_at(&rows[done * row_bytes..next * row_bytes], at0 + (done * row_bytes) as u64)?;
                done = next;
            }
            Ok(())
        });
        let levels = rest();
        (writer.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)), levels)
    });
    let levels = levels?;
    written?;
    if levels.len() + 1 != level_count {
        return Err(Error::invalid(format!("{} levels made, {level_count} described", levels.len() + 1)));
    }
    for (l, bytes) in levels.iter().enumerate() {
        let l32 = u32::try_from(l + 1).expect("at most 33 levels");
        let want = level_size(width, l32) as usize * level_size(height, l32) as usize * texel_block_size(format);
        if bytes.len() != want {
            return Err(Error::invalid(format!("level {} holds {} bytes, expected {want}", l + 1, bytes.len())));
        }
    }
    file.write_all_at(&layout.prefix, 0)?;
    for (l, bytes) in levels.iter().enumerate() {
        file.write_all_at(bytes, layout.index[l + 1].byte_offset)?;
    }
    // (level 0 ends the file, so its length is the layout's total)
    debug_assert_eq!(at0 + (row_bytes * height as usize) as u64, layout.total);
    Ok(())
}

/// The layout of a plain 2-D mip chain (one face, one layer, straight alpha).
fn chain_layout(
    (width, height): (u32, u32),
    format: PixelFormat,
    level_count: usize,
    metadata: &[(&str, &str)],
) -> Result<Layout> {
    layout(&Describe {
        width,
        height,
        faces: 1,
        layers: 1,
        is_array: false,
        level_count,
        format,
        premultiplied: false,
        alpha: format.channels() == 4,
        metadata,
    })
}

/// A header field of 32 bits: a value beyond is refused, never truncated.
pub(super) fn u32_field(v: usize, what: &str) -> Result<u32> {
    u32::try_from(v).map_err(|_| Error::encode(format!("{what} ({v}) does not fit the 32-bit KTX2 header field")))
}
