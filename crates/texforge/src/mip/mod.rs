//! Mip chains and rip levels (docs/texture-mapping.md §6), gamma-correct because [`Image`]s
//! are linear light (the writer applies sRGB), from float data throughout:
//! levels are quantized only when written, so 8-bit rounding never drifts
//! down the chain.
//!
//! Every level goes through three steps: `prepare` turns the base into the
//! representation that is filtered (straight alpha premultiplied, normal
//! maps decoded to vectors), the [`filter`](crate::filter) passes resample it
//! (from the base, or from the level above), and `finish` turns each level
//! back (alpha divided out, coverage kept, normals renormalized and
//! re-encoded, Toksvig roughness added). The chain continues from the
//! unfinished levels, so neither division nor renormalization compounds.

mod coverage;
mod srgb8;

use crate::{Error, Result};
use std::borrow::Cow;

use crate::filter::{Address, KAISER_DEFAULT, Kernel, Polyphase, resample_2d};
use crate::image::{AlphaMode, Image, Levels, Semantic, full_chain_len, level_size, premultiply, unpremultiply};

pub use crate::simd::CpuExtensions;
/// The alpha-test coverage of an image (the fraction of texels with alpha > threshold): what `coverage` keeps.
pub use coverage::alpha_coverage;
pub use srgb8::{build_mip_levels_srgb8, build_mip_levels_srgb8_arriving};

/// Which level each level is filtered from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Source {
    /// Every level straight from level 0 (one wide filter per level).
    Base,
    /// Each level from the one above it (a ratio-2 filter; the usual choice).
    #[default]
    Previous,
}

/// Toksvig roughness for normal-map levels: each level's 4th channel becomes
/// the roughness that accounts for the spread of the normals it averages.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Toksvig {
    /// Roughness (GGX / Beckmann alpha) of the surface at level 0, used when
    /// the normal map has no 4th channel; with one, that channel is the base
    /// roughness (filtered linearly like any channel).
    pub base_roughness: f32,
}

/// How to build the levels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MipOptions {
    pub kernel: Kernel,
    pub from: Source,
    /// Address mode across (x, u) and down (y, v).
    pub address_u: Address,
    pub address_v: Address,
    /// At most this many levels (mips), or per axis (rips); None: down to 1.
    pub max_levels: Option<u32>,
    /// Keep only levels whose longer side (mips), or whose side (rips), is at least this.
    pub min_size: u32,
    /// Keep the alpha-test coverage at this threshold (alpha > T) equal to level 0's.
    pub coverage: Option<f32>,
    /// RGB (or RG, z reconstructed) are unit vectors stored as n * 0.5 + 0.5.
    pub normal_map: bool,
    /// With `normal_map`: write the Toksvig roughness into the 4th channel.
    pub toksvig: Option<Toksvig>,
    /// The CPU extension the kernels use (the detected best by default); the output is the same for every one.
    pub cpu: CpuExtensions,
}

impl Default for MipOptions {
    fn default() -> Self {
        MipOptions {
            kernel: KAISER_DEFAULT,
            from: Source::Previous,
            address_u: Address::Mirror,
            address_v: Address::Mirror,
            max_levels: None,
            min_size: 1,
            coverage: None,
            normal_map: false,
            toksvig: None,
            cpu: CpuExtensions::detect(),
        }
    }
}

impl MipOptions {
    /// The defaults for an image: Kaiser for colour and normal maps, box for
    /// height fields and data; normal-map handling for normal maps.
    #[must_use]
    pub fn for_image(image: &Image) -> Self {
        let kernel = match image.semantic {
            Semantic::Color | Semantic::NormalMap => KAISER_DEFAULT,
            Semantic::Height | Semantic::Data => Kernel::Box,
        };
        MipOptions { kernel, normal_map: image.semantic == Semantic::NormalMap, ..Default::default() }
    }

