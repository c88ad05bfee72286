//! What a robot consumes, from a mask: objects (connected components on
//! the range image), a laser scan and an occupancy grid, in the level frame
//! when the detection had an orientation and in the camera frame otherwise.
//! [`Extractor`] keeps its buffers, so a stream of frames allocates nothing
//! once the first frame of a size is done.
pub mod grid;
pub mod objects;
pub mod scan;

use crate::cloud::Cloud;
use crate::detector::Detection;
use crate::error::{Error, Result};
use crate::level::{Rotation, Source};
use crate::method::Mask;

pub use grid::{Grid, GridOptions};
pub use objects::{Object, ObjectOptions};
pub use scan::{Scan, ScanOptions};

/// The frame the outputs are given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Frame {
    /// Gravity-aligned: x right, y down (along gravity), z forward.
    Level,
    /// The camera's own axes: x right, y down, z forward.
    Camera,
}

/// A detection's points as the outputs see them.
pub struct Scene<'a> {
    /// The points, in the frame of the detection.
    pub cloud: &'a Cloud,
    /// Their obstacle mask.
    pub mask: &'a Mask,
    /// The frame the points are in.
    pub frame: Frame,
    rotation: Rotation,
    /// The floor's y in this frame (y points down): the camera's height
    /// above it, when known.
    pub floor_y: Option<f64>,
    /// H_T: points this close above the floor are the halo the definition
    /// marks at an object's foot.
    pub ht: f64,
    /// The detector's level-frame points of this frame, when given.
    level_cloud: Option<&'a Cloud>,
}

impl<'a> Scene<'a> {
    /// The scene of `detection` on `cloud`. The floor is the detection's
    /// estimate (`Level::Auto`), else `camera_height` when given (metres
    /// above the floor, for a given orientation).
    pub fn new(cloud: &'a Cloud, detection: &'a Detection, ht: f64, camera_height: Option<f64>) -> Result<Self> {
        if (cloud.width(), cloud.height()) != (detection.mask.width, detection.mask.height) {
            return Err(Error::format(
                "obstacles",
                format!(
                    "the cloud is {}×{}, the mask {}×{}",
                    cloud.width(),
                    cloud.height(),
                    detection.mask.width,
                    detection.mask.height
                ),
            ));
        }
        if let Some(h) = camera_height.filter(|h| !(h.is_finite() && *h > 0.0)) {
            return Err(Error::param("camera_height", format!("{h} m must be a finite number > 0")));
        }
        let level = &detection.level;
        let frame = if level.source == Source::Camera { Frame::Camera } else { Frame::Level };
        let floor_y = match frame {
            Frame::Level => level.plane.map(|p| p.height_m).or(camera_height),
            Frame::Camera => None,
        };
        Ok(Scene { cloud, mask: &detection.mask, frame, rotation: level.rotation, floor_y, ht, level_cloud: None })
    }

    /// The detection's level-frame points ([`crate::Detector::level_cloud`]
    /// right after the detection), so that the outputs read them instead of
    /// rotating the cloud again. Ignored in the camera frame; `None` changes
    /// nothing. They must be that detection's: only their size is checked.
    pub fn with_level_cloud(mut self, level_cloud: Option<&'a Cloud>) -> Result<Self> {
        if let Some(l) = level_cloud {
            if (l.width(), l.height()) != (self.cloud.width(), self.cloud.height()) {
                return Err(Error::format(
                    "obstacles",
                    format!(
                        "the level-frame cloud is {}×{}, the cloud {}×{}",
                        l.width(),
                        l.height(),
                        self.cloud.width(),
                        self.cloud.height()
                    ),
                ));
            }
        }
        self.level_cloud = level_cloud.filter(|_| self.frame == Frame::Level);
        Ok(self)
    }

    /// Point `i` in this scene's frame.
    #[inline(always)]
    pub fn point(&self, i: usize) -> [f32; 3] {
        let p = self.cloud.point(i);
        match self.frame {
            Frame::Level => self.rotation.apply(p),
            Frame::Camera => p,
        }
    }

    /// Height of a point above the floor, when the floor is known.
    #[inline(always)]
    pub fn height(&self, p: [f32; 3]) -> Option<f64> {
        self.floor_y.map(|f| f - p[1] as f64)
    }

    /// Whether a point is the halo at an object's foot (within H_T of the
    /// floor); never when the floor is unknown.
    #[inline(always)]
    pub fn is_halo(&self, p: [f32; 3]) -> bool {
        self.height(p).is_some_and(|h| h < self.ht)
    }
}

/// [`Scene::is_halo`] as a threshold on y (y down): a point is the halo
/// exactly when `y ≥` this (NaN without a floor: never).
pub(crate) fn halo_from(floor_y: Option<f64>, ht: f64) -> f32 {
    let fy = floor_y.unwrap_or(f64::NAN);
    crate::threshold::switch(|y| fy - (y as f64) < ht).unwrap_or(f32::NAN)
}

