//! OpenEXR (placeholder: being written).

use std::path::Path;

use super::{Loaded, ReadOptions};
use crate::error::{Error, Result};
use crate::image::Texture;

/// Decode an OpenEXR file held in `bytes` (`path` names it in errors).
pub fn read(path: &Path, _bytes: &[u8], _opts: &ReadOptions) -> Result<Loaded> {
    Err(Error::unsupported(path, "OpenEXR reading is not implemented yet"))
}

/// Encode `texture` as OpenEXR into the file `tmp` (`path` names the target in errors).
pub fn write(path: &Path, _tmp: &Path, _texture: &Texture, _half: bool) -> Result<()> {
    Err(Error::unsupported(path, "OpenEXR writing is not implemented yet"))
}
