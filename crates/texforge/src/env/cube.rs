//! Cube maps: six square faces in KTX2 order, the nets they are stored in
//! (crosses and strips), and the bordered copy that makes bilinear lookups
//! seamless across face edges.

use glam::Vec3;

use super::dir::{Face, cube_coords};
use crate::error::{Error, Result};
use crate::image::Image;

/// Six square faces of one size and channel count, in order +X -X +Y -Y +Z -Z.
#[derive(Debug, Clone, PartialEq)]
pub struct CubeMap {
    faces: Vec<Image>,
}

impl CubeMap {
    /// Check and wrap six faces (see [`CubeMap::faulty_face`]).
    ///
    /// # Errors
    /// [`Error::InvalidInput`] unless there are six square faces of one size and channel count.
    pub fn new(faces: Vec<Image>) -> Result<Self> {
        match Self::faulty_face(&faces) {
            Some((_, e)) => Err(e),
            None => Ok(CubeMap { faces }),
        }
    }

    /// The first face that breaks a cube's rules (six faces, square, the size
    /// and channel count of +X), and why: faces read from six files are
    /// refused naming that face's file.
    #[must_use]
    pub fn faulty_face(faces: &[Image]) -> Option<(usize, Error)> {
        if faces.len() != 6 {
            return Some((0, Error::invalid(format!("a cube map needs 6 faces, got {}", faces.len()))));
        }
        for (i, f) in faces.iter().enumerate() {
            if f.width() != f.height() {
                return Some((
                    i,
                    Error::invalid(format!(
                        "face {} is {}x{}: cube faces must be square",
                        Face::from_index(i).label(),
                        f.width(),
                        f.height()
                    )),
                ));
            }
        }
        let (n, c) = (faces[0].width(), faces[0].channels());
        for (i, f) in faces.iter().enumerate() {
            if f.width() != n {
                return Some((
                    i,
                    Error::invalid(format!(
                        "face {} is {}x{} but face +X is {n}x{n}: all six faces must be the same size",
                        Face::from_index(i).label(),
                        f.width(),
                        f.height()
                    )),
                ));
            }
            if f.channels() != c {
                return Some((
                    i,
                    Error::invalid(format!(
                        "face {} has {} channels but face +X has {c}",
                        Face::from_index(i).label(),
                        f.channels()
                    )),
                ));
            }
        }
        None
    }

    /// Six faces known to be valid (a programming error otherwise).
    pub(crate) fn from_faces(faces: Vec<Image>) -> Self {
        Self::new(faces).expect("valid cube faces")
    }

    /// A cube whose face `f` texel (x, y) channel c is `g(f, x, y, c)`.
    pub fn from_fn(size: u32, channels: u8, mut g: impl FnMut(Face, u32, u32, usize) -> f32) -> Self {
        let faces = Face::ALL.iter().map(|&f| Image::from_fn(size, size, channels, |x, y, c| g(f, x, y, c))).collect();
        Self::from_faces(faces)
    }

    /// Face size in texels.
    #[must_use]
    pub fn size(&self) -> u32 {
        self.faces[0].width()
    }
    #[must_use]
    pub fn channels(&self) -> usize {
        self.faces[0].channels()
    }
    #[must_use]
    pub fn face(&self, f: Face) -> &Image {
        &self.faces[f.index()]
    }
    pub fn face_mut(&mut self, f: Face) -> &mut Image {
        &mut self.faces[f.index()]
    }
    #[must_use]
    pub fn faces(&self) -> &[Image] {
        &self.faces
    }
    #[must_use]
    pub fn into_faces(self) -> Vec<Image> {
        self.faces
    }
}

/// A cube net: the six faces laid out on one image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Net {
    /// 4 x 3 cells: +Y above +Z; -X +Z +X -Z across the middle; -Y below +Z.
    HCross,
    /// 3 x 4 cells: +Y; -X +Z +X; -Y; -Z (turned 180 degrees) at the bottom.
    VCross,
    /// 6 x 1 cells, +X -X +Y -Y +Z -Z from the left.
    HStrip,
    /// 1 x 6 cells, +X -X +Y -Y +Z -Z from the top.
    VStrip,
}

impl Net {
    pub const ALL: [Net; 4] = [Net::HCross, Net::VCross, Net::HStrip, Net::VStrip];

    /// (columns, rows) of face cells.
    #[must_use]
    pub fn cells(self) -> (u32, u32) {
        match self {
            Net::HCross => (4, 3),
            Net::VCross => (3, 4),
            Net::HStrip => (6, 1),
            Net::VStrip => (1, 6),
        }
    }

