//! DDS with the DX10 header, what DirectX engines load: every [`PixelFormat`]
//! that has a DXGI format (the BC formats, and RGBA8, R8 and R8G8, the 16-bit,
//! half and float formats, RGB9E5), any mip levels, arrays and cube maps
//! (faces in DXGI's order +X, -X, +Y, -Y, +Z, -Z, the same as KTX2's). The
//! container is `ddsfile`'s; the texels are encoded and decoded by the same
//! code as KTX2's. Reading takes DX10 files of those formats and the legacy
//! DXT1 / DXT5 FourCCs (BC1 / BC3).

use ddsfile::{AlphaMode as DdsAlpha, Caps2, D3D10ResourceDimension, D3DFormat, Dds, DxgiFormat, NewDxgiParams};
use rayon::prelude::*;

use super::ktx2::format::{decode_row, encode_row, image_bytes, samples, source_info, stored_levels};
use super::{FileFormat, Loaded, PixelFormat, ReadOptions};
use crate::error::{Error, Result};
use crate::image::{AlphaMode, ColorSpace, Image, Semantic, Texture, full_chain_len, level_size};

/// The DXGI format of `format`; None where DXGI has none (3-channel 8-bit,
/// R8 sRGB, ASTC, ETC2).
#[must_use]
pub(crate) fn dxgi_format(format: PixelFormat) -> Option<DxgiFormat> {
    use PixelFormat::*;
    Some(match format {
        R8_UNORM => DxgiFormat::R8_UNorm,
        R8G8_UNORM => DxgiFormat::R8G8_UNorm,
        R8G8B8A8_UNORM => DxgiFormat::R8G8B8A8_UNorm,
        R8G8B8A8_SRGB => DxgiFormat::R8G8B8A8_UNorm_sRGB,
        R16_UNORM => DxgiFormat::R16_UNorm,
        R16G16_UNORM => DxgiFormat::R16G16_UNorm,
        R16G16B16A16_UNORM => DxgiFormat::R16G16B16A16_UNorm,
        R16_SFLOAT => DxgiFormat::R16_Float,
        R16G16_SFLOAT => DxgiFormat::R16G16_Float,
        R16G16B16A16_SFLOAT => DxgiFormat::R16G16B16A16_Float,
        R32_SFLOAT => DxgiFormat::R32_Float,
        R32G32_SFLOAT => DxgiFormat::R32G32_Float,
        R32G32B32A32_SFLOAT => DxgiFormat::R32G32B32A32_Float,
        E5B9G9R9_UFLOAT_PACK32 => DxgiFormat::R9G9B9E5_SharedExp,
        BC1_RGB_UNORM_BLOCK => DxgiFormat::BC1_UNorm,
        BC1_RGB_SRGB_BLOCK => DxgiFormat::BC1_UNorm_sRGB,
        BC3_UNORM_BLOCK => DxgiFormat::BC3_UNorm,
        BC3_SRGB_BLOCK => DxgiFormat::BC3_UNorm_sRGB,
        BC4_UNORM_BLOCK => DxgiFormat::BC4_UNorm,
        BC5_UNORM_BLOCK => DxgiFormat::BC5_UNorm,
        BC6H_UFLOAT_BLOCK => DxgiFormat::BC6H_UF16,
        BC7_UNORM_BLOCK => DxgiFormat::BC7_UNorm,
        BC7_SRGB_BLOCK => DxgiFormat::BC7_UNorm_sRGB,
        _ => return None,
    })
}

/// The texel format of a DXGI format texforge reads.
fn from_dxgi(dxgi: DxgiFormat) -> Option<PixelFormat> {
    PixelFormat::ALL.into_iter().find(|&f| dxgi_format(f) == Some(dxgi))
}

/// The texel format of a DXGI format value (a DX10 header's), if texforge reads it.
pub(crate) fn from_dxgi_value(value: u32) -> Option<PixelFormat> {
    PixelFormat::ALL.into_iter().find(|&f| dxgi_format(f).is_some_and(|d| d as u32 == value))
}

