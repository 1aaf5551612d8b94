//! A scene file's meshes, lights, sky and camera rendered (docs/preview.md):
//! every mesh through the rasterizer with its attributes interpolated
//! perspective-correct, each visible sample shaded by Blinn-Phong per
//! sample (or per vertex, Gouraud) under the scene's lights with shadow
//! rays, its textures looked up with the rasterizer's exact derivatives,
//! the sky as background and in mirror reflections.

use glam::{DVec3, DVec4, Vec3};

use super::{Shot, Show, aniso_colour, lod_colour, pinhole_rays};
use crate::error::{Error, Result};
use crate::lightmap::Tracer;
use crate::raster::{self, Camera, Derivatives, Fragment, Interpolation, Projection, RenderOptions, Shader, Vertex};
use crate::sample::{Kind, Lookup, SampledTexture, Sampler};
use crate::scene::{LightMap, Mapping, Scene, SceneMesh, Texels, TextureMode, TextureSlot};

/// How to render a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneView {
    pub width: u32,
    pub height: u32,
    pub ssaa: u32,
    pub interpolation: Interpolation,
    pub derivatives: Derivatives,
    /// Colour, or the colour texture's level of detail or anisotropy.
    pub show: Show,
    /// Light at the vertices, interpolated (Gouraud), instead of per sample (Phong).
    pub gouraud: bool,
    /// Shadow rays towards point, spot and directional lights.
    pub shadows: bool,
    /// Every texture's filter replaced by this one's (their address modes kept).
    pub filter: Option<Sampler>,
    /// Displacement: each triangle cut into n^2; None: n from the screen (edges about a pixel).
    pub tessellation: Option<u32>,
}

impl Default for SceneView {
    fn default() -> Self {
        SceneView {
            width: 1280,
            height: 720,
            ssaa: 1,
            interpolation: Interpolation::Perspective,
            derivatives: Derivatives::Analytic,
            show: Show::Color,
            gouraud: false,
            shadows: true,
            filter: None,
            tessellation: None,
        }
    }
}

/// The most triangles displacement may make of one mesh.
pub const MAX_TESSELLATED: usize = 1 << 22;
/// The finest displacement tessellation (each triangle into 64^2).
pub const MAX_TESSELLATION: u32 = 64;

/// The background where no sky is given (linear grey).
const GREY: f32 = 0.1;

/// A camera that frames `scene`: its bounding sphere seen from the front,
/// a little right and above (towards (0.45, 0.4, 1)), filling 45 degrees of view.
#[must_use]
pub fn default_camera(scene: &Scene) -> Camera {
    let points = || scene.meshes.iter().flat_map(|m| m.mesh.positions.iter()).map(|p| p.as_dvec3());
    let (lo, hi) = points()
        .fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), p| (lo.min(p), hi.max(p)));
    let centre = if lo.is_finite() { (lo + hi) * 0.5 } else { DVec3::ZERO };
    let radius = points().map(|p| (p - centre).length()).fold(0.0, f64::max).max(1e-3);
    let fov = 45f64;
    let distance = radius / (fov.to_radians() * 0.5).sin() * 1.05;
    Camera {
        position: centre + DVec3::new(0.45, 0.4, 1.0).normalize() * distance,
        target: centre,
        up: DVec3::Y,
        projection: Projection::Perspective { fov_y: fov },
        near: (distance - radius) * 0.5,
        far: distance + 2.0 * radius,
    }
}

