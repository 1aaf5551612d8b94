//! Bands of tiles, and the tiles of each band, rendered in parallel: each tile of 16 x 16 pixels
//! rasterizes the triangles binned to it in their order into a visibility
//! buffer (depth and triangle per sample), then shades the one visible
//! triangle of each sample from the plane equations, then averages a
//! pixel's samples into the band's rows of the image. Every tile's work is
//! fixed by its position, so the image has the same bits on any number of
//! threads.

use rayon::prelude::*;

use super::clip::{ClipVertex, clip};
use super::setup::{Edge, Outcome, Setup, centre, setup};
use crate::error::{Error, Result};
use crate::image::{AlphaMode, Image};

/// Pixels per tile side.
const TILE: u32 = 16;
/// The largest image side, and the largest supersampling factor.
pub const MAX_SIZE: u32 = 16384;
pub const MAX_SSAA: u32 = 16;
/// The most pixels an image may have (1 GiB of RGBA f32).
pub const MAX_PIXELS: u64 = 1 << 26;

/// A vertex in clip space (what `Camera::view_projection` gives a world
/// position) with `A` attributes, interpolated perspective-correct.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vertex<const A: usize> {
    pub clip: [f64; 4],
    pub attrs: [f64; A],
}

/// How attributes vary across the screen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// a/w and 1/w linear in screen space (Blinn 1992): correct.
    #[default]
    Perspective,
    /// a itself linear in screen space: wrong under perspective, for comparison.
    Affine,
}

/// How the attributes' screen derivatives are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Derivatives {
    /// The quotient rule on the rational interpolant at the sample: exact.
    #[default]
    Analytic,
    /// Differences across the 2 x 2 quad of samples, as GPUs take them
    /// (coarse: one pair for the quad, the interpolant extended past the
    /// triangle where a quad sample lies outside it).
    Quad,
}

/// How to render.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel along each axis: an N x N grid at (i + 1/2) / N.
    pub ssaa: u32,
    /// Skip triangles that face away (clockwise in NDC).
    pub cull_back: bool,
    pub interpolation: Interpolation,
    pub derivatives: Derivatives,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width: 640,
            height: 480,
            ssaa: 1,
            cull_back: false,
            interpolation: Interpolation::Perspective,
            derivatives: Derivatives::Analytic,
        }
    }
}

impl RenderOptions {
    /// Sizes in [1, 16384], supersampling in [1, 16].
    ///
    /// # Errors
    /// `Error::Parameter` naming the field.
    pub fn check(&self) -> Result<()> {
        for (name, v) in [("width", self.width), ("height", self.height)] {
            if !(1..=MAX_SIZE).contains(&v) {
                return Err(Error::parameter(name, format!("in [1, {MAX_SIZE}]"), v));
            }
        }
        if u64::from(self.width) * u64::from(self.height) > MAX_PIXELS {
            return Err(Error::parameter("height", format!("at most {MAX_PIXELS} pixels with width"), self.height));
        }
        if !(1..=MAX_SSAA).contains(&self.ssaa) {
            return Err(Error::parameter("ssaa", format!("in [1, {MAX_SSAA}]"), self.ssaa));
        }
        Ok(())
    }
}

/// One visible sample, for the shader.
#[derive(Debug, Clone, Copy)]
pub struct Fragment<const A: usize> {
    /// The sample's position in pixels of the output image (pixel centres at +0.5).
    pub x: f64,
    pub y: f64,
    /// The input triangle it belongs to.
    pub triangle: u32,
    /// Whether that triangle faces the camera (counter-clockwise in NDC).
    pub front: bool,
    /// Depth z/w in [0, 1].
    pub depth: f64,
    pub attrs: [f64; A],
    /// d attrs / dx and / dy per sample step (a pixel without
    /// supersampling, 1/N of one with it).
    pub ddx: [f64; A],
    pub ddy: [f64; A],
}

/// What colours the samples: every visible fragment of a tile at once (so
/// that lookups go through the sampler's batches), and the background
/// where no triangle covers a sample. Colours are linear premultiplied RGBA.
pub trait Shader<const A: usize>: Sync {
    /// `out[i]` is the colour of `fragments[i]` (the same length).
    fn shade(&self, fragments: &[Fragment<A>], out: &mut [[f32; 4]]);
    /// The colour at (x, y) in pixels where nothing is drawn.
    fn background(&self, x: f64, y: f64) -> [f32; 4];
}

