//! The library's error, sorted by cause (after image-rs): what went wrong is
//! the variant, its details are typed, and the underlying error is kept as
//! `source()`. Work on memory never needs a path; functions that open files
//! wrap what fails in [`Error::At`], and the command line adds its own paths
//! the same way ([`ResultExt::at`]).

use std::fmt;
use std::path::{Path, PathBuf};

/// Boxed underlying error, kept as `source()`.
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// What went wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The operating system refused a read or write.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The bytes are not a valid image, mesh or scene of their format (corrupt, truncated, empty).
    #[error("cannot decode: {0}")]
    Decode(#[source] Reason),
    /// The image cannot be written in the requested encoding.
    #[error("cannot encode: {0}")]
    Encode(#[source] Reason),
    /// A format, layout or combination that texforge does not handle.
    #[error("unsupported: {0}")]
    Unsupported(#[source] Reason),
    /// A size limit was exceeded (guards against decompression bombs and
    /// outputs too large to hold).
    #[error("over the limit: {reason}")]
    Limits { limit: Limit, reason: String },
    /// A parameter out of its range, found before any work starts.
    #[error("{0}")]
    Parameter(ParameterError),
    /// Well-formed input that this job cannot take (NaN, wrong layout, no alpha for coverage).
    #[error("{0}")]
    InvalidInput(#[source] Reason),
    /// Any of the above, about one file.
    #[error("{}: {source}", path.display())]
    At {
        path: PathBuf,
        #[source]
        source: Box<Error>,
    },
}

/// A message, with the lower-level error that caused it when there is one.
#[derive(Debug)]
pub struct Reason {
    message: String,
    source: Option<BoxError>,
    hint: Option<Hint>,
}

/// A parameter that would get past the error (the command line names it by
/// its flag): `values` for it, and what they do ("repair them").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Hint {
    pub parameter: &'static str,
    /// The values to give, "clamp|zero"; empty for a switch.
    pub values: &'static str,
    pub does: &'static str,
}

impl Reason {
    pub fn new(message: impl fmt::Display) -> Self {
        Reason { message: message.to_string(), source: None, hint: None }
    }
    /// A message with the parameter that would get past it.
    pub fn with_hint(message: impl fmt::Display, hint: Hint) -> Self {
        Reason { message: message.to_string(), source: None, hint: Some(hint) }
    }
    /// A message about `source`, which stays reachable through `Error::source()`.
    pub fn with_source(message: impl fmt::Display, source: impl Into<BoxError>) -> Self {
        Reason { message: message.to_string(), source: Some(source.into()), hint: None }
    }
    #[must_use]
    pub fn message(&self) -> &str {
        &self.message
    }
    #[must_use]
    pub fn hint(&self) -> Option<Hint> {
        self.hint
    }
    /// The message and its hint, with the hint's parameter shown by `shown` (a flag name, say).
    pub fn message_as(&self, shown: &dyn Fn(&str) -> String) -> String {
        match self.hint {
            None => self.message.clone(),
            Some(h) if h.values.is_empty() => format!("{} (use {} to {})", self.message, shown(h.parameter), h.does),
            Some(h) => format!("{} (use {} {} to {})", self.message, shown(h.parameter), h.values, h.does),
        }
    }
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message_as(&|n| n.to_string()))
    }
}

impl std::error::Error for Reason {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source.as_deref().map(|e| e as &(dyn std::error::Error + 'static))
    }
}

/// A parameter of an options type that breaks its rule: which one (the
/// field's name, e.g. `max_levels`) and the rule. The command line maps the
/// names to its flags.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ParameterError {
    pub name: &'static str,
    pub rule: Rule,
}

/// The rule a parameter breaks.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Rule {
    /// Its value is out of range: `expected` is the range ("at least 1", "in (0, 1)").
    Range { expected: String, value: String },
    /// It is set, and needs this other parameter set too.
    Needs(&'static str),
    /// It and this other parameter cannot both be set.
    Excludes(&'static str),
}

impl fmt::Display for ParameterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message_as(&|n| n.to_string()))
    }
}

impl ParameterError {
    /// The message with each parameter name shown by `shown` (a flag name, say).
    pub fn message_as(&self, shown: &dyn Fn(&str) -> String) -> String {
        match &self.rule {
            Rule::Excludes(other) => format!("{} and {} are exclusive", shown(self.name), shown(other)),
            Rule::Needs(other) => format!("{} needs {}", shown(self.name), shown(other)),
            Rule::Range { expected, value } => format!("{} must be {expected}, got {value}", shown(self.name)),
        }
    }
}

