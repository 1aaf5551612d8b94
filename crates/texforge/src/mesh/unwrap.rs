//! Automatic light-map UVs for meshes that have none: charts of
//! edge-connected triangles whose normals stay within a cone of the chart's
//! first triangle, each projected onto the plane of that normal (so a chart
//! keeps world-space proportions: uniform texel density), then packed into
//! shelves of the atlas with a gap of whole texels between charts.
//!
//! The result unwelds the mesh: every triangle gets its own three vertices,
//! since vertices on chart borders need one UV per chart.

use std::collections::HashMap;

use glam::{Vec2, Vec3};

use super::Mesh;

/// How to unwrap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnwrapOptions {
    /// Atlas size in texels (charts are packed for this size).
    pub width: u32,
    pub height: u32,
    /// Empty texels between charts and around the atlas border.
    pub gap: u32,
    /// Largest angle between a triangle's normal and its chart's, in degrees.
    pub max_angle_deg: f32,
}

/// What unwrapping did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnwrapReport {
    pub charts: usize,
    /// Texels per world unit of the packed atlas.
    pub texels_per_unit: f32,
}

struct Chart {
    tris: Vec<usize>,
    /// Projected corner positions, per triangle of `tris`.
    uv: Vec<[Vec2; 3]>,
    lo: Vec2,
    size: Vec2,
}

/// The projection plane of a chart whose first triangle has normal `n`.
fn basis(n: Vec3) -> (Vec3, Vec3) {
    if n == Vec3::ZERO { (Vec3::X, Vec3::Y) } else { n.any_orthonormal_pair() }
}

/// Whether two 2D triangles overlap with positive area (touching along an
/// edge or at a vertex does not count). Separating axes: the six edge normals;
/// `tol` (a length) absorbs rounding on edges the triangles share.
fn interiors_overlap(a: &[Vec2; 3], b: &[Vec2; 3], tol: f32) -> bool {
    for (x, y) in [(a, b), (b, a)] {
        let sign = (x[1] - x[0]).perp_dot(x[2] - x[0]).signum();
        for k in 0..3 {
            let (p, q) = (x[k], x[(k + 1) % 3]);
            let e = q - p;
            let limit = tol * e.length();
            // y lies wholly outside (or on) this edge's line: separated
            if y.iter().all(|&v| sign * e.perp_dot(v - p) <= limit) {
                return false;
            }
        }
    }
    true
}

/// A chart being grown: its triangles projected onto its plane, bucketed in
/// a uniform grid so that a candidate is tested only against its neighbours.
struct ChartGrid {
    cell: f32,
    cells: HashMap<(i64, i64), Vec<usize>>,
    /// Triangles spanning too many cells to bucket: tested against every candidate.
    big: Vec<usize>,
    tris: Vec<[Vec2; 3]>,
}

impl ChartGrid {
    const MAX_CELLS: i64 = 4096;

    fn new(cell: f32) -> Self {
        ChartGrid { cell, cells: HashMap::new(), big: vec![], tris: vec![] }
    }

    fn range(&self, t: &[Vec2; 3]) -> (i64, i64, i64, i64) {
        let lo = t[0].min(t[1]).min(t[2]) / self.cell;
        let hi = t[0].max(t[1]).max(t[2]) / self.cell;
        (lo.x.floor() as i64, lo.y.floor() as i64, hi.x.floor() as i64, hi.y.floor() as i64)
    }

    /// Whether `t` overlaps a triangle of the chart.
    fn overlaps(&self, t: &[Vec2; 3], tol: f32) -> bool {
        let hit = |i: &usize| interiors_overlap(&self.tris[*i], t, tol);
        if self.big.iter().any(hit) {
            return true;
        }
        let (x0, y0, x1, y1) = self.range(t);
        if (x1 - x0 + 1) * (y1 - y0 + 1) > Self::MAX_CELLS {
            return (0..self.tris.len()).any(|i| hit(&i));
        }
        (y0..=y1).any(|y| (x0..=x1).any(|x| self.cells.get(&(x, y)).is_some_and(|v| v.iter().any(hit))))
    }

