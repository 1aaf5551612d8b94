//! An f64 scalar reference of the 2-D sampling equations, written from the
//! Vulkan texture chapter ("Texel Filtering", "Level-of-Detail Operation",
//! "Image Level(s) Selection", "Wrapping Operation", "Texel Coordinate
//! Systems"), `VK_EXT_texture_filter_anisotropic` and the EWA contract of
//! the sampler (docs/texture-mapping.md §6). It shares no code with
//! `texforge::sample`: it builds its own premultiplied f64 levels from the
//! `Image`s of a chain, addresses texels by the spec's formulas and filters
//! in f64, as slowly and plainly as the equations read.
//!
//! Besides the value, a lookup records whether it lies within a tolerance of
//! a discontinuity (a nearest-texel edge, a nearest-level switch, the
//! magnification / minification switch, a step of the anisotropic probe
//! count): there f32 rounding in the library may legitimately pick the
//! other side, so comparisons skip (and count) those queries.

#![allow(dead_code)]

use texforge::image::{AlphaMode, Image, Levels};
use texforge::sample::{Address, Filter, Footprint, MipMode, Rho, Sampler};

/// One level: premultiplied RGBA in f64, row 0 at the top.
#[derive(Debug, Clone)]
pub struct RefLevel {
    pub w: usize,
    pub h: usize,
    pub t: Vec<[f64; 4]>,
}

impl RefLevel {
    /// The contract's channel mapping: 1 channel (r, r, r, 1), gray + alpha (l, l, l, a),
    /// RG data (r, g, 0, 1), RGB (r, g, b, 1), RGBA; straight alpha multiplied in.
    pub fn of(image: &Image) -> RefLevel {
        let c = image.channels();
        let mut t = Vec::with_capacity(image.texel_count());
        for y in 0..image.height() {
            for x in 0..image.width() {
                let p: Vec<f64> = image.texel(x, y).iter().map(|&v| f64::from(v)).collect();
                let alpha_channel = image.alpha != AlphaMode::None;
                let mut rgba = match c {
                    1 => [p[0], p[0], p[0], 1.0],
                    2 if alpha_channel => [p[0], p[0], p[0], p[1]],
                    2 => [p[0], p[1], 0.0, 1.0],
                    3 => [p[0], p[1], p[2], 1.0],
                    _ => [p[0], p[1], p[2], p[3]],
                };
                if alpha_channel && image.alpha == AlphaMode::Straight {
                    let a = rgba[3];
                    rgba[0] *= a;
                    rgba[1] *= a;
                    rgba[2] *= a;
                }
                t.push(rgba);
            }
        }
        RefLevel { w: image.width() as usize, h: image.height() as usize, t }
    }
}

/// A texture: mip levels, or a grid of rip levels `grid[j * xc + i]`.
#[derive(Debug, Clone)]
pub struct RefTexture {
    pub levels: Vec<RefLevel>,
    pub rip: Option<(usize, usize)>,
}

impl RefTexture {
    /// A mip chain (or one level), largest first.
    pub fn mips(chain: &[Image]) -> RefTexture {
        RefTexture { levels: chain.iter().map(RefLevel::of).collect(), rip: None }
    }

    /// Rip levels as `mip::build_rip_levels` returns them.
    pub fn rips(levels: &Levels<Image>) -> RefTexture {
        match levels {
            Levels::Rip { x_count, y_count, levels } => {
                RefTexture { levels: levels.iter().map(RefLevel::of).collect(), rip: Some((*x_count, *y_count)) }
            }
            Levels::Mip(l) => RefTexture::mips(l),
            Levels::Singular(i) => RefTexture::mips(std::slice::from_ref(i)),
        }
    }

    pub fn w(&self) -> usize {
        self.levels[0].w
    }
    pub fn h(&self) -> usize {
        self.levels[0].h
    }

    /// Number of mip levels: the chain's, or for rip levels the longer axis' count.
    pub fn mip_count(&self) -> usize {
        match self.rip {
            Some((xc, yc)) => xc.max(yc),
            None => self.levels.len(),
        }
    }

    /// Rip level (i, j), each index clamped into what is stored; mip level l is (l, l).
    pub fn level(&self, i: usize, j: usize) -> &RefLevel {
        match self.rip {
            Some((xc, yc)) => &self.levels[j.min(yc - 1) * xc + i.min(xc - 1)],
            None => &self.levels[i.max(j).min(self.levels.len() - 1)],
        }
    }
}

