//! Built-in shapes, so that a scene needs no mesh file: each with vertex
//! normals, material UVs (its natural parameterization, texture-mapping.md
//! §1), light-map UVs (charts that do not overlap, inside [0, 1]^2 with a
//! margin) and MikkTSpace tangents.

use glam::{Vec2, Vec3};

use super::Mesh;

/// A shape by the name a scene file gives it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// 2 x 2 in the XY plane, facing +Z; UVs [0, 1]^2 with v down the image (-Y).
    Plane,
    /// 20 x 20 at y = 0, facing +Y; material UVs the world (x, z) in metres
    /// (a texture repeats once per metre).
    Floor,
    /// The cube [-1, 1]^3; each face's UVs [0, 1]^2, upright seen from outside
    /// (the top and bottom faces with -Z, resp. +Z, up).
    Cube,
    /// The unit sphere; UVs the spherical mapping u = phi / 2 pi around +Y
    /// (u = 0 on +X, 1/4 on -Z), v = theta / pi from the +Y pole.
    Sphere,
    /// Radius 1, y in [-1, 1], with caps; the side's UVs u = phi / 2 pi as the
    /// sphere's, v = (1 - y) / 2; the caps' planar.
    Cylinder,
    /// Major radius 1 around +Y, minor radius 0.35; u = phi / 2 pi around +Y,
    /// v = psi / 2 pi around the tube (0 on its outer equator, growing upwards).
    Torus,
}

impl Shape {
    /// The names scene files use.
    pub const NAMES: &'static str = "plane, floor, cube, sphere, cylinder, torus";

    /// Parse a name of [`Shape::NAMES`].
    #[must_use]
    pub fn parse(name: &str) -> Option<Shape> {
        Some(match name {
            "plane" => Shape::Plane,
            "floor" => Shape::Floor,
            "cube" => Shape::Cube,
            "sphere" => Shape::Sphere,
            "cylinder" => Shape::Cylinder,
            "torus" => Shape::Torus,
            _ => return None,
        })
    }

    /// The shape as a mesh named `name`, with MikkTSpace tangents.
    #[must_use]
    pub fn mesh(self, name: &str) -> Mesh {
        let mut b = Builder::default();
        match self {
            Shape::Plane => {
                let p = |s: f32, t: f32| Vtx {
                    p: Vec3::new(2.0 * s - 1.0, 1.0 - 2.0 * t, 0.0),
                    n: Vec3::Z,
                    uv: Vec2::new(s, t),
                };
                b.grid(8, 8, p, chart(0.0, 0.0, 1.0, 1.0));
            }
            Shape::Floor => {
                let p = |s: f32, t: f32| {
                    let (x, z) = (20.0 * s - 10.0, 20.0 * t - 10.0);
                    Vtx { p: Vec3::new(x, 0.0, z), n: Vec3::Y, uv: Vec2::new(x, z) }
                };
                b.grid(20, 20, p, chart(0.0, 0.0, 1.0, 1.0));
            }
            Shape::Cube => {
                // +X, -X, +Y, -Y, +Z, -Z: the face's normal, its right and its up seen from outside
                let faces = [
                    (Vec3::X, Vec3::NEG_Z, Vec3::Y),
                    (Vec3::NEG_X, Vec3::Z, Vec3::Y),
                    (Vec3::Y, Vec3::X, Vec3::NEG_Z),
                    (Vec3::NEG_Y, Vec3::X, Vec3::Z),
                    (Vec3::Z, Vec3::X, Vec3::Y),
                    (Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y),
                ];
                for (k, (n, r, u)) in faces.into_iter().enumerate() {
                    let (col, row) = ((k % 3) as f32, (k / 3) as f32);
                    let p = move |s: f32, t: f32| Vtx {
                        p: n + (2.0 * s - 1.0) * r + (1.0 - 2.0 * t) * u,
                        n,
                        uv: Vec2::new(s, t),
                    };
                    b.grid(4, 4, p, chart(col / 3.0, row / 2.0, 1.0 / 3.0, 0.5));
                }
            }
            Shape::Sphere => {
                let p = |s: f32, t: f32| {
                    let n = around(s, t * std::f32::consts::PI);
                    Vtx { p: n, n, uv: Vec2::new(s, t) }
                };
                b.grid(48, 96, p, chart(0.0, 0.0, 1.0, 1.0));
            }
            Shape::Cylinder => {
                let side = |s: f32, t: f32| {
                    let n = around(s, std::f32::consts::FRAC_PI_2);
                    Vtx { p: n + Vec3::Y * (1.0 - 2.0 * t), n, uv: Vec2::new(s, t) }
                };
                b.grid(8, 64, side, chart(0.0, 0.0, 1.0, 0.5));
                for (k, y) in [1.0f32, -1.0].into_iter().enumerate() {
                    // the disc as a polar grid: s around, t out from the centre
                    let cap = move |s: f32, t: f32| {
                        let d = around(s, std::f32::consts::FRAC_PI_2) * t;
                        // seen from outside: the top with -Z up, the bottom with +Z up
                        let uv = Vec2::new(0.5 + 0.5 * d.x, 0.5 + 0.5 * d.z * y);
                        Vtx { p: Vec3::new(d.x, y, d.z), n: Vec3::Y * y, uv }
                    };
                    b.grid(4, 64, cap, chart(k as f32 * 0.5, 0.5, 0.5, 0.5));
                }
            }
            Shape::Torus => {
                let p = |s: f32, t: f32| {
                    let out = around(s, std::f32::consts::FRAC_PI_2);
                    let psi = std::f32::consts::TAU * t;
                    let n = out * psi.cos() + Vec3::Y * psi.sin();
                    Vtx { p: out + 0.35 * n, n, uv: Vec2::new(s, t) }
                };
                b.grid(32, 64, p, chart(0.0, 0.0, 1.0, 1.0));
            }
        }
        let mut mesh = Mesh {
            name: name.into(),
            positions: b.positions,
            normals: Some(b.normals),
            uvs: b.lightmap,
            material_uvs: Some(b.material),
            tangents: None,
            triangles: b.triangles,
        };
        mesh.tangents = mesh.mikktspace();
        mesh
    }
}

