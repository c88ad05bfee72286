//! cpu-full's grid: the valid points binned into cubes of H_max / 3 (or
//! larger, so that a spread-out cloud keeps at most two cells a point, and
//! 2·H_max / 3 where the finest cells would hold fewer than 100 points
//! each on average: a sparse cloud's candidate lists cost more than its
//! shorter leaves save; the frame after such a one starts there, and
//! checks exactly that it should have),
//! each cube's points sorted by sub-cube (4 × 4 × 4 a cube; octets of 2 × 2
//! × 2 of them in a cube whose sub-cubes hold few points) into leaves,
//! all as contiguous x, y, z arrays, with the tight box of each layer of
//! a cube's sub-cubes along z (a layer's leaves are one run). A leaf's box
//! is tight, so a floor's leaves are as thin as the floor and a tilted
//! plane's leaves as thin as the plane there: boxes that small reject each
//! other whole. Where asked, each leaf and cell also gets oblique bounds
//! ([`Oblique`]), which reject a tilted plane's boxes that match.
//!
//! Every buffer is kept for the next frame (a stream allocates nothing
//! once its first frame is done: fresh large buffers cost page faults).
//! The build is parallel: over chunks of pixels (a survey, then the keys
//! and a counting sort by cell in one part a thread), and over cells.
use super::keys::{self, fine_of, Inputs, KeyRule, Survey, SUB, SUB_BITS};
use crate::chunks::{self, split_at_ends};
use crate::cloud::Cloud;
use crate::cpu::bounds::{wide, Box32, SLACK};
use rayon::prelude::*;

mod candidates;
mod cells;
mod oblique;
pub use candidates::Probe;
use cells::CellTables;
#[cfg(test)]
use cells::{FEW, OCTET, SPARSE_LEAF};
pub use oblique::{Oblique, Tally, Widen};

/// Rings (horizontal) and heights a candidate's rank tells apart.
const RANKS: usize = 8;

/// Upper bound on grid cells, so memory stays small for spread-out clouds.
const MAX_CELLS: f64 = (1u64 << 22) as f64;
/// Sub-cubes a cell (a leaf is one sub-cube's points): 4³ keys in the six
/// low bits of a point's key.
const SUBS: usize = 1 << SUB_BITS;
/// Points per filled cell below which the finest cells are doubled, once.
/// Measured (cpu-full, paired in one process): the rendered 640×480 room,
/// ~40 points a cell, 0.74–0.83 of its time with cells of 2·H_max/3;
/// milk_cartoon and grabber, 250–350 a cell, 1.3–1.7× slower with them;
/// the 1280×960 room, ~155 a cell, 0.97–1.0. A cloud already coarser (a
/// spread-out scene or scan, by the cap of two cells a point) keeps its
/// cells: KITTI's stereo frame was 1.13–1.17× slower doubled again.
const SPARSE: f64 = 100.0;
/// Pixels per chunk of the parallel passes (and of a survey given to
/// [`Grid::build_surveyed`]).
pub const CHUNK: usize = 1 << 15;

/// One sub-cube's (or octet's, see `cells::SPARSE_LEAF`) points: `start..end`
/// in the sorted arrays, and their box: the min and max of f32 values, so
/// exact in f32. Kept in f32, as the cells' and layers' boxes are: half
/// the bytes of f64 (a leaf 32 bytes, not 56), which the search reads for
/// every candidate in no order the hardware's prefetchers follow. Room 04
/// (generated, noisy; its stream's grid: 7.8 k cells, 47.5 k leaves, their
/// boxes and layers 4.6 MB in f64, 2.5 in f32): 0.95–0.96 of cpu-full's
/// time in either frame (paired medians of 24 alternated runs of 20
/// frames); the shared frames and KITTI 0.96–1.04, within this host's
/// noise.
#[derive(Clone, Copy, Debug, Default)]
pub struct Leaf {
    pub start: u32,
    pub end: u32,
    pub lo: [f32; 3],
    pub hi: [f32; 3],
}

impl Leaf {
    /// The box in f64, as the pruning tests take it (exact).
    #[inline(always)]
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        (wide(self.lo), wide(self.hi))
    }
}

/// A cell's leaves by layer of sub-cubes along z (the highest bits of a
/// sub-cube's key, so each layer's leaves are one run of the cell's):
/// layer k's leaves are `start[k]..start[k + 1]`, and `boxes[k]` is the
/// tight box of their points (an empty layer's is empty, never tested).
/// A box that cannot match a pivots' leaf rules out its whole layer.
#[derive(Clone, Copy, Debug)]
pub struct ZLayers {
    pub start: [u8; SUB + 1],
    pub boxes: [Box32; SUB],
}

impl Default for ZLayers {
    fn default() -> Self {
        ZLayers { start: [0; SUB + 1], boxes: [([f32::MAX; 3], [f32::MIN; 3]); SUB] }
    }
}

/// A sub-cube's z layer is its key shifted right by this (x and y below;
/// an octet's, the lower of its two: its layer's box holds its points all
/// the same).
const LAYER_SHIFT: u32 = 2 * SUB.trailing_zeros();

