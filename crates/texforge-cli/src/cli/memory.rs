//! The memory a job's images need, stated from its input's header
//! (`io::probe`) and checked against `--max-bytes` before the job starts
//! (README, "Memory"). The factors are the measured peaks of each command's
//! paths (BENCHMARKS.md, end to end: the "estimate" column), rounded up.

use std::path::Path;

use texforge::error::Limit;
use texforge::io::{self, Probe, ReadOptions};

use super::CliError;

/// What a job does with its input, for [`need`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Job {
    /// `texforge mip`; `codes`: the 8-bit path is open to it (its options and output allow it).
    Mip { codes: bool },
    /// `texforge convert`, as `Mip`.
    Convert { codes: bool },
    /// `texforge normal`: 8-bit outputs made band by band (`unorm8`), or a chain (`mips`).
    Normal { unorm8: bool, mips: bool },
    /// `texforge env`'s input side (its output is checked apart, once its size is known).
    Env,
}

/// The bytes a job needs, and how the figure was made (for the message).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Need {
    pub bytes: u64,
    pub how: String,
}

/// The memory `job` needs for the file `p`: a multiple of its decoded f32
/// size (or, for normal maps, bytes per texel), plus the file itself where
/// the reader holds it whole.
pub fn need(job: Job, p: &Probe) -> Need {
    let f32_bytes = p.f32_bytes();
    let texels = u64::from(p.width) * u64::from(p.height);
    // tenths of the decoded f32 size
    let times = |tenths: u64, path: &str| Need {
        bytes: f32_bytes.saturating_mul(tenths) / 10 + p.file_bytes,
        how: format!(
            "{path}: {}.{}x its decoded f32 size of {}, and the file's {}",
            tenths / 10,
            tenths % 10,
            io::human_bytes(f32_bytes),
            io::human_bytes(p.file_bytes)
        ),
    };
    match job {
        Job::Mip { codes } if codes && p.srgb8 => times(5, "the 8-bit path"),
        Job::Mip { .. } => times(30, "the f32 path"),
        Job::Convert { codes } if codes && p.srgb8 => times(3, "the 8-bit path"),
        Job::Convert { .. } => times(33, "the f32 path"),
        Job::Normal { unorm8, mips } => {
            let per_texel = if mips {
                72
            } else if unorm8 {
                8
            } else {
                40
            };
            Need {
                bytes: f32_bytes + texels.saturating_mul(per_texel) + p.file_bytes,
                how: format!(
                    "its decoded f32 size of {}, {per_texel} bytes a texel for the normals{}, and the file's {}",
                    io::human_bytes(f32_bytes),
                    if mips { " and their chain" } else { "" },
                    io::human_bytes(p.file_bytes)
                ),
            }
        }
        Job::Env => times(45, "the input side"),
    }
}

/// Refuse `job` on `input` when it needs more than `opts`' `--max-bytes`,
/// from the header alone (exit 1, naming the figure, how it was made and
/// the option); a header that cannot be read is left to the reader's errors.
pub fn check(input: &Path, job: Job, opts: &ReadOptions) -> Result<(), CliError> {
    check_all(&[input], job, opts).map(|_| ())
}

/// [`check`] of a job that reads every file of `inputs` (six cube faces):
/// their needs summed, which it returns.
pub fn check_all(inputs: &[&Path], job: Job, opts: &ReadOptions) -> Result<u64, CliError> {
    let mut probes = Vec::with_capacity(inputs.len());
    for p in inputs {
        // a header the probe cannot read: the reader, which reads it next, says exactly why
        let Ok(probe) = io::probe(p, opts) else { return Ok(0) };
        probes.push(probe);
    }
    let needs: Vec<Need> = probes.iter().map(|p| need(job, p)).collect();
    let total = needs.iter().fold(0u64, |t, n| t.saturating_add(n.bytes));
    if job != Job::Env {
        report(total);
    }
    let budget = opts.limits.max_bytes;
    if total <= budget {
        return Ok(total);
    }
    let (input, probe, need) = (inputs[0], &probes[0], &needs[0]);
    let name = match job {
        Job::Mip { .. } => "mip",
        Job::Convert { .. } => "convert",
        Job::Normal { .. } => "normal",
        Job::Env => "env",
    };
    let what = format!(
        "{}x{} {}-bit {} of {} channel(s)",
        probe.width,
        probe.height,
        probe.bits,
        probe.format.name(),
        probe.channels
    );
    let about = if inputs.len() == 1 {
        format!("this {what} ({})", need.how)
    } else {
        format!("these {} files (the first, {what}: {})", inputs.len(), need.how)
    };
    Err(texforge::Error::limits(
        Limit::MaxBytes(budget),
        format!("the {name} job needs about {} for {about}, over {}", io::human_bytes(total), io::human_bytes(budget)),
    )
    .at(input)
    .into())
}

