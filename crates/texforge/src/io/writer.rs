//! Writing: the codec is chosen by the [`Encoding`] alone ([`encode`],
//! [`write_to`]); [`write`] puts the bytes in a file atomically and checks
//! only that the file's extension names the same format.

use std::io::{Cursor, Seek, Write};
use std::path::Path;

use super::{Encoding, FileFormat, PixelFormat, atomic, common, dds, exr, ktx2};
use crate::error::{Error, Result, ResultExt};
use crate::image::Texture;

impl Encoding {
    /// The container format this encoding writes.
    #[must_use]
    pub fn file_format(self) -> FileFormat {
        match self {
            Encoding::Png { .. } => FileFormat::Png,
            Encoding::Exr { .. } => FileFormat::Exr,
            Encoding::Ktx2(_) => FileFormat::Ktx2,
            Encoding::Dds(_) => FileFormat::Dds,
        }
    }
}

/// Encode `texture` in `encoding` into `w`, with (key, value) text metadata
/// stored where the format has a place for it: OpenEXR text attributes, KTX2
/// key/value pairs (keys must not start with "KTX"). PNG does not store it.
///
/// # Errors
/// [`Error::Unsupported`] / [`Error::InvalidInput`] when the texture does not
/// fit the format (levels, faces, channels), [`Error::Encode`] from the codec,
/// [`Error::Io`] from `w`.
pub fn write_to_with_metadata<W: Write + Seek>(
    mut w: W,
    texture: &Texture,
    encoding: Encoding,
    metadata: &[(&str, &str)],
) -> Result<()> {
    match encoding {
        Encoding::Png { bits } => w.write_all(&common::encode_png(texture, bits)?)?,
        Encoding::Exr { half } => exr::write_to(&mut w, texture, half, metadata)?,
        // (ETC1S is supercompressed by BasisLZ already: Zstandard does not apply)
        Encoding::Ktx2(pf) => match ktx2::zstd().filter(|_| !pf.is_etc1s()) {
            None => ktx2::write_to(&mut w, texture, pf, metadata)?,
            Some(level) => {
                let mut plain = Vec::new();
                ktx2::write_to(&mut plain, texture, pf, metadata)?;
                w.write_all(&ktx2::supercompress(&plain, level)?)?;
            }
        },
        Encoding::Dds(pf) => dds::write_to(&mut w, texture, pf)?,
    }
    Ok(())
}

/// Encode `texture` in `encoding` into `w`; the encoding alone picks the codec.
///
/// # Errors
/// As [`write_to_with_metadata`].
pub fn write_to<W: Write + Seek>(w: W, texture: &Texture, encoding: Encoding) -> Result<()> {
    write_to_with_metadata(w, texture, encoding, &[])
}

/// The file bytes of `texture` in `encoding`.
///
/// # Errors
/// As [`write_to_with_metadata`].
pub fn encode(texture: &Texture, encoding: Encoding) -> Result<Vec<u8>> {
    let mut out = Cursor::new(Vec::new());
    write_to(&mut out, texture, encoding)?;
    Ok(out.into_inner())
}

/// Write a texture to `path` in `encoding`, atomically (temporary file, then rename).
///
/// # Errors
/// As [`write_with_metadata`].
pub fn write(path: impl AsRef<Path>, texture: &Texture, encoding: Encoding) -> Result<()> {
    write_with_metadata(path.as_ref(), texture, encoding, &[])
}

/// [`write`](fn@write), with (key, value) text metadata (see [`write_to_with_metadata`]).
///
/// # Errors
/// [`Error::Unsupported`] when the extension of `path` names another format
/// than `encoding`; any error of [`write_to_with_metadata`] or of the file
/// system. All are about `path` ([`Error::At`]).
pub fn write_with_metadata(
    path: &Path,
    texture: &Texture,
    encoding: Encoding,
    metadata: &[(&str, &str)],
) -> Result<()> {
    let format = FileFormat::from_path(path)?;
    if format != encoding.file_format() {
        return Err(Error::unsupported(format!("cannot write {encoding:?} into a {} file", format.name())).at(path));
    }
    // PNG encodes in memory, so a failed encode never creates the temporary file; EXR and KTX2
    // stream into it (KTX2 checks everything before its first byte), and a failure removes it
    match encoding {
        Encoding::Exr { .. } | Encoding::Ktx2(_) | Encoding::Dds(_) => atomic::write_with(path, |tmp| {
            let mut file = std::io::BufWriter::new(std::fs::File::create(tmp).at(path)?);
            write_to_with_metadata(&mut file, texture, encoding, metadata).at(path)?;
            file.flush().at(path)
        }),
        _ => {
            let mut bytes = Cursor::new(Vec::new());
            write_to_with_metadata(&mut bytes, texture, encoding, metadata).at(path)?;
            atomic::write_bytes(path, bytes.get_ref())
        }
    }
}

