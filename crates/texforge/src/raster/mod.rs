//! A small software rasterizer for previews (docs/raster.md): homogeneous
//! clipping, fixed-point edge functions with the top-left rule, a depth
//! buffer, perspective-correct attributes with exact screen derivatives for
//! the sampler, supersampling, and tiles in parallel with the same bits on
//! any thread count. It draws triangles and calls a shader per visible
//! sample; what a preview shades is the `preview` module's.
//!
//! Files (private; the API is re-exported here):
//! - `camera`: [`Camera`], look-at and perspective / orthographic projection into Vulkan clip space
//! - `clip`: near, far and guard-band clipping before the divide
//! - `setup`: the divide, fixed point, edge functions, plane equations
//! - `render`: [`render`]: binning, tiles, visibility, shading, supersampling

mod camera;
mod clip;
mod render;
mod setup;

pub use camera::{Camera, Projection};
pub use render::{
    Derivatives, FnShader, Fragment, Interpolation, MAX_PIXELS, MAX_SIZE, MAX_SSAA, RenderOptions, Shader, Stats,
    Vertex, render, render_opaque,
};
