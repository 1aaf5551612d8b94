//! Writing a mesh with its light-map UVs, so that an engine can apply the
//! baked map: binary glTF (.glb) with the light-map set as TEXCOORD_1, or
//! OBJ with it as the one `vt` set.
//!
//! The glTF is written by hand (serde_json for the JSON chunk, plus one
//! binary buffer): the file holds one node, one mesh and five accessors, and
//! the `gltf` crate only reads. Its `json` module's structs would need every
//! optional field spelled out per object for the same result; the tests load
//! the output back through the validating `gltf` crate instead.
//!
//! Vertices that agree in every written attribute are merged (the unwrapper
//! unwelds; vertices inside a chart coincide again), in first-use order.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use glam::{Vec2, Vec3};

use super::Mesh;
use crate::error::{Error, Result};
use crate::io::atomic;

/// What was written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Written {
    pub vertices: usize,
    pub triangles: usize,
}

/// The mesh's vertices merged where all attributes are equal, and the triangles' new indices.
struct Welded {
    /// Old vertex index of each new vertex.
    source: Vec<u32>,
    triangles: Vec<[u32; 3]>,
}

fn weld(mesh: &Mesh) -> Welded {
    let key = |i: usize| {
        let mut k: Vec<u32> = mesh.positions[i].to_array().map(f32::to_bits).to_vec();
        k.extend(mesh.uvs[i].to_array().map(f32::to_bits));
        if let Some(n) = &mesh.normals {
            k.extend(n[i].to_array().map(f32::to_bits));
        }
        if let Some(m) = &mesh.material_uvs {
            k.extend(m[i].to_array().map(f32::to_bits));
        }
        k
    };
    let mut ids: HashMap<Vec<u32>, u32> = HashMap::new();
    let mut source = vec![];
    let triangles = mesh
        .triangles
        .iter()
        .map(|t| {
            t.map(|i| {
                *ids.entry(key(i as usize)).or_insert_with(|| {
                    source.push(i);
                    source.len() as u32 - 1
                })
            })
        })
        .collect();
    Welded { source, triangles }
}

/// Write `mesh` as a binary glTF: POSITION, NORMAL (if present), TEXCOORD_0
/// (the material UVs, if present) and TEXCOORD_1 (the light-map UVs), u32
/// indices, one node at the origin. UVs are in glTF's own convention (origin
/// top-left, v down), the light map's too.
///
/// # Errors
/// [`Error::Io`] about `path` when the file cannot be written; [`Error::Encode`] when it would exceed a .glb's 4 GiB.
pub fn write_glb(path: &Path, mesh: &Mesh) -> Result<Written> {
    let w = weld(mesh);
    let mut bin: Vec<u8> = vec![];
    let mut views = vec![];
    let mut accessors = vec![];
    let mut attributes = serde_json::Map::new();
    // one buffer view per attribute, each 4-byte aligned (all data is 4-byte)
    let mut push = |bin: &mut Vec<u8>, data: &[f32], kind: &str, extra: serde_json::Value| {
        let offset = bin.len();
        for v in data {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        views.push(serde_json::json!({
            "buffer": 0, "byteOffset": offset, "byteLength": data.len() * 4, "target": 34962
        }));
        let mut a = serde_json::json!({
            "bufferView": views.len() - 1, "componentType": 5126, "count": w.source.len(), "type": kind
        });
        if let (Some(a), serde_json::Value::Object(e)) = (a.as_object_mut(), extra) {
            a.extend(e);
        }
        accessors.push(a);
        accessors.len() - 1
    };
    let gather3 = |v: &[Vec3]| -> Vec<f32> { w.source.iter().flat_map(|&i| v[i as usize].to_array()).collect() };
    let gather2 = |v: &[Vec2]| -> Vec<f32> { w.source.iter().flat_map(|&i| v[i as usize].to_array()).collect() };
    // glTF requires POSITION's bounds
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for &i in &w.source {
        lo = lo.min(mesh.positions[i as usize]);
        hi = hi.max(mesh.positions[i as usize]);
    }
    let bounds = serde_json::json!({ "min": lo.to_array(), "max": hi.to_array() });
    let a = push(&mut bin, &gather3(&mesh.positions), "VEC3", bounds);
    attributes.insert("POSITION".into(), a.into());
    if let Some(n) = &mesh.normals {
        let a = push(&mut bin, &gather3(n), "VEC3", serde_json::Value::Null);
        attributes.insert("NORMAL".into(), a.into());
    }
    if let Some(m) = &mesh.material_uvs {
        let a = push(&mut bin, &gather2(m), "VEC2", serde_json::Value::Null);
        attributes.insert("TEXCOORD_0".into(), a.into());
    }
    let a = push(&mut bin, &gather2(&mesh.uvs), "VEC2", serde_json::Value::Null);
    attributes.insert("TEXCOORD_1".into(), a.into());
    let offset = bin.len();
    for t in &w.triangles {
        for i in t {
            bin.extend_from_slice(&i.to_le_bytes());
        }
    }
    views.push(serde_json::json!({
        "buffer": 0, "byteOffset": offset, "byteLength": w.triangles.len() * 12, "target": 34963
    }));
    accessors.push(serde_json::json!({
        "bufferView": views.len() - 1, "componentType": 5125, "count": w.triangles.len() * 3, "type": "SCALAR"
    }));
    let doc = serde_json::json!({
        "asset": { "version": "2.0", "generator": "texforge lightmap --unwrap" },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": [{ "mesh": 0, "name": mesh.name }],
        "meshes": [{
            "name": mesh.name,
            "primitives": [{ "attributes": attributes, "indices": accessors.len() - 1, "mode": 4 }]
        }],
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": views,
        "accessors": accessors,
    });
    let mut json = serde_json::to_vec(&doc).map_err(|e| Error::encode(format!("glTF JSON: {e}")).at(path))?;
    json.resize(json.len().next_multiple_of(4), b' ');
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let total =
        u32::try_from(total).map_err(|_| Error::encode("the mesh is too large for one .glb (4 GiB)").at(path))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    atomic::write_bytes(path, &out)?;
    Ok(Written { vertices: w.source.len(), triangles: w.triangles.len() })
}

/// Write `mesh` as OBJ with the light-map UVs as its `vt` (v flipped to
/// OBJ's bottom-left origin) and normals if present; the material UVs are
/// not written (OBJ holds one set). Floats print in shortest round-trip form.
///
/// # Errors
/// [`Error::Io`] about `path` when the file cannot be written.
pub fn write_obj(path: &Path, mesh: &Mesh) -> Result<Written> {
    let w = weld(mesh);
    let mut s = format!("# {}: light-map UVs as vt (texforge lightmap --unwrap)\no {}\n", mesh.name, mesh.name);
    for &i in &w.source {
        let p = mesh.positions[i as usize];
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    for &i in &w.source {
        let t = mesh.uvs[i as usize];
        let _ = writeln!(s, "vt {} {}", t.x, 1.0 - t.y);
    }
    if let Some(n) = &mesh.normals {
        for &i in &w.source {
            let v = n[i as usize];
            let _ = writeln!(s, "vn {} {} {}", v.x, v.y, v.z);
        }
    }
    for t in &w.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        let _ = match mesh.normals {
            Some(_) => writeln!(s, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}"),
            None => writeln!(s, "f {a}/{a} {b}/{b} {c}/{c}"),
        };
    }
    atomic::write_bytes(path, s.as_bytes())?;
    Ok(Written { vertices: w.source.len(), triangles: w.triangles.len() })
}
