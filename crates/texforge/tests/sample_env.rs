//! Direction lookups (`Lookup::sample_dir`): cube maps seamless across edges
//! and corners, the face tie rule, LOD from direction derivatives, lat-long
//! and Blinn-Newell seams, poles and longitude wrap, refused directions.
//!
//! Every expected value comes from this file: the face table and the
//! panorama formulas of docs/conventions.md written out again in f64, and
//! closed-form bounds (derived where they are used).

use texforge::env::Projection;
use texforge::image::Levels;
use texforge::sample::{DirQuery, Footprint, MipMode, SampledTexture, Sampler};
use texforge::{Image, Texture};

type V3 = [f64; 3];

// ---------------------------------------------------------------- helpers

/// splitmix64: a seeded stream, the same on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// A direction uniform on the sphere.
    fn dir(&mut self) -> V3 {
        let z = self.range(-1.0, 1.0);
        let a = self.range(0.0, std::f64::consts::TAU);
        let r = (1.0 - z * z).sqrt();
        [r * a.cos(), r * a.sin(), z]
    }
    fn vec(&mut self, len: f64) -> V3 {
        let d = self.dir();
        d.map(|c| c * len)
    }
}

fn norm(d: V3) -> f64 {
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}
fn unit(d: V3) -> V3 {
    let n = norm(d);
    d.map(|c| c / n)
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn f32x3(d: V3) -> [f32; 3] {
    d.map(|c| c as f32)
}

/// The direction of face `f` (KTX2 order +X -X +Y -Y +Z -Z) at face coordinates
/// (a, b) = (sc / |rc|, tc / |rc|) in [-1, 1]^2, with |rc| = 1: the
/// docs/conventions.md table solved for the direction.
fn face_dir(f: usize, a: f64, b: f64) -> V3 {
    match f {
        0 => [1.0, -b, -a],  // +X: sc = -rz, tc = -ry
        1 => [-1.0, -b, a],  // -X: sc = +rz, tc = -ry
        2 => [a, 1.0, b],    // +Y: sc = +rx, tc = +rz
        3 => [a, -1.0, -b],  // -Y: sc = +rx, tc = -rz
        4 => [a, -b, 1.0],   // +Z: sc = +rx, tc = -ry
        _ => [-a, -b, -1.0], // -Z: sc = -rx, tc = -ry
    }
}

/// The face of `d`: the largest |component|, ties z over y over x, zero counted positive.
fn face_of(d: V3) -> usize {
    let (ax, ay, az) = (d[0].abs(), d[1].abs(), d[2].abs());
    if az >= ay && az >= ax {
        if d[2] >= 0.0 { 4 } else { 5 }
    } else if ay >= ax {
        if d[1] >= 0.0 { 2 } else { 3 }
    } else if d[0] >= 0.0 {
        0
    } else {
        1
    }
}

/// (s, t) of `d` on face `f` (any face whose axis `d` points along), from the table.
fn face_st(f: usize, d: V3) -> (f64, f64) {
    let [x, y, z] = d;
    let (sc, tc, rc) = match f {
        0 => (-z, -y, x),
        1 => (z, -y, x),
        2 => (x, z, y),
        3 => (x, -z, y),
        4 => (x, -y, z),
        _ => (-x, -y, z),
    };
    ((sc / rc.abs() + 1.0) / 2.0, (tc / rc.abs() + 1.0) / 2.0)
}

/// The centre of texel i of n, as a face coordinate in [-1, 1].
fn centre(i: u32, n: u32) -> f64 {
    2.0 * (f64::from(i) + 0.5) / f64::from(n) - 1.0
}

/// A cube texture from levels of six one-channel faces (read as (v, v, v, 1)).
fn cube(levels: Vec<Vec<Image>>) -> SampledTexture {
    let levels =
        if levels.len() == 1 { Levels::Singular(levels.into_iter().next().unwrap()) } else { Levels::Mip(levels) };
    SampledTexture::new(&Texture { faces: 6, layers: 1, is_array: false, levels }).unwrap()
}

/// A cube of one level whose face f texel (x, y) is g(f, x, y).
fn cube_of(n: u32, g: impl Fn(usize, u32, u32) -> f32) -> SampledTexture {
    cube(vec![(0..6).map(|f| Image::from_fn(n, n, 1, |x, y, _| g(f, x, y))).collect()])
}

/// Pseudo-random texel values in [0, 1), a hash of (face, x, y, seed).
fn noise(f: usize, x: u32, y: u32, seed: u64) -> f32 {
    let mut r = Rng(seed ^ ((f as u64) << 48) ^ (u64::from(x) << 24) ^ u64::from(y));
    r.next();
    r.unit() as f32
}

/// A full mip chain of a cube of face size n whose level l is the constant `value(l)` on every face.
fn constant_levels(n: u32, value: impl Fn(u32) -> f32) -> SampledTexture {
    let count = 32 - n.leading_zeros();
    cube(
        (0..count)
            .map(|l| {
                let s = (n >> l).max(1);
                (0..6).map(|_| Image::from_fn(s, s, 1, |_, _, _| value(l))).collect()
            })
            .collect(),
    )
}

const ZERO: [f32; 3] = [0.0; 3];

/// The twelve edges and eight corners of the cube, as (direction, the faces that meet there).
fn edges_and_corners() -> Vec<(V3, Vec<usize>)> {
    let mut out = Vec::new();
    // an edge: two components +-1, the third c; the faces of the two +-1 axes
    for (i, j, k) in [(0usize, 1usize, 2usize), (0, 2, 1), (1, 2, 0)] {
        for (si, sj) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            for c in [0.3, -0.55, 0.0, 0.91] {
                let mut d = [0.0; 3];
                d[i] = si;
                d[j] = sj;
                d[k] = c;
                let face = |axis: usize, sign: f64| 2 * axis + usize::from(sign < 0.0);
                out.push((d, vec![face(i, si), face(j, sj)]));
            }
        }
    }
    for sx in [1.0, -1.0] {
        for sy in [1.0, -1.0] {
            for sz in [1.0, -1.0] {
                let f = |axis: usize, s: f64| 2 * axis + usize::from(s < 0.0);
                out.push(([sx, sy, sz], vec![f(0, sx), f(1, sy), f(2, sz)]));
            }
        }
    }
    out
}

