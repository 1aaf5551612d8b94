//! `texforge bench`: every operation that trades speed for accuracy, measured
//! on both, into tables that regenerate BENCHMARKS.md. The references that
//! the errors are measured against live here (bench code), written
//! independently of the fast paths.
//!
//! Each section is a function returning tables; [`SECTIONS`] lists them in
//! the order BENCHMARKS.md shows them. The crate uses only the library's
//! public API: a reference cannot share code with what it checks.
//!
//! - [`srgb`]: the sRGB codecs against the bench's own exact curve
//! - [`mip`]: mip chains against an f64 reference that integrates the kernels
//! - [`normal`]: height -> normal operators against analytic normals and an f64 reference
//! - [`env`]: environment-map conversions and cube mips against an analytic sky's exact texel averages
//! - [`lightmap`]: light-map bakes against closed forms, and the ray caster
//! - [`sample`]: texture lookups, every footprint filter, against exact footprint integrals
//! - [`preview`]: preview renders of the floor view per filter, against a supersampled EWA reference
//! - [`e2e`]: whole commands as a user times them, against the time to decode their input

pub mod compress;
pub mod e2e;
pub mod env;
pub mod lightmap;
pub mod mip;
pub mod normal;
pub mod png_decoders;
pub mod preview;
pub mod sample;
pub mod srgb;

use std::time::Instant;

use serde::Serialize;

/// Options every section gets.
#[derive(Debug, Clone, Copy)]
pub struct BenchConfig {
    /// Smaller inputs and fewer repetitions (for smoke tests and CI).
    pub quick: bool,
    /// Threads for the "all threads" columns.
    pub threads: usize,
}

/// One table: a title, a sentence on what it measures, and rows of cells.
#[derive(Debug, Clone, Serialize)]
pub struct Table {
    /// The heading.
    pub title: String,
    /// What is measured and how, printed under the heading.
    pub note: String,
    /// Column names.
    pub headers: Vec<String>,
    /// Cells, one `Vec` per row, as many as `headers`.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    /// An empty table with these columns.
    pub fn new(title: impl Into<String>, note: impl Into<String>, headers: &[&str]) -> Self {
        Table {
            title: title.into(),
            note: note.into(),
            headers: headers.iter().map(|s| s.to_string()).collect(),
            rows: vec![],
        }
    }
    /// Append a row (as many cells as headers).
    pub fn row(&mut self, cells: Vec<String>) {
        debug_assert_eq!(cells.len(), self.headers.len());
        self.rows.push(cells);
    }
    /// The table as a Markdown section: heading, note, table.
    #[must_use]
    pub fn to_markdown(&self) -> String {
        let mut s = format!(
            "### {}\n\n{}\n\n| {} |\n|{}\n",
            self.title,
            self.note,
            self.headers.join(" | "),
            "---|".repeat(self.headers.len())
        );
        for r in &self.rows {
            s += &format!("| {} |\n", r.join(" | "));
        }
        s
    }
}

/// A named section of the benchmark.
pub struct Section {
    /// The name `texforge bench NAME` selects and the JSON key.
    pub name: &'static str,
    /// The Markdown heading.
    pub title: &'static str,
    /// Measure and return the section's tables.
    pub run: fn(&BenchConfig) -> Vec<Table>,
}

/// All sections, in BENCHMARKS.md order.
pub const SECTIONS: &[Section] = &[
    Section { name: "srgb", title: "sRGB codec", run: srgb::run },
    Section { name: "mip", title: "Mip chains", run: mip::run },
    Section { name: "normal", title: "Height maps to normal maps", run: normal::run },
    Section { name: "env", title: "Environment maps", run: env::run },
    Section { name: "lightmap", title: "Light-map baking", run: lightmap::run },
    Section { name: "sample", title: "Texture sampling", run: sample::run },
    Section { name: "preview", title: "Preview renders", run: preview::run },
    Section { name: "compress", title: "Block compression", run: compress::run },
    Section { name: "e2e", title: "End to end", run: e2e::run_section },
];

/// Run `f` on a pool of `threads` threads.
pub fn on_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool").install(f)
}

/// The best (minimum) wall time of `reps` runs of `f`, in seconds, and the last result.
pub fn time_best<R>(reps: usize, mut f: impl FnMut() -> R) -> (f64, R) {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(r);
    }
    (best, last.expect("at least one run"))
}

/// One line describing the machine, for the head of BENCHMARKS.md.
#[must_use]
pub fn machine_description() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    format!("{cpu}, {cores} hardware threads, {} {}", std::env::consts::OS, std::env::consts::ARCH)
}

/// Format a float with `digits` significant digits, for table cells.
#[must_use]
pub fn sig(v: f64, digits: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        return format!("{v:.*e}", digits.saturating_sub(1));
    }
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    format!("{v:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_table_has_one_separator_cell_per_column() {
        let mut t = Table::new("T", "note", &["a", "b"]);
        t.row(vec!["1".into(), "2".into()]);
        assert_eq!(t.to_markdown(), "### T\n\nnote\n\n| a | b |\n|---|---|\n| 1 | 2 |\n");
    }

    #[test]
    fn significant_digits() {
        assert_eq!(sig(1234.5678, 3), "1235");
        assert_eq!(sig(0.012345, 3), "0.0123");
        assert_eq!(sig(1.5e-7, 2), "1.5e-7");
    }
}
