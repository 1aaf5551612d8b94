//! The filters, generic over where texels come from ([`Texels`]: a 2-D
//! texture through its address modes, a cube face that reads its
//! neighbours past its edges, a panorama that wraps and crosses its poles).
//! Every formula is docs/sampling.md's, which follows the Vulkan texture
//! chapter (level of detail, level selection, bilinear weights) and
//! `VK_EXT_texture_filter_anisotropic`.

use super::kernels::{self, ceil, floor};
use super::state::{Filter, MipMode, Rho, Sampler};
use super::texture::Level;

/// Texels of every level, any integer coordinates: the source resolves
/// what lies outside `[0, w) x [0, h)`.
pub(crate) trait Texels {
    /// Width and height of `level`.
    fn size(&self, level: Level) -> (u32, u32);
    /// Texel (x, y) of `level`.
    fn texel(&self, level: Level, x: i64, y: i64) -> [f32; 4];
    /// The 2 x 2 block at (x0, y0): `[t(x0, y0), t(x0 + 1, y0), t(x0, y0 + 1), t(x0 + 1, y0 + 1)]`
    /// (+ 1 saturating).
    #[inline]
    fn quad(&self, level: Level, x0: i64, y0: i64) -> [[f32; 4]; 4] {
        quad_by_texels(self, level, x0, y0)
    }
    /// One probe of `level`: [`probe`], which a source with a faster path overrides (bit for bit).
    #[inline]
    fn probe_level(&self, level: Level, filter: Filter, u: f32, v: f32) -> [f32; 4]
    where
        Self: Sized,
    {
        probe(self, level, filter, u, v)
    }
    /// The anisotropic probes: [`line`], which a source with a faster path overrides (bit for bit).
    #[inline]
    fn probe_line(&self, plan: &Plan, uv: (f32, f32), axis: [f32; 2], n: usize) -> [f32; 4]
    where
        Self: Sized,
    {
        line(self, plan, uv, axis, n)
    }
}

/// The 2 x 2 block read texel by texel: `Texels::quad`'s default, and the
/// fallback of sources whose block leaves the stored plane (saturating: an
/// index from a coordinate past i64's range is i64::MAX, and its neighbour too).
#[inline]
pub(crate) fn quad_by_texels<T: Texels + ?Sized>(t: &T, level: Level, x0: i64, y0: i64) -> [[f32; 4]; 4] {
    let (x1, y1) = (x0.saturating_add(1), y0.saturating_add(1));
    [t.texel(level, x0, y0), t.texel(level, x1, y0), t.texel(level, x0, y1), t.texel(level, x1, y1)]
}

/// The level structure the filters choose from.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Chain {
    /// Mip levels (for rip levels: the longer axis' count).
    pub mip_levels: usize,
    /// Rip levels per axis, when stored.
    pub rip: Option<(usize, usize)>,
    /// Level 0's size, in texels.
    pub w: f32,
    pub h: f32,
}

/// Vulkan's bilinear weights for fractions (a, b), w = ((1-a)(1-b), a(1-b),
/// (1-a)b, ab) for (t00, t10, t01, t11), summed by columns first:
/// (w0 t00 + w2 t01) + (w1 t10 + w3 t11) (what two 256-bit rows add to).
#[inline]
pub(crate) fn lerp2(q: &[[f32; 4]; 4], a: f32, b: f32) -> [f32; 4] {
    let w = [(1.0 - a) * (1.0 - b), a * (1.0 - b), (1.0 - a) * b, a * b];
    let mut out = [0f32; 4];
    for (c, o) in out.iter_mut().enumerate() {
        *o = (w[0] * q[0][c] + w[2] * q[2][c]) + (w[1] * q[1][c] + w[3] * q[3][c]);
    }
    out
}

