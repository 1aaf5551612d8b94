//! Lookups: a [`SampledTexture`] bound to a [`Sampler`], checked once,
//! taking coordinates and their screen derivatives.

use super::footprint::{self, Chain, Plan, Probes, Texels};
use super::kernels::{self, Addressed, AnyAxis, Axis, Block, Chosen, ClampAxis, Iso, Kernels, Levels, View, WrapAxis};
use super::state::{Filter, Footprint, MipMode, Sampler};
use super::texture::{Kind, Level, SampledTexture};
use crate::error::{Error, Result};
use crate::filter::Address;

/// Lookups made and refused: what a renderer reports after a frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Every lookup, refused ones included.
    pub samples: u64,
    /// Lookups refused: coordinates or derivatives NaN or infinite (they
    /// read the border colour, zero without a border mode, and no texel), a
    /// zero direction, or a direction lookup on a 2-D texture (zero).
    pub nonfinite: u64,
}

/// One 2-D lookup: normalized coordinates (f64, so that a coordinate far
/// from the origin keeps its texel grid) and their derivatives along the
/// screen's x and y, in the same units per pixel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C)]
pub struct Query {
    pub uv: [f64; 2],
    pub duv_dx: [f32; 2],
    pub duv_dy: [f32; 2],
}

/// One direction lookup (cube maps, panoramas): a direction (any length but
/// zero) and its derivatives along the screen's x and y.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DirQuery {
    pub dir: [f32; 3],
    pub ddir_dx: [f32; 3],
    pub ddir_dy: [f32; 3],
}

/// A texture bound to a sampler state. Cheap to make: one per thread.
#[derive(Debug, Clone)]
pub struct Lookup<'a> {
    pub(crate) texture: &'a SampledTexture,
    pub(crate) sampler: Sampler,
    pub(crate) chain: Chain,
    /// The sampler's one border colour (u's, else v's), premultiplied; zero without a border axis.
    pub(crate) border: [f32; 4],
    pub(crate) stats: Stats,
}

impl SampledTexture {
    /// Bind `sampler` to this texture for lookups.
    ///
    /// # Errors
    /// As [`Sampler::check`]; [`Error::Parameter`] `footprint` when the rip
    /// footprint meets a texture without rip levels.
    pub fn lookup(&self, sampler: &Sampler) -> Result<Lookup<'_>> {
        sampler.check()?;
        if sampler.footprint == Footprint::Rip && self.rip_levels().is_none() {
            return Err(Error::parameter(
                "footprint",
                "a texture with rip levels for the rip footprint (SampledTexture::with_rips)",
                "rip",
            ));
        }
        // u's border colour where u has one, else v's: Vulkan has one colour per sampler
        let border =
            [sampler.address_u, sampler.address_v].into_iter().find_map(Address::border).map_or([0.0; 4], |b| {
                let [r, g, b, a] = b.rgba();
                [r * a, g * a, b * a, a]
            });
        let chain = Chain {
            mip_levels: self.mip_levels(),
            rip: self.rip_levels(),
            w: self.width() as f32,
            h: self.height() as f32,
        };
        Ok(Lookup { texture: self, sampler: *sampler, chain, border, stats: Stats::default() })
    }
}

/// A 2-D texture's texels through the sampler's address modes (as types,
/// chosen once per batch), read by kernels `K`.
pub(crate) struct PlaneTexels<'a, U, V, K> {
    texture: &'a SampledTexture,
    address_u: U,
    address_v: V,
    border: [f32; 4],
    kernels: K,
    /// Mip levels `0..cached` resolved once for a batch (none for a single lookup or rip levels).
    views: [View<'a>; 32],
    cached: usize,
}

impl<'a, U: Axis, V: Axis, K> PlaneTexels<'a, U, V, K> {
    /// The texels of `texture`; `batch` resolves the mip levels up front.
    #[inline(always)]
    fn new(
        texture: &'a SampledTexture,
        (address_u, address_v): (U, V),
        border: [f32; 4],
        kernels: K,
        batch: bool,
    ) -> Self {
        let view = |level: Level| {
            let p = texture.plane(level, 0);
            View { texels: &p.texels, w: p.w, h: p.h }
        };
        let mut views = [view(Level::mip(0)); 32];
        let cached = if batch && texture.rip_levels().is_none() { texture.mip_levels().min(32) } else { 0 };
        for (l, v) in views.iter_mut().enumerate().take(cached).skip(1) {
            *v = view(Level::mip(l));
        }
        PlaneTexels { texture, address_u, address_v, border, kernels, views, cached }
    }