/// `d` moved by `eps` off the edge or corner into face `f`: every other
/// +-1 component shrunk by eps (so `f`'s axis is the major one).
fn into_face(d: V3, f: usize, eps: f64) -> V3 {
    let axis = f / 2;
    std::array::from_fn(|k| if k != axis && d[k].abs() == 1.0 { d[k] * (1.0 - eps) } else { d[k] })
}

// ---------------------------------------------------------------- cube maps

/// Seams: on every edge and corner, the bilinear value approached from each
/// face that meets there is the value on the edge. Bound: moving d by eps off
/// the edge moves (s, t) by at most eps / 2 each, n eps / 2 texels; a
/// bilinear interpolant of values in [0, 1) changes by at most 1 per texel
/// along each axis, so |v(face) - v(edge)| <= n eps (+ 1e-5 for f32 weights),
/// and two faces differ by at most twice that. A seam that reads a wrong
/// texel differs by the noise's spread (about 0.3).
#[test]
fn cube_is_continuous_across_edges_and_corners() {
    let n = 16;
    let texture = cube_of(n, |f, x, y| noise(f, x, y, 7));
    let mut lookup = texture.lookup(&Sampler::bilinear()).unwrap();
    let eps = 1e-5;
    let bound = f64::from(n) * eps + 1e-5;
    for (d, faces) in edges_and_corners() {
        let at_edge = lookup.sample_dir(f32x3(d), ZERO, ZERO)[0] as f64;
        for &f in &faces {
            let near = into_face(d, f, eps);
            assert_eq!(face_of(near), f, "{near:?} lies on face {f}");
            let v = lookup.sample_dir(f32x3(near), ZERO, ZERO)[0] as f64;
            assert!((v - at_edge).abs() <= bound, "{d:?} from face {f}: {v} vs {at_edge} on the edge (bound {bound})");
        }
    }
}

/// At a corner every face reads the average of the three corner texels that
/// meet at the vertex (env's BorderedCube and Vulkan's rule): the exact
/// corner direction, bilinear, weighs its own corner texel and the two
/// across its edges 1/4 each and the corner texel (their mean) 1/4, i.e.
/// exactly the mean (bound: f32 rounding of four weights, 1e-6).
#[test]
fn cube_corner_is_the_mean_of_the_three_corner_texels() {
    let n = 16;
    let texture = cube_of(n, |f, x, y| noise(f, x, y, 11));
    let mut lookup = texture.lookup(&Sampler::bilinear()).unwrap();
    for (d, faces) in edges_and_corners().into_iter().filter(|(_, f)| f.len() == 3) {
        // the texel of each face nearest the vertex, located by its (s, t)
        let mean: f64 = faces
            .iter()
            .map(|&f| {
                let (s, t) = face_st(f, d);
                let x = ((s * f64::from(n)).floor() as u32).min(n - 1);
                let y = ((t * f64::from(n)).floor() as u32).min(n - 1);
                f64::from(noise(f, x, y, 11))
            })
            .sum::<f64>()
            / 3.0;
        let v = lookup.sample_dir(f32x3(d), ZERO, ZERO)[0] as f64;
        assert!((v - mean).abs() < 1e-6, "{d:?}: {v} vs {mean}");
    }
}

/// Level of detail on a cube whose level l is the constant l: trilinear
/// returns (1 - frac) floor + frac ceil = lambda itself. `rho` of `dd` on
/// face `f` at `d`, by central differences of this file's (s, t), in texels.
fn rho_on_face(f: usize, d: V3, dd: V3, n: u32) -> f64 {
    let h = 1e-6;
    let p = |k: f64| face_st(f, std::array::from_fn(|i| d[i] + k * h * dd[i]));
    let ((s1, t1), (s0, t0)) = (p(1.0), p(-1.0));
    let (ds, dt) = ((s1 - s0) / (2.0 * h), (t1 - t0) / (2.0 * h));
    ds.hypot(dt) * f64::from(n)
}

