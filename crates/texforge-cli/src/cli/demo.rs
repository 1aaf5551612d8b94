//! `texforge demo [--out DIR]`: inputs the binary makes itself (a tiling
//! stone height map and albedo with alpha, an HDR sky with a sun, a small
//! room scene), a manifest over them, `texforge build` of it, and a contact
//! sheet of the previews; then what each output is.

use std::path::{Path, PathBuf};

use clap::Args;

use super::build::{self, BuildArgs};
use super::{CliError, quiet};
use texforge::image::{AlphaMode, ColorSpace, Image, Texture};
use texforge::io::{self, Encoding};

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// The folder for the inputs (DIR/src), the outputs and the contact sheet.
    #[arg(long, value_name = "DIR", default_value = "texforge-demo")]
    pub out: PathBuf,
    /// Jobs run at once (default: one per core), as `texforge build --jobs`.
    #[arg(long, short = 'j', value_name = "N")]
    pub jobs: Option<usize>,
}

/// Texels of the stone textures.
const N: u32 = 256;
/// Stone cells in the tile.
const CELLS: usize = 18;

/// A small deterministic generator (the demo's data must be the same bytes everywhere).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Per texel of the tile: the distance to the nearest cell point, to the
/// second nearest (both wrapping), and the nearest cell's index.
fn cells() -> Vec<(f32, f32, usize)> {
    let mut rng = Lcg(7);
    let points: Vec<(f32, f32)> = (0..CELLS).map(|_| (rng.next(), rng.next())).collect();
    let mut out = Vec::with_capacity((N * N) as usize);
    for y in 0..N {
        for x in 0..N {
            let (u, v) = ((x as f32 + 0.5) / N as f32, (y as f32 + 0.5) / N as f32);
            let (mut d1, mut d2, mut near) = (f32::MAX, f32::MAX, 0);
            for (k, &(px, py)) in points.iter().enumerate() {
                let dx = (u - px).abs().min(1.0 - (u - px).abs());
                let dy = (v - py).abs().min(1.0 - (v - py).abs());
                let d = (dx * dx + dy * dy).sqrt();
                if d < d1 {
                    (d2, d1, near) = (d1, d, k);
                } else if d < d2 {
                    d2 = d;
                }
            }
            out.push((d1, d2, near));
        }
    }
    out
}

/// The stone height map (16-bit gray: cobbles rounded towards their mortar)
/// and albedo (8-bit sRGB RGBA: a colour per stone, alpha 0 in the cracks).
fn stones() -> (Image, Image) {
    let cells = cells();
    let mut rng = Lcg(11);
    let tint: Vec<[f32; 3]> = (0..CELLS)
        .map(|_| {
            let g = 0.25 + 0.3 * rng.next();
            [g * (1.0 + 0.3 * rng.next()), g, g * (0.8 + 0.2 * rng.next())]
        })
        .collect();
    let mut height = Image::new(N, N, 1);
    height.color_space = ColorSpace::Linear;
    height.alpha = AlphaMode::None;
    let mut albedo = Image::new(N, N, 4);
    albedo.color_space = ColorSpace::Srgb;
    albedo.alpha = AlphaMode::Straight;
    for (i, &(d1, d2, near)) in cells.iter().enumerate() {
        let edge = ((d2 - d1) * 14.0).min(1.0);
        let h = edge.sqrt();
        height.data_mut()[i] = h;
        let shade = 0.55 + 0.45 * h;
        let a = &mut albedo.data_mut()[i * 4..i * 4 + 4];
        for c in 0..3 {
            a[c] = tint[near][c] * shade;
        }
        a[3] = if d2 - d1 < 0.012 { 0.0 } else { 1.0 };
    }
    (height, albedo)
}