/// The size limit (of [`crate::io::Limits`]) that an input exceeded, with its value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Limit {
    /// Largest width or height, in texels.
    MaxSide(u32),
    /// Largest width x height of one image, in texels.
    MaxPixels(u64),
    /// Largest decoded f32 size of the whole file, in bytes.
    MaxBytes(u64),
}

impl Limit {
    /// The field of [`crate::io::Limits`] that sets this limit.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Limit::MaxSide(_) => "max_side",
            Limit::MaxPixels(_) => "max_pixels",
            Limit::MaxBytes(_) => "max_bytes",
        }
    }
    /// The limit's value (texels or bytes).
    #[must_use]
    pub fn value(self) -> u64 {
        match self {
            Limit::MaxSide(v) => u64::from(v),
            Limit::MaxPixels(v) | Limit::MaxBytes(v) => v,
        }
    }
}

/// The library's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn decode(reason: impl fmt::Display) -> Self {
        Error::Decode(Reason::new(reason))
    }
    pub fn encode(reason: impl fmt::Display) -> Self {
        Error::Encode(Reason::new(reason))
    }
    pub fn invalid(reason: impl fmt::Display) -> Self {
        Error::InvalidInput(Reason::new(reason))
    }
    pub fn unsupported(reason: impl fmt::Display) -> Self {
        Error::Unsupported(Reason::new(reason))
    }
    pub fn limits(limit: Limit, reason: impl fmt::Display) -> Self {
        Error::Limits { limit, reason: reason.to_string() }
    }
    /// Parameter `name` must be `expected` (a range, "at least 1") but is `value`.
    pub fn parameter(name: &'static str, expected: impl fmt::Display, value: impl fmt::Display) -> Self {
        let rule = Rule::Range { expected: expected.to_string(), value: value.to_string() };
        Error::Parameter(ParameterError { name, rule })
    }
    /// Parameter `name` is set but needs parameter `other` too.
    #[must_use]
    pub fn parameter_needs(name: &'static str, other: &'static str) -> Self {
        Error::Parameter(ParameterError { name, rule: Rule::Needs(other) })
    }
    /// Parameters `name` and `other` cannot both be set.
    #[must_use]
    pub fn parameter_excludes(name: &'static str, other: &'static str) -> Self {
        Error::Parameter(ParameterError { name, rule: Rule::Excludes(other) })
    }

    /// This error, about the file at `path` (kept as is if it already names a file).
    #[must_use]
    pub fn at(self, path: impl AsRef<Path>) -> Self {
        match self {
            e @ Error::At { .. } => e,
            e => Error::At { path: path.as_ref().to_path_buf(), source: Box::new(e) },
        }
    }

    /// The file this error is about, if it names one.
    #[must_use]
    pub fn path(&self) -> Option<&Path> {
        match self {
            Error::At { path, .. } => Some(path),
            _ => None,
        }
    }

    /// The error itself, without the file it is about (owned).
    #[must_use]
    pub fn into_cause(self) -> Error {
        match self {
            Error::At { source, .. } => source.into_cause(),
            e => e,
        }
    }

    /// The same error with its message rewritten by `f` (an I/O error becomes
    /// invalid input whose message is the I/O error's, kept as its source).
    pub(crate) fn map_message(self, f: impl FnOnce(&str) -> String) -> Error {
        fn re(r: Reason, f: impl FnOnce(&str) -> String) -> Reason {
            Reason { message: f(&r.message), ..r }
        }
        match self {
            Error::Io(e) => Error::InvalidInput(Reason::with_source(f(&e.to_string()), e)),
            Error::Decode(r) => Error::Decode(re(r, f)),
            Error::Encode(r) => Error::Encode(re(r, f)),
            Error::Unsupported(r) => Error::Unsupported(re(r, f)),
            Error::InvalidInput(r) => Error::InvalidInput(re(r, f)),
            Error::Limits { limit, reason } => Error::Limits { limit, reason: f(&reason) },
            Error::Parameter(p) => Error::invalid(f(&p.to_string())),
            Error::At { path, source } => Error::At { path, source: Box::new(source.map_message(f)) },
        }
    }

    /// The error itself, without the file it is about.
    #[must_use]
    pub fn cause(&self) -> &Error {
        match self {
            Error::At { source, .. } => source.cause(),
            e => e,
        }
    }
}

/// `.at(path)` on results: the error, about that file.
pub trait ResultExt<T> {
    /// The error, if any, about the file at `path`.
    ///
    /// # Errors
    /// The error of `self`, wrapped in [`Error::At`].
    fn at(self, path: impl AsRef<Path>) -> Result<T>;
}

impl<T, E: Into<Error>> ResultExt<T> for std::result::Result<T, E> {
    fn at(self, path: impl AsRef<Path>) -> Result<T> {
        self.map_err(|e| e.into().at(path))
    }
}