/// The tie rule decides the face, and so the derivatives: on the edge
/// (1, 1, 0.3) (+X and +Y tie: +Y) a derivative along x spans 0.5 k texels
/// of +Y but 0.522 k of +X; at the corner (1, 1, 1) (+Z) a derivative along
/// (1, 1, 0) spans 0.707 k of +Z but 0.5 k of +X and +Y. The lookup's
/// lambda (the result, on a chain of constants l) must be the tie face's
/// log2(rho) from central differences (error ~1e-9) within 1e-5 (f32 rho and
/// log2), and the other faces' differ from it by far more than that.
#[test]
fn cube_ties_pick_z_over_y_over_x() {
    let n = 32;
    let texture = constant_levels(n, |l| l as f32);
    let mut lookup = texture.lookup(&Sampler::trilinear()).unwrap();
    let k = 4.0 / f64::from(n); // about 2 to 3 texels: lambda between 1 and 2
    for (d, dd, want) in [
        ([1.0, 1.0, 0.3], [k, 0.0, 0.0], 2),
        ([1.0, 1.0, 0.3], [0.0, k, 0.0], 2),
        ([1.0, 1.0, 1.0], [k, k, 0.0], 4),
        ([-1.0, 1.0, -1.0], [k, -k, 0.0], 5),
        ([-1.0, -1.0, 0.5], [0.0, k, 0.0], 3),
        ([1.0, 0.4, -1.0], [0.0, 0.0, k], 5),
    ] {
        assert_eq!(face_of(d), want);
        let lambda = |f| rho_on_face(f, d, dd, n).log2();
        let expect = lambda(want);
        let got = lookup.sample_dir(f32x3(d), f32x3(dd), ZERO)[0] as f64;
        assert!((got - expect).abs() < 1e-5, "{d:?} {dd:?}: lambda {got}, face {want} gives {expect}");
        for f in (0..6).filter(|&f| f != want && d[f / 2].abs() == 1.0 && (d[f / 2] > 0.0) == (f % 2 == 0)) {
            assert!((lambda(f) - expect).abs() > 0.05, "the case does not tell face {f} from {want}");
        }
    }
}

/// Bilinear at the centre of a texel is that texel: the face-plane direction
/// M + a S + b T of the centre gives s = (i + 0.5) / n exactly (n a power of
/// two), weights (1, 0, 0, 0), and so the texel bit for bit; also for the
/// same direction scaled by 2^k (exact) and for every face and edge texel.
#[test]
fn cube_bilinear_at_texel_centres_is_exact() {
    let n = 16;
    let texture = cube_of(n, |f, x, y| noise(f, x, y, 3));
    let mut lookup = texture.lookup(&Sampler::bilinear()).unwrap();
    for f in 0..6 {
        for y in 0..n {
            for x in 0..n {
                let d = face_dir(f, centre(x, n), centre(y, n));
                for scale in [1.0, 0.25, 1024.0] {
                    let v = lookup.sample_dir(f32x3(d.map(|c| c * scale)), ZERO, ZERO);
                    assert_eq!(v, [noise(f, x, y, 3), noise(f, x, y, 3), noise(f, x, y, 3), 1.0], "{f} {x} {y}");
                }
            }
        }
    }
}

/// Random derivatives from 1e-4 to 30 face widths per pixel, any shape.
fn random_derivatives(rng: &mut Rng) -> (V3, V3) {
    let len = 10f64.powf(rng.range(-4.0, 1.5));
    let ratio = 10f64.powf(rng.range(0.0, 2.0));
    (rng.vec(len), rng.vec(len / ratio))
}

/// A constant cube is that constant for every footprint (isotropic,
/// aniso 16, EWA 16), anywhere, edges and corners included, at every level:
/// every filter is a weighted mean with weights summing to 1 (bound: f32
/// rounding of the weights and of up to 16 probes averaged, 1e-5 relative).
#[test]
fn constant_cube_is_constant_for_every_footprint() {
    let c = 0.7f32;
    let texture = constant_levels(16, |_| c);
    let mut rng = Rng(5);
    let mut dirs: Vec<V3> = (0..300).map(|_| rng.dir()).collect();
    dirs.extend(edges_and_corners().into_iter().map(|(d, _)| d));
    for sampler in [Sampler::trilinear(), Sampler::aniso(16.0), Sampler::ewa(16.0), Sampler::nearest()] {
        let mut lookup = texture.lookup(&sampler).unwrap();
        for &d in &dirs {
            for _ in 0..4 {
                let (dx, dy) = random_derivatives(&mut rng);
                let v = lookup.sample_dir(f32x3(d), f32x3(dx), f32x3(dy));
                assert!(
                    (v[0] - c).abs() <= 1e-5 * c && (v[3] - 1.0).abs() <= 1e-5,
                    "{:?} at {d:?} {dx:?} {dy:?}: {v:?}",
                    sampler.footprint
                );
            }
        }
        assert_eq!(lookup.stats().nonfinite, 0);
    }
}

