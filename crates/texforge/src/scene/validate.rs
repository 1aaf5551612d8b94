//! The invariants the baker relies on, checked on a scene however it was
//! made (read from a file or built in code), so that a bad value is an error
//! before the bake, never a panic or NaN texels. The file loader checks
//! through the same functions, so each rule has one message.

use glam::Vec3;

use super::{Light, Resolution, Scene, SceneMesh, Settings};
use crate::env::EnvMap;
use crate::error::{Error, Result};
use crate::image::Image;

/// Largest light-map width or height.
const MAX_SIDE: u32 = 16384;
/// Most sample points per texel.
const MAX_SAMPLES: u32 = 1 << 20;
/// Most indirect bounces.
const MAX_BOUNCES: u32 = 64;

/// `c` finite, >= 0 and at most `max` (when given); `what` names it in the message.
pub(super) fn colour(what: &str, c: Vec3, max: Option<f32>) -> Result<()> {
    if !c.is_finite() || c.min_element() < 0.0 || max.is_some_and(|m| c.max_element() > m) {
        let range = max.map(|m| format!("[0, {m}]")).unwrap_or_else(|| "finite and >= 0".into());
        return Err(Error::invalid(format!("{what} must be {range}, got {:?}", c.to_array())));
    }
    Ok(())
}

fn finite(what: &str, v: Vec3) -> Result<()> {
    if !v.is_finite() {
        return Err(Error::invalid(format!("{what} must be finite, got {v:?}")));
    }
    Ok(())
}

/// Light-map size `(w, h)` with both sides in 1..=[`MAX_SIDE`].
pub(super) fn size(what: &str, (w, h): (u32, u32)) -> Result<()> {
    if !(1..=MAX_SIDE).contains(&w) || !(1..=MAX_SIDE).contains(&h) {
        return Err(Error::invalid(format!("{what} must be 1..=16384 texels per side, got {w}x{h}")));
    }
    Ok(())
}

/// Mesh `i`'s name: it names output files, so it is non-empty and has no slashes.
pub(super) fn mesh_name(i: usize, name: &str) -> Result<()> {
    if name.is_empty() || name.contains(['/', '\\']) {
        return Err(Error::invalid(format!("mesh {i}: name '{name}' must be non-empty, without slashes")));
    }
    Ok(())
}

/// Names differ (one output file per mesh).
pub(super) fn unique_name(earlier: &[SceneMesh], name: &str) -> Result<()> {
    if earlier.iter().any(|o| o.mesh.name == name) {
        return Err(Error::invalid(format!("two meshes are named '{name}' (names must differ)")));
    }
    Ok(())
}

/// Albedo texels are reflectances, in [0, 1].
pub(super) fn albedo_texels(image: &Image) -> Result<()> {
    if let Some(v) = image.data().iter().find(|v| !(0.0..=1.0).contains(*v)) {
        return Err(Error::invalid(format!("albedo texels must be in [0, 1], found {v}")));
    }
    Ok(())
}

/// A file material with a texture needs the mesh's material UVs to sample it.
pub(super) fn textured_needs_uvs(m: &SceneMesh) -> Result<()> {
    let Some(f) = &m.materials else { return Ok(()) };
    let textured = f.materials.iter().any(|m| m.base_texture.is_some() || m.emissive_texture.is_some());
    if textured && m.mesh.material_uvs.is_none() {
        return Err(Error::invalid(format!(
            "mesh '{}': its material has a texture but the mesh has no TEXCOORD_0 (set albedo / emission in the scene)",
            m.mesh.name
        )));
    }
    Ok(())
}

impl Settings {
    /// Check the light-map size, the sample and bounce counts and the AO distance.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the setting (`settings.samples`, ...), its range and value.
    pub fn validate(&self) -> Result<()> {
        match self.resolution {
            Resolution::Fixed(w, h) => size("settings.resolution", (w, h))?,
            Resolution::TexelsPerUnit(t) if t.is_finite() && t > 0.0 => {}
            Resolution::TexelsPerUnit(t) => {
                return Err(Error::invalid(format!("settings.texels_per_unit must be > 0, got {t}")));
            }
        }
        if !(1..=MAX_SAMPLES).contains(&self.samples) {
            return Err(Error::invalid(format!("settings.samples must be 1..=1048576, got {}", self.samples)));
        }
        if self.bounces > MAX_BOUNCES {
            return Err(Error::invalid(format!("settings.bounces must be at most 64, got {}", self.bounces)));
        }
        if let Some(d) = self.ao_distance
            && !(d.is_finite() && d > 0.0)
        {
            return Err(Error::invalid(format!("settings.ao_distance must be > 0, got {d}")));
        }
        Ok(())
    }
}

