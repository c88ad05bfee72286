//! A laser scan like ROS `sensor_msgs/LaserScan`, in the scene's horizontal
//! plane (x, z): the nearest obstacle point per angle bin, counting only
//! points whose height above the floor lies in a band. Angles turn about
//! the vertical axis from the camera's heading (+z), positive to the left
//! (−x), as REP 103 has it; `+inf` where a bin has no obstacle.
use super::{Frame, Pts, Scene};
use crate::chunks::Slots;
use crate::error::{Error, Result};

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

/// Buffers kept between frames: per chunk of pixels, its returns and
/// their nearest range per bin.
#[derive(Default)]
pub struct Buffers {
    returns: Vec<Returns>,
}

/// A chunk's returns, (angle, range) (kept between frames, so a stream
/// writes no more than its returns), and its nearest range per bin.
#[derive(Default)]
struct Returns {
    slots: Slots<(f32, f32)>,
    nearest: Vec<f32>,
}

/// Pixels per chunk of the returns' parallel pass.
const CHUNK: usize = 1 << 15;

/// `x.round().max(0.0).min(last) as u32` (halves away from zero; `last`
/// a whole number of bins below 2^32) without libm's `round`, a call per
/// return without SSE4.1, and without a branch: x is clamped to
/// [0, last] first (NaN to 0; rounding is monotonic and keeps whole
/// numbers), then its truncation and the exact fraction x − ⌊x⌋ decide.
#[inline(always)]
fn nearest_bin(x: f64, last: f64) -> u32 {
    let x = if x > 0.0 { x } else { 0.0 };
    let x = if x < last { x } else { last };
    let t = x as u32;
    t + (x - t as f64 >= 0.5) as u32
}

/// Pixels per block of [`returns_into`]: one vectorized pass computes
/// their returns, a second keeps those that count.
const BLOCK: usize = 256;

