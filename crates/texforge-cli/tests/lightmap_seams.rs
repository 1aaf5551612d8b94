//! `--stitch`: on a cube whose six faces are separate charts, bilinear
//! lookups on the two sides of every cube edge must agree much better after
//! stitching, and texels away from the seams must not move at all.

use crate::lightmap_util;

use std::collections::HashMap;

use lightmap_util::*;

/// Bilinear lookup (texel centres at +0.5, clamped) of channel R at UV `uv` (image convention).
fn bilinear(map: &Map, uv: [f64; 2]) -> f64 {
    let (w, h) = (map.width as f64, map.height as f64);
    let x = (uv[0] * w - 0.5).clamp(0.0, w - 1.0);
    let y = (uv[1] * h - 0.5).clamp(0.0, h - 1.0);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(map.width - 1), (y0 + 1).min(map.height - 1));
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let r = |x: usize, y: usize| map.rgb(x, y)[0] as f64;
    r(x0, y0) * (1.0 - fx) * (1.0 - fy)
        + r(x1, y0) * fx * (1.0 - fy)
        + r(x0, y1) * (1.0 - fx) * fy
        + r(x1, y1) * fx * fy
}

/// UV (start, end) of one side of an edge.
type Side = ([f64; 2], [f64; 2]);

/// Mean |left - right| along every edge two faces share (from the OBJ data).
fn seam_mismatch(obj: &Obj, map: &Map) -> f64 {
    let key = |v: [f64; 3]| v.map(|c| (c * 1e6).round() as i64);
    let mut edges: HashMap<([i64; 3], [i64; 3]), Vec<Side>> = HashMap::new();
    for f in &obj.f {
        for k in 0..3 {
            let (i, j) = (f[k] - 1, f[(k + 1) % 3] - 1);
            let img = |t: [f64; 2]| [t[0], 1.0 - t[1]];
            let (a, b) = (key(obj.v[i]), key(obj.v[j]));
            let (ua, ub) = (img(obj.vt[i]), img(obj.vt[j]));
            if a < b {
                edges.entry((a, b)).or_default().push((ua, ub))
            } else {
                edges.entry((b, a)).or_default().push((ub, ua))
            }
        }
    }
    let (mut sum, mut n) = (0.0, 0);
    for sides in edges.values().filter(|s| s.len() == 2 && s[0] != s[1]) {
        for k in 0..20 {
            let t = (k as f64 + 0.5) / 20.0;
            let at = |(p, q): Side| [p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t];
            sum += (bilinear(map, at(sides[0])) - bilinear(map, at(sides[1]))).abs();
            n += 1;
        }
    }
    assert_eq!(n, 12 * 20, "a cube has 12 seam edges");
    sum / n as f64
}

#[test]
fn stitching_closes_cube_seams_and_leaves_the_rest() {
    let dir = tempfile::tempdir().unwrap();
    let mut cube = inward_cube(1.0, 0.03);
    for f in &mut cube.f {
        f.swap(1, 2); // outward
    }
    cube.write(&p(dir.path(), "cube.obj"));
    let sp = p(dir.path(), "scene.toml");
    std::fs::write(
        &sp,
        "[settings]\nresolution = 32\nsamples = 64\n[[mesh]]\nfile = \"cube.obj\"\n\
         [[light]]\ntype = \"point\"\nposition = [2.5, 1.8, 1.2]\nintensity = 20\n[sky]\nradiance = 0.3\n",
    )
    .unwrap();
    let (plain, stitched) = (p(dir.path(), "plain.exr"), p(dir.path(), "stitched.exr"));
    bake(&["lightmap", s(&sp), "-o", s(&plain), "--format", "float", "--quiet"]);
    let err = bake(&["lightmap", s(&sp), "-o", s(&stitched), "--format", "float", "--stitch"]);
    assert!(err.contains("stitched 12 seam edges"), "{err}");
    let (a, b) = (Map::read(&plain), Map::read(&stitched));
    let (before, after) = (seam_mismatch(&cube, &a), seam_mismatch(&cube, &b));
    assert!(before > 0.01, "the unstitched seams do differ: {before}");
    eprintln!("seam mismatch {before} -> {after}");
    assert!(after < 0.2 * before, "mismatch {before} -> {after}");
    // texels that no seam lookup touches keep their values exactly: the centre of each face
    for k in 0..6 {
        let (cx, cy) = ((k % 3) as f64 / 3.0 + 1.0 / 6.0, (k / 3) as f64 / 2.0 + 0.25);
        let (x, y) = ((cx * 32.0) as usize, (cy * 32.0) as usize);
        assert_eq!(a.rgb(x, y), b.rgb(x, y), "face {k} centre texel moved");
    }
}
