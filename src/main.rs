//! The texforge binary: parse arguments, call the library, map errors to exit
//! codes (1 for a failed job, 2 for bad arguments, as clap does).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = texforge::cli::Cli::parse();
    match cli.run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(texforge::cli::CliError::Usage(msg)) => {
            eprintln!("texforge: error: {msg}");
            ExitCode::from(2)
        }
        Err(texforge::cli::CliError::Job(e)) => {
            match &e {
                texforge::Error::Limits { limit, .. } => eprintln!("texforge: error: {e} (set by {})", limit.option()),
                _ => eprintln!("texforge: error: {e}"),
            }
            ExitCode::from(1)
        }
    }
}
