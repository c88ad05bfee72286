//! cpu-full's search over its [`Grid`]: leaf by leaf of pivots, the
//! candidate cells nearest first (but the one where the last leaf found
//! partners, and in each cell its leaf where they were found), their leaves
//! whose boxes (and oblique bounds, where the grid has them) may match the
//! pivots' leaf, and in each such leaf the first
//! partner of every pivot not yet marked, eight candidates a step.
use super::grid::{Grid, Leaf, Probe, Tally};
use crate::cpu::bounds::{wide, wide_box, Reach, SLACK};
use crate::cpu::lanes::{self, Row, LANES};
use crate::method::compatible;
use crate::params::PredicateConsts;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering::Relaxed};

/// One frame's search.
pub struct Search<'a> {
    grid: &'a Grid,
    reach: Reach,
    c: PredicateConsts,
    /// Per sorted point: marked. Marks only go from false to true, each
    /// justified by a compatible pair, so neither the order of the cells
    /// nor a lost race between threads changes the final mask.
    found: &'a [AtomicBool],
    /// Per pixel, when asked for: the pixel of a partner found for it (any
    /// of them, each write a compatible pair), for the `cpu` backend to
    /// try first.
    partner: Option<&'a [AtomicU32]>,
    /// Where the grid has oblique bounds: the boxes that matched and,
    /// of those, the ones whose oblique bounds did not.
    tally: [AtomicU64; 2],
}

/// Leaves of a candidate cell whose boxes are tested one by one, before
/// the rest's all at once (a cell has at most 64 leaves: one bit each).
const ONE_BY_ONE: usize = 4;

/// No leaf of a candidate cell has given partners yet.
const NO_HINT: u32 = u32::MAX;
/// Points of a pivots' leaf up to which their box tests against a long
/// leaf run at once ([`Search::near_flags`]).
const NEAR_RUN: usize = 128;

/// A thread's buffers: a leaf's pivots not yet marked, a cell's candidates
/// made so far (each: the leaf of it that last gave partners, or
/// [`NO_HINT`]; the cell's slot), and the cell's [`Probe`], which makes
/// them a ring at a time.
type Scratch = (Vec<u32>, Vec<(u32, u32)>, Probe);

impl<'a> Search<'a> {
    /// Marks in `found` (one per sorted point, all false) every point of
    /// `grid` with a partner under the predicate `c`; where the grid has
    /// oblique bounds, how much they pruned.
    pub fn run(
        grid: &'a Grid,
        c: &PredicateConsts,
        found: &'a [AtomicBool],
        partner: Option<&'a [AtomicU32]>,
    ) -> Option<Tally> {
        let tally = Default::default();
        let s = Search { grid, reach: Reach::new(c, grid.cell * SLACK), c: *c, found, partner, tally };
        s.all();
        let [matched, ruled_out] = s.tally.map(AtomicU64::into_inner);
        grid.has_oblique().then_some(Tally { matched, ruled_out })
    }

    /// Marks `p` and `q`, a compatible pair.
    #[inline(always)]
    fn pair_found(&self, p: usize, q: usize) {
        self.found[p].store(true, Relaxed);
        self.found[q].store(true, Relaxed);
        if let Some(partner) = self.partner {
            let (pp, pq) = (self.grid.pixel[p], self.grid.pixel[q]);
            partner[pp as usize].store(pq, Relaxed);
            partner[pq as usize].store(pp, Relaxed);
        }
    }

    fn all(&self) {
        #[cfg(target_arch = "x86_64")]
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let avx2 = false;
        let oblique = self.grid.has_oblique();
        (0..self.grid.filled.len()).into_par_iter().for_each_init(Scratch::default, |scratch, slot| {
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: the CPU was just checked to support AVX2.
                return unsafe {
                    match oblique {
                        true => self.cell_avx2::<true>(slot, scratch),
                        false => self.cell_avx2::<false>(slot, scratch),
                    }
                };
            }
            let _ = avx2;
            match oblique {
                true => self.cell::<false, true>(slot, scratch),
                false => self.cell::<false, false>(slot, scratch),
            }
        });
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn cell_avx2<const OB: bool>(&self, slot: usize, scratch: &mut Scratch) {
        self.cell::<true, OB>(slot, scratch)
    }

