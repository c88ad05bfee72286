//! The floor estimate of `Level::Auto`: the dominant plane below the camera.
//!
//! Deterministic (a fixed-seed RANSAC over a fixed subsample, then a
//! least-squares refinement), so the same frame always gives the same
//! plane and hence the same mask. The plane must face the camera from below
//! (its upward normal within [`MAX_TILT_DEG`] of the camera's up axis,
//! `(0, −1, 0)`) and hold at least [`MIN_SHARE`] of the valid points.
use crate::chunks::{split_at_ends, Slots};
use crate::cloud::{is_valid_for, no_valid_depth, Cloud};
use crate::rng::SplitMix;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// The largest angle between the floor's upward normal and the camera's up.
pub const MAX_TILT_DEG: f64 = 60.0;
/// The smallest share of the valid points the floor must hold.
pub const MIN_SHARE: f64 = 0.05;
/// Points RANSAC draws its hypotheses from, and refines on.
const RANSAC_POINTS: usize = 4096;
const REFINE_POINTS: usize = 65536;
const HYPOTHESES: usize = 256;
const SEED: u64 = 0x0b5d_e7f1_00a5_eed5;

/// A plane `normal · p + height_m = 0` in the camera frame, `normal` of
/// unit length pointing up (from the plane towards the camera), so
/// `height_m` is the camera's height above it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal in the camera frame, pointing up.
    pub normal: [f64; 3],
    /// The camera's height above the plane, metres.
    pub height_m: f64,
    /// Valid points of the frame within [`tolerance`] of the plane.
    pub inliers: usize,
}

/// How far from the plane a point at depth `z` may lie and still be on
/// it: 1 cm plus a depth-squared term for the noise of triangulating
/// sensors (Kinect, stereo), 0.6 cm at 1 m and 5.4 cm at 3 m.
pub fn tolerance(z: f64) -> f64 {
    0.01 + 0.006 * z * z
}

/// A scanner's tolerance at horizontal range `r`: a LiDAR measures range
/// to a few centimetres at any distance, but a street is one plane only
/// roughly, more so farther out: 3 cm plus 2 mm a metre (9 cm at 30 m).
pub fn scanner_tolerance(r: f64) -> f64 {
    0.03 + 0.002 * r
}

/// The tolerance at camera-frame point `p` for a camera (its depth `z`) or
/// a scanner (its horizontal range).
fn tolerance_at(scanner: bool, p: &Vector3<f64>) -> f64 {
    if scanner {
        scanner_tolerance((p.x * p.x + p.z * p.z).sqrt())
    } else {
        tolerance(p.z.abs())
    }
}

impl Plane {
    /// Signed height of a camera-frame point above the plane.
    pub fn height_of(&self, p: [f32; 3]) -> f64 {
        let n = self.normal;
        n[0] * p[0] as f64 + n[1] * p[1] as f64 + n[2] * p[2] as f64 + self.height_m
    }

    /// Whether the point lies on the plane, within [`tolerance`].
    pub fn holds(&self, p: [f32; 3]) -> bool {
        self.holds_for(false, p)
    }

    /// [`Plane::holds`] for a camera or (`scanner`) a LiDAR.
    pub fn holds_for(&self, scanner: bool, p: [f32; 3]) -> bool {
        let v = Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64);
        self.height_of(p).abs() <= tolerance_at(scanner, &v)
    }

    /// How many of the points (x, y, z columns, all valid) are on the plane.
    fn count_holding(&self, scanner: bool, v: [&[f32]; 3]) -> usize {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::lanes::has_avx2() {
            // SAFETY: the CPU was just checked to support AVX2.
            return unsafe { self.count_holding_avx2(scanner, v) };
        }
        self.count_holding_in(scanner, v)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn count_holding_avx2(&self, scanner: bool, v: [&[f32]; 3]) -> usize {
        self.count_holding_in(scanner, v)
    }

    /// A vectorized pass over the points.
    #[inline(always)]
    fn count_holding_in(&self, scanner: bool, [x, y, z]: [&[f32]; 3]) -> usize {
        let m = x.len().min(y.len()).min(z.len());
        let (x, y, z) = (&x[..m], &y[..m], &z[..m]);
        let mut count = 0;
        for i in 0..m {
            count += self.holds_for(scanner, [x[i], y[i], z[i]]) as usize;
        }
        count
    }

    /// Gravity's direction if the plane is level: minus its normal.
    pub fn down(&self) -> super::Down {
        let n = self.normal;
        super::Down::new(-n[0], -n[1], -n[2]).expect("a unit normal")
    }

    /// The angle of the plane's normal from the camera's up axis.
    pub fn tilt_deg(&self) -> f64 {
        (-self.normal[1]).clamp(-1.0, 1.0).acos().to_degrees()
    }
}

