//! One job: a floor that recedes to the horizon, textured with an image
//! repeated every metre, rendered with every filter of `texforge::sample`
//! into one PNG per filter (the images to look at when choosing one).
//!
//! `cargo run --release -p texforge --example sample_plane -- fixtures/card-rgba8.png /tmp/plane`

use texforge::prelude::*;
use texforge::sample::{Address, Query, SampledTexture, Sampler};

/// Screen size, and the horizon's row.
const W: u32 = 640;
const H: u32 = 360;
const HORIZON: f64 = 40.0;
/// Camera height over the floor and texture repeats per unit of floor.
const EYE: f64 = 1.0;
const REPEAT: f64 = 1.0;

/// The floor point seen through pixel centre (x, y) and its exact uv derivatives.
/// A camera at height EYE looking along +z with a focal length of W/2 pixels sees the
/// floor at depth z = EYE f / ys (ys the pixel's distance below the horizon) and
/// across at xs z / f, so u = xs EYE / ys, v = EYE f / ys (times REPEAT).
fn query(x: u32, y: u32) -> Option<Query> {
    let f = f64::from(W) / 2.0;
    let xs = f64::from(x) + 0.5 - f64::from(W) / 2.0;
    let ys = f64::from(y) + 0.5 - HORIZON;
    if ys <= 0.0 {
        return None;
    }
    let (u, v) = (REPEAT * xs * EYE / ys, REPEAT * EYE * f / ys);
    let du_dx = REPEAT * EYE / ys;
    let du_dy = -REPEAT * xs * EYE / (ys * ys);
    let dv_dy = -REPEAT * EYE * f / (ys * ys);
    Some(Query { uv: [u, v], duv_dx: [du_dx as f32, 0.0], duv_dy: [du_dy as f32, dv_dy as f32] })
}

fn main() -> texforge::Result<()> {
    let mut args = std::env::args().skip(1);
    let (input, dir) = (args.next().expect("input image"), args.next().expect("output folder"));
    std::fs::create_dir_all(&dir).map_err(|e| Error::from(e).at(&dir))?;
    let loaded = io::read(&input, &ReadOptions::default())?;
    let image = loaded.texture.base();
    let opts = MipOptions { address_u: Address::Wrap, address_v: Address::Wrap, ..MipOptions::for_image(image) };
    let mips = SampledTexture::with_mips(image, &opts)?;
    let rips = SampledTexture::with_rips(image, &opts)?;
    let filters = [
        ("nearest", Sampler::nearest(), &mips),
        ("bilinear", Sampler::bilinear(), &mips),
        ("trilinear", Sampler::trilinear(), &mips),
        ("rip", Sampler::rip(), &rips),
        ("aniso4", Sampler::aniso(4.0), &mips),
        ("aniso16", Sampler::aniso(16.0), &mips),
        ("ewa", Sampler::ewa(16.0), &mips),
    ];
    let sky = [0.45f32, 0.6, 0.85];
    for (name, sampler, texture) in filters {
        let mut lookup = texture.lookup(&sampler.with_address(Address::Wrap))?;
        let out = Image::from_vec(W, H, 3, {
            let mut px = Vec::with_capacity((W * H * 3) as usize);
            for y in 0..H {
                // a row at a time: sample_many takes the batch (SIMD) path
                let row: Vec<Option<Query>> = (0..W).map(|x| query(x, y)).collect();
                let queries: Vec<Query> = row.iter().flatten().copied().collect();
                let mut rgba = vec![[0f32; 4]; queries.len()];
                lookup.sample_many(&queries, &mut rgba);
                let mut hits = rgba.iter();
                for q in &row {
                    match (q, q.and_then(|_| hits.next())) {
                        (Some(_), Some(c)) => px.extend_from_slice(&c[..3]),
                        _ => px.extend_from_slice(&sky),
                    }
                }
            }
            px
        });
        let mut out = out;
        out.color_space = ColorSpace::Srgb;
        let path = format!("{dir}/plane-{name}.png");
        io::write(&path, &Texture::single(out), Encoding::Png { bits: 8 })?;
        println!("wrote {path} ({name})");
    }
    Ok(())
}
