//! 16-bit depth and disparity images, and their conversion to metres.
use crate::error::{Error, Result};

/// A 16-bit single-channel image, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Image16 {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Row-major values.
    pub data: Vec<u16>,
}

/// A depth image as read: raw 16-bit units, or metres (float TIFF).
#[derive(Clone, Debug, PartialEq)]
pub enum Depth {
    /// Raw units (a scale turns them into metres).
    Raw(Image16),
    /// Metres already (32-bit float TIFF); NaN or 0 where invalid.
    Metres {
        /// Columns.
        width: u32,
        /// Rows.
        height: u32,
        /// Row-major metres.
        data: Vec<f32>,
    },
}

/// Depth in metres = value / scale (1000 for millimetres, 5000 for TUM);
/// 0 stays invalid (NaN).
pub fn scale_depth(image: &Image16, scale: f64) -> Result<Vec<f32>> {
    check_scale(scale)?;
    Ok(image.data.iter().map(|&d| metres(d, scale)).collect())
}

/// One raw depth value in metres (scale checked by the caller); 0 = NaN.
#[inline]
pub fn metres(raw: u16, scale: f64) -> f32 {
    if raw == 0 {
        f32::NAN
    } else {
        (raw as f64 / scale) as f32
    }
}

/// Checks a depth scale (raw values per metre).
pub fn check_scale(scale: f64) -> Result<()> {
    if scale.is_finite() && scale > 0.0 {
        Ok(())
    } else {
        Err(Error::param("depth-scale", format!("{scale} must be a finite number > 0")))
    }
}

/// KITTI disparity (value / 256 px, 0 = none) to depth z = fx · B / d.
pub fn disparity_to_depth(image: &Image16, fx: f64, baseline: f64) -> Result<Vec<f32>> {
    if !(baseline.is_finite() && baseline > 0.0) {
        return Err(Error::param("baseline", format!("{baseline} m must be a finite number > 0")));
    }
    Ok(image
        .data
        .iter()
        .map(|&d| if d == 0 { f32::NAN } else { (fx * baseline / (d as f64 / 256.0)) as f32 })
        .collect())
}

/// Why a depth scale looks wrong for `metres` (a frame's depths after
/// scaling): no valid depth, or a median outside 5 cm … 50 m, the range of
/// every depth camera and stereo rig. `None` when it looks right.
pub fn scale_warning(metres: &[f32]) -> Option<String> {
    let mut valid: Vec<f32> = metres.iter().copied().filter(|z| z.is_finite() && *z > 0.0).collect();
    if valid.is_empty() {
        return Some("no pixel has a valid depth".into());
    }
    let mid = valid.len() / 2;
    let median = *valid.select_nth_unstable_by(mid, f32::total_cmp).1;
    (!(0.05..=50.0).contains(&median)).then(|| format!("the median depth is {median} m, outside 0.05 … 50 m"))
}