/// Points as columns (x, y, z and each one's tolerance `t`): the loops
/// over them vectorize, four f64 a step with AVX2. The columns only grow
/// (`Slots`): a frame writes only the points it holds.
#[derive(Default)]
struct Points {
    x: Slots<f64>,
    y: Slots<f64>,
    z: Slots<f64>,
    t: Slots<f64>,
}

impl Points {
    fn len(&self) -> usize {
        self.x.len()
    }

    /// `n` points, to be overwritten (no pass to clear them).
    fn resize(&mut self, n: usize) {
        for v in [&mut self.x, &mut self.y, &mut self.z, &mut self.t] {
            v.reset(n);
        }
    }

    /// The columns, x, y, z, t.
    fn columns(&self) -> [&[f64]; 4] {
        [self.x.as_slice(), self.y.as_slice(), self.z.as_slice(), self.t.as_slice()]
    }

    /// How many of the points `r` lie within their tolerance of the plane
    /// `n·p + d = 0`. With `flags` (one a point of `r`), also each point's
    /// 1 (within) or 0 (a refit's inliers).
    fn count_near(&self, n: &Vector3<f64>, d: f64, r: Range<usize>, flags: Option<&mut [u8]>) -> usize {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::lanes::has_avx2() {
            // SAFETY: the CPU was just checked to support AVX2.
            return unsafe { self.count_near_avx2(n, d, r, flags) };
        }
        self.count_near_in(n, d, r, flags)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn count_near_avx2(&self, n: &Vector3<f64>, d: f64, r: Range<usize>, flags: Option<&mut [u8]>) -> usize {
        self.count_near_in(n, d, r, flags)
    }

    #[inline(always)]
    fn count_near_in(&self, n: &Vector3<f64>, d: f64, r: Range<usize>, flags: Option<&mut [u8]>) -> usize {
        let m = r.len();
        let [x, y, z, t] = self.columns().map(|c| &c[r.clone()]);
        let (x, y, z, t) = (&x[..m], &y[..m], &z[..m], &t[..m]);
        let near = |i: usize| distance(n, d, [x[i], y[i], z[i]]) <= t[i];
        let mut count = 0;
        match flags {
            Some(flags) => {
                for (i, f) in flags[..m].iter_mut().enumerate() {
                    *f = near(i) as u8;
                    count += *f as usize;
                }
            }
            None => {
                for i in 0..m {
                    count += near(i) as usize;
                }
            }
        }
        count
    }

    /// A hypothesis' count over every point, or `None` as soon as it can
    /// no longer reach `best` (the most inliers of a hypothesis counted so
    /// far, on any thread): exact, since the hypothesis with the most
    /// inliers always reaches every count so far and is never cut, and a
    /// tie (won by the earlier hypothesis) is reached too. Most
    /// hypotheses are cut after part of the points.
    fn count_near_reaching(&self, n: &Vector3<f64>, d: f64, best: &AtomicUsize) -> Option<usize> {
        const BLOCK: usize = 512;
        let m = self.len();
        let mut count = 0;
        for start in (0..m).step_by(BLOCK) {
            let end = (start + BLOCK).min(m);
            count += self.count_near(n, d, start..end, None);
            if count + (m - end) < best.load(Relaxed) {
                return None;
            }
        }
        best.fetch_max(count, Relaxed);
        Some(count)
    }

    /// Into `out`, in order, the points within their tolerance of the
    /// plane, in runs (see [`Inliers`]); their sums (x, y, z), in order.
    /// One parallel pass by blocks: each block's test runs vectorized into
    /// flags on the stack, then its inliers are copied to the start of the
    /// block's own part of `out`. The copies are then added in order, run
    /// by run, so the sums are the inliers' own, in order (one loop over
    /// every point that added −0.0 for the others, the identity of IEEE
    /// addition, cost twice as much in instructions). A pass for the
    /// flags and another for the copies (so that the inliers lay packed)
    /// woke the threads twice for a short pass (room 04's sample: 61 k
    /// points); with the samples' one pass (`sample_into`), the estimate
    /// takes 0.84–0.92 of that time (medians, binaries alternated).
    fn near_into(&self, n: &Vector3<f64>, d: f64, out: &mut Inliers) -> [f64; 3] {
        let m = self.len();
        out.points.resize(m);
        let [x, y, z, _] = self.columns();
        let Points { x: ox, y: oy, z: oz, .. } = &mut out.points;
        ox.as_mut_slice()
            .par_chunks_mut(Inliers::BLOCK)
            .zip(oy.as_mut_slice().par_chunks_mut(Inliers::BLOCK))
            .zip(oz.as_mut_slice().par_chunks_mut(Inliers::BLOCK))
            .enumerate()
            .map(|(b, ((ox, oy), oz))| {
                let r = b * Inliers::BLOCK..(b * Inliers::BLOCK + Inliers::BLOCK).min(m);
                let mut flags = [0u8; Inliers::BLOCK];
                let flags = &mut flags[..r.len()];
                let count = self.count_near(n, d, r.clone(), Some(flags));
                let (x, y, z) = (&x[r.clone()], &y[r.clone()], &z[r]);
                // Each point goes to the next free place, which only an
                // inlier takes: no branch per point (most are inliers,
                // the others scattered among them). Once the block's
                // inliers are all in place, the points left are outliers.
                let len = count.min(ox.len()).min(oy.len()).min(oz.len());
                let mut k = 0;
                for (i, &f) in flags.iter().enumerate() {
                    if k == len {
                        break;
                    }
                    (ox[k], oy[k], oz[k]) = (x[i], y[i], z[i]);
                    k += f as usize;
                }
                count as u32
            })
            .collect_into_vec(&mut out.counts);
        let [x, y, z, _] = out.points.columns();
        let mut sum = [0.0f64; 3];
        for r in out.runs() {
            for ((x, y), z) in x[r.clone()].iter().zip(&y[r.clone()]).zip(&z[r]) {
                sum = [sum[0] + x, sum[1] + y, sum[2] + z];
            }
        }
        sum
    }
}

/// A refit's inliers, in order: run `b` (`counts[b]` points) at the start
/// of block `b` of `points` (the blocks of the sample, [`Inliers::BLOCK`]
/// points each), the rest of each block unused.
#[derive(Default)]
struct Inliers {
    points: Points,
    counts: Vec<u32>,
}

impl Inliers {
    /// Points of the sample a block of the refit's parallel pass.
    const BLOCK: usize = 1 << 13;

