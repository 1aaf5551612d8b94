//! The texforge binary: parse arguments, call the library, map errors to exit
//! codes (1 for a failed job, 2 for bad arguments, as clap does).
//!
//! This crate is the only one that knows flag names, exit codes and progress
//! bars. Modules, under [`cli`]: `mod.rs` (the `Cli` type, `CliError` and the
//! one place library errors become messages, shared input options, output
//! sets), then one file per subcommand: `info`, `convert`, `mip`, `normal`,
//! `env`, `lightmap`, `bench` (which calls the `texforge-bench` crate).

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
    match cli.run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(e.exit_code())
        }
    }
}
