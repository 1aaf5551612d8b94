//! Height maps to tangent-space normal maps, and back.
//!
//! Conventions (docs/conventions.md, "Normal maps"): tangent space with +X to the right
//! (increasing column) and +Y up (decreasing row: image row 0 is at the top),
//! OpenGL style; `y_down` gives the DirectX convention (green flipped). The
//! normal of a height field h is normalize(-dh/dx, -dh/dy, 1), so with +Y up
//! and rows growing downwards, -dh/dy = +dh/drow.
//!
//! - `gradient`: the operators (central, Sobel, Scharr, Prewitt, 5x5 Sobel,
//!   multiscale), each normalized so a linear ramp gives its exact slope, as a
//!   scalar f64 reference and a fast row-based f32 path
//! - `integrate`: normal map -> height field by least squares (Poisson),
//!   FFT for wrap and mirror, multigrid-preconditioned conjugate gradients for clamp
//! - here: the parameters, the height channel, the stored encodings, mip chains

mod gradient;
mod integrate;

/// The scalar f64 reference of [`normals`] (every tap through the address
/// mode): a real API item, the exact slow path to check fast output against.
pub use gradient::normals_reference;
pub use gradient::{normals, normals_into, normals_rows};
pub use integrate::{CgReport, Solver, to_height};

use crate::filter::Address;
use crate::image::{AlphaMode, ColorSpace, Image, LUMA_709, Semantic};
use crate::simd::CpuExtensions;
use crate::{Error, Result};

/// The gradient estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Operator {
    /// (h[x+1] - h[x-1]) / 2: smallest footprint, no smoothing.
    Central,
    /// 3x3 Sobel, [1 2 1] smoothing across: divided by 8.
    Sobel,
    /// 3x3 Scharr, [3 10 3] smoothing across: divided by 32 (best rotation invariance of the 3x3s).
    Scharr,
    /// 3x3 Prewitt, [1 1 1] smoothing across: divided by 6.
    Prewitt,
    /// 5x5 Sobel: derivative [-1 -2 0 2 1] (/8), smoothing [1 4 6 4 1] (/16).
    Sobel5,
    /// Sobel at spacings 1, 2 and 4 texels, weighted 1/2, 1/4, 1/4: keeps fine
    /// detail and adds the broad shape.
    Multiscale,
}

impl Operator {
    pub const ALL: [Operator; 6] = [
        Operator::Central,
        Operator::Sobel,
        Operator::Scharr,
        Operator::Prewitt,
        Operator::Sobel5,
        Operator::Multiscale,
    ];

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Operator::Central => "central",
            Operator::Sobel => "sobel",
            Operator::Scharr => "scharr",
            Operator::Prewitt => "prewitt",
            Operator::Sobel5 => "sobel5",
            Operator::Multiscale => "multiscale",
        }
    }

    /// How far the stencil reaches from the centre texel.
    #[must_use]
    pub fn radius(self) -> usize {
        match self {
            Operator::Central | Operator::Sobel | Operator::Scharr | Operator::Prewitt => 1,
            Operator::Sobel5 => 2,
            Operator::Multiscale => 4,
        }
    }
}

/// Everything that turns a height field (one channel, in height units) into normals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalParams {
    pub operator: Operator,
    pub address: Address,
    /// Multiplier from (height value per texel) to the tangent-space slope
    /// (world height per world distance): strength * height_range / texel_size.
    pub scale: f64,
    /// DirectX convention: tangent +Y points down the image (green flipped).
    pub y_down: bool,
    /// The CPU extension the kernels use (the detected best by default); the output is the same for every one.
    pub cpu: CpuExtensions,
}

/// The largest slope multiplier: beyond it f32 slopes of ordinary height steps overflow.
pub const MAX_SCALE: f64 = 1e30;

impl NormalParams {
    /// Unit-free defaults: central differences, wrap, slope = height difference per texel.
    #[must_use]
    pub fn new(operator: Operator) -> Self {
        NormalParams { operator, address: Address::Wrap, scale: 1.0, y_down: false, cpu: CpuExtensions::detect() }
    }

