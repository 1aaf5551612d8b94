//! The sampler's hot paths for 2-D levels stored as RGBA f32 rows: exact
//! `floor` without a libm call, address modes as types (no per-texel match),
//! the 2 x 2 bilinear block with one bounds check, the anisotropic probe
//! loop, `log2`, and batches of isotropic and anisotropic lookups eight at
//! a time (docs/sampling.md, "Batches"). One file per CPU extension, reached only through [`Kernels`],
//! which a [`CpuExtensions`] chooses once per batch. Every extension gives
//! the portable bits: the same IEEE operations in the same order, no FMA.

#[cfg(target_arch = "x86_64")]
mod avx2;
mod portable;

use super::footprint::{self, Chain};
use super::lookup::Query;
use super::state::{MipMode, Rho, Sampler};
use crate::filter::Address;
use crate::simd::CpuExtensions;

pub(crate) type Texel = [f32; 4];

/// `x.floor()`, exactly (signed zeros and NaN included): on the x86-64
/// baseline `f32::floor` is a libm call, SSE4.1's `roundss` being optional.
#[inline(always)]
pub(crate) fn floor(x: f32) -> f32 {
    // |x| >= 2^23 is integral already (or infinite, or NaN)
    // |x| >= 2^23 is integral already (or infinite, or NaN); below, truncation stepped down
    // where it rounded up (selects, not branches: the sign of x is anyone's guess)
    let t = (x as i32 as f32).copysign(x);
    let f = t - if t > x { 1.0 } else { 0.0 };
    if x.abs() < 8_388_608.0 { f } else { x }
}

/// `x.ceil()`, exactly: ceil(x) = -floor(-x), signed zeros included.
#[inline(always)]
pub(crate) fn ceil(x: f32) -> f32 {
    -floor(-x)
}

/// `x.floor()` of an f64, exactly.
#[inline(always)]
pub(crate) fn floor64(x: f64) -> f64 {
    let t = (x as i64 as f64).copysign(x);
    let f = t - if t > x { 1.0 } else { 0.0 };
    if x.abs() < 4_503_599_627_370_496.0 { f } else { x }
}

/// `log2(x)` for `x >= 0` (0 gives -inf, +inf itself), to about 1e-7
/// absolute and exact at powers of two: the exponent plus
/// 2 atanh(s) / ln 2 of the mantissa `m` in [1/sqrt 2, sqrt 2), s = (m - 1)
/// / (m + 1), by its series to s^11. Written out rather than `f32::log2` (a
/// libm call) so that eight lanes compute the same bits as one.
#[inline(always)]
pub(crate) fn log2(x: f32) -> f32 {
    if x == 0.0 {
        return f32::NEG_INFINITY;
    }
    if x.is_nan() || x == f32::INFINITY {
        return x;
    }
    // subnormals scaled into the normal range, exactly
    let (x, e0) = if x < f32::MIN_POSITIVE { (x * 8_388_608.0, -23) } else { (x, 0) };
    let bits = x.to_bits();
    let e = (bits >> 23) as i32 - 127 + e0;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let (m, e) = if m > std::f32::consts::SQRT_2 { (m * 0.5, e + 1) } else { (m, e) };
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let p = ((((z * LOG2_C[4] + LOG2_C[3]) * z + LOG2_C[2]) * z + LOG2_C[1]) * z + LOG2_C[0]) * z + 1.0;
    e as f32 + s * p * LOG2_SCALE
}

/// 1/3, 1/5, 1/7, 1/9, 1/11: atanh's series in s^2.
pub(crate) const LOG2_C: [f32; 5] = [1.0 / 3.0, 0.2, 1.0 / 7.0, 1.0 / 9.0, 1.0 / 11.0];
/// 2 / ln 2.
pub(crate) const LOG2_SCALE: f32 = 2.0 * std::f32::consts::LOG2_E;

/// The isotropic level of detail from the derivatives in level-0 texels
/// `d = [du/dx, dv/dx, du/dy, dv/dy]`: `Rho::Exact` takes half the log2 of
/// the longer squared length (rho^2 = max(du/dx^2 + dv/dx^2, du/dy^2 +
/// dv/dy^2), no square root), `Rho::MaxAxis` the log2 of the largest |d|;
/// plus the bias, clamped to [min, max] (docs/sampling.md).
#[inline(always)]
pub(crate) fn iso_lambda(rho: Rho, d: [f32; 4], bias: f32, min: f32, max: f32) -> f32 {
    let base = match rho {
        Rho::Exact => 0.5 * log2((d[0] * d[0] + d[1] * d[1]).max(d[2] * d[2] + d[3] * d[3])),
        Rho::MaxAxis => log2(d[0].abs().max(d[1].abs()).max(d[2].abs().max(d[3].abs()))),
    };
    (base + bias).clamp(min, max)
}

