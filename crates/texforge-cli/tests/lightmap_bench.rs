//! Smoke test of `texforge bench --quick lightmap`: the four tables are
//! there, the zero-variance scenes (open sky, furnace box) come out exact,
//! and sampling the HDR sun sky's map beats cosine rays alone.

use crate::lightmap_util;

#[test]
fn quick_lightmap_bench_runs() {
    let out = lightmap_util::texforge(&["bench", "--quick", "--json", "lightmap"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    let tables = json["lightmap"].as_array().expect("lightmap tables");
    assert_eq!(tables.len(), 4);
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
    // the HDR sun sky: sampling the map beats the cosine lobe alone at equal samples
    let sun = &tables[1];
    assert_eq!(sun["title"].as_str().unwrap(), "HDR sun sky: error vs samples");
    let rows = sun["rows"].as_array().unwrap();
    let rms = |k: usize| -> f64 { rows[k][3].as_str().unwrap().parse().unwrap() };
    assert_eq!((rows[0][1].as_str().unwrap(), rows[1][1].as_str().unwrap()), ("cosine", "mis"));
    assert!(rms(1) * 3.0 < rms(0), "mis {} vs cosine {}", rms(1), rms(0));
}
