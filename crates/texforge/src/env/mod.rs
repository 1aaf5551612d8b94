//! Environment maps: directions, cube faces and nets, lat-long, Blinn-Newell
//! and sphere maps, conversions between them by integration over each output
//! texel's footprint on the sphere, exact solid angles, mip chains and SH
//! irradiance. Conventions (cube face order and orientation, lat-long
//! directions) are those of docs/conventions.md.
//!
//! Files (private; everything a user needs is re-exported here):
//! - `dir`: direction <-> texture coordinates for every projection, ties and poles
//! - `cube`: [`CubeMap`], nets (crosses, strips), the seamless bordered cube
//! - `source`, `target`: what a conversion reads (bilinear, seamless) and writes
//! - `resample`: [`Sampling`], the conversions, and which sampling serves which source
//! - `lookups` (`Point`, `Footprint`), `boxes` (`Linear`), `area` (`Area`): one file per sampling
//! - `linear`: the source as a limited piecewise-linear function, integrated exactly over boxes
//! - `remap`, `polygon`, `interfaces`: the area sampling's integrators, polygon geometry, edge texels
//! - `mips`: solid-angle-weighted cube and lat-long mip chains
//! - `sh`: 9 SH radiance / irradiance coefficients

mod area;
mod boxes;
mod cube;
mod dir;
mod interfaces;
mod linear;
mod lookups;
mod mips;
mod polygon;
mod remap;
mod resample;
mod sh;
mod source;
mod target;

pub use cube::{BorderedCube, CubeMap, Net, from_net, to_net};
pub use dir::{
    Face, Projection, atan2_fast, blinn_newell_dir, blinn_newell_uv, cube_coords, cube_dir, cube_texel_solid_angle,
    equirect_texel_solid_angle, latlong_dir, latlong_uv, sphere_dir, sphere_uv,
};
pub use mips::{cube_mips, equirect_mips};
pub use resample::{Sampling, mean_samples, to_cube, to_panorama};
pub use sh::{SH9_ORDER, cosine_lobe, eval_sh9, irradiance_json, sh9_basis, sh9_irradiance, sh9_radiance};
pub use source::Source;

use crate::error::{Error, Result};
use crate::image::{AlphaMode, Image, Levels, Texture};

/// Every layout `texforge env` reads and writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Layout {
    /// A cube-map texture (KTX2 faceCount 6).
    Cube,
    /// Six files, one per face.
    Faces,
    Net(Net),
    Panorama(Projection),
}

impl Layout {
    pub const ALL: [Layout; 9] = [
        Layout::Cube,
        Layout::Faces,
        Layout::Net(Net::HCross),
        Layout::Net(Net::VCross),
        Layout::Net(Net::HStrip),
        Layout::Net(Net::VStrip),
        Layout::Panorama(Projection::LatLong),
        Layout::Panorama(Projection::BlinnNewell),
        Layout::Panorama(Projection::Sphere),
    ];

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Layout::Cube => "cube",
            Layout::Faces => "faces",
            Layout::Net(n) => n.name(),
            Layout::Panorama(Projection::LatLong) => "latlong",
            Layout::Panorama(Projection::BlinnNewell) => "blinn-newell",
            Layout::Panorama(Projection::Sphere) => "sphere",
        }
    }

    #[must_use]
    pub fn parse(name: &str) -> Option<Layout> {
        Self::ALL.into_iter().find(|l| l.name().eq_ignore_ascii_case(name))
    }

    /// True for the layouts that hold a cube (cube, faces, crosses, strips).
    #[must_use]
    pub fn is_cube(self) -> bool {
        !matches!(self, Layout::Panorama(_))
    }

    /// The shapes [`detect`](Self::detect) reads, for messages.
    pub const SHAPES: &'static str = "2:1 latlong, 4:3 hcross, 3:4 vcross, 6:1 hstrip, 1:6 vstrip, 1:1 sphere";

    /// False where a single w x h image cannot be a panorama of this layout
    /// without forcing: lat-long and Blinn-Newell are 2:1, the sphere map is
    /// square (any other layout: true; nets check their own cells).
    #[must_use]
    pub fn fits(self, w: u32, h: u32) -> bool {
        match self {
            Layout::Panorama(Projection::Sphere) => w == h,
            Layout::Panorama(_) => w as u64 == 2 * h as u64,
            _ => true,
        }
    }

    /// False for the layout whose maps have no mip chain (the sphere map).
    #[must_use]
    pub fn has_mips(self) -> bool {
        self != Layout::Panorama(Projection::Sphere)
    }

    /// The layout a single image of w x h has by its shape: 2:1 lat-long
    /// (Blinn-Newell is 2:1 too: the caller names it), 6:1 / 1:6 strips,
    /// 4:3 / 3:4 crosses, 1:1 sphere map.
    #[must_use]
    pub fn detect(w: u32, h: u32) -> Option<Layout> {
        let (w, h) = (w as u64, h as u64);
        if w == 0 || h == 0 {
            None
        } else if w == 2 * h {
            Some(Layout::Panorama(Projection::LatLong))
        } else if w == 6 * h {
            Some(Layout::Net(Net::HStrip))
        } else if h == 6 * w {
            Some(Layout::Net(Net::VStrip))
        } else if 3 * w == 4 * h && w % 4 == 0 {
            Some(Layout::Net(Net::HCross))
        } else if 4 * w == 3 * h && w % 3 == 0 {
            Some(Layout::Net(Net::VCross))
        } else if w == h {
            Some(Layout::Panorama(Projection::Sphere))
        } else {
            None
        }
    }
}

