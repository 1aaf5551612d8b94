//! `texforge build` and `--depfile`: a manifest built twice (the second time
//! all cached) and with --jobs 1 and 2 gives the same bytes as the
//! subcommands; one changed input rebuilds only its dependents; a failing
//! job leaves the others built; a killed build leaves no partial output; a
//! depfile lists every file a scene reads; the Ninja file builds the same.

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::texforge;

const FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fixtures");

/// A project folder: two albedo PNGs, a height map, a sky, the light-map scene, and a manifest.
fn project(extra: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir_all(d.join("textures")).unwrap();
    std::fs::create_dir_all(d.join("lightmap")).unwrap();
    let f = Path::new(FIXTURES);
    std::fs::copy(f.join("card-rgba8.png"), d.join("textures/card_albedo.png")).unwrap();
    std::fs::copy(f.join("card-rgba8.png"), d.join("textures/tile_albedo.png")).unwrap();
    std::fs::copy(f.join("height-16.png"), d.join("textures/stone_height.png")).unwrap();
    std::fs::copy(f.join("sky-latlong.exr"), d.join("sky.exr")).unwrap();
    for m in ["scene.toml", "floor.obj", "box.obj"] {
        std::fs::copy(f.join("lightmap").join(m), d.join("lightmap").join(m)).unwrap();
    }
    let manifest = format!(
        r#"
[defaults.mip]
filter = "kaiser"

[groups.normals.normal]
height-range = 0.05
size = 1

[[asset]]
input = "textures/*_albedo.png"
[[asset.step]]
step = "mip"
output = "{{match}}.ktx2"
[[asset.step]]
step = "preview"
input = "{{out}}/{{match}}.ktx2"
output = "{{match}}-preview.png"
options = {{ compare = ["nearest", "trilinear"], width = 96, height = 64 }}

[[asset]]
group = "normals"
name = "stone"
input = "textures/stone_height.png"
[[asset.step]]
step = "normal"
output = "stone_normal.ktx2"
options = {{ mips = true }}

[[asset]]
input = "sky.exr"
[[asset.step]]
step = "env"
output = "sky_{{face}}.exr"
options = {{ to = "faces", size = 16 }}
[[asset.step]]
step = "env"
output = "sky_bc6h.ktx2"
options = {{ to = "cube", size = 16, format = "bc6h", zstd = 3 }}

[[asset]]
name = "room"
input = "lightmap/scene.toml"
[[asset.step]]
step = "lightmap"
output = "room-light.exr"
{extra}"#
    );
    std::fs::write(d.join("assets.toml"), manifest).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The files in `dir` (not its folders: the build's own state): name -> BLAKE3 of the bytes.
fn outputs(dir: &Path) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let name = e.file_name().to_string_lossy().into_owned();
        if e.file_type().unwrap().is_file() {
            m.insert(name, blake3::hash(&std::fs::read(e.path()).unwrap()).to_hex().to_string());
        }
    }
    m
}

fn build(dir: &Path, args: &[&str]) -> (i32, String, String) {
    let manifest = dir.join("assets.toml");
    let mut all = vec!["build", s(&manifest)];
    all.extend_from_slice(args);
    texforge(&all)
}

