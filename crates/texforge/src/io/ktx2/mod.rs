//! KTX 2.0: read through the `ktx2` crate's `Reader`, written by us on the
//! crate's header, level-index and DFD types (the crate only reads).
//!
//! File layout written (KTX 2.0 specification, section 3): the 80-byte header,
//! the level index (24 bytes a level), the Data Format Descriptor (its u32
//! total size, then one Basic block from the crate's builder), the key/value
//! data (`KTXorientation` = "rd", `KTXwriter` = "texforge `<version>`", sorted by
//! key, NUL-terminated values, each entry padded to 4), no supercompression
//! global data, then the levels smallest first, each starting at a multiple of
//! lcm(texel block size, 4), zero padding between. Inside a level: layer, face,
//! row, texel, tightly packed, little-endian.
//!
//! - `format`: texel formats and sample codecs; `read`: the reader and the
//!   header summary; `write`: the writer.
//!
//! Samples: the image holds linear light; `*_SRGB` formats encode colour
//! channels with the sRGB curve (alpha stays linear), UNORM rounds to nearest
//! with clamping, half saturates finite values to +-65504, E5B9G9R9 follows the
//! shared-exponent formula of the Vulkan / OpenGL specifications.
//!
//! Reading: every level, face and layer of those formats, after checking the
//! header against the limits; sRGB formats decode to linear; a 2D file whose
//! `KTXorientation` is not "rd" is flipped into it. Supercompressed,
//! block-compressed, 3D and other formats are refused as unsupported.

pub(super) mod format;
// The reader and writer move the 32- and 64-bit header, level-index and DFD
// fields of files: a narrowing cast there must be checked, not assumed.
#[warn(clippy::cast_possible_truncation)]
mod read;
#[warn(clippy::cast_possible_truncation)]
mod write;
mod zstd;

pub(crate) use format::default_format;
pub use format::{decode_rgb9e5, encode_rgb9e5};
pub(crate) use read::read;
pub use read::{HeaderSummary, header_summary};
#[cfg(unix)]
pub(crate) use write::write_encoded_arriving;
pub(crate) use write::{write_encoded, write_to};
pub(crate) use zstd::{inflate, supercompress};
pub use zstd::{set_zstd, zstd};

/// The value of the `KTXwriter` key.
pub(crate) const WRITER: &str = concat!("texforge ", env!("CARGO_PKG_VERSION"));

/// The value of the `KTXorientation` key: row 0 at the top, x to the right.
pub(crate) const ORIENTATION: &str = "rd";

#[cfg(test)]
mod tests {
    use super::format::*;
    use super::read::*;
    use super::write::*;
    use super::*;
    use crate::error::Error;
    use crate::image::{Image, Texture};
    use crate::io::Limits;
    use crate::io::{PixelFormat, ReadOptions, half_saturating};

    /// The spec's decode, in f64, written out separately: m * 2^(e - 15 - 9).
    fn rgb9e5_f64(p: u32) -> [f64; 3] {
        let e = (p >> 27) as i32;
        [p & 0x1ff, (p >> 9) & 0x1ff, (p >> 18) & 0x1ff].map(|m| m as f64 * 2f64.powi(e - 24))
    }

    #[test]
    fn rgb9e5_known_values() {
        // 1.0: exponent 16 (2^(16-24) * 256 = 1), mantissa 256
        assert_eq!(encode_rgb9e5([1.0, 0.0, 0.0]), 256 | (16 << 27));
        assert_eq!(decode_rgb9e5(256 | (16 << 27)), [1.0, 0.0, 0.0]);
        // negatives and NaN -> 0, +Inf and huge -> sharedexp_max = 511 * 2^7 = 65408
        assert_eq!(encode_rgb9e5([-1.0, f32::NAN, 0.0]), 0);
        let max = encode_rgb9e5([f32::INFINITY, 1e30, 65408.0]);
        assert_eq!(rgb9e5_f64(max), [65408.0; 3]);
        // the exponent bump: 511.75 * 2^-8 rounds to mantissa 512 at exponent 16, so it takes 17
        let v = (511.75 / 256.0) as f32;
        let p = encode_rgb9e5([v, 0.0, 0.0]);
        assert_eq!(p >> 27, 17);
        assert_eq!(p & 0x1ff, 256);
        assert_eq!(rgb9e5_f64(p)[0], 2.0);
        // just below the bump threshold stays at exponent 16, mantissa 511
        let p = encode_rgb9e5([(511.25 / 256.0) as f32, 0.0, 0.0]);
        assert_eq!((p >> 27, p & 0x1ff), (16, 511));
        // tiny values share the smallest exponent: 2^-24 is mantissa 1 at exponent 0
        assert_eq!(encode_rgb9e5([2f32.powi(-24), 0.0, 0.0]), 1);
        assert_eq!(encode_rgb9e5([2f32.powi(-26), 0.0, 0.0]), 0);
    }