/// An environment map: a cube or a single-image projection of the sphere.
#[derive(Debug, Clone, PartialEq)]
pub enum EnvMap {
    Cube(CubeMap),
    Panorama { projection: Projection, image: Image },
}

impl EnvMap {
    /// Read one image as `layout` (a net or a panorama). A lat-long or
    /// Blinn-Newell map must be 2:1 and a sphere map square unless `force`
    /// (see [`Layout::fits`]).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when the image is not of the layout's shape, or
    /// `layout` is one that a single image cannot hold.
    pub fn from_image(image: Image, layout: Layout, force: bool) -> Result<EnvMap> {
        let (w, h) = (image.width(), image.height());
        match layout {
            Layout::Net(net) => Ok(EnvMap::Cube(from_net(&image, net)?)),
            Layout::Panorama(p) => {
                if !force && !layout.fits(w, h) {
                    let want = if p == Projection::Sphere { "square" } else { "2:1 (twice as wide as tall)" };
                    return Err(Error::invalid(format!(
                        "{w}x{h} is not {want}, as a {} map must be (forced, it is used as it is)",
                        layout.name()
                    )));
                }
                Ok(EnvMap::Panorama { projection: p, image })
            }
            Layout::Cube | Layout::Faces => Err(Error::invalid(format!(
                "a single {w}x{h} image is not a {} (give a KTX2 cube map or six face files)",
                layout.name()
            ))),
        }
    }

    /// The map one file holds: a KTX2 cube map (faceCount 6) as a cube, any
    /// other image as `layout`, or as the layout its shape implies
    /// ([`Layout::detect`]).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when the texture is not of `layout`, or its
    /// layout cannot be told from its shape.
    pub fn from_texture(texture: &Texture, layout: Option<Layout>, force: bool) -> Result<EnvMap> {
        if texture.is_cube() {
            if let Some(from) = layout
                && from != Layout::Cube
            {
                return Err(Error::invalid(format!("is a cube map, not a {}", from.name())));
            }
            let faces = texture.levels.base()[..6].to_vec();
            return Ok(EnvMap::Cube(CubeMap::new(faces)?));
        }
        let layout = image_layout(texture.base(), layout)?;
        EnvMap::from_image(texture.base().clone(), layout, force)
    }

    /// [`from_texture`](Self::from_texture) of a texture given away: a
    /// single image is moved into the map, not copied.
    ///
    /// # Errors
    /// As [`from_texture`](Self::from_texture).
    pub fn from_texture_owned(texture: Texture, layout: Option<Layout>, force: bool) -> Result<EnvMap> {
        if texture.is_cube() {
            return EnvMap::from_texture(&texture, layout, force);
        }
        let layout = image_layout(texture.base(), layout)?;
        EnvMap::from_image(texture.into_base(), layout, force)
    }

