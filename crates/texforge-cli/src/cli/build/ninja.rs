//! `texforge build --emit-ninja FILE`: the manifest's jobs as a Ninja file,
//! one edge per job running the same command `texforge build` runs, with its
//! depfile (every file the job read, so ninja tracks a scene's meshes and
//! textures) and restat (an output rewritten with the same bytes stops the
//! rebuild there; texforge's outputs are deterministic).
//!
//! An output pattern with `{level}`, `{face}`, `{x}`, `{y}`, `{mesh}` or `{layer}` names files
//! known only once the job has run: that edge's output is a stamp file, and
//! its depfile names the stamp (ninja requires a depfile's targets to be the
//! edge's own outputs).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::manifest::{Manifest, normalize, path_arg};

/// A path as Ninja reads it: `$`, space and `:` escaped with `$`.
fn escape(p: &Path) -> String {
    let mut out = String::new();
    for c in path_arg(p).chars() {
        if matches!(c, '$' | ' ' | ':') {
            out.push('$');
        }
        out.push(c);
    }
    out
}

/// A command-line word as /bin/sh reads it inside a Ninja command (and `$` for Ninja).
fn shell(word: &str) -> String {
    let plain = !word.is_empty() && word.chars().all(|c| c.is_ascii_alphanumeric() || "-_=./,+:@%".contains(c));
    let w = if plain { word.to_string() } else { format!("'{}'", word.replace('\'', "'\\''")) };
    w.replace('$', "$$")
}

fn has_pattern(p: &Path) -> bool {
    ["{level}", "{face}", "{x}", "{y}", "{mesh}", "{layer}"].iter().any(|t| path_arg(p).contains(t))
}

/// The Ninja file for `manifest`, every path absolute, run by `exe`.
pub fn emit(manifest: &Manifest, exe: &Path, deps: &[Vec<usize>]) -> String {
    let cwd = std::env::current_dir().unwrap_or_default();
    let abs = |p: &Path| -> PathBuf { normalize(&cwd.join(p)) };
    let state = abs(&manifest.out.join(".texforge").join("ninja"));
    let mut s = String::new();
    let _ =
        writeln!(s, "# written by `texforge build --emit-ninja` from {}; run `ninja -f FILE`", manifest.path.display());
    let _ = writeln!(s, "ninja_required_version = 1.10\n");
    let _ = writeln!(s, "texforge = {}\n", shell(&path_arg(exe)));
    let _ = writeln!(s, "rule texforge");
    let _ = writeln!(s, "  command = $texforge -q $args --depfile $depfile $stamp");
    let _ = writeln!(s, "  depfile = $depfile\n  deps = gcc\n  restat = 1\n  description = texforge $step $id\n");
    let outputs: Vec<PathBuf> = manifest
        .jobs
        .iter()
        .map(|j| if has_pattern(&j.output) { state.join(format!("{}.stamp", j.file_stem())) } else { abs(&j.output) })
        .collect();
    for (k, job) in manifest.jobs.iter().enumerate() {
        let out = &outputs[k];
        let mut command: Vec<String> = job.command();
        command[1] = path_arg(&abs(&job.input));
        command[3] = path_arg(&abs(&job.output));
        // path options in the arguments are already resolved; make them absolute too
        for a in &mut command[4..] {
            if let Some(v) = a.strip_prefix("--scene=") {
                *a = format!("--scene={}", path_arg(&abs(Path::new(v))));
            }
        }
        let args: Vec<String> = command.iter().map(|w| shell(w)).collect();
        // an edge after another reads its output (the stamp where that one is a pattern)
        let mut implicit: Vec<String> = job.needs.iter().map(|p| escape(&abs(p))).collect();
        implicit
            .extend(deps[k].iter().filter(|&&d| has_pattern(&manifest.jobs[d].output)).map(|&d| escape(&outputs[d])));
        // beside the edge's output: ninja reads it into its log and removes it
        let depfile = PathBuf::from(format!("{}.d", path_arg(out)));
        let _ = write!(s, "build {}: texforge {}", escape(out), escape(&abs(&job.input)));
        if !implicit.is_empty() {
            let _ = write!(s, " | {}", implicit.join(" "));
        }
        let _ = writeln!(s);
        let _ = writeln!(s, "  id = {}", job.id.replace('$', "$$"));
        let _ = writeln!(s, "  step = {}", job.step);
        let _ = writeln!(s, "  args = {}", args.join(" "));
        let _ = writeln!(s, "  depfile = {}", escape(&depfile));
        if has_pattern(&job.output) {
            let stamp = shell(&path_arg(out));
            let _ = writeln!(s, "  stamp = --depfile-target {stamp} && touch {stamp}");
        }
        let _ = writeln!(s);
    }
    s
}
