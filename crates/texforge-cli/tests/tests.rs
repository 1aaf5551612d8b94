//! The texforge binary, run as a user runs it.
//!
//! One test binary (as ripgrep has it): every file beside this one is a module
//! of it, so the codecs the crate links are linked once, not once a file.

mod common;
mod lightmap_util;

mod bazel_rules;
mod bench_smoke;
mod build_cli;
mod cli_bad_input;
mod cli_conventions;
mod compress_cli;
mod env_bench;
mod env_cli;
mod env_formats;
mod exr_roundtrip;
mod io_formats;
mod ktx2_cli;
mod lightmap_analytic;
mod lightmap_bench;
mod lightmap_inputs;
mod lightmap_robust;
mod lightmap_seams;
mod lightmap_unwrap;
mod mip_cli;
mod normal_cli;
mod preview_cli;
mod readme_demo;