/// An HDR sky, lat-long 512x256 (linear RGB float): blue above, a warm
/// horizon, dark ground, and a sun 35 degrees up of radiance 5000.
fn sky() -> Image {
    let (w, h) = (512u32, 256u32);
    let mut img = Image::new(w, h, 3);
    img.color_space = ColorSpace::Linear;
    img.alpha = AlphaMode::None;
    let sun = {
        let (el, az) = (35f32.to_radians(), 0.6f32);
        [el.cos() * az.cos(), el.sin(), -el.cos() * az.sin()]
    };
    for y in 0..h {
        let theta = std::f32::consts::PI * (y as f32 + 0.5) / h as f32;
        for x in 0..w {
            let phi = std::f32::consts::TAU * (x as f32 + 0.5) / w as f32;
            let d = [theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin()];
            let up = d[1];
            let mut rgb = if up > 0.0 {
                let t = up.powf(0.4);
                [0.9 - 0.6 * t, 0.8 - 0.4 * t, 0.7 + 0.3 * t]
            } else {
                [0.15, 0.13, 0.12]
            };
            let cos = d[0] * sun[0] + d[1] * sun[1] + d[2] * sun[2];
            if cos > 0.9999 {
                rgb = [5000.0, 4600.0, 4000.0];
            }
            let at = ((y * w + x) * 3) as usize;
            img.data_mut()[at..at + 3].copy_from_slice(&rgb);
        }
    }
    img
}

const ROOM: &str = r#"# The demo's room: a stone-textured box and a ball on a floor, under the HDR sky and a point light.
[settings]
resolution = 128
samples = 64
bounces = 2
seed = 1

[camera]
position = [0, 2.2, 4.4]
target = [0, 0.4, 0]
fov_deg = 50

[[mesh]]
name = "floor"
shape = "floor"
albedo = [0.7, 0.66, 0.6]

[[mesh]]
name = "box"
shape = "cube"
transform = { translate = [0.7, 0.5, -0.2], rotate_deg = [0, 25, 0], scale = 0.5 }
albedo_texture = "stone_albedo.png"
bake = false

[[mesh]]
name = "ball"
shape = "sphere"
transform = { translate = [-0.8, 0.5, 0.5], scale = 0.5 }
albedo = 0.8
specular = 0.5
shininess = 80
bake = false

[[light]]
type = "point"
position = [1.0, 2.0, 1.2]
intensity = [8, 7, 6]

[sky]
environment = "sky.exr"
radiance = 0.3
"#;

const MANIFEST: &str = r#"# texforge demo: every kind of output texforge makes, from the inputs beside this file.
[[asset]]
name = "stone"
input = "stone_height.png"
[[asset.step]]
step = "normal"
output = "stone_normal.ktx2"
options = { mips = true, height-range = 0.04, size = 1, address = "wrap" }
[[asset.step]]
step = "preview"
input = "{out}/stone_normal.ktx2"
output = "preview_stone_normal.png"
options = { normal-map = true, width = 320, height = 240 }

[[asset]]
name = "albedo"
input = "stone_albedo.png"
[[asset.step]]
step = "mip"
output = "stone_albedo.ktx2"
options = { coverage = 0.5, address = "wrap" }
[[asset.step]]
step = "preview"
input = "{out}/stone_albedo.ktx2"
output = "preview_stone_albedo.png"
options = { compare = ["nearest", "trilinear", "aniso16"], width = 320, height = 240 }

[[asset]]
name = "sky"
input = "sky.exr"
[[asset.step]]
step = "env"
output = "sky_cube.ktx2"
options = { to = "cube", size = 128, mips = true }
[[asset.step]]
step = "env"
input = "{out}/sky_cube.ktx2"
output = "sky_latlong.exr"
options = { to = "latlong", size = 256 }
[[asset.step]]
step = "preview"
input = "{out}/sky_cube.ktx2"
output = "preview_sky.png"
options = { width = 320, height = 240 }
[[asset.step]]
step = "preview"
input = "{out}/sky_latlong.exr"
output = "preview_sky_latlong.png"
options = { env = "latlong", width = 320, height = 240 }

[[asset]]
name = "room"
input = "room.toml"
[[asset.step]]
step = "lightmap"
output = "room_floor_light.exr"
[[asset.step]]
step = "preview"
input = "{out}/room_floor_light.exr"
output = "preview_room_light.png"
options = { scene = "room.toml", width = 320, height = 240 }
[[asset.step]]
step = "preview"
output = "preview_room.png"
options = { width = 320, height = 240 }
"#;

