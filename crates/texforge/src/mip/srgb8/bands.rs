//! The band scheduler of the previous-level chain: each band of rows
//! streams every level it can (rows on demand, through the row caches),
//! bands run in parallel, and the small levels below follow from one kept level.

use rayon::prelude::*;

use super::kernels::{encode_row, pair_row_dyn, pair_row_linear_dyn};
use super::rows::RowCache;
use super::{Codes, Pair, decode_row, encode_level};
use crate::filter::{Polyphase, horizontal_dyn, resample_2d, vertical_blocked};
use crate::image::level_size;
use crate::mip::MipOptions;
use crate::simd::CpuExtensions;

/// The chain from the previous level, streamed: row i of level l is computed
/// on demand from the rows of level l-1 it needs, filtered along x first
/// (decoded codes for level 0),
/// and each level keeps only the rows its successor is still reading. Every
/// row is a pure function of the base, so bands of rows can be streamed
/// independently (in parallel) and rows recomputed where bands meet.
struct Stream<'a> {
    cpu: CpuExtensions,
    codes: Codes<'a>,
    channels: usize,
    /// Texels across, per level.
    widths: Vec<usize>,
    /// Axis weights from level l-1 to level l, at index l-1.
    axes: &'a [(Polyphase, Polyphase)],
    /// Rows of each level.
    caches: Vec<RowCache>,
    /// At index l: rows of level l-1 filtered along x (level l's width).
    filtered: Vec<RowCache>,
    /// At index l-1: level l straight from pairs of rows of level l-1 (codes
    /// for level 1), when both axes of its table are pairs.
    pairs: Vec<Option<Pair>>,
}

impl Stream<'_> {
    fn new<'a>(
        cpu: CpuExtensions,
        codes: Codes<'a>,
        channels: usize,
        widths: Vec<usize>,
        axes: &'a [(Polyphase, Polyphase)],
    ) -> Stream<'a> {
        let count = widths.len();
        // full rows are filtered along x as soon as they are made, so a few suffice
        let caches = (0..count).map(|_| RowCache { slots: vec![], cap: 3, clock: 0 }).collect();
        // rows filtered along x, read by every vertical tap of the level below
        let filtered = (0..count)
            .map(|l| RowCache { slots: vec![], cap: l.checked_sub(1).map_or(1, |a| axes[a].1.taps) + 4, clock: 0 })
            .collect();
        let pairs = axes.iter().map(Pair::of).collect();
        Stream { cpu, codes, channels, widths, axes, caches, filtered, pairs }
    }

    /// Row r of level l-1 filtered along x to level l's width, cached; its slot in `filtered[l]`.
    fn ensure_filtered(&mut self, l: usize, r: usize) -> usize {
        if let Some(k) = self.filtered[l].find(r) {
            return k;
        }
        let c = self.channels;
        let (slot, mut buf) = self.filtered[l].take(self.widths[l] * c);
        let k = self.ensure(l - 1, r);
        let row = &self.caches[l - 1].slots[k].2;
        let px = &self.axes[l - 1].0;
        if px.is_identity() {
            buf.copy_from_slice(row);
        } else {
            horizontal_dyn(self.cpu, &mut buf, row, px, c);
        }
        self.filtered[l].insert(slot, r, buf)
    }

    /// Row i of level l, cached; returns its slot in `caches[l]`.
    fn ensure(&mut self, l: usize, i: usize) -> usize {
        if let Some(k) = self.caches[l].find(i) {
            return k;
        }
        let c = self.channels;
        let len = self.widths[l] * c;
        let (slot, mut buf) = self.caches[l].take(len);
        if l == 0 {
            decode_row(self.codes.rows(i, 1, len), &mut buf, c);
        } else if let Some(pair) = self.pairs[l - 1] {
            if l == 1 {
                let src_len = self.widths[0] * c;
                let (a, b) = self.codes.rows(2 * i, 2, src_len).split_at(src_len);
                pair_row_dyn(self.cpu, &mut buf, a, b, pair, c);
            } else {
                // both rows resident at once (the cache holds 3)
                let ka = self.ensure(l - 1, 2 * i);
                let kb = self.ensure(l - 1, 2 * i + 1);
                debug_assert!(self.caches[l - 1].slots[ka].0 == 2 * i, "row evicted");
                let rows = &self.caches[l - 1].slots;
                pair_row_linear_dyn(self.cpu, &mut buf, &rows[ka].2, &rows[kb].2, pair, c);
            }
        } else {
            let py = &self.axes[l - 1].1;
            if py.is_identity() {
                let k = self.ensure_filtered(l, i);
                buf.copy_from_slice(&self.filtered[l].slots[k].2);
            } else {
                // every filtered row resident at once (the cache holds taps + 4 rows, and
                // only this level's cache is touched below), then the same blocked
                // arithmetic as `vertical_row`
                let r = py.centre[i] as usize;
                let centre = self.ensure_filtered(l, r);
                let mut taps: Vec<(usize, f32)> = Vec::with_capacity(py.taps);
                for t in 0..py.taps {
                    let (si, w) = (py.index[i * py.taps + t] as usize, py.weight[i * py.taps + t]);
                    if w == 0.0 || si == r {
                        continue;
                    }
                    taps.push((self.ensure_filtered(l, si), w));
                }
                debug_assert!(self.filtered[l].slots[centre].0 == r, "centre row evicted");
                let rows = &self.filtered[l].slots;
                vertical_blocked(
                    self.cpu,
                    &mut buf,
                    &rows[centre].2,
                    taps.iter().map(|&(k, w)| (&rows[k].2[..], w)),
                    py.base[i],
                );
            }
        }
        self.caches[l].insert(slot, i, buf)
    }
}

