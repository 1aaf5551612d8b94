//! glTF materials as the baker needs them: diffuse colour (baseColorFactor x
//! baseColorTexture) and emission (emissiveFactor x emissiveTexture), each
//! texture with its sampler (wrap modes, magnification filter) and
//! KHR_texture_transform. Factors are linear; textures are decoded through
//! `io` (PNG and JPEG as sRGB, as glTF requires, unless `--color` says otherwise).

use std::path::Path;

use base64::Engine as _;
use glam::{Vec2, Vec3};

use crate::error::{Error, Result};
use crate::image::Image;
use crate::io::ReadOptions;

/// How a texture coordinate outside [0, 1] is brought back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wrap {
    Repeat,
    Mirror,
    Clamp,
}

/// A texture as a material uses it.
#[derive(Debug, Clone, PartialEq)]
pub struct TextureRef {
    /// Linear RGB.
    pub image: Image,
    /// S (u) and T (v) wrap modes.
    pub wrap: [Wrap; 2],
    /// Nearest texel instead of bilinear.
    pub nearest: bool,
    /// KHR_texture_transform as `uv' = m[0] u + m[1] v + m[2]` (identity without it).
    pub transform: [Vec2; 3],
}

impl TextureRef {
    /// A texture with repeat addressing, bilinear, untransformed.
    #[must_use]
    pub fn plain(image: Image) -> Self {
        TextureRef { image, wrap: [Wrap::Repeat; 2], nearest: false, transform: [Vec2::X, Vec2::Y, Vec2::ZERO] }
    }

    /// The colour at texture coordinate `uv` (image convention, texel centres at +0.5).
    #[must_use]
    pub fn sample(&self, uv: Vec2) -> Vec3 {
        let [a, b, o] = self.transform;
        sample(&self.image, self.wrap, self.nearest, a * uv.x + b * uv.y + o)
    }
}

/// The colour of `image` at `p` (image convention, texel centres at +0.5):
/// bilinear or nearest, with the given wrap modes; zero at a non-finite `p`.
pub fn sample(image: &Image, wrap_mode: [Wrap; 2], nearest: bool, p: Vec2) -> Vec3 {
    let (w, h) = (image.width() as i64, image.height() as i64);
    let (x, y) = (p.x * w as f32 - 0.5, p.y * h as f32 - 0.5);
    if !x.is_finite() || !y.is_finite() {
        return Vec3::ZERO;
    }
    let at = |xi: i64, yi: i64| {
        let px = image.texel(wrap(xi, w, wrap_mode[0]), wrap(yi, h, wrap_mode[1]));
        if px.len() < 3 { Vec3::splat(px[0]) } else { Vec3::new(px[0], px[1], px[2]) }
    };
    if nearest {
        return at((x + 0.5).floor() as i64, (y + 0.5).floor() as i64);
    }
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    (at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx) * (1.0 - fy)
        + (at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx) * fy
}

fn wrap(i: i64, n: i64, mode: Wrap) -> u32 {
    (match mode {
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::Clamp => i.clamp(0, n - 1),
        Wrap::Mirror => {
            let k = i.rem_euclid(2 * n);
            if k < n { k } else { 2 * n - 1 - k }
        }
    }) as u32
}

/// One glTF material's diffuse and emissive parts.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub base_color: Vec3,
    pub base_texture: Option<TextureRef>,
    /// Emitted radiance, W/(m^2 sr).
    pub emissive: Vec3,
    pub emissive_texture: Option<TextureRef>,
}

impl Default for Material {
    /// glTF's default material: white, not emissive.
    fn default() -> Self {
        Material { base_color: Vec3::ONE, base_texture: None, emissive: Vec3::ZERO, emissive_texture: None }
    }
}

impl Material {
    #[must_use]
    pub fn albedo(&self, uv: Vec2) -> Vec3 {
        self.base_color * self.base_texture.as_ref().map_or(Vec3::ONE, |t| t.sample(uv))
    }
    #[must_use]
    pub fn emission(&self, uv: Vec2) -> Vec3 {
        if self.emissive == Vec3::ZERO {
            return Vec3::ZERO;
        }
        self.emissive * self.emissive_texture.as_ref().map_or(Vec3::ONE, |t| t.sample(uv))
    }
}

/// The materials of a mesh file and which one each triangle uses.
#[derive(Debug, Clone, PartialEq)]
pub struct FileMaterials {
    pub materials: Vec<Material>,
    pub of_triangle: Vec<u32>,
}

/// Which material parts to read (the scene may override them, so that a
/// file whose textures cannot be read still bakes with the scene's values).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Needs {
    pub base: bool,
    pub emissive: bool,
}