    #[test]
    fn rgb9e5_decode_is_exact_and_canonical_codes_round_trip() {
        for e in 0..32u32 {
            for m in [0u32, 1, 17, 255, 256, 300, 511] {
                for (g, b) in [(0u32, 0u32), (m / 2, m / 3), (m, m)] {
                    let p = m | (g << 9) | (b << 18) | (e << 27);
                    let d = decode_rgb9e5(p);
                    assert_eq!(d.map(f64::from), rgb9e5_f64(p), "decode {p:#x}");
                    // the encoder picks the smallest exponent whose mantissas fit, so a
                    // code round-trips when its largest mantissa is >= 256 (or exponent 0)
                    let canonical = e == 0 || m.max(g).max(b) >= 256;
                    if canonical && m > 0 {
                        assert_eq!(encode_rgb9e5(d), p, "encode(decode({p:#x}))");
                    }
                }
            }
        }
    }

    #[test]
    fn half_saturates_finite_values() {
        assert_eq!(half::f16::from_bits(half_saturating(1e6)).to_f32(), 65504.0);
        assert_eq!(half::f16::from_bits(half_saturating(-70000.0)).to_f32(), -65504.0);
        assert_eq!(half::f16::from_bits(half_saturating(65519.0)).to_f32(), 65504.0);
        assert!(half::f16::from_bits(half_saturating(f32::INFINITY)).to_f32().is_infinite());
        assert!(half::f16::from_bits(half_saturating(f32::NAN)).to_f32().is_nan());
        assert_eq!(half_saturating(0.5), 0x3800);
        // the slice conversion gives the same bits for every kind of value: a spread of bit
        // patterns (NaNs, infinities, subnormals, values past the half range, halfway cases)
        let mut x = 0x9E37_79B9u32;
        let values: Vec<f32> = (0..100_003)
            .map(|i| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                match i % 4 {
                    0 => f32::from_bits(x),
                    // near the half range and its rounding boundaries
                    1 => f32::from_bits(0x4700_0000 + (x >> 9)) * if x & 1 == 0 { 1.0 } else { -1.0 },
                    2 => f32::from_bits(0x3300_0000 + (x >> 7)),
                    _ => (x % 70_000) as f32 + 0.5,
                }
            })
            .collect();
        let mut halves = vec![half::f16::ZERO; values.len()];
        crate::io::halves_saturating(&values, &mut halves);
        for (v, h) in values.iter().zip(&halves) {
            assert_eq!(h.to_bits(), half_saturating(*v), "{v:e} ({:#x})", v.to_bits());
        }
    }

    #[test]
    fn alignment_is_lcm_of_block_and_4() {
        assert_eq!(level_alignment(PixelFormat::R8_UNORM), 4);
        assert_eq!(level_alignment(PixelFormat::R8G8B8_UNORM), 12);
        assert_eq!(level_alignment(PixelFormat::R16G16B16A16_SFLOAT), 8);
        assert_eq!(level_alignment(PixelFormat::R32G32B32A32_SFLOAT), 16);
        assert_eq!(level_alignment(PixelFormat::E5B9G9R9_UFLOAT_PACK32), 4);
    }

    #[test]
    fn header_fields_beyond_32_bits_are_refused_not_truncated() {
        assert_eq!(u32_field(4096, "x").unwrap(), 4096);
        assert_eq!(u32_field(u32::MAX as usize, "x").unwrap(), u32::MAX);
        let e = u32_field(u32::MAX as usize + 1, "the DFD length").unwrap_err();
        assert!(matches!(e, crate::Error::Encode(_)) && e.to_string().contains("the DFD length (4294967296)"), "{e}");
    }

    #[test]
    fn key_value_data_is_sorted_padded_and_nul_terminated() {
        let kvd = key_value_data(&[("texforgeLightmap", "irradiance / pi"), ("Author", "x")]).unwrap();
        assert_eq!(kvd.len() % 4, 0);
        let pairs: Vec<(String, Vec<u8>)> =
            ktx2::KeyValueDataIterator::new(&kvd).map(|(k, v)| (k.to_string(), v.to_vec())).collect();
        // byte order: upper case sorts before lower case
        assert_eq!(pairs[0], ("Author".to_string(), b"x\0".to_vec()));
        assert_eq!(pairs[1], ("KTXorientation".to_string(), b"rd\0".to_vec()));
        assert_eq!(pairs[2], ("KTXwriter".to_string(), format!("{WRITER}\0").into_bytes()));
        assert_eq!(pairs[3], ("texforgeLightmap".to_string(), b"irradiance / pi\0".to_vec()));
    }

    #[test]
    fn reserved_metadata_keys_are_refused() {
        let t = Texture::single(Image::new(2, 2, 4));
        let err = write(&t, PixelFormat::R8G8B8A8_UNORM, &[("KTXmine", "v")]).unwrap_err();
        assert!(err.to_string().contains("'KTXmine' is reserved"), "{err}");
    }

    fn sample_file() -> Vec<u8> {
        let levels = (0..3).map(|l| Image::from_fn(4 >> l, 4 >> l, 4, |x, y, c| (x + y + c as u32) as f32 / 10.0));
        write(&Texture::mip(levels.collect()), PixelFormat::R8G8B8A8_UNORM, &[]).unwrap()
    }

    #[test]
    fn every_truncation_is_an_error_not_a_panic() {
        let bytes = sample_file();
        let opts = ReadOptions::default();
        assert!(read(&bytes, &opts).is_ok());
        for n in 0..bytes.len() {
            let r = read(&bytes[..n], &opts);
            assert!(r.is_err(), "prefix of {n} of {} bytes was accepted", bytes.len());
        }
    }

    #[test]
    fn corrupted_bytes_never_panic() {
        let bytes = sample_file();
        let opts = ReadOptions::default();
        // every single byte of the header, index, DFD and KVD set to each of a few values
        let meta_end = u32::from_le_bytes(bytes[56..60].try_into().unwrap()) as usize
            + u32::from_le_bytes(bytes[60..64].try_into().unwrap()) as usize;
        for i in 0..meta_end {
            for v in [0u8, 1, 3, 6, 0x7f, 0x80, 0xfe, 0xff] {
                let mut b = bytes.clone();
                b[i] = v;
                let _ = read(&b, &opts);
            }
        }
        // deterministic xorshift; corrupt 1-3 bytes of the header, index or DFD at a time
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        for _ in 0..3000 {
            let mut b = bytes.clone();
            for _ in 0..1 + next() % 3 {
                let i = (next() % bytes.len() as u64) as usize;
                b[i] = next() as u8;
            }
            let _ = read(&b, &opts);
        }
    }

    #[test]
    fn limits_are_checked_from_the_header() {
        let bytes = sample_file();
        // 4x4 + 2x2 + 1x1 texels x 4 channels x 4 bytes = 336 bytes decoded
        let mut opts = ReadOptions { limits: Limits { max_bytes: 335, ..Limits::default() }, ..Default::default() };
        assert!(matches!(read(&bytes, &opts).map_err(Error::into_cause), Err(Error::Limits { .. })));
        opts.limits.max_bytes = 336;
        assert!(read(&bytes, &opts).is_ok());
        opts.limits = Limits { max_side: 3, ..Limits::default() };
        assert!(matches!(read(&bytes, &opts).map_err(Error::into_cause), Err(Error::Limits { .. })));
    }

    /// Block formats as the KTX 2.0 specification and the Khronos Data Format
    /// specification lay them out, the expectations written here from those
    /// rules (as Khronos' `createDFDCompressed` applies them): header,
    /// level sizes in whole blocks at aligned offsets, and the DFD's model,
    /// transfer, block dimensions, bytes and samples; then the file reads
    /// back to the blocks' own decode.
    #[test]
    fn block_formats_follow_the_specification_and_read_back() {
        use crate::compress::{Codec, Quality, compress, decompress};
        let word = |b: &[u8], at: usize| u32::from_le_bytes(b[at..at + 4].try_into().unwrap());
        // (format, vkFormat, model, bytes per block, samples: (channel with qualifiers, bit offset, bit length, lower, upper))
        type Sample = (u32, u32, u32, u32, u32);
        let full: (u32, u32) = (0, u32::MAX);
        let cases: Vec<(PixelFormat, u32, u32, u32, Vec<Sample>)> = vec![
            (PixelFormat::BC1_RGB_UNORM_BLOCK, 131, 128, 8, vec![(0, 0, 63, full.0, full.1)]),
            (PixelFormat::BC1_RGB_SRGB_BLOCK, 132, 128, 8, vec![(0, 0, 63, full.0, full.1)]),
            (
                PixelFormat::BC3_UNORM_BLOCK,
                137,
                130,
                16,
                vec![(15, 0, 63, full.0, full.1), (0, 64, 63, full.0, full.1)],
            ),
            // sRGB: the alpha sample is flagged linear
            (
                PixelFormat::BC3_SRGB_BLOCK,
                138,
                130,
                16,
                vec![(15 | 0x10, 0, 63, full.0, full.1), (0, 64, 63, full.0, full.1)],
            ),
            (PixelFormat::BC4_UNORM_BLOCK, 139, 131, 8, vec![(0, 0, 63, full.0, full.1)]),
            (PixelFormat::BC5_UNORM_BLOCK, 141, 132, 16, vec![(0, 0, 63, full.0, full.1), (1, 64, 63, full.0, full.1)]),
            // unsigned float: the float qualifier, bounds 0.0 and 1.0 as floats
            (PixelFormat::BC6H_UFLOAT_BLOCK, 143, 133, 16, vec![(0x80, 0, 127, 0, 0x3F80_0000)]),
            (PixelFormat::BC7_UNORM_BLOCK, 145, 134, 16, vec![(0, 0, 127, full.0, full.1)]),
            (PixelFormat::BC7_SRGB_BLOCK, 146, 134, 16, vec![(0, 0, 127, full.0, full.1)]),
            // ETC2 (model 161): colour channel 2; the RGBA format's EAC alpha (15) first, colour at bit 64
            (PixelFormat::ETC2_R8G8B8_UNORM_BLOCK, 147, 161, 8, vec![(2, 0, 63, full.0, full.1)]),
            (PixelFormat::ETC2_R8G8B8_SRGB_BLOCK, 148, 161, 8, vec![(2, 0, 63, full.0, full.1)]),
            (
                PixelFormat::ETC2_R8G8B8A8_UNORM_BLOCK,
                151,
                161,
                16,
                vec![(15, 0, 63, full.0, full.1), (2, 64, 63, full.0, full.1)],
            ),
            (
                PixelFormat::ETC2_R8G8B8A8_SRGB_BLOCK,
                152,
                161,
                16,
                vec![(15 | 0x10, 0, 63, full.0, full.1), (2, 64, 63, full.0, full.1)],
            ),
            // ASTC (model 162): one 128-bit data sample whatever the block size
            (PixelFormat::ASTC_4x4_UNORM_BLOCK, 157, 162, 16, vec![(0, 0, 127, full.0, full.1)]),
            (PixelFormat::ASTC_4x4_SRGB_BLOCK, 158, 162, 16, vec![(0, 0, 127, full.0, full.1)]),
            (PixelFormat::ASTC_5x5_UNORM_BLOCK, 161, 162, 16, vec![(0, 0, 127, full.0, full.1)]),
            (PixelFormat::ASTC_6x6_SRGB_BLOCK, 166, 162, 16, vec![(0, 0, 127, full.0, full.1)]),
            (PixelFormat::ASTC_8x8_UNORM_BLOCK, 171, 162, 16, vec![(0, 0, 127, full.0, full.1)]),
            (PixelFormat::ASTC_10x5_SRGB_BLOCK, 174, 162, 16, vec![(0, 0, 127, full.0, full.1)]),
            (PixelFormat::ASTC_12x12_UNORM_BLOCK, 183, 162, 16, vec![(0, 0, 127, full.0, full.1)]),
        ];
        let (w, h) = (13u32, 6u32);
        for (format, vk, model, bytes, samples) in cases {
            let c = if Codec::of(format).unwrap().has_alpha() { 4 } else { 3 };
            let mut img = Image::new(w, h, c);
            img.alpha = if c == 4 { crate::image::AlphaMode::Straight } else { crate::image::AlphaMode::None };
            for (i, v) in img.data_mut().iter_mut().enumerate() {
                *v = ((i * 37) % 101) as f32 / 100.0;
            }
            if format.is_srgb() {
                img.color_space = crate::image::ColorSpace::Srgb;
            }
            let chain = crate::mip::build_mip_chain(&img, &crate::mip::MipOptions::for_image(&img)).unwrap();
            let levels = chain.len();
            let texture = Texture::mip(chain.clone());
            let b = write(&texture, format, &[]).unwrap();
            let name = format.vk_name();
            assert_eq!(word(&b, 12), vk, "{name}: vkFormat");
            assert_eq!(word(&b, 16), 1, "{name}: typeSize of a block format is 1");
            assert_eq!(word(&b, 40), levels as u32, "{name}: levelCount");
            // levels: whole blocks, offsets at lcm(block bytes, 4), smallest level last in the index, first in the file
            for l in 0..levels {
                let at = 80 + l * 24;
                let (offset, len) = (
                    u64::from_le_bytes(b[at..at + 8].try_into().unwrap()),
                    u64::from_le_bytes(b[at + 8..at + 16].try_into().unwrap()),
                );
                let (lw, lh) = (crate::image::level_size(w, l as u32), crate::image::level_size(h, l as u32));
                let (bx, by) = Codec::of(format).unwrap().blocks(lw.into(), lh.into());
                assert_eq!(len, bx * by * u64::from(bytes), "{name} level {l} length");
                assert_eq!(offset % u64::from(bytes.max(4)), 0, "{name} level {l} alignment");
            }
            // the DFD
            let dfd = word(&b, 48) as usize;
            let n = samples.len();
            assert_eq!(word(&b, dfd) as usize, 4 + 24 + 16 * n, "{name}: dfdTotalSize");
            let d = dfd + 4;
            assert_eq!(word(&b, d), 0, "{name}: Khronos vendor, basic descriptor");
            assert_eq!(word(&b, d + 4), 2 | ((24 + 16 * n as u32) << 16), "{name}: version 2 and block size");
            let transfer = if format.is_srgb() { 2 } else { 1 };
            assert_eq!(
                word(&b, d + 8),
                model | (1 << 8) | (transfer << 16),
                "{name}: model, BT.709, transfer, straight alpha"
            );
            let (bw, bh) = Codec::of(format).unwrap().block_size();
            assert_eq!(word(&b, d + 12), (bw - 1) | ((bh - 1) << 8), "{name}: {bw}x{bh}x1 texel blocks");
            assert_eq!((word(&b, d + 16), word(&b, d + 20)), (bytes, 0), "{name}: bytesPlane0");
            for (k, &(channel, offset, length, lower, upper)) in samples.iter().enumerate() {
                let s = d + 24 + 16 * k;
                assert_eq!(word(&b, s), offset | (length << 16) | (channel << 24), "{name} sample {k}");
                assert_eq!(word(&b, s + 4), 0, "{name} sample {k} position");
                assert_eq!((word(&b, s + 8), word(&b, s + 12)), (lower, upper), "{name} sample {k} bounds");
            }
            // read back: every level is the decode of its blocks
            let opts = ReadOptions { nonfinite: crate::io::NonFinite::Allow, ..ReadOptions::default() };
            let loaded = read(&b, &opts).unwrap();
            assert_eq!(loaded.source.encoding, name);
            let codec = Codec::of(format).unwrap();
            for (l, back) in loaded.texture.levels.as_slice().iter().enumerate() {
                // the channels the format holds, as the uncompressed formats take them
                let fc = format.channels();
                let src =
                    if chain[l].channels() == fc || fc == 4 { chain[l].clone() } else { chain[l].to_channels(fc) };
                let want = decompress(
                    &compress(&src, codec, Quality::Normal, format.is_srgb()),
                    back[0].width(),
                    back[0].height(),
                    codec,
                    format.is_srgb(),
                    c == 4,
                )
                .unwrap();
                assert_eq!(back[0].data(), want.data(), "{name} level {l}");
            }
        }
    }

    /// Basis Universal files as KTX 2.0 and the Data Format specification lay
    /// them out (the rules `ktx validate` checks, written here from the
    /// specification): vkFormat 0, typeSize 1; UASTC a 4x4 model-166 DFD with
    /// one 128-bit sample, RGB or RGBA, 16 bytes a block, levels of raw
    /// blocks; ETC1S a model-163 DFD with an RGB and (with alpha) an AAA
    /// sample of 64 bits, bytesPlane0/1 of 8, BasisLZ (scheme 1) with its
    /// global data 8-aligned after the key/value data: the header's counts
    /// and lengths add up to the data's length, one image descriptor per
    /// level, layer and face whose slices lie inside their level, and levels
    /// whose uncompressedByteLength is 0, packed smallest first.
    #[test]
    fn basis_universal_files_follow_the_specification() {
        let word = |b: &[u8], at: usize| u32::from_le_bytes(b[at..at + 4].try_into().unwrap());
        let u64_at = |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap());
        for alpha in [false, true] {
            let c = if alpha { 4 } else { 3 };
            let mut img = Image::new(13, 6, c);
            img.alpha = if alpha { crate::image::AlphaMode::Straight } else { crate::image::AlphaMode::None };
            for (i, v) in img.data_mut().iter_mut().enumerate() {
                *v = ((i * 37) % 101) as f32 / 100.0;
            }
            let chain = crate::mip::build_mip_chain(&img, &crate::mip::MipOptions::for_image(&img)).unwrap();
            let levels = chain.len();
            // a 2-layer array, so that image descriptors count layers too
            let two: Vec<Vec<Image>> = chain.iter().map(|l| vec![l.clone(), l.clone()]).collect();
            let texture = Texture { faces: 1, layers: 2, is_array: true, levels: crate::image::Levels::Mip(two) };
            for format in [PixelFormat::UASTC_4x4_SRGB, PixelFormat::ETC1S_SRGB] {
                let b = write(&texture, format, &[]).unwrap();
                let name = format.vk_name();
                assert_eq!((word(&b, 12), word(&b, 16)), (0, 1), "{name}: vkFormat, typeSize");
                let dfd = word(&b, 48) as usize + 4;
                let samples = (word(&b, dfd + 4) >> 16) as usize;
                let etc1s = format == PixelFormat::ETC1S_SRGB;
                let model = if etc1s { 163 } else { 166 };
                assert_eq!(word(&b, dfd + 8), model | (1 << 8) | (2 << 16), "{name}: model, BT.709, sRGB");
                assert_eq!(word(&b, dfd + 12), 3 | (3 << 8), "{name}: 4x4 blocks");
                let n = if etc1s && alpha { 2 } else { 1 };
                assert_eq!(samples, 24 + 16 * n, "{name} alpha {alpha}: samples");
                let planes = if etc1s { 8 | if alpha { 8 << 8 } else { 0 } } else { 16 };
                assert_eq!(word(&b, dfd + 16), planes, "{name}: bytesPlane0-3");
                let first = word(&b, dfd + 24);
                if etc1s {
                    assert_eq!(first, 63 << 16, "{name}: RGB sample, 64 bits at 0");
                    if alpha {
                        assert_eq!(word(&b, dfd + 40), 64 | (63 << 16) | (15 << 24), "{name}: AAA sample at 64");
                    }
                } else {
                    let channel = if alpha { 3 } else { 0 };
                    assert_eq!(first, (127 << 16) | (channel << 24), "{name}: one 128-bit sample");
                }
                assert_eq!((word(&b, dfd + 32), word(&b, dfd + 36)), (0, u32::MAX), "{name}: sample bounds");
                let index = |l: usize| (u64_at(&b, 80 + l * 24), u64_at(&b, 88 + l * 24), u64_at(&b, 96 + l * 24));
                let (sgd_offset, sgd_len) = (u64_at(&b, 64) as usize, u64_at(&b, 72) as usize);
                if !etc1s {
                    assert_eq!((word(&b, 44), sgd_len), (0, 0), "{name}: no supercompression, no global data");
                    for l in 0..levels {
                        let (lw, lh) = (crate::image::level_size(13, l as u32), crate::image::level_size(6, l as u32));
                        let len = u64::from(lw.div_ceil(4) * lh.div_ceil(4) * 16 * 2);
                        assert_eq!((index(l).1, index(l).2), (len, len), "{name} level {l}");
                        assert_eq!(index(l).0 % 16, 0, "{name} level {l} alignment");
                    }
                    continue;
                }
                assert_eq!(word(&b, 44), 1, "{name}: KTX_SS_BASIS_LZ");
                assert_eq!(sgd_offset % 8, 0, "{name}: global data 8-aligned");
                let g = &b[sgd_offset..sgd_offset + sgd_len];
                let (endpoints, selectors, tables, extended) = (word(g, 4), word(g, 8), word(g, 12), word(g, 16));
                assert!(u16::from_le_bytes([g[0], g[1]]) > 0 && u16::from_le_bytes([g[2], g[3]]) > 0);
                let images = levels * 2;
                assert_eq!(extended, 0);
                assert_eq!(
                    sgd_len,
                    20 + 20 * images + (endpoints + selectors + tables) as usize,
                    "{name}: the global data's parts add up"
                );
                let mut end = sgd_offset + sgd_len;
                for l in (0..levels).rev() {
                    let (offset, len, uncompressed) = index(l);
                    assert_eq!((offset as usize, uncompressed), (end, 0), "{name} level {l}: packed, length 0");
                    end += len as usize;
                    for i in 0..2 {
                        let d = 20 + 20 * (l * 2 + i);
                        let (flags, rgb_at, rgb_len, a_at, a_len) =
                            (word(g, d), word(g, d + 4), word(g, d + 8), word(g, d + 12), word(g, d + 16));
                        assert_eq!(flags, 0);
                        assert!(rgb_len > 0 && u64::from(rgb_at + rgb_len) <= len, "{name} level {l} image {i}");
                        assert_eq!(a_len > 0, alpha, "{name} level {l} image {i}: alpha slice");
                        assert!(u64::from(a_at + a_len) <= len);
                    }
                }
                assert_eq!(end, b.len(), "{name}: the levels end the file");
                // and the file reads back: every level and layer, alpha as stored
                let back = read(&b, &ReadOptions::default()).unwrap();
                assert_eq!((back.texture.levels.len(), back.texture.layers), (levels, 2));
                assert_eq!(back.texture.base().channels(), c as usize, "{name}");
            }
        }
    }

    /// An ETC1S file is read as the other formats are: the DFD's
    /// premultiplied flag gives premultiplied alpha, and a `KTXorientation`
    /// other than "rd" is flipped into it (the rows of "ru" are "rd"'s upside down).
    #[test]
    fn etc1s_reading_honours_premultiplied_alpha_and_orientation() {
        let mut img = Image::new(8, 8, 4);
        img.alpha = crate::image::AlphaMode::Premultiplied;
        for (i, v) in img.data_mut().iter_mut().enumerate() {
            // a vertical ramp, the same across each row: the flip is visible, the codebook small
            *v = ((i / 32) as f32 / 8.0) * if i % 4 == 3 { 1.0 } else { 0.5 };
        }
        let b = write(&Texture::single(img), PixelFormat::ETC1S_UNORM, &[]).unwrap();
        let rd = read(&b, &ReadOptions::default()).unwrap();
        assert_eq!(rd.texture.base().alpha, crate::image::AlphaMode::Premultiplied);
        let at = b.windows(17).position(|w| w == b"KTXorientation\0rd").unwrap() + 15;
        let mut ru = b.clone();
        ru[at..at + 2].copy_from_slice(b"ru");
        let ru = read(&ru, &ReadOptions::default()).unwrap();
        let row = 8 * 4;
        let (a, f) = (rd.texture.base().data(), ru.texture.base().data());
        assert!(a[..row] != a[7 * row..], "the ramp survives the encoding");
        for y in 0..8 {
            assert_eq!(f[y * row..(y + 1) * row], a[(7 - y) * row..(8 - y) * row], "row {y}");
        }
    }

    /// Zstandard supercompression: scheme 2, every level compressed on its
    /// own with its uncompressed length kept, the levels packed after the
    /// key/value data (no alignment, KTX 2.0's rule for supercompressed
    /// files); reading inflates them to the same texels; damaged data is an
    /// error, never a panic or an allocation the header did not size.
    #[test]
    fn zstd_supercompression_packs_levels_and_reads_back_the_same_texels() {
        let u32_at = |b: &[u8], at: usize| u32::from_le_bytes(b[at..at + 4].try_into().unwrap());
        let u64_at = |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap());
        let mut img = Image::new(37, 21, 4);
        for (i, v) in img.data_mut().iter_mut().enumerate() {
            *v = ((i * 13) % 29) as f32 / 28.0;
        }
        let chain = crate::mip::build_mip_chain(&img, &crate::mip::MipOptions::for_image(&img)).unwrap();
        for format in [PixelFormat::R8G8B8A8_UNORM, PixelFormat::R16G16B16A16_SFLOAT, PixelFormat::BC7_UNORM_BLOCK] {
            let plain = write(&Texture::mip(chain.clone()), format, &[]).unwrap();
            let packed = supercompress(&plain, 3).unwrap();
            assert_eq!(u32_at(&packed, 44), 2, "KTX_SS_ZSTD");
            let levels = u32_at(&packed, 40) as usize;
            let mut end = u64::from(u32_at(&packed, 56) + u32_at(&packed, 60));
            for l in (0..levels).rev() {
                let at = 80 + 24 * l;
                assert_eq!(u64_at(&packed, at), end, "level {l} right after the previous section");
                assert_eq!(u64_at(&packed, at + 16), u64_at(&plain, at + 8), "uncompressedByteLength of level {l}");
                end += u64_at(&packed, at + 8);
            }
            assert_eq!(end, packed.len() as u64);
            // the DFD and key/value data are the uncompressed file's
            let (dfd, sections) = (u32_at(&plain, 48) as usize, (u32_at(&plain, 56) + u32_at(&plain, 60)) as usize);
            assert_eq!(packed[48..80], plain[48..80]);
            assert_eq!(packed[dfd..sections], plain[dfd..sections]);
            let opts = ReadOptions::default();
            let (a, b) = (read(&plain, &opts).unwrap(), read(&packed, &opts).unwrap());
            for (x, y) in a.texture.levels.as_slice().iter().zip(b.texture.levels.as_slice()) {
                assert_eq!(x[0].data(), y[0].data(), "{}", format.vk_name());
            }
            // damage: a flipped byte in the smallest level's stream, an uncompressedByteLength that lies
            let first = u64_at(&packed, 80 + 24 * (levels - 1)) as usize;
            let mut bad = packed.clone();
            bad[first + 2] ^= 0xff;
            assert!(read(&bad, &opts).is_err());
            let mut bad = packed.clone();
            bad[80 + 16..80 + 24].copy_from_slice(&(1u64 << 40).to_le_bytes());
            assert!(matches!(read(&bad, &opts).map_err(|e| e.into_cause()), Err(Error::Decode(_))));
        }
    }
}
