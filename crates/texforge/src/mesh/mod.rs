//! Static triangle meshes from OBJ (tobj) and glTF 2.0 (gltf), with a
//! transform applied at load time and one UV set chosen as the light-map set.
//!
//! Conventions: UVs are stored in image convention (origin at the top-left
//! texel, v grows downwards), which is glTF's; OBJ's v (origin bottom-left)
//! is flipped on load. Triangles wind counter-clockwise seen from their front
//! side (both formats' convention); a transform with a negative determinant
//! swaps the winding back so fronts stay fronts.

pub(crate) mod material;
mod shape;
pub(crate) mod unwrap;
mod write;

pub use material::{FileMaterials, Material, TextureRef, Wrap};
pub use shape::Shape;
pub use unwrap::{UnwrapOptions, UnwrapReport, unwrap};
pub use write::{Written, write_glb, write_obj};

use std::path::Path;

use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};

use crate::error::{Error, Hint, Reason, Result, ResultExt};

/// Which UV set of the file is the light-map set.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum UvSet {
    /// glTF: TEXCOORD_1 (the usual light-map set); OBJ: its only set.
    #[default]
    Default,
    /// glTF TEXCOORD_n; for OBJ only 0 exists.
    Index(u32),
}

impl UvSet {
    /// Parse "TEXCOORD_1" (any case) or a bare index.
    pub fn parse(s: &str) -> Option<UvSet> {
        let upper = s.trim().to_ascii_uppercase();
        let digits = upper.strip_prefix("TEXCOORD_").unwrap_or(&upper);
        digits.parse().ok().map(UvSet::Index)
    }
}

/// How to load a mesh file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LoadOptions {
    pub uv_set: UvSet,
    /// Applied to positions (and its inverse transpose to normals).
    pub transform: Mat4,
    /// Load a mesh without the UV set (empty `uvs`, for unwrapping) instead of refusing it.
    pub allow_missing_uvs: bool,
}

/// One static mesh: indexed triangles with per-vertex attributes.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// The name errors and output patterns use.
    pub name: String,
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, when the file has them (else shading uses face normals).
    pub normals: Option<Vec<Vec3>>,
    /// Light-map UVs, image convention (see the module doc); empty only when
    /// loaded with `allow_missing_uvs` from a file without them.
    pub uvs: Vec<Vec2>,
    /// Material (colour-texture) UVs, image convention: OBJ's one set, glTF
    /// TEXCOORD_0; None when the file has none.
    pub material_uvs: Option<Vec<Vec2>>,
    /// Unit tangents along +u of the material UVs, `w` = +-1 the bitangent's
    /// sign (`B = w (N x T)`, glTF's TANGENT); None: computed by MikkTSpace
    /// where a normal map needs them ([`Mesh::mikktspace`]).
    pub tangents: Option<Vec<Vec4>>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    /// A mesh with no vertices yet, that loaders fill (normals start as
    /// present; a loader drops them when a part of the file has none).
    fn empty_for_loading(name: &str) -> Self {
        Mesh {
            name: name.into(),
            positions: vec![],
            normals: Some(vec![]),
            uvs: vec![],
            material_uvs: None,
            tangents: None,
            triangles: vec![],
        }
    }

    /// Check the indices and that every position, normal and UV is finite
    /// (the message names the mesh and the index).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for the first bad attribute or index.
    pub fn validate(&self) -> Result<()> {
        let n = self.positions.len();
        if (self.uvs.len() != n && !self.uvs.is_empty())
            || self.normals.as_ref().is_some_and(|v| v.len() != n)
            || self.material_uvs.as_ref().is_some_and(|v| v.len() != n)
            || self.tangents.as_ref().is_some_and(|v| v.len() != n)
        {
            return Err(Error::invalid(format!("mesh '{}': attribute counts differ", self.name)));
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            let p = self.positions[i];
            return Err(Error::invalid(format!(
                "mesh '{}': vertex {i} has a non-finite position ({}, {}, {})",
                self.name, p.x, p.y, p.z
            )));
        }
        if let Some(i) = self.uvs.iter().position(|p| !p.is_finite()) {
            return Err(Error::invalid(format!("mesh '{}': vertex {i} has a non-finite UV", self.name)));
        }
        if let Some(i) = self.normals.iter().flatten().position(|p| !p.is_finite()) {
            return Err(Error::invalid(format!("mesh '{}': vertex {i} has a non-finite normal", self.name)));
        }
        if let Some(i) = self.tangents.iter().flatten().position(|t| !t.is_finite()) {
            return Err(Error::invalid(format!("mesh '{}': vertex {i} has a non-finite tangent", self.name)));
        }
        if let Some((t, _)) = self.triangles.iter().enumerate().find(|(_, t)| t.iter().any(|&i| i as usize >= n)) {
            return Err(Error::invalid(format!("mesh '{}': triangle {t} indexes past the {n} vertices", self.name)));
        }
        Ok(())
    }

    /// Apply `m` to positions and normals, keeping front faces in front.
    pub fn transform(&mut self, m: Mat4) {
        if m == Mat4::IDENTITY {
            return;
        }
        for p in &mut self.positions {
            *p = m.transform_point3(*p);
        }
        let linear = Mat3::from_mat4(m);
        let normal_m = linear.inverse().transpose();
        if let Some(ns) = &mut self.normals {
            for n in ns {
                *n = (normal_m * *n).normalize_or_zero();
            }
        }
        // a mirror turns N x T over: the bitangent's sign follows it
        let flip = linear.determinant().signum();
        if let Some(ts) = &mut self.tangents {
            for t in ts {
                *t = (linear * t.truncate()).normalize_or_zero().extend(t.w * flip);
            }
        }
        if linear.determinant() < 0.0 {
            for t in &mut self.triangles {
                t.swap(1, 2);
            }
        }
    }

    /// Total 3D surface area.
    #[must_use]
    pub fn area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.positions[i as usize].as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// Total light-map UV area: the plain sum of |UV triangle areas| (overlaps
    /// and parts outside [0, 1]^2 count too).
    #[must_use]
    pub fn uv_area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.uvs[i as usize].as_dvec2());
                0.5 * (b - a).perp_dot(c - a).abs()
            })
            .sum()
    }
}