/// One level of a 2-D texture: `w x h` texels, row-major, row 0 at the top.
#[derive(Debug, Clone, Copy)]
pub(crate) struct View<'a> {
    pub texels: &'a [Texel],
    pub w: u32,
    pub h: u32,
}

/// An address mode as a type, so that a batch resolves texel indices without
/// a match per texel: `map` is `Address::map`.
pub(crate) trait Axis: Copy {
    /// `Address::Wrap` (whose reduction needs no reach).
    const WRAP: bool = false;
    /// `Address::Clamp`.
    const CLAMP: bool = false;
    /// The texel index `i` reads on an axis of `n` texels; `None`: the border colour.
    fn map(self, i: i64, n: u32) -> Option<usize>;
    /// `lookup::reduce`: the coordinate less whole periods.
    fn reduce<K: Kernels>(self, t: f64, reach: f64) -> f64;
}

/// `Address::Wrap`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct WrapAxis;
/// `Address::Clamp`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ClampAxis;
/// Any address mode, matched per texel.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AnyAxis(pub Address);

impl Axis for WrapAxis {
    const WRAP: bool = true;
    #[inline(always)]
    fn map(self, i: i64, n: u32) -> Option<usize> {
        let n = i64::from(n);
        // one period out (a block across the edge) without a division
        Some(if (0..n).contains(&i) {
            i
        } else if (-n..0).contains(&i) {
            i + n
        } else if (n..2 * n).contains(&i) {
            i - n
        } else {
            i.rem_euclid(n)
        } as usize)
    }
    #[inline(always)]
    fn reduce<K: Kernels>(self, t: f64, _: f64) -> f64 {
        t - K::floor64(t)
    }
}

impl Axis for ClampAxis {
    const CLAMP: bool = true;
    #[inline(always)]
    fn map(self, i: i64, n: u32) -> Option<usize> {
        Some(i.clamp(0, i64::from(n) - 1) as usize)
    }
    #[inline(always)]
    fn reduce<K: Kernels>(self, t: f64, reach: f64) -> f64 {
        reduce_edge::<K>(t, reach)
    }
}

impl Axis for AnyAxis {
    #[inline(always)]
    fn map(self, i: i64, n: u32) -> Option<usize> {
        self.0.map(i, n as usize)
    }
    #[inline(always)]
    fn reduce<K: Kernels>(self, t: f64, reach: f64) -> f64 {
        match self.0 {
            Address::Wrap => t - K::floor64(t),
            Address::Mirror => t - 2.0 * K::floor64(0.5 * t),
            Address::Clamp | Address::Border(_) => reduce_edge::<K>(t, reach),
        }
    }
}

/// A clamp or border coordinate moved by whole units into about
/// `[-reach, 1 + reach]`: beyond the edge the value is constant, and whole
/// units keep the point's place on every level's texel grid (lookup::reduce).
#[inline(always)]
fn reduce_edge<K: Kernels>(t: f64, reach: f64) -> f64 {
    if t < -reach {
        t - K::floor64(t + reach)
    } else if t > 1.0 + reach {
        t + K::floor64(1.0 + reach - t)
    } else {
        t
    }
}

/// A level read through a pair of address modes, the border colour where they give none.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Addressed<'a, U, V> {
    pub level: View<'a>,
    pub u: U,
    pub v: V,
    pub border: &'a Texel,
}

