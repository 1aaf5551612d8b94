//! Resolving a parsed scene file: mesh files (relative to the scene's
//! folder) loaded and transformed, unwrapped when asked, albedo textures and
//! the sky map read. Errors about the scene file carry no path (the caller
//! adds the scene's); errors about a mesh or texture file name that file.

use std::path::Path;

use glam::Vec3;

use super::file::{
    self, AddressFile, CameraFile, LightFile, MeshFile, Rgb, SceneFile, SkyFile, TextureFile, UvSetFile,
};
use super::shading::{HeightMap, LightMap, Mapping, Shading, Texels, TextureMode, TextureSlot};
use super::validate;
use super::{Resolution, Scene, SceneMesh, SceneOptions, Settings};
use crate::error::{Error, Result, ResultExt};
use crate::image::Image;
use crate::mesh::material::Needs;
use crate::mesh::unwrap::{UnwrapOptions, unwrap_ordered};
use crate::mesh::{self, UvSet};

/// The scene in TOML `text`, its files found from `base`, checked by [`Scene::validate`].
pub(super) fn resolve(text: &str, base: &Path, opts: &SceneOptions) -> Result<Scene> {
    let file: SceneFile = file::parse(text)?;
    let settings = settings(&file)?;
    let mut meshes = vec![];
    for (i, m) in file.mesh.into_iter().enumerate() {
        let sm = load_mesh(i, m, &meshes, &settings, base, opts)?;
        meshes.push(sm);
    }
    if meshes.is_empty() {
        return Err(Error::invalid("the scene has no [[mesh]]"));
    }
    let lights = file.light.iter().enumerate().map(|(i, l)| LightFile::resolve(l, text, i)).collect::<Result<_>>()?;
    let (sky, sky_map) = match file.sky {
        None => (Vec3::ZERO, None),
        Some(sf) => sky(&sf, base, opts)?,
    };
    let camera = file.camera.as_ref().map(camera).transpose()?;
    let scene = Scene { meshes, lights, sky, sky_map, settings, camera };
    scene.validate()?;
    Ok(scene)
}

fn settings(file: &SceneFile) -> Result<Settings> {
    let s = &file.settings;
    let default = Settings::default();
    let resolution = match (&s.resolution, s.texels_per_unit) {
        (Some(_), Some(_)) => {
            return Err(Error::invalid("settings: give resolution or texels_per_unit, not both"));
        }
        (Some(r), None) => {
            let (w, h) = r.get();
            Resolution::Fixed(w, h)
        }
        (None, Some(t)) => Resolution::TexelsPerUnit(t),
        (None, None) => default.resolution,
    };
    let settings = Settings {
        resolution,
        samples: s.samples.unwrap_or(default.samples),
        bounces: s.bounces.unwrap_or(default.bounces),
        ao_distance: s.ao_distance,
        seed: s.seed.unwrap_or(0),
    };
    settings.validate()?;
    Ok(settings)
}

