//! `texforge build MANIFEST`: the manifest's jobs as a graph, run in
//! parallel as `texforge` commands, skipped when up to date, reported.
//!
//! Each job is this binary run as a child process with `--depfile`: the
//! depfile names every file the job read and wrote, which the record hashes
//! (`record`). So a build runs exactly the commands a user would type (the
//! Ninja file and Bazel rules run them too), a job's crash or memory limit
//! stays its own, and outputs are the subcommands' own byte-identical files
//! (docs/build.md).

mod manifest;
mod ninja;
mod record;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Condvar, Mutex};
use std::time::Instant;

use clap::Args;

use super::{CliError, quiet};
pub use manifest::{Job, Manifest};
use record::{FileHash, JobRecord, Record};

#[derive(Debug, Args)]
pub struct BuildArgs {
    /// The manifest (TOML): assets, their input files or globs, and the steps that make each output (README, The asset build).
    pub manifest: PathBuf,
    /// Jobs run at once (default: one per core); each job gets cores / N worker threads.
    #[arg(long, short = 'j', value_name = "N")]
    pub jobs: Option<usize>,
    /// The output folder (default: the manifest's `out`, else `build` beside the manifest).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Also write a JSON report of every job here: inputs, outputs, hashes, options, time, cached or not, warnings (README has the schema).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Run every job, up to date or not.
    #[arg(long)]
    pub force: bool,
    /// Print which jobs would run and why; run none.
    #[arg(long)]
    pub dry_run: bool,
    /// Write the jobs as a Ninja file instead of running them: one edge per job, depfiles, restat.
    #[arg(long, value_name = "FILE")]
    pub emit_ninja: Option<PathBuf>,
    /// Leave the outputs of jobs the manifest no longer has (by default a build removes
    /// them where they still hold the bytes it wrote, one `removed` line each).
    #[arg(long)]
    pub keep_stale: bool,
}

/// How a job ended.
#[derive(Debug, Clone, PartialEq)]
enum Status {
    Built,
    Cached,
    Failed(String),
    /// Not run: a job it depends on failed (that job's id).
    Skipped(String),
}

#[derive(Debug, Clone)]
struct Outcome {
    status: Status,
    seconds: f64,
    inputs: Vec<FileHash>,
    outputs: Vec<FileHash>,
    warnings: Vec<String>,
    figures: serde_json::Value,
}

/// For each job, the jobs whose outputs it reads (by declared output path).
fn dependencies(jobs: &[Job]) -> Vec<Vec<usize>> {
    let by_output: HashMap<&Path, usize> = jobs.iter().enumerate().map(|(i, j)| (j.output.as_path(), i)).collect();
    jobs.iter()
        .map(|j| {
            let mut d: Vec<usize> =
                std::iter::once(&j.input).chain(&j.needs).filter_map(|p| by_output.get(p.as_path()).copied()).collect();
            d.sort_unstable();
            d.dedup();
            d
        })
        .collect()
}

/// The jobs in an order where each comes after what it reads; an error naming a cycle.
fn order(manifest: &Manifest, deps: &[Vec<usize>]) -> Result<Vec<usize>, CliError> {
    // 0: not visited, 1: on the path, 2: done
    let mut state = vec![0u8; deps.len()];
    let mut out = Vec::with_capacity(deps.len());
    fn visit(i: usize, deps: &[Vec<usize>], state: &mut [u8], out: &mut Vec<usize>) -> Result<(), usize> {
        match state[i] {
            2 => return Ok(()),
            1 => return Err(i),
            _ => {}
        }
        state[i] = 1;
        for &d in &deps[i] {
            visit(d, deps, state, out)?;
        }
        state[i] = 2;
        out.push(i);
        Ok(())
    }
    for i in 0..deps.len() {
        visit(i, deps, &mut state, &mut out).map_err(|k| {
            manifest::bad(format!(
                "{}: job '{}' depends on its own output",
                manifest.path.display(),
                manifest.jobs[k].id
            ))
        })?;
    }
    Ok(out)
}