/// Read material `index` (None: glTF's default material) of `doc`.
pub(super) fn read(
    path: &Path,
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    index: Option<usize>,
    needs: Needs,
    read: &ReadOptions,
) -> Result<Material> {
    let Some(m) = index.and_then(|i| doc.materials().nth(i)) else { return Ok(Material::default()) };
    let what =
        format!("material {}", m.name().map(|n| format!("'{n}'")).unwrap_or_else(|| index.unwrap_or(0).to_string()));
    let pbr = m.pbr_metallic_roughness();
    let f = pbr.base_color_factor();
    let mut out = Material {
        base_color: Vec3::new(f[0], f[1], f[2]),
        base_texture: None,
        emissive: Vec3::from(m.emissive_factor()),
        emissive_texture: None,
    };
    if !out.base_color.is_finite() || out.base_color.min_element() < 0.0 || out.base_color.max_element() > 1.0 {
        return Err(Error::invalid(format!("{what}: baseColorFactor must be in [0, 1]")));
    }
    if !out.emissive.is_finite() || out.emissive.min_element() < 0.0 {
        return Err(Error::invalid(format!("{what}: emissiveFactor must be finite and >= 0")));
    }
    if needs.base
        && let Some(info) = pbr.base_color_texture()
    {
        out.base_texture = Some(texture(path, buffers, &info, &format!("{what} baseColorTexture"), read)?);
    }
    if needs.emissive
        && out.emissive != Vec3::ZERO
        && let Some(info) = m.emissive_texture()
    {
        out.emissive_texture = Some(texture(path, buffers, &info, &format!("{what} emissiveTexture"), read)?);
    }
    Ok(out)
}

fn texture(
    path: &Path,
    buffers: &[gltf::buffer::Data],
    info: &gltf::texture::Info,
    what: &str,
    read: &ReadOptions,
) -> Result<TextureRef> {
    let tt = info.texture_transform();
    let set = tt.as_ref().and_then(|t| t.tex_coord()).unwrap_or(info.tex_coord());
    if set != 0 {
        return Err(Error::unsupported(format!(
            "{what} uses TEXCOORD_{set}; material textures are read at TEXCOORD_0 (set albedo / emission in the scene to bake without it)"
        )));
    }
    let tex = info.texture();
    let sampler = tex.sampler();
    let mode = |m: gltf::texture::WrappingMode| match m {
        gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::Mirror,
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
    };
    let transform = match &tt {
        None => [Vec2::X, Vec2::Y, Vec2::ZERO],
        Some(t) => {
            // the extension's matrix: translation * rotation * scale, rotation's
            // columns (cos r, sin r) and (-sin r, cos r)
            let ([ox, oy], r, [sx, sy]) = (t.offset(), t.rotation(), t.scale());
            let (s, c) = r.sin_cos();
            [Vec2::new(c, s) * sx, Vec2::new(-s, c) * sy, Vec2::new(ox, oy)]
        }
    };
    if transform.iter().any(|v| !v.is_finite()) {
        return Err(Error::invalid(format!("{what}: KHR_texture_transform is not finite")));
    }
    let image = image(path, buffers, &tex.source(), what, read)?;
    let rgb = Image::from_fn(image.width(), image.height(), 3, |x, y, c| {
        let px = image.texel(x, y);
        if image.channels() < 3 { px[0] } else { px[c] }
    });
    Ok(TextureRef {
        image: rgb,
        wrap: [mode(sampler.wrap_s()), mode(sampler.wrap_t())],
        nearest: sampler.mag_filter() == Some(gltf::texture::MagFilter::Nearest),
        transform,
    })
}

/// Decode a glTF image (in a buffer view, a data URI or a file beside the
/// glTF) through `io`, with its limits and colour rules.
fn image(
    path: &Path,
    buffers: &[gltf::buffer::Data],
    img: &gltf::image::Image,
    what: &str,
    read: &ReadOptions,
) -> Result<Image> {
    let base = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    // the glTF is the file to name; the message says which of its images failed
    let rename = |e: Error| e.into_cause().map_message(|m| format!("{what}: {m}")).at(path);
    let bytes: Vec<u8> = match img.source() {
        gltf::image::Source::View { view, .. } => {
            let data = &buffers[view.buffer().index()];
            data.get(view.offset()..view.offset() + view.length())
                .ok_or_else(|| Error::invalid(format!("{what}: the image's buffer view is out of range")))?
                .to_vec()
        }
        gltf::image::Source::Uri { uri, .. } => match uri.strip_prefix("data:") {
            Some(rest) => {
                let b64 = rest
                    .split_once(";base64,")
                    .map(|(_, d)| d)
                    .ok_or_else(|| Error::unsupported(format!("{what}: only base64 data URIs are read")))?;
                base64::engine::general_purpose::STANDARD
                    .decode(b64)
                    .map_err(|e| Error::decode(format!("{what}: bad base64 in the data URI: {e}")))?
            }
            None => {
                let file = base.join(uri);
                return Ok(crate::io::read(&file, read)?.texture.base().clone());
            }
        },
    };
    if crate::io::FileFormat::sniff(&bytes).is_none() {
        return Err(Error::unsupported(format!("{what}: the embedded image is neither PNG nor JPEG")));
    }
    Ok(crate::io::read_bytes(&bytes, read).map_err(rename)?.texture.base().clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_modes() {
        assert_eq!((-1..5).map(|i| wrap(i, 2, Wrap::Repeat)).collect::<Vec<_>>(), [1, 0, 1, 0, 1, 0]);
        assert_eq!((-1..5).map(|i| wrap(i, 2, Wrap::Mirror)).collect::<Vec<_>>(), [0, 0, 1, 1, 0, 0]);
        assert_eq!((-1..5).map(|i| wrap(i, 2, Wrap::Clamp)).collect::<Vec<_>>(), [0, 0, 1, 1, 1, 1]);
    }
}
