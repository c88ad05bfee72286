//! `cpu`: the `proper` policy, bit-identical to cpu-multi, much faster.
//! Exact techniques only; each says why it cannot change the mask.
//!
//! The mask of the proper policy is, for each valid pixel x,
//! `∃ y: compatible(x, y) ∧ (y ∈ W(x) ∨ x ∈ W(y))`. Both halves are searched
//! per pixel, each stopping at its first partner:
//!
//! 1. **Upward**, for every valid pixel not marked yet: a partner in x's
//!    own window.
//! 2. **Downward**, only for pixels still unmarked: a pivot y whose window
//!    holds x. Windows reach upwards only, so such y lie below x, within the
//!    largest reach of their tile row; each candidate's window is checked
//!    exactly (from the window sizes of every pixel, computed once).
//!
//! - **Both ends of a pair.** A search that finds a pair marks both points
//!   (relaxed atomic bytes): each is an obstacle by that pair. Marks only go
//!   from 0 to 1 and each is justified, so the final mask does not depend on
//!   the order; a pixel already marked skips its searches.
//!
//! - **Only points of the full mask.** Every compatible pair of the proper
//!   policy is a compatible pair, so both its points are in the `full`
//!   mask (computed first by cpu-full's grid, a few ms). A point outside
//!   it is an obstacle of no policy and the partner of no point: it is
//!   neither searched for nor searched among (it is treated as invalid),
//!   and the tiles' boxes hold only the full mask's points. What is left
//!   to search is the full mask, most of it found at once; the exhaustive
//!   searches are only those of its points with no partner in a window.
//! - **Hints first.** The partner cpu-full's search found for a pixel is
//!   tried before any search (taken when either's window holds the other),
//!   and each search first tries the eight lanes around the previous
//!   pixel's partner (neighbours share partners). Every tried pair is
//!   decided by the predicate, so a wrong hint costs one test and changes
//!   nothing. On tum_depth 181 k of 207 k full-mask pixels end at the
//!   first hint.
//!
//! Pruning inside both searches:
//!
//! - **Tile bounds.** 8×8-pixel tiles keep the min/max of x, y, z of their
//!   valid points; a tile is skipped when no point of that box can be
//!   compatible with x ([`Reach::may_match`]: f64 bounds with slack, so only
//!   incompatible pairs are skipped). Floors and far walls cost little.
//! - **Tile reach** (downward search): a tile is skipped when none of its
//!   pivots' windows can reach x (largest o_hi and a, smallest o_lo).
//! - **Tile lists.** The pivots of one tile walk a shared list of the tiles
//!   their searches can reach and whose boxes may match their tile's box
//!   ([`TileLists`]), not every tile of their windows.
//! - **Validity folded into y**: a copy of y holds NaN for invalid points,
//!   so the predicate's first test (H_T < |dy|, false for NaN) rejects them;
//!   for valid points the copy is y itself.
//! - **Eight candidates at once.** Inside a tile, a row's eight candidates
//!   are decided together ([`lanes`]: the same f32 operations in the same
//!   order per lane, AVX2 when the CPU has it); lanes outside the window
//!   are masked off.
//!
//! The predicate is symmetric bit for bit (f32 subtraction is exactly
//! antisymmetric), and every pair tested is decided by it, with the pivot
//! first as in cpu-multi.
use super::bounds::{wide, Reach};
use super::lanes;
use crate::cloud::Cloud;
use crate::method::{compatible, Mask};
use crate::params::PredicateConsts;
use crate::window::{ceil_div_in_two_steps, floor_div_in_two_steps, in_two_steps, integer, PivotSizes, WindowConsts};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, AtomicU8, Ordering};

const TILE: usize = 8;
/// Candidates decided together (a tile row).
const LANES: usize = lanes::LANES;
const _: () = assert!(LANES == TILE, "a tile row is one eight-lane test");

/// Bounds of the valid points of one tile, and of their windows.
#[derive(Clone, Copy)]
struct TileInfo {
    /// f32 as the points are (min and max are exact); widened to f64, an
    /// exact conversion, when tested.
    lo: [f32; 3],
    hi: [f32; 3],
    /// Smallest o_lo, largest o_hi and a over the tile's valid pivots.
    o_lo: u32,
    o_hi: u32,
    a: u32,
}

impl TileInfo {
    /// Whether the tile holds no live point (its box is still the empty
    /// one it starts as; a live point's coordinates are finite).
    fn is_empty(&self) -> bool {
        self.lo[0] > self.hi[0]
    }
}

