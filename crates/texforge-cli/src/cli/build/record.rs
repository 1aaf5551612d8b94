//! What the last build did: per job its command, texforge's version, and the
//! hashes of every file it read and wrote (`OUT/.texforge/record.json`). A
//! job is up to date when all of them still match.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// A file and the BLAKE3 hash of its bytes (hex).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileHash {
    pub path: PathBuf,
    pub blake3: String,
}

/// One job's last successful run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    pub version: String,
    pub command: Vec<String>,
    pub inputs: Vec<FileHash>,
    pub outputs: Vec<FileHash>,
    /// The step's own figures (`texforge --figures`): levels, coverage, slopes, energy error, texel counts.
    #[serde(default)]
    pub figures: serde_json::Value,
}

/// The record of every job, by id.
#[derive(Debug, Default, Serialize, Deserialize)]
pub struct Record {
    pub jobs: BTreeMap<String, JobRecord>,
}

/// The BLAKE3 hash of the file at `path`, hex; None when it cannot be read.
pub fn hash_file(path: &Path) -> Option<String> {
    let mut hasher = blake3::Hasher::new();
    hasher.update_reader(std::fs::File::open(path).ok()?).ok()?;
    Some(hasher.finalize().to_hex().to_string())
}

impl Record {
    /// The record in `dir` (none, or an unreadable one: every job runs).
    pub fn load(dir: &Path) -> Record {
        std::fs::read(dir.join("record.json")).ok().and_then(|b| serde_json::from_slice(&b).ok()).unwrap_or_default()
    }

    /// Written atomically, so a build killed at any point leaves the old record or the new one.
    pub fn save(&self, dir: &Path) -> texforge::Result<()> {
        let bytes = serde_json::to_vec_pretty(self).expect("a record serializes");
        texforge::io::write_file(&dir.join("record.json"), &bytes)
    }
}

/// Why a job must run, or None when its record still holds.
pub fn stale(record: Option<&JobRecord>, command: &[String]) -> Option<String> {
    let Some(r) = record else { return Some("not built before".into()) };
    if r.version != env!("CARGO_PKG_VERSION") {
        return Some(format!("built by texforge {}", r.version));
    }
    if r.command != command {
        return Some("options changed".into());
    }
    for f in &r.inputs {
        if hash_file(&f.path).as_deref() != Some(f.blake3.as_str()) {
            return Some(format!("{} changed", f.path.display()));
        }
    }
    for f in &r.outputs {
        if hash_file(&f.path).as_deref() != Some(f.blake3.as_str()) {
            return Some(format!("{} missing or changed", f.path.display()));
        }
    }
    None
}

/// The targets and inputs of a depfile that `texforge --depfile` wrote.
pub fn parse_depfile(text: &str) -> (Vec<PathBuf>, Vec<PathBuf>) {
    let (mut targets, mut inputs) = (vec![], vec![]);
    let mut word = String::new();
    let mut after_colon = false;
    let mut chars = text.chars().peekable();
    let mut flush = |word: &mut String, after: bool| {
        if !word.is_empty() {
            let p = PathBuf::from(std::mem::take(word));
            if after { inputs.push(p) } else { targets.push(p) }
        }
    };
    while let Some(c) = chars.next() {
        match c {
            '\\' => match chars.peek() {
                Some('\n') => {
                    chars.next();
                    flush(&mut word, after_colon);
                }
                Some(&n @ (' ' | '#' | '\\')) => {
                    chars.next();
                    word.push(n);
                }
                _ => word.push('\\'),
            },
            '$' if chars.peek() == Some(&'$') => {
                chars.next();
                word.push('$');
            }
            ':' if !after_colon && matches!(chars.peek(), None | Some(' ' | '\n' | '\\')) => {
                flush(&mut word, false);
                after_colon = true;
            }
            ' ' | '\n' | '\t' => flush(&mut word, after_colon),
            c => word.push(c),
        }
    }
    flush(&mut word, after_colon);
    (targets, inputs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depfiles_read_back_what_texforge_writes() {
        let targets = vec![PathBuf::from("out/a b.png"), PathBuf::from("out/c$d#.png")];
        let inputs = vec![PathBuf::from("in/x.toml"), PathBuf::from("in/mesh one.obj"), PathBuf::from("c:/y.png")];
        let text = crate::cli::depfile_text(&targets, &inputs);
        assert_eq!(parse_depfile(&text), (targets, inputs), "{text}");
    }
}
