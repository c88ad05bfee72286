//! `cpu`: the `proper` policy, bit-identical to cpu-multi, much faster.
//! Exact techniques only; each says why it cannot change the mask:
//!
//! - **Tile bounds.** The image is cut into 8×8-pixel tiles holding the
//!   min/max of x, y, z over their valid points. A pivot skips a tile of its
//!   window when no point of that box can be compatible with it
//!   ([`Reach::may_match`]: the |dy| range misses (H_T, H_max), or the
//!   horizontal gap exceeds the slope cone), bounds taken in f64 with slack,
//!   so only incompatible pairs are skipped. Floors, tilted floors and far
//!   walls then cost almost nothing.
//! - **Monotone skipping.** Marks only ever go from 0 to 1. Once the pivot is
//!   marked, a candidate already marked cannot change the mask, so its test
//!   is skipped, and so is a whole tile whose valid points are all marked
//!   (each tile counts its unmarked valid points). Whatever the thread
//!   interleaving, the final mask is the union of the marks of compatible
//!   pairs: skipping only ever drops pairs whose two marks are already set.
//! - **Bottom-up order and work stealing.** Windows reach only upwards, so a
//!   pivot is marked by the pivots below it or by its own scan. Pivot rows
//!   go to rayon one at a time from the bottom row up: most pivots are then
//!   marked before their own scan and skip everything already marked. The
//!   order changes speed only, never the mask.
//!
//! - **Validity folded into y.** A copy of y holds NaN for invalid points, so
//!   the predicate's first test (H_T < |dy|, false for NaN) rejects them
//!   without a separate validity check; for valid points the copy is y
//!   itself, so the predicate sees the same values.
//!
//! Every pair that is tested is decided by the one f32 predicate.
use super::bounds::Reach;
use crate::cloud::Cloud;
use crate::method::{compatible, Mask};
use crate::params::PredicateConsts;
use crate::window::{WindowConsts, WindowPolicy};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU32, AtomicU8, Ordering::Relaxed};

const TILE: usize = 8;

/// Bounds of the valid points of one tile (empty: min > max).
#[derive(Clone, Copy)]
struct TileBox {
    lo: [f64; 3],
    hi: [f64; 3],
}

struct Tiles {
    across: usize,
    boxes: Vec<TileBox>,
    /// Valid points of each tile not marked yet.
    unmarked: Vec<AtomicU32>,
}

impl Tiles {
    fn new(cloud: &Cloud) -> Tiles {
        let (w, h) = (cloud.width() as usize, cloud.height() as usize);
        let (across, down) = (w.div_ceil(TILE), h.div_ceil(TILE));
        let empty = TileBox { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3] };
        let mut boxes = vec![empty; across * down];
        let mut valid = vec![0u32; across * down];
        for v in 0..h {
            for u in 0..w {
                let i = v * w + u;
                if cloud.is_valid(i) {
                    let t = (v / TILE) * across + u / TILE;
                    valid[t] += 1;
                    let b = &mut boxes[t];
                    for (a, value) in cloud.point(i).into_iter().enumerate() {
                        b.lo[a] = b.lo[a].min(value as f64);
                        b.hi[a] = b.hi[a].max(value as f64);
                    }
                }
            }
        }
        Tiles { across, boxes, unmarked: valid.into_iter().map(AtomicU32::new).collect() }
    }

    fn of(&self, width: usize, i: usize) -> usize {
        (i / width / TILE) * self.across + (i % width) / TILE
    }
}

/// The marks, with each tile's count of unmarked valid points.
struct Marks<'a> {
    marks: Vec<AtomicU8>,
    tiles: &'a Tiles,
    width: usize,
}

impl Marks<'_> {
    fn is_set(&self, i: usize) -> bool {
        self.marks[i].load(Relaxed) != 0
    }

    fn set(&self, i: usize) {
        if !self.is_set(i) && self.marks[i].swap(1, Relaxed) == 0 {
            self.tiles.unmarked[self.tiles.of(self.width, i)].fetch_sub(1, Relaxed);
        }
    }
}

pub fn detect(cloud: &Cloud, consts: &WindowConsts, c: &PredicateConsts) -> Mask {
    let (w, h) = (cloud.width() as usize, cloud.height() as usize);
    let tiles = Tiles::new(cloud);
    let reach = Reach::new(c, 1e-6);
    let y_valid: Vec<f32> = (0..w * h).map(|i| if cloud.is_valid(i) { cloud.y[i] } else { f32::NAN }).collect();
    let marks = Marks { marks: (0..w * h).map(|_| AtomicU8::new(0)).collect(), tiles: &tiles, width: w };
    (0..h).into_par_iter().with_max_len(1).for_each(|v| {
        for p in v * w..(v + 1) * w {
            if cloud.is_valid(p) {
                pivot(cloud, &y_valid, consts, c, &reach, &tiles, &marks, p);
            }
        }
    });
    Mask::new(w as u32, h as u32, marks.marks.into_iter().map(AtomicU8::into_inner).collect())
}

// q indexes x, y_valid, z and the marks alike: a range loop reads best.
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
fn pivot(
    cloud: &Cloud,
    y_valid: &[f32],
    consts: &WindowConsts,
    c: &PredicateConsts,
    reach: &Reach,
    tiles: &Tiles,
    marks: &Marks,
    p: usize,
) {
    let w = cloud.width() as usize;
    let r = WindowPolicy::Proper.window(consts, (p % w) as u32, (p / w) as u32, cloud.z[p], w as u32, cloud.height());
    if r.is_empty() {
        return;
    }
    let pp = cloud.point(p);
    let pf = pp.map(|v| v as f64);
    let mut marked = marks.is_set(p);
    let (u0, u1, v0, v1) = (r.u0 as usize, r.u1 as usize, r.v0 as usize, r.v1 as usize);
    for ty in v0 / TILE..=v1 / TILE {
        for tx in u0 / TILE..=u1 / TILE {
            let t = ty * tiles.across + tx;
            if marked && tiles.unmarked[t].load(Relaxed) == 0 {
                continue; // nothing left to mark there
            }
            let b = &tiles.boxes[t];
            if !reach.may_match(pf, b.lo, b.hi) {
                continue; // also skips tiles without valid points (lo > hi)
            }
            let (ua, ub) = ((tx * TILE).max(u0), (tx * TILE + TILE - 1).min(u1));
            let (va, vb) = ((ty * TILE).max(v0), (ty * TILE + TILE - 1).min(v1));
            for vq in va..=vb {
                for q in vq * w + ua..=vq * w + ub {
                    if q == p || (marked && marks.is_set(q)) {
                        continue;
                    }
                    if compatible(c, pp, [cloud.x[q], y_valid[q], cloud.z[q]]) {
                        marks.set(q);
                        if !marked {
                            marks.set(p);
                            marked = true;
                        }
                    }
                }
            }
        }
    }
}
