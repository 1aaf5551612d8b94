//! `cargo bench --bench mip [-- --quick]`: the 8-bit sRGB mip chain of
//! texforge against fast_image_resize 6 (with its sRGB mapper: u8 -> linear
//! u16, resize, -> u8) and the image crate's `resize` (on linear f32 RGBA,
//! decoded and encoded with texforge's exact tables) doing the same chain
//! (each level from the previous one, alpha premultiplied), in one run, on
//! one thread, with a memcpy of the chain's bytes as the yardstick. Each
//! library's result is compared with texforge's in codes (max difference).

use std::time::Instant;

use fast_image_resize as fir;
use texforge::filter::{KAISER_DEFAULT, Kernel};
use texforge::image::{full_chain_len, srgb};
use texforge::mip::{MipOptions, build_mip_levels_srgb8};

fn best<R>(reps: usize, mut f: impl FnMut() -> R) -> (f64, R) {
    let mut t_best = f64::INFINITY;
    let mut out = None;
    for _ in 0..reps {
        let t = Instant::now();
        let r = f();
        t_best = t_best.min(t.elapsed().as_secs_f64());
        out = Some(r);
    }
    (t_best, out.unwrap())
}

fn fir_chain(codes: &[u8], n: u32, filter: fir::FilterType) -> Vec<Vec<u8>> {
    let mapper = fir::create_srgb_mapper();
    let src = fir::images::Image::from_vec_u8(n, n, codes.to_vec(), fir::PixelType::U8x4).unwrap();
    let mut prev = fir::images::Image::new(n, n, fir::PixelType::U16x4);
    mapper.forward_map(&src, &mut prev).unwrap();
    let mut resizer = fir::Resizer::new();
    let opts = fir::ResizeOptions::new().resize_alg(fir::ResizeAlg::Convolution(filter));
    let mut out = vec![];
    for l in 1..full_chain_len(n, n) {
        let m = (n >> l).max(1);
        let mut dst = fir::images::Image::new(m, m, fir::PixelType::U16x4);
        resizer.resize(&prev, &mut dst, &opts).unwrap();
        let mut codes = fir::images::Image::new(m, m, fir::PixelType::U8x4);
        mapper.backward_map(&dst, &mut codes).unwrap();
        out.push(codes.buffer().to_vec());
        prev = dst;
    }
    out
}

fn image_chain(codes: &[u8], n: u32, filter: image::imageops::FilterType) -> Vec<Vec<u8>> {
    let t = srgb::decode_u8_table();
    // linear, premultiplied f32 RGBA
    let data: Vec<f32> = codes
        .chunks_exact(4)
        .flat_map(|p| {
            let a = p[3] as f32 / 255.0;
            [t[p[0] as usize] * a, t[p[1] as usize] * a, t[p[2] as usize] * a, a]
        })
        .collect();
    let mut prev = image::Rgba32FImage::from_raw(n, n, data).unwrap();
    let mut out = vec![];
    for l in 1..full_chain_len(n, n) {
        let m = (n >> l).max(1);
        let next = image::imageops::resize(&prev, m, m, filter);
        let enc = srgb::encode_u8_table();
        out.push(
            next.as_raw()
                .chunks_exact(4)
                .flat_map(|p| {
                    let a = p[3];
                    let c = |v: f32| enc.encode(if a > 0.0 { v / a } else { 0.0 });
                    [c(p[0]), c(p[1]), c(p[2]), srgb::unorm_u8(a)]
                })
                .collect(),
        );
        prev = next;
    }
    out
}

/// (max colour difference where both alphas are >= 128, max alpha difference), in codes, over levels 1..
/// (the colour of nearly transparent texels is colour / tiny alpha: noise that no one sees).
fn max_diff(a: &[Vec<u8>], b: &[Vec<u8>]) -> String {
    let (mut colour, mut alpha) = (0u8, 0u8);
    for (x, y) in a.iter().zip(b) {
        for (p, q) in x.chunks_exact(4).zip(y.chunks_exact(4)) {
            alpha = alpha.max(p[3].abs_diff(q[3]));
            if p[3] >= 128 && q[3] >= 128 {
                colour = colour.max((0..3).map(|k| p[k].abs_diff(q[k])).max().unwrap_or(0));
            }
        }
    }
    format!("{colour} / {alpha}")
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let n: u32 = if quick { 512 } else { 4096 };
    let reps = if quick { 1 } else { 3 };
    let codes = texforge_bench::mip::test_rgba8(n);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let bytes = (0..full_chain_len(n, n)).map(|l| ((n >> l).max(1) as usize).pow(2) * 4).sum::<usize>();
    let (src, mut dst) = (vec![3u8; bytes], vec![0u8; bytes]);
    let (memcpy, _) = best(reps.max(3), || {
        dst.copy_from_slice(std::hint::black_box(&src));
        std::hint::black_box(&dst);
    });
    println!("mip chain of a {n}x{n} RGBA8 sRGB image, one thread, best of {reps}");
    println!("memcpy of the chain's {:.1} MiB: {:.3} ms", bytes as f64 / (1 << 20) as f64, memcpy * 1e3);
    println!("| library | filter | ms | x memcpy | max diff vs texforge, codes (colour where alpha >= 128 / alpha) |");
    println!("|---|---|---|---|---|");
    let row = |lib: &str, filter: &str, s: f64, diff: String| {
        println!("| {lib} | {filter} | {:.1} | {:.1} | {diff} |", s * 1e3, s / memcpy);
    };
    let cases: [(&str, Kernel, Option<fir::FilterType>, Option<image::imageops::FilterType>); 5] = [
        ("box", Kernel::Box, Some(fir::FilterType::Box), None),
        ("tent", Kernel::Tent, Some(fir::FilterType::Bilinear), Some(image::imageops::FilterType::Triangle)),
        ("kaiser", KAISER_DEFAULT, None, None),
        ("lanczos3", Kernel::Lanczos3, Some(fir::FilterType::Lanczos3), Some(image::imageops::FilterType::Lanczos3)),
        ("mitchell", Kernel::Mitchell, Some(fir::FilterType::Mitchell), None),
    ];
    pool.install(|| {
        for (name, kernel, fir_filter, image_filter) in cases {
            let o = MipOptions { kernel, ..Default::default() };
            let (s, ours) = best(reps, || build_mip_levels_srgb8(&codes, n, n, 4, &o).unwrap());
            row("texforge", name, s, "-".into());
            if let Some(f) = fir_filter {
                let (s, theirs) = best(reps, || fir_chain(&codes, n, f));
                row("fast_image_resize 6 (sRGB mapper, u16)", name, s, max_diff(&ours, &theirs));
            }
            if let Some(f) = image_filter {
                let (s, theirs) = best(reps, || image_chain(&codes, n, f));
                row("image 0.25 resize (linear f32)", name, s, max_diff(&ours, &theirs));
            }
        }
    });
}