/// Bake the light maps that `light_map = "bake"` asks for, in place: each
/// such mesh's map as `texforge lightmap` bakes it with `opts`.
///
/// # Errors
/// As [`crate::lightmap::bake`].
pub fn bake_light_maps(
    scene: &mut Scene,
    opts: &crate::lightmap::BakeOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<()> {
    if !scene.meshes.iter().any(|m| m.shading.light_map == Some(LightMap::Bake)) {
        return Ok(());
    }
    let maps = crate::lightmap::bake(scene, opts, progress)?;
    for m in &mut scene.meshes {
        if m.shading.light_map != Some(LightMap::Bake) {
            continue;
        }
        let map = maps.iter().find(|l| l.name == m.mesh.name).ok_or_else(|| {
            Error::invalid(format!("mesh '{}': light_map = \"bake\" but the mesh is not baked", m.mesh.name))
        })?;
        m.shading.light_map = Some(LightMap::from_image(&map.light)?);
    }
    Ok(())
}

/// The sky as a texture the sampler reads along directions: the map with
/// its mip levels (seamless cube mips, or lat-long mips), times nothing
/// (the scene's `sky` scale is applied at lookup).
///
/// # Errors
/// As [`crate::env::EnvMap::mips`].
pub fn environment(map: &crate::env::EnvMap) -> Result<SampledTexture> {
    use crate::env::{EnvMap, Layout};
    match map {
        EnvMap::Cube(_) => SampledTexture::new(&crate::env::to_texture(map.mips()?, Layout::Cube)),
        EnvMap::Panorama { projection, .. } => {
            SampledTexture::new(&crate::env::to_texture(map.mips()?, Layout::Panorama(*projection)))?
                .into_panorama(*projection)
        }
    }
}

/// Attributes per vertex: world position (0..3), world normal (3..6),
/// material UV (6..8), light-map UV (8..10), tangent and sign (10..14),
/// object-space position (14..17) and normal (17..20), and the Gouraud
/// light: diffuse (20..23) and specular (23..26) before the material.
const ATTRS: usize = 26;

type Attrs = [f64; ATTRS];
/// Vertices with their attributes, and triangles.
type Geometry = (Vec<Attrs>, Vec<[u32; 3]>);

/// `scene` seen by its camera (or [`default_camera`]) as `view` asks.
///
/// # Errors
/// `Error::Parameter` from the view's sizes, the camera or a sampler;
/// `Error::InvalidInput` for a light map still to bake
/// ([`bake_light_maps`]), a texture its sampler cannot read, or
/// displacement past [`MAX_TESSELLATED`] triangles.
pub fn scene(scene: &Scene, view: &SceneView) -> Result<Shot> {
    let opts = RenderOptions {
        width: view.width,
        height: view.height,
        ssaa: view.ssaa,
        cull_back: false,
        interpolation: view.interpolation,
        derivatives: view.derivatives,
    };
    opts.check()?;
    if let Some(s) = &view.filter {
        s.check()?;
    }
    if let Some(n) = view.tessellation
        && !(1..=MAX_TESSELLATION).contains(&n)
    {
        return Err(Error::parameter("tessellation", format!("in [1, {MAX_TESSELLATION}]"), n));
    }
    let camera = scene.camera.unwrap_or_else(|| default_camera(scene));
    camera.check()?;
    let size = (f64::from(view.width), f64::from(view.height));
    let vp = camera.view_projection(size.0 / size.1);
    let environment = scene.sky_map.as_ref().map(environment).transpose()?;
    let env_sampler =
        Sampler { footprint: crate::sample::Footprint::Aniso, max_anisotropy: 16.0, ..Sampler::default() };
    let env = environment.as_ref().map(|t| t.lookup(&env_sampler)).transpose()?;
    let looks = scene.meshes.iter().map(|m| Look::new(m, view.filter.as_ref())).collect::<Result<Vec<_>>>()?;
    let ambient = ambient(scene, env.clone());

    // the meshes' vertices (displaced ones tessellated), their triangles and where each mesh's begin
    let mut world: Vec<[f64; ATTRS]> = vec![];
    let mut triangles: Vec<[u32; 3]> = vec![];
    let mut first = vec![];
    let mut vertex_mesh = vec![];
    for (mi, (m, look)) in scene.meshes.iter().zip(&looks).enumerate() {
        first.push(triangles.len() as u32);
        let base = world.len() as u32;
        let (v, t) = mesh_vertices(m, look, &vp, size, view.tessellation)?;
        vertex_mesh.resize(vertex_mesh.len() + v.len(), mi);
        world.extend(v);
        triangles.extend(t.iter().map(|t| t.map(|i| i + base)));
    }
    // (no lights, no shadow rays: the tree would go unused)
    let tracer = (view.shadows && !scene.lights.is_empty()).then(|| {
        let tris: Vec<[Vec3; 3]> =
            triangles.iter().map(|t| t.map(|i| DVec3::from_slice(&world[i as usize][0..3]).as_vec3())).collect();
        Tracer::new(&tris)
    });
    let radius = {
        let (lo, hi) =
            world.iter().fold((DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)), |(lo, hi), a| {
                let p = DVec3::from_slice(&a[0..3]);
                (lo.min(p), hi.max(p))
            });
        if lo.is_finite() { (hi - lo).length() * 0.5 } else { 1.0 }
    };
    let mut shader = SceneShader {
        scene,
        looks,
        first,
        camera,
        env,
        ambient,
        tracer,
        offset: 1e-4 * radius.max(1e-6),
        show: view.show,
        gouraud: view.gouraud,
        rays: pinhole_rays(&camera, size),
        stats: std::sync::Mutex::new(crate::sample::Stats::default()),
    };
    if view.gouraud {
        // light at the vertices, from their normals (a normal map is not seen: it is per sample)
        for (a, &mi) in world.iter_mut().zip(&vertex_mesh) {
            let m = &scene.meshes[mi];
            let p = DVec3::from_slice(&a[0..3]);
            let n = DVec3::from_slice(&a[3..6]).normalize_or_zero();
            let e = shader.eye_dir(p);
            let n = if n.dot(e) > 0.0 && m.two_sided { -n } else { n };
            let (d, s) = shader.light(p, n, n, e, m.shading.shininess);
            a[20..23].copy_from_slice(&d.to_array());
            a[23..26].copy_from_slice(&s.to_array());
        }
    }
    let vertices: Vec<Vertex<ATTRS>> =
        world.iter().map(|a| Vertex { clip: (vp * DVec4::new(a[0], a[1], a[2], 1.0)).to_array(), attrs: *a }).collect();
    let (image, raster) = raster::render_opaque(&vertices, &triangles, &opts, &shader)?;
    let lookups = *shader.stats.get_mut().map_err(|_| Error::invalid("a preview tile failed"))?;
    Ok(Shot { image, raster, lookups })
}

/// The mean sky radiance (the ambient light): the constant sky, or the
/// map's mean over the sphere from 1024 directions spread evenly (a
/// Fibonacci lattice), each a wide lookup.
fn ambient(scene: &Scene, env: Option<Lookup<'_>>) -> DVec3 {
    let sky = scene.sky.as_dvec3();
    let Some(mut env) = env else { return sky };
    let n = 1024;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut sum = DVec3::ZERO;
    for i in 0..n {
        let y = 1.0 - (2.0 * f64::from(i) + 1.0) / f64::from(n);
        let r = (1.0 - y * y).sqrt();
        let phi = golden * f64::from(i);
        let d = DVec3::new(r * phi.cos(), y, r * phi.sin());
        // a footprint of about the lattice's spacing
        let (t, b) = d.any_orthonormal_pair();
        let w = 2.0 / f64::from(n).sqrt();
        let c = env.sample_dir(d.as_vec3().to_array(), (t * w).as_vec3().to_array(), (b * w).as_vec3().to_array());
        sum += DVec3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]));
    }
    sum / f64::from(n) * sky
}

/// A mesh's textures as lookups, and what shading needs of its material.
struct Look<'a> {
    base: Option<Slot<'a>>,
    normal: Option<Slot<'a>>,
    height: Option<(Slot<'a>, f64, bool)>,
    gloss: Option<Slot<'a>>,
    light: Option<Slot<'a>>,
}

