//! Light maps against closed forms, through the binary, at the default sample
//! count: a point light over a plane, a constant sky over an open plane, a
//! rectangle light over a parallel plane, and a closed emissive furnace box.

use crate::lightmap_util;

use std::f64::consts::PI;

use lightmap_util::*;

const RES: usize = 16;

/// Bake `scene` (TOML, with `plane.obj` / `box.obj` beside it) and return the
/// map and its mask.
fn run(dir: &std::path::Path, scene: &str) -> (Map, Map) {
    let sp = p(dir, "scene.toml");
    std::fs::write(&sp, scene).unwrap();
    let (out, mask) = (p(dir, "out.exr"), p(dir, "mask.exr"));
    bake(&["lightmap", s(&sp), "-o", s(&out), "--mask", s(&mask), "--format", "float", "--quiet"]);
    (Map::read(&out), Map::read(&mask))
}

/// Compare every valid texel of a map of the plane [-1, 1]^2 to `f(x, z)`
/// averaged over the texel; returns (relative RMS, max relative error).
fn against_plane(map: &Map, mask: &Map, f: impl Fn(f64, f64) -> f64) -> (f64, f64) {
    let mut pairs = vec![];
    for y in 0..map.height {
        for x in 0..map.width {
            if mask.channel("Y")[y * map.width + x] != 1.0 {
                continue;
            }
            let (x0, z0) = (-1.0 + 2.0 * x as f64 / RES as f64, -1.0 + 2.0 * y as f64 / RES as f64);
            let d = 2.0 / RES as f64;
            let reference = texel_mean(&f, x0, x0 + d, z0, z0 + d, 12);
            for c in map.rgb(x, y) {
                pairs.push((c as f64, reference));
            }
        }
    }
    assert_eq!(pairs.len(), RES * RES * 3, "every texel of the plane is valid");
    rel_errors(&pairs)
}

#[test]
fn point_light_over_plane() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "plane.obj"));
    let (lx, ly, lz, i) = (0.3, 0.8, -0.2, 2.5);
    let scene = format!(
        "[settings]\nresolution = {RES}\n[[mesh]]\nfile = \"plane.obj\"\n[[light]]\ntype = \"point\"\nposition = [{lx}, {ly}, {lz}]\nintensity = {i}\n"
    );
    let (map, mask) = run(dir.path(), &scene);
    // E = I cos(theta) / r^2 = I h / r^3; the map holds E / pi
    let (rms, max) = against_plane(&map, &mask, |x, z| {
        let r2 = (x - lx) * (x - lx) + ly * ly + (z - lz) * (z - lz);
        i * ly / (r2 * r2.sqrt()) / PI
    });
    assert!(rms < 0.01 && max < 0.03, "rms {rms} max {max}");
    let meaning = map.attributes.iter().find(|(k, _)| k == "texforgeLightmap").map(|(_, v)| v.as_str());
    assert!(meaning.is_some_and(|m| m.contains("irradiance / pi")), "{:?}", map.attributes);
}

#[test]
fn constant_sky_over_open_plane() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "plane.obj"));
    let scene =
        format!("[settings]\nresolution = {RES}\n[[mesh]]\nfile = \"plane.obj\"\n[sky]\nradiance = [0.25, 0.5, 1.5]\n");
    let (map, mask) = run(dir.path(), &scene);
    // E = pi L over the open hemisphere: the map holds L itself
    for (k, l) in [0.25, 0.5, 1.5].into_iter().enumerate() {
        let mut pairs = vec![];
        for y in 0..RES {
            for x in 0..RES {
                assert_eq!(mask.channel("Y")[y * RES + x], 1.0);
                pairs.push((map.rgb(x, y)[k] as f64, l));
            }
        }
        let (rms, max) = rel_errors(&pairs);
        assert!(rms < 0.01 && max < 0.02, "channel {k}: rms {rms} max {max}");
    }
}

/// Irradiance / (pi L) at height h below the corner of an a x b rectangle
/// parallel to the surface: the differential-area-to-rectangle form factor.
fn corner_factor(a: f64, b: f64, h: f64) -> f64 {
    let (x, y) = (a / h, b / h);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * PI)
}

/// Signed: the factor of [0, a] x [0, b] for any signs of a and b.
fn signed_factor(a: f64, b: f64, h: f64) -> f64 {
    a.signum() * b.signum() * corner_factor(a.abs(), b.abs(), h)
}

