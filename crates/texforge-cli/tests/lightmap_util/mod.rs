//! Helpers shared by the light-map tests: tiny OBJ writers, running the
//! binary, reading the EXR maps back (with the `exr` crate, independently of
//! texforge's reader).
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Output;

pub struct Obj {
    pub v: Vec<[f64; 3]>,
    pub vt: Vec<[f64; 2]>,
    /// Triangles of 1-based (v, vt) indices equal for both.
    pub f: Vec<[usize; 3]>,
}

impl Obj {
    pub fn new() -> Self {
        Obj { v: vec![], vt: vec![], f: vec![] }
    }
    /// A quad `o + s eu + t ev` (counter-clockwise seen from eu x ev), with
    /// UVs mapping (s, t) to `[u0, u1] x [v0, v1]` in image convention (v down).
    pub fn quad(&mut self, o: [f64; 3], eu: [f64; 3], ev: [f64; 3], uv0: [f64; 2], uv1: [f64; 2]) {
        let base = self.v.len() + 1;
        for (s, t) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            self.v.push([0, 1, 2].map(|k| o[k] + s * eu[k] + t * ev[k]));
            // OBJ's v grows upwards: store 1 - v_image
            self.vt.push([uv0[0] + s * (uv1[0] - uv0[0]), 1.0 - (uv0[1] + t * (uv1[1] - uv0[1]))]);
        }
        self.f.push([base, base + 1, base + 2]);
        self.f.push([base, base + 2, base + 3]);
    }
    pub fn text(&self) -> String {
        let mut s = String::new();
        for v in &self.v {
            s += &format!("v {:e} {:e} {:e}\n", v[0], v[1], v[2]);
        }
        for t in &self.vt {
            s += &format!("vt {} {}\n", t[0], t[1]);
        }
        for f in &self.f {
            s += &format!("f {}/{} {}/{} {}/{}\n", f[0], f[0], f[1], f[1], f[2], f[2]);
        }
        s
    }
    pub fn write(&self, path: &Path) {
        std::fs::write(path, self.text()).unwrap();
    }
}

/// The plane y = 0 over [-a, a]^2 facing +y, u along +x, v (image) along +z.
pub fn plane(a: f64) -> Obj {
    let mut o = Obj::new();
    // eu = +z, ev = +x gives normal z x x = +y; UV: s along z -> v, t along x -> u
    let base = 1;
    for (x, z) in [(-a, -a), (-a, a), (a, a), (a, -a)] {
        o.v.push([x, 0.0, z]);
        o.vt.push([(x / a + 1.0) / 2.0, 1.0 - (z / a + 1.0) / 2.0]);
    }
    o.f.push([base, base + 1, base + 2]);
    o.f.push([base, base + 2, base + 3]);
    o
}

/// A closed cube [-h, h]^3 with faces pointing inwards, each face its own
/// chart in a 3 x 2 atlas, inset by `margin` (in atlas units).
pub fn inward_cube(h: f64, margin: f64) -> Obj {
    let mut o = Obj::new();
    let mut k = 0;
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut origin = [0.0; 3];
            origin[axis] = sign * h;
            let (mut eu, mut ev) = ([0.0; 3], [0.0; 3]);
            // eu x ev must point inwards (-sign along axis)
            if sign > 0.0 {
                eu[a2] = 2.0 * h;
                ev[a1] = 2.0 * h;
                origin[a1] = -h;
                origin[a2] = -h;
            } else {
                eu[a1] = 2.0 * h;
                ev[a2] = 2.0 * h;
                origin[a1] = -h;
                origin[a2] = -h;
            }
            let (cx, cy) = ((k % 3) as f64 / 3.0, (k / 3) as f64 / 2.0);
            o.quad(origin, eu, ev, [cx + margin, cy + margin], [cx + 1.0 / 3.0 - margin, cy + 0.5 - margin]);
            k += 1;
        }
    }
    o
}

pub fn texforge(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_texforge")).args(args).output().expect("run texforge")
}

/// Run a bake, expecting success; returns stderr.
pub fn bake(args: &[&str]) -> String {
    let out = texforge(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "texforge {args:?} failed: {err}");
    err
}

/// An EXR map read back: size, channels by name (planar), and text attributes.
pub struct Map {
    pub width: usize,
    pub height: usize,
    pub channels: Vec<(String, Vec<f32>)>,
    pub attributes: Vec<(String, String)>,
}