fn report(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// Job id -> status in a report.
fn statuses(r: &serde_json::Value) -> BTreeMap<String, String> {
    r["jobs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| (j["id"].as_str().unwrap().into(), j["status"].as_str().unwrap().into()))
        .collect()
}

#[test]
fn a_manifest_builds_once_then_is_cached_and_any_job_count_gives_the_same_bytes() {
    let dir = project("");
    let d = dir.path();
    let rep = d.join("report.json");
    let (code, out, err) = build(d, &["--jobs", "1", "--report", s(&rep)]);
    assert_eq!(code, 0, "{err}");
    let first = report(&rep);
    assert_eq!(first["summary"]["built"], 8, "{out}");
    let built = outputs(&d.join("build"));
    let names: Vec<&str> = built.keys().map(String::as_str).collect();
    for want in [
        "card.ktx2",
        "tile.ktx2",
        "card-preview.png",
        "stone_normal.ktx2",
        "sky_px.exr",
        "sky_nz.exr",
        "room-light.exr",
    ] {
        assert!(names.contains(&want), "{want} missing: {names:?}");
    }
    assert_eq!(out.lines().filter(|l| l.starts_with("built ")).count(), 8, "one line a job: {out}");
    // a job's outputs are the subcommand's own bytes
    let direct = d.join("direct.ktx2");
    let (c, _, e) =
        texforge(&["mip", s(&d.join("textures/card_albedo.png")), "-o", s(&direct), "--filter", "kaiser", "-q"]);
    assert_eq!(c, 0, "{e}");
    assert_eq!(blake3::hash(&std::fs::read(&direct).unwrap()).to_hex().to_string(), built["card.ktx2"]);
    // the report's hashes are the files' own
    let job = first["jobs"].as_array().unwrap().iter().find(|j| j["id"] == "card/mip").unwrap();
    assert_eq!(job["outputs"][0]["blake3"], built["card.ktx2"]);
    assert_eq!(job["options"]["filter"], "kaiser");
    // each step's own figures, as its subcommand computed them
    let figures =
        |id: &str| first["jobs"].as_array().unwrap().iter().find(|j| j["id"] == id).unwrap()["figures"].clone();
    assert_eq!(figures("card/mip")["levels"], 7);
    let slope = figures("stone/normal")["slope_max_deg"].as_f64().unwrap();
    assert!(slope > 1.0 && slope < 90.0, "{slope}");
    let energy = figures("sky/env")["energy_error"].as_array().unwrap().clone();
    assert_eq!(energy.len(), 3);
    assert!(energy.iter().all(|e| e.as_f64().unwrap().abs() < 1e-3), "{energy:?}");
    let floor = figures("room/lightmap")["mesh floor"].clone();
    assert!(floor["valid"].as_u64().unwrap() > 0 && floor["samples"].as_u64().unwrap() > 0, "{floor}");

    // again: nothing to do, every job cached, the same files
    let (code, _, err) = build(d, &["--report", s(&rep)]);
    assert_eq!(code, 0);
    assert!(err.contains("nothing to do: 8 jobs up to date"), "{err}");
    let again = report(&rep);
    assert!(statuses(&again).values().all(|s| s == "cached"));
    assert_eq!(again["jobs"][0]["figures"], first["jobs"][0]["figures"], "a cached job reports its recorded figures");
    assert_eq!(outputs(&d.join("build")), built);

    // two jobs at once, into another folder: the same bytes
    let other = d.join("other");
    let (code, _, err) = build(d, &["--jobs", "2", "--out", s(&other), "-q"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(outputs(&other), built);
    // --force runs everything again, to the same bytes
    let (code, _, _) = build(d, &["--force", "--report", s(&rep), "-q"]);
    assert_eq!(code, 0);
    assert_eq!(report(&rep)["summary"]["built"], 8);
    assert_eq!(outputs(&d.join("build")), built);
}

#[test]
fn one_changed_input_rebuilds_only_what_depends_on_it() {
    let dir = project("");
    let d = dir.path();
    assert_eq!(build(d, &["-q"]).0, 0);
    let before = outputs(&d.join("build"));
    // new content for one albedo: its mip and its preview run, nothing else
    std::fs::copy(Path::new(FIXTURES).join("height-16.png"), d.join("textures/tile_albedo.png")).unwrap();
    let rep = d.join("report.json");
    let (code, _, err) = build(d, &["--report", s(&rep), "--dry-run"]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = build(d, &["--report", s(&rep)]);
    assert_eq!(code, 0, "{err}");
    let st = statuses(&report(&rep));
    for (id, want) in [
        ("tile/mip", "built"),
        ("tile/preview", "built"),
        ("card/mip", "cached"),
        ("card/preview", "cached"),
        ("stone/normal", "cached"),
        ("sky/env", "cached"),
        ("room/lightmap", "cached"),
    ] {
        assert_eq!(st[id], want, "{id}: {st:?}");
    }
    let after = outputs(&d.join("build"));
    assert_ne!(after["tile.ktx2"], before["tile.ktx2"]);
    assert_eq!(after["card.ktx2"], before["card.ktx2"]);
    // touching a file without changing it rebuilds nothing (hashes, not times)
    let t = std::fs::File::options().append(true).open(d.join("textures/card_albedo.png")).unwrap();
    t.set_modified(std::time::SystemTime::now()).unwrap();
    let (_, _, err) = build(d, &[]);
    assert!(err.contains("nothing to do"), "{err}");
    // a mesh of the scene is an input of the light map, found through the job's depfile
    let mut obj = std::fs::read_to_string(d.join("lightmap/box.obj")).unwrap();
    obj.push_str("\n# edited\n");
    std::fs::write(d.join("lightmap/box.obj"), obj).unwrap();
    build(d, &["--report", s(&rep), "-q"]);
    let st = statuses(&report(&rep));
    assert_eq!(st["room/lightmap"], "built");
    assert_eq!(st.values().filter(|s| *s == "built").count(), 1, "{st:?}");
}

#[test]
fn a_failing_job_leaves_the_others_built_and_no_partial_file() {
    let dir = project(
        r#"
[[asset]]
name = "broken"
input = "textures/broken.png"
[[asset.step]]
step = "mip"
output = "broken.ktx2"
[[asset.step]]
step = "preview"
input = "{out}/broken.ktx2"
output = "broken-preview.png"
"#,
    );
    let d = dir.path();
    let png = std::fs::read(Path::new(FIXTURES).join("card-rgba8.png")).unwrap();
    std::fs::write(d.join("textures/broken.png"), &png[..png.len() / 2]).unwrap();
    let rep = d.join("report.json");
    let (code, out, err) = build(d, &["--report", s(&rep)]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("asset 'broken', step mip") && err.contains("broken.png"), "{err}");
    assert!(out.contains("skipped broken/preview: broken/mip failed"), "{out}");
    assert!(!err.contains("panicked"), "{err}");
    let st = statuses(&report(&rep));
    assert_eq!(st["broken/mip"], "failed");
    assert_eq!(st["broken/preview"], "skipped");
    assert_eq!(st.values().filter(|s| *s == "built").count(), 8, "{st:?}");
    let files = common::files_in(&d.join("build"));
    assert!(!files.iter().any(|f| f.starts_with("broken") || f.ends_with(".tmp")), "{files:?}");
    // mended, the next build does only the broken asset's jobs
    std::fs::write(d.join("textures/broken.png"), &png).unwrap();
    let (code, _, err) = build(d, &["--report", s(&rep)]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(report(&rep)["summary"]["built"], 2);
}

#[test]
fn manifest_mistakes_name_the_file_the_line_and_the_key() {
    let dir = project("");
    let d = dir.path();
    let text = std::fs::read_to_string(d.join("assets.toml")).unwrap();
    for (from, to, says) in [
        ("filter = \"kaiser\"", "filtr = \"kaiser\"", ":3: step mip has no option 'filtr'"),
        ("filter = \"kaiser\"", "filter = \"kaiserx\"", ":3: 'filter': invalid value 'kaiserx'"),
        ("[defaults.mip]", "outt = 1\n[defaults.mip]", ":2: unknown field `outt`"),
        ("step = \"env\"", "step = \"envv\"", "unknown step 'envv'"),
        ("group = \"normals\"", "group = \"normal\"", "unknown group 'normal'"),
        ("input = \"sky.exr\"", "input = \"nosky*.exr\"", "matches no file"),
        (
            "options = { mips = true }",
            "options = { mips = true, output = \"x\" }",
            "'output' is set by texforge build itself",
        ),
    ] {
        std::fs::write(d.join("assets.toml"), text.replacen(from, to, 1)).unwrap();
        let (code, out, err) = build(d, &[]);
        assert_eq!(code, 1, "{to}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains("assets.toml") && err.contains(says), "{to}: {err}");
        assert!(out.is_empty() && !d.join("build").exists(), "nothing runs: {out}");
    }
    // a job that reads its own output, two jobs writing one file
    for (steps, says) in [
        (
            "[[asset.step]]\nstep = \"mip\"\ninput = \"{out}/loop.ktx2\"\noutput = \"loop.ktx2\"\n",
            "depends on its own output",
        ),
        (
            "[[asset.step]]\nstep = \"mip\"\noutput = \"same.ktx2\"\n[[asset.step]]\nstep = \"convert\"\noutput = \"same.ktx2\"\n",
            "both write",
        ),
    ] {
        std::fs::write(d.join("assets.toml"), format!("[[asset]]\ninput = \"sky.exr\"\n{steps}")).unwrap();
        let (code, _, err) = build(d, &[]);
        assert_eq!(code, 1, "{err}");
        assert!(err.contains(says) && err.lines().count() == 1, "{err}");
    }
    // no manifest at all
    std::fs::remove_file(d.join("assets.toml")).unwrap();
    let (code, _, err) = build(d, &[]);
    assert_eq!(code, 1);
    assert!(err.contains("assets.toml") && err.lines().count() == 1, "{err}");
}

#[cfg(unix)]
#[test]
fn a_killed_build_leaves_no_partial_output_and_the_next_one_completes() {
    use std::os::unix::process::CommandExt;
    let dir = project("");
    let d = dir.path();
    // the reference: a whole build elsewhere
    let whole = d.join("whole");
    assert_eq!(build(d, &["--out", s(&whole), "-q"]).0, 0);
    let reference = outputs(&whole);
    for delay_ms in [30u64, 120, 400] {
        let out = d.join(format!("killed{delay_ms}"));
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_texforge"))
            .args(["build", s(&d.join("assets.toml")), "--out", s(&out), "--jobs", "2", "-q"])
            .process_group(0)
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        // the build and the jobs it runs, all at once
        let _ = std::process::Command::new("kill").args(["-KILL", "--", &format!("-{}", child.id())]).status();
        let _ = child.wait();
        std::thread::sleep(std::time::Duration::from_millis(50));
        if out.exists() {
            // every file in place is whole: the bytes of the complete build
            for (name, bytes) in outputs(&out) {
                if !name.starts_with('.') {
                    assert_eq!(Some(&bytes), reference.get(&name), "{name} after a kill at {delay_ms} ms");
                }
            }
        }
        let (code, _, err) = build(d, &["--out", s(&out), "-q"]);
        assert_eq!(code, 0, "{err}");
        let after = outputs(&out);
        assert_eq!(after, reference, "after a kill at {delay_ms} ms, the next build completes");
    }
}

/// A glTF triangle whose buffer is a separate .bin file.
fn gltf_with_bin(dir: &Path) {
    let pos: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]];
    let uv: [[f32; 2]; 3] = [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]];
    let mut bin: Vec<u8> = vec![];
    for p in pos {
        for c in p {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for t in uv {
        for c in t {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    std::fs::write(dir.join("tri.bin"), &bin).unwrap();
    let gltf = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"TEXCOORD_0":1}},"indices":2}}]}}],
"buffers":[{{"uri":"tri.bin","byteLength":{}}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":24}},{{"buffer":0,"byteOffset":60,"byteLength":6}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,0,1]}},
{{"bufferView":1,"componentType":5126,"count":3,"type":"VEC2"}},{{"bufferView":2,"componentType":5123,"count":3,"type":"SCALAR"}}]}}"#,
        bin.len()
    );
    std::fs::write(dir.join("tri.gltf"), gltf).unwrap();
}

