//! Basis Universal through its reference encoder (`basis-universal`, the
//! C++ basisu 1.16): UASTC blocks one image at a time, and ETC1S for a
//! whole texture (its endpoint and selector codebooks are shared by every
//! level, face and layer). The encoder writes a `.basis` file; the parts
//! KTX2 needs are taken out of it here (the slices, and for ETC1S the
//! codebooks and Huffman tables that become BasisLZ's global data, KTX 2.0
//! §3.12), as basisu's own KTX2 writer takes them out of its backend.
//! Decoding is `basisu`'s, a pure-Rust port of the reference transcoder
//! (the tests check the two agree byte for byte).

use basis_universal::{BasisTextureFormat, Compressor, CompressorParams, sys};

use super::Quality;
use crate::image::{Image, srgb};

/// One slice of a `.basis` file: one image's level, its RGB or its alpha.
struct Slice {
    image: u32,
    level: u32,
    alpha: bool,
    data: std::ops::Range<usize>,
}

/// The parts of a `.basis` file (`basisu_file_headers.h`, packed little-endian fields).
struct BasisFile {
    slices: Vec<Slice>,
    endpoint_count: u16,
    selector_count: u16,
    endpoints: std::ops::Range<usize>,
    selectors: std::ops::Range<usize>,
    tables: std::ops::Range<usize>,
}

/// A little-endian unsigned field of `n` bytes at `at`.
fn field(b: &[u8], at: usize, n: usize) -> Option<usize> {
    let bytes = b.get(at..at + n)?;
    Some(bytes.iter().rev().fold(0usize, |v, &x| (v << 8) | usize::from(x)))
}

fn range(b: &[u8], start: usize, len: usize) -> Option<std::ops::Range<usize>> {
    (start.checked_add(len)? <= b.len()).then_some(start..start + len)
}

fn parse(b: &[u8]) -> Option<BasisFile> {
    // basis_file_header: sig "sB", ..., 77 bytes
    if field(b, 0, 2)? != usize::from(b'B') << 8 | usize::from(b's') || field(b, 4, 2)? != 77 {
        return None;
    }
    let total_slices = field(b, 14, 3)?;
    let slice_descs = field(b, 65, 4)?;
    let mut slices = Vec::with_capacity(total_slices.min(1 << 16));
    for i in 0..total_slices {
        // basis_slice_desc: image u24, level u8, flags u8, width, height, blocks x, y (u16), offset, size (u32), crc16
        let d = slice_descs + i * 23;
        slices.push(Slice {
            image: u32::try_from(field(b, d, 3)?).ok()?,
            level: u32::try_from(field(b, d + 3, 1)?).ok()?,
            alpha: field(b, d + 4, 1)? & 1 != 0,
            data: range(b, field(b, d + 13, 4)?, field(b, d + 17, 4)?)?,
        });
    }
    Some(BasisFile {
        slices,
        endpoint_count: u16::try_from(field(b, 39, 2)?).ok()?,
        endpoints: range(b, field(b, 41, 4)?, field(b, 45, 3)?)?,
        selector_count: u16::try_from(field(b, 48, 2)?).ok()?,
        selectors: range(b, field(b, 50, 4)?, field(b, 54, 3)?)?,
        tables: range(b, field(b, 57, 4)?, field(b, 61, 4)?)?,
    })
}

/// RGBA8 codes of `image` as the other LDR codecs take them (through the
/// sRGB curve where `srgb_curve`).
fn codes(image: &Image, srgb_curve: bool) -> Vec<u8> {
    let table = srgb::encode_u8_table();
    let mut out = vec![0u8; image.width() as usize * image.height() as usize * 4];
    for (y, row) in out.chunks_exact_mut(image.width() as usize * 4).enumerate() {
        for (x, px) in row.chunks_exact_mut(4).enumerate() {
            let t = super::encode::rgba(image, x as u32, y as u32);
            for (k, p) in px.iter_mut().enumerate() {
                *p = if srgb_curve && k < 3 { table.encode(t[k]) } else { srgb::unorm_u8(t[k]) };
            }
        }
    }
    out
}