/// One probe of `level` at normalized (u, v).
#[inline]
pub(crate) fn probe<T: Texels + ?Sized>(t: &T, level: Level, filter: Filter, u: f32, v: f32) -> [f32; 4] {
    let (w, h) = t.size(level);
    let (x, y) = (u * w as f32, v * h as f32);
    match filter {
        Filter::Nearest => t.texel(level, floor(x) as i64, floor(y) as i64),
        Filter::Linear => {
            // (finite: a coordinate whose texel position overflows to infinity has fraction 0, not inf - inf)
            let (x, y) = ((x - 0.5).clamp(-f32::MAX, f32::MAX), (y - 0.5).clamp(-f32::MAX, f32::MAX));
            let (x0, y0) = (floor(x), floor(y));
            lerp2(&t.quad(level, x0 as i64, y0 as i64), x - x0, y - y0)
        }
    }
}

/// Texels per pixel along one screen axis, from that axis' derivative in texels.
#[inline]
pub(crate) fn rho(s: &Sampler, d: [f32; 2]) -> f32 {
    match s.rho {
        // the exact length, rounded once from f64 (glibc's hypotf; inline, where hypot is a libm call)
        Rho::Exact => {
            let (x, y) = (f64::from(d[0]), f64::from(d[1]));
            (x * x + y * y).sqrt() as f32
        }
        Rho::MaxAxis => d[0].abs().max(d[1].abs()),
    }
}

/// lambda_base + bias, clamped to [min_lod, max_lod] (log2 of 0 is -inf, which the clamp takes to min_lod).
#[inline]
pub(crate) fn lambda(s: &Sampler, rho: f32) -> f32 {
    (kernels::log2(rho) + s.lod_bias).clamp(s.min_lod, s.max_lod)
}

/// The isotropic level of detail, log2 of the longer rho, biased and
/// clamped: [`kernels::iso_lambda`] of the derivatives in level-0 texels.
#[inline]
pub(crate) fn lambda_iso(s: &Sampler, chain: &Chain, dx: [f32; 2], dy: [f32; 2]) -> f32 {
    let (tx, ty) = (texels(chain, dx), texels(chain, dy));
    kernels::iso_lambda(s.rho, [tx[0], tx[1], ty[0], ty[1]], s.lod_bias, s.min_lod, s.max_lod)
}

/// The levels lambda selects among `count`: (finer, coarser, weight of the coarser).
#[inline]
pub(crate) fn select(s: &Sampler, lambda: f32, count: usize) -> (usize, usize, f32) {
    let q = (count - 1) as f32;
    let d = lambda.clamp(0.0, q);
    match s.mip {
        MipMode::None => (0, 0, 0.0),
        MipMode::Nearest => {
            let l = (ceil(d + 0.5) - 1.0).max(0.0) as usize;
            (l, l, 0.0)
        }
        MipMode::Linear => {
            let hi = floor(d);
            let lo = (hi + 1.0).min(q);
            (hi as usize, lo as usize, d - hi)
        }
    }
}

#[inline]
pub(crate) fn mix(a: [f32; 4], b: [f32; 4], t: f32) -> [f32; 4] {
    let mut o = [0f32; 4];
    for c in 0..4 {
        o[c] = (1.0 - t) * a[c] + t * b[c];
    }
    o
}

/// What one (tri)linear lookup at a level of detail reads: the filter, the
/// finer and coarser mip levels and the coarser's weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Plan {
    pub filter: Filter,
    pub hi: Level,
    pub lo: Level,
    pub delta: f32,
}

impl Plan {
    /// The mag or min filter by lambda's sign, the levels [`select`]ed.
    #[inline]
    pub fn new(s: &Sampler, chain: &Chain, lambda: f32) -> Plan {
        let filter = if lambda <= 0.0 { s.mag } else { s.min };
        let (hi, lo, delta) = select(s, lambda, chain.mip_levels);
        Plan { filter, hi: Level::mip(hi), lo: Level::mip(lo), delta }
    }

    /// Whether the coarser level is read and blended in.
    #[inline]
    pub fn blends(&self) -> bool {
        !(self.delta == 0.0 || self.hi == self.lo)
    }

    /// The lookup at (u, v).
    #[inline(always)]
    pub fn at<T: Texels>(&self, t: &T, u: f32, v: f32) -> [f32; 4] {
        let a = t.probe_level(self.hi, self.filter, u, v);
        if !self.blends() {
            return a;
        }
        mix(a, t.probe_level(self.lo, self.filter, u, v), self.delta)
    }
}

