//! Scene previews against closed forms and the rest of the project: the
//! texture modes and Blinn-Phong written out, a bump-mapped height field
//! shades like its normal map, a light-mapped floor shows albedo x the baked
//! value, the spherical mapping's seam does not smear, displacement moves
//! the silhouette, normal maps follow MikkTSpace tangents.

use std::sync::Arc;

use glam::{DVec3, Vec3};
use texforge::Image;
use texforge::mesh::Shape;
use texforge::preview::{self, SceneView, Show};
use texforge::raster::{Camera, Projection};
use texforge::sample::{SampledTexture, Sampler};
use texforge::scene::{HeightMap, Light, LightMap, Mapping, Scene, SceneMesh, Texels, TextureMode, TextureSlot};

/// Looking along -Z at the origin from +Z, orthographic and `height` tall.
fn front(height: f64) -> Camera {
    Camera {
        position: DVec3::new(0.0, 0.0, 5.0),
        target: DVec3::ZERO,
        up: DVec3::Y,
        projection: Projection::Orthographic { height },
        near: 0.1,
        far: 20.0,
    }
}

fn scene(meshes: Vec<SceneMesh>, lights: Vec<Light>, camera: Camera) -> Scene {
    Scene { meshes, lights, camera: Some(camera), ..Scene::default() }
}

fn view(n: u32) -> SceneView {
    SceneView { width: n, height: n, shadows: false, ..SceneView::default() }
}

fn image_slot(image: &Image, sampler: Sampler) -> TextureSlot {
    let texture = SampledTexture::with_mips(image, &texforge::mip::MipOptions::for_image(image)).expect("mips");
    TextureSlot { texels: Texels::Image(Arc::new(texture)), sampler }
}

fn px(image: &Image, x: u32, y: u32) -> [f32; 3] {
    let p = image.texel(x, y);
    [p[0], p[1], p[2]]
}

/// The plane facing the camera, lit along the view: n.l = n.h = 1, so each
/// mode's colour is its formula with the light's E / pi.
#[test]
fn replace_decal_and_modulate_are_the_texture_environment_formulas() {
    let e = 2.0f32; // irradiance
    let light = Light::Directional { direction: Vec3::NEG_Z, irradiance: Vec3::splat(e) };
    let (texture, alpha) = ([0.2f32, 0.5, 0.8], 0.25f32);
    // a uniform RGBA texture, straight colour; stored premultiplied by the sampler
    let image = {
        let mut im = Image::from_fn(4, 4, 4, |_, _, c| if c == 3 { alpha } else { texture[c] });
        im.alpha = texforge::image::AlphaMode::Straight;
        im
    };
    let (albedo, specular, ambient, sky) = (0.6f32, 0.3f32, 0.2f32, 0.5f32);
    let e_pi = e / std::f32::consts::PI;
    for mode in [TextureMode::Replace, TextureMode::Decal, TextureMode::Modulate] {
        let mut m = SceneMesh::new(Shape::Plane.mesh("plane"));
        m.albedo = Vec3::splat(albedo);
        m.shading.mode = mode;
        m.shading.specular = Vec3::splat(specular);
        m.shading.ambient = Some(Vec3::splat(ambient));
        m.shading.base = Some(image_slot(&image, Sampler::nearest()));
        let mut s = scene(vec![m], vec![light.clone()], front(2.0));
        s.sky = Vec3::splat(sky);
        let shot = preview::scene(&s, &view(32)).expect("render");
        let got = px(&shot.image, 16, 16);
        let want: Vec<f32> = (0..3)
            .map(|c| {
                let t = texture[c];
                let lit = |m_a: f32, m_d: f32| m_a * sky + m_d * e_pi + specular * e_pi;
                match mode {
                    TextureMode::Replace => t,
                    TextureMode::Decal => lit(ambient, albedo) * (1.0 - alpha) + t * alpha,
                    // the texture scales ambient and diffuse, never the highlight
                    TextureMode::Modulate => (ambient * sky + e_pi) * t + specular * e_pi,
                }
            })
            .collect();
        for c in 0..3 {
            assert!((got[c] - want[c]).abs() < 1e-5, "{mode:?} channel {c}: {} vs {}", got[c], want[c]);
        }
    }
}

