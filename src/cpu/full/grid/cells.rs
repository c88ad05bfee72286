//! The per-cell part of the grid's build: each filled cell's points
//! sorted by sub-cube (or octet), gathered into the grid's arrays and cut
//! into leaves with their tight boxes, z layers and oblique bounds; the
//! cells filled in parallel, halves of about equal points.
use super::{set_bits, Leaf, Oblique, Widen, ZLayers, LAYER_SHIFT, SUB, SUBS};
use crate::cpu::bounds::Box32;

/// The per-cell tables of the slots from `first` on: each one cut to
/// exactly those slots' part, so a part is filled on its own. Split in two
/// at a cell boundary, recursively, the halves in parallel: no list of
/// pieces is allocated (one a table a frame, six of them, were the grid's
/// only allocations: fresh memory to fault in every frame).
pub(super) struct CellTables<'a> {
    pub(super) first: usize,
    pub(super) sorted: &'a mut [(u32, u32)],
    pub(super) x: &'a mut [f32],
    pub(super) y: &'a mut [f32],
    pub(super) z: &'a mut [f32],
    pub(super) pixel: &'a mut [u32],
    pub(super) leaves: &'a mut [Leaf],
    pub(super) oblique: &'a mut [Oblique],
    pub(super) leaf_count: &'a mut [u8],
    pub(super) boxes: &'a mut [Box32],
    pub(super) cell_oblique: &'a mut [Oblique],
    pub(super) z_layers: &'a mut [ZLayers],
}

/// Points below which a part of the cells is filled on one thread.
const CELLS_GRAIN: u32 = 1 << 12;

impl<'a> CellTables<'a> {
    /// Slots `first..first + k` and the rest: `points` and `leaf_base` are
    /// the grid's (absolute) starts.
    fn split(self, k: usize, points: &[u32], leaf_base: &[u32]) -> (Self, Self) {
        let (f, m) = (self.first, self.first + k);
        let np = (points[m] - points[f]) as usize;
        let nl = (leaf_base[m] - leaf_base[f]) as usize;
        let (sorted, sorted_) = self.sorted.split_at_mut(np);
        let (x, x_) = self.x.split_at_mut(np);
        let (y, y_) = self.y.split_at_mut(np);
        let (z, z_) = self.z.split_at_mut(np);
        let (pixel, pixel_) = self.pixel.split_at_mut(np);
        let (leaves, leaves_) = self.leaves.split_at_mut(nl);
        let (oblique, oblique_) = split_unless_empty(self.oblique, nl);
        let (leaf_count, leaf_count_) = self.leaf_count.split_at_mut(k);
        let (boxes, boxes_) = self.boxes.split_at_mut(k);
        let (cell_oblique, cell_oblique_) = split_unless_empty(self.cell_oblique, k);
        let (z_layers, z_layers_) = self.z_layers.split_at_mut(k);
        (
            CellTables { first: f, sorted, x, y, z, pixel, leaves, oblique, leaf_count, boxes, cell_oblique, z_layers },
            CellTables {
                first: m,
                sorted: sorted_,
                x: x_,
                y: y_,
                z: z_,
                pixel: pixel_,
                leaves: leaves_,
                oblique: oblique_,
                leaf_count: leaf_count_,
                boxes: boxes_,
                cell_oblique: cell_oblique_,
                z_layers: z_layers_,
            },
        )
    }

    /// Every slot's sort by sub-cube, coordinates (from the predicate's
    /// frame `pts`) and leaves: halves of about equal points in parallel.
    pub(super) fn fill(self, points: &[u32], leaf_base: &[u32], pts: [&[f32]; 3], w: Option<&Widen>) {
        let (f, slots) = (self.first, self.leaf_count.len());
        let here = points[f + slots] - points[f];
        if slots > 1 && here > CELLS_GRAIN {
            // The first k slots end at or before half of the points.
            let half = points[f] + here / 2;
            let k = points[f + 1..f + slots].partition_point(|&p| p <= half).clamp(1, slots - 1);
            let (a, b) = self.split(k, points, leaf_base);
            rayon::join(|| a.fill(points, leaf_base, pts, w), || b.fill(points, leaf_base, pts, w));
            return;
        }
        let mut rest = self;
        for s in f..f + slots {
            let (one, others) = rest.split(1, points, leaf_base);
            one.cell(points[s], pts, w);
            rest = others;
        }
    }