/// A [`Shader`] from two closures: a fragment's colour, the background's.
pub struct FnShader<S, B>(pub S, pub B);

impl<const A: usize, S, B> Shader<A> for FnShader<S, B>
where
    S: Fn(&Fragment<A>) -> [f32; 4] + Sync,
    B: Fn(f64, f64) -> [f32; 4] + Sync,
{
    fn shade(&self, fragments: &[Fragment<A>], out: &mut [[f32; 4]]) {
        for (f, o) in fragments.iter().zip(out) {
            *o = (self.0)(f);
        }
    }
    fn background(&self, x: f64, y: f64) -> [f32; 4] {
        (self.1)(x, y)
    }
}

/// What happened to the triangles of one render.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    pub triangles: u64,
    /// Drawn (after clipping, one input triangle may become several).
    pub drawn: u64,
    /// Nothing left inside the near and far planes and the guard band, or no sample covered.
    pub outside: u64,
    /// Facing away, with culling on.
    pub culled: u64,
    /// Zero area, an index out of range, or a coordinate not finite: skipped.
    pub degenerate: u64,
    /// Samples covered by a triangle (the rest show the background).
    pub covered: u64,
}

/// Render `triangles` (indices into `vertices`) through `shader`; a pixel
/// is the mean of its samples, premultiplied RGBA.
///
/// # Errors
/// `Error::Parameter` from [`RenderOptions::check`].
pub fn render<const A: usize>(
    vertices: &[Vertex<A>],
    triangles: &[[u32; 3]],
    opts: &RenderOptions,
    shader: &impl Shader<A>,
) -> Result<(Image, Stats)> {
    render_channels(vertices, triangles, opts, shader, 4)
}

/// [`render`] of an opaque scene, its alpha dropped as the pixels are
/// written: an RGB image (what a preview stores), without a second pass.
///
/// # Errors
/// As [`render`].
pub fn render_opaque<const A: usize>(
    vertices: &[Vertex<A>],
    triangles: &[[u32; 3]],
    opts: &RenderOptions,
    shader: &impl Shader<A>,
) -> Result<(Image, Stats)> {
    render_channels(vertices, triangles, opts, shader, 3)
}