    /// Check the options alone: every range and combination, before any
    /// image is read.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the field out of range.
    pub fn check(&self) -> Result<()> {
        self.kernel.check()?;
        if self.max_levels == Some(0) {
            return Err(Error::parameter("max_levels", "at least 1", 0));
        }
        if let Some(t) = self.coverage
            && !(t > 0.0 && t < 1.0)
        {
            return Err(Error::parameter("coverage", "a threshold in (0, 1)", t));
        }
        let coloured = |a: Address| a.border().is_some_and(|b| !b.is_zero());
        if self.normal_map && (coloured(self.address_u) || coloured(self.address_v)) {
            // a border colour is not a normal; the border of a normal map is transparent black
            return Err(Error::parameter_excludes("border", "normal_map"));
        }
        if self.toksvig.is_some() && !self.normal_map {
            return Err(Error::parameter_needs("toksvig", "normal_map"));
        }
        if let Some(t) = self.toksvig
            && !(0.0..=1.0).contains(&t.base_roughness)
        {
            return Err(Error::parameter("roughness", "in [0, 1]", t.base_roughness));
        }
        Ok(())
    }

    /// [`MipOptions::check`], then what the options need of the image.
    ///
    /// # Errors
    /// [`Error::Parameter`] as `check`; [`Error::InvalidInput`] when the image
    /// lacks what an option needs (alpha for coverage, two channels for a normal map).
    pub fn validate(&self, image: &Image) -> Result<()> {
        self.check()?;
        let channels = image.channels();
        if self.coverage.is_some() && (!image.has_alpha() || self.normal_map) {
            let as_normals = if self.normal_map { " used as a normal map" } else { "" };
            return Err(Error::invalid(format!(
                "coverage needs an alpha channel (gray+alpha or RGBA), the image has {channels} channel(s){as_normals}"
            )));
        }
        if self.normal_map && channels < 2 {
            return Err(Error::invalid(format!(
                "a normal map needs 2 (RG), 3 (RGB) or 4 channels, the image has {channels}"
            )));
        }
        Ok(())
    }
}

/// Number of mip levels for a w x h base under `opts` (at least 1).
#[must_use]
pub fn mip_level_count(w: u32, h: u32, opts: &MipOptions) -> u32 {
    let full = full_chain_len(w, h).min(opts.max_levels.unwrap_or(u32::MAX));
    let keep = (0..full).take_while(|&l| level_size(w, l).max(level_size(h, l)) >= opts.min_size).count() as u32;
    keep.max(1)
}

/// Number of rip levels along an axis of n texels (at least 1).
pub(crate) fn rip_axis_count(n: u32, opts: &MipOptions) -> u32 {
    let full = full_chain_len(n, 1).min(opts.max_levels.unwrap_or(u32::MAX));
    ((0..full).take_while(|&l| level_size(n, l) >= opts.min_size).count() as u32).max(1)
}

/// What is filtered, and how levels are turned back into images.
#[derive(Debug, Clone, Copy)]
enum Repr {
    /// Values filtered as they are (no alpha, premultiplied alpha, or data).
    Plain,
    /// Straight alpha: colour premultiplied before, divided after.
    Premultiply,
    /// Normal map of `channels` (2-4) stored channels, filtered as xyz (+ the 4th).
    Normal { channels: usize },
}

impl Repr {
    fn of(image: &Image, opts: &MipOptions) -> Self {
        if opts.normal_map {
            Repr::Normal { channels: image.channels() }
        } else if image.has_alpha() && image.alpha == AlphaMode::Straight && image.semantic != Semantic::Data {
            Repr::Premultiply
        } else {
            Repr::Plain
        }
    }

    /// Channels of the filtered representation.
    fn channels(self, image: &Image) -> usize {
        match self {
            Repr::Normal { channels: 4 } => 4,
            Repr::Normal { .. } => 3,
            _ => image.channels(),
        }
    }
}