/// The binned cloud, with the buffers of its build.
#[derive(Default)]
pub struct Grid {
    /// Sub-cubes per metre at the finest level (4 / the wanted cell).
    inv: f64,
    /// The lowest fine coordinate of the points, per axis.
    lo: [i32; 3],
    /// Fine coordinates per cell side: `1 << shift`.
    shift: u32,
    /// The cell side, metres.
    pub cell: f64,
    dims: [usize; 3],
    /// Cell k's slot among the filled cells (u32::MAX when empty).
    slot: Vec<u32>,
    /// Bit k % 64 of word k / 64: cell k is filled. A neighbourhood's
    /// probe reads a row of cells from here (the whole grid's bits fit the
    /// L2 cache, its slots do not) and only the filled ones' slots.
    occupied: Vec<u64>,
    /// Per slot: the cell's index (x fastest, then y, then z).
    pub filled: Vec<u32>,
    /// Per slot: the tight box (lo, hi) of the cell's points.
    pub boxes: Vec<Box32>,
    /// `points[s]..points[s + 1]`: slot s's range in the sorted arrays.
    pub points: Vec<u32>,
    /// Slot s's leaves: `leaves[leaf_base[s]..][..leaf_count[s]]` (the
    /// base leaves room for min(64, points) leaves, so the leaves of all
    /// cells take at most one entry a point).
    leaves: Vec<Leaf>,
    leaf_base: Vec<u32>,
    leaf_count: Vec<u8>,
    /// Per slot: its leaves by z layer of sub-cubes.
    z_layers: Vec<ZLayers>,
    /// Per leaf (as `leaves`) and per slot: the oblique bounds of its
    /// points, where the last build made them ([`Grid::has_oblique`]).
    oblique: Vec<Oblique>,
    cell_oblique: Vec<Oblique>,
    /// The slope of the next builds' oblique bounds, if any.
    slope: Option<f64>,
    /// The last build made oblique bounds.
    oblique_built: bool,
    /// The valid points sorted by cell and leaf (the predicate's frame).
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    /// The pixel of each sorted point.
    pub pixel: Vec<u32>,
    /// Build buffers: the keyed and the sorted (key, pixel) pairs, and the
    /// parts' own.
    keyed: Vec<(u32, u32)>,
    sorted: Vec<(u32, u32)>,
    parts: Vec<Part>,
    /// Per chunk of pixels: its usable points' count and bounds.
    surveys: Vec<Survey>,
    /// The cells some part touched, ascending.
    touched: Vec<u32>,
    /// Part p's chunks: `cuts[p]..cuts[p + 1]`.
    cuts: Vec<usize>,
    /// The last build at the finest cells found them sparse and doubled
    /// them: the next one starts doubled ([`Grid::build_coarser`]).
    coarse_first: bool,
}

/// The set bits of `word`, ascending (a cell's occupied sub-cubes, a
/// row's filled cells).
#[inline(always)]
fn set_bits(mut word: u64) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        (word != 0).then(|| {
            let b = word.trailing_zeros() as usize;
            word &= word - 1;
            b
        })
    })
}

/// `v` with exactly `n` elements, reusing its memory; new ones are `fill`.
fn sized<T: Clone>(v: &mut Vec<T>, n: usize, fill: T) {
    v.truncate(n);
    v.resize(n, fill);
}

/// One part of the parallel passes (a thread's): its points per cell (then
/// its cursors), zero between frames but for the cells it touched, which it
/// lists.
#[derive(Default)]
struct Part {
    count: Vec<u32>,
    touched: Vec<u32>,
    /// Per cell of a build started doubled: bit o, its octant o (a cell of
    /// the finest size) holds points of this part.
    octants: Vec<u8>,
}

/// Adds a run of `run` points of `cell` to a part's counts (a first one
/// lists the cell as touched).
#[inline(always)]
fn add_run(count: &mut [u32], touched: &mut Vec<u32>, cell: u32, run: u32) {
    let c = &mut count[cell as usize];
    if *c == 0 && run != 0 {
        touched.push(cell);
    }
    *c += run;
}

/// The octant of a point's cell its key lies in (0..8): the high bit of
/// each axis's sub-cube coordinate, which in a doubled cell is the low bit
/// of its cell at the finest size.
const fn octant(key: u32) -> u32 {
    ((key >> 1) & 1) | ((key >> 2) & 2) | ((key >> 3) & 4)
}

/// Per sub-cube (a key's six low bits): the bit of its [`octant`], what
/// the count of a build started doubled ORs in for a point: one load, not
/// the shifts and masks (generated room 04 in a stream: 0.95 of cpu-full's
/// instructions).
const OCTANT_BIT: [u8; SUBS] = {
    let mut bits = [0; SUBS];
    let mut sub = 0;
    while sub < SUBS {
        bits[sub] = 1 << octant(sub as u32);
        sub += 1;
    }
    bits
};

/// The `sorted` buffer shared by the parts of the parallel scatter.
struct Scatter(*mut (u32, u32));
// SAFETY: the parts write disjoint positions (see `Grid::build`).
unsafe impl Sync for Scatter {}

impl Grid {
    /// Rebuilds the grid for the valid points of `cloud` whose `pts`
    /// coordinates are finite, with cells of `wanted_cell` or a power of
    /// two times it.
    pub fn build(&mut self, cloud: &Cloud, pts: &Cloud, wanted_cell: f64) {
        self.build_coarser(cloud, pts, wanted_cell, 0, false, false)
    }

    /// [`Grid::build`] where [`Grid::surveys_mut`] holds the survey of
    /// `pts` already, one a chunk of [`CHUNK`] pixels, and `pts` is NaN
    /// wherever `cloud` is invalid (the level frame's rotation makes both
    /// in its own pass: [`keys::rotate_and_survey`]).
    pub fn build_surveyed(&mut self, cloud: &Cloud, pts: &Cloud, wanted_cell: f64) {
        self.build_coarser(cloud, pts, wanted_cell, 0, true, true)
    }

