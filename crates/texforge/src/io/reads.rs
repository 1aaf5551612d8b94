//! The files a process read, for build tools: `texforge --depfile` lists
//! them so that make, ninja and Bazel rebuild an output when any file behind
//! it changes (a scene's meshes, their buffers and textures, a sky map).
//!
//! Off until [`record_reads`] turns it on; every place in the crate that
//! opens an input file notes it here. One list per process: a build tool
//! runs one job a process, which is what a depfile describes.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

static READS: Mutex<Option<Vec<PathBuf>>> = Mutex::new(None);

/// Start recording the input files this process opens (from now on).
pub fn record_reads() {
    *READS.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = Some(Vec::new());
}

/// The input files opened since [`record_reads`], each once, in the order
/// first read; empty when recording is off.
#[must_use]
pub fn recorded_reads() -> Vec<PathBuf> {
    let reads = READS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let mut seen = std::collections::HashSet::new();
    reads.iter().flatten().filter(|p| seen.insert(p.as_path())).cloned().collect()
}

/// Note that `path` is read (where recording is on).
pub(crate) fn note_read(path: &Path) {
    if let Some(list) = READS.lock().unwrap_or_else(std::sync::PoisonError::into_inner).as_mut() {
        list.push(path.to_path_buf());
    }
}