/// A pixel: its index and its column and row, found once (a division by
/// the width is one of the slowest instructions).
#[derive(Clone, Copy)]
struct Px {
    i: usize,
    u: usize,
    v: usize,
}

/// One row of tiles (TILE image rows): the inputs to its pixels' windows
/// and its tiles' bounds.
struct TileRow<'r> {
    /// The full mask: the only pixels with a window and in a box.
    live: &'r [u8],
    /// Camera-frame depths, the windows'.
    depth: &'r [f32],
    /// The predicate's coordinates.
    pts: [&'r [f32]; 3],
    /// The image's width.
    w: usize,
}

/// How far ahead along each image row [`TileRow::fill`] asks for its
/// inputs: it walks a tile's eight rows before the next tile's, 32 streams
/// of input at once, more than the hardware's prefetchers follow (its
/// hottest instructions waited on those loads). Room 04's level frame:
/// 0.84–0.93 → 0.75–0.82 ms (medians of four runs of 16 frames,
/// alternated); two tiles ahead 0.85, eight 0.83.
const FILL_AHEAD: usize = 4 * TILE;

/// What [`TileRow::fill`] writes per pixel: y or NaN, and the window.
struct RowOut<'o> {
    y_valid: &'o mut [f32],
    o_lo: &'o mut [u32],
    o_hi: &'o mut [u32],
    a: &'o mut [u32],
}

impl TileRow<'_> {
    /// Each pixel's y, or NaN outside the full mask, and its window
    /// `[o_lo, o_hi, a]` (an empty one, (1, 0, 0), outside) into `out`, and
    /// the bounds of each tile's live points and their windows into
    /// `tiles` (empty on entry), in one pass. A full tile runs eight
    /// pixels (a tile row) a step: every lane's window is computed, live or
    /// not, and the dead ones' replaced, so there is no branch; it keeps
    /// eight lanes of minima and maxima and folds them once (min and max
    /// are exact: the order does not matter). A table of windows by depth
    /// cost 3.3 ms of room 04's 6.9 ms in this backend: a noisy room has
    /// too many depths to memoize.
    #[inline(always)]
    fn fill(&self, consts: &WindowConsts, k: u32, mut out: RowOut, tiles: &mut [TileInfo]) {
        let (n, w) = (out.y_valid.len(), self.w);
        let cs = [consts.c_lo, consts.c_hi, consts.c_a];
        let fast = cs.iter().all(|&c| in_two_steps(c, k));
        let cap = k as f32;
        let down = n / w;
        for (tx, t) in tiles.iter_mut().enumerate() {
            let left = tx * TILE;
            if !fast || left + TILE > w {
                // The last, narrower tile, or constants beyond the two steps.
                for i in (0..down).flat_map(|r| r * w + left..r * w + (left + TILE).min(w)) {
                    self.pixel(consts, k, i, &mut out, t);
                }
                continue;
            }
            let mut low = [[f32::INFINITY; LANES]; 3];
            let mut high = [[f32::NEG_INFINITY; LANES]; 3];
            let (mut o_lo, mut o_hi, mut reach) = ([u32::MAX; LANES], [0u32; LANES], [0u32; LANES]);
            for r in 0..down {
                let at = r * w + left;
                let f = |v: &[f32]| -> [f32; LANES] { v[at..at + LANES].try_into().expect("eight") };
                let live: [u8; LANES] = self.live[at..at + LANES].try_into().expect("eight");
                let (depth, xs, ys, zs) = (f(self.depth), f(self.pts[0]), f(self.pts[1]), f(self.pts[2]));
                for v in [self.depth, self.pts[0], self.pts[1], self.pts[2]] {
                    prefetch(v, at + FILL_AHEAD);
                }
                let (mut yv, mut lo, mut hi, mut a) = ([0f32; LANES], [0u32; LANES], [0u32; LANES], [0u32; LANES]);
                for l in 0..LANES {
                    let (z, on) = (depth[l], live[l] != 0);
                    // Live pixels are valid: z > 0, where the two steps are exact.
                    let recip = 1.0 / z;
                    let wl = integer(floor_div_in_two_steps(cs[0], z, recip, cap));
                    let wh = integer(ceil_div_in_two_steps(cs[1], z, recip, cap));
                    let wa = integer(ceil_div_in_two_steps(cs[2], z, recip, cap));
                    yv[l] = if on { ys[l] } else { f32::NAN };
                    (lo[l], hi[l], a[l]) = if on { (wl, wh, wa) } else { (1, 0, 0) };
                    // Live points are finite: plain comparisons, no NaN to order.
                    for (axis, v) in [xs[l], ys[l], zs[l]].into_iter().enumerate() {
                        let (v_lo, v_hi) = if on { (v, v) } else { (f32::INFINITY, f32::NEG_INFINITY) };
                        low[axis][l] = if v_lo < low[axis][l] { v_lo } else { low[axis][l] };
                        high[axis][l] = if v_hi > high[axis][l] { v_hi } else { high[axis][l] };
                    }
                    o_lo[l] = o_lo[l].min(if on { wl } else { u32::MAX });
                    o_hi[l] = o_hi[l].max(hi[l]);
                    reach[l] = reach[l].max(a[l]);
                }
                out.y_valid[at..at + LANES].copy_from_slice(&yv);
                out.o_lo[at..at + LANES].copy_from_slice(&lo);
                out.o_hi[at..at + LANES].copy_from_slice(&hi);
                out.a[at..at + LANES].copy_from_slice(&a);
            }
            for axis in 0..3 {
                t.lo[axis] = low[axis].iter().fold(t.lo[axis], |m, &v| m.min(v));
                t.hi[axis] = high[axis].iter().fold(t.hi[axis], |m, &v| m.max(v));
            }
            t.o_lo = o_lo.into_iter().fold(t.o_lo, u32::min);
            t.o_hi = o_hi.into_iter().fold(t.o_hi, u32::max);
            t.a = reach.into_iter().fold(t.a, u32::max);
        }
    }

    /// [`TileRow::fill`] for pixel `i` of tile `t`, one pixel at a time,
    /// with the window's own definition ([`WindowConsts::sizes`]).
    fn pixel(&self, consts: &WindowConsts, k: u32, i: usize, out: &mut RowOut, t: &mut TileInfo) {
        if self.live[i] == 0 {
            (out.y_valid[i], out.o_lo[i], out.o_hi[i], out.a[i]) = (f32::NAN, 1, 0, 0);
            return;
        }
        let PivotSizes { o_lo, o_hi, a, .. } = consts.sizes(self.depth[i], k);
        out.y_valid[i] = self.pts[1][i];
        (out.o_lo[i], out.o_hi[i], out.a[i]) = (o_lo, o_hi, a);
        for (axis, v) in self.pts.iter().map(|v| v[i]).enumerate() {
            t.lo[axis] = t.lo[axis].min(v);
            t.hi[axis] = t.hi[axis].max(v);
        }
        (t.o_lo, t.o_hi, t.a) = (t.o_lo.min(o_lo), t.o_hi.max(o_hi), t.a.max(a));
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn fill_avx2(&self, consts: &WindowConsts, k: u32, out: RowOut, tiles: &mut [TileInfo]) {
        self.fill(consts, k, out, tiles)
    }
}