    /// Check the parameters: a finite scale of at most [`MAX_SCALE`], and an
    /// address mode a height field has (no border: a height field has no value outside).
    ///
    /// # Errors
    /// [`Error::Parameter`] naming `scale` or `address`.
    pub fn check(&self) -> Result<()> {
        if !self.scale.is_finite() || self.scale.abs() > MAX_SCALE {
            return Err(Error::parameter("scale", "at most 1e30 (strength x height range / texel size)", self.scale));
        }
        if self.address.border().is_some() {
            return Err(Error::parameter("address", "wrap, clamp or mirror", "border"));
        }
        Ok(())
    }
}

/// The physical units of a height map, and the level-0 roughness of Toksvig
/// chains: what a caller sets before any height is read, checked by
/// [`Units::check`]; [`Units::scale`] gives [`NormalParams::scale`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Units {
    /// Multiplies the slope (1: true physical slopes).
    pub strength: f64,
    /// World height of a height value of 1.
    pub height_range: f64,
    /// World width of one texel (overrides `size`).
    pub texel_size: Option<f64>,
    /// World width of the whole map: the texel size is size / width. Neither: 1.
    pub size: Option<f64>,
    /// Level-0 roughness for Toksvig mip chains.
    pub roughness: Option<f32>,
}

impl Default for Units {
    fn default() -> Self {
        Units { strength: 1.0, height_range: 1.0, texel_size: None, size: None, roughness: None }
    }
}

impl Units {
    /// Check every field alone: positive finite lengths, a finite strength, a roughness in [0, 1].
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the field.
    pub fn check(&self) -> Result<()> {
        let positive = |name: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 { Ok(()) } else { Err(Error::parameter(name, "a positive number", v)) }
        };
        positive("height_range", self.height_range)?;
        if !self.strength.is_finite() {
            return Err(Error::parameter("strength", "a finite number", self.strength));
        }
        if let Some(t) = self.texel_size {
            positive("texel_size", t)?;
        }
        if let Some(s) = self.size {
            positive("size", s)?;
        }
        if let Some(r) = self.roughness
            && !(0.0..=1.0).contains(&r)
        {
            return Err(Error::parameter("roughness", "in [0, 1]", r));
        }
        Ok(())
    }

    /// The slope multiplier for a map `width` texels wide ([`gradient_scale`]
    /// of the texel size these units give).
    #[must_use]
    pub fn scale(&self, width: u32) -> f64 {
        let texel_size = match (self.texel_size, self.size) {
            (Some(t), _) => t,
            (None, Some(s)) => s / width as f64,
            (None, None) => 1.0,
        };
        gradient_scale(self.strength, self.height_range, texel_size)
    }
}

/// The slope multiplier of physical units: a height value v is v * `height_range`
/// world units high, a texel is `texel_size` world units wide, and `strength`
/// multiplies the result (1 for true physical slopes).
#[must_use]
pub fn gradient_scale(strength: f64, height_range: f64, texel_size: f64) -> f64 {
    strength * height_range / texel_size
}

/// The channel that holds the height.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeightChannel {
    R,
    G,
    B,
    A,
    /// Rec. 709 luminance of linear RGB (the gray value of a gray image).
    Luma,
}

/// One channel of `image` as a 1-channel height image; Err names why not
/// (e.g. `a` of an image without alpha).
///
/// # Errors
/// A message when the image has no such channel (alpha of an image without alpha).
pub fn into_height_channel(image: Image, channel: HeightChannel) -> Result<Image, String> {
    if image.channels() != 1 || channel == HeightChannel::A {
        return height_channel(&image, channel);
    }
    // (every channel choice of a gray image is its one channel)
    let mut out = image;
    out.color_space = ColorSpace::Linear;
    out.semantic = Semantic::Height;
    out.alpha = AlphaMode::None;
    Ok(out)
}