impl Map {
    pub fn read(path: &Path) -> Map {
        let img = exr::prelude::read_first_flat_layer_from_file(path).expect("read EXR");
        let layer = &img.layer_data;
        let size = layer.size;
        let channels = layer
            .channel_data
            .list
            .iter()
            .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect()))
            .collect();
        let attributes = layer
            .attributes
            .other
            .iter()
            .filter_map(|(k, v)| match v {
                exr::meta::attribute::AttributeValue::Text(t) => Some((k.to_string(), t.to_string())),
                _ => None,
            })
            .collect();
        Map { width: size.0, height: size.1, channels, attributes }
    }
    pub fn channel(&self, name: &str) -> &[f32] {
        &self.channels.iter().find(|c| c.0 == name).unwrap_or_else(|| panic!("no channel {name}")).1
    }
    /// (r, g, b) at texel (x, y).
    pub fn rgb(&self, x: usize, y: usize) -> [f32; 3] {
        let i = y * self.width + x;
        [self.channel("R")[i], self.channel("G")[i], self.channel("B")[i]]
    }
}

pub fn p(dir: &Path, name: &str) -> PathBuf {
    dir.join(name)
}

pub fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Relative RMS and max relative error of (value, reference) pairs.
pub fn rel_errors(pairs: &[(f64, f64)]) -> (f64, f64) {
    let mut sq = 0.0;
    let mut max: f64 = 0.0;
    for &(v, r) in pairs {
        let e = (v - r) / r;
        sq += e * e;
        max = max.max(e.abs());
    }
    ((sq / pairs.len() as f64).sqrt(), max)
}

/// The mean of f over the texel square [x0, x1] x [z0, z1] by an n x n midpoint rule.
pub fn texel_mean(f: impl Fn(f64, f64) -> f64, x0: f64, x1: f64, z0: f64, z1: f64, n: usize) -> f64 {
    let mut s = 0.0;
    for j in 0..n {
        for i in 0..n {
            s += f(x0 + (x1 - x0) * (i as f64 + 0.5) / n as f64, z0 + (z1 - z0) * (j as f64 + 0.5) / n as f64);
        }
    }
    s / (n * n) as f64
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A glTF 2.0 file (embedded buffer) holding one triangle-list primitive with
/// the given positions, indices and UV sets (TEXCOORD_0, TEXCOORD_1, ...).
pub fn gltf(positions: &[[f32; 3]], indices: &[u32], uv_sets: &[Vec<[f32; 2]>]) -> String {
    let mut bin: Vec<u8> = vec![];
    let mut views = vec![];
    let mut accessors = vec![];
    let (lo, hi) = positions.iter().fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
        ([0, 1, 2].map(|k| lo[k].min(p[k])), [0, 1, 2].map(|k| hi[k].max(p[k])))
    });
    let mut push = |data: Vec<u8>, acc: String| {
        views.push(format!("{{\"buffer\":0,\"byteOffset\":{},\"byteLength\":{}}}", bin.len(), data.len()));
        accessors.push(acc.replace("VIEW", &(views.len() - 1).to_string()));
        bin.extend(data);
    };
    push(
        positions.iter().flatten().flat_map(|v| v.to_le_bytes()).collect(),
        format!(
            "{{\"bufferView\":VIEW,\"componentType\":5126,\"count\":{},\"type\":\"VEC3\",\"min\":{lo:?},\"max\":{hi:?}}}",
            positions.len()
        ),
    );
    push(
        indices.iter().flat_map(|v| v.to_le_bytes()).collect(),
        format!("{{\"bufferView\":VIEW,\"componentType\":5125,\"count\":{},\"type\":\"SCALAR\"}}", indices.len()),
    );
    for set in uv_sets {
        push(
            set.iter().flatten().flat_map(|v| v.to_le_bytes()).collect(),
            format!("{{\"bufferView\":VIEW,\"componentType\":5126,\"count\":{},\"type\":\"VEC2\"}}", set.len()),
        );
    }
    let attrs: Vec<String> = std::iter::once("\"POSITION\":0".to_string())
        .chain((0..uv_sets.len()).map(|i| format!("\"TEXCOORD_{i}\":{}", i + 2)))
        .collect();
    format!(
        "{{\"asset\":{{\"version\":\"2.0\"}},\"scene\":0,\"scenes\":[{{\"nodes\":[0]}}],\"nodes\":[{{\"mesh\":0}}],\
         \"meshes\":[{{\"primitives\":[{{\"attributes\":{{{}}},\"indices\":1}}]}}],\
         \"buffers\":[{{\"byteLength\":{},\"uri\":\"data:application/octet-stream;base64,{}\"}}],\
         \"bufferViews\":[{}],\"accessors\":[{}]}}",
        attrs.join(","),
        bin.len(),
        base64(&bin),
        views.join(","),
        accessors.join(",")
    )
}
