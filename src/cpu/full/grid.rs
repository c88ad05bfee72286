//! cpu-full's grid: the valid points binned into cubes of H_max / 3 (or
//! larger, so that a spread-out cloud keeps at most two cells a point),
//! each cube's points sorted by sub-cube (4 × 4 × 4 a cube) into leaves,
//! all as contiguous x, y, z arrays. A leaf's box is tight, so a floor's
//! leaves are as thin as the floor and a tilted plane's leaves as thin as
//! the plane there: boxes that small reject each other whole.
//!
//! Every buffer is kept for the next frame (a stream allocates nothing
//! once its first frame is done: fresh large buffers cost page faults).
//! The build is parallel over chunks of pixels and over cells; only the
//! counting sort by cell (two passes over the keys) is serial.
use super::super::bounds::Reach;
use crate::chunks::{self, split_at_ends};
use crate::cloud::{is_valid_for, Cloud};
use rayon::prelude::*;

/// Upper bound on grid cells, so memory stays small for spread-out clouds.
const MAX_CELLS: f64 = (1u64 << 22) as f64;
/// Sub-cubes per cell side (a leaf is one sub-cube's points): 4³ keys in
/// the six low bits of a point's key.
const SUB: usize = 4;
const SUB_BITS: u32 = 6;
const SUBS: usize = 1 << SUB_BITS;
/// Pixels per chunk of the parallel passes.
const CHUNK: usize = 1 << 15;

/// One sub-cube's points: `start..end` in the sorted arrays, and their box.
#[derive(Clone, Copy, Debug, Default)]
pub struct Leaf {
    pub start: u32,
    pub end: u32,
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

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
    /// Per slot: the cell's index (x fastest, then y, then z).
    pub filled: Vec<u32>,
    /// Per slot: the tight box (lo, hi) of the cell's points.
    pub boxes: Vec<([f64; 3], [f64; 3])>,
    /// `points[s]..points[s + 1]`: slot s's range in the sorted arrays.
    pub points: Vec<u32>,
    /// Slot s's leaves: `leaves[s * SUBS..][..leaf_count[s]]`.
    leaves: Vec<Leaf>,
    leaf_count: Vec<u8>,
    /// The valid points sorted by cell and leaf (the predicate's frame).
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    /// The pixel of each sorted point.
    pub pixel: Vec<u32>,
    /// Build buffers: each chunk's (fine coordinates, pixel), the keyed and
    /// the sorted (key, pixel) pairs, the cell counts.
    found: Vec<Vec<([i32; 3], u32)>>,
    keyed: Vec<(u32, u32)>,
    sorted: Vec<(u32, u32)>,
    at: Vec<u32>,
}

/// `v` with exactly `n` elements, reusing its memory; new ones are `fill`.
fn sized<T: Clone>(v: &mut Vec<T>, n: usize, fill: T) {
    v.truncate(n);
    v.resize(n, fill);
}