/// A 2-D mip chain already encoded in the KTX2 texel format `format` (level
/// 0 first, each `max(1, w >> l) x max(1, h >> l)` texels row by row, with
/// straight alpha), written to `path` as a KTX2 file: the same bytes as
/// [`write`](fn@write) of those levels. Streamed into a temporary file, then
/// renamed into place.
///
/// # Errors
/// [`Error::InvalidInput`] when the levels are not such a chain; errors of
/// the file system. All are about `path`.
pub fn write_ktx2_encoded(path: &Path, size: (u32, u32), format: PixelFormat, levels: &[&[u8]]) -> Result<()> {
    if FileFormat::from_path(path)? != FileFormat::Ktx2 {
        return Err(Error::unsupported("write_ktx2_encoded writes .ktx2 files").at(path));
    }
    atomic::write_with(path, |tmp| {
        let mut file = std::io::BufWriter::new(std::fs::File::create(tmp).at(path)?);
        ktx2::write_encoded(&mut file, size, format, levels, &[]).at(path)?;
        file.flush().at(path)?;
        drop(file);
        zstd_in_place(tmp).at(path)
    })
}

/// The KTX2 file at `tmp`, just written uncompressed, supercompressed in
/// place when [`set_ktx2_zstd`](super::set_ktx2_zstd) asks for it (the file is read whole).
fn zstd_in_place(tmp: &Path) -> Result<()> {
    let Some(level) = ktx2::zstd() else { return Ok(()) };
    let plain = std::fs::read(tmp)?;
    std::fs::write(tmp, ktx2::supercompress(&plain, level)?)?;
    Ok(())
}

/// [`write_ktx2_encoded`] of a chain whose level 0 is still arriving (a
/// decoder filling `level0` with its rows, in the texel format) while
/// `rest` makes levels 1..`level_count`: level 0 goes to its place in the
/// temporary file as its rows arrive, so writing it overlaps the decoding.
/// The same bytes. Where positional writes are not available (not Unix),
/// level 0 is written after `rest`.
///
/// # Errors
/// As [`write_ktx2_encoded`]; `rest`'s error (then nothing is written).
pub fn write_ktx2_encoded_arriving(
    path: &Path,
    size: (u32, u32),
    format: PixelFormat,
    level_count: usize,
    level0: &crate::image::ArrivingRows,
    rest: impl FnOnce() -> Result<Vec<Vec<u8>>>,
) -> Result<()> {
    if FileFormat::from_path(path)? != FileFormat::Ktx2 {
        return Err(Error::unsupported("write_ktx2_encoded writes .ktx2 files").at(path));
    }
    #[cfg(unix)]
    return atomic::write_with(path, |tmp| {
        let file = std::fs::File::create(tmp).at(path)?;
        ktx2::write_encoded_arriving(&file, size, format, level_count, level0, rest).at(path)?;
        drop(file);
        zstd_in_place(tmp).at(path)
    });
    #[cfg(not(unix))]
    {
        let rest = rest().at(path)?;
        let level0 = level0.wait(usize::MAX);
        let mut levels: Vec<&[u8]> = vec![level0];
        levels.extend(rest.iter().map(Vec::as_slice));
        let _ = level_count;
        write_ktx2_encoded(path, size, format, &levels)
    }
}

/// An image of 8-bit sRGB codes (`channels` 1-4, the last of 2 or 4 linear
/// straight alpha; row by row) as an 8-bit PNG at `path`: the same bytes as
/// [`write`](fn@write) of the decoded image with `Encoding::Png { bits: 8 }`.
///
/// # Errors
/// [`Error::InvalidInput`] when `codes` is not `w x h x channels` bytes;
/// errors of the encoder and the file system. All are about `path`.
pub fn write_png_srgb8(path: &Path, size: (u32, u32), channels: usize, codes: &[u8]) -> Result<()> {
    write_png8(path, size, channels, true, codes)
}

/// An image of 8-bit linear unorm codes (`channels` 1-4, row by row; data
/// such as a normal map) as an 8-bit PNG at `path`: the same bytes as
/// [`write`](fn@write) of the image of `code / 255` (linear colour space)
/// with `Encoding::Png { bits: 8 }`.
///
/// # Errors
/// As [`write_png_srgb8`].
pub fn write_png_linear8(path: &Path, size: (u32, u32), channels: usize, codes: &[u8]) -> Result<()> {
    write_png8(path, size, channels, false, codes)
}

fn write_png8(path: &Path, (w, h): (u32, u32), channels: usize, srgb: bool, codes: &[u8]) -> Result<()> {
    if !(1..=4).contains(&channels) || codes.len() as u64 != u64::from(w) * u64::from(h) * channels as u64 {
        return Err(
            Error::invalid(format!("{} bytes are not {w}x{h} texels of {channels} channels", codes.len())).at(path)
        );
    }
    if FileFormat::from_path(path)? != FileFormat::Png {
        return Err(Error::unsupported("the 8-bit PNG writer writes .png files").at(path));
    }
    let bytes = common::encode_png8(w, h, channels, srgb, codes).at(path)?;
    atomic::write_bytes(path, &bytes)
}
