//! Directions and the maps between them and texture coordinates: cube faces
//! (the KTX2 / Vulkan major-axis table), lat-long, Blinn-Newell and the
//! mirror-ball sphere map. Every function here is total: poles, seams and
//! ties have one defined answer (see docs/conventions.md, "Cube maps").

use std::f32::consts::{PI, TAU};

use glam::Vec3;

/// A cube face, in KTX2 / Vulkan layer order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Face {
    PosX,
    NegX,
    PosY,
    NegY,
    PosZ,
    NegZ,
}

impl Face {
    /// All faces in layer order +X -X +Y -Y +Z -Z.
    pub const ALL: [Face; 6] = [Face::PosX, Face::NegX, Face::PosY, Face::NegY, Face::PosZ, Face::NegZ];

    /// The layer index (0..6).
    #[must_use]
    pub fn index(self) -> usize {
        self as usize
    }

    /// The face of layer `i` (0..6).
    #[must_use]
    pub fn from_index(i: usize) -> Face {
        Face::ALL[i]
    }

    /// The `{face}` file-name token: px nx py ny pz nz.
    #[must_use]
    pub fn token(self) -> &'static str {
        ["px", "nx", "py", "ny", "pz", "nz"][self.index()]
    }

    /// "+X", "-X", ...
    #[must_use]
    pub fn label(self) -> &'static str {
        ["+X", "-X", "+Y", "-Y", "+Z", "-Z"][self.index()]
    }

    /// (M, S, T): the face's major axis and the directions in which its
    /// coordinates sc and tc grow, so that face coordinates (a, b) in
    /// [-1, 1]^2 look along M + a S + b T. This is the major-axis table of
    /// docs/conventions.md written as vectors (sc = d.S, tc = d.T, |rc| = d.M).
    #[must_use]
    pub fn basis(self) -> (Vec3, Vec3, Vec3) {
        match self {
            Face::PosX => (Vec3::X, Vec3::NEG_Z, Vec3::NEG_Y),
            Face::NegX => (Vec3::NEG_X, Vec3::Z, Vec3::NEG_Y),
            Face::PosY => (Vec3::Y, Vec3::X, Vec3::Z),
            Face::NegY => (Vec3::NEG_Y, Vec3::X, Vec3::NEG_Z),
            Face::PosZ => (Vec3::Z, Vec3::X, Vec3::NEG_Y),
            Face::NegZ => (Vec3::NEG_Z, Vec3::NEG_X, Vec3::NEG_Y),
        }
    }

    /// The face whose major axis `d` selects; ties go to z over y over x, and
    /// a zero component counts as positive (so the zero vector is +Z).
    #[must_use]
    pub fn of(d: Vec3) -> Face {
        let (ax, ay, az) = (d.x.abs(), d.y.abs(), d.z.abs());
        if az >= ay && az >= ax {
            if d.z >= 0.0 { Face::PosZ } else { Face::NegZ }
        } else if ay >= ax {
            if d.y >= 0.0 { Face::PosY } else { Face::NegY }
        } else if d.x >= 0.0 {
            Face::PosX
        } else {
            Face::NegX
        }
    }
}

/// The face and (s, t) in [0, 1]^2 (row 0 at t = 0, the top) that `d` hits.
#[must_use]
pub fn cube_coords(d: Vec3) -> (Face, f32, f32) {
    let face = Face::of(d);
    let (m, s, t) = face.basis();
    let ma = d.dot(m);
    if ma <= 0.0 {
        return (face, 0.5, 0.5); // the zero vector
    }
    ((face), (d.dot(s) / ma + 1.0) * 0.5, (d.dot(t) / ma + 1.0) * 0.5)
}

/// The unit direction through (s, t) of `face` (s, t may lie outside [0, 1]).
#[must_use]
pub fn cube_dir(face: Face, s: f32, t: f32) -> Vec3 {
    let (m, sa, ta) = face.basis();
    (m + (2.0 * s - 1.0) * sa + (2.0 * t - 1.0) * ta).normalize()
}

/// The three projections of the whole sphere onto one image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Projection {
    /// Equirectangular, +Y up, the centre looking along +Z, u = 0.75 along +X, row 0 up.
    LatLong,
    /// The Blinn-Newell map of docs/texture-mapping.md §4: u = atan2(ry, rx) / 2 pi, v = arccos(-rz) / pi (row 0 looks along -Z).
    BlinnNewell,
    /// A mirror ball seen from +Z (looking along -Z, +Y up, +X right): the
    /// centre reflects +Z, the rim -Z; texels outside the inscribed disc are 0.
    Sphere,
}

impl Projection {
    /// The (u, v) in [0, 1)^2 that `d` (unit) maps to.
    #[must_use]
    pub fn uv(self, d: Vec3) -> (f32, f32) {
        match self {
            Projection::LatLong => latlong_uv(d),
            Projection::BlinnNewell => blinn_newell_uv(d),
            Projection::Sphere => sphere_uv(d),
        }
    }

