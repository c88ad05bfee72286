//! A laser scan like ROS `sensor_msgs/LaserScan`, in the scene's horizontal
//! plane (x, z): the nearest obstacle point per angle bin, counting only
//! points whose height above the floor lies in a band. Angles turn about
//! the vertical axis from the camera's heading (+z), positive to the left
//! (−x), as REP 103 has it; `+inf` where a bin has no obstacle.
use super::{Frame, Pts, Scene};
use crate::error::{Error, Result};
use crate::threshold::{last, switch};

/// The most bins a scan may have.
pub const MAX_BINS: usize = 1 << 20;

#[derive(Clone, Copy, Debug, PartialEq)]
/// How to build the laser scan.
pub struct ScanOptions {
    /// Heights above the floor counted, metres; `None`: from H_T to 2 m.
    /// Without a known floor every obstacle point counts.
    pub band: Option<(f64, f64)>,
    /// Bin width, degrees.
    pub increment_deg: f64,
    /// Ranges below this are not returns (ROS `range_min`), metres.
    pub range_min: f64,
}

impl Default for ScanOptions {
    fn default() -> Self {
        ScanOptions { band: None, increment_deg: 0.5, range_min: 0.0 }
    }
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
/// A laser scan, as ROS `sensor_msgs/LaserScan` holds it.
pub struct Scan {
    /// The frame its plane lies in.
    pub frame: Frame,
    /// First bin's angle, radians, positive to the left.
    pub angle_min: f64,
    /// Last bin's angle, radians.
    pub angle_max: f64,
    /// Angle between bins, radians.
    pub angle_increment: f64,
    /// Nearest range reported, metres.
    pub range_min: f64,
    /// Farthest range reported, metres.
    pub range_max: f64,
    /// The band used, metres above the floor; `None` when the floor is
    /// unknown (every obstacle point counted).
    pub band: Option<[f64; 2]>,
    /// One range per bin from `angle_min`, metres; `+inf`: no obstacle.
    #[serde(serialize_with = "ranges_json")]
    pub ranges: Vec<f32>,
}

/// JSON has no infinity: `+inf` is written as the string "inf".
fn ranges_json<S: serde::Serializer>(ranges: &[f32], s: S) -> std::result::Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(ranges.len()))?;
    for r in ranges {
        if r.is_finite() {
            seq.serialize_element(r)?;
        } else {
            seq.serialize_element("inf")?;
        }
    }
    seq.end()
}

/// The angle of a point about the vertical axis, positive to the left
/// (radians, within 2e-5 of the exact `atan2(−x, z)`: a bin is 1e-2).
#[inline(always)]
pub fn angle_of(p: [f32; 3]) -> f32 {
    atan2(-p[0], p[2])
}

/// A polynomial atan2 (max error about 1e-5 rad), far cheaper than libm's
/// on the hundreds of thousands of points of a frame. Every quadrant's
/// correction is a select, not a branch: the returns' loop vectorizes.
#[inline(always)]
fn atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = if ay < ax { (ay, ax) } else { (ax, ay) };
    let a = lo / hi;
    let s = a * a;
    let mut r = a * (0.999_866 + s * (-0.330_299_5 + s * (0.180_141 + s * (-0.085_133 + s * 0.020_835_1))));
    r = if ay > ax { FRAC_PI_2 - r } else { r };
    r = if x < 0.0 { PI - r } else { r };
    r = if y < 0.0 { -r } else { r };
    // 0/0 above: the origin's angle is 0.
    if (x == 0.0) & (y == 0.0) {
        0.0
    } else {
        r
    }
}

/// Buffers kept between frames: per chunk of pixels, the nearest range
/// of its returns per bin.
#[derive(Default)]
pub struct Buffers {
    chunks: Vec<Vec<f32>>,
    /// Frames whose returns reached past the field of view's sample, so
    /// that their bins had to be found in a second pass.
    pub(crate) second_passes: usize,
}

/// Pixels per chunk of the returns' parallel pass.
const CHUNK: usize = 1 << 15;

/// Copies of each bin's nearest range a chunk keeps, pixel `j` in copy
/// `j % COPIES`: neighbouring pixels mostly fall in one bin, and a single
/// copy would make each minimum wait for the one before it in memory.
const COPIES: usize = 4;