/// A cube of f(d) = c + g . d (d unit) at texel centres, looked up bilinearly
/// at random directions. On a face's (extended) plane f(a, b) has |f_aa|,
/// |f_bb| <= 2.52 |g| (N = P / |P|, P = (a, b, 1): |N_aa| <= 2|a| / rho^3 +
/// 1 / rho^2 + 3 a^2 / rho^4, each term at most 0.77, 1, 0.75), and bilinear
/// interpolation on a grid of spacing h = 2 / n errs by at most
/// h^2 / 8 (|f_aa| + |f_bb|) = 2.52 |g| / n^2. A texel across an edge is
/// read at its own centre, not at the grid point: within half its diagonal,
/// sqrt 2 / n, in angle (the gnomonic map shrinks distances), so a cell
/// across one edge adds |g| sqrt 2 / n. In a cell across both edges the
/// corner texel is the mean of three texels read at their centres, each
/// within sqrt 2 h + sqrt 2 / n of d (the cell's diagonal, half a texel's),
/// as is every other texel read: the convex combination errs by at most
/// 3 sqrt 2 |g| / n.
#[test]
fn cube_reproduces_a_smooth_function_of_direction() {
    let n = 32;
    let g: V3 = [0.6, -0.3, 0.45];
    let c0 = 1.0;
    let f = |d: V3| c0 + dot(g, unit(d));
    let texture = cube_of(n, |face, x, y| f(face_dir(face, centre(x, n), centre(y, n))) as f32);
    let gl = norm(g);
    let nf = f64::from(n);
    let inner = 2.52 * gl / (nf * nf) + 2e-6;
    let edge = inner + 2f64.sqrt() * gl / nf;
    let corner = 3.0 * 2f64.sqrt() * gl / nf + 2e-6;
    let mut rng = Rng(9);
    let mut worst = [0f64; 3];
    for sampler in [Sampler::bilinear(), Sampler::trilinear()] {
        let mut lookup = texture.lookup(&sampler).unwrap();
        for _ in 0..4000 {
            let d = rng.dir();
            // derivatives of a hundredth of a texel: magnification, level 0 only
            let (dx, dy) = (rng.vec(0.01 / nf), rng.vec(0.01 / nf));
            let v = lookup.sample_dir(f32x3(d), f32x3(dx), f32x3(dy))[0] as f64;
            let err = (v - f(d)).abs();
            let (s, t) = face_st(face_of(d), d);
            let inside = |q: f64| (0.5..=nf - 0.5).contains(&(q * nf));
            let (class, bound) = match (inside(s), inside(t)) {
                (true, true) => (0, inner),
                (false, false) => (2, corner),
                _ => (1, edge),
            };
            assert!(err <= bound, "{d:?}: {v} vs {} (bound {bound})", f(d));
            worst[class] = worst[class].max(err);
        }
    }
    eprintln!(
        "smooth cube: worst {:.2e} inside (bound {inner:.2e}), {:.2e} across an edge (bound {edge:.2e}), \
         {:.2e} at corners (bound {corner:.2e})",
        worst[0], worst[1], worst[2]
    );
}

/// The tangent of the unit sphere at `d` that moves (s, t) of face `f` by
/// (ks, kt) texels of an n-texel face: the derivative of normalize(P(a, b))
/// along a = 2 ks / n, b = 2 kt / n, by central differences.
fn tangent_for_texels(f: usize, a: f64, b: f64, ks: f64, kt: f64, n: u32) -> V3 {
    let h = 1e-6;
    let (da, db) = (2.0 * ks / f64::from(n), 2.0 * kt / f64::from(n));
    let p = |e: f64| unit(face_dir(f, a + e * da, b + e * db));
    let (p1, p0) = (p(h), p(-h));
    std::array::from_fn(|i| (p1[i] - p0[i]) / (2.0 * h))
}

/// lambda = log2(k) for a direction derivative that spans k texels of the
/// face (derivatives of the unit direction, so the quotient rule's |rc| terms
/// count): on a chain whose level l is the constant l, trilinear returns
/// lambda itself, nearest-mip ceil(lambda + 1/2) - 1, and aniso with a k : 1
/// footprint probes at level log2(k / N), N = min(k, max). Bound 1e-4 (the
/// tangent by central differences, f32).
#[test]
fn cube_lod_comes_from_direction_derivatives() {
    let n = 32;
    let texture = constant_levels(n, |l| l as f32);
    let mut tri = texture.lookup(&Sampler::trilinear()).unwrap();
    let mut near = texture.lookup(&Sampler { mip: MipMode::Nearest, ..Sampler::trilinear() }).unwrap();
    let mut rng = Rng(13);
    for _ in 0..200 {
        let f = (rng.next() % 6) as usize;
        let (a, b) = (rng.range(-0.9, 0.9), rng.range(-0.9, 0.9));
        let k = 2f64.powf(rng.range(-1.0, 4.9));
        let turn = rng.range(0.0, std::f64::consts::TAU);
        let d = unit(face_dir(f, a, b));
        let dx = tangent_for_texels(f, a, b, k * turn.cos(), k * turn.sin(), n);
        let lambda = k.log2().clamp(0.0, 5.0);
        let got = tri.sample_dir(f32x3(d), f32x3(dx), ZERO)[0] as f64;
        assert!((got - lambda).abs() < 1e-4, "face {f} ({a}, {b}) k {k}: {got} vs {lambda}");
        let level = ((lambda + 0.5).ceil() - 1.0).max(0.0);
        let fr = (lambda + 0.5).fract();
        if fr > 1e-3 && fr < 1.0 - 1e-3 {
            let got = near.sample_dir(f32x3(d), f32x3(dx), ZERO)[0] as f64;
            assert!((got - level).abs() < 1e-6, "nearest mip, face {f} k {k}: {got} vs {level}");
        }
    }
    // aniso: k texels along s, 1 along t
    for (k, max, want) in [(4.0, 16.0, 0.0), (4.0, 2.0, 1.0), (16.0, 4.0, 2.0), (8.0, 8.0, 0.0)] {
        let mut lookup = texture.lookup(&Sampler::aniso(max)).unwrap();
        for f in 0..6 {
            let (a, b) = (0.1, -0.2);
            let d = unit(face_dir(f, a, b));
            let dx = tangent_for_texels(f, a, b, k, 0.0, n);
            let dy = tangent_for_texels(f, a, b, 0.0, 1.0, n);
            let got = lookup.sample_dir(f32x3(d), f32x3(dx), f32x3(dy))[0] as f64;
            assert!((got - want).abs() < 1e-4, "aniso {max}, {k}:1 on face {f}: level {got}, want {want}");
        }
    }
}