fn render_channels<const A: usize>(
    vertices: &[Vertex<A>],
    triangles: &[[u32; 3]],
    opts: &RenderOptions,
    shader: &impl Shader<A>,
    channels: usize,
) -> Result<(Image, Stats)> {
    opts.check()?;
    let n = opts.ssaa;
    let grid = (opts.width * n, opts.height * n);
    let mut stats = Stats { triangles: triangles.len() as u64, ..Stats::default() };
    // the guard band keeps |screen| below 2^21 samples: fixed point below 2^29, edge products below 2^60
    let g = f64::from((1u32 << 21) / grid.0.max(grid.1)).max(1.0);
    let mut setups = Vec::new();
    let mut poly = Vec::new();
    for (t, tri) in triangles.iter().enumerate() {
        let Some(v) = tri.iter().map(|&i| vertices.get(i as usize)).collect::<Option<Vec<_>>>() else {
            stats.degenerate += 1;
            continue;
        };
        if !v.iter().all(|v| v.clip.iter().chain(&v.attrs).all(|c| c.is_finite())) {
            stats.degenerate += 1;
            continue;
        }
        let tri = [0, 1, 2].map(|k| ClipVertex { clip: v[k].clip, attrs: v[k].attrs });
        clip(tri, g, &mut poly);
        if poly.is_empty() {
            stats.outside += 1;
            continue;
        }
        let mut any = false;
        let (mut culled, mut degenerate) = (false, false);
        for k in 1..poly.len() - 1 {
            match setup([&poly[0], &poly[k], &poly[k + 1]], t as u32, grid, opts.cull_back) {
                Outcome::Drawn(s) => {
                    setups.push(s);
                    any = true;
                }
                Outcome::Culled => culled = true,
                Outcome::Degenerate => degenerate = true,
                Outcome::Outside => {}
            }
        }
        if any {
            stats.drawn += 1;
        } else if culled {
            stats.culled += 1;
        } else if degenerate {
            stats.degenerate += 1;
        } else {
            stats.outside += 1;
        }
    }
    // bins: each tile's triangles, in order
    let side = TILE * n;
    let tiles = (opts.width.div_ceil(TILE), opts.height.div_ceil(TILE));
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); tiles.0 as usize * tiles.1 as usize];
    for (i, s) in setups.iter().enumerate() {
        let [x0, y0, x1, y1] = s.bbox;
        for ty in y0 / side..=y1 / side {
            for tx in x0 / side..=x1 / side {
                bins[(ty * tiles.0 + tx) as usize].push(i as u32);
            }
        }
    }
    let ctx = Ctx { setups: &setups, opts, grid, shader };
    let (w, h) = (opts.width as usize, opts.height as usize);
    let mut data = vec![0f32; w * h * channels];
    // bands of tile rows in parallel, and the tiles of a band in parallel too (the cost of a
    // tile varies a lot: near a floor's horizon one band holds most of the work); each
    // worker keeps its buffers from tile to tile, and a band's tiles land in its rows
    let t = TILE as usize;
    stats.covered = data
        .par_chunks_mut(w * channels * t)
        .enumerate()
        .map(|(ty, band)| {
            // each tile's piece of each of the band's rows: the tiles write their pixels in place
            let mut pieces: Vec<Vec<&mut [f32]>> = (0..tiles.0).map(|_| Vec::with_capacity(t)).collect();
            for row in band.chunks_mut(w * channels) {
                for (tx, piece) in row.chunks_mut(t * channels).enumerate() {
                    pieces[tx].push(piece);
                }
            }
            pieces
                .into_par_iter()
                .enumerate()
                .map_init(Scratch::default, |scratch, (tx, mut rows)| {
                    ctx.tile((tx as u32, ty as u32), &bins[ty * tiles.0 as usize + tx], scratch, &mut rows, channels)
                })
                .sum::<u64>()
        })
        .sum();
    let mut image = Image::from_vec(opts.width, opts.height, channels as u8, data);
    image.alpha = if channels == 4 { AlphaMode::Premultiplied } else { AlphaMode::None };
    Ok((image, stats))
}

/// What every tile reads.
struct Ctx<'a, const A: usize, S> {
    setups: &'a [Setup<A>],
    opts: &'a RenderOptions,
    grid: (u32, u32),
    shader: &'a S,
}

/// No triangle.
const NONE: u32 = u32::MAX;

/// A tile's buffers, kept from one tile to the next of a band.
struct Scratch<const A: usize> {
    depth: Vec<f64>,
    owner: Vec<u32>,
    fragments: Vec<Fragment<A>>,
    colours: Vec<[f32; 4]>,
    sample: Vec<[f32; 4]>,
}

impl<const A: usize> Default for Scratch<A> {
    fn default() -> Self {
        Scratch { depth: vec![], owner: vec![], fragments: vec![], colours: vec![], sample: vec![] }
    }
}