/// What each output shows, for the closing lines.
const SHOWS: [(&str, &str); 12] = [
    ("stone_normal.ktx2", "the stone height map's normal map with its mips (RGBA8, tiling)"),
    ("preview_stone_normal.png", "that normal map on a lit ball"),
    ("stone_albedo.ktx2", "the stone albedo's Kaiser mip chain, alpha coverage kept at 0.5 (sRGB)"),
    ("preview_stone_albedo.png", "that chain on a floor to the horizon: nearest, trilinear, aniso 16"),
    ("sky_cube.ktx2", "the HDR sky as a cube map with seamless mips (RGBA16F)"),
    ("sky_latlong.exr", "the cube map back to lat-long, by exact area integration"),
    ("preview_sky.png", "the cube map on a mirror ball in front of itself"),
    ("preview_sky_latlong.png", "the lat-long map likewise: the same sky after the round trip"),
    ("room_floor_light.exr", "the room floor's baked light map: sky, sun, point light, two bounces"),
    ("preview_room_light.png", "the light map on the floor (albedo x baked light)"),
    ("preview_room.png", "the room rendered: textured box, glossy ball, shadows, the sky behind"),
    ("contact_sheet.png", "every preview above side by side"),
];

pub fn run(args: DemoArgs, threads: Option<usize>) -> Result<(), CliError> {
    let src = args.out.join("src");
    std::fs::create_dir_all(&src).map_err(|e| CliError::Job(texforge::Error::Io(e).at(&src)))?;
    let (height, albedo) = stones();
    let inputs = [
        ("stone_height.png", Texture::single(height), Encoding::Png { bits: 16 }),
        ("stone_albedo.png", Texture::single(albedo), Encoding::Png { bits: 8 }),
        ("sky.exr", Texture::single(sky()), Encoding::Exr { half: false }),
    ];
    for (name, texture, encoding) in &inputs {
        io::write(src.join(name), texture, *encoding)?;
    }
    io::write_file(&src.join("room.toml"), ROOM.as_bytes())?;
    let manifest = src.join("assets.toml");
    io::write_file(&manifest, MANIFEST.as_bytes())?;
    if !quiet() {
        outln!("wrote the demo's inputs and manifest in {}", src.display());
    }
    let report = args.out.join("report.json");
    let build = BuildArgs {
        manifest,
        jobs: args.jobs,
        out: Some(args.out.clone()),
        report: Some(report.clone()),
        force: false,
        dry_run: false,
        emit_ninja: None,
        keep_stale: false,
    };
    build::run(build, threads, None)?;
    let sheet = args.out.join("contact_sheet.png");
    write_sheet(&args.out, &sheet)?;
    if !quiet() {
        outln!("wrote {} (the build's report: every job's inputs, outputs, hashes and time)", report.display());
        outln!("wrote {} (the previews side by side)", sheet.display());
        outln!("\nwhat each output shows (in {}):", args.out.display());
        for (file, shows) in SHOWS {
            outln!("  {file:<26} {shows}");
        }
    }
    Ok(())
}

/// The previews in two rows under their names, as one PNG.
fn write_sheet(out: &Path, sheet: &Path) -> Result<(), CliError> {
    let names = SHOWS.iter().map(|(f, _)| *f).filter(|f| f.starts_with("preview_"));
    let mut panels = vec![];
    for name in names {
        let loaded = io::read(out.join(name), &io::ReadOptions::default())?;
        panels.push((
            name.trim_start_matches("preview_").trim_end_matches(".png").replace('_', " "),
            loaded.texture.base().clone(),
        ));
    }
    let rows: Vec<Image> = panels.chunks(3).map(texforge::preview::contact_sheet).collect();
    let width = rows.iter().map(Image::width).max().unwrap_or(1);
    let height: u32 = rows.iter().map(Image::height).sum();
    let mut image = Image::new(width, height, 3);
    image.alpha = AlphaMode::None;
    image.data_mut().fill(0.03);
    let mut y0 = 0;
    for row in &rows {
        for y in 0..row.height() {
            let at = ((y0 + y) * width * 3) as usize;
            image.data_mut()[at..at + row.width() as usize * 3].copy_from_slice(row.row(y));
        }
        y0 += row.height();
    }
    io::write(sheet, &Texture::single(image), Encoding::Png { bits: 8 })?;
    Ok(())
}