    fn insert(&mut self, t: [Vec2; 3]) {
        let i = self.tris.len();
        self.tris.push(t);
        let (x0, y0, x1, y1) = self.range(&t);
        if (x1 - x0 + 1) * (y1 - y0 + 1) > Self::MAX_CELLS {
            self.big.push(i);
            return;
        }
        for y in y0..=y1 {
            for x in x0..=x1 {
                self.cells.entry((x, y)).or_default().push(i);
            }
        }
    }
}

/// Group triangles into charts (deterministic: seeds in triangle order,
/// neighbours in breadth-first order). A chart's projection is one-to-one:
/// a neighbour whose projected triangle would overlap the chart's starts or
/// joins another chart, so a surface that curls back over itself (within
/// the angle) is cut rather than folded onto itself.
fn charts(mesh: &Mesh, max_angle_deg: f32) -> Vec<Vec<usize>> {
    let n = mesh.triangles.len();
    // weld by exact position so that split vertices (UV or normal seams in the file) still connect
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    let welded: Vec<[u32; 3]> = mesh
        .triangles
        .iter()
        .map(|t| {
            t.map(|i| {
                let p = mesh.positions[i as usize];
                let len = ids.len() as u32;
                *ids.entry([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).or_insert(len)
            })
        })
        .collect();
    let mut edges: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
    for (ti, t) in welded.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            if a != b {
                edges.entry((a.min(b), a.max(b))).or_default().push(ti);
            }
        }
    }
    let corners = |ti: usize| mesh.triangles[ti].map(|i| mesh.positions[i as usize]);
    let normal = |ti: usize| {
        let [a, b, c] = corners(ti);
        (b - a).cross(c - a).normalize_or_zero()
    };
    // grid cells about one mean edge long; overlap tolerance a millionth of the mesh's size
    let mut edge_sum = 0.0f64;
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for ti in 0..n {
        let p = corners(ti);
        edge_sum += ((p[1] - p[0]).length() + (p[2] - p[1]).length() + (p[0] - p[2]).length()) as f64;
        for q in p {
            lo = lo.min(q);
            hi = hi.max(q);
        }
    }
    let extent = (hi - lo).max_element().max(f32::MIN_POSITIVE);
    let cell = ((edge_sum / (3 * n.max(1)) as f64) as f32).max(extent * 1e-4);
    let tol = extent * 1e-6;
    let cos_max = max_angle_deg.to_radians().cos();
    let mut chart_of = vec![usize::MAX; n];
    let mut out: Vec<Vec<usize>> = vec![];
    for seed in 0..n {
        if chart_of[seed] != usize::MAX {
            continue;
        }
        let id = out.len();
        let n0 = normal(seed);
        let (bt, bs) = basis(n0);
        let project = |ti: usize| corners(ti).map(|p| Vec2::new(p.dot(bt), p.dot(bs)));
        let mut grid = ChartGrid::new(cell);
        grid.insert(project(seed));
        chart_of[seed] = id;
        let mut members = vec![seed];
        let mut head = 0;
        while head < members.len() && n0 != Vec3::ZERO {
            let ti = members[head];
            head += 1;
            let t = welded[ti];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let Some(nb) = edges.get(&(a.min(b), a.max(b))) else { continue };
                // only manifold edges join charts
                if nb.len() != 2 {
                    continue;
                }
                let other = if nb[0] == ti { nb[1] } else { nb[0] };
                if chart_of[other] != usize::MAX || normal(other).dot(n0) < cos_max {
                    continue;
                }
                let uv = project(other);
                if grid.overlaps(&uv, tol) {
                    continue;
                }
                grid.insert(uv);
                chart_of[other] = id;
                members.push(other);
            }
        }
        out.push(members);
    }
    out
}

/// Replace `mesh`'s UVs by an unwrapped atlas (unwelding the mesh). Err: the
/// charts do not fit the atlas with the gaps asked for (a usage message).
///
/// # Errors
/// A message when the charts do not fit the atlas with the gaps asked for.
pub fn unwrap(mesh: &mut Mesh, opts: &UnwrapOptions) -> Result<UnwrapReport, String> {
    unwrap_ordered(mesh, opts).map(|(r, _)| r)
}

