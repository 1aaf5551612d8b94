//! One job: bake the light map of a TOML scene (meshes, lights, sky) and
//! write each baked mesh's map as OpenEXR.
//!
//! `cargo run --release -p texforge --example bake_lightmap -- fixtures/lightmap/scene.toml /tmp`

use std::path::Path;

use texforge::lightmap::{self, BakeOptions, Scene};
use texforge::prelude::*;

fn main() -> texforge::Result<()> {
    let mut args = std::env::args().skip(1);
    let (scene, out_dir) = (args.next().expect("scene .toml"), args.next().expect("output folder"));
    let scene = Scene::load(Path::new(&scene))?;
    // the callback gets the rows finished (for a progress bar); this example has none
    let maps = lightmap::bake(&scene, &BakeOptions::default(), &|_rows| {})?;
    for map in maps {
        let path = Path::new(&out_dir).join(format!("{}-light.exr", map.name));
        io::write(&path, &Texture::single(map.light), Encoding::Exr { half: false })?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