    #[must_use]
    pub fn channels(&self) -> usize {
        match self {
            EnvMap::Cube(c) => c.channels(),
            EnvMap::Panorama { image, .. } => image.channels(),
        }
    }

    /// The image whose metadata (colour space, alpha, semantic) outputs keep.
    fn meta(&self) -> &Image {
        match self {
            EnvMap::Cube(c) => c.face(Face::PosX),
            EnvMap::Panorama { image, .. } => image,
        }
    }

    #[must_use]
    pub fn source(&self) -> Source<'_> {
        match self {
            EnvMap::Cube(c) => Source::cube(c),
            EnvMap::Panorama { projection, image } => Source::panorama(image, *projection),
        }
    }

    /// The `--size` that keeps this map's texel density at the cube face
    /// centres / the equator (4 faces of n texels around = a lat-long of width
    /// 4n, height 2n; a sphere map of diameter 2n): face size for cube
    /// layouts, height for lat-long and Blinn-Newell, diameter for the sphere.
    #[must_use]
    pub fn default_size(&self, to: Layout) -> u32 {
        // the density as a cube face size
        let n = match self {
            EnvMap::Cube(c) => c.size() as f64,
            EnvMap::Panorama { projection: Projection::Sphere, image } => image.height() as f64 / 2.0,
            EnvMap::Panorama { image, .. } => image.width() as f64 / 4.0,
        };
        let s = if to.is_cube() { n } else { 2.0 * n };
        (s.round() as u32).max(1)
    }

    /// This map in layout `to` at `size` (see [`default_size`](Self::default_size)).
    /// Where the layout holds the same texels (any cube layout from a cube of
    /// that size, the same panorama at the same size) they are copied exactly.
    pub fn convert(&self, to: Layout, size: u32, sampling: Sampling) -> EnvMap {
        let same = match (self, to) {
            (EnvMap::Cube(c), t) => t.is_cube() && c.size() == size,
            (EnvMap::Panorama { projection, image }, Layout::Panorama(p)) => {
                *projection == p && image.height() == size && panorama_width(p, size) == image.width()
            }
            _ => false,
        };
        if same {
            return self.clone();
        }
        if self.straight_alpha() {
            // filter colour premultiplied by alpha, then divide again
            return self.map_images(Image::to_premultiplied).convert(to, size, sampling).map_images(Image::to_straight);
        }
        let out = match to {
            Layout::Panorama(p) => EnvMap::Panorama {
                projection: p,
                image: resample::to_panorama(&self.source(), p, panorama_width(p, size), size, sampling),
            },
            _ => EnvMap::Cube(resample::to_cube(&self.source(), size, sampling)),
        };
        out.with_meta_of(self.meta())
    }

    fn straight_alpha(&self) -> bool {
        let m = self.meta();
        m.has_alpha() && m.alpha == AlphaMode::Straight
    }

    /// The same map with `f` applied to every image.
    fn map_images(&self, f: impl Fn(&Image) -> Image) -> EnvMap {
        match self {
            EnvMap::Cube(c) => EnvMap::Cube(CubeMap::from_faces(c.faces().iter().map(&f).collect())),
            EnvMap::Panorama { projection, image } => EnvMap::Panorama { projection: *projection, image: f(image) },
        }
    }

    fn with_meta_of(self, meta: &Image) -> EnvMap {
        match self {
            EnvMap::Cube(c) => {
                EnvMap::Cube(CubeMap::from_faces(c.into_faces().into_iter().map(|f| f.with_meta_of(meta)).collect()))
            }
            EnvMap::Panorama { projection, image } => EnvMap::Panorama { projection, image: image.with_meta_of(meta) },
        }
    }

    /// The mip chain of this map (level 0 first): solid-angle weighted,
    /// seamless across cube edges, cos(latitude) weighted on lat-long maps.
    ///
    /// # Errors
    /// [`Error::Unsupported`] for a sphere map (see [`Layout::has_mips`]).
    pub fn mips(&self) -> Result<Vec<EnvMap>> {
        if self.straight_alpha() {
            let levels = self.map_images(Image::to_premultiplied).mips()?;
            return Ok(levels.into_iter().map(|l| l.map_images(Image::to_straight)).collect());
        }
        Ok(match self {
            EnvMap::Cube(c) => mips::cube_mips(c).into_iter().map(EnvMap::Cube).collect(),
            EnvMap::Panorama { projection, .. } if !Layout::Panorama(*projection).has_mips() => {
                return Err(Error::unsupported("mips of a sphere map (convert to a cube or latlong first)"));
            }
            EnvMap::Panorama { projection, image } => mips::equirect_mips(image)
                .into_iter()
                .map(|image| EnvMap::Panorama { projection: *projection, image })
                .collect(),
        })
    }
}

