//! The scene file's format: the TOML tables as serde structs (unknown keys
//! refused with their name and line), and the light tables turned into
//! [`Light`]s. Files, meshes and textures are resolved in `load`.

use std::ops::Range;
use std::path::PathBuf;

use glam::{EulerRot, Mat4, Quat, Vec3};
use serde::Deserialize;

use super::Light;
use crate::error::{Error, Result};

/// Parse scene TOML `text` into its tables; a syntax error or unknown key names its line.
pub(super) fn parse(text: &str) -> Result<SceneFile> {
    toml::from_str(text).map_err(|e| {
        let at = e.span().map(|s| format!("line {}: ", line_of(text, s))).unwrap_or_default();
        Error::invalid(format!("{at}{}", e.message().trim()))
    })
}

pub(super) fn line_of(text: &str, span: Range<usize>) -> usize {
    text.as_bytes()[..span.start.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// A colour: `[r, g, b]` or one number for all three channels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Rgb(pub(super) Vec3);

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
pub(super) struct SceneFile {
    #[serde(default)]
    pub(super) settings: SettingsFile,
    #[serde(default)]
    pub(super) mesh: Vec<MeshFile>,
    #[serde(default)]
    pub(super) light: Vec<LightFile>,
    #[serde(default)]
    pub(super) sky: Option<SkyFile>,
    pub(super) camera: Option<CameraFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CameraFile {
    pub(super) position: [f64; 3],
    pub(super) target: Option<[f64; 3]>,
    pub(super) up: Option<[f64; 3]>,
    /// Perspective with this vertical field of view (the default, 45 degrees).
    pub(super) fov_deg: Option<f64>,
    /// Orthographic, this tall in scene units.
    pub(super) orthographic_height: Option<f64>,
    pub(super) near: Option<f64>,
    pub(super) far: Option<f64>,
}

/// A texture: a file name, or a table with a file or a procedure and the sampler's settings.
#[derive(Debug)]
pub(super) enum TextureFile {
    Path(PathBuf),
    Table(TextureTable),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TextureTable {
    pub(super) file: Option<PathBuf>,
    /// `checker` or `marble`.
    pub(super) procedural: Option<String>,
    /// Checker squares per unit of (u, v), or the marble's frequency per object-space unit.
    pub(super) scale: Option<f32>,
    pub(super) colours: Option<[Rgb; 2]>,
    /// As `texforge preview --filter`: nearest, bilinear, trilinear, rip, aniso[N], ewa[N].
    pub(super) filter: Option<String>,
    /// wrap, mirror, clamp or border; one for both axes or [u, v].
    pub(super) address: Option<AddressFile>,
    /// The border colour, RGBA (default transparent black).
    pub(super) border: Option<[f32; 4]>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub(super) enum AddressFile {
    Both(String),
    Axes([String; 2]),
}

impl<'de> Deserialize<'de> for TextureFile {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = TextureFile;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a texture: a file name, or a table { file = ..., filter = ..., address = ... }")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> std::result::Result<TextureFile, E> {
                Ok(TextureFile::Path(PathBuf::from(v)))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, m: A) -> std::result::Result<TextureFile, A::Error> {
                TextureTable::deserialize(serde::de::value::MapAccessDeserializer::new(m)).map(TextureFile::Table)
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct SettingsFile {
    pub(super) resolution: Option<SizeFile>,
    pub(super) texels_per_unit: Option<f32>,
    pub(super) samples: Option<u32>,
    pub(super) bounces: Option<u32>,
    pub(super) ao_distance: Option<f32>,
    pub(super) seed: Option<u64>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub(super) enum SizeFile {
    Square(u32),
    Rect([u32; 2]),
}

impl SizeFile {
    pub(super) fn get(&self) -> (u32, u32) {
        match *self {
            SizeFile::Square(n) => (n, n),
            SizeFile::Rect([w, h]) => (w, h),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub(super) enum UvSetFile {
    Index(u32),
    Name(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MeshFile {
    pub(super) name: Option<String>,
    pub(super) file: Option<PathBuf>,
    /// A built-in shape instead of a file (`mesh::Shape::NAMES`).
    pub(super) shape: Option<String>,
    pub(super) uv_set: Option<UvSetFile>,
    pub(super) albedo: Option<Rgb>,
    pub(super) albedo_texture: Option<TextureFile>,
    pub(super) emission: Option<Rgb>,
    pub(super) mode: Option<String>,
    pub(super) ambient: Option<Rgb>,
    pub(super) specular: Option<Rgb>,
    pub(super) shininess: Option<f32>,
    pub(super) reflect: Option<Rgb>,
    pub(super) normal_map: Option<TextureFile>,
    #[serde(default)]
    pub(super) y_down: bool,
    pub(super) height_map: Option<TextureFile>,
    pub(super) height_scale: Option<f32>,
    #[serde(default)]
    pub(super) displace: bool,
    pub(super) gloss_map: Option<TextureFile>,
    /// A file, or "bake".
    pub(super) light_map: Option<TextureFile>,
    pub(super) mapping: Option<String>,
    pub(super) mapping_scale: Option<f32>,
    #[serde(default)]
    pub(super) two_sided: bool,
    pub(super) bake: Option<bool>,
    pub(super) resolution: Option<SizeFile>,
    #[serde(default)]
    pub(super) transform: TransformFile,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct TransformFile {
    pub(super) translate: Option<[f32; 3]>,
    /// Euler angles in degrees, applied X then Y then Z.
    pub(super) rotate_deg: Option<[f32; 3]>,
    pub(super) scale: Option<ScaleFile>,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub(super) enum ScaleFile {
    Uniform(f32),
    Axes([f32; 3]),
}

impl TransformFile {
    pub(super) fn matrix(&self) -> Mat4 {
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
pub(super) struct LightFile {
    #[serde(rename = "type")]
    pub(super) kind: toml::Spanned<String>,
    pub(super) position: Option<[f32; 3]>,
    pub(super) direction: Option<[f32; 3]>,
    pub(super) intensity: Option<Rgb>,
    pub(super) irradiance: Option<Rgb>,
    pub(super) radiance: Option<Rgb>,
    pub(super) inner_angle_deg: Option<f32>,
    pub(super) outer_angle_deg: Option<f32>,
    pub(super) corner: Option<[f32; 3]>,
    pub(super) edge_u: Option<[f32; 3]>,
    pub(super) edge_v: Option<[f32; 3]>,
    pub(super) two_sided: Option<bool>,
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

    /// The light of table `i`: its keys checked against its type, then the
    /// light's own rules ([`Light::validate`]), errors prefixed with the line.
    pub(super) fn resolve(&self, text: &str, i: usize) -> Result<Light> {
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
                )));
            }
        };
        let present = self.present();
        if let Some(k) = required.iter().find(|k| !present.contains(k)) {
            return Err(Error::invalid(format!("{at}: missing key '{k}'")));
        }
        if let Some(k) = present.iter().find(|k| !required.contains(k) && !optional.contains(k)) {
            return Err(Error::invalid(format!("{at}: key '{k}' does not apply to a {kind} light")));
        }
        let what = |k: &str| format!("{at}: {k}");
        let v3 = |v: Option<[f32; 3]>| Vec3::from(v.expect("checked present"));
        let colour = |c: Option<Rgb>| c.expect("checked present").0;
        let light = match kind {
            "point" => Light::Point { position: v3(self.position), intensity: colour(self.intensity) },
            "spot" => {
                let (inner, outer) = (self.inner_angle_deg.unwrap_or(0.0), self.outer_angle_deg.unwrap_or(0.0));
                // the rule of Light::validate, in the file's degrees
                if !(0.0 <= inner && inner <= outer && outer <= 180.0) {
                    return Err(Error::invalid(what(
                        "cone angles must satisfy 0 <= inner_angle_deg <= outer_angle_deg <= 180",
                    )));
                }
                Light::Spot {
                    position: v3(self.position),
                    direction: unit(&what("direction"), self.direction.expect("checked present"))?,
                    intensity: colour(self.intensity),
                    inner: inner.to_radians(),
                    outer: outer.to_radians(),
                }
            }
            "directional" => Light::Directional {
                direction: unit(&what("direction"), self.direction.expect("checked present"))?,
                irradiance: colour(self.irradiance),
            },
            _ => Light::Rect {
                corner: v3(self.corner),
                edge_u: v3(self.edge_u),
                edge_v: v3(self.edge_v),
                radiance: colour(self.radiance),
                two_sided: self.two_sided.unwrap_or(false),
            },
        };
        light.validate().map_err(|e| e.map_message(|m| format!("{at}: {m}")))?;
        Ok(light)
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SkyFile {
    pub(super) radiance: Option<Rgb>,
    pub(super) environment: Option<PathBuf>,
    /// An `env` layout name (latlong, blinn-newell, sphere, hcross, ...); default: from the shape.
    pub(super) layout: Option<String>,
}

/// A direction given in the file, normalised (the model holds unit vectors).
fn unit(what: &str, v: [f32; 3]) -> Result<Vec3> {
    let v = Vec3::from(v);
    let n = v.normalize_or_zero();
    if !v.is_finite() || n == Vec3::ZERO {
        return Err(Error::invalid(format!("{what} must be a non-zero finite vector, got {v:?}")));
    }
    Ok(n)
}
