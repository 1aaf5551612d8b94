//! A texture made ready for lookups: every level as RGBA f32 texels
//! (colour premultiplied by alpha, so that filtering never bleeds the colour
//! of transparent texels), with its level structure and what it maps.

use crate::env::Projection;
use crate::error::{Error, Result};
use crate::image::{AlphaMode, Image, Levels, Texture, full_chain_len, level_size};
use crate::mip::{self, MipOptions};

/// What the texture's images are, which decides how a lookup reaches them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// A 2-D texture, addressed by (u, v) through the sampler's address modes.
    Plane,
    /// Six faces in KTX2 order, looked up by direction, filtered seamlessly across edges.
    Cube,
    /// A whole-sphere panorama (`Projection::LatLong` or `Projection::BlinnNewell`),
    /// looked up by direction: wraps in longitude, continuous over the poles.
    Panorama(Projection),
}

/// One level of one face: `w x h` RGBA texels, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Plane {
    pub w: u32,
    pub h: u32,
    pub texels: Vec<[f32; 4]>,
}

impl Plane {
    /// RGBA of `image`, premultiplied. One channel reads as gray (r, r, r, 1),
    /// like KTX2's `rrr1` swizzle; gray + alpha as (l, l, l, a); RG data as (r, g, 0, 1).
    fn of(image: &Image) -> Plane {
        let c = image.channels();
        let alpha = image.has_alpha();
        let straight = alpha && image.alpha == AlphaMode::Straight;
        let texels = image
            .data()
            .chunks_exact(c)
            .map(|p| {
                let mut t = match (c, alpha) {
                    (1, _) => [p[0], p[0], p[0], 1.0],
                    (2, true) => [p[0], p[0], p[0], p[1]],
                    (2, false) => [p[0], p[1], 0.0, 1.0],
                    (3, _) => [p[0], p[1], p[2], 1.0],
                    _ => [p[0], p[1], p[2], p[3]],
                };
                if straight {
                    let a = t[3];
                    for v in &mut t[..3] {
                        *v *= a;
                    }
                }
                t
            })
            .collect();
        Plane { w: image.width(), h: image.height(), texels }
    }

    #[inline]
    pub fn at(&self, x: usize, y: usize) -> [f32; 4] {
        self.texels[y * self.w as usize + x]
    }

    /// The 2 x 2 block at (x0, y0) in `Texels::quad`'s order when all four
    /// texels are inside the plane (None: a source resolves them one by one).
    #[inline]
    pub fn block(&self, x0: i64, y0: i64) -> Option<[[f32; 4]; 4]> {
        if x0 >= 0 && y0 >= 0 && x0 + 1 < i64::from(self.w) && y0 + 1 < i64::from(self.h) {
            let (x, y) = (x0 as usize, y0 as usize);
            return Some([self.at(x, y), self.at(x + 1, y), self.at(x, y + 1), self.at(x + 1, y + 1)]);
        }
        None
    }
}

/// A level of a chain: rip indices (x halvings, y halvings); mip level `l` is `(l, l)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Level {
    pub x: usize,
    pub y: usize,
}

impl Level {
    pub fn mip(l: usize) -> Level {
        Level { x: l, y: l }
    }
}

/// A texture ready for [`Lookup`](super::Lookup)s.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledTexture {
    kind: Kind,
    faces: usize,
    /// Some((x_count, y_count)) for rip levels, stored `[y * x_count + x]`.
    rip: Option<(usize, usize)>,
    /// `[level * faces + face]`.
    planes: Vec<Plane>,
    /// Stored levels per face (`planes.len() / faces`, kept: lookups ask per texel).
    per_face: usize,
    width: u32,
    height: u32,
}