/// The height field (one channel, linear) of `image`: see [`into_height_channel`].
///
/// # Errors
/// As [`into_height_channel`].
pub fn height_channel(image: &Image, channel: HeightChannel) -> Result<Image, String> {
    let c = image.channels();
    // index of the channel in the texel, or None for luma
    let pick = match (channel, c) {
        (HeightChannel::Luma, _) => None,
        (HeightChannel::A, 2) => Some(1),
        (HeightChannel::A, 4) => Some(3),
        (HeightChannel::A, _) => {
            return Err(format!("height channel a: the image has no alpha channel ({c} channel(s))"));
        }
        // gray (and gray + alpha): r, g and b are all the gray value
        (_, 1 | 2) => Some(0),
        (HeightChannel::R, _) => Some(0),
        (HeightChannel::G, _) => Some(1),
        (HeightChannel::B, _) => Some(2),
    };
    let data: Vec<f32> = match pick {
        Some(i) => image.data().chunks_exact(c).map(|px| px[i]).collect(),
        None if c >= 3 => image
            .data()
            .chunks_exact(c)
            .map(|px| px[0] * LUMA_709[0] + px[1] * LUMA_709[1] + px[2] * LUMA_709[2])
            .collect(),
        None => image.data().chunks_exact(c).map(|px| px[0]).collect(),
    };
    let mut out = Image::from_vec(image.width(), image.height(), 1, data);
    out.color_space = ColorSpace::Linear;
    out.semantic = Semantic::Height;
    Ok(out)
}

/// How a normal map is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NormalEncoding {
    /// 8-bit unorm n * 0.5 + 0.5.
    Rgb8,
    /// As rgb8, alpha 1 (opaque).
    Rgba8,
    /// 8-bit unorm x and y only; the shader rebuilds z = sqrt(1 - x^2 - y^2).
    Rg8,
    /// As rg8 with 16 bits.
    Rg16,
    /// Half floats holding n itself (signed), alpha 1.
    Rgba16f,
    /// 32-bit floats holding n itself (signed), alpha 1.
    Rgba32f,
}

impl NormalEncoding {
    pub const ALL: [NormalEncoding; 6] = [
        NormalEncoding::Rgb8,
        NormalEncoding::Rgba8,
        NormalEncoding::Rg8,
        NormalEncoding::Rg16,
        NormalEncoding::Rgba16f,
        NormalEncoding::Rgba32f,
    ];

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            NormalEncoding::Rgb8 => "rgb8",
            NormalEncoding::Rgba8 => "rgba8",
            NormalEncoding::Rg8 => "rg8",
            NormalEncoding::Rg16 => "rg16",
            NormalEncoding::Rgba16f => "rgba16f",
            NormalEncoding::Rgba32f => "rgba32f",
        }
    }

    #[must_use]
    pub fn channels(self) -> usize {
        match self {
            NormalEncoding::Rgb8 => 3,
            NormalEncoding::Rg8 | NormalEncoding::Rg16 => 2,
            _ => 4,
        }
    }

    /// Float encodings store n; unorm ones n * 0.5 + 0.5.
    #[must_use]
    pub fn is_float(self) -> bool {
        matches!(self, NormalEncoding::Rgba16f | NormalEncoding::Rgba32f)
    }

    /// Bits per channel as stored.
    #[must_use]
    pub fn bits(self) -> u8 {
        match self {
            NormalEncoding::Rgb8 | NormalEncoding::Rgba8 | NormalEncoding::Rg8 => 8,
            NormalEncoding::Rg16 | NormalEncoding::Rgba16f => 16,
            NormalEncoding::Rgba32f => 32,
        }
    }
}

