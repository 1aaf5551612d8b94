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
    // the default footprint integration keeps the energy of the disc when minifying
    let minify = &tables[1]["rows"];
    let energy = |row: &serde_json::Value| row[8].as_str().unwrap().parse::<f64>().unwrap().abs();
    let rows = minify.as_array().unwrap();
    let footprint = rows.iter().find(|r| r[1] == "footprint").unwrap();
    assert!(energy(footprint) < 0.01, "{footprint}");
}
