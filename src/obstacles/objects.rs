//! Objects: obstacle pixels grouped into connected components on the range
//! image. Two 8-neighbouring obstacle pixels join when their points are
//! closer than `gap_m + gap_per_m · z` (z the larger of their camera-frame
//! depths: the spacing of a range image's points grows with depth, and so
//! does its noise). An unorganized cloud has no neighbours in an image:
//! any two of its obstacle points join under the same rule, with a
//! scanner's range for z. Labels are deterministic: each component's root
//! is its first pixel in raster (input) order, and ids count components in
//! that order.
use super::{Pts, Scene};
use crate::error::Result;
use rayon::prelude::*;

/// How obstacle pixels join into objects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectOptions {
    /// The join distance at depth 0, metres.
    pub gap_m: f64,
    /// Its growth with depth, metres per metre.
    pub gap_per_m: f64,
    /// Components with fewer obstacle points are specks, not objects.
    pub min_points: usize,
}

impl Default for ObjectOptions {
    /// 3 cm + 3 cm per metre of depth (6 cm at 1 m, 12 cm at 3 m: several
    /// times a Kinect's point spacing and noise there, and less than the
    /// gaps between the objects of the shared frames); 50 points.
    fn default() -> Self {
        ObjectOptions { gap_m: 0.03, gap_per_m: 0.03, min_points: 50 }
    }
}

/// One object, in the scene's frame (metres).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Object {
    /// Label, 1-based, deterministic for a given mask.
    pub id: u32,
    /// Obstacle points of the object, its foot's halo included.
    pub points: usize,
    /// Mean, and axis-aligned bounds, of the object's own points: with a
    /// known floor, the points within H_T of it (the halo the definition
    /// marks around an object's foot) are left out, so the box is the
    /// physical object.
    pub centroid: [f64; 3],
    /// Lowest corner of its axis-aligned box.
    pub min: [f64; 3],
    /// Highest corner of its axis-aligned box.
    pub max: [f64; 3],
    /// Top above the floor, when the floor is known.
    pub height_m: Option<f64>,
    /// The nearest point's horizontal distance from the camera (x, z).
    pub distance_m: f64,
    /// [u0, v0, u1, v1], inclusive, over all its pixels.
    pub pixel_box: [u32; 4],
}

/// Buffers kept between frames.
#[derive(Default)]
pub struct Buffers {
    parent: Vec<u32>,
    /// Each pixel's object id, 0 for none.
    pub labels: Vec<u32>,
    acc: Vec<Acc>,
    ids: Vec<u32>,
    /// Unorganized clouds: (cell key, point, depth) of the obstacle points,
    /// sorted, and their depths for the median.
    cells: Vec<(u64, u32, f32)>,
    depths: Vec<f32>,
}

/// The depth a point's join distance grows with: its camera-frame z, or a
/// scanner's range (its points lie all around).
#[inline(always)]
fn depth_of(s: &Scene, i: usize) -> f32 {
    let (x, y, z) = (s.cloud.x[i], s.cloud.y[i], s.cloud.z[i]);
    if s.cloud.is_scanner() {
        ((x * x + y * y) + z * z).sqrt()
    } else {
        z
    }
}