/// [`unwrap`], also returning the original index of each new triangle (for
/// per-triangle data such as materials).
pub fn unwrap_ordered(mesh: &mut Mesh, opts: &UnwrapOptions) -> Result<(UnwrapReport, Vec<usize>), String> {
    let groups = charts(mesh, opts.max_angle_deg);
    let list: Vec<Chart> = groups
        .into_iter()
        .map(|tris| {
            let [a, b, c] = mesh.triangles[tris[0]].map(|i| mesh.positions[i as usize]);
            let (t, s) = basis((b - a).cross(c - a).normalize_or_zero());
            let uv: Vec<[Vec2; 3]> = tris
                .iter()
                .map(|&ti| {
                    mesh.triangles[ti].map(|i| {
                        let p = mesh.positions[i as usize];
                        Vec2::new(p.dot(t), p.dot(s))
                    })
                })
                .collect();
            let lo = uv.iter().flatten().fold(Vec2::splat(f32::MAX), |m, p| m.min(*p));
            let hi = uv.iter().flatten().fold(Vec2::splat(f32::MIN), |m, p| m.max(*p));
            Chart { tris, uv, lo, size: hi - lo }
        })
        .collect();
    // tallest first, then by first triangle (stable and deterministic)
    let mut order: Vec<usize> = (0..list.len()).collect();
    order.sort_by(|&a, &b| list[b].size.y.total_cmp(&list[a].size.y).then(a.cmp(&b)));

    let (w, h, gap) = (opts.width as f32, opts.height as f32, opts.gap as f32);
    // the largest scale that packs: charts cannot cover more than the atlas
    // (upper bound); below the smallest tried, every chart is one texel anyway
    let area: f32 = list.iter().map(|c| c.size.x * c.size.y).sum::<f32>().max(1e-30);
    let side = list.iter().map(|c| c.size.max_element()).fold(0.0f32, f32::max).max(1e-30);
    let mut hi_scale = ((w * h) / area).sqrt().min(w.max(h) / side);
    let mut lo_scale = hi_scale * 1e-6;
    let mut offsets = vec![Vec2::ZERO; list.len()];
    if !shelf_pack(&list, &order, lo_scale, w, h, gap, &mut offsets) {
        return Err(format!(
            "mesh '{}': its {} charts do not fit a {}x{} light map with {} texels between them \
             (raise the resolution or lower --padding)",
            mesh.name,
            list.len(),
            opts.width,
            opts.height,
            opts.gap
        ));
    }
    let mut trial = offsets.clone();
    for _ in 0..40 {
        let mid = (lo_scale * hi_scale).sqrt();
        if shelf_pack(&list, &order, mid, w, h, gap, &mut trial) {
            lo_scale = mid;
            offsets.copy_from_slice(&trial);
        } else {
            hi_scale = mid;
        }
    }
    let scale = lo_scale;

    let mut m = Mesh {
        name: mesh.name.clone(),
        positions: vec![],
        normals: None,
        uvs: vec![],
        material_uvs: None,
        tangents: None,
        triangles: vec![],
    };
    let mut normals = mesh.normals.as_ref().map(|_| vec![]);
    let mut material = mesh.material_uvs.as_ref().map(|_| vec![]);
    let mut tangents = mesh.tangents.as_ref().map(|_| vec![]);
    for (ci, chart) in list.iter().enumerate() {
        for (k, &ti) in chart.tris.iter().enumerate() {
            let base = m.positions.len() as u32;
            for (corner, &vi) in mesh.triangles[ti].iter().enumerate() {
                m.positions.push(mesh.positions[vi as usize]);
                if let (Some(out), Some(src)) = (&mut normals, &mesh.normals) {
                    out.push(src[vi as usize]);
                }
                if let (Some(out), Some(src)) = (&mut material, &mesh.material_uvs) {
                    out.push(src[vi as usize]);
                }
                if let (Some(out), Some(src)) = (&mut tangents, &mesh.tangents) {
                    out.push(src[vi as usize]);
                }
                let texel = offsets[ci] + (chart.uv[k][corner] - chart.lo) * scale;
                m.uvs.push(texel / Vec2::new(w, h));
            }
            m.triangles.push([base, base + 1, base + 2]);
        }
    }
    m.normals = normals;
    m.material_uvs = material;
    m.tangents = tangents;
    *mesh = m;
    let order = list.iter().flat_map(|c| c.tris.iter().copied()).collect();
    Ok((UnwrapReport { charts: list.len(), texels_per_unit: scale }, order))
}

