//! Pictures of masks: overlays on a depth or RGB image, and the paper's
//! Fig. 10/11 comparison (blue: found by both; red: only by the reference).
use crate::cloud::Cloud;
use crate::error::{Error, Result};
use crate::method::Mask;

/// 8-bit RGB, row-major, three bytes a pixel.
#[derive(Clone, Debug, PartialEq)]
pub struct Rgb {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Row-major r, g, b bytes.
    pub data: Vec<u8>,
}

/// An obstacle pixel of the overlay.
pub const OBSTACLE: [u8; 3] = [255, 0, 0];
/// Marked by both masks of a comparison.
pub const BOTH: [u8; 3] = [0, 64, 255];
/// Marked only by the reference mask.
pub const ONLY_REFERENCE: [u8; 3] = [255, 0, 0];
/// Never expected for projected policies against `full` (mask ⊆ full).
pub const ONLY_CANDIDATE: [u8; 3] = [255, 255, 0];
/// Camera frame against level frame ([`Rgb::frames`]).
pub const IN_BOTH_FRAMES: [u8; 3] = [200, 0, 200];
/// Marked only in the camera frame.
pub const CAMERA_FRAME_ONLY: [u8; 3] = [255, 150, 0];
/// Marked only in the level frame.
pub const LEVEL_FRAME_ONLY: [u8; 3] = [0, 200, 255];
/// Share of a mark's colour in a marked pixel; the rest is the picture
/// underneath, so its shapes stay visible.
const MARK_ALPHA: u16 = 70;

impl Rgb {
    /// Depth as gray: near is bright, invalid is black.
    pub fn from_depth(cloud: &Cloud) -> Rgb {
        let valid = |i: &usize| cloud.is_valid(*i);
        let (lo, hi) = (0..cloud.len())
            .filter(valid)
            .fold((f32::MAX, f32::MIN), |(lo, hi), i| (lo.min(cloud.z[i]), hi.max(cloud.z[i])));
        let span = if hi > lo { hi - lo } else { 1.0 };
        let data = (0..cloud.len())
            .flat_map(|i| {
                let g = if cloud.is_valid(i) { (235.0 - 200.0 * ((cloud.z[i] - lo) / span)) as u8 } else { 0 };
                [g; 3]
            })
            .collect();
        Rgb { width: cloud.width(), height: cloud.height(), data }
    }

    fn check_size(&self, mask: &Mask) -> Result<()> {
        if (self.width, self.height) != (mask.width, mask.height) {
            return Err(Error::format(
                "overlay",
                format!("the image is {}×{}, the mask {}×{}", self.width, self.height, mask.width, mask.height),
            ));
        }
        Ok(())
    }

    fn paint(&self, mut color: impl FnMut(usize) -> Option<[u8; 3]>) -> Rgb {
        let mut out = self.clone();
        for (i, px) in out.data.chunks_exact_mut(3).enumerate() {
            match color(i) {
                Some(c) => {
                    for (v, c) in px.iter_mut().zip(c) {
                        *v = ((c as u16 * MARK_ALPHA + *v as u16 * (100 - MARK_ALPHA)) / 100) as u8;
                    }
                }
                // Dimmed, so that the marks stand out.
                None => px.iter_mut().for_each(|v| *v = (*v as u16 * 3 / 5) as u8),
            }
        }
        out
    }

    /// Obstacles in red over this image, translucent.
    pub fn overlay(&self, mask: &Mask) -> Result<Rgb> {
        self.check_size(mask)?;
        Ok(self.paint(|i| (mask.data[i] != 0).then_some(OBSTACLE)))
    }

    /// The Fig. 10/11 picture of `candidate` against `reference`.
    pub fn compare(&self, candidate: &Mask, reference: &Mask) -> Result<Rgb> {
        self.check_size(candidate)?;
        self.check_size(reference)?;
        Ok(self.paint(|i| match (candidate.data[i] != 0, reference.data[i] != 0) {
            (true, true) => Some(BOTH),
            (false, true) => Some(ONLY_REFERENCE),
            (true, false) => Some(ONLY_CANDIDATE),
            (false, false) => None,
        }))
    }

    /// The camera-frame mask against the level-frame one: obstacles in both
    /// frames, in the camera frame only (what the tilt wrongly marked), in
    /// the level frame only.
    pub fn frames(&self, camera: &Mask, level: &Mask) -> Result<Rgb> {
        self.check_size(camera)?;
        self.check_size(level)?;
        Ok(self.paint(|i| match (camera.data[i] != 0, level.data[i] != 0) {
            (true, true) => Some(IN_BOTH_FRAMES),
            (true, false) => Some(CAMERA_FRAME_ONLY),
            (false, true) => Some(LEVEL_FRAME_ONLY),
            (false, false) => None,
        }))
    }

    /// Each labelled pixel (label ≠ 0) in its label's colour, translucent.
    pub fn paint_labels(&self, labels: &[u32], colour: impl Fn(u32) -> [u8; 3]) -> Result<Rgb> {
        if labels.len() != self.data.len() / 3 {
            return Err(Error::format(
                "overlay",
                format!("{} labels for a {}×{} image", labels.len(), self.width, self.height),
            ));
        }
        Ok(self.paint(|i| (labels[i] != 0).then(|| colour(labels[i]))))
    }
}
