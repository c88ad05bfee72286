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
use super::bounds::{abs_range, gap, Reach, SLACK};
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
    let grid = Grid::new(cloud, pts, c.hmax as f64 / 3.0);
    let found: Vec<bool> = grid.order.par_iter().map(|&p| grid.has_partner(pts, c, p as usize)).collect();
    let mut data = vec![0u8; cloud.len()];
    for (&p, f) in grid.order.iter().zip(found) {
        data[p as usize] = f as u8;
    }
    Mask::new(cloud.width(), cloud.height(), data)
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
        while extent(cell).iter().product::<f64>() > MAX_CELLS {
            cell *= 2.0;
        }
        let dims = extent(cell).map(|n| n as usize);
        let mut grid = Grid { min, cell, dims, start: vec![0; dims.iter().product::<usize>() + 1], order: vec![] };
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
        grid
    }

    fn coord(&self, axis: usize, value: f64) -> usize {
        let c = ((value - self.min[axis]) / self.cell).floor();
        c.clamp(0.0, (self.dims[axis] - 1) as f64) as usize
    }

    fn key_of(&self, p: [f32; 3]) -> usize {
        let [x, y, z] = [0, 1, 2].map(|a| self.coord(a, p[a] as f64));
        (z * self.dims[1] + y) * self.dims[0] + x
    }

    /// The span of cell `i` along `axis`, widened by the slack.
    fn span(&self, axis: usize, i: usize) -> (f64, f64) {
        let pad = self.cell * SLACK;
        let lo = self.min[axis] + i as f64 * self.cell;
        (lo - pad, lo + self.cell + pad)
    }

    fn has_partner(&self, pts: &Cloud, c: &PredicateConsts, p: usize) -> bool {
        let pp = pts.point(p);
        let [xp, yp, zp] = pp.map(|v| v as f64);
        let reach = Reach::new(c, self.cell * SLACK);
        for cy in self.coord(1, yp - reach.max_dy())..=self.coord(1, yp + reach.max_dy()) {
            let (y0, y1) = self.span(1, cy);
            let (dy_min, dy_max) = abs_range(y0 - yp, y1 - yp);
            if !reach.band_meets(dy_min, dy_max) {
                continue;
            }
            let r = reach.radius(dy_max);
            for cz in self.coord(2, zp - r)..=self.coord(2, zp + r) {
                let dz = gap(self.span(2, cz), zp);
                for cx in self.coord(0, xp - r)..=self.coord(0, xp + r) {
                    let dx = gap(self.span(0, cx), xp);
                    if dx * dx + dz * dz > r * r {
                        continue;
                    }
                    let k = (cz * self.dims[1] + cy) * self.dims[0] + cx;
                    let cell = &self.order[self.start[k] as usize..self.start[k + 1] as usize];
                    if cell.iter().any(|&q| q as usize != p && compatible(c, pp, pts.point(q as usize))) {
                        return true;
                    }
                }
            }
        }
        false
    }
}
