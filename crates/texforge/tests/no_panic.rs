//! Damaged files never panic the readers: every truncation and a sweep of
//! byte corruptions of small valid files either decode or fail with an error.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use texforge::image::{Image, Texture};
use texforge::io::{self, Encoding, ReadOptions};

/// Read `bytes` saved as `name`; panics (failing the test) only if the reader did.
/// Each call writes a new file: rewriting one file in place makes ext4 flush
/// it on every close, which is 75x slower.
fn read_must_not_panic(dir: &Path, name: &str, bytes: &[u8], what: &str) {
    static COUNTER: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let p = dir.join(format!("{n}-{name}"));
    std::fs::write(&p, bytes).unwrap();
    let r = catch_unwind(AssertUnwindSafe(|| io::read(&p, &ReadOptions::default())));
    match r {
        Ok(Ok(_)) => {}
        Ok(Err(e)) => assert!(e.to_string().contains(name), "error must name the file: {e}"),
        Err(_) => panic!("reader panicked on {name} ({what})"),
    }
}

/// Every truncation, and every byte XOR-ed with a few patterns.
fn mutate_all(dir: &Path, name: &str, good: &[u8]) {
    for len in 0..good.len() {
        read_must_not_panic(dir, name, &good[..len], &format!("truncated to {len}"));
    }
    for i in 0..good.len() {
        for pattern in [0xFFu8, 0x01, 0x80] {
            let mut b = good.to_vec();
            b[i] ^= pattern;
            read_must_not_panic(dir, name, &b, &format!("byte {i} ^ {pattern:#x}"));
        }
    }
}

fn small_image() -> Texture {
    Texture::single(Image::from_fn(5, 3, 4, |x, y, c| ((x * 7 + y * 3 + c as u32) % 11) as f32 / 10.0))
}

#[test]
fn png_reader_survives_damage() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("good.png");
    io::write(&p, &small_image(), Encoding::Png { bits: 8 }).unwrap();
    mutate_all(dir.path(), "bad.png", &std::fs::read(&p).unwrap());
}

#[test]
fn tga_and_hdr_readers_survive_damage() {
    let dir = tempfile::tempdir().unwrap();
    let tga = dir.path().join("good.tga");
    image::RgbaImage::from_fn(5, 3, |x, y| image::Rgba([x as u8, y as u8, 9, 200])).save(&tga).unwrap();
    mutate_all(dir.path(), "bad.tga", &std::fs::read(&tga).unwrap());
    let hdr = dir.path().join("good.hdr");
    image::Rgb32FImage::from_fn(5, 3, |x, y| image::Rgb([x as f32, y as f32 * 0.5, 3.0])).save(&hdr).unwrap();
    mutate_all(dir.path(), "bad.hdr", &std::fs::read(&hdr).unwrap());
}