/// Unit normals (3 channels, signed) as the image to write in `encoding`:
/// unorm encodings hold n * 0.5 + 0.5 (the writer rounds to nearest, so 0
/// becomes 0.5 * 255 = 127.5 -> code 128, and flat ground is (128, 128, 255)),
/// float encodings n itself. Linear colour space: no transfer curve is applied.
#[must_use]
pub fn encode(normals: &Image, encoding: NormalEncoding) -> Image {
    assert_eq!(normals.channels(), 3, "normals are 3-channel images");
    let c = encoding.channels();
    let unorm = !encoding.is_float();
    let mut data = Vec::with_capacity(normals.texel_count() * c);
    for n in normals.data().chunks_exact(3) {
        let v = |x: f32| if unorm { x * 0.5 + 0.5 } else { x };
        match c {
            2 => data.extend_from_slice(&[v(n[0]), v(n[1])]),
            3 => data.extend_from_slice(&[v(n[0]), v(n[1]), v(n[2])]),
            _ => data.extend_from_slice(&[v(n[0]), v(n[1]), v(n[2]), 1.0]),
        }
    }
    let mut out = Image::from_vec(normals.width(), normals.height(), c as u8, data);
    out.color_space = ColorSpace::Linear;
    out.alpha = if c == 4 { AlphaMode::Straight } else { AlphaMode::None };
    // the image semantic means n * 0.5 + 0.5; signed float vectors are plain data
    out.semantic = if unorm { Semantic::NormalMap } else { Semantic::Data };
    out
}

/// Unit normals (3 channels) as the 8-bit codes that [`encode`] and an 8-bit
/// unorm writer give together (n * 0.5 + 0.5 rounded to nearest, alpha 255),
/// texel by texel, without the f32 image between them (a 4096^2 RGBA one is
/// 256 MiB); rows in parallel. None for encodings that are not 8-bit unorm
/// (rgb8, rgba8, rg8).
#[must_use]
pub fn encode_unorm8(normals: &Image, encoding: NormalEncoding) -> Option<Vec<u8>> {
    use rayon::prelude::*;
    assert_eq!(normals.channels(), 3, "normals are 3-channel images");
    let c = match encoding {
        NormalEncoding::Rgb8 | NormalEncoding::Rgba8 | NormalEncoding::Rg8 => encoding.channels(),
        _ => return None,
    };
    let w = (normals.width() as usize).max(1);
    let mut out = vec![0u8; normals.texel_count() * c];
    out.par_chunks_mut(w * c).zip(normals.data().par_chunks(w * 3)).for_each(|(row, n)| {
        encode_unorm8_into(n, encoding, row);
    });
    Some(out)
}

/// [`encode_unorm8`] of a run of texels: unit normals (3 values each) into
/// `out` (2-4 codes each, as `encoding` has channels; nothing for an
/// encoding that is not 8-bit unorm).
pub fn encode_unorm8_into(normals: &[f32], encoding: NormalEncoding, out: &mut [u8]) {
    // (written as whole texels of lanes, so that they compile to vector code;
    // alpha is the code of 1.0: 255)
    let code = |x: f32| crate::image::srgb::unorm_u8(x * 0.5 + 0.5);
    match encoding {
        NormalEncoding::Rg8 => {
            for (o, n) in out.chunks_exact_mut(2).zip(normals.chunks_exact(3)) {
                o.copy_from_slice(&[n[0], n[1]].map(code));
            }
        }
        NormalEncoding::Rgb8 => {
            for (o, &n) in out.iter_mut().zip(normals) {
                *o = code(n);
            }
        }
        NormalEncoding::Rgba8 => {
            for (o, n) in out.chunks_exact_mut(4).zip(normals.chunks_exact(3)) {
                o.copy_from_slice(&[n[0], n[1], n[2], 1.0].map(code));
            }
        }
        _ => {}
    }
}

