//! OpenEXR writer and reader: exact round trips (float bit patterns, every
//! finite half), channel layouts, mip and rip levels, alpha premultiplication,
//! files with several layers written by the exr crate directly, limits, and
//! bad input through the real binary.

use std::path::{Path, PathBuf};
use std::process::Command;

use exr::prelude as x;
use texforge::Error;
use texforge::error::ResultExt;
use texforge::image::{AlphaMode, ColorSpace, Image, Levels, Semantic, Texture};
use texforge::io::{self, Encoding, Limits, Loaded, NonFinite, ReadOptions};

/// Our OpenEXR reader on bytes in memory, the path added the way `io::read` adds it.
fn exr_read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> texforge::error::Result<Loaded> {
    io::Reader::new(std::io::Cursor::new(bytes)).with_format(io::FileFormat::Exr).read(opts).at(path)
}

fn allow() -> ReadOptions {
    ReadOptions { nonfinite: NonFinite::Allow, ..ReadOptions::default() }
}

fn write_read(dir: &Path, name: &str, texture: &Texture, half: bool) -> Loaded {
    let path = dir.join(name);
    io::write(&path, texture, Encoding::Exr { half }).unwrap();
    io::read(&path, &allow()).unwrap()
}

fn bits(img: &Image) -> Vec<u32> {
    img.data().iter().map(|v| v.to_bits()).collect()
}

/// f32 values that stress the format: signs, zero signs, denormals, extremes.
const FLOAT_SPECIALS: [u32; 16] = [
    0x0000_0000, // +0
    0x8000_0000, // -0
    0x0000_0001, // smallest denormal
    0x8000_0001,
    0x007f_ffff, // largest denormal
    0x0080_0000, // smallest normal
    0x7f7f_ffff, // f32::MAX
    0xff7f_ffff, // f32::MIN
    0x3f80_0000, // 1
    0xbf80_0001, // just below -1
    0x4049_0fdb, // pi
    0x7149_f2ca, // 1e30
    0x8c0f_b6c8, // -1.1e-31 or so
    0x3dcc_cccd, // 0.1
    0x477f_e100, // 65505 (not a half)
    0x3eaa_aaab, // 1/3
];

fn float_image(w: u32, h: u32, c: u8, seed: u32) -> Image {
    Image::from_fn(w, h, c, |x, y, ch| {
        let i = (y * w + x) as usize * c as usize + ch;
        if i < FLOAT_SPECIALS.len() * 2 {
            f32::from_bits(FLOAT_SPECIALS[(i + seed as usize) % FLOAT_SPECIALS.len()])
        } else {
            // a hash of the position: full 32-bit patterns, non-finite ones replaced
            let mut v = (i as u32 ^ seed).wrapping_mul(0x9E37_79B9);
            v ^= v >> 15;
            v = v.wrapping_mul(0x85EB_CA6B);
            let f = f32::from_bits(v);
            if f.is_finite() { f } else { f32::from_bits(v & 0xBF7F_FFFF) }
        }
    })
}

#[test]
fn float_round_trips_bit_exact_for_every_channel_layout() {
    let dir = tempfile::tempdir().unwrap();
    for c in 1..=4u8 {
        let mut img = float_image(7, 5, c, c as u32);
        if img.has_alpha() {
            // stored as it is: premultiplied is the file's own convention
            img.alpha = AlphaMode::Premultiplied;
        }
        let loaded = write_read(dir.path(), &format!("f{c}.exr"), &Texture::single(img.clone()), false);
        let back = loaded.texture.base();
        assert!(matches!(loaded.texture.levels, Levels::Singular(_)));
        assert_eq!((back.width(), back.height(), back.channels()), (7, 5, c as usize));
        assert_eq!(bits(back), bits(&img), "{c} channels");
        assert_eq!(back.alpha, img.alpha);
        assert_eq!(back.color_space, ColorSpace::Linear);
        assert_eq!(loaded.source.encoding, "float");
        assert_eq!(loaded.source.bits_per_channel, 32);
        assert!(loaded.source.float);
        // OpenEXR is linear by definition: --color srgb does not re-decode it
        let path = dir.path().join(format!("f{c}.exr"));
        let srgb = ReadOptions { assume: Some(ColorSpace::Srgb), ..allow() };
        let again = io::read(&path, &srgb).unwrap();
        assert_eq!(bits(again.texture.base()), bits(&img));
        assert_eq!(
            (again.source.color_space, again.texture.base().color_space),
            (ColorSpace::Linear, ColorSpace::Linear)
        );
    }
}

#[test]
fn channel_names_follow_the_channel_count() {
    let dir = tempfile::tempdir().unwrap();
    let expect: [&[&str]; 4] = [&["Y"], &["A", "Y"], &["B", "G", "R"], &["A", "B", "G", "R"]];
    for c in 1..=4u8 {
        let path = dir.path().join(format!("n{c}.exr"));
        io::write(&path, &Texture::single(Image::new(2, 2, c)), Encoding::Exr { half: true }).unwrap();
        let meta = x::MetaData::read_from_file(&path, false).unwrap();
        let names: Vec<String> = meta.headers[0].channels.list.iter().map(|ch| ch.name.to_string()).collect();
        assert_eq!(names, expect[c as usize - 1]);
        assert!(meta.headers[0].channels.list.iter().all(|ch| ch.sample_type == x::SampleType::F16));
    }
}