fn load_mesh(
    i: usize,
    m: MeshFile,
    earlier: &[SceneMesh],
    settings: &Settings,
    base: &Path,
    opts: &SceneOptions,
) -> Result<SceneMesh> {
    let stem = m.file.as_ref().and_then(|f| f.file_stem()).map(|s| s.to_string_lossy().into_owned());
    let name = m.name.clone().or(stem).or(m.shape.clone()).unwrap_or_else(|| format!("mesh{i}"));
    validate::mesh_name(i, &name)?;
    validate::unique_name(earlier, &name)?;
    let uv_set = match &m.uv_set {
        None => UvSet::Default,
        Some(UvSetFile::Index(i)) => UvSet::Index(*i),
        Some(UvSetFile::Name(s)) => UvSet::parse(s)
            .ok_or_else(|| Error::invalid(format!("mesh '{name}': uv_set '{s}' is neither TEXCOORD_n nor a number")))?,
    };
    let transform = m.transform.matrix();
    if !transform.is_finite() || transform.determinant() == 0.0 {
        return Err(Error::invalid(format!("mesh '{name}': the transform is singular or not finite")));
    }
    let needs = Needs { base: m.albedo.is_none() && m.albedo_texture.is_none(), emissive: m.emission.is_none() };
    let (file, mut mesh, mut materials) = match (&m.file, &m.shape) {
        (Some(f), None) => {
            let file = base.join(f);
            let load = mesh::LoadOptions { uv_set, transform, allow_missing_uvs: opts.unwrap.is_some() };
            let (mesh, materials) = mesh::load_with_materials(&file, &name, &load, needs, &opts.read)?;
            (file, mesh, materials)
        }
        (None, Some(s)) => {
            let shape = mesh::Shape::parse(s).ok_or_else(|| {
                Error::invalid(format!("mesh '{name}': unknown shape '{s}' (known: {})", mesh::Shape::NAMES))
            })?;
            let mut mesh = shape.mesh(&name);
            mesh.transform(transform);
            (base.to_path_buf(), mesh, None)
        }
        _ => return Err(Error::invalid(format!("mesh '{name}': give file or shape (one of them)"))),
    };
    let what = |k: &str| format!("mesh '{name}': {k}");
    let mut resolution = m.resolution.as_ref().map(|r| r.get());
    if let Some(r) = resolution {
        validate::size(&what("resolution"), r)?;
    }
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
        let (report, order) = unwrap_ordered(&mut mesh, &o).map_err(Error::invalid).at(&file)?;
        if let Some(f) = &mut materials {
            f.of_triangle = order.iter().map(|&t| f.of_triangle[t]).collect();
        }
        unwrapped = Some(report);
        resolution = Some((w, h));
    }
    let shading = shading(&m, &mesh, &what, base, opts)?;
    let procedural = shading.base.as_ref().and_then(|s| match &s.texels {
        Texels::Image(_) => None,
        Texels::Checker { colours, .. } | Texels::Marble { colours, .. } => Some((colours[0] + colours[1]) * 0.5),
    });
    let albedo_texture = match &m.albedo_texture {
        None => None,
        Some(_) if m.albedo.is_some() => {
            return Err(Error::invalid(what("give albedo or albedo_texture, not both")));
        }
        // the baker reads a procedure as its mean colour
        Some(_) if procedural.is_some() => None,
        Some(_) if mesh.material_uvs.is_none() && shading.mapping == Mapping::Uv => {
            return Err(Error::invalid(what(
                "albedo_texture needs material UVs (OBJ vt, glTF TEXCOORD_0) or a mapping",
            )));
        }
        Some(TextureFile::Table(super::file::TextureTable { file: None, .. })) => None,
        Some(TextureFile::Path(t) | TextureFile::Table(super::file::TextureTable { file: Some(t), .. })) => {
            let loaded = crate::io::read(base.join(t), &opts.read)?;
            let img = loaded.texture.base();
            let rgb = Image::from_fn(img.width(), img.height(), 3, |x, y, c| {
                let px = img.texel(x, y);
                if img.channels() < 3 { px[0] } else { px[c] }
            });
            validate::albedo_texels(&rgb).at(base.join(t))?;
            Some(rgb)
        }
    };
    // the baker reads the colour texture at the material UVs; with a generated mapping, its mean
    let (albedo_texture, mean) = match albedo_texture {
        Some(rgb) if shading.mapping != Mapping::Uv => {
            let n = rgb.texel_count().max(1) as f64;
            let sum = rgb
                .data()
                .chunks_exact(3)
                .fold([0f64; 3], |s, p| [s[0] + f64::from(p[0]), s[1] + f64::from(p[1]), s[2] + f64::from(p[2])]);
            (None, Some(Vec3::new((sum[0] / n) as f32, (sum[1] / n) as f32, (sum[2] / n) as f32)))
        }
        t => (t, None),
    };
    let albedo = m.albedo.map(|a| a.0).or(procedural).or(mean).unwrap_or(Vec3::splat(0.5));
    let emission = m.emission.unwrap_or(Rgb(Vec3::ZERO)).0;
    validate::colour(&what("albedo"), albedo, Some(1.0))?;
    validate::colour(&what("emission"), emission, None)?;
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
    }
    let sm = SceneMesh {
        albedo_texture,
        albedo,
        emission,
        materials,
        two_sided: m.two_sided,
        bake: m.bake.unwrap_or(true),
        resolution,
        unwrapped,
        mesh,
        shading,
        transform,
    };
    validate::textured_needs_uvs(&sm).at(&file)?;
    Ok(sm)
}

