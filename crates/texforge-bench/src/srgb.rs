//! sRGB codec speed: the table-driven 8-bit decode / encode and the exact
//! powf paths of `texforge::image::srgb`, on every code and on a sweep of
//! linear values, with their errors against the bench's own exact curve
//! ([`exact`]).

pub(crate) mod exact;

use std::hint::black_box;

use super::{BenchConfig, Table, sig, time_best};
use texforge::image::srgb;

/// Largest |code difference| of `f` against the exact curve's codes (`max` + 1 levels) over `inputs`.
fn code_error<T: Into<u32>>(inputs: &[f32], max: f64, f: impl Fn(f32) -> T) -> u32 {
    inputs.iter().map(|&l| f(l).into().abs_diff(exact::code(l as f64, max))).max().unwrap_or(0)
}

/// Largest relative error of decoded `values` of `codes` against the exact curve.
fn decode_error(codes: &[u8], values: &[f32]) -> f64 {
    codes
        .iter()
        .zip(values)
        .map(|(&c, &v)| {
            let r = exact::decode(c as f64 / 255.0);
            ((v as f64 - r) / r.max(1e-30)).abs()
        })
        .fold(0.0, f64::max)
}

/// A relative error for a cell: "0" when exact.
fn rel(e: f64) -> String {
    if e == 0.0 { "0".into() } else { format!("{} rel", sig(e, 2)) }
}

/// The section's tables, in BENCHMARKS.md order.
pub fn run(cfg: &BenchConfig) -> Vec<Table> {
    let n: usize = if cfg.quick { 1 << 18 } else { 1 << 24 };
    let reps = if cfg.quick { 2 } else { 5 };
    let codes: Vec<u8> = (0..n).map(|i| (i.wrapping_mul(2_654_435_761) >> 7) as u8).collect();
    let linear: Vec<f32> = (0..n).map(|i| (i as f32 + 0.5) / n as f32).collect();
    // the encoders are also checked on every code's decoded value: the round trip must give the code back
    let with_codes = |bits: u32| {
        let max = ((1u32 << bits) - 1) as f64;
        let mut v = linear.clone();
        v.extend((0..=max as u32).map(|c| exact::decode(c as f64 / max) as f32));
        v
    };
    let (check8, check16) = (with_codes(8), with_codes(16));
    let mut t = Table::new(
        "sRGB transfer functions, one thread",
        format!(
            "{n} values per run, best of {reps}. Error: largest difference in codes (or relative, for decode) against the exact IEC 61966-2-1 curve in f64, the bench's own (written apart from the library); encoders are checked on the timed values and on every code's decoded value (the round trip)."
        ),
        &["operation", "ns / value", "Mvalues/s", "max error vs exact"],
    );
    let mut add = |name: &str, secs: f64, err: String| {
        t.row(vec![name.into(), sig(secs * 1e9 / n as f64, 3), sig(n as f64 / secs / 1e6, 3), err]);
    };

    let (s, out) = time_best(reps, || codes.iter().map(|&c| srgb::decode_u8(c)).collect::<Vec<f32>>());
    add("decode u8 -> f32, table", s, rel(decode_error(&codes, &out)));
    let (s, out) = time_best(reps, || {
        codes.iter().map(|&c| srgb::decode_exact(black_box(c) as f64 / 255.0) as f32).collect::<Vec<f32>>()
    });
    // an f32 result: its error is at least the rounding to f32
    add("decode u8 -> f32, exact powf", s, rel(decode_error(&codes, &out)));

    let (s, _) = time_best(reps, || linear.iter().map(|&l| srgb::encode_u8(l)).collect::<Vec<u8>>());
    add("encode f32 -> u8, table + thresholds", s, format!("{} codes", code_error(&check8, 255.0, srgb::encode_u8)));
    let (s, _) = time_best(reps, || linear.iter().map(|&l| srgb::encode_u8_exact(black_box(l))).collect::<Vec<u8>>());
    add("encode f32 -> u8, exact powf", s, format!("{} codes", code_error(&check8, 255.0, srgb::encode_u8_exact)));
    let (s, _) = time_best(reps, || linear.iter().map(|&l| srgb::encode_u16(black_box(l))).collect::<Vec<u16>>());
    add("encode f32 -> u16, exact powf", s, format!("{} codes", code_error(&check16, 65535.0, srgb::encode_u16)));
    vec![t]
}