#[test]
fn rectangle_light_over_parallel_plane() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "plane.obj"));
    let (x0, x1, z0, z1, h, l) = (-0.6, 0.4, -0.3, 0.5, 0.7, 2.0);
    // corner + s edge_u + t edge_v; edge_u x edge_v = x x z = -y: faces the plane
    let scene = format!(
        "[settings]\nresolution = {RES}\n[[mesh]]\nfile = \"plane.obj\"\n[[light]]\ntype = \"rect\"\ncorner = [{x0}, {h}, {z0}]\nedge_u = [{}, 0, 0]\nedge_v = [0, 0, {}]\nradiance = {l}\n",
        x1 - x0,
        z1 - z0
    );
    let (map, mask) = run(dir.path(), &scene);
    // E = pi L F, map = L F
    let (rms, max) = against_plane(&map, &mask, |x, z| {
        let f = signed_factor(x1 - x, z1 - z, h) - signed_factor(x0 - x, z1 - z, h) - signed_factor(x1 - x, z0 - z, h)
            + signed_factor(x0 - x, z0 - z, h);
        l * f
    });
    assert!(rms < 0.01 && max < 0.05, "rms {rms} max {max}");
}

#[test]
fn closed_furnace_box_after_n_bounces() {
    let dir = tempfile::tempdir().unwrap();
    inward_cube(1.0, 0.02).write(&p(dir.path(), "box.obj"));
    let (le, rho) = (0.8f64, 0.6f64);
    for bounces in [0u32, 1, 3] {
        let scene = format!(
            "[settings]\nresolution = 24\nbounces = {bounces}\n[[mesh]]\nfile = \"box.obj\"\nalbedo = {rho}\nemission = {le}\n"
        );
        let (map, mask) = run(dir.path(), &scene);
        // incoming radiance everywhere: Le (1 + rho + ... + rho^N)
        let expect = le * (1.0 - rho.powi(bounces as i32 + 1)) / (1.0 - rho);
        let mut pairs = vec![];
        for y in 0..map.height {
            for x in 0..map.width {
                if mask.channel("Y")[y * map.width + x] == 1.0 {
                    pairs.push((map.rgb(x, y)[0] as f64, expect));
                }
            }
        }
        assert!(pairs.len() > 24 * 24 / 2, "{} valid texels", pairs.len());
        let (rms, max) = rel_errors(&pairs);
        // every path stays inside and carries exactly Le rho^k: no noise, so
        // any ray leaking out through a crease would show
        assert!(rms < 1e-4 && max < 1e-3, "bounces {bounces}: rms {rms} max {max}");
    }
}

#[test]
fn furnace_box_with_an_albedo_texture() {
    let dir = tempfile::tempdir().unwrap();
    inward_cube(1.0, 0.02).write(&p(dir.path(), "box.obj"));
    let le = 0.8f64;
    for rho in [0.6f32, 0.0] {
        let tex = texforge::image::Image::from_fn(4, 4, 3, |_, _, _| rho);
        let tp = p(dir.path(), "albedo.exr");
        texforge::io::write(&tp, &texforge::image::Texture::single(tex), texforge::io::Encoding::Exr { half: false })
            .unwrap();
        let scene = format!(
            "[settings]\nresolution = 16\nbounces = 2\n[[mesh]]\nfile = \"box.obj\"\nalbedo_texture = \"albedo.exr\"\nemission = {le}\n"
        );
        let (map, mask) = run(dir.path(), &scene);
        let r = rho as f64;
        let expect = le * (1.0 + r + r * r);
        for i in 0..16 * 16 {
            if mask.channel("Y")[i] == 1.0 {
                let v = map.channel("R")[i] as f64;
                assert!((v - expect).abs() < 1e-3 * expect, "rho {rho}: {v} vs {expect}");
            }
        }
    }
}

