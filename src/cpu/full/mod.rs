//! The `full` policy, exactly: `mask[p] = 1` iff some valid `q` anywhere in
//! the cloud is compatible with `p`. No image structure is used, so it also
//! takes unorganized clouds.
//!
//! Instead of N² comparisons, valid points are binned into a uniform 3-D
//! grid of cubes, each cube's points cut into leaves (sub-cubes) with tight
//! boxes ([`grid`]). A leaf of pivots visits only the cells, then the
//! leaves, whose boxes can hold a compatible point of some pivot in its
//! box: |dy| range meeting (H_T, H_max) and horizontal gap within the slope
//! cone `dx² + dz² < dy²·cot²θ_T`; each pivot then tests a surviving leaf's
//! box against itself, and only then the leaf's points ([`search`]). The
//! pruning is done in f64 with margins far wider than the f32 rounding of
//! the predicate, so no compatible pair is ever pruned; every pair that is
//! looked at is decided by the exact f32 predicate. A pivot stops at its
//! first partner and marks both: the relation is symmetric.
mod grid;
mod keys;
mod search;

use super::bounds::{Reach, SLACK};
use crate::cloud::Cloud;
use crate::error::Result;
use crate::level::Rotation;
use crate::method::{compatible, Mask};
use crate::params::PredicateConsts;
use grid::Grid;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU8, Ordering::Relaxed};

/// cpu-full's buffers, kept from frame to frame: a stream allocates
/// nothing but its masks once the first frame of a size is done.
#[derive(Default)]
pub struct Full {
    grid: Grid,
    found: Vec<AtomicBool>,
    /// Per pixel, a partner's pixel or [`NO_PARTNER`]
    /// ([`Full::detect_with_partners`]).
    partner: Vec<AtomicU32>,
    /// The last [`Full::detect_with_partners`] mask.
    mask: Mask,
    /// Whether the next build makes oblique bounds.
    oblique: ObliqueGate,
}

/// Whether a build makes oblique bounds (`grid::Oblique`): they cost
/// every frame a pass over its points and a table a leaf, and they pay
/// where the predicate's frame holds a tilted plane (a pitched camera's
/// floor in the camera frame), which a stream's frames share. A frame
/// that made them and saw them rule out at most [`MIN_RULED_OUT`] of the
/// boxes that matched is followed by [`REPROBE`] frames without; the
/// first frame makes them. Any choice gives the same mask (they only
/// prune, exactly).
#[derive(Default)]
struct ObliqueGate {
    /// Frames still to build without them.
    off_for: u32,
}

/// See [`ObliqueGate`]. Ruled out (of the boxes that matched, a cell's
/// candidates against the cell's bounds included): 0.29–0.61 on the
/// camera frames of pitched cameras (generated rooms 01, 02, 03, 06,
/// milk_cartoon), 0.23 on tum's, 0.02–0.14 on level cameras' (rooms 04,
/// 05, 07, 08) and grabber's (pitched past θ_T: its floor is obstacle),
/// 0.02–0.12 on every level frame. Made on every frame, they cost room 04
/// 0.13 of its time and saved room 01's camera frame 0.25; in a stream of
/// tum's camera frame they save 0.05 of the instructions, in grabber's
/// they cost 0.015.
const MIN_RULED_OUT: f64 = 0.2;
const REPROBE: u32 = 8;

impl ObliqueGate {
    fn on(&self) -> bool {
        self.off_for == 0
    }

    /// After a search: its tally where it had oblique bounds.
    fn update(&mut self, tally: Option<grid::Tally>) {
        self.off_for = match tally {
            Some(t) if (t.ruled_out as f64) <= MIN_RULED_OUT * t.matched as f64 => REPROBE,
            Some(_) => 0,
            None => self.off_for.saturating_sub(1),
        };
    }
}

/// No partner (the pixel is not in the full mask).
pub const NO_PARTNER: u32 = u32::MAX;

impl Full {
    /// Empty buffers (they grow to the first frame).
    pub fn new() -> Self {
        Self::default()
    }

    /// The full mask of `cloud` (validity) with the predicate on `pts`: the
    /// cloud itself in the camera frame, its rotation in the level frame
    /// (NaN where invalid). A valid point whose `pts` coordinates are not
    /// all finite (an f32 overflow of the rotation) is compatible with
    /// nothing: every comparison with an infinite or NaN difference is false.
    pub fn detect(&mut self, cloud: &Cloud, pts: &Cloud, c: &PredicateConsts) -> Mask {
        // Zeroed by the allocator (fresh pages need no pass to clear).
        let mut data = vec![0; cloud.len()];
        self.search(cloud, pts, c, false, &mut data, false);
        Mask::new(cloud.width(), cloud.height(), data)
    }