#[test]
fn every_finite_half_round_trips_exactly() {
    let dir = tempfile::tempdir().unwrap();
    // all 63488 finite half bit patterns (exponent 31 is Inf / NaN)
    let finite: Vec<f32> =
        (0..=u16::MAX).map(half::f16::from_bits).filter(|h| h.is_finite()).map(half::f16::to_f32).collect();
    assert_eq!(finite.len(), 63488);
    let img = Image::from_vec(256, 248, 1, finite.clone());
    let loaded = write_read(dir.path(), "all.exr", &Texture::single(img), true);
    assert_eq!(loaded.source.encoding, "half");
    assert_eq!(loaded.source.bits_per_channel, 16);
    assert_eq!(bits(loaded.texture.base()), finite.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
    // and in the other layouts (premultiplied so no value changes)
    for c in 2..=4u8 {
        let n = 31 * 17 * c as usize;
        let mut img = Image::from_vec(31, 17, c, finite[1000..1000 + n].to_vec());
        img.alpha = if img.has_alpha() { AlphaMode::Premultiplied } else { AlphaMode::None };
        let loaded = write_read(dir.path(), &format!("h{c}.exr"), &Texture::single(img.clone()), true);
        assert_eq!(bits(loaded.texture.base()), bits(&img), "{c} channels");
    }
}

#[test]
fn half_saturates_finite_values_and_rounds_to_nearest_even() {
    let dir = tempfile::tempdir().unwrap();
    let input = [70000.0, -1e9, f32::MAX, 65519.0, 65520.0, 1.0 + 1.0 / 2048.0, 1.0 + 3.0 / 2048.0, f32::INFINITY];
    // 1 + 2^-11 is halfway between 1 and 1 + 2^-10: ties to the even mantissa (1);
    // 1 + 3 * 2^-11 ties to 1 + 2 * 2^-10
    let expect = [65504.0, -65504.0, 65504.0, 65504.0, 65504.0, 1.0, 1.0 + 2.0 / 1024.0, f32::INFINITY];
    let img = Image::from_vec(8, 1, 1, input.to_vec());
    let loaded = write_read(dir.path(), "sat.exr", &Texture::single(img), true);
    assert_eq!(loaded.texture.base().data(), expect);
}

#[test]
fn straight_alpha_is_stored_premultiplied() {
    let dir = tempfile::tempdir().unwrap();
    // colours that are half values, alphas 1 and powers of two: every product is exact
    let alphas = [1.0f32, 0.5, 0.25, 0.125, 0.0];
    let colours = [0.75f32, 1.5, -2.0, 0.3125, 1024.0, 0.0078125];
    let mut img =
        Image::from_fn(6, 5, 4, |x, y, c| if c == 3 { alphas[y as usize] } else { colours[(x as usize + c) % 6] });
    img.alpha = AlphaMode::Straight;
    for half in [false, true] {
        let loaded = write_read(dir.path(), &format!("a{half}.exr"), &Texture::single(img.clone()), half);
        let back = loaded.texture.base();
        assert_eq!(back.alpha, AlphaMode::Premultiplied);
        for y in 0..5 {
            for x in 0..6 {
                let (s, p) = (img.texel(x, y), back.texel(x, y));
                let a = s[3];
                assert_eq!(p[3], a);
                for c in 0..3 {
                    assert_eq!(p[c] as f64, s[c] as f64 * a as f64, "stored premultiplied at ({x},{y})");
                    if a > 0.0 {
                        assert_eq!((p[c] / a).to_bits(), s[c].to_bits(), "straight again at ({x},{y})");
                    }
                }
            }
        }
    }
    // any alpha, float: the stored colour is the product rounded once to f32
    let mut img = Image::from_fn(9, 3, 2, |x, y, c| if c == 1 { 0.1 * (x + 1) as f32 } else { 0.37 + y as f32 });
    img.alpha = AlphaMode::Straight;
    let loaded = write_read(dir.path(), "ya.exr", &Texture::single(img.clone()), false);
    for (s, p) in img.data().chunks(2).zip(loaded.texture.base().data().chunks(2)) {
        assert_eq!(p[0], (s[0] as f64 * s[1] as f64) as f32);
        assert_eq!(p[1], s[1]);
    }
}

/// A texel value that says which level and channel it belongs to, exact in half.
fn level_value(level: usize, x: u32, y: u32, c: usize) -> f32 {
    // at most ~140: quarter steps and the eighth of the channel stay exact in half
    (level * 13 + (y as usize * 37 + x as usize) % 180) as f32 * 0.25 + c as f32 * 0.125 - 7.0
}

/// Where two textures differ, in a line (their Debug output is huge).
fn first_difference(a: &Texture, b: &Texture) -> String {
    let (la, lb) = (a.levels.as_slice(), b.levels.as_slice());
    if la.len() != lb.len() {
        return format!("{} levels vs {}", la.len(), lb.len());
    }
    for (l, (ia, ib)) in la.iter().zip(lb).enumerate() {
        let (ia, ib) = (&ia[0], &ib[0]);
        if (ia.width(), ia.height(), ia.channels()) != (ib.width(), ib.height(), ib.channels()) {
            return format!(
                "level {l}: {}x{}x{} vs {}x{}x{}",
                ia.width(),
                ia.height(),
                ia.channels(),
                ib.width(),
                ib.height(),
                ib.channels()
            );
        }
        if let Some(i) = (0..ia.data().len()).find(|&i| ia.data()[i].to_bits() != ib.data()[i].to_bits()) {
            return format!("level {l} value {i}: {} vs {}", ia.data()[i], ib.data()[i]);
        }
        if (ia.alpha, ia.semantic, ia.color_space) != (ib.alpha, ib.semantic, ib.color_space) {
            return format!("level {l} metadata");
        }
    }
    "structure".into()
}

#[test]
fn mip_chain_of_an_odd_size_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let sizes = [(37, 20), (18, 10), (9, 5), (4, 2), (2, 1), (1, 1)];
    for c in [1u8, 3, 4] {
        let levels: Vec<Image> = sizes
            .iter()
            .enumerate()
            .map(|(l, &(w, h))| {
                let mut img = Image::from_fn(w, h, c, |x, y, ch| level_value(l, x, y, ch));
                if img.has_alpha() {
                    img.alpha = AlphaMode::Premultiplied;
                }
                img
            })
            .collect();
        let texture = Texture::mip(levels);
        for half in [false, true] {
            let path = dir.path().join(format!("mip{c}{half}.exr"));
            io::write(&path, &texture, Encoding::Exr { half }).unwrap();
            let meta = x::MetaData::read_from_file(&path, false).unwrap();
            let exr::meta::BlockDescription::Tiles(tiles) = meta.headers[0].blocks else {
                panic!("mip maps are tiled")
            };
            assert_eq!(tiles.level_mode, exr::meta::attribute::LevelMode::MipMap);
            assert_eq!(tiles.rounding_mode, exr::math::RoundingMode::Down);
            let loaded = io::read(&path, &allow()).unwrap();
            assert!(
                loaded.texture == texture,
                "{c} channels, half {half}: {}",
                first_difference(&loaded.texture, &texture)
            );
        }
    }
}