/// The `.basis` file of `images` (each a level chain, level 0 first),
/// encoded by basisu as UASTC or ETC1S.
fn encode(images: &[&[Image]], uastc: bool, quality: Quality, srgb_curve: bool) -> Result<Vec<u8>, String> {
    let mut params = CompressorParams::new();
    params.set_basis_format(if uastc { BasisTextureFormat::UASTC4x4 } else { BasisTextureFormat::ETC1S });
    // (ETC1S's perceptual metrics for sRGB colour, as basisu's own -linear option turns off)
    params.set_color_space(if srgb_curve {
        basis_universal::ColorSpace::Srgb
    } else {
        basis_universal::ColorSpace::Linear
    });
    params.set_generate_mipmaps(false);
    if uastc {
        // (set directly: the wrapper's setter ORs the level into the default one)
        let level = match quality {
            Quality::Fast => sys::UastcPackFlags_PackUASTCLevelFaster,
            Quality::Normal => sys::UastcPackFlags_PackUASTCLevelDefault,
            Quality::Best => sys::UastcPackFlags_PackUASTCLevelSlower,
        };
        // SAFETY: `params` owns a live basisu compressor_params.
        unsafe { sys::compressor_params_set_pack_uastc_flags(params.0, level) };
    } else {
        params.set_etc1s_quality_level(match quality {
            Quality::Fast => 64,
            Quality::Normal => 128,
            Quality::Best => 255,
        });
    }
    params.resize_source_image_list(images.len() as u32);
    let mips = images.iter().any(|chain| chain.len() > 1);
    if mips {
        params.resize_source_mipmap_image_list(images.len() as u32);
    }
    for (i, chain) in images.iter().enumerate() {
        let i = i as u32;
        for (l, img) in chain.iter().enumerate() {
            let rgba = codes(img, srgb_curve);
            let mut target =
                if l == 0 { params.source_image_mut(i) } else { params.source_mipmap_image_mut(i, l as u32 - 1) };
            target.init(&rgba, img.width(), img.height(), 4);
        }
    }
    let threads = u32::try_from(rayon::current_num_threads()).unwrap_or(1).max(1);
    let mut compressor = Compressor::new(threads);
    // SAFETY: `params` outlives the compressor's use of it (init and process, here).
    unsafe {
        if !compressor.init(&params) {
            return Err("basisu refused the parameters".into());
        }
        compressor.process().map_err(|e| format!("basisu failed: {e:?}"))?;
    }
    Ok(compressor.basis_file().to_vec())
}

/// UASTC blocks of `image` (row-major, 16 bytes each).
///
/// # Panics
/// Where basisu fails on an image it was given whole (it does not, on any
/// size from 1x1 up).
#[must_use]
pub(crate) fn uastc_blocks(image: &Image, quality: Quality, srgb_curve: bool) -> Vec<u8> {
    let file = encode(&[std::slice::from_ref(image)], true, quality, srgb_curve).expect("basisu encodes UASTC");
    let parsed = parse(&file).expect("basisu's own .basis file");
    let slice = &parsed.slices[0];
    let blocks = image.width().div_ceil(4) as usize * image.height().div_ceil(4) as usize * 16;
    assert_eq!(slice.data.len(), blocks, "a UASTC slice is its raw blocks");
    file[slice.data.clone()].to_vec()
}

/// An ETC1S texture as KTX2 stores it with BasisLZ supercompression: each
/// level's bytes (its images' slices, layer then face, RGB then alpha) and
/// the global data (header, one image descriptor per level, layer and face,
/// the codebooks and tables).
pub(crate) struct Etc1s {
    pub levels: Vec<Vec<u8>>,
    pub global: Vec<u8>,
    pub alpha: bool,
}