/// A texture slot ready to look up.
#[derive(Clone)]
enum Slot<'a> {
    Image(Lookup<'a>, [f64; 2]),
    Checker { cells: f64, colours: [DVec3; 2] },
    Marble { scale: f64, colours: [DVec3; 2] },
}

impl<'a> Slot<'a> {
    fn new(slot: &'a TextureSlot, filter: Option<&Sampler>) -> Result<Slot<'a>> {
        Ok(match &slot.texels {
            Texels::Image(t) => {
                let sampler = match filter {
                    Some(f) => Sampler { address_u: slot.sampler.address_u, address_v: slot.sampler.address_v, ..*f },
                    None => slot.sampler,
                };
                if t.kind() != Kind::Plane {
                    return Err(Error::invalid("a material texture is a 2-D texture, not a cube map or panorama"));
                }
                Slot::Image(t.lookup(&sampler)?, [1.0 / f64::from(t.width()), 1.0 / f64::from(t.height())])
            }
            Texels::Checker { cells, colours } => {
                Slot::Checker { cells: f64::from(*cells), colours: colours.map(|c| c.as_dvec3()) }
            }
            Texels::Marble { scale, colours } => {
                Slot::Marble { scale: f64::from(*scale), colours: colours.map(|c| c.as_dvec3()) }
            }
        })
    }

    /// The texture at `at` (premultiplied RGBA).
    fn sample(&mut self, at: &Coords) -> [f64; 4] {
        match self {
            Slot::Image(l, _) => {
                let f = |d: [f64; 2]| d.map(|v| v as f32);
                l.sample(at.uv, f(at.duv[0]), f(at.duv[1])).map(f64::from)
            }
            Slot::Checker { cells, colours } => {
                let c = checker(*cells, at.uv, at.duv, colours);
                [c.x, c.y, c.z, 1.0]
            }
            Slot::Marble { scale, colours } => {
                let c = marble(*scale, at.object, at.object_width, colours);
                [c.x, c.y, c.z, 1.0]
            }
        }
    }
}

impl<'a> Look<'a> {
    fn new(m: &'a SceneMesh, filter: Option<&Sampler>) -> Result<Look<'a>> {
        let s = &m.shading;
        let slot = |t: &'a Option<TextureSlot>| t.as_ref().map(|t| Slot::new(t, filter)).transpose();
        let light = match &s.light_map {
            None => None,
            // (the light map keeps its own filter: it is lighting, not a material texture)
            Some(LightMap::Texture(t)) => Some(Slot::new(t, None)?),
            Some(LightMap::Bake) => {
                return Err(Error::invalid(format!(
                    "mesh '{}': its light map is still to bake (preview::bake_light_maps)",
                    m.mesh.name
                )));
            }
        };
        let height = match &s.height_map {
            None => None,
            Some(h) => Some((Slot::new(&h.slot, filter)?, f64::from(h.scale), h.displace)),
        };
        Ok(Look { base: slot(&s.base)?, normal: slot(&s.normal_map)?, height, gloss: slot(&s.gloss_map)?, light })
    }

    fn clone_lookups(&self) -> Look<'a> {
        Look {
            base: self.base.clone(),
            normal: self.normal.clone(),
            height: self.height.clone(),
            gloss: self.gloss.clone(),
            light: self.light.clone(),
        }
    }
}

/// Where a sample reads a material texture: (u, v) and its derivatives per
/// sample step, and the object-space position with the footprint's width (solid textures).
struct Coords {
    uv: [f64; 2],
    duv: [[f64; 2]; 2],
    object: DVec3,
    object_width: f64,
}

/// The generated (u, v) of object-space point `p` (normal `n` for the cube's face).
fn mapped(mapping: Mapping, p: DVec3, n: DVec3) -> [f64; 2] {
    let phi = || (-p.z).atan2(p.x).rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU;
    match mapping {
        Mapping::Uv | Mapping::Planar => [(p.x + 1.0) * 0.5, (1.0 - p.y) * 0.5],
        Mapping::Cylindrical => [phi(), (1.0 - p.y) * 0.5],
        Mapping::Spherical => {
            let r = p.length();
            let theta = if r > 0.0 { (p.y / r).clamp(-1.0, 1.0).acos() } else { 0.0 };
            [phi(), theta / std::f64::consts::PI]
        }
        Mapping::Cube => {
            let a = n.abs();
            // the face's right and up seen from outside, as mesh::Shape::Cube's faces
            let (r, u) = if a.x >= a.y && a.x >= a.z {
                if n.x > 0.0 { (DVec3::NEG_Z, DVec3::Y) } else { (DVec3::Z, DVec3::Y) }
            } else if a.y >= a.z {
                if n.y > 0.0 { (DVec3::X, DVec3::NEG_Z) } else { (DVec3::X, DVec3::Z) }
            } else if n.z > 0.0 {
                (DVec3::X, DVec3::Y)
            } else {
                (DVec3::NEG_X, DVec3::Y)
            };
            [(p.dot(r) + 1.0) * 0.5, (1.0 - p.dot(u)) * 0.5]
        }
    }
}

/// The box-filtered checkerboard: parity of floor(cells u) + floor(cells v)
/// as the product of two square waves, each averaged exactly over the
/// footprint's bounding box (the integral of a square wave is a triangle wave).
fn checker(cells: f64, uv: [f64; 2], duv: [[f64; 2]; 2], colours: &[DVec3; 2]) -> DVec3 {
    // the wave of period 2 in x (+1 where floor x is even), averaged over [x - w, x + w]
    let wave = |x: f64, w: f64| {
        let tri = |x: f64| {
            let f = (x * 0.5).rem_euclid(1.0);
            2.0 * f.min(1.0 - f)
        };
        if w < 1e-9 { if x.rem_euclid(2.0) < 1.0 { 1.0 } else { -1.0 } } else { (tri(x + w) - tri(x - w)) / (2.0 * w) }
    };
    let w = |k: usize| 0.5 * cells * (duv[0][k].abs() + duv[1][k].abs());
    let q = wave(cells * uv[0], w(0)) * wave(cells * uv[1], w(1));
    colours[0] * (0.5 + 0.5 * q) + colours[1] * (0.5 - 0.5 * q)
}

/// Perlin's marble: veins where sin(2 pi s x + 6 turbulence(s p)) is near
/// zero, turbulence the sum of |noise| over octaves finer by 2 each, cut
/// where an octave's period falls below two footprints `width`.
fn marble(scale: f64, p: DVec3, width: f64, colours: &[DVec3; 2]) -> DVec3 {
    let q = p * scale;
    let mut turbulence = 0.0;
    let mut f = 1.0;
    for _ in 0..8 {
        // the octave's fade: 1 while its period spans 4 footprints, 0 at 2
        let fade = ((1.0 / (f * scale * width.max(1e-12)) - 2.0) / 2.0).clamp(0.0, 1.0);
        if fade == 0.0 {
            break;
        }
        turbulence += fade * noise(q * f).abs() / f;
        f *= 2.0;
    }
    let s = (std::f64::consts::TAU * q.x + 6.0 * turbulence).sin();
    let vein = (1.0 - s.abs()).powi(6);
    colours[0] * (1.0 - vein) + colours[1] * vein
}

/// Perlin's improved gradient noise (2002) in [-1, 1], its permutation from
/// a fixed integer hash (written here: a few lines, the same on every platform).
fn noise(p: DVec3) -> f64 {
    let hash = |x: i64, y: i64, z: i64| -> u64 {
        let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
            ^ (z as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
        h ^= h >> 29;
        h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h ^ (h >> 32)
    };
    let grad = |h: u64, x: f64, y: f64, z: f64| {
        // Perlin's 12 edge directions (of 16, four repeated)
        let h = h & 15;
        let u = if h < 8 { x } else { y };
        let v = if h < 4 {
            y
        } else if h == 12 || h == 14 {
            x
        } else {
            z
        };
        (if h & 1 == 0 { u } else { -u }) + (if h & 2 == 0 { v } else { -v })
    };
    let fade = |t: f64| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    let c = p.floor();
    let (xi, yi, zi) = (c.x as i64, c.y as i64, c.z as i64);
    let f = p - c;
    let (u, v, w) = (fade(f.x), fade(f.y), fade(f.z));
    let lerp = |t: f64, a: f64, b: f64| a + t * (b - a);
    let g = |dx: i64, dy: i64, dz: i64| {
        grad(hash(xi + dx, yi + dy, zi + dz), f.x - dx as f64, f.y - dy as f64, f.z - dz as f64)
    };
    lerp(
        w,
        lerp(v, lerp(u, g(0, 0, 0), g(1, 0, 0)), lerp(u, g(0, 1, 0), g(1, 1, 0))),
        lerp(v, lerp(u, g(0, 0, 1), g(1, 0, 1)), lerp(u, g(0, 1, 1), g(1, 1, 1))),
    )
}

/// A mesh's vertices with their attributes, and its triangles: as they
/// are, or tessellated and displaced along the normal.
fn mesh_vertices(
    m: &SceneMesh,
    look: &Look<'_>,
    vp: &glam::DMat4,
    size: (f64, f64),
    level: Option<u32>,
) -> Result<Geometry> {
    let mesh = &m.mesh;
    let inverse = m.transform.as_dmat4().inverse();
    let normal_to_object = m.transform.as_dmat4().transpose();
    // vertex normals, or (for a mesh without) the area-weighted face normals around each vertex
    let normals: Vec<DVec3> = match &mesh.normals {
        Some(n) => n.iter().map(|n| n.as_dvec3()).collect(),
        None => {
            let mut n = vec![DVec3::ZERO; mesh.positions.len()];
            for t in &mesh.triangles {
                let [a, b, c] = t.map(|i| mesh.positions[i as usize].as_dvec3());
                let g = (b - a).cross(c - a);
                for &i in t {
                    n[i as usize] += g;
                }
            }
            n.iter().map(|n| n.normalize_or_zero()).collect()
        }
    };
    let tangents = mesh.tangents.clone().or_else(|| mesh.mikktspace());
    let attrs: Vec<[f64; ATTRS]> = (0..mesh.positions.len())
        .map(|i| {
            let p = mesh.positions[i].as_dvec3();
            let n = normals[i];
            let mut a = [0.0; ATTRS];
            a[0..3].copy_from_slice(&p.to_array());
            a[3..6].copy_from_slice(&n.to_array());
            if let Some(uv) = &mesh.material_uvs {
                a[6..8].copy_from_slice(&uv[i].as_dvec2().to_array());
            }
            if let Some(uv) = mesh.uvs.get(i) {
                a[8..10].copy_from_slice(&uv.as_dvec2().to_array());
            }
            if let Some(t) = &tangents {
                a[10..14].copy_from_slice(&t[i].as_dvec4().to_array());
            }
            a[14..17].copy_from_slice(&inverse.transform_point3(p).to_array());
            a[17..20].copy_from_slice(&(normal_to_object.transform_vector3(n)).normalize_or_zero().to_array());
            a
        })
        .collect();
    let Some((height, scale, true)) = &look.height else {
        return Ok((attrs, mesh.triangles.clone()));
    };
    let n = match level {
        Some(n) => n,
        None => {
            // the longest edge on screen, in pixels (an edge behind the eye asks for the most)
            let screen = |p: DVec3| {
                let c = *vp * p.extend(1.0);
                (c.w > 1e-9).then(|| ((c.x / c.w + 1.0) * 0.5 * size.0, (1.0 - c.y / c.w) * 0.5 * size.1))
            };
            let mut longest = 0f64;
            for t in &mesh.triangles {
                let s = t.map(|i| screen(mesh.positions[i as usize].as_dvec3()));
                for k in 0..3 {
                    longest = match (s[k], s[(k + 1) % 3]) {
                        (Some(a), Some(b)) => longest.max((a.0 - b.0).hypot(a.1 - b.1)),
                        _ => f64::INFINITY,
                    };
                }
            }
            longest.ceil().clamp(1.0, f64::from(MAX_TESSELLATION)) as u32
        }
    };
    // the budget: fewer cuts rather than too many triangles
    let most = ((MAX_TESSELLATED / mesh.triangles.len().max(1)) as f64).sqrt().floor().max(1.0) as u32;
    let n = n.min(most);
    tessellate(m, attrs, n, height.clone(), *scale)
}

/// Each triangle cut into `n`^2 by its barycentric grid, the new vertices'
/// attributes interpolated (points on an edge from its two ends in index
/// order, so neighbours agree to the bit), then moved along the normal by
/// `scale` times the height map (bilinear at level 0).
fn tessellate(m: &SceneMesh, attrs: Vec<[f64; ATTRS]>, n: u32, mut height: Slot<'_>, scale: f64) -> Result<Geometry> {
    let tris = &m.mesh.triangles;
    if tris.len().saturating_mul((n * n) as usize) > MAX_TESSELLATED {
        return Err(Error::invalid(format!(
            "mesh '{}': displacement would make more than {MAX_TESSELLATED} triangles",
            m.mesh.name
        )));
    }
    let lerp = |a: &[f64; ATTRS], b: &[f64; ATTRS], t: f64| -> [f64; ATTRS] {
        std::array::from_fn(|k| a[k] + t * (b[k] - a[k]))
    };
    let mut out = Vec::with_capacity(tris.len() * ((n + 1) * (n + 2) / 2) as usize);
    let mut triangles = Vec::with_capacity(tris.len() * (n * n) as usize);
    let nf = f64::from(n);
    for t in tris {
        let corner = t.map(|i| &attrs[i as usize]);
        // row i (0..=n) from corner 0 towards corner 1, j (0..=n-i) towards corner 2
        let mut rows = vec![];
        for i in 0..=n {
            let mut row = vec![];
            for j in 0..=(n - i) {
                let k = n - i - j;
                let (b0, b1, b2) = (f64::from(k) / nf, f64::from(i) / nf, f64::from(j) / nf);
                let a = if j == 0 {
                    edge(corner[0], corner[1], t[0], t[1], b1, &lerp)
                } else if k == 0 {
                    edge(corner[1], corner[2], t[1], t[2], b2, &lerp)
                } else if i == 0 {
                    edge(corner[0], corner[2], t[0], t[2], b2, &lerp)
                } else {
                    std::array::from_fn(|q| b0 * corner[0][q] + b1 * corner[1][q] + b2 * corner[2][q])
                };
                row.push(out.len() as u32);
                out.push(a);
            }
            rows.push(row);
        }
        for i in 0..n as usize {
            for j in 0..(n as usize - i) {
                triangles.push([rows[i][j], rows[i + 1][j], rows[i][j + 1]]);
                if j + 1 < n as usize - i {
                    triangles.push([rows[i][j + 1], rows[i + 1][j], rows[i + 1][j + 1]]);
                }
            }
        }
    }
    let mapping = m.shading.mapping;
    let s = f64::from(m.shading.mapping_scale);
    for a in &mut out {
        let object = DVec3::from_slice(&a[14..17]);
        let uv = match mapping {
            Mapping::Uv => [a[6], a[7]],
            g => mapped(g, object, DVec3::from_slice(&a[17..20])).map(|v| v * s),
        };
        let at = Coords { uv, duv: [[0.0; 2]; 2], object, object_width: 0.0 };
        let h = height.sample(&at)[0];
        let nrm = DVec3::from_slice(&a[3..6]).normalize_or_zero();
        let p = DVec3::from_slice(&a[0..3]) + nrm * (scale * h);
        a[0..3].copy_from_slice(&p.to_array());
    }
    Ok((out, triangles))
}

/// The point at `t` along the edge between vertices `ia` and `ib`, taken from the lower index.
fn edge(
    a: &[f64; ATTRS],
    b: &[f64; ATTRS],
    ia: u32,
    ib: u32,
    t: f64,
    lerp: &dyn Fn(&Attrs, &Attrs, f64) -> Attrs,
) -> [f64; ATTRS] {
    if ia <= ib { lerp(a, b, t) } else { lerp(b, a, 1.0 - t) }
}

struct SceneShader<'a> {
    scene: &'a Scene,
    looks: Vec<Look<'a>>,
    /// First triangle of each mesh.
    first: Vec<u32>,
    camera: Camera,
    env: Option<Lookup<'a>>,
    ambient: DVec3,
    tracer: Option<Tracer>,
    /// How far shadow rays start off the surface.
    offset: f64,
    show: Show,
    gouraud: bool,
    rays: [DVec3; 3],
    stats: std::sync::Mutex<crate::sample::Stats>,
}

impl SceneShader<'_> {
    fn mesh_of(&self, triangle: u32) -> usize {
        self.first.partition_point(|&f| f <= triangle) - 1
    }