#[test]
fn rip_levels_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (37u32, 20u32);
    let (nx, ny) = (6usize, 5usize); // 37 -> 18 9 4 2 1; 20 -> 10 5 2 1
    let mut levels = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (lw, lh) = ((w >> i).max(1), (h >> j).max(1));
            let img = Image::from_fn(lw, lh, 3, |x, y, c| level_value(j * nx + i, x, y, c));
            levels.push(vec![img]);
        }
    }
    let texture =
        Texture { faces: 1, layers: 1, is_array: false, levels: Levels::Rip { x_count: nx, y_count: ny, levels } };
    let path = dir.path().join("rip.exr");
    io::write(&path, &texture, Encoding::Exr { half: true }).unwrap();
    let meta = x::MetaData::read_from_file(&path, false).unwrap();
    let exr::meta::BlockDescription::Tiles(tiles) = meta.headers[0].blocks else { panic!("rip maps are tiled") };
    assert_eq!(
        (tiles.level_mode, tiles.rounding_mode),
        (exr::meta::attribute::LevelMode::RipMap, exr::math::RoundingMode::Down)
    );
    let loaded = io::read(&path, &allow()).unwrap();
    let Levels::Rip { x_count, y_count, levels: back } = &loaded.texture.levels else { panic!("not a rip map") };
    assert_eq!((*x_count, *y_count), (nx, ny));
    for j in 0..ny {
        for i in 0..nx {
            let img = &back[j * nx + i][0];
            assert_eq!((img.width(), img.height()), ((w >> i).max(1), (h >> j).max(1)), "level ({i}, {j})");
        }
    }
    assert!(loaded.texture == texture, "{}", first_difference(&loaded.texture, &texture));
}

#[test]
fn writer_refuses_what_openexr_cannot_hold() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bad.exr");
    let img = Image::new(8, 8, 4);
    let cube = Texture { faces: 6, layers: 1, is_array: false, levels: Levels::Singular(vec![img.clone(); 6]) };
    let err = io::write(&out, &cube, Encoding::Exr { half: true }).unwrap_err();
    assert!(matches!(err.cause(), Error::Unsupported { .. }) && err.to_string().contains("KTX2"), "{err}");
    let array = Texture { faces: 1, layers: 3, is_array: true, levels: Levels::Singular(vec![img.clone(); 3]) };
    let err = io::write(&out, &array, Encoding::Exr { half: true }).unwrap_err();
    assert!(err.to_string().contains("KTX2"), "{err}");
    // a partial chain: OpenEXR MIPMAP needs all 4 levels of 8x8
    let partial = Texture::mip(vec![Image::new(8, 8, 1), Image::new(4, 4, 1)]);
    let err = io::write(&out, &partial, Encoding::Exr { half: true }).unwrap_err();
    assert!(err.to_string().contains("full chain (4 levels"), "{err}");
    // a level of the wrong size (rounded up)
    let wrong = Texture::mip(vec![Image::new(5, 3, 1), Image::new(3, 2, 1), Image::new(1, 1, 1)]);
    let err = io::write(&out, &wrong, Encoding::Exr { half: true }).unwrap_err();
    assert!(err.to_string().contains("level 1 is 3x2, expected 2x1"), "{err}");
    let rip = Texture {
        faces: 1,
        layers: 1,
        is_array: false,
        levels: Levels::Rip { x_count: 1, y_count: 1, levels: vec![vec![Image::new(4, 4, 1)]] },
    };
    let err = io::write(&out, &rip, Encoding::Exr { half: true }).unwrap_err();
    assert!(err.to_string().contains("3 x 3 levels"), "{err}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "no file left behind");
}