/// What a lookup met on its way: the discontinuities it came close to.
#[derive(Debug, Clone, Copy, Default)]
pub struct Trace {
    /// Within tolerance of a point where the result jumps.
    pub fragile: bool,
    /// Which point (the last met): "texel edge", "level switch", "mag/min", "N step".
    pub why: &'static str,
    /// Levels of detail computed (isotropic lambda, aniso lambda, rip lambda_u), for tests that look.
    pub lambda: f64,
    /// Anisotropic probe count.
    pub n: usize,
    /// An EWA level whose 3-sigma box is wider than twice the level plus 2 texels along an
    /// axis: there the library cuts its window (footprint.rs, `ewa_level`) while the contract's
    /// 3-sigma sum goes on, which changes the weights of repeated texels and of the border.
    pub ewa_wide: bool,
}

/// Tolerance on the level of detail (f32 log2 and f32 derivative products differ from f64 by ~1e-6).
const LAMBDA_TOL: f64 = 1e-4;
/// Base tolerance at a nearest-texel edge, in texels of the level read.
const TEXEL_TOL: f64 = 1e-4;

/// The sampler's border colour, premultiplied: u's if u has one, else v's, else transparent black
/// (one colour per sampler, as `VkSamplerCreateInfo::borderColor`).
pub fn border_colour(s: &Sampler) -> [f64; 4] {
    let c = match (s.address_u, s.address_v) {
        (Address::Border(b), _) | (_, Address::Border(b)) => b.rgba(),
        _ => [0.0; 4],
    };
    let a = f64::from(c[3]);
    [f64::from(c[0]) * a, f64::from(c[1]) * a, f64::from(c[2]) * a, a]
}

/// The spec's wrapping operation on one integer texel coordinate: Some(index) or None (border).
pub fn wrap_index(mode: Address, i: i64, size: usize) -> Option<usize> {
    let n = size as i64;
    // Vulkan: mirror(a) = a if a >= 0, else -(1 + a)
    let mirror = |a: i64| if a >= 0 { a } else { -(1 + a) };
    let j = match mode {
        Address::Wrap => ((i % n) + n) % n,
        Address::Mirror => {
            let m = ((i % (2 * n)) + 2 * n) % (2 * n);
            (n - 1) - mirror(m - n)
        }
        Address::Clamp => i.max(0).min(n - 1),
        Address::Border(_) => {
            if i < 0 || i >= n {
                return None;
            }
            i
        }
    };
    Some(j as usize)
}

/// Texel (i, j) of a level through the sampler's address modes.
pub fn fetch(level: &RefLevel, s: &Sampler, i: i64, j: i64) -> [f64; 4] {
    match (wrap_index(s.address_u, i, level.w), wrap_index(s.address_v, j, level.h)) {
        (Some(x), Some(y)) => level.t[y * level.w + x],
        _ => border_colour(s),
    }
}

/// The f32 error of a probe position the library computes, in texels of a `size`-texel axis:
/// its coordinate is reduced to about [-1, 2] and offset by up to `offset` (normalized) in f32.
fn position_tol(size: usize, offset: f64) -> f64 {
    TEXEL_TOL + 4.0 * f64::from(f32::EPSILON) * (2.0 + offset.abs()) * size as f64
}

