//! The sampler state: what a `VkSamplerCreateInfo` holds, plus the
//! footprint filter that chooses between trilinear, rip, anisotropic and
//! EWA lookups (docs/sampling.md).

use crate::error::{Error, Result};
use crate::filter::Address;
use crate::simd::CpuExtensions;

/// Reconstruction within one level (`VkFilter`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Filter {
    /// The texel that contains the point: `floor` of the texel coordinate.
    Nearest,
    /// The 2 x 2 texels around the point, weighted by Vulkan's bilinear equations.
    Linear,
}

/// How levels are chosen from the level of detail (`VkSamplerMipmapMode`, plus none).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MipMode {
    /// Level 0 (after `min_lod`) only: `minLod = maxLod = 0` in Vulkan terms.
    None,
    /// The nearest level: `ceil(d + 1/2) - 1`.
    Nearest,
    /// The two nearest levels, blended by the fraction of `d`.
    Linear,
}

/// How the footprint of a pixel is covered (docs/sampling.md, "Footprints").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Footprint {
    /// One probe at the level of the footprint's longer side (trilinear with `MipMode::Linear`).
    Isotropic,
    /// Rip levels chosen per axis (lambda_u, lambda_v), the four nearest blended. Needs rip levels.
    Rip,
    /// `VK_EXT_texture_filter_anisotropic`: N = min(ceil(Pmax / Pmin), max_anisotropy) probes
    /// along the longer side at the level of Pmax / N.
    Aniso,
    /// Heckbert's elliptical weighted average with a Gaussian, over the level
    /// whose texels the ellipse's minor axis spans about once: the quality reference.
    Ewa,
}

/// How rho (texels per pixel) comes from the derivatives (Vulkan's rho_x, rho_y).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rho {
    /// The exact lengths `sqrt(du^2 + dv^2)` of each derivative in texels.
    Exact,
    /// The polygon rasterizer's bound `max(|du|, |dv|)`, the lower end of what Vulkan allows.
    MaxAxis,
}

/// The largest `max_anisotropy` a sampler takes (GPUs ship 16).
pub const MAX_ANISOTROPY: f32 = 1024.0;

/// Everything that decides a lookup but the texture and the coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampler {
    /// Filter when lambda <= 0 (a texel covers at least a pixel).
    pub mag: Filter,
    /// Filter when lambda > 0.
    pub min: Filter,
    pub mip: MipMode,
    /// Address mode across (u, x) and down (v, y); border modes carry their colour.
    pub address_u: Address,
    pub address_v: Address,
    /// Added to lambda before clamping (`mipLodBias`).
    pub lod_bias: f32,
    /// Lambda is clamped to [min_lod, max_lod] (`minLod`, `maxLod`).
    pub min_lod: f32,
    pub max_lod: f32,
    /// The most probes (aniso) or the largest eccentricity (EWA); at least 1.
    pub max_anisotropy: f32,
    pub footprint: Footprint,
    pub rho: Rho,
    /// Which CPU extension the lookups may use (the same bits either way).
    pub cpu: CpuExtensions,
}

impl Default for Sampler {
    /// Trilinear, wrap, exact rho: what a renderer asks for without a reason to ask otherwise.
    fn default() -> Self {
        Sampler {
            mag: Filter::Linear,
            min: Filter::Linear,
            mip: MipMode::Linear,
            address_u: Address::Wrap,
            address_v: Address::Wrap,
            lod_bias: 0.0,
            min_lod: 0.0,
            max_lod: 1000.0,
            max_anisotropy: 1.0,
            footprint: Footprint::Isotropic,
            rho: Rho::Exact,
            cpu: CpuExtensions::detect(),
        }
    }
}

impl Sampler {
    /// Point sampling of level 0.
    #[must_use]
    pub fn nearest() -> Self {
        Sampler { mag: Filter::Nearest, min: Filter::Nearest, mip: MipMode::None, ..Self::default() }
    }
    /// Bilinear within level 0, no mip levels.
    #[must_use]
    pub fn bilinear() -> Self {
        Sampler { mip: MipMode::None, ..Self::default() }
    }
    /// Bilinear within each of the two nearest mip levels, blended.
    #[must_use]
    pub fn trilinear() -> Self {
        Self::default()
    }
    /// Trilinear probes over rip levels chosen per axis.
    #[must_use]
    pub fn rip() -> Self {
        Sampler { footprint: Footprint::Rip, ..Self::default() }
    }
    /// Anisotropic filtering of up to `max` trilinear probes.
    #[must_use]
    pub fn aniso(max: f32) -> Self {
        Sampler { footprint: Footprint::Aniso, max_anisotropy: max, ..Self::default() }
    }
    /// Elliptical weighted average, eccentricity up to `max`.
    #[must_use]
    pub fn ewa(max: f32) -> Self {
        Sampler { footprint: Footprint::Ewa, max_anisotropy: max, ..Self::default() }
    }
    /// The same state with one address mode on both axes.
    #[must_use]
    pub fn with_address(self, address: Address) -> Self {
        Sampler { address_u: address, address_v: address, ..self }
    }

    /// The state's own rules, before any texture is seen.
    ///
    /// # Errors
    /// [`Error::Parameter`] naming the field out of range: a non-finite bias or
    /// LOD bound, `min_lod > max_lod`, `max_anisotropy` outside `[1, 1024]` or NaN, or a
    /// border colour that is not finite.
    pub fn check(&self) -> Result<()> {
        if !self.lod_bias.is_finite() {
            return Err(Error::parameter("lod_bias", "a finite number", self.lod_bias));
        }
        if self.min_lod.is_nan() || self.min_lod == f32::INFINITY {
            return Err(Error::parameter("min_lod", "a number below infinity", self.min_lod));
        }
        if self.max_lod.is_nan() || self.max_lod < self.min_lod {
            return Err(Error::parameter("max_lod", format!("at least min_lod ({})", self.min_lod), self.max_lod));
        }
        // the cap bounds a lookup's work: N probes (aniso), or an ellipse that many times longer than wide (EWA)
        if !(1.0..=MAX_ANISOTROPY).contains(&self.max_anisotropy) {
            return Err(Error::parameter("max_anisotropy", format!("in [1, {MAX_ANISOTROPY}]"), self.max_anisotropy));
        }
        for (name, a) in [("address_u", self.address_u), ("address_v", self.address_v)] {
            if let Some(b) = a.border()
                && !b.rgba().iter().all(|v| v.is_finite())
            {
                return Err(Error::parameter(name, "a border colour of finite values", format!("{:?}", b.rgba())));
            }
        }
        Ok(())
    }
}