/// The `cpu` backend's per-pixel and per-tile tables and marks, kept from
/// frame to frame (a stream allocates only its masks).
#[derive(Default)]
pub struct Proper {
    y_valid: Vec<f32>,
    o_lo: Vec<u32>,
    o_hi: Vec<u32>,
    a: Vec<u32>,
    tiles: Vec<TileInfo>,
    marks: Vec<AtomicU8>,
    /// One a row of tiles.
    lists: Vec<TileLists>,
}

/// The cloud prepared for the searches: each pixel's window and each
/// tile's bounds, computed once a frame.
struct Tiled<'a> {
    /// The coordinates the predicate sees: the cloud, or its level-frame
    /// rotation (validity and windows come from the camera-frame cloud).
    pts: &'a Cloud,
    c: &'a PredicateConsts,
    reach: Reach,
    w: usize,
    h: usize,
    y_valid: &'a [f32],
    /// Each pixel's window, as structure of arrays for eight-lane tests.
    o_lo: &'a [u32],
    o_hi: &'a [u32],
    a: &'a [u32],
    across: usize,
    tiles: &'a [TileInfo],
    /// Per row of tiles: the largest o_hi and a of its pivots.
    row_reach: Vec<(u32, u32)>,
}

impl<'a> Tiled<'a> {
    /// `live`: the full mask, the only points searched or searched among.
    /// The tables are written into `b` (every entry, so nothing is left
    /// from the last frame).
    fn new(
        b: &'a mut Proper,
        cloud: &Cloud,
        pts: &'a Cloud,
        live: &Mask,
        consts: &WindowConsts,
        c: &'a PredicateConsts,
    ) -> Self {
        let (w, h) = (cloud.width() as usize, cloud.height() as usize);
        let k = w.max(h) as u32;
        let n = w * h;
        let (across, down) = (w.div_ceil(TILE), h.div_ceil(TILE));
        let empty = TileInfo { lo: [f32::INFINITY; 3], hi: [f32::NEG_INFINITY; 3], o_lo: u32::MAX, o_hi: 0, a: 0 };
        for v in [&mut b.o_lo, &mut b.o_hi, &mut b.a] {
            v.resize(n, 0);
        }
        b.y_valid.resize(n, 0.0);
        b.tiles.clear();
        b.tiles.resize(across * down, empty);
        // Per tile row, in parallel: each pixel's y or NaN and its window
        // (o_lo > o_hi, an empty window, outside the full mask), and the
        // bounds of each tile's points and windows.
        let rows = TILE * w;
        let avx2 = lanes::has_avx2();
        b.y_valid
            .par_chunks_mut(rows)
            .zip(b.o_lo.par_chunks_mut(rows))
            .zip(b.o_hi.par_chunks_mut(rows))
            .zip(b.a.par_chunks_mut(rows))
            .zip(b.tiles.par_chunks_mut(across))
            .enumerate()
            .for_each(|(ty, ((((yv, lo), hi), reach), tiles))| {
                let r = ty * rows..ty * rows + yv.len();
                let row = TileRow {
                    live: &live.data[r.clone()],
                    depth: &cloud.z[r.clone()],
                    pts: [&pts.x[r.clone()], &pts.y[r.clone()], &pts.z[r]],
                    w,
                };
                let out = RowOut { y_valid: yv, o_lo: lo, o_hi: hi, a: reach };
                #[cfg(target_arch = "x86_64")]
                if avx2 {
                    // SAFETY: the CPU was checked to support AVX2 (`has_avx2`).
                    return unsafe { row.fill_avx2(consts, k, out, tiles) };
                }
                let _ = avx2;
                row.fill(consts, k, out, tiles);
            });
        let row_reach = b
            .tiles
            .chunks(across)
            .map(|row| row.iter().fold((0, 0), |(o, a), t| (o.max(t.o_hi), a.max(t.a))))
            .collect();
        Tiled {
            pts,
            c,
            reach: Reach::new(c, 1e-6),
            w,
            h,
            y_valid: &b.y_valid,
            o_lo: &b.o_lo,
            o_hi: &b.o_hi,
            a: &b.a,
            across,
            tiles: &b.tiles,
            row_reach,
        }
    }

