//! An occupancy grid in the scene's ground plane, laid out as ROS
//! map_server and Nav2 load it: map x forward (the scene's z), map y to the
//! left (−x), row 0 of the image at the top (largest y), `origin` the pose
//! of the lower-left cell's corner. A cell is occupied where an obstacle
//! point stands, free where the floor was seen (a valid point that is not
//! an obstacle, within H_T of the floor when it is known, or the halo the
//! definition marks at an object's foot), unknown elsewhere.
use super::{Frame, Pts, Scene};
use crate::error::{Error, Result};

/// The most cells a grid may have.
pub const MAX_CELLS: usize = 1 << 26;

/// A cell nothing was seen in (ROS -1).
pub const UNKNOWN: i8 = -1;
/// A cell where floor was seen and no obstacle.
pub const FREE: i8 = 0;
/// A cell where an obstacle stands.
pub const OCCUPIED: i8 = 100;

#[derive(Clone, Copy, Debug, PartialEq)]
/// How to rasterize the occupancy grid.
pub struct GridOptions {
    /// Cell side, metres.
    pub resolution: f64,
    /// Points farther than this (horizontally) are left out; `None`: all.
    pub max_range: Option<f64>,
}

impl Default for GridOptions {
    fn default() -> Self {
        GridOptions { resolution: 0.05, max_range: None }
    }
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
/// An occupancy grid in the ground plane, as ROS `nav_msgs/OccupancyGrid` holds it.
pub struct Grid {
    /// The frame of its ground plane.
    pub frame: Frame,
    /// Metres per cell.
    pub resolution: f64,
    /// Cells across.
    pub width: usize,
    /// Cells down.
    pub height: usize,
    /// [x, y, yaw] of the lower-left cell's corner, map axes.
    pub origin: [f64; 3],
    /// Row-major from the top row: `UNKNOWN`, `FREE` or `OCCUPIED`
    /// (nav_msgs/OccupancyGrid's values, rows as in the image file).
    #[serde(skip)]
    pub cells: Vec<i8>,
}

impl Grid {
    /// The cell of map point (x, y): (column, row from the top).
    pub fn cell_of(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        let cx = ((x - self.origin[0]) / self.resolution).floor();
        let cy = ((y - self.origin[1]) / self.resolution).floor();
        if cx < 0.0 || cy < 0.0 || cx >= self.width as f64 || cy >= self.height as f64 {
            return None;
        }
        Some((cx as usize, self.height - 1 - cy as usize))
    }