/// `texforge env`'s whole need, once its output's size is known: the input
/// side ([`check_all`] of `Job::Env`) and 1.5x the output's f32 bytes
/// (every face and level: the maps, and their encoding as they are written).
pub fn check_env(input: &Path, input_side: u64, output_f32: u64, opts: &ReadOptions) -> Result<(), CliError> {
    let output = output_f32.saturating_mul(3) / 2;
    let total = input_side.saturating_add(output);
    report(total);
    let budget = opts.limits.max_bytes;
    if total <= budget {
        return Ok(());
    }
    Err(texforge::Error::limits(
        Limit::MaxBytes(budget),
        format!(
            "the env job needs about {} (the input side {}, the output {}), over {}",
            io::human_bytes(total),
            io::human_bytes(input_side),
            io::human_bytes(output),
            io::human_bytes(budget)
        ),
    )
    .at(input)
    .into())
}

/// The job's stated need on stderr where `texforge bench e2e` asks for it
/// (`TEXFORGE_REPORT_PEAK_MEMORY`), to be set beside the peak it measures.
fn report(total: u64) {
    if std::env::var_os("TEXFORGE_REPORT_PEAK_MEMORY").is_some() {
        eprintln!("texforge: estimated memory {total} bytes");
    }
}

/// This machine's physical memory (Linux: MemTotal of /proc/meminfo).
fn physical_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// `--max-bytes auto`: three quarters of this machine's memory, at least
/// 2 GiB (8 GiB where the size is unknown).
pub fn auto_budget() -> u64 {
    physical_memory().map_or(8 << 30, |m| m / 4 * 3).max(2 << 30)
}

/// `--max-bytes`: `auto`, a number of bytes, or one with K, M, G or T (powers of 1024; `KiB`, `MB` ... also read so).
pub fn parse_max_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    if t.eq_ignore_ascii_case("auto") {
        return Ok(auto_budget());
    }
    let digits = t.find(|c: char| !c.is_ascii_digit()).unwrap_or(t.len());
    let (number, unit) = t.split_at(digits);
    let n: u64 = number.parse().map_err(|_| format!("'{s}' is not auto, a number of bytes, or one with K, M, G, T"))?;
    let shift = match unit.trim().to_ascii_uppercase().trim_end_matches('B').trim_end_matches('I') {
        "" => 0,
        "K" => 10,
        "M" => 20,
        "G" => 30,
        "T" => 40,
        _ => return Err(format!("'{s}': unknown unit '{unit}' (K, M, G or T, powers of 1024)")),
    };
    n.checked_mul(1 << shift).ok_or_else(|| format!("'{s}' is too large"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_in_powers_of_1024() {
        assert_eq!(parse_max_bytes("1000"), Ok(1000));
        assert_eq!(parse_max_bytes("512M"), Ok(512 << 20));
        assert_eq!(parse_max_bytes("8G"), Ok(8 << 30));
        assert_eq!(parse_max_bytes("8GiB"), Ok(8 << 30));
        assert_eq!(parse_max_bytes("3 KB"), Ok(3 << 10));
        assert!(parse_max_bytes("auto").is_ok_and(|b| b >= 2 << 30));
        assert!(parse_max_bytes("8X").is_err());
        assert!(parse_max_bytes("-1").is_err());
        assert!(parse_max_bytes("99999999999T").is_err());
    }

    fn probe(w: u32, h: u32, channels: usize, srgb8: bool, file_bytes: u64) -> Probe {
        Probe {
            format: io::FileFormat::Png,
            width: w,
            height: h,
            channels,
            bits: if srgb8 { 8 } else { 16 },
            float: false,
            srgb8,
            texels: u64::from(w) * u64::from(h),
            file_bytes,
        }
    }

    #[test]
    fn a_16k_rgba8_chain_fits_the_2_gib_it_is_measured_in() {
        // BENCHMARKS.md: the 16384^2 RGBA8 box chain peaks near 1.4 GiB from a 0.7 GB file
        let p = probe(16384, 16384, 4, true, 720 << 20);
        let n = need(Job::Mip { codes: true }, &p);
        assert_eq!(n.bytes, (16384u64 * 16384 * 16) * 5 / 10 + (720 << 20));
        assert!(n.bytes > 1400 << 20 && n.bytes < 3 << 30, "{n:?}");
        // the f32 path of the same size: 3x of 4 GiB
        let wide = probe(16384, 16384, 4, false, 1 << 30);
        assert_eq!(need(Job::Mip { codes: true }, &wide).bytes, (16384u64 * 16384 * 16) * 3 + (1 << 30));
        assert!(
            need(Job::Normal { unorm8: true, mips: false }, &p).bytes
                < need(Job::Normal { unorm8: false, mips: true }, &p).bytes
        );
    }
}
