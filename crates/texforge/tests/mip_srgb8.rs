//! The 8-bit sRGB fast path gives the same bytes as the f32 path: decode
//! (as io does), `build_mip_chain`, and the real PNG writer, read back.

use texforge::filter::{Address, KAISER_DEFAULT, Kernel};
use texforge::image::{ColorSpace, Image, Texture, srgb};
use texforge::io::{self, Encoding, ReadOptions};
use texforge::mip::{self, CpuExtensions, MipOptions, Source};

fn codes(w: u32, h: u32, channels: usize, seed: u64) -> Vec<u8> {
    (0..w as u64 * h as u64 * channels as u64)
        .map(|i| {
            let mut v = (i + seed).wrapping_mul(0x9E37_79B9_7F4A_7C15);
            v = (v ^ (v >> 31)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            let c = (v >> 56) as u8;
            // alpha with fully transparent and fully opaque runs as well as soft values
            if (channels == 4 || channels == 2) && i as usize % channels == channels - 1 {
                match (i / 64) % 3 {
                    0 => 0,
                    1 => 255,
                    _ => c,
                }
            } else {
                c
            }
        })
        .collect()
}

/// The f32 path, ending in the real PNG writer, as codes per level.
fn via_f32_and_png(
    codes: &[u8],
    w: u32,
    h: u32,
    channels: usize,
    o: &MipOptions,
    dir: &std::path::Path,
) -> Vec<Vec<u8>> {
    let t = srgb::decode_u8_table();
    let data = codes
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            if (channels == 2 || channels == 4) && i % channels == channels - 1 {
                c as f32 / 255.0
            } else {
                t[c as usize]
            }
        })
        .collect();
    let mut img = Image::from_vec(w, h, channels as u8, data);
    img.color_space = ColorSpace::Srgb;
    let chain = mip::build_mip_chain(&img, o).unwrap();
    chain
        .iter()
        .enumerate()
        .map(|(l, level)| {
            let path = dir.join(format!("l{l}.png"));
            io::write(&path, &Texture::single(level.clone()), Encoding::Png { bits: 8 }).unwrap();
            let back = io::read(&path, &ReadOptions::default()).unwrap();
            let b = back.texture.base();
            // re-encode the read-back linear values with the exact tables: the codes in the file
            b.data()
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    if (channels == 2 || channels == 4) && i % channels == channels - 1 {
                        (v * 255.0).round() as u8
                    } else {
                        srgb::encode_u8(v)
                    }
                })
                .collect()
        })
        .collect()
}

// Even sizes take the 2x2 box path for level 1 (codes to level 1 in one pass), every channel count.
#[test]
fn fast_path_bytes_equal_the_f32_path() {
    let dir = tempfile::tempdir().unwrap();
    for (w, h, c) in [
        (64, 64, 4),
        (67, 45, 4),
        (1, 9, 4),
        (33, 2, 3),
        (20, 31, 2),
        (5, 7, 1),
        (300, 3, 4),
        (24, 16, 2),
        (18, 10, 3),
        (16, 12, 1),
    ] {
        let src = codes(w, h, c, w as u64 * 31 + h as u64);
        for kernel in [Kernel::Box, Kernel::Tent, KAISER_DEFAULT, Kernel::Lanczos3, Kernel::Mitchell] {
            for from in [Source::Previous, Source::Base] {
                for address in [Address::Mirror, Address::Wrap, Address::Clamp, Address::BORDER] {
                    let o = MipOptions { kernel, from, address_u: address, address_v: address, ..Default::default() };
                    let slow = via_f32_and_png(&src, w, h, c, &o, dir.path());
                    assert_eq!(slow[0], src, "level 0 is the input");
                    // the fast path on every extension this CPU has (the f32 path on the detected one)
                    for cpu in CpuExtensions::supported() {
                        let fast = mip::build_mip_levels_srgb8(&src, w, h, c, &MipOptions { cpu, ..o }).unwrap();
                        assert_eq!(fast.len() + 1, slow.len());
                        for (l, (a, b)) in fast.iter().zip(&slow[1..]).enumerate() {
                            let at = format!("{w}x{h}x{c} {kernel} {from:?} {address:?} {}", cpu.name());
                            assert!(a == b, "{at}: level {} differs", l + 1);
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn fast_path_is_identical_on_one_two_and_three_threads() {
    // tall enough that 2 and 3 threads stream in bands, down to levels 2 (2 bands),
    // 1 (3 bands) and 3 (1 thread: 256 rows per band at the deepest streamed level);
    // the odd width takes the general level-1 pass, the even one the 2x2 box pass
    for (w, h) in [(61, 2100), (64, 2100)] {
        thread_counts_agree(w, h);
    }
}

fn thread_counts_agree(w: u32, h: u32) {
    let src = codes(w, h, 4, 5);
    let dir = tempfile::tempdir().unwrap();
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    for kernel in [Kernel::Box, KAISER_DEFAULT] {
        for address in [Address::Mirror, Address::Wrap] {
            let o = MipOptions { kernel, address_u: address, address_v: address, ..Default::default() };
            let a = pool(1).install(|| mip::build_mip_levels_srgb8(&src, w, h, 4, &o).unwrap());
            let b = pool(2).install(|| mip::build_mip_levels_srgb8(&src, w, h, 4, &o).unwrap());
            let c = pool(3).install(|| mip::build_mip_levels_srgb8(&src, w, h, 4, &o).unwrap());
            assert!(a == b && b == c, "{kernel} {address:?}");
            assert!(a[..] == via_f32_and_png(&src, w, h, 4, &o, dir.path())[1..], "{kernel} {address:?}: f32 path");
        }
    }
}

#[test]
fn arriving_rows_give_the_chain_of_the_whole_codes() {
    use texforge::image::ArrivingRows;
    // bands on 1-3 threads, each waiting for rows a slow writer hands over a few at a time
    let (w, h) = (61u32, 2100u32);
    let src = codes(w, h, 4, 9);
    let row = w as usize * 4;
    let pool = |n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
    for (threads, kernel, address) in
        [(1, Kernel::Box, Address::Mirror), (2, KAISER_DEFAULT, Address::Mirror), (3, KAISER_DEFAULT, Address::Wrap)]
    {
        let o = MipOptions { kernel, address_u: address, address_v: address, ..Default::default() };
        let want = mip::build_mip_levels_srgb8(&src, w, h, 4, &o).unwrap();
        let rows = ArrivingRows::new(h as usize, row);
        let got = std::thread::scope(|s| {
            s.spawn(|| {
                let mut writer = rows.writer();
                for (y, codes) in src.chunks_exact(row).enumerate() {
                    writer
                        .push::<()>(|r| {
                            r.copy_from_slice(codes);
                            Ok(())
                        })
                        .unwrap();
                    if y % 97 == 0 {
                        std::thread::sleep(std::time::Duration::from_micros(200));
                    }
                }
            });
            pool(threads).install(|| mip::build_mip_levels_srgb8_arriving(&rows, w, h, 4, &o).unwrap())
        });
        assert!(got == want, "{threads} threads, {kernel} {address:?}");
        assert!(rows.into_vec() == src);
    }
}