/// A stored normal map (2-4 channels) back to unit normals in the +Y-up
/// convention: `signed` is true when the values are n itself (float files),
/// false for n * 0.5 + 0.5 (unorm files); 2 channels rebuild z =
/// sqrt(1 - x^2 - y^2); `y_down` flips the stored green first. Vectors are
/// renormalized (8-bit storage is not exactly unit length); a zero vector
/// becomes (0, 0, 1).
///
/// # Errors
/// A message when `stored` has fewer than 2 or more than 4 channels.
pub fn decode(stored: &Image, signed: bool, y_down: bool) -> Result<Image, String> {
    let c = stored.channels();
    if c < 2 {
        return Err(format!("a normal map has 2 (x, y) or 3-4 (x, y, z) channels, this image has {c}"));
    }
    let mut data = Vec::with_capacity(stored.texel_count() * 3);
    for px in stored.data().chunks_exact(c) {
        let v = |x: f32| if signed { x as f64 } else { x as f64 * 2.0 - 1.0 };
        let (x, mut y) = (v(px[0]), v(px[1]));
        if y_down {
            y = -y;
        }
        let z = if c == 2 { (1.0 - x * x - y * y).max(0.0).sqrt() } else { v(px[2]) };
        let len = (x * x + y * y + z * z).sqrt();
        if len > 0.0 && len.is_finite() {
            data.extend_from_slice(&[(x / len) as f32, (y / len) as f32, (z / len) as f32]);
        } else {
            data.extend_from_slice(&[0.0, 0.0, 1.0]);
        }
    }
    let mut out = Image::from_vec(stored.width(), stored.height(), 3, data);
    out.semantic = Semantic::Data;
    Ok(out)
}

/// How the levels of a normal-map mip chain are made.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MipMode {
    /// Filter the level-0 normals and renormalize (the mip library's normal-map chain).
    Average,
    /// Filter the height field to each level and take that level's normals:
    /// the normals of the smoothed surface (texel size grows with the level).
    Height,
}

/// One level of a normal-map chain: unit normals (3 channels, signed) and,
/// with Toksvig, the roughness that accounts for the normals it averages.
#[derive(Debug, Clone)]
pub struct NormalLevel {
    pub normals: Image,
    pub roughness: Option<Vec<f32>>,
}

/// The mip chain of the normal map of `height` (full chain, level 0 first).
/// `toksvig` is the level-0 roughness: each level then carries the Toksvig
/// roughness of the level-0 normals under it (from the averaged chain, in
/// both modes: the spread is that of the finest normals).
///
/// # Errors
/// [`Error::Parameter`] from [`NormalParams::check`], or a mip-chain error.
pub fn normal_mips(
    height: &Image,
    p: &NormalParams,
    mode: MipMode,
    toksvig: Option<f32>,
) -> crate::Result<Vec<NormalLevel>> {
    use crate::mip::{MipOptions, Toksvig, build_mip_chain};
    p.check()?;
    let base = normals(height, p);
    let address = p.address;
    let averaged = if mode == MipMode::Average || toksvig.is_some() {
        // unquantized n * 0.5 + 0.5, the mip library's normal-map representation
        let stored = encode(&base, NormalEncoding::Rgb8);
        let opts = MipOptions {
            normal_map: true,
            toksvig: toksvig.map(|r| Toksvig { base_roughness: r }),
            address_u: address,
            address_v: address,
            cpu: p.cpu,
            ..MipOptions::for_image(&stored)
        };
        Some(build_mip_chain(&stored, &opts)?)
    } else {
        None
    };
    let roughness = |l: usize| -> Option<Vec<f32>> {
        toksvig?;
        let level = &averaged.as_ref().expect("averaged chain")[l];
        Some(level.data().chunks_exact(level.channels()).map(|px| px[3]).collect())
    };
    match mode {
        MipMode::Average => {
            let chain = averaged.as_ref().expect("averaged chain");
            Ok(chain
                .iter()
                .enumerate()
                .map(|(l, level)| {
                    let c = level.channels();
                    let data = level.data().chunks_exact(c).flat_map(|px| [px[0], px[1], px[2]]).collect();
                    let three = Image::from_vec(level.width(), level.height(), 3, data);
                    let normals = decode(&three, false, false).expect("3 channels");
                    NormalLevel { normals, roughness: roughness(l) }
                })
                .collect())
        }
        MipMode::Height => {
            let opts =
                MipOptions { address_u: address, address_v: address, cpu: p.cpu, ..MipOptions::for_image(height) };
            let chain = build_mip_chain(height, &opts)?;
            Ok(chain
                .iter()
                .enumerate()
                .map(|(l, level)| {
                    // the same world width over fewer texels: slopes per texel grow
                    let scale = p.scale * level.width() as f64 / height.width() as f64;
                    let normals = normals(level, &NormalParams { scale, ..*p });
                    NormalLevel { normals, roughness: roughness(l) }
                })
                .collect())
        }
    }
}

