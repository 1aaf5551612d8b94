//! DDS output (DX10 header): the header fields as Microsoft's DDS reference
//! lays them out, read here from the bytes by offset (not through the
//! container crate the writer uses); every level of every face in DXGI's
//! order; and each DDS file reads back to exactly the texels the KTX2 file of
//! the same texture and format reads back to (one encoder, two containers).

use texforge::image::{AlphaMode, ColorSpace, Image, Levels, Texture, level_size};
use texforge::io::{self, Encoding, FileFormat, PixelFormat, ReadOptions};

fn word(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

fn image(w: u32, h: u32, c: u8, seed: usize) -> Image {
    let mut img = Image::new(w, h, c);
    img.alpha = if c == 4 { AlphaMode::Straight } else { AlphaMode::None };
    for (i, v) in img.data_mut().iter_mut().enumerate() {
        *v = (((i + seed) * 37) % 101) as f32 / 100.0;
    }
    img
}

/// Bytes of one w x h image in `format`: whole 4x4 blocks, or texels.
fn image_bytes(format: PixelFormat, w: u32, h: u32) -> usize {
    match format.codec() {
        Some(codec) => (w as usize).div_ceil(4) * (h as usize).div_ceil(4) * codec.block_bytes(),
        None => w as usize * h as usize * format.texel_block_size(),
    }
}

fn read(bytes: &[u8]) -> texforge::image::Texture {
    let opts = ReadOptions { nonfinite: io::NonFinite::Allow, ..ReadOptions::default() };
    io::read_bytes(bytes, &opts).unwrap().texture
}

#[test]
fn dds_headers_follow_the_dx10_layout_and_read_back_as_ktx2_does() {
    // (format, DXGI_FORMAT value, channels in)
    let cases = [
        (PixelFormat::R8G8B8A8_SRGB, 29, 4),
        (PixelFormat::R8G8B8A8_UNORM, 28, 4),
        (PixelFormat::R8_UNORM, 61, 1),
        (PixelFormat::R16G16_UNORM, 35, 2),
        (PixelFormat::R16G16B16A16_SFLOAT, 10, 4),
        (PixelFormat::R32_SFLOAT, 41, 1),
        (PixelFormat::E5B9G9R9_UFLOAT_PACK32, 67, 3),
        (PixelFormat::BC1_RGB_SRGB_BLOCK, 72, 3),
        (PixelFormat::BC3_UNORM_BLOCK, 77, 4),
        (PixelFormat::BC4_UNORM_BLOCK, 80, 1),
        (PixelFormat::BC5_UNORM_BLOCK, 83, 2),
        (PixelFormat::BC6H_UFLOAT_BLOCK, 95, 3),
        (PixelFormat::BC7_SRGB_BLOCK, 99, 4),
    ];
    let (w, h) = (13u32, 6u32);
    for (format, dxgi, c) in cases {
        let name = format.vk_name();
        let mut base = image(w, h, c, 0);
        if format.is_srgb() {
            base.color_space = ColorSpace::Srgb;
        }
        let chain = texforge::mip::build_mip_chain(&base, &texforge::mip::MipOptions::for_image(&base)).unwrap();
        let levels = chain.len() as u32;
        let texture = Texture::mip(chain);
        let dds = io::encode(&texture, Encoding::Dds(format)).unwrap();
        // DDS_HEADER: magic, dwSize 124, height, width, mip count; DDS_PIXELFORMAT with FourCC "DX10"
        assert_eq!(&dds[0..4], b"DDS ", "{name}");
        assert_eq!(word(&dds, 4), 124, "{name}: dwSize");
        assert_eq!((word(&dds, 12), word(&dds, 16)), (h, w), "{name}: height, width");
        assert_eq!(word(&dds, 28), levels, "{name}: dwMipMapCount");
        assert_eq!(word(&dds, 76), 32, "{name}: ddspf.dwSize");
        assert_eq!(word(&dds, 80) & 4, 4, "{name}: DDPF_FOURCC");
        assert_eq!(&dds[84..88], b"DX10", "{name}");
        // DDS_HEADER_DXT10: format, TEXTURE2D (3), no cube flag, array size 1, alpha mode
        assert_eq!(word(&dds, 128), dxgi, "{name}: dxgiFormat");
        assert_eq!(word(&dds, 132), 3, "{name}: resourceDimension");
        assert_eq!(word(&dds, 136) & 4, 0, "{name}: miscFlag");
        assert_eq!(word(&dds, 140), 1, "{name}: arraySize");
        let alpha = if format.channels() == 4 { 1 } else { 3 };
        assert_eq!(word(&dds, 144), alpha, "{name}: miscFlags2 (straight or opaque)");
        // the levels, largest first, whole blocks each, right after the headers
        let expected: usize = (0..levels).map(|l| image_bytes(format, level_size(w, l), level_size(h, l))).sum();
        assert_eq!(dds.len(), 148 + expected, "{name}: file size");
        // the same texels as KTX2 of the same format
        let ktx2 = io::encode(&texture, Encoding::Ktx2(format)).unwrap();
        let (a, b) = (read(&dds), read(&ktx2));
        assert_eq!(a.levels.len(), b.levels.len(), "{name}");
        for (l, (x, y)) in a.levels.as_slice().iter().zip(b.levels.as_slice()).enumerate() {
            assert_eq!(x[0].data(), y[0].data(), "{name} level {l}");
            assert_eq!((x[0].color_space, x[0].alpha), (y[0].color_space, y[0].alpha), "{name} level {l}");
        }
        let loaded = io::read_bytes(&dds, &ReadOptions::default());
        assert!(loaded.is_ok_and(|l| l.source.format == FileFormat::Dds && l.source.encoding == name), "{name}");
    }
}

#[test]
fn dds_cube_maps_and_arrays_keep_every_face_and_level_in_dxgi_order() {
    // a cube with mips: six faces, each distinct; DDS stores face 0's chain, then face 1's...
    let faces: Vec<Image> = (0..6).map(|f| image(8, 8, 4, f * 1000)).collect();
    let chains: Vec<Vec<Image>> = faces
        .iter()
        .map(|f| texforge::mip::build_mip_chain(f, &texforge::mip::MipOptions::for_image(f)).unwrap())
        .collect();
    let levels: Vec<Vec<Image>> = (0..chains[0].len()).map(|l| chains.iter().map(|c| c[l].clone()).collect()).collect();
    let cube = Texture { faces: 6, layers: 1, is_array: false, levels: Levels::Mip(levels) };
    for format in [PixelFormat::R16G16B16A16_SFLOAT, PixelFormat::BC7_UNORM_BLOCK] {
        let dds = io::encode(&cube, Encoding::Dds(format)).unwrap();
        assert_eq!(word(&dds, 136) & 4, 4, "DDS_RESOURCE_MISC_TEXTURECUBE");
        assert_eq!(word(&dds, 140), 1, "arraySize counts cubes");
        assert_eq!(word(&dds, 112) & 0xFE00, 0xFE00, "DDSCAPS2_CUBEMAP and all six faces");
        let back = read(&dds);
        let want = read(&io::encode(&cube, Encoding::Ktx2(format)).unwrap());
        assert_eq!((back.faces, back.layers), (6, 1));
        for (x, y) in back.levels.as_slice().iter().zip(want.levels.as_slice()) {
            for f in 0..6 {
                assert_eq!(x[f].data(), y[f].data(), "{format:?} face {f}");
            }
        }
        // the second face's level 0 starts after the first face's whole chain
        let per_face: usize = (0..4u32).map(|l| image_bytes(format, level_size(8, l), level_size(8, l))).sum();
        let f1 = 148 + per_face;
        let level0 = image_bytes(format, 8, 8);
        let alone = io::encode(&Texture::single(cube.levels.as_slice()[0][1].clone()), Encoding::Dds(format)).unwrap();
        assert_eq!(&dds[f1..f1 + level0], &alone[148..148 + level0], "{format:?}: face 1 level 0 in place");
    }
    // an array of three layers
    let layers: Vec<Image> = (0..3).map(|k| image(5, 4, 1, k * 77)).collect();
    let array = Texture { faces: 1, layers: 3, is_array: true, levels: Levels::Singular(layers) };
    let dds = io::encode(&array, Encoding::Dds(PixelFormat::R8_UNORM)).unwrap();
    assert_eq!(word(&dds, 140), 3);
    let back = read(&dds);
    assert_eq!((back.layers, back.is_array), (3, true));
    for k in 0..3 {
        assert_eq!(
            back.levels.as_slice()[0][k].data(),
            read(&io::encode(&array, Encoding::Ktx2(PixelFormat::R8_UNORM)).unwrap()).levels.as_slice()[0][k].data()
        );
    }
}

#[test]
fn dds_refuses_formats_dxgi_lacks_and_damaged_files() {
    let t = Texture::single(image(8, 8, 4, 0));
    for format in [PixelFormat::ASTC_4x4_UNORM_BLOCK, PixelFormat::ETC2_R8G8B8_UNORM_BLOCK, PixelFormat::R8G8B8_SRGB] {
        let e = io::encode(&t, Encoding::Dds(format)).unwrap_err();
        assert!(e.to_string().contains("DXGI"), "{e}");
    }
    assert!(Encoding::parse("astc4x4", FileFormat::Dds).is_err());
    assert_eq!(Encoding::parse("bc7-srgb", FileFormat::Dds).unwrap(), Encoding::Dds(PixelFormat::BC7_SRGB_BLOCK));
    let good = io::encode(&t, Encoding::Dds(PixelFormat::BC7_UNORM_BLOCK)).unwrap();
    // cut short at every length: an error, never a panic
    for n in [0, 3, 4, 100, 128, 147, 148, 160, good.len() - 1] {
        assert!(io::read_bytes(&good[..n], &ReadOptions::default()).is_err(), "{n} bytes");
    }
    // an unknown DXGI format, a huge size against the limits
    let mut b = good.clone();
    b[128..132].copy_from_slice(&20u32.to_le_bytes());
    assert!(io::read_bytes(&b, &ReadOptions::default()).unwrap_err().to_string().contains("DXGI"));
    let mut b = good.clone();
    b[12..16].copy_from_slice(&1_000_000u32.to_le_bytes());
    b[16..20].copy_from_slice(&1_000_000u32.to_le_bytes());
    assert!(io::read_bytes(&b, &ReadOptions::default()).is_err());
}