#[test]
fn a_black_modulated_texture_keeps_its_highlight() {
    let black = Image::from_fn(4, 4, 3, |_, _, _| 0.0);
    let mut m = SceneMesh::new(Shape::Sphere.mesh("ball"));
    m.shading.base = Some(image_slot(&black, Sampler::trilinear()));
    m.shading.specular = Vec3::splat(0.5);
    let light = Light::Directional { direction: Vec3::new(0.0, 0.0, -1.0), irradiance: Vec3::splat(3.0) };
    let shot = preview::scene(&scene(vec![m], vec![light], front(2.4)), &view(64)).expect("render");
    // facing the light and the viewer at the centre: the highlight's peak, E / pi x specular
    let want = 0.5 * 3.0 / std::f32::consts::PI;
    let c = px(&shot.image, 32, 32);
    assert!((c[0] - want).abs() < 0.02, "{} vs {want}", c[0]);
    // and away from it the ball is black (no ambient: the sky is black)
    assert!(px(&shot.image, 32, 8)[0] < 1e-3);
}

/// A height field bump-mapped at render time (Blinn 1978, through the
/// surface's own dP/du, dP/dv) shades like the normal map `normal::normals`
/// makes of it with the same world size and height range.
#[test]
fn a_bump_mapped_plane_shades_like_its_normal_map() {
    use texforge::normal::{self, NormalParams, Operator};
    let (w, h) = (32u32, 32u32);
    let heights = Image::from_fn(w, h, 1, |x, y, _| {
        let (u, v) = (f64::from(x) / f64::from(w), f64::from(y) / f64::from(h));
        (0.5 + 0.3 * (std::f64::consts::TAU * 2.0 * u).sin() * (std::f64::consts::TAU * v).cos()) as f32
    });
    let range = 0.15f32;
    // the plane is 2 x 2: a texel is 2 / w wide
    let params = NormalParams { scale: f64::from(range) * f64::from(w) / 2.0, ..NormalParams::new(Operator::Central) };
    let n = normal::normals(&heights, &params);
    let stored = Image::from_fn(w, h, 3, |x, y, c| n.texel(x, y)[c] * 0.5 + 0.5);
    let light = Light::Directional { direction: Vec3::new(0.4, -0.3, -1.0).normalize(), irradiance: Vec3::splat(3.0) };
    let render = |normal_map: Option<TextureSlot>, height_map: Option<HeightMap>| {
        let mut m = SceneMesh::new(Shape::Plane.mesh("plane"));
        m.shading.normal_map = normal_map;
        m.shading.height_map = height_map;
        m.shading.specular = Vec3::splat(0.2);
        preview::scene(&scene(vec![m], vec![light.clone()], front(2.0)), &view(96)).expect("render").image
    };
    let a = render(Some(image_slot(&stored, Sampler::nearest())), None);
    let b =
        render(None, Some(HeightMap { slot: image_slot(&heights, Sampler::nearest()), scale: range, displace: false }));
    let flat = render(None, None);
    let diffs: Vec<f32> = a.data().iter().zip(b.data()).map(|(p, q)| (p - q).abs()).collect();
    let max = diffs.iter().cloned().fold(0f32, f32::max);
    let mean = diffs.iter().sum::<f32>() / diffs.len() as f32;
    eprintln!("bump vs normal map: max {max:e}, mean {mean:e}");
    assert!(max < 1e-4, "{max:e}");
    // the bump shows
    assert!(b.data().iter().zip(flat.data()).any(|(p, q)| (p - q).abs() > 0.05));
}

