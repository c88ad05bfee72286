//! A laser scan like ROS `sensor_msgs/LaserScan`, in the scene's horizontal
//! plane (x, z): the nearest obstacle point per angle bin, counting only
//! points whose height above the floor lies in a band. Angles turn about
//! the vertical axis from the camera's heading (+z), positive to the left
//! (−x), as REP 103 has it; `+inf` where a bin has no obstacle.
use super::{Frame, Pts, Scene};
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
/// on the hundreds of thousands of points of a frame.
#[inline(always)]
fn atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    if x == 0.0 && y == 0.0 {
        return 0.0;
    }
    let (ax, ay) = (x.abs(), y.abs());
    let a = ax.min(ay) / ax.max(ay);
    let s = a * a;
    let mut r = a * (0.999_866 + s * (-0.330_299_5 + s * (0.180_141 + s * (-0.085_133 + s * 0.020_835_1))));
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

/// Buffers kept between frames: (angle, range) of the returns, per chunk
/// of pixels.
#[derive(Default)]
pub struct Buffers {
    returns: Vec<Vec<(f32, f32)>>,
}

/// Pixels per chunk of the returns' parallel pass.
const CHUNK: usize = 1 << 15;

/// `x.round().max(0.0) as usize` (halves away from zero) without libm's
/// `round`, a call per return without SSE4.1: below 0 it is 0; above, the
/// truncation and the exact fraction x − ⌊x⌋ decide.
#[inline(always)]
fn nearest_bin(x: f64) -> usize {
    if x.is_nan() || x <= 0.0 {
        return 0;
    }
    if x >= (1u64 << 52) as f64 {
        return x as usize; // an integer already
    }
    let t = x as u64;
    (t + (x - t as f64 >= 0.5) as u64) as usize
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
    b.returns.resize_with(n.div_ceil(CHUNK), Vec::new);
    let (lo, hi) = b
        .returns
        .par_iter_mut()
        .enumerate()
        .map(|(c, out)| {
            out.clear();
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            for i in crate::chunks::range(c, CHUNK, n).filter(|&i| s.mask.data[i] != 0) {
                let Some(p) = pts.get(i) else { continue };
                if let (Some([blo, bhi]), Some(h)) = (band, s.height(p)) {
                    if !(h >= blo && h <= bhi) {
                        continue;
                    }
                }
                let r = (p[0] * p[0] + p[2] * p[2]).sqrt();
                if r.is_finite() && r as f64 >= o.range_min {
                    let a = angle_of(p);
                    (lo, hi) = (lo.min(a), hi.max(a));
                    out.push((a, r));
                }
            }
            (lo, hi)
        })
        .reduce(|| (f32::INFINITY, f32::NEG_INFINITY), |a, b| (a.0.min(b.0), a.1.max(b.1)));
    let (mut lo, mut hi, mut far) = (lo, hi, 0.0f32);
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
    for &(_, r) in b.returns.iter().flatten() {
        far = far.max(r);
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
    let bin_of = |a: f32| nearest_bin((a as f64 - angle_min) / inc).min(bins - 1);
    let ranges = b
        .returns
        .par_iter()
        .map(|returns| {
            let mut ranges = vec![f32::INFINITY; bins];
            for &(a, r) in returns {
                let k = bin_of(a);
                ranges[k] = ranges[k].min(r);
            }
            ranges
        })
        .reduce(
            || vec![f32::INFINITY; bins],
            |mut a, b| {
                a.iter_mut().zip(&b).for_each(|(a, &b)| *a = a.min(b));
                a
            },
        );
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
    /// `nearest_bin` is `round().max(0) as usize` on halves, their
    /// neighbours, negatives, zero and NaN.
    #[test]
    fn nearest_bin_rounds_as_round_does() {
        let mut v = vec![0.0, -0.0, -0.4, -0.5, -3.7, f64::NAN, 1e17, 0.49999999999999994, 2.5, 3.5];
        for k in 0..5000 {
            let h = k as f64 + 0.5;
            v.extend([h, f64::from_bits(h.to_bits() - 1), f64::from_bits(h.to_bits() + 1), k as f64, k as f64 * 0.37]);
        }
        for x in v {
            assert_eq!(super::nearest_bin(x), x.round().max(0.0) as usize, "{x:e}");
        }
    }
}