// ---------------------------------------------------------------- panoramas

/// docs/conventions.md's lat-long: phi = 2 pi (u - 1/2), theta = pi (1/2 - v),
/// d = (cos theta sin phi, sin theta, cos theta cos phi); valid for any (u, v).
fn latlong_dir(u: f64, v: f64) -> V3 {
    use std::f64::consts::{PI, TAU};
    let (phi, theta) = (TAU * (u - 0.5), PI * (0.5 - v));
    [theta.cos() * phi.sin(), theta.sin(), theta.cos() * phi.cos()]
}

/// Blinn-Newell: u = phi / 2 pi, v = rho / pi, d = (sin rho cos phi, sin rho sin phi, -cos rho).
fn blinn_dir(u: f64, v: f64) -> V3 {
    use std::f64::consts::{PI, TAU};
    let (phi, rho) = (TAU * u, PI * v);
    [rho.sin() * phi.cos(), rho.sin() * phi.sin(), -rho.cos()]
}

fn pano_dir(p: Projection, u: f64, v: f64) -> V3 {
    match p {
        Projection::BlinnNewell => blinn_dir(u, v),
        _ => latlong_dir(u, v),
    }
}

/// (u, v) of a unit direction, u in [0, 1), from the inverse formulas (atan2(0, 0) = 0).
fn pano_uv(p: Projection, d: V3) -> (f64, f64) {
    use std::f64::consts::{PI, TAU};
    let (lon, pole, off) = match p {
        Projection::BlinnNewell => ((d[1], d[0]), -d[2], 0.0),
        _ => ((d[0], d[2]), d[1], 0.5),
    };
    let phi = if lon == (0.0, 0.0) { 0.0 } else { lon.0.atan2(lon.1) };
    let u = (phi / TAU + off).rem_euclid(1.0);
    (u, lon.0.hypot(lon.1).atan2(pole) / PI)
}

/// A w x h one-channel panorama of texel values `g(x, y)`, with a 2 x 2 box mip chain when `mips`.
fn panorama(p: Projection, w: u32, h: u32, mips: bool, g: impl Fn(u32, u32) -> f32) -> SampledTexture {
    let mut levels = vec![Image::from_fn(w, h, 1, |x, y, _| g(x, y))];
    while mips && levels.last().unwrap().width().max(levels.last().unwrap().height()) > 1 {
        let prev = levels.last().unwrap();
        let (pw, ph) = (prev.width(), prev.height());
        let (nw, nh) = ((pw / 2).max(1), (ph / 2).max(1));
        let next = Image::from_fn(nw, nh, 1, |x, y, _| {
            let xs = [(2 * x).min(pw - 1), (2 * x + 1).min(pw - 1)];
            let ys = [(2 * y).min(ph - 1), (2 * y + 1).min(ph - 1)];
            xs.iter().flat_map(|&a| ys.iter().map(move |&b| prev.texel(a, b)[0])).sum::<f32>() / 4.0
        });
        levels.push(next);
    }
    let texture = if mips { Texture::mip(levels) } else { Texture::single(levels.pop().unwrap()) };
    SampledTexture::new(&texture).unwrap().into_panorama(p).unwrap()
}

const PANORAMAS: [Projection; 2] = [Projection::LatLong, Projection::BlinnNewell];