/// A tangent-space normal tilted east (+u) on the plane: MikkTSpace's
/// tangent is +X there, its bitangent +Y (up the image), so the shading
/// is Blinn-Phong of the tilted world normal; y_down flips the tilt north.
#[test]
fn a_normal_map_tilts_along_the_mikktspace_frame() {
    let tilt = 0.5f32;
    for (stored, y_down, want_n) in [
        ([tilt, 0.0, 1.0], false, Vec3::new(tilt, 0.0, 1.0)),
        ([0.0, tilt, 1.0], false, Vec3::new(0.0, tilt, 1.0)),
        ([0.0, tilt, 1.0], true, Vec3::new(0.0, -tilt, 1.0)),
    ] {
        let m_stored = Vec3::from(stored).normalize();
        let image = Image::from_fn(4, 4, 3, |_, _, c| m_stored[c] * 0.5 + 0.5);
        let mut m = SceneMesh::new(Shape::Plane.mesh("plane"));
        m.shading.normal_map = Some(image_slot(&image, Sampler::nearest()));
        m.shading.y_down = y_down;
        m.shading.specular = Vec3::ZERO;
        m.albedo = Vec3::ONE;
        let l = Vec3::new(0.6, 0.3, 1.0).normalize();
        let light = Light::Directional { direction: -l, irradiance: Vec3::splat(std::f32::consts::PI) };
        let shot = preview::scene(&scene(vec![m], vec![light], front(2.0)), &view(16)).expect("render");
        let want = want_n.normalize().dot(l).max(0.0);
        let got = px(&shot.image, 8, 8)[0];
        assert!((got - want).abs() < 1e-5, "{stored:?} y_down {y_down}: {got} vs {want}");
    }
}

