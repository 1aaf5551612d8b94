//! Lookups: a [`SampledTexture`] bound to a [`Sampler`], checked once,
//! taking coordinates and their screen derivatives.

use super::footprint::{self, Chain, Texels};
use super::state::{Footprint, Sampler};
use super::texture::{Kind, Level, Plane, SampledTexture};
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
    /// The border colour, premultiplied, per axis (zero where the axis has no border).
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

/// A 2-D texture's texels through the sampler's address modes.
pub(crate) struct PlaneTexels<'a> {
    texture: &'a SampledTexture,
    address_u: Address,
    address_v: Address,
    border: [f32; 4],
}

impl Texels for PlaneTexels<'_> {
    #[inline]
    fn size(&self, level: Level) -> (u32, u32) {
        let p = self.texture.plane(level, 0);
        (p.w, p.h)
    }

    #[inline]
    fn texel(&self, level: Level, x: i64, y: i64) -> [f32; 4] {
        let p = self.texture.plane(level, 0);
        match (self.address_u.map(x, p.w as usize), self.address_v.map(y, p.h as usize)) {
            (Some(x), Some(y)) => p.at(x, y),
            _ => self.border,
        }
    }

    #[inline]
    fn quad(&self, level: Level, x0: i64, y0: i64) -> [[f32; 4]; 4] {
        let p: &Plane = self.texture.plane(level, 0);
        if x0 >= 0 && y0 >= 0 && x0 + 1 < p.w as i64 && y0 + 1 < p.h as i64 {
            let (x, y) = (x0 as usize, y0 as usize);
            return [p.at(x, y), p.at(x + 1, y), p.at(x, y + 1), p.at(x + 1, y + 1)];
        }
        [
            self.texel(level, x0, y0),
            self.texel(level, x0 + 1, y0),
            self.texel(level, x0, y0 + 1),
            self.texel(level, x0 + 1, y0 + 1),
        ]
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
        Address::Wrap => t - t.floor(),
        Address::Mirror => t - 2.0 * (0.5 * t).floor(),
        Address::Clamp | Address::Border(_) if t < -reach => t - (t + reach).floor(),
        Address::Clamp | Address::Border(_) if t > 1.0 + reach => t - (t - 1.0 - reach).ceil(),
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
        let s = &self.sampler;
        let tx = [duv_dx[0] * self.chain.w, duv_dx[1] * self.chain.h];
        let ty = [duv_dy[0] * self.chain.w, duv_dy[1] * self.chain.h];
        footprint::lambda(s, footprint::rho(s, tx).max(footprint::rho(s, ty)))
    }

    /// The filtered, premultiplied RGBA at `uv` of a 2-D texture.
    ///
    /// A direction texture (cube, panorama) is read through its level 0 face
    /// 0 as a plain image; use [`sample_dir`](Self::sample_dir) for those.
    pub fn sample(&mut self, uv: [f64; 2], duv_dx: [f32; 2], duv_dy: [f32; 2]) -> [f32; 4] {
        self.stats.samples += 1;
        if !(uv[0].is_finite() && uv[1].is_finite() && finite2(duv_dx) && finite2(duv_dy)) {
            self.stats.nonfinite += 1;
            return self.border;
        }
        let s = self.sampler;
        let texels =
            PlaneTexels { texture: self.texture, address_u: s.address_u, address_v: s.address_v, border: self.border };
        let reach = 2.0
            + 4.0
                * f64::from(s.max_anisotropy)
                * f64::from(duv_dx[0].abs().max(duv_dx[1].abs()) + duv_dy[0].abs().max(duv_dy[1].abs()));
        let u = reduce(uv[0], s.address_u, reach);
        let v = reduce(uv[1], s.address_v, reach);
        filter(&texels, &self.chain, &s, (u, v), duv_dx, duv_dy)
    }

    /// [`sample`](Self::sample) of every query into `out` (same length).
    ///
    /// # Panics
    /// When `out` and `queries` differ in length.
    pub fn sample_many(&mut self, queries: &[Query], out: &mut [[f32; 4]]) {
        assert_eq!(queries.len(), out.len(), "one output per query");
        for (q, o) in queries.iter().zip(out) {
            *o = self.sample(q.uv, q.duv_dx, q.duv_dy);
        }
    }

    /// The texture as a [`Kind`].
    #[must_use]
    pub fn kind(&self) -> Kind {
        self.texture.kind()
    }
}

/// The sampler's footprint filter at (u, v) with derivatives (dx, dy), normalized units.
#[inline]
pub(crate) fn filter<T: Texels>(
    t: &T,
    chain: &Chain,
    s: &Sampler,
    (u, v): (f64, f64),
    dx: [f32; 2],
    dy: [f32; 2],
) -> [f32; 4] {
    match s.footprint {
        Footprint::Isotropic => {
            let tx = [dx[0] * chain.w, dx[1] * chain.h];
            let ty = [dy[0] * chain.w, dy[1] * chain.h];
            let l = footprint::lambda(s, footprint::rho(s, tx).max(footprint::rho(s, ty)));
            footprint::isotropic(t, chain, s, u as f32, v as f32, l)
        }
        Footprint::Aniso => footprint::aniso(t, chain, s, (u as f32, v as f32), dx, dy),
        Footprint::Rip => footprint::rip(t, chain, s, (u as f32, v as f32), dx, dy),
        Footprint::Ewa => footprint::ewa(t, chain, s, (u, v), dx, dy),
    }
}