/// Into `out`, in pixel order, (angle, range) of the obstacle pixels
/// `start..` (`mask`) that are valid, in the band (`fy − y` within
/// `blo..=bhi`) and at least `range_min` away; the span of their angles
/// and their farthest range.
fn returns_into(pts: &Pts, mask: &[u8], start: usize, band: (f64, f64, f64, f64), out: &mut Returns) -> [f32; 3] {
    #[cfg(target_arch = "x86_64")]
    if crate::cpu::lanes::has_avx2() {
        // SAFETY: the CPU was just checked to support AVX2.
        return unsafe { returns_avx2(pts, mask, start, band, out) };
    }
    returns_in(pts, mask, start, band, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn returns_avx2(pts: &Pts, mask: &[u8], start: usize, band: (f64, f64, f64, f64), out: &mut Returns) -> [f32; 3] {
    returns_in(pts, mask, start, band, out)
}

#[inline(always)]
fn returns_in(
    pts: &Pts,
    mask: &[u8],
    start: usize,
    (fy, blo, bhi, range_min): (f64, f64, f64, f64),
    out: &mut Returns,
) -> [f32; 3] {
    let (mut lo, mut hi, mut far) = ([f32::INFINITY; 8], [f32::NEG_INFINITY; 8], [0.0f32; 8]);
    // Each pixel is written at the next free slot, which advances only
    // past a return: one slot more than pixels.
    let slots = out.slots.reset(mask.len() + 1);
    let mut k = 0;
    let (mut angle, mut range, mut keep) = ([0f32; BLOCK], [0f32; BLOCK], [false; BLOCK]);
    for b0 in (0..mask.len()).step_by(BLOCK) {
        let m = &mask[b0..(b0 + BLOCK).min(mask.len())];
        if m.iter().all(|&v| v == 0) {
            continue;
        }
        let i0 = start + b0;
        let (x, y, z) = (&pts.x[i0..i0 + m.len()], &pts.y[i0..i0 + m.len()], &pts.z[i0..i0 + m.len()]);
        // Every pixel of the block, without a branch (this loop vectorizes)...
        for j in 0..m.len() {
            let p = [x[j], y[j], z[j]];
            let h = fy - p[1] as f64;
            let r = (p[0] * p[0] + p[2] * p[2]).sqrt();
            let ok = (m[j] != 0) & pts.valid(p) & (h >= blo) & (h <= bhi) & r.is_finite() & (r as f64 >= range_min);
            (angle[j], range[j], keep[j]) = (angle_of(p), r, ok);
        }
        keep[m.len()..].fill(false);
        // ...their span, eight lanes at a time (a select per lane: the
        // lanes' chains are independent and this vectorizes too)...
        for ((a, r), ok) in angle.chunks_exact(8).zip(range.chunks_exact(8)).zip(keep.chunks_exact(8)) {
            for l in 0..8 {
                let (a_lo, a_hi, r) = if ok[l] { (a[l], a[l], r[l]) } else { (f32::INFINITY, f32::NEG_INFINITY, 0.0) };
                lo[l] = if a_lo < lo[l] { a_lo } else { lo[l] };
                hi[l] = if a_hi > hi[l] { a_hi } else { hi[l] };
                far[l] = if r > far[l] { r } else { far[l] };
            }
        }
        // ...then the returns kept.
        for j in 0..m.len() {
            slots[k] = (angle[j], range[j]);
            k += keep[j] as usize;
        }
    }
    out.slots.truncate(k);
    let fold = |v: [f32; 8], f: fn(f32, f32) -> f32| v.into_iter().reduce(f).expect("eight lanes");
    [fold(lo, f32::min), fold(hi, f32::max), fold(far, f32::max)]
}

/// Into `nearest` (one per bin, `+inf` first), the nearest range of
/// `returns` per bin of `inc` radians from `angle_min`.
fn nearest_into(returns: &[(f32, f32)], angle_min: f64, inc: f64, bins: usize, nearest: &mut Vec<f32>) {
    nearest.clear();
    nearest.resize(bins, f32::INFINITY);
    let last = (bins - 1) as f64;
    let mut bin = [0u32; BLOCK];
    for block in returns.chunks(BLOCK) {
        // The bins first (this loop vectorizes), then the minima.
        for (b, &(a, _)) in bin.iter_mut().zip(block) {
            *b = nearest_bin((a as f64 - angle_min) / inc, last);
        }
        for (&b, &(_, r)) in bin.iter().zip(block) {
            let v = &mut nearest[b as usize];
            *v = if r < *v { r } else { *v };
        }
    }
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
    // The returns: obstacle points in the band, chunk by chunk in
    // parallel (each its own buffer, kept in pixel order), with the span
    // of their angles (min and max: exact in any order).
    use rayon::prelude::*;
    let n = s.mask.data.len().min(pts.len());
    b.returns.resize_with(n.div_ceil(CHUNK), Returns::default);
    let (fy, [blo, bhi]) = match band {
        // Without a band every height passes (h is finite for a valid point).
        None => (0.0, [f64::NEG_INFINITY, f64::INFINITY]),
        Some(b) => (s.floor_y.unwrap_or(0.0), b),
    };
    let range_min = o.range_min;
    let [lo, hi, far] = b
        .returns
        .par_iter_mut()
        .enumerate()
        .map(|(c, out)| {
            let r = crate::chunks::range(c, CHUNK, n);
            returns_into(&pts, &s.mask.data[r.clone()], r.start, (fy, blo, bhi, range_min), out)
        })
        .reduce(|| [f32::INFINITY, f32::NEG_INFINITY, 0.0], |a, b| [a[0].min(b[0]), a[1].max(b[1]), a[2].max(b[2])]);
    let (mut lo, mut hi, mut far) = (lo, hi, far);
    // The span of what the sensor saw: the returns, and every 8th row and
    // column of valid points (the field of view; each return's own angle
    // is inside the span by construction).
    let w = s.cloud.width().max(1) as usize;
    for row in (0..pts.len()).step_by(w).step_by(8) {
        for p in (row..(row + w).min(pts.len())).step_by(8).filter_map(|i| pts.get(i)) {
            let a = angle_of(p);
            (lo, hi) = (lo.min(a), hi.max(a));
            far = far.max((p[0] * p[0] + p[2] * p[2]).sqrt());
        }
    }
    if lo > hi {
        (lo, hi) = (0.0, 0.0);
    }
    let (lo, hi) = (lo as f64, hi as f64);
    let first = (lo / inc).floor();
    let bins = ((hi / inc).ceil() - first) as usize + 1;
    if bins > MAX_BINS {
        return Err(Error::param("scan", format!("{bins} bins of {}°: use a coarser increment", o.increment_deg)));
    }
    let angle_min = first * inc;
    // Each chunk's nearest per bin, then the nearest of those (a minimum
    // in any order is the same).
    b.returns.par_iter_mut().for_each(|r| nearest_into(r.slots.as_slice(), angle_min, inc, bins, &mut r.nearest));
    let mut ranges = vec![f32::INFINITY; bins];
    let chunks = &b.returns;
    ranges.par_chunks_mut(1 << 12).enumerate().for_each(|(c, out)| {
        for r in chunks {
            for (o, &v) in out.iter_mut().zip(&r.nearest[c << 12..]) {
                *o = if v < *o { v } else { *o };
            }
        }
    });
    Ok(Scan {
        frame: s.frame,
        angle_min,
        angle_max: angle_min + (bins - 1) as f64 * inc,
        angle_increment: inc,
        range_min: o.range_min,
        range_max: far as f64,
        band,
        ranges,
    })
}

#[cfg(test)]
mod tests {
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
