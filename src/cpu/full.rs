//! The `full` policy, exactly: `mask[p] = 1` iff some valid `q` anywhere in
//! the cloud is compatible with `p`. No image structure is used, so it also
//! takes unorganized clouds.
//!
//! Instead of N² comparisons, valid points are binned into a uniform 3-D
//! grid and each pivot visits only the cells that can hold a compatible
//! point: those whose |dy| range meets (H_T, H_max) and whose horizontal
//! distance fits the slope cone `dx² + dz² < dy²·cot²θ_T`. The pruning is
//! done in f64 with margins far wider than the f32 rounding of the
//! predicate, so no compatible pair is ever pruned; every pair that is
//! looked at is decided by the exact f32 predicate. A pivot stops at its
//! first partner: the relation is symmetric, so the partner finds it too.
use super::bounds::{Reach, SLACK};
use crate::cloud::Cloud;
use crate::method::{compatible, Mask};
use crate::params::PredicateConsts;
use rayon::prelude::*;

/// Upper bound on grid cells, so memory stays small for spread-out clouds.
const MAX_CELLS: f64 = (1u64 << 22) as f64;

/// The full mask of `cloud` (validity) with the predicate on `pts`: the
/// cloud itself in the camera frame, its rotation in the level frame
/// (NaN where invalid). A valid point whose `pts` coordinates are not all
/// finite (an f32 overflow of the rotation) is compatible with nothing:
/// every comparison with an infinite or NaN difference is false.
pub fn detect(cloud: &Cloud, pts: &Cloud, c: &PredicateConsts) -> Mask {
    use std::sync::atomic::{AtomicBool, Ordering::Relaxed};
    let grid = Grid::new(cloud, pts, c.hmax as f64 / 3.0);
    let reach = Reach::new(c, grid.cell * SLACK);
    // Both ends of a compatible pair are obstacles: a pivot found as the
    // partner of another skips its own search (the relation is symmetric,
    // so the mask is the same whichever thread finds the pair first).
    let found: Vec<AtomicBool> = (0..cloud.len()).map(|_| AtomicBool::new(false)).collect();
    grid.filled.par_iter().for_each(|&k| {
        let candidates = grid.candidates(&reach, k as usize);
        for &p in grid.points(k as usize) {
            let p = p as usize;
            if found[p].load(Relaxed) {
                continue;
            }
            let pp = pts.point(p);
            let pf = pp.map(|v| v as f64);
            'cells: for &j in &candidates {
                let (lo, hi) = grid.boxes[grid.slot[j] as usize];
                if !reach.may_match(pf, lo, hi) {
                    continue;
                }
                for &q in grid.points(j) {
                    if q as usize != p && compatible(c, pp, pts.point(q as usize)) {
                        found[p].store(true, Relaxed);
                        found[q as usize].store(true, Relaxed);
                        break 'cells;
                    }
                }
            }
        }
    });
    let data = found.into_iter().map(|f| f.into_inner() as u8).collect();
    Mask::new(cloud.width(), cloud.height(), data)
}

/// The grid of [`detect`] as flat tables for a GPU search (vk-full): the
/// valid points sorted by cell, each filled cell's range, candidate cells
/// and tight box, and each point's cell. The pruning is [`detect`]'s: the
/// candidates of a cell are the cells whose boxes may match its box.
pub struct Tables {
    /// Per sorted point: x, y, z (the predicate's frame) and its pixel.
    pub points: Vec<([f32; 3], u32)>,
    /// Per sorted point: its cell's index in `cells`.
    pub point_cell: Vec<u32>,
    /// Per filled cell: first point, point count, first candidate, candidate
    /// count, and its box (lo, hi).
    pub cells: Vec<([u32; 4], [f32; 3], [f32; 3])>,
    /// The candidate cells (indices in `cells`) of every cell, one run each.
    pub candidates: Vec<u32>,
}

/// [`Tables`] of `cloud` (validity) with `pts` (the predicate's frame).
pub fn tables(cloud: &Cloud, pts: &Cloud, c: &PredicateConsts) -> Tables {
    let grid = Grid::new(cloud, pts, c.hmax as f64 / 3.0);
    let reach = Reach::new(c, grid.cell * SLACK);
    let per_cell: Vec<Vec<usize>> = grid.filled.par_iter().map(|&k| grid.candidates(&reach, k as usize)).collect();
    let mut t = Tables { points: vec![], point_cell: vec![], cells: vec![], candidates: vec![] };
    for (slot, (&k, candidates)) in grid.filled.iter().zip(&per_cell).enumerate() {
        let members = grid.points(k as usize);
        let (lo, hi) = grid.boxes[slot];
        let range = [t.points.len() as u32, members.len() as u32, t.candidates.len() as u32, candidates.len() as u32];
        // The box is the min and max of f32 values: exact in f32.
        t.cells.push((range, lo.map(|v| v as f32), hi.map(|v| v as f32)));
        t.candidates.extend(candidates.iter().map(|&j| grid.slot[j]));
        for &q in members {
            t.points.push((pts.point(q as usize), q));
            t.point_cell.push(slot as u32);
        }
    }
    t
}

