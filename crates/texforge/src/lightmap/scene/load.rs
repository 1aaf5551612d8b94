//! Resolving a parsed scene file: mesh files (relative to the scene's
//! folder) loaded and transformed, unwrapped when asked, albedo textures and
//! the sky map read. Errors about the scene file carry no path (the caller
//! adds the scene's); errors about a mesh or texture file name that file.

use std::path::Path;

use glam::Vec3;

use super::file::{self, LightFile, MeshFile, Rgb, SceneFile, SkyFile, UvSetFile};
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
    let scene = Scene { meshes, lights, sky, sky_map, settings };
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
    let name = m.name.clone().unwrap_or_else(|| {
        m.file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| format!("mesh{i}"))
    });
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
    let file = base.join(&m.file);
    let load = mesh::LoadOptions { uv_set, transform, allow_missing_uvs: opts.unwrap.is_some() };
    let needs = Needs { base: m.albedo.is_none() && m.albedo_texture.is_none(), emissive: m.emission.is_none() };
    let (mut mesh, mut materials) = mesh::load_with_materials(&file, &name, &load, needs, &opts.read)?;
    let what = |k: &str| format!("mesh '{name}': {k}");
    let mut resolution = m.resolution.map(|r| r.get());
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
    let albedo_texture = match &m.albedo_texture {
        None => None,
        Some(_) if m.albedo.is_some() => {
            return Err(Error::invalid(what("give albedo or albedo_texture, not both")));
        }
        Some(_) if mesh.material_uvs.is_none() => {
            return Err(Error::invalid(what("albedo_texture needs material UVs (OBJ vt, glTF TEXCOORD_0)")));
        }
        Some(t) => {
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
    let albedo = m.albedo.unwrap_or(Rgb(Vec3::splat(0.5))).0;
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