pub fn run(args: BuildArgs, threads: Option<usize>, depfile: Option<&Path>) -> Result<(), CliError> {
    if args.jobs == Some(0) {
        return Err(CliError::Usage("--jobs must be at least 1".into()));
    }
    let manifest = manifest::read(&args.manifest, args.out.as_deref())?;
    let deps = dependencies(&manifest.jobs);
    let order = order(&manifest, &deps)?;
    if let Some(file) = &args.emit_ninja {
        super::check_output(file)?;
        let text = ninja::emit(&manifest, &exe()?, &deps);
        texforge::io::write_file(file, text.as_bytes())?;
        if !quiet() {
            println!("wrote {} ({} edges)", file.display(), manifest.jobs.len());
        }
        return Ok(());
    }
    for file in [&args.report, &depfile.map(Path::to_path_buf)].into_iter().flatten() {
        super::check_output(file)?;
    }
    let state_dir = manifest.out.join(".texforge");
    let mut record = Record::load(&state_dir);
    if args.dry_run {
        if !args.keep_stale {
            remove_stale_outputs(&manifest, &mut record, true);
        }
        dry_run(&manifest, &deps, &order, &record, args.force);
        return Ok(());
    }
    std::fs::create_dir_all(&state_dir).map_err(|e| CliError::Job(texforge::Error::Io(e).at(&state_dir)))?;
    remove_stale_temporaries(&manifest);
    if !args.keep_stale && remove_stale_outputs(&manifest, &mut record, false) {
        record.save(&state_dir)?;
    }
    let cores = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from));
    let workers = args.jobs.unwrap_or(cores).min(manifest.jobs.len()).max(1);
    let runner = Runner {
        exe: exe()?,
        threads: (cores / workers).max(1),
        state_dir,
        force: args.force,
        record: Mutex::new(record),
    };
    let outcomes = schedule(&manifest, &deps, &order, workers, |job| runner.execute(job));
    finish(&manifest, &outcomes, &args, depfile)
}

/// The outputs of jobs in the record that the manifest no longer has (an
/// asset or step taken out, an input gone from a glob), removed where each
/// still holds the bytes the build wrote and lies in the output folder; a
/// file changed since is kept, and said so; a path a current job writes is
/// left to it. One line per file (`would remove` with `dry`); the jobs leave
/// the record. True when the record changed.
fn remove_stale_outputs(manifest: &Manifest, record: &mut Record, dry: bool) -> bool {
    let current: std::collections::HashSet<&str> = manifest.jobs.iter().map(|j| j.id.as_str()).collect();
    let gone: Vec<String> = record.jobs.keys().filter(|id| !current.contains(id.as_str())).cloned().collect();
    if gone.is_empty() {
        return false;
    }
    // what the current jobs write: declared paths, and the files their last runs wrote
    let mut live: std::collections::HashSet<PathBuf> =
        manifest.jobs.iter().map(|j| manifest::normalize(&j.output)).collect();
    for id in &current {
        if let Some(r) = record.jobs.get(*id) {
            live.extend(r.outputs.iter().map(|f| manifest::normalize(&f.path)));
        }
    }
    let out = manifest::normalize(&manifest.out);
    for id in &gone {
        for f in &record.jobs[id].outputs {
            let path = manifest::normalize(&f.path);
            if live.contains(&path) || !path.starts_with(&out) || !path.is_file() {
                continue;
            }
            let line = if record::hash_file(&path).as_deref() != Some(f.blake3.as_str()) {
                format!(
                    "kept {}: job {id} is no longer in the manifest, but the file changed since it wrote it",
                    path.display()
                )
            } else if dry {
                format!("would remove {} (job {id} is no longer in the manifest)", path.display())
            } else {
                match std::fs::remove_file(&path) {
                    Ok(()) => format!("removed {} (job {id} is no longer in the manifest)", path.display()),
                    Err(e) => format!(
                        "kept {}: job {id} is no longer in the manifest, but removing it failed: {e}",
                        path.display()
                    ),
                }
            };
            if !quiet() {
                outln!("{line}");
            }
        }
    }
    if !dry {
        record.jobs.retain(|id, _| current.contains(id.as_str()));
    }
    !dry
}

/// This binary, which every job runs.
fn exe() -> Result<PathBuf, CliError> {
    std::env::current_exe().map_err(|e| CliError::Job(texforge::Error::Io(e)))
}

