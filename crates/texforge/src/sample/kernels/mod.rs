//! The sampler's hot paths for 2-D levels stored as RGBA f32 rows: exact
//! `floor` without a libm call, address modes as types (no per-texel match),
//! the 2 x 2 bilinear block with one bounds check, and the anisotropic
//! probe loop. One file per CPU extension, reached only through [`Kernels`],
//! which a [`CpuExtensions`] chooses once per batch. Every extension gives
//! the portable bits: the same IEEE operations in the same order, no FMA.

#[cfg(target_arch = "x86_64")]
mod avx2;
mod portable;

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
