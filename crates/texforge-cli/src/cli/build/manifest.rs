//! The manifest of `texforge build`: assets, the steps that make each
//! output, defaults per step and per group, read into [`Job`]s.
//!
//! A step's options are the subcommand's own flags (`filter = "box"` is
//! `--filter=box`), checked by the subcommand's clap definition when the
//! manifest is read: there is one options type per step, and the manifest
//! cannot disagree with the command line. Errors name the manifest, the line
//! and the key.

use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

use clap::Parser;
use serde::Deserialize;
use toml::Spanned;

use crate::cli::{Cli, CliError};

/// The steps a manifest may name: the subcommands that write files.
pub const STEPS: [&str; 6] = ["convert", "mip", "normal", "env", "lightmap", "preview"];

/// Options that name files: resolved like inputs (relative to the manifest,
/// `{out}` for the output folder) and tracked as the job's inputs.
const PATH_OPTIONS: [&str; 1] = ["scene"];

/// Flags the build sets itself.
const RESERVED: [&str; 6] = ["output", "o", "depfile", "threads", "quiet", "help"];

/// The most jobs one manifest may expand to (globs included).
const MAX_JOBS: usize = 100_000;

type Options = BTreeMap<Spanned<String>, Spanned<toml::Value>>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ManifestFile {
    out: Option<String>,
    #[serde(default)]
    defaults: BTreeMap<Spanned<String>, Options>,
    #[serde(default)]
    groups: BTreeMap<String, BTreeMap<Spanned<String>, Options>>,
    #[serde(default)]
    asset: Vec<AssetFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AssetFile {
    name: Option<String>,
    group: Option<Spanned<String>>,
    input: Spanned<String>,
    #[serde(default)]
    step: Vec<StepFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StepFile {
    step: Spanned<String>,
    input: Option<Spanned<String>>,
    output: Spanned<String>,
    #[serde(default)]
    needs: Vec<Spanned<String>>,
    #[serde(default)]
    options: Options,
}

/// One step of one asset on one input file: a `texforge` command.
#[derive(Debug, Clone)]
pub struct Job {
    /// `asset/step` (with `#k` for the k-th step of that kind past the first): unique in the manifest.
    pub id: String,
    pub asset: String,
    pub step: String,
    pub input: PathBuf,
    /// The output path or pattern (`{level}`, `{face}`, `{x}`, `{y}` are the subcommand's).
    pub output: PathBuf,
    /// Other files read, known before the run: `needs` and path options.
    pub needs: Vec<PathBuf>,
    /// The options as flags, in key order.
    pub args: Vec<String>,
    /// The options as given (merged), for the report.
    pub options: serde_json::Map<String, serde_json::Value>,
}

impl Job {
    /// The id as a file name (for the job's depfile, figures and stamp).
    pub fn file_stem(&self) -> String {
        self.id.replace(['/', '#', ' '], "_")
    }

    /// The command after `texforge`: step, input, output, options.
    pub fn command(&self) -> Vec<String> {
        let mut c = vec![self.step.clone(), path_arg(&self.input), "-o".into(), path_arg(&self.output)];
        c.extend(self.args.iter().cloned());
        c
    }
}

pub(crate) fn path_arg(p: &Path) -> String {
    p.to_string_lossy().into_owned()
}

/// A read manifest: where it is, where outputs go, its jobs in manifest order.
pub struct Manifest {
    pub path: PathBuf,
    pub out: PathBuf,
    pub jobs: Vec<Job>,
}

/// `path` with `.` and `a/..` taken out, without touching the file system.
pub fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if matches!(out.components().next_back(), Some(Component::Normal(_))) => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    if out.as_os_str().is_empty() { PathBuf::from(".") } else { out }
}

/// A mistake in the manifest: like any input file's, exit 1.
pub(super) fn bad(msg: String) -> CliError {
    CliError::Job(texforge::Error::invalid(msg))
}

/// The 1-based line of byte `offset` in `text`.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

struct Reader<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Reader<'_> {
    fn err<T>(&self, span: std::ops::Range<usize>, msg: impl std::fmt::Display) -> Result<T, CliError> {
        Err(bad(format!("{}:{}: {msg}", self.path.display(), line_of(self.text, span.start))))
    }
}