    /// Bit i set when candidate `start + i` is compatible with `p` (and
    /// valid: invalid points carry a NaN y).
    #[inline(always)]
    fn lanes<const AVX2: bool>(&self, p: [f32; 3], start: usize) -> u32 {
        fn lane(v: &[f32], start: usize) -> &lanes::Row {
            v[start..start + LANES].try_into().expect("eight values")
        }
        let (x, y, z) = (lane(&self.pts.x, start), lane(self.y_valid, start), lane(&self.pts.z, start));
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: `AVX2` is true only in searches that run after the CPU
            // was checked for AVX2 (see `searcher`).
            return unsafe { lanes::avx2(self.c, p, x, y, z) };
        }
        lanes::portable(self.c, p, x, y, z)
    }

    /// Pixel `i` with its column and row.
    fn px(&self, i: usize) -> Px {
        Px { i, u: i % self.w, v: i / self.w }
    }

    fn q(&self, i: usize) -> [f32; 3] {
        [self.pts.x[i], self.y_valid[i], self.pts.z[i]]
    }

    /// The pixels of tile `t`: its first and last row, first and last
    /// column (clipped to the image).
    fn pixels_of(&self, t: usize) -> (usize, usize, usize, usize) {
        let (top, left) = (t / self.across * TILE, t % self.across * TILE);
        (top, (top + TILE - 1).min(self.h - 1), left, (left + TILE - 1).min(self.w - 1))
    }

    /// Whether some pivot y of tile `t` may have a pixel of rows `v0..=v1`,
    /// columns `u0..=u1` in its window: v_y − o_hi ≤ v ≤ v_y − o_lo and
    /// |u_y − u| ≤ a, with the tile's extremes of o_lo, o_hi and a.
    #[inline(always)]
    fn reaches(&self, t: usize, (v0, v1): (usize, usize), (u0, u1): (usize, usize)) -> bool {
        let info = &self.tiles[t];
        let (top, bottom, left, right) = self.pixels_of(t);
        let gap = if u1 < left { left - u1 } else { u0.saturating_sub(right) };
        gap <= info.a as usize && top <= v1 + info.o_hi as usize && bottom >= v0 + info.o_lo as usize
    }

    /// Whether a valid point of tile `t` may be compatible with `p`.
    #[inline(always)]
    fn may_match(&self, t: usize, p: [f64; 3]) -> bool {
        let t = &self.tiles[t];
        self.reach.may_match(p, wide(t.lo), wide(t.hi))
    }

    /// A partner of the valid pivot `x` inside its own window.
    #[inline(always)]
    fn upward<const AVX2: bool>(
        &self,
        Px { i: x, u, v }: Px,
        hint: Option<Px>,
        lists: &mut TileLists,
    ) -> Option<usize> {
        // The window: rows v − o_hi … v − o_lo, columns u ± a.
        let (o_lo, o_hi, a) = (self.o_lo[x] as usize, self.o_hi[x] as usize, self.a[x] as usize);
        let (u0, u1) = (u.saturating_sub(a), (u + a).min(self.w - 1));
        let v1 = v.checked_sub(o_lo)?;
        let v0 = v.saturating_sub(o_hi);
        let p = self.pts.point(x);
        // First the eight lanes around the last pivot's partner: neighbours
        // share partners, and which pair is found does not change the mask.
        if let Some(Px { u: hu, v: hv, .. }) = hint {
            let left = hu / TILE * TILE;
            if (v0..=v1).contains(&hv) && left <= u1 && left + TILE > u0 {
                if let Some(q) = self.up_row::<AVX2>(x, p, (u0, u1), hv, left) {
                    return Some(q);
                }
            }
        }
        let pf = p.map(|c| c as f64);
        let mut i = 0;
        while let Some(t) = lists.tile(self, Search::Upward, i) {
            i += 1;
            let (ty, tx) = (t / self.across, t % self.across);
            let (top, left) = (ty * TILE, tx * TILE);
            if top > v1 || top + TILE <= v0 || left > u1 || left + TILE <= u0 || !self.may_match(t, pf) {
                continue;
            }
            for vq in top.max(v0)..=(top + TILE - 1).min(v1) {
                if let Some(q) = self.up_row::<AVX2>(x, p, (u0, u1), vq, left) {
                    return Some(q);
                }
            }
        }
        None
    }

    /// A partner of pivot `x` (at `p`) in row `vq`, columns `u0..=u1` (of
    /// its window) of the tile starting at column `left`.
    #[inline(always)]
    fn up_row<const AVX2: bool>(
        &self,
        x: usize,
        p: [f32; 3],
        (u0, u1): (usize, usize),
        vq: usize,
        left: usize,
    ) -> Option<usize> {
        let row = vq * self.w;
        let (c0, c1) = (left.max(u0), (left + TILE - 1).min(u1));
        if left + LANES <= self.w {
            // Lanes c0..=c1 of the tile row, not the pivot itself.
            let mut keep = (u32::MAX >> (31 - (c1 - left))) & (u32::MAX << (c0 - left));
            if (row + left..row + left + LANES).contains(&x) {
                keep &= !(1 << (x - row - left));
            }
            let hits = self.lanes::<AVX2>(p, row + left) & keep;
            return (hits != 0).then(|| row + left + hits.trailing_zeros() as usize);
        }
        (row + c0..=row + c1).find(|&q| q != x && compatible(self.c, p, self.q(q)))
    }

    /// A pivot below the valid pixel `x` whose window holds it and that is
    /// compatible with it.
    #[inline(always)]
    fn downward<const AVX2: bool>(&self, x: Px, hint: Option<Px>, lists: &mut TileLists) -> Option<usize> {
        let Px { u, v, .. } = x;
        let xp = self.pts.point(x.i);
        // First the eight lanes around the last pixel's partner.
        if let Some(Px { u: hu, v: hv, .. }) = hint.filter(|h| h.v >= v) {
            if let Some(y) = self.down_row::<AVX2>(x, xp, hv, hu / TILE * TILE) {
                return Some(y);
            }
        }
        let xf = xp.map(|c| c as f64);
        let mut i = 0;
        while let Some(t) = lists.tile(self, Search::Downward, i) {
            i += 1;
            let (top, bottom, left, _) = self.pixels_of(t);
            if !self.reaches(t, (v, v), (u, u)) || !self.may_match(t, xf) {
                continue;
            }
            for vy in top.max(v)..=bottom {
                if let Some(y) = self.down_row::<AVX2>(x, xp, vy, left) {
                    return Some(y);
                }
            }
        }
        None
    }
}

