//! Texture lookups as GPUs define them, and the filters they only
//! approximate: nearest, bilinear and trilinear (the Vulkan texture
//! chapter's equations), rip levels chosen per axis, anisotropic probes
//! (`VK_EXT_texture_filter_anisotropic`) and Heckbert's EWA, on 2-D
//! textures, cube maps (seamless across faces) and lat-long / Blinn-Newell
//! panoramas. The definitions are docs/sampling.md's.
//!
//! ```
//! use texforge::sample::{SampledTexture, Sampler};
//! use texforge::{Image, mip::MipOptions};
//!
//! # fn main() -> texforge::Result<()> {
//! let image = Image::from_fn(64, 64, 3, |x, y, _| ((x / 8 + y / 8) % 2) as f32);
//! let texture = SampledTexture::with_mips(&image, &MipOptions::for_image(&image))?;
//! let mut lookup = texture.lookup(&Sampler::aniso(16.0))?;
//! // a pixel that spans 1/64 of u across and 1/4 of v down: 16:1 anisotropy
//! let rgba = lookup.sample([0.5, 0.5], [1.0 / 64.0, 0.0], [0.0, 0.25]);
//! assert!((rgba[0] - 0.5).abs() < 0.1); // the checker averages to grey along v
//! # Ok(())
//! # }
//! ```
//!
//! Files (private; what a user needs is re-exported here):
//! - `state`: [`Sampler`] and its enums, checked by [`Sampler::check`]
//! - `texture`: [`SampledTexture`]: levels as premultiplied RGBA f32, [`Kind`]
//! - `footprint`: level of detail, level selection, bilinear weights, the four footprint filters
//! - `lookup`: [`Lookup`], coordinate reduction, non-finite input, the 2-D addressing
//! - `direction`: [`Lookup::sample_dir`]: refusals, then `cube` (faces, derivatives, seamless
//!   texels across edges) or `panorama` (lat-long / Blinn-Newell, wrap and poles)

mod cube;
mod direction;
mod footprint;
mod kernels;
mod lookup;
mod panorama;
mod state;
mod texture;

pub use crate::filter::{Address, Border};
pub use lookup::{DirQuery, Lookup, Query, Stats};
pub use state::{Filter, Footprint, MAX_ANISOTROPY, MipMode, Rho, Sampler};
pub use texture::{Kind, SampledTexture};
