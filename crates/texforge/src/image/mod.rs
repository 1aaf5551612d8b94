//! The pivot type: an image of 1-4 interleaved f32 channels in linear light,
//! with what it means (colour space it came from / goes to, alpha mode,
//! semantic), and the texture container of levels, faces and layers.

mod arriving;
pub mod srgb;
mod texture;

pub(crate) use arriving::populate;
pub use arriving::{ArrivingRows, RowWriter};
pub use texture::{Levels, Texture, full_chain_len, level_size};

/// How the values were (or will be) encoded in a file. Pixels in an [`Image`]
/// are always linear; this only says which transfer function I/O applies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ColorSpace {
    /// IEC 61966-2-1 sRGB transfer function (colour channels only; alpha is linear).
    Srgb,
    /// No transfer function.
    Linear,
}

/// What the last channel of a 2- or 4-channel image is. `None` on a
/// 2-channel image means R,G data (KTX2 RG formats, EXR R,G), not gray + alpha.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AlphaMode {
    /// No alpha channel.
    None,
    /// Colour is not multiplied by alpha.
    Straight,
    /// Colour is already multiplied by alpha.
    Premultiplied,
}

/// What the values stand for; decides defaults such as the mip filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Semantic {
    Color,
    /// Tangent-space unit vectors in RGB, stored as n * 0.5 + 0.5.
    NormalMap,
    Height,
    /// Anything else: masks, roughness, arbitrary numbers.
    Data,
}

/// Width x height texels of `channels` interleaved f32 values, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    width: u32,
    height: u32,
    channels: u8,
    data: Vec<f32>,
    pub color_space: ColorSpace,
    pub alpha: AlphaMode,
    pub semantic: Semantic,
}

impl Image {
    /// A black (all-zero) image. Panics on 0 channels or more than 4: that is
    /// a programming error, never an input error (readers check before).
    #[must_use]
    pub fn new(width: u32, height: u32, channels: u8) -> Self {
        Self::from_vec(width, height, channels, vec![0.0; width as usize * height as usize * channels as usize])
    }

    /// Wrap interleaved data; `data.len()` must be width * height * channels.
    /// 2 and 4 channels start with straight alpha (gray + alpha, RGBA); set
    /// `alpha` to `AlphaMode::None` for RG or 4-channel data.
    #[must_use]
    pub fn from_vec(width: u32, height: u32, channels: u8, data: Vec<f32>) -> Self {
        assert!((1..=4).contains(&channels), "channels must be 1-4, got {channels}");
        assert_eq!(data.len(), width as usize * height as usize * channels as usize, "data length");
        let alpha = if channels == 2 || channels == 4 { AlphaMode::Straight } else { AlphaMode::None };
        Image { width, height, channels, data, color_space: ColorSpace::Linear, alpha, semantic: Semantic::Color }
    }

    /// An image whose texel (x, y) channel c is f(x, y, c).
    pub fn from_fn(width: u32, height: u32, channels: u8, mut f: impl FnMut(u32, u32, usize) -> f32) -> Self {
        let mut data = Vec::with_capacity(width as usize * height as usize * channels as usize);
        for y in 0..height {
            for x in 0..width {
                for c in 0..channels as usize {
                    data.push(f(x, y, c));
                }
            }
        }
        Self::from_vec(width, height, channels, data)
    }

    /// The same metadata (colour space, alpha, semantic) with other pixels.
    #[must_use]
    pub fn with_meta_of(mut self, other: &Image) -> Self {
        self.color_space = other.color_space;
        self.alpha = if self.has_alpha() { other.alpha } else { AlphaMode::None };
        self.semantic = other.semantic;
        self
    }

