//! Regenerates the small committed fixtures in fixtures/ (deterministic, so a
//! rerun gives the same bytes): `cargo run --example make_fixtures`.

use std::path::Path;

use texforge::image::{ColorSpace, Image, Texture};
use texforge::io::{self, Encoding};

fn main() -> texforge::Result<()> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures");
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
    io::write(dir.join("card-rgba8.png"), &Texture::single(card), Encoding::Png { bits: 8 })?;

    // 128x128 16-bit height field: a smooth bump and a ridge, linear data.
    let mut height = Image::from_fn(128, 128, 1, |x, y, _| {
        let (u, v) = ((x as f32 + 0.5) / 128.0, (y as f32 + 0.5) / 128.0);
        let bump = (-((u - 0.35).powi(2) + (v - 0.4).powi(2)) / 0.02).exp();
        let ridge = 0.5 * (-((u + v - 1.2).powi(2)) / 0.005).exp();
        (0.6 * bump + ridge).min(1.0)
    });
    height.color_space = ColorSpace::Linear;
    height.semantic = texforge::image::Semantic::Height;
    io::write(dir.join("height-16.png"), &Texture::single(height), Encoding::Png { bits: 16 })?;

    // 128x64 HDR lat-long sky (the convention of docs/conventions.md: row 0 straight up, the
    // centre looks along +Z): a blue gradient over a dim ground, and a sun of
    // radiance 2000 about 3 degrees wide, 40 degrees up towards +X.
    let sun = {
        let (phi, theta) = (std::f32::consts::FRAC_PI_2, 40f32.to_radians());
        [theta.cos() * phi.sin(), theta.sin(), theta.cos() * phi.cos()]
    };
    let sky = Image::from_fn(128, 64, 3, |x, y, c| {
        let phi = std::f32::consts::TAU * ((x as f32 + 0.5) / 128.0 - 0.5);
        let theta = std::f32::consts::PI * (0.5 - (y as f32 + 0.5) / 64.0);
        let d = [theta.cos() * phi.sin(), theta.sin(), theta.cos() * phi.cos()];
        let cos_sun = d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2];
        if cos_sun > 3f32.to_radians().cos() {
            return 2000.0;
        }
        let up = d[1].max(0.0);
        let sky = [0.35, 0.55, 1.0][c] * (0.4 + 0.6 * up);
        if d[1] >= 0.0 { sky } else { [0.08, 0.07, 0.06][c] }
    });
    io::write(dir.join("sky-latlong.exr"), &Texture::single(sky), Encoding::Exr { half: true })?;
    println!("wrote fixtures/card-rgba8.png, fixtures/height-16.png, fixtures/sky-latlong.exr");
    Ok(())
}
