//! `Sensor`: a detector for one camera and image size, fed raw frames as
//! robot code receives them (a depth image, or x/y/z arrays), reusing its
//! buffers from frame to frame. The C API is a thin layer over it.
use crate::backend::Backend;
use crate::cloud::{pixel_count, try_filled, Cloud, Pinhole};
use crate::detector::{Detection, Detector};
use crate::error::{Error, Result};
use crate::io::depth;
use crate::params::Params;

/// Organized x/y/z input, row-major.
#[derive(Clone, Copy, Debug)]
pub enum Points<'a> {
    /// Three arrays of one value a pixel.
    Separate {
        /// x of every pixel.
        x: &'a [f32],
        /// y of every pixel.
        y: &'a [f32],
        /// z of every pixel.
        z: &'a [f32],
    },
    /// One array, `stride` floats a pixel, x y z first (stride 3 for xyz,
    /// 4 for xyzw or PCL's padded PointXYZ, 8 for PointXYZRGBA-like layouts).
    Interleaved {
        /// The floats, pixel after pixel.
        xyz: &'a [f32],
        /// Floats a pixel.
        stride: usize,
    },
}

/// A detector bound to one camera and image size: depth images or points in, masks out.
pub struct Sensor {
    detector: Detector,
    camera: Option<Pinhole>,
    width: u32,
    height: u32,
    depth_m: Vec<f32>,
    cloud: Cloud,
}

impl Sensor {
    /// A detector for `width × height` frames; depth input needs `camera`.
    pub fn new(backend: Backend, params: Params, camera: Option<Pinhole>, width: u32, height: u32) -> Result<Self> {
        let n = pixel_count(width, height)?;
        let nan = || try_filled(n, f32::NAN, "sensor buffers");
        let cloud = Cloud::new(width, height, nan()?, nan()?, nan()?)?;
        let depth_m = try_filled(n, 0.0, "sensor buffers")?;
        let detector = Detector::new(backend, params)?;
        Ok(Sensor { detector, camera, width, height, depth_m, cloud })
    }

    /// Image columns.
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Image rows.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// The detector it runs.
    pub fn detector(&mut self) -> &mut Detector {
        &mut self.detector
    }

    /// The cloud of the last frame (its buffer is reused by the next).
    pub fn cloud(&self) -> &Cloud {
        &self.cloud
    }

    /// The last frame's points in the level frame, if it was detected in it
    /// ([`Detector::level_cloud`]).
    pub fn level_cloud(&self) -> Option<&Cloud> {
        self.detector.level_cloud()
    }

    /// The orientation of the next frames ([`Detector::set_level`]): set
    /// it before each frame for a moving robot (an IMU's down vector).
    pub fn set_level(&mut self, level: crate::level::Level) -> Result<()> {
        self.detector.set_level(level)
    }

    fn check(&self, what: &str, len: usize) -> Result<()> {
        let n = self.cloud.len();
        if len == n {
            Ok(())
        } else {
            Err(Error::format(
                what,
                format!("{len} values, but this detector's {}×{} frames need {n}", self.width, self.height),
            ))
        }
    }

    fn camera(&self) -> Result<Pinhole> {
        self.camera.ok_or_else(|| Error::param("camera", "depth input needs the camera intrinsics fx fy cx cy"))
    }

    /// A 16-bit depth image, `scale` raw values per metre (1000 = mm); 0 = invalid.
    pub fn detect_depth_u16(&mut self, depth: &[u16], scale: f64) -> Result<Detection> {
        self.check("depth image", depth.len())?;
        depth::check_scale(scale)?;
        let camera = self.camera()?;
        for (m, &raw) in self.depth_m.iter_mut().zip(depth) {
            *m = depth::metres(raw, scale);
        }
        self.cloud.fill_from_depth(&self.depth_m, &camera)?;
        self.detector.detect(&self.cloud)
    }

    /// A 16-bit depth image whose rows start every `step` bytes (ROS
    /// `Image.step`: padding allowed), native byte order, as raw bytes (no
    /// alignment needed).
    pub fn detect_depth_u16_rows(&mut self, data: &[u8], step: usize, scale: f64) -> Result<Detection> {
        depth::check_scale(scale)?;
        self.detect_rows(data, step, 2, |b| depth::metres(u16::from_ne_bytes([b[0], b[1]]), scale))
    }