    /// [`Full::detect`] in the level frame of `r`: `cloud` rotated into
    /// `leveled` (what [`crate::level::rotate_into`] writes, NaN where
    /// invalid) in the pass that also surveys the grid's points, then
    /// searched there: the same mask as `detect(cloud, leveled, c)`.
    pub fn detect_level(
        &mut self,
        cloud: &Cloud,
        r: &Rotation,
        leveled: &mut Cloud,
        c: &PredicateConsts,
    ) -> Result<Mask> {
        self.rotate(cloud, r, leveled)?;
        let mut data = vec![0; cloud.len()];
        self.search(cloud, leveled, c, false, &mut data, true);
        Ok(Mask::new(cloud.width(), cloud.height(), data))
    }

    /// [`Full::detect_with_partners`] in the level frame of `r`, as
    /// [`Full::detect_level`].
    pub fn detect_level_with_partners(
        &mut self,
        cloud: &Cloud,
        r: &Rotation,
        leveled: &mut Cloud,
        c: &PredicateConsts,
    ) -> Result<(&Mask, &[AtomicU32])> {
        self.rotate(cloud, r, leveled)?;
        self.partners_in(cloud, leveled, c, true);
        Ok((&self.mask, &self.partner))
    }

    /// The points of the last search's grid (x, y, z in the predicate's
    /// frame, sorted by cell): the valid points whose coordinates there
    /// are finite, so in the camera frame every valid point of the cloud.
    pub fn points(&self) -> [&[f32]; 3] {
        [&self.grid.x, &self.grid.y, &self.grid.z]
    }

    /// `cloud` rotated by `r` into `out`, and the grid's survey of it.
    fn rotate(&mut self, cloud: &Cloud, r: &Rotation, out: &mut Cloud) -> Result<()> {
        crate::level::shape_like(cloud, out)?;
        let n = cloud.len();
        let (x, y, z) = (&mut out.x[..n], &mut out.y[..n], &mut out.z[..n]);
        x.par_chunks_mut(grid::CHUNK)
            .zip(y.par_chunks_mut(grid::CHUNK))
            .zip(z.par_chunks_mut(grid::CHUNK))
            .enumerate()
            .map(|(k, ((x, y), z))| {
                keys::rotate_and_survey(cloud, r, crate::chunks::range(k, grid::CHUNK, n), [x, y, z])
            })
            .collect_into_vec(self.grid.surveys_mut());
        Ok(())
    }

    /// [`Full::detect`], and for each pixel of the mask the pixel of one
    /// of its partners (found by the search, any of them), [`NO_PARTNER`]
    /// elsewhere: where the `cpu` backend looks first. Both are kept here
    /// until the next call (a stream of the `cpu` backend allocates no
    /// full mask a frame).
    pub fn detect_with_partners(&mut self, cloud: &Cloud, pts: &Cloud, c: &PredicateConsts) -> (&Mask, &[AtomicU32]) {
        self.partners_in(cloud, pts, c, false);
        (&self.mask, &self.partner)
    }

    /// The mask and partners into `self`, the grid's survey made here or
    /// (`surveyed`) by the rotation.
    fn partners_in(&mut self, cloud: &Cloud, pts: &Cloud, c: &PredicateConsts, surveyed: bool) {
        let mut data = std::mem::take(&mut self.mask.data);
        data.clear();
        data.resize(cloud.len(), 0);
        self.search(cloud, pts, c, true, &mut data, surveyed);
        self.mask = Mask::new(cloud.width(), cloud.height(), data);
    }

    /// Into `data` (zeros, one a pixel), the full mask; the grid's survey
    /// made here or (`surveyed`) by the rotation.
    fn search(
        &mut self,
        cloud: &Cloud,
        pts: &Cloud,
        c: &PredicateConsts,
        partners: bool,
        data: &mut [u8],
        surveyed: bool,
    ) {
        let cell = c.hmax as f64 / 3.0;
        self.grid.set_slope(self.oblique.on().then(|| Reach::new(c, 0.0).slope()));
        match surveyed {
            true => self.grid.build_surveyed(cloud, pts, cell),
            false => self.grid.build(cloud, pts, cell),
        }
        let n = self.grid.len();
        self.found.truncate(n);
        self.found.iter_mut().for_each(|f| *f.get_mut() = false);
        self.found.resize_with(n, || AtomicBool::new(false));
        if partners {
            self.partner.truncate(cloud.len());
            self.partner.iter_mut().for_each(|f| *f.get_mut() = NO_PARTNER);
            self.partner.resize_with(cloud.len(), || AtomicU32::new(NO_PARTNER));
        }
        let tally = search::Search::run(&self.grid, c, &self.found, partners.then_some(&self.partner[..]));
        self.oblique.update(tally);
        // Each sorted point's mark to its pixel, on every thread.
        // SAFETY (what it buys: the mask written in parallel; on one
        // thread it took generated room 04 0.32 ms): `AtomicU8` has the
        // size and alignment of `u8`, and `data` is borrowed mutably for
        // this whole call, so nothing else reads or writes it while its
        // bytes are seen as atomics (relaxed stores: plain byte writes).
        let out = unsafe { &*(data as *mut [u8] as *const [AtomicU8]) };
        let (found, pixel) = (&self.found[..], &self.grid.pixel[..]);
        found.par_chunks(grid::CHUNK).zip(pixel.par_chunks(grid::CHUNK)).for_each(|(found, pixel)| {
            for (f, &q) in found.iter().zip(pixel) {
                out[q as usize].store(f.load(Relaxed) as u8, Relaxed);
            }
        });
    }
}

