//! What a mesh looks like in a preview (texture-mapping.md §4-§5): the
//! Blinn-Phong colours, the textures with their samplers, how the colour
//! texture meets the lighting, and where texture coordinates come from. The
//! baker reads only the diffuse albedo, emission and the colour texture.

use std::sync::Arc;

use glam::Vec3;

use crate::sample::{SampledTexture, Sampler};

/// How the colour texture meets the lit surface (the GL texture environment).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TextureMode {
    /// The texture's colour is the result, lighting ignored (a glow map).
    Replace,
    /// The texture blended over the lit surface by its alpha: `C = Cf (1 - At) + Ct At`.
    Decal,
    /// The texture scales the ambient and diffuse terms only, so a dark
    /// texel keeps its specular highlight: `C = (ambient + diffuse) Ct + specular`.
    #[default]
    Modulate,
}

impl TextureMode {
    /// Parse `replace`, `decal` or `modulate`.
    #[must_use]
    pub fn parse(name: &str) -> Option<TextureMode> {
        Some(match name {
            "replace" => TextureMode::Replace,
            "decal" => TextureMode::Decal,
            "modulate" => TextureMode::Modulate,
            _ => return None,
        })
    }
}

/// Where the material textures' (u, v) come from. The generated mappings
/// are evaluated per sample from the object-space position (before the
/// mesh's transform), so a triangle across a seam does not smear the texture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mapping {
    /// The mesh's material UVs.
    #[default]
    Uv,
    /// Along -Z onto the XY plane: (u, v) = ((x + 1) / 2, (1 - y) / 2), the
    /// square [-1, 1]^2 once (`Shape::Plane`'s UVs).
    Planar,
    /// Around +Y: u = phi / 2 pi with phi = atan2(-z, x) in [0, 2 pi),
    /// v = (1 - y) / 2 (`Shape::Cylinder`'s side).
    Cylindrical,
    /// Around +Y: u as cylindrical, v = theta / pi from the +Y pole
    /// (`Shape::Sphere`'s UVs; the notes' spherical mapping with their z
    /// axis on our +Y, their y on our -Z).
    Spherical,
    /// Each point projected along the major axis of its object-space normal
    /// onto that cube face, upright seen from outside as `Shape::Cube`'s faces:
    /// (u, v) in [0, 1]^2 on the cube [-1, 1]^3.
    Cube,
}

impl Mapping {
    /// Parse `uv`, `planar`, `cylindrical`, `spherical` or `cube`.
    #[must_use]
    pub fn parse(name: &str) -> Option<Mapping> {
        Some(match name {
            "uv" => Mapping::Uv,
            "planar" => Mapping::Planar,
            "cylindrical" => Mapping::Cylindrical,
            "spherical" => Mapping::Spherical,
            "cube" => Mapping::Cube,
            _ => return None,
        })
    }
}

/// A texture's values.
#[derive(Debug, Clone, PartialEq)]
pub enum Texels {
    /// An image with its mip (or rip) levels, premultiplied linear RGBA.
    Image(Arc<SampledTexture>),
    /// A checkerboard of `cells` x `cells` squares per unit of (u, v),
    /// `colours[0]` where floor(cells u) + floor(cells v) is even, box-filtered
    /// over the footprint exactly.
    Checker { cells: f32, colours: [Vec3; 2] },
    /// A solid texture (Perlin's marble): veins of `colours[1]` in
    /// `colours[0]` from noise over the object-space position times `scale`,
    /// its octaves cut at the footprint.
    Marble { scale: f32, colours: [Vec3; 2] },
}

/// A material texture and how it is looked up.
#[derive(Debug, Clone, PartialEq)]
pub struct TextureSlot {
    pub texels: Texels,
    pub sampler: Sampler,
}

/// A height map: bump mapping at render time, or displacement.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightMap {
    /// Heights in the first channel, 0 to 1.
    pub slot: TextureSlot,
    /// World units spanned by heights 0 to 1.
    pub scale: f32,
    /// Move the surface (tessellated) instead of only its normals.
    pub displace: bool,
}

/// A mesh's light map.
#[derive(Debug, Clone, PartialEq)]
pub enum LightMap {
    /// A baked map (irradiance / pi) read from a file, at the light-map UVs.
    Texture(TextureSlot),
    /// The map `texforge lightmap` bakes for this mesh, baked before the preview.
    Bake,
}

impl LightMap {
    /// A baked map as a light map: trilinear, clamped at the edges, with a
    /// mip chain built clamped (the light-map UVs' charts end inside [0, 1]).
    ///
    /// # Errors
    /// As [`crate::mip::build_mip_chain`].
    pub fn from_image(image: &crate::Image) -> crate::Result<LightMap> {
        let sampler = Sampler::trilinear().with_address(crate::filter::Address::Clamp);
        let opts = crate::mip::MipOptions {
            address_u: sampler.address_u,
            address_v: sampler.address_v,
            ..crate::mip::MipOptions::for_image(image)
        };
        let texture = SampledTexture::with_mips(image, &opts)?;
        Ok(LightMap::Texture(TextureSlot { texels: Texels::Image(Arc::new(texture)), sampler }))
    }
}

/// A mesh's look in a preview.
#[derive(Debug, Clone, PartialEq)]
pub struct Shading {
    pub mode: TextureMode,
    /// m_A; None: the albedo (m_D).
    pub ambient: Option<Vec3>,
    /// m_S.
    pub specular: Vec3,
    pub shininess: f32,
    /// Mirror reflectance of the environment (the sky), scaled by the gloss map.
    pub reflect: Vec3,
    /// The colour texture (the scene's `albedo_texture`).
    pub base: Option<TextureSlot>,
    /// A tangent-space normal map, n * 0.5 + 0.5 in RGB.
    pub normal_map: Option<TextureSlot>,
    /// The normal map's +Y points down the image (DirectX).
    pub y_down: bool,
    pub height_map: Option<HeightMap>,
    /// Scales the specular term (first channel).
    pub gloss_map: Option<TextureSlot>,
    pub light_map: Option<LightMap>,
    pub mapping: Mapping,
    /// Repeats of the generated mappings per unit (1: as documented).
    pub mapping_scale: f32,
}

impl Default for Shading {
    fn default() -> Self {
        Shading {
            mode: TextureMode::Modulate,
            ambient: None,
            specular: Vec3::splat(0.04),
            shininess: 32.0,
            reflect: Vec3::ZERO,
            base: None,
            normal_map: None,
            y_down: false,
            height_map: None,
            gloss_map: None,
            light_map: None,
            mapping: Mapping::Uv,
            mapping_scale: 1.0,
        }
    }
}