    /// The pivots of cell `slot`, leaf by leaf; with `OB`, the grid's
    /// oblique bounds tested after each box that matched.
    #[inline(always)]
    fn cell<const AVX2: bool, const OB: bool>(&self, slot: usize, (left, candidates, probe): &mut Scratch) {
        let (grid, reach) = (self.grid, &self.reach);
        grid.probe(reach, slot, probe);
        candidates.clear();
        let mut near = [0u8; NEAR_RUN];
        // A tilted plane's boxes match where its oblique bounds do not (see
        // `grid::Oblique`): with OB, tested after each box that matched.
        let mut tally = Tally::default();
        let own_oblique = if OB { grid.leaf_oblique(slot) } else { &[] };
        for (ai, a) in grid.leaves(slot).iter().enumerate() {
            let ab = a.bounds();
            // The pivots not yet marked, without a branch or a capacity
            // check each (room 04's camera stream: 0.994 of the instructions).
            left.clear();
            left.resize((a.end - a.start) as usize, 0);
            let mut kept = 0;
            for p in a.start..a.end {
                left[kept] = p;
                kept += !self.found[p as usize].load(Relaxed) as usize;
            }
            left.truncate(kept);
            // The candidate where this leaf's pivots last found partners
            // goes first for the next leaf (see below).
            let mut last_hit = 0;
            let mut next = 0;
            'cells: while !left.is_empty() {
                let Some(candidate) = candidates.get_mut(next) else {
                    // The next ring's candidates, only now that a pivot
                    // is left after the cells made so far. The ranks are
                    // spent: the same field keeps each one's hint (below).
                    let made = candidates.len();
                    if !grid.next_ring(reach, probe, candidates) {
                        break;
                    }
                    candidates[made..].iter_mut().for_each(|c| c.0 = NO_HINT);
                    continue;
                };
                let j = next;
                next += 1;
                let (hint, t) = (candidate.0 as usize, candidate.1 as usize);
                if !reach.boxes_may_match(ab, wide_box(&grid.boxes[t]))
                    || OB && tally.rules_out(&own_oblique[ai], grid.cell_oblique(t))
                {
                    continue;
                }
                // Bit i: leaf i of t is still to be looked at. The first few
                // are tested as they come (a leaf of pivots is most often
                // done within them); if it is not, the others' tests run at
                // once, without a branch each (on a noisy surface one that
                // mispredicts about half the time: 14 % of milk_cartoon's
                // camera frame). Before them all, the hint: the leaf of t
                // where the leaves of this cell before found partners last
                // (neighbours' partners are neighbours: 0.82–0.85 of the
                // time on grabber's camera frame, 0.93–0.99 on the other
                // shared frames; 12–30 % fewer pivots tested against a leaf).
                let leaves = grid.leaves(t);
                let first = leaves.len().min(ONE_BY_ONE);
                let (mut todo, mut rest_tested) = ((1u64 << first) - 1, first == leaves.len());
                let mut hint_first = hint < leaves.len();
                loop {
                    if todo == 0 && !hint_first {
                        if rest_tested {
                            break;
                        }
                        rest_tested = true;
                        // Layer by layer of t's sub-cubes along z, a layer
                        // whose box cannot match ruled out whole (its box
                        // holds each of its leaves' boxes, and the test is
                        // monotone in the box, so each of them would fail):
                        // 0.77–0.84 / 0.87–0.95 of cpu-full's time on
                        // milk_cartoon / tum's camera frames and 0.83–0.88
                        // on generated room 01's (binaries alternated, two
                        // runs), where most of these tests failed one by one.
                        let layers = grid.z_layers(t);
                        for (z, layer) in layers.boxes.iter().enumerate() {
                            let (from, to) = ((layers.start[z] as usize).max(first), layers.start[z + 1] as usize);
                            if from >= to || !reach.boxes_may_match(ab, wide_box(layer)) {
                                continue;
                            }
                            for (i, b) in leaves[..to].iter().enumerate().skip(from) {
                                // The hint was looked at already.
                                todo |= ((i != hint && reach.boxes_may_match(ab, b.bounds())) as u64) << i;
                            }
                        }
                        continue;
                    }
                    let i = if hint_first { hint } else { todo.trailing_zeros() as usize };
                    todo &= !(1u64 << i);
                    let one_by_one = i < first || hint_first;
                    hint_first = false;
                    let b = &leaves[i];
                    if one_by_one && !reach.boxes_may_match(ab, b.bounds())
                        || OB && tally.rules_out(&own_oblique[ai], &grid.leaf_oblique(t)[i])
                    {
                        continue;
                    }
                    if reach.boxes_surely_match(ab, b.bounds()) {
                        for r in [a.start..a.end, b.start..b.end] {
                            self.found[r.start as usize..r.end as usize].iter().for_each(|f| f.store(true, Relaxed));
                        }
                        if let Some(partner) = self.partner {
                            // Every point of a with every point of b.
                            let (pa, pb) = (grid.pixel[a.start as usize], grid.pixel[b.start as usize]);
                            let pixels = |r: std::ops::Range<u32>| grid.pixel[r.start as usize..r.end as usize].iter();
                            pixels(a.start..a.end).for_each(|&p| partner[p as usize].store(pb, Relaxed));
                            pixels(b.start..b.end).for_each(|&q| partner[q as usize].store(pa, Relaxed));
                        }
                        last_hit = j;
                        break 'cells;
                    }
                    // The pivots still without a partner, kept in place
                    // (a loop, not `retain`: a closure would not inherit AVX2).
                    let mut kept = 0;
                    if let Some((from, near)) = self.near_flags(left, b, &mut near) {
                        for i in 0..left.len() {
                            let p = left[i] as usize;
                            let near = near[p - from] != 0;
                            let paired = self.found[p].load(Relaxed) || near && self.hit_pair::<AVX2>(p, b);
                            if !paired {
                                left[kept] = p as u32;
                                kept += 1;
                            }
                        }
                    } else {
                        for i in 0..left.len() {
                            let p = left[i] as usize;
                            if !self.found[p].load(Relaxed) && !self.pair::<AVX2>(p, b) {
                                left[kept] = p as u32;
                                kept += 1;
                            }
                        }
                    }
                    if kept < left.len() {
                        last_hit = j;
                        candidate.0 = i as u32;
                    }
                    left.truncate(kept);
                    if left.is_empty() {
                        break 'cells;
                    }
                }
            }
            // Move to front: a cell's leaves are neighbours, so their
            // partners most often lie in the same candidate cell, which the
            // fixed order (nearest first) may put far down the list (it
            // cannot know which side of a surface its partners are on). Only
            // the order of the cells changes, never which pairs are decided.
            // Measured (cpu-full, alternating in one process, medians of
            // 15): grabber 0.71 (camera) and 0.93 (level) of the time, tum
            // 0.94–0.96, milk_cartoon 0.93 / 1.0, KITTI stereo 0.99–1.0.
            if last_hit > 0 {
                candidates[..=last_hit].rotate_right(1);
            }
        }
        if OB {
            // With the cells' own, where the probe made candidates.
            let t = tally.add(probe.tally);
            self.tally[0].fetch_add(t.matched, Relaxed);
            self.tally[1].fetch_add(t.ruled_out, Relaxed);
        }
    }

    /// Whether pivot `p` has a partner in leaf `b`; if so both are marked.
    #[inline(always)]
    fn pair<const AVX2: bool>(&self, p: usize, b: &Leaf) -> bool {
        let g = self.grid;
        let pp = [g.x[p], g.y[p], g.z[p]];
        // A short leaf is one step of the predicate, about the cost of this
        // test: only longer ones are worth it.
        if b.end - b.start > LANES as u32 && !self.reach.may_match(pp.map(f64::from), wide(b.lo), wide(b.hi)) {
            return false;
        }
        self.hit_pair::<AVX2>(p, b)
    }

    /// For the pivots `left` (ascending, not empty) against a long leaf `b`
    /// (more than [`LANES`] points): each one's [`Reach::may_match`] with
    /// b's box, one byte a point from the first pivot to the last (and
    /// where that run starts), every point at once (a loop the compiler
    /// vectorizes, four f64 lanes a step, where [`Search::pair`] tested
    /// each pivot on its own: the same test, the same answers). None where
    /// `b` is short (no box test), the run too long for `out`, or the
    /// pivots too sparse in it to pay for a test of every point.
    #[inline(always)]
    fn near_flags<'o>(&self, left: &[u32], b: &Leaf, out: &'o mut [u8; NEAR_RUN]) -> Option<(usize, &'o [u8])> {
        let (start, end) = (left[0] as usize, left[left.len() - 1] as usize + 1);
        if b.end - b.start <= LANES as u32 || end - start > NEAR_RUN || left.len() * 4 < end - start {
            return None;
        }
        let g = self.grid;
        let (x, y, z) = (&g.x[start..end], &g.y[start..end], &g.z[start..end]);
        let out = &mut out[..end - start];
        let (lo, hi) = b.bounds();
        for (((f, &x), &y), &z) in out.iter_mut().zip(x).zip(y).zip(z) {
            *f = self.reach.may_match([x as f64, y as f64, z as f64], lo, hi) as u8;
        }
        Some((start, out))
    }

    /// Whether pivot `p` has a partner in leaf `b` (no box test); if so
    /// both are marked.
    #[inline(always)]
    fn hit_pair<const AVX2: bool>(&self, p: usize, b: &Leaf) -> bool {
        let g = self.grid;
        let pp = [g.x[p], g.y[p], g.z[p]];
        match self.hit::<AVX2>(pp, b) {
            Some(q) => {
                self.pair_found(p, q);
                true
            }
            None => false,
        }
    }

    /// The first point of `b` compatible with `p`, eight candidates a step.
    #[inline(always)]
    fn hit<const AVX2: bool>(&self, p: [f32; 3], b: &Leaf) -> Option<usize> {
        let (g, c) = (self.grid, &self.c);
        let (start, end) = (b.start as usize, b.end as usize);
        fn row(v: &[f32], at: usize) -> &Row {
            v[at..at + LANES].try_into().expect("eight lanes")
        }
        let lanes = |at: usize| {
            let (x, y, z) = (row(&g.x, at), row(&g.y, at), row(&g.z, at));
            if AVX2 {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: AVX2 is only asked for when the CPU has it (`run`).
                unsafe {
                    lanes::avx2(c, p, x, y, z)
                }
                #[cfg(not(target_arch = "x86_64"))]
                unreachable!()
            } else {
                lanes::portable(c, p, x, y, z)
            }
        };
        if end - start < LANES {
            let len = g.x.len();
            if len < LANES {
                return (start..end).find(|&q| compatible(c, p, [g.x[q], g.y[q], g.z[q]]));
            }
            // A short leaf in one step too (most of a scan's are): eight
            // lanes around it, the bits outside it dropped. No branch per
            // point, which the scalar loop's early exit mispredicts.
            let at = start.min(len - LANES);
            let bits = lanes(at) & (((1u32 << (end - start)) - 1) << (start - at));
            return (bits != 0).then(|| at + bits.trailing_zeros() as usize);
        }
        let mut q = start;
        loop {
            // The last step overlaps the one before: a point looked at twice
            // gives the same answer.
            let at = q.min(end - LANES);
            let bits = lanes(at);
            if bits != 0 {
                return Some(at + bits.trailing_zeros() as usize);
            }
            if at + LANES >= end {
                return None;
            }
            q = at + LANES;
        }
    }
}