/// One probe of a level at normalized (u, v): nearest = the texel containing (u w, v h),
/// linear = Vulkan's 2 x 2 weights around (u w - 1/2, v h - 1/2). `offset` is the largest
/// normalized offset of this probe from the lookup's centre (for the nearest-edge tolerance).
pub fn probe(level: &RefLevel, s: &Sampler, filter: Filter, u: f64, v: f64, offset: f64, tr: &mut Trace) -> [f64; 4] {
    let x = u * level.w as f64;
    let y = v * level.h as f64;
    match filter {
        Filter::Nearest => {
            let (i, j) = (x.floor(), y.floor());
            // an edge matters when the texels on both sides differ in what they read
            let near = |c: f64, ci: f64, size: usize, mode: Address| {
                let tol = position_tol(size, offset);
                let (lo, hi) = (c - ci, ci + 1.0 - c);
                (lo < tol && wrap_index(mode, ci as i64 - 1, size) != wrap_index(mode, ci as i64, size))
                    || (hi < tol && wrap_index(mode, ci as i64 + 1, size) != wrap_index(mode, ci as i64, size))
            };
            if near(x, i, level.w, s.address_u) || near(y, j, level.h, s.address_v) {
                tr.fragile = true;
                tr.why = "texel edge";
            }
            fetch(level, s, i as i64, j as i64)
        }
        Filter::Linear => {
            let (xs, ys) = (x - 0.5, y - 0.5);
            let (i0, j0) = (xs.floor(), ys.floor());
            let (alpha, beta) = (xs - i0, ys - j0);
            let (i0, j0) = (i0 as i64, j0 as i64);
            let t00 = fetch(level, s, i0, j0);
            let t10 = fetch(level, s, i0 + 1, j0);
            let t01 = fetch(level, s, i0, j0 + 1);
            let t11 = fetch(level, s, i0 + 1, j0 + 1);
            std::array::from_fn(|c| {
                (1.0 - alpha) * (1.0 - beta) * t00[c]
                    + alpha * (1.0 - beta) * t10[c]
                    + (1.0 - alpha) * beta * t01[c]
                    + alpha * beta * t11[c]
            })
        }
    }
}

/// rho of one screen axis from that axis' derivative in texels.
pub fn rho(s: &Sampler, du: f64, dv: f64) -> f64 {
    match s.rho {
        Rho::Exact => (du * du + dv * dv).sqrt(),
        Rho::MaxAxis => du.abs().max(dv.abs()),
    }
}

/// lambda = clamp(log2(rho) + bias, min_lod, max_lod).
pub fn lambda_of(s: &Sampler, rho: f64) -> f64 {
    lambda_pinned(s, rho).0
}

/// lambda, and whether the clamp set it: then it is exactly a sampler constant, the same in
/// f32 and f64, and no rounding can move it across a switch.
pub fn lambda_pinned(s: &Sampler, rho: f64) -> (f64, bool) {
    let l = rho.log2() + f64::from(s.lod_bias);
    let (lo, hi) = (f64::from(s.min_lod), f64::from(s.max_lod));
    if l <= lo {
        (lo, true)
    } else if l >= hi {
        (hi, true)
    } else {
        (l, false)
    }
}

/// The isotropic level of detail of derivatives (normalized units) on a `w x h` level 0.
pub fn lambda_iso(s: &Sampler, w: usize, h: usize, dx: [f64; 2], dy: [f64; 2]) -> f64 {
    let (w, h) = (w as f64, h as f64);
    let rx = rho(s, dx[0] * w, dx[1] * h);
    let ry = rho(s, dy[0] * w, dy[1] * h);
    lambda_of(s, rx.max(ry))
}

/// Level selection among `count` levels: (level, weight) pairs. Vulkan: d = clamp(lambda, 0, q);
/// nearest: ceil(d + 1/2) - 1; linear: floor(d) and min(floor(d) + 1, q), blended by frac(d).
pub fn levels(s: &Sampler, (lambda, pinned): (f64, bool), count: usize, tr: &mut Trace) -> Vec<(usize, f64)> {
    let q = (count - 1) as f64;
    let d = if lambda < 0.0 {
        0.0
    } else if lambda > q {
        q
    } else {
        lambda
    };
    match s.mip {
        MipMode::None => vec![(0, 1.0)],
        MipMode::Nearest => {
            let l = ((d + 0.5).ceil() - 1.0).max(0.0);
            // the switch from level k to k + 1 lies at d = k + 1/2
            if q > 0.0 && (d - d.floor() - 0.5).abs() < LAMBDA_TOL && lambda < q + 0.5 && !pinned {
                tr.fragile = true;
                tr.why = "level switch";
            }
            vec![(l as usize, 1.0)]
        }
        MipMode::Linear => {
            let lo = d.floor();
            let hi = (lo + 1.0).min(q);
            let f = d - lo;
            if f == 0.0 || lo == hi { vec![(lo as usize, 1.0)] } else { vec![(lo as usize, 1.0 - f), (hi as usize, f)] }
        }
    }
}

