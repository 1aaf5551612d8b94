//! The library through its public API.
//!
//! One test binary (as ripgrep has it): every file beside this one is a module
//! of it, so the codecs the crate links are linked once, not once a file.

mod sample_reference;

mod dds;
mod env_directions;
mod env_linear;
mod env_resample;
mod io_common;
mod ktx2_damage;
mod ktx2_spec;
mod lightmap_materials;
mod lightmap_sky;
mod mip_chain;
mod mip_srgb8;
mod no_panic;
mod normal_operators;
mod normal_roundtrip;
mod preview;
mod preview_scene;
mod raster;
mod sample;
mod sample_env;