    /// The unit direction from the eye to `p`.
    fn eye_dir(&self, p: DVec3) -> DVec3 {
        match self.camera.projection {
            Projection::Perspective { .. } => (p - self.camera.position).normalize_or_zero(),
            Projection::Orthographic { .. } => (self.camera.target - self.camera.position).normalize(),
        }
    }

    /// Diffuse (irradiance / pi, times max(0, n.l)) and specular
    /// (irradiance / pi, times max(0, n.h)^shininess where the geometric
    /// normal `g` faces the light) from every light at `p`, before the material.
    fn light(&self, p: DVec3, n: DVec3, g: DVec3, e: DVec3, shininess: f32) -> (DVec3, DVec3) {
        use crate::scene::Light;
        let mut diffuse = DVec3::ZERO;
        let mut specular = DVec3::ZERO;
        for light in &self.scene.lights {
            // (direction to the light, irradiance on a surface facing it, distance)
            let (l, e_l, dist) = match *light {
                Light::Point { position, intensity } => {
                    let d = position.as_dvec3() - p;
                    let r2 = d.length_squared();
                    (d / r2.sqrt(), intensity.as_dvec3() / r2, r2.sqrt())
                }
                Light::Spot { position, direction, intensity, inner, outer } => {
                    let d = position.as_dvec3() - p;
                    let r2 = d.length_squared();
                    let l = d / r2.sqrt();
                    let f = crate::lightmap::spot_falloff(-(l.dot(direction.as_dvec3())) as f32, inner, outer);
                    (l, intensity.as_dvec3() * f64::from(f) / r2, r2.sqrt())
                }
                Light::Directional { direction, irradiance } => {
                    (-direction.as_dvec3(), irradiance.as_dvec3(), f64::INFINITY)
                }
                Light::Rect { corner, edge_u, edge_v, radiance, two_sided } => {
                    // a point at the centre with the rectangle's intensity L A cos towards p
                    let c = (corner + 0.5 * (edge_u + edge_v)).as_dvec3();
                    let area = edge_u.cross(edge_v).as_dvec3();
                    let d = c - p;
                    let r2 = d.length_squared();
                    let l = d / r2.sqrt();
                    let cos = -l.dot(area) / area.length().max(1e-30);
                    let cos = if two_sided { cos.abs() } else { cos.max(0.0) };
                    (l, radiance.as_dvec3() * area.length() * cos / r2, r2.sqrt())
                }
            };
            let cos = n.dot(l);
            if cos <= 0.0 || g.dot(l) <= 0.0 || e_l.max_element() <= 0.0 {
                continue;
            }
            if let Some(tracer) = &self.tracer {
                let o = p + g * self.offset;
                let tmax = if dist.is_finite() { (dist * (1.0 - 1e-4)) as f32 } else { f32::MAX };
                if tracer.occluded(o.as_vec3(), l.as_vec3(), tmax) {
                    continue;
                }
            }
            let e_pi = e_l / std::f64::consts::PI;
            diffuse += e_pi * cos;
            let h = (l - e).normalize_or_zero();
            specular += e_pi * n.dot(h).max(0.0).powf(f64::from(shininess));
        }
        (diffuse, specular)
    }