/// [`encode`] with the 4th channel (of 4-channel encodings) taken from `alpha`.
#[must_use]
pub fn encode_with_alpha(normals: &Image, encoding: NormalEncoding, alpha: Option<&[f32]>) -> Image {
    let mut out = encode(normals, encoding);
    if let (Some(a), 4) = (alpha, out.channels()) {
        for (px, &v) in out.data_mut().chunks_exact_mut(4).zip(a) {
            px[3] = v;
        }
    }
    out
}

/// The angle between two vectors, in degrees, accurate for tiny angles too.
#[must_use]
pub fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let s = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
    let c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    s.atan2(c).to_degrees()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checks_name_the_parameter() {
        let name = |e: Error| match e.cause() {
            Error::Parameter(p) => p.name,
            other => panic!("{other}"),
        };
        let p = NormalParams::new(Operator::Sobel);
        assert!(p.check().is_ok());
        assert_eq!(name(NormalParams { scale: 1e31, ..p }.check().unwrap_err()), "scale");
        assert_eq!(name(NormalParams { scale: f64::NAN, ..p }.check().unwrap_err()), "scale");
        assert_eq!(name(NormalParams { address: Address::BORDER, ..p }.check().unwrap_err()), "address");
        let u = Units::default();
        assert!(u.check().is_ok());
        assert_eq!(name(Units { height_range: 0.0, ..u }.check().unwrap_err()), "height_range");
        assert_eq!(name(Units { strength: f64::INFINITY, ..u }.check().unwrap_err()), "strength");
        assert_eq!(name(Units { texel_size: Some(-1.0), ..u }.check().unwrap_err()), "texel_size");
        assert_eq!(name(Units { size: Some(f64::NAN), ..u }.check().unwrap_err()), "size");
        assert_eq!(name(Units { roughness: Some(1.5), ..u }.check().unwrap_err()), "roughness");
        assert_eq!(Units { size: Some(8.0), height_range: 3.0, ..u }.scale(4), 1.5);
    }

    #[test]
    fn address_modes_follow_the_notes() {
        let wrap: Vec<_> = (-3..7).map(|i| Address::Wrap.index(i, 4)).collect();
        assert_eq!(wrap, [1, 2, 3, 0, 1, 2, 3, 0, 1, 2]);
        let clamp: Vec<_> = (-3..7).map(|i| Address::Clamp.index(i, 4)).collect();
        assert_eq!(clamp, [0, 0, 0, 0, 1, 2, 3, 3, 3, 3]);
        let mirror: Vec<_> = (-3..9).map(|i| Address::Mirror.index(i, 4)).collect();
        assert_eq!(mirror, [2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0, 0]);
        assert!((-5..5).all(|i| Address::Mirror.index(i, 1) == 0 && Address::Wrap.index(i, 1) == 0));
    }

    #[test]
    fn flat_ground_encodes_to_half_and_one() {
        let flat = Image::from_vec(1, 1, 3, vec![0.0, 0.0, 1.0]);
        assert_eq!(encode(&flat, NormalEncoding::Rgb8).data(), &[0.5, 0.5, 1.0]);
        assert_eq!(crate::image::srgb::unorm_u8(0.5), 128);
        assert_eq!(encode(&flat, NormalEncoding::Rgba32f).data(), &[0.0, 0.0, 1.0, 1.0]);
        let back = decode(&encode(&flat, NormalEncoding::Rg8), false, false).unwrap();
        assert_eq!(back.data(), &[0.0, 0.0, 1.0]);
    }
}