/// One (tri)linear lookup at `lambda`: the mag or min filter by its sign,
/// the finer and coarser levels blended.
#[inline(always)]
pub(crate) fn isotropic<T: Texels>(t: &T, chain: &Chain, s: &Sampler, u: f32, v: f32, lambda: f32) -> [f32; 4] {
    Plan::new(s, chain, lambda).at(t, u, v)
}

/// The anisotropic probes of `plan` at offsets i / (N + 1) - 1/2 of `axis`,
/// i = 1..N, summed in that order from zero.
#[inline(always)]
pub(crate) fn line<T: Texels>(t: &T, plan: &Plan, (u, v): (f32, f32), axis: [f32; 2], n: usize) -> [f32; 4] {
    let mut sum = [0f32; 4];
    for i in 1..=n {
        let off = i as f32 / (n + 1) as f32 - 0.5;
        let p = plan.at(t, off * axis[0] + u, off * axis[1] + v);
        for c in 0..4 {
            sum[c] += p[c];
        }
    }
    sum
}

/// The anisotropic lookup: N trilinear probes along the longer derivative
/// at offsets i / (N + 1) - 1/2 of it, i = 1..N, at lambda = log2(Pmax / N),
/// averaged. Footprints minified along neither axis are one isotropic lookup.
#[inline(always)]
pub(crate) fn aniso<T: Texels>(
    t: &T,
    chain: &Chain,
    s: &Sampler,
    (u, v): (f32, f32),
    dx: [f32; 2],
    dy: [f32; 2],
) -> [f32; 4] {
    Probes::aniso(chain, s, dx, dy).at(t, (u, v))
}

/// The lookups an isotropic or anisotropic footprint makes, worked out from
/// the derivatives before any texel is read (a batch works out several
/// queries' before reading, so that no read waits on its log2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Probes {
    pub plan: Plan,
    /// The longer derivative, and the number of probes along it (1: one lookup at the centre).
    pub axis: [f32; 2],
    pub n: usize,
}

impl Probes {
    /// [`isotropic`] at lambda of the longer rho.
    #[inline(always)]
    pub fn isotropic(chain: &Chain, s: &Sampler, dx: [f32; 2], dy: [f32; 2]) -> Probes {
        let l = lambda_iso(s, chain, dx, dy);
        Probes { plan: Plan::new(s, chain, l), axis: [0.0; 2], n: 1 }
    }

    /// [`aniso`]'s probes.
    #[inline(always)]
    pub fn aniso(chain: &Chain, s: &Sampler, dx: [f32; 2], dy: [f32; 2]) -> Probes {
        let (plan, n, along_x) = aniso_plan(chain, s, texels(chain, dx), texels(chain, dy));
        Probes {
            plan,
            axis: if n == 1 {
                [0.0; 2]
            } else if along_x {
                dx
            } else {
                dy
            },
            n,
        }
    }

    /// The lookups at (u, v), averaged.
    #[inline(always)]
    pub fn at<T: Texels>(&self, t: &T, (u, v): (f32, f32)) -> [f32; 4] {
        if self.n == 1 {
            return self.plan.at(t, u, v);
        }
        let sum = t.probe_line(&self.plan, (u, v), self.axis, self.n);
        let k = 1.0 / self.n as f32;
        sum.map(|x| x * k)
    }
}

/// [`aniso`]'s plan from the derivatives in level-0 texels: N probes at
/// lambda = log2(Pmax / N) (Pmax / 1 = Pmax), and whether they run along dx (else dy).
#[inline(always)]
pub(crate) fn aniso_plan(chain: &Chain, s: &Sampler, tx: [f32; 2], ty: [f32; 2]) -> (Plan, usize, bool) {
    let (px, py) = (rho(s, tx), rho(s, ty));
    let (pmax, pmin) = (px.max(py), px.min(py));
    let n = probe_count(s, pmax, pmin);
    (Plan::new(s, chain, lambda(s, pmax / n as f32)), n, px >= py)
}

