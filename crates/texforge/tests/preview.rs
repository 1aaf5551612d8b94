//! Previews against the rest of the project: the orthographic mirror ball
//! reflects a cube map exactly as the sphere-map layout of `env` lays it
//! out; the floor view's texture coordinates are the world's.

use texforge::Image;
use texforge::env::{self, CubeMap, EnvMap, Face, Layout, Projection, Sampling};
use texforge::preview::{self, FloorView, MirrorView};
use texforge::sample::{SampledTexture, Sampler};

/// A smooth cube map: each texel the colour of its direction, (0.5 + 0.5 d).
fn direction_cube(n: u32) -> CubeMap {
    let faces = Face::ALL
        .iter()
        .map(|&face| {
            Image::from_fn(n, n, 3, |x, y, c| {
                let d = env::cube_dir(face, (x as f32 + 0.5) / n as f32, (y as f32 + 0.5) / n as f32);
                0.5 + 0.5 * d[c]
            })
        })
        .collect();
    CubeMap::new(faces).expect("six square faces")
}

#[test]
fn an_orthographic_mirror_ball_reflects_the_cube_as_the_sphere_map_lays_it_out() {
    let (faces, n) = (64, 96);
    let cube = direction_cube(faces);
    let env = EnvMap::Cube(cube.clone());
    let levels = env.mips().expect("cube mips");
    let sampled = SampledTexture::new(&env::to_texture(levels, Layout::Cube)).expect("a cube texture");
    let view = MirrorView { width: n, height: n, orthographic: true, ..MirrorView::default() };
    // level 0 bilinear: the lookup env's point sampling makes at each texel centre
    let shot = preview::mirror(&sampled, &Sampler::bilinear(), &view).expect("render");
    let sphere = match EnvMap::Cube(cube).convert(Layout::Panorama(Projection::Sphere), n, Sampling::Point) {
        EnvMap::Panorama { image, .. } => image,
        EnvMap::Cube(_) => panic!("a sphere map"),
    };
    let (mut worst, mut count) = (0f32, 0);
    for y in 0..n {
        for x in 0..n {
            // inside the disc, away from its rim (where the ball's tessellation and footprints part)
            let (u, v) = (2.0 * (x as f32 + 0.5) / n as f32 - 1.0, 1.0 - 2.0 * (y as f32 + 0.5) / n as f32);
            if u * u + v * v > 0.85 {
                continue;
            }
            let (a, b) = (shot.image.texel(x, y), sphere.texel(x, y));
            for c in 0..3 {
                worst = worst.max((a[c] - b[c]).abs());
            }
            count += 1;
        }
    }
    eprintln!("mirror ball vs sphere map: {count} pixels, max difference {worst:e}");
    assert!(count > 5000);
    // the same direction through f64 closed forms (ball) and f32 ones (sphere map), one bilinear
    // lookup each (seen: 2.1e-7)
    assert!(worst < 1e-5, "max difference {worst}");
    // seen from +Z the ball's centre reflects +Z: colour (0.5, 0.5, 1)
    let c = shot.image.texel(n / 2, n / 2);
    assert!((c[0] - 0.5).abs() < 0.02 && (c[1] - 0.5).abs() < 0.02 && c[2] > 0.98, "{c:?}");
    // the corners show the background straight ahead: -Z, (0.5, 0.5, 0) plus the corner's offset
    assert!(shot.image.texel(0, 0)[2] < 0.05, "{:?}", shot.image.texel(0, 0));
    // culled back faces: about half the sphere's triangles
    assert!(shot.raster.culled > shot.raster.triangles / 3, "{:?}", shot.raster);
}

#[test]
fn a_mirror_ball_wants_a_direction_texture() {
    let image = Image::from_fn(8, 8, 3, |_, _, _| 0.5);
    let plane = SampledTexture::with_mips(&image, &texforge::mip::MipOptions::for_image(&image)).expect("mips");
    let view = MirrorView { width: 16, height: 16, ..MirrorView::default() };
    let err = preview::mirror(&plane, &Sampler::trilinear(), &view).expect_err("a 2-D texture");
    assert!(err.to_string().contains("environment map"), "{err}");
}

