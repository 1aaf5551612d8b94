//! Block compression: BC1, BC3, BC4, BC5, BC6H and BC7, the GPU formats
//! DirectX and Vulkan desktops sample directly, encoded through `intel_tex_2`
//! (Intel's ISPC texture compressor: prebuilt kernels for SSE2 to AVX-512,
//! the CPU's chosen at run time; 5x faster than a scalar port of the same
//! kernels, `block_compression`, at BC7's basic settings on a 2048² photo)
//! and decoded through `bcdec_rs` (a port of bcdec, written apart from that
//! encoder), so that texforge measures what it wrote with a decoder that
//! shares no code with its encoder.
//!
//! - `codec`: [`Codec`], [`Quality`], the Vulkan formats they write
//! - `encode`: [`compress`], an image into blocks, bands of block rows in parallel
//! - `decode`: [`decompress`], blocks back into an image
//! - `measure`: [`measure`], the error of a decoded image the way it is used

mod basis;
mod codec;
mod decode;
mod encode;
mod measure;

pub(crate) use basis::etc1s;
pub use codec::{Codec, Quality, quality, set_quality};
pub use decode::decompress;
pub use encode::compress;
pub use measure::{Measured, measure};

#[cfg(test)]
mod tests;