/// The filtered representation of the base.
fn prepare<'a>(image: &'a Image, repr: Repr) -> Cow<'a, [f32]> {
    match repr {
        Repr::Plain => Cow::Borrowed(image.data()),
        Repr::Premultiply => {
            let mut d = image.data().to_vec();
            premultiply(&mut d, image.channels());
            Cow::Owned(d)
        }
        Repr::Normal { channels } => {
            let out_c = if channels == 4 { 4 } else { 3 };
            let mut d = Vec::with_capacity(image.texel_count() * out_c);
            for px in image.data().chunks_exact(channels) {
                let x = px[0] * 2.0 - 1.0;
                let y = px[1] * 2.0 - 1.0;
                let z = if channels >= 3 { px[2] * 2.0 - 1.0 } else { (1.0 - x * x - y * y).max(0.0).sqrt() };
                d.extend_from_slice(&[x, y, z]);
                if channels == 4 {
                    d.push(px[3]);
                }
            }
            Cow::Owned(d)
        }
    }
}

/// Toksvig-adjusted roughness for an averaged normal of length `len` over a
/// surface of roughness `alpha0`: the Blinn-Phong exponent s = 2/alpha^2 - 2
/// becomes s' = s / (1 + s sigma^2) with sigma^2 = (1 - |Na|) / |Na|
/// (Toksvig 2005), mapped back through alpha = sqrt(2 / (s + 2)).
#[must_use]
pub fn toksvig_roughness(len: f32, alpha0: f32) -> f32 {
    let len = len.clamp(1e-6, 1.0) as f64;
    let a2 = (alpha0 as f64).clamp(0.0, 1.0).powi(2);
    if a2 >= 1.0 {
        return 1.0;
    }
    let sigma2 = (1.0 - len) / len;
    let inv_s = a2 / (2.0 - 2.0 * a2) + sigma2; // 1 / s'
    if inv_s <= 0.0 {
        return 0.0;
    }
    let s = 1.0 / inv_s;
    (2.0 / (s + 2.0)).sqrt() as f32
}

/// Turn one filtered level back into an image like `like` (its metadata).
fn finish(
    data: Vec<f32>,
    w: u32,
    h: u32,
    repr: Repr,
    like: &Image,
    opts: &MipOptions,
    coverage_target: Option<f64>,
) -> Image {
    let mut img = match repr {
        Repr::Plain => Image::from_vec(w, h, like.channels() as u8, data),
        Repr::Premultiply => {
            let c = like.channels();
            let mut d = data;
            // transparent texels get no colour; coverage outside [0, 1] (a sharp kernel's ringing) means nothing
            unpremultiply(&mut d, c, true);
            Image::from_vec(w, h, c as u8, d)
        }
        Repr::Normal { channels } => {
            let ic = if channels == 4 { 4 } else { 3 };
            let oc = if opts.toksvig.is_some() { 4 } else { channels };
            let mut d = Vec::with_capacity(w as usize * h as usize * oc);
            for px in data.chunks_exact(ic) {
                let (x, y, z) = (px[0] as f64, px[1] as f64, px[2] as f64);
                let len = (x * x + y * y + z * z).sqrt();
                let n = if len > 1e-12 { [x / len, y / len, z / len] } else { [0.0, 0.0, 1.0] };
                let enc = |v: f64| (v * 0.5 + 0.5) as f32;
                d.push(enc(n[0]));
                d.push(enc(n[1]));
                if oc >= 3 {
                    d.push(enc(n[2]));
                }
                if let Some(t) = opts.toksvig {
                    let base = if ic == 4 { px[3] } else { t.base_roughness };
                    d.push(toksvig_roughness(len as f32, base));
                } else if oc == 4 {
                    d.push(px[3]);
                }
            }
            Image::from_vec(w, h, oc as u8, d)
        }
    };
    img = img.with_meta_of(like);
    if let (Some(t), Some(target)) = (opts.coverage, coverage_target) {
        coverage::keep_coverage(&mut img, t, target);
    }
    img
}