impl Grid {
    /// Rebuilds the grid for the valid points of `cloud` whose `pts`
    /// coordinates are finite, with cells of `wanted_cell` or a power of
    /// two times it.
    pub fn build(&mut self, cloud: &Cloud, pts: &Cloud, wanted_cell: f64) {
        let n = cloud.len();
        let scanner = cloud.is_scanner();
        let (cx, cy, cz) = (&cloud.x[..n], &cloud.y[..n], &cloud.z[..n]);
        let (px, py, pz) = (&pts.x[..n], &pts.y[..n], &pts.z[..n]);
        let inv = SUB as f64 / wanted_cell;
        // The valid points' fine coordinates and pixels, chunk by chunk,
        // with their bounds.
        let chunks = n.div_ceil(CHUNK);
        self.found.resize_with(chunks, Vec::new);
        let bounds: Vec<([i32; 3], [i32; 3])> = self.found[..chunks]
            .par_iter_mut()
            .enumerate()
            .map(|(c, out)| {
                out.clear();
                let (mut lo, mut hi) = ([i32::MAX; 3], [i32::MIN; 3]);
                for i in chunks::range(c, CHUNK, n) {
                    let usable = is_valid_for(scanner, cx[i], cy[i], cz[i])
                        && px[i].is_finite()
                        && py[i].is_finite()
                        && pz[i].is_finite();
                    if usable {
                        let f = [fine_of(px[i] as f64, inv), fine_of(py[i] as f64, inv), fine_of(pz[i] as f64, inv)];
                        for a in 0..3 {
                            lo[a] = lo[a].min(f[a]);
                            hi[a] = hi[a].max(f[a]);
                        }
                        out.push((f, i as u32));
                    }
                }
                (lo, hi)
            })
            .collect();
        let found = &self.found[..chunks];
        let total: usize = found.iter().map(Vec::len).sum();
        let (mut lo, mut hi) = ([0i32; 3], [0i32; 3]);
        if total > 0 {
            for a in 0..3 {
                lo[a] = bounds.iter().map(|b| b.0[a]).min().unwrap_or(0);
                hi[a] = bounds.iter().map(|b| b.1[a]).max().unwrap_or(0);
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
        let dims = dims_at(shift);
        let cells = dims.iter().product::<usize>();
        let sub_shift = shift - SUB.trailing_zeros();
        (self.inv, self.lo, self.shift, self.dims) = (inv, lo, shift, dims);
        self.cell = wanted_cell * (1u64 << sub_shift) as f64;
        // Each valid point's key: its cell, then its sub-cube.
        let key_of = |f: [i32; 3]| {
            let r = [0, 1, 2].map(|a| (f[a] as i64 - lo[a] as i64) as usize);
            let k = ((r[2] >> shift) * dims[1] + (r[1] >> shift)) * dims[0] + (r[0] >> shift);
            let s =
                (((r[2] >> sub_shift) % SUB) * SUB + ((r[1] >> sub_shift) % SUB)) * SUB + ((r[0] >> sub_shift) % SUB);
            ((k as u32) << SUB_BITS) | s as u32
        };
        let mut ends = Vec::with_capacity(chunks);
        for f in found {
            ends.push(ends.last().copied().unwrap_or(0) + f.len() as u32);
        }
        sized(&mut self.keyed, total, (0, 0));
        split_at_ends(&mut self.keyed, &ends).into_par_iter().zip(found).for_each(|(out, points)| {
            for (o, &(f, i)) in out.iter_mut().zip(points) {
                *o = (key_of(f), i);
            }
        });
        // Counting sort by cell: `at[k]` counts, then becomes cell k's start.
        let at = &mut self.at;
        sized(at, cells, 0);
        at.fill(0);
        for &(key, _) in &self.keyed {
            at[(key >> SUB_BITS) as usize] += 1;
        }
        sized(&mut self.slot, cells, u32::MAX);
        self.slot.fill(u32::MAX);
        self.filled.clear();
        self.points.clear();
        self.points.push(0);
        let mut sum = 0;
        for (k, a) in at.iter_mut().enumerate() {
            if *a != 0 {
                self.slot[k] = self.filled.len() as u32;
                self.filled.push(k as u32);
                sum += *a;
                self.points.push(sum);
            }
            *a = sum - *a;
        }
        sized(&mut self.sorted, total, (0, 0));
        for &(key, i) in &self.keyed {
            let a = &mut at[(key >> SUB_BITS) as usize];
            self.sorted[*a as usize] = (key & (SUBS as u32 - 1), i);
            *a += 1;
        }
        // Per cell: sort by sub-cube, gather the coordinates, cut leaves.
        let slots = self.filled.len();
        for v in [&mut self.x, &mut self.y, &mut self.z] {
            sized(v, total, 0.0);
        }
        sized(&mut self.pixel, total, 0);
        sized(&mut self.leaves, slots * SUBS, Leaf::default());
        sized(&mut self.leaf_count, slots, 0);
        sized(&mut self.boxes, slots, ([0.0; 3], [0.0; 3]));
        let ends = &self.points[1..];
        split_at_ends(&mut self.sorted, ends)
            .into_par_iter()
            .zip(split_at_ends(&mut self.x, ends))
            .zip(split_at_ends(&mut self.y, ends))
            .zip(split_at_ends(&mut self.z, ends))
            .zip(split_at_ends(&mut self.pixel, ends))
            .zip(self.leaves.par_chunks_mut(SUBS))
            .zip(self.leaf_count.par_iter_mut())
            .zip(self.boxes.par_iter_mut())
            .zip(&self.points[..slots])
            .for_each(|((((((((seg, x), y), z), pixel), leaves), leaf_count), bounds), &base)| {
                let mut start = [0u32; SUBS];
                for e in seg.iter() {
                    start[e.0 as usize] += 1;
                }
                let count = start;
                let mut sum = 0;
                for s in start.iter_mut() {
                    (*s, sum) = (sum, sum + *s);
                }
                let mut next = start;
                for e in seg.iter() {
                    let at = &mut next[e.0 as usize];
                    let i = e.1 as usize;
                    (x[*at as usize], y[*at as usize], z[*at as usize], pixel[*at as usize]) =
                        (px[i], py[i], pz[i], e.1);
                    *at += 1;
                }
                let (mut clo, mut chi) = ([f64::MAX; 3], [f64::MIN; 3]);
                let mut k = 0;
                for s in (0..SUBS).filter(|&s| count[s] != 0) {
                    let r = start[s] as usize..(start[s] + count[s]) as usize;
                    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
                    for (a, v) in [&x[r.clone()], &y[r.clone()], &z[r.clone()]].into_iter().enumerate() {
                        for &v in v {
                            lo[a] = lo[a].min(v);
                            hi[a] = hi[a].max(v);
                        }
                    }
                    // The min and max of f32 values: exact in f64.
                    let (lo, hi) = (lo.map(f64::from), hi.map(f64::from));
                    for a in 0..3 {
                        clo[a] = clo[a].min(lo[a]);
                        chi[a] = chi[a].max(hi[a]);
                    }
                    leaves[k] = Leaf { start: base + r.start as u32, end: base + r.end as u32, lo, hi };
                    k += 1;
                }
                *leaf_count = k as u8;
                *bounds = (clo, chi);
            });
    }

    /// The leaves of slot `s`.
    pub fn leaves(&self, s: usize) -> &[Leaf] {
        &self.leaves[s * SUBS..s * SUBS + self.leaf_count[s] as usize]
    }

    /// Valid points in the grid.
    pub fn len(&self) -> usize {
        self.pixel.len()
    }

    /// Into `out`, the slots of the filled cells that may hold a partner of
    /// some point of slot `s` (their boxes may match its box), nearest
    /// first: a partner is most often straight above or below.
    pub fn candidates(&self, reach: &Reach, s: usize, out: &mut Vec<(u32, u32)>) {
        let (lo, hi) = self.boxes[s];
        let r = reach.radius(reach.max_dy());
        let range = |a: usize, lo: f64, hi: f64| self.coord(a, lo)..=self.coord(a, hi);
        let k = self.filled[s] as usize;
        let home = [k % self.dims[0], k / self.dims[0] % self.dims[1], k / self.dims[0] / self.dims[1]];
        out.clear();
        for cz in range(2, lo[2] - r, hi[2] + r) {
            for cy in range(1, lo[1] - reach.max_dy(), hi[1] + reach.max_dy()) {
                for cx in range(0, lo[0] - r, hi[0] + r) {
                    let t = self.slot[(cz * self.dims[1] + cy) * self.dims[0] + cx];
                    if t != u32::MAX && reach.boxes_may_match((lo, hi), self.boxes[t as usize]) {
                        let ring = cx.abs_diff(home[0]).max(cz.abs_diff(home[2]));
                        out.push((((ring.min(0xffff) << 16) | cy.abs_diff(home[1]).min(0xffff)) as u32, t));
                    }
                }
            }
        }
        out.sort_unstable();
    }

    /// The cell coordinate of `value` on `axis`, clamped to the grid: the
    /// points' own rule, so that every point lies in the cells spanned by
    /// any interval holding it (the rule is monotone).
    fn coord(&self, axis: usize, value: f64) -> usize {
        let r = fine_of(value, self.inv) as i64 - self.lo[axis] as i64;
        (r.max(0) >> self.shift).min(self.dims[axis] as i64 - 1) as usize
    }
}

/// The fine coordinate of `v`: ⌊v · inv⌋, clamped to ±2^30. Monotone in
/// `v` (a product by a positive constant, a clamp and a floor are), and
/// no libm call: without SSE4.1 `f64::floor` is one, a fifth of the
/// grid's time.
#[inline(always)]
#[allow(clippy::manual_clamp)] // `clamp` keeps a NaN; this must not
fn fine_of(v: f64, inv: f64) -> i32 {
    const LIMIT: f64 = (1 << 30) as f64;
    // `max` and `min` drop a NaN operand: t is never NaN.
    let t = (v * inv).max(-LIMIT).min(LIMIT);
    // SAFETY (what it buys: the saturating `as` costs a fifth of the key
    // pass, by instruction count): t is finite and within ±2^30, so the
    // truncation toward zero fits an i32.
    let i: i32 = unsafe { t.to_int_unchecked() };
    // Toward zero, then down for negative non-integers: the floor.
    i - ((i as f64) > t) as i32
}