fn depfile_inputs(path: &Path) -> Vec<PathBuf> {
    let text = std::fs::read_to_string(path).unwrap();
    let (_, deps) = text.split_once(": ").unwrap_or((&text, ""));
    deps.split(['\\', '\n', ' ']).filter(|w| !w.is_empty()).map(PathBuf::from).collect()
}

#[test]
fn a_depfile_lists_every_file_a_scene_reads() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let f = Path::new(FIXTURES);
    std::fs::copy(f.join("lightmap/floor.obj"), d.join("floor.obj")).unwrap();
    std::fs::copy(f.join("card-rgba8.png"), d.join("albedo.png")).unwrap();
    std::fs::copy(f.join("sky-latlong.exr"), d.join("sky.exr")).unwrap();
    gltf_with_bin(d);
    std::fs::write(
        d.join("scene.toml"),
        "[settings]\nresolution = 8\nsamples = 8\n\n[[mesh]]\nname = \"floor\"\nfile = \"floor.obj\"\nalbedo_texture = \"albedo.png\"\n\n[[mesh]]\nname = \"tri\"\nfile = \"tri.gltf\"\nuv_set = 0\nbake = false\n\n[sky]\nenvironment = \"sky.exr\"\n",
    )
    .unwrap();
    let (out, dep) = (d.join("light.exr"), d.join("light.d"));
    let (code, _, err) = texforge(&["lightmap", s(&d.join("scene.toml")), "-o", s(&out), "--depfile", s(&dep), "-q"]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&dep).unwrap();
    assert!(text.starts_with(&format!("{}:", out.display())), "{text}");
    let inputs = depfile_inputs(&dep);
    for name in ["scene.toml", "floor.obj", "albedo.png", "tri.gltf", "tri.bin", "sky.exr"] {
        assert!(inputs.contains(&d.join(name)), "{name} missing from {text}");
    }
    assert_eq!(inputs.len(), 6, "each file once: {text}");
    // a failed run writes no depfile
    std::fs::remove_file(&dep).unwrap();
    std::fs::remove_file(d.join("tri.bin")).unwrap();
    let (code, _, _) = texforge(&["lightmap", s(&d.join("scene.toml")), "-o", s(&out), "--depfile", s(&dep), "-q"]);
    assert_eq!(code, 1);
    assert!(!dep.exists());
    // every output of a set is a target; --depfile-target names one instead
    let dep = d.join("mip.d");
    let (code, _, err) =
        texforge(&["mip", s(&d.join("albedo.png")), "-o", s(&d.join("m{level}.png")), "--depfile", s(&dep), "-q"]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&dep).unwrap();
    let targets = text.split_once(':').unwrap().0;
    assert_eq!(
        targets.split(' ').count(),
        common::files_in(d).iter().filter(|f| f.starts_with('m') && f.ends_with(".png")).count(),
        "{text}"
    );
    let stamp = d.join("mips.stamp");
    texforge(&[
        "mip",
        s(&d.join("albedo.png")),
        "-o",
        s(&d.join("m{level}.png")),
        "--depfile",
        s(&dep),
        "--depfile-target",
        s(&stamp),
        "-q",
    ]);
    assert!(std::fs::read_to_string(&dep).unwrap().starts_with(&format!("{}:", stamp.display())));
}