/// One image in `format`: its blocks, or its rows of samples.
fn encode_image(img: &Image, format: PixelFormat) -> Vec<u8> {
    let channels = format.channels();
    let converted;
    let src = if img.channels() == channels || channels == 4 && img.channels() == 3 && format.codec().is_some() {
        img
    } else {
        converted = img.to_channels(channels);
        &converted
    };
    if let Some(codec) = format.codec() {
        return crate::compress::compress(src, codec, crate::compress::quality(), format.is_srgb());
    }
    let kind = samples(format);
    let bytes = image_bytes(format, img.width().into(), img.height().into()) as usize;
    let row_bytes = bytes / img.height() as usize;
    let mut out = vec![0u8; bytes];
    out.par_chunks_mut(row_bytes).enumerate().for_each(|(y, row)| {
        encode_row(src.row(u32::try_from(y).expect("a row of the image")), channels, kind, row);
    });
    out
}

/// Encode `texture` as DDS in `format` into `w`.
///
/// # Errors
/// [`Error::Unsupported`] for a format DXGI has no value for;
/// [`Error::InvalidInput`] for a texture with levels of unequal counts;
/// [`Error::Encode`] from the container.
pub(crate) fn write_to<W: std::io::Write>(w: &mut W, texture: &Texture, format: PixelFormat) -> Result<()> {
    let Some(dxgi) = dxgi_format(format) else {
        return Err(Error::unsupported(format!(
            "DDS has no DXGI format for {} (write .ktx2 for it; DDS takes r8, rg8, rgba8, rgba8-srgb, the 16-bit, \
             half and float formats, rgb9e5 and bc1 to bc7)",
            format.vk_name()
        )));
    };
    let base = texture.base();
    let levels = texture.levels.as_slice();
    let images = (texture.faces * texture.layers) as usize;
    if levels.iter().any(|l| l.len() != images) {
        return Err(Error::invalid("a level holds another number of faces or layers than the base"));
    }
    let alpha = match (format.channels(), base.alpha) {
        (4, AlphaMode::Premultiplied) => DdsAlpha::PreMultiplied,
        (4, AlphaMode::Straight) => DdsAlpha::Straight,
        _ => DdsAlpha::Opaque,
    };
    let cube = texture.faces == 6;
    let mut dds = Dds::new_dxgi(NewDxgiParams {
        height: base.height(),
        width: base.width(),
        depth: None,
        format: dxgi,
        mipmap_levels: (levels.len() > 1).then_some(levels.len() as u32),
        array_layers: (images > 1 || texture.is_array).then_some(images as u32),
        // (ddsfile flags a cube in the DX10 header only; readers such as DirectXTex's also want DDSCAPS2's faces)
        caps2: cube.then_some(Caps2::CUBEMAP | Caps2::CUBEMAP_ALLFACES),
        is_cubemap: cube,
        resource_dimension: D3D10ResourceDimension::Texture2D,
        alpha_mode: alpha,
    })
    .map_err(|e| Error::encode(format!("DDS: {e}")))?;
    // DDS order: each array element (layer, then face) with all its levels
    for i in 0..images {
        let data = dds.get_mut_data(i as u32).map_err(|e| Error::encode(format!("DDS: {e}")))?;
        let mut at = 0;
        for level in levels {
            let bytes = encode_image(&level[i], format);
            data.get_mut(at..at + bytes.len())
                .ok_or_else(|| Error::encode("DDS: a level is larger than the container sized it"))?
                .copy_from_slice(&bytes);
            at += bytes.len();
        }
        if at != data.len() {
            return Err(Error::encode(format!("DDS: {at} bytes of levels for an array element of {}", data.len())));
        }
    }
    dds.write(w).map_err(|e| Error::encode(format!("DDS: {e}")))
}

