//! The Bazel rules (bazel/defs.bzl) on the demo's inputs: built twice with
//! a disk cache, the second build (after `bazel clean`) is all cache hits,
//! and every output equals `texforge build`'s. Skips, saying so, where no
//! `bazel` runs (Debian: bazel-bootstrap, Bazel 4.2, works offline).

use crate::common;

use std::path::Path;
use std::process::Command;

const BUILD: &str = r#"load("@texforge_rules//:defs.bzl", "texforge_env", "texforge_lightmap", "texforge_mip", "texforge_normal", "texforge_preview")

texforge_normal(
    name = "stone_normal",
    src = "stone_height.png",
    out = "stone_normal.ktx2",
    options = ["--mips", "--height-range=0.04", "--size=1", "--address=wrap"],
)

texforge_preview(
    name = "preview_stone_normal",
    src = ":stone_normal",
    out = "preview_stone_normal.png",
    options = ["--normal-map", "--width=320", "--height=240"],
)

texforge_mip(name = "stone_albedo", src = "stone_albedo.png", out = "stone_albedo.ktx2", options = ["--coverage=0.5", "--address=wrap"])

texforge_env(name = "sky_cube", src = "sky.exr", out = "sky_cube.ktx2", options = ["--to=cube", "--size=128", "--mips"])

texforge_env(name = "sky_latlong", src = ":sky_cube", out = "sky_latlong.exr", options = ["--to=latlong", "--size=256"])

texforge_env(name = "sky_faces", src = "sky.exr", out = "sky_{face}.exr", options = ["--to=faces", "--size=32"])

texforge_lightmap(name = "room_light", src = "room.toml", out = "room_floor_light.exr", data = ["stone_albedo.png", "sky.exr"])

texforge_preview(
    name = "preview_room_light",
    src = ":room_light",
    scene = "room.toml",
    out = "preview_room_light.png",
    data = ["stone_albedo.png", "sky.exr"],
    options = ["--width=320", "--height=240"],
)
"#;

fn bazel(workspace: &Path, root: &Path, args: &[&str]) -> std::process::Output {
    Command::new("bazel")
        .arg("--batch")
        .arg(format!("--output_user_root={}", root.display()))
        .args(args)
        .current_dir(workspace)
        .output()
        .expect("run bazel")
}

#[test]
fn bazel_builds_the_demo_through_the_rules_and_the_second_build_is_all_cache_hits() {
    match Command::new("bazel").arg("--version").output() {
        Ok(o) if o.status.success() => {}
        _ => {
            println!("skipped: bazel is not installed (Debian: bazel-bootstrap)");
            return;
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // the demo: its inputs, and what texforge build makes of them
    let demo = d.join("demo");
    let (code, _, err) = common::texforge(&["demo", "--out", demo.to_str().unwrap(), "-q"]);
    assert_eq!(code, 0, "{err}");
    let ws = d.join("ws");
    std::fs::create_dir_all(&ws).unwrap();
    for f in ["stone_height.png", "stone_albedo.png", "sky.exr", "room.toml"] {
        std::fs::copy(demo.join("src").join(f), ws.join(f)).unwrap();
    }
    let rules = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bazel").canonicalize().unwrap();
    std::fs::write(
        ws.join("WORKSPACE"),
        format!(
            "local_repository(name = \"texforge_rules\", path = \"{}\")\nload(\"@texforge_rules//:defs.bzl\", \"texforge_local\")\ntexforge_local(name = \"texforge\", path = \"{}\")\n",
            rules.display(),
            env!("CARGO_BIN_EXE_texforge")
        ),
    )
    .unwrap();
    std::fs::write(ws.join("BUILD.bazel"), BUILD).unwrap();
    let (root, cache) = (d.join("bazel-root"), d.join("disk-cache"));
    let cache_flag = format!("--disk_cache={}", cache.display());
    let first = bazel(&ws, &root, &["build", "//...", &cache_flag]);
    let text = String::from_utf8_lossy(&first.stderr).to_string();
    if !first.status.success() && text.contains("FATAL") && !text.contains("Build did NOT complete") {
        println!("skipped: bazel cannot start here: {}", text.lines().find(|l| l.contains("FATAL")).unwrap_or(""));
        return;
    }
    assert!(first.status.success(), "{text}");
    let outputs = [
        "stone_normal.ktx2",
        "preview_stone_normal.png",
        "stone_albedo.ktx2",
        "sky_cube.ktx2",
        "sky_latlong.exr",
        "room_floor_light.exr",
        "preview_room_light.png",
    ];
    let bin = ws.join("bazel-bin");
    for f in outputs {
        assert_eq!(
            std::fs::read(bin.join(f)).unwrap(),
            std::fs::read(demo.join(f)).unwrap(),
            "{f}: Bazel and texforge build differ"
        );
    }
    for face in ["px", "nx", "py", "ny", "pz", "nz"] {
        assert!(bin.join(format!("sky_{face}.exr")).is_file(), "{face}");
    }
    // from nothing but the disk cache: every action a cache hit, the same bytes
    let clean = bazel(&ws, &root, &["clean"]);
    assert!(clean.status.success());
    let second = bazel(&ws, &root, &["build", "//...", &cache_flag]);
    let text = String::from_utf8_lossy(&second.stderr).to_string();
    assert!(second.status.success(), "{text}");
    let line = text.lines().find(|l| l.contains(" processes: ")).unwrap_or_default().to_string();
    assert!(
        line.contains("8 remote cache hit") && !line.contains("linux-sandbox") && !line.contains("local"),
        "{line}"
    );
    for f in outputs {
        assert_eq!(std::fs::read(bin.join(f)).unwrap(), std::fs::read(demo.join(f)).unwrap(), "{f} from the cache");
    }
    let _ = bazel(&ws, &root, &["shutdown"]);
    // Bazel leaves its output base read-only; make it removable with the temporary folder
    let _ = Command::new("chmod").args(["-R", "u+w"]).arg(&root).status();
}