#[test]
fn the_ninja_file_builds_the_same_outputs() {
    let Ok(status) = std::process::Command::new("ninja").arg("--version").output() else {
        println!("skipped: ninja is not installed (Debian: ninja-build)");
        return;
    };
    assert!(status.status.success());
    let dir = project("");
    let d = dir.path();
    assert_eq!(build(d, &["-q"]).0, 0);
    let reference = outputs(&d.join("build"));
    let (nout, file) = (d.join("ninja-out"), d.join("build.ninja"));
    let (code, _, err) = build(d, &["--out", s(&nout), "--emit-ninja", s(&file)]);
    assert_eq!(code, 0, "{err}");
    let run = |args: &[&str]| {
        std::process::Command::new("ninja").args(["-f", s(&file)]).args(args).current_dir(d).output().unwrap()
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stdout));
    let built: BTreeMap<String, String> = outputs(&nout).into_iter().filter(|(n, _)| !n.ends_with(".d")).collect();
    assert_eq!(built, reference);
    let o = run(&[]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("no work to do"), "{}", String::from_utf8_lossy(&o.stdout));
    // ninja tracks what the depfiles named: a mesh of the scene
    let mut obj = std::fs::read_to_string(d.join("lightmap/box.obj")).unwrap();
    obj.push_str("\n# edited\n");
    std::fs::write(d.join("lightmap/box.obj"), obj).unwrap();
    let o = run(&["-d", "explain"]);
    let text = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(text.contains("[1/1]") && text.contains("room/lightmap"), "{text}");
}