    /// Where each face lies: (column, row, turned 180 degrees), in face order.
    /// Every face is stored as it is in the cube (row 0 = t = 0) except -Z in
    /// the vertical cross, turned so that its edges meet -Y and the side faces.
    #[must_use]
    pub fn placement(self) -> [(u32, u32, bool); 6] {
        match self {
            Net::HCross => [(2, 1, false), (0, 1, false), (1, 0, false), (1, 2, false), (1, 1, false), (3, 1, false)],
            Net::VCross => [(2, 1, false), (0, 1, false), (1, 0, false), (1, 2, false), (1, 1, false), (1, 3, true)],
            Net::HStrip => std::array::from_fn(|i| (i as u32, 0, false)),
            Net::VStrip => std::array::from_fn(|i| (0, i as u32, false)),
        }
    }

    /// The face size of a w x h image in this net, if the size fits it exactly.
    #[must_use]
    pub fn face_size(self, w: u32, h: u32) -> Option<u32> {
        let (c, r) = self.cells();
        (w.is_multiple_of(c) && h.is_multiple_of(r) && w / c == h / r && w > 0).then_some(w / c)
    }

    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Net::HCross => "hcross",
            Net::VCross => "vcross",
            Net::HStrip => "hstrip",
            Net::VStrip => "vstrip",
        }
    }
}

/// Lay the cube out as `net`; cells without a face are 0 (transparent black).
#[must_use]
pub fn to_net(cube: &CubeMap, net: Net) -> Image {
    let n = cube.size();
    let (cols, rows) = net.cells();
    let c = cube.channels();
    let mut out = Image::new(cols * n, rows * n, c as u8).with_meta_of(cube.face(Face::PosX));
    for (i, &(col, row, turned)) in net.placement().iter().enumerate() {
        let face = &cube.faces[i];
        for y in 0..n {
            for x in 0..n {
                let (sx, sy) = if turned { (n - 1 - x, n - 1 - y) } else { (x, y) };
                out.texel_mut(col * n + x, row * n + y).copy_from_slice(face.texel(sx, sy));
            }
        }
    }
    out
}

/// Cut the six faces out of `image` laid out as `net`. The cells that hold no
/// face must be blank (every texel the same value, and the same in every such
/// cell), so a net of another arrangement is refused rather than misread.
///
/// # Errors
/// [`Error::InvalidInput`] when the image's size does not fit the net or a blank cell is not blank.
pub fn from_net(image: &Image, net: Net) -> Result<CubeMap> {
    let (cols, rows) = net.cells();
    let n = net.face_size(image.width(), image.height()).ok_or_else(|| {
        Error::invalid(format!(
            "{}x{} is not a {} ({cols}x{rows} square cells, e.g. {}x{})",
            image.width(),
            image.height(),
            net.name(),
            cols * 256,
            rows * 256
        ))
    })?;
    let placement = net.placement();
    let mut background: Option<Vec<f32>> = None;
    for row in 0..rows {
        for col in 0..cols {
            if placement.iter().any(|&(c, r, _)| (c, r) == (col, row)) {
                continue;
            }
            for y in 0..n {
                for x in 0..n {
                    let t = image.texel(col * n + x, row * n + y);
                    match &background {
                        None => background = Some(t.to_vec()),
                        Some(b) if b.as_slice() == t => {}
                        Some(_) => {
                            let faces: Vec<String> = placement
                                .iter()
                                .zip(Face::ALL)
                                .map(|(&(c, r, _), f)| format!("{} at ({c}, {r})", f.label()))
                                .collect();
                            return Err(Error::invalid(format!(
                                "{} cell (column {col}, row {row}) is not blank: this is not a {} ({})",
                                net.name(),
                                net.name(),
                                faces.join(", ")
                            )));
                        }
                    }
                }
            }
        }
    }
    let faces = placement
        .iter()
        .map(|&(col, row, turned)| {
            Image::from_fn(n, n, image.channels() as u8, |x, y, c| {
                let (sx, sy) = if turned { (n - 1 - x, n - 1 - y) } else { (x, y) };
                image.texel(col * n + sx, row * n + sy)[c]
            })
            .with_meta_of(image)
        })
        .collect();
    Ok(CubeMap::from_faces(faces))
}

/// A cube with a one-texel border around every face, filled from the
/// neighbouring faces (corner border texels: the average of the three faces
/// that meet there, as Vulkan's seamless cube filtering does), so that a
/// bilinear lookup near an edge reads across it.
#[derive(Debug, Clone)]
pub struct BorderedCube {
    n: u32,
    channels: usize,
    /// 6 faces of (n + 2)^2 texels.
    data: Vec<f32>,
}

