//! The light-map scene: meshes with materials, lights, a sky and bake
//! settings, read from a TOML file (serde, unknown keys refused with their
//! name and line) or built in code.
//!
//! Units: positions in scene units; point and spot intensity in W/sr;
//! directional irradiance in W/m^2 on a surface facing the light; rectangle
//! lights, emissive meshes and the sky in radiance, W/(m^2 sr). Colours are
//! `[r, g, b]` or one number for grey.

use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::{EulerRot, Mat4, Quat, Vec2, Vec3};
use serde::Deserialize;

use crate::error::{Error, Result, ResultExt};
use crate::image::Image;
use crate::mesh::material::{self, FileMaterials, Needs, Wrap};
use crate::mesh::unwrap::{UnwrapOptions, UnwrapReport, unwrap_ordered};
use crate::mesh::{self, Mesh, UvSet};

/// A light source that is not geometry (rectangle lights do not cast
/// shadows or block rays; make a visible lamp an emissive mesh).
#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    /// Isotropic point light of `intensity` W/sr.
    Point { position: Vec3, intensity: Vec3 },
    /// Point light aimed along `direction` (unit): full intensity within
    /// `inner` radians of the axis, smoothstep falloff in cos to 0 at `outer`.
    Spot { position: Vec3, direction: Vec3, intensity: Vec3, inner: f32, outer: f32 },
    /// Parallel light travelling along `direction` (unit), with `irradiance`
    /// on a surface facing it.
    Directional { direction: Vec3, irradiance: Vec3 },
    /// Parallelogram `corner + s edge_u + t edge_v` (s, t in [0, 1]) of
    /// constant `radiance`, emitting on the side of `edge_u x edge_v`
    /// (both sides when `two_sided`).
    Rect { corner: Vec3, edge_u: Vec3, edge_v: Vec3, radiance: Vec3, two_sided: bool },
}

/// A mesh in the scene, with its material and bake choices.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneMesh {
    pub mesh: Mesh,
    /// Diffuse reflectance, each channel in [0, 1].
    pub albedo: Vec3,
    /// Diffuse reflectance from a colour texture at the material UVs (linear,
    /// repeat, bilinear), instead of `albedo`.
    pub albedo_texture: Option<Image>,
    /// Emitted radiance from the front side (both sides when `two_sided`).
    pub emission: Vec3,
    /// Both sides are fronts (thin walls, leaves); otherwise back faces are
    /// black and mark light-map texels that see them as invalid.
    pub two_sided: bool,
    /// Whether this mesh gets a light map (otherwise it only occludes / bounces / emits).
    pub bake: bool,
    /// Light-map width x height; None: from the settings.
    pub resolution: Option<(u32, u32)>,
    /// Set when the light-map UVs were generated ([`SceneOptions::unwrap`]).
    pub unwrapped: Option<UnwrapReport>,
    /// The mesh file's own materials per triangle (glTF), with the scene's
    /// `albedo` / `emission` already put in their place where given; None:
    /// `albedo`, `albedo_texture` and `emission` above hold for every triangle.
    pub materials: Option<FileMaterials>,
}

/// Choices made when loading a scene file.
#[derive(Debug, Clone, Copy, Default)]
pub struct SceneOptions {
    /// Generate light-map UVs for meshes without them, with this many texels
    /// between charts (None: such meshes are an error).
    pub unwrap: Option<u32>,
    /// How texture inputs (the sky, albedo and emission textures) are read:
    /// limits, NaN / Inf policy, colour-space override.
    pub read: crate::io::ReadOptions,
}

/// How to bake.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Light-map size for meshes without their own resolution.
    pub resolution: Resolution,
    /// Sample points (and hemisphere rays) per texel.
    pub samples: u32,
    /// Indirect bounces after the direct light (0: direct only).
    pub bounces: u32,
    /// Ambient-occlusion ray length; None: a tenth of the scene's bounding-box diagonal.
    pub ao_distance: Option<f32>,
    pub seed: u64,
}

/// The size of a light map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Resolution {
    /// A fixed width x height.
    Fixed(u32, u32),
    /// Square, sized so that one world unit spans about this many texels.
    TexelsPerUnit(f32),
}

impl Default for Settings {
    fn default() -> Self {
        Settings { resolution: Resolution::Fixed(128, 128), samples: 256, bounces: 2, ao_distance: None, seed: 0 }
    }
}