/// A panorama of f(d) = c + g . d at texel centres, looked up bilinearly
/// anywhere, the poles and the seam included. f(d(u, v)) is smooth in (u, v)
/// everywhere when d(u, v) is the formula continued past v = 0 and 1 (which
/// is exactly the row reflected at the opposite longitude) and periodic in u,
/// so the grid bound holds up to the poles: |f_uu| <= 4 pi^2 |g|, |f_vv| <=
/// pi^2 |g|, and bilinear errs by at most (4 pi^2 / w^2 + pi^2 / h^2) |g| / 8.
/// On an odd width a texel past a pole is the mean of two texels half a texel
/// either side of the opposite longitude, which differs from f there by at
/// most (1 / 2w)^2 / 2 |f_uu|: 4 pi^2 |g| / (8 w^2) more.
#[test]
fn panorama_reproduces_a_smooth_function_at_poles_and_seam() {
    use std::f64::consts::PI;
    let g: V3 = [0.5, 0.7, -0.4];
    let f = |d: V3| 0.8 + dot(g, unit(d));
    for (p, (w, h)) in PANORAMAS.into_iter().flat_map(|p| [(p, (64u32, 32u32)), (p, (63, 32))]) {
        let odd = if w % 2 == 1 { 4.0 * PI * PI / f64::from(w * w) } else { 0.0 };
        let bound = (4.0 * PI * PI / f64::from(w * w) + PI * PI / f64::from(h * h) + odd) * norm(g) / 8.0 + 2e-6;
        let texture = panorama(p, w, h, false, |x, y| {
            f(pano_dir(p, (f64::from(x) + 0.5) / f64::from(w), (f64::from(y) + 0.5) / f64::from(h))) as f32
        });
        let mut lookup = texture.lookup(&Sampler::bilinear()).unwrap();
        let mut rng = Rng(17);
        let mut dirs: Vec<V3> = (0..2000).map(|_| rng.dir()).collect();
        // within three texel rows of either pole, on every side of it
        for _ in 0..2000 {
            let (u, v) = (rng.unit(), rng.range(0.0, 3.0 / f64::from(h)));
            dirs.push(pano_dir(p, u, v));
            dirs.push(pano_dir(p, u, 1.0 - v));
        }
        // the poles themselves and the seam
        dirs.extend([pano_dir(p, 0.3, 0.0), pano_dir(p, 0.3, 1.0)]);
        dirs.extend((0..50).map(|i| pano_dir(p, 0.0, (f64::from(i) + 0.5) / 50.0)));
        let mut worst = 0f64;
        for d in dirs {
            // derivatives do not matter without mips (one level, linear both ways)
            let (dx, dy) = random_derivatives(&mut rng);
            let v = lookup.sample_dir(f32x3(d), f32x3(dx), f32x3(dy))[0] as f64;
            let err = (v - f(d)).abs();
            assert!(err <= bound, "{p:?} {d:?} (uv {:?}): {v} vs {} (bound {bound})", pano_uv(p, d), f(d));
            worst = worst.max(err);
        }
        eprintln!("{p:?} {w}x{h}: worst {worst:.2e}, bound {bound:.2e}");
        // exactly at a pole the result does not depend on the sign of zero in the longitude
        let pole = pano_dir(p, 0.0, 0.0).map(|c| if c.abs() < 1e-12 { 0.0 } else { c });
        let a = lookup.sample_dir(f32x3(pole), ZERO, ZERO);
        let flipped = f32x3(pole).map(|c| if c == 0.0 { -0.0 } else { c });
        assert_eq!(a, lookup.sample_dir(flipped, ZERO, ZERO), "{p:?} pole");
    }
}

/// Random texel values in [0, 1) of a panorama.
fn pano_noise(x: u32, y: u32) -> f32 {
    noise(0, x, y, 23)
}

/// The seam u = 0 = 1: directions eps either side of it give the same value
/// for every footprint. Their (u, v) differ by eps / (2 pi cos(latitude))
/// turns, w times that in texels, with identical derivatives by the chain
/// rule (a derivative from differences of u would jump by a whole turn
/// there); a bilinear interpolant of values in [0, 1) changes by at most 1
/// per texel, so bilinear and trilinear differ by at most w du (+1e-5 for f32).
/// Aniso and EWA get the bound 1e-3 (eps = 1e-7: a thousand times w du).
#[test]
fn panorama_seam_is_continuous_for_every_footprint() {
    use std::f64::consts::TAU;
    let (w, h) = (64u32, 32u32);
    for p in PANORAMAS {
        let texture = panorama(p, w, h, true, pano_noise);
        for sampler in [Sampler::bilinear(), Sampler::trilinear(), Sampler::aniso(8.0), Sampler::ewa(8.0)] {
            let mut lookup = texture.lookup(&sampler).unwrap();
            let mut rng = Rng(29);
            for _ in 0..300 {
                let v = rng.range(0.05, 0.95);
                let d = pano_dir(p, 0.0, v);
                // a tangent along the seam's longitude circle, eps long
                let e = pano_dir(p, 1e-3, v);
                let along = unit(std::array::from_fn(|i| e[i] - d[i]));
                let eps = 1e-7;
                let west: V3 = std::array::from_fn(|i| d[i] + eps * along[i]);
                let east: V3 = std::array::from_fn(|i| d[i] - eps * along[i]);
                let (uw, ue) = (pano_uv(p, west).0, pano_uv(p, east).0);
                assert!(uw < 0.5 && ue > 0.5, "{p:?}: {uw} {ue} straddle the seam");
                let du = (uw + 1.0 - ue).abs();
                let (lx, ly) = (rng.range(0.2, 4.0) / f64::from(w), rng.range(0.2, 4.0) / f64::from(h));
                let (dx, dy) = (rng.vec(lx), rng.vec(ly));
                let a = lookup.sample_dir(f32x3(west), f32x3(dx), f32x3(dy))[0] as f64;
                let b = lookup.sample_dir(f32x3(east), f32x3(dx), f32x3(dy))[0] as f64;
                let bound = match sampler.footprint {
                    Footprint::Isotropic => f64::from(w) * du + 1e-5,
                    _ => 1e-3,
                };
                assert!(du < 2.0 * eps / (TAU * 0.15), "{du}");
                assert!((a - b).abs() <= bound, "{p:?} {:?} at v {v}: {a} vs {b} (bound {bound})", sampler.footprint);
            }
        }
    }
}

