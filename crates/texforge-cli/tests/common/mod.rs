//! Helpers shared by the integration tests: run the real binary, check the
//! one-line error contract.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// Run texforge with `args`; returns (exit code, stdout, stderr).
pub fn texforge(args: &[&str]) -> (i32, String, String) {
    let out: Output = Command::new(env!("CARGO_BIN_EXE_texforge")).args(args).output().expect("run texforge");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// Assert a failed run: exit `code`, exactly one line on stderr that names
/// `names` and contains `reason`.
pub fn assert_fails(args: &[&str], code: i32, names: &str, reason: &str) {
    let (c, _out, err) = texforge(args);
    assert_eq!(c, code, "exit code for {args:?}; stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected for {args:?}, got: {err}");
    assert!(err.contains(names), "stderr should name {names}: {err}");
    assert!(err.to_lowercase().contains(&reason.to_lowercase()), "stderr should say '{reason}': {err}");
    assert!(!err.contains("panicked"), "panic for {args:?}: {err}");
}

/// The files in `dir` (to check that a failed run left nothing behind).
pub fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// A path inside `dir` as a String argument.
pub fn arg(dir: &Path, name: &str) -> String {
    dir.join(name).to_string_lossy().into_owned()
}