/// Unorganized clouds (a KITTI scan) have no image neighbours: obstacle
/// points join when closer than the gap at the larger of their depths,
/// found through a grid of cubes of the median obstacle point's gap. Each
/// point searches the cubes within its own gap, so every joining pair is
/// found by its farther point.
fn link_in_space(s: &Scene, pts: Pts, (g0, g1): (f32, f32), b: &mut Buffers) {
    // (cell, point, depth) of each obstacle point, the depth computed once.
    b.cells.clear();
    b.depths.clear();
    for i in (0..pts.len()).filter(|&i| s.mask.data[i] != 0 && pts.get(i).is_some()) {
        let d = depth_of(s, i);
        b.cells.push((0, i as u32, d));
        b.depths.push(d);
    }
    if b.depths.is_empty() {
        return;
    }
    let mid = b.depths.len() / 2;
    let median = *b.depths.select_nth_unstable_by(mid, f32::total_cmp).1;
    let cell = (g0 + g1 * median).max(1e-3) as f64;
    const BIAS: i64 = 1 << 20;
    let coord = |v: f32| ((v as f64 / cell).floor() as i64).clamp(-BIAS + 1, BIAS - 1);
    let cube = |p: [f32; 3]| [coord(p[0]), coord(p[1]), coord(p[2])];
    let key = |c: [i64; 3]| ((c[0] + BIAS) as u64) << 42 | ((c[1] + BIAS) as u64) << 21 | (c[2] + BIAS) as u64;
    let at = |i: u32| [pts.x[i as usize], pts.y[i as usize], pts.z[i as usize]];
    for e in b.cells.iter_mut() {
        e.0 = key(cube(at(e.1)));
        b.parent[e.1 as usize] = e.1;
    }
    b.cells.sort_unstable_by_key(|e| (e.0, e.1));
    let (cells, parent) = (&b.cells, &mut b.parent);
    for &(_, i, di) in cells {
        let p = at(i);
        let gap = g0 + g1 * di;
        let reach = (gap as f64 / cell).ceil() as i64;
        let c = cube(p);
        for dx in -reach..=reach {
            for dy in -reach..=reach {
                for dz in -reach..=reach {
                    let k = key([c[0] + dx, c[1] + dy, c[2] + dz]);
                    let from = cells.partition_point(|e| e.0 < k);
                    for &(_, j, dj) in cells[from..].iter().take_while(|e| e.0 == k) {
                        if j == i || dj > di {
                            continue; // the farther point of a pair finds it
                        }
                        let q = at(j);
                        let (ex, ey, ez) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                        if ex * ex + ey * ey + ez * ez < gap * gap {
                            union(parent, i, j);
                        }
                    }
                }
            }
        }
    }
}

#[derive(Clone, Copy)]
struct Acc {
    points: usize,
    body: usize,
    sum: [f64; 3],
    min: [f32; 3],
    max: [f32; 3],
    nearest: f64,
    pixel_box: [u32; 4],
}

const NONE: u32 = u32::MAX;

fn find(parent: &mut [u32], i: u32) -> u32 {
    find_in(parent, 0, i)
}

/// Joins two components; the smaller index becomes the root, so a root is
/// always its component's first pixel in raster order.
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

/// The next marked pixel of `mask` in `from..end` (`end` without one):
/// eight mask bytes at a time, since most of a frame is not obstacle.
#[inline(always)]
fn next_marked(mask: &[u8], mut from: usize, end: usize) -> usize {
    while from + 8 <= end {
        let word = u64::from_le_bytes(mask[from..from + 8].try_into().expect("eight bytes"));
        if word != 0 {
            return from + (word.trailing_zeros() / 8) as usize;
        }
        from += 8;
    }
    while from < end && mask[from] == 0 {
        from += 1;
    }
    from
}

/// The joining rule of an organized cloud's neighbours.
struct Join<'a> {
    pts: Pts<'a>,
    /// Camera-frame depths (the gap grows with them).
    cz: &'a [f32],
    g0: f32,
    g1: f32,
    w: usize,
}