/// Wrap in longitude and continuation over the poles: a lookup equals the
/// lookup of the direction turned half a turn about the pole axis (negating
/// the two longitude components, which is exact, and likewise the
/// derivatives) on the map shifted by w / 2 texels, for footprints that
/// cross the seam and the poles. Both see the same texels at the same
/// positions; only u + 1/2 rounds differently in f32 (1e-7 turns, 1e-5 texels):
/// bound 1e-4.
#[test]
fn panorama_wraps_in_longitude_and_over_the_poles() {
    let (w, h) = (64u32, 32u32);
    for p in PANORAMAS {
        let texture = panorama(p, w, h, true, pano_noise);
        let shifted = panorama(p, w, h, true, |x, y| pano_noise((x + w / 2) % w, y));
        let turn = |d: V3| match p {
            Projection::BlinnNewell => [-d[0], -d[1], d[2]],
            _ => [-d[0], d[1], -d[2]],
        };
        for sampler in [Sampler::trilinear(), Sampler::aniso(16.0), Sampler::ewa(16.0)] {
            let mut a = texture.lookup(&sampler).unwrap();
            let mut b = shifted.lookup(&sampler).unwrap();
            let mut rng = Rng(31);
            for i in 0..600 {
                // a third near the seam, a third near the poles, a third anywhere
                let d = match i % 3 {
                    0 => pano_dir(p, rng.range(-0.02, 0.02), rng.range(0.0, 1.0)),
                    1 => {
                        let (u, v) = (rng.unit(), rng.range(0.0, 0.05));
                        pano_dir(p, u, if rng.unit() < 0.5 { v } else { 1.0 - v })
                    }
                    _ => rng.dir(),
                };
                let (lx, ly) = (rng.range(0.5, 6.0) / f64::from(w), rng.range(0.1, 2.0) / f64::from(h));
                let (dx, dy) = (rng.vec(lx), rng.vec(ly));
                let va = a.sample_dir(f32x3(d), f32x3(dx), f32x3(dy));
                let vb = b.sample_dir(f32x3(turn(d)), f32x3(turn(dx)), f32x3(turn(dy)));
                assert!(
                    (va[0] - vb[0]).abs() <= 1e-4,
                    "{p:?} {:?} at uv {:?}: {} vs {} turned",
                    sampler.footprint,
                    pano_uv(p, unit(d)),
                    va[0],
                    vb[0]
                );
            }
        }
    }
}

/// Over a pole, the row continued at the opposite longitude: bilinear exactly
/// at a pole (v = 0) weighs row 0 at u and at u + 1/2 equally, so on a map
/// whose row 0 is r(x) it returns the mean of the lerp of r at u and at
/// u + 1/2 (bound 1e-6: f32 weights).
#[test]
fn panorama_pole_reads_the_opposite_longitude() {
    let (w, h) = (16u32, 8u32);
    for p in PANORAMAS {
        let texture = panorama(p, w, h, false, pano_noise);
        let mut lookup = texture.lookup(&Sampler::bilinear()).unwrap();
        let row = |u: f64, y: u32| {
            let x = u * f64::from(w) - 0.5;
            let x0 = x.floor();
            let fr = x - x0;
            let at = |i: f64| f64::from(pano_noise((i as i64).rem_euclid(i64::from(w)) as u32, y));
            (1.0 - fr) * at(x0) + fr * at(x0 + 1.0)
        };
        for (pole, y) in [(0.0, 0), (1.0, h - 1)] {
            let d = pano_dir(p, 0.2, pole);
            let (u, _) = pano_uv(p, d.map(|c| if c.abs() < 1e-12 { 0.0 } else { c }));
            let want = 0.5 * (row(u, y) + row(u + 0.5, y));
            let d = d.map(|c| if c.abs() < 1e-12 { 0.0 } else { c });
            let got = lookup.sample_dir(f32x3(d), ZERO, ZERO)[0] as f64;
            assert!((got - want).abs() < 1e-6, "{p:?} pole {pole}: {got} vs {want}");
        }
    }
}

/// Panorama LOD: a direction derivative of (k / w) dd/du, with dd/du of the
/// formula by central differences, spans k texels of u (whatever the
/// latitude: near the poles the same angle spans more texels), and (k / h)
/// dd/dv spans k texels of v: lambda = log2(k). On a chain of constants l
/// trilinear returns lambda (bound 1e-4: the differences, f32).
#[test]
fn panorama_lod_comes_from_direction_derivatives() {
    let (w, h) = (64u32, 32u32);
    for p in PANORAMAS {
        let levels: Vec<Image> =
            (0..7).map(|l| Image::from_fn((w >> l).max(1), (h >> l).max(1), 1, |_, _, _| l as f32)).collect();
        let texture = SampledTexture::new(&Texture::mip(levels)).unwrap().into_panorama(p).unwrap();
        let mut lookup = texture.lookup(&Sampler::trilinear()).unwrap();
        for (v, k) in [(0.5, 2.0), (0.5, 5.0), (0.3, 3.0), (0.8, 12.0), (0.45, 1.5)] {
            let u = 0.37;
            let d = pano_dir(p, u, v);
            // d/du of the direction, scaled to k texels of u: 2 pi cos(lat) per turn
            let e = 1e-6;
            let (d1, d0) = (pano_dir(p, u + e, v), pano_dir(p, u - e, v));
            let dx: V3 = std::array::from_fn(|i| (d1[i] - d0[i]) / (2.0 * e) * k / f64::from(w));
            let got = lookup.sample_dir(f32x3(d), f32x3(dx), ZERO)[0] as f64;
            assert!((got - k.log2()).abs() < 1e-4, "{p:?} v {v} k {k}: {got}");
            // and along v: k texels of v
            let (d1, d0) = (pano_dir(p, u, v + e), pano_dir(p, u, v - e));
            let dy: V3 = std::array::from_fn(|i| (d1[i] - d0[i]) / (2.0 * e) * k / f64::from(h));
            let got = lookup.sample_dir(f32x3(d), ZERO, f32x3(dy))[0] as f64;
            assert!((got - k.log2()).abs() < 1e-4, "{p:?} v {v} k {k} along v: {got}");
        }
    }
}