impl<const A: usize, S: Shader<A>> Ctx<'_, A, S> {
    /// Tile (tx, ty): its pixels into `rows` (its piece of each row of the
    /// image, `channels` floats a pixel); returns the samples covered.
    fn tile(
        &self,
        (tx, ty): (u32, u32),
        bin: &[u32],
        scratch: &mut Scratch<A>,
        rows: &mut [&mut [f32]],
        channels: usize,
    ) -> u64 {
        let n = self.opts.ssaa;
        let side = TILE * n;
        let (sx0, sy0) = (tx * side, ty * side);
        let (sw, sh) = (side.min(self.grid.0 - sx0), side.min(self.grid.1 - sy0));
        let Scratch { depth, owner, fragments, colours, sample } = scratch;
        depth.clear();
        depth.resize((sw * sh) as usize, f64::INFINITY);
        owner.clear();
        owner.resize((sw * sh) as usize, NONE);
        self.visibility(bin, (sx0, sy0), (sw, sh), depth, owner);
        // shade every covered sample in one call, in sample order; sample positions in
        // output pixels (a power of two's reciprocal divides exactly)
        let inv = 1.0 / f64::from(n);
        let exact = n.is_power_of_two();
        let to_pixels = move |k: u32| {
            let c = f64::from(k) + 0.5;
            if exact { c * inv } else { c / f64::from(n) }
        };
        let at = |x: u32, y: u32| (to_pixels(sx0 + x), to_pixels(sy0 + y));
        fragments.clear();
        fragments.reserve((sw * sh) as usize);
        for y in 0..sh {
            let k = (y * sw) as usize;
            let (owner, depth) = (&owner[k..][..sw as usize], &depth[k..][..sw as usize]);
            if self.opts.interpolation == Interpolation::Perspective && self.opts.derivatives == Derivatives::Analytic {
                // runs of one triangle, their planes evaluated in lanes
                let mut x = 0;
                while x < sw as usize {
                    let o = owner[x];
                    let end = x + owner[x..].iter().take_while(|&&w| w == o).count();
                    if o != NONE {
                        let s = &self.setups[o as usize];
                        let row = Row::new(s, f64::from(sy0 + y) + 0.5);
                        for start in (x..end).step_by(LANES) {
                            let len = LANES.min(end - start);
                            row.run(
                                s,
                                sx0 + start as u32,
                                len,
                                |i, (attrs, ddx, ddy)| {
                                    let x = start + i;
                                    let (px, py) = at(x as u32, y);
                                    Fragment {
                                        x: px,
                                        y: py,
                                        triangle: s.triangle,
                                        front: s.front,
                                        depth: depth[x],
                                        attrs,
                                        ddx,
                                        ddy,
                                    }
                                },
                                fragments,
                            );
                        }
                    }
                    x = end;
                }
                continue;
            }
            for (x, (&o, &z)) in (0..sw).zip(owner.iter().zip(depth)) {
                if o == NONE {
                    continue;
                }
                let s = &self.setups[o as usize];
                fragments.push(self.fragment(s, (sx0 + x, sy0 + y), at(x, y), z));
            }
        }
        // (the shader writes every colour: no need to clear the old ones)
        if colours.len() < fragments.len() {
            colours.resize(fragments.len(), [0.0; 4]);
        }
        let colours = &mut colours[..fragments.len()];
        self.shader.shade(fragments, colours);
        let mut shaded = colours.iter();
        if n == 1 {
            // one sample per pixel: the samples are the pixels (x * 1.0 is x exactly)
            for y in 0..sh {
                let k = (y * sw) as usize;
                let owner = &owner[k..][..sw as usize];
                let background = |x: u32| {
                    let (bx, by) = at(x, y);
                    self.shader.background(bx, by)
                };
                let out = &mut *rows[y as usize];
                if channels == 4 {
                    fill::<4>(out, owner, &mut shaded, background);
                } else {
                    fill::<3>(out, owner, &mut shaded, background);
                }
            }
            return fragments.len() as u64;
        }
        sample.clear();
        for y in 0..sh {
            for x in 0..sw {
                let c = match owner[(y * sw + x) as usize] {
                    NONE => None,
                    _ => shaded.next().copied(),
                };
                sample.push(c.unwrap_or_else(|| {
                    let (bx, by) = at(x, y);
                    self.shader.background(bx, by)
                }));
            }
        }
        // average: pixel (px, py) of the tile is samples [px n, px n + n) x [py n, py n + n)
        let (pw, ph) = (sw / n, sh / n);
        let inv = 1.0 / f64::from(n * n);
        for py in 0..ph {
            for px in 0..pw {
                let mut sum = [0f64; 4];
                for j in 0..n {
                    for i in 0..n {
                        let c = sample[((py * n + j) * sw + px * n + i) as usize];
                        for (s, c) in sum.iter_mut().zip(c) {
                            *s += f64::from(c);
                        }
                    }
                }
                let pixel = sum.map(|s| (s * inv) as f32);
                rows[py as usize][(px as usize) * channels..][..channels].copy_from_slice(&pixel[..channels]);
            }
        }
        fragments.len() as u64
    }

    /// The visibility pass of the tile whose samples start at (sx0, sy0),
    /// `sw x sh` of them: each sample's nearest triangle of `bin` into
    /// `owner` (NONE where none covers it), its depth into `depth`.
    fn visibility(
        &self,
        bin: &[u32],
        (sx0, sy0): (u32, u32),
        (sw, sh): (u32, u32),
        depth: &mut [f64],
        owner: &mut [u32],
    ) {
        for &i in bin {
            let s = &self.setups[i as usize];
            let [x0, y0, x1, y1] = s.bbox;
            let (x0, x1) = (x0.max(sx0), x1.min(sx0 + sw - 1));
            let (y0, y1) = (y0.max(sy0), y1.min(sy0 + sh - 1));
            let step = s.edges.map(|e| e.step_x());
            // a block whose four corner samples all lie inside covers every sample (edge
            // functions are linear): no per-sample test
            let corners = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)];
            let inside = |e: &Edge, &(x, y): &(u32, u32)| e.covers(e.at(centre(x), centre(y)));
            let all = s.edges.iter().all(|e| corners.iter().all(|c| inside(e, c)));
            // and one whose four corners all lie outside one edge covers none
            if s.edges.iter().any(|e| !corners.iter().any(|c| inside(e, c))) {
                continue;
            }
            for y in y0..=y1 {
                let py = f64::from(y) + 0.5;
                let row = s.z[1] * py + s.z[2];
                let at = ((y - sy0) * sw) as usize;
                let span = at + (x0 - sx0) as usize..=at + (x1 - sx0) as usize;
                let (depth, owner) = (&mut depth[span.clone()], &mut owner[span]);
                let zx = s.z[0];
                // strictly nearer: of two at one depth, the first drawn stays (as selects, not branches)
                let owner = &mut owner[..depth.len()];
                if all {
                    for j in 0..depth.len() {
                        // (sample indices are below 2^21; x86 converts i32 to f64 in one instruction, not u32)
                        let z = zx * (f64::from(x0 as i32 + j as i32) + 0.5) + row;
                        let nearer = z < depth[j];
                        depth[j] = if nearer { z } else { depth[j] };
                        owner[j] = if nearer { i } else { owner[j] };
                    }
                    continue;
                }
                // exact integers, stepped along the row
                let mut e = s.edges.map(|e| e.at(centre(x0), centre(y)));
                for j in 0..depth.len() {
                    let inside = s.edges[0].covers(e[0]) & s.edges[1].covers(e[1]) & s.edges[2].covers(e[2]);
                    (e[0], e[1], e[2]) = (e[0] + step[0], e[1] + step[1], e[2] + step[2]);
                    let z = zx * (f64::from(x0 + j as u32) + 0.5) + row;
                    let nearer = inside & (z < depth[j]);
                    depth[j] = if nearer { z } else { depth[j] };
                    owner[j] = if nearer { i } else { owner[j] };
                }
            }
        }
    }

    /// The fragment of `s` at sample (x, y) of the grid, at `at` in output pixels.
    fn fragment(&self, s: &Setup<A>, (x, y): (u32, u32), at: (f64, f64), depth: f64) -> Fragment<A> {
        let (px, py) = (f64::from(x) + 0.5, f64::from(y) + 0.5);
        let (attrs, mut ddx, mut ddy) = interpolate(s, (px, py), self.opts.interpolation);
        if self.opts.derivatives == Derivatives::Quad {
            // the quad's corner sample and its right and lower neighbours
            let (qx, qy) = (f64::from(x & !1) + 0.5, f64::from(y & !1) + 0.5);
            let (a, _, _) = interpolate(s, (qx, qy), self.opts.interpolation);
            let (r, _, _) = interpolate(s, (qx + 1.0, qy), self.opts.interpolation);
            let (d, _, _) = interpolate(s, (qx, qy + 1.0), self.opts.interpolation);
            let dx: [f64; A] = std::array::from_fn(|k| r[k] - a[k]);
            let dy: [f64; A] = std::array::from_fn(|k| d[k] - a[k]);
            // (past the triangle the interpolant may pass behind the eye: keep the analytic ones)
            if dx.iter().chain(&dy).all(|v| v.is_finite()) {
                (ddx, ddy) = (dx, dy);
            }
        }
        Fragment { x: at.0, y: at.1, triangle: s.triangle, front: s.front, depth, attrs, ddx, ddy }
    }
}