/// N = min(ceil(Pmax / Pmin), floor(max_anisotropy)), 1 when nothing is minified.
#[inline]
pub(crate) fn probe_count(s: &Sampler, pmax: f32, pmin: f32) -> usize {
    if pmax <= 1.0 {
        return 1;
    }
    let cap = floor(s.max_anisotropy).max(1.0);
    let ratio = if pmin > 0.0 { ceil(pmax / pmin) } else { cap };
    ratio.min(cap).max(1.0) as usize
}

#[inline]
fn texels(chain: &Chain, d: [f32; 2]) -> [f32; 2] {
    [d[0] * chain.w, d[1] * chain.h]
}

/// The rip lookup: lambda_u = log2(max |du|) and lambda_v = log2(max |dv|)
/// (in texels, over both screen axes), each clamped and selected like a mip
/// level, the four nearest rip levels blended bilinearly.
#[inline(always)]
pub(crate) fn rip<T: Texels>(
    t: &T,
    chain: &Chain,
    s: &Sampler,
    (u, v): (f32, f32),
    dx: [f32; 2],
    dy: [f32; 2],
) -> [f32; 4] {
    let (xc, yc) = chain.rip.unwrap_or((chain.mip_levels, chain.mip_levels));
    let (tx, ty) = (texels(chain, dx), texels(chain, dy));
    let lu = lambda(s, tx[0].abs().max(ty[0].abs()));
    let lv = lambda(s, tx[1].abs().max(ty[1].abs()));
    let filter = if lu.max(lv) <= 0.0 { s.mag } else { s.min };
    let (i0, i1, du) = select(s, lu, xc);
    let (j0, j1, dv) = select(s, lv, yc);
    let at = |x, y| t.probe_level(Level { x, y }, filter, u, v);
    let top = if du == 0.0 || i0 == i1 { at(i0, j0) } else { mix(at(i0, j0), at(i1, j0), du) };
    if dv == 0.0 || j0 == j1 {
        return top;
    }
    let bottom = if du == 0.0 || i0 == i1 { at(i0, j1) } else { mix(at(i0, j1), at(i1, j1), du) };
    mix(top, bottom, dv)
}

/// Standard deviation of the pixel's Gaussian, in pixels: that of a box one pixel wide (1 / sqrt 12),
/// so that the EWA measures what a box footprint does, to second order.
const PIXEL_VARIANCE: f64 = 1.0 / 12.0;
/// The reconstruction Gaussian's variance, in texels of the level read: a tent's (1/6), what bilinear has.
const TEXEL_VARIANCE: f64 = 1.0 / 6.0;
/// The EWA reads the level where the minor axis' standard deviation is this many texels.
const MINOR_TEXELS: f64 = 2.0;
/// Texels beyond this Mahalanobis distance squared (3 sigma) have weight below 1.1 % and are skipped.
const CUTOFF: f64 = 9.0;