/// How many pixels ahead the hint pass asks for its partners' data
/// ([`Tiled::prefetch_point`]; 16, 32 and 48 all help, 32 a little most).
const AHEAD: usize = 32;

impl Tiled<'_> {
    /// Asks the CPU to bring in what the hint pass reads of pixel `q`: its
    /// window and coordinates. A partner lies rows away from its pixel, so
    /// those loads missed the cache: on generated room 04's level frame
    /// they were the pass's hottest instructions, and the pass took 1.03–
    /// 1.25 ms; with these prefetches and each pixel's row and column
    /// found once ([`Px`]), 0.94–0.96 (medians of 3–4 runs of 16 frames,
    /// alternated).
    #[inline(always)]
    fn prefetch_point(&self, q: usize) {
        prefetch(self.o_lo, q);
        prefetch(self.o_hi, q);
        prefetch(self.a, q);
        prefetch(&self.pts.x, q);
        prefetch(self.y_valid, q);
        prefetch(&self.pts.z, q);
    }

    /// Whether `q` is in the window of `x` or `x` in the window of `q`
    /// (both live, distinct pixels).
    fn related(&self, x: Px, q: Px) -> bool {
        x.i != q.i && (self.holds(x, q) || self.holds(q, x))
    }

    /// Whether the window of `p` holds pixel `y`: rows v_p − o_hi … v_p −
    /// o_lo, columns u_p ± a.
    #[inline(always)]
    fn holds(&self, p: Px, y: Px) -> bool {
        y.v + self.o_lo[p.i] as usize <= p.v
            && y.v + self.o_hi[p.i] as usize >= p.v
            && p.u.abs_diff(y.u) <= self.a[p.i] as usize
    }

    /// A pivot in row `vy` (≥ x's row) of the tile starting at column
    /// `left` whose window holds the pixel `x` (at `xp`), compatible with it.
    #[inline(always)]
    fn down_row<const AVX2: bool>(&self, x: Px, xp: [f32; 3], vy: usize, left: usize) -> Option<usize> {
        let Px { i: xi, u, v } = x;
        let (row, dv) = (vy * self.w, (vy - v) as u32);
        if left + LANES <= self.w {
            let start = row + left;
            let lane = |v: &[u32]| -> [u32; LANES] { v[start..start + LANES].try_into().expect("eight") };
            let (lo, hi, reach) = (lane(self.o_lo), lane(self.o_hi), lane(self.a));
            let mut inside = 0u32;
            for i in 0..LANES {
                let du = ((left + i) as u32).abs_diff(u as u32);
                inside |= (((dv >= lo[i]) & (dv <= hi[i]) & (du <= reach[i])) as u32) << i;
            }
            if (start..start + LANES).contains(&xi) {
                inside &= !(1 << (xi - start));
            }
            // Symmetric bit for bit: x against y is y against x.
            let hits = if inside != 0 { self.lanes::<AVX2>(xp, start) & inside } else { 0 };
            return (hits != 0).then(|| start + hits.trailing_zeros() as usize);
        }
        (left..self.w)
            .map(|uy| Px { i: row + uy, u: uy, v: vy })
            .find(|&y| y.i != x.i && self.holds(y, x) && compatible(self.c, self.q(y.i), xp))
            .map(|y| y.i)
    }
}