/// Temporary files (`.NAME.texforge-PID-N.tmp`) that a killed job left in
/// the folders the jobs write to: removed where that process is gone.
fn remove_stale_temporaries(manifest: &Manifest) {
    let mut dirs: Vec<PathBuf> = manifest
        .jobs
        .iter()
        .map(|j| j.output.parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf))
        .chain([manifest.out.join(".texforge")])
        .collect();
    dirs.sort();
    dirs.dedup();
    for dir in dirs {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let path = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            let pid = name
                .strip_suffix(".tmp")
                .and_then(|n| n.rsplit_once(".texforge-"))
                .and_then(|(_, rest)| rest.split('-').next())
                .and_then(|p| p.parse::<u32>().ok());
            if let Some(pid) = pid
                && name.starts_with('.')
                && pid != std::process::id()
                && Path::new("/proc/self").exists()
                && !alive(pid)
            {
                let _ = std::fs::remove_file(path);
            }
        }
    }
}

/// Whether process `pid` runs (Linux: /proc); a zombie, which a container's
/// init may never reap, has ended.
fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .is_ok_and(|stat| stat.rsplit_once(')').is_some_and(|(_, rest)| !rest.trim_start().starts_with(['Z', 'X'])))
}

/// What every job shares: the binary, threads per job, the record.
struct Runner {
    exe: PathBuf,
    threads: usize,
    state_dir: PathBuf,
    force: bool,
    record: Mutex<Record>,
}

impl Runner {
    /// Run `job` unless its record holds; record a success.
    fn execute(&self, job: &Job) -> Outcome {
        let command = job.command();
        let previous = self.record.lock().expect("record").jobs.get(&job.id).cloned();
        let t = Instant::now();
        let done = |status, inputs, outputs, warnings, figures| Outcome {
            status,
            seconds: t.elapsed().as_secs_f64(),
            inputs,
            outputs,
            warnings,
            figures,
        };
        if !self.force
            && let Some(r) = &previous
            && record::stale(Some(r), &command).is_none()
        {
            return done(Status::Cached, r.inputs.clone(), r.outputs.clone(), vec![], r.figures.clone());
        }
        let stem = job.file_stem();
        let (depfile, figures) =
            (self.state_dir.join(format!("{stem}.d")), self.state_dir.join(format!("{stem}.json")));
        let _ = std::fs::remove_file(&depfile);
        let _ = std::fs::remove_file(&figures);
        let output = Command::new(&self.exe)
            .arg("--threads")
            .arg(self.threads.to_string())
            .args(&command)
            .arg("--depfile")
            .arg(&depfile)
            .arg("--figures")
            .arg(&figures)
            .stdin(std::process::Stdio::null())
            .output();
        let output = match output {
            Ok(o) => o,
            Err(e) => {
                let why = format!("cannot run {}: {e}", self.exe.display());
                return done(Status::Failed(why), vec![], vec![], vec![], serde_json::Value::Null);
            }
        };
        let stderr = String::from_utf8_lossy(&output.stderr);
        let warnings: Vec<String> = stderr
            .lines()
            .filter(|l| !l.starts_with(super::ERROR_PREFIX))
            .map(|l| l.trim_start_matches("texforge: ").to_string())
            .collect();
        if !output.status.success() {
            let reason = stderr
                .lines()
                .find_map(|l| l.strip_prefix(super::ERROR_PREFIX))
                .map_or_else(|| format!("exited with {}", output.status), str::to_string);
            return done(Status::Failed(reason), vec![], vec![], warnings, serde_json::Value::Null);
        }
        let figures: serde_json::Value =
            std::fs::read(&figures).ok().and_then(|b| serde_json::from_slice(&b).ok()).unwrap_or_default();
        let text = std::fs::read_to_string(&depfile).unwrap_or_default();
        let (targets, inputs) = record::parse_depfile(&text);
        let hashes = |files: &[PathBuf]| -> Option<Vec<FileHash>> {
            files.iter().map(|p| Some(FileHash { path: p.clone(), blake3: record::hash_file(p)? })).collect()
        };
        let (Some(inputs), Some(outputs)) = (hashes(&inputs), hashes(&targets)) else {
            return done(Status::Failed("a file it read or wrote is gone".into()), vec![], vec![], warnings, figures);
        };
        let mut record = self.record.lock().expect("record");
        record.jobs.insert(
            job.id.clone(),
            JobRecord {
                version: env!("CARGO_PKG_VERSION").into(),
                command,
                inputs: inputs.clone(),
                outputs: outputs.clone(),
                figures: figures.clone(),
            },
        );
        // saved after every job: a build killed later keeps what was done
        if let Err(e) = record.save(&self.state_dir) {
            return done(Status::Failed(format!("record: {e}")), inputs, outputs, warnings, figures);
        }
        done(Status::Built, inputs, outputs, warnings, figures)
    }
}