/// The filter lambda chooses: magnification at lambda <= 0.
fn filter_for(s: &Sampler, (lambda, pinned): (f64, bool), tr: &mut Trace) -> Filter {
    if s.mag != s.min && lambda.abs() < LAMBDA_TOL && !pinned {
        tr.fragile = true;
        tr.why = "mag/min";
    }
    if lambda <= 0.0 { s.mag } else { s.min }
}

/// One isotropic (tri)linear lookup at a given lambda.
pub fn isotropic(
    t: &RefTexture,
    s: &Sampler,
    u: f64,
    v: f64,
    (lambda, pinned): (f64, bool),
    offset: f64,
    tr: &mut Trace,
) -> [f64; 4] {
    let filter = filter_for(s, (lambda, pinned), tr);
    let mut out = [0.0; 4];
    for (l, wgt) in levels(s, (lambda, pinned), t.mip_count(), tr) {
        let p = probe(t.level(l, l), s, filter, u, v, offset, tr);
        for c in 0..4 {
            out[c] += wgt * p[c];
        }
    }
    out
}

/// VK_EXT_texture_filter_anisotropic: Px, Py; N = min(ceil(Pmax / Pmin), floor(maxAniso))
/// (1 when Pmax <= 1, nothing minified); lambda = log2(Pmax / N) (+ bias, clamped); N
/// trilinear probes at u + (i / (N + 1) - 1/2) du_major, i = 1..N, averaged.
pub fn aniso(t: &RefTexture, s: &Sampler, uv: [f64; 2], dx: [f64; 2], dy: [f64; 2], tr: &mut Trace) -> [f64; 4] {
    let (w, h) = (t.w() as f64, t.h() as f64);
    let px = rho(s, dx[0] * w, dx[1] * h);
    let py = rho(s, dy[0] * w, dy[1] * h);
    let pmax = px.max(py);
    let pmin = px.min(py);
    let cap = f64::from(s.max_anisotropy).floor().max(1.0);
    if (pmax - 1.0).abs() < LAMBDA_TOL * pmax.max(1.0) {
        tr.fragile = true; // N jumps from 1 at Pmax = 1
        tr.why = "N step";
    }
    let n = if pmax <= 1.0 {
        1.0
    } else if pmin == 0.0 {
        cap
    } else {
        let r = pmax / pmin;
        // N steps where r crosses an integer below the cap
        let k = r.round();
        if k < cap && (r - k).abs() < LAMBDA_TOL * r {
            tr.fragile = true;
            tr.why = "N step";
        }
        r.ceil().min(cap).max(1.0)
    };
    tr.n = n as usize;
    if n == 1.0 {
        let l = lambda_pinned(s, pmax);
        tr.lambda = l.0;
        return isotropic(t, s, uv[0], uv[1], l, 0.0, tr);
    }
    let l = lambda_pinned(s, pmax / n);
    tr.lambda = l.0;
    let major = if px >= py { dx } else { dy };
    let reach = major[0].abs().max(major[1].abs());
    let mut out = [0.0; 4];
    for i in 1..=n as usize {
        let k = i as f64 / (n + 1.0) - 0.5;
        let p = isotropic(t, s, uv[0] + k * major[0], uv[1] + k * major[1], l, reach, tr);
        for c in 0..4 {
            out[c] += p[c] / n;
        }
    }
    out
}

/// Rip levels: lambda_u = log2(max(|du/dx|, |du/dy|) w), lambda_v from dv and h, each with bias
/// and clamp, each selecting among its axis' levels; the (up to) four levels blended.
pub fn rip(t: &RefTexture, s: &Sampler, uv: [f64; 2], dx: [f64; 2], dy: [f64; 2], tr: &mut Trace) -> [f64; 4] {
    let (xc, yc) = t.rip.unwrap_or((t.mip_count(), t.mip_count()));
    let lu = lambda_pinned(s, (dx[0] * t.w() as f64).abs().max((dy[0] * t.w() as f64).abs()));
    let lv = lambda_pinned(s, (dx[1] * t.h() as f64).abs().max((dy[1] * t.h() as f64).abs()));
    tr.lambda = lu.0;
    let filter = filter_for(s, if lu.0 >= lv.0 { lu } else { lv }, tr);
    let mut out = [0.0; 4];
    for (i, wu) in levels(s, lu, xc, tr) {
        for (j, wv) in levels(s, lv, yc, tr) {
            let p = probe(t.level(i, j), s, filter, uv[0], uv[1], 0.0, tr);
            for c in 0..4 {
                out[c] += wu * wv * p[c];
            }
        }
    }
    out
}

