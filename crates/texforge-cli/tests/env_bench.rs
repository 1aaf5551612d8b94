//! The env section of `texforge bench` runs (quick) and prints its tables.

#[test]
fn quick_env_bench_runs() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_texforge"))
        .args(["bench", "--quick", "--json", "env"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let tables = v["env"].as_array().unwrap();
    assert_eq!(tables.len(), 3);
    for t in tables {
        assert!(!t["rows"].as_array().unwrap().is_empty(), "{}", t["title"]);
    }
    // the integrating samplings keep the energy of the disc when minifying, and the
    // default (area) beats a bilinear point sample on the RMS error of every conversion
    let minify = &tables[1]["rows"];
    let number = |row: &serde_json::Value, k: usize| row[k].as_str().unwrap().parse::<f64>().unwrap();
    let rows = minify.as_array().unwrap();
    for name in ["area", "footprint"] {
        let row = rows.iter().find(|r| r[1] == name).unwrap();
        assert!(number(row, 8).abs() < 0.01, "{row}");
    }
    for t in &tables[..2] {
        let rows = t["rows"].as_array().unwrap();
        for area in rows.iter().filter(|r| r[1] == "area") {
            let point = rows.iter().find(|r| r[0] == area[0] && r[1] == "bilinear point").unwrap();
            assert!(number(area, 5) < number(point, 5), "{area} vs {point}");
        }
    }
}