    /// The tables of one slot, whose points start at `base`.
    fn cell(self, base: u32, pts: [&[f32]; 3], w: Option<&Widen>) {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::lanes::has_avx2() {
            // SAFETY: the CPU was just checked to support AVX2.
            return unsafe { self.cell_avx2(base, pts, w) };
        }
        self.cell_in(base, pts, w)
    }

    /// [`CellTables::cell`] with AVX2: the oblique bounds' eight lanes a
    /// point in one register.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn cell_avx2(self, base: u32, pts: [&[f32]; 3], w: Option<&Widen>) {
        self.cell_in(base, pts, w)
    }

    #[inline(always)]
    fn cell_in(self, base: u32, [px, py, pz]: [&[f32]; 3], w: Option<&Widen>) {
        let CellTables {
            sorted: seg, x, y, z, pixel, leaves, oblique, leaf_count, boxes, cell_oblique, z_layers, ..
        } = self;
        let out = Cut {
            leaves,
            oblique,
            leaf_count: &mut leaf_count[0],
            bounds: &mut boxes[0],
            cell_oblique: cell_oblique.first_mut(),
            layers: &mut z_layers[0],
        };
        // Arrays of one length on each side: one bounds check a point for
        // the reads of the gathers below and one for the writes, not seven
        // (generated room 04: 0.97 of cpu-full's instructions).
        let (n, m) = (px.len(), seg.len());
        let (py, pz, x, y, z, pixel) = (&py[..n], &pz[..n], &mut x[..m], &mut y[..m], &mut z[..m], &mut pixel[..m]);
        // A sparse cell's leaves are octets of sub-cubes (see SPARSE_LEAF).
        if seg.len() < SPARSE_LEAF * SUBS {
            let occupied = seg.iter().fold(0u64, |m, e| m | 1 << e.0).count_ones() as usize;
            if seg.len() < SPARSE_LEAF * occupied {
                seg.iter_mut().for_each(|e| e.0 &= OCTET);
            }
        }
        if seg.len() <= FEW {
            // A few points (a sparse cloud's cells: KITTI's stereo frame
            // holds 12 a cell): sorted by sub-cube, stably (the counting
            // sort's order; std's sort of so few keeps its scratch on the
            // stack: no allocation a frame), then gathered; no table of every
            // sub-cube to clear and walk (KITTI: 0.97–0.98 of the CPU time,
            // either frame, alternating in one process; the Kinect frames'
            // cells hold hundreds).
            seg.sort_by_key(|e| e.0);
            for (k, e) in seg.iter().enumerate() {
                let i = e.1 as usize;
                (x[k], y[k], z[k], pixel[k]) = (px[i], py[i], pz[i], e.1);
            }
            let runs = seg.chunk_by(|a, b| a.0 == b.0).scan(0, |at, run| {
                let r = *at..*at + run.len();
                *at = r.end;
                Some((run[0].0, r))
            });
            cut_leaves(runs, base, [x, y, z], out, w);
            return;
        }
        // Counts and cursors per sub-cube, a run of points of one
        // sub-cube in a register (as the cells' above), and a bit per
        // occupied sub-cube: the prefix sums and the runs walk those bits,
        // not all 64 sub-cubes (a noisy room's cells hold a few octets).
        let (mut count, mut occupied) = ([0u32; SUBS], 0u64);
        let (mut sub, mut run) = (0, 0);
        for e in seg.iter() {
            if e.0 != sub {
                count[sub as usize] += run;
                occupied |= ((run != 0) as u64) << sub;
                (sub, run) = (e.0, 0);
            }
            run += 1;
        }
        count[sub as usize] += run;
        occupied |= 1 << sub;
        let subs = || set_bits(occupied);
        let mut start = [0u32; SUBS];
        let mut sum = 0;
        for s in subs() {
            (start[s], sum) = (sum, sum + count[s]);
        }
        let mut next = start;
        let (mut sub, mut at) = (0, next[0]);
        for e in seg.iter() {
            if e.0 != sub {
                next[sub as usize] = at;
                sub = e.0;
                at = next[sub as usize];
            }
            let (i, k) = (e.1 as usize, at as usize);
            (x[k], y[k], z[k], pixel[k]) = (px[i], py[i], pz[i], e.1);
            at += 1;
        }
        let runs = subs().map(|s| (s as u32, start[s] as usize..(start[s] + count[s]) as usize));
        cut_leaves(runs, base, [x, y, z], out, w);
    }
}

/// Points of a cell up to which its points are sorted in place, not
/// counted by sub-cube.
pub(super) const FEW: usize = 24;

