//! A cell's candidate cells (those whose boxes may match its box), made
//! ring by ring on demand: the search asks for the next ring only when
//! the rings so far left a pivot without a partner. On a noisy surface
//! most leaves find theirs in the first cell tried (generated room 04: 18
//! cells looked at per filled cell, all its leaves together, of 45 listed),
//! so a whole list, probed and ranked, was mostly made for nothing (a
//! quarter of cpu-full's instructions there).
//!
//! Where the grid has oblique bounds, a candidate must also pass the
//! cells' ([`Oblique::may_match`] of the two cells' bounds): a tilted
//! plane's neighbours match its box but not its bounds, and a candidate
//! dropped here is one every leaf of the cell would have tested and
//! dropped (the bounds are monotone: a leaf's lie within its cell's).
//! Generated room 01's camera frame: half of the candidates its leaves
//! looked at; milk_cartoon's, 0.87.
use super::{set_bits, Grid, Oblique, Tally, RANKS};
use crate::cpu::bounds::{wide_box, Reach};

/// A cell's probe: the layers of cells (along y) that may hold partners,
/// in the order their candidates come, and the next ring to make.
#[derive(Default)]
pub struct Probe {
    layers: Vec<Layer>,
    home: [usize; 3],
    /// The cell's box.
    lo: [f64; 3],
    hi: [f64; 3],
    next: usize,
    /// The widest ring any layer reaches (capped at the last rank's).
    last: usize,
    /// The farther rings' candidates before their ranking.
    probed: Vec<(u32, u32)>,
    /// The cell's oblique bounds (where the grid has them), and what
    /// they did to the candidates made so far (the search adds it to its
    /// own tally).
    oblique: Option<Oblique>,
    pub tally: Tally,
}

impl Grid {
    /// Whether cell `t` (its box matched) passes the cells' oblique bounds
    /// `own` (none: the grid has none), counted in `tally`.
    #[inline(always)]
    fn oblique_passes(&self, own: &Option<Oblique>, tally: &mut Tally, t: u32) -> bool {
        own.as_ref().is_none_or(|o| !tally.rules_out(o, self.cell_oblique(t as usize)))
    }
}

/// A layer of cells and the cell ranges its cone reaches.
#[derive(Clone, Copy)]
struct Layer {
    /// |cy − home − best_up|, capped: the height part of a rank.
    up: usize,
    cy: usize,
    xs: (usize, usize),
    zs: (usize, usize),
}

/// The last ring a rank tells apart: it holds every farther one too.
const LAST: usize = RANKS - 1;
/// Rings made one at a time; the farther ones come all at once.
const EAGER: usize = 1;
/// Candidates of a cell up to which they are sorted in place.
const FEW_CANDIDATES: usize = 16;

impl Grid {
    /// Starts `p` on slot `s`: its layers and their reach, no candidate yet.
    ///
    /// The candidates come (over the calls of [`Grid::next_ring`]) in the
    /// order of a rank, horizontal ring (Chebyshev, in cells, around the
    /// cell) first, then the distance of the layer from the band's middle
    /// height (where partners are likeliest: nearer cells hold many pairs
    /// just under H_T), each capped at [`RANKS`]` − 1`; cells of one rank
    /// in probing order (y, then z, then x ascending). A ring's candidates
    /// need no sort: its layers are visited in rank order, each layer's
    /// cells in probing order.
    ///
    /// Inlined, so that the search's AVX2 copy has its own (no libm call
    /// for the rounding: generated room 04's camera frame, 0.985 of
    /// cpu-full's instructions with `next_ring` inlined too).
    #[inline(always)]
    pub fn probe(&self, reach: &Reach, s: usize, p: &mut Probe) {
        let (lo, hi) = wide_box(&self.boxes[s]);
        let range = |a: usize, lo: f64, hi: f64| (self.coord(a, lo), self.coord(a, hi));
        let best_up = (reach.mid_dy() / self.cell).round() as usize;
        let k = self.filled[s] as usize;
        let home = [k % self.dims[0], k / self.dims[0] % self.dims[1], k / self.dims[0] / self.dims[1]];
        p.layers.clear();
        let (y0, y1) = range(1, lo[1] - reach.max_dy(), hi[1] + reach.max_dy());
        let mut last = 0;
        for cy in y0..=y1 {
            // A layer of cells whose heights all lie within H_T of the box's,
            // or beyond H_max, holds no partner; the others reach as far
            // horizontally as the cone at their largest |dy| (a double cone,
            // not a cylinder: 0.66–0.87 of the cells probed on the shared
            // Kinect frames and two generated rooms; all on KITTI's stereo
            // frame, whose cells of ~1 m each span the whole band).
            // Exact: a cell's box lies in its layer's heights, and every
            // bound grows with the box (see `Reach::boxes_may_match`).
            let (ly0, ly1) = self.layer_heights(cy, reach.pad());
            let (dy_min, dy_max) = reach.dy_range((lo[1], hi[1]), (ly0, ly1));
            if !reach.band_meets(dy_min, dy_max) {
                continue;
            }
            let r = reach.radius(dy_max);
            let (xs, zs) = (range(0, lo[0] - r, hi[0] + r), range(2, lo[2] - r, hi[2] + r));
            // The ranges hold the cell itself (its box lies in it).
            let widest = (home[0] - xs.0).max(xs.1 - home[0]).max(home[2] - zs.0).max(zs.1 - home[2]);
            last = last.max(widest.min(LAST));
            let up = cy.abs_diff(home[1]).abs_diff(best_up).min(LAST);
            // In rank order, stably: by height rank, then y.
            let at = p.layers.partition_point(|l| l.up <= up);
            p.layers.insert(at, Layer { up, cy, xs, zs });
        }
        (p.home, p.lo, p.hi, p.next, p.last) = (home, lo, hi, 0, last);
        (p.oblique, p.tally) = (self.has_oblique().then(|| *self.cell_oblique(s)), Tally::default());
    }