/// The layout of a single image: `layout`, or the one its shape implies.
fn image_layout(image: &Image, layout: Option<Layout>) -> Result<Layout> {
    let (w, h) = (image.width(), image.height());
    match layout {
        Some(Layout::Cube) => Err(Error::invalid("is not a cube map (KTX2 with faceCount 6)")),
        Some(l) => Ok(l),
        None => Layout::detect(w, h).ok_or_else(|| Error::invalid(undetected(w, h, "name the layout"))),
    }
}

/// Why an image's layout is unknown, with `fix` (how the caller names it).
fn undetected(w: u32, h: u32, fix: &str) -> String {
    format!("cannot tell the layout of a {w}x{h} image ({}): {fix}", Layout::SHAPES)
}

/// What a conversion makes: the layout, its size (None: the source's
/// density, [`EnvMap::default_size`]) and the sampling, checked before any
/// map is read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConvertOptions {
    /// The output layout.
    pub to: Layout,
    /// Face size (cube layouts), height (lat-long, Blinn-Newell) or diameter (sphere map).
    pub size: Option<u32>,
    /// How each output texel samples the source.
    pub sampling: Sampling,
}

impl ConvertOptions {
    /// The options' ranges: a size of at least 1, a sampling scale above 0
    /// and at least one sample.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the field out of range.
    pub fn check(&self) -> Result<()> {
        if self.size == Some(0) {
            return Err(Error::parameter("size", "at least 1", 0));
        }
        self.sampling.check()
    }

    /// The size for `map`: the one given, else the map's own density.
    #[must_use]
    pub fn size_for(&self, map: &EnvMap) -> u32 {
        self.size.unwrap_or_else(|| map.default_size(self.to))
    }
}

/// The width of a panorama of height h: 2h for the equirectangular maps, h for the sphere.
#[must_use]
pub fn panorama_width(p: Projection, h: u32) -> u32 {
    if p == Projection::Sphere { h } else { 2 * h }
}

/// Levels (largest first) of one layout as a texture: a cube map texture
/// for `cube`, one image per level for nets and panoramas. `Faces` gives
/// the cube texture as well (the caller writes each face).
#[must_use]
pub fn to_texture(levels: Vec<EnvMap>, layout: Layout) -> Texture {
    // (the faces and images moved, not copied)
    let images: Vec<Vec<Image>> = levels
        .into_iter()
        .map(|e| match (e, layout) {
            (EnvMap::Cube(c), Layout::Net(net)) => vec![to_net(&c, net)],
            (EnvMap::Cube(c), _) => c.into_faces(),
            (EnvMap::Panorama { image, .. }, _) => vec![image],
        })
        .collect();
    let faces = images[0].len() as u32;
    let levels = if images.len() == 1 {
        Levels::Singular(images.into_iter().next().expect("one level"))
    } else {
        Levels::Mip(images)
    };
    Texture { faces, layers: 1, is_array: false, levels }
}

/// One face's levels of a cube chain, as a texture of its own.
#[must_use]
pub fn face_texture(levels: &[EnvMap], face: Face) -> Texture {
    let images: Vec<Image> = levels
        .iter()
        .map(|e| match e {
            EnvMap::Cube(c) => c.face(face).clone(),
            EnvMap::Panorama { .. } => panic!("face_texture of a panorama"),
        })
        .collect();
    if images.len() == 1 { Texture::single(images.into_iter().next().expect("one")) } else { Texture::mip(images) }
}
