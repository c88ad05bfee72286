//! The floor estimate of `Level::Auto`: the dominant plane below the camera.
//!
//! Deterministic (a fixed-seed RANSAC over a fixed subsample, then a
//! least-squares refinement), so the same frame always gives the same
//! plane and hence the same mask. The plane must face the camera from below
//! (its upward normal within [`MAX_TILT_DEG`] of the camera's up axis,
//! `(0, −1, 0)`) and hold at least [`MIN_SHARE`] of the valid points.
use crate::chunks::split_at_ends;
use crate::cloud::Cloud;
use nalgebra::{Matrix3, SymmetricEigen, Vector3};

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

/// A subsample point with its tolerance.
type Sampled = (Vector3<f64>, f64);

/// The estimate's buffers, kept from frame to frame by a detector: a
/// stream allocates nothing here once its first frame is done.
#[derive(Default)]
pub struct Buffers {
    counts: Vec<usize>,
    hyp: Vec<Sampled>,
    refine: Vec<Sampled>,
    inliers: Vec<Vector3<f64>>,
}

/// How many multiples of `step` lie in `from..to`.
fn multiples(from: usize, to: usize, step: usize) -> usize {
    to.div_ceil(step) - from.div_ceil(step)
}

/// The floor plane of a frame, or one line saying why there is none.
pub fn estimate(cloud: &Cloud) -> Result<Plane, String> {
    estimate_with(cloud, &mut Buffers::default())
}

/// [`estimate`] with buffers kept between frames.
pub fn estimate_with(cloud: &Cloud, b: &mut Buffers) -> Result<Plane, String> {
    use rayon::prelude::*;
    // Every step of this runs on every frame of `Level::Auto`: passes over
    // the pixels are parallel by chunk, the hypotheses parallel among
    // themselves; every sum keeps its sequential order, so the plane is
    // the same bit for bit on any number of threads.
    const CHUNK: usize = 1 << 14;
    let n = cloud.len();
    let chunk = |c: usize| crate::chunks::range(c, CHUNK, n);
    let chunks = n.div_ceil(CHUNK);
    b.counts.clear();
    (0..chunks)
        .into_par_iter()
        .map(|c| chunk(c).filter(|&i| cloud.is_valid(i)).count())
        .collect_into_vec(&mut b.counts);
    let valid: usize = b.counts.iter().sum();
    if valid < 3 {
        return Err(format!("no floor plane: {valid} valid points"));
    }
    let scanner = cloud.is_scanner();
    let point = |i: usize| {
        let p = cloud.point(i);
        Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)
    };
    // Every `step`-th valid point (by rank) of each subsample, with its
    // tolerance, each chunk into its own part of the subsamples.
    let (hyp_step, refine_step) = (valid.div_ceil(RANSAC_POINTS).max(1), valid.div_ceil(REFINE_POINTS).max(1));
    let (mut rank, mut first_rank, mut hyp_ends, mut refine_ends) = (0, vec![], vec![], vec![]);
    for &count in &b.counts {
        first_rank.push(rank);
        let last = (hyp_ends.last().copied().unwrap_or(0), refine_ends.last().copied().unwrap_or(0));
        hyp_ends.push(last.0 + multiples(rank, rank + count, hyp_step) as u32);
        refine_ends.push(last.1 + multiples(rank, rank + count, refine_step) as u32);
        rank += count;
    }
    let zero = (Vector3::zeros(), 0.0);
    b.hyp.clear();
    b.hyp.resize(*hyp_ends.last().unwrap_or(&0) as usize, zero);
    b.refine.clear();
    b.refine.resize(*refine_ends.last().unwrap_or(&0) as usize, zero);
    split_at_ends(&mut b.hyp, &hyp_ends)
        .into_par_iter()
        .zip(split_at_ends(&mut b.refine, &refine_ends))
        .enumerate()
        .for_each(|(c, (hyp, refine))| {
            // Valid points until the next pick of each (a countdown: a
            // division per point would cost more than the pass).
            let rank = first_rank[c];
            let (mut to_hyp, mut to_refine) =
                (rank.next_multiple_of(hyp_step) - rank, rank.next_multiple_of(refine_step) - rank);
            let (mut h, mut r) = (0, 0);
            for i in chunk(c).filter(|&i| cloud.is_valid(i)) {
                if to_hyp == 0 || to_refine == 0 {
                    let p = point(i);
                    let t = tolerance_at(scanner, &p);
                    if to_hyp == 0 {
                        (hyp[h], h, to_hyp) = ((p, t), h + 1, hyp_step);
                    }
                    if to_refine == 0 {
                        (refine[r], r, to_refine) = ((p, t), r + 1, refine_step);
                    }
                }
                to_hyp -= 1;
                to_refine -= 1;
            }
        });
    let (hyp, refine) = (&b.hyp, &b.refine);
    let min_cos = MAX_TILT_DEG.to_radians().cos();
    let mut rng = SplitMix(SEED);
    let draws: Vec<[usize; 3]> = (0..HYPOTHESES).map(|_| [0; 3].map(|_| rng.below(hyp.len()))).collect();
    // The first hypothesis with the most inliers.
    let best = draws
        .par_iter()
        .enumerate()
        .filter_map(|(k, &[a, b, c])| {
            let [a, b, c] = [a, b, c].map(|i| hyp[i].0);
            let (n, d) = oriented(&(b - a).cross(&(c - a)), &a)?;
            if -n.y < min_cos {
                return None; // not below the camera, or too steep
            }
            let count = hyp.iter().filter(|(p, t)| (n.dot(p) + d).abs() <= *t).count();
            Some((count, std::cmp::Reverse(k), n, d))
        })
        .max_by_key(|h| (h.0, h.1));
    let Some((_, _, mut n, mut d)) = best else {
        return Err(format!("no floor plane: no plane within {MAX_TILT_DEG}° of the camera's up axis"));
    };
    // Least squares on the inliers of a larger subsample, twice: the
    // normal is the covariance's smallest eigenvector.
    for _ in 0..3 {
        b.inliers.clear();
        b.inliers.extend(refine.iter().filter(|(p, t)| (n.dot(p) + d).abs() <= *t).map(|(p, _)| p));
        if b.inliers.len() < 3 {
            break;
        }
        let Some((m, e)) = fit(&b.inliers) else { break };
        if -m.y < min_cos {
            break;
        }
        (n, d) = (m, e);
    }
    let plane = Plane { normal: [n.x, n.y, n.z], height_m: d, inliers: 0 };
    let inliers: usize = (0..chunks)
        .into_par_iter()
        .map(|c| chunk(c).filter(|&i| cloud.is_valid(i) && plane.holds_for(scanner, cloud.point(i))).count())
        .sum();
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
/// eigenvector of the covariance.
fn fit(points: &[Vector3<f64>]) -> Option<(Vector3<f64>, f64)> {
    let c = points.iter().fold(Vector3::zeros(), |s, p| s + *p) / points.len() as f64;
    let cov = points.iter().fold(Matrix3::zeros(), |s, p| {
        let q = *p - c;
        s + q * q.transpose()
    });
    let eig = SymmetricEigen::new(cov);
    let i = eig.eigenvalues.imin();
    oriented(&eig.eigenvectors.column(i).into_owned(), &c)
}

/// SplitMix64: a tiny fixed-seed generator, the same on every machine.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}
