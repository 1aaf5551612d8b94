//! Rows of an image that arrive over time: a decoder on one thread writes
//! them in order while other threads already read the rows it has finished,
//! so that work on the first rows overlaps the decoding of the last.
//!
//! The standard library has no buffer that is written in one part while
//! read in another, hence this one: the rows live in one allocation behind a
//! raw pointer; a reader only ever makes slices of rows below the published
//! count, and the one writer only ever writes the row at that count.

use std::ptr::NonNull;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex};

/// `rows` rows of `row_len` bytes, zeros until written, published in order.
pub struct ArrivingRows {
    ptr: NonNull<u8>,
    row_len: usize,
    rows: usize,
    /// rows published so far (all of them once the writer is gone)
    done: Mutex<usize>,
    arrived: Condvar,
    writer_taken: AtomicBool,
}

// SAFETY: the bytes are shared between threads only as described in the
// module docs: published rows are read-only, the unpublished row is written
// by the single `RowWriter`, and `done` (behind the mutex) orders the two.
unsafe impl Send for ArrivingRows {}
// SAFETY: as above.
unsafe impl Sync for ArrivingRows {}

impl ArrivingRows {
    /// Room for `rows` rows of `row_len` bytes (zeroed).
    #[must_use]
    pub fn new(rows: usize, row_len: usize) -> ArrivingRows {
        let buf: Box<[u8]> = vec![0u8; rows * row_len].into_boxed_slice();
        let ptr = NonNull::new(Box::into_raw(buf).cast::<u8>()).expect("a box is never null");
        ArrivingRows {
            ptr,
            row_len,
            rows,
            done: Mutex::new(0),
            arrived: Condvar::new(),
            writer_taken: AtomicBool::new(false),
        }
    }

    /// Map the rows' memory in ahead of the writer, on the calling thread
    /// (another than the writer's), so that the writer takes no page faults
    /// (Linux 5.14+, `MADV_POPULATE_WRITE`, which never touches the bytes;
    /// elsewhere nothing).
    pub fn prefault(&self) {
        populate(self.ptr.as_ptr() as usize, self.rows * self.row_len);
    }

    /// The one writer of these rows. Panics when asked twice.
    pub fn writer(&self) -> RowWriter<'_> {
        assert!(!self.writer_taken.swap(true, Ordering::AcqRel), "one writer per ArrivingRows");
        RowWriter { rows: self, next: 0 }
    }

    /// Rows 0..`end` (at most all of them), once they have arrived: blocks
    /// until the writer has published them (or is gone).
    pub fn wait(&self, end: usize) -> &[u8] {
        let end = end.min(self.rows);
        let mut done = self.done.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        while *done < end {
            done = self.arrived.wait(done).unwrap_or_else(std::sync::PoisonError::into_inner);
        }
        drop(done);
        // SAFETY: rows below `done` are never written again (the writer only writes
        // the row at its count, which is `done`), and they lie in the allocation.
        unsafe { std::slice::from_raw_parts(self.ptr.as_ptr(), end * self.row_len) }
    }

    /// The rows, all of them, as one vector (the writer is gone: it borrows `self`).
    #[must_use]
    pub fn into_vec(self) -> Vec<u8> {
        let len = self.rows * self.row_len;
        let ptr = self.ptr;
        std::mem::forget(self);
        // SAFETY: `ptr` and `len` are the box made in `new`, not freed (`self` is forgotten).
        unsafe { Box::from_raw(std::ptr::slice_from_raw_parts_mut(ptr.as_ptr(), len)) }.into_vec()
    }

    fn publish(&self, count: usize) {
        *self.done.lock().unwrap_or_else(std::sync::PoisonError::into_inner) = count;
        self.arrived.notify_all();
    }
}

impl Drop for ArrivingRows {
    fn drop(&mut self) {
        let len = self.rows * self.row_len;
        // SAFETY: the box made in `new`, freed once.
        drop(unsafe { Box::from_raw(std::ptr::slice_from_raw_parts_mut(self.ptr.as_ptr(), len)) });
    }
}

/// Maps in the pages of the `len` bytes at `addr` (an allocation that
/// outlives the call), so that the page faults of a fresh allocation (about
/// 4 us a page on a VM) fall on the calling thread, not on the one that
/// fills it. Linux 5.14+ (`MADV_POPULATE_WRITE` maps pages without reading
/// or writing their bytes, so it never races with a writer); elsewhere, or
/// on an older kernel, it does nothing and says so (false).
pub(crate) fn populate(addr: usize, len: usize) -> bool {
    #[cfg(target_os = "linux")]
    {
        // in steps, so that a writer starting at the front meets mapped pages early
        const STEP: usize = 1 << 21;
        // (madvise takes a page-aligned start: a first partial page is left to the writer)
        let mut at = addr.next_multiple_of(4096);
        let end = addr + len;
        while at < end {
            let n = STEP.min(end - at);
            // SAFETY: [at, at + n) lies in the caller's allocation; the advice maps pages in
            // without reading or writing their bytes.
            if unsafe { libc::madvise(at as *mut libc::c_void, n, libc::MADV_POPULATE_WRITE) } != 0 {
                return false;
            }
            at += n;
        }
        true
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (addr, len);
        false
    }
}

/// Rows the writer publishes at a time.
const PUBLISH_ROWS: usize = 16;