/// `x.round().max(0.0).min(last) as u32` (halves away from zero; `last`
/// a whole number of bins below [`MAX_BINS`]) without libm's `round`, a
/// call per return without SSE4.1, and without a branch: x is clamped to
/// [0, last] first (NaN to 0; rounding is monotonic and keeps whole
/// numbers), then its truncation and the exact fraction x − ⌊x⌋ decide.
#[inline(always)]
fn nearest_bin(x: f64, last: f64) -> u32 {
    let x = if x > 0.0 { x } else { 0.0 };
    let x = if x < last { x } else { last };
    // SAFETY (what it buys: the saturating cast is a dozen instructions a
    // lane in the returns' vectorized loop): x is within [0, last] and
    // last < MAX_BINS < 2^31, so it fits an i32.
    let t = unsafe { x.to_int_unchecked::<i32>() };
    t as u32 + (x - t as f64 >= 0.5) as u32
}

/// Pixels per block of [`returns_into`]: one vectorized pass computes
/// their returns and bins, a second takes the minima.
const BLOCK: usize = 256;

/// The bins of a scan: `bins` of `inc` radians from `first · inc`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Bins {
    first: f64,
    bins: usize,
    inc: f64,
}

impl Bins {
    /// The bins spanning angles `lo..=hi` (none seen, `lo > hi`: the bin of 0).
    fn spanning(lo: f32, hi: f32, inc: f64) -> Bins {
        let (lo, hi) = if lo > hi { (0.0, 0.0) } else { (lo as f64, hi as f64) };
        let first = (lo / inc).floor();
        Bins { first, bins: ((hi / inc).ceil() - first) as usize + 1, inc }
    }

    fn angle_min(&self) -> f64 {
        self.first * self.inc
    }
}

/// What counts as a return: obstacle pixels valid, in the band (`fy − y`
/// within `blo..=bhi`, in f64) and at least `range_min` away (`r as f64 ≥
/// range_min`). Both tests are monotonic in the f32 they test, so each is
/// the same as comparing that f32 with thresholds found once per frame
/// (f32 comparisons, where the f64 ones were a fifth of the returns' pass).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Rule {
    /// In the band: `y_min ≤ y ≤ y_max` (NaN: no y is).
    y_min: f32,
    y_max: f32,
    /// Far enough: `r ≥ r_min` (NaN: no r is).
    r_min: f32,
}

impl Rule {
    fn new(fy: f64, blo: f64, bhi: f64, range_min: f64) -> Rule {
        Rule {
            y_min: switch(|y| fy - y as f64 <= bhi).unwrap_or(f32::NAN),
            y_max: last(|y| fy - y as f64 >= blo),
            r_min: switch(|r| r as f64 >= range_min).unwrap_or(f32::NAN),
        }
    }

    #[inline(always)]
    fn keeps(&self, y: f32, r: f32) -> bool {
        (y >= self.y_min) & (y <= self.y_max) & r.is_finite() & (r >= self.r_min)
    }
}

/// How a pass takes the returns: their rule, and the bins when known.
#[derive(Clone, Copy)]
struct Pass {
    rule: Rule,
    bins: Option<Bins>,
}

