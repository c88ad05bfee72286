//! The JSON summary of one detection (`--json`).
use crate::detector::Detection;
use crate::error::Result;
use crate::params::Params;
use std::path::Path;

#[derive(Debug, serde::Serialize, serde::Deserialize, PartialEq)]
/// The JSON summary of one detection (`--json`).
pub struct Report {
    /// The input file, or the bag and stamp.
    pub input: String,
    /// The backend's name.
    pub backend: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Valid points.
    pub valid: usize,
    /// Points marked as obstacles.
    pub obstacles: usize,
    /// The paper's Eq. (7) work: Σ w(p)·h(p) over valid points.
    pub np: u64,
    /// The detection alone, without file I/O, the orientation included.
    pub ms: f64,
    /// The floor estimate's share of `ms`, and the rotation's where it is a
    /// pass of its own (cpu-full and cpu rotate in their grid's first pass).
    pub level_ms: f64,
    /// `{"source": "auto"|"given"|"camera", "down": [x, y, z], "pitch_deg",
    /// "roll_deg", "plane": {"inliers", "height_m"} or null, "note"}`.
    pub level: serde_json::Value,
    /// Valid points per millisecond of `ms` (the paper's throughput unit).
    pub points_per_ms: f64,
    /// H_T, metres.
    pub ht: f64,
    /// H_max, metres.
    pub hmax: f64,
    /// θ_T, degrees.
    pub theta_deg: f64,
    /// The focal the windows were sized with, pixels.
    pub focal: f64,
    /// The sensor model the input was read with: "camera" or "lidar".
    #[serde(default)]
    pub sensor: String,
    /// The axes of the input's points: "optical" or "rep103".
    #[serde(default)]
    pub axes: String,
}

impl Report {
    /// The report of detection `d` of `input` with `params`.
    pub fn new(input: &str, d: &Detection, params: &Params) -> Self {
        Report {
            input: input.to_string(),
            backend: d.backend.name().to_string(),
            width: d.mask.width,
            height: d.mask.height,
            valid: d.valid,
            obstacles: d.mask.count(),
            np: d.np,
            ms: d.ms,
            level_ms: d.level.ms,
            level: d.level.json(),
            points_per_ms: d.points_per_ms(),
            ht: params.ht,
            hmax: params.hmax,
            theta_deg: params.theta_deg,
            focal: params.focal,
            sensor: "camera".into(),
            axes: "optical".into(),
        }
    }

    /// The sensor model and axes of the input.
    pub fn with_model(mut self, model: super::lidar::Model) -> Self {
        self.sensor = model.sensor.name().into();
        self.axes = model.axes.name().into();
        self
    }

    /// Writes it as pretty JSON (atomically).
    pub fn write(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).expect("a report always serializes");
        super::atomic::write(path, (text + "\n").as_bytes())
    }
}