    /// The sky along `d` with derivatives per sample step (a constant sky: its colour).
    fn sky(&self, env: Option<&mut Lookup<'_>>, d: DVec3, dx: DVec3, dy: DVec3) -> DVec3 {
        let sky = self.scene.sky.as_dvec3();
        let Some(env) = env else { return sky };
        let f = |v: DVec3| v.as_vec3().to_array();
        let c = env.sample_dir(f(d), f(dx), f(dy));
        DVec3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2])) * sky
    }

    #[allow(clippy::too_many_lines)]
    fn colour(&self, f: &Fragment<ATTRS>, looks: &mut [Look<'_>], env: Option<&mut Lookup<'_>>) -> [f32; 4] {
        let mi = self.mesh_of(f.triangle);
        let m = &self.scene.meshes[mi];
        let sh = &m.shading;
        let look = &mut looks[mi];
        let (a, ddx, ddy) = (&f.attrs, &f.ddx, &f.ddy);
        let v3 = |a: &[f64; ATTRS], k: usize| DVec3::new(a[k], a[k + 1], a[k + 2]);
        let p = v3(a, 0);
        let e = self.eye_dir(p);
        let mut ng = v3(a, 3).normalize_or_zero();
        // a back face shows its other side
        if !f.front {
            ng = -ng;
        }
        // texture coordinates and their derivatives
        let object = v3(a, 14);
        let on = v3(a, 17);
        let (dpo_dx, dpo_dy) = (v3(ddx, 14), v3(ddy, 14));
        let s = f64::from(sh.mapping_scale);
        let coords = match sh.mapping {
            Mapping::Uv => Coords {
                uv: [a[6], a[7]],
                duv: [[ddx[6], ddx[7]], [ddy[6], ddy[7]]],
                object,
                object_width: dpo_dx.length().max(dpo_dy.length()),
            },
            g => {
                let uv = mapped(g, object, on).map(|v| v * s);
                let periodic = matches!(g, Mapping::Cylindrical | Mapping::Spherical);
                let d = |dp: DVec3| {
                    let o = mapped(g, object + dp, on).map(|v| v * s);
                    let mut du = o[0] - uv[0];
                    if periodic {
                        // across the seam the short way round
                        du = (du / s + 0.5).rem_euclid(1.0) * s - 0.5 * s;
                    }
                    [du, o[1] - uv[1]]
                };
                Coords { uv, duv: [d(dpo_dx), d(dpo_dy)], object, object_width: dpo_dx.length().max(dpo_dy.length()) }
            }
        };
        match self.show {
            Show::Color => {}
            Show::Lod | Show::Aniso => {
                let Some(Slot::Image(l, texel)) = &look.base else { return [GREY, GREY, GREY, 1.0] };
                let q = |d: [f64; 2]| d.map(|v| v as f32);
                if self.show == Show::Lod {
                    return lod_colour(l.lambda(q(coords.duv[0]), q(coords.duv[1])).max(0.0));
                }
                let len = |d: [f64; 2]| (d[0] / texel[0]).hypot(d[1] / texel[1]);
                let (x, y) = (len(coords.duv[0]), len(coords.duv[1]));
                return aniso_colour(if x.min(y) > 0.0 { x.max(y) / x.min(y) } else { f64::INFINITY });
            }
        }
        // the surface's derivatives along u and v, from the screen derivatives
        // of position and (u, v): [dP/dx dP/dy] = [dP/du dP/dv] J
        let (dp_dx, dp_dy) = (v3(ddx, 0), v3(ddy, 0));
        let frame = || {
            let [[ux, vx], [uy, vy]] = coords.duv;
            let det = ux * vy - vx * uy;
            (det.abs() > 1e-300).then(|| ((dp_dx * vy - dp_dy * vx) / det, (dp_dy * ux - dp_dx * uy) / det))
        };
        let mut n = ng;
        if let Some(slot) = &mut look.normal {
            let c = slot.sample(&coords);
            let y = if sh.y_down { -1.0 } else { 1.0 };
            let t_map = DVec3::new(2.0 * c[0] - 1.0, y * (2.0 * c[1] - 1.0), 2.0 * c[2] - 1.0);
            // glTF: the mesh's (or MikkTSpace's) tangent and B = w (N x T); a generated mapping: the derivative frame
            let tb = if sh.mapping == Mapping::Uv && m.mesh.material_uvs.is_some() {
                let t = v3(a, 10);
                let t = if f.front { t } else { -t };
                Some((t, a[13].signum() * ng.cross(t)))
            } else {
                frame().map(|(pu, pv)| (pu.normalize_or_zero(), -pv.normalize_or_zero()))
            };
            if let Some((t, b)) = tb {
                n = (t_map.x * t + t_map.y * b + t_map.z * ng).try_normalize().unwrap_or(ng);
            }
        } else if let Some((slot, scale, _)) = &mut look.height {
            // Blinn 1978: P' = P + H N, N' = Pu x Pv + Hu (N x Pv) + Hv (Pu x N), turned to N's side
            if let (Some((pu, pv)), Slot::Image(_, texel)) = (frame(), &*slot) {
                let texel = *texel;
                let mut at = |du: f64, dv: f64| {
                    let c = Coords {
                        uv: [coords.uv[0] + du, coords.uv[1] + dv],
                        duv: coords.duv,
                        object,
                        object_width: 0.0,
                    };
                    slot.sample(&c)[0]
                };
                let hu = (at(texel[0], 0.0) - at(-texel[0], 0.0)) / (2.0 * texel[0]) * *scale;
                let hv = (at(0.0, texel[1]) - at(0.0, -texel[1])) / (2.0 * texel[1]) * *scale;
                // (Pu x Pv is the flat triangle's: the smooth normal N takes its place, at its length)
                let n0 = pu.cross(pv);
                let side = if n0.dot(ng) < 0.0 { -1.0 } else { 1.0 };
                let bumped = side * (ng * n0.length() * side + hu * ng.cross(pv) + hv * pu.cross(ng));
                n = bumped.try_normalize().unwrap_or(ng);
            }
        }
        let gloss = look.gloss.as_mut().map_or(1.0, |g| g.sample(&coords)[0]);
        let texel = look.base.as_mut().map(|b| b.sample(&coords));
        // the texture's straight colour and alpha
        let (ct, at) = match texel {
            Some(c) if c[3] > 0.0 => (DVec3::new(c[0], c[1], c[2]) / c[3], c[3]),
            Some(_) => (DVec3::ZERO, 0.0),
            None => (DVec3::ONE, 1.0),
        };
        if sh.mode == TextureMode::Replace && texel.is_some() {
            return [ct.x as f32, ct.y as f32, ct.z as f32, 1.0];
        }
        let (diffuse_light, specular_light) =
            if self.gouraud { (v3(a, 20), v3(a, 23)) } else { self.light(p, n, ng, e, sh.shininess) };
        let albedo = m.albedo.as_dvec3();
        // modulate: the texture is the diffuse colour (the baker's albedo) and scales the ambient one
        let modulated = sh.mode == TextureMode::Modulate && texel.is_some();
        let m_d = if modulated { ct } else { albedo };
        let m_a = match sh.ambient {
            Some(c) if modulated => c.as_dvec3() * ct,
            Some(c) => c.as_dvec3(),
            None => m_d,
        };
        let diffuse = match &mut look.light {
            // a light map holds all the diffuse light (direct, bounced, sky): irradiance / pi
            Some(lm) => {
                let c = lm.sample(&Coords {
                    uv: [a[8], a[9]],
                    duv: [[ddx[8], ddx[9]], [ddy[8], ddy[9]]],
                    object,
                    object_width: 0.0,
                });
                m_d * DVec3::new(c[0], c[1], c[2])
            }
            None => m_a * self.ambient + m_d * diffuse_light,
        };
        let specular = sh.specular.as_dvec3() * specular_light * gloss;
        let mut c = diffuse + specular;
        if sh.mode == TextureMode::Decal && texel.is_some() {
            c = c * (1.0 - at) + ct * at;
        }
        if sh.reflect.max_element() > 0.0 {
            let reflect = |e: DVec3, n: DVec3| e - 2.0 * n.dot(e) * n;
            let r = reflect(e, n);
            let step = |d: &[f64; ATTRS]| {
                let (pd, nd) = (p + v3(d, 0), (v3(a, 3) + v3(d, 3)).normalize_or_zero());
                let nd = if f.front { nd } else { -nd };
                reflect(self.eye_dir(pd), nd + (n - ng)) - r
            };
            c += sh.reflect.as_dvec3() * gloss * self.sky(env, r, step(ddx), step(ddy));
        }
        [c.x as f32, c.y as f32, c.z as f32, 1.0]
    }
}

