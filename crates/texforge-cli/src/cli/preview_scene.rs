//! `texforge preview SCENE.toml -o OUT.png`: the scene seen by its camera
//! (or one that frames it), light maps it asks for baked first; and
//! `texforge preview LIGHTMAP --scene SCENE.toml`: a baked light map on its mesh.

use super::preview::{Panel, PreviewArgs, ToneArg, develop, write};
use super::{CliError, usage};
use texforge::Error;
use texforge::io::{self, FileFormat};
use texforge::lightmap::{self, BakeOptions};
use texforge::preview::{self, SceneView};
use texforge::scene::{LightMap, Scene, SceneOptions};

pub(super) fn run(args: &PreviewArgs, panels: &[Panel], format: FileFormat, is_scene: bool) -> Result<(), CliError> {
    let input = args.input.as_path();
    let out = args.out.output.as_path();
    for (flag, set) in [
        ("--env", args.env.is_some()),
        ("--force", args.force),
        ("--orthographic", args.orthographic),
        ("--normal-map", args.normal_map),
        ("--y-down", args.y_down),
        ("--plane", args.plane),
        ("--height-map", args.height_map),
        ("--size", args.size.is_some()),
    ] {
        if set {
            return Err(CliError::Usage(format!(
                "{flag} previews a texture on its own; a scene sets its materials in the file"
            )));
        }
    }
    if is_scene && args.scene.is_some() {
        return Err(usage(input, "--scene takes a light map as the input, not a scene file"));
    }
    if !args.exposure.is_finite() {
        return Err(CliError::Usage(format!("--exposure must be a finite number, got {}", args.exposure)));
    }
    let views = panels
        .iter()
        .map(|p| {
            let view = SceneView {
                width: p.view.width,
                height: p.view.height,
                ssaa: p.view.ssaa,
                interpolation: p.view.interpolation,
                derivatives: p.view.derivatives,
                show: args.show.show(),
                gouraud: p.gouraud,
                shadows: p.shadows,
                filter: p.filter.as_deref().map(preview::sampler_named).transpose()?,
                tessellation: args.tessellation,
            };
            if view.filter.is_some_and(|s| s.footprint == texforge::sample::Footprint::Rip) {
                return Err(CliError::Usage(
                    "--filter rip: a scene's textures have mip levels; set filter = \"rip\" on a texture in the file"
                        .into(),
                ));
            }
            if let Some(n) = view.tessellation
                && !(1..=preview::MAX_TESSELLATION).contains(&n)
            {
                return Err(CliError::Usage(format!(
                    "--tessellation must be in [1, {}], got {n}",
                    preview::MAX_TESSELLATION
                )));
            }
            texforge::raster::RenderOptions {
                width: view.width,
                height: view.height,
                ssaa: view.ssaa,
                ..Default::default()
            }
            .check()?;
            Ok((p.label.clone(), view))
        })
        .collect::<Result<Vec<_>, CliError>>()?;
    super::check_output(out)?;
    let read = args.input_args.read_options();
    let scene_path = if is_scene { input } else { args.scene.as_deref().expect("a scene or --scene") };
    let mut scene = Scene::load_with(scene_path, &SceneOptions { unwrap: None, read })?;
    if !is_scene {
        attach_light_map(&mut scene, args, input, scene_path)?;
    }
    if scene.meshes.iter().any(|m| m.shading.light_map == Some(LightMap::Bake)) {
        let bar =
            super::progress_bar(lightmap::total_rows(&scene), "baking light maps {bar:40} {pos}/{len} rows, {elapsed}");
        preview::bake_light_maps(&mut scene, &BakeOptions::default(), &|n| bar.inc(n)).map_err(|e| e.at(scene_path))?;
        bar.finish_and_clear();
    }
    let reinhard = match args.tonemap {
        // an HDR sky is seen in the background and in reflections
        ToneArg::Auto => format == FileFormat::Png && scene.sky_map.is_some(),
        ToneArg::None => false,
        ToneArg::Reinhard => true,
    };
    let mut shots = vec![];
    for (label, view) in &views {
        let shot = preview::scene(&scene, view).map_err(|e| e.at(scene_path))?;
        // (triangles of zero area in fixed point are skipped as a matter of course: edge-on, or
        // smaller than a sub-pixel after tessellation; lookups that were not finite are news)
        if shot.lookups.nonfinite > 0 {
            super::note(format!(
                "{}: {label}: {} lookups had coordinates that are not finite",
                scene_path.display(),
                shot.lookups.nonfinite
            ));
        }
        let mut image = shot.image;
        develop(&mut image, args.exposure, reinhard);
        shots.push((label.clone(), image));
    }
    write(out, format, shots, !args.compare.is_empty())
}

/// The light map in `input` put on its mesh of the scene: `--mesh`, or the only baked one.
fn attach_light_map(
    scene: &mut Scene,
    args: &PreviewArgs,
    input: &std::path::Path,
    scene_path: &std::path::Path,
) -> Result<(), CliError> {
    let baked: Vec<usize> = (0..scene.meshes.len()).filter(|&i| scene.meshes[i].bake).collect();
    let index = match &args.mesh {
        Some(name) => scene
            .meshes
            .iter()
            .position(|m| m.mesh.name == *name)
            .ok_or_else(|| usage(scene_path, format!("--mesh: the scene has no mesh named '{name}'")))?,
        None if baked.len() == 1 => baked[0],
        None => {
            let names: Vec<&str> = baked.iter().map(|&i| scene.meshes[i].mesh.name.as_str()).collect();
            return Err(usage(
                scene_path,
                format!(
                    "the scene bakes {} meshes ({}): name the light map's with --mesh",
                    names.len(),
                    names.join(", ")
                ),
            ));
        }
    };
    let loaded = io::read(input, &args.input_args.read_options())?;
    if loaded.texture.faces != 1 || loaded.texture.layers != 1 {
        return Err(Error::invalid("a light map is one 2-D texture").at(input).into());
    }
    scene.meshes[index].shading.light_map = Some(LightMap::from_image(loaded.texture.base()).map_err(|e| e.at(input))?);
    Ok(())
}