    /// The per-chunk surveys of the next [`Grid::build_surveyed`].
    pub fn surveys_mut(&mut self) -> &mut Vec<Survey> {
        &mut self.surveys
    }

    /// With `surveyed`, `self.surveys` is `pts`'s survey; with `rotated`,
    /// `pts` is NaN wherever `cloud` is invalid ([`keys::Inputs::rotated`]).
    fn build_coarser(
        &mut self,
        cloud: &Cloud,
        pts: &Cloud,
        wanted_cell: f64,
        coarser: u32,
        surveyed: bool,
        rotated: bool,
    ) {
        let n = cloud.len();
        let inputs = Inputs {
            scanner: cloud.is_scanner(),
            cloud: [&cloud.x[..n], &cloud.y[..n], &cloud.z[..n]],
            pts: [&pts.x[..n], &pts.y[..n], &pts.z[..n]],
            rotated,
        };
        let inv = SUB as f64 / wanted_cell;
        // The usable points' count and bounds, chunk by chunk.
        let chunks = n.div_ceil(CHUNK);
        // A coarser retry has this build's surveys already. (A survey
        // of another size is not this cloud's: made again.)
        debug_assert!(!surveyed || self.surveys.len() == chunks, "a survey a chunk");
        if coarser == 0 && !(surveyed && self.surveys.len() == chunks) {
            (0..chunks)
                .into_par_iter()
                .map(|c| keys::survey(&inputs, chunks::range(c, CHUNK, n)))
                .collect_into_vec(&mut self.surveys);
        }
        let surveys = &self.surveys;
        let total = surveys.iter().map(|s| s.count as usize).sum::<usize>();
        // The fine bounds: ⌊v · inv⌋ is monotone, so its extremes are
        // those of the coordinates.
        let (mut lo, mut hi) = ([0i32; 3], [0i32; 3]);
        if total > 0 {
            for a in 0..3 {
                let vlo = surveys.iter().map(|s| s.lo[a]).fold(f32::INFINITY, |m, v| if v < m { v } else { m });
                let vhi = surveys.iter().map(|s| s.hi[a]).fold(f32::NEG_INFINITY, |m, v| if v > m { v } else { m });
                (lo[a], hi[a]) = (fine_of(vlo as f64, inv), fine_of(vhi as f64, inv));
            }
        }
        // Cells of 2^shift fine coordinates a side, as few doublings as
        // keep them at most two a point: a scan's grid spans 160 m, and
        // cells beyond that are memory to clear and walk, not pruning.
        let most = MAX_CELLS.min((2 * total).max(1 << 12) as f64);
        let dims_at = |shift: u32| [0, 1, 2].map(|a| ((hi[a] as i64 - lo[a] as i64) >> shift) as usize + 1);
        let mut shift = SUB.trailing_zeros();
        while dims_at(shift).iter().map(|&d| d as f64).product::<f64>() > most {
            shift += 1;
        }
        // A stream's frames are alike: where the last build found the
        // finest cells sparse, this one starts doubled and counts, per
        // doubled cell, its octants holding points, which are the finest
        // cells that would be filled: the same test as below then says
        // whether the finest build would have doubled too, and where it
        // would not, that one is made (so the grid is always the one a
        // fresh build makes; a wrong guess costs what a right one saves).
        let started_doubled = coarser == 0 && shift == SUB.trailing_zeros() && self.coarse_first;
        let coarser = if started_doubled { 1 } else { coarser };
        shift += coarser;
        let dims = dims_at(shift);
        let cells = dims.iter().product::<usize>();
        let sub_shift = shift - SUB.trailing_zeros();
        (self.inv, self.lo, self.shift, self.dims) = (inv, lo, shift, dims);
        self.cell = wanted_cell * (1u64 << sub_shift) as f64;
        let rule = KeyRule { inv, lo, shift, sub_shift, dims };
        // The keys in pixel order, in parts of whole chunks (one a thread),
        // each part counting its points per cell.
        let parts = rayon::current_num_threads().clamp(1, 8).min(chunks.max(1));
        // Runs of chunks of about equal work: a chunk's points, and a
        // little for each of its pixels (a pass over an empty block reads
        // its depths only). KITTI's stereo points lie in its lower rows:
        // equal runs of chunks left most to one thread (balanced, 0.97 of
        // its camera frame's time, alternating in one process).
        chunks::balanced_cuts(chunks, |c| surveys[c].count as u64 + CHUNK as u64 / 32, parts, &mut self.cuts);
        let cuts = &self.cuts;
        let part_chunks = |p: usize| cuts[p]..cuts[p + 1];
        let mut ends = Vec::with_capacity(parts);
        for p in 0..parts {
            let here: u32 = surveys[part_chunks(p)].iter().map(|s| s.count).sum();
            ends.push(ends.last().copied().unwrap_or(0) + here);
        }
        sized(&mut self.keyed, total, (0, 0));
        self.parts.resize_with(parts, Part::default);
        // Most cells stay empty (a scene's grid spans its farthest point,
        // a wall 6 m off: 1.7 % of 373 k cells filled). The arrays over all
        // cells are cleared only where the last frame wrote them: no pass
        // over every cell (which cost a millisecond there).
        for &k in &self.filled {
            if let Some(s) = self.slot.get_mut(k as usize) {
                *s = u32::MAX;
            }
            if let Some(w) = self.occupied.get_mut(k as usize / 64) {
                *w = 0;
            }
        }
        split_at_ends(&mut self.keyed, &ends).into_par_iter().zip(&mut self.parts[..parts]).enumerate().for_each(
            |(p, (out, part))| {
                // All zero (see the scatter below).
                sized(&mut part.count, cells, 0);
                if started_doubled {
                    sized(&mut part.octants, cells, 0);
                }
                part.touched.clear();
                let Part { count, touched, octants } = part;
                let mut j = 0;
                // Neighbouring pixels mostly share a cell: a run of them is
                // counted in a register, its cell's count written once (an
                // increment per point in memory waits for the one before).
                let (mut cell, mut run, mut run_octants) = (0, 0, 0u8);
                for c in part_chunks(p) {
                    let range = chunks::range(c, CHUNK, n);
                    // The chunk's usable points, the next ones of `out`
                    // (its survey counted them by the same test).
                    let k = keys::keys(&inputs, &rule, range, &mut out[j..]);
                    for &(key, _) in &out[j..j + k] {
                        if key >> SUB_BITS != cell {
                            add_run(count, touched, cell, run);
                            if started_doubled {
                                octants[cell as usize] |= run_octants;
                            }
                            (cell, run, run_octants) = (key >> SUB_BITS, 0, 0);
                        }
                        run += 1;
                        run_octants |= OCTANT_BIT[key as usize % SUBS];
                    }
                    j += k;
                }
                add_run(count, touched, cell, run);
                if started_doubled {
                    octants[cell as usize] |= run_octants;
                }
            },
        );
        // The filled cells, and each (cell, part)'s first position: cell
        // by cell, part by part, so the order is the serial counting
        // sort's (pixel order within a cell).
        sized(&mut self.slot, cells, u32::MAX);
        // One word past the cells: a row's bits are read two words at a time.
        sized(&mut self.occupied, cells / 64 + 2, 0);
        self.filled.clear();
        self.points.clear();
        self.points.push(0);
        self.leaf_base.clear();
        self.leaf_base.push(0);
        // Only the touched cells, ascending: the filled ones.
        self.touched.clear();
        for part in &self.parts[..parts] {
            self.touched.extend_from_slice(&part.touched);
        }
        self.touched.sort_unstable();
        self.touched.dedup();
        let mut sum = 0;
        // Started doubled: the finest cells that would be filled.
        let mut finest_filled = 0;
        for &k in &self.touched {
            let (k, first) = (k as usize, sum);
            // A part without points here keeps its zero (its cursor would
            // be unused, and left set for the next frame).
            for part in &mut self.parts[..parts] {
                let c = part.count[k];
                if c != 0 {
                    (part.count[k], sum) = (sum, sum + c);
                }
            }
            if started_doubled {
                let mut any = 0;
                for part in &mut self.parts[..parts] {
                    any |= std::mem::take(&mut part.octants[k]);
                }
                finest_filled += any.count_ones() as usize;
            }
            self.slot[k] = self.filled.len() as u32;
            self.occupied[k / 64] |= 1 << (k % 64);
            self.filled.push(k as u32);
            self.points.push(sum);
            let leaves = self.leaf_base.last().copied().unwrap_or(0) + (sum - first).min(SUBS as u32);
            self.leaf_base.push(leaves);
        }
        if sum as usize != total {
            // Counts left set by a build that never finished (a panic on
            // another thread): each count is at least its cell's, so a sum
            // past the points says so. Clear every table, build again.
            for part in &mut self.parts {
                part.count.fill(0);
                part.octants.fill(0);
            }
            self.slot.fill(u32::MAX);
            self.occupied.fill(0);
            self.filled.clear();
            return self.build(cloud, pts, wanted_cell);
        }
        // A sparse cloud at the finest cells (a rendered room's floor
        // to 6 m: 40 points a cell) pays more for each cell's candidate
        // list than it saves in shorter leaves: cells twice as large.
        // Coarser than that, the leaves grow longer than they prune.
        let sparse = |filled: usize| (total as f64) < SPARSE * filled as f64;
        let finest = coarser == 0 && shift == SUB.trailing_zeros();
        if (finest && sparse(self.filled.len())) || (started_doubled && !sparse(finest_filled)) {
            for part in &mut self.parts[..parts] {
                for &k in &part.touched {
                    part.count[k as usize] = 0;
                }
            }
            // Started doubled where the finest cells are not sparse:
            // those are the grid (this build's survey stands).
            self.coarse_first = finest;
            return self.build_coarser(cloud, pts, wanted_cell, finest as u32, true, rotated);
        }
        if finest {
            self.coarse_first = false;
        }
        sized(&mut self.sorted, total, (0, 0));
        let out = Scatter(self.sorted.as_mut_ptr());
        let out = &out;
        split_at_ends(&mut self.keyed, &ends).into_par_iter().zip(&mut self.parts[..parts]).for_each(
            |(keyed, part)| {
                // The cursor of a run of points of one cell in a register
                // (as the counts above), written back when the cell changes.
                let (mut cell, mut at) = (u32::MAX, 0);
                for &(key, i) in keyed.iter() {
                    if key >> SUB_BITS != cell {
                        if cell != u32::MAX {
                            part.count[cell as usize] = at;
                        }
                        cell = key >> SUB_BITS;
                        at = part.count[cell as usize];
                    }
                    // SAFETY (what it buys: the scatter in parallel, half
                    // of a serial sort's time): this part's points of cell k
                    // go to its own range of `sorted`, which starts at the
                    // cursor set above and holds exactly its count of them
                    // (the counts sum to the points: checked above);
                    // ranges of different (cell, part) pairs are disjoint
                    // and all lie below `total`, the buffer's length.
                    unsafe { out.0.add(at as usize).write((key & (SUBS as u32 - 1), i)) };
                    at += 1;
                }
                // The cursors are done with: zero again for the next frame.
                for &k in &part.touched {
                    part.count[k as usize] = 0;
                }
            },
        );
        // Per cell: sort by sub-cube, gather the coordinates, cut leaves.
        let slots = self.filled.len();
        for v in [&mut self.x, &mut self.y, &mut self.z] {
            sized(v, total, 0.0);
        }
        sized(&mut self.pixel, total, 0);
        let leaves = *self.leaf_base.last().unwrap_or(&0) as usize;
        sized(&mut self.leaves, leaves, Leaf::default());
        // The oblique bounds where asked for; otherwise their tables stay
        // unwritten (handed on empty), but grow (untouched memory) so that
        // a later frame that makes them allocates nothing.
        let w = self.slope.map(|k| Widen::new(k, (k + 1.0) * self.cell * SLACK / 2.0));
        self.oblique_built = w.is_some();
        for (v, n) in [(&mut self.oblique, leaves), (&mut self.cell_oblique, slots)] {
            match w {
                Some(_) => sized(v, n, Oblique::default()),
                None => v.reserve(n.saturating_sub(v.len())),
            }
        }
        sized(&mut self.leaf_count, slots, 0);
        sized(&mut self.boxes, slots, ([0.0; 3], [0.0; 3]));
        sized(&mut self.z_layers, slots, ZLayers::default());
        let tables = CellTables {
            first: 0,
            sorted: &mut self.sorted,
            x: &mut self.x,
            y: &mut self.y,
            z: &mut self.z,
            pixel: &mut self.pixel,
            leaves: &mut self.leaves,
            oblique: if w.is_some() { &mut self.oblique[..] } else { &mut [] },
            leaf_count: &mut self.leaf_count,
            boxes: &mut self.boxes,
            cell_oblique: if w.is_some() { &mut self.cell_oblique[..] } else { &mut [] },
            z_layers: &mut self.z_layers,
        };
        tables.fill(&self.points, &self.leaf_base, inputs.pts, w.as_ref());
    }

