//! Atomic output: write a temporary file in the target's folder, then rename
//! it over the target, so an interrupted or failed run never leaves a partial
//! file (rename within one folder is atomic on POSIX and NTFS).
//!
//! A command that writes several files (mip levels, cube faces) opens an
//! [`OutputSet`]: while it is open every write goes to its temporary name
//! only, and [`OutputSet::commit`] renames the whole set at the end, so an
//! interrupted or failed run leaves no partial set either.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// Check the target's folder exists, so the error names the real problem.
///
/// # Errors
/// [`Error::InvalidInput`] about `path` when its folder does not exist or is not a folder.
pub fn check_parent(path: &Path) -> Result<()> {
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !parent.is_dir() {
        return Err(Error::invalid(format!("output folder '{}' does not exist", parent.display())).at(path));
    }
    Ok(())
}

/// A unique temporary path beside `path`: `.name.texforge-<pid>-<n>.tmp`.
pub fn temp_path(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.texforge-{}-{n}.tmp", std::process::id()))
}

thread_local! {
    /// The open set's written (temporary, target) pairs; None when no set is open.
    static STAGED: RefCell<Option<Vec<(PathBuf, PathBuf)>>> = const { RefCell::new(None) };
}

/// Run `write` on a temporary path beside `path`, then rename it into place;
/// on any error the temporary file is removed and the target is untouched.
/// While an [`OutputSet`] is open the rename waits for its commit.
pub fn write_with(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    check_parent(path)?;
    let tmp = temp_path(path);
    let staged = STAGED.with(|s| s.borrow().is_some());
    let result = write(&tmp).and_then(|()| {
        if staged {
            STAGED.with(|s| s.borrow_mut().as_mut().expect("open set").push((tmp.clone(), path.to_path_buf())));
            Ok(())
        } else {
            std::fs::rename(&tmp, path).map_err(|e| Error::Io(e).at(path))
        }
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Where the bytes written for `target` are now: its temporary name while an
/// [`OutputSet`] open on this thread holds it, else `target` itself (to read
/// back what was written before the set is committed).
#[must_use]
pub fn staged_path(target: &Path) -> PathBuf {
    STAGED
        .with(|s| {
            s.borrow().as_ref().and_then(|v| v.iter().rev().find(|(_, t)| t == target).map(|(tmp, _)| tmp.clone()))
        })
        .unwrap_or_else(|| target.to_path_buf())
}

/// Several output files written as one: until [`commit`](Self::commit) they
/// exist under temporary names only; dropped without a commit (an error on
/// the way), they are removed.
#[must_use = "an output set is written only by commit()"]
pub struct OutputSet {
    open: bool,
}

impl OutputSet {
    /// Open a set on this thread (sets do not nest). Only writes made on this
    /// thread are staged: write a set's files from the thread that opened it.
    pub fn begin() -> OutputSet {
        STAGED.with(|s| {
            let mut s = s.borrow_mut();
            assert!(s.is_none(), "output sets do not nest");
            *s = Some(vec![]);
        });
        OutputSet { open: true }
    }

    fn take(&mut self) -> Vec<(PathBuf, PathBuf)> {
        self.open = false;
        STAGED.with(|s| s.borrow_mut().take()).unwrap_or_default()
    }

    /// Rename every file of the set into place. Targets that already exist
    /// are moved aside first, so that if one rename fails the earlier ones
    /// are undone and the old files come back: the set appears whole or not
    /// at all.
    ///
    /// Returns the files put in place, in the order they were written.
    ///
    /// # Errors
    /// [`Error::Io`] about the file whose rename failed (the earlier renames are undone).
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let staged = self.take();
        let mut backups: Vec<Option<PathBuf>> = Vec::with_capacity(staged.len());
        let mut done = 0;
        let mut failure = None;
        for (tmp, target) in &staged {
            let backup = if std::fs::symlink_metadata(target).is_ok_and(|m| m.is_file()) {
                let b = temp_path(target);
                if let Err(e) = std::fs::rename(target, &b) {
                    failure = Some(Error::Io(e).at(target));
                    break;
                }
                Some(b)
            } else {
                None
            };
            backups.push(backup);
            if let Err(e) = std::fs::rename(tmp, target) {
                failure = Some(Error::Io(e).at(target));
                break;
            }
            done += 1;
        }
        let Some(err) = failure else {
            for b in backups.into_iter().flatten() {
                let _ = std::fs::remove_file(b);
            }
            return Ok(staged.into_iter().map(|(_, target)| target).collect());
        };
        // undo: the renamed targets go, their old files come back
        for (k, (tmp, target)) in staged.iter().enumerate() {
            if k < done {
                let _ = std::fs::remove_file(target);
            } else {
                let _ = std::fs::remove_file(tmp);
            }
            if let Some(Some(b)) = backups.get(k) {
                let _ = std::fs::rename(b, target);
            }
        }
        Err(err)
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if self.open {
            for (tmp, _) in self.take() {
                let _ = std::fs::remove_file(tmp);
            }
        }
    }
}

/// Write `bytes` to `path` atomically.
///
/// # Errors
/// [`Error::Io`] about `path` when the temporary file cannot be written or renamed.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_with(path, |tmp| std::fs::write(tmp, bytes).map_err(|e| Error::Io(e).at(path)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.bin");
        let r = write_with(&target, |tmp| {
            std::fs::write(tmp, b"partial").unwrap();
            Err(Error::encode("boom").at(&target))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        write_bytes(&target, b"whole").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"whole");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn set_appears_whole_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, c) = (dir.path().join("a.bin"), dir.path().join("b.bin"), dir.path().join("c"));
        std::fs::write(&a, b"old a").unwrap();
        // c is a folder: renaming a file over it fails after a and b were renamed
        std::fs::create_dir(&c).unwrap();
        let set = OutputSet::begin();
        write_bytes(&a, b"new a").unwrap();
        write_bytes(&b, b"new b").unwrap();
        // nothing is in place before the commit
        assert_eq!(std::fs::read(&a).unwrap(), b"old a");
        assert!(!b.exists());
        write_bytes(&c, b"new c").unwrap();
        assert!(set.commit().is_err());
        assert_eq!(std::fs::read(&a).unwrap(), b"old a");
        assert!(!b.exists());
        assert!(c.is_dir());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "temporaries left behind");

        let set = OutputSet::begin();
        write_bytes(&a, b"new a").unwrap();
        write_bytes(&b, b"new b").unwrap();
        set.commit().unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new a");
        assert_eq!(std::fs::read(&b).unwrap(), b"new b");

        // dropped without a commit: nothing stays
        let set = OutputSet::begin();
        write_bytes(&dir.path().join("d.bin"), b"d").unwrap();
        drop(set);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
    }

    #[test]
    fn missing_folder_is_named() {
        let err = write_bytes(Path::new("/no/such/dir/x.png"), b"").unwrap_err();
        assert!(err.to_string().contains("output folder '/no/such/dir' does not exist"), "{err}");
    }
}