/// Read and check the manifest at `path`; `out` overrides its `out`.
pub fn read(path: &Path, out: Option<&Path>) -> Result<Manifest, CliError> {
    let text = std::fs::read_to_string(path).map_err(|e| bad(format!("{}: {e}", path.display())))?;
    let r = Reader { path, text: &text };
    let file: ManifestFile = toml::from_str(&text).map_err(|e| {
        let line = e.span().map_or(String::new(), |s| format!("{}: ", line_of(&text, s.start)));
        bad(format!("{}:{line}{}", path.display(), e.message()))
    })?;
    let base = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf();
    let out = match (out, &file.out) {
        (Some(o), _) => o.to_path_buf(),
        (None, Some(o)) => base.join(o),
        (None, None) => base.join("build"),
    };
    let out = normalize(&out);
    for (step, _) in file.defaults.iter().chain(file.groups.values().flatten()) {
        if !STEPS.contains(&step.get_ref().as_str()) {
            r.err(step.span(), format!("unknown step '{}' ({})", step.get_ref(), STEPS.join(", ")))?;
        }
    }
    let mut jobs: Vec<Job> = vec![];
    for asset in &file.asset {
        let group = match &asset.group {
            Some(g) => match file.groups.get(g.get_ref()) {
                Some(steps) => Some(steps),
                None => return r.err(g.span(), format!("unknown group '{}'", g.get_ref())),
            },
            None => None,
        };
        for (input, matched) in expand_input(&r, &base, &asset.input)? {
            let stem = input.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let name = match &asset.name {
                Some(n) => n.replace("{stem}", &stem).replace("{match}", &matched),
                None if asset.input.get_ref().contains('*') => matched.clone(),
                None => stem.clone(),
            };
            let fill = |s: &str| s.replace("{stem}", &stem).replace("{match}", &matched).replace("{name}", &name);
            let mut seen: BTreeMap<String, usize> = BTreeMap::new();
            for step in &asset.step {
                let kind = step.step.get_ref();
                if !STEPS.contains(&kind.as_str()) {
                    return r.err(step.step.span(), format!("unknown step '{kind}' ({})", STEPS.join(", ")));
                }
                let k = seen.entry(kind.clone()).or_default();
                let id = if *k == 0 { format!("{name}/{kind}") } else { format!("{name}/{kind}#{k}") };
                *k += 1;
                let resolve = |s: &Spanned<String>| -> PathBuf {
                    let v = fill(s.get_ref());
                    match v.strip_prefix("{out}") {
                        Some(rest) => normalize(&out.join(rest.trim_start_matches('/'))),
                        None => normalize(&base.join(v)),
                    }
                };
                let job_input = step.input.as_ref().map_or_else(|| input.clone(), resolve);
                let output = normalize(&out.join(fill(step.output.get_ref())));
                let mut needs: Vec<PathBuf> = step.needs.iter().map(resolve).collect();
                // defaults, then the group's, then the step's own: later keys win
                let mut merged: BTreeMap<String, (Spanned<String>, Spanned<toml::Value>)> = BTreeMap::new();
                let layers = [
                    file.defaults.iter().find(|(s, _)| s.get_ref() == kind).map(|(_, o)| o),
                    group.and_then(|g| g.iter().find(|(s, _)| s.get_ref() == kind).map(|(_, o)| o)),
                    Some(&step.options),
                ];
                for layer in layers.into_iter().flatten() {
                    for (key, value) in layer {
                        let flag = key.get_ref().replace('_', "-");
                        if RESERVED.contains(&flag.as_str()) || flag == "input" {
                            return r.err(key.span(), format!("'{}' is set by texforge build itself", key.get_ref()));
                        }
                        merged.insert(flag, (key.clone(), value.clone()));
                    }
                }
                let mut args = vec![];
                let mut options = serde_json::Map::new();
                for (flag, (key, value)) in &merged {
                    let text = match value.get_ref() {
                        toml::Value::Boolean(true) => None,
                        toml::Value::Boolean(false) => {
                            options.insert(flag.clone(), false.into());
                            continue;
                        }
                        toml::Value::String(s) if PATH_OPTIONS.contains(&flag.as_str()) => {
                            let p = resolve(&Spanned::new(value.span(), s.clone()));
                            needs.push(p.clone());
                            Some(path_arg(&p))
                        }
                        toml::Value::String(s) => Some(fill(s)),
                        toml::Value::Integer(i) => Some(i.to_string()),
                        toml::Value::Float(f) => Some(f.to_string()),
                        toml::Value::Array(items) => {
                            let mut parts = vec![];
                            for item in items {
                                match item {
                                    toml::Value::String(s) => parts.push(s.clone()),
                                    toml::Value::Integer(i) => parts.push(i.to_string()),
                                    toml::Value::Float(f) => parts.push(f.to_string()),
                                    _ => {
                                        return r.err(
                                            value.span(),
                                            format!("'{}': a list of strings or numbers", key.get_ref()),
                                        );
                                    }
                                }
                            }
                            Some(parts.join(","))
                        }
                        _ => {
                            return r
                                .err(value.span(), format!("'{}': a string, number, boolean or list", key.get_ref()));
                        }
                    };
                    options.insert(flag.clone(), toml_to_json(value.get_ref()));
                    args.push(match text {
                        None => format!("--{flag}"),
                        Some(t) => format!("--{flag}={t}"),
                    });
                }
                let job =
                    Job { id, asset: name.clone(), step: kind.clone(), input: job_input, output, needs, args, options };
                check_with_clap(&r, &job, &merged, step.step.span())?;
                jobs.push(job);
                if jobs.len() > MAX_JOBS {
                    return r.err(asset.input.span(), format!("more than {MAX_JOBS} jobs"));
                }
            }
        }
    }
    let mut ids = std::collections::HashSet::new();
    let mut outputs = std::collections::HashMap::new();
    for j in &jobs {
        if !ids.insert(j.id.as_str()) {
            return Err(bad(format!("{}: two jobs are called '{}' (give the assets names)", path.display(), j.id)));
        }
        if let Some(other) = outputs.insert(j.output.clone(), j.id.as_str()) {
            return Err(bad(format!(
                "{}: '{}' and '{}' both write {}",
                path.display(),
                other,
                j.id,
                j.output.display()
            )));
        }
    }
    Ok(Manifest { path: path.to_path_buf(), out, jobs })
}