    #[inline(always)]
    fn at(&self, level: Level) -> Addressed<'_, U, V> {
        let level = if level.x == level.y && level.x < self.cached {
            self.views[level.x]
        } else {
            let p = self.texture.plane(level, 0);
            View { texels: &p.texels, w: p.w, h: p.h }
        };
        Addressed { level, u: self.address_u, v: self.address_v, border: &self.border }
    }
}

impl<U: Axis, V: Axis, K: Kernels> Texels for PlaneTexels<'_, U, V, K> {
    #[inline]
    fn size(&self, level: Level) -> (u32, u32) {
        let p = self.texture.plane(level, 0);
        (p.w, p.h)
    }

    #[inline]
    fn texel(&self, level: Level, x: i64, y: i64) -> [f32; 4] {
        let p = self.texture.plane(level, 0);
        match (self.address_u.map(x, p.w), self.address_v.map(y, p.h)) {
            (Some(x), Some(y)) => p.at(x, y),
            _ => self.border,
        }
    }

    #[inline]
    fn quad(&self, level: Level, x0: i64, y0: i64) -> [[f32; 4]; 4] {
        match self.at(level).block(x0, y0) {
            Block::Inside(r0, r1) => [r0[0], r0[1], r1[0], r1[1]],
            Block::Edge(r0, r1) => [r0[0], r0[1], r1[0], r1[1]],
        }
    }

    #[inline(always)]
    fn probe_level(&self, level: Level, filter: Filter, u: f32, v: f32) -> [f32; 4] {
        let _ = self.kernels;
        match filter {
            Filter::Nearest => kernels::nearest::<U, V, K>(&self.at(level), u, v),
            Filter::Linear => kernels::bilinear::<U, V, K>(&self.at(level), u, v),
        }
    }

    #[inline(always)]
    fn probe_line(&self, plan: &Plan, uv: (f32, f32), axis: [f32; 2], n: usize) -> [f32; 4] {
        if plan.filter == Filter::Nearest {
            return footprint::line(self, plan, uv, axis, n);
        }
        let levels = Levels { hi: self.at(plan.hi), lo: plan.blends().then(|| (self.at(plan.lo), plan.delta)) };
        K::line(&levels, uv, axis, n)
    }
}

/// `t` reduced by whole periods of `address` in f64, so that the f32 work
/// after it keeps the texel grid: wrap by 1, mirror by 2; clamp and border,
/// whose value is constant beyond the edge, by whole units into about
/// `[-reach, 1 + reach]` (whole units keep the point's phase on every level's
/// texel grid, which the EWA's weights depend on).
#[inline]
pub(crate) fn reduce(t: f64, address: Address, reach: f64) -> f64 {
    match address {
        Address::Wrap => t - kernels::floor64(t),
        Address::Mirror => t - 2.0 * kernels::floor64(0.5 * t),
        Address::Clamp | Address::Border(_) if t < -reach => t - kernels::floor64(t + reach),
        Address::Clamp | Address::Border(_) if t > 1.0 + reach => t + kernels::floor64(1.0 + reach - t),
        Address::Clamp | Address::Border(_) => t,
    }
}

#[inline]
fn finite2(a: [f32; 2]) -> bool {
    a[0].is_finite() && a[1].is_finite()
}

impl Lookup<'_> {
    /// The sampler state bound.
    #[must_use]
    pub fn sampler(&self) -> &Sampler {
        &self.sampler
    }

    /// Lookups so far.
    #[must_use]
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// The level of detail an isotropic lookup uses for these derivatives:
    /// log2(max(rho_x, rho_y)) in level-0 texels, plus the bias, clamped to
    /// [min_lod, max_lod].
    #[must_use]
    pub fn lambda(&self, duv_dx: [f32; 2], duv_dy: [f32; 2]) -> f32 {
        footprint::lambda_iso(&self.sampler, &self.chain, duv_dx, duv_dy)
    }

    /// The filtered, premultiplied RGBA at `uv` of a 2-D texture.
    ///
    /// A direction texture (cube, panorama) is read through its level 0 face
    /// 0 as a plain image; use [`sample_dir`](Self::sample_dir) for those.
    pub fn sample(&mut self, uv: [f64; 2], duv_dx: [f32; 2], duv_dy: [f32; 2]) -> [f32; 4] {
        let mut out = [[0f32; 4]];
        self.sample_many(&[Query { uv, duv_dx, duv_dy }], &mut out);
        out[0]
    }

    /// [`sample`](Self::sample) of every query into `out` (same length), the
    /// address modes and CPU extension chosen once for the batch.
    ///
    /// # Panics
    /// When `out` and `queries` differ in length.
    pub fn sample_many(&mut self, queries: &[Query], out: &mut [[f32; 4]]) {
        assert_eq!(queries.len(), out.len(), "one output per query");
        match (self.sampler.address_u, self.sampler.address_v) {
            (Address::Wrap, Address::Wrap) => self.batch(WrapAxis, WrapAxis, queries, out),
            (Address::Clamp, Address::Clamp) => self.batch(ClampAxis, ClampAxis, queries, out),
            (u, v) => self.batch(AnyAxis(u), AnyAxis(v), queries, out),
        }
    }

    #[inline]
    fn batch<U: Axis, V: Axis>(&mut self, u: U, v: V, queries: &[Query], out: &mut [[f32; 4]]) {
        match kernels::kernels(self.sampler.cpu) {
            Chosen::Portable(k) => run(self, (u, v), k, queries, out),
            // SAFETY: `Chosen::Avx2` is made only where the CPU has AVX2.
            #[cfg(target_arch = "x86_64")]
            Chosen::Avx2(k) => unsafe { run_avx2(self, (u, v), k, queries, out) },
        }
    }

    /// The texture as a [`Kind`].
    #[must_use]
    pub fn kind(&self) -> Kind {
        self.texture.kind()
    }
}