impl SampledTexture {
    /// Layer 0 of `texture`, with the levels it has: a 2-D texture, or a cube
    /// map when it has six faces.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] when the levels do not follow the size rules of
    /// docs/conventions.md (a chain built by hand, say), or a face is not square.
    pub fn new(texture: &Texture) -> Result<Self> {
        let faces = texture.faces as usize;
        let kind = if faces == 6 { Kind::Cube } else { Kind::Plane };
        if faces != 1 && faces != 6 {
            return Err(Error::invalid(format!("a texture has 1 or 6 faces, this one {faces}")));
        }
        let base = texture.base();
        let (w, h) = (base.width(), base.height());
        if kind == Kind::Cube && w != h {
            return Err(Error::invalid(format!("cube faces must be square, these are {w}x{h}")));
        }
        let layer0 = |level: &Vec<Image>| level[..faces].to_vec();
        let (rip, levels): (Option<(usize, usize)>, Vec<Vec<Image>>) = match &texture.levels {
            Levels::Singular(l) => (None, vec![layer0(l)]),
            Levels::Mip(ls) => (None, ls.iter().map(layer0).collect()),
            Levels::Rip { x_count, y_count, levels } => {
                (Some((*x_count, *y_count)), levels.iter().map(layer0).collect())
            }
        };
        for (k, level) in levels.iter().enumerate() {
            let (i, j) = match rip {
                Some((xc, _)) => (k % xc, k / xc),
                None => (k, k),
            };
            let want = (level_size(w, i as u32), level_size(h, j as u32));
            if let Some(bad) = level.iter().find(|im| (im.width(), im.height()) != want) {
                return Err(Error::invalid(format!(
                    "level ({i}, {j}) is {}x{}, a {w}x{h} texture's is {}x{}",
                    bad.width(),
                    bad.height(),
                    want.0,
                    want.1
                )));
            }
        }
        if let Some((xc, yc)) = rip
            && (xc * yc != levels.len() || xc == 0 || yc == 0)
        {
            return Err(Error::invalid(format!("{xc} x {yc} rip levels, {} stored", levels.len())));
        }
        if levels.len() > full_chain_len(w, h) as usize && rip.is_none() {
            return Err(Error::invalid(format!(
                "{} mip levels, a {w}x{h} chain has at most {}",
                levels.len(),
                full_chain_len(w, h)
            )));
        }
        let planes: Vec<Plane> = levels.iter().flatten().map(Plane::of).collect();
        let per_face = planes.len() / faces;
        Ok(SampledTexture { kind, faces, rip, planes, per_face, width: w, height: h })
    }

    /// `image` with the mip chain `opts` builds (a chain made on the fly, when asked for).
    ///
    /// # Errors
    /// As [`mip::build_mip_chain`].
    pub fn with_mips(image: &Image, opts: &MipOptions) -> Result<Self> {
        Self::new(&Texture::mip(mip::build_mip_chain(image, opts)?))
    }

    /// `image` with the rip levels `opts` builds.
    ///
    /// # Errors
    /// As [`mip::build_rip_levels`].
    pub fn with_rips(image: &Image, opts: &MipOptions) -> Result<Self> {
        let rips = mip::build_rip_levels(image, opts)?.map(|i| vec![i]);
        Self::new(&Texture { faces: 1, layers: 1, is_array: false, levels: rips })
    }

    /// The same 2-D texture read as a whole-sphere panorama.
    ///
    /// # Errors
    /// [`Error::Unsupported`] for the sphere map (its rim has no neighbours to
    /// filter across) and for a cube map.
    pub fn into_panorama(self, projection: Projection) -> Result<Self> {
        if self.kind != Kind::Plane {
            return Err(Error::unsupported("only a 2-D texture can be read as a panorama"));
        }
        if projection == Projection::Sphere {
            return Err(Error::unsupported(
                "sphere maps are not looked up directly: convert them to a cube or lat-long map",
            ));
        }
        Ok(SampledTexture { kind: Kind::Panorama(projection), ..self })
    }

    #[must_use]
    pub fn kind(&self) -> Kind {
        self.kind
    }
    /// Width of level 0.
    #[must_use]
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Height of level 0.
    #[must_use]
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Mip levels: the chain's length, or for rip levels the longer axis' count.
    #[must_use]
    pub fn mip_levels(&self) -> usize {
        match self.rip {
            Some((xc, yc)) => xc.max(yc),
            None => self.per_face,
        }
    }
    /// Rip levels per axis, when the texture has them.
    #[must_use]
    pub fn rip_levels(&self) -> Option<(usize, usize)> {
        self.rip
    }

    /// The plane of `level` (clamped into the stored set) of `face`.
    #[inline]
    pub(crate) fn plane(&self, level: Level, face: usize) -> &Plane {
        let k = match self.rip {
            Some((xc, yc)) => level.y.min(yc - 1) * xc + level.x.min(xc - 1),
            None => level.x.max(level.y).min(self.per_face - 1),
        };
        &self.planes[k * self.faces + face]
    }
}
