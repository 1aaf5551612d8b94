//! Block-compressed KTX2 outputs (`--format bc1` ... `bc7`, `astc4x4` ...
//! `astc12x12`, `etc2`, `etc2a`) through the real
//! binary: every format writes, reads back (info, convert to PNG), and states
//! its error, which these tests compute again from the files.

use crate::common;

use common::{arg, texforge};
use texforge::io::{self, NonFinite, ReadOptions};

fn fixture(name: &str) -> String {
    format!("{}/../../fixtures/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &str) -> texforge::image::Texture {
    io::read(path, &ReadOptions { nonfinite: NonFinite::Allow, ..Default::default() }).unwrap().texture
}

/// The number after `key` in `text`.
fn number_after(text: &str, key: &str) -> f64 {
    let at = text.find(key).unwrap_or_else(|| panic!("'{key}' in {text}")) + key.len();
    text[at..].trim_start().split([' ', ',', ')']).next().unwrap().parse().unwrap()
}

#[test]
fn every_block_format_writes_reads_back_and_states_its_error() {
    let dir = tempfile::tempdir().unwrap();
    let card = fixture("card-rgba8.png");
    let original = read(&card);
    // (the new formats' floors 3 dB under what they gave here; the BC ones looser)
    for (name, vk, floor) in [
        ("bc1-srgb", "BC1_RGB_SRGB_BLOCK", 30.0),
        ("bc3-srgb", "BC3_SRGB_BLOCK", 30.0),
        ("bc7-srgb", "BC7_SRGB_BLOCK", 38.0),
        ("bc7", "BC7_UNORM_BLOCK", 30.0),
        ("bc4", "BC4_UNORM_BLOCK", 30.0),
        ("bc5", "BC5_UNORM_BLOCK", 30.0),
        ("astc4x4-srgb", "ASTC_4x4_SRGB_BLOCK", 43.0),
        ("astc6x6", "ASTC_6x6_UNORM_BLOCK", 35.0),
        ("astc8x8-srgb", "ASTC_8x8_SRGB_BLOCK", 34.0),
        ("astc5x4", "ASTC_5x4_UNORM_BLOCK", 40.0),
        ("astc10x6", "ASTC_10x6_UNORM_BLOCK", 30.0),
        ("astc12x12-srgb", "ASTC_12x12_SRGB_BLOCK", 22.0),
        ("etc2-srgb", "ETC2_R8G8B8_SRGB_BLOCK", 42.0),
        ("etc2a", "ETC2_R8G8B8A8_UNORM_BLOCK", 45.0),
        ("uastc-srgb", "UASTC_4x4_SRGB", 41.0),
        ("etc1s-srgb", "ETC1S_SRGB", 33.0),
    ] {
        let out = arg(dir.path(), &format!("card-{name}.ktx2"));
        let (code, stdout, err) = texforge(&["convert", &card, "-o", &out, "--format", name]);
        assert_eq!(code, 0, "{name}: {err}");
        assert!(stdout.contains(&format!("KTX2 {vk}, 64x64")), "{stdout}");
        assert!(err.contains(&format!("{vk} level 0: PSNR")), "{err}");
        let stated = number_after(&err, "PSNR");
        assert!(stated > floor, "{name}: {stated} dB");
        // the stated PSNR is the file's: computed again here from what texforge reads back
        let back = read(&out);
        let (a, b) = (original.base(), back.base());
        let c = match name {
            "bc4" => 1,
            "bc5" => 2,
            "bc1-srgb" | "etc2-srgb" => 3,
            _ => 4,
        };
        // (the channels the format holds, as the uncompressed formats of that many take them)
        let a = if c == 4 { a.clone() } else { a.to_channels(c) };
        let (mut sq, mut n) = (0f64, 0usize);
        for (p, q) in a.data().chunks_exact(c).zip(b.data().chunks_exact(b.channels())) {
            for k in 0..c {
                let d = f64::from(q[k]) - f64::from(p[k].clamp(0.0, 1.0));
                sq += d * d;
                n += 1;
            }
        }
        let psnr = 10.0 * (1.0 / (sq / n as f64)).log10();
        assert!((psnr - stated).abs() < 0.01, "{name}: stated {stated}, the file gives {psnr:.3}");
        let (code, info, _) = texforge(&["info", &out]);
        assert_eq!(code, 0);
        assert!(info.contains(vk), "{info}");
        let png = arg(dir.path(), &format!("card-{name}.png"));
        assert_eq!(texforge(&["convert", &out, "-o", &png, "-q"]).0, 0);
    }
}

#[test]
fn normal_maps_state_angles_hdr_states_relative_error_and_every_level_and_face_is_compressed() {
    let dir = tempfile::tempdir().unwrap();
    let normal = arg(dir.path(), "n.ktx2");
    let (code, _, err) =
        texforge(&["normal", &fixture("height-16.png"), "-o", &normal, "--size", "1", "--height-range", "0.05", "-q"]);
    assert_eq!(code, 0, "{err}");
    let bc5 = arg(dir.path(), "n-bc5.ktx2");
    let (code, stdout, err) = texforge(&["mip", &normal, "--normal-map", "-o", &bc5, "--format", "bc5"]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("BC5_UNORM_BLOCK") && stdout.contains("8 levels"), "{stdout}");
    let mean = number_after(&err, "mean angle");
    assert!(mean > 0.0 && mean < 2.0, "{err}");
    assert_eq!(read(&bc5).levels.len(), 8);
    // an HDR cube map with mips in BC6H: six faces a level
    let sky = arg(dir.path(), "sky-bc6h.ktx2");
    let (code, stdout, err) =
        texforge(&["env", &fixture("sky-latlong.exr"), "--to", "cube", "--mips", "-o", &sky, "--format", "bc6h"]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("BC6H_UFLOAT_BLOCK") && stdout.contains("6 faces"), "{stdout}");
    assert!(number_after(&err, "RMS relative error") < 0.05, "{err}");
    let t = read(&sky);
    assert!(t.is_cube() && t.levels.len() == 6);
}

#[test]
fn quality_changes_the_search_not_the_format_and_block_formats_need_ktx2() {
    let dir = tempfile::tempdir().unwrap();
    let card = fixture("card-rgba8.png");
    let (fast, best) = (arg(dir.path(), "fast.ktx2"), arg(dir.path(), "best.ktx2"));
    let (_, _, e_fast) = texforge(&["convert", &card, "-o", &fast, "--format", "bc7-srgb", "--quality", "fast"]);
    let (_, _, e_best) = texforge(&["convert", &card, "-o", &best, "--format", "bc7-srgb", "--quality", "best"]);
    let (a, b) = (std::fs::read(&fast).unwrap(), std::fs::read(&best).unwrap());
    assert_eq!(a.len(), b.len(), "the same format and size");
    assert!(number_after(&e_best, "PSNR") >= number_after(&e_fast, "PSNR") - 0.05, "{e_fast} / {e_best}");
    // the same bytes on one thread and two
    let one = arg(dir.path(), "one.ktx2");
    texforge(&["--threads", "1", "convert", &card, "-o", &one, "--format", "bc7-srgb", "--quality", "best", "-q"]);
    assert_eq!(std::fs::read(&one).unwrap(), b);
    // a block format into a PNG is a usage error
    let png = arg(dir.path(), "x.png");
    common::assert_fails(&["convert", &card, "-o", &png, "--format", "bc7"], 2, "--format", "8 or 16");
}

#[test]
fn zstd_supercompression_keeps_the_texels_in_a_smaller_file() {
    let dir = tempfile::tempdir().unwrap();
    let card = fixture("card-rgba8.png");
    let (plain, packed) = (arg(dir.path(), "plain.ktx2"), arg(dir.path(), "packed.ktx2"));
    assert_eq!(texforge(&["mip", &card, "-o", &plain, "-q"]).0, 0);
    let (code, _, err) = texforge(&["mip", &card, "-o", &packed, "--zstd", "19", "-q"]);
    assert_eq!(code, 0, "{err}");
    let (a, b) = (std::fs::read(&plain).unwrap(), std::fs::read(&packed).unwrap());
    assert!(b.len() < a.len(), "{} vs {}", b.len(), a.len());
    assert_eq!(u32::from_le_bytes(b[44..48].try_into().unwrap()), 2, "KTX_SS_ZSTD");
    let (x, y) = (read(&plain), read(&packed));
    for (p, q) in x.levels.as_slice().iter().zip(y.levels.as_slice()) {
        assert_eq!(p[0].data(), q[0].data());
    }
    let (_, info, _) = texforge(&["info", &packed]);
    assert!(info.contains("R8G8B8A8_SRGB"), "{info}");
    // block-compressed and supercompressed, measured after both
    let both = arg(dir.path(), "both.ktx2");
    let (code, _, err) = texforge(&["convert", &card, "-o", &both, "--format", "bc7-srgb", "--zstd", "3"]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("BC7_SRGB_BLOCK level 0: PSNR"), "{err}");
    // the level's range is checked before any work
    for bad in ["0", "23", "x"] {
        let out = arg(dir.path(), "bad.ktx2");
        let (code, _, err) = texforge(&["mip", &card, "-o", &out, "--zstd", bad]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(err.contains("--zstd"), "{err}");
    }
}

#[test]
fn auto_picks_the_block_format_by_kind_and_dds_outputs_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let card = fixture("card-rgba8.png");
    // (command, output, the format auto picks)
    let normal = arg(dir.path(), "n.ktx2");
    let (code, _, err) =
        texforge(&["normal", &fixture("height-16.png"), "-o", &normal, "--size", "1", "--height-range", "0.05", "-q"]);
    assert_eq!(code, 0, "{err}");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["convert".into(), card.clone()], "BC7_SRGB_BLOCK"),
        (vec!["mip".into(), normal.clone(), "--normal-map".into()], "BC5_UNORM_BLOCK"),
        (vec!["env".into(), fixture("sky-latlong.exr"), "--to".into(), "cube".into()], "BC6H_UFLOAT_BLOCK"),
        (vec!["convert".into(), fixture("height-16.png"), "--color".into(), "linear".into()], "BC4_UNORM_BLOCK"),
    ];
    for (i, (cmd, want)) in cases.iter().enumerate() {
        for ext in ["ktx2", "dds"] {
            let out = arg(dir.path(), &format!("auto{i}.{ext}"));
            let mut args: Vec<&str> = cmd.iter().map(String::as_str).collect();
            args.extend(["-o", &out, "--format", "auto"]);
            let (code, stdout, err) = texforge(&args);
            assert_eq!(code, 0, "{args:?}: {err}");
            assert!(stdout.contains(want), "{args:?}: {stdout}");
            let (_, info, _) = texforge(&["info", &out]);
            assert!(info.contains(want) && info.contains(&ext.to_uppercase()), "{info}");
        }
    }
    // the DDS reads back to the same texels as the KTX2 of the same format
    for (i, _) in cases.iter().enumerate() {
        let (a, b) =
            (read(&arg(dir.path(), &format!("auto{i}.ktx2"))), read(&arg(dir.path(), &format!("auto{i}.dds"))));
        assert_eq!((a.faces, a.levels.len()), (b.faces, b.levels.len()));
        for (x, y) in a.levels.as_slice().iter().zip(b.levels.as_slice()) {
            for (p, q) in x.iter().zip(y) {
                assert_eq!(p.data(), q.data(), "case {i}");
            }
        }
    }
    // auto needs a block-format container; DDS has no ASTC
    let png = arg(dir.path(), "x.png");
    common::assert_fails(&["convert", &card, "-o", &png, "--format", "auto"], 2, "x.png", "auto");
    let dds = arg(dir.path(), "x.dds");
    common::assert_fails(&["convert", &card, "-o", &dds, "--format", "astc4x4"], 2, "--format", "DXGI");
}