/// ETC1S of every image of every level: `levels[l][i]`, image `i` of level
/// `l` (layer-major, then face, as `Texture` holds them).
///
/// # Errors
/// basisu's failure, as text.
pub(crate) fn etc1s(levels: &[Vec<Image>], quality: Quality, srgb_curve: bool) -> Result<Etc1s, String> {
    let images = levels.first().map_or(0, Vec::len);
    let chains: Vec<Vec<Image>> = (0..images).map(|i| levels.iter().map(|l| l[i].clone()).collect()).collect();
    let refs: Vec<&[Image]> = chains.iter().map(Vec::as_slice).collect();
    let file = encode(&refs, false, quality, srgb_curve)?;
    let parsed = parse(&file).ok_or("basisu wrote a .basis file texforge cannot parse")?;
    let alpha = parsed.slices.iter().any(|s| s.alpha);
    let mut out = vec![Vec::new(); levels.len()];
    // imageDescs: imageFlags, rgbSliceByteOffset, rgbSliceByteLength, alphaSliceByteOffset, alphaSliceByteLength
    let mut descs = vec![[0u32; 5]; levels.len() * images];
    for s in &parsed.slices {
        let (l, i) = (s.level as usize, s.image as usize);
        let level = out.get_mut(l).ok_or("a slice of a level basisu was not given")?;
        let desc = descs.get_mut(l * images + i).ok_or("a slice of an image basisu was not given")?;
        let offset = u32::try_from(level.len()).map_err(|_| "a level over 4 GiB")?;
        let len = u32::try_from(s.data.len()).map_err(|_| "a slice over 4 GiB")?;
        if s.alpha {
            (desc[3], desc[4]) = (offset, len);
        } else {
            (desc[1], desc[2]) = (offset, len);
        }
        level.extend_from_slice(&file[s.data.clone()]);
    }
    let mut global = Vec::new();
    global.extend_from_slice(&parsed.endpoint_count.to_le_bytes());
    global.extend_from_slice(&parsed.selector_count.to_le_bytes());
    for r in [&parsed.endpoints, &parsed.selectors, &parsed.tables] {
        global.extend_from_slice(&(r.len() as u32).to_le_bytes());
    }
    global.extend_from_slice(&0u32.to_le_bytes()); // extendedByteLength
    for d in &descs {
        for v in d {
            global.extend_from_slice(&v.to_le_bytes());
        }
    }
    for r in [&parsed.endpoints, &parsed.selectors, &parsed.tables] {
        global.extend_from_slice(&file[r.clone()]);
    }
    Ok(Etc1s { levels: out, global, alpha })
}