    fn len(&self) -> usize {
        self.counts.iter().map(|&c| c as usize).sum()
    }

    /// The runs, in order: ranges of `points`.
    fn runs(&self) -> impl Iterator<Item = Range<usize>> + Clone + '_ {
        self.counts.iter().enumerate().map(|(b, &c)| b * Self::BLOCK..b * Self::BLOCK + c as usize)
    }
}

/// One chunk's valid points, in order: their camera-frame x, y, z.
#[derive(Default)]
struct Valid {
    x: Slots<f32>,
    y: Slots<f32>,
    z: Slots<f32>,
}

impl Valid {
    fn len(&self) -> usize {
        self.x.len()
    }

    fn columns(&self) -> [&[f32]; 3] {
        [self.x.as_slice(), self.y.as_slice(), self.z.as_slice()]
    }

    /// The valid points of the columns `v`, in order. The validity of 64
    /// points at a time is computed vectorized into bytes, then read eight
    /// at a time: a word of none or all valid (most, in a depth image's
    /// invalid regions and surfaces) is skipped or copied at once, the
    /// others point by point. Copies, not the pixels' indices: the sample
    /// and the final count then read contiguous columns, not a gather over
    /// the whole image (0.86–0.93 of the estimate's time on the shared
    /// frames, alternating with the indices in one process).
    fn keep(&mut self, scanner: bool, v: [&[f32]; 3]) {
        let n = v[0].len();
        // Every slot up to the count is written: no clearing pass.
        let k = valid_points(scanner, v, [self.x.reset(n), self.y.reset(n), self.z.reset(n)]);
        for c in [&mut self.x, &mut self.y, &mut self.z] {
            c.truncate(k);
        }
    }
}