impl<U: Axis, V: Axis> Addressed<'_, U, V> {
    /// Texel (x, y), any integers.
    #[inline(always)]
    pub fn texel(&self, x: i64, y: i64) -> Texel {
        let l = self.level;
        match (self.u.map(x, l.w), self.v.map(y, l.h)) {
            (Some(x), Some(y)) => l.texels[y * l.w as usize + x],
            _ => *self.border,
        }
    }

    /// The 2 x 2 block at (x0, y0) as its two rows, `[[t00, t10], [t01, t11]]`: one
    /// bounds check inside the level, the address modes only at its edges.
    #[inline(always)]
    pub fn block(&self, x0: i64, y0: i64) -> Block<'_> {
        let l = self.level;
        if x0 >= 0 && y0 >= 0 && x0 < i64::from(l.w) - 1 && y0 < i64::from(l.h) - 1 {
            let k = y0 as usize * l.w as usize + x0 as usize;
            let w = l.w as usize;
            let row = |k: usize| l.texels.get(k..).and_then(<[Texel]>::first_chunk::<2>);
            if let (Some(r0), Some(r1)) = (row(k), row(k + w)) {
                return Block::Inside(r0, r1);
            }
        }
        // each column and row mapped once
        let (x1, y1) = (x0.saturating_add(1), y0.saturating_add(1));
        let (xa, xb) = (self.u.map(x0, l.w), self.u.map(x1, l.w));
        let (ya, yb) = (self.v.map(y0, l.h), self.v.map(y1, l.h));
        let at = |x: Option<usize>, y: Option<usize>| match (x, y) {
            (Some(x), Some(y)) => l.texels[y * l.w as usize + x],
            _ => *self.border,
        };
        Block::Edge([at(xa, ya), at(xb, ya)], [at(xa, yb), at(xb, yb)])
    }
}

/// A 2 x 2 block's rows: in the level's storage, or gathered through the address modes.
pub(crate) enum Block<'a> {
    Inside(&'a [Texel; 2], &'a [Texel; 2]),
    Edge([Texel; 2], [Texel; 2]),
}

/// The levels of one isotropic lookup in a batch: the finer level, and the
/// coarser with its weight when the two are blended.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Levels<'a, U, V> {
    pub hi: Addressed<'a, U, V>,
    pub lo: Option<(Addressed<'a, U, V>, f32)>,
}

/// The level-of-detail rules of a batch of isotropic lookups.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Lod {
    pub rho: Rho,
    pub bias: f32,
    pub min: f32,
    pub max: f32,
    /// `MipMode::Linear` (two levels blended), else `MipMode::Nearest`.
    pub linear: bool,
}

/// What a batch of isotropic lookups with the linear filter shares (the
/// footprint `Isotropic` with `mag = min = Linear`, on mip levels): the
/// levels ([`Iso::levels`]), the level-of-detail rules (`None`:
/// `MipMode::None`, level 0 only), level 0's size (derivatives to texels),
/// and the anisotropy cap (the clamp modes' reach, `lookup::reduce`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Iso<'a, U, V> {
    pub levels: &'a [View<'a>],
    pub u: U,
    pub v: V,
    pub border: &'a Texel,
    pub lod: Option<Lod>,
    pub scale: [f32; 2],
    pub max_anisotropy: f32,
}

impl<'a, U: Axis, V: Axis> Iso<'a, U, V> {
    /// `levels` when the lanes can take them: at most 32, every level `w * h`
    /// texels, level l max(1, w >> l) x max(1, h >> l) (computed in lanes),
    /// sizes below 2^24 (exact as f32) and level 0 below 2^29 texels (offsets
    /// in f32 as i32).
    pub fn levels(levels: &'a [View<'a>]) -> Option<&'a [View<'a>]> {
        let (w, h) = (levels.first()?.w, levels[0].h);
        let rules = levels.iter().enumerate().all(|(l, v)| {
            let l = l as u32;
            v.texels.len() == v.w as usize * v.h as usize
                && (v.w, v.h) == (w.checked_shr(l).unwrap_or(0).max(1), h.checked_shr(l).unwrap_or(0).max(1))
        });
        let fits = levels.len() <= 32 && w <= 1 << 24 && h <= 1 << 24 && u64::from(w) * u64::from(h) < 1 << 29;
        (rules && fits).then_some(levels)
    }

    #[inline(always)]
    pub fn level(&self, l: usize) -> Addressed<'_, U, V> {
        Addressed { level: self.levels[l], u: self.u, v: self.v, border: self.border }
    }
}

impl MipMode {
    /// How a batch of isotropic lookups chooses levels.
    pub(crate) fn lod(self, rho: Rho, bias: f32, min: f32, max: f32) -> Option<Lod> {
        (self != MipMode::None).then_some(Lod { rho, bias, min, max, linear: self == MipMode::Linear })
    }
}

