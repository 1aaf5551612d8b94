//! `texforge bench --quick` runs every section and fills every table (a smoke
//! test: the figures themselves belong in BENCHMARKS.md, never in asserts).

use crate::common;

#[test]
fn quick_bench_runs_every_section() {
    let (code, out, err) = common::texforge(&["bench", "--quick", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for section in texforge_bench::SECTIONS {
        let tables = v[section.name].as_array().unwrap_or_else(|| panic!("section {} missing", section.name));
        assert!(!tables.is_empty(), "{}", section.name);
        for t in tables {
            let rows = t["rows"].as_array().unwrap();
            assert!(!rows.is_empty(), "{}: {}", section.name, t["title"]);
            let width = t["headers"].as_array().unwrap().len();
            assert!(rows.iter().all(|r| r.as_array().unwrap().len() == width));
        }
    }
}

#[test]
fn unknown_section_is_a_usage_error() {
    common::assert_fails(&["bench", "nosuch"], 2, "nosuch", "unknown bench section");
}
