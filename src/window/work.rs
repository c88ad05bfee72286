//! Eq. (7) of the paper for a whole frame: N_p = Σ w(p)·h(p) over the
//! valid pivots, with the frame's valid count from the same pass. Every
//! detection reports both, so this runs on every frame: one vectorized
//! pass over the pixels, a window's two sizes per pixel without a branch
//! ([`ceil_div_in_two_steps`]). It used to memoize the sizes by depth and
//! divide by walking, which cost 1.6 ms a Kinect frame and 3.7 ms on the
//! KITTI stereo frame (its depths have too many values to memoize): as
//! much as cpu-full's whole detection.
use super::division::{ceil_div_in_two_steps, in_two_steps, integer};
use super::WindowConsts;
use crate::cloud::{is_valid_for, Cloud};
use rayon::prelude::*;

const CHUNK: usize = 1 << 15;

/// The valid points of `cloud` and their Eq. (7) work. A scanner's points
/// have no pinhole window (a point behind it has z < 0): each valid
/// point's window is then every other valid point, the full definition's
/// pairs. The work saturates at `u64::MAX` (a cloud of millions of points
/// whose windows are capped at millions of pixels: 2^22 points of 2^22 ×
/// 2^22 windows are 2^66).
pub fn valid_and_work(cloud: &Cloud, c: &WindowConsts) -> (usize, u64) {
    if cloud.is_scanner() {
        return scanner_work(cloud.valid_count());
    }
    let n = cloud.len();
    work_of(c, cloud.width().max(cloud.height()), &[[&cloud.x[..n], &cloud.y[..n], &cloud.z[..n]]])
}

/// [`valid_and_work`] of `cloud` from columns (x, y, z) that hold its
/// valid points and none else, in any order and grouping (the floor
/// estimate's copies: on KITTI's stereo frame a fifth of the pixels).
pub fn valid_and_work_of(cloud: &Cloud, c: &WindowConsts, valid: &[[&[f32]; 3]]) -> (usize, u64) {
    if cloud.is_scanner() {
        return scanner_work(valid.iter().map(|v| v[0].len()).sum());
    }
    work_of(c, cloud.width().max(cloud.height()), valid)
}

/// `v` valid points of a scanner: `v·(v − 1)` pairs.
fn scanner_work(v: usize) -> (usize, u64) {
    (v, (v as u64).saturating_mul((v as u64).saturating_sub(1)))
}

/// The valid points among the columns and their work, in an image whose
/// sides' larger is `k`: integer sums, the same however the points are
/// grouped. Each column in pieces of [`CHUNK`], for the threads.
fn work_of(c: &WindowConsts, k: u32, columns: &[[&[f32]; 3]]) -> (usize, u64) {
    let pieces = columns.par_iter().flat_map(|&[x, y, z]| {
        let n = x.len().min(y.len()).min(z.len());
        (0..n.div_ceil(CHUNK)).into_par_iter().map(move |p| {
            let r = crate::chunks::range(p, CHUNK, n);
            [&x[r.clone()], &y[r.clone()], &z[r]]
        })
    });
    let fast = in_two_steps(c.c_w, k) && in_two_steps(c.c_h, k);
    let avx2 = crate::cpu::lanes::has_avx2();
    pieces
        .map(|[x, y, z]| {
            if !fast {
                return walking(c, k, [x, y, z]);
            }
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: the CPU was checked to support AVX2 (`has_avx2`).
                return unsafe { two_steps_avx2(c, k, [x, y, z]) };
            }
            let _ = avx2;
            two_steps(c, k, [x, y, z])
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1.saturating_add(b.1)))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn two_steps_avx2(c: &WindowConsts, k: u32, v: [&[f32]; 3]) -> (usize, u64) {
    two_steps(c, k, v)
}

/// A chunk's count and work, every pixel's sizes computed and the invalid
/// ones' dropped: exact integers below 2^22 (`in_two_steps`), so their
/// products (below 2^44) and a chunk's sum (below 2^59) fit a u64.
#[inline(always)]
fn two_steps(c: &WindowConsts, k: u32, [x, y, z]: [&[f32]; 3]) -> (usize, u64) {
    let m = x.len().min(y.len()).min(z.len());
    let (x, y, z) = (&x[..m], &y[..m], &z[..m]);
    let cap = k as f32;
    // Runs whose sums fit a u32 when the cap allows (every image narrower
    // than 8192 pixels): eight pixels a step, where u64 sums hold the loop
    // to four (measured: 2 % of a Kinect cpu-full detection, 6 % of the
    // KITTI stereo frame's).
    let run = narrow_run(k);
    if run >= 64 {
        let (mut count, mut work) = (0usize, 0u64);
        for start in (0..m).step_by(run) {
            let end = (start + run).min(m);
            let (n, w) = two_steps_narrow(c, cap, [&x[start..end], &y[start..end], &z[start..end]]);
            (count, work) = (count + n as usize, work + w as u64);
        }
        return (count, work);
    }
    let (mut count, mut work) = (0usize, 0u64);
    for i in 0..m {
        let (valid, w, h) = sizes(c, cap, [x[i], y[i], z[i]]);
        count += valid as usize;
        work += (w as u64 * h as u64) & (valid as u64).wrapping_neg();
    }
    (count, work)
}