/// Everything the baker needs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scene {
    pub meshes: Vec<SceneMesh>,
    pub lights: Vec<Light>,
    /// Sky radiance for rays that leave the scene: constant, or the scale of `sky_map`.
    pub sky: Vec3,
    /// An environment map (a KTX2 cube map or any single-image layout of `env`) for the sky, times `sky`.
    pub sky_map: Option<crate::env::EnvMap>,
    pub settings: Settings,
}

impl SceneMesh {
    /// A mesh with grey albedo 0.5, no emission, one-sided, baked.
    pub fn new(mesh: Mesh) -> Self {
        SceneMesh {
            mesh,
            albedo: Vec3::splat(0.5),
            albedo_texture: None,
            emission: Vec3::ZERO,
            two_sided: false,
            bake: true,
            resolution: None,
            unwrapped: None,
            materials: None,
        }
    }

    fn material_uv(&self, t: usize, b: [f32; 3]) -> Vec2 {
        let Some(uv) = &self.mesh.material_uvs else { return Vec2::ZERO };
        let [p, q, r] = self.mesh.triangles[t].map(|i| uv[i as usize]);
        p * b[0] + q * b[1] + r * b[2]
    }

    /// Diffuse albedo at barycentrics `b` of triangle `t` of this mesh: the
    /// scene's `albedo_texture` (repeat, bilinear), else the file's material,
    /// else `albedo`.
    pub fn albedo_at(&self, t: usize, b: [f32; 3]) -> Vec3 {
        if let Some(tex) = &self.albedo_texture {
            return material::sample(tex, [Wrap::Repeat; 2], false, self.material_uv(t, b));
        }
        match &self.materials {
            Some(f) => f.materials[f.of_triangle[t] as usize].albedo(self.material_uv(t, b)),
            None => self.albedo,
        }
    }

    /// Emitted radiance at barycentrics `b` of triangle `t`: the file's material
    /// where the scene gives no `emission`, else `emission`.
    pub fn emission_at(&self, t: usize, b: [f32; 3]) -> Vec3 {
        match &self.materials {
            Some(f) => f.materials[f.of_triangle[t] as usize].emission(self.material_uv(t, b)),
            None => self.emission,
        }
    }
}

impl Scene {
    /// Read and resolve a scene file; mesh paths are relative to its folder.
    pub fn load(path: &Path) -> Result<Scene> {
        Scene::load_with(path, &SceneOptions::default())
    }

    /// [`Scene::load`] with options.
    pub fn load_with(path: &Path, opts: &SceneOptions) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io(e).at(path))?;
        Scene::parse_with(&text, path, opts)
    }

    /// Parse scene TOML `text`; `path` names it in errors and anchors relative mesh paths.
    pub fn parse(text: &str, path: &Path) -> Result<Scene> {
        Scene::parse_with(text, path, &SceneOptions::default())
    }

    /// [`Scene::parse`] with options.
    pub fn parse_with(text: &str, path: &Path, opts: &SceneOptions) -> Result<Scene> {
        let file: SceneFile = toml::from_str(text).map_err(|e| {
            let at = e.span().map(|s| format!("line {}: ", line_of(text, s))).unwrap_or_default();
            Error::invalid(format!("{at}{}", e.message().trim())).at(path)
        })?;
        let base = path.parent().unwrap_or(Path::new("")).to_path_buf();
        file.resolve(path, text, &base, opts)
    }
}

