//! Environment-map skies against closed forms, through the library: a
//! constant map (multiple importance sampling must not move the mean), a
//! small bright disc (a sun) against a directional light of the same
//! irradiance, and the noise of a sun sky with and without sampling the map.

use std::f64::consts::PI;

use glam::{Vec2, Vec3};
use texforge::env::{EnvMap, Projection};
use texforge::image::Image;
use texforge::lightmap::{BakeOptions, Light, Resolution, Scene, SceneMesh, Settings, SkySampling, bake};
use texforge::mesh::Mesh;

/// The plane y = 0 over [-1, 1]^2 facing +y, u along x, v along z.
fn plane() -> Mesh {
    let positions = vec![
        Vec3::new(-1.0, 0.0, -1.0),
        Vec3::new(-1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, 1.0),
        Vec3::new(1.0, 0.0, -1.0),
    ];
    let uvs = positions.iter().map(|p| Vec2::new((p.x + 1.0) / 2.0, (p.z + 1.0) / 2.0)).collect();
    Mesh {
        name: "plane".into(),
        positions,
        normals: None,
        uvs,
        material_uvs: None,
        tangents: None,
        triangles: vec![[0, 1, 2], [0, 2, 3]],
    }
}

fn scene(sky_map: Option<Image>, lights: Vec<Light>, res: u32, samples: u32) -> Scene {
    Scene {
        meshes: vec![SceneMesh::new(plane())],
        lights,
        sky: Vec3::ONE,
        sky_map: sky_map.map(|image| EnvMap::Panorama { projection: Projection::LatLong, image }),
        settings: Settings { resolution: Resolution::Fixed(res, res), samples, bounces: 0, ao_distance: None, seed: 7 },
        camera: None,
    }
}

fn red(scene: &Scene, sampling: SkySampling) -> Vec<f64> {
    let opts = BakeOptions { padding: 0, sky_sampling: sampling, ..Default::default() };
    let maps = bake(scene, &opts, &|_| {}).unwrap();
    assert!(maps[0].mask.data().iter().all(|&m| m == 1.0));
    maps[0].light.data().chunks(3).map(|c| c[0] as f64).collect()
}

/// Direction of lat-long texel centre (x, y) of a w x h map: +Y up, centre along +Z.
fn texel_dir(w: u32, h: u32, x: u32, y: u32) -> [f64; 3] {
    let phi = 2.0 * PI * ((x as f64 + 0.5) / w as f64 - 0.5);
    let theta = PI * (0.5 - (y as f64 + 0.5) / h as f64);
    [theta.cos() * phi.sin(), theta.sin(), theta.cos() * phi.cos()]
}

/// Exact solid angle of a texel of row y: (2 pi / w)(cos(pi y / h) - cos(pi (y + 1) / h)).
fn texel_omega(w: u32, h: u32, y: u32) -> f64 {
    2.0 * PI / w as f64 * ((PI * y as f64 / h as f64).cos() - (PI * (y + 1) as f64 / h as f64).cos())
}

const SUN: [f64; 3] = [0.45, 0.8, -0.3];

fn sun_dir() -> [f64; 3] {
    let n = (SUN[0] * SUN[0] + SUN[1] * SUN[1] + SUN[2] * SUN[2]).sqrt();
    SUN.map(|c| c / n)
}

/// A w x h lat-long map: radiance `sun` on the texels whose centres lie within
/// `radius` (radians) of the sun direction, `sky` elsewhere; and the sun's
/// solid angle (the exact sum over those texels).
fn sun_sky(w: u32, h: u32, radius: f64, sun: f32, sky: f32) -> (Image, f64) {
    let s = sun_dir();
    let inside = |x: u32, y: u32| {
        let d = texel_dir(w, h, x, y);
        (d[0] * s[0] + d[1] * s[1] + d[2] * s[2]).min(1.0).acos() < radius
    };
    let mut omega = 0.0;
    for y in 0..h {
        for x in 0..w {
            if inside(x, y) {
                omega += texel_omega(w, h, y);
            }
        }
    }
    (Image::from_fn(w, h, 3, |x, y, _| if inside(x, y) { sun } else { sky }), omega)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn constant_map_keeps_its_mean_with_mis() {
    // E = pi L over the open hemisphere: the map holds L
    let l = 0.6;
    let s = scene(Some(Image::from_fn(64, 32, 3, |_, _, _| l as f32)), vec![], 8, 256);
    for sampling in [SkySampling::Cosine, SkySampling::Mis] {
        let v = red(&s, sampling);
        let m = mean(&v);
        assert!((m - l).abs() < 0.002 * l, "{sampling:?}: mean {m}");
        for t in &v {
            assert!((t - l).abs() < 0.02 * l, "{sampling:?}: texel {t}");
        }
    }
}

#[test]
fn sun_disc_matches_a_directional_light_of_the_same_irradiance() {
    // a disc of 2 degrees radius on a 512 x 256 map (about 0.7 degrees a texel), nothing else
    let (radius, l_sun) = (2f64.to_radians(), 2000.0f32);
    let (map, omega) = sun_sky(512, 256, radius, l_sun, 0.0);
    let s = sun_dir();
    // E = L Omega cos(theta) for a small disc; the map stores E / pi
    let expected = l_sun as f64 * omega * s[1] / PI;
    // per-texel noise at 1024 samples is about 0.8%
    let v = red(&scene(Some(map), vec![], 4, 1024), SkySampling::Mis);
    for t in &v {
        assert!((t - expected).abs() < 0.03 * expected, "texel {t} vs {expected}");
    }
    // the same irradiance from a directional light (no map)
    let sun = Light::Directional {
        direction: -Vec3::new(s[0] as f32, s[1] as f32, s[2] as f32),
        irradiance: Vec3::splat(l_sun * omega as f32),
    };
    let mut d = scene(None, vec![sun], 4, 16);
    d.sky = Vec3::ZERO;
    let dv = red(&d, SkySampling::Mis);
    assert!((mean(&dv) - expected).abs() < 1e-4 * expected, "directional {} vs {expected}", mean(&dv));
    assert!((mean(&v) - mean(&dv)).abs() < 0.0075 * expected, "sun {} vs directional {}", mean(&v), mean(&dv));
}

#[test]
fn sampling_the_map_cuts_the_noise_of_a_sun_sky() {
    // a sky of 0.5 plus a 1.5-degree sun holding about 20x its irradiance
    let (radius, sky) = (1.5f64.to_radians(), 0.5f32);
    let sun = 20.0 * sky * PI as f32 / (PI * (1.0 - radius.cos())) as f32 / 0.8;
    let (map, omega) = sun_sky(512, 256, radius, sun, sky);
    // E / pi = L_sky + (L_sun - L_sky) Omega cos / pi
    let expected = sky as f64 + (sun - sky) as f64 * omega * sun_dir()[1] / PI;
    let s = scene(Some(map), vec![], 8, 64);
    let mse = |v: &[f64]| v.iter().map(|t| (t - expected).powi(2)).sum::<f64>() / v.len() as f64;
    let (cosine, mis) = (mse(&red(&s, SkySampling::Cosine)), mse(&red(&s, SkySampling::Mis)));
    assert!(cosine > 100.0 * mis, "mean squared error: cosine {cosine}, mis {mis}");
    assert!(mis.sqrt() < 0.05 * expected, "mis rms {} of {expected}", mis.sqrt());
    // fireflies: no texel far off with the map sampled
    for t in red(&s, SkySampling::Mis) {
        assert!((t - expected).abs() < 0.2 * expected, "texel {t} vs {expected}");
    }
}