impl Light {
    /// The light's name in messages: `point`, `spot`, `directional`, `rect`.
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            Light::Point { .. } => "point",
            Light::Spot { .. } => "spot",
            Light::Directional { .. } => "directional",
            Light::Rect { .. } => "rect",
        }
    }

    /// Check that positions are finite, colours finite and >= 0, directions
    /// unit vectors, cone angles ordered in [0, pi] and a rectangle's edges
    /// span an area.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the field (as the scene file's key).
    pub fn validate(&self) -> Result<()> {
        let unit = |v: Vec3| {
            if v.is_finite() && (v.length() - 1.0).abs() <= 1e-3 {
                Ok(())
            } else {
                Err(Error::invalid(format!("direction must be a unit vector, got {v:?}")))
            }
        };
        match *self {
            Light::Point { position, intensity } => {
                finite("position", position)?;
                colour("intensity", intensity, None)
            }
            Light::Spot { position, direction, intensity, inner, outer } => {
                if !(0.0 <= inner && inner <= outer && outer <= 180f32.to_radians()) {
                    return Err(Error::invalid(format!(
                        "cone angles must satisfy 0 <= inner <= outer <= pi, got inner {inner}, outer {outer}"
                    )));
                }
                finite("position", position)?;
                unit(direction)?;
                colour("intensity", intensity, None)
            }
            Light::Directional { direction, irradiance } => {
                unit(direction)?;
                colour("irradiance", irradiance, None)
            }
            Light::Rect { corner, edge_u, edge_v, radiance, .. } => {
                finite("edge_u", edge_u)?;
                finite("edge_v", edge_v)?;
                if edge_u.cross(edge_v).length_squared() == 0.0 {
                    return Err(Error::invalid("edge_u and edge_v must span an area"));
                }
                finite("corner", corner)?;
                colour("radiance", radiance, None)
            }
        }
    }
}

impl SceneMesh {
    /// Check the mesh (finite attributes, indices in range, light-map UVs
    /// present), its resolution, albedo in [0, 1], emission >= 0, textures
    /// and the file materials (one per triangle, reachable by UVs).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the mesh and what is wrong.
    pub fn validate(&self) -> Result<()> {
        let name = &self.mesh.name;
        let what = |k: &str| format!("mesh '{name}': {k}");
        self.mesh.validate()?;
        if self.mesh.uvs.is_empty() {
            return Err(Error::invalid(format!("mesh '{name}' has no light-map UVs (unwrap it first)")));
        }
        if let Some(r) = self.resolution {
            size(&what("resolution"), r)?;
        }
        colour(&what("albedo"), self.albedo, Some(1.0))?;
        colour(&what("emission"), self.emission, None)?;
        if let Some(t) = &self.albedo_texture {
            if self.mesh.material_uvs.is_none() {
                return Err(Error::invalid(what("albedo_texture needs material UVs (OBJ vt, glTF TEXCOORD_0)")));
            }
            albedo_texels(t).map_err(|e| e.map_message(|m| what(m)))?;
        }
        if let Some(f) = &self.materials {
            if f.of_triangle.len() != self.mesh.triangles.len() {
                return Err(Error::invalid(what(&format!(
                    "{} material entries for {} triangles",
                    f.of_triangle.len(),
                    self.mesh.triangles.len()
                ))));
            }
            if let Some(k) = f.of_triangle.iter().find(|&&k| k as usize >= f.materials.len()) {
                return Err(Error::invalid(what(&format!("material {k} past the {} materials", f.materials.len()))));
            }
            for (k, m) in f.materials.iter().enumerate() {
                colour(&what(&format!("material {k} base colour")), m.base_color, Some(1.0))?;
                colour(&what(&format!("material {k} emission")), m.emissive, None)?;
            }
            textured_needs_uvs(self)?;
        }
        Ok(())
    }
}

