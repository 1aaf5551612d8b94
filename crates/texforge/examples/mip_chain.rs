//! One job: a gamma-correct Kaiser mip chain of a PNG, written as KTX2.
//!
//! `cargo run -p texforge --example mip_chain -- fixtures/card-rgba8.png /tmp/card.ktx2`

use texforge::prelude::*;

fn main() -> texforge::Result<()> {
    let mut args = std::env::args().skip(1);
    let (input, output) = (args.next().expect("input image"), args.next().expect("output .ktx2"));
    let loaded = io::read(&input, &ReadOptions::default())?;
    let image = loaded.texture.base();
    // Kaiser for colour and normal maps, box for heights and data; alpha premultiplied in linear light
    let chain = mip::build_mip_chain(image, &MipOptions::for_image(image))?;
    let encoding = Encoding::default_for(FileFormat::Ktx2, image, &loaded.source).expect("KTX2 holds any image");
    io::write(&output, &Texture::mip(chain), encoding)?;
    println!("wrote {output}");
    Ok(())
}