/// The batch loop compiled for AVX2 (the kernels inline into it).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_avx2<U: Axis, V: Axis>(
    l: &mut Lookup<'_>,
    address: (U, V),
    k: kernels::Avx2,
    queries: &[Query],
    out: &mut [[f32; 4]],
) {
    run(l, address, k, queries, out);
}

#[inline(always)]
fn run<U: Axis, V: Axis, K: Kernels>(
    l: &mut Lookup<'_>,
    address: (U, V),
    kernels: K,
    queries: &[Query],
    out: &mut [[f32; 4]],
) {
    let s = l.sampler;
    let texels = PlaneTexels::new(l.texture, address, l.border, kernels, queries.len() >= 8);
    // point sampling: the nearest texel of level 0
    let point = s.footprint == Footprint::Isotropic
        && s.mip == MipMode::None
        && (s.mag, s.min) == (Filter::Nearest, Filter::Nearest);
    if (matches!(s.footprint, Footprint::Isotropic | Footprint::Aniso)
        && (s.mag, s.min) == (Filter::Linear, Filter::Linear)
        || point)
        && texels.cached > 0
        && texels.cached == l.chain.mip_levels
        && let Some(levels) = Iso::<U, V>::levels(&texels.views[..texels.cached])
    {
        let border = l.border;
        let iso = Iso {
            levels,
            u: texels.address_u,
            v: texels.address_v,
            border: &border,
            lod: s.mip.lod(s.rho, s.lod_bias, s.min_lod, s.max_lod),
            scale: [l.chain.w, l.chain.h],
            max_anisotropy: s.max_anisotropy,
        };
        l.stats.samples += queries.len() as u64;
        l.stats.nonfinite += if point {
            K::nearest_batch(&iso, queries, out)
        } else if s.footprint == Footprint::Isotropic {
            K::iso_batch(&iso, queries, out)
        } else {
            aniso_batch(&s, &l.chain, &texels, &iso, queries, out)
        };
        return;
    }
    if matches!(s.footprint, Footprint::Isotropic | Footprint::Aniso) {
        // in chunks: every query's levels and probes first, then the reads, which wait on no log2
        const CHUNK: usize = 16;
        let mut probes = [None; CHUNK];
        for (qs, os) in queries.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
            for (q, p) in qs.iter().zip(&mut probes) {
                *p = prepare::<U, V, K>(l, &texels, q);
            }
            for (o, p) in os.iter_mut().zip(&probes) {
                *o = match p {
                    Some((uv, probes)) => probes.at(&texels, *uv),
                    None => l.border,
                };
            }
        }
        return;
    }
    for (q, o) in queries.iter().zip(out) {
        let Query { uv, duv_dx, duv_dy } = *q;
        l.stats.samples += 1;
        if !(uv[0].is_finite() && uv[1].is_finite() && finite2(duv_dx) && finite2(duv_dy)) {
            l.stats.nonfinite += 1;
            *o = l.border;
            continue;
        }
        let reach = 2.0
            + 4.0
                * f64::from(s.max_anisotropy)
                * f64::from(duv_dx[0].abs().max(duv_dx[1].abs()) + duv_dy[0].abs().max(duv_dy[1].abs()));
        let u = reduce(uv[0], s.address_u, reach);
        let v = reduce(uv[1], s.address_v, reach);
        *o = filter(&texels, &l.chain, &s, (u, v), duv_dx, duv_dy);
    }
}