impl Join<'_> {
    /// Whether pixels `i` and `j` (both valid) are close enough to join.
    #[inline(always)]
    fn close(&self, i: usize, j: usize) -> bool {
        let (x, y, z) = (self.pts.x, self.pts.y, self.pts.z);
        let (dx, dy, dz) = (x[i] - x[j], y[i] - y[j], z[i] - z[j]);
        let (ci, cj) = (self.cz[i], self.cz[j]);
        let gap = self.g0 + self.g1 * if cj > ci { cj } else { ci };
        dx * dx + dy * dy + dz * dz < gap * gap
    }

    /// Row `v`'s obstacle pixels, each joined to its visited neighbours:
    /// left, and (when `up`) up-left, up and up-right. `part` holds the
    /// parents of pixels `base..`, every neighbour looked at among them.
    fn row(&self, mask: &[u8], part: &mut [u32], base: usize, v: usize, up: bool) {
        let w = self.w;
        let (row, end) = (v * w, v * w + w);
        let mut i = next_marked(mask, row, end);
        while i < end {
            if self.pts.get(i).is_some() {
                let u = i - row;
                let mut root = NONE;
                let mut link = |j: usize, part: &mut [u32]| {
                    // Not an obstacle, or already in this pixel's component
                    // (a parent equal to its root): joining changes nothing.
                    let pj = part[j - base];
                    if pj == NONE || pj == root || !self.close(i, j) {
                        return;
                    }
                    let r = find_in(part, base, j as u32);
                    root = match root {
                        NONE => r,
                        // Two components meet: the later root joins the earlier.
                        root if root != r => {
                            let (lo, hi) = if r < root { (r, root) } else { (root, r) };
                            part[hi as usize - base] = lo;
                            lo
                        }
                        root => root,
                    };
                };
                if u > 0 {
                    link(i - 1, part);
                }
                if up {
                    if u > 0 {
                        link(i - w - 1, part);
                    }
                    link(i - w, part);
                    if u + 1 < w {
                        link(i - w + 1, part);
                    }
                }
                part[i - base] = if root == NONE { i as u32 } else { root };
            }
            i = next_marked(mask, i + 1, end);
        }
    }

    /// Row `v`'s obstacle pixels joined to the row above (a stripe's first
    /// row to the stripe before it).
    fn across(&self, mask: &[u8], parent: &mut [u32], v: usize) {
        let w = self.w;
        let (row, end) = (v * w, v * w + w);
        let mut i = next_marked(mask, row, end);
        while i < end {
            if parent[i] != NONE {
                let (u, above) = (i - row, i - w);
                let first = if u > 0 { above - 1 } else { above };
                let last = if u + 1 < w { above + 1 } else { above };
                for j in first..=last {
                    if parent[j] != NONE && self.close(i, j) {
                        union(parent, i as u32, j as u32);
                    }
                }
            }
            i = next_marked(mask, i + 1, end);
        }
    }
}

/// [`find`] in the parents of pixels `base..` (every index given is there).
fn find_in(part: &mut [u32], base: usize, mut i: u32) -> u32 {
    let at = |i: u32| i as usize - base;
    while part[at(i)] != i {
        let p = part[at(i)];
        part[at(i)] = part[at(p)]; // path halving
        i = p;
    }
    i
}