    #[must_use]
    pub fn width(&self) -> u32 {
        self.width
    }
    #[must_use]
    pub fn height(&self) -> u32 {
        self.height
    }
    #[must_use]
    pub fn channels(&self) -> usize {
        self.channels as usize
    }
    /// True when the last channel is alpha: 2 or 4 channels (gray + alpha,
    /// RGBA) whose alpha mode is not `None` (RG data has none).
    #[must_use]
    pub fn has_alpha(&self) -> bool {
        (self.channels == 2 || self.channels == 4) && self.alpha != AlphaMode::None
    }
    #[must_use]
    pub fn texel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }
    #[must_use]
    pub fn data(&self) -> &[f32] {
        &self.data
    }
    pub fn data_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }
    #[must_use]
    pub fn into_data(self) -> Vec<f32> {
        self.data
    }
    /// Row y, all channels interleaved.
    #[must_use]
    pub fn row(&self, y: u32) -> &[f32] {
        let n = self.width as usize * self.channels as usize;
        &self.data[y as usize * n..][..n]
    }
    pub fn row_mut(&mut self, y: u32) -> &mut [f32] {
        let n = self.width as usize * self.channels as usize;
        &mut self.data[y as usize * n..][..n]
    }
    /// The channels of texel (x, y).
    #[must_use]
    pub fn texel(&self, x: u32, y: u32) -> &[f32] {
        let c = self.channels as usize;
        &self.data[(y as usize * self.width as usize + x as usize) * c..][..c]
    }
    pub fn texel_mut(&mut self, x: u32, y: u32) -> &mut [f32] {
        let c = self.channels as usize;
        let w = self.width as usize;
        &mut self.data[(y as usize * w + x as usize) * c..][..c]
    }

    /// The number of NaN or infinite values, and the first one's (x, y, channel).
    #[must_use]
    pub fn nonfinite(&self) -> (usize, Option<(u32, u32, usize)>) {
        use rayon::prelude::*;
        const RUN: usize = 1 << 16;
        let c = self.channels as usize;
        // runs counted in parallel (a count the compiler widens), the first found in order
        let counts: Vec<usize> =
            self.data.par_chunks(RUN).map(|run| run.iter().map(|v| usize::from(!v.is_finite())).sum()).collect();
        let first = counts.iter().position(|&n| n > 0).map(|k| {
            let i = k * RUN + self.data[k * RUN..].iter().position(|v| !v.is_finite()).expect("counted");
            let t = i / c;
            ((t % self.width as usize) as u32, (t / self.width as usize) as u32, i % c)
        });
        (counts.iter().sum(), first)
    }

    /// Per channel (min, max) over finite values; None where a channel has none.
    #[must_use]
    pub fn channel_ranges(&self) -> Vec<Option<(f32, f32)>> {
        use rayon::prelude::*;
        let c = self.channels as usize;
        let run = |texels: &[f32]| {
            let (mut lo, mut hi) = ([f32::INFINITY; 4], [f32::NEG_INFINITY; 4]);
            for px in texels.chunks_exact(c) {
                for (k, &v) in px.iter().enumerate() {
                    if v.is_finite() {
                        lo[k] = lo[k].min(v);
                        hi[k] = hi[k].max(v);
                    }
                }
            }
            (lo, hi)
        };
        // runs of a fixed size, joined in order: the same result on any thread count
        let (lo, hi) = self.data.par_chunks(c << 16).map(run).collect::<Vec<_>>().into_iter().fold(
            ([f32::INFINITY; 4], [f32::NEG_INFINITY; 4]),
            |(mut lo, mut hi), (l, h)| {
                for k in 0..4 {
                    lo[k] = lo[k].min(l[k]);
                    hi[k] = hi[k].max(h[k]);
                }
                (lo, hi)
            },
        );
        (0..c).map(|k| (lo[k] <= hi[k]).then_some((lo[k], hi[k]))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_convert_as_the_whole_image_does() {
        for c in 1..=4u8 {
            for semantic in [Semantic::Color, Semantic::Data] {
                let mut img = Image::from_fn(5, 3, c, |x, y, k| (x * 10 + y * 100) as f32 + k as f32 * 0.25);
                img.semantic = semantic;
                for n in 1..=4 {
                    let whole = img.to_channels(n);
                    let mut row = vec![f32::NAN; 5 * n];
                    for y in 0..3 {
                        img.row_to_channels(y, n, &mut row);
                        assert_eq!(row, whole.row(y), "{c} -> {n} channels, {semantic:?}, row {y}");
                    }
                }
            }
        }
    }

    #[test]
    fn texel_addressing_is_row_major_interleaved() {
        let img = Image::from_fn(3, 2, 2, |x, y, c| (y * 100 + x * 10) as f32 + c as f32);
        assert_eq!(img.texel(2, 1), &[120.0, 121.0]);
        assert_eq!(img.row(1)[0], 100.0);
        assert_eq!(img.alpha, AlphaMode::Straight);
    }

    #[test]
    fn nonfinite_reports_count_and_first_position() {
        let mut img = Image::new(4, 3, 3);
        img.texel_mut(2, 1)[1] = f32::NAN;
        img.texel_mut(3, 2)[0] = f32::INFINITY;
        assert_eq!(img.nonfinite(), (2, Some((2, 1, 1))));
        assert_eq!(img.channel_ranges()[1], Some((0.0, 0.0)));
        // an image of many runs: the count over all of them, the first in order
        let mut big = Image::new(300, 700, 3);
        for (x, y, c) in [(250, 600, 2), (7, 400, 0), (299, 699, 1), (8, 400, 0)] {
            big.texel_mut(x, y)[c] = f32::NEG_INFINITY;
        }
        assert_eq!(big.nonfinite(), (4, Some((7, 400, 0))));
        assert_eq!(Image::new(300, 700, 3).nonfinite(), (0, None));
    }
}

/// Rec. 709 / sRGB luminance weights for linear RGB.
pub const LUMA_709: [f32; 3] = [0.2126, 0.7152, 0.0722];

impl Image {
    /// The same texels with `n` channels. Gray is replicated into RGB, a new
    /// alpha channel is 1, colour reduced to one channel is its Rec. 709
    /// luminance (other semantics keep the first channel), a dropped alpha is
    /// simply dropped (straight colour stays as it is). Two channels without
    /// alpha are R,G: RGB(A) to 2 channels keeps R and G, R,G to 3 or 4 adds
    /// B = 0. Gray + alpha to 2 channels stays gray + alpha.
    #[must_use]
    pub fn to_channels(&self, n: usize) -> Image {
        let c = self.channels();
        if c == n {
            return self.clone();
        }
        assert!((1..=4).contains(&n), "channels must be 1-4, got {n}");
        let mut data = vec![0.0; self.texel_count() * n];
        self.texels_to_channels(&self.data, n, &mut data);
        let src_alpha = self.has_alpha();
        let gray_alpha = c == 2 && src_alpha;
        let mut out = Image::from_vec(self.width, self.height, n as u8, data);
        out.color_space = self.color_space;
        out.semantic = self.semantic;
        out.alpha = match n {
            2 if gray_alpha => self.alpha,
            4 if src_alpha => self.alpha,
            4 => AlphaMode::Straight, // the new alpha channel is 1
            _ => AlphaMode::None,
        };
        out
    }

    /// Row `y` as [`to_channels`](Self::to_channels) makes it, into `out`
    /// (width x `n` values): for writers that convert a row at a time instead
    /// of holding a converted copy of the image.
    pub(crate) fn row_to_channels(&self, y: u32, n: usize, out: &mut [f32]) {
        assert!((1..=4).contains(&n), "channels must be 1-4, got {n}");
        self.texels_to_channels(self.row(y), n, out);
    }

    /// Texels of this image (`src`) as `n` channels into `out`, by
    /// [`to_channels`](Self::to_channels)' rules.
    fn texels_to_channels(&self, src: &[f32], n: usize, out: &mut [f32]) {
        let c = self.channels();
        if c == 3 && n == 4 {
            // RGB into RGBA, the common case of the writers (alpha 1): the rules below, without their branches
            for (px, o) in src.chunks_exact(3).zip(out.chunks_exact_mut(4)) {
                o.copy_from_slice(&[px[0], px[1], px[2], 1.0]);
            }
            return;
        }
        let colour = self.semantic == Semantic::Color;
        let src_alpha = self.has_alpha();
        let gray_alpha = c == 2 && src_alpha;
        for (px, o) in src.chunks_exact(c).zip(out.chunks_exact_mut(n)) {
            // (rgb, alpha) of the source texel
            let (rgb, a) = match c {
                1 => ([px[0]; 3], None),
                2 if gray_alpha => ([px[0]; 3], Some(px[1])),
                2 => ([px[0], px[1], 0.0], None),
                3 => ([px[0], px[1], px[2]], None),
                _ => ([px[0], px[1], px[2]], src_alpha.then_some(px[3])),
            };
            let gray = if c >= 3 && colour {
                rgb[0] * LUMA_709[0] + rgb[1] * LUMA_709[1] + rgb[2] * LUMA_709[2]
            } else {
                rgb[0]
            };
            match n {
                1 => o[0] = gray,
                2 if gray_alpha => o.copy_from_slice(&[gray, a.unwrap_or(1.0)]),
                2 => o.copy_from_slice(&rgb[..2]),
                3 => o.copy_from_slice(&rgb),
                _ => o.copy_from_slice(&[rgb[0], rgb[1], rgb[2], a.unwrap_or(1.0)]),
            }
        }
    }
}

impl Image {
    /// Colour times alpha (the last channel); the result is marked premultiplied.
    /// Images without alpha (RG data included) come back unchanged.
    #[must_use]
    pub fn to_premultiplied(&self) -> Image {
        let c = self.channels();
        let mut out = self.clone();
        if !self.has_alpha() {
            return out;
        }
        premultiply(&mut out.data, c);
        out.alpha = AlphaMode::Premultiplied;
        out
    }

    /// Colour divided by alpha again (0 where alpha is 0, so transparent
    /// texels carry no colour); the result is marked straight.
    #[must_use]
    pub fn to_straight(&self) -> Image {
        let c = self.channels();
        let mut out = self.clone();
        if !self.has_alpha() {
            return out;
        }
        unpremultiply(&mut out.data, c, false);
        out.alpha = AlphaMode::Straight;
        out
    }
}

/// Colour times alpha (the last of `c` channels), texel by texel: the one
/// premultiplication ([`Image::to_premultiplied`] and the mip chains use it).
pub(crate) fn premultiply(data: &mut [f32], c: usize) {
    for px in data.chunks_exact_mut(c) {
        let a = px[c - 1];
        for v in &mut px[..c - 1] {
            *v *= a;
        }
    }
}

/// Colour divided by alpha (0 where alpha is not positive: a transparent
/// texel has no colour, and noise is never divided by ~0); with
/// `clamp_alpha`, alpha clamped to [0, 1] too (a filter's ringing means no
/// coverage outside it). The one division ([`Image::to_straight`] and the mip chains).
pub(crate) fn unpremultiply(data: &mut [f32], c: usize, clamp_alpha: bool) {
    for px in data.chunks_exact_mut(c) {
        let a = px[c - 1];
        for v in &mut px[..c - 1] {
            *v = if a > 0.0 { *v / a } else { 0.0 };
        }
        if clamp_alpha {
            px[c - 1] = a.clamp(0.0, 1.0);
        }
    }
}

#[cfg(test)]
mod channel_tests {
    use super::*;

    #[test]
    fn channel_conversion_replicates_gray_and_adds_opaque_alpha() {
        let gray = Image::from_vec(1, 1, 1, vec![0.25]);
        assert_eq!(gray.to_channels(4).data(), &[0.25, 0.25, 0.25, 1.0]);
        let rgb = Image::from_vec(1, 1, 3, vec![1.0, 0.0, 0.0]);
        assert_eq!(rgb.to_channels(1).data(), &[0.2126]);
        assert_eq!(rgb.to_channels(4).data(), &[1.0, 0.0, 0.0, 1.0]);
        let mut normal = Image::from_vec(1, 1, 3, vec![0.5, 0.25, 1.0]);
        normal.semantic = Semantic::NormalMap;
        assert_eq!(normal.to_channels(2).data(), &[0.5, 0.25]);
        assert_eq!(normal.to_channels(2).alpha, AlphaMode::None);
    }

    #[test]
    fn two_channels_without_alpha_are_red_and_green() {
        // RGB colour to 2 channels keeps R and G (no luminance, no alpha)
        let rgb = Image::from_vec(1, 1, 3, vec![0.5, 0.25, 1.0]);
        let rg = rgb.to_channels(2);
        assert_eq!((rg.data(), rg.alpha, rg.has_alpha()), (&[0.5f32, 0.25][..], AlphaMode::None, false));
        let rgba = Image::from_vec(1, 1, 4, vec![0.5, 0.25, 1.0, 0.75]);
        assert_eq!(rgba.to_channels(2).data(), &[0.5, 0.25]);
        // R,G back to 3 and 4 channels: B = 0, a new opaque alpha
        assert_eq!(rg.to_channels(3).data(), &[0.5, 0.25, 0.0]);
        assert_eq!(rg.to_channels(4).data(), &[0.5, 0.25, 0.0, 1.0]);
        assert_eq!(rg.to_channels(1).data(), &[0.5]);
        // premultiplication leaves R,G data alone
        assert_eq!(rg.to_premultiplied(), rg);
        assert_eq!(rg.to_straight(), rg);
        // gray + alpha stays gray + alpha
        let la = Image::from_vec(1, 1, 2, vec![0.5, 0.25]);
        assert_eq!(la.to_channels(4).data(), &[0.5, 0.5, 0.5, 0.25]);
        assert_eq!(la.to_channels(4).alpha, AlphaMode::Straight);
        assert_eq!(la.to_premultiplied().data(), &[0.125, 0.25]);
    }

    #[test]
    fn premultiply_and_back() {
        let img = Image::from_vec(2, 1, 4, vec![0.5, 0.25, 1.0, 0.5, 0.7, 0.1, 0.2, 0.0]);
        let pm = img.to_premultiplied();
        assert_eq!(pm.data(), &[0.25, 0.125, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(pm.alpha, AlphaMode::Premultiplied);
        let back = pm.to_straight();
        assert_eq!(back.data(), &[0.5, 0.25, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(back.alpha, AlphaMode::Straight);
    }
}
