//! The scene that the light-map baker and the preview renderer both read:
//! meshes (files or built-in shapes) with materials, lights, a sky, bake
//! settings and a camera, from a TOML file (serde, unknown keys refused with
//! their name and line) or built in code. The file's keys are docs/scene.md's.
//!
//! Files (private): `file` the TOML tables, `load` resolving the files they
//! name, `validate` the invariants the baker relies on, `shading` what a
//! preview needs beyond the baker ([`Shading`]).
//!
//! Units: positions in scene units; point and spot intensity in W/sr;
//! directional irradiance in W/m^2 on a surface facing the light; rectangle
//! lights, emissive meshes and the sky in radiance, W/(m^2 sr). Colours are
//! `[r, g, b]` or one number for grey.

mod file;
mod load;
mod shading;
mod validate;

pub use shading::{HeightMap, LightMap, Mapping, Shading, Texels, TextureMode, TextureSlot};

use std::path::Path;

use glam::{Vec2, Vec3};

use crate::error::{Result, ResultExt};
use crate::image::Image;
use crate::mesh::Mesh;
use crate::mesh::material::{self, FileMaterials, Wrap};
use crate::mesh::unwrap::UnwrapReport;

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
    /// The geometry; its name names the light-map files.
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
    /// How a preview shades it (the baker reads none of it).
    pub shading: Shading,
    /// The transform the mesh was loaded with (already applied to `mesh`):
    /// generated mappings and solid textures read the position before it.
    pub transform: glam::Mat4,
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
    /// Seeds every random number (same seed, same bytes).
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
    /// What is baked, occludes, bounces and emits.
    pub meshes: Vec<SceneMesh>,
    /// Lights that are not geometry.
    pub lights: Vec<Light>,
    /// Sky radiance for rays that leave the scene: constant, or the scale of `sky_map`.
    pub sky: Vec3,
    /// An environment map (a KTX2 cube map or any single-image layout of `env`) for the sky, times `sky`.
    pub sky_map: Option<crate::env::EnvMap>,
    /// How to bake.
    pub settings: Settings,
    /// How a preview sees the scene; None: a camera that frames it.
    pub camera: Option<crate::raster::Camera>,
}

impl SceneMesh {
    /// A mesh with grey albedo 0.5, no emission, one-sided, baked.
    #[must_use]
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
            shading: Shading::default(),
            transform: glam::Mat4::IDENTITY,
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
    #[must_use]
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
    #[must_use]
    pub fn emission_at(&self, t: usize, b: [f32; 3]) -> Vec3 {
        match &self.materials {
            Some(f) => f.materials[f.of_triangle[t] as usize].emission(self.material_uv(t, b)),
            None => self.emission,
        }
    }
}

impl Scene {
    /// Read and resolve a scene file; mesh paths are relative to its folder.
    ///
    /// # Errors
    /// What is wrong with the file, at its path; a mesh or texture file it
    /// names that cannot be read, at that file's path.
    pub fn load(path: &Path) -> Result<Scene> {
        Scene::load_with(path, &SceneOptions::default())
    }

    /// [`Scene::load`] with options.
    ///
    /// # Errors
    /// As [`Scene::load`].
    pub fn load_with(path: &Path, opts: &SceneOptions) -> Result<Scene> {
        crate::io::note_read(path);
        let text = std::fs::read_to_string(path).at(path)?;
        Scene::parse_with(&text, path, opts)
    }

    /// Parse scene TOML `text` as the file at `path`: it anchors relative
    /// mesh paths and names the scene in errors.
    ///
    /// # Errors
    /// As [`Scene::load`].
    pub fn parse(text: &str, path: &Path) -> Result<Scene> {
        Scene::parse_with(text, path, &SceneOptions::default())
    }