/// The 16 RGBA8 texels of a UASTC block (row-major), or None for a block
/// that is not valid UASTC: the codes the reference transcoder's RGBA32
/// target gives (and libktx's, which wraps it), whatever the transfer
/// function (an sRGB format's codes are decoded by the caller).
pub(crate) fn uastc_texels(block: &[u8]) -> Option<[[u8; 4]; 16]> {
    let block: &[u8; 16] = block.try_into().ok()?;
    let texels = basisu::uastc::unpack::unpack_uastc(block, false)?;
    let mut out = [[0u8; 4]; 16];
    for (o, t) in out.iter_mut().zip(texels.iter()) {
        *o = t.c;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::AlphaMode;

    fn image(w: u32, h: u32, seed: u32) -> Image {
        let mut img = Image::new(w, h, 4);
        img.alpha = AlphaMode::Straight;
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (x as f32 / 9.0, (y + seed) as f32 / 7.0);
                let t =
                    [0.5 + 0.4 * u.sin(), 0.5 + 0.4 * (u + v).cos(), 0.5 + 0.3 * (v * 1.3).sin(), 0.6 + 0.3 * u.cos()];
                img.data_mut()[((y * w + x) * 4) as usize..((y * w + x) * 4 + 4) as usize].copy_from_slice(&t);
            }
        }
        img
    }

    /// The reference C++ transcoder's RGBA8 of image `i`, level `l` of a `.basis` file.
    fn reference(file: &[u8], i: u32, l: u32) -> Vec<u8> {
        use basis_universal::{TranscodeParameters, Transcoder, TranscoderTextureFormat};
        let mut t = Transcoder::new();
        t.prepare_transcoding(file).unwrap();
        let params = TranscodeParameters {
            image_index: i,
            level_index: l,
            decode_flags: None,
            output_row_pitch_in_blocks_or_pixels: None,
            output_rows_in_pixels: None,
        };
        t.transcode_image_level(file, TranscoderTextureFormat::RGBA32, params).unwrap()
    }

    /// texforge's UASTC decoder (`basisu`'s port) gives the reference
    /// transcoder's texels, byte for byte, on every block of an odd-sized image.
    #[test]
    fn uastc_blocks_decode_as_the_reference_transcoder_decodes_them() {
        let img = image(13, 10, 0);
        for quality in [Quality::Fast, Quality::Normal] {
            let file = encode(&[std::slice::from_ref(&img)], true, quality, false).unwrap();
            let want = reference(&file, 0, 0);
            let blocks = uastc_blocks(&img, quality, false);
            let (bw, bh) = (13usize.div_ceil(4), 10usize.div_ceil(4));
            assert_eq!(blocks.len(), bw * bh * 16);
            for by in 0..bh {
                for bx in 0..bw {
                    let b = (by * bw + bx) * 16;
                    let texels = uastc_texels(&blocks[b..b + 16]).unwrap();
                    for (k, t) in texels.iter().enumerate() {
                        let (x, y) = (bx * 4 + k % 4, by * 4 + k / 4);
                        if x < 13 && y < 10 {
                            assert_eq!(&want[(y * 13 + x) * 4..(y * 13 + x) * 4 + 4], t, "texel {x},{y}");
                        }
                    }
                }
            }
        }
    }

    /// ETC1S repacked into KTX2 (BasisLZ global data, level bytes, image
    /// descriptors) and read back by `basisu` gives, for every image of every
    /// level, the reference transcoder's texels of the `.basis` file it came
    /// from: the repacking loses or moves nothing.
    #[test]
    fn etc1s_in_ktx2_reads_back_as_the_reference_reads_the_basis_file() {
        // two images (faces or layers) of a three-level chain, with alpha
        let chains: Vec<Vec<Image>> = (0..2)
            .map(|s| {
                let base = image(20, 12, s * 5);
                crate::mip::build_mip_chain(&base, &crate::mip::MipOptions::for_image(&base)).unwrap()[..3].to_vec()
            })
            .collect();
        let levels: Vec<Vec<Image>> = (0..3).map(|l| chains.iter().map(|c| c[l].clone()).collect()).collect();
        let refs: Vec<&[Image]> = chains.iter().map(Vec::as_slice).collect();
        let file = encode(&refs, false, Quality::Normal, true).unwrap();
        let texture = crate::image::Texture {
            faces: 1,
            layers: 2,
            is_array: true,
            levels: crate::image::Levels::Mip(levels.clone()),
        };
        let ktx2 = crate::io::encode(&texture, crate::io::Encoding::Ktx2(crate::io::PixelFormat::ETC1S_SRGB)).unwrap();
        let t = basisu::Transcoder::new(&ktx2).unwrap();
        assert!(t.has_alpha());
        for l in 0..3u32 {
            for i in 0..2u32 {
                let ours = t.transcode_image(l, i, 0, basisu::TargetFormat::Rgba32, basisu::DecodeFlags::NONE).unwrap();
                assert_eq!(ours, reference(&file, i, l), "level {l} layer {i}");
            }
        }
    }

    #[test]
    fn basis_output_is_the_same_on_any_thread_count() {
        let img = image(40, 24, 3);
        let on = |n: usize, uastc: bool| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap();
            pool.install(|| encode(&[std::slice::from_ref(&img)], uastc, Quality::Normal, true).unwrap())
        };
        assert_eq!(on(1, true), on(3, true), "UASTC");
        assert_eq!(on(1, false), on(3, false), "ETC1S");
    }
}