    /// The leaves of slot `s`.
    pub fn leaves(&self, s: usize) -> &[Leaf] {
        let base = self.leaf_base[s] as usize;
        &self.leaves[base..base + self.leaf_count[s] as usize]
    }

    /// The last build made oblique bounds ([`Grid::set_slope`]).
    pub fn has_oblique(&self) -> bool {
        self.oblique_built
    }

    /// The oblique bounds of slot `s`'s leaves (as [`Grid::leaves`]),
    /// where [`Grid::has_oblique`].
    pub fn leaf_oblique(&self, s: usize) -> &[Oblique] {
        let base = self.leaf_base[s] as usize;
        &self.oblique[base..base + self.leaf_count[s] as usize]
    }

    /// The oblique bounds of slot `s`'s points, where [`Grid::has_oblique`].
    pub fn cell_oblique(&self, s: usize) -> &Oblique {
        &self.cell_oblique[s]
    }

    /// The slope of the next builds' oblique bounds, at most tan θ_T over
    /// the rounding ([`crate::cpu::bounds::Reach::slope`]), or None for
    /// none.
    pub fn set_slope(&mut self, k: Option<f64>) {
        self.slope = k;
    }

    /// Slot `s`'s leaves by z layer of sub-cubes.
    pub fn z_layers(&self, s: usize) -> &ZLayers {
        &self.z_layers[s]
    }