/// Decode a DDS file held in `bytes`.
pub(crate) fn read(bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let dds = Dds::read(bytes).map_err(|e| Error::decode(format!("DDS: {e}")))?;
    let format = match (dds.get_dxgi_format(), dds.get_d3d_format()) {
        (Some(dxgi), _) => from_dxgi(dxgi).ok_or_else(|| {
            Error::unsupported(format!("DDS in DXGI format {dxgi:?} ({}), which texforge does not decode", dxgi as u32))
        })?,
        (None, Some(D3DFormat::DXT1)) => PixelFormat::BC1_RGB_UNORM_BLOCK,
        (None, Some(D3DFormat::DXT5)) => PixelFormat::BC3_UNORM_BLOCK,
        (None, d3d) => {
            return Err(Error::unsupported(format!(
                "DDS in legacy format {d3d:?}, which texforge does not decode (it reads DX10 files, DXT1 and DXT5)"
            )));
        }
    };
    let (width, height) = (dds.get_width(), dds.get_height());
    if width == 0 || height == 0 {
        return Err(Error::decode(format!("DDS of {width}x{height}")));
    }
    if dds.get_depth() > 1 {
        return Err(Error::unsupported("DDS volume textures are not read"));
    }
    let level_count = dds.get_num_mipmap_levels().max(1);
    let max_levels = full_chain_len(width, height);
    if level_count > max_levels {
        return Err(Error::decode(format!(
            "DDS mipMapCount {level_count} exceeds the {max_levels} levels of a {width}x{height} chain"
        )));
    }
    let cube = dds.header10.as_ref().is_some_and(|h| h.misc_flag.contains(ddsfile::MiscFlag::TEXTURECUBE))
        || dds.header.caps2.contains(Caps2::CUBEMAP);
    let faces = if cube { 6 } else { 1 };
    if cube && width != height {
        return Err(Error::decode(format!("DDS cube map of {width}x{height}: faces must be square")));
    }
    let images = dds.get_num_array_layers().max(1);
    if images % faces != 0 {
        return Err(Error::decode(format!("DDS cube map of {images} faces")));
    }
    let layers = images / faces;
    let channels = format.channels();
    let total_f32_bytes = (0..level_count).fold(0u64, |acc, l| {
        let texels = u64::from(level_size(width, l)) * u64::from(level_size(height, l));
        acc.saturating_add(texels.saturating_mul(channels as u64 * 4).saturating_mul(images.into()))
    });
    opts.limits.check(width.into(), height.into(), total_f32_bytes)?;
    let premultiplied = dds.header10.as_ref().is_some_and(|h| h.alpha_mode == DdsAlpha::PreMultiplied);
    let implied = if format.is_srgb() { ColorSpace::Srgb } else { ColorSpace::Linear };
    let color_space = opts.assume.unwrap_or(implied);
    let kind = samples(format);
    let mut levels: Vec<Vec<Image>> = (0..level_count).map(|_| Vec::with_capacity(images as usize)).collect();
    for i in 0..images {
        let data = dds.get_data(i).map_err(|e| Error::decode(format!("DDS: array element {i}: {e}")))?;
        let mut at = 0usize;
        for (l, level) in (0u32..).zip(levels.iter_mut()) {
            let (w, h) = (level_size(width, l), level_size(height, l));
            let len = image_bytes(format, w.into(), h.into()) as usize;
            let src = data.get(at..at + len).ok_or_else(|| {
                Error::decode(format!("DDS is truncated: array element {i} level {l} needs {len} bytes"))
            })?;
            at += len;
            let mut img = if let Some(codec) = format.codec() {
                crate::compress::decompress(src, w, h, codec, color_space == ColorSpace::Srgb, channels == 4)
                    .expect("the level's size was checked")
            } else {
                let row_len = w as usize * channels;
                let mut texels = vec![0f32; row_len * h as usize];
                texels.par_chunks_mut(row_len).zip(src.par_chunks(len / h as usize)).for_each(|(out, row)| {
                    decode_row(row, channels, kind, color_space == ColorSpace::Srgb, out);
                });
                Image::from_vec(w, h, u8::try_from(channels).expect("1-4 channels"), texels)
            };
            img.color_space = color_space;
            img.semantic = if channels == 2 { Semantic::Data } else { Semantic::Color };
            img.alpha = match (img.channels(), premultiplied) {
                (4, true) => AlphaMode::Premultiplied,
                (4, false) => AlphaMode::Straight,
                _ => AlphaMode::None,
            };
            level.push(img);
        }
    }
    let levels = stored_levels(levels);
    let is_array = dds.header10.as_ref().is_some_and(|h| h.array_size > 1) && layers > 1;
    let texture = Texture { faces, layers, is_array, levels };
    let source = source_info(FileFormat::Dds, format, color_space);
    Ok(Loaded { texture, source })
}
