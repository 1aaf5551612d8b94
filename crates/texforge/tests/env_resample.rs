//! Conversions, seamless lookups, mips and SH irradiance on small analytic
//! cases, checked against closed forms computed here.

use glam::{DVec3, Vec3};
use texforge::env;
use texforge::env::*;
use texforge::image::Image;

fn latlong_of(w: u32, h: u32, f: impl Fn(Vec3) -> f32) -> Image {
    Image::from_fn(w, h, 1, |x, y, _| f(latlong_dir((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32)))
}

fn cube_of(n: u32, f: impl Fn(Vec3) -> f32) -> CubeMap {
    CubeMap::from_fn(n, 1, |face, x, y, _| f(cube_dir(face, (x as f32 + 0.5) / n as f32, (y as f32 + 0.5) / n as f32)))
}

fn linear(d: Vec3) -> f32 {
    1.0 + 0.5 * d.x + 0.25 * d.y - 0.3 * d.z
}

fn cube_energy(c: &CubeMap) -> f64 {
    let n = c.size();
    c.faces()
        .iter()
        .map(|f| (0..n * n).map(|k| f.data()[k as usize] as f64 * cube_texel_solid_angle(n, k % n, k / n)).sum::<f64>())
        .sum()
}

fn latlong_energy(img: &Image) -> f64 {
    let (w, h) = (img.width(), img.height());
    (0..w * h).map(|k| img.data()[k as usize] as f64 * equirect_texel_solid_angle(w, h, k / w)).sum()
}

#[test]
fn constants_stay_constant_between_all_layouts() {
    let cube = CubeMap::from_fn(5, 1, |_, _, _, _| 0.7);
    let ll = Image::from_fn(20, 10, 1, |_, _, _| 0.7);
    for src in [EnvMap::Cube(cube), EnvMap::Panorama { projection: Projection::LatLong, image: ll }] {
        for to in Layout::ALL {
            let out = src.convert(to, 7, Sampling::default());
            let values: Vec<f32> = match &out {
                EnvMap::Cube(c) => c.faces().iter().flat_map(|f| f.data().to_vec()).collect(),
                EnvMap::Panorama { projection: Projection::Sphere, image } => (0..7 * 7)
                    .filter(|k| {
                        Projection::Sphere.inside((k % 7) as f32 / 7.0 + 0.5 / 7.0, (k / 7) as f32 / 7.0 + 0.5 / 7.0)
                    })
                    .map(|k| image.data()[k as usize])
                    .collect(),
                EnvMap::Panorama { image, .. } => image.data().to_vec(),
            };
            assert!(values.iter().all(|&v| (v - 0.7).abs() < 1e-5), "{:?}: {values:?}", to.name());
        }
    }
}

#[test]
fn latlong_to_cube_integrates_a_smooth_sky() {
    // a linear function's average over a texel is its value at the texel's
    // solid-angle centroid, which is within a fraction of a texel of its centre
    let ll = latlong_of(256, 128, linear);
    let cube = env::to_cube(&Source::panorama(&ll, Projection::LatLong), 16, Sampling::default());
    for f in Face::ALL {
        for y in 0..16 {
            for x in 0..16 {
                let d = cube_dir(f, (x as f32 + 0.5) / 16.0, (y as f32 + 0.5) / 16.0);
                let v = cube.face(f).texel(x, y)[0];
                assert!((v - linear(d)).abs() < 4e-3, "{f:?} ({x}, {y}): {v} vs {}", linear(d));
            }
        }
    }
    let back = env::to_panorama(&Source::cube(&cube), Projection::LatLong, 64, 32, Sampling::default());
    for y in 0..32 {
        for x in 0..64 {
            let d = latlong_dir((x as f32 + 0.5) / 64.0, (y as f32 + 0.5) / 32.0);
            assert!((back.texel(x, y)[0] - linear(d)).abs() < 1e-2, "({x}, {y})");
        }
    }
}

#[test]
fn cube_lookups_are_seamless_at_edges_and_corners() {
    for n in [1u32, 4] {
        // each face one value: an edge point is the mean of two faces, a corner of three
        let values = [1.0f32, 2.0, 4.0, 8.0, 16.0, 32.0];
        let cube = CubeMap::from_fn(n, 1, |f, _, _, _| values[f.index()]);
        let b = BorderedCube::new(&cube);
        let mut out = [0.0f32];
        for (sx, sy, sz) in [(1.0f32, 1.0f32, 1.0f32), (-1.0, 1.0, 1.0), (1.0, -1.0, -1.0), (-1.0, -1.0, -1.0)] {
            b.sample(Vec3::new(sx, sy, sz).normalize(), &mut out);
            let fx = if sx > 0.0 { 0 } else { 1 };
            let fy = if sy > 0.0 { 2 } else { 3 };
            let fz = if sz > 0.0 { 4 } else { 5 };
            let want = (values[fx] + values[fy] + values[fz]) / 3.0;
            assert!((out[0] - want).abs() < 1e-5, "n {n} corner ({sx}, {sy}, {sz}): {} vs {want}", out[0]);
        }
        b.sample(Vec3::new(1.0, 0.0, 1.0).normalize(), &mut out);
        assert!((out[0] - (1.0 + 16.0) / 2.0).abs() < 1e-5, "n {n}: {}", out[0]);
        b.sample(Vec3::new(0.0, -1.0, -1.0).normalize(), &mut out);
        assert!((out[0] - (8.0 + 32.0) / 2.0).abs() < 1e-5, "n {n}: {}", out[0]);
    }
    // a smooth sky: lookups along a path across every edge change smoothly
    let cube = cube_of(8, linear);
    let b = BorderedCube::new(&cube);
    let mut out = [0.0f32];
    for axis in 0..3 {
        for k in -200..200 {
            let t = k as f32 / 100.0;
            let mut d = Vec3::splat(0.3);
            d[axis] = t;
            let d = Vec3::new(d.x + 1.0, d.y, d.z).normalize();
            b.sample(d, &mut out);
            // bilinear of a linear function in the face plane, nearly linear on the sphere
            assert!((out[0] - linear(d)).abs() < 0.03, "{d}: {} vs {}", out[0], linear(d));
        }
    }
}

#[test]
fn minification_does_not_alias_and_point_sampling_does() {
    // a one-texel checkerboard averages to 0.5 over every footprint
    let ll = Image::from_fn(512, 256, 1, |x, y, _| ((x + y) % 2) as f32);
    let src = Source::panorama(&ll, Projection::LatLong);
    let cube = env::to_cube(&src, 8, Sampling::default());
    let worst = cube.faces().iter().flat_map(|f| f.data()).map(|v| (v - 0.5).abs()).fold(0.0f32, f32::max);
    assert!(worst < 0.05, "footprint integration left {worst}");
    let point = env::to_cube(&src, 8, Sampling::Point);
    let worst_point = point.faces().iter().flat_map(|f| f.data()).map(|v| (v - 0.5).abs()).fold(0.0f32, f32::max);
    assert!(worst_point > 0.2, "point sampling {worst_point}");
}

#[test]
fn a_bright_sun_keeps_its_energy_and_never_rings_below_the_sky() {
    let (w, h) = (128u32, 64u32);
    let sky = 1e-3f32;
    let sun_dir = Vec3::new(0.3, 0.5, 0.8).normalize();
    // a sun of 5 degrees radius: a few texels across
    let ll = latlong_of(w, h, |d| if d.dot(sun_dir) > 5f32.to_radians().cos() { 1e5 } else { sky });
    let e0 = latlong_energy(&ll);
    let src = EnvMap::Panorama { projection: Projection::LatLong, image: ll };
    for to in [Layout::Cube, Layout::Panorama(Projection::LatLong), Layout::Panorama(Projection::BlinnNewell)] {
        for size in [8u32, 16, 32, 48] {
            let out = src.convert(to, size, Sampling::default());
            let (min, e) = match &out {
                EnvMap::Cube(c) => {
                    (c.faces().iter().flat_map(|f| f.data()).copied().fold(f32::MAX, f32::min), cube_energy(c))
                }
                EnvMap::Panorama { image, .. } => {
                    (image.data().iter().copied().fold(f32::MAX, f32::min), latlong_energy(image))
                }
            };
            assert!(min >= sky * (1.0 - 1e-5), "{} {size}: min {min}", to.name());
            // minifying integrates every source texel; magnifying a one-texel sun
            // bilinearly (one lookup per texel) keeps its energy less well
            let magnifies = size > src.default_size(to);
            let tol = if magnifies { 0.05 } else { 0.02 };
            assert!(((e - e0) / e0).abs() < tol, "{} {size}: energy {e} vs {e0}", to.name());
        }
    }
    // a sun of one texel needs denser sampling to keep its energy: stratified
    // samples rotated against the source grid do not sum the bilinear tents to 1
    let dot = latlong_of(w, h, |d| if d.dot(sun_dir) > 0.9995 { 1e5 } else { sky });
    assert_eq!(dot.data().iter().filter(|&&v| v > 1.0).count(), 1);
    let e_dot = latlong_energy(&dot);
    let dot = EnvMap::Panorama { projection: Projection::LatLong, image: dot };
    for size in [4u32, 8, 16] {
        let EnvMap::Panorama { image, .. } =
            dot.convert(Layout::Panorama(Projection::BlinnNewell), size, Sampling::Footprint { scale: 4.0, max: 64 })
        else {
            unreachable!()
        };
        assert!(((latlong_energy(&image) - e_dot) / e_dot).abs() < 0.01, "one-texel sun at {size}");
        assert!(image.data().iter().all(|&v| v >= sky * (1.0 - 1e-5)));
    }
    // and through the mip chains
    let cube = src.convert(Layout::Cube, 32, Sampling::default());
    let EnvMap::Cube(c) = &cube else { unreachable!() };
    let ec = cube_energy(c);
    for level in env::cube_mips(c) {
        let min = level.faces().iter().flat_map(|f| f.data()).copied().fold(f32::MAX, f32::min);
        assert!(min >= sky * (1.0 - 1e-5), "mip {}: {min}", level.size());
        assert!(((cube_energy(&level) - ec) / ec).abs() < 0.02, "mip {}", level.size());
    }
}

#[test]
fn cube_mips_have_no_seams_at_any_level() {
    // a smooth but curved sky: at every level the jump across an edge is no
    // larger than the largest jump between neighbours inside a face
    let f = |d: Vec3| 2.0 + d.x * d.y + 0.7 * d.z * d.z - 0.5 * d.y;
    let chain = env::cube_mips(&cube_of(64, f));
    assert_eq!(chain.len(), 7);
    for c in &chain[1..] {
        let n = c.size();
        if n < 4 {
            continue; // 2x2 faces: a neighbour inside is as far as one across an edge, not comparable
        }
        let v = |face: Face, x: u32, y: u32| c.face(face).texel(x, y)[0];
        let (mut edge, mut inner) = (0.0f32, 0.0f32);
        for face in Face::ALL {
            for i in 0..n {
                for (x, y, s, t) in
                    [(n - 1, i, n as f32 + 0.5, i as f32 + 0.5), (i, n - 1, i as f32 + 0.5, n as f32 + 0.5)]
                {
                    let (g, gs, gt) = cube_coords(cube_dir(face, s / n as f32, t / n as f32));
                    let (gx, gy) = (((gs * n as f32) as u32).min(n - 1), ((gt * n as f32) as u32).min(n - 1));
                    edge = edge.max((v(face, x, y) - v(g, gx, gy)).abs());
                }
                for j in 0..n - 1 {
                    inner = inner.max((v(face, j, i) - v(face, j + 1, i)).abs());
                    inner = inner.max((v(face, i, j) - v(face, i, j + 1)).abs());
                }
            }
        }
        assert!(edge <= 1.05 * inner, "level {n}: edge {edge} inner {inner}");
        // and each level is close to the sky's own average over its texels
        for face in Face::ALL {
            let d = cube_dir(face, 0.5 / n as f32, 0.5 / n as f32);
            assert!((v(face, 0, 0) - f(d)).abs() < 0.1 * 8.0 / n as f32 + 0.02, "level {n} {face:?}");
        }
    }
}

#[test]
fn latlong_mips_are_weighted_by_solid_angle() {
    let ll = latlong_of(64, 32, linear);
    let e0 = latlong_energy(&ll);
    let chain = env::equirect_mips(&ll);
    assert_eq!(chain.iter().map(|i| (i.width(), i.height())).collect::<Vec<_>>().last(), Some(&(1, 1)));
    for level in &chain {
        let e = latlong_energy(level);
        assert!(((e - e0) / e0).abs() < 2e-3, "{}x{}: {e} vs {e0}", level.width(), level.height());
    }
    // the 1x1 level is the mean over the sphere: 1 for this sky
    assert!((chain.last().unwrap().data()[0] - 1.0).abs() < 1e-3);
}

#[test]
fn one_texel_faces_and_two_by_one_latlong() {
    let cube = CubeMap::from_fn(1, 1, |f, _, _, _| (f.index() + 1) as f32);
    assert_eq!(env::cube_mips(&cube).len(), 1);
    let ll = env::to_panorama(&Source::cube(&cube), Projection::LatLong, 8, 4, Sampling::default());
    assert!(ll.data().iter().all(|&v| (1.0..=6.0).contains(&v)));
    // the texel looking (nearly) along +Z is closest to +Z's value
    let v = ll.texel(4, 1)[0];
    assert!((v - 5.0).abs() < (v - 1.0).abs());
    let e = latlong_energy(&ll);
    assert!(((e - cube_energy(&cube)) / cube_energy(&cube)).abs() < 0.05);

    // 2x1: the west half (u < 0.5, -X side) and the east half (+X side)
    let ll = Image::from_vec(2, 1, 1, vec![1.0, 3.0]);
    let c = env::to_cube(&Source::panorama(&ll, Projection::LatLong), 4, Sampling::default());
    let px = c.face(Face::PosX).data();
    let nx = c.face(Face::NegX).data();
    assert!(px.iter().all(|&v| v > 2.0), "{px:?}");
    assert!(nx.iter().all(|&v| v < 2.0), "{nx:?}");
    // +Z: the left half (toward -X) darker than the right
    let pz = c.face(Face::PosZ);
    assert!(pz.texel(0, 2)[0] < pz.texel(3, 2)[0]);
    assert!(c.faces().iter().flat_map(|f| f.data()).all(|&v| (1.0..=3.0).contains(&v)));
}

#[test]
fn output_is_identical_on_any_thread_count() {
    let ll = latlong_of(96, 48, |d| (3.0 * d.x).sin() + 2.0 + d.y);
    let src = Source::panorama(&ll, Projection::LatLong);
    let on = |n: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap().install(|| {
            (env::to_cube(&src, 13, Sampling::default()), env::cube_mips(&env::to_cube(&src, 16, Sampling::default())))
        })
    };
    assert_eq!(on(1), on(3));
}