#[test]
fn the_demo_builds_every_output_then_is_all_cached_with_the_same_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let (code, stdout, err) = texforge(&["demo", "--out", s(&out)]);
    assert_eq!(code, 0, "{err}");
    let first = outputs(&out);
    for name in [
        "stone_normal.ktx2",
        "stone_albedo.ktx2",
        "sky_cube.ktx2",
        "sky_latlong.exr",
        "room_floor_light.exr",
        "preview_room.png",
        "contact_sheet.png",
        "report.json",
    ] {
        assert!(first.contains_key(name), "{name} missing: {first:?}");
        assert!(stdout.contains(name), "the demo says what {name} is: {stdout}");
    }
    let (code, _, err) = texforge(&["demo", "--out", s(&out), "--jobs", "1"]);
    assert_eq!(code, 0);
    assert!(err.contains("nothing to do: 11 jobs up to date"), "{err}");
    let mut second = outputs(&out);
    let mut first = first;
    // the report differs in its times and statuses only
    first.remove("report.json");
    second.remove("report.json");
    assert_eq!(first, second);
    assert!(statuses(&report(&out.join("report.json"))).values().all(|s| s == "cached"));
    // from scratch with one job at a time (the first run: one per core), and with two: the same bytes
    for jobs in ["1", "2"] {
        let other = dir.path().join(format!("demo-jobs{jobs}"));
        let (code, _, err) = texforge(&["demo", "--out", s(&other), "--jobs", jobs, "-q"]);
        assert_eq!(code, 0, "{err}");
        let mut again = outputs(&other);
        again.remove("report.json");
        assert_eq!(again, first, "--jobs {jobs}");
    }
}

