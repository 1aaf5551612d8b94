//! Damaged KTX2 files never panic the reader (`io::read`, from a file): every
//! truncation and every byte XOR-ed with a few patterns, for a cube-map array
//! with mips and for a packed float format, either decode or fail with an
//! error that names the file.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use texforge::image::{Image, Levels, Texture, level_size};
use texforge::io::{self, Encoding, PixelFormat, ReadOptions};

fn mutate_all(dir: &Path, good: &[u8]) {
    let mut n = 0;
    let mut check = |bytes: &[u8], what: &str| {
        // a new file each time: rewriting one file in place makes ext4 flush it on close (slow)
        n += 1;
        let name = format!("bad-{n}.ktx2");
        let p = dir.join(&name);
        std::fs::write(&p, bytes).unwrap();
        match catch_unwind(AssertUnwindSafe(|| io::read(&p, &ReadOptions::default()))) {
            Ok(Ok(_)) => {}
            Ok(Err(e)) => assert!(e.to_string().contains(&name), "error must name the file: {e}"),
            Err(_) => panic!("KTX2 reader panicked ({what})"),
        }
        std::fs::remove_file(&p).unwrap();
    };
    for len in 0..good.len() {
        check(&good[..len], &format!("truncated to {len}"));
    }
    for i in 0..good.len() {
        for pattern in [0xFFu8, 0x01, 0x80, 0x10] {
            let mut b = good.to_vec();
            b[i] ^= pattern;
            check(&b, &format!("byte {i} ^ {pattern:#x}"));
        }
    }
}

#[test]
fn ktx2_reader_survives_damage() {
    let dir = tempfile::tempdir().unwrap();
    let levels = (0..2)
        .map(|l| {
            let n = level_size(2, l);
            (0..12).map(|i| Image::from_fn(n, n, 4, |x, y, c| ((x + y + c as u32 + i) % 5) as f32 / 4.0)).collect()
        })
        .collect();
    let cube_array = Texture { faces: 6, layers: 2, is_array: true, levels: Levels::Mip(levels) };
    for (t, f) in [
        (cube_array, PixelFormat::R8G8B8A8_SRGB),
        (
            Texture::single(Image::from_fn(3, 2, 3, |x, y, c| (x * 3 + y + c as u32) as f32)),
            PixelFormat::E5B9G9R9_UFLOAT_PACK32,
        ),
    ] {
        let good = dir.path().join("good.ktx2");
        io::write(&good, &t, Encoding::Ktx2(f)).unwrap();
        let bytes = std::fs::read(&good).unwrap();
        assert!(io::read(&good, &ReadOptions::default()).is_ok(), "the undamaged file reads");
        mutate_all(dir.path(), &bytes);
    }
}

/// The Basis Universal readers too: an ETC1S file (BasisLZ global data,
/// image descriptors, Huffman-coded slices) and a UASTC one, damaged the
/// same ways.
#[test]
fn basis_universal_readers_survive_damage() {
    let dir = tempfile::tempdir().unwrap();
    let base = Image::from_fn(12, 8, 4, |x, y, c| ((x * 7 + y * 3 + c as u32) % 11) as f32 / 10.0);
    let chain = texforge::mip::build_mip_chain(&base, &texforge::mip::MipOptions::for_image(&base)).unwrap();
    for f in [PixelFormat::ETC1S_SRGB, PixelFormat::UASTC_4x4_UNORM] {
        let good = dir.path().join("good.ktx2");
        io::write(&good, &Texture::mip(chain.clone()), Encoding::Ktx2(f)).unwrap();
        let bytes = std::fs::read(&good).unwrap();
        assert!(io::read(&good, &ReadOptions::default()).is_ok(), "the undamaged {f:?} file reads");
        mutate_all(dir.path(), &bytes);
    }
}