/// Khronos' `ktx validate` on every block format and supercompression, and
/// an independent DDS decoder (Pillow's) on BC7, where they are installed
/// (neither is needed: the tests above check the specifications' rules).
#[test]
fn peers_accept_the_files_where_they_are_installed() {
    let dir = tempfile::tempdir().unwrap();
    let card = fixture("card-rgba8.png");
    let ktx = std::process::Command::new("ktx").arg("--version").output();
    if ktx.is_ok_and(|o| o.status.success()) {
        for (format, zstd) in [
            ("bc1-srgb", None),
            ("bc5", None),
            ("bc7-srgb", Some("5")),
            ("astc6x6-srgb", Some("3")),
            ("astc10x5", None),
            ("astc12x12-srgb", Some("3")),
            ("etc2a", None),
        ] {
            let out = arg(dir.path(), &format!("v-{format}.ktx2"));
            let mut args = vec!["-q", "mip", &card, "-o", &out, "--format", format];
            if let Some(level) = zstd {
                args.extend(["--zstd", level]);
            }
            assert_eq!(texforge(&args).0, 0);
            let v = std::process::Command::new("ktx").args(["validate", &out]).output().unwrap();
            assert!(v.status.success(), "ktx validate {format}: {}", String::from_utf8_lossy(&v.stdout));
        }
    } else {
        eprintln!("skipped ktx validate: no `ktx` on PATH (KTX-Software's tool)");
    }
    let out = arg(dir.path(), "card.dds");
    let png = arg(dir.path(), "card.png");
    assert_eq!(texforge(&["-q", "convert", &card, "-o", &out, "--format", "bc7-srgb"]).0, 0);
    assert_eq!(texforge(&["-q", "convert", &out, "-o", &png, "--format", "8"]).0, 0);
    let script = "import sys\nfrom PIL import Image\na=Image.open(sys.argv[1]).convert('RGBA').tobytes()\nb=Image.open(sys.argv[2]).convert('RGBA').tobytes()\nprint(sum(x!=y for x,y in zip(a,b)), len(a))";
    match std::process::Command::new("python3").args(["-c", script, &out, &png]).output() {
        Ok(o) if o.status.success() => {
            let text = String::from_utf8_lossy(&o.stdout);
            assert!(text.starts_with("0 "), "Pillow's BC7 decode of the DDS differs from texforge's in bytes: {text}");
        }
        _ => eprintln!("skipped the Pillow DDS check: no python3 with PIL"),
    }
}