#[test]
fn spot_light_cone_over_plane() {
    let dir = tempfile::tempdir().unwrap();
    plane(1.0).write(&p(dir.path(), "plane.obj"));
    // straight down from height 1: the cone of half-angle 30 degrees meets the
    // plane in a disk of radius tan 30 = 0.577; inside it E = I cos / r^2
    let (h, i) = (1.0f64, 2.0f64);
    let scene = format!(
        "[settings]\nresolution = {RES}\n[[mesh]]\nfile = \"plane.obj\"\n[[light]]\ntype = \"spot\"\nposition = [0, {h}, 0]\ndirection = [0, -1, 0]\nintensity = {i}\ninner_angle_deg = 30\nouter_angle_deg = 30\n"
    );
    let (map, _) = run(dir.path(), &scene);
    let radius = 30f64.to_radians().tan();
    let d = 2.0 / RES as f64;
    let (mut inside, mut outside) = (vec![], 0);
    for y in 0..RES {
        for x in 0..RES {
            let (x0, z0) = (-1.0 + d * x as f64, -1.0 + d * y as f64);
            let corners = [(x0, z0), (x0 + d, z0), (x0, z0 + d), (x0 + d, z0 + d)];
            let dist: Vec<f64> = corners.iter().map(|(a, b)| (a * a + b * b).sqrt()).collect();
            let v = map.rgb(x, y)[0] as f64;
            if dist.iter().all(|&r| r < radius) {
                let reference =
                    texel_mean(|a, b| i * h / (a * a + h * h + b * b).powf(1.5) / PI, x0, x0 + d, z0, z0 + d, 12);
                inside.push((v, reference));
            } else if dist.iter().all(|&r| r > radius) {
                assert_eq!(v, 0.0, "texel {x},{y} outside the cone");
                outside += 1;
            }
        }
    }
    assert!(inside.len() > 20 && outside > 100, "{} inside, {outside} outside", inside.len());
    let (rms, max) = rel_errors(&inside);
    assert!(rms < 0.01 && max < 0.02, "rms {rms} max {max}");
}

#[test]
fn environment_map_sky_over_open_planes() {
    let dir = tempfile::tempdir().unwrap();
    // lat-long, row 0 straight up: the upper hemisphere holds 0.8, the lower 0.1
    let (w, h) = (64u32, 32u32);
    let sky = texforge::image::Image::from_fn(w, h, 3, |_, y, _| if y < h / 2 { 0.8 } else { 0.1 });
    texforge::io::write(
        p(dir.path(), "sky.exr"),
        &texforge::image::Texture::single(sky),
        texforge::io::Encoding::Exr { half: false },
    )
    .unwrap();
    // near the horizon the env lookup blends the two halves; bilinear
    // alone would move the result by 2 (0.8 - 0.1) sin^2(2.8 deg) = 0.0034,
    // measured up to 0.0045: allow 0.5% of the bright value
    assert_sky_over_open_planes(dir.path(), "sky.exr", 0.8, 0.1, 0.008);
}

/// A plane facing +y, then one facing -y, under `sky` (an environment file in
/// `dir`) scaled by 2: every texel sees only its hemisphere, of radiance `up`
/// or `down`, so the light map holds 2 up / 2 down within `tol`. Sampling
/// the map as well as the cosine lobe (the default) adds noise a uniform
/// hemisphere does not have under cosine rays alone: 4096 samples keep it
/// near 0.3%.
fn assert_sky_over_open_planes(dir: &std::path::Path, sky: &str, up: f64, down: f64, tol: f64) {
    let mut facing_down = plane(1.0);
    for f in &mut facing_down.f {
        f.swap(1, 2); // facing -y
    }
    for (name, obj, expect) in [("up", plane(1.0), up), ("down", facing_down, down)] {
        obj.write(&p(dir, "plane.obj"));
        let scene = format!(
            "[settings]\nresolution = 8\nsamples = 4096\n[[mesh]]\nfile = \"plane.obj\"\n[sky]\nenvironment = \"{sky}\"\nradiance = 2\n"
        );
        let (map, _) = run(dir, &scene);
        for v in map.channel("G") {
            assert!((*v as f64 - 2.0 * expect).abs() < tol, "{name}: {v} vs {}", 2.0 * expect);
        }
    }
}

#[test]
fn ktx2_cube_map_sky_over_open_planes() {
    use texforge::image::{Image, Levels, Texture};
    let dir = tempfile::tempdir().unwrap();
    // a cube whose upper hemisphere is 1 and lower 0: +Y face all 1, -Y all 0,
    // side faces 1 in their top half (t < 0.5 looks up: tc = -ry on every side face)
    let n = 16u32;
    let face = |f: usize| {
        Image::from_fn(n, n, 3, move |_, y, _| match f {
            2 => 1.0,
            3 => 0.0,
            _ => {
                if y < n / 2 {
                    1.0
                } else {
                    0.0
                }
            }
        })
    };
    let cube = Texture { faces: 6, layers: 1, is_array: false, levels: Levels::Singular((0..6).map(face).collect()) };
    texforge::io::write(
        p(dir.path(), "sky.ktx2"),
        &cube,
        texforge::io::Encoding::Ktx2(texforge::io::PixelFormat::E5B9G9R9_UFLOAT_PACK32),
    )
    .unwrap();
    // bilinear lookups blend the two halves within half a texel of the horizon
    assert_sky_over_open_planes(dir.path(), "sky.ktx2", 1.0, 0.0, 0.03);
}