/// The unit vector at u = `s` around +Y (phi = 2 pi s, +X at 0, -Z at 1/4) and `theta` from +Y.
fn around(s: f32, theta: f32) -> Vec3 {
    let phi = std::f32::consts::TAU * s;
    Vec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin())
}

/// A light-map chart: the cell at (x, y) of size (w, h), less a margin of 2% of the atlas.
fn chart(x: f32, y: f32, w: f32, h: f32) -> [f32; 4] {
    const MARGIN: f32 = 0.02;
    [x + MARGIN, y + MARGIN, w - 2.0 * MARGIN, h - 2.0 * MARGIN]
}

struct Vtx {
    p: Vec3,
    n: Vec3,
    uv: Vec2,
}

#[derive(Default)]
struct Builder {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    material: Vec<Vec2>,
    lightmap: Vec<Vec2>,
    triangles: Vec<[u32; 3]>,
}

impl Builder {
    /// A `rows x cols` grid of quads over (s, t) in [0, 1]^2, its light-map
    /// UVs (s, t) placed in `cell`; each triangle wound to face along its normals.
    fn grid(&mut self, rows: u32, cols: u32, at: impl Fn(f32, f32) -> Vtx, cell: [f32; 4]) {
        let base = self.positions.len() as u32;
        for i in 0..=rows {
            for j in 0..=cols {
                let (s, t) = (j as f32 / cols as f32, i as f32 / rows as f32);
                let v = at(s, t);
                self.positions.push(v.p);
                self.normals.push(v.n.normalize());
                self.material.push(v.uv);
                self.lightmap.push(Vec2::new(cell[0] + s * cell[2], cell[1] + t * cell[3]));
            }
        }
        let k = |i: u32, j: u32| base + i * (cols + 1) + j;
        for i in 0..rows {
            for j in 0..cols {
                for tri in [[k(i, j), k(i + 1, j), k(i + 1, j + 1)], [k(i, j), k(i + 1, j + 1), k(i, j + 1)]] {
                    let [a, b, c] = tri.map(|v| self.positions[v as usize]);
                    let area = (b - a).cross(c - a);
                    // a triangle collapsed at a pole or a cap's centre is dropped
                    if area.length_squared() < 1e-14 {
                        continue;
                    }
                    let n: Vec3 = tri.iter().map(|&v| self.normals[v as usize]).sum();
                    self.triangles.push(if area.dot(n) >= 0.0 { tri } else { [tri[0], tri[2], tri[1]] });
                }
            }
        }
    }
}