#[test]
fn output_is_deterministic() {
    let dir = tempfile::tempdir().unwrap();
    let sizes = [(40u32, 33u32), (20, 16), (10, 8), (5, 4), (2, 2), (1, 1)];
    let texture = Texture::mip(
        sizes
            .iter()
            .enumerate()
            .map(|(l, &(w, h))| Image::from_fn(w, h, 3, |x, y, c| level_value(l, x, y, c)))
            .collect(),
    );
    let (a, b) = (dir.path().join("a.exr"), dir.path().join("b.exr"));
    io::write(&a, &texture, Encoding::Exr { half: false }).unwrap();
    // one thread takes the exr crate's sequential path: the same bytes
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    one.install(|| io::write(&b, &texture, Encoding::Exr { half: false })).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let read_one = one.install(|| io::read(&a, &allow())).unwrap();
    assert!(read_one.texture == io::read(&a, &allow()).unwrap().texture);
    assert!(read_one.texture == texture);
}

// ---------------------------------------------------------------------------
// files written by the exr crate directly
// ---------------------------------------------------------------------------

fn f32s(n: usize, base: f32) -> x::FlatSamples {
    x::FlatSamples::F32((0..n).map(|i| base + i as f32).collect())
}

fn layer(
    name: Option<&str>,
    size: (usize, usize),
    channels: Vec<(&str, x::FlatSamples)>,
) -> x::Layer<x::AnyChannels<x::FlatSamples>> {
    let attributes = match name {
        Some(n) => x::LayerAttributes::named(n),
        None => x::LayerAttributes::default(),
    };
    let list = channels.into_iter().map(|(n, s)| x::AnyChannel::new(n, s)).collect();
    x::Layer::new(size, attributes, x::Encoding::SMALL_LOSSLESS, x::AnyChannels::sort(list))
}

fn write_layers(path: &Path, layers: Vec<x::Layer<x::AnyChannels<x::FlatSamples>>>) {
    use x::WritableImage;
    let size = layers[0].size;
    let image = x::Image::from_layers(
        x::ImageAttributes::new(x::IntegerBounds::from_dimensions(size)),
        x::SmallVec::from_vec(layers),
    );
    image.write().to_file(path).unwrap();
}

#[test]
fn several_parts_pick_the_rgba_one_or_name_them_all() {
    let dir = tempfile::tempdir().unwrap();
    let n = 4 * 3;
    let path = dir.path().join("beauty_depth.exr");
    write_layers(
        &path,
        vec![
            layer(Some("depth"), (4, 3), vec![("Z", f32s(n, 100.0))]),
            layer(
                Some("beauty"),
                (4, 3),
                vec![("R", f32s(n, 0.0)), ("G", f32s(n, 20.0)), ("B", f32s(n, 40.0)), ("A", f32s(n, 60.0))],
            ),
        ],
    );
    let loaded = io::read(&path, &allow()).unwrap();
    let img = loaded.texture.base();
    assert_eq!((img.width(), img.height(), img.channels()), (4, 3, 4));
    assert_eq!(img.texel(1, 2), &[9.0, 29.0, 49.0, 69.0]); // texel 9 of each channel
    assert_eq!(img.alpha, AlphaMode::Premultiplied);

    let path = dir.path().join("stereo.exr");
    let rgb = |base| vec![("R", f32s(n, base)), ("G", f32s(n, base)), ("B", f32s(n, base))];
    write_layers(
        &path,
        vec![
            layer(Some("left"), (4, 3), rgb(0.0)),
            layer(Some("right"), (4, 3), rgb(1.0)),
            layer(Some("depth"), (4, 3), vec![("Z", f32s(n, 0.0))]),
        ],
    );
    let err = io::read(&path, &allow()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err.cause(), Error::Unsupported { .. }), "{msg}");
    for part in ["3 layers", "'left' (B,G,R)", "'right' (B,G,R)", "'depth' (Z)"] {
        assert!(msg.contains(part), "{part} missing from: {msg}");
    }
}

#[test]
fn channel_prefixes_are_layers_too() {
    let dir = tempfile::tempdir().unwrap();
    let n = 3 * 2;
    // the default layer beside a prefixed one: the default wins
    let path = dir.path().join("legacy.exr");
    write_layers(
        &path,
        vec![layer(None, (3, 2), vec![("Y", f32s(n, 0.5)), ("A", f32s(n, 10.0)), ("depth.Z", f32s(n, 0.0))])],
    );
    let loaded = io::read(&path, &allow()).unwrap();
    let img = loaded.texture.base();
    assert_eq!((img.channels(), img.alpha, img.semantic), (2, AlphaMode::Premultiplied, Semantic::Color));
    assert_eq!(img.texel(2, 1), &[5.5, 15.0]);

    // two prefixed RGB layers and nothing else: refused, both named
    let path = dir.path().join("two.exr");
    let ch = ["diffuse.R", "diffuse.G", "diffuse.B", "specular.R", "specular.G", "specular.B"];
    write_layers(&path, vec![layer(None, (3, 2), ch.iter().map(|c| (*c, f32s(n, 0.0))).collect())]);
    let msg = io::read(&path, &allow()).unwrap_err().to_string();
    assert!(msg.contains("'diffuse' (B,G,R)") && msg.contains("'specular' (B,G,R)"), "{msg}");
}