/// The anisotropic lookups of a batch (the linear filter, mip levels):
/// eight queries prepared and planned in the kernels' lanes
/// (`kernels::iso_prepare`, `footprint::aniso_plan`), then each one's probes
/// as [`footprint::Probes::at`] reads them; the count refused.
#[inline(always)]
fn aniso_batch<U: Axis, V: Axis, K: Kernels>(
    s: &Sampler,
    chain: &Chain,
    texels: &PlaneTexels<'_, U, V, K>,
    iso: &Iso<'_, U, V>,
    queries: &[Query],
    out: &mut [[f32; 4]],
) -> u64 {
    let mut lanes = kernels::IsoLanes::default();
    let mut plans = kernels::AnisoPlans::default();
    let mut refused_all = 0;
    for (qs, os) in queries.chunks(8).zip(out.chunks_mut(8)) {
        let refused = kernels::iso_prepare::<U, V, K>(iso, qs, &mut lanes);
        K::aniso_plans(s, chain, &lanes, &mut plans);
        for (j, (q, o)) in qs.iter().zip(os.iter_mut()).enumerate() {
            if refused & (1 << j) != 0 {
                *o = *iso.border;
                continue;
            }
            let level = |l: u32| Level::mip(l as usize);
            let plan = Plan { filter: s.min, hi: level(plans.hi[j]), lo: level(plans.lo[j]), delta: plans.delta[j] };
            let n = plans.n[j] as usize;
            let axis = if n == 1 {
                [0.0; 2]
            } else if plans.along_x & (1 << j) != 0 {
                q.duv_dx
            } else {
                q.duv_dy
            };
            *o = Probes { plan, axis, n }.at(texels, (lanes.u[j], lanes.v[j]));
        }
        refused_all += u64::from(refused.count_ones());
    }
    refused_all
}

/// [`filter`]'s isotropic and anisotropic footprints up to the texel reads:
/// the reduced coordinates and the probes (none for a non-finite query, counted).
#[inline(always)]
fn prepare<U: Axis, V: Axis, K: Kernels>(
    l: &mut Lookup<'_>,
    t: &PlaneTexels<'_, U, V, K>,
    q: &Query,
) -> Option<((f32, f32), Probes)> {
    let Query { uv, duv_dx, duv_dy } = *q;
    let s = &l.sampler;
    l.stats.samples += 1;
    if !(uv[0].is_finite() && uv[1].is_finite() && finite2(duv_dx) && finite2(duv_dy)) {
        l.stats.nonfinite += 1;
        return None;
    }
    let reach = 2.0
        + 4.0
            * f64::from(s.max_anisotropy)
            * f64::from(duv_dx[0].abs().max(duv_dx[1].abs()) + duv_dy[0].abs().max(duv_dy[1].abs()));
    let u = t.address_u.reduce::<K>(uv[0], reach) as f32;
    let v = t.address_v.reduce::<K>(uv[1], reach) as f32;
    let probes = match s.footprint {
        Footprint::Isotropic if s.mip == MipMode::None && s.mag == s.min => {
            Probes { plan: Plan::new(s, &l.chain, 0.0), axis: [0.0; 2], n: 1 }
        }
        Footprint::Isotropic => Probes::isotropic(&l.chain, s, duv_dx, duv_dy),
        _ => Probes::aniso(&l.chain, s, duv_dx, duv_dy),
    };
    Some(((u, v), probes))
}

/// The sampler's footprint filter at (u, v) with derivatives (dx, dy), normalized units.
#[inline(always)]
pub(crate) fn filter<T: Texels>(
    t: &T,
    chain: &Chain,
    s: &Sampler,
    (u, v): (f64, f64),
    dx: [f32; 2],
    dy: [f32; 2],
) -> [f32; 4] {
    match s.footprint {
        // one filter and one level whatever lambda is: lambda need not be computed
        Footprint::Isotropic if s.mip == MipMode::None && s.mag == s.min => {
            footprint::isotropic(t, chain, s, u as f32, v as f32, 0.0)
        }
        Footprint::Isotropic => {
            footprint::isotropic(t, chain, s, u as f32, v as f32, footprint::lambda_iso(s, chain, dx, dy))
        }
        Footprint::Aniso => footprint::aniso(t, chain, s, (u as f32, v as f32), dx, dy),
        Footprint::Rip => footprint::rip(t, chain, s, (u as f32, v as f32), dx, dy),
        Footprint::Ewa => footprint::ewa(t, chain, s, (u, v), dx, dy),
    }
}
