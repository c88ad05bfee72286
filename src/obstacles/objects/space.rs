//! Unorganized clouds (a KITTI scan) have no image neighbours: their
//! obstacle points join through a grid of cubes.
use super::join::find;
use super::{Pts, Scene};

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
/// points join when closer than the gap at the larger of their depths.
/// Every joining pair is found by its farther point (its gap is the
/// pair's), in a grid of cubes at least that gap wide, so among the 27
/// cubes around it. The gap grows with depth (3 cm to 2.4 m on a KITTI
/// scan), so one cube size does not fit all: points are grouped by the
/// power of two of their gap (levels), and each level's points search a
/// grid of its cube size holding every point of that level or nearer.
pub(super) fn link_in_space(s: &Scene, pts: Pts, (g0, g1): (f32, f32), b: &mut Space, parent: &mut [u32]) {
    // (level, point, depth) of each obstacle point, the depth computed once.
    let base = (g0 as f64).max(1e-3);
    // A level's cubes are this much wider than its widest gap: the f32
    // distance test may pass a pair a rounding farther apart.
    const MARGIN: f64 = 1.001;
    // The cubes of a level; for any gap one is wide enough (an infinite
    // gap, of a range that overflows, puts every point in one cube).
    let cell_of = |level: u32| base * 2f64.powi(level as i32);
    let level_of = |gap: f32| {
        let mut level = 0;
        while cell_of(level) < MARGIN * gap as f64 {
            level += 1;
        }
        level
    };
    b.points.clear();
    for i in (0..pts.len()).filter(|&i| s.mask.data[i] != 0 && pts.get(i).is_some()) {
        let d = depth_of(s, i);
        b.points.push((level_of(g0 + g1 * d), i as u32, d));
        parent[i] = i as u32;
    }
    b.points.sort_unstable_by_key(|e| (e.0, e.1));
    b.cubes.clear();
    const BIAS: i64 = 1 << 20;
    let at = |i: u32| [pts.x[i as usize], pts.y[i as usize], pts.z[i as usize]];
    let mut next = 0;
    while next < b.points.len() {
        let level = b.points[next].0;
        let end = next + b.points[next..].partition_point(|e| e.0 == level);
        // The grid of this level: every point so far, in cubes of its size
        // (the coordinates kept two cubes inside the key's range, so the
        // cubes around one are consecutive keys along z).
        let cell = cell_of(level);
        let coord = |v: f32| ((v as f64 / cell).floor() as i64).clamp(-BIAS + 2, BIAS - 2);
        let cube = |p: [f32; 3]| [coord(p[0]), coord(p[1]), coord(p[2])];
        let key = |c: [i64; 3]| ((c[0] + BIAS) as u64) << 42 | ((c[1] + BIAS) as u64) << 21 | (c[2] + BIAS) as u64;
        b.cubes.extend(b.points[next..end].iter().map(|&(l, i, d)| (0, i, d, at(i), l)));
        for e in b.cubes.iter_mut() {
            e.0 = key(cube(e.3));
        }
        b.cubes.sort_unstable_by_key(|e| (e.0, e.1));
        let cubes = &b.cubes[..];
        // This level's points in the grid's order, so that points of one
        // cube share its neighbours' runs of keys (found once a cube).
        let mut runs: Option<([i64; 3], Runs)> = None;
        for &(_, i, di, p, l) in cubes {
            if l != level {
                continue;
            }
            let gap = g0 + g1 * di;
            let c = cube(p);
            if runs.is_none_or(|(at, _)| at != c) {
                let mut found = [(0, 0); 9];
                for (n, (dx, dy)) in (-1..=1).flat_map(|dx| (-1..=1).map(move |dy| (dx, dy))).enumerate() {
                    // The three cubes along z, one run of keys.
                    let (lo, hi) = (key([c[0] + dx, c[1] + dy, c[2] - 1]), key([c[0] + dx, c[1] + dy, c[2] + 1]));
                    let from = cubes.partition_point(|e| e.0 < lo);
                    found[n] = (from, from + cubes[from..].iter().take_while(|e| e.0 <= hi).count());
                }
                runs = Some((c, found));
            }
            let Some((_, found)) = runs else { unreachable!("set above") };
            // This point's root, kept as it joins: a candidate whose parent
            // is that root is in its component already (most near ones).
            let mut root = find(parent, i);
            // Along each axis, the cubes before and after this one only
            // where the point is nearer than its gap to their face (both
            // where its coordinate was clamped).
            let reach = MARGIN * gap as f64;
            let [(x0, x1), (y0, y1), (z0, z1)] = [0, 1, 2].map(|a| {
                let (v, k) = (p[a] as f64, c[a]);
                let (before, after) = (v - k as f64 * cell < reach, (k + 1) as f64 * cell - v < reach);
                let clamped = k.abs() == BIAS - 2;
                (-((before | clamped) as i64), (after | clamped) as i64)
            });
            for dx in x0..=x1 {
                for dy in y0..=y1 {
                    let (lo, hi) = (key([c[0] + dx, c[1] + dy, c[2] + z0]), key([c[0] + dx, c[1] + dy, c[2] + z1]));
                    let (from, to) = found[((dx + 1) * 3 + dy + 1) as usize];
                    for &(k, j, dj, q, _) in &cubes[from..to] {
                        // The farther point of a pair finds it; one already
                        // in this point's component needs no test.
                        if (k < lo) | (k > hi) | (j == i) | (dj > di) || parent[j as usize] == root {
                            continue;
                        }
                        let (ex, ey, ez) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                        if ex * ex + ey * ey + ez * ez < gap * gap {
                            let r = find(parent, j);
                            if r != root {
                                // The later root joins the earlier.
                                let (lo, hi) = if r < root { (r, root) } else { (root, r) };
                                parent[hi as usize] = lo;
                                root = lo;
                            }
                        }
                    }
                }
            }
        }
        next = end;
    }
}

/// Per (dx, dy) column around a cube, the range of `cubes` holding its
/// three cubes along z.
type Runs = [(usize, usize); 9];

/// The buffers of [`link_in_space`], kept between frames: (level, point,
/// depth) of the obstacle points, and (cube, point, depth, the point's
/// coordinates: no random reads in the search, level) of a level's grid.
#[derive(Default)]
pub(crate) struct Space {
    points: Vec<(u32, u32, f32)>,
    cubes: Vec<(u64, u32, f32, [f32; 3], u32)>,
}
