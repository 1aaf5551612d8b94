//! Mip and rip chains through the library: the hard cases of issue 3, each
//! against a value computed independently (closed forms, exact sums, an f64
//! reference written here).

use texforge::filter::{Address, KAISER_DEFAULT, Kernel, Polyphase};
use texforge::image::{AlphaMode, ColorSpace, Image, Levels, Semantic, level_size, srgb};
use texforge::mip::{self, MipError, MipOptions, Source, Toksvig};

const KERNELS: [Kernel; 5] = [Kernel::Box, Kernel::Tent, KAISER_DEFAULT, Kernel::Lanczos3, Kernel::Mitchell];

fn opts(kernel: Kernel, from: Source, address: Address) -> MipOptions {
    MipOptions { kernel, from, address_u: address, address_v: address, ..Default::default() }
}

/// A smooth-ish pseudo-random image (hash of the texel), values in [0, 1).
fn noise(w: u32, h: u32, c: u8) -> Image {
    Image::from_fn(w, h, c, |x, y, ch| {
        let mut v = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
        v ^= (ch as u64 + 1).wrapping_mul(0x1656_67B1_9E37_79F9);
        v = (v ^ (v >> 29)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        ((v >> 40) as f32) / (1u64 << 24) as f32
    })
}

/// f64 reference of one separable level straight from `img` (plain values,
/// no alpha handling), with its own loops over the f64 weight table.
fn reference_level(img: &Image, kernel: &Kernel, dw: u32, dh: u32, address: Address) -> Vec<f64> {
    let (w, h, c) = (img.width() as usize, img.height() as usize, img.channels());
    let axis = |n: usize, d: usize| -> Vec<Vec<(usize, f64)>> {
        if n == d {
            return (0..n).map(|i| vec![(i, 1.0)]).collect();
        }
        Polyphase::weights_f64(kernel, n, d)
            .into_iter()
            .map(|(start, w)| {
                w.iter()
                    .enumerate()
                    .filter_map(|(k, &wk)| address.map(start + k as i64, n).map(|i| (i, wk)))
                    .collect()
            })
            .collect()
    };
    let (ax, ay) = (axis(w, dw as usize), axis(h, dh as usize));
    let mut out = vec![0f64; dw as usize * dh as usize * c];
    for (y, ty) in ay.iter().enumerate() {
        for (x, tx) in ax.iter().enumerate() {
            for ch in 0..c {
                let mut acc = 0.0;
                for &(sy, wy) in ty {
                    for &(sx, wx) in tx {
                        acc += wy * wx * img.data()[(sy * w + sx) * c + ch] as f64;
                    }
                }
                out[(y * dw as usize + x) * c + ch] = acc;
            }
        }
    }
    out
}

#[test]
fn srgb_checkerboard_averages_in_linear_light() {
    // a 50% checkerboard of codes 0 and 255: linear mean 0.5 encodes to 188, not 128
    let mut img = Image::from_fn(8, 8, 3, |x, y, _| ((x + y) % 2) as f32);
    img.color_space = ColorSpace::Srgb;
    for kernel in [Kernel::Box, Kernel::Tent] {
        let chain = mip::build_mip_chain(&img, &opts(kernel, Source::Previous, Address::Wrap)).unwrap();
        assert_eq!(chain.len(), 4);
        for level in &chain[1..] {
            for &v in level.data() {
                assert_eq!(srgb::encode_u8(v), 188, "{kernel}");
            }
        }
    }
}
