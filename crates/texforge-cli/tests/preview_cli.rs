//! `texforge preview` through the real binary: the floor view, the stored
//! mip chain, the debug views, contact sheets, and bad arguments (one line,
//! exit 2, nothing written).

use crate::common;

use common::{arg, assert_fails, files_in, texforge};

fn fixture(name: &str) -> String {
    format!("{}/../../fixtures/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn rgb(path: &str) -> image::RgbImage {
    image::open(path).expect("a PNG").to_rgb8()
}

#[test]
fn a_texture_previews_on_a_floor_under_a_sky() {
    let dir = tempfile::tempdir().unwrap();
    let out = arg(dir.path(), "floor.png");
    let (code, stdout, err) =
        texforge(&["preview", &fixture("card-rgba8.png"), "-o", &out, "--width", "160", "--height", "90"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(stdout.trim(), format!("wrote {out} (PNG 8-bit RGB, 160x90, 1 level)"));
    let img = rgb(&out);
    assert_eq!(img.dimensions(), (160, 90));
    // the top rows are sky (blue above red), the horizon a quarter down (15 degrees of 30)
    let sky = |x: u32, y: u32| {
        // (the sky is bluer than red by 22 codes at the horizon, more above)
        let p = img.get_pixel(x, y);
        p[2] > p[0] + 15
    };
    assert!((0..20).all(|y| (0..160).all(|x| sky(x, y))), "sky above the horizon");
    // the floor near the camera shows the texture: more than a few distinct colours
    let mut seen: Vec<[u8; 3]> =
        (60..90).flat_map(|y| (0..160).map(move |x| (x, y))).map(|(x, y)| img.get_pixel(x, y).0).collect();
    seen.sort_unstable();
    seen.dedup();
    assert!(seen.len() > 50, "{} colours", seen.len());
}

#[test]
fn a_stored_mip_chain_and_the_debug_views_preview() {
    let dir = tempfile::tempdir().unwrap();
    let chain = arg(dir.path(), "card.ktx2");
    assert_eq!(texforge(&["mip", &fixture("card-rgba8.png"), "-o", &chain]).0, 0);
    let out = arg(dir.path(), "lod.png");
    let (code, _, err) = texforge(&[
        "preview",
        &chain,
        "-o",
        &out,
        "--width",
        "96",
        "--height",
        "64",
        "--show",
        "lod",
        "--filter",
        "trilinear",
    ]);
    assert_eq!(code, 0, "{err}");
    let img = rgb(&out);
    // the bottom rows are magnified or near it: level 0-1, red to orange (no blue)
    let p = img.get_pixel(48, 63);
    assert!(p[0] == 255 && p[2] == 0, "{p:?}");
    // towards the horizon the level climbs past green (blue appears)
    assert!((16..40).any(|y| img.get_pixel(48, y)[2] > 200), "no high levels");
    let out = arg(dir.path(), "aniso.png");
    assert_eq!(texforge(&["preview", &chain, "-o", &out, "--width", "96", "--height", "64", "--show", "aniso"]).0, 0);
    // at the horizon the footprint is long and thin: red
    let img = rgb(&out);
    let p = img.get_pixel(48, 17);
    assert!(p[0] == 255 && p[2] == 0, "{p:?}");
}

#[test]
fn compare_lays_labelled_panels_side_by_side() {
    let dir = tempfile::tempdir().unwrap();
    let out = arg(dir.path(), "sheet.png");
    let (code, _, err) = texforge(&[
        "preview",
        &fixture("card-rgba8.png"),
        "-o",
        &out,
        "--width",
        "80",
        "--height",
        "48",
        "--compare",
        "nearest,trilinear,rip,aniso8,ewa,affine",
    ]);
    assert_eq!(code, 0, "{err}");
    let img = rgb(&out);
    // six panels 4 apart under an 11-pixel label strip
    assert_eq!(img.dimensions(), (6 * 80 + 5 * 4, 48 + 11));
    // the label's first glyph ('n') is drawn in white in the strip
    assert!((0..11).any(|y| (0..8).any(|x| img.get_pixel(x, y).0 == [255, 255, 255])));
    // nearest and trilinear differ towards the horizon
    let row = 11 + 16;
    assert!((0..80).any(|x| img.get_pixel(x, row) != img.get_pixel(x + 84, row)));
}

#[test]
fn an_environment_map_previews_as_a_mirror_ball() {
    let dir = tempfile::tempdir().unwrap();
    let sky = arg(dir.path(), "sky.ktx2");
    assert_eq!(texforge(&["env", &fixture("sky-latlong.exr"), "-o", &sky, "--to", "cube", "--mips"]).0, 0);
    for (input, extra) in [(sky.as_str(), vec![]), (&fixture("sky-latlong.exr"), vec!["--env", "latlong"])] {
        let out = arg(dir.path(), "ball.png");
        let mut args = vec!["preview", input, "-o", &out, "--width", "96", "--height", "96", "--orthographic"];
        args.extend(extra);
        let (code, _, err) = texforge(&args);
        assert_eq!(code, 0, "{err}");
        let img = rgb(&out);
        // the ball's top reflects the sky (blue), its bottom the ground (not blue); the
        // background's corners look straight ahead, at the horizon
        let (top, bottom) = (img.get_pixel(48, 12), img.get_pixel(48, 84));
        assert!(top[2] > top[0] + 20, "top {top:?}");
        assert!(bottom[2] < bottom[0] + 20, "bottom {bottom:?}");
    }
    // exposure scales linear colour: -1 EV halves it (the sRGB code of half is lower)
    let (a, b) = (arg(dir.path(), "a.png"), arg(dir.path(), "b.png"));
    assert_eq!(texforge(&["preview", &sky, "-o", &a, "--width", "32", "--height", "32"]).0, 0);
    assert_eq!(texforge(&["preview", &sky, "-o", &b, "--width", "32", "--height", "32", "--exposure", "-1"]).0, 0);
    assert!(rgb(&b).get_pixel(16, 4)[2] < rgb(&a).get_pixel(16, 4)[2]);
    // the sun is far above 1: clipped white over its disc without a tone map; reinhard (the
    // default for a float input into a PNG) brings all but its brightest texels below white
    let (none, tone) = (arg(dir.path(), "none.png"), arg(dir.path(), "tone.png"));
    let size = ["--width", "128", "--height", "128", "--orthographic"];
    let mut c = vec!["preview", &sky, "-o", &none, "--tonemap", "none"];
    c.extend(size);
    assert_eq!(texforge(&c).0, 0);
    let mut d = vec!["preview", &sky, "-o", &tone];
    d.extend(size);
    assert_eq!(texforge(&d).0, 0);
    let white = |p: &str| rgb(p).pixels().filter(|q| q.0 == [255, 255, 255]).count();
    assert!(white(&tone) < white(&none), "{} {}", white(&none), white(&tone));
}

#[test]
fn a_normal_map_previews_on_a_lit_ball() {
    let dir = tempfile::tempdir().unwrap();
    let normal = arg(dir.path(), "n.png");
    let height = fixture("height-16.png");
    assert_eq!(texforge(&["normal", &height, "-o", &normal, "--size", "1", "--height-range", "0.05"]).0, 0);
    let (up, down) = (arg(dir.path(), "up.png"), arg(dir.path(), "down.png"));
    let (code, _, err) = texforge(&["preview", &normal, "-o", &up, "--normal-map", "--width", "64", "--height", "64"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        texforge(&["preview", &normal, "-o", &down, "--normal-map", "--y-down", "--width", "64", "--height", "64"]).0,
        0
    );
    let (a, b) = (rgb(&up), rgb(&down));
    // grey shading on a grey background; the ball's lit upper left is brighter than its lower right
    assert_eq!(a.get_pixel(1, 1), b.get_pixel(1, 1));
    assert!(a.get_pixel(24, 24)[0] > a.get_pixel(44, 44)[0]);
    // --y-down reads the same texels with green flipped: some pixels change
    assert!((0..64).any(|y| (0..64).any(|x| a.get_pixel(x, y) != b.get_pixel(x, y))));
    // a two-channel map (x, y; z rebuilt) shows the same ball as the three-channel one
    let rg = arg(dir.path(), "rg.png");
    let make = ["normal", &height, "-o", &rg, "--encoding", "rg8", "--size", "1", "--height-range", "0.05"];
    assert_eq!(texforge(&make).0, 0);
    let from_rg = arg(dir.path(), "from-rg.png");
    assert_eq!(texforge(&["preview", &rg, "-o", &from_rg, "--normal-map", "--width", "64", "--height", "64"]).0, 0);
    let c = rgb(&from_rg);
    let worst = a.pixels().zip(c.pixels()).map(|(p, q)| (p[0] as i32 - q[0] as i32).abs()).max().unwrap();
    assert!(worst <= 3, "{worst} codes apart");
}

#[test]
fn a_height_map_bumps_the_lit_ball_as_its_normal_map_does() {
    let dir = tempfile::tempdir().unwrap();
    let height = fixture("height-16.png");
    let normal = arg(dir.path(), "n.exr");
    let units = ["--size", "1", "--height-range", "0.05"];
    let mut make = vec!["normal", &height, "-o", &normal, "--operator", "central"];
    make.extend(units);
    assert_eq!(texforge(&make).0, 0);
    let (bump, mapped) = (arg(dir.path(), "bump.png"), arg(dir.path(), "mapped.png"));
    let size = ["--width", "96", "--height", "96", "--filter", "nearest"];
    let mut a = vec!["preview", &height, "-o", &bump, "--height-map"];
    a.extend(units);
    a.extend(size);
    let (code, _, err) = texforge(&a);
    assert_eq!(code, 0, "{err}");
    let mut b = vec!["preview", &normal, "-o", &mapped, "--normal-map"];
    b.extend(size);
    assert_eq!(texforge(&b).0, 0);
    // the same normals (the half-float EXR rounds them): within an 8-bit code or two
    let (x, y) = (rgb(&bump), rgb(&mapped));
    let worst = x.pixels().zip(y.pixels()).map(|(p, q)| (p[0] as i32 - q[0] as i32).abs()).max().unwrap();
    assert!(worst <= 2, "{worst} codes apart");
    // and so on the lit plane, which is not the ball
    let (bump_plane, mapped_plane) = (arg(dir.path(), "bump-plane.png"), arg(dir.path(), "mapped-plane.png"));
    a[3] = &bump_plane;
    a.push("--plane");
    b[3] = &mapped_plane;
    b.push("--plane");
    assert_eq!(texforge(&a).0, 0);
    assert_eq!(texforge(&b).0, 0);
    let (p, q) = (rgb(&bump_plane), rgb(&mapped_plane));
    let worst = p.pixels().zip(q.pixels()).map(|(p, q)| (p[0] as i32 - q[0] as i32).abs()).max().unwrap();
    assert!(worst <= 2, "plane: {worst} codes apart");
    let unlike = p.pixels().zip(x.pixels()).filter(|(p, q)| p[0].abs_diff(q[0]) > 8).count();
    assert!(unlike > 1000, "the plane looks like the ball: {unlike}");
}

#[test]
fn bad_arguments_are_one_line_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let input = fixture("card-rgba8.png");
    let out = arg(dir.path(), "x.png");
    assert_fails(&["preview", &input, "-o", &out, "--filter", "anisotropic"], 2, "--filter", "nearest, bilinear");
    assert_fails(&["preview", &input, "-o", &out, "--filter", "aniso5000"], 2, "--filter", "1024");
    assert_fails(&["preview", &input, "-o", &out, "--compare", "nearest,blurry"], 2, "--compare", "blurry");
    assert_fails(&["preview", &input, "-o", &out, "--width", "0"], 2, "--width", "[1, 16384]");
    assert_fails(&["preview", &input, "-o", &out, "--ssaa", "17"], 2, "--ssaa", "[1, 16]");
    assert_fails(&["preview", &input, "-o", &arg(dir.path(), "x.ktx2")], 2, "x.ktx2", ".png");
    assert_fails(&["preview", &arg(dir.path(), "missing.png"), "-o", &out], 1, "missing.png", "");
    assert_fails(&["preview", &input, "-o", &out, "--env", "sphere"], 2, "--env", "latlong");
    assert_fails(&["preview", &input, "-o", &out, "--orthographic"], 2, "--orthographic", "environment");
    assert_fails(&["preview", &input, "-o", &out, "--env", "latlong"], 1, "card-rgba8.png", "2:1");
    assert_fails(&["preview", &input, "-o", &out, "--y-down"], 2, "--normal-map", "needs");
    assert_fails(&["preview", &input, "-o", &out, "--force"], 2, "--env", "needs");
    assert_fails(&["preview", &input, "-o", &out, "--normal-map", "--env", "latlong"], 2, "--normal-map", "one");
    assert_fails(&["preview", &input, "-o", &out, "--height-map", "--size", "0"], 2, "--size", "positive");
    assert_fails(&["preview", &input, "-o", &out, "--normal-map", "--filter", "rip"], 2, "--filter rip", "mip levels");
    assert_fails(&["preview", &input, "-o", &out, "--plane"], 2, "--plane", "needs");
    assert_fails(&["preview", &input, "-o", &out, "--normal-map", "--show", "lod"], 2, "--show", "ball");
    assert!(files_in(dir.path()).is_empty(), "{:?}", files_in(dir.path()));
}

#[test]
fn a_scene_file_previews_by_its_camera_and_compares_settings() {
    let dir = tempfile::tempdir().unwrap();
    let out = arg(dir.path(), "scene.png");
    let scene = fixture("preview/scene.toml");
    let (code, stdout, err) = texforge(&["preview", &scene, "-o", &out, "--width", "192", "--height", "108"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(stdout.trim(), format!("wrote {out} (PNG 8-bit RGB, 192x108, 1 level)"));
    let img = rgb(&out);
    // the sky above, the checker floor below: its two greys both appear near the bottom
    let p = img.get_pixel(96, 4);
    assert!(p[2] > p[0] + 15, "sky at the top: {p:?}");
    let bottom: Vec<u8> = (0..192).map(|x| img.get_pixel(x, 104)[1]).collect();
    let (lo, hi) = (bottom.iter().min().unwrap(), bottom.iter().max().unwrap());
    assert!(hi - lo > 60, "the checker shows at the bottom: {lo}..{hi}");
    // side by side, labelled: per pixel against per vertex, with and without shadows
    let sheet = arg(dir.path(), "sheet.png");
    let (code, _, err) = texforge(&[
        "preview",
        &scene,
        "-o",
        &sheet,
        "--width",
        "96",
        "--height",
        "54",
        "--compare",
        "phong,gouraud,no-shadows",
    ]);
    assert_eq!(code, 0, "{err}");
    let (w, h) = rgb(&sheet).dimensions();
    assert!(w == 3 * 96 + 2 * 4 && h > 54, "{w}x{h}");
}

#[test]
fn a_light_map_previews_on_its_mesh_and_a_scene_bakes_what_it_asks_for() {
    let dir = tempfile::tempdir().unwrap();
    let light = arg(dir.path(), "floor-light.exr");
    assert_eq!(texforge(&["lightmap", &fixture("lightmap/scene.toml"), "-o", &light, "--quiet"]).0, 0);
    let out = arg(dir.path(), "lit.png");
    let scene = fixture("lightmap/scene.toml");
    let (code, _, err) =
        texforge(&["preview", &light, "--scene", &scene, "-o", &out, "--width", "128", "--height", "72"]);
    assert_eq!(code, 0, "{err}");
    // a scene asking for the bake: the same picture as the file baked by `texforge lightmap`
    let baking = dir.path().join("baking.toml");
    let text = std::fs::read_to_string(&scene)
        .unwrap()
        .replace("albedo = [0.7, 0.65, 0.6]", "albedo = [0.7, 0.65, 0.6]\nlight_map = \"bake\"");
    let text = text.replace("file = \"", &format!("file = \"{}/", fixture("lightmap")));
    std::fs::write(&baking, text).unwrap();
    let baked = arg(dir.path(), "baked.png");
    let (code, _, err) =
        texforge(&["preview", &baking.to_string_lossy(), "-o", &baked, "--width", "128", "--height", "72"]);
    assert_eq!(code, 0, "{err}");
    // (the EXR file holds half floats: a code at most apart)
    let (a, b) = (rgb(&out), rgb(&baked));
    let worst = a.pixels().zip(b.pixels()).flat_map(|(p, q)| (0..3).map(move |c| p[c].abs_diff(q[c]))).max();
    assert!(worst.unwrap() <= 1, "{worst:?}");
    // bad uses: one line, exit 2, nothing written
    let bad = arg(dir.path(), "bad.png");
    assert_fails(
        &["preview", &light, "--scene", &scene, "-o", &bad, "--mesh", "lamp"],
        2,
        "--mesh",
        "no mesh named 'lamp'",
    );
    assert_fails(&["preview", &scene, "-o", &bad, "--normal-map"], 2, "--normal-map", "scene");
    assert_fails(&["preview", &scene, "-o", &bad, "--tessellation", "0"], 2, "--tessellation", "[1, 64]");
    assert_fails(&["preview", &scene, "-o", &bad, "--filter", "rip"], 2, "--filter rip", "mip levels");
    assert_fails(&["preview", &fixture("card-rgba8.png"), "-o", &bad, "--gouraud"], 2, "--gouraud", "scenes");
    assert!(!files_in(dir.path()).contains(&"bad.png".to_string()));
}