#[test]
fn other_channel_sets_map_to_data() {
    let dir = tempfile::tempdir().unwrap();
    let n = 5 * 2;
    // R,G: two channels of data, written back as R,G
    let path = dir.path().join("rg.exr");
    write_layers(&path, vec![layer(None, (5, 2), vec![("R", f32s(n, 1.0)), ("G", f32s(n, -1.0))])]);
    let loaded = io::read(&path, &allow()).unwrap();
    let img = loaded.texture.base();
    assert_eq!((img.channels(), img.alpha, img.semantic), (2, AlphaMode::None, Semantic::Data));
    assert_eq!(img.texel(3, 1), &[9.0, 7.0]);
    let again = write_read(dir.path(), "rg2.exr", &loaded.texture, false);
    assert_eq!(again.texture, loaded.texture);
    let meta = x::MetaData::read_from_file(dir.path().join("rg2.exr"), false).unwrap();
    assert_eq!(meta.headers[0].channels.list.iter().map(|c| c.name.to_string()).collect::<Vec<_>>(), ["G", "R"]);

    // one arbitrary channel, uint samples
    let path = dir.path().join("id.exr");
    let ids: Vec<u32> = (0..n as u32).map(|i| i * 1_000_000 + 7).collect();
    write_layers(&path, vec![layer(None, (5, 2), vec![("objectId", x::FlatSamples::U32(ids.clone()))])]);
    let loaded = io::read(&path, &allow()).unwrap();
    assert_eq!(loaded.texture.base().data(), ids.iter().map(|&i| i as f32).collect::<Vec<_>>());
    assert_eq!((loaded.source.encoding.as_str(), loaded.source.float), ("uint", false));
    assert_eq!(loaded.texture.base().semantic, Semantic::Data);
    // above 2^24 an f32 cannot hold the integer: refused
    let path = dir.path().join("bigid.exr");
    write_layers(&path, vec![layer(None, (1, 1), vec![("id", x::FlatSamples::U32(vec![(1 << 24) + 1]))])]);
    let msg = io::read(&path, &allow()).unwrap_err().to_string();
    assert!(msg.contains("16777217"), "{msg}");

    // mixed sample types are described
    let path = dir.path().join("mixed.exr");
    let h = |v: f32| x::FlatSamples::F16(vec![half::f16::from_f32(v); n]);
    write_layers(
        &path,
        vec![layer(None, (5, 2), vec![("R", h(1.0)), ("G", h(2.0)), ("B", h(3.0)), ("A", f32s(n, 0.0))])],
    );
    let loaded = io::read(&path, &allow()).unwrap();
    assert_eq!(loaded.source.encoding, "mixed (R,G,B half; A float)");
    assert_eq!(loaded.source.bits_per_channel, 32);

    // luminance/chroma: Y alone would lose the colour, so refused
    let path = dir.path().join("yc.exr");
    write_layers(
        &path,
        vec![layer(None, (5, 2), vec![("Y", f32s(n, 0.0)), ("RY", f32s(n, 0.0)), ("BY", f32s(n, 0.0))])],
    );
    let msg = io::read(&path, &allow()).unwrap_err().to_string();
    assert!(msg.contains("luminance/chroma"), "{msg}");

    // two channels with no meaning texforge knows: refused, named
    let path = dir.path().join("uv.exr");
    write_layers(&path, vec![layer(None, (5, 2), vec![("U", f32s(n, 0.0)), ("V", f32s(n, 0.0))])]);
    let msg = io::read(&path, &allow()).unwrap_err().to_string();
    assert!(msg.contains("(U,V)"), "{msg}");
}

/// A one-channel tiled MIPMAP file in the given rounding mode.
fn write_mip_file(path: &Path, size: (usize, usize), round: exr::math::RoundingMode) -> Vec<(usize, usize)> {
    use x::WritableImage;
    let sizes: Vec<(usize, usize)> =
        exr::meta::mip_map_levels(round, x::Vec2(size.0, size.1)).map(|(_, s)| (s.0, s.1)).collect();
    let data = sizes.iter().enumerate().map(|(l, (w, h))| f32s(w * h, l as f32 * 100.0)).collect();
    let channels = x::AnyChannels::sort(smallvec(x::AnyChannel::new(
        "Y",
        x::Levels::Mip { rounding_mode: round, level_data: data },
    )));
    let encoding = x::Encoding { blocks: x::Blocks::Tiles(x::Vec2(8, 8)), ..x::Encoding::SMALL_LOSSLESS };
    x::Image::from_layer(x::Layer::new(size, x::LayerAttributes::default(), encoding, channels))
        .write()
        .to_file(path)
        .unwrap();
    sizes
}