/// The definition itself, every pair: O(N²), for tests on small clouds.
pub fn brute_force(cloud: &Cloud, pts: &Cloud, c: &PredicateConsts) -> Mask {
    let n = cloud.len();
    let data = (0..n)
        .map(|p| {
            let hit = cloud.is_valid(p)
                && (0..n).any(|q| q != p && cloud.is_valid(q) && compatible(c, pts.point(p), pts.point(q)));
            hit as u8
        })
        .collect();
    Mask::new(cloud.width(), cloud.height(), data)
}

struct Grid {
    min: [f64; 3],
    cell: f64,
    dims: [usize; 3],
    /// `start[k]..start[k + 1]` indexes `order` for cell k (x fastest).
    start: Vec<u32>,
    /// Valid point indices, sorted by cell.
    order: Vec<u32>,
    /// The cells that hold points, in order.
    filled: Vec<u32>,
    /// Cell k's index in `boxes` (u32::MAX when empty).
    slot: Vec<u32>,
    /// The tight box (lo, hi) of each filled cell's points: a floor's cells
    /// are as thin as the floor, so a floor pivot rejects them whole.
    boxes: Vec<([f64; 3], [f64; 3])>,
}

impl Grid {
    fn new(cloud: &Cloud, pts: &Cloud, wanted_cell: f64) -> Grid {
        let valid: Vec<u32> = (0..cloud.len())
            .filter(|&i| cloud.is_valid(i) && pts.point(i).iter().all(|v| v.is_finite()))
            .map(|i| i as u32)
            .collect();
        let (mut min, mut max) = ([f64::MAX; 3], [f64::MIN; 3]);
        for &i in &valid {
            let p = pts.point(i as usize);
            for a in 0..3 {
                min[a] = min[a].min(p[a] as f64);
                max[a] = max[a].max(p[a] as f64);
            }
        }
        if valid.is_empty() {
            (min, max) = ([0.0; 3], [0.0; 3]);
        }
        let extent = |cell: f64| [0, 1, 2].map(|a| ((max[a] - min[a]) / cell).floor() + 1.0);
        let mut cell = wanted_cell;
        // At most two cells a point too: a scan's grid spans 160 m, and
        // cells beyond that are memory to clear and walk, not pruning.
        let most = MAX_CELLS.min((2 * valid.len()).max(1 << 12) as f64);
        while extent(cell).iter().product::<f64>() > most {
            cell *= 2.0;
        }
        let dims = extent(cell).map(|n| n as usize);
        let cells = dims.iter().product::<usize>();
        let mut grid = Grid {
            min,
            cell,
            dims,
            start: vec![0; cells + 1],
            order: vec![],
            filled: vec![],
            slot: vec![u32::MAX; cells],
            boxes: vec![],
        };
        // Counting sort of the valid points by cell.
        let keys: Vec<usize> = valid.iter().map(|&i| grid.key_of(pts.point(i as usize))).collect();
        for &k in &keys {
            grid.start[k + 1] += 1;
        }
        for k in 1..grid.start.len() {
            grid.start[k] += grid.start[k - 1];
        }
        let mut next = grid.start.clone();
        grid.order = vec![0; valid.len()];
        for (&i, &k) in valid.iter().zip(&keys) {
            grid.order[next[k] as usize] = i;
            next[k] += 1;
        }
        for k in 0..cells {
            if grid.start[k] == grid.start[k + 1] {
                continue;
            }
            let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
            for &q in grid.points(k) {
                let p = pts.point(q as usize);
                for a in 0..3 {
                    lo[a] = lo[a].min(p[a] as f64);
                    hi[a] = hi[a].max(p[a] as f64);
                }
            }
            grid.slot[k] = grid.boxes.len() as u32;
            grid.boxes.push((lo, hi));
            grid.filled.push(k as u32);
        }
        grid
    }

    fn points(&self, k: usize) -> &[u32] {
        &self.order[self.start[k] as usize..self.start[k + 1] as usize]
    }

    /// The filled cells that may hold a partner of some point of cell `k`:
    /// those around it whose tight boxes may match its tight box.
    fn candidates(&self, reach: &Reach, k: usize) -> Vec<usize> {
        let (lo, hi) = self.boxes[self.slot[k] as usize];
        let r = reach.radius(reach.max_dy());
        let range = |a: usize, lo: f64, hi: f64| self.coord(a, lo)..=self.coord(a, hi);
        let mut out = vec![];
        for cz in range(2, lo[2] - r, hi[2] + r) {
            for cy in range(1, lo[1] - reach.max_dy(), hi[1] + reach.max_dy()) {
                for cx in range(0, lo[0] - r, hi[0] + r) {
                    let j = (cz * self.dims[1] + cy) * self.dims[0] + cx;
                    let s = self.slot[j];
                    if s != u32::MAX && reach.boxes_may_match((lo, hi), self.boxes[s as usize]) {
                        out.push(j);
                    }
                }
            }
        }
        out
    }

    fn coord(&self, axis: usize, value: f64) -> usize {
        let c = ((value - self.min[axis]) / self.cell).floor();
        c.clamp(0.0, (self.dims[axis] - 1) as f64) as usize
    }

    fn key_of(&self, p: [f32; 3]) -> usize {
        let [x, y, z] = [0, 1, 2].map(|a| self.coord(a, p[a] as f64));
        (z * self.dims[1] + y) * self.dims[0] + x
    }
}