/// For the pivots of one tile, the tiles a search of theirs can find a
/// partner in: tiles that some pivot's window reaches (upward) or whose
/// pivots' windows can reach some pixel of the tile (downward), and whose
/// boxes may match the tile's box ([`Reach::boxes_may_match`]; a rejected
/// pair rejects every pivot of the tile, the box test being implied by the
/// point test). Built once per tile and search, when its first pivot needs
/// it: a failing search walks only these tiles instead of every tile of
/// its window (on milk_cartoon's level frame 13 M tiles were visited, 12 k
/// of them kept).
#[derive(Default)]
struct TileLists {
    /// The pivots' tile.
    pivot: usize,
    /// The search `tiles` is for, if any since [`TileLists::start`].
    search: Option<Search>,
    /// The rows of tiles not listed yet: a list grows a row at a time, as
    /// far as its pivots' searches go (most stop in the first rows).
    rows: std::ops::Range<usize>,
    tiles: Vec<u32>,
}

impl TileLists {
    /// The pivots that follow belong to tile `pivot`.
    fn start(&mut self, pivot: usize) {
        (self.pivot, self.search) = (pivot, None);
    }

    /// Tile `i` of the list of `search` for the current pivot tile, or
    /// `None` past its end.
    #[inline(always)]
    fn tile(&mut self, f: &Tiled, search: Search, i: usize) -> Option<usize> {
        if self.search != Some(search) {
            self.begin(f, search);
        }
        while i >= self.tiles.len() {
            let ty = self.rows.next()?;
            self.add_row(f, search, ty);
        }
        Some(self.tiles[i] as usize)
    }