fn smallvec<T>(t: T) -> x::SmallVec<[T; 4]> {
    x::SmallVec::from_vec(vec![t])
}

#[test]
fn round_up_levels_are_read_when_they_match_and_refused_otherwise() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("up32.exr");
    write_mip_file(&path, (32, 8), exr::math::RoundingMode::Up);
    let loaded = io::read(&path, &allow()).unwrap();
    assert_eq!(loaded.source.encoding, "float, ROUND_UP levels");
    let sizes: Vec<_> = loaded.texture.levels.as_slice().iter().map(|l| (l[0].width(), l[0].height())).collect();
    assert_eq!(sizes, [(32, 8), (16, 4), (8, 2), (4, 1), (2, 1), (1, 1)]);
    assert_eq!(loaded.texture.levels.as_slice()[3][0].data(), [300.0, 301.0, 302.0, 303.0]);

    let path = dir.path().join("up37.exr");
    let up = write_mip_file(&path, (37, 20), exr::math::RoundingMode::Up);
    assert_eq!(up[1], (19, 10));
    let msg = io::read(&path, &allow()).unwrap_err().to_string();
    assert!(msg.contains("ROUND_UP levels (37x20, 19x10") && msg.contains("ROUND_DOWN levels (37x20, 18x10"), "{msg}");

    // ROUND_DOWN files from another writer read as they are
    let path = dir.path().join("down37.exr");
    let down = write_mip_file(&path, (37, 20), exr::math::RoundingMode::Down);
    let loaded = io::read(&path, &allow()).unwrap();
    let sizes: Vec<_> =
        loaded.texture.levels.as_slice().iter().map(|l| (l[0].width() as usize, l[0].height() as usize)).collect();
    assert_eq!(sizes, down);
    assert_eq!(loaded.source.encoding, "float");
}

#[test]
fn round_up_rip_files_follow_the_same_rule() {
    use x::WritableImage;
    let dir = tempfile::tempdir().unwrap();
    let round = exr::math::RoundingMode::Up;
    for ((w, h), fits) in [((16usize, 4usize), true), ((5, 3), false)] {
        let levels: Vec<_> = exr::meta::rip_map_levels(round, x::Vec2(w, h)).collect();
        let count = x::Vec2(exr::meta::compute_level_count(round, w), exr::meta::compute_level_count(round, h));
        let maps = levels.iter().enumerate().map(|(k, (_, s))| f32s(s.area(), k as f32 * 100.0)).collect();
        let data =
            x::Levels::Rip { rounding_mode: round, level_data: x::RipMaps { map_data: maps, level_count: count } };
        let channels = x::AnyChannels::sort(smallvec(x::AnyChannel::new("Y", data)));
        let encoding = x::Encoding { blocks: x::Blocks::Tiles(x::Vec2(4, 4)), ..x::Encoding::SMALL_LOSSLESS };
        let path = dir.path().join(format!("rip{w}.exr"));
        let layer = x::Layer::new((w, h), x::LayerAttributes::default(), encoding, channels);
        x::Image::from_layer(layer).write().to_file(&path).unwrap();
        let read = io::read(&path, &allow());
        if fits {
            let loaded = read.unwrap();
            let Levels::Rip { x_count, y_count, levels: back } = &loaded.texture.levels else { panic!("rip") };
            assert_eq!((*x_count, *y_count), (5, 3));
            assert_eq!(loaded.source.encoding, "float, ROUND_UP levels");
            let (i, j) = (3, 1); // 2 x 2, the ninth level in storage order
            assert_eq!((back[j * 5 + i][0].width(), back[j * 5 + i][0].height()), (2, 2));
            assert_eq!(back[j * 5 + i][0].data(), [800.0, 801.0, 802.0, 803.0]);
        } else {
            let msg = read.unwrap_err().to_string();
            assert!(msg.contains("ROUND_UP levels (5x3, 3x3, 2x3, 1x3, 5x2, 3x2, ...)"), "{msg}");
        }
    }
}

#[test]
fn limits_are_checked_on_all_levels_before_decoding() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mip.exr");
    let sizes = write_mip_file(&path, (37, 20), exr::math::RoundingMode::Down);
    let total: u64 = sizes.iter().map(|(w, h)| (w * h) as u64 * 4).sum(); // one f32 channel
    let opts = |max_bytes| ReadOptions { limits: Limits { max_bytes, ..Limits::default() }, ..allow() };
    assert!(io::read(&path, &opts(total)).is_ok());
    let err = io::read(&path, &opts(total - 1)).unwrap_err();
    assert!(matches!(err.cause(), Error::Limits { .. }), "{err}");
    let opts = ReadOptions { limits: Limits { max_side: 36, ..Limits::default() }, ..allow() };
    assert!(matches!(io::read(&path, &opts).unwrap_err().cause(), Error::Limits { .. }));
}

// ---------------------------------------------------------------------------
// bad input: never a panic, always one line naming the file
// ---------------------------------------------------------------------------

fn sample_file(dir: &Path) -> (PathBuf, Vec<u8>) {
    let path = dir.join("good.exr");
    let img = Image::from_fn(9, 5, 4, |x, y, c| level_value(0, x, y, c));
    io::write(&path, &Texture::single(img), Encoding::Exr { half: true }).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    (path, bytes)
}