/// Run every job on `workers` threads, each after the jobs it depends on;
/// a job whose dependency failed is skipped. Lines as jobs end (unless quiet).
fn schedule(
    manifest: &Manifest,
    deps: &[Vec<usize>],
    order: &[usize],
    workers: usize,
    run: impl Fn(&Job) -> Outcome + Sync,
) -> Vec<Outcome> {
    struct State {
        outcomes: Vec<Option<Outcome>>,
        running: Vec<bool>,
    }
    let n = manifest.jobs.len();
    let state = Mutex::new(State { outcomes: vec![None; n], running: vec![false; n] });
    let changed = Condvar::new();
    // on a terminal: the overall bar, and under it one line per running job
    let bar = super::progress_bar(n as u64, "{bar:30} {pos}/{len} jobs");
    let multi = indicatif::MultiProgress::new();
    if bar.is_hidden() {
        multi.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let bar = multi.add(bar);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                loop {
                    let mut st = state.lock().expect("build state");
                    // the first job in order that can start now
                    let next = loop {
                        if st.outcomes.iter().all(Option::is_some) {
                            return;
                        }
                        let mut pick = None;
                        for &i in order {
                            if st.outcomes[i].is_some() || st.running[i] {
                                continue;
                            }
                            let failed = deps[i].iter().find(|&&d| {
                                matches!(
                                    st.outcomes[d].as_ref().map(|o| &o.status),
                                    Some(Status::Failed(_) | Status::Skipped(_))
                                )
                            });
                            if let Some(&d) = failed {
                                let outcome = Outcome {
                                    status: Status::Skipped(manifest.jobs[d].id.clone()),
                                    seconds: 0.0,
                                    inputs: vec![],
                                    outputs: vec![],
                                    warnings: vec![],
                                    figures: serde_json::Value::Null,
                                };
                                if !quiet() {
                                    multi.suspend(|| println!("{}", job_line(&manifest.jobs[i], &outcome)));
                                }
                                st.outcomes[i] = Some(outcome);
                                bar.inc(1);
                                changed.notify_all();
                                continue;
                            }
                            if deps[i].iter().all(|&d| st.outcomes[d].is_some()) {
                                pick = Some(i);
                                break;
                            }
                        }
                        match pick {
                            Some(i) => break i,
                            None if st.outcomes.iter().all(Option::is_some) => return,
                            None => st = changed.wait(st).expect("build state"),
                        }
                    };
                    st.running[next] = true;
                    drop(st);
                    let job = &manifest.jobs[next];
                    let line = multi.add(indicatif::ProgressBar::new_spinner());
                    if let Ok(style) = indicatif::ProgressStyle::with_template("  {spinner} {msg} ({elapsed})") {
                        line.set_style(style);
                    }
                    line.set_message(format!("{} {}", job.id, job.input.display()));
                    line.enable_steady_tick(std::time::Duration::from_millis(200));
                    let outcome = run(job);
                    if !quiet() {
                        multi.suspend(|| println!("{}", job_line(job, &outcome)));
                    }
                    line.finish_and_clear();
                    multi.remove(&line);
                    bar.inc(1);
                    let mut st = state.lock().expect("build state");
                    st.running[next] = false;
                    st.outcomes[next] = Some(outcome);
                    changed.notify_all();
                }
            });
        }
    });
    bar.finish_and_clear();
    state.into_inner().expect("build state").outcomes.into_iter().map(|o| o.expect("every job ends")).collect()
}

/// `built ID (1.23 s): OUT, OUT` and the like, one line a job.
fn job_line(job: &Job, o: &Outcome) -> String {
    let outs = || o.outputs.iter().map(|f| f.path.display().to_string()).collect::<Vec<_>>().join(", ");
    match &o.status {
        Status::Built => format!("built {} ({:.2} s): {}", job.id, o.seconds, outs()),
        Status::Cached => format!("up to date {}: {}", job.id, outs()),
        Status::Failed(why) => format!("failed {}: {why}", job.id),
        Status::Skipped(dep) => format!("skipped {}: {dep} failed", job.id),
    }
}