/// The border colour in the filtered representation of `image` (its
/// channels; premultiplied where the image's colour is), or None for
/// transparent black, which the passes give by themselves.
fn border_texel(image: &Image, repr: Repr, opts: &MipOptions) -> Option<Vec<f32>> {
    // one colour for the whole border, as a Vulkan sampler has: u's if coloured, else v's
    let b = [opts.address_u, opts.address_v].into_iter().filter_map(Address::border).find(|b| !b.is_zero())?;
    let [r, g, bl, a] = b.rgba();
    let premultiplied = matches!(repr, Repr::Premultiply) || image.alpha == AlphaMode::Premultiplied;
    let k = if premultiplied && image.has_alpha() { a } else { 1.0 };
    Some(match (image.channels(), image.has_alpha()) {
        (1, _) => vec![r],
        (2, true) => vec![r * k, a],
        (2, false) => vec![r, g],
        (3, _) => vec![r, g, bl],
        _ => vec![r * k, g * k, bl * k, a],
    })
}

/// [`resample_2d`], then the border colour's share of each output added
/// (1 - the weight inside the image, which the separable weights give as a
/// product), so that a border reads `colour` rather than transparent black.
fn resample(
    opts: &MipOptions,
    src: &[f32],
    c: usize,
    px: &Polyphase,
    py: &Polyphase,
    border: Option<&[f32]>,
) -> Vec<f32> {
    let mut out = resample_2d(opts.cpu, src, c, px, py);
    if let Some(colour) = border {
        for (jy, row) in out.chunks_exact_mut(px.dst_len * c).enumerate() {
            for (jx, texel) in row.chunks_exact_mut(c).enumerate() {
                let outside = 1.0 - px.base[jx] * py.base[jy];
                if outside != 0.0 {
                    for (v, b) in texel.iter_mut().zip(colour) {
                        *v += outside * b;
                    }
                }
            }
        }
    }
    out
}

fn axis(kernel: &Kernel, src: u32, dst: u32, address: Address) -> Polyphase {
    Polyphase::new(kernel, src as usize, dst as usize, address)
}

/// The mip chain of `image`: level 0 (the image itself, or for normal maps
/// its renormalized copy) down to 1 x 1 (or as `opts` stops it). Level l is
/// max(1, floor(w / 2^l)) x max(1, floor(h / 2^l)).
///
/// # Errors
/// As [`MipOptions::validate`]: a parameter out of range, or an image without what an option needs.
pub fn build_mip_chain(image: &Image, opts: &MipOptions) -> Result<Vec<Image>> {
    chain(image, opts, true)
}

/// [`build_mip_chain`] of an image given away: level 0 is the image itself,
/// moved, not copied (a full-size copy less at the peak).
///
/// # Errors
/// As [`build_mip_chain`].
pub fn build_mip_chain_owned(image: Image, opts: &MipOptions) -> Result<Vec<Image>> {
    let mut out = chain(&image, opts, false)?;
    if out[0].texel_count() == 0 {
        out[0] = image;
    }
    Ok(out)
}

