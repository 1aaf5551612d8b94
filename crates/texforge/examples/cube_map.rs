//! One job: a lat-long HDR panorama to a KTX2 cube map (faces in the Vulkan
//! order), converted by exact area integration, with seamless mips.
//!
//! `cargo run -p texforge --example cube_map -- fixtures/sky-latlong.exr /tmp/sky.ktx2`

use texforge::env::{EnvMap, Layout, Sampling};
use texforge::prelude::*;

fn main() -> texforge::Result<()> {
    let mut args = std::env::args().skip(1);
    let (input, output) = (args.next().expect("input panorama"), args.next().expect("output .ktx2"));
    let loaded = io::read(&input, &ReadOptions::default())?;
    let panorama =
        EnvMap::from_texture(&loaded.texture, Some(Layout::Panorama(texforge::env::Projection::LatLong)), false)?;
    // a cube face of a quarter of the panorama's width keeps its resolution at the horizon
    let size = (loaded.texture.base().width() / 4).max(1);
    let cube = panorama.convert(Layout::Cube, size, Sampling::default());
    let texture = texforge::env::to_texture(cube.mips()?, Layout::Cube);
    io::write(&output, &texture, Encoding::default_for(FileFormat::Ktx2, texture.base(), &loaded.source).unwrap())?;
    println!("wrote {output}");
    Ok(())
}