    /// The unit direction of (u, v); for the sphere map, points outside the
    /// disc are pulled onto its rim (which looks along -Z).
    #[must_use]
    pub fn dir(self, u: f32, v: f32) -> Vec3 {
        match self {
            Projection::LatLong => latlong_dir(u, v),
            Projection::BlinnNewell => blinn_newell_dir(u, v),
            Projection::Sphere => sphere_dir(u, v).unwrap_or(Vec3::NEG_Z),
        }
    }

    /// True where (u, v) is part of the map (everywhere but outside the sphere map's disc).
    #[must_use]
    pub fn inside(self, u: f32, v: f32) -> bool {
        match self {
            Projection::Sphere => {
                let (x, y) = (2.0 * u - 1.0, 1.0 - 2.0 * v);
                x * x + y * y <= 1.0
            }
            _ => true,
        }
    }

    /// dOmega / (du dv) up to a constant factor: sin(pi v) (the cosine of
    /// the latitude) for the two equirectangular maps, 1 inside the sphere
    /// map's disc (a mirror ball is equal-area: dOmega = 4 dA on the unit disc).
    #[must_use]
    pub fn area_weight(self, _u: f32, v: f32) -> f32 {
        match self {
            Projection::LatLong | Projection::BlinnNewell => (PI * v).sin(),
            Projection::Sphere => 1.0,
        }
    }
}

/// Longitude in [0, 1) of the angle atan2(p, q) / 2 pi + offset, with the
/// pole (p = q = 0) at angle 0 by definition (atan2(0, 0) differs between
/// languages and with the signs of zero).
fn longitude(p: f32, q: f32, offset: f32) -> f32 {
    let a = if p == 0.0 && q == 0.0 { 0.0 } else { p.atan2(q) };
    let u = a / TAU + offset;
    let u = if u < 0.0 { u + 1.0 } else { u };
    if u >= 1.0 { u - 1.0 } else { u }
}

/// atan2(y, x) to about 1e-7 rad, with atan2(0, 0) = 0 and no branches
/// (Cephes' atanf polynomial after reducing to [0, tan(pi/8)]); the
/// resampler's fast path, whose reference is `f32::atan2` (tests compare them).
#[inline]
#[must_use]
pub fn atan2_fast(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    let t = if hi > 0.0 { lo / hi } else { 0.0 };
    let big = t > 0.414_213_57;
    let xr = if big { (t - 1.0) / (t + 1.0) } else { t };
    let z = xr * xr;
    let poly = (((8.053_744_5e-2 * z - 1.387_768_6e-1) * z + 1.997_771_1e-1) * z - 3.333_295e-1) * z * xr + xr;
    let mut r = if big { std::f32::consts::FRAC_PI_4 + poly } else { poly };
    r = if ay > ax { std::f32::consts::FRAC_PI_2 - r } else { r };
    r = if x < 0.0 { PI - r } else { r };
    if y < 0.0 { -r } else { r }
}

/// Longitude like [`longitude`], through [`atan2_fast`].
#[inline]
fn longitude_fast(p: f32, q: f32, offset: f32) -> f32 {
    let u = atan2_fast(p, q) * (1.0 / TAU) + offset;
    let u = if u < 0.0 { u + 1.0 } else { u };
    if u >= 1.0 { u - 1.0 } else { u }
}

impl Projection {
    /// [`uv`](Self::uv) of a direction of any (non-zero) length, through
    /// [`atan2_fast`]: the resampler's fast path, within about 1e-7 of `uv`.
    #[inline]
    #[must_use]
    pub fn uv_fast(self, p: Vec3) -> (f32, f32) {
        match self {
            Projection::LatLong => {
                let u = longitude_fast(p.x, p.z, 0.5);
                (u, atan2_fast((p.x * p.x + p.z * p.z).sqrt(), p.y) * (1.0 / PI))
            }
            Projection::BlinnNewell => {
                let u = longitude_fast(p.y, p.x, 0.0);
                (u, atan2_fast((p.x * p.x + p.y * p.y).sqrt(), -p.z) * (1.0 / PI))
            }
            Projection::Sphere => sphere_uv(p.normalize_or(Vec3::Z)),
        }
    }
}

/// Lat-long (u, v) of `d`. At the poles (x = z = 0) u = 0.5; on the seam
/// (looking along -Z) u = 0, never 1.
#[must_use]
pub fn latlong_uv(d: Vec3) -> (f32, f32) {
    let u = longitude(d.x, d.z, 0.5);
    // atan2 of (sin, cos) keeps full precision near the poles, unlike acos
    let v = (d.x.hypot(d.z)).atan2(d.y) / PI;
    (u, v)
}

/// Direction of lat-long (u, v): phi = 2 pi (u - 0.5), theta = pi (0.5 - v),
/// d = (cos theta sin phi, sin theta, cos theta cos phi).
#[must_use]
pub fn latlong_dir(u: f32, v: f32) -> Vec3 {
    let (sp, cp) = (TAU * (u - 0.5)).sin_cos();
    let (st, ct) = (PI * (0.5 - v)).sin_cos();
    Vec3::new(ct * sp, st, ct * cp)
}