    /// Valid points in the grid.
    pub fn len(&self) -> usize {
        self.pixel.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::bounds::{wide_box, Reach};

    /// A cloud of `n` random points in a box of side `spread` m, a few
    /// invalid.
    fn cloud(n: usize, spread: f64, seed: u64) -> Cloud {
        let mut next = crate::test_rng::uniform(seed);
        let mut v = |lo: f64| (0..n).map(|_| (lo + next() * spread) as f32).collect::<Vec<f32>>();
        let (x, y, mut z) = (v(-spread / 2.0), v(-spread / 2.0), v(0.5));
        for z in z.iter_mut().step_by(17) {
            *z = f32::NAN;
        }
        Cloud::new(n as u32, 1, x, y, z).unwrap()
    }

    /// A cell's candidates are exactly the filled cells whose boxes may
    /// match its box (and, where the grid has oblique bounds, whose cells'
    /// bounds may match): the layers skipped and the narrower reach of near
    /// layers drop none. Dense and sparse clouds, a thin band (kinect) and
    /// a wide one (stereo), and a sparse cloud whose grid is coarser; with
    /// oblique bounds, those and a tilted plane, where they rule out cells
    /// whose boxes match. They come in the documented order (rank: ring,
    /// then the layer's distance from the band's middle; then y, z, x),
    /// recomputed here from the cells' coordinates; the first ring alone,
    /// then the rest. The probe counts the oblique bounds' work.
    #[test]
    fn candidates_are_every_cell_whose_box_may_match() {
        use crate::params::Preset;
        let (mut total, mut farther, mut ruled_out) = (0, 0, 0);
        // A plane sloping 0.3 (below tan θ_T), a little noise off it.
        let tilted = {
            let mut t = cloud(8_000, 1.5, 24);
            let mut next = crate::test_rng::uniform(25);
            for i in 0..t.len() {
                t.y[i] = 0.3 * t.z[i] + (next() * 0.01) as f32;
            }
            t
        };
        let clouds = [(cloud(5_000, 1.0, 21), false), (cloud(3_000, 3.0, 22), false), (cloud(400, 40.0, 23), false)];
        let with_oblique = [(cloud(5_000, 1.0, 21), true), (tilted, true)];
        for preset in [Preset::Kinect, Preset::Stereo] {
            let c = preset.params().derived().predicate;
            for (k, (cl, oblique)) in clouds.iter().chain(&with_oblique).enumerate() {
                let mut g = Grid::default();
                g.set_slope(oblique.then(|| Reach::new(&c, 0.0).slope()));
                g.build(cl, cl, c.hmax as f64 / 3.0);
                assert_eq!(g.has_oblique(), *oblique);
                let reach = Reach::new(&c, g.cell * crate::cpu::bounds::SLACK);
                let best_up = (reach.mid_dy() / g.cell).round() as usize;
                let at = |t: u32| {
                    let k = g.filled[t as usize] as usize;
                    [k % g.dims[0], k / g.dims[0] % g.dims[1], k / g.dims[0] / g.dims[1]]
                };
                let (mut out, mut probe) = (vec![], Probe::default());
                for s in 0..g.filled.len() {
                    let h = at(s as u32);
                    let order = |t: u32| {
                        let [x, y, z] = at(t);
                        let ring = x.abs_diff(h[0]).max(z.abs_diff(h[2])).min(RANKS - 1);
                        let up = y.abs_diff(h[1]).abs_diff(best_up).min(RANKS - 1);
                        (ring * RANKS + up, y, z, x)
                    };
                    let all = 0..g.filled.len() as u32;
                    let boxed: Vec<u32> = all
                        .filter(|&t| reach.boxes_may_match(wide_box(&g.boxes[s]), wide_box(&g.boxes[t as usize])))
                        .collect();
                    let oblique_ok = |t: u32| !oblique || g.cell_oblique(s).may_match(g.cell_oblique(t as usize));
                    let mut want: Vec<u32> = boxed.iter().copied().filter(|&t| oblique_ok(t)).collect();
                    want.sort_by_key(|&t| order(t));
                    g.probe(&reach, s, &mut probe);
                    out.clear();
                    if g.next_ring(&reach, &mut probe, &mut out) {
                        let ring0 = want.iter().take_while(|&&t| order(t).0 < RANKS).count();
                        assert_eq!(out.len(), ring0, "{preset:?}, cloud {k}, cell {s}: the first ring alone");
                        farther += (g.next_ring(&reach, &mut probe, &mut out) as usize) * (want.len() - ring0);
                    }
                    assert!(!g.next_ring(&reach, &mut probe, &mut out), "cell {s}: every ring made");
                    let (t, dropped) = (probe.tally, (boxed.len() - want.len()) as u64);
                    match oblique {
                        true => assert_eq!((t.matched, t.ruled_out), (boxed.len() as u64, dropped), "cell {s}"),
                        false => assert_eq!((t.matched, t.ruled_out), (0, 0), "cell {s}"),
                    }
                    ruled_out += dropped;
                    let got: Vec<u32> = out.iter().map(|c| c.1).collect();
                    assert_eq!(got, want, "{preset:?}, cloud {k}, cell {s}");
                    assert!(out.iter().all(|&(rank, t)| rank as usize == order(t).0), "cell {s}: ranks");
                    g.candidates(&reach, s, &mut out, &mut probe);
                    assert_eq!(out.iter().map(|c| c.1).collect::<Vec<_>>(), want, "cell {s}: the whole list");
                    total += want.len();
                }
            }
        }
        assert!(total > 10_000 && farther > 5_000, "{total}, {farther}: the clouds have cells to find");
        assert!(ruled_out > 1_000, "{ruled_out}: candidates the oblique bounds ruled out");
    }

    /// Every cell's leaves, few points or many (both sorts): one leaf a
    /// sub-cube, ascending, each holding its points in pixel order (the
    /// counting sort's, stable) with their exact box; the cell's box
    /// bounds its leaves'. Keys made again by the keys' rule.
    /// Also each cell's layers of sub-cubes along z: a leaf lies in the run
    /// of its layer, and each layer's box is the tight box of its leaves.
    #[test]
    fn leaves_hold_one_sub_cube_or_octet_each_in_pixel_order() {
        let (mut few, mut many, mut octets) = (0, 0, 0);
        for (n, spread, seed) in [(3_000, 3.0, 11), (20_000, 2.0, 12), (60_000, 0.4, 13), (400, 0.3, 14)] {
            let c = cloud(n, spread, seed);
            let mut g = Grid::default();
            g.build(&c, &c, 0.2 / 3.0);
            let sub_shift = g.shift - SUB.trailing_zeros();
            let rule = KeyRule { inv: g.inv, lo: g.lo, shift: g.shift, sub_shift, dims: g.dims };
            for s in 0..g.filled.len() {
                let members = g.points[s] as usize..g.points[s + 1] as usize;
                match members.len() <= FEW {
                    true => few += 1,
                    false => many += 1,
                }
                // A sparse cell's leaves are octets of its sub-cubes.
                let subs_of = |q: usize| rule.key([g.x[q], g.y[q], g.z[q]]) & (SUBS as u32 - 1);
                let occupied = members.clone().fold(0u64, |m, q| m | 1 << subs_of(q)).count_ones() as usize;
                let merged = members.len() < SPARSE_LEAF * occupied;
                octets += merged as usize;
                let leaf_key = |sub: u32| if merged { sub & OCTET } else { sub };
                let mut at = members.start;
                let mut last_sub = None;
                let (mut clo, mut chi) = ([f64::MAX; 3], [f64::MIN; 3]);
                let z_layers = g.z_layers(s);
                let mut layers = [([f64::MAX; 3], [f64::MIN; 3]); SUB];
                assert_eq!((z_layers.start[0], z_layers.start[SUB]), (0, g.leaves(s).len() as u8), "cell {s}: layers");
                for (i, l) in g.leaves(s).iter().enumerate() {
                    assert_eq!(l.start as usize, at, "cell {s}: leaves cover its points in order");
                    at = l.end as usize;
                    let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
                    let mut subs = vec![];
                    for q in l.start as usize..l.end as usize {
                        let p = [g.x[q], g.y[q], g.z[q]];
                        let i = g.pixel[q] as usize;
                        assert_eq!(
                            p.map(f32::to_bits),
                            [c.x[i], c.y[i], c.z[i]].map(f32::to_bits),
                            "the pixel's point"
                        );
                        let key = rule.key(p);
                        assert_eq!(key >> SUB_BITS, g.filled[s], "cell {s}: a point of another cell");
                        subs.push(leaf_key(key & (SUBS as u32 - 1)));
                        for a in 0..3 {
                            (lo[a], hi[a]) = (lo[a].min(p[a] as f64), hi[a].max(p[a] as f64));
                        }
                        assert!(
                            q == l.start as usize || g.pixel[q - 1] < g.pixel[q],
                            "cell {s}: pixel order in a leaf"
                        );
                    }
                    assert!(subs.iter().all(|&u| u == subs[0]), "cell {s}: a leaf of one sub-cube (or octet)");
                    assert!(last_sub < Some(subs[0]), "cell {s}: leaves by ascending sub-cube (or octet)");
                    last_sub = Some(subs[0]);
                    assert_eq!(l.bounds(), (lo, hi), "cell {s}: a leaf's tight box");
                    let layer = (subs[0] >> LAYER_SHIFT) as usize;
                    let run = z_layers.start[layer] as usize..z_layers.start[layer + 1] as usize;
                    assert!(run.contains(&i), "cell {s}: leaf {i} of layer {layer} outside {run:?}");
                    for a in 0..3 {
                        (clo[a], chi[a]) = (clo[a].min(lo[a]), chi[a].max(hi[a]));
                        let b = &mut layers[layer];
                        (b.0[a], b.1[a]) = (b.0[a].min(lo[a]), b.1[a].max(hi[a]));
                    }
                }
                for (k, (layer, run)) in layers.iter().zip(z_layers.start.windows(2)).enumerate() {
                    if run[0] < run[1] {
                        assert_eq!(&wide_box(&z_layers.boxes[k]), layer, "cell {s}: layer {k}'s tight box");
                    }
                }
                assert_eq!(at, members.end, "cell {s}: leaves cover its points");
                assert_eq!(wide_box(&g.boxes[s]), (clo, chi), "cell {s}: its box");
            }
        }
        assert!(few > 100 && many > 100, "cells of few points {few}, of many {many}");
        assert!(octets > 100 && octets + 100 < few + many, "cells of octets {octets} of {}", few + many);
    }

    /// A point's octant in its doubled cell is its cell's at the finest
    /// size, low bits (x, y, z): what a build started doubled counts as
    /// the finest cells filled.
    #[test]
    fn a_keys_octant_is_its_finest_cells_low_bits() {
        let c = cloud(5_000, 2.0, 21);
        let inv = SUB as f64 / (0.2 / 3.0);
        let usable: Vec<[f32; 3]> = (0..c.len()).filter(|&i| c.is_valid(i)).map(|i| c.point(i)).collect();
        let fine = |p: &[f32; 3], a: usize| fine_of(p[a] as f64, inv);
        let lo = [0, 1, 2].map(|a| usable.iter().map(|p| fine(p, a)).min().unwrap());
        let hi = [0, 1, 2].map(|a| usable.iter().map(|p| fine(p, a)).max().unwrap());
        let rule = |shift: u32| {
            let dims = [0, 1, 2].map(|a| ((hi[a] - lo[a]) >> shift) as usize + 1);
            KeyRule { inv, lo, shift, sub_shift: shift - SUB.trailing_zeros(), dims }
        };
        let (finest, doubled) = (rule(2), rule(3));
        for p in &usable {
            let k = (finest.key(*p) >> SUB_BITS) as usize;
            let [d0, d1, _] = finest.dims;
            let (x, y, z) = (k % d0, k / d0 % d1, k / d0 / d1);
            let key = doubled.key(*p);
            assert_eq!(octant(key) as usize, (x & 1) | (y & 1) << 1 | (z & 1) << 2, "{p:?}");
            let [e0, e1, _] = doubled.dims;
            assert_eq!(
                (key >> SUB_BITS) as usize,
                ((z >> 1) * e1 + (y >> 1)) * e0 + (x >> 1),
                "{p:?}: its doubled cell"
            );
        }
    }

    /// A frame whose points all lie in its last chunks (KITTI's lie in its
    /// lower rows): the parts split those points about evenly, and the grid
    /// is the one a single thread builds (same cells, same order of points:
    /// each part's chunks follow the last part's).
    #[test]
    fn parts_share_the_points_and_keep_their_order() {
        let mut c = cloud(8 * CHUNK, 1.0, 7);
        let empty = 5 * CHUNK;
        c.z[..empty].iter_mut().for_each(|z| *z = 0.0);
        let build = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut g = Grid::default();
            pool.install(|| g.build(&c, &c, 0.2 / 3.0));
            g
        };
        let (one, three) = (build(1), build(3));
        assert_eq!((&one.filled, &one.points, &one.pixel), (&three.filled, &three.points, &three.pixel));
        assert_eq!((&one.x, &one.y, &one.z), (&three.x, &three.y, &three.z));
        let chunk_points: Vec<u32> = three.surveys.iter().map(|s| s.count).collect();
        assert!(chunk_points[..5].iter().all(|&n| n == 0), "{chunk_points:?}");
        let per_part: Vec<u32> = three.cuts.windows(2).map(|w| chunk_points[w[0]..w[1]].iter().sum()).collect();
        assert_eq!(per_part.len(), 3);
        // Three chunks of points, one a part (not the whole frame's
        // chunks in equal runs, which gave the first part none).
        assert!(
            per_part.iter().all(|&n| n > 0 && n <= chunk_points[5..].iter().max().copied().unwrap()),
            "{per_part:?}"
        );
    }

