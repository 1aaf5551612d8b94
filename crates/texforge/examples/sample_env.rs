//! One job: look a cube map (or a lat-long panorama) up by direction, one
//! lookup per texel of a lat-long image, with the direction's derivatives
//! across and down the output: what a renderer's reflection lookups do.
//!
//! `cargo run --release -p texforge --example sample_env -- /tmp/sky.ktx2 /tmp/sky-view.exr 512`

use texforge::env::{Projection, latlong_dir};
use texforge::prelude::*;
use texforge::sample::{SampledTexture, Sampler};

fn main() -> texforge::Result<()> {
    let mut args = std::env::args().skip(1);
    let (input, output) = (args.next().expect("input cube map or lat-long"), args.next().expect("output image"));
    let width: u32 = args.next().map_or(512, |w| w.parse().expect("width"));
    let height = width / 2;
    let loaded = io::read(&input, &ReadOptions::default())?;
    let texture = SampledTexture::new(&loaded.texture)?;
    let texture = if loaded.texture.is_cube() { texture } else { texture.into_panorama(Projection::LatLong)? };
    let mut lookup = texture.lookup(&Sampler::aniso(8.0))?;
    let dir = |x: f32, y: f32| latlong_dir(x / width as f32, y / height as f32).to_array();
    let mut px = Vec::with_capacity((width * height * 4) as usize);
    for y in 0..height {
        for x in 0..width {
            let (cx, cy) = (x as f32 + 0.5, y as f32 + 0.5);
            let d = dir(cx, cy);
            // central differences of the direction over one output texel
            let diff = |a: [f32; 3], b: [f32; 3]| [(a[0] - b[0]) / 2.0, (a[1] - b[1]) / 2.0, (a[2] - b[2]) / 2.0];
            let ddx = diff(dir(cx + 1.0, cy), dir(cx - 1.0, cy));
            let ddy = diff(dir(cx, cy + 1.0), dir(cx, cy - 1.0));
            px.extend_from_slice(&lookup.sample_dir(d, ddx, ddy));
        }
    }
    let image = Image::from_vec(width, height, 4, px);
    let format = FileFormat::from_path(output.as_ref())?;
    let encoding = Encoding::default_for(format, &image, &loaded.source).expect("an image format");
    io::write(&output, &Texture::single(image), encoding)?;
    println!(
        "wrote {output} ({width}x{height}, {} lookups, {} refused)",
        lookup.stats().samples,
        lookup.stats().nonfinite
    );
    Ok(())
}