/// Load the mesh file at `path` (.obj, .gltf, .glb) as one mesh named `name`
/// (all objects / primitives of the file merged), transformed and validated.
///
/// # Errors
/// What is wrong with the file, at its path (a glTF buffer or image file it
/// names, at that file's path).
pub fn load(path: &Path, name: &str, opts: &LoadOptions) -> Result<Mesh> {
    let needs = material::Needs { base: false, emissive: false };
    Ok(load_with_materials(path, name, opts, needs, &crate::io::ReadOptions::default())?.0)
}

/// [`load`], with the glTF file's materials (None for OBJ: its materials
/// come from the scene); `needs` says which textures to read, with `read`.
pub(crate) fn load_with_materials(
    path: &Path,
    name: &str,
    opts: &LoadOptions,
    needs: material::Needs,
    read: &crate::io::ReadOptions,
) -> Result<(Mesh, Option<material::FileMaterials>)> {
    load_file(path, name, opts, needs, read).at(path)
}

fn load_file(
    path: &Path,
    name: &str,
    opts: &LoadOptions,
    needs: material::Needs,
    read: &crate::io::ReadOptions,
) -> Result<(Mesh, Option<material::FileMaterials>)> {
    let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let (mut mesh, materials) = match ext.as_deref() {
        Some("obj") => (load_obj(path, name, &opts.uv_set, opts.allow_missing_uvs)?, None),
        Some("gltf" | "glb") => {
            let (m, f) = load_gltf(path, name, &opts.uv_set, opts.allow_missing_uvs, needs, read)?;
            (m, Some(f))
        }
        _ => return Err(Error::unsupported("mesh files must be .obj, .gltf or .glb")),
    };
    // refuse bad input before the transform can hide it (or create it: overflow)
    mesh.validate()?;
    mesh.transform(opts.transform);
    mesh.validate()?;
    Ok((mesh, materials))
}

fn load_obj(path: &Path, name: &str, uv_set: &UvSet, allow_missing: bool) -> Result<Mesh> {
    if let UvSet::Index(i) = uv_set
        && *i != 0
    {
        return Err(Error::invalid(format!("mesh '{name}': OBJ files hold one UV set (0), not {i}")));
    }
    crate::io::note_read(path);
    let file = std::fs::File::open(path)?;
    let mut reader = std::io::BufReader::new(file);
    let opts = tobj::LoadOptions { single_index: true, triangulate: true, ignore_points: true, ignore_lines: true };
    // materials come from the scene file, so .mtl files are never opened
    let (models, _) = tobj::load_obj_buf(&mut reader, &opts, |_| Err(tobj::LoadError::OpenFileFailed))
        .map_err(|e| Error::decode(format!("OBJ: {e}")))?;
    let mut mesh = Mesh::empty_for_loading(name);
    let mut missing = false;
    for model in &models {
        let m = &model.mesh;
        let count = m.positions.len() / 3;
        if count == 0 {
            continue;
        }
        if m.texcoords.len() != count * 2 {
            if !allow_missing {
                return Err(no_uvs(name, &format!("OBJ object '{}' has no texture coordinates (vt)", model.name)));
            }
            missing = true;
        }
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
        if !missing {
            mesh.uvs.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], 1.0 - t[1])));
        }
        if m.normals.len() == count * 3 {
            if let Some(ns) = &mut mesh.normals {
                ns.extend(m.normals.chunks_exact(3).map(|n| Vec3::new(n[0], n[1], n[2]).normalize_or_zero()));
            }
        } else {
            mesh.normals = None;
        }
        mesh.triangles.extend(m.indices.chunks_exact(3).map(|t| [base + t[0], base + t[1], base + t[2]]));
    }
    if mesh.triangles.is_empty() {
        return Err(Error::invalid(format!("mesh '{name}': the OBJ file holds no triangles")));
    }
    if missing {
        mesh.uvs.clear(); // some object lacked UVs: the whole mesh gets unwrapped
    } else {
        mesh.material_uvs = Some(mesh.uvs.clone());
    }
    Ok(mesh)
}