/// Blinn-Newell (u, v) of `d`: phi = atan2(ry, rx) in [0, 2 pi), rho =
/// arccos(-rz); u = phi / 2 pi, v = rho / pi. At the poles (x = y = 0) u = 0.
#[must_use]
pub fn blinn_newell_uv(d: Vec3) -> (f32, f32) {
    let u = longitude(d.y, d.x, 0.0);
    let v = (d.x.hypot(d.y)).atan2(-d.z) / PI;
    (u, v)
}

/// Direction of Blinn-Newell (u, v): (sin rho cos phi, sin rho sin phi, -cos rho).
#[must_use]
pub fn blinn_newell_dir(u: f32, v: f32) -> Vec3 {
    let (sp, cp) = (TAU * u).sin_cos();
    let (sr, cr) = (PI * v).sin_cos();
    Vec3::new(sr * cp, sr * sp, -cr)
}

/// Sphere-map (u, v) of `d`: the point of the ball whose normal n is halfway
/// between `d` and the view vector +Z. -Z itself (the whole rim) maps to the
/// rim point on +X, (u, v) = (1, 0.5).
#[must_use]
pub fn sphere_uv(d: Vec3) -> (f32, f32) {
    let xy2 = d.x * d.x + d.y * d.y;
    // 1 + z without cancellation near -Z (|d| = 1)
    let one_plus_z = if d.z < 0.0 { xy2 / (1.0 - d.z) } else { 1.0 + d.z };
    let m = (xy2 + one_plus_z * one_plus_z).sqrt();
    if m == 0.0 {
        return (1.0, 0.5);
    }
    ((d.x / m + 1.0) * 0.5, (1.0 - d.y / m) * 0.5)
}

/// Direction reflected by the mirror ball at image point (u, v), or None
/// outside the disc: n = (x, y, sqrt(1 - x^2 - y^2)), r = 2 (n.z) n - (0, 0, 1).
#[must_use]
pub fn sphere_dir(u: f32, v: f32) -> Option<Vec3> {
    let (x, y) = (2.0 * u - 1.0, 1.0 - 2.0 * v);
    let r2 = x * x + y * y;
    if r2 > 1.0 {
        return None;
    }
    let nz = (1.0 - r2).sqrt();
    Some(Vec3::new(2.0 * nz * x, 2.0 * nz * y, 2.0 * nz * nz - 1.0).normalize())
}

/// Exact solid angle of texel (x, y) of an n x n cube face: the closed form
/// of the area element integrated over the texel,
/// A(x0, y0) - A(x0, y1) - A(x1, y0) + A(x1, y1), A(a, b) = atan2(a b, sqrt(a^2 + b^2 + 1)).
#[must_use]
pub fn cube_texel_solid_angle(n: u32, x: u32, y: u32) -> f64 {
    fn a(x: f64, y: f64) -> f64 {
        (x * y).atan2((x * x + y * y + 1.0).sqrt())
    }
    let n = n as f64;
    let (x0, x1) = (2.0 * x as f64 / n - 1.0, 2.0 * (x + 1) as f64 / n - 1.0);
    let (y0, y1) = (2.0 * y as f64 / n - 1.0, 2.0 * (y + 1) as f64 / n - 1.0);
    a(x0, y0) - a(x0, y1) - a(x1, y0) + a(x1, y1)
}

/// Exact solid angle of a texel of row `y` of a w x h lat-long or
/// Blinn-Newell map: (2 pi / w) (cos(pi y / h) - cos(pi (y + 1) / h)).
#[must_use]
pub fn equirect_texel_solid_angle(w: u32, h: u32, y: u32) -> f64 {
    use std::f64::consts::{PI, TAU};
    let (r0, r1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
    TAU / w as f64 * (r0.cos() - r1.cos())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_basis_matches_the_major_axis_table() {
        // the (sc, tc) table of docs/conventions.md, written out component by component
        let d = Vec3::new(0.3, -0.2, 0.5);
        let (rx, ry, rz) = (d.x, d.y, d.z);
        let table = [(-rz, -ry), (rz, -ry), (rx, rz), (rx, -rz), (rx, -ry), (-rx, -ry)];
        for (f, &(sc, tc)) in Face::ALL.iter().zip(&table) {
            let (_, s, t) = f.basis();
            assert_eq!((d.dot(s), d.dot(t)), (sc, tc), "{f:?}");
        }
    }

    #[test]
    fn cube_texel_solid_angles_sum_to_the_sphere() {
        for n in [1u32, 2, 3, 8] {
            let total: f64 = (0..n).flat_map(|y| (0..n).map(move |x| cube_texel_solid_angle(n, x, y))).sum();
            assert!((total * 6.0 - 4.0 * std::f64::consts::PI).abs() < 1e-12, "{n}: {total}");
        }
        assert!((cube_texel_solid_angle(1, 0, 0) - 4.0 * std::f64::consts::PI / 6.0).abs() < 1e-14);
    }
}
