//! texforge: texture-asset preprocessing, as a library.
//!
//! Every algorithm works on [`Image`]: 1-4 channels of linear-light `f32`
//! that know what they hold ([`image::Semantic`]) and whether the last
//! channel is alpha. Files are decoded once at the edge ([`io`]) and encoded
//! once on the way out; nothing here prints, parses arguments or draws
//! progress bars (long work takes a progress callback).
//!
//! ```no_run
//! use texforge::prelude::*;
//!
//! # fn main() -> texforge::Result<()> {
//! let loaded = io::read("albedo.png", &ReadOptions::default())?;
//! let image = loaded.texture.base();
//! let chain = mip::build_mip_chain(image, &MipOptions::for_image(image))?;
//! let encoding = Encoding::default_for(FileFormat::Ktx2, image, &loaded.source).expect("KTX2 holds any image");
//! io::write("albedo.ktx2", &Texture::mip(chain), encoding)?;
//! # Ok(())
//! # }
//! ```
//!
//! Modules (each a namespace with a curated API; their insides are private):
//! - [`image`]: the pivot [`Image`], [`Texture`] (levels x faces x layers), colour spaces, sRGB transfer functions
//! - [`io`]: PNG, JPEG, TGA, HDR, OpenEXR and KTX2 readers and writers, limits, readers over `BufRead + Seek`, atomic writes
//! - [`filter`]: resampling kernels, address modes, polyphase weights
//! - [`mip`]: gamma-correct mip chains and rip levels, coverage, normal-map chains, the 8-bit sRGB fast path
//! - [`normal`]: height maps to tangent-space normal maps and back
//! - [`env`](mod@env): environment maps: cube faces, nets, lat-long, Blinn-Newell and sphere maps, conversions, cube mips, SH
//! - [`mesh`]: static meshes from OBJ and glTF, light-map UVs, materials
//! - [`scene`]: the scene both the light-map baker and the preview renderer read: meshes, materials, lights, sky, camera (TOML or code)
//! - [`lightmap`]: light-map baking: BVH ray tracing, integrators, dilation, seams
//! - [`preview`]: preview renders of textures (a floor receding to the horizon, debug views) on `raster` and `sample`
//! - [`raster`]: a software rasterizer for previews: clipping, fill rule, perspective-correct attributes and their derivatives
//! - [`error`]: [`Error`], sorted by cause, with the file it is about only where a file was opened
//! - [`CpuExtensions`]: the CPU-extension choice that vectorized kernels are reached through, detected once
//!
//! The design these follow (conventions, formulas, architecture) is in the
//! repository's `docs/` folder.

pub mod compress;
pub mod env;
pub mod error;
pub mod filter;
pub mod image;
pub mod io;
pub mod lightmap;
pub mod mesh;
pub mod mip;
pub mod normal;
pub mod preview;
pub mod raster;
pub mod sample;
pub mod scene;
mod simd;

pub use error::{Error, Result};
pub use image::{Image, Texture};
pub use simd::CpuExtensions;

/// What most programs that use texforge need, in one `use texforge::prelude::*;`.
pub mod prelude {
    pub use crate::error::{Error, Result, ResultExt};
    pub use crate::image::{AlphaMode, ColorSpace, Image, Levels, Semantic, Texture};
    pub use crate::io::{self, Encoding, FileFormat, Loaded, ReadOptions};
    pub use crate::mip::{self, MipOptions};
}

// The README's library example compiles (it is not run: it reads the repository's fixtures).
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeExample;