#[test]
fn the_floor_shows_its_texture_once_per_metre() {
    // a texture whose left half is 0 and right half 1: along a row of the floor the colour
    // changes where the world x crosses a half metre
    let image = Image::from_fn(64, 64, 3, |x, _, _| if x < 32 { 0.0 } else { 1.0 });
    let tex = SampledTexture::with_mips(&image, &texforge::mip::MipOptions::for_image(&image)).expect("mips");
    let view = FloorView { width: 320, height: 180, ..FloorView::default() };
    let shot = preview::floor(&tex, &Sampler::bilinear(), &view).expect("render");
    let cam = view.camera();
    let row = 170;
    let mut agree = 0;
    for x in 0..320 {
        let (o, d) = cam.ray((x as f64 + 0.5, row as f64 + 0.5), (320.0, 180.0));
        let hit = o - o.y / d.y * d;
        let u = hit.x.rem_euclid(1.0);
        // well inside a half (the bilinear edge is a texel wide)
        let want = if (0.05..0.45).contains(&u) {
            0.0
        } else if (0.55..0.95).contains(&u) {
            1.0
        } else {
            continue;
        };
        assert!((shot.image.texel(x, row)[0] - want).abs() < 0.01, "x {x}: u {u}");
        agree += 1;
    }
    assert!(agree > 200, "{agree}");
}

/// Blinn-Phong written out from docs/preview.md's constants, apart from the preview's code.
fn shade(n: [f64; 3], g: [f64; 3], e: [f64; 3]) -> f64 {
    let norm = |v: [f64; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / l, v[1] / l, v[2] / l]
    };
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let l = norm(preview::LIGHT);
    let h = norm([l[0] - e[0], l[1] - e[1], l[2] - e[2]]);
    let spec = if dot(g, l) > 0.0 { dot(n, h).max(0.0).powf(preview::SHININESS) } else { 0.0 };
    preview::ALBEDO * (preview::AMBIENT + dot(n, l).max(0.0)) + preview::SPECULAR * spec
}

/// A constant normal map storing `n` (unit) as n * 0.5 + 0.5.
fn constant_normals(n: [f32; 3]) -> SampledTexture {
    let image = Image::from_fn(16, 8, 3, |_, _, c| n[c] * 0.5 + 0.5);
    let opts = texforge::mip::MipOptions::for_image(&image);
    SampledTexture::with_mips(&image, &opts).expect("mips")
}

#[test]
fn a_normal_map_turns_the_lit_ball_s_normals_in_its_tangent_frame() {
    // a square image: its centre pixel's ray meets the ball head on at (0, 0, 1), where the
    // tangent frame is T = +X (east), B = +Y (north), N = +Z
    let view = preview::LitView { width: 33, height: 33, ..preview::LitView::default() };
    let centre = |shot: &preview::Shot| f64::from(shot.image.texel(16, 16)[0]);
    let cam = view.camera();
    let (_, e) = cam.ray((16.5, 16.5), (33.0, 33.0));
    let e = [e.x, e.y, e.z];
    let plain = preview::lit(preview::Surface::Plain, &Sampler::trilinear(), &view).expect("render");
    // the hit is within 1e-3 of (0, 0, 1) (the pixel centre's ray is on the axis)
    let g = [0.0, 0.0, 1.0];
    assert!((centre(&plain) - shade(g, g, e)).abs() < 2e-3, "{} vs {}", centre(&plain), shade(g, g, e));
    let flat =
        preview::lit(preview::Surface::Normals(&constant_normals([0.0, 0.0, 1.0])), &Sampler::trilinear(), &view)
            .expect("render");
    assert!((centre(&flat) - centre(&plain)).abs() < 1e-3);
    // tilted towards +X (east, T) and towards +Y (north, B); with --y-down green means south
    for (stored, y_down, want) in [
        ([0.6, 0.0, 0.8], false, [0.6, 0.0, 0.8]),
        ([0.0, 0.6, 0.8], false, [0.0, 0.6, 0.8]),
        ([0.0, 0.6, 0.8], true, [0.0, -0.6, 0.8]),
    ] {
        let v = preview::LitView { y_down, ..view };
        let shot = preview::lit(preview::Surface::Normals(&constant_normals(stored)), &Sampler::trilinear(), &v)
            .expect("render");
        let want_v = shade(want, g, e);
        // 8-bit-free: the map is f32; the bound covers the hit's offset and f32 texels
        assert!((centre(&shot) - want_v).abs() < 5e-3, "{stored:?} y_down {y_down}: {} vs {want_v}", centre(&shot));
        assert!((want_v - shade(g, g, e)).abs() > 0.05, "the tilt must show");
    }
}