fn toml_to_json(v: &toml::Value) -> serde_json::Value {
    match v {
        toml::Value::String(s) => s.clone().into(),
        toml::Value::Integer(i) => (*i).into(),
        toml::Value::Float(f) => serde_json::Number::from_f64(*f).map_or(serde_json::Value::Null, Into::into),
        toml::Value::Boolean(b) => (*b).into(),
        toml::Value::Array(a) => a.iter().map(toml_to_json).collect(),
        other => other.to_string().into(),
    }
}

/// The asset's input: one file, or every file a glob matches (sorted); with
/// the text the file name's one `*` matched (empty without one).
fn expand_input(r: &Reader, base: &Path, input: &Spanned<String>) -> Result<Vec<(PathBuf, String)>, CliError> {
    let pattern = input.get_ref();
    if !pattern.contains(['*', '?', '[']) {
        return Ok(vec![(normalize(&base.join(pattern)), String::new())]);
    }
    let full = base.join(pattern);
    let entries = match glob::glob(&full.to_string_lossy()) {
        Ok(e) => e,
        Err(e) => return r.err(input.span(), format!("input '{pattern}': {e}")),
    };
    let name_pattern = Path::new(pattern).file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let mut files = vec![];
    for entry in entries {
        let Ok(p) = entry else { continue };
        if !p.is_file() {
            continue;
        }
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let matched = match name_pattern.split_once('*') {
            Some((pre, post)) if !post.contains('*') && name.len() >= pre.len() + post.len() => {
                name[pre.len()..name.len() - post.len()].to_string()
            }
            _ => String::new(),
        };
        files.push((normalize(&p), matched));
    }
    if files.is_empty() {
        return r.err(input.span(), format!("input '{pattern}' matches no file"));
    }
    files.sort();
    Ok(files)
}

/// Parse the job's command as the command line would: a flag the step does
/// not have, or a value it does not take, is an error at that key's line.
fn check_with_clap(
    r: &Reader,
    job: &Job,
    merged: &BTreeMap<String, (Spanned<String>, Spanned<toml::Value>)>,
    step_span: std::ops::Range<usize>,
) -> Result<(), CliError> {
    let argv = std::iter::once("texforge".to_string()).chain(job.command());
    let Err(e) = Cli::try_parse_from(argv) else { return Ok(()) };
    // the flag clap names, back to its key
    let bad = e.get(clap::error::ContextKind::InvalidArg).map(ToString::to_string).unwrap_or_default();
    let flag = bad.trim_start_matches('-').split(['=', ' ', '<']).next().unwrap_or("").to_string();
    let message = e.render().to_string();
    let first = message.lines().next().unwrap_or("").trim_start_matches("error: ").to_string();
    match merged.get(&flag) {
        Some((key, _)) if e.kind() == clap::error::ErrorKind::UnknownArgument => {
            r.err(key.span(), format!("step {} has no option '{}'", job.step, key.get_ref()))
        }
        Some((key, _)) => r.err(key.span(), format!("'{}': {first}", key.get_ref())),
        None => r.err(step_span, format!("step {} ({}): {first}", job.step, job.id)),
    }
}