impl Shader<ATTRS> for SceneShader<'_> {
    fn shade(&self, fragments: &[Fragment<ATTRS>], out: &mut [[f32; 4]]) {
        let mut looks: Vec<Look<'_>> = self.looks.iter().map(Look::clone_lookups).collect();
        let mut env = self.env.clone();
        for (f, o) in fragments.iter().zip(out) {
            *o = self.colour(f, &mut looks, env.as_mut());
        }
        let mut total = crate::sample::Stats::default();
        let lookups = looks.iter().flat_map(|l| {
            [l.base.as_ref(), l.normal.as_ref(), l.height.as_ref().map(|h| &h.0), l.gloss.as_ref(), l.light.as_ref()]
        });
        for slot in lookups.flatten() {
            if let Slot::Image(l, _) = slot {
                total.samples += l.stats().samples;
                total.nonfinite += l.stats().nonfinite;
            }
        }
        if let Ok(mut s) = self.stats.lock() {
            s.samples += total.samples;
            s.nonfinite += total.nonfinite;
        }
    }

    fn background(&self, x: f64, y: f64) -> [f32; 4] {
        if self.scene.sky_map.is_none() && self.scene.sky.max_element() <= 0.0 {
            return [GREY, GREY, GREY, 1.0];
        }
        let mut env = self.env.clone();
        let (d, dx, dy) = match self.camera.projection {
            Projection::Perspective { .. } => {
                let at = |x: f64, y: f64| (self.rays[0] + x * self.rays[1] + y * self.rays[2]).normalize();
                let d = at(x, y);
                (d, at(x + 1.0, y) - d, at(x, y + 1.0) - d)
            }
            Projection::Orthographic { .. } => {
                ((self.camera.target - self.camera.position).normalize(), DVec3::ZERO, DVec3::ZERO)
            }
        };
        let c = self.sky(env.as_mut(), d, dx, dy);
        [c.x as f32, c.y as f32, c.z as f32, 1.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Shape;

    /// The generated mappings are the built-in shapes' own parameterizations.
    #[test]
    fn generated_mappings_give_the_shapes_own_uvs() {
        for (shape, mapping) in [
            (Shape::Plane, Mapping::Planar),
            (Shape::Cube, Mapping::Cube),
            (Shape::Sphere, Mapping::Spherical),
            (Shape::Cylinder, Mapping::Cylindrical),
        ] {
            let m = shape.mesh("m");
            let (uv, n) = (m.material_uvs.as_ref().unwrap(), m.normals.as_ref().unwrap());
            let mut checked = 0;
            for (i, p) in m.positions.iter().enumerate() {
                let (p, nn) = (p.as_dvec3(), n[i].as_dvec3());
                // the cylinder's caps are planar, not cylindrical; the seam's u = 1 is u = 0; poles have no phi
                let on_side = shape != Shape::Cylinder || nn.y.abs() < 0.5;
                if !on_side || uv[i].x == 1.0 || (shape == Shape::Sphere && p.y.abs() > 0.9999) {
                    continue;
                }
                let got = mapped(mapping, p, nn);
                let want = uv[i].as_dvec2();
                assert!(
                    (got[0] - want.x).abs() < 1e-5 && (got[1] - want.y).abs() < 1e-5,
                    "{shape:?} vertex {i} at {p}: {got:?} vs {want}"
                );
                checked += 1;
            }
            assert!(checked > 20, "{shape:?}");
        }
    }

    /// The box-filtered checker against the average of a fine grid of point samples.
    #[test]
    fn the_filtered_checker_is_the_footprint_average() {
        let colours = [DVec3::ONE, DVec3::ZERO];
        let cases = [([0.13, 0.71], [0.3, 0.05]), ([2.5, -1.25], [0.01, 0.9]), ([0.0, 0.0], [1.7, 2.3])];
        for (uv, w) in cases {
            let duv = [[w[0], 0.0], [0.0, w[1]]];
            let got = checker(4.0, uv, duv, &colours).x;
            let n = 2000;
            let mut sum = 0.0;
            for i in 0..n {
                for j in 0..n {
                    let u = uv[0] + w[0] * ((f64::from(i) + 0.5) / f64::from(n) - 0.5);
                    let v = uv[1] + w[1] * ((f64::from(j) + 0.5) / f64::from(n) - 0.5);
                    let even = ((4.0 * u).floor() + (4.0 * v).floor()).rem_euclid(2.0) == 0.0;
                    sum += if even { 1.0 } else { 0.0 };
                }
            }
            let want = sum / f64::from(n * n);
            assert!((got - want).abs() < 2e-3, "{uv:?} {w:?}: {got} vs {want}");
        }
        // a point sample is the parity itself
        assert_eq!(checker(4.0, [0.1, 0.1], [[0.0; 2]; 2], &colours), DVec3::ONE);
        assert_eq!(checker(4.0, [0.3, 0.1], [[0.0; 2]; 2], &colours), DVec3::ZERO);
    }

    #[test]
    fn marble_noise_is_bounded_and_fades_its_octaves_with_the_footprint() {
        let mut worst = 0f64;
        for i in 0..5000 {
            let t = f64::from(i);
            let p = DVec3::new((t * 0.37).sin() * 9.0, (t * 0.11).cos() * 7.0, t * 0.013);
            worst = worst.max(noise(p).abs());
        }
        assert!(worst <= 1.0 && worst > 0.5, "{worst}");
        // on lattice points the gradient noise is zero
        assert_eq!(noise(DVec3::new(3.0, -2.0, 7.0)), 0.0);
        let colours = [DVec3::ONE, DVec3::ZERO];
        // a footprint wider than every octave: the plain sine veins
        let p = DVec3::new(0.3, 0.2, 0.1);
        let s = (std::f64::consts::TAU * 0.3 * 2.0).sin();
        let plain = DVec3::ONE * (1.0 - (1.0 - s.abs()).powi(6));
        assert!((marble(2.0, p, 10.0, &colours) - plain).length() < 1e-12);
        assert!((marble(2.0, p, 1e-4, &colours) - plain).length() > 1e-3);
    }
}