/// Points a leaf, on average over a cell's occupied sub-cubes, below which
/// the cell's leaves are its octets of 2 × 2 × 2 sub-cubes instead: a leaf
/// of one or two points costs its pivots a walk of the candidates each and
/// its candidates a box test each, about what testing its points costs.
/// Measured (cpu-full's instructions, one thread, a whole `detect`):
/// generated room 04, 1.4 points a sub-cube, 0.85 / 0.86 (camera / level),
/// room 01 0.96 / 0.94, KITTI's stereo frame 0.98; the shared Kinect
/// frames, 5–6 points a sub-cube, within 1.01. (Any partition into leaves
/// is exact: each keeps its tight box.)
pub(super) const SPARSE_LEAF: usize = 4;
/// The bits of a sub-cube's key that name its octet: each axis's high bit.
pub(super) const OCTET: u32 = 0b10_10_10;

/// The leaves of a cell from its runs of one sub-cube each (the sub-cube,
/// and its range of `x, y, z`; ascending), with their tight boxes, the
/// cell's box and its layers'.
#[inline(always)]
fn cut_leaves(
    runs: impl Iterator<Item = (u32, std::ops::Range<usize>)>,
    base: u32,
    [x, y, z]: [&[f32]; 3],
    Cut { leaves, oblique, leaf_count, bounds, cell_oblique, layers }: Cut,
    w: Option<&Widen>,
) {
    let mut cell_ob = Oblique::default();
    // Boxes of boxes: min and max again, exact in f32.
    let (mut clo, mut chi) = ([f32::MAX; 3], [f32::MIN; 3]);
    *layers = ZLayers::default();
    let mut layer = 0;
    let mut k = 0;
    for (sub, r) in runs {
        let its = (sub >> LAYER_SHIFT) as usize & (SUB - 1);
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        // One pass over the points for all three axes: a leaf holds a few
        // points, so a loop an axis was mostly its own overhead (room 04:
        // 0.97 of cpu-full's instructions).
        for ((&px, &py), &pz) in x[r.clone()].iter().zip(&y[r.clone()]).zip(&z[r.clone()]) {
            for (a, v) in [px, py, pz].into_iter().enumerate() {
                // Finite values: a select is one `minss`,
                // `f32::min` three (its NaN rule).
                lo[a] = if v < lo[a] { v } else { lo[a] };
                hi[a] = if v > hi[a] { v } else { hi[a] };
            }
        }
        let lb = &mut layers.boxes[its];
        for a in 0..3 {
            clo[a] = if lo[a] < clo[a] { lo[a] } else { clo[a] };
            chi[a] = if hi[a] > chi[a] { hi[a] } else { chi[a] };
            lb.0[a] = if lo[a] < lb.0[a] { lo[a] } else { lb.0[a] };
            lb.1[a] = if hi[a] > lb.1[a] { hi[a] } else { lb.1[a] };
        }
        // Runs come in ascending sub-cubes, so in ascending layers: the
        // layers up to this one start here or before.
        while layer < its {
            layer += 1;
            layers.start[layer] = k as u8;
        }
        let leaf = Leaf { start: base + r.start as u32, end: base + r.end as u32, lo, hi };
        if let Some(w) = w {
            let ob = Oblique::of(&x[r.clone()], &y[r.clone()], &z[r], &leaf, w);
            cell_ob = cell_ob.union(&ob);
            oblique[k] = ob;
        }
        leaves[k] = leaf;
        k += 1;
    }
    for e in &mut layers.start[layer + 1..] {
        *e = k as u8;
    }
    *leaf_count = k as u8;
    *bounds = (clo, chi);
    if let Some(c) = cell_oblique {
        *c = cell_ob;
    }
}

/// `v` split at `k`, or two empty slices where `v` is empty (no oblique
/// bounds this build).
fn split_unless_empty<T>(v: &mut [T], k: usize) -> (&mut [T], &mut [T]) {
    match v.is_empty() {
        true => (&mut [], &mut []),
        false => v.split_at_mut(k),
    }
}

/// One cell's tables, as [`cut_leaves`] writes them.
struct Cut<'a> {
    leaves: &'a mut [Leaf],
    oblique: &'a mut [Oblique],
    leaf_count: &'a mut u8,
    bounds: &'a mut Box32,
    /// None where this build makes no oblique bounds.
    cell_oblique: Option<&'a mut Oblique>,
    layers: &'a mut ZLayers,
}