/// [`Full::detect`] with fresh buffers.
pub fn detect(cloud: &Cloud, pts: &Cloud, c: &PredicateConsts) -> Mask {
    Full::new().detect(cloud, pts, c)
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
    /// count, first leaf, leaf count, and its box (lo, hi).
    pub cells: Vec<([u32; 6], [f32; 3], [f32; 3])>,
    /// Per leaf (the cells' sub-cubes, each cell's in one run): first
    /// point, point count, and its tight box (lo, hi).
    pub leaves: Vec<([u32; 2], [f32; 3], [f32; 3])>,
    /// The candidate cells (indices in `cells`) of every cell, one run each.
    pub candidates: Vec<u32>,
}

/// [`Tables`] of `cloud` (validity) with `pts` (the predicate's frame),
/// with fresh buffers.
pub fn tables(cloud: &Cloud, pts: &Cloud, c: &PredicateConsts) -> Tables {
    Full::new().tables(cloud, pts, c)
}

impl Full {
    /// [`Tables`] of `cloud` (validity) with `pts` (the predicate's
    /// frame), the grid built in these buffers (vk-full keeps one `Full`).
    pub fn tables(&mut self, cloud: &Cloud, pts: &Cloud, c: &PredicateConsts) -> Tables {
        // The GPU's search has no oblique bounds.
        self.grid.set_slope(None);
        self.grid.build(cloud, pts, c.hmax as f64 / 3.0);
        let grid = &self.grid;
        let reach = Reach::new(c, grid.cell * SLACK);
        let per_cell: Vec<Vec<u32>> = (0..grid.filled.len())
            .into_par_iter()
            .map_init(<(Vec<_>, grid::Probe)>::default, |(out, probe), s| {
                grid.candidates(&reach, s, out, probe);
                out.iter().map(|&(_, t)| t).collect()
            })
            .collect();
        let mut t = Tables { points: vec![], point_cell: vec![], cells: vec![], candidates: vec![], leaves: vec![] };
        for (slot, candidates) in per_cell.iter().enumerate() {
            let members = grid.points[slot] as usize..grid.points[slot + 1] as usize;
            let (lo, hi) = grid.boxes[slot];
            let leaves = grid.leaves(slot);
            let range = [
                members.start as u32,
                members.len() as u32,
                t.candidates.len() as u32,
                candidates.len() as u32,
                t.leaves.len() as u32,
                leaves.len() as u32,
            ];
            // The points go in sorted order, so a leaf's range indexes `points`.
            t.cells.push((range, lo, hi));
            for l in leaves {
                t.leaves.push(([l.start, l.end - l.start], l.lo, l.hi));
            }
            t.candidates.extend(candidates);
            for q in members {
                t.points.push(([grid.x[q], grid.y[q], grid.z[q]], grid.pixel[q]));
                t.point_cell.push(slot as u32);
            }
        }
        t
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    /// A 40 × 30 lattice on the plane y = slope·z (z from 1 to 2.5 m, x
    /// across 1.2 m), and a box 12 cm high on it (3 cm a side).
    fn floor(slope: f32) -> Cloud {
        let (w, h) = (40, 30);
        let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
        for i in 0..w * h {
            let (u, v) = ((i % w) as f32 / w as f32, (i / w) as f32 / h as f32);
            let (px, pz) = (-0.6 + 1.2 * u, 1.0 + 1.5 * v);
            let top = (0.45..0.5).contains(&u) && (0.45..0.5).contains(&v);
            x.push(px);
            y.push(slope * pz + if top { 0.12 } else { 0.0 });
            z.push(pz);
        }
        Cloud::new(w as u32, h as u32, x, y, z).unwrap()
    }

    /// The first frame makes oblique bounds; a frame where they rule out
    /// little (a level floor) is followed by REPROBE frames without, then
    /// a frame with them; a tilted floor keeps them. Every mask, with
    /// them or without, is the brute force's.
    #[test]
    fn oblique_bounds_follow_what_they_ruled_out() {
        let c = Preset::Kinect.params().derived().predicate;
        let (level, tilted) = (floor(0.0), floor(0.6));
        let mut full = Full::new();
        let mut made = vec![];
        let frames: Vec<&Cloud> =
            std::iter::repeat_n(&level, REPROBE as usize + 1).chain(std::iter::repeat_n(&tilted, 3)).collect();
        for (k, cloud) in frames.iter().enumerate() {
            let m = full.detect(cloud, cloud, &c);
            made.push(full.grid.has_oblique());
            assert_eq!(m.data, brute_force(cloud, cloud, &c).data, "frame {k}");
        }
        let mut want = vec![true];
        want.extend(std::iter::repeat_n(false, REPROBE as usize));
        // The reprobe lands on the tilted floor, which keeps them.
        want.extend([true, true, true]);
        assert_eq!(made, want);
    }
}