// ---------------------------------------------------------------- refused input

/// NaN, infinite or zero directions and non-finite derivatives return zero
/// and are counted; a 2-D texture has no directions (zero, counted); tiny
/// directions and huge derivatives are not refused and stay finite.
#[test]
fn refused_directions_are_counted_and_zero() {
    let cube = cube_of(8, |f, _, _| 0.1 + f as f32 * 0.1);
    let pano = panorama(Projection::LatLong, 16, 8, true, |_, _| 0.5);
    let plane = SampledTexture::new(&Texture::single(Image::from_fn(4, 4, 1, |_, _, _| 1.0))).unwrap();
    let bad: [([f32; 3], [f32; 3], [f32; 3]); 6] = [
        ([f32::NAN, 0.0, 1.0], ZERO, ZERO),
        ([f32::INFINITY, 0.0, 0.0], ZERO, ZERO),
        ([0.0, 0.0, 0.0], ZERO, ZERO),
        ([-0.0, 0.0, -0.0], [1.0, 0.0, 0.0], ZERO),
        ([0.0, 1.0, 0.0], [f32::NAN, 0.0, 0.0], ZERO),
        ([0.0, 1.0, 0.0], ZERO, [0.0, f32::NEG_INFINITY, 0.0]),
    ];
    for texture in [&cube, &pano] {
        for sampler in [Sampler::trilinear(), Sampler::aniso(16.0), Sampler::ewa(16.0)] {
            let mut lookup = texture.lookup(&sampler).unwrap();
            for &(d, dx, dy) in &bad {
                assert_eq!(lookup.sample_dir(d, dx, dy), [0.0; 4], "{d:?} {dx:?} {dy:?}");
            }
            let ok = [
                lookup.sample_dir([1e-38, 0.0, 0.0], [1.0, 1.0, 0.0], ZERO),
                lookup.sample_dir([1e-45, 1e-45, 0.0], ZERO, [1e30, 0.0, 3e38]),
                lookup.sample_dir([0.0, 1.0, 0.0], [3e38, 3e38, -3e38], [0.0, 0.0, 3e38]),
                lookup.sample_dir([0.0, -1.0, 0.0], [1e-30, 0.0, 0.0], ZERO),
            ];
            for v in ok {
                assert!(v.iter().all(|c| c.is_finite()) && (v[3] - 1.0).abs() < 1e-5, "{v:?}");
            }
            let stats = lookup.stats();
            assert_eq!((stats.samples, stats.nonfinite), (10, 6));
        }
    }
    // the +X face of the cube (0.1) for a direction of length 1e-38
    let mut lookup = cube.lookup(&Sampler::bilinear()).unwrap();
    assert!((lookup.sample_dir([1e-38, 1e-39, 0.0], ZERO, ZERO)[0] - 0.1).abs() < 1e-6);
    let mut lookup = plane.lookup(&Sampler::bilinear()).unwrap();
    let queries = [DirQuery { dir: [0.0, 0.0, 1.0], ..DirQuery::default() }; 3];
    let mut out = [[1.0f32; 4]; 3];
    lookup.sample_dir_many(&queries, &mut out);
    assert_eq!(out, [[0.0; 4]; 3]);
    assert_eq!((lookup.stats().samples, lookup.stats().nonfinite), (3, 3));
}

/// `sample_dir_many` is `sample_dir` query by query.
#[test]
fn sample_dir_many_matches_sample_dir() {
    let texture = cube_of(16, |f, x, y| noise(f, x, y, 41));
    let mut rng = Rng(43);
    let queries: Vec<DirQuery> = (0..64)
        .map(|_| {
            let (dx, dy) = random_derivatives(&mut rng);
            DirQuery { dir: f32x3(rng.dir()), ddir_dx: f32x3(dx), ddir_dy: f32x3(dy) }
        })
        .collect();
    let mut many = texture.lookup(&Sampler::aniso(8.0)).unwrap();
    let mut out = vec![[0f32; 4]; queries.len()];
    many.sample_dir_many(&queries, &mut out);
    let mut one = texture.lookup(&Sampler::aniso(8.0)).unwrap();
    for (q, o) in queries.iter().zip(&out) {
        assert_eq!(one.sample_dir(q.dir, q.ddir_dx, q.ddir_dy), *o);
    }
    assert_eq!(many.stats(), one.stats());
}
