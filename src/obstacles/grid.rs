//! An occupancy grid in the scene's ground plane, laid out as ROS
//! map_server and Nav2 load it: map x forward (the scene's z), map y to the
//! left (−x), row 0 of the image at the top (largest y), `origin` the pose
//! of the lower-left cell's corner. A cell is occupied where an obstacle
//! point stands, free where the floor was seen (a valid point that is not
//! an obstacle, within H_T of the floor when it is known, or the halo the
//! definition marks at an object's foot), unknown elsewhere.
use super::{halo_from, Frame, Pts, Scene};
use crate::error::{Error, Result};
use crate::threshold;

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

/// Pixels per block of the passes below: one loop computes every pixel
/// of a block without a branch (it vectorizes), a second uses the results.
const BLOCK: usize = 256;
/// Pixels per chunk of the parallel passes.
const CHUNK: usize = 1 << 15;

/// The map axes' bounds (x min, y min, x max, y max) of the points of
/// pixels `r` that count ([`kept`]), the camera's (0, 0) included.
fn bounds(pts: &Pts, r: std::ops::Range<usize>, max2: f32) -> [f32; 4] {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::lanes::has_avx2() {
        // SAFETY: the CPU was just checked to support AVX2.
        return unsafe { bounds_avx2(pts, r, max2) };
    }
    bounds_in(pts, r, max2)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn bounds_avx2(pts: &Pts, r: std::ops::Range<usize>, max2: f32) -> [f32; 4] {
    bounds_in(pts, r, max2)
}

/// Whether a point counts for the grid: valid, and within the range.
#[inline(always)]
fn kept(pts: &Pts, p: [f32; 3], max2: f32) -> bool {
    pts.valid(p) & (p[0] * p[0] + p[2] * p[2] <= max2)
}

#[inline(always)]
fn bounds_in(pts: &Pts, r: std::ops::Range<usize>, max2: f32) -> [f32; 4] {
    let (x, z) = (&pts.x[r.clone()], &pts.z[r.clone()]);
    let y = &pts.y[r];
    // Eight lanes, each its own min and max (selects on finite values:
    // min and max are exact in any order); a point not kept counts as the
    // camera's (0, 0), which the bounds hold anyway.
    let (mut lo_x, mut lo_y, mut hi_x, mut hi_y) = ([0f32; 8], [0f32; 8], [0f32; 8], [0f32; 8]);
    let n = x.len().min(y.len()).min(z.len());
    let whole = n - n % 8;
    for j0 in (0..whole).step_by(8) {
        let (x, y, z) = (&x[j0..j0 + 8], &y[j0..j0 + 8], &z[j0..j0 + 8]);
        for l in 0..8 {
            let k = kept(pts, [x[l], y[l], z[l]], max2);
            let (mx, my) = (if k { z[l] } else { 0.0 }, if k { -x[l] } else { 0.0 });
            lo_x[l] = if mx < lo_x[l] { mx } else { lo_x[l] };
            lo_y[l] = if my < lo_y[l] { my } else { lo_y[l] };
            hi_x[l] = if mx > hi_x[l] { mx } else { hi_x[l] };
            hi_y[l] = if my > hi_y[l] { my } else { hi_y[l] };
        }
    }
    for j in whole..n {
        if kept(pts, [x[j], y[j], z[j]], max2) {
            (lo_x[0], lo_y[0]) = (lo_x[0].min(z[j]), lo_y[0].min(-x[j]));
            (hi_x[0], hi_y[0]) = (hi_x[0].max(z[j]), hi_y[0].max(-x[j]));
        }
    }
    let fold = |v: [f32; 8], f: fn(f32, f32) -> f32| v.into_iter().reduce(f).expect("eight lanes");
    [fold(lo_x, f32::min), fold(lo_y, f32::min), fold(hi_x, f32::max), fold(hi_y, f32::max)]
}

/// The cells' layout and the rule of what a point saw.
struct Raster {
    origin: [f64; 2],
    r: f64,
    width: usize,
    height: usize,
    max2: f32,
    /// Points at `y ≥ halo_from` are within H_T above the floor (the
    /// halo), those up to `floor_to` within H_T below it: [`Floor`].
    floor: Floor,
}

/// Which heights are floor, as thresholds on y (y down; [`crate::threshold`]).
#[derive(Clone, Copy)]
struct Floor {
    /// No floor known: every point is floor, none is halo.
    none: bool,
    /// `floor_y − y < H_T` (in f64) from here on: the halo.
    halo_from: f32,
    /// `floor_y − y > −H_T` up to here.
    floor_to: f32,
}

impl Floor {
    fn new(floor_y: Option<f64>, ht: f64) -> Floor {
        let fy = floor_y.unwrap_or(f64::NAN);
        Floor {
            none: floor_y.is_none(),
            halo_from: halo_from(floor_y, ht),
            floor_to: threshold::last(|y| fy - y as f64 > -ht),
        }
    }
}

impl Raster {
    /// Pixels `r` (their `mask`) raised into `cells`.
    fn points(&self, pts: &Pts, mask: &[u8], r: std::ops::Range<usize>, cells: &[std::sync::atomic::AtomicI8]) {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::lanes::has_avx2() {
            // SAFETY: the CPU was just checked to support AVX2.
            return unsafe { self.points_avx2(pts, mask, r, cells) };
        }
        self.points_in(pts, mask, r, cells)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn points_avx2(&self, pts: &Pts, mask: &[u8], r: std::ops::Range<usize>, cells: &[std::sync::atomic::AtomicI8]) {
        self.points_in(pts, mask, r, cells)
    }

    #[inline(always)]
    fn points_in(&self, pts: &Pts, mask: &[u8], r: std::ops::Range<usize>, cells: &[std::sync::atomic::AtomicI8]) {
        use std::sync::atomic::Ordering::Relaxed;
        let (mut cell, mut seen) = ([0u32; BLOCK], [UNKNOWN; BLOCK]);
        let (last_x, last_y) = ((self.width - 1) as f64, (self.height - 1) as f64);
        for b0 in (r.start..r.end).step_by(BLOCK) {
            let b1 = (b0 + BLOCK).min(r.end);
            let (x, y, z, m) = (&pts.x[b0..b1], &pts.y[b0..b1], &pts.z[b0..b1], &mask[b0..b1]);
            for j in 0..m.len() {
                let p = [x[j], y[j], z[j]];
                let (mx, my) = map_xy(p);
                // ⌊d / r⌋, `Grid::cell_of`'s rule (d ≥ 0 but for rounding
                // at the origin's edge, where truncation gives 0 as well),
                // within the grid (NaN, of a point not kept, to 0).
                let index = |d: f64, last: f64| {
                    let t = d / self.r;
                    let t = if t > 0.0 { t } else { 0.0 };
                    let t = if t < last { t } else { last };
                    // SAFETY (what it buys: the saturating cast is a dozen
                    // instructions a lane, a fifth of this loop): t is within
                    // [0, last], last < MAX_CELLS < 2^31, so it fits an i32.
                    unsafe { t.to_int_unchecked::<i32>() }
                };
                let (cx, cy) = (index(mx - self.origin[0], last_x), index(my - self.origin[1], last_y));
                cell[j] = ((self.height as i32 - 1 - cy) * self.width as i32 + cx) as u32;
                let (marked, halo) = (m[j] != 0, p[1] >= self.floor.halo_from);
                // The halo at an object's foot is floor that was seen:
                // free. No floor known: every point is floor. (A NaN y is
                // no point kept.)
                let floor = self.floor.none | (halo & (p[1] <= self.floor.floor_to));
                let (free, occupied) = (kept(pts, p, self.max2) & (marked | floor), marked & !halo);
                // UNKNOWN, FREE or OCCUPIED as arithmetic (−1, 0, 100), not a branch.
                seen[j] = UNKNOWN + free as i8 * (1 + occupied as i8 * (OCCUPIED - FREE));
            }
            // Each point raises its cell to what it saw: OCCUPIED over FREE
            // over UNKNOWN, whatever the order, so chunks run in parallel on
            // atomic cells (a cell already at least that high is only read).
            for j in 0..m.len() {
                let c = &cells[cell[j] as usize];
                if c.load(Relaxed) < seen[j] {
                    c.fetch_max(seen[j], Relaxed);
                }
            }
        }
    }
}

/// `pts`: every pixel's point in the scene's frame.
pub(crate) fn grid(s: &Scene, pts: Pts, o: &GridOptions) -> Result<Grid> {
    if !(o.resolution.is_finite() && o.resolution > 0.0) {
        return Err(Error::param("grid resolution", format!("{} m must be > 0", o.resolution)));
    }
    let max2 = o.max_range.map_or(f32::INFINITY, |m| (m * m) as f32);
    // Bounds of what was seen, the camera included (min and max are exact
    // in any order: chunks in parallel).
    use rayon::prelude::*;
    let n = pts.len().min(s.mask.data.len());
    let [lo0, lo1, hi0, hi1] = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| bounds(&pts, crate::chunks::range(c, CHUNK, n), max2))
        .reduce(|| [0.0; 4], |a, b| [a[0].min(b[0]), a[1].min(b[1]), a[2].max(b[2]), a[3].max(b[3])]);
    let (lo, hi) = ((lo0 as f64, lo1 as f64), (hi0 as f64, hi1 as f64));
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
    use std::sync::atomic::AtomicI8;
    let cells: Vec<AtomicI8> = (0..width * height).map(|_| AtomicI8::new(UNKNOWN)).collect();
    let raster = Raster { origin: [origin[0], origin[1]], r, width, height, max2, floor: Floor::new(s.floor_y, s.ht) };
    (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .for_each(|c| raster.points(&pts, &s.mask.data, crate::chunks::range(c, CHUNK, n), &cells));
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
