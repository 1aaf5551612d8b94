//! Smoke test of `texforge bench --quick lightmap`: the three tables are
//! there and the zero-variance scenes (open sky, furnace box) come out exact.

mod lightmap_util;

#[test]
fn quick_lightmap_bench_runs() {
    let out = lightmap_util::texforge(&["bench", "--quick", "--json", "lightmap"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let tables = json["lightmap"].as_array().expect("lightmap tables");
    assert_eq!(tables.len(), 3);
    let rows = tables[0]["rows"].as_array().unwrap();
    for row in rows {
        let name = row[0].as_str().unwrap();
        let rms: f64 = row[5].as_str().unwrap().parse().unwrap();
        if name.contains("sky") || name.contains("furnace") {
            assert!(rms < 1e-4, "{name}: {rms}");
        } else {
            assert!(rms < 0.2, "{name}: {rms}");
        }
    }
}
