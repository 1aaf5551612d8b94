//! KTX2 writer and reader against the KTX 2.0 specification: every file the
//! writer makes is parsed here from its bytes (independently of the writer)
//! and checked rule by rule, read back through the `ktx2` crate's Reader and
//! through ours, and written again.

use std::io::Cursor;

use texforge::Error;
use texforge::error::ResultExt;
use texforge::image::{AlphaMode, ColorSpace, Image, Levels, Semantic, Texture, full_chain_len, level_size};
use texforge::io::{self, Encoding, FileFormat, Loaded, PixelFormat, ReadOptions};

/// Our reader on bytes in memory, as KTX2, the path added the way `io::read` adds it.
fn tfk_read(path: &str, bytes: &[u8], opts: &ReadOptions) -> texforge::error::Result<Loaded> {
    io::Reader::new(Cursor::new(bytes)).with_format(FileFormat::Ktx2).read(opts).at(path)
}

// ---------------------------------------------------------------------------
// Independent facts about the formats (Vulkan spec values, KTX2 typeSize rules)

struct Fmt {
    vk: u32,
    /// bytes per texel
    block: usize,
    type_size: u32,
    channels: usize,
    bits: u8,
    srgb: bool,
    float: bool,
}

fn fmt(f: PixelFormat) -> Fmt {
    use PixelFormat::*;
    let (vk, block, type_size, channels, bits, srgb, float) = match f {
        R8_UNORM => (9, 1, 1, 1, 8, false, false),
        R8G8_UNORM => (16, 2, 1, 2, 8, false, false),
        R8G8B8_UNORM => (23, 3, 1, 3, 8, false, false),
        R8G8B8A8_UNORM => (37, 4, 1, 4, 8, false, false),
        R8_SRGB => (15, 1, 1, 1, 8, true, false),
        R8G8B8_SRGB => (29, 3, 1, 3, 8, true, false),
        R8G8B8A8_SRGB => (43, 4, 1, 4, 8, true, false),
        R16_UNORM => (70, 2, 2, 1, 16, false, false),
        R16G16_UNORM => (77, 4, 2, 2, 16, false, false),
        R16G16B16A16_UNORM => (91, 8, 2, 4, 16, false, false),
        R16_SFLOAT => (76, 2, 2, 1, 16, false, true),
        R16G16_SFLOAT => (83, 4, 2, 2, 16, false, true),
        R16G16B16A16_SFLOAT => (97, 8, 2, 4, 16, false, true),
        R32_SFLOAT => (100, 4, 4, 1, 32, false, true),
        R32G32_SFLOAT => (103, 8, 4, 2, 32, false, true),
        R32G32B32A32_SFLOAT => (109, 16, 4, 4, 32, false, true),
        E5B9G9R9_UFLOAT_PACK32 => (123, 4, 4, 3, 9, false, true),
        // the block formats have their own checks (the library's io::ktx2 tests, tests/compress_cli.rs)
        other => panic!("{other:?} is a block format: not in uncompressed()"),
    };
    Fmt { vk, block, type_size, channels, bits, srgb, float }
}

/// The uncompressed formats, which this file checks texel by texel.
fn uncompressed() -> impl Iterator<Item = PixelFormat> {
    PixelFormat::ALL.into_iter().filter(|f| f.codec().is_none() && !f.is_basis())
}

fn lcm4(block: usize) -> usize {
    let mut m = 4;
    while m % block != 0 {
        m += 4;
    }
    m
}

// ---------------------------------------------------------------------------
// Independent sample decoders (f64, from the formulas)

fn srgb_decode(c: f64) -> f64 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

fn half_to_f64(h: u16) -> f64 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let e = ((h >> 10) & 0x1f) as i32;
    let m = (h & 0x3ff) as f64;
    sign * if e == 0 { m * 2f64.powi(-24) } else { (1.0 + m / 1024.0) * 2f64.powi(e - 15) }
}

/// E5B9G9R9: mantissa * 2^(exponent - 15 - 9).
fn rgb9e5_to_f64(p: u32) -> [f64; 3] {
    let e = (p >> 27) as i32;
    [p & 0x1ff, (p >> 9) & 0x1ff, (p >> 18) & 0x1ff].map(|m| m as f64 * 2f64.powi(e - 24))
}

/// Reference encoder written from the Vulkan spec text ("Shared exponent conversion").
fn rgb9e5_reference(rgb: [f32; 3]) -> u32 {
    let max = 511.0 / 512.0 * 65536.0;
    let c: Vec<f64> = rgb.iter().map(|&v| if v.is_nan() { 0.0 } else { (v as f64).clamp(0.0, max) }).collect();
    let maxc = c.iter().cloned().fold(0.0, f64::max);
    let mut e = if maxc == 0.0 { -16.0f64 } else { maxc.log2().floor().max(-16.0) } + 1.0 + 15.0;
    if (maxc / 2f64.powf(e - 24.0) + 0.5).floor() == 512.0 {
        e += 1.0;
    }
    let m: Vec<u32> = c.iter().map(|v| (v / 2f64.powf(e - 24.0) + 0.5).floor() as u32).collect();
    m[0] | m[1] << 9 | m[2] << 18 | (e as u32) << 27
}