    /// The cell at column `col`, row `row` (row 0 at the top, as in the image file).
    pub fn at(&self, col: usize, row: usize) -> i8 {
        self.cells[row * self.width + col]
    }
}

/// Map axes (x forward, y left) of a point in the scene's frame.
#[inline(always)]
pub fn map_xy(p: [f32; 3]) -> (f64, f64) {
    (p[2] as f64, -(p[0] as f64))
}

/// ⌊d / r⌋ for d ≥ 0 (`cell_of`'s rule: the bounds hold every point, so
/// the quotient is ≥ 0, where truncation is the floor), from the product
/// d · (1/r): it is within 3 ulps of the quotient (< 4·10⁻⁷ below 2^30;
/// a grid has at most 2^26 cells), so away from an integer both have the
/// same floor; within 10⁻⁶ of one, the division decides. Two divisions a
/// point were a third of the grid's time.
#[inline(always)]
fn cell_index(d: f64, r: f64, inv: f64) -> usize {
    let t = d * inv;
    if t > -1.0 && t < (1u64 << 30) as f64 {
        // SAFETY (what it buys: the saturating casts to and from usize are
        // a dozen instructions each, most of this function's time): t is
        // finite and within (−1, 2^30), so its truncation fits an i32.
        let k: i32 = unsafe { t.to_int_unchecked() };
        let frac = t - k as f64;
        if frac > 1e-6 && frac < 1.0 - 1e-6 {
            return k as usize;
        }
    }
    (d / r) as usize
}

/// `pts`: every pixel's point in the scene's frame.
pub(crate) fn grid(s: &Scene, pts: Pts, o: &GridOptions) -> Result<Grid> {
    if !(o.resolution.is_finite() && o.resolution > 0.0) {
        return Err(Error::param("grid resolution", format!("{} m must be > 0", o.resolution)));
    }
    let max2 = o.max_range.map_or(f32::INFINITY, |m| (m * m) as f32);
    let kept = |i: usize| pts.get(i).filter(|p| p[0] * p[0] + p[2] * p[2] <= max2);
    // Bounds of what was seen, the camera included (min and max are exact
    // in any order: chunks in parallel).
    use rayon::prelude::*;
    const CHUNK: usize = 1 << 15;
    let n = pts.len();
    let (lo, hi) = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let (mut lo, mut hi) = ((0.0f32, 0.0f32), (0.0f32, 0.0f32));
            // Finite values: a select is one `minss`, `f32::min` three.
            let (min, max) = (|a: f32, b: f32| if b < a { b } else { a }, |a: f32, b: f32| if b > a { b } else { a });
            for p in crate::chunks::range(c, CHUNK, n).filter_map(kept) {
                lo = (min(lo.0, p[2]), min(lo.1, -p[0]));
                hi = (max(hi.0, p[2]), max(hi.1, -p[0]));
            }
            (lo, hi)
        })
        .reduce(
            || ((0.0, 0.0), (0.0, 0.0)),
            |(alo, ahi), (blo, bhi)| ((alo.0.min(blo.0), alo.1.min(blo.1)), (ahi.0.max(bhi.0), ahi.1.max(bhi.1))),
        );
    let (lo, hi) = ((lo.0 as f64, lo.1 as f64), (hi.0 as f64, hi.1 as f64));
    let r = o.resolution;
    let origin = [(lo.0 / r).floor() * r, (lo.1 / r).floor() * r, 0.0];
    let width = ((hi.0 - origin[0]) / r).floor() as usize + 1;
    let height = ((hi.1 - origin[1]) / r).floor() as usize + 1;
    if width.saturating_mul(height) > MAX_CELLS {
        return Err(Error::param(
            "grid",
            format!("{width}×{height} cells of {r} m: use a coarser --grid-resolution or a max range"),
        ));
    }
    // Each point raises its cell to what it saw: OCCUPIED over FREE over
    // UNKNOWN, whatever the order, so chunks run in parallel on atomic
    // cells (a cell already at least that high is only read).
    use std::sync::atomic::{AtomicI8, Ordering::Relaxed};
    let cells: Vec<AtomicI8> = (0..width * height).map(|_| AtomicI8::new(UNKNOWN)).collect();
    let inv = 1.0 / r;
    (0..n.div_ceil(CHUNK)).into_par_iter().for_each(|c| {
        for i in crate::chunks::range(c, CHUNK, n) {
            let Some(p) = kept(i) else { continue };
            let (x, y) = map_xy(p);
            let cx = cell_index(x - origin[0], r, inv).min(width - 1);
            let cy = cell_index(y - origin[1], r, inv).min(height - 1);
            let marked = s.mask.data[i] != 0;
            // The halo at an object's foot is floor that was seen: free.
            let seen = if marked && !s.is_halo(p) {
                OCCUPIED
            } else if marked || s.height(p).is_none_or(|h| h.abs() < s.ht) {
                FREE
            } else {
                continue;
            };
            let cell = &cells[(height - 1 - cy) * width + cx];
            if cell.load(Relaxed) < seen {
                cell.fetch_max(seen, Relaxed);
            }
        }
    });
    let g = Grid {
        frame: s.frame,
        resolution: r,
        width,
        height,
        origin,
        cells: cells.into_iter().map(AtomicI8::into_inner).collect(),
    };
    Ok(g)
}

#[cfg(test)]
mod tests {
    use super::cell_index;

    /// The product's floor is the quotient's, on and next to cell edges.
    #[test]
    fn cell_index_is_the_floor_of_the_quotient() {
        let mut next = crate::test_rng::uniform(0x9e37_79b9_7f4a_7c15);
        for r in [0.05, 0.1, 0.025, 0.07, 0.3, 1.0 / 3.0] {
            let inv = 1.0 / r;
            for _ in 0..20_000 {
                let k = (next() * 4000.0).floor();
                for d in [
                    k * r,
                    (k + next()) * r,
                    f64::from_bits((k * r).to_bits() + 1),
                    f64::from_bits((k * r).to_bits().saturating_sub(1)),
                ] {
                    let d = d.max(0.0);
                    assert_eq!(cell_index(d, r, inv), (d / r) as usize, "d {d} r {r}");
                }
            }
        }
    }
}
