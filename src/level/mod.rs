//! The level frame (docs/method.md, "The level frame"; the paper's option
//! 4): heights measured along gravity instead of the camera's y axis.
//!
//! A [`Down`] vector (gravity in the camera frame) gives a [`Rotation`],
//! built in f64 and rounded to f32 once, so every backend rotates a point by
//! the same nine f32 numbers in the same order. Where the down vector comes
//! from is a [`Level`]: given, estimated from the floor ([`floor`]), or
//! none (the camera frame, the paper's option 1).
pub mod floor;

use crate::cloud::Cloud;
use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};

/// Gravity's direction in the camera frame (x right, y down, z forward),
/// unit length. A level camera has `(0, 1, 0)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Down(Vector3<f64>);

impl Down {
    /// The level camera's down vector, `(0, 1, 0)`.
    pub const LEVEL: Down = Down(Vector3::new(0.0, 1.0, 0.0));

    /// Gravity's direction in the camera frame; any finite non-zero length.
    pub fn new(x: f64, y: f64, z: f64) -> Result<Self> {
        let v = Vector3::new(x, y, z);
        let n = v.norm();
        if !(v.iter().all(|c| c.is_finite()) && n.is_finite() && n > 0.0) {
            return Err(Error::param("down", format!("({x}, {y}, {z}) must be a finite, non-zero vector")));
        }
        Ok(Down(v / n))
    }

    /// A fixed mount pitched nose-down by `pitch_deg` and rolled by
    /// `roll_deg` (its right side lower for positive roll):
    /// `d = (sin β cos α, cos β cos α, sin α)`.
    pub fn from_pitch_roll(pitch_deg: f64, roll_deg: f64) -> Result<Self> {
        for (name, v) in [("pitch", pitch_deg), ("roll", roll_deg)] {
            if !v.is_finite() {
                return Err(Error::param(name, format!("{v}° is not a finite number")));
            }
        }
        let (a, b) = (pitch_deg.to_radians(), roll_deg.to_radians());
        Down::new(b.sin() * a.cos(), b.cos() * a.cos(), a.sin())
    }

    /// An accelerometer's reading at rest, in the camera frame: it measures
    /// the upward reaction, so gravity points the other way.
    pub fn from_accel(x: f64, y: f64, z: f64) -> Result<Self> {
        Down::new(-x, -y, -z)
            .map_err(|_| Error::param("accel", format!("({x}, {y}, {z}) must be a finite, non-zero acceleration")))
    }

    /// The camera's orientation as a unit quaternion `(x, y, z, w)` that
    /// turns camera-frame vectors into a world frame whose z axis points up
    /// (ROS: the transform world → camera optical frame, REP 103 world).
    /// Gravity in the camera frame is then `Rᵀ (0, 0, −1)`.
    pub fn from_quaternion(x: f64, y: f64, z: f64, w: f64) -> Result<Self> {
        let n = (x * x + y * y + z * z + w * w).sqrt();
        if !(n.is_finite() && n > 0.0) {
            return Err(Error::param("quaternion", format!("({x}, {y}, {z}, {w}) must be finite and non-zero")));
        }
        let (x, y, z, w) = (x / n, y / n, z / n, w / n);
        // Row 2 of the rotation matrix, negated.
        Down::new(-2.0 * (x * z - w * y), -2.0 * (y * z + w * x), -(1.0 - 2.0 * (x * x + y * y)))
    }

    /// The unit vector, camera frame.
    pub fn vector(&self) -> [f64; 3] {
        [self.0.x, self.0.y, self.0.z]
    }

    /// Nose-down pitch α in degrees: `asin(d_z)`.
    pub fn pitch_deg(&self) -> f64 {
        self.0.z.clamp(-1.0, 1.0).asin().to_degrees()
    }

    /// Roll β in degrees (right side lower when positive): `atan2(d_x, d_y)`.
    pub fn roll_deg(&self) -> f64 {
        self.0.x.atan2(self.0.y).to_degrees()
    }

    /// The angle between this down vector and the camera's y axis: how far
    /// the camera frame is from level.
    pub fn tilt_deg(&self) -> f64 {
        self.0.y.clamp(-1.0, 1.0).acos().to_degrees()
    }

    /// The shortest rotation taking this vector to `(0, 1, 0)`, in f64,
    /// each entry then rounded to f32 (`R = I + [k]× + [k]×² / (1 + n_y)`,
    /// `k = n × (0, 1, 0)`; `diag(1, −1, −1)` for an upside-down camera).
    pub fn rotation(&self) -> Rotation {
        let n = self.0;
        let m = if 1.0 + n.y < 1e-9 {
            Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
        } else {
            let k = Vector3::new(-n.z, 0.0, n.x);
            let kx = k.cross_matrix();
            Matrix3::identity() + kx + kx * kx / (1.0 + n.y)
        };
        Rotation(std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)] as f32)))
    }
}

/// The camera → level rotation as every backend applies it: nine f32.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rotation(pub [[f32; 3]; 3]);

