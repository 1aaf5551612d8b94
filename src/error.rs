//! One crate-wide error, sorted by cause. Every variant names the file (or the
//! option) it is about, so the binary can print a single clear line.

use std::fmt;
use std::path::{Path, PathBuf};

/// What went wrong, and with which file.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused a read or write.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file is not a valid image of its format (corrupt, truncated, empty).
    #[error("{}: cannot decode: {reason}", path.display())]
    Decode { path: PathBuf, reason: String },
    /// The image cannot be written in the requested format.
    #[error("{}: cannot encode: {reason}", path.display())]
    Encode { path: PathBuf, reason: String },
    /// The input is well-formed but unusable (zero size, NaN, wrong layout, bad option).
    #[error("{}: {reason}", path.display())]
    InvalidInput { path: PathBuf, reason: String },
    /// A format, layout or option combination that texforge does not handle.
    #[error("{}: unsupported: {reason}", path.display())]
    Unsupported { path: PathBuf, reason: String },
    /// A size limit was exceeded (guards against decompression bombs);
    /// `limit` says which one, with its value.
    #[error("{}: over the limit: {reason}", path.display())]
    Limits { path: PathBuf, limit: Limit, reason: String },
}

/// The size limit (of [`crate::io::Limits`]) that an input exceeded, with its value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// Largest width or height, in texels.
    MaxSide(u32),
    /// Largest width x height of one image, in texels.
    MaxPixels(u64),
    /// Largest decoded f32 size of the whole file, in bytes.
    MaxBytes(u64),
}

impl Limit {
    /// The command-line option that sets this limit.
    pub fn option(self) -> &'static str {
        match self {
            Limit::MaxSide(_) => "--max-side",
            Limit::MaxPixels(_) => "--max-pixels",
            Limit::MaxBytes(_) => "--max-bytes",
        }
    }
    /// The limit's value (texels or bytes).
    pub fn value(self) -> u64 {
        match self {
            Limit::MaxSide(v) => v as u64,
            Limit::MaxPixels(v) | Limit::MaxBytes(v) => v,
        }
    }
}

/// The crate-wide result.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io { path: path.as_ref().to_path_buf(), source }
    }
    pub fn decode(path: impl AsRef<Path>, reason: impl fmt::Display) -> Self {
        Error::Decode { path: path.as_ref().to_path_buf(), reason: reason.to_string() }
    }
    pub fn encode(path: impl AsRef<Path>, reason: impl fmt::Display) -> Self {
        Error::Encode { path: path.as_ref().to_path_buf(), reason: reason.to_string() }
    }
    pub fn invalid(path: impl AsRef<Path>, reason: impl fmt::Display) -> Self {
        Error::InvalidInput { path: path.as_ref().to_path_buf(), reason: reason.to_string() }
    }
    pub fn unsupported(path: impl AsRef<Path>, reason: impl fmt::Display) -> Self {
        Error::Unsupported { path: path.as_ref().to_path_buf(), reason: reason.to_string() }
    }
    pub fn limits(path: impl AsRef<Path>, limit: Limit, reason: impl fmt::Display) -> Self {
        Error::Limits { path: path.as_ref().to_path_buf(), limit, reason: reason.to_string() }
    }

    /// The file this error is about.
    pub fn path(&self) -> &Path {
        match self {
            Error::Io { path, .. }
            | Error::Decode { path, .. }
            | Error::Encode { path, .. }
            | Error::InvalidInput { path, .. }
            | Error::Unsupported { path, .. }
            | Error::Limits { path, .. } => path,
        }
    }
}
