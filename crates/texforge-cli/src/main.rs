//! The texforge binary: parse arguments, call the library, map errors to exit
//! codes (1 for a failed job, 2 for bad arguments, as clap does).
//!
//! This crate is the only one that knows flag names, exit codes and progress
//! bars. Modules, under [`cli`]: `mod.rs` (the `Cli` type, `CliError` and the
//! one place library errors become messages, shared input options, output
//! sets), then one file per subcommand: `info`, `convert`, `mip`, `normal`,
//! `env`, `lightmap`, `preview`, `build` (a manifest of jobs, each this binary
//! run again) and `bench` (which calls the `texforge-bench` crate).

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = match crate::cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => {
            // clap's message, under the same prefix as every other error
            let text = e.render().to_string();
            eprint!("{}", text.replacen("error: ", crate::cli::ERROR_PREFIX, 1));
            return ExitCode::from(2);
        }
        Err(e) => e.exit(), // --help, --version
    };
    let code = match cli.run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if !matches!(e, crate::cli::CliError::Failed) {
                eprintln!("{e}");
            }
            ExitCode::from(e.exit_code())
        }
    };
    report_peak_memory();
    code
}

/// With `TEXFORGE_REPORT_PEAK_MEMORY` set, the process's peak resident
/// memory on stderr at exit (`texforge bench e2e` reads it: a parent's
/// rusage of its child counts the parent's own memory at the spawn, on Linux).
fn report_peak_memory() {
    if std::env::var_os("TEXFORGE_REPORT_PEAK_MEMORY").is_none() {
        return;
    }
    // VmHWM, the high-water mark of this process's resident set (Linux)
    let peak = std::fs::read_to_string("/proc/self/status").ok().and_then(|s| {
        s.lines().find_map(|l| {
            l.strip_prefix("VmHWM:").and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        })
    });
    if let Some(kib) = peak {
        eprintln!("texforge: peak resident memory {} bytes", kib * 1024);
    }
}