/// Stored bytes of one texel -> the f32 samples the reader must produce.
fn decode_texel(f: PixelFormat, b: &[u8]) -> Vec<f32> {
    let info = fmt(f);
    match (info.bits, info.float) {
        (8, _) => b
            .iter()
            .enumerate()
            .map(|(i, &c)| {
                let alpha = info.channels == 4 && i == 3;
                if info.srgb && !alpha { srgb_decode(c as f64 / 255.0) as f32 } else { c as f32 / 255.0 }
            })
            .collect(),
        (16, false) => b.chunks(2).map(|c| u16::from_le_bytes([c[0], c[1]]) as f32 / 65535.0).collect(),
        (16, true) => b.chunks(2).map(|c| half_to_f64(u16::from_le_bytes([c[0], c[1]])) as f32).collect(),
        (32, _) => b.chunks(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect(),
        _ => rgb9e5_to_f64(u32::from_le_bytes(b.try_into().unwrap())).map(|v| v as f32).to_vec(),
    }
}

// ---------------------------------------------------------------------------
// Generated stored samples: valid codes, edge codes first

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
}

/// `n` texels of stored bytes in format `f` whose decode -> encode is the identity.
fn texel_bytes(f: PixelFormat, n: usize, rng: &mut Rng) -> Vec<u8> {
    let info = fmt(f);
    let mut out = Vec::with_capacity(n * info.block);
    for t in 0..n {
        match (info.bits, info.float) {
            (8, _) => (0..info.channels).for_each(|c| {
                out.push(match t {
                    0 => 0,
                    1 => 255,
                    _ => (rng.next() >> (8 * c)) as u8,
                })
            }),
            (16, false) => (0..info.channels).for_each(|_| {
                let v = match t {
                    0 => 0,
                    1 => 65535,
                    _ => rng.next() as u16,
                };
                out.extend_from_slice(&v.to_le_bytes())
            }),
            (16, true) => (0..info.channels).for_each(|_| {
                let v = match t {
                    0 => 0x7bff, // 65504
                    1 => 0x8001, // -smallest subnormal
                    _ => loop {
                        let v = rng.next() as u16;
                        if (v >> 10) & 0x1f != 0x1f {
                            break v; // finite
                        }
                    },
                };
                out.extend_from_slice(&v.to_le_bytes())
            }),
            (32, _) => (0..info.channels).for_each(|_| {
                let v = match t {
                    0 => f32::MAX.to_bits(),
                    1 => 1, // smallest subnormal
                    _ => loop {
                        let v = rng.next() as u32;
                        if (v >> 23) & 0xff != 0xff {
                            break v;
                        }
                    },
                };
                out.extend_from_slice(&v.to_le_bytes())
            }),
            _ => {
                // canonical codes: the largest mantissa >= 256 unless the exponent is 0
                let v = match t {
                    0 => 0x7fff_ffff, // 65408 in every channel
                    1 => 1,           // 2^-24
                    _ => {
                        let r = rng.next() as u32;
                        let e = r >> 27;
                        let mut v = r;
                        if e > 0 && (0..3).all(|k| (v >> (9 * k)) & 0x1ff < 256) {
                            v |= 0x100;
                        }
                        v
                    }
                };
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    out
}

/// An image of w x h texels decoded (independently) from stored bytes.
fn image_from_bytes(f: PixelFormat, w: u32, h: u32, bytes: &[u8]) -> Image {
    let info = fmt(f);
    let data: Vec<f32> = bytes.chunks(info.block).flat_map(|b| decode_texel(f, b)).collect();
    let mut img = Image::from_vec(w, h, info.channels as u8, data);
    img.color_space = if info.srgb { ColorSpace::Srgb } else { ColorSpace::Linear };
    if info.channels == 2 {
        // KTX2's two-channel formats are R,G data, never gray + alpha
        img.alpha = AlphaMode::None;
        img.semantic = Semantic::Data;
    }
    img
}

/// A texture of `levels` levels, `layers` x `faces` images each, plus the
/// stored bytes of every level (layer-major, then face).
fn make_texture(
    f: PixelFormat,
    (w, h): (u32, u32),
    levels: usize,
    faces: u32,
    layers: u32,
    is_array: bool,
    seed: u64,
) -> (Texture, Vec<Vec<u8>>) {
    let mut rng = Rng(seed | 1);
    let mut images = Vec::new();
    let mut stored = Vec::new();
    for l in 0..levels {
        let (lw, lh) = (level_size(w, l as u32), level_size(h, l as u32));
        let mut level_bytes = Vec::new();
        let mut level_images = Vec::new();
        for _ in 0..faces * layers {
            let b = texel_bytes(f, (lw * lh) as usize, &mut rng);
            level_images.push(image_from_bytes(f, lw, lh, &b));
            level_bytes.extend_from_slice(&b);
        }
        images.push(level_images);
        stored.push(level_bytes);
    }
    let levels = if levels == 1 { Levels::Singular(images.pop().unwrap()) } else { Levels::Mip(images) };
    (Texture { faces, layers, is_array, levels }, stored)
}

// ---------------------------------------------------------------------------
// The specification's rules, checked on the bytes

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes(b[i..i + 4].try_into().unwrap())
}
fn u64_at(b: &[u8], i: usize) -> u64 {
    u64::from_le_bytes(b[i..i + 8].try_into().unwrap())
}

struct Expect {
    format: PixelFormat,
    width: u32,
    height: u32,
    faces: u32,
    /// the header's layerCount (0 for a non-array texture)
    layer_count: u32,
    levels: u32,
    premultiplied: bool,
}

/// Check every rule; return the (offset, length) of each level's data.
fn check_spec(bytes: &[u8], e: &Expect) -> Vec<(usize, usize)> {
    let info = fmt(e.format);
    assert_eq!(&bytes[..12], &[0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A], "identifier");
    assert_eq!(u32_at(bytes, 12), info.vk, "vkFormat");
    assert_eq!(u32_at(bytes, 16), info.type_size, "typeSize");
    assert_eq!(u32_at(bytes, 20), e.width, "pixelWidth");
    assert_eq!(u32_at(bytes, 24), e.height, "pixelHeight");
    assert_eq!(u32_at(bytes, 28), 0, "pixelDepth");
    assert_eq!(u32_at(bytes, 32), e.layer_count, "layerCount");
    assert_eq!(u32_at(bytes, 36), e.faces, "faceCount");
    assert_eq!(u32_at(bytes, 40), e.levels, "levelCount");
    assert_eq!(u32_at(bytes, 44), 0, "supercompressionScheme");
    let (dfd_off, dfd_len) = (u32_at(bytes, 48) as usize, u32_at(bytes, 52) as usize);
    let (kvd_off, kvd_len) = (u32_at(bytes, 56) as usize, u32_at(bytes, 60) as usize);
    assert_eq!((u64_at(bytes, 64), u64_at(bytes, 72)), (0, 0), "no supercompression global data");
    let n = e.levels as usize;

    // DFD right after the level index, its total size field equal to its length
    assert_eq!(dfd_off, 80 + 24 * n, "dfdByteOffset");
    assert_eq!(dfd_off % 4, 0);
    assert_eq!(u32_at(bytes, dfd_off) as usize, dfd_len, "dfdTotalSize == dfdByteLength");
    // one Basic block (vendor 0, type 0, version 2) filling the DFD
    assert_eq!(u32_at(bytes, dfd_off + 4), 0, "Khronos basic descriptor block");
    assert_eq!(u16::from_le_bytes([bytes[dfd_off + 8], bytes[dfd_off + 9]]), 2, "versionNumber");
    let block_size = u16::from_le_bytes([bytes[dfd_off + 10], bytes[dfd_off + 11]]) as usize;
    assert_eq!(4 + block_size, dfd_len);
    let samples = (block_size - 24) / 16;
    assert_eq!(24 + 16 * samples, block_size);
    let model = bytes[dfd_off + 12];
    let transfer = bytes[dfd_off + 14];
    let flags = bytes[dfd_off + 15];
    assert_eq!(model, 1, "KHR_DF_MODEL_RGBSDA");
    assert_eq!(bytes[dfd_off + 13], 1, "KHR_DF_PRIMARIES_BT709");
    assert_eq!(transfer, if info.srgb { 2 } else { 1 }, "transfer function (2 sRGB, 1 linear)");
    assert_eq!(flags & 1, e.premultiplied as u8, "KHR_DF_FLAG_ALPHA_PREMULTIPLIED");
    assert_eq!(&bytes[dfd_off + 16..dfd_off + 20], &[0, 0, 0, 0], "texel block 1x1x1x1");
    assert_eq!(bytes[dfd_off + 20] as usize, info.block, "bytesPlane0");
    // samples: channel ids and bit lengths
    let mut seen = Vec::new();
    for s in 0..samples {
        let at = dfd_off + 28 + 16 * s;
        let bit_offset = u16::from_le_bytes([bytes[at], bytes[at + 1]]) as u32;
        let bit_length = bytes[at + 2] as u32 + 1;
        let channel = bytes[at + 3] & 0xf;
        let qualifiers = bytes[at + 3] >> 4;
        if e.format == PixelFormat::E5B9G9R9_UFLOAT_PACK32 {
            // three 9-bit mantissas, each with the shared 5-bit exponent at bit 27
            assert!(matches!((bit_offset, bit_length), (0 | 9 | 18, 9) | (27, 5)), "rgb9e5 sample {s}");
        } else {
            assert_eq!(bit_length, info.bits as u32, "sample {s} bit length");
            assert_eq!(bit_offset, s as u32 * info.bits as u32, "sample {s} bit offset");
            assert_eq!(qualifiers & 0x8 != 0, info.float, "sample {s} float qualifier");
        }
        assert_eq!(&bytes[at + 4..at + 8], &[0, 0, 0, 0], "sample {s} position");
        let (lower, upper) = (u32_at(bytes, at + 8), u32_at(bytes, at + 12));
        if e.format != PixelFormat::E5B9G9R9_UFLOAT_PACK32 {
            // unorm: 0 .. 2^bits - 1; float: -1.0 .. 1.0 as f32 bits
            let expected =
                if info.float { ((-1.0f32).to_bits(), 1.0f32.to_bits()) } else { (0, (1u32 << info.bits) - 1) };
            assert_eq!((lower, upper), expected, "sample {s} lower/upper");
        }
        let alpha = channel == 15;
        if info.srgb && alpha {
            assert_eq!(qualifiers & 0x1, 1, "alpha of an sRGB format is marked linear");
        }
        seen.push(channel);
    }
    seen.dedup();
    seen.sort();
    seen.dedup();
    let expected_channels: &[u8] = match info.channels {
        1 => &[0],
        2 => &[0, 1],
        3 => &[0, 1, 2],
        _ => &[0, 1, 2, 15],
    };
    assert_eq!(seen, expected_channels, "DFD channels");

    // key/value data right after the DFD, sorted by key, values NUL-terminated, entries padded to 4
    assert_eq!(kvd_off, dfd_off + dfd_len, "kvdByteOffset");
    assert_eq!(kvd_off % 4, 0);
    let mut at = kvd_off;
    let mut keys: Vec<Vec<u8>> = Vec::new();
    let mut values = std::collections::HashMap::new();
    while at < kvd_off + kvd_len {
        let len = u32_at(bytes, at) as usize;
        let kv = &bytes[at + 4..at + 4 + len];
        let nul = kv.iter().position(|&c| c == 0).expect("key is NUL-terminated");
        let (key, value) = (kv[..nul].to_vec(), kv[nul + 1..].to_vec());
        assert_eq!(value.last(), Some(&0), "value is NUL-terminated");
        let padded = (4 + len).next_multiple_of(4);
        assert!(bytes[at + 4 + len..at + padded].iter().all(|&b| b == 0), "valuePadding is zero");
        at += padded;
        values.insert(String::from_utf8(key.clone()).unwrap(), value);
        keys.push(key);
    }
    assert_eq!(at, kvd_off + kvd_len, "kvdByteLength covers the padded entries");
    assert!(keys.windows(2).all(|w| w[0] < w[1]), "keys sorted by byte value, no duplicates");
    assert_eq!(values["KTXorientation"], b"rd\0", "KTXorientation");
    let writer = &values["KTXwriter"];
    assert_eq!(writer, format!("texforge {}\0", env!("CARGO_PKG_VERSION")).as_bytes(), "KTXwriter");

    // level index: lengths, alignment, smallest level first, no gaps beyond padding, inside the file
    let align = lcm4(info.block);
    let layers = e.layer_count.max(1) as usize;
    let mut levels = Vec::new();
    for l in 0..n {
        let at = 80 + 24 * l;
        let (off, len, ulen) = (u64_at(bytes, at) as usize, u64_at(bytes, at + 8) as usize, u64_at(bytes, at + 16));
        let (w, h) = (level_size(e.width, l as u32) as usize, level_size(e.height, l as u32) as usize);
        assert_eq!(len, w * h * info.block * e.faces as usize * layers, "level {l} byteLength");
        assert_eq!(ulen as usize, len, "level {l} uncompressedByteLength");
        assert_eq!(off % align, 0, "level {l} offset {off} aligned to lcm({}, 4) = {align}", info.block);
        assert!(off + len <= bytes.len(), "level {l} inside the file");
        levels.push((off, len));
    }
    let mut expected_off = (kvd_off + kvd_len).next_multiple_of(align);
    assert!(bytes[kvd_off + kvd_len..expected_off].iter().all(|&b| b == 0), "mip padding is zero");
    for l in (0..n).rev() {
        let (off, len) = levels[l];
        assert_eq!(off, expected_off, "level {l} follows level {} with only lcm padding", l + 1);
        let next = (off + len).next_multiple_of(align);
        if l > 0 {
            assert!(bytes[off + len..next].iter().all(|&b| b == 0), "mip padding is zero");
        }
        expected_off = next;
    }
    assert_eq!(levels[0].0 + levels[0].1, bytes.len(), "level 0 (the largest) is last in the file");
    if n > 1 {
        assert!(levels.windows(2).all(|w| w[1].0 < w[0].0), "levels stored smallest first");
    }

    // and the ktx2 crate parses the same DFD, matching the format
    let reader = ktx2::Reader::new(bytes).expect("ktx2 crate reads the file");
    let basic = reader.basic_dfd().expect("basic DFD");
    let (built, type_size) =
        ktx2::dfd::Basic::from_format_with(ktx2::Format::new(info.vk).unwrap(), e.premultiplied, None, None, None)
            .unwrap();
    assert_eq!(basic, &built, "DFD is the crate builder's for the format");
    assert_eq!(type_size, info.type_size);
    assert_eq!(
        reader.transfer_function(),
        Some(if info.srgb { ktx2::TransferFunction::SRGB } else { ktx2::TransferFunction::Linear })
    );
    assert_eq!(reader.is_alpha_premultiplied(), Some(e.premultiplied));
    assert_eq!(reader.writer(), Some(format!("texforge {}\0", env!("CARGO_PKG_VERSION")).as_str()));
    levels
}

fn expect_for(f: PixelFormat, t: &Texture) -> Expect {
    let base = t.base();
    Expect {
        format: f,
        width: base.width(),
        height: base.height(),
        faces: t.faces,
        layer_count: if t.is_array { t.layers } else { 0 },
        levels: t.levels.len() as u32,
        premultiplied: false,
    }
}

fn write(t: &Texture, f: PixelFormat) -> Vec<u8> {
    io::encode(t, Encoding::Ktx2(f)).unwrap_or_else(|e| panic!("{f:?}: {e}"))
}

fn read(bytes: &[u8]) -> Loaded {
    tfk_read("test.ktx2", bytes, &ReadOptions::default()).unwrap()
}

/// Write, check the rules and the stored bytes, read back through the crate and
/// through ours (identical texture), write again (identical bytes).
fn full_round_trip(f: PixelFormat, t: &Texture, stored: &[Vec<u8>]) {
    let bytes = write(t, f);
    let levels = check_spec(&bytes, &expect_for(f, t));
    for (l, (off, len)) in levels.iter().enumerate() {
        assert!(bytes[*off..off + len] == stored[l][..], "{f:?} level {l}: stored bytes");
    }
    let reader = ktx2::Reader::new(&bytes[..]).unwrap();
    let h = reader.header();
    assert_eq!((h.pixel_width, h.pixel_height, h.face_count), (t.base().width(), t.base().height(), t.faces));
    assert_eq!(h.layer_count, if t.is_array { t.layers } else { 0 });
    let crate_levels: Vec<&[u8]> = reader.levels().map(|l| l.data).collect();
    assert_eq!(crate_levels.len(), stored.len());
    for (l, data) in crate_levels.iter().enumerate() {
        assert!(*data == &stored[l][..], "{f:?} level {l} through the ktx2 crate");
    }
    let loaded = read(&bytes);
    assert_eq!(&loaded.texture, t, "{f:?}: our reader gives the written texture back");
    let info = fmt(f);
    assert_eq!(loaded.source.encoding, format!("{f:?}"));
    assert_eq!(loaded.source.bits_per_channel, info.bits);
    assert_eq!(loaded.source.float, info.float);
    assert_eq!(loaded.source.color_space, if info.srgb { ColorSpace::Srgb } else { ColorSpace::Linear });
    // bit-exact f32 too (== would let -0.0 pass for 0.0)
    for (a, b) in loaded.texture.images().zip(t.images()) {
        assert!(a.data().iter().zip(b.data()).all(|(x, y)| x.to_bits() == y.to_bits()), "{f:?} f32 bits");
    }
    assert!(write(&loaded.texture, f) == bytes, "{f:?}: write(read(file)) == file");
}

// ---------------------------------------------------------------------------
// Tests

#[test]
fn format_table_matches_the_ktx2_crate() {
    for f in uncompressed() {
        let info = fmt(f);
        assert_eq!(f.vk_value(), info.vk, "{f:?}");
        assert_eq!(format!("{:?}", ktx2::Format::new(info.vk).unwrap()), format!("{f:?}"));
        assert_eq!(f.texel_block_size(), info.block);
        assert_eq!(f.level_alignment(), lcm4(info.block));
        assert_eq!(f.channels(), info.channels);
    }
}

#[test]
fn every_format_round_trips_exactly_single_level() {
    for (i, f) in uncompressed().enumerate() {
        let (t, stored) = make_texture(f, (23, 11), 1, 1, 1, false, 100 + i as u64);
        full_round_trip(f, &t, &stored);
    }
}

#[test]
fn mip_chain_37x20_every_format() {
    assert_eq!(full_chain_len(37, 20), 6);
    for (i, f) in uncompressed().enumerate() {
        let (t, stored) = make_texture(f, (37, 20), 6, 1, 1, false, 200 + i as u64);
        let sizes: Vec<_> = t.levels.as_slice().iter().map(|l| (l[0].width(), l[0].height())).collect();
        assert_eq!(sizes, [(37, 20), (18, 10), (9, 5), (4, 2), (2, 1), (1, 1)]);
        full_round_trip(f, &t, &stored);
    }
}

#[test]
fn cube_map_with_mips_every_format() {
    for (i, f) in uncompressed().enumerate() {
        let (t, stored) = make_texture(f, (8, 8), 4, 6, 1, false, 300 + i as u64);
        full_round_trip(f, &t, &stored);
        let loaded = read(&write(&t, f));
        assert!(loaded.texture.is_cube());
    }
}

#[test]
fn array_of_3_layers_every_format() {
    for (i, f) in uncompressed().enumerate() {
        // with mips, and a single-level one
        let (t, stored) = make_texture(f, (11, 6), 3, 1, 3, true, 400 + i as u64);
        full_round_trip(f, &t, &stored);
        let (t, stored) = make_texture(f, (5, 9), 1, 1, 3, true, 500 + i as u64);
        full_round_trip(f, &t, &stored);
    }
    // an array of one layer stays an array (layerCount 1), and a cube-map array works
    let (t, stored) = make_texture(PixelFormat::R8_UNORM, (4, 4), 1, 1, 1, true, 7);
    full_round_trip(PixelFormat::R8_UNORM, &t, &stored);
    let (t, stored) = make_texture(PixelFormat::R16G16B16A16_SFLOAT, (4, 4), 3, 6, 2, true, 8);
    full_round_trip(PixelFormat::R16G16B16A16_SFLOAT, &t, &stored);
}

#[test]
fn every_finite_half_value_round_trips() {
    // 65536 - 2048 non-finite patterns = 63488 = 256 x 248
    let bytes: Vec<u8> = (0..=u16::MAX).filter(|h| (h >> 10) & 0x1f != 0x1f).flat_map(|h| h.to_le_bytes()).collect();
    let img = image_from_bytes(PixelFormat::R16_SFLOAT, 256, 248, &bytes);
    full_round_trip(PixelFormat::R16_SFLOAT, &Texture::single(img), &[bytes]);
}

#[test]
fn every_8bit_code_round_trips_in_every_8bit_format() {
    use PixelFormat::*;
    for f in [R8_UNORM, R8G8_UNORM, R8G8B8_UNORM, R8G8B8A8_UNORM, R8_SRGB, R8G8B8_SRGB, R8G8B8A8_SRGB] {
        let c = fmt(f).channels;
        // texel t holds code (t + 85 k) % 256 in channel k: every code in every channel
        let bytes: Vec<u8> = (0..256u32).flat_map(|t| (0..c as u32).map(move |k| ((t + 85 * k) % 256) as u8)).collect();
        let img = image_from_bytes(f, 16, 16, &bytes);
        full_round_trip(f, &Texture::single(img), &[bytes]);
    }
}

#[test]
fn encoding_from_linear_values() {
    use PixelFormat::*;
    let img = Image::from_vec(3, 1, 4, vec![0.5, 0.0, 1.0, 0.5, 0.214, -1.0, 2.0, 0.2, f32::NAN, 0.001, 0.9, 1.0]);
    let data = |f| {
        let t = Texture::single(img.clone());
        let bytes = write(&t, f);
        let levels = check_spec(&bytes, &expect_for(f, &t));
        bytes[levels[0].0..].to_vec()
    };
    // sRGB: 0.5 linear -> 0.7354 -> 187.5 -> 188; alpha stays linear: 0.5 -> 127.5 -> 128
    assert_eq!(&data(R8G8B8A8_SRGB)[..4], &[188, 0, 255, 128]);
    // clamping and NaN -> 0 in unorm; 0.2 alpha -> 51
    assert_eq!(&data(R8G8B8A8_UNORM)[4..8], &[55, 0, 255, 51]);
    assert_eq!(data(R8G8B8A8_UNORM)[8], 0);
    let u16s: Vec<u16> = data(R16G16B16A16_UNORM).chunks(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect();
    assert_eq!(&u16s[..4], &[32768, 0, 65535, 32768]);
    // half saturates finite values, keeps the rest rounded to nearest
    let big = Image::from_vec(2, 1, 1, vec![1e9, -7e4]);
    let bytes = write(&Texture::single(big.clone()), R16_SFLOAT);
    let off = check_spec(&bytes, &expect_for(R16_SFLOAT, &Texture::single(big)))[0].0;
    assert_eq!(&bytes[off..off + 4], &[0xff, 0x7b, 0xff, 0xfb], "+-65504, not Inf");
}

#[test]
fn rgb9e5_matches_the_reference_encoder_and_decoder() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut values: Vec<f32> = vec![
        0.0,
        -0.0,
        -1.0,
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        65408.0,
        65535.0,
        1e-9,
        2f32.powi(-24),
        2f32.powi(-25),
        1.0,
        (511.75f64 / 256.0) as f32,
        (511.5f64 / 256.0) as f32,
        (511.49f64 / 256.0) as f32,
    ];
    for _ in 0..3000 {
        // log-uniform over 2^-30 .. 2^17, both signs now and then
        let e = (rng.next() % 48) as i32 - 30;
        let m = 1.0 + (rng.next() % 1_000_000) as f32 / 1_000_000.0;
        let s = if rng.next().is_multiple_of(10) { -1.0 } else { 1.0 };
        values.push(s * m * 2f32.powi(e));
    }
    let texels: Vec<[f32; 3]> = values.chunks(3).filter(|c| c.len() == 3).map(|c| [c[0], c[1], c[2]]).collect();
    for rgb in &texels {
        assert_eq!(io::encode_rgb9e5(*rgb), rgb9e5_reference(*rgb), "{rgb:?}");
    }
    // and on arbitrary f32 bit patterns (NaN, Inf, subnormals, negatives), and
    // on values within 2^-16 .. 2^17 from random mantissa bits
    for _ in 0..100_000 {
        let r = rng.next();
        let raw = [r as u32, (r >> 32) as u32, rng.next() as u32].map(f32::from_bits);
        assert_eq!(io::encode_rgb9e5(raw), rgb9e5_reference(raw), "{raw:?}");
        let near = [0, 1, 2]
            .map(|k| f32::from_bits((((r >> (8 * k)) % 33) as u32 + 111) << 23 | (rng.next() as u32 & 0x7f_ffff)));
        assert_eq!(io::encode_rgb9e5(near), rgb9e5_reference(near), "{near:?}");
    }
    // through a file: stored codes are the reference's, read values are the spec decode
    let w = texels.len() as u32;
    let img = Image::from_vec(w, 1, 3, texels.iter().flatten().copied().collect());
    let t = Texture::single(img);
    let bytes = write(&t, PixelFormat::E5B9G9R9_UFLOAT_PACK32);
    let off = check_spec(&bytes, &expect_for(PixelFormat::E5B9G9R9_UFLOAT_PACK32, &t))[0].0;
    let loaded = tfk_read("t.ktx2", &bytes, &ReadOptions::default()).unwrap();
    for (i, rgb) in texels.iter().enumerate() {
        let code = u32_at(&bytes, off + 4 * i);
        assert_eq!(code, rgb9e5_reference(*rgb));
        let read = loaded.texture.base().texel(i as u32, 0);
        let spec = rgb9e5_to_f64(code);
        for k in 0..3 {
            assert_eq!(read[k] as f64, spec[k], "texel {i} channel {k}");
            // and the error is at most half a step of the shared exponent
            let v = rgb[k] as f64;
            let clamped = if v.is_nan() { 0.0 } else { v.clamp(0.0, 65408.0) };
            let step = 2f64.powi((code >> 27) as i32 - 24);
            assert!((spec[k] - clamped).abs() <= step / 2.0, "texel {i} channel {k}: {} vs {v}", spec[k]);
        }
    }
}

#[test]
fn channel_counts_are_converted() {
    use PixelFormat::*;
    let rgb = Image::from_vec(1, 1, 3, vec![1.0, 0.0, 0.0]);
    let bytes = write(&Texture::single(rgb.clone()), R8G8B8A8_UNORM);
    let off = check_spec(&bytes, &expect_for(R8G8B8A8_UNORM, &Texture::single(rgb.clone())))[0].0;
    assert_eq!(&bytes[off..off + 4], &[255, 0, 0, 255], "opaque alpha added");
    let bytes = write(&Texture::single(rgb.clone()), R8_UNORM);
    let off = check_spec(&bytes, &expect_for(R8_UNORM, &Texture::single(rgb)))[0].0;
    assert_eq!(bytes[off], (0.2126f64 * 255.0).round() as u8, "Rec. 709 luminance");
    let gray = Image::from_vec(1, 1, 1, vec![0.5]);
    let loaded = read(&write(&Texture::single(gray), R32G32B32A32_SFLOAT));
    assert_eq!(loaded.texture.base().data(), &[0.5, 0.5, 0.5, 1.0]);
}

#[test]
fn premultiplied_alpha_sets_the_dfd_flag() {
    let (mut t, _) = make_texture(PixelFormat::R8G8B8A8_UNORM, (4, 4), 3, 1, 1, false, 9);
    for img in t.images_mut() {
        img.alpha = AlphaMode::Premultiplied;
    }
    for f in [PixelFormat::R8G8B8A8_UNORM, PixelFormat::R8G8B8A8_SRGB, PixelFormat::R16G16B16A16_SFLOAT] {
        let bytes = write(&t, f);
        check_spec(&bytes, &Expect { premultiplied: true, ..expect_for(f, &t) });
        let loaded = read(&bytes);
        assert!(loaded.texture.images().all(|i| i.alpha == AlphaMode::Premultiplied));
    }
    // straight alpha: flag clear, read back straight
    let (t, _) = make_texture(PixelFormat::R8G8B8A8_UNORM, (4, 4), 1, 1, 1, false, 10);
    let loaded = read(&write(&t, PixelFormat::R8G8B8A8_UNORM));
    assert_eq!(loaded.texture.base().alpha, AlphaMode::Straight);
}

fn write_err(t: &Texture, f: PixelFormat) -> Error {
    io::encode(t, Encoding::Ktx2(f)).expect_err("must be refused")
}

#[test]
fn writer_refuses_what_ktx2_cannot_hold() {
    let img = |w, h| Image::new(w, h, 4);
    let f = PixelFormat::R8G8B8A8_UNORM;
    // rip levels: name OpenEXR
    let rip = Texture {
        faces: 1,
        layers: 1,
        is_array: false,
        levels: Levels::Rip { x_count: 2, y_count: 1, levels: vec![vec![img(4, 4)], vec![img(2, 4)]] },
    };
    let e = write_err(&rip, f);
    assert!(matches!(e.cause(), Error::Unsupported { .. }), "{e}");
    assert!(e.to_string().contains("OpenEXR") && e.path().is_none(), "{e}");
    // the encoder names no file; writing one names it
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.ktx2");
    let e = io::write(&bad, &rip, Encoding::Ktx2(f)).expect_err("must be refused");
    assert!(e.to_string().starts_with(&format!("{}: ", bad.display())) && e.to_string().contains("OpenEXR"), "{e}");
    assert!(!bad.exists());
    // a non-square cube
    let cube = Texture { faces: 6, layers: 1, is_array: false, levels: Levels::Singular(vec![img(4, 2); 6]) };
    assert!(write_err(&cube, f).to_string().contains("square"));
    // a level of the wrong size (must be max(1, n >> l))
    let t = Texture::mip(vec![img(8, 6), img(4, 3), img(3, 1)]);
    assert!(write_err(&t, f).to_string().contains("expected 2x1"), "{}", write_err(&t, f));
    // images of one level of different sizes
    let t = Texture { faces: 1, layers: 2, is_array: true, levels: Levels::Singular(vec![img(4, 4), img(4, 2)]) };
    assert!(write_err(&t, f).to_string().contains("layer 1"));
    // the wrong number of images in a level
    let t = Texture { faces: 6, layers: 1, is_array: false, levels: Levels::Singular(vec![img(4, 4); 5]) };
    assert!(write_err(&t, f).to_string().contains("holds 5 images"));
    // more levels than a chain has
    let t = Texture::mip(vec![img(2, 2), img(1, 1), img(1, 1)]);
    assert!(write_err(&t, f).to_string().contains("at most 2"));
    // faces other than 1 or 6
    let t = Texture { faces: 2, layers: 1, is_array: false, levels: Levels::Singular(vec![img(4, 4); 2]) };
    assert!(write_err(&t, f).to_string().contains("6"));
    // zero-sized
    assert!(write_err(&Texture::single(img(0, 4)), f).to_string().contains("zero"));
}

/// A valid file with header field at `at` overwritten.
fn patched(bytes: &[u8], at: usize, v: u32) -> Vec<u8> {
    let mut b = bytes.to_vec();
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
    b
}

#[test]
fn reader_refuses_bad_files_with_errors() {
    let (t, _) = make_texture(PixelFormat::R8G8B8A8_SRGB, (6, 6), 3, 6, 1, false, 11);
    let good = write(&t, PixelFormat::R8G8B8A8_SRGB);
    let opts = ReadOptions::default();
    let err = |b: &[u8]| tfk_read("in.ktx2", b, &opts).expect_err("refused");
    // supercompressed with ZLIB (3), which texforge does not read, with the vkFormat named
    let e = err(&patched(&good, 44, 3));
    assert!(matches!(e.cause(), Error::Unsupported { .. }) && e.to_string().contains("supercompression"), "{e}");
    // flagged Zstandard (2) over levels that are not Zstandard frames: a decode error
    let e = err(&patched(&good, 44, 2));
    assert!(matches!(e.cause(), Error::Decode { .. }) && e.to_string().contains("Zstandard"), "{e}");
    // a block format texforge does not decode, EAC_R11_UNORM_BLOCK (153); unknown (1000), undefined (0)
    let e = err(&patched(&good, 12, 153));
    assert!(matches!(e.cause(), Error::Unsupported { .. }) && e.to_string().contains("EAC_R11_UNORM_BLOCK"), "{e}");
    assert!(e.to_string().contains("block-compressed"), "{e}");
    // one it does, BC7_SRGB_BLOCK (146), over levels of RGBA8's sizes: a decode error, not a misread
    let e = err(&patched(&good, 12, 146));
    assert!(matches!(e.cause(), Error::Decode { .. }), "{e}");
    assert!(err(&patched(&good, 12, 1000)).to_string().contains("1000"));
    assert!(err(&patched(&good, 12, 0)).to_string().contains("UNDEFINED"));
    // 3D
    assert!(matches!(err(&patched(&good, 28, 2)).into_cause(), Error::Unsupported { .. }));
    // corrupt header fields: decode errors
    for (at, v) in [(16, 3), (20, 0), (20, 7), (24, 5), (36, 0), (36, 3), (40, 9), (48, 1 << 30), (52, 2)] {
        let e = err(&patched(&good, at, v));
        assert!(matches!(e.cause(), Error::Decode { .. }), "field at {at} = {v}: {e}");
        assert!(e.to_string().starts_with("in.ktx2: "), "{e}");
    }
    // a level index that points outside the file or at the wrong length
    let e = err(&patched(&good, 80 + 8, 4));
    assert!(matches!(e.cause(), Error::Decode { .. }), "{e}");
    // truncated anywhere
    for n in [0, 11, 79, 100, good.len() / 2, good.len() - 1] {
        assert!(matches!(err(&good[..n]).into_cause(), Error::Decode { .. }), "prefix {n}");
    }
    // the file itself is fine
    assert!(tfk_read("in.ktx2", &good, &opts).is_ok());
}

#[test]
fn reader_checks_limits_before_decoding() {
    let (t, _) = make_texture(PixelFormat::R8_UNORM, (64, 32), 7, 1, 3, true, 12);
    let bytes = write(&t, PixelFormat::R8_UNORM);
    // decoded: 3 layers x (64x32 + 32x16 + ... + 1x1) texels x 1 channel x 4 bytes
    let texels: u64 = (0..7).map(|l| (level_size(64, l) * level_size(32, l)) as u64).sum();
    let total = 3 * texels * 4;
    let mut opts = ReadOptions::default();
    opts.limits.max_bytes = total - 1;
    let e = tfk_read("in.ktx2", &bytes, &opts).expect_err("over the limit");
    assert!(matches!(e.cause(), Error::Limits { .. }), "{e}");
    opts.limits.max_bytes = total;
    assert!(tfk_read("in.ktx2", &bytes, &opts).is_ok());
    opts.limits.max_side = 63;
    assert!(matches!(tfk_read("in.ktx2", &bytes, &opts).map_err(Error::into_cause), Err(Error::Limits { .. })));
}

#[test]
fn srgb_override_on_read() {
    // --color linear on an sRGB file reads the codes as linear values, --color srgb on UNORM the reverse
    let (t, stored) = make_texture(PixelFormat::R8G8B8A8_SRGB, (4, 4), 1, 1, 1, false, 13);
    let bytes = write(&t, PixelFormat::R8G8B8A8_SRGB);
    let opts = ReadOptions { assume: Some(ColorSpace::Linear), ..Default::default() };
    let loaded = tfk_read("in.ktx2", &bytes, &opts).unwrap();
    assert_eq!(loaded.source.color_space, ColorSpace::Linear);
    let codes: Vec<f32> = stored[0].iter().map(|&c| c as f32 / 255.0).collect();
    assert_eq!(loaded.texture.base().data(), &codes[..]);
}

#[test]
fn orientation_other_than_rd_is_flipped_on_read() {
    let img = Image::from_fn(3, 2, 1, |x, y, _| (10 * y + x) as f32 / 255.0);
    let t = Texture::single(img.clone());
    let bytes = write(&t, PixelFormat::R8_UNORM);
    let at = bytes.windows(17).position(|w| w == b"KTXorientation\0rd").unwrap() + 15;
    for (value, expect) in
        [(b"rd", [0, 1, 2, 10, 11, 12]), (b"ru", [10, 11, 12, 0, 1, 2]), (b"lu", [12, 11, 10, 2, 1, 0])]
    {
        let mut b = bytes.clone();
        b[at..at + 2].copy_from_slice(value);
        let loaded = read(&b);
        let codes: Vec<u32> = loaded.texture.base().data().iter().map(|v| (v * 255.0).round() as u32).collect();
        assert_eq!(codes, expect, "KTXorientation {}", String::from_utf8_lossy(value));
    }
}