/// Which jobs would run, and why (nothing runs).
fn dry_run(manifest: &Manifest, deps: &[Vec<usize>], order: &[usize], record: &Record, force: bool) {
    let mut runs = vec![false; manifest.jobs.len()];
    for &i in order {
        let job = &manifest.jobs[i];
        let why =
            if force { Some("--force".to_string()) } else { record::stale(record.jobs.get(&job.id), &job.command()) };
        let upstream = deps[i].iter().find(|&&d| runs[d]).map(|&d| manifest.jobs[d].id.clone());
        let line = match (why, upstream) {
            (Some(why), _) => {
                runs[i] = true;
                format!("would build {}: {why}", job.id)
            }
            (None, Some(up)) => format!("would check {} after {up}", job.id),
            (None, None) => format!("up to date {}", job.id),
        };
        if !quiet() {
            println!("{line}");
        }
    }
}

/// The summary, the failures, the report, the depfile; exit 1 if a job failed.
fn finish(manifest: &Manifest, outcomes: &[Outcome], args: &BuildArgs, depfile: Option<&Path>) -> Result<(), CliError> {
    let count = |f: fn(&Status) -> bool| outcomes.iter().filter(|o| f(&o.status)).count();
    let built = count(|s| *s == Status::Built);
    let cached = count(|s| *s == Status::Cached);
    let failed = count(|s| matches!(s, Status::Failed(_)));
    let skipped = count(|s| matches!(s, Status::Skipped(_)));
    if let Some(file) = &args.report {
        let report = report(manifest, outcomes, (built, cached, failed, skipped));
        texforge::io::write_file(file, serde_json::to_string_pretty(&report).expect("JSON").as_bytes())?;
    }
    if let Some(file) = depfile.filter(|_| failed == 0 && skipped == 0) {
        let targets: Vec<PathBuf> = outcomes.iter().flat_map(|o| o.outputs.iter().map(|f| f.path.clone())).collect();
        let mut inputs = vec![manifest.path.clone()];
        inputs.extend(outcomes.iter().flat_map(|o| o.inputs.iter().map(|f| f.path.clone())));
        let mut seen = std::collections::HashSet::new();
        inputs.retain(|p| seen.insert(p.clone()));
        texforge::io::write_file(file, super::depfile_text(&targets, &inputs).as_bytes())?;
    }
    if !quiet() {
        if built == 0 && failed == 0 && skipped == 0 {
            eprintln!("texforge: nothing to do: {cached} job{} up to date", if cached == 1 { "" } else { "s" });
        } else {
            let n = outcomes.len();
            let s = if n == 1 { "" } else { "s" };
            eprintln!("texforge: {n} job{s}: {built} built, {cached} up to date, {failed} failed, {skipped} skipped");
        }
    }
    if failed > 0 {
        for (job, o) in manifest.jobs.iter().zip(outcomes) {
            if let Status::Failed(why) = &o.status {
                eprintln!("{}asset '{}', step {} ({}): {why}", super::ERROR_PREFIX, job.asset, job.step, job.id);
            }
        }
        return Err(CliError::Failed);
    }
    Ok(())
}

/// The `--report` JSON (README, The asset build, has the schema).
fn report(
    manifest: &Manifest,
    outcomes: &[Outcome],
    (built, cached, failed, skipped): (usize, usize, usize, usize),
) -> serde_json::Value {
    let files = |f: &[FileHash]| {
        f.iter().map(|h| serde_json::json!({ "path": h.path, "blake3": h.blake3 })).collect::<Vec<_>>()
    };
    let jobs: Vec<serde_json::Value> = manifest
        .jobs
        .iter()
        .zip(outcomes)
        .map(|(job, o)| {
            let (status, error) = match &o.status {
                Status::Built => ("built", None),
                Status::Cached => ("cached", None),
                Status::Failed(why) => ("failed", Some(why.clone())),
                Status::Skipped(dep) => ("skipped", Some(format!("{dep} failed"))),
            };
            serde_json::json!({
                "id": job.id,
                "asset": job.asset,
                "step": job.step,
                "command": std::iter::once("texforge".to_string()).chain(job.command()).collect::<Vec<_>>(),
                "options": job.options,
                "inputs": files(&o.inputs),
                "outputs": files(&o.outputs),
                "seconds": o.seconds,
                "cached": o.status == Status::Cached,
                "status": status,
                "error": error,
                "warnings": o.warnings,
                "figures": o.figures,
            })
        })
        .collect();
    serde_json::json!({
        "texforge": env!("CARGO_PKG_VERSION"),
        "manifest": manifest.path,
        "out": manifest.out,
        "summary": { "jobs": outcomes.len(), "built": built, "cached": cached, "failed": failed, "skipped": skipped },
        "jobs": jobs,
    })
}
