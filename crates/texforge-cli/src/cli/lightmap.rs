//! `texforge lightmap SCENE.toml -o OUT [--padding N] [--ao FILE] [--mask FILE]
//! [--unwrap [--mesh-out FILE]]` plus the shared texture-read options and the global --quiet.

use std::path::{Path, PathBuf};

use clap::Args;

use super::{CliError, InputArgs, Outputs, format_label, wrote_line};
use texforge::error::ResultExt;
use texforge::image::{Image, Texture};
use texforge::io::check_parent;
use texforge::lightmap::{self, BakeOptions, Scene, SceneOptions};
use texforge::mesh::{write_glb, write_obj};

#[derive(Debug, Args)]
pub struct LightmapArgs {
    /// The scene file (TOML: [[mesh]], [[light]], [sky], [settings]).
    pub scene: PathBuf,
    /// Light-map file (.exr, or .ktx2 / .png through the common writers); with
    /// several baked meshes it must contain `{mesh}`, replaced by each mesh's name.
    #[arg(short, long, value_name = "OUT")]
    pub output: PathBuf,
    /// Dilation passes that fill empty and invalid texels from valid neighbours.
    #[arg(long, value_name = "N", default_value_t = BakeOptions::default().padding)]
    pub padding: u32,
    /// Also write an ambient-occlusion map (one channel; `{mesh}` as for -o).
    #[arg(long, value_name = "FILE")]
    pub ao: Option<PathBuf>,
    /// Also write the texel validity mask: 1 valid, 0.5 invalid (sees back faces), 0 empty.
    #[arg(long, value_name = "FILE")]
    pub mask: Option<PathBuf>,
    /// Output encoding, as for `convert`: EXR half | float (default half); KTX2
    /// rgba16f (default) | rgb9e5 | rgba32f ...; PNG 16 | 8 (clamped to [0, 1]).
    #[arg(long, value_name = "F")]
    pub format: Option<String>,
    /// Generate light-map UVs for meshes without them (charts of similar normal,
    /// projected and packed with `max(2, --padding)` texels between charts).
    #[arg(long)]
    pub unwrap: bool,
    /// With --unwrap: where to write each unwrapped mesh with its light-map UVs
    /// as TEXCOORD_1 (.glb) or as its vt (.obj); `{mesh}` as for -o. Default:
    /// beside the light map, OUT with the extension .glb.
    #[arg(long, value_name = "FILE")]
    pub mesh_out: Option<PathBuf>,
    /// Stitch seams: make bilinear lookups agree on both sides of chart
    /// borders that meet in 3D (least squares, after dilation).
    #[arg(long)]
    pub stitch: bool,
    /// How the sky and the material textures are read.
    #[command(flatten)]
    pub input: InputArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum MeshFormat {
    Glb,
    Obj,
}

/// `pattern` with `{mesh}` replaced; several meshes need the placeholder.
fn output_for(pattern: &Path, mesh: &str, several: bool) -> Result<PathBuf, CliError> {
    let s = pattern.to_string_lossy();
    if several && !s.contains("{mesh}") {
        return Err(CliError::Usage(format!(
            "{}: the scene bakes several meshes: put {{mesh}} in the output name",
            pattern.display()
        )));
    }
    Ok(PathBuf::from(s.replace("{mesh}", mesh)))
}

pub fn run(args: LightmapArgs) -> Result<(), CliError> {
    if args.mesh_out.is_some() && !args.unwrap {
        return Err(CliError::Usage("--mesh-out writes unwrapped meshes: it needs --unwrap".into()));
    }
    let opts = BakeOptions { padding: args.padding, ao: args.ao.is_some(), stitch: args.stitch, ..Default::default() };
    opts.check()?;
    let scene_opts =
        SceneOptions { unwrap: args.unwrap.then_some(args.padding.max(2)), read: args.input.read_options() };
    let scene = Scene::load_with(&args.scene, &scene_opts)?;
    let names: Vec<&str> = scene.meshes.iter().filter(|m| m.bake).map(|m| m.mesh.name.as_str()).collect();
    if names.is_empty() {
        return Err(CliError::Job(texforge::Error::invalid("no mesh has bake = true").at(&args.scene)));
    }
    let several = names.len() > 1;
    // every output path is checked before the (long) bake
    let mut targets = vec![];
    for name in &names {
        let mut t = vec![];
        for pattern in [Some(&args.output), args.ao.as_ref(), args.mask.as_ref()] {
            let Some(path) = pattern.map(|p| output_for(p, name, several)).transpose()? else {
                t.push(None);
                continue;
            };
            let encoding = lightmap::encoding_for(&path, args.format.as_deref()).map_err(CliError::arg)?;
            check_parent(&path).map_err(CliError::arg)?;
            t.push(Some((path, encoding)));
        }
        targets.push(t);
    }
    // unwrapped meshes are written beside their light maps
    let mut mesh_targets = vec![];
    for name in &names {
        let unwrapped = scene.meshes.iter().any(|m| m.mesh.name == *name && m.unwrapped.is_some());
        if !unwrapped {
            mesh_targets.push(None);
            continue;
        }
        let path = match &args.mesh_out {
            Some(p) => output_for(p, name, several)?,
            None => output_for(&args.output, name, several)?.with_extension("glb"),
        };
        let format = match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("glb") => MeshFormat::Glb,
            Some("obj") => MeshFormat::Obj,
            _ => {
                return Err(CliError::Usage(format!(
                    "{}: unwrapped meshes are written as .glb or .obj",
                    path.display()
                )));
            }
        };
        check_parent(&path).map_err(CliError::arg)?;
        mesh_targets.push(Some((path, format)));
    }
    let quiet = super::quiet();
    let bar =
        super::progress_bar(lightmap::total_rows(&scene), "baking {bar:40} {pos}/{len} rows, {elapsed} (eta {eta})");
    if !quiet && lightmap::emits_nothing(&scene) {
        eprintln!(
            "texforge: warning: {}: no light, sky or emissive mesh: the light map is black",
            args.scene.display()
        );
    }
    let maps = lightmap::bake(&scene, &opts, &|n| bar.inc(n)).at(&args.scene)?;
    bar.finish_and_clear();
    // the light, AO, mask and mesh files of every mesh appear together
    let mut outputs = Outputs::begin();
    let mut write = |path: &Path, image: &Image, meaning: &str, encoding| -> Result<(), CliError> {
        lightmap::write_map(path, image, meaning, encoding)?;
        let tex = Texture::single(image.clone());
        outputs.wrote(wrote_line(path, &format_label(&tex, encoding), &tex));
        Ok(())
    };
    let mut mesh_lines = vec![];
    for ((map, t), mt) in maps.iter().zip(&targets).zip(&mesh_targets) {
        let st = map.stats;
        super::figure(
            &format!("mesh {}", map.name),
            serde_json::json!({
                "valid": st.valid, "invalid": st.invalid, "empty": st.empty, "filled": st.filled,
                "overlapping": st.overlapping, "samples": st.samples, "rays": st.rays,
            }),
        );
        if !quiet {
            if let Some(u) = scene.meshes.iter().find(|m| m.mesh.name == map.name).and_then(|m| m.unwrapped) {
                eprintln!(
                    "texforge: mesh '{}': unwrapped into {} charts, {:.3} texels per unit",
                    map.name, u.charts, u.texels_per_unit
                );
            }
            if let Some(s) = map.seams {
                eprintln!(
                    "texforge: mesh '{}': stitched {} seam edges, mean mismatch {:.4} -> {:.4}",
                    map.name, s.edges, s.before, s.after
                );
            }
            if map.stats.overlapping > 0 {
                eprintln!(
                    "texforge: warning: {}: mesh '{}': {} texels have overlapping light-map UVs",
                    args.scene.display(),
                    map.name,
                    map.stats.overlapping
                );
            }
            if map.stats.valid == 0 {
                eprintln!(
                    "texforge: warning: {}: mesh '{}': no valid texel (UVs outside [0, 1], or all see back faces)",
                    args.scene.display(),
                    map.name
                );
            }
        }
        if let Some((p, e)) = &t[0] {
            write(p, &map.light, lightmap::VALUE_MEANING, *e)?;
        }
        if let (Some((p, e)), Some(ao)) = (&t[1], &map.ao) {
            write(p, ao, "ambient occlusion: cosine-weighted unoccluded fraction", *e)?;
        }
        if let Some((p, e)) = &t[2] {
            write(p, &map.mask, "texel validity: 1 valid, 0.5 invalid (sees back faces), 0 empty", *e)?;
        }
        if let Some((p, format)) = mt {
            let mesh = &scene.meshes.iter().find(|m| m.mesh.name == map.name).expect("baked mesh").mesh;
            let (written, what) = match format {
                MeshFormat::Glb => (write_glb(p, mesh)?, "glTF"),
                MeshFormat::Obj => (write_obj(p, mesh)?, "OBJ"),
            };
            let set = if *format == MeshFormat::Glb { "TEXCOORD_1" } else { "light-map UVs as vt" };
            mesh_lines.push(format!("wrote {} ({what}, {} vertices, {set})", p.display(), written.vertices));
        }
    }
    for line in mesh_lines {
        outputs.wrote(line);
    }
    outputs.finish()
}
