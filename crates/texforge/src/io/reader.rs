//! Reading: [`Reader`] decodes any supported format from a `BufRead + Seek`
//! source (image-rs's `ImageReader` shape), the format stated or guessed from
//! the magic bytes; [`read`] (a file) and [`read_bytes`] (memory) go through it.

use std::io::{BufRead, Cursor, Read, Seek, SeekFrom};
use std::path::Path;

use super::{Decoded, FileFormat, Loaded, NonFinite, ReadOptions, common, dds, exr, ktx2};
use crate::error::{Error, Hint, Reason, Result, ResultExt};
use crate::image::Texture;

/// The longest magic number [`FileFormat::sniff`] looks at (KTX2's identifier).
const MAGIC_LEN: usize = 12;

/// A decoder on any `BufRead + Seek` source: state the format with
/// [`with_format`](Self::with_format) or guess it from the first bytes with
/// [`with_guessed_format`](Self::with_guessed_format), then [`read`](Self::read).
#[derive(Debug)]
pub struct Reader<R> {
    inner: R,
    format: Option<FileFormat>,
}

impl<R: BufRead + Seek> Reader<R> {
    /// A reader whose format is not known yet.
    pub fn new(inner: R) -> Self {
        Reader { inner, format: None }
    }

    /// Decode as `format` (a file that does not start with that format's magic
    /// number is refused as not of that format).
    #[must_use]
    pub fn with_format(mut self, format: FileFormat) -> Self {
        self.format = Some(format);
        self
    }

    /// Set the format from the first bytes (PNG, JPEG, OpenEXR, KTX2 and
    /// Radiance HDR have magic numbers); where they announce none, the format
    /// stated before stays (TGA has no magic number: state it). The position
    /// is restored.
    ///
    /// # Errors
    /// [`Error::Io`] when the source cannot be read or rewound.
    pub fn with_guessed_format(mut self) -> Result<Self> {
        let start = self.inner.stream_position()?;
        let mut magic = Vec::with_capacity(MAGIC_LEN);
        (&mut self.inner).take(MAGIC_LEN as u64).read_to_end(&mut magic)?;
        self.inner.seek(SeekFrom::Start(start))?;
        if let Some(f) = FileFormat::sniff(&magic) {
            self.format = Some(f);
        }
        Ok(self)
    }

    /// The format stated or guessed so far.
    pub fn format(&self) -> Option<FileFormat> {
        self.format
    }

    /// Decode the rest of the source into a texture, applying `opts`.
    ///
    /// # Errors
    /// [`Error::Io`] from the source; [`Error::Unsupported`] when no format was
    /// stated or guessed; [`Error::Decode`], [`Error::Limits`],
    /// [`Error::InvalidInput`] from the decoder and the non-finite policy.
    pub fn read(mut self, opts: &ReadOptions) -> Result<Loaded> {
        let mut bytes = Vec::new();
        self.inner.read_to_end(&mut bytes)?;
        decode(&bytes, self.format, opts)
    }
}

/// Decode `bytes` as `format`, then apply the non-finite policy.
fn decode(bytes: &[u8], format: Option<FileFormat>, opts: &ReadOptions) -> Result<Loaded> {
    if bytes.is_empty() {
        return Err(Error::decode("file is empty"));
    }
    let Some(format) = format else {
        return Err(Error::unsupported(
            "unknown format: the bytes start with no known magic number (PNG, JPEG, OpenEXR, KTX2, DDS, Radiance HDR), \
             and no format was given",
        ));
    };
    if format != FileFormat::Tga && FileFormat::sniff(bytes) != Some(format) {
        return Err(Error::decode(format!("not a {} file (wrong signature)", format.name())));
    }
    let mut loaded = match format {
        FileFormat::Png | FileFormat::Jpeg | FileFormat::Tga | FileFormat::Hdr => common::read(bytes, format, opts)?,
        FileFormat::Exr => exr::read(bytes, opts)?,
        FileFormat::Ktx2 => ktx2::read(bytes, opts)?,
        FileFormat::Dds => dds::read(bytes, opts)?,
    };
    // (integer samples decode to finite values: nothing to check)
    if loaded.source.float {
        apply_nonfinite(&mut loaded.texture, opts.nonfinite)?;
    }
    Ok(loaded)
}

/// Read any supported file; the format comes from the content where it has a
/// magic number, else from the extension (TGA).
///
/// # Errors
/// Any error of [`Reader::read`] or of opening the file, about `path`
/// ([`Error::At`]); an unknown extension on a file without a magic number.
pub fn read(path: impl AsRef<Path>, opts: &ReadOptions) -> Result<Loaded> {
    let path = path.as_ref();
    // a PNG is decoded straight from the file, its compressed bytes never held whole
    super::note_read(path);
    let mut file = std::io::BufReader::new(std::fs::File::open(path).at(path)?);
    let head = std::io::BufRead::fill_buf(&mut file).at(path)?;
    if FileFormat::sniff(head) == Some(FileFormat::Png) {
        common::check_ihdr(head, opts).at(path)?;
        return match common::decode_png(file, opts, false).at(path)? {
            common::Png::Image(loaded) => Ok(loaded),
            common::Png::Codes(_) => unreachable!("codes only when asked"),
        };
    }
    drop(file);
    let bytes = std::fs::read(path).at(path)?;
    let mut reader = Reader::new(Cursor::new(&bytes[..]));
    if !bytes.is_empty() && FileFormat::sniff(&bytes).is_none() {
        reader = reader.with_format(FileFormat::from_path(path)?);
    }
    reader.with_guessed_format().and_then(|r| r.read(opts)).at(path)
}