fn no_uvs(name: &str, what: &str) -> Error {
    Error::InvalidInput(Reason::with_hint(
        format!("mesh '{name}' has no light-map UVs: {what}"),
        Hint { parameter: "unwrap", values: "", does: "generate them" },
    ))
}

/// Node instances a glTF scene may expand to (nodes shared by several parents multiply).
const MAX_NODE_VISITS: usize = 1 << 20;

fn load_gltf(
    path: &Path,
    name: &str,
    uv_set: &UvSet,
    allow_missing: bool,
    needs: material::Needs,
    read: &crate::io::ReadOptions,
) -> Result<(Mesh, material::FileMaterials)> {
    crate::io::note_read(path);
    let bytes = std::fs::read(path)?;
    let gltf = gltf::Gltf::from_slice(&bytes).map_err(|e| Error::decode(format!("glTF: {e}")))?;
    let base = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let buffers = gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone())
        .map_err(|e| Error::decode(format!("glTF buffers: {e}")))?;
    for buffer in gltf.document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = buffer.source()
            && !uri.starts_with("data:")
        {
            crate::io::note_read(&base.join(uri));
        }
    }
    let set = match uv_set {
        UvSet::Default => 1,
        UvSet::Index(i) => *i,
    };
    let mut mesh = Mesh::empty_for_loading(name);
    let mut missing = false;
    // the glTF material of each triangle, then the used ones in first-use order
    let mut triangle_material: Vec<Option<usize>> = vec![];
    // instances: the nodes of the default (or first) scene, with their world transforms;
    // a file without scenes contributes each mesh once, untransformed
    let mut instances: Vec<(gltf::Mesh, Mat4)> = vec![];
    if let Some(scene) = gltf.document.default_scene().or_else(|| gltf.document.scenes().next()) {
        // depth-first with the current path of ancestors: a node among its own
        // ancestors is a cycle (the hierarchy would never end); a node shared by
        // two parents (not a tree, but finite) is instanced under each, up to a limit
        let mut stack: Vec<(gltf::Node, Mat4, usize)> = scene.nodes().map(|n| (n, Mat4::IDENTITY, 0)).collect();
        let mut path_nodes: Vec<usize> = vec![];
        let mut visits = 0usize;
        while let Some((node, parent, depth)) = stack.pop() {
            path_nodes.truncate(depth);
            if path_nodes.contains(&node.index()) {
                return Err(Error::invalid(format!(
                    "mesh '{name}': glTF node {} is its own ancestor (a cycle in the node hierarchy)",
                    node.index()
                )));
            }
            visits += 1;
            if visits > MAX_NODE_VISITS {
                return Err(Error::invalid(format!(
                    "mesh '{name}': the glTF node hierarchy expands to over {MAX_NODE_VISITS} node instances"
                )));
            }
            path_nodes.push(node.index());
            let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
            if let Some(m) = node.mesh() {
                instances.push((m, world));
            }
            stack.extend(node.children().map(|c| (c, world, depth + 1)));
        }
        // a fixed order, whatever the traversal did
        instances.sort_by_key(|(m, _)| m.index());
    } else {
        instances.extend(gltf.document.meshes().map(|m| (m, Mat4::IDENTITY)));
    }
    for (gmesh, world) in &instances {
        for (pi, prim) in gmesh.primitives().enumerate() {
            let what = format!("glTF mesh {} primitive {pi}", gmesh.name().unwrap_or(&gmesh.index().to_string()));
            if prim.mode() != gltf::mesh::Mode::Triangles {
                return Err(Error::unsupported(format!("mesh '{name}': {what} is not a triangle list")));
            }
            let reader = prim.reader(|b| Some(&buffers[b.index()]));
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| Error::invalid(format!("mesh '{name}': {what} has no POSITION")))?
                .map(Vec3::from)
                .collect();
            let uvs: Vec<Vec2> = match reader.read_tex_coords(set) {
                Some(t) => t.into_f32().map(Vec2::from).collect(),
                None if allow_missing => {
                    missing = true;
                    vec![Vec2::ZERO; positions.len()]
                }
                None => {
                    let hint = if set != 0 && reader.read_tex_coords(0).is_some() {
                        " (it has TEXCOORD_0: set uv_set = 0 in the scene to bake with it)"
                    } else {
                        ""
                    };
                    return Err(no_uvs(name, &format!("{what} has no TEXCOORD_{set}{hint}")));
                }
            };
            if uvs.len() != positions.len() {
                return Err(Error::invalid(format!("mesh '{name}': {what}: TEXCOORD count differs")));
            }
            let normals: Option<Vec<Vec3>> = reader.read_normals().map(|n| n.map(Vec3::from).collect());
            let tangents: Option<Vec<Vec4>> = reader.read_tangents().map(|t| t.map(Vec4::from).collect());
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            let material_uvs: Option<Vec<Vec2>> = if set == 0 {
                (!missing).then(|| uvs.clone())
            } else {
                reader.read_tex_coords(0).map(|t| t.into_f32().map(Vec2::from).collect())
            };
            let mut part = Mesh {
                name: name.into(),
                material_uvs: material_uvs.filter(|m| m.len() == positions.len()),
                triangles: indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
                normals: normals.filter(|n| n.len() == positions.len()),
                tangents: tangents.filter(|t| t.len() == positions.len()),
                positions,
                uvs,
            };
            // validate before the node transform (bad indices, NaN in the file)
            part.validate().map_err(|e| match e.cause() {
                Error::InvalidInput(_) => e.map_message(|m| format!("{m} (in {what}, before merging)")),
                _ => e,
            })?;
            part.transform(*world);
            let base = mesh.positions.len() as u32;
            mesh.positions.extend(&part.positions);
            mesh.uvs.extend(&part.uvs);
            if base == 0 {
                mesh.material_uvs = part.material_uvs.clone();
            } else if let (Some(mu), Some(pu)) = (&mut mesh.material_uvs, &part.material_uvs) {
                mu.extend(pu);
            } else {
                mesh.material_uvs = None;
            }
            match (&mut mesh.normals, &part.normals) {
                (Some(ns), Some(pn)) => ns.extend(pn),
                _ => mesh.normals = None,
            }
            match (&mut mesh.tangents, &part.tangents) {
                (Some(ts), Some(pt)) => ts.extend(pt),
                _ if base == 0 => mesh.tangents = part.tangents.clone(),
                _ => mesh.tangents = None,
            }
            mesh.triangles.extend(part.triangles.iter().map(|t| t.map(|i| i + base)));
            triangle_material.resize(mesh.triangles.len(), prim.material().index());
        }
    }
    if mesh.triangles.is_empty() {
        return Err(Error::invalid(format!("mesh '{name}': the glTF file holds no triangles")));
    }
    if missing {
        mesh.uvs.clear();
    }
    let mut used: Vec<Option<usize>> = vec![];
    let mut of_triangle = Vec::with_capacity(triangle_material.len());
    for m in &triangle_material {
        let k = used.iter().position(|u| u == m).unwrap_or_else(|| {
            used.push(*m);
            used.len() - 1
        });
        of_triangle.push(k as u32);
    }
    let materials = used
        .iter()
        .map(|&m| material::read(path, &gltf.document, &buffers, m, needs, read))
        .collect::<Result<Vec<_>>>()?;
    Ok((mesh, material::FileMaterials { materials, of_triangle }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> Mesh {
        Mesh {
            name: "q".into(),
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            normals: Some(vec![Vec3::Z; 4]),
            uvs: vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y],
            material_uvs: None,
            tangents: None,
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    #[test]
    fn mirror_transform_keeps_fronts() {
        let mut m = quad();
        m.transform(Mat4::from_scale(Vec3::new(1.0, 1.0, -1.0)));
        let [a, b, c] = m.triangles[0].map(|i| m.positions[i as usize]);
        let ng = (b - a).cross(c - a).normalize();
        assert!((ng - m.normals.as_ref().unwrap()[0]).length() < 1e-6, "{ng} vs normal");
        assert!((m.area() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn non_finite_vertex_is_named() {
        let mut m = quad();
        m.positions[3].y = f32::NAN;
        let e = m.validate().unwrap_err().to_string();
        assert!(e.contains("mesh 'q': vertex 3 has a non-finite position"), "{e}");
    }

    #[test]
    fn uv_set_names() {
        assert_eq!(UvSet::parse("TEXCOORD_1"), Some(UvSet::Index(1)));
        assert_eq!(UvSet::parse("texcoord_0"), Some(UvSet::Index(0)));
        assert_eq!(UvSet::parse("2"), Some(UvSet::Index(2)));
        assert_eq!(UvSet::parse("uv"), None);
    }
}