/// The writer of an [`ArrivingRows`]: rows in order. When it is dropped
/// (done, failed or unwinding) every row counts as arrived, so no reader
/// waits for ever; rows it never wrote stay zero.
pub struct RowWriter<'a> {
    rows: &'a ArrivingRows,
    next: usize,
}

impl RowWriter<'_> {
    /// Fill the next row with `fill`, then publish it; false (and `fill` not
    /// called) when every row has been written.
    ///
    /// # Errors
    /// `fill`'s error: the row is then not published.
    pub fn push<E>(&mut self, fill: impl FnOnce(&mut [u8]) -> Result<(), E>) -> Result<bool, E> {
        let y = self.next;
        if y >= self.rows.rows {
            return Ok(false);
        }
        let len = self.rows.row_len;
        // SAFETY: row y is not published (`done` is y), so no reader holds a slice of it,
        // and this is the only writer (`writer` hands out one); it lies in the allocation.
        let row = unsafe { std::slice::from_raw_parts_mut(self.rows.ptr.as_ptr().add(y * len), len) };
        fill(row)?;
        self.next = y + 1;
        // published in batches: a reader woken for every row would cost a context switch a row
        if self.next.is_multiple_of(PUBLISH_ROWS) || self.next == self.rows.rows {
            self.rows.publish(self.next);
        }
        Ok(true)
    }
}

impl Drop for RowWriter<'_> {
    fn drop(&mut self) {
        self.rows.publish(self.rows.rows);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// This thread's minor page faults so far.
    #[cfg(target_os = "linux")]
    fn minor_faults() -> i64 {
        // SAFETY: getrusage fills the struct it is given.
        let mut u: libc::rusage = unsafe { std::mem::zeroed() };
        assert_eq!(unsafe { libc::getrusage(libc::RUSAGE_THREAD, &raw mut u) }, 0);
        u.ru_minflt
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn populated_pages_keep_their_bytes_and_spare_the_writer_its_faults() {
        let len = 32 << 20;
        let pages = (len / 4096) as i64;
        // a fresh allocation: its writer takes a fault a page
        let mut plain = vec![0u8; len];
        let before = minor_faults();
        plain.iter_mut().step_by(4096).for_each(|b| *b = 1);
        let plain_faults = minor_faults() - before;
        // populated on another thread while this one writes the first pages
        let mut v = vec![0u8; len];
        v[..3 * 4096].fill(7);
        let addr = v.as_ptr() as usize;
        let mapped = std::thread::scope(|s| {
            let t = s.spawn(move || populate(addr, len));
            v[3 * 4096..4 * 4096].fill(9);
            t.join().expect("populate")
        });
        if !mapped {
            eprintln!("skipped: this kernel has no MADV_POPULATE_WRITE (Linux 5.14+)");
            return;
        }
        let before = minor_faults();
        v.iter_mut().skip(4 * 4096).step_by(4096).for_each(|b| *b = 1);
        let faults = minor_faults() - before;
        // Where the baseline takes no fault a page (transparent huge pages, a sandboxed kernel
        // that does not count them), fault counts say nothing of populating: only the bytes are checked.
        if plain_faults > pages / 2 {
            assert!(faults < pages / 20, "{faults} faults after populating {pages} pages");
        } else {
            eprintln!("fault counts not checked: a fresh allocation took {plain_faults} faults for {pages} pages here");
        }
        // the bytes written before and meanwhile are still there, the rest zero but for the writes
        assert!(v[..3 * 4096].iter().all(|&b| b == 7) && v[3 * 4096..4 * 4096].iter().all(|&b| b == 9));
        assert!(v[4 * 4096..].iter().enumerate().all(|(i, &b)| b == u8::from(i % 4096 == 0)));
    }

    #[test]
    fn readers_see_rows_as_they_arrive_and_all_once_the_writer_is_gone() {
        let rows = ArrivingRows::new(64, 3);
        std::thread::scope(|s| {
            let reader = s.spawn(|| {
                // every row a reader sees is the one written (no zeros from before the write)
                for end in [1, 7, 33, 64] {
                    let seen = rows.wait(end);
                    for (y, row) in seen.chunks_exact(3).enumerate() {
                        assert_eq!(row, [y as u8, 1, 2], "row {y}");
                    }
                }
            });
            let mut w = rows.writer();
            for y in 0..64u8 {
                assert!(
                    w.push::<()>(|row| {
                        row.copy_from_slice(&[y, 1, 2]);
                        Ok(())
                    })
                    .unwrap()
                );
                std::thread::yield_now();
            }
            assert!(!w.push::<()>(|_| Ok(())).unwrap(), "no 65th row");
            reader.join().unwrap();
        });
        assert_eq!(rows.into_vec()[63 * 3..], [63, 1, 2]);
    }

    #[test]
    fn a_failed_writer_releases_the_readers() {
        let rows = ArrivingRows::new(10, 2);
        std::thread::scope(|s| {
            let reader = s.spawn(|| rows.wait(10).len());
            let mut w = rows.writer();
            w.push::<()>(|row| {
                row.fill(9);
                Ok(())
            })
            .unwrap();
            assert_eq!(w.push(|_| Err("truncated")), Err("truncated"));
            drop(w);
            assert_eq!(reader.join().unwrap(), 20);
        });
        let all = rows.into_vec();
        assert_eq!((&all[..2], &all[2..]), (&[9u8, 9][..], &[0u8; 18][..]), "unwritten rows stay zero");
    }
}