/// Bump mapping from a height map at render time shades like the normal map
/// `normal::normals` (the central operator, the same slope scale) makes from it.
#[test]
fn bump_mapping_shades_like_the_normal_map_made_from_the_heights() {
    use texforge::normal::{self, NormalParams, Operator};
    let (w, h) = (64u32, 32u32);
    let heights = Image::from_fn(w, h, 1, |x, y, _| {
        let (u, v) = (f64::from(x) / f64::from(w), f64::from(y) / f64::from(h));
        (0.5 + 0.25 * (std::f64::consts::TAU * 3.0 * u).sin() * (std::f64::consts::TAU * 2.0 * v).cos()) as f32
    });
    let slope = 4.0;
    for y_down in [false, true] {
        let params = NormalParams { scale: slope, y_down, ..NormalParams::new(Operator::Central) };
        let n = normal::normals(&heights, &params);
        let stored = Image::from_fn(w, h, 3, |x, y, c| n.texel(x, y)[c] * 0.5 + 0.5);
        let mips = |im: &Image| SampledTexture::with_mips(im, &texforge::mip::MipOptions::for_image(im)).expect("mips");
        let (normal_map, height_map) = (mips(&stored), mips(&heights));
        let view = preview::LitView { width: 128, height: 128, y_down, ..preview::LitView::default() };
        // nearest: both read the texel under the sample (the bump also its neighbours), so the
        // two normals are the same numbers
        let s = Sampler::nearest();
        let a = preview::lit(preview::Surface::Normals(&normal_map), &s, &view).expect("render");
        let b = preview::lit(preview::Surface::Heights { map: &height_map, slope }, &s, &view).expect("render");
        let diffs: Vec<f32> = a.image.data().iter().zip(b.image.data()).map(|(p, q)| (p - q).abs()).collect();
        let off = diffs.iter().filter(|&&d| d > 1e-4).count();
        let max = diffs.iter().cloned().fold(0f32, f32::max);
        eprintln!("y_down {y_down}: {off} of {} values differ by more than 1e-4, max {max:e}", diffs.len());
        // (seen: 6e-8; a sample within rounding of a texel edge could pick another neighbour, none does here)
        assert_eq!(off, 0, "{off} values differ");
        assert!(max < 1e-6, "{max:e}");
        // and the bump does show: against the plain ball
        let plain = preview::lit(preview::Surface::Plain, &s, &view).expect("render");
        assert!(b.image.data().iter().zip(plain.image.data()).any(|(p, q)| (p - q).abs() > 0.05));
    }
}

/// A 1x1 texture (its one level) is its colour everywhere on the floor, with
/// every filter: every footprint, from magnified to the horizon's, reads the one texel.
#[test]
fn a_one_texel_texture_is_its_colour_on_the_whole_floor() {
    let image = Image::from_fn(1, 1, 3, |_, _, c| [0.25, 0.5, 0.75][c]);
    let tex = SampledTexture::with_mips(&image, &texforge::mip::MipOptions::for_image(&image)).expect("mips");
    let view = FloorView { width: 96, height: 54, ..FloorView::default() };
    for name in ["nearest", "bilinear", "trilinear", "aniso16", "ewa"] {
        let shot = preview::floor(&tex, &preview::sampler_named(name).unwrap(), &view).expect("render");
        let mut floor = 0;
        for y in 0..54 {
            for x in 0..96 {
                let (o, d) = view.camera().ray((x as f64 + 0.5, y as f64 + 0.5), (96.0, 54.0));
                // (rows well below the horizon: the sky blends in near it)
                if d.y > -0.05 || (o - o.y / d.y * d).length() > 1000.0 {
                    continue;
                }
                let p = shot.image.texel(x, y);
                assert!((p[0] - 0.25).abs() < 1e-6 && (p[2] - 0.75).abs() < 1e-6, "{name} at ({x}, {y}): {p:?}");
                floor += 1;
            }
        }
        assert!(floor > 1500, "{floor}");
    }
}
