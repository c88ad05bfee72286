//! The per-frame orientation file of sequences (`--orientations FILE`):
//! one frame a line, `#` starts a comment, fields separated by spaces,
//! tabs or commas:
//!
//! ```text
//! # key            gravity in the camera frame (any length)
//! frame_0001       0.0  0.72  0.69
//! # key            camera orientation as a quaternion x y z w (ROS order),
//! #                camera optical frame → a world frame whose z points up
//! 1305031102.1753  -0.61 0.35 -0.35 0.61
//! ```
//!
//! A key is a frame's file stem, or a time stamp in seconds: a frame whose
//! stem is a number and matches no key exactly takes the nearest stamp
//! within [`STAMP_TOLERANCE_S`].
use crate::error::{Error, Result};
use crate::level::Down;
use std::path::Path;

/// How far a frame's stamp may be from the nearest line's.
pub const STAMP_TOLERANCE_S: f64 = 0.05;

#[derive(Clone, Debug, Default)]
/// Per-frame down vectors from a file, looked up by frame stem or stamp.
pub struct Orientations {
    entries: Vec<(String, Down)>,
    /// Entries whose key is a number, sorted by it.
    stamps: Vec<(f64, Down)>,
}

impl Orientations {
    /// Reads and checks every line of `path`.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&path.display().to_string(), &text)
    }

    /// Parses the text of an orientation file named `what` (for errors).
    pub fn parse(what: &str, text: &str) -> Result<Self> {
        let mut out = Orientations::default();
        for (n, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let bad = |m: String| Error::format(format!("{what}:{}", n + 1), m);
            let fields: Vec<&str> =
                line.split(|c: char| c.is_whitespace() || c == ',').filter(|f| !f.is_empty()).collect();
            let key = fields[0].to_string();
            let values = fields[1..]
                .iter()
                .map(|f| f.parse::<f64>().map_err(|_| bad(format!("{f:?} is not a number"))))
                .collect::<Result<Vec<f64>>>()?;
            let down = match values[..] {
                [x, y, z] => Down::new(x, y, z),
                [x, y, z, w] => Down::from_quaternion(x, y, z, w),
                _ => {
                    return Err(bad(format!(
                        "{} values after the key {key:?}: 3 (a down vector) or 4 (a quaternion x y z w)",
                        values.len()
                    )))
                }
            }
            .map_err(|e| bad(e.to_string()))?;
            if out.entries.iter().any(|(k, _)| *k == key) {
                return Err(bad(format!("the key {key:?} appears twice")));
            }
            if let Ok(t) = key.parse::<f64>().map_err(drop).and_then(|t| if t.is_finite() { Ok(t) } else { Err(()) }) {
                out.stamps.push((t, down));
            }
            out.entries.push((key, down));
        }
        if out.entries.is_empty() {
            return Err(Error::format(what, "no orientation lines"));
        }
        out.stamps.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(out)
    }

    /// The orientation of the frame with this stem, if the file has one.
    pub fn lookup(&self, stem: &str) -> Option<Down> {
        if let Some((_, d)) = self.entries.iter().find(|(k, _)| k == stem) {
            return Some(*d);
        }
        let t: f64 = stem.parse().ok().filter(|t: &f64| t.is_finite())?;
        self.stamps
            .iter()
            .map(|(s, d)| ((s - t).abs(), *d))
            .filter(|(gap, _)| *gap <= STAMP_TOLERANCE_S)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, d)| d)
    }

    /// Frames listed.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether no frame is listed.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}