/// The span of the angles of the returns among pixels `start..` (`mask`)
/// and their farthest range; with the pass's bins, also each bin's
/// nearest range into `nearest` (`COPIES` per bin, `+inf` first; returns
/// outside the bins go to the nearer end).
fn returns_into(pts: &Pts, mask: &[u8], start: usize, pass: Pass, nearest: &mut Vec<f32>) -> [f32; 3] {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::lanes::has_avx2() {
        // SAFETY: the CPU was just checked to support AVX2.
        return unsafe { returns_avx2(pts, mask, start, pass, nearest) };
    }
    returns_in(pts, mask, start, pass, nearest)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn returns_avx2(pts: &Pts, mask: &[u8], start: usize, pass: Pass, nearest: &mut Vec<f32>) -> [f32; 3] {
    returns_in(pts, mask, start, pass, nearest)
}

#[inline(always)]
fn returns_in(pts: &Pts, mask: &[u8], start: usize, pass: Pass, nearest: &mut Vec<f32>) -> [f32; 3] {
    let Pass { rule, bins } = pass;
    let (mut lo, mut hi, mut far) = ([f32::INFINITY; 8], [f32::NEG_INFINITY; 8], [0.0f32; 8]);
    let (angle_min, inc, last) = bins.map_or((0.0, 1.0, 0.0), |b| (b.angle_min(), b.inc, (b.bins - 1) as f64));
    nearest.clear();
    nearest.resize(bins.map_or(0, |b| b.bins * COPIES), f32::INFINITY);
    let (mut angle, mut range, mut bin) = ([0f32; BLOCK], [f32::INFINITY; BLOCK], [0u32; BLOCK]);
    for b0 in (0..mask.len()).step_by(BLOCK) {
        let m = &mask[b0..(b0 + BLOCK).min(mask.len())];
        if m.iter().all(|&v| v == 0) {
            continue;
        }
        let i0 = start + b0;
        let (x, y, z) = (&pts.x[i0..i0 + m.len()], &pts.y[i0..i0 + m.len()], &pts.z[i0..i0 + m.len()]);
        // Every pixel of the block without a branch (this loop
        // vectorizes): its angle, its range (+inf when it is no return)
        // and its bin.
        for j in 0..m.len() {
            let p = [x[j], y[j], z[j]];
            let r = (p[0] * p[0] + p[2] * p[2]).sqrt();
            let ok = (m[j] != 0) & pts.valid(p) & rule.keeps(p[1], r);
            let a = angle_of(p);
            (angle[j], range[j]) = (if ok { a } else { f32::NAN }, if ok { r } else { f32::INFINITY });
            bin[j] = nearest_bin((a as f64 - angle_min) / inc, last);
        }
        range[m.len()..].fill(f32::INFINITY);
        angle[m.len()..].fill(f32::NAN);
        // ...their span, eight lanes at a time (a select per lane: the
        // lanes' chains are independent and this vectorizes too; a pixel
        // that is no return has a NaN angle and an infinite range)...
        for (a, r) in angle.chunks_exact(8).zip(range.chunks_exact(8)) {
            for l in 0..8 {
                lo[l] = if a[l] < lo[l] { a[l] } else { lo[l] };
                hi[l] = if a[l] > hi[l] { a[l] } else { hi[l] };
                far[l] = if r[l] > far[l] && r[l].is_finite() { r[l] } else { far[l] };
            }
        }
        // ...then each bin's nearest (an infinite range changes nothing).
        if bins.is_some() {
            // (Past the block's end the ranges are +inf: whole steps.)
            for (b, r) in bin.chunks_exact(COPIES).zip(range.chunks_exact(COPIES)).take(m.len().div_ceil(COPIES)) {
                for c in 0..COPIES {
                    let v = &mut nearest[b[c] as usize * COPIES + c];
                    *v = if r[c] < *v { r[c] } else { *v };
                }
            }
        }
    }
    let fold = |v: [f32; 8], f: fn(f32, f32) -> f32| v.into_iter().reduce(f).expect("eight lanes");
    [fold(lo, f32::min), fold(hi, f32::max), fold(far, f32::max)]
}

/// `pts`: every pixel's point in the scene's frame.
pub(crate) fn scan(s: &Scene, pts: Pts, o: &ScanOptions, b: &mut Buffers) -> Result<Scan> {
    if !(o.increment_deg.is_finite() && o.increment_deg > 0.0) {
        return Err(Error::param("scan", format!("angle increment {}° must be > 0", o.increment_deg)));
    }
    let band = match (s.floor_y, o.band) {
        (None, _) => None,
        (Some(_), Some((lo, hi))) if lo.is_finite() && hi.is_finite() && lo < hi => Some([lo, hi]),
        (Some(_), Some((lo, hi))) => {
            return Err(Error::param("scan band", format!("{lo},{hi}: give LO,HI metres with LO < HI")))
        }
        (Some(_), None) => Some([s.ht, 2.0]),
    };
    let inc = o.increment_deg.to_radians();
    let (fy, [blo, bhi]) = match band {
        // Without a band every height passes (h is finite for a valid point).
        None => (0.0, [f64::NEG_INFINITY, f64::INFINITY]),
        Some(b) => (s.floor_y.unwrap_or(0.0), b),
    };
    let rule = Rule::new(fy, blo, bhi, o.range_min);
    // The span is that of the returns and of what the sensor saw: every
    // 8th row and column of valid points (the field of view).
    let w = s.cloud.width().max(1) as usize;
    let (mut lo, mut hi, mut far) = (f32::INFINITY, f32::NEG_INFINITY, 0.0f32);
    for row in (0..pts.len()).step_by(w).step_by(8) {
        for p in (row..(row + w).min(pts.len())).step_by(8).filter_map(|i| pts.get(i)) {
            let a = angle_of(p);
            (lo, hi) = (lo.min(a), hi.max(a));
            far = far.max((p[0] * p[0] + p[2] * p[2]).sqrt());
        }
    }
    // The bins are known only once the returns' span is, but it mostly
    // lies within the field of view's: the returns are binned in the same
    // pass by the field of view's bins, and binned again only when the
    // span turns out wider (the same bins, the same arithmetic: the same
    // scan either way).
    let guess = Some(Bins::spanning(lo, hi, inc)).filter(|g| g.bins <= MAX_BINS);
    use rayon::prelude::*;
    let n = s.mask.data.len().min(pts.len());
    b.chunks.resize_with(n.div_ceil(CHUNK), Vec::new);
    let pass = |chunks: &mut [Vec<f32>], bins: Option<Bins>| {
        chunks
            .par_iter_mut()
            .enumerate()
            .map(|(c, nearest)| {
                let r = crate::chunks::range(c, CHUNK, n);
                returns_into(&pts, &s.mask.data[r.clone()], r.start, Pass { rule, bins }, nearest)
            })
            .reduce(|| [f32::INFINITY, f32::NEG_INFINITY, 0.0], |a, b| [a[0].min(b[0]), a[1].max(b[1]), a[2].max(b[2])])
    };
    // (min and max are exact in any order: chunks in parallel.)
    let [r_lo, r_hi, r_far] = pass(&mut b.chunks, guess);
    let bins = Bins::spanning(lo.min(r_lo), hi.max(r_hi), inc);
    if bins.bins > MAX_BINS {
        return Err(Error::param(
            "scan",
            format!("{} bins of {}°: use a coarser increment", bins.bins, o.increment_deg),
        ));
    }
    if guess != Some(bins) {
        b.second_passes += 1;
        pass(&mut b.chunks, Some(bins));
    }
    // The nearest of every chunk's copies per bin (a minimum in any order
    // is the same).
    let mut ranges = vec![f32::INFINITY; bins.bins];
    let chunks = &b.chunks;
    ranges.par_chunks_mut(1 << 12).enumerate().for_each(|(c, out)| {
        for near in chunks {
            for (o, v) in out.iter_mut().zip(near[(c << 12) * COPIES..].chunks_exact(COPIES)) {
                for &v in v {
                    *o = if v < *o { v } else { *o };
                }
            }
        }
    });
    let angle_min = bins.angle_min();
    Ok(Scan {
        frame: s.frame,
        angle_min,
        angle_max: angle_min + (bins.bins - 1) as f64 * inc,
        angle_increment: inc,
        range_min: o.range_min,
        range_max: far.max(r_far) as f64,
        band,
        ranges,
    })
}

#[cfg(test)]
mod tests {
    /// Returns beyond the field of view's sample (the last columns, which
    /// every 8th column misses) are binned in a second pass, and the scan
    /// is the brute-force nearest per bin whether they are or not.
    #[test]
    fn returns_beyond_the_sample_are_binned_again() {
        use crate::obstacles::{Extractor, Scene};
        use crate::{Backend, Cloud, Detector, Level, Params, Preset};
        let (w, h) = (83u32, 40u32);
        let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
        for v in 0..h {
            for u in 0..w {
                let d = 1.0 + 0.01 * ((u * 7 + v * 3) % 11) as f32;
                x.push((u as f32 - 41.0) / 50.0 * d);
                y.push((v as f32 - 20.0) / 50.0 * d);
                z.push(d);
            }
        }
        let cloud = Cloud::new(w, h, x, y, z).unwrap();
        let params = Params { focal: 50.0, ..Preset::Kinect.params() };
        let mut d = Detector::new(Backend::CpuFull, params).unwrap().detect_with(&cloud, Level::Camera).unwrap();
        let o = super::ScanOptions { band: None, increment_deg: 0.25, range_min: 0.0 };
        for (columns, second) in [(0..8, 0), (75..83, 1), (80..83, 1), (30..50, 0)] {
            for (i, m) in d.mask.data.iter_mut().enumerate() {
                *m = columns.contains(&(i as u32 % w)) as u8;
            }
            let scene = Scene::new(&cloud, &d, params.ht, None).unwrap();
            let mut leveled = None;
            let pts = Extractor::points(&mut leveled, &scene).unwrap();
            let mut b = super::Buffers::default();
            let sc = super::scan(&scene, pts, &o, &mut b).unwrap();
            assert_eq!(b.second_passes, second, "columns {columns:?}");
            let mut want = vec![f32::INFINITY; sc.ranges.len()];
            for i in (0..cloud.len()).filter(|&i| d.mask.data[i] != 0) {
                let p = cloud.point(i);
                let k = ((super::angle_of(p) as f64 - sc.angle_min) / sc.angle_increment).round() as usize;
                want[k] = want[k].min((p[0] * p[0] + p[2] * p[2]).sqrt());
            }
            assert_eq!(sc.ranges, want, "columns {columns:?}");
            assert!(want.iter().filter(|r| r.is_finite()).count() >= 3);
        }
    }

    /// The thresholds keep exactly what the f64 tests keep: values beside
    /// each threshold, at random, zeros, infinities and NaN, for bands
    /// with and without a floor, and ranges.
    #[test]
    fn the_thresholds_are_the_f64_tests() {
        let mut random = crate::test_rng::uniform(11);
        let cases = [
            (1.234_567_891_234, 0.05, 2.0, 0.0),
            (0.8, 0.1, 0.4, 0.3),
            (0.0, f64::NEG_INFINITY, f64::INFINITY, 0.0),
            (-3.3, -1e-9, 1e-9, 1e30),
            (2.5, 3.0, 4.0, f64::NAN),
            (1e39, 0.0, 1.0, -1.0),
        ];
        for (fy, blo, bhi, range_min) in cases {
            let rule = super::Rule::new(fy, blo, bhi, range_min);
            let mut v = vec![0.0f32, -0.0, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, f32::MAX, f32::MIN_POSITIVE];
            for t in [rule.y_min, rule.y_max, rule.r_min, (fy - blo) as f32, (fy - bhi) as f32, range_min as f32] {
                if t.is_finite() {
                    let k = crate::threshold::ordered(t);
                    v.extend((k.saturating_sub(3)..=k.saturating_add(3)).map(crate::threshold::of_ordered));
                }
            }
            v.extend((0..2000).map(|_| ((random() - 0.5) * 10.0) as f32));
            for &y in &v {
                for &r in &v {
                    let h = fy - y as f64;
                    let want = (h >= blo) & (h <= bhi) & r.is_finite() & (r as f64 >= range_min);
                    assert_eq!(
                        rule.keeps(y, r),
                        want,
                        "y {y:e} r {r:e} in {fy} − ({blo}, {bhi}), {range_min}: {rule:?}"
                    );
                }
            }
        }
    }

    /// `nearest_bin` is `round().max(0).min(last)` on halves, their
    /// neighbours, negatives, zero, NaN and beyond the last bin.
    #[test]
    fn nearest_bin_rounds_as_round_does() {
        let mut v = vec![0.0, -0.0, -0.4, -0.5, -3.7, f64::NAN, 1e17, 0.49999999999999994, 2.5, 3.5];
        for k in 0..5000 {
            let h = k as f64 + 0.5;
            v.extend([h, f64::from_bits(h.to_bits() - 1), f64::from_bits(h.to_bits() + 1), k as f64, k as f64 * 0.37]);
        }
        for x in v {
            for last in [0.0, 7.0, 4999.0, (super::MAX_BINS - 1) as f64] {
                assert_eq!(super::nearest_bin(x, last) as f64, x.round().max(0.0).min(last), "{x:e} last {last}");
            }
        }
    }
}