/// One row of a tile without supersampling: pixel x gets the next colour of
/// `shaded` where `owner[x]` is a triangle, else `background(x)`.
#[inline]
fn fill<const C: usize>(
    out: &mut [f32],
    owner: &[u32],
    shaded: &mut std::slice::Iter<'_, [f32; 4]>,
    background: impl Fn(u32) -> [f32; 4],
) {
    let (out, _) = out.as_chunks_mut::<C>();
    for (x, (o, &w)) in (0..).zip(out.iter_mut().zip(owner)) {
        let c = match w {
            NONE => background(x),
            _ => *shaded.next().expect("a colour for every fragment"),
        };
        *o = std::array::from_fn(|k| c[k]);
    }
}

/// The terms of [`interpolate`]'s perspective planes that depend on y alone,
/// computed once for a row of samples: the same operations in the same
/// order, so the same bits as evaluating each sample whole.
struct Row<const A: usize> {
    /// y - origin y, q[1] y, and cy[k] y.
    qy: f64,
    ay: [f64; A],
}

impl<const A: usize> Row<A> {
    fn new(s: &Setup<A>, py: f64) -> Row<A> {
        let y = py - s.origin[1];
        Row { qy: s.q[1] * y, ay: std::array::from_fn(|k| s.qa[1][k] * y) }
    }

