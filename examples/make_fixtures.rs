//! Regenerates the small committed fixtures in fixtures/ (deterministic, so a
//! rerun gives the same bytes): `cargo run --example make_fixtures`.

use std::path::Path;

use texforge::image::{ColorSpace, Image, Texture};
use texforge::io::{self, Encoding};

fn main() -> texforge::Result<()> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    // 64x64 sRGB colour test card: 8x8 checker of two colours over a hue
    // gradient, alpha ramping left to right (straight alpha).
    let mut card = Image::from_fn(64, 64, 4, |x, y, c| {
        let checker = ((x / 8) + (y / 8)) % 2 == 0;
        let t = x as f32 / 63.0;
        let s = y as f32 / 63.0;
        match c {
            0 => {
                if checker {
                    0.9 * t
                } else {
                    0.05
                }
            }
            1 => {
                if checker {
                    0.6 * s
                } else {
                    0.2 + 0.3 * t
                }
            }
            2 => {
                if checker {
                    0.1
                } else {
                    0.8 * (1.0 - s)
                }
            }
            _ => (x as f32 + 0.5) / 64.0,
        }
    });
    card.color_space = ColorSpace::Srgb;
    io::write(&dir.join("card-rgba8.png"), &Texture::single(card), Encoding::Png { bits: 8 })?;

    // 128x128 16-bit height field: a smooth bump and a ridge, linear data.
    let mut height = Image::from_fn(128, 128, 1, |x, y, _| {
        let (u, v) = ((x as f32 + 0.5) / 128.0, (y as f32 + 0.5) / 128.0);
        let bump = (-((u - 0.35).powi(2) + (v - 0.4).powi(2)) / 0.02).exp();
        let ridge = 0.5 * (-((u + v - 1.2).powi(2)) / 0.005).exp();
        (0.6 * bump + ridge).min(1.0)
    });
    height.color_space = ColorSpace::Linear;
    height.semantic = texforge::image::Semantic::Height;
    io::write(&dir.join("height-16.png"), &Texture::single(height), Encoding::Png { bits: 16 })?;
    println!("wrote fixtures/card-rgba8.png, fixtures/height-16.png");
    Ok(())
}