/// Heckbert's EWA with a Gaussian: the pixel's box footprint as a Gaussian
/// of the same variance, mapped to the texture by the derivatives (covariance
/// (dx dx^T + dy dy^T) / 12), eccentricity limited to `max_anisotropy` by
/// widening the minor axis, convolved with a reconstruction Gaussian, and
/// summed exactly over every texel within 3 sigma of the level (two levels
/// blended) where the minor axis spans `MINOR_TEXELS`. In f64: it is the reference.
pub(crate) fn ewa<T: Texels>(
    t: &T,
    chain: &Chain,
    s: &Sampler,
    (u, v): (f64, f64),
    dx: [f32; 2],
    dy: [f32; 2],
) -> [f32; 4] {
    let (w, h) = (chain.w as f64, chain.h as f64);
    let (ux, vx, uy, vy) = (dx[0] as f64 * w, dx[1] as f64 * h, dy[0] as f64 * w, dy[1] as f64 * h);
    // covariance in level-0 texels
    let (mut a, mut b, mut c) = (
        (ux * ux + uy * uy) * PIXEL_VARIANCE,
        (ux * vx + uy * vy) * PIXEL_VARIANCE,
        (vx * vx + vy * vy) * PIXEL_VARIANCE,
    );
    let (major, minor, e2) = eigen(a, b, c);
    let cap = (s.max_anisotropy as f64).powi(2);
    let minor = if minor * cap < major {
        // widen along the minor axis e2 until major / minor = cap
        let grow = major / cap - minor;
        a += grow * e2.0 * e2.0;
        b += grow * e2.0 * e2.1;
        c += grow * e2.1 * e2.1;
        major / cap
    } else {
        minor
    };
    let l = ((minor.sqrt() / MINOR_TEXELS).log2() as f32 + s.lod_bias).clamp(s.min_lod, s.max_lod);
    let (hi, lo, delta) = select(s, if l.is_nan() { 0.0 } else { l }, chain.mip_levels);
    let at = |level: usize| ewa_level(t, Level::mip(level), chain, (u, v), (a, b, c));
    let p = at(hi);
    if delta == 0.0 || hi == lo {
        return p.map(|x| x as f32);
    }
    let q = at(lo);
    let d = delta as f64;
    std::array::from_fn(|k| ((1.0 - d) * p[k] + d * q[k]) as f32)
}

/// Eigenvalues (larger, smaller) of [[a, b], [b, c]] and the smaller's unit eigenvector.
fn eigen(a: f64, b: f64, c: f64) -> (f64, f64, (f64, f64)) {
    let mean = 0.5 * (a + c);
    let r = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = (mean + r, (mean - r).max(0.0));
    // (b, l2 - a) is an eigenvector of l2 unless b = 0, when an axis is
    let v = if b.abs() > 1e-300 {
        (b, l2 - a)
    } else if a <= c {
        (1.0, 0.0)
    } else {
        (0.0, 1.0)
    };
    let n = v.0.hypot(v.1);
    (l1, l2, (v.0 / n, v.1 / n))
}

fn ewa_level<T: Texels>(t: &T, level: Level, chain: &Chain, (u, v): (f64, f64), cov: (f64, f64, f64)) -> [f64; 4] {
    let (lw, lh) = t.size(level);
    let (sx, sy) = (lw as f64 / chain.w as f64, lh as f64 / chain.h as f64);
    // covariance in this level's texels, plus reconstruction
    let a = cov.0 * sx * sx + TEXEL_VARIANCE;
    let b = cov.1 * sx * sy;
    let c = cov.2 * sy * sy + TEXEL_VARIANCE;
    let det = a * c - b * b;
    let (ia, ib, ic) = (c / det, -b / det, a / det);
    let (cx, cy) = (u * lw as f64, v * lh as f64);
    // the 3-sigma box, no wider than the level twice over (beyond that every texel repeats or is border)
    let rx = (CUTOFF * a).sqrt().min(2.0 * lw as f64 + 2.0);
    let ry = (CUTOFF * c).sqrt().min(2.0 * lh as f64 + 2.0);
    let (x0, x1) = ((cx - rx - 0.5).ceil() as i64, (cx + rx - 0.5).floor() as i64);
    let (y0, y1) = ((cy - ry - 0.5).ceil() as i64, (cy + ry - 0.5).floor() as i64);
    let mut sum = [0f64; 4];
    let mut total = 0f64;
    for y in y0..=y1 {
        let dy = y as f64 + 0.5 - cy;
        for x in x0..=x1 {
            let dx = x as f64 + 0.5 - cx;
            let q = ia * dx * dx + 2.0 * ib * dx * dy + ic * dy * dy;
            if q >= CUTOFF {
                continue;
            }
            let wgt = (-0.5 * q).exp();
            let p = t.texel(level, x, y);
            for k in 0..4 {
                sum[k] += wgt * p[k] as f64;
            }
            total += wgt;
        }
    }
    if total > 0.0 {
        sum.map(|x| x / total)
    } else {
        t.texel(level, cx.floor() as i64, cy.floor() as i64).map(f64::from)
    }
}
