//! `--unwrap`: meshes without light-map UVs get generated charts. Convex
//! shapes under a constant sky see the sky over their whole hemisphere, so
//! every valid texel must hold L, and the charts must not overlap.

use crate::lightmap_util;

use lightmap_util::*;

/// A UV sphere (no texture coordinates), outward winding.
fn sphere_obj(rings: usize, segments: usize) -> String {
    let mut s = String::new();
    for i in 0..=rings {
        let th = std::f64::consts::PI * i as f64 / rings as f64;
        for j in 0..segments {
            let ph = std::f64::consts::TAU * j as f64 / segments as f64;
            s += &format!("v {} {} {}\n", th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin());
        }
    }
    let id = |i: usize, j: usize| i * segments + j % segments + 1;
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (id(i, j), id(i, j + 1), id(i + 1, j + 1), id(i + 1, j));
            if i != 0 {
                s += &format!("f {a} {b} {d}\n");
            }
            if i != rings - 1 {
                s += &format!("f {b} {c} {d}\n");
            }
        }
    }
    s
}

/// A cube (no texture coordinates), outward winding.
fn cube_obj() -> String {
    let c = inward_cube(1.0, 0.0);
    let mut s: String = c.v.iter().map(|v| format!("v {} {} {}\n", v[0], v[1], v[2])).collect();
    for f in &c.f {
        s += &format!("f {} {} {}\n", f[0], f[2], f[1]); // swapped: outward
    }
    s
}

fn check(obj: &str, name: &str, charts: Option<usize>) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(p(dir.path(), &format!("{name}.obj")), obj).unwrap();
    let sp = p(dir.path(), "scene.toml");
    std::fs::write(
        &sp,
        format!("[settings]\nresolution = 48\nsamples = 16\n[[mesh]]\nfile = \"{name}.obj\"\n[sky]\nradiance = 0.5\n"),
    )
    .unwrap();
    let (out, mask) = (p(dir.path(), "out.exr"), p(dir.path(), "mask.exr"));
    // without --unwrap: the error points to it
    let r = texforge(&["lightmap", s(&sp), "-o", s(&out)]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--unwrap"));
    let err = bake(&["lightmap", s(&sp), "-o", s(&out), "--mask", s(&mask), "--unwrap", "--format", "float"]);
    assert!(!err.contains("overlapping"), "{err}");
    if let Some(n) = charts {
        assert!(err.contains(&format!("unwrapped into {n} charts")), "{err}");
    }
    let (map, mask) = (Map::read(&out), Map::read(&mask));
    let valid: Vec<usize> = (0..48 * 48).filter(|&i| mask.channel("Y")[i] == 1.0).collect();
    assert!(valid.len() > 48 * 48 / 10, "{} valid texels", valid.len());
    for i in valid {
        let v = map.channel("R")[i];
        assert!((v - 0.5).abs() < 0.01, "texel {i}: {v}");
    }
}

#[test]
fn cube_unwraps_into_six_charts() {
    check(&cube_obj(), "cube", Some(6));
}

#[test]
fn sphere_unwraps_without_overlap() {
    check(&sphere_obj(8, 12), "ball", None);
}

/// `count` helicoid ramps side by side (no texture coordinates): each climbs
/// one and a half turns between radii 0.5 and 1 at a shallow pitch, so all its
/// normals lie within a few degrees of +Y (one chart by angle), yet projected
/// along Y it covers itself after one turn. Many small charts, like a
/// detailed asset.
fn ramps_obj(count: usize) -> String {
    let (seg, turns, pitch) = (16usize, 1.5f64, 0.3f64);
    let steps = (seg as f64 * turns) as usize;
    let mut s = String::new();
    let mut base = 1;
    for k in 0..count {
        let (ox, oz) = ((k % 16) as f64 * 2.5, (k / 16) as f64 * 2.5);
        for i in 0..=steps {
            let a = std::f64::consts::TAU * i as f64 / seg as f64;
            let y = pitch * a / std::f64::consts::TAU;
            for r in [0.5, 1.0] {
                s += &format!("v {} {} {}\n", ox + r * a.cos(), y, oz - r * a.sin());
            }
        }
        for i in 0..steps {
            let (a, b, c, d) = (base + 2 * i, base + 2 * i + 1, base + 2 * i + 3, base + 2 * i + 2);
            // counter-clockwise seen from above (+Y)
            s += &format!("f {a} {b} {c}\nf {a} {c} {d}\n");
        }
        base += 2 * (steps + 1);
    }
    s
}

/// Positions, TEXCOORD_1 and triangles of a mesh file.
type MeshData = (Vec<[f32; 3]>, Vec<[f32; 2]>, Vec<[u32; 3]>);