/// The previous-level chain of levels 1.. into `out` (one slice per level, rows
/// [lo, hi) of it per band), streamed band by band.
pub(crate) fn stream_chain(
    codes: Codes<'_>,
    channels: usize,
    w: u32,
    h: u32,
    count: u32,
    opts: &MipOptions,
) -> Vec<Vec<u8>> {
    let widths: Vec<usize> = (0..count).map(|l| level_size(w, l) as usize).collect();
    let heights: Vec<usize> = (0..count).map(|l| level_size(h, l) as usize).collect();
    let axes: Vec<(Polyphase, Polyphase)> = (1..count as usize)
        .map(|l| {
            (
                Polyphase::new(&opts.kernel, widths[l - 1], widths[l], opts.address_u),
                Polyphase::new(&opts.kernel, heights[l - 1], heights[l], opts.address_v),
            )
        })
        .collect();
    // the highest source row each output row reads, per level
    let reach: Vec<Vec<usize>> = axes
        .iter()
        .map(|(_, py)| {
            (0..py.dst_len)
                .map(|j| py.index[j * py.taps..][..py.taps].iter().copied().max().unwrap_or(0) as usize)
                .collect()
        })
        .collect();
    let n = count as usize;
    if n < 2 {
        return vec![];
    }
    // Bands of rows run in parallel down to level `split`, whose f32 rows are
    // kept; the small levels below it follow from those (every band would
    // need all of them). Band edges sit at the same place in every level, so
    // a band recomputes only a filter's reach of rows beyond its edges. Each
    // streamed level trails the one above by its filter's reach, so a band's
    // last rows of level 1 are read again by the deepest streamed level after
    // they have left the caches: stopping the stream at 256 rows per band
    // keeps that to a few per cent.
    let mut bands = rayon::current_num_threads().max(1);
    let deepest = |bands: usize| (1..n).rev().find(|&l| heights[l] >= 256 * bands);
    let split = match deepest(bands) {
        Some(l) => l,
        None => {
            bands = 1;
            deepest(1).unwrap_or(1)
        }
    };
    let bounds = |l: usize, b: usize| {
        if b == bands { heights[l] } else { (b * heights[split] / bands) << (split - l) }
    };
    let mut out: Vec<Vec<u8>> = (1..n).map(|l| vec![0u8; widths[l] * heights[l] * channels]).collect();
    let mut kept = vec![0f32; widths[split] * heights[split] * channels];
    // split the streamed levels' outputs (and the kept level) into the bands' row ranges
    let mut per_band: Vec<(Vec<&mut [u8]>, &mut [f32])> = Vec::with_capacity(bands);
    {
        let mut rests: Vec<&mut [u8]> = out.iter_mut().take(split).map(|v| &mut v[..]).collect();
        let mut kept_rest: &mut [f32] = &mut kept;
        for b in 0..bands {
            let mut slices = Vec::with_capacity(split);
            for (li, rest) in rests.iter_mut().enumerate() {
                let l = li + 1;
                let rows = bounds(l, b + 1) - bounds(l, b);
                let (mine, tail) = std::mem::take(rest).split_at_mut(rows * widths[l] * channels);
                slices.push(mine);
                *rest = tail;
            }
            let rows = bounds(split, b + 1) - bounds(split, b);
            let (mine, tail) = std::mem::take(&mut kept_rest).split_at_mut(rows * widths[split] * channels);
            kept_rest = tail;
            per_band.push((slices, mine));
        }
    }
    per_band.into_par_iter().enumerate().for_each(|(b, (mut slices, kept_rows))| {
        let mut s = Stream::new(opts.cpu, codes, channels, widths.clone(), &axes);
        let top = split + 1;
        let lo: Vec<usize> = (0..top).map(|l| bounds(l, b)).collect();
        let hi: Vec<usize> = (0..top).map(|l| bounds(l, b + 1)).collect();
        let mut next = lo.clone();
        let mut emit = |s: &mut Stream, l: usize, j: usize, slices: &mut Vec<&mut [u8]>| {
            let k = s.ensure(l, j);
            let row = widths[l] * channels;
            let data = &s.caches[l].slots[k].2;
            encode_row(opts.cpu, data, &mut slices[l - 1][(j - lo[l]) * row..][..row], channels);
            if l == split {
                kept_rows[(j - lo[l]) * row..][..row].copy_from_slice(data);
            } else if s.pairs[l].is_none() {
                // while the row is at hand: the level below reads it filtered along x
                s.ensure_filtered(l + 1, j);
            }
        };
        while next[1] < hi[1] {
            emit(&mut s, 1, next[1], &mut slices);
            next[1] += 1;
            // deeper rows as soon as the rows they read above have been made
            for l in 2..top {
                while next[l] < hi[l] && reach[l - 1][next[l]] < next[l - 1] {
                    emit(&mut s, l, next[l], &mut slices);
                    next[l] += 1;
                }
            }
        }
        for l in 2..top {
            while next[l] < hi[l] {
                emit(&mut s, l, next[l], &mut slices);
                next[l] += 1;
            }
        }
    });
    // the small levels, from the kept one, with the same passes
    let mut prev = kept;
    for l in split + 1..n {
        let (px, py) = &axes[l - 1];
        let level = resample_2d(opts.cpu, &prev, channels, px, py);
        out[l - 1] = encode_level(opts.cpu, &level, channels);
        prev = level;
    }
    out
}