/// Every pixel's point in the scene's frame, as three arrays, with the
/// rule that says which are valid: the camera-frame cloud itself (valid by
/// the sensor's rule), or level-frame coordinates (NaN where the camera
/// point is invalid, so valid where all three are finite: a valid point
/// whose rotation overflows counts for no output either).
#[derive(Clone, Copy)]
pub(crate) struct Pts<'a> {
    pub x: &'a [f32],
    pub y: &'a [f32],
    pub z: &'a [f32],
    /// The camera frame: validity by `cloud::is_valid_for`.
    camera: bool,
    scanner: bool,
}

impl Pts<'_> {
    /// Point `i`, when valid.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Option<[f32; 3]> {
        let p = [self.x[i], self.y[i], self.z[i]];
        self.valid(p).then_some(p)
    }

    /// Whether a point of these counts for the outputs.
    #[inline(always)]
    pub fn valid(&self, p: [f32; 3]) -> bool {
        if self.camera {
            crate::cloud::is_valid_for(self.scanner, p[0], p[1], p[2])
        } else {
            p[0].is_finite() & p[1].is_finite() & p[2].is_finite()
        }
    }

    /// Points.
    pub fn len(&self) -> usize {
        self.x.len()
    }
}

/// What to extract, each `None` to skip it.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// Objects, when wanted.
    pub objects: Option<ObjectOptions>,
    /// A laser scan, when wanted.
    pub scan: Option<ScanOptions>,
    /// An occupancy grid, when wanted.
    pub grid: Option<GridOptions>,
}

/// Objects, scan and grid of one frame.
#[derive(Clone, Debug, Default)]
pub struct Obstacles {
    /// The objects, when asked for.
    pub objects: Option<Vec<Object>>,
    /// The laser scan, when asked for.
    pub scan: Option<Scan>,
    /// The occupancy grid, when asked for.
    pub grid: Option<Grid>,
    /// The frame they are given in (none when nothing was asked for).
    pub frame: Option<Frame>,
    /// The image size, for the label image.
    pub size: Option<(u32, u32)>,
}

impl Obstacles {
    /// The frame of the outputs (the camera frame when nothing was asked).
    pub fn frame(&self) -> Frame {
        self.frame.unwrap_or(Frame::Camera)
    }
}

/// The reusable buffers of the extraction.
#[derive(Default)]
pub struct Extractor {
    pub(crate) objects: objects::Buffers,
    /// The level-frame points, when the scene brings none.
    leveled: Option<Cloud>,
    scan: scan::Buffers,
}

impl Extractor {
    /// A builder with empty buffers (they grow to the first frame and are reused).
    pub fn new() -> Self {
        Self::default()
    }

    /// The scene's points: the cloud in the camera frame, the scene's
    /// level-frame cloud, else the cloud rotated here (once per frame, into
    /// a buffer kept for the next).
    fn points<'s>(leveled: &'s mut Option<Cloud>, s: &Scene<'s>) -> Result<Pts<'s>> {
        let c = match (s.frame, s.level_cloud) {
            (Frame::Camera, _) => s.cloud,
            (Frame::Level, Some(l)) => l,
            (Frame::Level, None) => {
                let buffer = leveled.get_or_insert_with(|| Cloud::new_unchecked(0, 0, vec![], vec![], vec![]));
                crate::level::rotate_into(s.cloud, &s.rotation, buffer)?;
                buffer
            }
        };
        Ok(Pts { x: &c.x, y: &c.y, z: &c.z, camera: s.frame == Frame::Camera, scanner: s.cloud.is_scanner() })
    }

    /// Everything `options` asks for, from one scene.
    pub fn extract(&mut self, scene: &Scene, options: &Options) -> Result<Obstacles> {
        let pts = Self::points(&mut self.leveled, scene)?;
        let (objects_buffers, scan_buffers) = (&mut self.objects, &mut self.scan);
        // The objects on one core, the scan and the grid on the other.
        let (objects, (scan, grid)) = rayon::join(
            || options.objects.as_ref().map(|o| objects::objects(scene, pts, o, objects_buffers)).transpose(),
            || {
                rayon::join(
                    || options.scan.as_ref().map(|o| scan::scan(scene, pts, o, scan_buffers)).transpose(),
                    || options.grid.as_ref().map(|o| grid::grid(scene, pts, o)).transpose(),
                )
            },
        );
        Ok(Obstacles {
            objects: objects?,
            scan: scan?,
            grid: grid?,
            frame: Some(scene.frame),
            size: Some((scene.cloud.width(), scene.cloud.height())),
        })
    }

    /// The objects of a scene; `labels()` then holds their label image.
    pub fn objects(&mut self, scene: &Scene, options: &ObjectOptions) -> Result<Vec<Object>> {
        let pts = Self::points(&mut self.leveled, scene)?;
        objects::objects(scene, pts, options, &mut self.objects)
    }

    /// The label of every pixel from the last [`Extractor::objects`]: 0 =
    /// none, else the object's id.
    pub fn labels(&self) -> &[u32] {
        &self.objects.labels
    }
}