    /// Appends to `out` the next ring's candidates of `p`'s cell (each:
    /// its rank, its slot), in rank order; from ring [`EAGER`] on, every
    /// remaining ring's at once. False when every ring is made.
    #[inline(always)]
    pub fn next_ring(&self, reach: &Reach, p: &mut Probe, out: &mut Vec<(u32, u32)>) -> bool {
        let r = p.next;
        if r > p.last || p.layers.is_empty() {
            return false;
        }
        match r < EAGER {
            true => {
                self.ring(reach, p, r, out);
                p.next += 1;
            }
            false => {
                self.rings_from(reach, p, r, out);
                p.next = p.last + 1;
            }
        }
        true
    }

    /// Ring `r` (< [`LAST`]) of `p`'s cell into `out`: no sort, every
    /// cell of it has the ring's part of the rank and the layers come in
    /// rank order.
    fn ring(&self, reach: &Reach, p: &mut Probe, r: usize, out: &mut Vec<(u32, u32)>) {
        let [hx, _, hz] = p.home;
        let cell = (p.lo, p.hi);
        let (own, tally) = (&p.oblique, &mut p.tally);
        for l in &p.layers {
            let rank = (r * RANKS + l.up) as u32;
            let mut take = |k: usize| {
                let t = self.slot[k];
                if reach.boxes_may_match(cell, wide_box(&self.boxes[t as usize])) && self.oblique_passes(own, tally, t)
                {
                    out.push((rank, t));
                }
            };
            if r == 0 {
                // The cell's own column: one cell a layer (which the
                // layer's ranges hold), its bit read directly.
                let k = (hz * self.dims[1] + l.cy) * self.dims[0] + hx;
                if self.is_filled(k) {
                    take(k);
                }
                continue;
            }
            let ((x0, x1), (z0, z1)) = (l.xs, l.zs);
            // The rows of the ring, and in each its cells left to right:
            // the whole row within it where the row is its side, else its
            // two ends (a bit each).
            for cz in z0.max(hz.saturating_sub(r))..=z1.min(hz + r) {
                let row = (cz * self.dims[1] + l.cy) * self.dims[0];
                if cz.abs_diff(hz) == r {
                    self.each_filled_in(row, x0.max(hx.saturating_sub(r)), x1.min(hx + r), |cx| take(row + cx));
                    continue;
                }
                for cx in [hx.wrapping_sub(r), hx + r] {
                    if (x0..=x1).contains(&cx) && self.is_filled(row + cx) {
                        take(row + cx);
                    }
                }
            }
        }
    }