fn sky(sf: &SkyFile, base: &Path, opts: &SceneOptions) -> Result<(Vec3, Option<crate::env::EnvMap>)> {
    let default = if sf.environment.is_some() { Vec3::ONE } else { Vec3::ZERO };
    let scale = match sf.radiance {
        Some(r) => {
            validate::colour("sky.radiance", r.0, None)?;
            r.0
        }
        None => default,
    };
    let map = match &sf.environment {
        None if sf.layout.is_some() => {
            return Err(Error::invalid("sky.layout needs sky.environment"));
        }
        None => None,
        Some(file) => {
            let file = base.join(file);
            let loaded = crate::io::read(&file, &opts.read)?;
            let layout = match &sf.layout {
                Some(name) => Some(
                    crate::env::Layout::parse(name)
                        .ok_or_else(|| Error::invalid(format!("sky.layout: unknown layout '{name}'")))?,
                ),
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
    Ok((scale, map))
}

fn camera(c: &CameraFile) -> Result<crate::raster::Camera> {
    use crate::raster::{Camera, Projection};
    let projection = match (c.fov_deg, c.orthographic_height) {
        (Some(_), Some(_)) => return Err(Error::invalid("camera: give fov_deg or orthographic_height, not both")),
        (_, Some(height)) => Projection::Orthographic { height },
        (fov, None) => Projection::Perspective { fov_y: fov.unwrap_or(45.0) },
    };
    let position = glam::DVec3::from(c.position);
    let target = glam::DVec3::from(c.target.unwrap_or([0.0; 3]));
    let near = c.near.unwrap_or(0.01 * (target - position).length().max(1e-3));
    let camera = Camera {
        position,
        target,
        up: glam::DVec3::from(c.up.unwrap_or([0.0, 1.0, 0.0])),
        projection,
        near,
        far: c.far.unwrap_or(near * 1e5),
    };
    camera.check().map_err(|e| Error::invalid(format!("camera: {e}")))?;
    Ok(camera)
}

/// A mesh's preview look from its table.
fn shading(
    m: &MeshFile,
    mesh: &mesh::Mesh,
    what: &dyn Fn(&str) -> String,
    base: &Path,
    opts: &SceneOptions,
) -> Result<Shading> {
    let d = Shading::default();
    let mode = match &m.mode {
        None => d.mode,
        Some(s) => TextureMode::parse(s)
            .ok_or_else(|| Error::invalid(what(&format!("mode '{s}' is none of replace, decal, modulate"))))?,
    };
    let mapping = match &m.mapping {
        None => d.mapping,
        Some(s) => Mapping::parse(s).ok_or_else(|| {
            Error::invalid(what(&format!("mapping '{s}' is none of uv, planar, cylindrical, spherical, cube")))
        })?,
    };
    let needs_uvs = |key: &str, set: bool| -> Result<()> {
        if set && mapping == Mapping::Uv && mesh.material_uvs.is_none() {
            return Err(Error::invalid(what(&format!(
                "{key} needs material UVs (OBJ vt, glTF TEXCOORD_0) or a mapping"
            ))));
        }
        Ok(())
    };
    for (key, t) in [
        ("albedo_texture", &m.albedo_texture),
        ("normal_map", &m.normal_map),
        ("height_map", &m.height_map),
        ("gloss_map", &m.gloss_map),
    ] {
        needs_uvs(key, t.is_some())?;
    }
    let colour = |key: &str, c: Option<Rgb>, fallback: Vec3| -> Result<Vec3> {
        let c = c.map_or(fallback, |c| c.0);
        validate::colour(&what(key), c, None)?;
        Ok(c)
    };
    let shininess = m.shininess.unwrap_or(d.shininess);
    if !(shininess.is_finite() && (0.0..=1e4).contains(&shininess)) {
        return Err(Error::invalid(what(&format!("shininess must be in [0, 10000], got {shininess}"))));
    }
    let mapping_scale = m.mapping_scale.unwrap_or(1.0);
    if !(mapping_scale.is_finite() && mapping_scale > 0.0) {
        return Err(Error::invalid(what(&format!("mapping_scale must be > 0, got {mapping_scale}"))));
    }
    let slot = |key: &str, t: &Option<TextureFile>, kind: Kind| -> Result<Option<TextureSlot>> {
        t.as_ref().map(|t| texture_slot(key, t, kind, what, base, opts)).transpose()
    };
    let height_map = match slot("height_map", &m.height_map, Kind::Data)? {
        None if m.displace || m.height_scale.is_some() => {
            return Err(Error::invalid(what("displace and height_scale need a height_map")));
        }
        None => None,
        Some(slot) => {
            let scale = m.height_scale.unwrap_or(0.05);
            if !scale.is_finite() {
                return Err(Error::invalid(what(&format!("height_scale must be finite, got {scale}"))));
            }
            Some(HeightMap { slot, scale, displace: m.displace })
        }
    };
    let normal_map = slot("normal_map", &m.normal_map, Kind::Normals)?;
    if m.y_down && normal_map.is_none() {
        return Err(Error::invalid(what("y_down needs a normal_map")));
    }
    if normal_map.is_some() && height_map.as_ref().is_some_and(|h| !h.displace) {
        return Err(Error::invalid(what("give normal_map or a bump height_map, not both (one perturbs the normals)")));
    }
    let light_map = match &m.light_map {
        None => None,
        Some(TextureFile::Path(p)) if p.as_os_str() == "bake" => {
            if m.bake == Some(false) {
                return Err(Error::invalid(what("light_map = \"bake\" needs the mesh baked (bake = false)")));
            }
            Some(LightMap::Bake)
        }
        Some(t) => Some(LightMap::Texture(texture_slot("light_map", t, Kind::LightMap, what, base, opts)?)),
    };
    Ok(Shading {
        mode,
        ambient: m.ambient.map(|a| colour("ambient", Some(a), Vec3::ZERO)).transpose()?,
        specular: colour("specular", m.specular, d.specular)?,
        shininess,
        reflect: colour("reflect", m.reflect, d.reflect)?,
        base: slot("albedo_texture", &m.albedo_texture, Kind::Colour)?,
        normal_map,
        y_down: m.y_down,
        height_map,
        gloss_map: slot("gloss_map", &m.gloss_map, Kind::Data)?,
        light_map,
        mapping,
        mapping_scale,
    })
}

/// What a texture holds, for how it is read and its default sampler.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// As the file says (sRGB decoded to linear).
    Colour,
    /// Linear data: heights, gloss.
    Data,
    /// A normal map, decoded as `texforge normal --to-height` reads one and stored as n * 0.5 + 0.5.
    Normals,
    /// Light-map values, clamped at the chart's edges.
    LightMap,
}

fn texture_slot(
    key: &str,
    t: &TextureFile,
    kind: Kind,
    what: &dyn Fn(&str) -> String,
    base: &Path,
    opts: &SceneOptions,
) -> Result<TextureSlot> {
    let table = match t {
        TextureFile::Path(p) => &super::file::TextureTable {
            file: Some(p.clone()),
            procedural: None,
            scale: None,
            colours: None,
            filter: None,
            address: None,
            border: None,
        },
        TextureFile::Table(t) => t,
    };
    let mut sampler = match &table.filter {
        Some(f) => crate::preview::sampler_named(f).map_err(|_| {
            Error::invalid(what(&format!(
                "{key}: filter '{f}' is none of nearest, bilinear, trilinear, rip, aniso[N], ewa[N]"
            )))
        })?,
        None if kind == Kind::LightMap => crate::sample::Sampler::trilinear(),
        None => crate::sample::Sampler::aniso(16.0),
    };
    let address = |name: &str| -> Result<crate::filter::Address> {
        use crate::filter::{Address, Border};
        Ok(match name {
            "wrap" => Address::Wrap,
            "mirror" => Address::Mirror,
            "clamp" => Address::Clamp,
            "border" => Address::Border(table.border.map_or(Border::TransparentBlack, Border::Rgba)),
            _ => {
                return Err(Error::invalid(what(&format!(
                    "{key}: address '{name}' is none of wrap, mirror, clamp, border"
                ))));
            }
        })
    };
    let default = if kind == Kind::LightMap { "clamp" } else { "wrap" };
    let (u, v) = match &table.address {
        None => (default, default),
        Some(AddressFile::Both(a)) => (a.as_str(), a.as_str()),
        Some(AddressFile::Axes([a, b])) => (a.as_str(), b.as_str()),
    };
    (sampler.address_u, sampler.address_v) = (address(u)?, address(v)?);
    if table.border.is_some() && !(u == "border" || v == "border") {
        return Err(Error::invalid(what(&format!("{key}: border needs address = \"border\""))));
    }
    sampler.check().map_err(|e| Error::invalid(what(&format!("{key}: {e}"))))?;
    let scale = table.scale;
    if scale.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
        return Err(Error::invalid(what(&format!("{key}: scale must be > 0"))));
    }
    let texels = match (&table.file, &table.procedural) {
        (Some(_), Some(_)) | (None, None) => {
            return Err(Error::invalid(what(&format!("{key}: give file or procedural (one of them)"))));
        }
        (None, Some(p)) => {
            if kind != Kind::Colour {
                return Err(Error::invalid(what(&format!(
                    "{key}: procedural textures are colour textures (albedo_texture)"
                ))));
            }
            let c = |i: usize, d: [f32; 3]| table.colours.map_or(Vec3::from(d), |c| c[i].0);
            match p.as_str() {
                "checker" => Texels::Checker { cells: scale.unwrap_or(8.0), colours: [c(0, [0.9; 3]), c(1, [0.1; 3])] },
                "marble" => Texels::Marble {
                    scale: scale.unwrap_or(2.0),
                    colours: [c(0, [0.88, 0.86, 0.82]), c(1, [0.22, 0.2, 0.24])],
                },
                other => {
                    return Err(Error::invalid(what(&format!(
                        "{key}: procedural '{other}' is none of checker, marble"
                    ))));
                }
            }
        }
        (Some(f), None) => {
            if table.scale.is_some() || table.colours.is_some() {
                return Err(Error::invalid(what(&format!("{key}: scale and colours are for procedural textures"))));
            }
            let path = base.join(f);
            let mut read = opts.read;
            if kind != Kind::Colour && read.assume.is_none() {
                read.assume = Some(crate::image::ColorSpace::Linear);
            }
            let loaded = crate::io::read(&path, &read)?;
            if loaded.texture.faces != 1 || loaded.texture.layers != 1 {
                return Err(Error::invalid(format!("{key} is a 2-D texture, not a cube map or array")).at(&path));
            }
            let decoded;
            let texture = if kind == Kind::Normals {
                let n = crate::normal::decode(loaded.texture.base(), loaded.source.float, false)
                    .map_err(|m| Error::invalid(m).at(&path))?;
                let (w, h) = (n.width(), n.height());
                decoded = crate::image::Texture::single(Image::from_vec(
                    w,
                    h,
                    3,
                    n.data().iter().map(|v| v * 0.5 + 0.5).collect(),
                ));
                &decoded
            } else {
                &loaded.texture
            };
            let sampled = sampled(texture, &sampler).at(&path)?;
            Texels::Image(std::sync::Arc::new(sampled))
        }
    };
    Ok(TextureSlot { texels, sampler })
}

/// `texture` with the levels `sampler` reads: its own chain, or one built
/// (rip levels for the rip filter) with the sampler's address modes.
pub(crate) fn sampled(
    texture: &crate::image::Texture,
    sampler: &crate::sample::Sampler,
) -> Result<crate::sample::SampledTexture> {
    use crate::image::Levels;
    use crate::sample::{Footprint, SampledTexture};
    let rip = sampler.footprint == Footprint::Rip;
    match &texture.levels {
        Levels::Rip { .. } if rip => return SampledTexture::new(texture),
        Levels::Mip(l) if l.len() > 1 && !rip => return SampledTexture::new(texture),
        _ => {}
    }
    let base = texture.base();
    let mip = crate::mip::MipOptions {
        address_u: sampler.address_u,
        address_v: sampler.address_v,
        ..crate::mip::MipOptions::for_image(base)
    };
    if rip { SampledTexture::with_rips(base, &mip) } else { SampledTexture::with_mips(base, &mip) }
}
