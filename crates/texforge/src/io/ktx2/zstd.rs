//! Zstandard supercompression (KTX_SS_ZSTD): a KTX2 file the writer laid out
//! uncompressed, with every level compressed on its own and the levels
//! packed after the key/value data (a supercompressed file's levels need no
//! alignment: KTX 2.0 §3.9.7), as `ktx deflate --zstd` does; and the
//! reader's inflation of one level.

use crate::error::{Error, Result};

/// The most a Zstandard level may ask for (zstd's own maximum).
pub(crate) const MAX_LEVEL: i32 = 22;

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

/// `file` (an uncompressed KTX2 file as texforge writes it) with its levels
/// compressed by Zstandard at `level` (1-22).
pub(crate) fn supercompress(file: &[u8], level: i32) -> Result<Vec<u8>> {
    let level_count = u32_at(file, 40).max(1) as usize;
    let index_end = 80 + 24 * level_count;
    let (dfd_offset, dfd_len) = (u32_at(file, 48) as usize, u32_at(file, 52) as usize);
    let (kvd_offset, kvd_len) = (u32_at(file, 56) as usize, u32_at(file, 60) as usize);
    let sections_end = if kvd_len > 0 { kvd_offset + kvd_len } else { dfd_offset + dfd_len }.max(index_end);
    let mut out = file[..sections_end].to_vec();
    out[44..48].copy_from_slice(&2u32.to_le_bytes());
    // smallest level first in the file, as the uncompressed layout has them
    for l in (0..level_count).rev() {
        let at = 80 + 24 * l;
        let (offset, len) = (u64_at(file, at) as usize, u64_at(file, at + 8) as usize);
        let data = file.get(offset..offset + len).ok_or_else(|| Error::encode("KTX2 level outside the file"))?;
        let packed = zstd::bulk::compress(data, level).map_err(|e| Error::encode(format!("Zstandard: {e}")))?;
        let start = out.len() as u64;
        out[at..at + 8].copy_from_slice(&start.to_le_bytes());
        out[at + 8..at + 16].copy_from_slice(&(packed.len() as u64).to_le_bytes());
        out[at + 16..at + 24].copy_from_slice(&(len as u64).to_le_bytes());
        out.extend_from_slice(&packed);
    }
    Ok(out)
}

/// One Zstandard-compressed level inflated to the `expected` bytes its
/// header and the format say it holds (no more is ever allocated).
pub(crate) fn inflate(data: &[u8], expected: usize) -> std::result::Result<Vec<u8>, String> {
    let bytes = zstd::bulk::decompress(data, expected).map_err(|e| format!("Zstandard: {e}"))?;
    if bytes.len() != expected {
        return Err(format!("inflates to {} bytes, the level needs {expected}", bytes.len()));
    }
    Ok(bytes)
}

static LEVEL: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(0);

/// Supercompress every KTX2 file this process writes from now on with
/// Zstandard at `level` (1-22; None: uncompressed, the default).
pub fn set_zstd(level: Option<i32>) {
    LEVEL.store(level.map_or(0, |l| l.clamp(1, MAX_LEVEL)), std::sync::atomic::Ordering::Relaxed);
}

/// The level [`set_zstd`] chose.
#[must_use]
pub fn zstd() -> Option<i32> {
    let l = LEVEL.load(std::sync::atomic::Ordering::Relaxed);
    (l > 0).then_some(l)
}