impl Mesh {
    /// MikkTSpace tangents of the material UVs (glTF's convention: the
    /// tangent along +u, the bitangent `w (N x T)` pointing up the image,
    /// i.e. towards -v of the stored image-convention UVs, as +Y-up normal
    /// maps expect); None without material UVs or normals.
    #[must_use]
    pub fn mikktspace(&self) -> Option<Vec<glam::Vec4>> {
        struct Geo<'a> {
            mesh: &'a Mesh,
            normals: &'a [Vec3],
            uv: &'a [Vec2],
            out: Vec<glam::Vec4>,
        }
        impl bevy_mikktspace::Geometry for Geo<'_> {
            fn num_faces(&self) -> usize {
                self.mesh.triangles.len()
            }
            fn num_vertices_of_face(&self, _: usize) -> usize {
                3
            }
            fn position(&self, f: usize, v: usize) -> [f32; 3] {
                self.mesh.positions[self.mesh.triangles[f][v] as usize].to_array()
            }
            fn normal(&self, f: usize, v: usize) -> [f32; 3] {
                self.normals[self.mesh.triangles[f][v] as usize].to_array()
            }
            fn tex_coord(&self, f: usize, v: usize) -> [f32; 2] {
                // MikkTSpace's bitangent follows +v: in the v-up convention that is up the image
                let uv = self.uv[self.mesh.triangles[f][v] as usize];
                [uv.x, 1.0 - uv.y]
            }
            fn set_tangent(&mut self, ts: Option<bevy_mikktspace::TangentSpace>, f: usize, v: usize) {
                let t = ts.unwrap_or_default().tangent_encoded();
                self.out[self.mesh.triangles[f][v] as usize] = glam::Vec4::from(t);
            }
        }
        let (normals, uv) = (self.normals.as_ref()?, self.material_uvs.as_ref()?);
        let mut geo =
            Geo { mesh: self, normals, uv, out: vec![glam::Vec4::new(1.0, 0.0, 0.0, 1.0); self.positions.len()] };
        // (the crate's error type has no values: generation cannot fail)
        bevy_mikktspace::generate_tangents(&mut geo).ok()?;
        Some(geo.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_are_valid_closed_where_closed_and_face_outwards() {
        for name in Shape::NAMES.split(", ") {
            let m = Shape::parse(name).unwrap().mesh(name);
            m.validate().unwrap();
            let t = m.tangents.as_ref().unwrap();
            let n = m.normals.as_ref().unwrap();
            for tri in &m.triangles {
                let [a, b, c] = tri.map(|i| m.positions[i as usize]);
                let g = (b - a).cross(c - a);
                for &i in tri {
                    assert!(g.dot(n[i as usize]) > 0.0, "{name}: a triangle faces against its normals");
                    let ti = t[i as usize];
                    assert!(ti.w.abs() == 1.0 && ti.truncate().dot(n[i as usize]).abs() < 1e-3, "{name}: tangent {ti}");
                }
            }
            for uv in &m.uvs {
                assert!(uv.min_element() >= 0.0 && uv.max_element() <= 1.0, "{name}: light-map UV {uv}");
            }
            // closed shapes enclose their volume: the divergence theorem, sum of p.n dA / 3
            let volume: f32 = m
                .triangles
                .iter()
                .map(|tri| {
                    let [a, b, c] = tri.map(|i| m.positions[i as usize]);
                    a.dot(b.cross(c)) / 6.0
                })
                .sum();
            let want = match name {
                "cube" => Some(8.0),
                "sphere" => Some(4.0 / 3.0 * std::f32::consts::PI),
                "cylinder" => Some(2.0 * std::f32::consts::PI),
                "torus" => Some(2.0 * std::f32::consts::PI.powi(2) * 0.35f32.powi(2)),
                _ => None,
            };
            if let Some(want) = want {
                assert!((volume - want).abs() < 0.02 * want, "{name}: volume {volume}, the shape's {want}");
            }
        }
    }

    #[test]
    fn mikktspace_on_the_sphere_points_east_and_its_bitangent_north() {
        let m = Shape::Sphere.mesh("s");
        let (t, n) = (m.tangents.as_ref().unwrap(), m.normals.as_ref().unwrap());
        let mut worst = 0f32;
        for (i, p) in m.positions.iter().enumerate() {
            // away from the poles, where east is defined
            if p.y.abs() > 0.95 {
                continue;
            }
            let east = Vec3::new(-p.z, 0.0, p.x).normalize() * -1.0;
            let north = n[i].cross(east);
            let b = t[i].w * n[i].cross(t[i].truncate());
            worst = worst.max(1.0 - t[i].truncate().dot(east)).max(1.0 - b.dot(north));
        }
        assert!(worst < 1e-3, "1 - cos of the angle to east / north reaches {worst}");
    }
}