/// The start of [`read_keeping_srgb8`] for a decoder that runs beside the
/// work on its rows: an 8-bit PNG read as sRGB (not interlaced) as its
/// header, its rows to come through [`Srgb8Rows::decode_into`](super::Srgb8Rows::decode_into); None for any
/// other file (read it with [`read_keeping_srgb8`] or [`read`](fn@read)).
///
/// # Errors
/// As [`read`](fn@read), for the header.
pub fn open_keeping_srgb8(path: impl AsRef<Path>, opts: &ReadOptions) -> Result<Option<common::Srgb8Rows>> {
    let path = path.as_ref();
    super::note_read(path);
    let mut file = std::io::BufReader::new(std::fs::File::open(path).at(path)?);
    let head = std::io::BufRead::fill_buf(&mut file).at(path)?;
    if FileFormat::sniff(head) != Some(FileFormat::Png) {
        return Ok(None);
    }
    common::Srgb8Rows::open(file, opts).at(path)
}

/// [`read`](fn@read), except that an 8-bit PNG read as sRGB (its colour
/// chunks, or `opts.assume`) stays its codes, decoded straight from the file
/// without holding its compressed bytes: the input of the 8-bit paths
/// ([`build_mip_levels_srgb8`](crate::mip::build_mip_levels_srgb8)). The
/// size limit then counts one byte a sample.
///
/// # Errors
/// As [`read`](fn@read).
pub fn read_keeping_srgb8(path: impl AsRef<Path>, opts: &ReadOptions) -> Result<Decoded> {
    let path = path.as_ref();
    super::note_read(path);
    let mut file = std::io::BufReader::new(std::fs::File::open(path).at(path)?);
    let head = std::io::BufRead::fill_buf(&mut file).at(path)?;
    if FileFormat::sniff(head) != Some(FileFormat::Png) {
        return read(path, opts).map(Decoded::Texture);
    }
    match common::decode_png(file, opts, true).at(path)? {
        common::Png::Codes(codes) => Ok(Decoded::Srgb8(codes)),
        common::Png::Image(mut loaded) => {
            if loaded.source.float {
                apply_nonfinite(&mut loaded.texture, opts.nonfinite).at(path)?;
            }
            Ok(Decoded::Texture(loaded))
        }
    }
}

/// Decode a file's bytes already in memory (an image embedded in a glTF,
/// say); the format comes from the magic number, so TGA bytes need
/// [`Reader::with_format`]. Errors name no file: the caller adds it.
///
/// # Errors
/// As [`Reader::read`].
pub fn read_bytes(bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    Reader::new(Cursor::new(bytes)).with_guessed_format()?.read(opts)
}

/// Check or repair NaN / Inf according to the policy.
fn apply_nonfinite(texture: &mut Texture, policy: NonFinite) -> Result<()> {
    match policy {
        NonFinite::Allow => Ok(()),
        NonFinite::Refuse => {
            let mut total = 0;
            let mut first = None;
            for (i, img) in texture.images().enumerate() {
                let (n, pos) = img.nonfinite();
                total += n;
                if first.is_none() {
                    first = pos.map(|p| (i, p));
                }
            }
            match first {
                None => Ok(()),
                Some((i, (x, y, c))) => {
                    let which = if texture.images().count() > 1 { format!(" of image {i}") } else { String::new() };
                    Err(Error::InvalidInput(Reason::with_hint(
                        format!(
                            "{total} non-finite value(s) (NaN or Inf), first at texel ({x}, {y}) channel {c}{which}"
                        ),
                        Hint { parameter: "nonfinite", values: "clamp|zero", does: "repair them" },
                    )))
                }
            }
        }
        NonFinite::Zero => {
            for v in texture.images_mut().flat_map(|img| img.data_mut().iter_mut()) {
                if !v.is_finite() {
                    *v = 0.0;
                }
            }
            Ok(())
        }
        NonFinite::Clamp => {
            // the channel's own finite range over every image, so that a filter
            // run afterwards sees no value beyond what the file holds (f32::MAX
            // would ring to -65504 in half, or overflow to Inf)
            let channels = texture.base().channels();
            let mut range = vec![None::<(f32, f32)>; channels];
            for img in texture.images() {
                for (r, ir) in range.iter_mut().zip(img.channel_ranges()) {
                    if let Some((lo, hi)) = ir {
                        *r = Some(r.map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi))));
                    }
                }
            }
            for img in texture.images_mut() {
                let c = img.channels();
                for (i, v) in img.data_mut().iter_mut().enumerate() {
                    if !v.is_finite() {
                        let (lo, hi) = range.get(i % c).copied().flatten().unwrap_or((0.0, 0.0));
                        *v = if v.is_nan() {
                            0.0
                        } else if *v > 0.0 {
                            hi
                        } else {
                            lo
                        };
                    }
                }
            }
            Ok(())
        }
    }
}