/// Whether a pixel is valid, and its window's two sizes (computed either
/// way: no branch).
#[inline(always)]
fn sizes(c: &WindowConsts, cap: f32, [x, y, z]: [f32; 3]) -> (bool, u32, u32) {
    let recip = 1.0 / z;
    let w = integer(ceil_div_in_two_steps(c.c_w, z, recip, cap));
    let h = integer(ceil_div_in_two_steps(c.c_h, z, recip, cap));
    (is_valid_for(false, x, y, z), w, h)
}

/// Pixels of which a u32 holds the work: each product is at most cap².
fn narrow_run(k: u32) -> usize {
    (u32::MAX as u64 / (k as u64 * k as u64).max(1)) as usize
}

/// [`two_steps`] over at most [`narrow_run`] pixels, in u32: each size is
/// at most the cap, a product at most cap², their sum at most u32::MAX.
#[inline(always)]
fn two_steps_narrow(c: &WindowConsts, cap: f32, [x, y, z]: [&[f32]; 3]) -> (u32, u32) {
    let m = x.len().min(y.len()).min(z.len());
    let (x, y, z) = (&x[..m], &y[..m], &z[..m]);
    let (mut count, mut work) = (0u32, 0u32);
    for i in 0..m {
        let (valid, w, h) = sizes(c, cap, [x[i], y[i], z[i]]);
        count += valid as u32;
        work += (w * h) & (valid as u32).wrapping_neg();
    }
    (count, work)
}

/// [`two_steps`] for sizes where the two steps are not proven: the
/// walking division, pixel by pixel.
fn walking(c: &WindowConsts, k: u32, [x, y, z]: [&[f32]; 3]) -> (usize, u64) {
    let (mut count, mut work) = (0, 0);
    for i in 0..x.len().min(y.len()).min(z.len()) {
        if is_valid_for(false, x[i], y[i], z[i]) {
            count += 1;
            // Caps of 2^22 and more: a chunk's sum can pass 2^64.
            work = c.work(z[i], k).saturating_add(work);
        }
    }
    (count, work)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Preset;

    /// 2^22 points one row long (an unorganized cloud), each at a depth
    /// whose windows are the whole row: 2^66 of work, saturated rather
    /// than wrapped (to 0), on both divisions' sides of 2^22.
    #[test]
    fn the_work_of_huge_clouds_saturates() {
        let c = Preset::Kinect.params().derived().window;
        for n in [(1usize << 22) - 1, 1 << 22] {
            let cloud = Cloud::new(n as u32, 1, vec![0.0; n], vec![0.0; n], vec![1e-30; n]).unwrap();
            assert_eq!(valid_and_work(&cloud, &c), (n, u64::MAX), "{n} points");
        }
    }

    /// The definition: the least k with `f32(k)·z ≥ c` by linear search,
    /// capped, summed over the valid pixels.
    fn reference(cloud: &Cloud, c: &WindowConsts) -> (usize, u64) {
        let cap = cloud.width().max(cloud.height());
        let size = |c: f32, z: f32| (0..=cap).find(|&k| k as f32 * z >= c).unwrap_or(cap) as u64;
        let valid: Vec<usize> = (0..cloud.len()).filter(|&i| cloud.is_valid(i)).collect();
        (valid.len(), valid.iter().map(|&i| size(c.c_w, cloud.z[i]) * size(c.c_h, cloud.z[i])).sum())
    }

    #[test]
    fn the_frame_s_work_is_the_sum_of_its_pivots() {
        let mut rng = crate::test_rng::uniform(7);
        for preset in [Preset::Kinect, Preset::Stereo] {
            let c = preset.params().derived().window;
            // Depths at every boundary k·z = c of both sizes, a few ulps
            // either side, then random depths, NaN, zero, negatives, ∞.
            let mut z = vec![];
            for cc in [c.c_w, c.c_h] {
                for k in 1..700u32 {
                    let b = cc / k as f32;
                    for step in -3i32..=3 {
                        z.push(f32::from_bits(b.to_bits().wrapping_add_signed(step)));
                    }
                }
            }
            z.extend((0..20_000).map(|_| rng() as f32 * 12.0));
            z.extend([f32::NAN, 0.0, -0.0, -1.0, f32::INFINITY, f32::MIN_POSITIVE, 1e-45, 1e30]);
            let n = z.len();
            let (width, height) = (n as u32, 1);
            let cloud = Cloud::new(width, height, vec![0.5; n], vec![-0.25; n], z.clone()).unwrap();
            // Square-ish organized clouds too: the cap is the larger side.
            let side = 640usize;
            let rows = n.div_ceil(side);
            let mut zz = z;
            zz.resize(side * rows, 1.0);
            let image =
                Cloud::new(side as u32, rows as u32, vec![0.1; side * rows], vec![0.2; side * rows], zz).unwrap();
            for cloud in [&cloud, &image] {
                let got = valid_and_work(cloud, &c);
                assert_eq!(got, reference(cloud, &c), "{preset:?} {}×{}", cloud.width(), cloud.height());
                assert_eq!(got.0, cloud.valid_count());
                let k = cloud.width().max(cloud.height());
                assert_eq!(walking(&c, k, [&cloud.x, &cloud.y, &cloud.z]), got, "the walking division");
            }
        }
    }
}
