//! `cpu`: the `proper` policy, bit-identical to cpu-multi, much faster.
//! Exact techniques only; each says why it cannot change the mask.
//!
//! The mask of the proper policy is, for each valid pixel x,
//! `∃ y: compatible(x, y) ∧ (y ∈ W(x) ∨ x ∈ W(y))`. Both halves are searched
//! per pixel, each stopping at its first partner:
//!
//! 1. **Upward**: a partner in x's own window.
//! 2. **Downward**, only for pixels still unmarked: a pivot y whose window
//!    holds x. Windows reach upwards only, so such y lie below x, within the
//!    largest reach of their tile row; each candidate's window is checked
//!    exactly (from the window sizes of every pixel, computed once).
//!
//! Each pixel decides only its own mark, so there are no races and no
//! atomics. Pruning inside both searches:
//!
//! - **Tile bounds.** 8×8-pixel tiles keep the min/max of x, y, z of their
//!   valid points; a tile is skipped when no point of that box can be
//!   compatible with x ([`Reach::may_match`]: f64 bounds with slack, so only
//!   incompatible pairs are skipped). Floors and far walls cost little.
//! - **Tile reach** (downward search): a tile is skipped when none of its
//!   pivots' windows can reach x (largest o_hi and a, smallest o_lo).
//! - **Validity folded into y**: a copy of y holds NaN for invalid points,
//!   so the predicate's first test (H_T < |dy|, false for NaN) rejects them;
//!   for valid points the copy is y itself.
//!
//! The predicate is symmetric bit for bit (f32 subtraction is exactly
//! antisymmetric), and every pair tested is decided by it, with the pivot
//! first as in cpu-multi.
use super::bounds::Reach;
use crate::cloud::Cloud;
use crate::method::{compatible, Mask};
use crate::params::PredicateConsts;
use crate::window::WindowConsts;
use rayon::prelude::*;

const TILE: usize = 8;

/// The proper window of one pixel: rows v − o_hi … v − o_lo, columns u ± a.
#[derive(Clone, Copy, Default)]
struct WindowReach {
    o_lo: u32,
    o_hi: u32,
    a: u32,
}

/// Bounds of the valid points of one tile, and of their windows.
#[derive(Clone, Copy)]
struct TileInfo {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Smallest o_lo, largest o_hi and a over the tile's valid pivots.
    o_lo: u32,
    o_hi: u32,
    a: u32,
}

struct Frame<'a> {
    cloud: &'a Cloud,
    c: &'a PredicateConsts,
    reach: Reach,
    w: usize,
    h: usize,
    y_valid: Vec<f32>,
    windows: Vec<WindowReach>,
    across: usize,
    tiles: Vec<TileInfo>,
    /// Per row of tiles: the largest o_hi and a of its pivots.
    row_reach: Vec<(u32, u32)>,
}