    /// [`interpolate`]'s perspective case at samples `x0 .. x0 + len` of
    /// this row (`len` at most [`LANES`]), worked out in lanes (the
    /// reciprocals overlap), each sample's result through `make` into `out`.
    #[inline]
    #[allow(clippy::type_complexity)]
    fn run<F>(
        &self,
        s: &Setup<A>,
        x0: u32,
        len: usize,
        make: impl Fn(usize, ([f64; A], [f64; A], [f64; A])) -> F,
        out: &mut Vec<F>,
    ) {
        let q = &s.q;
        let [cx, cy, cc] = &s.qa;
        let x: [f64; LANES] = std::array::from_fn(|i| f64::from(x0 + i as u32) + 0.5 - s.origin[0]);
        let r: [f64; LANES] = std::array::from_fn(|i| 1.0 / (q[0] * x[i] + self.qy + q[2]));
        let v: [[f64; LANES]; A] =
            std::array::from_fn(|k| std::array::from_fn(|i| (cx[k] * x[i] + self.ay[k] + cc[k]) * r[i]));
        for i in 0..len {
            let attrs = std::array::from_fn(|k| s.base[k] + v[k][i]);
            let ddx = std::array::from_fn(|k| (cx[k] - v[k][i] * q[0]) * r[i]);
            let ddy = std::array::from_fn(|k| (cy[k] - v[k][i] * q[1]) * r[i]);
            out.push(make(i, (attrs, ddx, ddy)));
        }
    }
}

/// Samples of a row whose planes [`Row::run`] evaluates together.
const LANES: usize = 16;

/// The attributes of `s` at sample position p and their derivatives along x and y.
#[allow(clippy::type_complexity)]
fn interpolate<const A: usize>(
    s: &Setup<A>,
    (px, py): (f64, f64),
    how: Interpolation,
) -> ([f64; A], [f64; A], [f64; A]) {
    match how {
        Interpolation::Perspective => {
            // q = sum l_i / w_i, p_k = sum l_i (a_ik - b_k) / w_i (planes): a = b + p / q, da = (dp - (a - b) dq) / q
            let (x, y) = (px - s.origin[0], py - s.origin[1]);
            let q = &s.q;
            let r = 1.0 / (q[0] * x + q[1] * y + q[2]);
            let (mut a, mut ax, mut ay) = ([0f64; A], [0f64; A], [0f64; A]);
            let [cx, cy, cc] = &s.qa;
            for k in 0..A {
                let v = (cx[k] * x + cy[k] * y + cc[k]) * r;
                a[k] = s.base[k] + v;
                ax[k] = (cx[k] - v * q[0]) * r;
                ay[k] = (cy[k] - v * q[1]) * r;
            }
            (a, ax, ay)
        }
        Interpolation::Affine => {
            let l = s.l.map(|l| l[0] * px + l[1] * py + l[2]);
            let (lx, ly) = (s.l.map(|l| l[0]), s.l.map(|l| l[1]));
            let f = |c: [f64; 3], k: usize| c[0] * s.attrs[0][k] + c[1] * s.attrs[1][k] + c[2] * s.attrs[2][k];
            (std::array::from_fn(|k| f(l, k)), std::array::from_fn(|k| f(lx, k)), std::array::from_fn(|k| f(ly, k)))
        }
    }
}