#[test]
fn irradiance_of_one_plus_y_is_pi_plus_two_thirds_pi_ny() {
    let f = |d: Vec3| 1.0 + d.y;
    let maps = [
        EnvMap::Panorama { projection: Projection::LatLong, image: latlong_of(256, 128, f) },
        EnvMap::Cube(cube_of(32, f)),
    ];
    for map in &maps {
        let e = env::sh9_irradiance(&env::sh9_radiance(map));
        for n in [DVec3::Y, DVec3::NEG_Y, DVec3::X, DVec3::new(0.3, 0.5, -0.2).normalize()] {
            let want = std::f64::consts::PI + 2.0 * std::f64::consts::PI / 3.0 * n.y;
            let got = env::eval_sh9(&e[0], n);
            assert!((got - want).abs() < 2e-3, "{n}: {got} vs {want}");
        }
    }
}

#[test]
fn straight_alpha_is_filtered_premultiplied() {
    // the transparent half holds red that must not bleed into the opaque green half
    let ll = Image::from_fn(64, 32, 4, |x, _, c| {
        let opaque = x >= 32;
        match (c, opaque) {
            (0, false) => 1.0,
            (1, true) => 1.0,
            (3, true) => 1.0,
            _ => 0.0,
        }
    });
    assert_eq!(ll.alpha, texforge::image::AlphaMode::Straight);
    let src = EnvMap::Panorama { projection: Projection::LatLong, image: ll };
    // (an odd face size, so that the edge, on the meridians x = 0, crosses the middle of texels)
    let EnvMap::Cube(c) = src.convert(Layout::Cube, 7, Sampling::default()) else { unreachable!() };
    let mut partial = 0;
    for f in c.faces() {
        assert_eq!(f.alpha, texforge::image::AlphaMode::Straight);
        for t in f.data().chunks_exact(4) {
            if t[3] > 0.0 {
                assert!(t[0].abs() < 1e-6 && (t[1] - 1.0).abs() < 1e-5, "{t:?}");
                partial += (t[3] < 1.0) as usize;
            }
        }
    }
    assert!(partial > 0, "no texel straddles the alpha edge");
    for level in src.mips().unwrap() {
        let EnvMap::Panorama { image, .. } = level else { unreachable!() };
        for t in image.data().chunks_exact(4) {
            assert!(t[3] == 0.0 || t[0].abs() < 1e-6, "{t:?}");
        }
    }
}

#[test]
fn blinn_newell_and_sphere_maps_read_back_as_they_were_written() {
    // cube -> panorama -> cube returns the sky (away from the sphere map's
    // degenerate rim around -Z): a wrong orientation on either side would not
    let cube = cube_of(16, linear);
    let src = EnvMap::Cube(cube.clone());
    for (p, size) in [(Projection::BlinnNewell, 64u32), (Projection::Sphere, 128)] {
        let pano = src.convert(Layout::Panorama(p), size, Sampling::default());
        let back = pano.convert(Layout::Cube, 16, Sampling::default());
        let EnvMap::Cube(back) = back else { unreachable!() };
        for f in Face::ALL {
            for y in 0..16 {
                for x in 0..16 {
                    let d = cube_dir(f, (x as f32 + 0.5) / 16.0, (y as f32 + 0.5) / 16.0);
                    if p == Projection::Sphere && d.z < -0.5 {
                        continue;
                    }
                    let (a, b) = (back.face(f).texel(x, y)[0], cube.face(f).texel(x, y)[0]);
                    assert!((a - b).abs() < 0.02, "{p:?} {f:?} ({x}, {y}): {a} vs {b}");
                }
            }
        }
    }
}
