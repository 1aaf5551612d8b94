//! `texforge preview TEXTURE|SCENE.toml -o OUT.png [options]`: a scene
//! file seen by its camera; or a texture on a floor receding to the
//! horizon, an environment map on a mirror ball before its own background,
//! a normal or height map on a lit ball, a light map on its mesh; through a
//! chosen filter, or several side by side.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::{CliError, InputArgs, OutputArg, Outputs, usage};
use texforge::Error;
use texforge::env::{EnvMap, Layout, Projection};
use texforge::filter::Address;
use texforge::image::{Levels, Texture};
use texforge::io::{self, Encoding, FileFormat};
use texforge::mip::MipOptions;
use texforge::preview::{self, FloorView, LitView, MirrorView, Show};
use texforge::raster::{Derivatives, Interpolation};
use texforge::sample::{Footprint, SampledTexture};

#[derive(Debug, Args)]
pub struct PreviewArgs {
    /// A scene file (.toml: meshes, lights, sky, camera; see docs/scene.md),
    /// or the texture to preview (any file texforge reads; a mip chain in it
    /// is used as stored).
    pub input: PathBuf,
    #[command(flatten)]
    pub out: OutputArg,
    /// Image width in pixels.
    #[arg(long, value_name = "W", default_value_t = 1280)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, value_name = "H", default_value_t = 720)]
    pub height: u32,
    /// Supersampling: an N x N grid of samples per pixel (reference images).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub ssaa: u32,
    /// Texture filter: nearest, bilinear, trilinear, rip, aniso[N] (N probes
    /// at most, default 16), ewa[N]. Default: aniso16, or for a scene each
    /// texture's own.
    #[arg(long, value_name = "NAME")]
    pub filter: Option<String>,
    /// Interpolate texture coordinates linearly in screen space (wrong under
    /// perspective: the kink along the floor's diagonal), for comparison.
    #[arg(long)]
    pub affine: bool,
    /// Take derivatives as differences across 2 x 2 pixel quads, as GPUs do,
    /// instead of exactly.
    #[arg(long)]
    pub quad_derivatives: bool,
    /// What pixels show: the texture, the mip level (lod: level 0 red, 1
    /// orange, 2 yellow, 3 green, 4 cyan, 5 blue, 6 violet, 7 magenta, 8+ white) or the footprint's
    /// anisotropy (aniso: 1 blue, 2 cyan, 4 green, 8 yellow, 16 red).
    #[arg(long, value_enum, default_value_t = ShowArg::Color)]
    pub show: ShowArg,
    /// Render several settings side by side, each labelled: filter names,
    /// `affine` and `perspective`, `quad` and `exact`, and for scenes
    /// `gouraud` and `phong`, `shadows` and `no-shadows`, e.g.
    /// `--compare nearest,trilinear,aniso16,ewa`.
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub compare: Vec<String>,
    /// Preview an environment map as a mirror ball in front of its own
    /// background, the file read in this layout (latlong, blinn-newell, a
    /// net: hcross vcross hstrip vstrip). A cube map (KTX2 with six faces)
    /// is always previewed so.
    #[arg(long, value_name = "LAYOUT")]
    pub env: Option<String>,
    /// With --env latlong or blinn-newell: take an image that is not 2:1 as it is.
    #[arg(long)]
    pub force: bool,
    /// The mirror ball seen orthographically from +Z, filling the image's
    /// height (a square image then matches `texforge env --to sphere`).
    #[arg(long)]
    pub orthographic: bool,
    /// Preview a tangent-space normal map (n * 0.5 + 0.5 in RGB, as
    /// `texforge normal` writes) on a ball lit from the upper left, wrapped
    /// twice around it.
    #[arg(long)]
    pub normal_map: bool,
    /// With --normal-map: the DirectX convention (+Y down the image, green flipped).
    #[arg(long)]
    pub y_down: bool,
    /// With --normal-map or --height-map: on a lit plane (the map once
    /// across it, seen from the front and above) instead of the ball.
    #[arg(long)]
    pub plane: bool,
    /// Preview a height map (its first channel) bump-mapped on the lit ball
    /// at render time: the normals `texforge normal --operator central`
    /// makes of it with the same --height-range and --size.
    #[arg(long)]
    pub height_map: bool,
    /// With --height-map: world units spanned by the height values 0 to 1.
    #[arg(long, value_name = "H", default_value_t = 1.0, allow_negative_numbers = true)]
    pub height_range: f64,
    /// With --height-map: the world width of the whole texture (default: one unit per texel).
    #[arg(long, value_name = "W", allow_negative_numbers = true)]
    pub size: Option<f64>,
    /// How linear colour above 1 reaches the file: none (clipped in a PNG),
    /// reinhard (luminance L to L / (1 + L), hue kept); auto: reinhard for a
    /// PNG of a float (HDR) texture or environment map, none otherwise (an
    /// EXR keeps HDR; the lit ball's shading stays below 1).
    #[arg(long, value_enum, default_value_t = ToneArg::Auto)]
    pub tonemap: ToneArg,
    /// Scale colours by 2^EV before they are stored.
    #[arg(long, value_name = "EV", default_value_t = 0.0, allow_negative_numbers = true)]
    pub exposure: f32,
    /// Scenes: light at the vertices, interpolated (Gouraud), instead of per pixel.
    #[arg(long)]
    pub gouraud: bool,
    /// Scenes: no shadow rays.
    #[arg(long)]
    pub no_shadows: bool,
    /// Scenes: cut each displaced triangle into N^2 (default: from the screen,
    /// edges about a pixel, at most 64).
    #[arg(long, value_name = "N")]
    pub tessellation: Option<u32>,
    /// Preview a light map (INPUT) on its mesh in this scene: the scene's
    /// mesh named by --mesh, or its only baked one.
    #[arg(long, value_name = "SCENE")]
    pub scene: Option<PathBuf>,
    /// With --scene: the mesh the light map belongs to.
    #[arg(long, value_name = "NAME")]
    pub mesh: Option<String>,
    #[command(flatten)]
    pub input_args: InputArgs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ToneArg {
    Auto,
    None,
    Reinhard,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ShowArg {
    Color,
    Lod,
    Aniso,
}

impl ShowArg {
    pub(super) fn show(self) -> Show {
        match self {
            ShowArg::Color => Show::Color,
            ShowArg::Lod => Show::Lod,
            ShowArg::Aniso => Show::Aniso,
        }
    }
}

/// One panel's settings.
#[derive(Debug, Clone)]
pub(super) struct Panel {
    pub(super) label: String,
    /// None: each texture's own (scenes), aniso16 (the rest).
    pub(super) filter: Option<String>,
    pub(super) view: FloorView,
    pub(super) gouraud: bool,
    pub(super) shadows: bool,
}

impl Panel {
    fn filter(&self) -> &str {
        self.filter.as_deref().unwrap_or("aniso16")
    }
}

pub fn run(args: PreviewArgs) -> Result<(), CliError> {
    let input = args.input.as_path();
    let out = args.out.output.as_path();
    let format = super::output_format(out)?;
    if format == FileFormat::Ktx2 {
        return Err(usage(out, "a preview is an image: write .png (sRGB) or .exr (linear)"));
    }
    let view = FloorView {
        width: args.width,
        height: args.height,
        ssaa: args.ssaa,
        interpolation: if args.affine { Interpolation::Affine } else { Interpolation::Perspective },
        derivatives: if args.quad_derivatives { Derivatives::Quad } else { Derivatives::Analytic },
        show: args.show.show(),
    };
    let panels = panels(&args, view)?;
    let is_scene = input.extension().is_some_and(|e| e.eq_ignore_ascii_case("toml"));
    if is_scene || args.scene.is_some() {
        return super::preview_scene::run(&args, &panels, format, is_scene);
    }
    refuse_scene_options(&args, &panels)?;
    let layout = args
        .env
        .as_deref()
        .map(|name| match Layout::parse(name) {
            Some(l @ (Layout::Panorama(Projection::LatLong | Projection::BlinnNewell) | Layout::Net(_))) => Ok(l),
            _ => Err(CliError::Usage(format!(
                "--env must be latlong, blinn-newell, hcross, vcross, hstrip or vstrip, got {name}"
            ))),
        })
        .transpose()?;
    check_texture_options(&args)?;

    // every setting is checked before the input is read
    for p in &panels {
        preview::sampler_named(p.filter())?;
        texforge::raster::RenderOptions {
            width: p.view.width,
            height: p.view.height,
            ssaa: p.view.ssaa,
            ..Default::default()
        }
        .check()?;
    }
    super::check_output(out)?;
    let mut read = args.input_args.read_options();
    // normal maps are data: linear unless --color says otherwise (as `texforge normal` reads them)
    if (args.normal_map || args.height_map) && args.input_args.color == super::ColorArg::Auto {
        read.assume = Some(texforge::image::ColorSpace::Linear);
    }
    let loaded = io::read(input, &read)?;
    let reinhard = match args.tonemap {
        // (the lit ball's shading stays below 1 whatever the map)
        ToneArg::Auto => format == FileFormat::Png && loaded.source.float && !(args.normal_map || args.height_map),
        ToneArg::None => false,
        ToneArg::Reinhard => true,
    };
    let develop = |image: &mut texforge::Image| develop(image, args.exposure, reinhard);
    let texture = &loaded.texture;
    if texture.is_cube() || layout.is_some() {
        if args.show != ShowArg::Color {
            return Err(usage(input, "--show lod and aniso are for 2-D textures and scenes, not the mirror ball"));
        }
        let env = env_texture(texture, layout, args.force).map_err(|e| e.at(input))?;
        let mirror =
            MirrorView { width: args.width, height: args.height, ssaa: args.ssaa, orthographic: args.orthographic };
        let mut shots = Vec::new();
        for p in &panels {
            let sampler = preview::sampler_named(p.filter())?;
            if sampler.footprint == Footprint::Rip {
                return Err(CliError::Usage("--filter rip: environment maps have no rip levels".into()));
            }
            let mut image = preview::mirror(&env, &sampler, &mirror).map_err(|e| e.at(input))?.image;
            develop(&mut image);
            shots.push((p.label.clone(), image));
        }
        return write(out, format, shots, !args.compare.is_empty());
    }
    if args.orthographic {
        return Err(usage(input, "--orthographic is for environment maps (a cube map, or --env)"));
    }
    if args.normal_map || args.height_map {
        if texture.faces != 1 || texture.layers != 1 {
            return Err(Error::invalid("a normal or height map is one 2-D texture").at(input).into());
        }
        // a normal map decoded as `texforge normal --to-height` reads one (2 to 4 channels, 8-bit
        // or float, either Y convention) and stored again as n * 0.5 + 0.5, +Y up
        let decoded;
        let texture = if args.normal_map {
            let n = texforge::normal::decode(texture.base(), loaded.source.float, args.y_down)
                .map_err(|m| Error::invalid(m).at(input))?;
            let (w, h) = (n.width(), n.height());
            decoded =
                Texture::single(texforge::Image::from_vec(w, h, 3, n.data().iter().map(|v| v * 0.5 + 0.5).collect()));
            &decoded
        } else {
            texture
        };
        let map = mip_texture(texture).map_err(|e| e.at(input))?;
        let width = f64::from(texture.base().width());
        let slope = texforge::normal::gradient_scale(1.0, args.height_range, args.size.map_or(1.0, |s| s / width));
        let surface = if args.height_map {
            preview::Surface::Heights { map: &map, slope }
        } else {
            preview::Surface::Normals(&map)
        };
        // (the decode above applied --y-down)
        let view = LitView { width: args.width, height: args.height, ssaa: args.ssaa, y_down: false };
        let mut shots = Vec::new();
        for p in &panels {
            let sampler = preview::sampler_named(p.filter())?;
            if sampler.footprint == Footprint::Rip {
                return Err(CliError::Usage("--filter rip: the lit ball reads mip levels".into()));
            }
            let shot = if args.plane {
                preview::lit_plane(surface, &sampler, &view)
            } else {
                preview::lit(surface, &sampler, &view)
            };
            let mut image = shot.map_err(|e| e.at(input))?.image;
            develop(&mut image);
            shots.push((p.label.clone(), image));
        }
        return write(out, format, shots, !args.compare.is_empty());
    }
    if texture.faces != 1 || texture.layers != 1 {
        return Err(Error::unsupported(
            "previews of cube maps and arrays are not built yet: convert a face or layer to a 2-D texture first",
        )
        .at(input)
        .into());
    }
    let wants_rips = |p: &Panel| preview::sampler_named(p.filter()).is_ok_and(|s| s.footprint == Footprint::Rip);
    let mips = if panels.iter().all(wants_rips) { None } else { Some(mip_texture(texture).map_err(|e| e.at(input))?) };
    let rips = if panels.iter().any(wants_rips) { Some(rip_texture(texture).map_err(|e| e.at(input))?) } else { None };
    let mut shots = Vec::new();
    for p in &panels {
        let sampler = preview::sampler_named(p.filter())?;
        let Some(sampled) = (if sampler.footprint == Footprint::Rip { rips.as_ref() } else { mips.as_ref() }) else {
            continue;
        };
        let shot = preview::floor(sampled, &sampler, &p.view).map_err(|e| e.at(input))?;
        if shot.lookups.nonfinite > 0 {
            super::note(format!("{}: {} lookups had coordinates that are not finite", p.label, shot.lookups.nonfinite));
        }
        let mut image = shot.image;
        develop(&mut image);
        shots.push((p.label.clone(), image));
    }
    write(out, format, shots, !args.compare.is_empty())
}

/// The texture previews' option combinations.
// (checked here rather than by clap, whose messages take several lines)
fn check_texture_options(args: &PreviewArgs) -> Result<(), CliError> {
    if args.force && args.env.is_none() {
        return Err(CliError::Usage("--force needs --env (it takes a panorama that is not 2:1)".into()));
    }
    if args.y_down && !args.normal_map {
        return Err(CliError::Usage("--y-down needs --normal-map".into()));
    }
    if args.plane && !(args.normal_map || args.height_map) {
        return Err(CliError::Usage("--plane needs --normal-map or --height-map".into()));
    }
    if args.show != ShowArg::Color && (args.normal_map || args.height_map || args.env.is_some()) {
        return Err(CliError::Usage(
            "--show lod and aniso are for 2-D textures on the floor and for scenes, not the ball views".into(),
        ));
    }
    if [args.normal_map, args.height_map, args.env.is_some()].iter().filter(|&&b| b).count() > 1 {
        return Err(CliError::Usage("--normal-map, --height-map and --env preview different things: give one".into()));
    }
    if !args.height_range.is_finite() || args.size.is_some_and(|s| !(s > 0.0 && s.is_finite())) {
        return Err(CliError::Usage("--height-range must be finite and --size a positive number".into()));
    }
    if !args.exposure.is_finite() {
        return Err(CliError::Usage(format!("--exposure must be a finite number, got {}", args.exposure)));
    }
    Ok(())
}

/// The options only scenes take, refused for a texture.
fn refuse_scene_options(args: &PreviewArgs, panels: &[Panel]) -> Result<(), CliError> {
    for (flag, set) in [
        ("--gouraud", args.gouraud),
        ("--no-shadows", args.no_shadows),
        ("--tessellation", args.tessellation.is_some()),
        ("--mesh", args.mesh.is_some()),
    ] {
        if set {
            return Err(CliError::Usage(format!("{flag} is for scenes (a .toml input, or --scene)")));
        }
    }
    if panels.iter().any(|p| p.gouraud || !p.shadows) {
        return Err(CliError::Usage("--compare gouraud, phong, shadows and no-shadows are for scenes".into()));
    }
    Ok(())
}

/// Linear RGB times 2^ev, then (`reinhard`) each pixel scaled by 1 / (1 + L), L its luminance (Rec. 709).
pub(super) fn develop(image: &mut texforge::Image, ev: f32, reinhard: bool) {
    let s = 2f32.powf(ev);
    let c = image.channels();
    for px in image.data_mut().chunks_exact_mut(c) {
        px.iter_mut().take(3).for_each(|v| *v *= s);
        if reinhard && c >= 3 {
            let l = 0.2126 * px[0] + 0.7152 * px[1] + 0.0722 * px[2];
            let k = 1.0 / (1.0 + l.max(0.0));
            px.iter_mut().take(3).for_each(|v| *v *= k);
        }
    }
}

/// The environment map with its mip chain: stored, or built (seamless cube mips, lat-long mips).
fn env_texture(texture: &Texture, layout: Option<Layout>, force: bool) -> Result<SampledTexture, Error> {
    let env = EnvMap::from_texture(texture, layout, force)?;
    if texture.levels.len() > 1 && texture.is_cube() {
        return SampledTexture::new(texture);
    }
    preview::environment(&env)
}

/// The shots into one file (side by side under labels for --compare).
pub(super) fn write(
    out: &std::path::Path,
    format: FileFormat,
    mut shots: Vec<(String, texforge::Image)>,
    sheet: bool,
) -> Result<(), CliError> {
    let image = if sheet {
        preview::contact_sheet(&shots)
    } else {
        shots.pop().map(|(_, i)| i).ok_or_else(|| usage(out, "nothing to render"))?
    };
    // 8-bit sRGB PNG (what viewers expect of a picture), half-float linear EXR
    let encoding = if format == FileFormat::Png { Encoding::Png { bits: 8 } } else { Encoding::Exr { half: true } };
    let mut outputs = Outputs::begin();
    outputs.write(out, &Texture::single(image), encoding)?;
    outputs.finish()
}

/// The panels `--compare` asks for (one without it), each from `view` and `--filter`.
fn panels(args: &PreviewArgs, view: FloorView) -> Result<Vec<Panel>, CliError> {
    let one = Panel {
        label: args.filter.clone().unwrap_or_default(),
        filter: args.filter.clone(),
        view,
        gouraud: args.gouraud,
        shadows: !args.no_shadows,
    };
    if args.compare.is_empty() {
        return Ok(vec![one]);
    }
    args.compare
        .iter()
        .map(|name| {
            let name = name.trim();
            let mut p = Panel { label: name.to_string(), ..one.clone() };
            match name {
                "gouraud" => p.gouraud = true,
                "phong" => p.gouraud = false,
                "shadows" => p.shadows = true,
                "no-shadows" => p.shadows = false,
                "affine" => p.view.interpolation = Interpolation::Affine,
                "perspective" => p.view.interpolation = Interpolation::Perspective,
                "quad" => p.view.derivatives = Derivatives::Quad,
                "exact" => p.view.derivatives = Derivatives::Analytic,
                f => {
                    preview::sampler_named(f).map_err(|_| {
                        CliError::Usage(format!(
                            "--compare: '{f}' is none of nearest, bilinear, trilinear, rip, aniso[N], ewa[N], affine, perspective, quad, exact, gouraud, phong, shadows, no-shadows"
                        ))
                    })?;
                    p.filter = Some(f.to_string());
                }
            }
            Ok(p)
        })
        .collect()
}

/// The texture with mip levels: its own chain, or one built with the
/// defaults for its content (wrap: the floor repeats it).
fn mip_texture(texture: &Texture) -> Result<SampledTexture, Error> {
    if matches!(&texture.levels, Levels::Mip(l) if l.len() > 1) {
        return SampledTexture::new(texture);
    }
    let base = texture.base();
    SampledTexture::with_mips(base, &wrap(MipOptions::for_image(base)))
}

/// The texture with rip levels: its own, or built.
fn rip_texture(texture: &Texture) -> Result<SampledTexture, Error> {
    if matches!(&texture.levels, Levels::Rip { .. }) {
        return SampledTexture::new(texture);
    }
    let base = texture.base();
    SampledTexture::with_rips(base, &wrap(MipOptions::for_image(base)))
}

fn wrap(opts: MipOptions) -> MipOptions {
    MipOptions { address_u: Address::Wrap, address_v: Address::Wrap, ..opts }
}