/// The floor baked under a sun and a sky, then previewed from straight
/// above: every pixel is albedo x the light map's bilinear value at the
/// pixel's light-map UV (computed here from the floor's layout).
#[test]
fn a_light_mapped_floor_shows_albedo_times_the_baked_value() {
    use texforge::lightmap::BakeOptions;
    use texforge::scene::{Resolution, Settings};
    let albedo = Vec3::new(0.7, 0.5, 0.3);
    let mut floor = SceneMesh::new(Shape::Floor.mesh("floor"));
    floor.albedo = albedo;
    floor.shading.specular = Vec3::ZERO;
    floor.shading.light_map = Some(LightMap::Bake);
    // a box on it, so the map has a shadow to show
    let mut block = SceneMesh::new(Shape::Cube.mesh("box"));
    block.mesh.transform(glam::Mat4::from_scale_rotation_translation(
        Vec3::splat(2.0),
        glam::Quat::IDENTITY,
        Vec3::new(0.0, 2.0, 0.0),
    ));
    block.bake = false;
    let top = Camera {
        position: DVec3::new(0.0, 20.0, 0.0),
        target: DVec3::ZERO,
        up: DVec3::NEG_Z,
        projection: Projection::Orthographic { height: 20.0 },
        near: 1.0,
        far: 40.0,
    };
    let sun = Light::Directional { direction: Vec3::new(-0.5, -1.0, -0.3).normalize(), irradiance: Vec3::splat(2.0) };
    let mut s = scene(vec![floor, block], vec![sun], top);
    s.sky = Vec3::splat(0.3);
    s.settings = Settings { resolution: Resolution::Fixed(24, 24), samples: 16, bounces: 1, ..Settings::default() };
    preview::bake_light_maps(&mut s, &BakeOptions::default(), &|_| {}).expect("bake");
    let maps = texforge::lightmap::bake(&s, &BakeOptions::default(), &|_| {}).expect("bake again");
    let map = &maps[0].light;
    let n = 80;
    let shot = preview::scene(&s, &SceneView { shadows: true, ..view(n) }).expect("render");
    let bilinear = |u: f64, v: f64, c: usize| {
        let (w, h) = (map.width() as f64, map.height() as f64);
        let (x, y) = (u * w - 0.5, v * h - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let at = |i: f64, j: f64| {
            let (i, j) = (i.clamp(0.0, w - 1.0) as u32, j.clamp(0.0, h - 1.0) as u32);
            f64::from(map.texel(i, j)[c])
        };
        (1.0 - fy) * ((1.0 - fx) * at(x0, y0) + fx * at(x0 + 1.0, y0))
            + fy * ((1.0 - fx) * at(x0, y0 + 1.0) + fx * at(x0 + 1.0, y0 + 1.0))
    };
    let (mut worst, mut checked) = (0f64, 0);
    for y in 0..n {
        for x in 0..n {
            // the pixel centre on the floor: x right, -z up the image; 20 m across
            let wx = (f64::from(x) + 0.5) / f64::from(n) * 20.0 - 10.0;
            let wz = (f64::from(y) + 0.5) / f64::from(n) * 20.0 - 10.0;
            // (the box covers its middle)
            if wx.abs() < 2.1 && wz.abs() < 2.1 {
                continue;
            }
            // Shape::Floor's light-map chart: (x + 10) / 20 into [0.02, 0.98]
            let (u, v) = (0.02 + 0.96 * (wx + 10.0) / 20.0, 0.02 + 0.96 * (wz + 10.0) / 20.0);
            let got = px(&shot.image, x, y);
            for c in 0..3 {
                let want = f64::from(albedo[c]) * bilinear(u, v, c);
                worst = worst.max((f64::from(got[c]) - want).abs() / want.max(1e-3));
            }
            checked += 1;
        }
    }
    eprintln!("{checked} pixels, worst relative difference {worst:e}");
    assert!(checked > 5000);
    assert!(worst < 1e-4, "{worst:e}");
}

/// A sphere whose triangles straddle phi = 0 (its vertices turned half a
/// segment): the spherical mapping per sample keeps the texture's level
/// of detail there; interpolating per-vertex (u, v) smears the whole
/// texture across the seam's triangles (the control, which must show it).
#[test]
fn the_spherical_mapping_does_not_smear_across_its_seam() {
    let stripes = Image::from_fn(64, 32, 3, |x, _, _| ((x / 4) % 2) as f32);
    let mut mesh = Shape::Sphere.mesh("ball");
    let turn = glam::Mat4::from_rotation_y(std::f32::consts::TAU / 96.0 / 2.0);
    mesh.transform(turn);
    // the control's vertex UVs: the mapping at each (turned) vertex
    let per_vertex: Vec<glam::Vec2> = mesh
        .positions
        .iter()
        .map(|p| {
            let phi = (-p.z).atan2(p.x).rem_euclid(std::f32::consts::TAU);
            glam::Vec2::new(phi / std::f32::consts::TAU, p.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI)
        })
        .collect();
    // seen from +X, where phi = 0 runs down the middle of the image
    let side = Camera { position: DVec3::new(5.0, 0.0, 0.0), ..front(2.4) };
    let lod_at_seam = |mapping: Mapping, uvs: Vec<glam::Vec2>| {
        let mut m = SceneMesh::new(texforge::mesh::Mesh { material_uvs: Some(uvs), ..mesh.clone() });
        m.shading.base = Some(image_slot(&stripes, Sampler::trilinear()));
        m.shading.mapping = mapping;
        let v = SceneView { show: Show::Lod, ..view(64) };
        let shot = preview::scene(&scene(vec![m], vec![], side), &v).expect("render");
        // the seam's column, away from the poles: how many pixels read level 3 (green) or coarser
        (16..48).filter(|&y| (31..=33).any(|x| px(&shot.image, x, y)[0] < 0.5)).count()
    };
    let control = lod_at_seam(Mapping::Uv, per_vertex);
    let mapped = lod_at_seam(Mapping::Spherical, mesh.material_uvs.clone().expect("uvs"));
    eprintln!("rows with a coarse level at the seam: per vertex {control}, per sample {mapped}");
    assert!(control > 20, "the control should smear: {control}");
    assert_eq!(mapped, 0);
}

/// A constant height of 1 displaces the unit sphere by `scale`: seen
/// orthographically its silhouette's area is pi (1 + scale)^2.
#[test]
fn displacement_moves_the_silhouette() {
    let one = Image::from_fn(4, 4, 1, |_, _, _| 1.0);
    let scale = 0.25f32;
    let mut m = SceneMesh::new(Shape::Sphere.mesh("ball"));
    m.shading.height_map = Some(HeightMap { slot: image_slot(&one, Sampler::bilinear()), scale, displace: true });
    let n = 200;
    let v = SceneView { tessellation: Some(2), ..view(n) };
    let shot = preview::scene(&scene(vec![m], vec![], front(3.0)), &v).expect("render");
    let covered = shot.raster.covered as f64;
    let area = covered * (3.0 / f64::from(n)).powi(2);
    let want = std::f64::consts::PI * (1.0 + f64::from(scale)).powi(2);
    eprintln!("silhouette {area} vs {want}");
    // (the tessellation is inscribed: slightly less)
    assert!(area < want && area > 0.99 * want, "{area} vs {want}");
}

#[test]
fn the_default_camera_frames_every_vertex() {
    let mut a = SceneMesh::new(Shape::Torus.mesh("torus"));
    a.mesh.transform(glam::Mat4::from_translation(Vec3::new(5.0, 1.0, -3.0)));
    let b = SceneMesh::new(Shape::Cube.mesh("cube"));
    let s = Scene { meshes: vec![a, b], ..Scene::default() };
    let camera = preview::default_camera(&s);
    let vp = camera.view_projection(16.0 / 9.0);
    for m in &s.meshes {
        for p in &m.mesh.positions {
            let c = vp * p.as_dvec3().extend(1.0);
            let ndc = c.truncate() / c.w;
            assert!(ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0 && (0.0..=1.0).contains(&ndc.z), "{p} at {ndc}");
        }
    }
}

/// A mirror plane facing the camera reflects the view straight back: each
/// pixel is the sky map along +Z, times the reflectance and the gloss map.
#[test]
fn a_mirror_reflects_the_sky_scaled_by_the_gloss_map() {
    use texforge::env::{self, CubeMap, EnvMap, Face};
    let n = 16;
    let faces = Face::ALL
        .iter()
        .map(|&face| {
            Image::from_fn(n, n, 3, |x, y, c| {
                0.5 + 0.5 * env::cube_dir(face, (x as f32 + 0.5) / n as f32, (y as f32 + 0.5) / n as f32)[c]
            })
        })
        .collect();
    let cube = EnvMap::Cube(CubeMap::new(faces).expect("a cube"));
    let gloss = Image::from_fn(4, 4, 1, |_, _, _| 0.25);
    let render = |gloss_map: Option<TextureSlot>| {
        let mut m = SceneMesh::new(Shape::Plane.mesh("mirror"));
        m.albedo = Vec3::ZERO;
        m.shading.specular = Vec3::ZERO;
        m.shading.reflect = Vec3::splat(0.8);
        m.shading.gloss_map = gloss_map;
        let mut s = scene(vec![m], vec![], front(2.0));
        s.sky = Vec3::ONE;
        s.sky_map = Some(cube.clone());
        preview::scene(&s, &view(32)).expect("render").image
    };
    let plain = render(None);
    let glossed = render(Some(image_slot(&gloss, Sampler::nearest())));
    // +Z: the centre of the +Z face, colour (0.5, 0.5, 1)
    for (c, want) in [0.5f32, 0.5, 1.0].into_iter().enumerate() {
        let got = px(&plain, 16, 16)[c];
        assert!((got - 0.8 * want).abs() < 0.02, "channel {c}: {got} vs {}", 0.8 * want);
        let g = px(&glossed, 16, 16)[c];
        assert!((g - 0.25 * got).abs() < 1e-6, "gloss: {g} vs {}", 0.25 * got);
    }
}

/// Gouraud lights the vertices and interpolates: at a vertex it agrees
/// with the per-pixel light, between vertices under a close point light it does not.
#[test]
fn gouraud_agrees_at_the_vertices_and_not_between() {
    let mut m = SceneMesh::new(Shape::Plane.mesh("plane"));
    m.shading.specular = Vec3::ZERO;
    m.albedo = Vec3::ONE;
    // a light close over the middle of one grid cell (the plane's grid is 8 x 8 over [-1, 1])
    let light = Light::Point { position: Vec3::new(0.125, 0.125, 0.2), intensity: Vec3::splat(1.0) };
    let s = scene(vec![m], vec![light], front(2.0));
    // 64 pixels over 2 units: the grid's vertices at pixel corners 0, 8, 16, ...
    let phong = preview::scene(&s, &view(64)).expect("render").image;
    let gouraud = preview::scene(&s, &SceneView { gouraud: true, ..view(64) }).expect("render").image;
    let diff = |x, y| (px(&phong, x, y)[0] - px(&gouraud, x, y)[0]).abs() / px(&phong, x, y)[0];
    // beside a vertex the two meet; under the light (the cell's middle) Gouraud misses the peak
    assert!(diff(40, 40) < 0.1, "{}", diff(40, 40));
    assert!(diff(36, 27) > 0.3, "{}", diff(36, 27));
}
