//! sRGB codec speed: the table-driven 8-bit decode / encode against the exact
//! f64 curve, on every code and on a sweep of linear values.

use std::hint::black_box;

use super::{BenchConfig, Table, sig, time_best};
use texforge::image::srgb;

pub fn run(cfg: &BenchConfig) -> Vec<Table> {
    let n: usize = if cfg.quick { 1 << 18 } else { 1 << 24 };
    let reps = if cfg.quick { 2 } else { 5 };
    let codes: Vec<u8> = (0..n).map(|i| (i.wrapping_mul(2_654_435_761) >> 7) as u8).collect();
    let linear: Vec<f32> = (0..n).map(|i| (i as f32 + 0.5) / n as f32).collect();
    let mut t = Table::new(
        "sRGB transfer functions, one thread",
        format!(
            "{n} values per run, best of {reps}. Error: largest difference in codes (or relative, for decode) against the exact IEC 61966-2-1 curve in f64."
        ),
        &["operation", "ns / value", "Mvalues/s", "max error vs exact"],
    );
    let mut add = |name: &str, secs: f64, err: String| {
        t.row(vec![name.into(), sig(secs * 1e9 / n as f64, 3), sig(n as f64 / secs / 1e6, 3), err]);
    };

    let (s, out) = time_best(reps, || codes.iter().map(|&c| srgb::decode_u8(c)).collect::<Vec<f32>>());
    let err = codes
        .iter()
        .zip(&out)
        .map(|(&c, &v)| {
            ((v as f64 - srgb::decode_exact(c as f64 / 255.0)) / srgb::decode_exact(c as f64 / 255.0).max(1e-30)).abs()
        })
        .fold(0.0, f64::max);
    add("decode u8 -> f32, table", s, format!("{} rel", sig(err, 2)));
    let (s, _) = time_best(reps, || {
        codes.iter().map(|&c| srgb::decode_exact(black_box(c) as f64 / 255.0) as f32).collect::<Vec<f32>>()
    });
    add("decode u8 -> f32, exact powf", s, "0".into());

    let (s, table_codes) = time_best(reps, || linear.iter().map(|&l| srgb::encode_u8(l)).collect::<Vec<u8>>());
    let (s_exact, exact_codes) =
        time_best(reps, || linear.iter().map(|&l| srgb::encode_u8_exact(black_box(l))).collect::<Vec<u8>>());
    let diff = table_codes.iter().zip(&exact_codes).map(|(a, b)| a.abs_diff(*b)).max().unwrap_or(0);
    add("encode f32 -> u8, table + thresholds", s, format!("{diff} codes"));
    add("encode f32 -> u8, exact powf", s_exact, "0 codes".into());
    let (s, _) = time_best(reps, || linear.iter().map(|&l| srgb::encode_u16(black_box(l))).collect::<Vec<u16>>());
    add("encode f32 -> u16, exact powf", s, "0 codes".into());
    vec![t]
}