/// Symmetric 2 x 2 [[a, b], [b, c]]: eigenvalues (larger, smaller) and a unit eigenvector of the smaller.
fn sym_eigen(a: f64, b: f64, c: f64) -> (f64, f64, [f64; 2]) {
    let tr = a + c;
    let det = a * c - b * b;
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let big = tr / 2.0 + disc;
    let small = (tr / 2.0 - disc).max(0.0);
    // the rows of (A - big I) are orthogonal to the larger's eigenvector, so parallel to the
    // smaller's: take the longer row (both vanish only when A is a multiple of I, where any
    // vector is an eigenvector)
    let r1 = [a - big, b];
    let r2 = [b, c - big];
    let r = if r1[0].hypot(r1[1]) >= r2[0].hypot(r2[1]) { r1 } else { r2 };
    let len = r[0].hypot(r[1]);
    let e = if len > 0.0 { [r[0] / len, r[1] / len] } else { [1.0, 0.0] };
    (big, small, e)
}

/// EWA per the sampler's contract: the pixel box as a Gaussian of variance 1/12 px^2 mapped by
/// the Jacobian (covariance (dx dx^T + dy dy^T) / 12 in level-0 texels), the minor variance
/// raised to major / max_anisotropy^2 if it is smaller, lambda = log2(sigma_minor / 2) (+ bias,
/// clamped), level(s) selected as usual; at each level the covariance in its texels plus 1/6
/// texel^2 (reconstruction), weights exp(-q / 2) for every texel centre with q < 9, normalized.
pub fn ewa(t: &RefTexture, s: &Sampler, uv: [f64; 2], dx: [f64; 2], dy: [f64; 2], tr: &mut Trace) -> [f64; 4] {
    let (w, h) = (t.w() as f64, t.h() as f64);
    let j = [[dx[0] * w, dy[0] * w], [dx[1] * h, dy[1] * h]];
    let mut a = (j[0][0] * j[0][0] + j[0][1] * j[0][1]) / 12.0;
    let mut b = (j[0][0] * j[1][0] + j[0][1] * j[1][1]) / 12.0;
    let mut c = (j[1][0] * j[1][0] + j[1][1] * j[1][1]) / 12.0;
    let (big, small, e) = sym_eigen(a, b, c);
    let cap2 = f64::from(s.max_anisotropy) * f64::from(s.max_anisotropy);
    let minor = if small < big / cap2 {
        let add = big / cap2 - small;
        a += add * e[0] * e[0];
        b += add * e[0] * e[1];
        c += add * e[1] * e[1];
        big / cap2
    } else {
        small
    };
    let mut l = lambda_pinned(s, minor.sqrt() / 2.0);
    if l.0.is_nan() {
        l = (0.0, true);
    }
    tr.lambda = l.0;
    let mut out = [0.0; 4];
    for (lv, wgt) in levels(s, l, t.mip_count(), tr) {
        let p = ewa_level(t.level(lv, lv), s, uv, (w, h), (a, b, c), tr);
        for k in 0..4 {
            out[k] += wgt * p[k];
        }
    }
    out
}

