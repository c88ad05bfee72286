//! Unorganized clouds (a KITTI scan) have no image neighbours: their
//! obstacle points join through a grid of cubes.
use super::join::union;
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
/// points join when closer than the gap at the larger of their depths,
/// found through a grid of cubes of the median obstacle point's gap. Each
/// point searches the cubes within its own gap, so every joining pair is
/// found by its farther point.
pub(super) fn link_in_space(
    s: &Scene,
    pts: Pts,
    (g0, g1): (f32, f32),
    cells: &mut Vec<(u64, u32, f32)>,
    depths: &mut Vec<f32>,
    parent: &mut [u32],
) {
    // (cell, point, depth) of each obstacle point, the depth computed once.
    cells.clear();
    depths.clear();
    for i in (0..pts.len()).filter(|&i| s.mask.data[i] != 0 && pts.get(i).is_some()) {
        let d = depth_of(s, i);
        cells.push((0, i as u32, d));
        depths.push(d);
    }
    if depths.is_empty() {
        return;
    }
    let mid = depths.len() / 2;
    let median = *depths.select_nth_unstable_by(mid, f32::total_cmp).1;
    let cell = (g0 + g1 * median).max(1e-3) as f64;
    const BIAS: i64 = 1 << 20;
    let coord = |v: f32| ((v as f64 / cell).floor() as i64).clamp(-BIAS + 1, BIAS - 1);
    let cube = |p: [f32; 3]| [coord(p[0]), coord(p[1]), coord(p[2])];
    let key = |c: [i64; 3]| ((c[0] + BIAS) as u64) << 42 | ((c[1] + BIAS) as u64) << 21 | (c[2] + BIAS) as u64;
    let at = |i: u32| [pts.x[i as usize], pts.y[i as usize], pts.z[i as usize]];
    for e in cells.iter_mut() {
        e.0 = key(cube(at(e.1)));
        parent[e.1 as usize] = e.1;
    }
    cells.sort_unstable_by_key(|e| (e.0, e.1));
    let cells = &cells[..];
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