    /// Every ring from `r` on of `p`'s cell into `out`, ranked by a
    /// counting sort (the ranks are few; a comparison sort of a cell's few
    /// dozen candidates was a tenth of cpu-full's instructions on generated
    /// room 04), stably, so that a rank's cells keep the probing order; a
    /// few (a sparse cloud's cells: KITTI's) by std's stable sort, whose
    /// scratch for so few stays on the stack.
    fn rings_from(&self, reach: &Reach, p: &mut Probe, r: usize, out: &mut Vec<(u32, u32)>) {
        let [hx, _, hz] = p.home;
        let cell = (p.lo, p.hi);
        let (own, tally, probed) = (&p.oblique, &mut p.tally, &mut p.probed);
        probed.clear();
        for l in &p.layers {
            let ((x0, x1), (z0, z1)) = (l.xs, l.zs);
            for cz in z0..=z1 {
                let row = (cz * self.dims[1] + l.cy) * self.dims[0];
                let dz = cz.abs_diff(hz);
                // The row's cells of ring r or farther: all of it where the
                // row is that far, else the parts beyond the ring's ends.
                let parts = match dz >= r {
                    true => [Some((x0, x1)), None],
                    false => [(hx >= x0 + r).then(|| (x0, hx - r)), (hx + r <= x1).then(|| (hx + r, x1))],
                };
                for (a, b) in parts.into_iter().flatten() {
                    self.each_filled_in(row, a, b, |cx| {
                        let t = self.slot[row + cx];
                        if reach.boxes_may_match(cell, wide_box(&self.boxes[t as usize]))
                            && self.oblique_passes(own, tally, t)
                        {
                            let ring = cx.abs_diff(hx).max(dz).min(LAST);
                            probed.push(((ring * RANKS + l.up) as u32, t));
                        }
                    });
                }
            }
        }
        let base = out.len();
        if probed.len() <= FEW_CANDIDATES {
            out.extend_from_slice(probed);
            out[base..].sort_by_key(|c| c.0);
            return;
        }
        let mut first = [0u32; RANKS * RANKS];
        for c in probed.iter() {
            first[c.0 as usize] += 1;
        }
        let mut sum = base as u32;
        for f in first.iter_mut() {
            (*f, sum) = (sum, sum + *f);
        }
        out.resize(base + probed.len(), (0, 0));
        for &c in probed.iter() {
            let at = &mut first[c.0 as usize];
            out[*at as usize] = c;
            *at += 1;
        }
    }

    /// Whether the cell of index `k` holds points.
    fn is_filled(&self, k: usize) -> bool {
        self.occupied[k / 64] >> (k % 64) & 1 == 1
    }

    /// Into `out`, every candidate of slot `s` in rank order (see
    /// [`Grid::probe`]): the whole list at once (vk-full's tables).
    pub fn candidates(&self, reach: &Reach, s: usize, out: &mut Vec<(u32, u32)>, p: &mut Probe) {
        self.probe(reach, s, p);
        out.clear();
        while self.next_ring(reach, p, out) {}
    }

    /// Calls `f` with the x coordinates in `x0..=x1` (x0 ≤ x1) of the
    /// filled cells of the row of cells starting at index `row`, ascending:
    /// 64 cells a word of `occupied`. Plain loops, not an iterator of
    /// iterators (generated room 04's camera frame: 0.995 of cpu-full's
    /// instructions).
    #[inline(always)]
    pub(super) fn each_filled_in(&self, row: usize, x0: usize, x1: usize, mut f: impl FnMut(usize)) {
        let mut from = x0;
        while from <= x1 {
            let (len, k) = ((x1 + 1 - from).min(64), row + from);
            let (w, off) = (k / 64, k % 64);
            // Two words shifted into one (`occupied` has a word past the
            // cells); the bits past the range dropped.
            let two = (self.occupied[w] >> off) | ((self.occupied[w + 1] << 1) << (63 - off));
            let bits = two & (u64::MAX >> (64 - len)); // 1 ≤ len ≤ 64
            set_bits(bits).for_each(|b| f(from + b));
            from += 64;
        }
    }

    /// Heights bounding every point of the layer of cells `cy`: its fine
    /// coordinates' span in metres, widened by `pad` (far more than the
    /// rounding of [`super::fine_of`]), and open at the grid's first and
    /// last layers (where [`Grid::coord`] and `fine_of` clamp).
    fn layer_heights(&self, cy: usize, pad: f64) -> (f64, f64) {
        let f0 = self.lo[1] as f64 + (cy << self.shift) as f64;
        let y0 = if cy == 0 { f64::NEG_INFINITY } else { f0 / self.inv - pad };
        let last = cy + 1 >= self.dims[1];
        let y1 = if last { f64::INFINITY } else { (f0 + (1u64 << self.shift) as f64) / self.inv + pad };
        (y0, y1)
    }

    /// The cell coordinate of `value` on `axis`, clamped to the grid: the
    /// points' own rule, so that every point lies in the cells spanned by
    /// any interval holding it (the rule is monotone).
    fn coord(&self, axis: usize, value: f64) -> usize {
        let r = super::fine_of(value, self.inv) as i64 - self.lo[axis] as i64;
        (r.max(0) >> self.shift).min(self.dims[axis] as i64 - 1) as usize
    }
}