/// Positions, TEXCOORD_1 and triangles of a .glb, read by the `gltf` crate.
fn read_glb(path: &std::path::Path) -> MeshData {
    let (doc, buffers, _) = gltf::import(path).expect("the gltf crate reads the written mesh");
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let r = prim.reader(|b| Some(&buffers[b.index()]));
    let pos: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
    let uv: Vec<[f32; 2]> = r.read_tex_coords(1).expect("TEXCOORD_1").into_f32().collect();
    let idx: Vec<u32> = r.read_indices().unwrap().into_u32().collect();
    (pos, uv, idx.chunks(3).map(|t| [t[0], t[1], t[2]]).collect())
}

/// Whether 2D triangle `t` and the texel square at (x, y) share positive area
/// (separating axes: the square's two, the triangle's three edge normals).
fn touches_texel(t: &[[f64; 2]; 3], x: f64, y: f64) -> bool {
    let lo = [0, 1].map(|k| t.iter().map(|p| p[k]).fold(f64::MAX, f64::min));
    let hi = [0, 1].map(|k| t.iter().map(|p| p[k]).fold(f64::MIN, f64::max));
    if hi[0] <= x || lo[0] >= x + 1.0 || hi[1] <= y || lo[1] >= y + 1.0 {
        return false;
    }
    let area = (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[1][1] - t[0][1]) * (t[2][0] - t[0][0]);
    let corners = [[x, y], [x + 1.0, y], [x, y + 1.0], [x + 1.0, y + 1.0]];
    for k in 0..3 {
        let (p, q) = (t[k], t[(k + 1) % 3]);
        let side = |c: &[f64; 2]| area.signum() * ((q[0] - p[0]) * (c[1] - p[1]) - (q[1] - p[1]) * (c[0] - p[0]));
        if corners.iter().all(|c| side(c) <= 0.0) {
            return false;
        }
    }
    true
}

#[test]
fn many_small_charts_never_overlap_and_keep_their_gap() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(p(dir.path(), "ramps.obj"), ramps_obj(160)).unwrap();
    let sp = p(dir.path(), "scene.toml");
    std::fs::write(
        &sp,
        "[settings]\nresolution = 256\nsamples = 1\nbounces = 0\n[[mesh]]\nfile = \"ramps.obj\"\n[sky]\nradiance = 1\n",
    )
    .unwrap();
    let out = p(dir.path(), "ramps.exr");
    let r = texforge(&["lightmap", s(&sp), "-o", s(&out), "--unwrap", "--padding", "4"]);
    let (stdout, stderr) = (String::from_utf8_lossy(&r.stdout), String::from_utf8_lossy(&r.stderr));
    assert!(r.status.success(), "{stderr}");
    assert!(!stderr.contains("overlapping"), "{stderr}");
    let glb = p(dir.path(), "ramps.glb");
    let (pos, uv, tris) = read_glb(&glb);
    assert!(stdout.contains(&format!("wrote {} (glTF, {} vertices, TEXCOORD_1)", s(&glb), pos.len())), "{stdout}");
    // charts: triangles joined through shared vertices of the written mesh
    let mut parent: Vec<usize> = (0..pos.len()).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for t in &tris {
        for k in 1..3 {
            let (a, b) = (root(&mut parent, t[0] as usize), root(&mut parent, t[k] as usize));
            parent[a.max(b)] = a.min(b);
        }
    }
    let chart: Vec<usize> = tris.iter().map(|t| root(&mut parent, t[0] as usize)).collect();
    let mut ids: Vec<usize> = chart.clone();
    ids.sort();
    ids.dedup();
    assert!(ids.len() >= 320, "{} charts: each ramp must be cut at least once", ids.len());

    let n = 256usize;
    let texel_tris: Vec<[[f64; 2]; 3]> =
        tris.iter().map(|t| t.map(|i| uv[i as usize].map(|c| c as f64 * n as f64))).collect();
    // 1. no point of the map lies inside two triangles (4 x 4 points per texel)
    let mut hits = vec![0u8; n * n * 16];
    for t in &texel_tris {
        let area = (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[1][1] - t[0][1]) * (t[2][0] - t[0][0]);
        let lo = [0, 1].map(|k| t.iter().map(|p| p[k]).fold(f64::MAX, f64::min));
        let hi = [0, 1].map(|k| t.iter().map(|p| p[k]).fold(f64::MIN, f64::max));
        for sy in (lo[1] * 4.0).floor().max(0.0) as usize..((hi[1] * 4.0).ceil() as usize).min(n * 4) {
            for sx in (lo[0] * 4.0).floor().max(0.0) as usize..((hi[0] * 4.0).ceil() as usize).min(n * 4) {
                let q = [(sx as f64 + 0.5) / 4.0, (sy as f64 + 0.5) / 4.0];
                let inside = (0..3).all(|k| {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    area.signum() * ((b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])) > 1e-9
                });
                if inside {
                    hits[sy * n * 4 + sx] += 1;
                    assert!(hits[sy * n * 4 + sx] < 2, "point ({}, {}) lies in two triangles", q[0], q[1]);
                }
            }
        }
    }
    // 2. every texel a chart touches is at least `padding` empty texels away from any other chart's
    let gap = 4i64;
    let mut owner = vec![usize::MAX; n * n];
    for (t, &c) in texel_tris.iter().zip(&chart) {
        for y in 0..n {
            for x in 0..n {
                if touches_texel(t, x as f64, y as f64) {
                    let o = &mut owner[y * n + x];
                    assert!(*o == usize::MAX || *o == c, "texel ({x}, {y}) is covered by two charts");
                    *o = c;
                }
            }
        }
    }
    for y in 0..n as i64 {
        for x in 0..n as i64 {
            let c = owner[(y * n as i64 + x) as usize];
            if c == usize::MAX {
                continue;
            }
            for dy in -gap..=gap {
                for dx in -gap..=gap {
                    let (u, v) = (x + dx, y + dy);
                    if (0..n as i64).contains(&u) && (0..n as i64).contains(&v) {
                        let o = owner[(v * n as i64 + u) as usize];
                        assert!(
                            o == usize::MAX || o == c,
                            "texels ({x}, {y}) and ({u}, {v}) of two charts are closer than {gap} empty texels"
                        );
                    }
                }
            }
        }
    }
}