    fn begin(&mut self, f: &Tiled, search: Search) {
        self.search = Some(search);
        self.tiles.clear();
        self.rows = 0..0;
        let p = &f.tiles[self.pivot];
        let (top, bottom, _, _) = f.pixels_of(self.pivot);
        if p.is_empty() {
            return; // no live pivot
        }
        self.rows = match search {
            // The rows of the union of the pivots' windows.
            Search::Upward => match bottom.checked_sub(p.o_lo as usize) {
                Some(v1) => top.saturating_sub(p.o_hi as usize) / TILE..v1 / TILE + 1,
                None => 0..0,
            },
            Search::Downward => top / TILE..f.h.div_ceil(TILE),
        };
    }

    fn add_row(&mut self, f: &Tiled, search: Search, ty: usize) {
        let p = &f.tiles[self.pivot];
        let (top, bottom, left, right) = f.pixels_of(self.pivot);
        let boxed = |t: usize| {
            let q = &f.tiles[t];
            !q.is_empty() && f.reach.boxes_may_match((wide(p.lo), wide(p.hi)), (wide(q.lo), wide(q.hi)))
        };
        let row_top = ty * TILE;
        match search {
            Search::Upward => {
                let (u0, u1) = (left.saturating_sub(p.a as usize), (right + p.a as usize).min(f.w - 1));
                let row = ty * f.across;
                self.tiles.extend((row + u0 / TILE..=row + u1 / TILE).filter(|&t| boxed(t)).map(|t| t as u32));
            }
            Search::Downward => {
                let (row_hi, row_a) = f.row_reach[ty];
                if row_top > bottom + row_hi as usize {
                    return; // no pivot of this tile row reaches up to the tile
                }
                let (c0, c1) =
                    (left.saturating_sub(row_a as usize) / TILE, (right + row_a as usize).min(f.w - 1) / TILE);
                // Tiles with a pivot that may reach some pixel of this tile.
                let row = ty * f.across;
                let reached = (row + c0..=row + c1).filter(|&t| f.reaches(t, (top, bottom), (left, right)) && boxed(t));
                self.tiles.extend(reached.map(|t| t as u32));
            }
        }
    }
}

/// Which search a pass runs.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Search {
    Upward,
    Downward,
}

impl Tiled<'_> {
    #[inline(always)]
    fn search<const AVX2: bool>(
        &self,
        x: Px,
        hint: Option<Px>,
        search: Search,
        lists: &mut TileLists,
    ) -> Option<usize> {
        match search {
            Search::Upward => self.upward::<AVX2>(x, hint, lists),
            Search::Downward => self.downward::<AVX2>(x, hint, lists),
        }
    }

    /// The same searches compiled for AVX2, with the eight-lane predicate
    /// in one register ([`lanes::avx2`]); the bounds code is the same
    /// source, and Rust never contracts `*` and `+` into fused multiply-adds.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn search_avx2(&self, x: Px, hint: Option<Px>, search: Search, lists: &mut TileLists) -> Option<usize> {
        self.search::<true>(x, hint, search, lists)
    }
}

/// The searches for this CPU: AVX2 when it has it (checked once per frame).
fn searcher<'f>(f: &'f Tiled<'f>) -> impl Fn(Px, Option<Px>, Search, &mut TileLists) -> Option<usize> + Sync + 'f {
    #[cfg(target_arch = "x86_64")]
    let avx2 = std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    let avx2 = false;
    move |x, hint, search, lists| {
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: the CPU was just checked to support AVX2.
            return unsafe { f.search_avx2(x, hint, search, lists) };
        }
        let _ = avx2;
        f.search::<false>(x, hint, search, lists)
    }
}

/// The proper mask of `cloud` with the predicate on `pts` (the cloud
/// itself, or its level-frame rotation with NaN where invalid).
/// With fresh buffers ([`Proper::detect_within`] reuses them).
pub fn detect(cloud: &Cloud, pts: &Cloud, consts: &WindowConsts, c: &PredicateConsts) -> Mask {
    let mut full = super::full::Full::new();
    let (mask, partner) = full.detect_with_partners(cloud, pts, c);
    Proper::default().detect_within(cloud, pts, consts, c, mask, partner)
}