/// Into `out` (as long as the points), in order, the valid points of `v`;
/// how many ([`Valid::keep`]).
fn valid_points(scanner: bool, v: [&[f32]; 3], out: [&mut [f32]; 3]) -> usize {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::lanes::has_avx2() {
        // SAFETY: the CPU was just checked to support AVX2.
        return unsafe { valid_points_avx2(scanner, v, out) };
    }
    valid_points_in(scanner, v, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn valid_points_avx2(scanner: bool, v: [&[f32]; 3], out: [&mut [f32]; 3]) -> usize {
    valid_points_in(scanner, v, out)
}

#[inline(always)]
fn valid_points_in(scanner: bool, [x, y, z]: [&[f32]; 3], [ox, oy, oz]: [&mut [f32]; 3]) -> usize {
    const ALL: u64 = 0x0101_0101_0101_0101;
    let m = x.len().min(y.len()).min(z.len()).min(ox.len()).min(oy.len()).min(oz.len());
    let mut k = 0;
    for start in (0..m).step_by(64) {
        let end = (start + 64).min(m);
        if !scanner && no_valid_depth(&z[start..end]) {
            continue;
        }
        let mut flags = [0u8; 64];
        for (f, j) in flags.iter_mut().zip(start..end) {
            *f = is_valid_for(scanner, x[j], y[j], z[j]) as u8;
        }
        for (w, bytes) in flags.chunks_exact(8).enumerate() {
            let at = start + 8 * w;
            let word = u64::from_le_bytes(bytes.try_into().expect("eight bytes"));
            if word == ALL {
                ox[k..k + 8].copy_from_slice(&x[at..at + 8]);
                oy[k..k + 8].copy_from_slice(&y[at..at + 8]);
                oz[k..k + 8].copy_from_slice(&z[at..at + 8]);
                k += 8;
                continue;
            }
            each_set(word, |j| {
                (ox[k], oy[k], oz[k]) = (x[at + j], y[at + j], z[at + j]);
                k += 1;
            });
        }
    }
    k
}

/// `f(j)` for each byte j (0..8, ascending) that is 1 in a word of eight
/// 0-or-1 flag bytes.
#[inline(always)]
fn each_set(mut word: u64, mut f: impl FnMut(usize)) {
    while word != 0 {
        f(word.trailing_zeros() as usize / 8);
        word &= word - 1;
    }
}

/// |n·p + d|, `n.dot(p)` in nalgebra's order: (x + y) + z.
#[inline(always)]
fn distance(n: &Vector3<f64>, d: f64, p: [f64; 3]) -> f64 {
    (n.x * p[0] + n.y * p[1] + n.z * p[2] + d).abs()
}

/// The estimate's buffers, kept from frame to frame by a detector: a
/// stream allocates nothing here once its first frame is done.
#[derive(Default)]
pub struct Buffers {
    /// Per chunk of pixels: its valid points (the first `chunks`).
    valid: Vec<Valid>,
    chunks: usize,
    hyp: Points,
    refine: Points,
    inliers: Inliers,
}

impl Buffers {
    /// The valid points (x, y, z columns, a chunk of pixels each, in
    /// order) of the cloud of the last [`estimate_with`], whether or not it
    /// found a plane: every estimate copies them first.
    pub fn valid_points(&self) -> Vec<[&[f32]; 3]> {
        self.valid[..self.chunks].iter().map(Valid::columns).collect()
    }
}

/// The floor plane of a frame, or one line saying why there is none.
pub fn estimate(cloud: &Cloud) -> Result<Plane, String> {
    estimate_with(cloud, &mut Buffers::default())
}

/// [`estimate`] with buffers kept between frames.
pub fn estimate_with(cloud: &Cloud, b: &mut Buffers) -> Result<Plane, String> {
    // Every step of this runs on every frame of `Level::Auto`: passes over
    // the pixels are parallel by chunk, the hypotheses parallel among
    // themselves; every sum keeps its sequential order, so the plane is
    // the same bit for bit on any number of threads.
    const CHUNK: usize = 1 << 14;
    let pixels = cloud.len();
    let scanner = cloud.is_scanner();
    let (cx, cy, cz) = (&cloud.x[..pixels], &cloud.y[..pixels], &cloud.z[..pixels]);
    let chunks = pixels.div_ceil(CHUNK);
    // Each chunk's valid points, without a branch per pixel.
    b.valid.resize_with(chunks.max(b.valid.len()), Valid::default);
    b.chunks = chunks;
    b.valid[..chunks].par_iter_mut().enumerate().for_each(|(c, list)| {
        let r = crate::chunks::range(c, CHUNK, pixels);
        list.keep(scanner, [&cx[r.clone()], &cy[r.clone()], &cz[r]]);
    });
    let lists = &b.valid[..chunks];
    let valid: usize = lists.iter().map(Valid::len).sum();
    if valid < 3 {
        return Err(format!("no floor plane: {valid} valid points"));
    }
    let (hyp_step, refine_step) = (valid.div_ceil(RANSAC_POINTS).max(1), valid.div_ceil(REFINE_POINTS).max(1));
    sample_into(scanner, lists, valid, [(hyp_step, &mut b.hyp), (refine_step, &mut b.refine)]);
    let (hyp, refine) = (&b.hyp, &b.refine);
    let min_cos = MAX_TILT_DEG.to_radians().cos();
    let mut rng = SplitMix::new(SEED);
    let draws: Vec<[usize; 3]> =
        (0..HYPOTHESES).map(|_| [0; 3].map(|_| rng.below(hyp.len() as u64) as usize)).collect();
    let [hx, hy, hz, _] = hyp.columns();
    let at = |i: usize| Vector3::new(hx[i], hy[i], hz[i]);
    // The first hypothesis with the most inliers.
    let most = AtomicUsize::new(0);
    let best = draws
        .par_iter()
        .enumerate()
        .filter_map(|(k, &[a, b, c])| {
            let [a, b, c] = [at(a), at(b), at(c)];
            let (n, d) = oriented(&(b - a).cross(&(c - a)), &a)?;
            if -n.y < min_cos {
                return None; // not below the camera, or too steep
            }
            Some((hyp.count_near_reaching(&n, d, &most)?, std::cmp::Reverse(k), n, d))
        })
        .max_by_key(|h| (h.0, h.1));
    let Some((_, _, mut n, mut d)) = best else {
        return Err(format!("no floor plane: no plane within {MAX_TILT_DEG}° of the camera's up axis"));
    };
    // Least squares on the inliers of a larger subsample, three times: the
    // normal is the covariance's smallest eigenvector.
    for _ in 0..3 {
        let inliers = &mut b.inliers;
        let sums = refine.near_into(&n, d, inliers);
        if inliers.len() < 3 {
            break;
        }
        let Some((m, e)) = fit_about(&inliers.points, inliers.runs(), sums) else { break };
        if -m.y < min_cos {
            break;
        }
        (n, d) = (m, e);
    }
    let plane = Plane { normal: [n.x, n.y, n.z], height_m: d, inliers: 0 };
    let inliers: usize = lists.par_iter().map(|list| plane.count_holding(scanner, list.columns())).sum();
    let share = inliers as f64 / valid as f64;
    if share < MIN_SHARE {
        return Err(format!(
            "no floor plane: the best one holds {:.1} % of the valid points (at least {:.0} % needed)",
            share * 100.0,
            MIN_SHARE * 100.0
        ));
    }
    Ok(Plane { inliers, ..plane })
}

/// Into each `(step, out)`, every `step`-th valid point of `lists` (by
/// rank, from the first; `valid` in all) with its tolerance. Each list's
/// picks go to their own part of each sample: the lists in parallel, each
/// writing both samples' picks (one pass: a pass a sample cost generated
/// room 04's estimate a second wake of the threads).
fn sample_into(scanner: bool, lists: &[Valid], valid: usize, samples: [(usize, &mut Points); 2]) {
    let mut firsts = Vec::with_capacity(lists.len());
    let mut first = 0;
    for list in lists {
        firsts.push(first);
        first += list.len();
    }
    let [(s0, p0), (s1, p1)] = samples.map(|(step, out)| {
        out.resize(valid.div_ceil(step));
        let ends: Vec<u32> = firsts.iter().zip(lists).map(|(&f, l)| (f + l.len()).div_ceil(step) as u32).collect();
        let Points { x, y, z, t } = out;
        let [x, y, z, t] = [x, y, z, t].map(|c| split_at_ends(c.as_mut_slice(), &ends));
        let pieces: Vec<[&mut [f64]; 4]> =
            x.into_iter().zip(y).zip(z).zip(t).map(|(((x, y), z), t)| [x, y, z, t]).collect();
        (step, pieces)
    });
    p0.into_par_iter().zip(p1).zip(lists).zip(&firsts).for_each(|(((a, b), list), &first)| {
        pick(scanner, list, first, s0, a);
        pick(scanner, list, first, s1, b);
    });
}

/// Into `out` (x, y, z, t), the picks of [`sample_into`] from `list`,
/// whose first valid point has rank `first`.
fn pick(scanner: bool, list: &Valid, first: usize, step: usize, [x, y, z, t]: [&mut [f64]; 4]) {
    let [lx, ly, lz] = list.columns();
    let from = first.next_multiple_of(step) - first;
    let picks = x.len().min(y.len()).min(z.len()).min(t.len());
    // The pieces were cut so that every pick lies in its list (checked
    // once, for the last). An index loop over the outputs, where the
    // picks' iterator zipped with four outputs was: the whole estimate
    // takes 0.85–0.95 of the time (alternating in one process).
    let in_list = lx.len().min(ly.len()).min(lz.len());
    assert!(picks == 0 || from + (picks - 1) * step < in_list, "a list's picks lie in it");
    for o in 0..picks {
        let k = from + o * step;
        let p = Vector3::new(lx[k] as f64, ly[k] as f64, lz[k] as f64);
        (x[o], y[o], z[o], t[o]) = (p.x, p.y, p.z, tolerance_at(scanner, &p));
    }
}

/// The unit normal `n` and offset `d` of the plane through `p` with normal
/// direction `m`, oriented so the camera (the origin) lies on its positive
/// side (`d > 0`): `n` then points up, from the plane to the camera.
fn oriented(m: &Vector3<f64>, p: &Vector3<f64>) -> Option<(Vector3<f64>, f64)> {
    let len = m.norm();
    if !(len.is_finite() && len > 1e-12) {
        return None;
    }
    let n = m / len;
    let d = -n.dot(p);
    match d {
        d if d > 0.0 => Some((n, d)),
        d if d < 0.0 => Some((-n, -d)),
        _ => None, // through the camera
    }
}

/// The least-squares plane through points: centroid and smallest
/// eigenvector of the covariance. The sums run in the points' order and
/// equal nalgebra's fold of `q qᵀ` bit for bit: six of its nine entries
/// are distinct (q_i q_j = q_j q_i exactly).
#[cfg(test)]
fn fit(points: &Points) -> Option<(Vector3<f64>, f64)> {
    let m = points.len();
    let [x, y, z, _] = points.columns();
    let (mut sx, mut sy, mut sz) = (0.0, 0.0, 0.0);
    for i in 0..m {
        (sx, sy, sz) = (sx + x[i], sy + y[i], sz + z[i]);
    }
    fit_about(points, std::iter::once(0..m), [sx, sy, sz])
}

/// [`fit`] of the points in `runs` (ranges of `points`, in order), given
/// their sums (x, y, z) in that order.
fn fit_about(
    points: &Points,
    runs: impl Iterator<Item = Range<usize>> + Clone,
    [sx, sy, sz]: [f64; 3],
) -> Option<(Vector3<f64>, f64)> {
    let m: usize = runs.clone().map(|r| r.len()).sum();
    let [x, y, z, _] = points.columns();
    let c = Vector3::new(sx, sy, sz) / m as f64;
    let mut s = [0.0f64; 6];
    for r in runs {
        let (x, y, z) = (&x[r.clone()], &y[r.clone()], &z[r]);
        let n = x.len().min(y.len()).min(z.len());
        for i in 0..n {
            let q = [x[i] - c.x, y[i] - c.y, z[i] - c.z];
            s = [
                s[0] + q[0] * q[0],
                s[1] + q[0] * q[1],
                s[2] + q[0] * q[2],
                s[3] + q[1] * q[1],
                s[4] + q[1] * q[2],
                s[5] + q[2] * q[2],
            ];
        }
    }
    let cov = Matrix3::new(s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5]);
    let eig = SymmetricEigen::new(cov);
    let i = eig.eigenvalues.imin();
    oriented(&eig.eigenvectors.column(i).into_owned(), &c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = SplitMix::new(seed);
        move || s.unit()
    }

    /// The valid points, in order, for runs of valid and invalid points
    /// (whole words of eight and parts), either validity rule, and lengths
    /// that end inside a word and a block.
    #[test]
    fn the_valid_points_are_kept_in_order() {
        let mut next = rng(3);
        for m in [0usize, 1, 7, 8, 63, 64, 65, 1000, 4099] {
            let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
            for i in 0..m {
                // Runs of 0 to 40 points alike, then a random one.
                let run = (i / 23) % 4;
                let (a, b) = (next(), next());
                let p = match run {
                    0 => [1.0 + i as f32, 0.5, 2.0],
                    1 => [f32::NAN, 0.5, 2.0],
                    2 if a < 0.5 => [0.1, 0.2, -(b as f32)],
                    _ => [a as f32 - 0.5, 0.3, (b - 0.2) as f32],
                };
                // Whole blocks of 64 without a positive depth (skipped by
                // a camera's rule), one with a NaN x.
                let p = match i {
                    128..320 => [if i == 200 { f32::NAN } else { p[0] }, p[1], 0.0],
                    _ => p,
                };
                x.push(p[0]);
                y.push(p[1]);
                z.push(p[2]);
            }
            for scanner in [false, true] {
                // Kept buffers: a longer frame before leaves stale points.
                let mut kept = Valid::default();
                kept.keep(scanner, [&vec![7.0; m + 9], &vec![7.0; m + 9], &vec![7.0; m + 9]]);
                kept.keep(scanner, [&x, &y, &z]);
                let want: Vec<[u32; 3]> = (0..m)
                    .filter(|&j| is_valid_for(scanner, x[j], y[j], z[j]))
                    .map(|j| [x[j], y[j], z[j]].map(f32::to_bits))
                    .collect();
                let [kx, ky, kz] = kept.columns();
                let got: Vec<[u32; 3]> = (0..kept.len()).map(|j| [kx[j], ky[j], kz[j]].map(f32::to_bits)).collect();
                assert_eq!(got, want, "m {m} scanner {scanner}");
            }
        }
    }

    /// Both samples are every k-th valid point by rank (from the first),
    /// with its tolerance, across the chunks' lists: each list's picks
    /// start where the ranks before it left off.
    #[test]
    fn the_samples_are_every_kth_valid_point() {
        let mut next = rng(11);
        // Seven chunks of pixels, about 77 k valid: steps of 2 and 19.
        let n = 100_003;
        let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
        for i in 0..n {
            let valid = (i / 5) % 3 != 0 || next() < 0.3;
            x.push((next() - 0.5) as f32);
            y.push(1.0 + 0.01 * next() as f32);
            z.push(if valid { 0.5 + 3.0 * next() as f32 } else { 0.0 });
        }
        let cloud = Cloud::new(n as u32, 1, x, y, z).unwrap();
        let mut b = Buffers::default();
        let _ = estimate_with(&cloud, &mut b);
        let valid: Vec<usize> = (0..n).filter(|&i| cloud.z[i] > 0.0).collect();
        for (points, wanted) in [(&b.hyp, RANSAC_POINTS), (&b.refine, REFINE_POINTS)] {
            let step = valid.len().div_ceil(wanted);
            assert!(step > 1, "step {step}");
            let want: Vec<[u64; 4]> = valid
                .iter()
                .step_by(step)
                .map(|&i| {
                    let p = [cloud.x[i], cloud.y[i], cloud.z[i]].map(f64::from);
                    [p[0], p[1], p[2], tolerance(p[2])].map(f64::to_bits)
                })
                .collect();
            let [px, py, pz, pt] = points.columns();
            let got: Vec<[u64; 4]> =
                (0..points.len()).map(|i| [px[i], py[i], pz[i], pt[i]].map(f64::to_bits)).collect();
            assert_eq!(got, want, "step {step}");
        }
    }

    /// The six column sums are nalgebra's fold of `q qᵀ`, bit for bit.
    #[test]
    fn fit_equals_the_fold_of_outer_products() {
        let mut next = rng(7);
        for m in [3, 10, 1000, 65536] {
            let mut pts = Points::default();
            pts.resize(m);
            let v: Vec<Vector3<f64>> = (0..m)
                .map(|i| {
                    Vector3::new(if i == 0 { -0.0 } else { next() * 4.0 - 2.0 }, 1.2 + 0.01 * next(), next() * 5.0)
                })
                .collect();
            for (c, col) in [&mut pts.x, &mut pts.y, &mut pts.z].into_iter().enumerate() {
                col.as_mut_slice().iter_mut().zip(&v).for_each(|(o, p)| *o = p[c]);
            }
            let c = v.iter().fold(Vector3::zeros(), |s, p| s + *p) / m as f64;
            let cov = v.iter().fold(Matrix3::zeros(), |s, p| {
                let q = *p - c;
                s + q * q.transpose()
            });
            let eig = SymmetricEigen::new(cov);
            let want = oriented(&eig.eigenvectors.column(eig.eigenvalues.imin()).into_owned(), &c);
            assert_eq!(fit(&pts), want, "{m} points");
        }
    }

    /// `near_into`'s sums are the inliers' own, bit for bit: negative
    /// zeros and all, the points left out adding nothing.
    #[test]
    fn near_sums_are_the_sums_of_the_inliers() {
        let mut next = rng(5);
        let mut pts = Points::default();
        // Three blocks of the parallel passes, the last a part.
        let m = 20_003;
        pts.resize(m);
        for (c, col) in [&mut pts.x, &mut pts.y, &mut pts.z, &mut pts.t].into_iter().enumerate() {
            for (i, v) in col.as_mut_slice().iter_mut().enumerate() {
                *v = match (c, i % 7) {
                    (3, _) => 0.02,
                    (1, _) => 1.0 + 0.05 * (next() - 0.5),
                    (_, 0) => -0.0,
                    _ => 4.0 * next() - 2.0,
                };
            }
        }
        let (n, d) = (Vector3::new(0.0, -1.0, 0.0), 1.0);
        let mut inliers = Inliers::default();
        let sums = pts.near_into(&n, d, &mut inliers);
        assert!(inliers.len() > 100 && inliers.len() < m, "{}", inliers.len());
        assert_eq!(inliers.runs().count(), m.div_ceil(Inliers::BLOCK));
        let [x, y, z, _] = inliers.points.columns();
        let got: Vec<[f64; 3]> = inliers.runs().flatten().map(|i| [x[i], y[i], z[i]]).collect();
        let want = [0, 1, 2].map(|a| got.iter().fold(0.0, |s, p| s + p[a]));
        assert_eq!(sums.map(f64::to_bits), want.map(f64::to_bits));
        // The inliers are the points within their tolerance, in order (a
        // length not a multiple of the flags' words of eight included).
        let [px, py, pz, pt] = pts.columns();
        let near: Vec<[u64; 3]> = (0..m)
            .filter(|&i| distance(&n, d, [px[i], py[i], pz[i]]) <= pt[i])
            .map(|i| [px[i], py[i], pz[i]].map(f64::to_bits))
            .collect();
        let bits: Vec<[u64; 3]> = got.iter().map(|p| p.map(f64::to_bits)).collect();
        assert_eq!(bits, near);
        // The fit over the runs is the fit of the inliers packed, in order.
        let mut packed = Points::default();
        packed.resize(got.len());
        for (a, col) in [&mut packed.x, &mut packed.y, &mut packed.z].into_iter().enumerate() {
            col.as_mut_slice().iter_mut().zip(&got).for_each(|(v, p)| *v = p[a]);
        }
        assert_eq!(fit_about(&inliers.points, inliers.runs(), sums), fit(&packed));
    }

    /// A hypothesis' count is cut only when it is below the most so far:
    /// one that ties it (and may win, being earlier) is counted in full.
    #[test]
    fn a_cut_count_could_not_have_been_the_most() {
        let mut next = rng(13);
        let m = 4099;
        let mut pts = Points::default();
        pts.resize(m);
        for i in 0..m {
            // A floor 1.2 m below under 40 % of the points, clutter above.
            let (x, z) = (4.0 * next() - 2.0, 0.5 + 4.0 * next());
            let y = if i % 5 < 2 { 1.2 + 0.004 * (next() - 0.5) } else { 1.2 - 1.5 * next() };
            (pts.x.as_mut_slice()[i], pts.y.as_mut_slice()[i], pts.z.as_mut_slice()[i]) = (x, y, z);
            pts.t.as_mut_slice()[i] = tolerance(z);
        }
        let (mut cut, most) = (0, AtomicUsize::new(0));
        for k in 0..200 {
            let tilt = if k % 4 == 0 { 0.0 } else { 0.6 * (next() - 0.5) };
            let n = Vector3::new(tilt, -1.0, 0.1 * (next() - 0.5)).normalize();
            let d = if k % 4 == 0 { 1.2 } else { 0.3 + next() };
            let full = pts.count_near(&n, d, 0..m, None);
            let before = most.load(Relaxed);
            match pts.count_near_reaching(&n, d, &most) {
                Some(c) => assert_eq!(c, full, "hypothesis {k}"),
                None => {
                    assert!(full < before, "hypothesis {k}: {full} inliers cut below {before}");
                    cut += 1;
                }
            }
            // A tie with the most so far is never cut.
            let tie = AtomicUsize::new(full);
            assert_eq!(pts.count_near_reaching(&n, d, &tie), Some(full), "hypothesis {k}: a tie");
        }
        assert!(cut > 100, "{cut} of 200 cut");
        assert!(most.load(Relaxed) > m / 3, "the floor's count: {}", most.load(Relaxed));
    }

    /// A pitched camera over a noisy floor with a box: the same plane, bit
    /// for bit, on one, two and three threads.
    #[test]
    fn the_plane_is_the_same_on_any_number_of_threads() {
        let (w, h) = (320u32, 240u32);
        let mut next = rng(11);
        let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
        let (pitch, height) = (0.3f64, 1.1f64);
        for v in 0..h {
            for u in 0..w {
                // A ray through the pixel, down onto the floor (or a box).
                let ray = [(u as f64 - 160.0) / 300.0, (v as f64 - 120.0) / 300.0, 1.0];
                let (c, s) = (pitch.cos(), pitch.sin());
                let down = ray[1] * c + ray[2] * s;
                let t = if down > 0.05 { height / down } else { f64::NAN };
                let t = if (140..180).contains(&u) && (150..200).contains(&v) { t * 0.8 } else { t };
                let noise = 0.004 * (next() - 0.5);
                x.push((ray[0] * t) as f32);
                y.push((ray[1] * t + noise) as f32);
                z.push((ray[2] * t) as f32);
            }
        }
        let cloud = Cloud::new(w, h, x, y, z).unwrap();
        let planes: Vec<Plane> = (1..=3)
            .map(|threads| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| estimate(&cloud).unwrap())
            })
            .collect();
        assert!(planes[0].inliers > 10_000, "{:?}", planes[0]);
        assert!(planes.iter().all(|p| p == &planes[0]), "{planes:?}");
        // The count over the chunks' kept points (the first chunk's rows
        // above the horizon invalid) is the count over every valid point.
        let first = &cloud.z[..1 << 14];
        assert!(first.iter().filter(|z| z.is_nan()).count() > first.len() / 2);
        let holding = (0..cloud.len()).filter(|&i| cloud.is_valid(i) && planes[0].holds(cloud.point(i))).count();
        assert_eq!(planes[0].inliers, holding);
    }
}