impl BorderedCube {
    #[must_use]
    pub fn new(cube: &CubeMap) -> Self {
        let n = cube.size();
        let c = cube.channels();
        let stride = (n + 2) as usize;
        let mut data = vec![0.0f32; 6 * stride * stride * c];
        for (fi, face) in cube.faces.iter().enumerate() {
            let base = fi * stride * stride * c;
            for y in 0..n {
                let dst = base + ((y as usize + 1) * stride + 1) * c;
                data[dst..dst + n as usize * c].copy_from_slice(face.row(y));
            }
        }
        let mut b = BorderedCube { n, channels: c, data };
        // edge border texels: the neighbour's texel just across the edge
        let eps = 1.0 / (4.0 * n as f32); // an eighth of a texel beyond the edge
        for &f in &Face::ALL {
            let (m, s_ax, t_ax) = f.basis();
            for i in 0..n as i32 {
                let along = 2.0 * (i as f32 + 0.5) / n as f32 - 1.0;
                for (x, y, a, bb) in [
                    (-1, i, -1.0 - eps, along),
                    (n as i32, i, 1.0 + eps, along),
                    (i, -1, along, -1.0 - eps),
                    (i, n as i32, along, 1.0 + eps),
                ] {
                    let d: Vec3 = m + a * s_ax + bb * t_ax;
                    let (g, s, t) = cube_coords(d);
                    let gx = ((s * n as f32) as u32).min(n - 1);
                    let gy = ((t * n as f32) as u32).min(n - 1);
                    let v = cube.face(g).texel(gx, gy).to_vec();
                    b.texel_mut(f, x, y).copy_from_slice(&v);
                }
            }
            // corners: the face's own corner texel and the two neighbours' corner texels
            let last = n as i32 - 1;
            for (cx, cy, ix, iy) in
                [(-1, -1, 0, 0), (n as i32, -1, last, 0), (-1, n as i32, 0, last), (n as i32, n as i32, last, last)]
            {
                let mut avg = vec![0.0f32; c];
                for (x, y) in [(ix, iy), (cx, iy), (ix, cy)] {
                    for (a, &v) in avg.iter_mut().zip(b.texel(f, x, y)) {
                        *a += v;
                    }
                }
                for a in &mut avg {
                    *a /= 3.0;
                }
                b.texel_mut(f, cx, cy).copy_from_slice(&avg);
            }
        }
        b
    }

    #[must_use]
    pub fn size(&self) -> u32 {
        self.n
    }
    #[must_use]
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// All texels: 6 faces of (n + 2)^2, border included, rows top to bottom.
    #[must_use]
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    fn offset(&self, f: Face, x: i32, y: i32) -> usize {
        let stride = (self.n + 2) as usize;
        ((f.index() * stride + (y + 1) as usize) * stride + (x + 1) as usize) * self.channels
    }

    /// Texel (x, y) of face f, x and y in -1..=n (the border included).
    #[must_use]
    pub fn texel(&self, f: Face, x: i32, y: i32) -> &[f32] {
        let o = self.offset(f, x, y);
        &self.data[o..o + self.channels]
    }

    fn texel_mut(&mut self, f: Face, x: i32, y: i32) -> &mut [f32] {
        let o = self.offset(f, x, y);
        let c = self.channels;
        &mut self.data[o..o + c]
    }

    /// Bilinear lookup in direction `d` (unit or not), seamless across edges;
    /// writes `channels` values into `out`.
    #[inline]
    pub fn sample(&self, d: Vec3, out: &mut [f32]) {
        let (f, s, t) = cube_coords(d);
        self.sample_face(f, s, t, out);
    }

    /// Bilinear lookup at (s, t) in [0, 1]^2 of face f.
    #[inline]
    pub fn sample_face(&self, f: Face, s: f32, t: f32, out: &mut [f32]) {
        let n = self.n as f32;
        // in bordered texel units with texel centres at integers: face texel i
        // (centre s n = i + 0.5) is bordered texel i + 1
        let x = (s * n + 0.5).clamp(0.5, n + 0.5);
        let y = (t * n + 0.5).clamp(0.5, n + 0.5);
        // x, y >= 0.5: truncation is the floor
        let (x0, y0) = (x as usize, y as usize);
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let (x0, y0) = (x0.min(self.n as usize), y0.min(self.n as usize));
        let stride = (self.n + 2) as usize;
        let c = self.channels;
        let base = f.index() * stride * stride;
        let i00 = (base + y0 * stride + x0) * c;
        let i10 = i00 + c;
        let i01 = i00 + stride * c;
        let i11 = i01 + c;
        let d = &self.data;
        for k in 0..c {
            let top = d[i00 + k] + (d[i10 + k] - d[i00 + k]) * fx;
            let bot = d[i01 + k] + (d[i11 + k] - d[i01 + k]) * fx;
            out[k] = top + (bot - top) * fy;
        }
    }
}