impl Proper {
    /// [`detect`] given the full mask of the same cloud, frame and
    /// predicate (from cpu-full's reused buffers: the proper mask is a
    /// subset of it) and a partner per pixel ([`super::full::NO_PARTNER`] or
    /// any pixel: only a hint, each tried pair is decided by the predicate).
    pub fn detect_within(
        &mut self,
        cloud: &Cloud,
        pts: &Cloud,
        consts: &WindowConsts,
        c: &PredicateConsts,
        full: &Mask,
        partner: &[AtomicU32],
    ) -> Mask {
        assert_eq!((full.width, full.height), (cloud.width(), cloud.height()), "the full mask of this cloud");
        assert_eq!(partner.len(), cloud.len(), "a partner per pixel");
        if cloud.is_empty() {
            return Mask::new(cloud.width(), cloud.height(), vec![]);
        }
        let mut marks = std::mem::take(&mut self.marks);
        marks.iter_mut().for_each(|m| *m.get_mut() = 0);
        marks.resize_with(cloud.len(), || AtomicU8::new(0));
        let mut lists = std::mem::take(&mut self.lists);
        let mask = search(&Tiled::new(self, cloud, pts, full, consts, c), full, partner, &marks, &mut lists);
        self.lists = lists;
        self.marks = marks;
        mask
    }
}

/// The proper mask from the prepared tables, the full mask and its
/// partners, with `marks` (all 0) for the marks.
/// `lists` holds one [`TileLists`] a row of tiles (kept between frames).
fn search(f: &Tiled, full: &Mask, partner: &[AtomicU32], marks: &[AtomicU8], lists: &mut Vec<TileLists>) -> Mask {
    let (w, h, c) = (f.w, f.h, f.c);
    // A pair found by one search marks both its points (the predicate is
    // symmetric and each point is an obstacle). Marks only go from 0 to 1,
    // each justified by a compatible pair of the proper policy, so neither
    // the order nor a lost race changes the final mask; a pixel marked
    // already skips its searches.
    let search = searcher(f);
    let mark = |i: usize| marks[i].store(1, Ordering::Relaxed);
    let marked = |i: usize| marks[i].load(Ordering::Relaxed) != 0;
    // Pivots go tile by tile, so that each tile's list is built once a search.
    let rows = h.div_ceil(TILE);
    lists.resize_with(rows, TileLists::default);
    let mut pass = |search_kind: Search| {
        lists[..rows].par_iter_mut().enumerate().for_each(|(ty, lists)| {
            let mut hint = None;
            for tx in 0..f.across {
                lists.start(ty * f.across + tx);
                for v in ty * TILE..(ty * TILE + TILE).min(h) {
                    for u in tx * TILE..(tx * TILE + TILE).min(w) {
                        let x = v * w + u;
                        if full.data[x] == 0 || marked(x) {
                            continue;
                        }
                        if let Some(q) = search(Px { i: x, u, v }, hint, search_kind, lists) {
                            mark(x);
                            mark(q);
                            hint = Some(f.px(q));
                        }
                    }
                }
            }
        })
    };
    // First each point's partner in the full mask, where its window or
    // the partner's holds the other (most of them).
    partner.par_chunks(w).enumerate().for_each(|(v, row)| {
        for ((u, x), q) in (0..).zip(v * w..).zip(row) {
            if let Some(ahead) = partner.get(x + AHEAD) {
                f.prefetch_point(ahead.load(Ordering::Relaxed) as usize);
            }
            let q = q.load(Ordering::Relaxed) as usize;
            let live = full.data[x] != 0 && q < w * h && !marked(x);
            if live && f.related(Px { i: x, u, v }, f.px(q)) && compatible(c, f.q(x), f.q(q)) {
                mark(x);
                mark(q);
            }
        }
    });
    pass(Search::Upward);
    // Downward only for pixels no pair has marked yet.
    pass(Search::Downward);
    Mask::new(w as u32, h as u32, marks.par_iter().map(|m| m.load(Ordering::Relaxed)).collect())
}

/// Asks the CPU to bring `v[i]`'s cache line in; nothing when `i` is out
/// of bounds. What it buys: [`Tiled::prefetch_point`], [`FILL_AHEAD`].
#[inline(always)]
fn prefetch<T>(v: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(r) = v.get(i) {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        // SAFETY: `r` is a reference into `v`, so the address is valid; a
        // prefetch writes nothing, returns nothing and cannot fault, so
        // no value the program computes depends on it.
        unsafe { _mm_prefetch::<_MM_HINT_T0>((r as *const T).cast()) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (v, i);
}