fn ewa_level(
    level: &RefLevel,
    s: &Sampler,
    uv: [f64; 2],
    (w, h): (f64, f64),
    (a, b, c): (f64, f64, f64),
    tr: &mut Trace,
) -> [f64; 4] {
    let (sx, sy) = (level.w as f64 / w, level.h as f64 / h);
    let a = a * sx * sx + 1.0 / 6.0;
    let b = b * sx * sy;
    let c = c * sy * sy + 1.0 / 6.0;
    let det = a * c - b * b;
    let (cx, cy) = (uv[0] * level.w as f64, uv[1] * level.h as f64);
    // the ellipse q = 9 lies within |x| <= 3 sqrt(a), |y| <= 3 sqrt(c)
    let (rx, ry) = (3.0 * a.sqrt(), 3.0 * c.sqrt());
    if rx > 2.0 * level.w as f64 + 2.0 || ry > 2.0 * level.h as f64 + 2.0 {
        tr.ewa_wide = true;
    }
    let (x0, x1) = ((cx - rx - 1.0).floor() as i64, (cx + rx + 1.0).ceil() as i64);
    let (y0, y1) = ((cy - ry - 1.0).floor() as i64, (cy + ry + 1.0).ceil() as i64);
    assert!(
        ((x1 - x0 + 1) as f64) * ((y1 - y0 + 1) as f64) < 4e6,
        "reference EWA window too large for a test: {}x{}",
        x1 - x0 + 1,
        y1 - y0 + 1
    );
    let mut sum = [0.0; 4];
    let mut total = 0.0;
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (ex, ey) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
            // q = d^T Sigma^-1 d with Sigma^-1 = [[c, -b], [-b, a]] / det
            let q = (c * ex * ex - 2.0 * b * ex * ey + a * ey * ey) / det;
            if q < 9.0 {
                let wgt = (-q / 2.0).exp();
                let p = fetch(level, s, x, y);
                for k in 0..4 {
                    sum[k] += wgt * p[k];
                }
                total += wgt;
            }
        }
    }
    sum.map(|v| v / total)
}

/// The number of texels the reference EWA would visit (for tests that keep their cost bounded).
pub fn ewa_window(t: &RefTexture, s: &Sampler, dx: [f64; 2], dy: [f64; 2]) -> f64 {
    let mut tr = Trace::default();
    let (w, h) = (t.w() as f64, t.h() as f64);
    // the widest case: the finer level selected, covariance unwidened plus the cap's share
    let big = ((dx[0] * w).powi(2) + (dy[0] * w).powi(2) + (dx[1] * h).powi(2) + (dy[1] * h).powi(2)) / 12.0;
    let l = ewa_lambda(t, s, dx, dy);
    let lv = levels(s, (l, true), t.mip_count(), &mut tr)[0].0;
    let level = t.level(lv, lv);
    let scale = (level.w as f64 / w).max(level.h as f64 / h);
    let r = 3.0 * (big * scale * scale + 1.0 / 6.0).sqrt() + 2.0;
    4.0 * r * r
}

/// The EWA's lambda alone.
pub fn ewa_lambda(t: &RefTexture, s: &Sampler, dx: [f64; 2], dy: [f64; 2]) -> f64 {
    let (w, h) = (t.w() as f64, t.h() as f64);
    let a = ((dx[0] * w).powi(2) + (dy[0] * w).powi(2)) / 12.0;
    let b = (dx[0] * w * dx[1] * h + dy[0] * w * dy[1] * h) / 12.0;
    let c = ((dx[1] * h).powi(2) + (dy[1] * h).powi(2)) / 12.0;
    let (big, small, _) = sym_eigen(a, b, c);
    let cap2 = f64::from(s.max_anisotropy).powi(2);
    let l = lambda_of(s, small.max(big / cap2).sqrt() / 2.0);
    if l.is_nan() { 0.0 } else { l }
}

/// The full lookup: non-finite input reads the border colour; otherwise the footprint filter.
pub fn sample(t: &RefTexture, s: &Sampler, uv: [f64; 2], dx: [f64; 2], dy: [f64; 2]) -> ([f64; 4], Trace) {
    let mut tr = Trace::default();
    if !uv.iter().chain(&dx).chain(&dy).all(|v| v.is_finite()) {
        return (border_colour(s), tr);
    }
    let out = match s.footprint {
        Footprint::Isotropic => {
            let (w, h) = (t.w() as f64, t.h() as f64);
            let l = lambda_pinned(s, rho(s, dx[0] * w, dx[1] * h).max(rho(s, dy[0] * w, dy[1] * h)));
            tr.lambda = l.0;
            isotropic(t, s, uv[0], uv[1], l, 0.0, &mut tr)
        }
        Footprint::Aniso => aniso(t, s, uv, dx, dy, &mut tr),
        Footprint::Rip => rip(t, s, uv, dx, dy, &mut tr),
        Footprint::Ewa => ewa(t, s, uv, dx, dy, &mut tr),
    };
    (out, tr)
}

/// f32 derivatives as the library gets them, widened.
pub fn wide(d: [f32; 2]) -> [f64; 2] {
    [f64::from(d[0]), f64::from(d[1])]
}