/// Place charts on shelves at `scale` texels per unit; false if they do not fit.
fn shelf_pack(list: &[Chart], order: &[usize], scale: f32, w: f32, h: f32, gap: f32, out: &mut [Vec2]) -> bool {
    let (mut x, mut y, mut shelf_h) = (gap, gap, 0.0f32);
    for &ci in order {
        // whole texels per chart, so gaps stay whole texels
        let size = (list[ci].size * scale).ceil() + Vec2::ONE;
        if x + size.x + gap > w {
            x = gap;
            y += shelf_h + gap;
            shelf_h = 0.0;
        }
        if x + size.x + gap > w || y + size.y + gap > h {
            return false;
        }
        // half a texel in, so the chart sits inside its whole-texel box
        out[ci] = Vec2::new(x, y) + Vec2::splat(0.5);
        x += size.x + gap;
        shelf_h = shelf_h.max(size.y);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Mesh {
        let mut m = Mesh {
            name: "cube".into(),
            positions: vec![],
            normals: None,
            uvs: vec![],
            material_uvs: None,
            tangents: None,
            triangles: vec![],
        };
        for axis in 0..3 {
            for sign in [-1.0f32, 1.0] {
                let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
                let corner = |s: f32, t: f32| {
                    let mut p = Vec3::ZERO;
                    p[axis] = sign;
                    p[a1] = s;
                    p[a2] = t;
                    p
                };
                let base = m.positions.len() as u32;
                m.positions.extend([corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)]);
                if sign > 0.0 {
                    m.triangles.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
                } else {
                    m.triangles.extend([[base, base + 2, base + 1], [base, base + 3, base + 2]]);
                }
            }
        }
        m
    }

    #[test]
    fn cube_unwraps_into_six_charts_without_overlap() {
        let mut m = cube();
        let r = unwrap(&mut m, &UnwrapOptions { width: 64, height: 64, gap: 2, max_angle_deg: 30.0 }).unwrap();
        assert_eq!(r.charts, 6);
        assert_eq!(m.uvs.len(), 36);
        // uniform density: each face's UV area is (2 * scale / 64)^2 / 2 per triangle
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.uvs[i as usize] * 64.0);
            let area = 0.5 * (b - a).perp_dot(c - a).abs();
            let expect = 0.5 * (2.0 * r.texels_per_unit).powi(2);
            assert!((area - expect).abs() < 1e-3 * expect, "{area} vs {expect}");
            assert!([a, b, c].iter().all(|p| p.min_element() >= 2.0 && p.max_element() <= 62.0), "{a} {b} {c}");
        }
        // charts' texel boxes are disjoint (checked on the UV bounding boxes)
        let boxes: Vec<(Vec2, Vec2)> = m
            .triangles
            .chunks(2)
            .map(|q| {
                let pts: Vec<Vec2> = q.iter().flatten().map(|&i| m.uvs[i as usize] * 64.0).collect();
                (pts.iter().fold(Vec2::MAX, |a, p| a.min(*p)), pts.iter().fold(Vec2::MIN, |a, p| a.max(*p)))
            })
            .collect();
        for i in 0..boxes.len() {
            for j in i + 1..boxes.len() {
                let (a, b) = (boxes[i], boxes[j]);
                let apart =
                    a.1.x + 1.0 <= b.0.x || b.1.x + 1.0 <= a.0.x || a.1.y + 1.0 <= b.0.y || b.1.y + 1.0 <= a.0.y;
                assert!(apart, "charts {i} and {j} are closer than a texel: {a:?} {b:?}");
            }
        }
    }
}