    /// As [`Sensor::detect_depth_u16_rows`] for float32 metres.
    pub fn detect_depth_rows(&mut self, data: &[u8], step: usize) -> Result<Detection> {
        self.detect_rows(data, step, 4, |b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
    }

    /// A strided image of `bytes`-byte pixels, each `metres` of its bytes.
    fn detect_rows(
        &mut self,
        data: &[u8],
        step: usize,
        bytes: usize,
        metres: impl Fn(&[u8]) -> f32,
    ) -> Result<Detection> {
        let camera = self.camera()?;
        let w = self.width as usize;
        for (v, row) in self.rows(data, step, bytes)?.enumerate() {
            for (m, b) in self.depth_m[v * w..(v + 1) * w].iter_mut().zip(row.chunks_exact(bytes)) {
                *m = metres(b);
            }
        }
        self.cloud.fill_from_depth(&self.depth_m, &camera)?;
        self.detector.detect(&self.cloud)
    }

    /// The rows of a strided image of `bytes`-byte pixels, checked.
    fn rows<'d>(
        &self,
        data: &'d [u8],
        step: usize,
        bytes: usize,
    ) -> Result<std::iter::Take<std::slice::Chunks<'d, u8>>> {
        let row = self.width as usize * bytes;
        if step < row {
            return Err(Error::param("step", format!("{step} bytes a row: a {}-pixel row needs {row}", self.width)));
        }
        let h = self.height as usize;
        let need = step.checked_mul(h - 1).and_then(|b| b.checked_add(row));
        if need.is_none_or(|need| data.len() < need) {
            return Err(Error::format(
                "depth image",
                format!(
                    "{} bytes, {}×{} rows of step {step} need {}",
                    data.len(),
                    self.width,
                    self.height,
                    need.unwrap_or(usize::MAX)
                ),
            ));
        }
        // Each chunk is one row and its padding (the last may lack padding).
        Ok(data.chunks(step).take(h))
    }

    /// Runs `f` on this sensor's threads ([`Detector::install`]).
    pub fn install<T: Send>(&self, f: impl FnOnce() -> T + Send) -> T {
        self.detector.install(f)
    }

    /// Bounds the threads of this sensor's detections ([`Detector::set_threads`]).
    pub fn set_threads(&mut self, n: usize) -> Result<()> {
        self.detector.set_threads(n)
    }

    /// A depth image in metres; 0, negative or non-finite = invalid.
    pub fn detect_depth(&mut self, depth_m: &[f32]) -> Result<Detection> {
        self.check("depth image", depth_m.len())?;
        let camera = self.camera()?;
        self.cloud.fill_from_depth(depth_m, &camera)?;
        self.detector.detect(&self.cloud)
    }

    /// An organized cloud; a point is valid iff finite with z > 0.
    pub fn detect_points(&mut self, points: Points) -> Result<Detection> {
        let n = self.cloud.len();
        match points {
            Points::Separate { x, y, z } => {
                for (name, v) in [("x", x), ("y", y), ("z", z)] {
                    self.check(name, v.len())?;
                }
                self.cloud.x.copy_from_slice(x);
                self.cloud.y.copy_from_slice(y);
                self.cloud.z.copy_from_slice(z);
            }
            Points::Interleaved { xyz, stride } => {
                if stride < 3 {
                    return Err(Error::param("stride", format!("{stride} floats a point: at least 3 (x y z)")));
                }
                let need = (n - 1).checked_mul(stride).and_then(|v| v.checked_add(3));
                if need.is_none_or(|need| xyz.len() < need) {
                    return Err(Error::format(
                        "points",
                        format!(
                            "{} floats, but {} points of stride {stride} need at least {}",
                            xyz.len(),
                            n,
                            need.map_or("more than addressable".into(), |v| v.to_string())
                        ),
                    ));
                }
                for i in 0..n {
                    let p = &xyz[i * stride..i * stride + 3];
                    (self.cloud.x[i], self.cloud.y[i], self.cloud.z[i]) = (p[0], p[1], p[2]);
                }
            }
        }
        self.detector.detect(&self.cloud)
    }
}