/// Outputs of jobs the manifest no longer has are removed (an input gone from
/// a glob, a step taken out), one line each; a file changed since the build
/// wrote it is kept; `--dry-run` and `--keep-stale` remove nothing; the rest
/// stays as it was, up to date.
#[test]
fn outputs_of_jobs_no_longer_in_the_manifest_are_removed() {
    let dir = project("");
    let d = dir.path();
    let out = d.join("build");
    assert_eq!(build(d, &["-q"]).0, 0);
    let before = outputs(&out);
    for f in ["tile.ktx2", "tile-preview.png", "sky_bc6h.ktx2"] {
        assert!(before.contains_key(f), "{f}: {before:?}");
    }
    // the tile albedo leaves the glob, the cube step leaves the manifest, one of its files is edited
    std::fs::remove_file(d.join("textures/tile_albedo.png")).unwrap();
    let manifest = std::fs::read_to_string(d.join("assets.toml")).unwrap();
    let cube = "[[asset.step]]\nstep = \"env\"\noutput = \"sky_bc6h.ktx2\"\n\
                options = { to = \"cube\", size = 16, format = \"bc6h\", zstd = 3 }\n";
    assert!(manifest.contains(cube));
    std::fs::write(d.join("assets.toml"), manifest.replace(cube, "")).unwrap();
    std::fs::write(out.join("tile-preview.png"), b"edited by hand").unwrap();
    // a dry run and --keep-stale say or do nothing to them
    let (code, stdout, err) = build(d, &["--dry-run"]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("would remove") && stdout.contains("tile.ktx2"), "{stdout}");
    assert!(out.join("tile.ktx2").exists());
    let (code, stdout, err) = build(d, &["--keep-stale"]);
    assert_eq!(code, 0, "{err}");
    assert!(!stdout.contains("remove"), "{stdout}");
    assert!(out.join("tile.ktx2").exists() && out.join("sky_bc6h.ktx2").exists());
    // the build removes them: one line a file, the edited one kept
    let (code, stdout, err) = build(d, &[]);
    assert_eq!(code, 0, "{err}");
    for (file, job) in [("tile.ktx2", "tile/mip"), ("sky_bc6h.ktx2", "sky/env#1")] {
        let line = format!("removed {} (job {job} is no longer in the manifest)", out.join(file).display());
        assert!(stdout.lines().any(|l| l == line), "{line}\n{stdout}");
        assert!(!out.join(file).exists(), "{file}");
    }
    assert!(stdout.contains(&format!("kept {}: job tile/preview", out.join("tile-preview.png").display())), "{stdout}");
    assert!(out.join("tile-preview.png").exists());
    assert!(err.contains("nothing to do"), "{err}");
    let mut after = outputs(&out);
    after.remove("tile-preview.png");
    let mut kept = before.clone();
    for f in ["tile.ktx2", "tile-preview.png", "sky_bc6h.ktx2"] {
        kept.remove(f);
    }
    assert_eq!(after, kept, "the other outputs are as they were");
    // once removed, they leave the record: the next build says nothing of them
    let (_, stdout, _) = build(d, &[]);
    assert!(!stdout.contains("removed") && !stdout.contains("kept"), "{stdout}");
}