    /// The grid built in reused buffers, over frames whose cells change in
    /// number and place, is the grid built in fresh ones: its tables over
    /// every cell are cleared where the frame before wrote them.
    #[test]
    fn reused_buffers_build_the_fresh_grid() {
        // Frames of more than one chunk, on three threads: three parts.
        let frames = [
            cloud(70_000, 2.0, 1),
            cloud(500, 9.0, 2),
            cloud(90_000, 0.5, 3),
            cloud(10, 30.0, 4),
            cloud(70_000, 3.0, 5),
            cloud(70_000, 3.0, 6),
        ];
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let mut reused = Grid::default();
        for (k, c) in frames.iter().enumerate() {
            pool.install(|| reused.build(c, c, 0.2 / 3.0));
            let mut fresh = Grid::default();
            pool.install(|| fresh.build(c, c, 0.2 / 3.0));
            assert!(k % 2 == 1 || reused.parts.len() == 3, "frame {k}: {} parts", reused.parts.len());
            let g = [&reused, &fresh];
            assert_eq!(g[0].slot, g[1].slot, "frame {k}: slots");
            assert_eq!(g[0].occupied, g[1].occupied, "frame {k}: occupied bits");
            for (cell, &t) in g[0].slot.iter().enumerate() {
                assert_eq!(g[0].occupied[cell / 64] >> (cell % 64) & 1 == 1, t != u32::MAX, "frame {k}: cell {cell}");
            }
            assert_eq!(
                (&g[0].filled, &g[0].points, &g[0].pixel),
                (&g[1].filled, &g[1].points, &g[1].pixel),
                "frame {k}"
            );
            assert_eq!((&g[0].leaf_base, &g[0].leaf_count), (&g[1].leaf_base, &g[1].leaf_count), "frame {k}");
            assert_eq!(g[0].boxes, g[1].boxes, "frame {k}");
            // Frames 0, 4 and 5 are sparse at the finest cells (a few
            // points each): doubled once; frame 2 (~175 a cell) is not;
            // frame 3's cap made its cells coarser already.
            let side = (reused.cell / (0.2 / 3.0)).round() as u32;
            let want = [Some(2), None, Some(1), Some(32), Some(2), Some(2)][k];
            assert!(want.is_none_or(|w| w == side), "frame {k}: cells {side}× the finest");
            // The next build starts doubled after a sparse one (frame 1's
            // cells, coarser by the cap, keep what frame 0 said): frame 2
            // starts doubled and finds the finest cells are its grid,
            // frame 5 starts doubled and keeps them.
            let hint = [true, true, false, false, true, true][k];
            assert_eq!(reused.coarse_first, hint, "frame {k}: the next build starts doubled");
            for part in &reused.parts {
                assert!(part.count.iter().all(|&c| c == 0), "frame {k}: a part's counts left set");
            }
        }
        // The filled cells of a row range read from the bits are those
        // with a slot, for ranges across words and up to the row's end.
        // A long, flat cloud: rows of 150 cells (sparse: doubled from 300),
        // so ranges cross words.
        let mut next = crate::test_rng::uniform(9);
        let n = 20_000;
        let mut v = |spread: f64| (0..n).map(|_| (next() * spread) as f32).collect::<Vec<f32>>();
        let (x, y, z) = (v(20.0), v(0.5), v(0.5));
        let long = Cloud::new(n as u32, 1, x, y, z.into_iter().map(|z| z + 1.0).collect()).unwrap();
        reused.build(&long, &long, 0.2 / 3.0);
        let [d0, d1, d2] = reused.dims;
        assert!(d0 > 128, "rows of {d0} cells");
        for _ in 0..2000 {
            let (y, z) = ((next() * d1 as f64) as usize, (next() * d2 as f64) as usize);
            let row = (z * d1 + y) * d0;
            let x0 = (next() * d0 as f64) as usize;
            let x1 = (x0 + (next() * 150.0) as usize).min(d0 - 1);
            let want: Vec<usize> = (x0..=x1).filter(|&x| reused.slot[row + x] != u32::MAX).collect();
            let mut got = vec![];
            reused.each_filled_in(row, x0, x1, |x| got.push(x));
            assert_eq!(got, want, "row {row}, {x0}..={x1}");
        }
        // Counts left set (as by a build that panicked) are found and
        // cleared: the grid is still the fresh one.
        for part in &mut reused.parts {
            part.count.iter_mut().step_by(7).for_each(|c| *c = 3);
        }
        let c = &frames[0];
        pool.install(|| reused.build(c, c, 0.2 / 3.0));
        let mut fresh = Grid::default();
        pool.install(|| fresh.build(c, c, 0.2 / 3.0));
        assert_eq!((&reused.slot, &reused.points, &reused.pixel), (&fresh.slot, &fresh.points, &fresh.pixel));
    }
}
