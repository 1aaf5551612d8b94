//! The README's main job, on the committed fixtures, through the real binary:
//! a mip chain and its preview, a normal map with mips, a cube map with mips from the HDR sky,
//! the light map of the demo scene and its preview, and the shapes scene's preview. Checks what each output holds.

use crate::common;

use common::{arg, texforge};
use texforge::io::{self, NonFinite, ReadOptions};

fn fixture(name: &str) -> String {
    format!("{}/../../fixtures/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_readme_demo_runs_on_the_fixtures() {
    let dir = tempfile::tempdir().unwrap();
    let opts = ReadOptions { nonfinite: NonFinite::Allow, ..Default::default() };
    let run = |args: &[&str]| {
        let (code, _, err) = texforge(args);
        assert_eq!(code, 0, "{args:?}: {err}");
    };

    let card = arg(dir.path(), "card.ktx2");
    run(&["mip", &fixture("card-rgba8.png"), "-o", &card]);
    let t = io::read(&card, &opts).unwrap().texture;
    assert_eq!(t.levels.len(), 7); // 64 .. 1

    // its preview: three 1280x720 panels 4 apart under a 44-pixel label strip
    let preview = arg(dir.path(), "card-preview.png");
    run(&["preview", &card, "-o", &preview, "--compare", "nearest,trilinear,aniso16"]);
    let sheet = image::open(&preview).unwrap();
    assert_eq!((sheet.width(), sheet.height()), (3 * 1280 + 2 * 4, 720 + 44));

    let normal = arg(dir.path(), "card-normal.ktx2");
    run(&["normal", &fixture("height-16.png"), "-o", &normal, "--size", "1", "--height-range", "0.05", "--mips"]);
    let t = io::read(&normal, &opts).unwrap().texture;
    assert_eq!(t.levels.len(), 8); // 128 .. 1
    // the bump tilts some normals, and every stored normal decodes to unit length (8-bit: within 2%)
    let base = t.base();
    let mut tilted = 0;
    for px in base.data().chunks_exact(4) {
        let n: Vec<f32> = px[..3].iter().map(|v| v * 2.0 - 1.0).collect();
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((len - 1.0).abs() < 0.02, "{len}");
        tilted += (n[2] < 0.99) as usize;
    }
    assert!(tilted > 100, "{tilted} tilted texels");

    let sky = arg(dir.path(), "sky.ktx2");
    run(&["env", &fixture("sky-latlong.exr"), "-o", &sky, "--to", "cube", "--mips"]);
    let t = io::read(&sky, &opts).unwrap().texture;
    assert!(t.is_cube());
    assert_eq!(t.levels.len(), 6); // faces of 32 .. 1
    // the sun is 40 degrees up towards +X: the brightest texel of the level-0 cube is on the +X face
    let level0 = t.levels.base();
    let brightest = (0..6)
        .max_by(|&a, &b| {
            let m = |f: usize| level0[f].data().iter().cloned().fold(0.0f32, f32::max);
            m(a).total_cmp(&m(b))
        })
        .unwrap();
    assert_eq!(brightest, 0, "the sun should be on +X");

    let light = arg(dir.path(), "floor-light.exr");
    run(&["lightmap", &fixture("lightmap/scene.toml"), "-o", &light, "--quiet"]);
    let t = io::read(&light, &opts).unwrap().texture;
    let b = t.base();
    assert_eq!((b.width(), b.height()), (64, 64));
    assert_eq!(b.nonfinite().0, 0);
    // the floor is lit, and the box's shadow and foot leave darker texels
    let (lo, hi) = b.channel_ranges()[1].unwrap();
    assert!(hi > 0.5 && lo < 0.1 * hi, "range {lo}..{hi}");

    // the light map on its floor, and the shapes scene, by their cameras
    let lit = arg(dir.path(), "floor-light-preview.png");
    run(&["preview", &light, "--scene", &fixture("lightmap/scene.toml"), "-o", &lit]);
    let shapes = arg(dir.path(), "scene-preview.png");
    run(&["preview", &fixture("preview/scene.toml"), "-o", &shapes]);
    for png in [&lit, &shapes] {
        let img = image::open(png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (1280, 720));
        let mut seen: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        seen.sort_unstable();
        seen.dedup();
        assert!(seen.len() > 1000, "{png}: {} colours", seen.len());
    }
}