/// The chain; level 0 an empty stand-in where it would be a plain copy of
/// `image` and `copy` is false (the caller moves the image there).
fn chain(image: &Image, opts: &MipOptions, copy: bool) -> Result<Vec<Image>> {
    opts.validate(image)?;
    let repr = Repr::of(image, opts);
    let c = repr.channels(image);
    let (w, h) = (image.width(), image.height());
    let count = mip_level_count(w, h, opts);
    let target = opts.coverage.map(|t| alpha_coverage(image, t, 1.0));
    let base = prepare(image, repr);
    let border = border_texel(image, repr, opts);
    let mut out = Vec::with_capacity(count as usize);
    out.push(match repr {
        Repr::Normal { .. } => finish(base.to_vec(), w, h, repr, image, opts, None),
        _ if copy => image.clone(),
        _ => Image::new(0, 0, 1),
    });
    let mut prev: Option<(Vec<f32>, u32, u32)> = None;
    for l in 1..count {
        let (lw, lh) = (level_size(w, l), level_size(h, l));
        let (src, sw, sh): (&[f32], u32, u32) = match (&prev, opts.from) {
            (Some((d, pw, ph)), Source::Previous) => (d, *pw, *ph),
            _ => (&base, w, h),
        };
        let px = axis(&opts.kernel, sw, lw, opts.address_u);
        let py = axis(&opts.kernel, sh, lh, opts.address_v);
        debug_assert_eq!(src.len(), sw as usize * sh as usize * c);
        let level = resample(opts, src, c, &px, &py, border.as_deref());
        // each level is finished (moved, not copied) once the next one is made from it
        if let Some((d, pw, ph)) = prev.replace((level, lw, lh)) {
            out.push(finish(d, pw, ph, repr, image, opts, target));
        }
    }
    if let Some((d, pw, ph)) = prev {
        out.push(finish(d, pw, ph, repr, image, opts, target));
    }
    Ok(out)
}

/// The rip levels of `image`: (i, j) is max(1, w >> i) x max(1, h >> j),
/// as [`Levels::Rip`] (level (i, j) at `levels[j * x_count + i]`). Built
/// separably: the row pass makes each width once (from the base or from the
/// previous width), then the column pass makes every height of it.
///
/// # Errors
/// As [`MipOptions::validate`].
pub fn build_rip_levels(image: &Image, opts: &MipOptions) -> Result<Levels<Image>> {
    opts.validate(image)?;
    let repr = Repr::of(image, opts);
    let c = repr.channels(image);
    let (w, h) = (image.width(), image.height());
    let (xn, yn) = (rip_axis_count(w, opts), rip_axis_count(h, opts));
    let target = opts.coverage.map(|t| alpha_coverage(image, t, 1.0));
    let base = prepare(image, repr);
    let border = border_texel(image, repr, opts);
    let row_identity = axis(&opts.kernel, h, h, opts.address_v);
    let col_identity = |n: u32| axis(&opts.kernel, n, n, opts.address_u);
    // row pass: every width, full height
    let mut widths: Vec<Cow<[f32]>> = vec![Cow::Borrowed(&base[..])];
    for i in 1..xn {
        let lw = level_size(w, i);
        let (src, sw) = match opts.from {
            Source::Previous => (&widths[i as usize - 1][..], level_size(w, i - 1)),
            Source::Base => (&base[..], w),
        };
        let px = axis(&opts.kernel, sw, lw, opts.address_u);
        let row = resample(opts, src, c, &px, &row_identity, border.as_deref());
        widths.push(Cow::Owned(row));
    }
    let mut levels: Vec<Option<Image>> = vec![None; (xn * yn) as usize];
    for (i, wide) in widths.iter().enumerate() {
        let lw = level_size(w, i as u32);
        let mut prev: Option<Vec<f32>> = None;
        for j in 0..yn {
            let lh = level_size(h, j);
            let data = if j == 0 {
                wide.to_vec()
            } else {
                let (src, sh) = match (&prev, opts.from) {
                    (Some(p), Source::Previous) => (&p[..], level_size(h, j - 1)),
                    _ => (&wide[..], h),
                };
                let py = axis(&opts.kernel, sh, lh, opts.address_v);
                resample(opts, src, c, &col_identity(lw), &py, border.as_deref())
            };
            let img = if i == 0 && j == 0 && !matches!(repr, Repr::Normal { .. }) {
                image.clone()
            } else {
                finish(data.clone(), lw, lh, repr, image, opts, if i + j as usize == 0 { None } else { target })
            };
            levels[j as usize * xn as usize + i] = Some(img);
            prev = Some(data);
        }
    }
    Ok(Levels::Rip {
        x_count: xn as usize,
        y_count: yn as usize,
        levels: levels.into_iter().map(|l| l.expect("every level built")).collect(),
    })
}
