//! Scanners that see all around (docs/method.md, "Scanners that see all around"): the KITTI
//! velodyne `.bin` reader, the exact conversion from ROS body axes
//! (REP 103: x forward, y left, z up) to the camera axes every backend
//! takes (x right, y down, z forward), and how an input's sensor model is
//! decided.
use crate::cloud::Cloud;
use crate::error::{Error, Result};
use std::path::Path;

/// The sensor model of an input: a camera (valid iff z > 0, pinhole
/// windows) or a LiDAR (valid by range, the full definition only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SensorKind {
    #[default]
    /// A camera (pinhole or stereo): valid where z > 0.
    Camera,
    /// A scanner that sees all around: valid by range.
    Lidar,
}

impl SensorKind {
    /// Its name on the command line and in the JSON report.
    pub fn name(self) -> &'static str {
        match self {
            SensorKind::Camera => "camera",
            SensorKind::Lidar => "lidar",
        }
    }
}

/// The axes of an input's points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axes {
    /// x right, y down, z forward: a camera's optical frame.
    #[default]
    Optical,
    /// ROS body axes: x forward, y left, z up.
    Rep103,
}

impl Axes {
    /// Its name on the command line and in the JSON report.
    pub fn name(self) -> &'static str {
        match self {
            Axes::Optical => "optical",
            Axes::Rep103 => "rep103",
        }
    }
}

/// What an input was read as.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Model {
    /// Camera or scanner.
    pub sensor: SensorKind,
    /// The axes the input was given in.
    pub axes: Axes,
}

/// What the flags say (`None`: decided from the input).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Wanted {
    /// `--sensor`, or detected from the input.
    pub sensor: Option<SensorKind>,
    /// `--axes`, or the sensor's default.
    pub axes: Option<Axes>,
}

/// A share of points at or behind z = 0 (in the file's axes) above which an
/// unorganized cloud surrounds its sensor: a camera's cloud has none (its
/// points are valid only in front), a LiDAR's floor alone is below z = 0
/// in REP 103 and half its points are behind it in optical axes.
const SURROUNDS: f64 = 0.1;

/// Decides the model of a cloud read from a file: the flags, else a LiDAR
/// when `ring` is among its fields or its points surround the origin.
pub fn decide(cloud: &Cloud, has_ring: bool, wanted: Wanted) -> Model {
    let sensor =
        wanted.sensor.unwrap_or_else(
            || {
                if has_ring || surrounds(cloud) {
                    SensorKind::Lidar
                } else {
                    SensorKind::Camera
                }
            },
        );
    let axes = wanted.axes.unwrap_or(match sensor {
        SensorKind::Lidar => Axes::Rep103,
        SensorKind::Camera => Axes::Optical,
    });
    Model { sensor, axes }
}

fn surrounds(cloud: &Cloud) -> bool {
    if cloud.is_organized() {
        return false; // an image: a camera's, unless --sensor says otherwise
    }
    let finite = (0..cloud.len()).filter(|&i| cloud.point(i).iter().all(|v| v.is_finite()));
    let (mut all, mut behind) = (0usize, 0usize);
    for i in finite {
        all += 1;
        behind += (cloud.z[i] <= 0.0) as usize;
    }
    all > 0 && behind as f64 >= SURROUNDS * all as f64
}

/// The cloud in camera axes with the model's validity rule.
pub fn apply(cloud: Cloud, model: Model) -> Cloud {
    let cloud = match model.axes {
        Axes::Rep103 => rep103_to_camera(cloud),
        Axes::Optical => cloud,
    };
    match model.sensor {
        SensorKind::Lidar => cloud.into_scanner(),
        SensorKind::Camera => cloud,
    }
}

/// REP 103 to camera axes, exactly (negation and moves only):
/// `x_c = −y`, `y_c = −z`, `z_c = x`.
pub fn rep103_to_camera(mut cloud: Cloud) -> Cloud {
    let x = std::mem::take(&mut cloud.x);
    let y = std::mem::take(&mut cloud.y);
    let z = std::mem::take(&mut cloud.z);
    cloud.x = y.into_iter().map(|v| -v).collect();
    cloud.y = z.into_iter().map(|v| -v).collect();
    cloud.z = x;
    cloud
}

/// A KITTI velodyne scan: float32 x y z reflectance per point, little
/// endian, REP 103 axes, unorganized (the points as the file holds them).
pub fn read_kitti_bin(path: &Path) -> Result<Cloud> {
    let bytes = super::read_file(path)?;
    parse_kitti_bin(&path.display().to_string(), &bytes)
}

/// A KITTI velodyne scan (x, y, z, reflectance as little-endian f32) from its bytes; `name` for errors.
pub fn parse_kitti_bin(name: &str, bytes: &[u8]) -> Result<Cloud> {
    if bytes.len() % 16 != 0 {
        return Err(Error::format(
            name,
            format!("{} bytes: a KITTI scan is 16 bytes a point (float32 x y z reflectance)", bytes.len()),
        ));
    }
    let n = bytes.len() / 16;
    if n == 0 {
        return Ok(Cloud::empty());
    }
    if n > crate::cloud::MAX_PIXELS {
        return Err(Error::format(
            name,
            format!("{n} points is more than obsdet takes ({})", crate::cloud::MAX_PIXELS),
        ));
    }
    let f = |p: &[u8], k: usize| f32::from_le_bytes([p[4 * k], p[4 * k + 1], p[4 * k + 2], p[4 * k + 3]]);
    let (mut x, mut y, mut z) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
    for p in bytes.chunks_exact(16) {
        x.push(f(p, 0));
        y.push(f(p, 1));
        z.push(f(p, 2));
    }
    Ok(Cloud::new(n as u32, 1, x, y, z)?.into_unorganized())
}

/// Per-point labels (`--labels-bin`): one little-endian `u32` per input
/// point, in input order: 0 ground (valid, not an obstacle), 1 obstacle,
/// 2 invalid.
pub fn labels(cloud: &Cloud, mask: &crate::Mask) -> Vec<u32> {
    (0..cloud.len())
        .map(|i| match (cloud.is_valid(i), mask.data[i] != 0) {
            (false, _) => 2,
            (true, true) => 1,
            (true, false) => 0,
        })
        .collect()
}

/// Writes one little-endian u32 label a point (0 ground, 1 obstacle, 2 invalid).
pub fn write_labels(path: &Path, labels: &[u32]) -> Result<()> {
    let bytes: Vec<u8> = labels.iter().flat_map(|l| l.to_le_bytes()).collect();
    super::atomic::write(path, &bytes)
}

/// Reads a label file `write_labels` wrote (or SemanticKITTI's).
pub fn read_labels(path: &Path) -> Result<Vec<u32>> {
    let bytes = super::read_file(path)?;
    if bytes.len() % 4 != 0 {
        return Err(Error::format(path.display().to_string(), "a label file is 4 bytes a point"));
    }
    Ok(bytes.chunks_exact(4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect())
}