impl<'a> Frame<'a> {
    fn new(cloud: &'a Cloud, consts: &WindowConsts, c: &'a PredicateConsts) -> Self {
        let (w, h) = (cloud.width() as usize, cloud.height() as usize);
        let k = w.max(h) as u32;
        let valid: Vec<bool> = (0..w * h).map(|i| cloud.is_valid(i)).collect();
        let y_valid = (0..w * h).map(|i| if valid[i] { cloud.y[i] } else { f32::NAN }).collect();
        let windows: Vec<WindowReach> = (0..w * h)
            .into_par_iter()
            .map(|i| {
                if !valid[i] {
                    return WindowReach::default();
                }
                let s = consts.sizes(cloud.z[i], k);
                WindowReach { o_lo: s.o_lo, o_hi: s.o_hi, a: s.a }
            })
            .collect();
        let (across, down) = (w.div_ceil(TILE), h.div_ceil(TILE));
        let empty = TileInfo { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3], o_lo: u32::MAX, o_hi: 0, a: 0 };
        let mut tiles = vec![empty; across * down];
        for i in (0..w * h).filter(|&i| valid[i]) {
            let t = &mut tiles[(i / w / TILE) * across + (i % w) / TILE];
            for (axis, value) in cloud.point(i).into_iter().enumerate() {
                t.lo[axis] = t.lo[axis].min(value as f64);
                t.hi[axis] = t.hi[axis].max(value as f64);
            }
            let r = windows[i];
            (t.o_lo, t.o_hi, t.a) = (t.o_lo.min(r.o_lo), t.o_hi.max(r.o_hi), t.a.max(r.a));
        }
        let row_reach =
            tiles.chunks(across).map(|row| row.iter().fold((0, 0), |(o, a), t| (o.max(t.o_hi), a.max(t.a)))).collect();
        Frame { cloud, c, reach: Reach::new(c, 1e-6), w, h, y_valid, windows, across, tiles, row_reach }
    }

    fn q(&self, i: usize) -> [f32; 3] {
        [self.cloud.x[i], self.y_valid[i], self.cloud.z[i]]
    }

    /// Whether a valid point of tile `t` may be compatible with `p`.
    fn may_match(&self, t: usize, p: [f64; 3]) -> bool {
        self.reach.may_match(p, self.tiles[t].lo, self.tiles[t].hi)
    }

    /// A partner of the valid pivot `x` inside its own window.
    fn upward(&self, x: usize) -> bool {
        let (u, v) = (x % self.w, x / self.w);
        let r = self.windows[x];
        let (u0, u1) = (u.saturating_sub(r.a as usize), (u + r.a as usize).min(self.w - 1));
        let Some(v1) = v.checked_sub(r.o_lo as usize) else { return false };
        let v0 = v.saturating_sub(r.o_hi as usize);
        let (p, pf) = (self.cloud.point(x), self.cloud.point(x).map(|c| c as f64));
        for ty in v0 / TILE..=v1 / TILE {
            for tx in u0 / TILE..=u1 / TILE {
                if !self.may_match(ty * self.across + tx, pf) {
                    continue;
                }
                for vq in (ty * TILE).max(v0)..=(ty * TILE + TILE - 1).min(v1) {
                    let row = vq * self.w;
                    for q in row + (tx * TILE).max(u0)..=row + (tx * TILE + TILE - 1).min(u1) {
                        if q != x && compatible(self.c, p, self.q(q)) {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }

    /// A pivot below the valid pixel `x` whose window holds it and that is
    /// compatible with it.
    fn downward(&self, x: usize) -> bool {
        let (u, v) = (x % self.w, x / self.w);
        let (xp, xf) = (self.cloud.point(x), self.cloud.point(x).map(|c| c as f64));
        for ty in v / TILE..self.h.div_ceil(TILE) {
            let (row_hi, row_a) = self.row_reach[ty];
            let top = ty * TILE;
            if top > v + row_hi as usize {
                continue; // no pivot of this tile row reaches up to x
            }
            let (c0, c1) = (u.saturating_sub(row_a as usize) / TILE, (u + row_a as usize).min(self.w - 1) / TILE);
            for tx in c0..=c1 {
                let t = ty * self.across + tx;
                let info = &self.tiles[t];
                let (left, right) = (tx * TILE, tx * TILE + TILE - 1);
                let gap = if u < left { left - u } else { u.saturating_sub(right) };
                let bottom = (top + TILE - 1).min(self.h - 1);
                // Some pivot y of the tile must have v_y − o_hi ≤ v ≤ v_y − o_lo.
                if info.o_hi == 0 && info.o_lo == u32::MAX
                    || gap > info.a as usize
                    || top > v + info.o_hi as usize
                    || bottom < v + info.o_lo as usize
                    || !self.may_match(t, xf)
                {
                    continue;
                }
                for vy in top.max(v)..=bottom {
                    let row = vy * self.w;
                    for y in row + left..=row + right.min(self.w - 1) {
                        let r = self.windows[y];
                        let (uy, dv) = (y - row, vy - v);
                        let inside = dv >= r.o_lo as usize && dv <= r.o_hi as usize && uy.abs_diff(u) <= r.a as usize;
                        if inside && y != x && compatible(self.c, self.q(y), xp) {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}

pub fn detect(cloud: &Cloud, consts: &WindowConsts, c: &PredicateConsts) -> Mask {
    let f = Frame::new(cloud, consts, c);
    let (w, h) = (f.w, f.h);
    let marks: Vec<u8> = (0..w * h)
        .into_par_iter()
        .with_min_len(w)
        .map(|x| (cloud.is_valid(x) && (f.upward(x) || f.downward(x))) as u8)
        .collect();
    Mask::new(w as u32, h as u32, marks)
}