impl Scene {
    /// Check every invariant the baker relies on: the settings, each mesh
    /// (unique names), each light and the sky. [`Scene::load`] and
    /// [`crate::lightmap::bake`] call it.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] saying what is wrong where (`light 2 (spot): ...`).
    pub fn validate(&self) -> Result<()> {
        self.settings.validate()?;
        for (i, m) in self.meshes.iter().enumerate() {
            mesh_name(i, &m.mesh.name)?;
            unique_name(&self.meshes[..i], &m.mesh.name)?;
            m.validate()?;
        }
        for (i, l) in self.lights.iter().enumerate() {
            l.validate().map_err(|e| e.map_message(|m| format!("light {i} ({}): {m}", l.kind())))?;
        }
        colour("sky.radiance", self.sky, None)?;
        let finite_map = match &self.sky_map {
            None => true,
            Some(EnvMap::Cube(c)) => c.faces().iter().all(|f| f.data().iter().all(|v| v.is_finite())),
            Some(EnvMap::Panorama { image, .. }) => image.data().iter().all(|v| v.is_finite()),
        };
        if !finite_map {
            return Err(Error::invalid("sky.environment: the sky map holds NaN or infinite texels"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use glam::{Vec2, Vec3};

    use super::super::{Light, Resolution, Scene, SceneMesh, Settings};
    use crate::env::{EnvMap, Projection};
    use crate::error::Error;
    use crate::image::Image;
    use crate::lightmap::{BakeOptions, bake};
    use crate::mesh::{FileMaterials, Material, Mesh};

    fn quad(name: &str) -> SceneMesh {
        SceneMesh::new(Mesh {
            name: name.into(),
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 0.0, 1.0), Vec3::Z],
            normals: None,
            uvs: vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
            material_uvs: None,
            tangents: None,
            triangles: vec![[0, 2, 1], [0, 3, 2]],
        })
    }

    fn scene() -> Scene {
        Scene {
            meshes: vec![quad("floor")],
            lights: vec![Light::Point { position: Vec3::Y, intensity: Vec3::ONE }],
            sky: Vec3::splat(0.5),
            settings: Settings { resolution: Resolution::Fixed(4, 4), samples: 4, bounces: 1, ..Default::default() },
            ..Default::default()
        }
    }

    /// `bake` refuses the scene after `spoil`, as invalid input whose message contains `message`.
    fn refused(spoil: impl FnOnce(&mut Scene), message: &str) {
        let mut s = scene();
        spoil(&mut s);
        let e = bake(&s, &BakeOptions::default(), &|_| {}).expect_err(message);
        assert!(matches!(e.cause(), Error::InvalidInput(_)), "{e:?}");
        assert!(e.to_string().contains(message), "{e} (wanted: {message})");
    }

    #[test]
    fn a_valid_scene_bakes() {
        let maps = bake(&scene(), &BakeOptions::default(), &|_| {}).unwrap();
        assert_eq!(maps.len(), 1);
        assert!(maps[0].light.data().iter().all(|v| v.is_finite() && *v > 0.0));
    }

    #[test]
    fn bad_settings_are_refused() {
        refused(|s| s.settings.samples = 0, "settings.samples must be 1..=1048576, got 0");
        refused(|s| s.settings.bounces = 65, "settings.bounces must be at most 64, got 65");
        refused(|s| s.settings.resolution = Resolution::Fixed(0, 4), "settings.resolution must be 1..=16384");
        refused(|s| s.settings.resolution = Resolution::Fixed(4, 20000), "got 4x20000");
        refused(
            |s| s.settings.resolution = Resolution::TexelsPerUnit(f32::NAN),
            "settings.texels_per_unit must be > 0",
        );
        refused(|s| s.settings.resolution = Resolution::TexelsPerUnit(0.0), "settings.texels_per_unit must be > 0");
        refused(|s| s.settings.ao_distance = Some(-1.0), "settings.ao_distance must be > 0, got -1");
    }

    #[test]
    fn bad_meshes_are_refused() {
        refused(|s| s.meshes[0].albedo = Vec3::new(0.5, 1.5, 0.5), "mesh 'floor': albedo must be [0, 1]");
        refused(|s| s.meshes[0].emission = Vec3::splat(f32::NAN), "mesh 'floor': emission must be finite and >= 0");
        refused(|s| s.meshes[0].emission = Vec3::splat(-1.0), "mesh 'floor': emission must be finite and >= 0");
        refused(
            |s| s.meshes[0].mesh.positions[2].y = f32::INFINITY,
            "mesh 'floor': vertex 2 has a non-finite position",
        );
        refused(|s| s.meshes[0].mesh.uvs[1].x = f32::NAN, "mesh 'floor': vertex 1 has a non-finite UV");
        refused(|s| s.meshes[0].mesh.triangles[1][2] = 4, "mesh 'floor': triangle 1 indexes past the 4 vertices");
        refused(|s| s.meshes[0].mesh.uvs.clear(), "mesh 'floor' has no light-map UVs");
        refused(|s| s.meshes[0].resolution = Some((0, 8)), "mesh 'floor': resolution must be 1..=16384");
        refused(|s| s.meshes.push(quad("floor")), "two meshes are named 'floor'");
        refused(|s| s.meshes[0].mesh.name = "a/b".into(), "mesh 0: name 'a/b' must be non-empty, without slashes");
        refused(|s| s.meshes[0].mesh.name.clear(), "mesh 0: name '' must be non-empty");
        let texture = Image::from_fn(2, 2, 3, |x, _, _| if x == 1 { 2.0 } else { 0.5 });
        refused(
            |s| s.meshes[0].albedo_texture = Some(texture.clone()),
            "mesh 'floor': albedo_texture needs material UVs",
        );
        refused(
            |s| {
                s.meshes[0].mesh.material_uvs = Some(s.meshes[0].mesh.uvs.clone());
                s.meshes[0].albedo_texture = Some(texture);
            },
            "mesh 'floor': albedo texels must be in [0, 1], found 2",
        );
    }

    #[test]
    fn bad_file_materials_are_refused() {
        let one = |of_triangle: Vec<u32>, m: Material| Some(FileMaterials { materials: vec![m], of_triangle });
        refused(|s| s.meshes[0].materials = one(vec![0], Material::default()), "1 material entries for 2 triangles");
        refused(|s| s.meshes[0].materials = one(vec![0, 1], Material::default()), "material 1 past the 1 materials");
        let bright = Material { base_color: Vec3::splat(1.5), ..Default::default() };
        refused(
            |s| s.meshes[0].materials = one(vec![0, 0], bright),
            "mesh 'floor': material 0 base colour must be [0, 1]",
        );
        let dark = Material { emissive: Vec3::splat(-1.0), ..Default::default() };
        refused(|s| s.meshes[0].materials = one(vec![0, 0], dark), "material 0 emission must be finite and >= 0");
    }

    #[test]
    fn bad_lights_are_refused() {
        let light = |l: Light| move |s: &mut Scene| s.lights.push(l);
        let nan = Vec3::splat(f32::NAN);
        refused(
            light(Light::Point { position: nan, intensity: Vec3::ONE }),
            "light 1 (point): position must be finite",
        );
        refused(
            light(Light::Point { position: Vec3::Y, intensity: -Vec3::ONE }),
            "light 1 (point): intensity must be finite and >= 0",
        );
        let spot =
            |direction, inner, outer| Light::Spot { position: Vec3::Y, direction, intensity: Vec3::ONE, inner, outer };
        refused(light(spot(-Vec3::Y, 0.5, 0.25)), "light 1 (spot): cone angles must satisfy 0 <= inner <= outer <= pi");
        refused(light(spot(-Vec3::Y, 0.0, 4.0)), "light 1 (spot): cone angles");
        refused(light(spot(-Vec3::Y, f32::NAN, 0.5)), "light 1 (spot): cone angles");
        refused(light(spot(Vec3::new(0.0, -2.0, 0.0), 0.1, 0.5)), "light 1 (spot): direction must be a unit vector");
        refused(
            light(Light::Directional { direction: Vec3::ZERO, irradiance: Vec3::ONE }),
            "light 1 (directional): direction must be a unit vector",
        );
        refused(
            light(Light::Directional { direction: -Vec3::Y, irradiance: nan }),
            "light 1 (directional): irradiance must be finite and >= 0",
        );
        let rect =
            |edge_v, radiance| Light::Rect { corner: Vec3::Y, edge_u: Vec3::X, edge_v, radiance, two_sided: false };
        refused(light(rect(Vec3::X * 2.0, Vec3::ONE)), "light 1 (rect): edge_u and edge_v must span an area");
        refused(light(rect(nan, Vec3::ONE)), "light 1 (rect): edge_v must be finite");
        refused(light(rect(Vec3::Z, -Vec3::ONE)), "light 1 (rect): radiance must be finite and >= 0");
    }

    #[test]
    fn a_bad_sky_is_refused() {
        refused(|s| s.sky = Vec3::new(1.0, f32::NAN, 1.0), "sky.radiance must be finite and >= 0");
        let mut image = Image::from_fn(8, 4, 3, |_, _, _| 1.0);
        image.data_mut()[5] = f32::NAN;
        let map = EnvMap::Panorama { projection: Projection::LatLong, image };
        refused(|s| s.sky_map = Some(map), "sky.environment: the sky map holds NaN or infinite texels");
    }

    #[test]
    fn bake_options_out_of_range_are_a_parameter_error() {
        let opts = BakeOptions { padding: 16385, ..Default::default() };
        let e = bake(&scene(), &opts, &|_| {}).unwrap_err();
        match e.cause() {
            Error::Parameter(p) => {
                assert_eq!(p.name, "padding");
                assert!(matches!(&p.rule, crate::error::Rule::Range { value, .. } if value == "16385"), "{p:?}");
            }
            other => panic!("{other:?}"),
        }
        assert!(BakeOptions { padding: 16384, ..Default::default() }.check().is_ok());
    }
}
