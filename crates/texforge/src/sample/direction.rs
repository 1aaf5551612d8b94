//! Lookups by direction: the refusals every direction texture shares
//! (non-finite or zero input), then the cube map or the panorama.

use super::lookup::{DirQuery, Lookup};
use super::texture::Kind;
use super::{cube, panorama};

/// The largest derivative a direction lookup passes on, in normalized units
/// per pixel: 2^20 faces or turns per pixel, far past the coarsest level,
/// and small enough that probes offset by it stay finite.
const MAX_DERIVATIVE: f64 = 1_048_576.0;

/// A derivative computed in f64, clamped to +-[`MAX_DERIVATIVE`] as f32
/// (a direction of 1e-40 with a derivative of 1 would overflow f32).
#[inline]
pub(super) fn clamp_derivative(d: f64) -> f32 {
    d.clamp(-MAX_DERIVATIVE, MAX_DERIVATIVE) as f32
}

#[inline]
fn finite3(a: [f32; 3]) -> bool {
    a.iter().all(|v| v.is_finite())
}

impl Lookup<'_> {
    /// The filtered, premultiplied RGBA that direction `dir` (any length but
    /// zero) sees, its derivatives along the screen's x and y given in the
    /// same units per pixel (they need not be tangent to a sphere: only
    /// their effect on the map's coordinates counts).
    ///
    /// - A cube map (`Kind::Cube`) selects the face of the major axis (ties:
    ///   z over y over x) and filters in that face's texels; footprints that
    ///   cross an edge read the neighbouring faces. The sampler's address
    ///   modes do not apply.
    /// - A panorama (`Kind::Panorama`) filters in its (u, v), wrapping in
    ///   longitude and continuing over the poles. The address modes do not
    ///   apply either.
    /// - A 2-D texture (`Kind::Plane`) has no directions: the lookup returns
    ///   zero and counts as refused in [`Stats::nonfinite`](super::Stats).
    ///
    /// A direction that is zero or not finite, or a derivative that is not
    /// finite, returns zero (there is no border colour on a sphere) and is
    /// counted in `nonfinite`; every call is counted in `samples`.
    pub fn sample_dir(&mut self, dir: [f32; 3], ddir_dx: [f32; 3], ddir_dy: [f32; 3]) -> [f32; 4] {
        self.stats.samples += 1;
        if !(finite3(dir) && finite3(ddir_dx) && finite3(ddir_dy)) || dir == [0.0; 3] {
            self.stats.nonfinite += 1;
            return [0.0; 4];
        }
        let (dir, dx, dy) = (dir.map(f64::from), ddir_dx.map(f64::from), ddir_dy.map(f64::from));
        match self.texture.kind() {
            Kind::Cube => cube::sample(self.texture, &self.chain, &self.sampler, dir, dx, dy),
            Kind::Panorama(p) => panorama::sample(self.texture, &self.chain, &self.sampler, p, dir, dx, dy),
            Kind::Plane => {
                self.stats.nonfinite += 1;
                [0.0; 4]
            }
        }
    }

    /// [`sample_dir`](Self::sample_dir) of every query into `out` (same length).
    ///
    /// # Panics
    /// When `out` and `queries` differ in length.
    pub fn sample_dir_many(&mut self, queries: &[DirQuery], out: &mut [[f32; 4]]) {
        assert_eq!(queries.len(), out.len(), "one output per query");
        for (q, o) in queries.iter().zip(out) {
            *o = self.sample_dir(q.dir, q.ddir_dx, q.ddir_dy);
        }
    }
}