impl Rotation {
    /// No rotation (the camera frame).
    pub const IDENTITY: Rotation = Rotation([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);

    /// The level coordinates of a camera-frame point: each row as
    /// `(R0·x + R1·y) + R2·z`, one f32 rounding per operation, no fused
    /// multiply-add (Rust never fuses plain `*` and `+`).
    #[inline(always)]
    pub fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        let r = &self.0;
        std::array::from_fn(|i| (r[i][0] * p[0] + r[i][1] * p[1]) + r[i][2] * p[2])
    }

    /// Rows as f64, for host-side geometry (outputs, pictures).
    pub fn to_f64(&self) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.0[r][c] as f64)
    }

    /// The rotation as a unit quaternion `(w, x, y, z)` (PCD `VIEWPOINT`).
    pub fn quaternion(&self) -> [f64; 4] {
        let m = self.to_f64();
        let rot = nalgebra::Rotation3::from_matrix(&m);
        let q = nalgebra::UnitQuaternion::from_rotation_matrix(&rot);
        [q.w, q.i, q.j, q.k]
    }
}

/// Writes the level coordinates of `cloud` into `out` (same size): NaN in
/// all three where the camera-frame point is invalid, since validity is
/// decided before rotating. `out` keeps its buffers from frame to frame.
pub fn rotate_into(cloud: &Cloud, r: &Rotation, out: &mut Cloud) -> Result<()> {
    shape_like(cloud, out)?;
    // Blocks of points in parallel: every frame of the level frame pays
    // for this. A fixed size, not rows: an unorganized scan is one row.
    // Plain slices and no branch per point, so the loop is vectorized.
    use rayon::prelude::*;
    let block = 1 << 14;
    let scanner = cloud.is_scanner();
    let n = cloud.len();
    let (cx, cy, cz) = (&cloud.x[..n], &cloud.y[..n], &cloud.z[..n]);
    out.x[..n]
        .par_chunks_mut(block)
        .zip(out.y[..n].par_chunks_mut(block))
        .zip(out.z[..n].par_chunks_mut(block))
        .zip(cx.par_chunks(block).zip(cy.par_chunks(block)).zip(cz.par_chunks(block)))
        .for_each(|(((x, y), z), ((px, py), pz))| {
            for j in 0..x.len() {
                let p = [px[j], py[j], pz[j]];
                let q = r.apply(p);
                let valid = crate::cloud::is_valid_for(scanner, p[0], p[1], p[2]);
                (x[j], y[j], z[j]) = if valid { (q[0], q[1], q[2]) } else { (f32::NAN, f32::NAN, f32::NAN) };
            }
        });
    Ok(())
}

/// `out` made the size of `cloud` (new buffers, NaN, only if it is not),
/// for a rotation to write every point of.
pub(crate) fn shape_like(cloud: &Cloud, out: &mut Cloud) -> Result<()> {
    if out.width() != cloud.width() || out.height() != cloud.height() || out.len() != cloud.len() {
        let n = cloud.len();
        let nan = || crate::cloud::try_filled(n, f32::NAN, "level-frame cloud");
        *out = Cloud::new_unchecked(cloud.width(), cloud.height(), nan()?, nan()?, nan()?);
    }
    Ok(())
}

/// Where a frame's orientation comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Level {
    /// No rotation: heights along the camera's y axis (option 1, the
    /// paper's results).
    #[default]
    Camera,
    /// A known down vector (a fixed mount, an IMU).
    Given(Down),
    /// Estimate the floor plane ([`floor::estimate`]); a frame without one
    /// takes the detector's last good estimate, else the camera frame.
    Auto,
}

/// How the orientation of a detection was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// The floor estimate of the frame itself.
    Auto,
    /// A down vector given by the caller (`--down`, IMU).
    Given,
    /// None: heights along the camera's y axis.
    Camera,
}

/// What orientation a detection used, for outputs and callers.
#[derive(Clone, Debug, PartialEq)]
pub struct Used {
    /// How it was obtained.
    pub source: Source,
    /// The down vector the rotation was built from (`(0, 1, 0)` in the
    /// camera frame).
    pub down: Down,
    /// Camera frame → level frame.
    pub rotation: Rotation,
    /// The floor plane this frame's estimate found (`Level::Auto`).
    pub plane: Option<floor::Plane>,
    /// Why the estimate was not used, when it was not (one line).
    pub note: Option<String>,
    /// Time of the floor estimate and of the rotation where it is a pass
    /// of its own, milliseconds (cpu-full and cpu rotate in their grid's
    /// first pass: that time is in the detection's alone).
    pub ms: f64,
}

impl Used {
    /// The camera frame: no rotation.
    pub fn camera() -> Used {
        Used {
            source: Source::Camera,
            down: Down::LEVEL,
            rotation: Rotation::IDENTITY,
            plane: None,
            note: None,
            ms: 0.0,
        }
    }

    /// Whether heights were measured in the camera frame.
    pub fn is_camera(&self) -> bool {
        self.source == Source::Camera
    }

    /// The JSON object of reports: `source`, `down`, `pitch_deg`,
    /// `roll_deg`, `plane` ({inliers, height_m} or null).
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "source": self.source,
            "down": self.down.vector(),
            "pitch_deg": self.down.pitch_deg(),
            "roll_deg": self.down.roll_deg(),
            "plane": self.plane.as_ref().map(|p| serde_json::json!({"inliers": p.inliers, "height_m": p.height_m})),
            "note": self.note,
        })
    }
}