#[test]
fn every_truncation_and_every_bit_flip_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let (_, bytes) = sample_file(dir.path());
    // the reader on the bytes in memory (io::read adds only the file read): fast enough for every case
    let bad = dir.path().join("bad.exr");
    for len in 0..bytes.len() {
        let err = exr_read(&bad, &bytes[..len], &allow()).expect_err("a truncated file must not decode");
        assert!(matches!(err.cause(), Error::Decode { .. }), "truncated to {len}: {err}");
        assert!(err.to_string().starts_with(&bad.display().to_string()), "{err}");
    }
    // every single-bit flip: decoding may succeed with other values, but never panics
    let mut ok = 0;
    for i in 0..bytes.len() * 8 {
        let mut b = bytes.clone();
        b[i / 8] ^= 1 << (i % 8);
        match exr_read(&bad, &b, &allow()) {
            Ok(_) => ok += 1,
            Err(e) => assert!(e.to_string().starts_with(&bad.display().to_string()), "{e}"),
        }
    }
    assert!(ok < bytes.len() * 4, "most flips must be caught ({ok} decoded)");
}

fn texforge(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_texforge")).args(args).output().unwrap()
}

#[test]
fn binary_reports_bad_files_in_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let (_, bytes) = sample_file(dir.path());
    let mut flipped = bytes.clone();
    // corrupt the compressed pixels (the last bytes of the file), keep the header intact
    let n = flipped.len();
    for b in &mut flipped[n - 40..] {
        *b ^= 0x5A;
    }
    let cases: [(&str, &[u8]); 3] =
        [("empty.exr", &[]), ("truncated.exr", &bytes[..bytes.len() / 2]), ("flipped.exr", &flipped)];
    for (name, content) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, content).unwrap();
        let out = texforge(&["info", path.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{name}: {stderr}");
        assert_eq!(stderr.lines().count(), 1, "{name}: {stderr}");
        assert!(stderr.contains(name) && stderr.contains("cannot decode"), "{name}: {stderr}");
        assert!(!stderr.contains("panicked at"), "{stderr}");
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn convert_png_to_float_exr_and_describe_it() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("in.png");
    let img = Image::from_fn(21, 9, 4, |x, y, c| ((x * 12 + y * 7 + c as u32 * 50) % 256) as f32 / 255.0);
    io::write(&png, &Texture::single(img), Encoding::Png { bits: 8 }).unwrap();
    let exr = dir.path().join("out.exr");
    let out = texforge(&["convert", png.to_str().unwrap(), "-o", exr.to_str().unwrap(), "--format", "float"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = texforge(&["info", "--json", exr.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["format"], "exr");
    assert_eq!(json["encoding"], "float");
    assert_eq!((json["width"].as_u64(), json["height"].as_u64()), (Some(21), Some(9)));
    assert_eq!(json["channels"], 4);
    assert_eq!(json["bits_per_channel"], 32);
    assert_eq!(json["level_mode"], "singular");
    assert_eq!(json["levels"], serde_json::json!([[21, 9]]));
    assert_eq!(json["color_space"], "linear");
    assert_eq!(json["alpha"], "premultiplied");
    // the linear values decoded from the PNG, premultiplied once in f32
    let from_png = io::read(&png, &ReadOptions::default()).unwrap();
    let from_exr = io::read(&exr, &ReadOptions::default()).unwrap();
    for (s, p) in from_png.texture.base().data().chunks(4).zip(from_exr.texture.base().data().chunks(4)) {
        assert_eq!(p[3], s[3]);
        for c in 0..3 {
            assert_eq!(p[c], s[c] * s[3]);
        }
    }
}

/// A tiled single-level file whose first tile claims to be in level (1, 0):
/// the exr crate asserts on it (a panic), which must become a decode error.
fn panicking_file(dir: &Path) -> PathBuf {
    use x::WritableImage;
    let n = 23 * 17;
    let list = x::AnyChannels::sort(smallvec(x::AnyChannel::new("Y", f32s(n, 0.0))));
    let encoding = x::Encoding {
        compression: x::Compression::Uncompressed,
        blocks: x::Blocks::Tiles(x::Vec2(8, 8)),
        line_order: x::LineOrder::Increasing,
    };
    let path = dir.join("panics.exr");
    let layer = x::Layer::new((23, 17), x::LayerAttributes::default(), encoding, list);
    x::Image::from_layer(layer).write().to_file(&path).unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    // the offset table (3 x 3 tiles) ends where its first entry points
    let chunks = 9;
    let table = (0..bytes.len() - 8)
        .find(|&p| u64::from_le_bytes(bytes[p..p + 8].try_into().unwrap()) == (p + chunks * 8) as u64)
        .expect("offset table");
    let first = table + chunks * 8;
    // chunk: tile x, tile y, level x, level y (i32 each), size, data
    assert_eq!(&bytes[first..first + 16], &[0u8; 16], "tile (0, 0) of level (0, 0)");
    bytes[first + 8] = 1;
    std::fs::write(&path, &bytes).unwrap();
    path
}

// The corrupted tile makes the exr crate panic only with debug assertions and
// overflow checks (the dev profile CI tests); in release it decodes it, and
// no corruption tried (levels and tile indices out of range, sizes) panics there.
#[test]
#[cfg_attr(not(debug_assertions), ignore = "the exr crate panics on this file only with debug assertions")]
fn a_panic_in_the_exr_crate_becomes_a_decode_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = panicking_file(dir.path());
    let err = io::read(&path, &allow()).unwrap_err();
    assert!(matches!(err.cause(), Error::Decode { .. }), "{err}");
    assert!(err.to_string().contains("exr decoder panicked"), "{err}");
    let out = texforge(&["info", path.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("panics.exr: cannot decode") && !stderr.contains("panicked at"), "{stderr}");
}

#[test]
fn info_json_lists_every_level_of_mip_and_rip_files() {
    let dir = tempfile::tempdir().unwrap();
    let sizes = [(37u32, 20u32), (18, 10), (9, 5), (4, 2), (2, 1), (1, 1)];
    let mip = Texture::mip(sizes.iter().map(|&(w, h)| Image::new(w, h, 3)).collect());
    let path = dir.path().join("mip.exr");
    io::write(&path, &mip, Encoding::Exr { half: true }).unwrap();
    let out = texforge(&["info", "--json", path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["level_mode"], "mip");
    assert_eq!(json["levels"], serde_json::json!([[37, 20], [18, 10], [9, 5], [4, 2], [2, 1], [1, 1]]));
    assert_eq!((json["encoding"].as_str(), json["bits_per_channel"].as_u64()), (Some("half"), Some(16)));

    let levels =
        (0..2).flat_map(|j| (0..3).map(move |i| vec![Image::new((5u32 >> i).max(1), (3u32 >> j).max(1), 1)])).collect();
    let rip = Texture { faces: 1, layers: 1, is_array: false, levels: Levels::Rip { x_count: 3, y_count: 2, levels } };
    let path = dir.path().join("rip.exr");
    io::write(&path, &rip, Encoding::Exr { half: false }).unwrap();
    let out = texforge(&["info", "--json", path.to_str().unwrap()]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["level_mode"], "rip");
    assert_eq!(json["levels"], serde_json::json!([[5, 3], [2, 3], [1, 3], [5, 1], [2, 1], [1, 1]]));
}

#[test]
fn a_data_window_away_from_the_origin_is_the_image() {
    use x::WritableImage;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("offset.exr");
    let n = 6 * 4;
    let mut layer = layer(None, (6, 4), vec![("Y", f32s(n, 0.0))]);
    layer.attributes.layer_position = x::Vec2(-3, 7);
    let attributes = x::ImageAttributes::new(x::IntegerBounds::new((0, 0), (16, 16)));
    x::Image::from_layers(attributes, x::SmallVec::from_vec(vec![layer])).write().to_file(&path).unwrap();
    let loaded = io::read(&path, &allow()).unwrap();
    let img = loaded.texture.base();
    assert_eq!((img.width(), img.height()), (6, 4));
    assert_eq!(img.data(), (0..n).map(|i| i as f32).collect::<Vec<_>>());
}

#[test]
fn random_damage_to_every_compression_never_panics() {
    use x::WritableImage;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("damaged.exr");
    let mut state = 0x9E37_79B9_7F4A_7C15u64; // xorshift: the same damage every run
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let compressions = [
        x::Compression::Uncompressed,
        x::Compression::RLE,
        x::Compression::ZIP1,
        x::Compression::ZIP16,
        x::Compression::PIZ,
        x::Compression::PXR24,
        x::Compression::B44,
        x::Compression::B44A,
    ];
    let (w, h) = (23, 17);
    let halfs =
        |v: f32| x::FlatSamples::F16((0..w * h).map(|i| half::f16::from_f32(v + (i % 7) as f32 * 0.3)).collect());
    for compression in compressions {
        for blocks in [x::Blocks::ScanLines, x::Blocks::Tiles(x::Vec2(8, 8))] {
            let channels = vec![
                x::AnyChannel::new("R", halfs(1.0)),
                x::AnyChannel::new("G", halfs(2.0)),
                x::AnyChannel::new("B", x::FlatSamples::F32(vec![0.5; w * h])),
                x::AnyChannel::new("A", halfs(0.5)),
            ];
            let encoding = x::Encoding { compression, blocks, line_order: x::LineOrder::Increasing };
            let layer =
                x::Layer::new((w, h), x::LayerAttributes::default(), encoding, x::AnyChannels::sort(channels.into()));
            let mut bytes = Vec::new();
            x::Image::from_layer(layer).write().to_buffered(std::io::Cursor::new(&mut bytes)).unwrap();
            assert!(exr_read(&path, &bytes, &allow()).is_ok(), "{compression:?} {blocks:?} reads");
            for _ in 0..400 {
                let mut b = bytes.clone();
                for _ in 0..1 + next() % 6 {
                    let i = next() as usize % b.len();
                    b[i] = next() as u8;
                }
                if let Err(e) = exr_read(&path, &b, &allow()) {
                    let msg = e.to_string();
                    assert!(msg.starts_with(&path.display().to_string()) && !msg.contains('\n'), "{msg}");
                }
            }
        }
    }
    // (with exr 1.74.3 this damage includes one case where the crate panics: caught, a decode error)
}
