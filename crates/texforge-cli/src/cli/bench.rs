//! `texforge bench`: run the benchmark sections, print their tables, and
//! (with --write) regenerate BENCHMARKS.md.

use std::path::PathBuf;

use clap::Args;

use super::CliError;
use texforge_bench::{BenchConfig, SECTIONS};

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Sections to run (default: all, in this order): srgb, mip, normal, env, lightmap, sample, preview, compress, e2e.
    #[arg(value_name = "SECTION")]
    pub sections: Vec<String>,
    /// Smaller inputs and fewer repetitions: a smoke test, not figures to quote.
    #[arg(long)]
    pub quick: bool,
    /// Print JSON instead of Markdown.
    #[arg(long)]
    pub json: bool,
    /// Also write the Markdown to this file (e.g. BENCHMARKS.md), atomically.
    #[arg(long, value_name = "FILE")]
    pub write: Option<PathBuf>,
}

pub fn run(args: BenchArgs) -> Result<(), CliError> {
    for s in &args.sections {
        if !SECTIONS.iter().any(|k| k.name == s) {
            let names: Vec<_> = SECTIONS.iter().map(|k| k.name).collect();
            return Err(CliError::Usage(format!("unknown bench section '{s}' (known: {})", names.join(", "))));
        }
    }
    let cfg = BenchConfig { quick: args.quick, threads: rayon::current_num_threads() };
    let mut md = format!(
        "# texforge benchmarks\n\nRegenerate with `cargo run --release -p texforge-cli -- bench --write BENCHMARKS.md`.\n\nMachine: {}. Threads for \"all threads\" columns: {}.{}\n\n",
        texforge_bench::machine_description(),
        cfg.threads,
        if cfg.quick { " QUICK RUN (small inputs): not figures to quote." } else { "" }
    );
    let mut json = serde_json::Map::new();
    for section in SECTIONS.iter().filter(|s| args.sections.is_empty() || args.sections.iter().any(|n| n == s.name)) {
        eprintln!("bench: {} ...", section.name);
        let tables = (section.run)(&cfg);
        md += &format!("## {}\n\n", section.title);
        for t in &tables {
            md += &t.to_markdown();
            md += "\n";
        }
        json.insert(section.name.into(), serde_json::to_value(&tables).expect("tables serialize"));
    }
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&json).expect("json"));
    } else {
        // (as outln!: a closed pipe is no failure)
        use std::io::Write;
        let _ = std::io::stdout().lock().write_all(md.as_bytes());
    }
    if let Some(path) = &args.write {
        texforge::io::write_file(path, md.as_bytes())?;
    }
    Ok(())
}