/// The written mesh is what the light map was baked for: a cube under a sun,
/// each triangle's UV centroid (v down, row 0 on top, texel centres at +0.5)
/// must find its own face's irradiance / pi; the mesh loads back through
/// texforge's glTF loader with the same UVs and re-bakes to the same bytes;
/// the OBJ option holds the same UVs (v flipped twice: within 1e-7).
#[test]
fn unwrapped_mesh_is_written_and_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(p(dir.path(), "cube.obj"), cube_obj()).unwrap();
    let light = "[[light]]\ntype = \"directional\"\ndirection = [-1, -2, -3]\nirradiance = 3\n";
    let settings = "[settings]\nresolution = 64\nsamples = 4\nbounces = 0\n";
    let sp = p(dir.path(), "scene.toml");
    std::fs::write(&sp, format!("{settings}[[mesh]]\nfile = \"cube.obj\"\n{light}")).unwrap();
    let out = p(dir.path(), "light.exr");
    bake(&["lightmap", s(&sp), "-o", s(&out), "--unwrap", "--format", "float"]);
    let glb = p(dir.path(), "light.glb");
    let (pos, uv, tris) = read_glb(&glb);
    let map = Map::read(&out);
    let d = glam::DVec3::new(-1.0, -2.0, -3.0).normalize();
    for t in &tris {
        let [a, b, c] = t.map(|i| glam::Vec3::from(pos[i as usize]).as_dvec3());
        let n = (b - a).cross(c - a).normalize();
        let expect = 3.0 * n.dot(-d).max(0.0) / std::f64::consts::PI;
        let centroid = t.iter().fold([0.0f64; 2], |s, &i| [0, 1].map(|k| s[k] + uv[i as usize][k] as f64 / 3.0));
        let (x, y) = ((centroid[0] * 64.0).floor() as usize, (centroid[1] * 64.0).floor() as usize);
        let got = map.rgb(x, y)[0] as f64;
        assert!((got - expect).abs() < 1e-4, "face {n}: texel ({x}, {y}) holds {got}, expected {expect}");
    }
    // texforge's own loader: the default light-map set is TEXCOORD_1
    let mesh = texforge::mesh::load(&glb, "cube", &Default::default()).unwrap();
    assert_eq!(mesh.uvs.iter().map(|v| v.to_array()).collect::<Vec<_>>(), uv);
    assert_eq!(mesh.positions.iter().map(|v| v.to_array()).collect::<Vec<_>>(), pos);
    // baking the written mesh as given reproduces the map
    let sp2 = p(dir.path(), "again.toml");
    std::fs::write(&sp2, format!("{settings}[[mesh]]\nfile = \"light.glb\"\n{light}")).unwrap();
    let out2 = p(dir.path(), "again.exr");
    bake(&["lightmap", s(&sp2), "-o", s(&out2), "--format", "float"]);
    assert_eq!(Map::read(&out2).channel("R"), map.channel("R"));
    // the OBJ option
    let obj = p(dir.path(), "light.obj");
    let r = texforge(&["lightmap", s(&sp), "-o", s(&out), "--unwrap", "--mesh-out", s(&obj)]);
    assert!(String::from_utf8_lossy(&r.stdout).contains(&format!("wrote {} (OBJ, {} vertices", s(&obj), pos.len())));
    let from_obj = texforge::mesh::load(&obj, "cube", &Default::default()).unwrap();
    assert_eq!(from_obj.uvs.len(), uv.len());
    for (a, b) in from_obj.uvs.iter().zip(&uv) {
        assert!((a.x - b[0]).abs() <= 1e-7 && (a.y - b[1]).abs() <= 1e-7, "{a} vs {b:?}");
    }
}