/// `pts`: every pixel's point in the scene's frame.
pub(crate) fn objects(s: &Scene, pts: Pts, o: &ObjectOptions, b: &mut Buffers) -> Result<Vec<Object>> {
    for (name, v) in [("gap", o.gap_m), ("gap per metre", o.gap_per_m)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(crate::Error::param("objects", format!("{name} {v} must be a finite number ≥ 0")));
        }
    }
    let (w, h) = (s.cloud.width() as usize, s.cloud.height() as usize);
    let n = s.cloud.len();
    let mask = &s.mask.data[..n];
    // Every pixel starts unlinked and unlabelled: cleared in parallel
    // chunks (two full-frame arrays, the largest writes of this pass).
    for (v, fill) in [(&mut b.parent, NONE), (&mut b.labels, 0)] {
        v.truncate(n);
        v.resize(n, fill);
        v.par_chunks_mut(1 << 16).for_each(|c| c.fill(fill));
    }
    b.acc.clear();
    let (g0, g1) = (o.gap_m as f32, o.gap_per_m as f32);
    let (x, y, z, cz) = (pts.x, pts.y, pts.z, &s.cloud.z[..n]);
    if s.cloud.is_organized() {
        // Row stripes in parallel, each joining its pixels to their already
        // visited neighbours inside it; then the first row of each stripe
        // to the row above it. Links only go to earlier pixels and unions
        // keep the smaller root, so the forest's components and roots are
        // those of one raster pass whatever the number of stripes.
        let join = Join { pts, cz, g0, g1, w };
        let stripes = rayon::current_num_threads().clamp(1, h.max(1));
        let rows = h.div_ceil(stripes).max(1);
        let parent = &mut b.parent[..n];
        parent.par_chunks_mut(rows * w).enumerate().for_each(|(k, part)| {
            let v0 = k * rows;
            for v in v0..(v0 + rows).min(h) {
                join.row(mask, part, k * rows * w, v, v > v0);
            }
        });
        for v in (rows..h).step_by(rows) {
            join.across(mask, parent, v);
        }
    } else {
        link_in_space(s, pts, (g0, g1), b);
    }
    // Statistics per component, components numbered by their first pixel.
    // A parent never follows its child in raster order (links go to
    // earlier pixels, unions to the smaller root), so one raster pass that
    // replaces each parent by its parent's (already final) root resolves
    // every pixel without a search.
    for v in 0..h {
        let (row, end) = (v * w, v * w + w);
        let mut i = next_marked(mask, row, end);
        while i < end {
            let parent = b.parent[i];
            if parent != NONE {
                let root = b.parent[parent as usize] as usize;
                b.parent[i] = root as u32;
                let k = if root == i {
                    b.acc.push(Acc {
                        points: 0,
                        body: 0,
                        sum: [0.0; 3],
                        min: [f32::INFINITY; 3],
                        max: [f32::NEG_INFINITY; 3],
                        nearest: f64::INFINITY,
                        pixel_box: [u32::MAX, u32::MAX, 0, 0],
                    });
                    b.acc.len() as u32
                } else {
                    b.labels[root]
                };
                b.labels[i] = k;
                let a = &mut b.acc[k as usize - 1];
                let p = [x[i], y[i], z[i]];
                let (u, v) = ((i - row) as u32, v as u32);
                a.points += 1;
                a.pixel_box =
                    [a.pixel_box[0].min(u), a.pixel_box[1].min(v), a.pixel_box[2].max(u), a.pixel_box[3].max(v)];
                if !s.is_halo(p) {
                    a.body += 1;
                    for ((sum, (min, max)), c) in a.sum.iter_mut().zip(a.min.iter_mut().zip(a.max.iter_mut())).zip(p) {
                        *sum += c as f64;
                        // Finite values: a select, not `f32::min`'s NaN rule.
                        *min = if c < *min { c } else { *min };
                        *max = if c > *max { c } else { *max };
                    }
                    // The squared distance here, its root once per object: the
                    // root is monotonic, so the nearest is the same.
                    a.nearest = a.nearest.min((p[0] as f64).powi(2) + (p[2] as f64).powi(2));
                }
            }
            i = next_marked(mask, i + 1, end);
        }
    }
    for a in b.acc.iter_mut() {
        a.nearest = a.nearest.sqrt();
    }
    // Objects: enough points and a physical body (a component of halo
    // alone is marked floor, not a thing).
    b.ids.clear();
    b.ids.resize(b.acc.len(), 0);
    let ids = &mut b.ids;
    let mut out = vec![];
    for (k, a) in b.acc.iter().enumerate() {
        if a.points < o.min_points || a.body == 0 {
            continue;
        }
        let id = out.len() as u32 + 1;
        ids[k] = id;
        let mean = a.sum.map(|v| v / a.body as f64);
        out.push(Object {
            id,
            points: a.points,
            centroid: mean,
            min: a.min.map(f64::from),
            max: a.max.map(f64::from),
            height_m: s.floor_y.map(|f| f - a.min[1] as f64),
            distance_m: a.nearest,
            pixel_box: a.pixel_box,
        });
    }
    let ids = &b.ids;
    b.labels.par_chunks_mut(1 << 16).for_each(|c| {
        for l in c.iter_mut().filter(|l| **l != 0) {
            *l = ids[*l as usize - 1];
        }
    });
    Ok(out)
}
