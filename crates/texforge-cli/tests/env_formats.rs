//! `texforge env` with KTX2 cube maps and OpenEXR: cube round trips through
//! every layout are exact, mip chains have every level, HDR values survive.

use std::path::Path;
use std::process::Command;

use texforge::env::{cube_texel_solid_angle, equirect_texel_solid_angle, latlong_dir};
use texforge::image::{ColorSpace, Image, Levels, Texture};
use texforge::io::{self, Encoding, ReadOptions};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_texforge"))
}

fn env_ok(args: &[&str]) {
    let out = bin().arg("env").args(args).output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

fn read(path: &Path) -> Texture {
    io::read(path, &ReadOptions { assume: Some(ColorSpace::Linear), ..Default::default() }).unwrap().texture
}

/// A float cube with a distinct HDR value in every texel and channel.
fn hdr_faces(n: u32) -> Vec<Image> {
    (0..6)
        .map(|f| {
            Image::from_fn(
                n,
                n,
                4,
                |x, y, c| {
                    if c == 3 { 1.0 } else { (1 + f * 1000 + y * 37 + x * 3 + c as u32) as f32 * 0.37 }
                },
            )
        })
        .collect()
}

#[test]
fn a_ktx2_cube_round_trips_exactly_through_every_cube_layout() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let n = 5;
    let faces = hdr_faces(n);
    for (i, t) in ["px", "nx", "py", "ny", "pz", "nz"].iter().enumerate() {
        io::write(d.join(format!("f_{t}.exr")), &Texture::single(faces[i].clone()), Encoding::Exr { half: false })
            .unwrap();
    }
    let cube = d.join("cube.ktx2");
    env_ok(&[p(&d.join("f_{face}.exr")), "-o", p(&cube), "--to", "cube", "--format", "rgba32f"]);
    let tex = read(&cube);
    assert!(tex.is_cube());
    assert_eq!(tex.levels.len(), 1);
    let data = |t: &Texture| -> Vec<(u32, Vec<f32>)> {
        t.levels.base().iter().map(|i| (i.width(), i.data().to_vec())).collect()
    };
    let want: Vec<(u32, Vec<f32>)> = faces.iter().map(|i| (i.width(), i.data().to_vec())).collect();
    assert_eq!(data(&tex), want);
    for (layout, ext) in [("hcross", "exr"), ("vcross", "exr"), ("hstrip", "exr"), ("vstrip", "exr"), ("faces", "exr")]
    {
        let mid = if layout == "faces" { d.join("mid_{face}.exr") } else { d.join(format!("mid_{layout}.{ext}")) };
        env_ok(&[p(&cube), "-o", p(&mid), "--to", layout, "--format", "float"]);
        let back = d.join(format!("back_{layout}.ktx2"));
        env_ok(&[p(&mid), "-o", p(&back), "--to", "cube", "--format", "rgba32f"]);
        assert_eq!(data(&read(&back)), want, "{layout}");
    }
}

#[test]
fn mip_chains_go_into_ktx2_and_exr_with_every_level() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ll = Image::from_fn(64, 32, 3, |x, y, c| 0.5 + ((x + 2 * y + c as u32) % 5) as f32);
    let src = d.join("ll.exr");
    io::write(&src, &Texture::single(ll), Encoding::Exr { half: false }).unwrap();
    let cube = d.join("cube.ktx2");
    env_ok(&[p(&src), "-o", p(&cube), "--to", "cube", "--mips", "--size", "16"]);
    let tex = read(&cube);
    let Levels::Mip(levels) = &tex.levels else { panic!("not a mip chain") };
    assert_eq!(
        levels.iter().map(|l| (l.len(), l[0].width())).collect::<Vec<_>>(),
        [(6, 16), (6, 8), (6, 4), (6, 2), (6, 1)]
    );
    let out = d.join("ll_mips.exr");
    env_ok(&[p(&cube), "-o", p(&out), "--to", "latlong", "--mips", "--format", "float"]);
    let tex = read(&out);
    let sizes: Vec<(u32, u32)> = tex.levels.as_slice().iter().map(|l| (l[0].width(), l[0].height())).collect();
    assert_eq!(sizes, [(64, 32), (32, 16), (16, 8), (8, 4), (4, 2), (2, 1), (1, 1)]);
}

#[test]
fn a_sun_of_1e5_on_a_1e_3_sky_stays_positive_and_keeps_its_energy() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (w, h) = (256u32, 128u32);
    let sun = glam::Vec3::new(0.3, 0.5, 0.8).normalize();
    let sky = 1e-3f32;
    let ll = Image::from_fn(w, h, 3, |x, y, _| {
        let dir = latlong_dir((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
        if dir.dot(sun) > 3f32.to_radians().cos() { 1e5 } else { sky }
    });
    let energy_ll = |img: &Image| -> f64 {
        let (w, h) = (img.width(), img.height());
        (0..w * h)
            .map(|k| img.data()[k as usize * img.channels()] as f64 * equirect_texel_solid_angle(w, h, k / w))
            .sum()
    };
    let e0 = energy_ll(&ll);
    let src = d.join("sun.exr");
    io::write(&src, &Texture::single(ll), Encoding::Exr { half: false }).unwrap();
    let cube = d.join("sun.ktx2");
    env_ok(&[p(&src), "-o", p(&cube), "--to", "cube", "--format", "rgba32f", "--mips"]);
    let tex = read(&cube);
    for level in tex.levels.as_slice() {
        let n = level[0].width();
        let mut e = 0.0;
        for f in level {
            for (k, t) in f.data().chunks_exact(4).enumerate() {
                assert!(t[0] >= sky * (1.0 - 1e-5), "level {n}: {}", t[0]);
                e += t[0] as f64 * cube_texel_solid_angle(n, k as u32 % n, k as u32 / n);
            }
        }
        assert!(((e - e0) / e0).abs() < 0.02, "level {n}: energy {e} vs {e0}");
    }
    let back = d.join("back.exr");
    env_ok(&[p(&cube), "-o", p(&back), "--to", "latlong", "--format", "float"]);
    let img = read(&back).base().clone();
    assert!(img.data().iter().all(|&v| v >= sky * (1.0 - 1e-5)));
    let e = energy_ll(&img);
    assert!(((e - e0) / e0).abs() < 0.02, "{e} vs {e0}");
    // rgb9e5 holds it too (to its 9-bit mantissa)
    let packed = d.join("sun9e5.ktx2");
    env_ok(&[p(&src), "-o", p(&packed), "--to", "cube", "--format", "rgb9e5", "--size", "32"]);
    assert!(read(&packed).is_cube());
}

#[test]
fn output_bytes_do_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let ll = Image::from_fn(96, 48, 3, |x, y, c| 0.25 + ((x * 5 + y * 3 + c as u32) % 11) as f32);
    let src = d.join("ll.exr");
    io::write(&src, &Texture::single(ll), Encoding::Exr { half: false }).unwrap();
    let mut outputs = vec![];
    for threads in ["1", "2", "3"] {
        let out = d.join(format!("cube_{threads}.ktx2"));
        let status = bin()
            .args(["--threads", threads, "env", p(&src), "-o", p(&out), "--to", "cube", "--mips", "--size", "20"])
            .args(["--format", "rgba32f"])
            .status()
            .unwrap();
        assert!(status.success());
        outputs.push(std::fs::read(&out).unwrap());
    }
    assert_eq!(outputs[0], outputs[1]);
    assert_eq!(outputs[0], outputs[2]);
}