/// Eight isotropic lookups as lanes: (u, v) reduced, and the derivatives in
/// level-0 texels `[du/dx, dv/dx, du/dy, dv/dy]` (`iso_lambda`'s `d`).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct IsoLanes {
    pub u: [f32; 8],
    pub v: [f32; 8],
    pub d: [[f32; 8]; 4],
}

/// The kernels of one CPU extension. Only [`kernels`] makes one, after the
/// CPU has been asked, so holding one is the proof that its code may run.
pub(crate) trait Kernels: Copy {
    /// [`floor`] (SSE4.1's `roundss` where the extension has it).
    fn floor(x: f32) -> f32;
    /// [`floor64`] (`roundsd` where the extension has it).
    fn floor64(x: f64) -> f64;

    /// Vulkan's bilinear weights for fractions (a, b) applied to the block
    /// in its order: (1-a)(1-b) t00 + a(1-b) t10 + (1-a)b t01 + ab t11 (`footprint::lerp2`).
    fn weigh(r0: &[Texel; 2], r1: &[Texel; 2], a: f32, b: f32) -> Texel;

    /// The anisotropic loop, linear filter: the sum over i = 1..=n, in order
    /// from 0, of the (tri)linear probe at (u, v) + (i / (n + 1) - 1/2) axis.
    fn line<U: Axis, V: Axis>(levels: &Levels<'_, U, V>, uv: (f32, f32), axis: [f32; 2], n: usize) -> Texel;

    /// Every query's isotropic lookup ([`iso_lane`] of its [`iso_prepare`]d
    /// lane; the border colour where refused) into `out`; the count refused.
    fn iso_batch<U: Axis, V: Axis>(p: &Iso<'_, U, V>, queries: &[Query], out: &mut [Texel]) -> u64;

    /// `footprint::aniso_plan` of eight prepared lanes (`iso_prepare`) into `plans`.
    fn aniso_plans(s: &Sampler, chain: &Chain, lanes: &IsoLanes, plans: &mut AnisoPlans);

    /// Every query's nearest texel of level 0 ([`nearest`] of its
    /// [`iso_prepare`]d coordinates; the border colour where refused) into
    /// `out`; the count refused. The sampler's nearest filter without mip
    /// levels: what point sampling is.
    fn nearest_batch<U: Axis, V: Axis>(p: &Iso<'_, U, V>, queries: &[Query], out: &mut [Texel]) -> u64;
}

/// Eight anisotropic lookups' plans by lane: N, the finer and coarser
/// levels and the coarser's weight, and the lanes whose probes run along dx.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct AnisoPlans {
    pub n: [u32; 8],
    pub hi: [u32; 8],
    pub lo: [u32; 8],
    pub delta: [f32; 8],
    pub along_x: u32,
}

/// Up to eight queries as lanes: (u, v) reduced by the address modes (in
/// f64, then f32) and the derivatives in level-0 texels; a refused query
/// (anything not finite) is a lane of zeros, its bit set in the result.
#[inline(always)]
pub(crate) fn iso_prepare<U: Axis, V: Axis, K: Kernels>(p: &Iso<'_, U, V>, qs: &[Query], lanes: &mut IsoLanes) -> u32 {
    let mut refused = 0;
    for (j, q) in qs.iter().enumerate() {
        let Query { uv, duv_dx: dx, duv_dy: dy } = *q;
        let finite = uv[0].is_finite() && uv[1].is_finite() && dx.iter().chain(&dy).all(|d| d.is_finite());
        if !finite {
            refused |= 1 << j;
            (lanes.u[j], lanes.v[j]) = (0.0, 0.0);
            for d in &mut lanes.d {
                d[j] = 0.0;
            }
            continue;
        }
        let reach = 2.0
            + 4.0
                * f64::from(p.max_anisotropy)
                * f64::from(dx[0].abs().max(dx[1].abs()) + dy[0].abs().max(dy[1].abs()));
        lanes.u[j] = p.u.reduce::<K>(uv[0], reach) as f32;
        lanes.v[j] = p.v.reduce::<K>(uv[1], reach) as f32;
        lanes.d[0][j] = dx[0] * p.scale[0];
        lanes.d[1][j] = dx[1] * p.scale[1];
        lanes.d[2][j] = dy[0] * p.scale[0];
        lanes.d[3][j] = dy[1] * p.scale[1];
    }
    refused
}

/// One isotropic lookup of a batch: lambda by [`iso_lambda`], the levels by
/// `footprint::select`, the bilinear probe of each, blended.
#[inline(always)]
pub(crate) fn iso_lane<U: Axis, V: Axis, K: Kernels>(p: &Iso<'_, U, V>, u: f32, v: f32, d: [f32; 4]) -> Texel {
    let (hi, lo, delta) = match p.lod {
        None => (0, 0, 0.0),
        Some(lod) => {
            let lambda = iso_lambda(lod.rho, d, lod.bias, lod.min, lod.max);
            let q = (p.levels.len() - 1) as f32;
            let d = lambda.clamp(0.0, q);
            if lod.linear {
                let hi = K::floor(d);
                (hi as usize, (hi + 1.0).min(q) as usize, d - hi)
            } else {
                let l = (ceil(d + 0.5) - 1.0).max(0.0) as usize;
                (l, l, 0.0)
            }
        }
    };
    let a = bilinear::<U, V, K>(&p.level(hi), u, v);
    if delta == 0.0 || hi == lo { a } else { mix(a, bilinear::<U, V, K>(&p.level(lo), u, v), delta) }
}

/// The portable batches: eight queries prepared at a time ([`iso_prepare`]),
/// then `lookup(lanes, j)` of each lane (the border colour where refused)
/// into `out`; the count refused.
#[inline(always)]
fn lane_by_lane<U: Axis, V: Axis>(
    p: &Iso<'_, U, V>,
    queries: &[Query],
    out: &mut [Texel],
    lookup: impl Fn(&IsoLanes, usize) -> Texel,
) -> u64 {
    let mut lanes = IsoLanes::default();
    let mut refused_all = 0;
    for (qs, os) in queries.chunks(8).zip(out.chunks_mut(8)) {
        let refused = iso_prepare::<U, V, Portable>(p, qs, &mut lanes);
        for (j, o) in os.iter_mut().enumerate() {
            *o = if refused & (1 << j) != 0 { *p.border } else { lookup(&lanes, j) };
        }
        refused_all += u64::from(refused.count_ones());
    }
    refused_all
}

/// Portable code only.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Portable;

impl Kernels for Portable {
    #[inline(always)]
    fn floor(x: f32) -> f32 {
        floor(x)
    }
    #[inline(always)]
    fn floor64(x: f64) -> f64 {
        floor64(x)
    }
    #[inline(always)]
    fn weigh(r0: &[Texel; 2], r1: &[Texel; 2], a: f32, b: f32) -> Texel {
        portable::weigh(r0, r1, a, b)
    }
    #[inline(always)]
    fn line<U: Axis, V: Axis>(levels: &Levels<'_, U, V>, uv: (f32, f32), axis: [f32; 2], n: usize) -> Texel {
        portable::line::<U, V, Portable>(levels, uv, axis, n)
    }
    #[inline(always)]
    fn iso_batch<U: Axis, V: Axis>(p: &Iso<'_, U, V>, queries: &[Query], out: &mut [Texel]) -> u64 {
        lane_by_lane(p, queries, out, |lanes, j| {
            let d = [lanes.d[0][j], lanes.d[1][j], lanes.d[2][j], lanes.d[3][j]];
            iso_lane::<U, V, Portable>(p, lanes.u[j], lanes.v[j], d)
        })
    }
    #[inline(always)]
    fn aniso_plans(s: &Sampler, chain: &Chain, lanes: &IsoLanes, plans: &mut AnisoPlans) {
        plans.along_x = 0;
        for j in 0..8 {
            let d = |k: usize| lanes.d[k][j];
            let (plan, n, along_x) = footprint::aniso_plan(chain, s, [d(0), d(1)], [d(2), d(3)]);
            (plans.n[j], plans.hi[j], plans.lo[j], plans.delta[j]) =
                (n as u32, plan.hi.x as u32, plan.lo.x as u32, plan.delta);
            plans.along_x |= u32::from(along_x) << j;
        }
    }
    #[inline(always)]
    fn nearest_batch<U: Axis, V: Axis>(p: &Iso<'_, U, V>, queries: &[Query], out: &mut [Texel]) -> u64 {
        lane_by_lane(p, queries, out, |lanes, j| nearest::<U, V, Portable>(&p.level(0), lanes.u[j], lanes.v[j]))
    }
}

/// AVX2 kernels; exists only where the CPU has AVX2.
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx2(());

#[cfg(target_arch = "x86_64")]
impl Kernels for Avx2 {
    #[inline(always)]
    fn floor(x: f32) -> f32 {
        // SAFETY: an `Avx2` exists only where the CPU has AVX2 (`kernels`).
        unsafe { avx2::floor(x) }
    }
    #[inline(always)]
    fn floor64(x: f64) -> f64 {
        // SAFETY: as above.
        unsafe { avx2::floor64(x) }
    }
    #[inline(always)]
    fn weigh(r0: &[Texel; 2], r1: &[Texel; 2], a: f32, b: f32) -> Texel {
        // SAFETY: an `Avx2` exists only where the CPU has AVX2 (`kernels`).
        unsafe { avx2::weigh(r0, r1, a, b) }
    }
    #[inline(always)]
    fn line<U: Axis, V: Axis>(levels: &Levels<'_, U, V>, uv: (f32, f32), axis: [f32; 2], n: usize) -> Texel {
        // SAFETY: as above.
        unsafe { avx2::line(levels, uv, axis, n) }
    }
    #[inline(always)]
    fn iso_batch<U: Axis, V: Axis>(p: &Iso<'_, U, V>, queries: &[Query], out: &mut [Texel]) -> u64 {
        // SAFETY: as above.
        unsafe { avx2::iso_batch(p, queries, out) }
    }
    #[inline(always)]
    fn aniso_plans(s: &Sampler, chain: &Chain, lanes: &IsoLanes, plans: &mut AnisoPlans) {
        // SAFETY: as above.
        unsafe { avx2::aniso_plans(s, chain, lanes, plans) }
    }
    #[inline(always)]
    fn nearest_batch<U: Axis, V: Axis>(p: &Iso<'_, U, V>, queries: &[Query], out: &mut [Texel]) -> u64 {
        // SAFETY: as above.
        unsafe { avx2::nearest_batch(p, queries, out) }
    }
}

/// The kernels `cpu` chooses, as a value to dispatch on once.
pub(crate) enum Chosen {
    Portable(Portable),
    #[cfg(target_arch = "x86_64")]
    Avx2(Avx2),
}

#[inline]
pub(crate) fn kernels(cpu: CpuExtensions) -> Chosen {
    #[cfg(target_arch = "x86_64")]
    if cpu.avx2() {
        return Chosen::Avx2(Avx2(()));
    }
    let _ = cpu; // (only read on x86_64)
    Chosen::Portable(Portable)
}

/// The nearest texel at normalized (u, v): `footprint::probe`'s nearest.
#[inline(always)]
pub(crate) fn nearest<U: Axis, V: Axis, K: Kernels>(t: &Addressed<'_, U, V>, u: f32, v: f32) -> Texel {
    let (x, y) = (u * t.level.w as f32, v * t.level.h as f32);
    t.texel(K::floor(x) as i64, K::floor(y) as i64)
}

/// The bilinear probe at normalized (u, v): `footprint::probe`'s linear.
#[inline(always)]
pub(crate) fn bilinear<U: Axis, V: Axis, K: Kernels>(t: &Addressed<'_, U, V>, u: f32, v: f32) -> Texel {
    let (x, y) = (u * t.level.w as f32, v * t.level.h as f32);
    let (x, y) = ((x - 0.5).clamp(-f32::MAX, f32::MAX), (y - 0.5).clamp(-f32::MAX, f32::MAX));
    let (x0, y0) = (K::floor(x), K::floor(y));
    match t.block(x0 as i64, y0 as i64) {
        Block::Inside(r0, r1) => K::weigh(r0, r1, x - x0, y - y0),
        Block::Edge(r0, r1) => K::weigh(&r0, &r1, x - x0, y - y0),
    }
}

/// `footprint::mix`: (1 - t) a + t b.
#[inline(always)]
pub(crate) fn mix(a: Texel, b: Texel, t: f32) -> Texel {
    let mut o = [0f32; 4];
    for c in 0..4 {
        o[c] = (1.0 - t) * a[c] + t * b[c];
    }
    o
}

/// The (tri)linear probe of `levels` at (u, v).
#[inline(always)]
pub(crate) fn trilinear<U: Axis, V: Axis, K: Kernels>(levels: &Levels<'_, U, V>, u: f32, v: f32) -> Texel {
    let a = bilinear::<U, V, K>(&levels.hi, u, v);
    match &levels.lo {
        None => a,
        Some((lo, delta)) => mix(a, bilinear::<U, V, K>(lo, u, v), *delta),
    }
}

#[cfg(test)]
mod tests;