fn line_of(text: &str, span: Range<usize>) -> usize {
    text.as_bytes()[..span.start.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// A colour: `[r, g, b]` or one number for all three channels.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rgb(Vec3);

impl<'de> Deserialize<'de> for Rgb {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Rgb;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a colour: [r, g, b] or one number")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<Rgb, E> {
                Ok(Rgb(Vec3::splat(v as f32)))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<Rgb, E> {
                Ok(Rgb(Vec3::splat(v as f32)))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut s: A) -> std::result::Result<Rgb, A::Error> {
                let mut c = [0f32; 3];
                for (i, v) in c.iter_mut().enumerate() {
                    *v = s.next_element()?.ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
                }
                if s.next_element::<f32>()?.is_some() {
                    return Err(serde::de::Error::invalid_length(4, &self));
                }
                Ok(Rgb(Vec3::from(c)))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    #[serde(default)]
    settings: SettingsFile,
    #[serde(default)]
    mesh: Vec<MeshFile>,
    #[serde(default)]
    light: Vec<LightFile>,
    #[serde(default)]
    sky: Option<SkyFile>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct SettingsFile {
    resolution: Option<SizeFile>,
    texels_per_unit: Option<f32>,
    samples: Option<u32>,
    bounces: Option<u32>,
    ao_distance: Option<f32>,
    seed: Option<u64>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum SizeFile {
    Square(u32),
    Rect([u32; 2]),
}

impl SizeFile {
    fn get(&self) -> (u32, u32) {
        match *self {
            SizeFile::Square(n) => (n, n),
            SizeFile::Rect([w, h]) => (w, h),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum UvSetFile {
    Index(u32),
    Name(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MeshFile {
    name: Option<String>,
    file: PathBuf,
    uv_set: Option<UvSetFile>,
    albedo: Option<Rgb>,
    albedo_texture: Option<PathBuf>,
    emission: Option<Rgb>,
    #[serde(default)]
    two_sided: bool,
    bake: Option<bool>,
    resolution: Option<SizeFile>,
    #[serde(default)]
    transform: TransformFile,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct TransformFile {
    translate: Option<[f32; 3]>,
    /// Euler angles in degrees, applied X then Y then Z.
    rotate_deg: Option<[f32; 3]>,
    scale: Option<ScaleFile>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum ScaleFile {
    Uniform(f32),
    Axes([f32; 3]),
}

impl TransformFile {
    fn matrix(&self) -> Mat4 {
        let t = Vec3::from(self.translate.unwrap_or([0.0; 3]));
        let r = self.rotate_deg.unwrap_or([0.0; 3]).map(f32::to_radians);
        let s = match self.scale {
            None => Vec3::ONE,
            Some(ScaleFile::Uniform(s)) => Vec3::splat(s),
            Some(ScaleFile::Axes(a)) => Vec3::from(a),
        };
        Mat4::from_scale_rotation_translation(s, Quat::from_euler(EulerRot::ZYX, r[2], r[1], r[0]), t)
    }
}

/// One `[[light]]` table. Flat (not a tagged enum) so that serde reads it
/// straight from the TOML and an unknown key's error keeps its line.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LightFile {
    #[serde(rename = "type")]
    kind: toml::Spanned<String>,
    position: Option<[f32; 3]>,
    direction: Option<[f32; 3]>,
    intensity: Option<Rgb>,
    irradiance: Option<Rgb>,
    radiance: Option<Rgb>,
    inner_angle_deg: Option<f32>,
    outer_angle_deg: Option<f32>,
    corner: Option<[f32; 3]>,
    edge_u: Option<[f32; 3]>,
    edge_v: Option<[f32; 3]>,
    two_sided: Option<bool>,
}

impl LightFile {
    /// The keys that are set, by name.
    fn present(&self) -> Vec<&'static str> {
        let mut v = vec![];
        let mut add = |set: bool, k: &'static str| {
            if set {
                v.push(k)
            }
        };
        add(self.position.is_some(), "position");
        add(self.direction.is_some(), "direction");
        add(self.intensity.is_some(), "intensity");
        add(self.irradiance.is_some(), "irradiance");
        add(self.radiance.is_some(), "radiance");
        add(self.inner_angle_deg.is_some(), "inner_angle_deg");
        add(self.outer_angle_deg.is_some(), "outer_angle_deg");
        add(self.corner.is_some(), "corner");
        add(self.edge_u.is_some(), "edge_u");
        add(self.edge_v.is_some(), "edge_v");
        add(self.two_sided.is_some(), "two_sided");
        v
    }

    fn resolve(&self, path: &Path, text: &str, i: usize) -> Result<Light> {
        let kind = self.kind.get_ref().as_str();
        let at = format!("line {}: light {i} ({kind})", line_of(text, self.kind.span()));
        let (required, optional): (&[&str], &[&str]) = match kind {
            "point" => (&["position", "intensity"], &[]),
            "spot" => (&["position", "direction", "intensity", "inner_angle_deg", "outer_angle_deg"], &[]),
            "directional" => (&["direction", "irradiance"], &[]),
            "rect" => (&["corner", "edge_u", "edge_v", "radiance"], &["two_sided"]),
            other => {
                return Err(Error::invalid(format!(
                    "{at}: unknown light type '{other}' (known: point, spot, directional, rect)"
                ))
                .at(path));
            }
        };
        let present = self.present();
        if let Some(k) = required.iter().find(|k| !present.contains(k)) {
            return Err(Error::invalid(format!("{at}: missing key '{k}'")).at(path));
        }
        if let Some(k) = present.iter().find(|k| !required.contains(k) && !optional.contains(k)) {
            return Err(Error::invalid(format!("{at}: key '{k}' does not apply to a {kind} light")).at(path));
        }
        let what = |k: &str| format!("{at}: {k}");
        let v3 = |k: &str, v: Option<[f32; 3]>| finite(path, &what(k), v.expect("checked present"));
        let colour = |k: &str, c: Option<Rgb>| finite_colour(path, &what(k), c.expect("checked present"), None);
        Ok(match kind {
            "point" => Light::Point {
                position: v3("position", self.position)?,
                intensity: colour("intensity", self.intensity)?,
            },
            "spot" => {
                let (inner, outer) = (self.inner_angle_deg.unwrap_or(0.0), self.outer_angle_deg.unwrap_or(0.0));
                if !(0.0 <= inner && inner <= outer && outer <= 180.0) {
                    return Err(Error::invalid(what(
                        "cone angles must satisfy 0 <= inner_angle_deg <= outer_angle_deg <= 180",
                    ))
                    .at(path));
                }
                Light::Spot {
                    position: v3("position", self.position)?,
                    direction: unit(path, &what("direction"), self.direction.expect("checked present"))?,
                    intensity: colour("intensity", self.intensity)?,
                    inner: inner.to_radians(),
                    outer: outer.to_radians(),
                }
            }
            "directional" => Light::Directional {
                direction: unit(path, &what("direction"), self.direction.expect("checked present"))?,
                irradiance: colour("irradiance", self.irradiance)?,
            },
            _ => {
                let (u, v) = (v3("edge_u", self.edge_u)?, v3("edge_v", self.edge_v)?);
                if u.cross(v).length_squared() == 0.0 {
                    return Err(Error::invalid(what("edge_u and edge_v must span an area")).at(path));
                }
                Light::Rect {
                    corner: v3("corner", self.corner)?,
                    edge_u: u,
                    edge_v: v,
                    radiance: colour("radiance", self.radiance)?,
                    two_sided: self.two_sided.unwrap_or(false),
                }
            }
        })
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SkyFile {
    radiance: Option<Rgb>,
    environment: Option<PathBuf>,
    /// An `env` layout name (latlong, blinn-newell, sphere, hcross, ...); default: from the shape.
    layout: Option<String>,
}

fn finite_colour(path: &Path, what: &str, c: Rgb, max: Option<f32>) -> Result<Vec3> {
    if !c.0.is_finite() || c.0.min_element() < 0.0 || max.is_some_and(|m| c.0.max_element() > m) {
        let range = max.map(|m| format!("[0, {m}]")).unwrap_or_else(|| "finite and >= 0".into());
        return Err(Error::invalid(format!("{what} must be {range}, got {:?}", c.0.to_array())).at(path));
    }
    Ok(c.0)
}

fn unit(path: &Path, what: &str, v: [f32; 3]) -> Result<Vec3> {
    let v = Vec3::from(v);
    let n = v.normalize_or_zero();
    if !v.is_finite() || n == Vec3::ZERO {
        return Err(Error::invalid(format!("{what} must be a non-zero finite vector, got {v:?}")).at(path));
    }
    Ok(n)
}

fn finite(path: &Path, what: &str, v: [f32; 3]) -> Result<Vec3> {
    let v = Vec3::from(v);
    if !v.is_finite() {
        return Err(Error::invalid(format!("{what} must be finite, got {v:?}")).at(path));
    }
    Ok(v)
}

fn check_size(path: &Path, what: &str, (w, h): (u32, u32)) -> Result<(u32, u32)> {
    if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
        return Err(Error::invalid(format!("{what} must be 1..=16384 texels per side, got {w}x{h}")).at(path));
    }
    Ok((w, h))
}

impl SceneFile {
    fn resolve(self, path: &Path, text: &str, base: &Path, opts: &SceneOptions) -> Result<Scene> {
        let s = &self.settings;
        let resolution = match (&s.resolution, s.texels_per_unit) {
            (Some(_), Some(_)) => {
                return Err(Error::invalid("settings: give resolution or texels_per_unit, not both").at(path));
            }
            (Some(r), None) => {
                let (w, h) = check_size(path, "settings.resolution", r.get())?;
                Resolution::Fixed(w, h)
            }
            (None, Some(t)) if t.is_finite() && t > 0.0 => Resolution::TexelsPerUnit(t),
            (None, Some(t)) => {
                return Err(Error::invalid(format!("settings.texels_per_unit must be > 0, got {t}")).at(path));
            }
            (None, None) => Settings::default().resolution,
        };
        let samples = s.samples.unwrap_or(Settings::default().samples);
        if !(1..=1 << 20).contains(&samples) {
            return Err(Error::invalid(format!("settings.samples must be 1..=1048576, got {samples}")).at(path));
        }
        let bounces = s.bounces.unwrap_or(Settings::default().bounces);
        if bounces > 64 {
            return Err(Error::invalid(format!("settings.bounces must be at most 64, got {bounces}")).at(path));
        }
        if let Some(d) = s.ao_distance
            && !(d.is_finite() && d > 0.0)
        {
            return Err(Error::invalid(format!("settings.ao_distance must be > 0, got {d}")).at(path));
        }
        let settings = Settings { resolution, samples, bounces, ao_distance: s.ao_distance, seed: s.seed.unwrap_or(0) };

        let mut meshes = vec![];
        for (i, m) in self.mesh.into_iter().enumerate() {
            let name = m.name.clone().unwrap_or_else(|| {
                m.file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| format!("mesh{i}"))
            });
            if name.is_empty() || name.contains(['/', '\\']) {
                return Err(
                    Error::invalid(format!("mesh {i}: name '{name}' must be non-empty, without slashes")).at(path)
                );
            }
            if meshes.iter().any(|o: &SceneMesh| o.mesh.name == name) {
                return Err(Error::invalid(format!("two meshes are named '{name}' (names must differ)")).at(path));
            }
            let uv_set = match &m.uv_set {
                None => UvSet::Default,
                Some(UvSetFile::Index(i)) => UvSet::Index(*i),
                Some(UvSetFile::Name(s)) => UvSet::parse(s).ok_or_else(|| {
                    Error::invalid(format!("mesh '{name}': uv_set '{s}' is neither TEXCOORD_n nor a number")).at(path)
                })?,
            };
            let transform = m.transform.matrix();
            if !transform.is_finite() || transform.determinant() == 0.0 {
                return Err(Error::invalid(format!("mesh '{name}': the transform is singular or not finite")).at(path));
            }
            let file = base.join(&m.file);
            let load = mesh::LoadOptions { uv_set, transform, allow_missing_uvs: opts.unwrap.is_some() };
            let needs =
                Needs { base: m.albedo.is_none() && m.albedo_texture.is_none(), emissive: m.emission.is_none() };
            let (mut mesh, mut materials) = mesh::load_with_materials(&file, &name, &load, needs, &opts.read)?;
            let what = |k: &str| format!("mesh '{name}': {k}");
            let mut resolution = m.resolution.map(|r| check_size(path, &what("resolution"), r.get())).transpose()?;
            let mut unwrapped = None;
            if let (true, Some(gap)) = (mesh.uvs.is_empty(), opts.unwrap) {
                let (w, h) = resolution.unwrap_or(match settings.resolution {
                    Resolution::Fixed(w, h) => (w, h),
                    // charts fill about half the atlas
                    Resolution::TexelsPerUnit(t) => {
                        let side = (t as f64 * (mesh.area() / 0.5).sqrt()).ceil() + 4.0 * gap as f64;
                        let side = side.clamp(8.0, 8192.0) as u32;
                        (side, side)
                    }
                });
                let o = UnwrapOptions { width: w, height: h, gap, max_angle_deg: 45.0 };
                let (report, order) = unwrap_ordered(&mut mesh, &o).map_err(|e| Error::invalid(e).at(&file))?;
                if let Some(f) = &mut materials {
                    f.of_triangle = order.iter().map(|&t| f.of_triangle[t]).collect();
                }
                unwrapped = Some(report);
                resolution = Some((w, h));
            }
            let albedo_texture = match &m.albedo_texture {
                None => None,
                Some(_) if m.albedo.is_some() => {
                    return Err(Error::invalid(what("give albedo or albedo_texture, not both")).at(path));
                }
                Some(_) if mesh.material_uvs.is_none() => {
                    return Err(
                        Error::invalid(what("albedo_texture needs material UVs (OBJ vt, glTF TEXCOORD_0)")).at(path)
                    );
                }
                Some(t) => {
                    let loaded = crate::io::read(&base.join(t), &opts.read)?;
                    let img = loaded.texture.base();
                    let rgb = Image::from_fn(img.width(), img.height(), 3, |x, y, c| {
                        let px = img.texel(x, y);
                        if img.channels() < 3 { px[0] } else { px[c] }
                    });
                    if let Some((_, v)) = rgb.data().iter().enumerate().find(|(_, v)| !(0.0..=1.0).contains(*v)) {
                        return Err(
                            Error::invalid(format!("albedo texels must be in [0, 1], found {v}")).at(base.join(t))
                        );
                    }
                    Some(rgb)
                }
            };
            let albedo = finite_colour(path, &what("albedo"), m.albedo.unwrap_or(Rgb(Vec3::splat(0.5))), Some(1.0))?;
            let emission = finite_colour(path, &what("emission"), m.emission.unwrap_or(Rgb(Vec3::ZERO)), None)?;
            // the scene's values replace the file's (factor and texture alike)
            if let Some(f) = &mut materials {
                for mat in &mut f.materials {
                    if !needs.base {
                        (mat.base_color, mat.base_texture) = (albedo, None);
                    }
                    if !needs.emissive {
                        (mat.emissive, mat.emissive_texture) = (emission, None);
                    }
                }
                let textured = f.materials.iter().any(|m| m.base_texture.is_some() || m.emissive_texture.is_some());
                if textured && mesh.material_uvs.is_none() {
                    return Err(Error::invalid(what(
                            "its material has a texture but the mesh has no TEXCOORD_0 (set albedo / emission in the scene)",
                        )).at(&file));
                }
            }
            meshes.push(SceneMesh {
                albedo_texture,
                albedo,
                emission,
                materials,
                two_sided: m.two_sided,
                bake: m.bake.unwrap_or(true),
                resolution,
                unwrapped,
                mesh,
            });
        }
        if meshes.is_empty() {
            return Err(Error::invalid("the scene has no [[mesh]]").at(path));
        }
        let lights =
            self.light.iter().enumerate().map(|(i, l)| l.resolve(path, text, i)).collect::<Result<Vec<_>>>()?;
        let (sky, sky_map) = match self.sky {
            None => (Vec3::ZERO, None),
            Some(sf) => {
                let default = if sf.environment.is_some() { Vec3::ONE } else { Vec3::ZERO };
                let scale = match sf.radiance {
                    Some(r) => finite_colour(path, "sky.radiance", r, None)?,
                    None => default,
                };
                let map = match &sf.environment {
                    None if sf.layout.is_some() => {
                        return Err(Error::invalid("sky.layout needs sky.environment").at(path));
                    }
                    None => None,
                    Some(file) => {
                        let file = base.join(file);
                        let loaded = crate::io::read(&file, &opts.read)?;
                        let layout = match &sf.layout {
                            Some(name) => Some(crate::env::Layout::parse(name).ok_or_else(|| {
                                Error::invalid(format!("sky.layout: unknown layout '{name}'")).at(path)
                            })?),
                            None => None,
                        };
                        let (w, h) = (loaded.texture.base().width(), loaded.texture.base().height());
                        if layout.is_none() && !loaded.texture.is_cube() && crate::env::Layout::detect(w, h).is_none() {
                            return Err(Error::invalid(format!(
                                "cannot tell the layout of a {w}x{h} sky (2:1 latlong, 4:3 hcross, 3:4 vcross, \
                                     6:1 hstrip, 1:6 vstrip, 1:1 sphere): name it with layout = \"...\" in [sky]"
                            ))
                            .at(&file));
                        }
                        Some(crate::env::EnvMap::from_texture(&loaded.texture, layout, false).at(&file)?)
                    }
                };
                (scale, map)
            }
        };
        Ok(Scene { meshes, lights, sky, sky_map, settings })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_key_names_key_and_line() {
        let text =
            "[settings]\nsamples = 4\n\n[[light]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = 1\ncolour = 2\n";
        let e = Scene::parse(text, Path::new("s.toml")).unwrap_err().to_string();
        assert!(e.contains("line 8") && e.contains("colour"), "{e}");
        let e = Scene::parse("[settings]\nsampels = 4\n", Path::new("s.toml")).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("sampels"), "{e}");
    }

    #[test]
    fn no_mesh_is_an_error() {
        let e = Scene::parse("[sky]\nradiance = 1\n", Path::new("s.toml")).unwrap_err().to_string();
        assert!(e.contains("no [[mesh]]"), "{e}");
    }
}
