//! texforge: texture-asset preprocessing.
//!
//! Every algorithm works on [`image::Image`], 1-4 channels of f32 linear
//! light; files are decoded once at the edge ([`io`]) and encoded again there.
//!
//! Modules:
//! - [`error`]: the crate-wide [`Error`], sorted by cause, always naming the file
//! - [`image`]: the pivot image type, colour spaces, sRGB transfer functions, textures of levels / faces / layers
//! - [`io`]: PNG, JPEG, TGA, HDR, OpenEXR and KTX2 readers and writers, limits, atomic writes
//! - [`filter`], [`mip`]: resampling kernels, polyphase weights and address modes; gamma-correct mip and rip chains
//! - [`env`]: environment maps: cube faces, nets, lat-long, Blinn-Newell, sphere maps, conversions, cube mips, SH
//! - [`normal`]: height maps to tangent-space normal maps (operators, units, encodings) and back (Poisson)
//! - [`CpuExtensions`]: the CPU-extension choice the kernels are reached through (`simd`)
//! - [`mesh`]: static meshes from OBJ and glTF, light-map UV sets; [`lightmap`]: light-map baking (scene file, BVH ray tracing, integrators, dilation)

pub mod env;
pub mod error;
pub mod filter;
pub mod image;
pub mod io;
pub mod lightmap;
pub mod mesh;
pub mod mip;
pub mod normal;
mod simd;

pub use error::{Error, Result};
pub use simd::CpuExtensions;