    /// [`Scene::parse`] with options.
    ///
    /// # Errors
    /// As [`Scene::load`].
    pub fn parse_with(text: &str, path: &Path, opts: &SceneOptions) -> Result<Scene> {
        let base = path.parent().unwrap_or(Path::new(""));
        load::resolve(text, base, opts).at(path)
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
    fn a_preview_scene_reads_its_camera_shapes_and_materials() {
        let text = r#"
[camera]
position = [0, 2, 5]
target = [0, 0.5, 0]
fov_deg = 40

[[mesh]]
shape = "sphere"
transform = { translate = [0, 1, 0] }
albedo_texture = { procedural = "checker", scale = 4, colours = [1, 0], filter = "trilinear", address = ["wrap", "clamp"] }
mode = "decal"
specular = [0.2, 0.3, 0.4]
shininess = 12
reflect = 0.5
mapping = "spherical"
light_map = "bake"

[[mesh]]
name = "ground"
shape = "floor"
albedo = 0.25
"#;
        let s = Scene::parse(text, Path::new("s.toml")).unwrap();
        let c = s.camera.unwrap();
        assert_eq!(c.position, glam::DVec3::new(0.0, 2.0, 5.0));
        assert_eq!(c.projection, crate::raster::Projection::Perspective { fov_y: 40.0 });
        assert_eq!(s.meshes[0].mesh.name, "sphere");
        assert!((s.meshes[0].mesh.positions.iter().map(|p| p.y).fold(0.0, f32::max) - 2.0).abs() < 1e-6);
        let sh = &s.meshes[0].shading;
        assert_eq!((sh.mode, sh.mapping, sh.shininess), (TextureMode::Decal, Mapping::Spherical, 12.0));
        assert_eq!(sh.specular, Vec3::new(0.2, 0.3, 0.4));
        assert_eq!(sh.light_map, Some(LightMap::Bake));
        let base = sh.base.as_ref().unwrap();
        assert_eq!(base.texels, Texels::Checker { cells: 4.0, colours: [Vec3::ONE, Vec3::ZERO] });
        assert_eq!(
            (base.sampler.address_u, base.sampler.address_v),
            (crate::filter::Address::Wrap, crate::filter::Address::Clamp)
        );
        // the baker reads the procedure as its mean colour
        assert_eq!(s.meshes[0].albedo, Vec3::splat(0.5));
        assert_eq!((s.meshes[1].mesh.name.as_str(), s.meshes[1].albedo), ("ground", Vec3::splat(0.25)));
        // a scene without a camera still loads (and bakes)
        assert!(Scene::parse("[[mesh]]\nshape = \"cube\"\n", Path::new("s.toml")).unwrap().camera.is_none());
    }

    #[test]
    fn bad_preview_keys_name_the_mesh_and_the_key() {
        for (body, want) in [
            ("shape = \"blob\"", "unknown shape 'blob'"),
            ("shape = \"cube\"\nfile = \"x.obj\"", "give file or shape"),
            ("shape = \"cube\"\nmode = \"add\"", "mode 'add'"),
            ("shape = \"cube\"\nmapping = \"conic\"", "mapping 'conic'"),
            ("shape = \"cube\"\nalbedo_texture = { procedural = \"checker\", filter = \"cubic\" }", "filter 'cubic'"),
            ("shape = \"cube\"\nalbedo_texture = { procedural = \"wood\" }", "procedural 'wood'"),
            ("shape = \"cube\"\nalbedo_texture = { procedural = \"checker\", adress = \"wrap\" }", "adress"),
            ("shape = \"cube\"\nbake = false\nlight_map = \"bake\"", "needs the mesh baked"),
            ("shape = \"cube\"\ny_down = true", "y_down needs a normal_map"),
            ("shape = \"cube\"\ndisplace = true", "need a height_map"),
            ("shape = \"cube\"\nnormal_map = \"missing.png\"", "missing.png"),
        ] {
            let e = Scene::parse(&format!("[[mesh]]\n{body}\n"), Path::new("s.toml")).unwrap_err().to_string();
            assert!(e.contains(want), "{body}: {e}");
        }
        let e = Scene::parse("[camera]\nposition = [0, 0, 0]\n[[mesh]]\nshape = \"cube\"\n", Path::new("s.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("camera"), "{e}");
    }

    #[test]
    fn no_mesh_is_an_error() {
        let e = Scene::parse("[sky]\nradiance = 1\n", Path::new("s.toml")).unwrap_err().to_string();
        assert!(e.contains("no [[mesh]]"), "{e}");
    }
}
