//! The C API's robot outputs, from a detector's last frame: objects, a
//! laser scan and an occupancy grid, in the level frame when that frame
//! had an orientation (`ObsdetObstacleFrame`). Every array is the
//! caller's: obsdet writes at most its capacity and reports the size it
//! needs, so a caller sizes its buffers once (or calls twice).
use super::{guard, null, Fail, Inner, ObsdetDetector, ObsdetStatus};
use crate::obstacles::{self, Frame, GridOptions, ObjectOptions, Options, ScanOptions, Scene};

/// The frame of the outputs.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ObsdetObstacleFrame {
    /// x right, y down, z forward: the camera's axes (no orientation).
    #[default]
    Camera = 0,
    /// x right, y along gravity (down), z forward.
    Level = 1,
}

/// One object (metres, in the frame of its call).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct ObsdetObject {
    /// Label, 1-based, deterministic for a given mask.
    pub id: u32,
    /// Obstacle points, the halo at its foot included.
    pub points: u64,
    /// Mean and bounds of its own points (the foot's halo left out when
    /// the floor is known).
    pub centroid: [f64; 3],
    /// Lowest corner of its axis-aligned box.
    pub min: [f64; 3],
    /// Highest corner of its axis-aligned box.
    pub max: [f64; 3],
    /// Top above the floor; NaN when the floor is unknown.
    pub height_m: f64,
    /// Nearest point's horizontal distance (x, z).
    pub distance_m: f64,
    /// [u0, v0, u1, v1], inclusive.
    pub pixel_box: [u32; 4],
}

/// A laser scan's header (ROS LaserScan): `count` ranges from `angle_min`
/// by `angle_increment`, positive to the left; +inf where nothing.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct ObsdetScanInfo {
    /// The frame the angles are measured in.
    pub frame: ObsdetObstacleFrame,
    /// First bin's angle, radians (ROS LaserScan).
    pub angle_min: f64,
    /// Last bin's angle, radians.
    pub angle_max: f64,
    /// Angle between bins, radians.
    pub angle_increment: f64,
    /// Nearest range reported, metres.
    pub range_min: f64,
    /// Farthest range reported, metres.
    pub range_max: f64,
    /// Ranges in the scan (what `ranges` must hold).
    pub count: u64,
}

/// An occupancy grid's header: `width × height` cells of `resolution`
/// metres, row 0 at the top (largest map y), as map_server's image;
/// `origin` = [x, y, yaw] of the lower-left cell's corner, map axes (x
/// forward, y left). Cells: -1 unknown, 0 free, 100 occupied.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct ObsdetGridInfo {
    /// The frame whose ground plane the grid lies in.
    pub frame: ObsdetObstacleFrame,
    /// Metres per cell.
    pub resolution: f64,
    /// Cells across.
    pub width: u64,
    /// Cells down.
    pub height: u64,
    /// The lower-left cell's corner [x, y, yaw], as map_server's `origin`.
    pub origin: [f64; 3],
}

fn frame_of(f: Frame) -> ObsdetObstacleFrame {
    match f {
        Frame::Level => ObsdetObstacleFrame::Level,
        Frame::Camera => ObsdetObstacleFrame::Camera,
    }
}

/// Copies `src` into the caller's array of `capacity` elements, or says
/// (BAD_INPUT) how many it needs; the header the caller got says it too.
///
/// SAFETY: `dst` is NULL or holds `capacity` writable elements.
unsafe fn copy_out<T: Copy>(src: &[T], dst: *mut T, capacity: usize, what: &str) -> Result<(), Fail> {
    if capacity < src.len() || dst.is_null() {
        return Err(Fail(ObsdetStatus::BadInput, format!("{what}: {} values, the array holds {capacity}", src.len())));
    }
    // SAFETY: non-NULL and at least src.len() writable elements (checked above, and by contract).
    unsafe { std::slice::from_raw_parts_mut(dst, src.len()) }.copy_from_slice(src);
    Ok(())
}

/// The last frame's scene, or an error saying to detect first.
fn with_scene<T>(
    detector: *mut ObsdetDetector,
    options: &Options,
    then: impl FnOnce(&crate::obstacles::Extractor, &Scene, crate::obstacles::Obstacles) -> Result<T, Fail>,
) -> Result<T, Fail> {
    // SAFETY: the caller passes a detector from obsdet_detector_new (or NULL).
    let d = unsafe { detector.as_ref() }.ok_or_else(|| null("detector"))?;
    let mut inner = d.lock()?;
    let Inner { sensor, last, extractor, camera_height, .. } = &mut *inner;
    let last = last
        .as_ref()
        .ok_or_else(|| Fail(ObsdetStatus::BadInput, "no frame yet: call an obsdet_detect_* function first".into()))?;
    let ht = sensor.detector().params().ht;
    // `last` is the detector's last detection, so its level-frame points
    // are the ones the detector holds.
    let scene = Scene::new(sensor.cloud(), last, ht, *camera_height)?.with_level_cloud(sensor.level_cloud())?;
    // On the detector's threads (obsdet_detector_set_threads), as detection.
    let found = sensor.install(|| extractor.extract(&scene, options))?;
    then(extractor, &scene, found)
}

/// The camera's height above the floor, metres, for frames whose
/// orientation is given (`obsdet_detector_set_down`): the floor of object
/// heights, the scan band and the halo. NaN forgets it. A floor estimate
/// (`OBSDET_LEVEL_AUTO`) measures it itself.
///
/// # Safety
/// `detector` comes from `obsdet_detector_new`.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detector_set_camera_height(
    detector: *mut ObsdetDetector,
    height_m: f64,
) -> ObsdetStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a detector from obsdet_detector_new.
        let d = unsafe { detector.as_ref() }.ok_or_else(|| null("detector"))?;
        if !(height_m.is_nan() || (height_m.is_finite() && height_m > 0.0)) {
            return Err(Fail(ObsdetStatus::InvalidArgument, format!("camera height {height_m} m must be > 0 or NaN")));
        }
        d.lock()?.camera_height = (!height_m.is_nan()).then_some(height_m);
        Ok(())
    })
}

/// The objects of the detector's last frame (components of at least
/// `min_points` obstacle points; 0 = the default, 50). Writes up to
/// `capacity` objects into `objects` (NULL when `capacity` is 0), their
/// number into `*count` (all of them, also beyond `capacity`), and the
/// frame into `*frame` unless NULL. `labels`, unless NULL, receives the
/// label image: `labels_len` = width·height uint32, 0 = none, else the id.
///
/// # Safety
/// `objects` holds `capacity` writable `ObsdetObject`s; `count` is
/// writable; `labels` is NULL or holds `labels_len` writable values.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detector_objects(
    detector: *mut ObsdetDetector,
    min_points: u32,
    objects: *mut ObsdetObject,
    capacity: usize,
    count: *mut usize,
    labels: *mut u32,
    labels_len: usize,
    frame: *mut ObsdetObstacleFrame,
) -> ObsdetStatus {
    guard(|| {
        if count.is_null() {
            return Err(null("count"));
        }
        if objects.is_null() && capacity > 0 {
            return Err(null("objects"));
        }
        let o = ObjectOptions {
            min_points: if min_points == 0 { ObjectOptions::default().min_points } else { min_points as usize },
            ..ObjectOptions::default()
        };
        with_scene(detector, &Options { objects: Some(o), ..Options::default() }, |x, scene, found| {
            let found = found.objects.expect("asked for");
            if !labels.is_null() {
                if labels_len != x.labels().len() {
                    return Err(Fail(
                        ObsdetStatus::BadInput,
                        format!("labels holds {labels_len} values, the frame has {}", x.labels().len()),
                    ));
                }
                // SAFETY: the caller guarantees labels_len writable values.
                unsafe { std::slice::from_raw_parts_mut(labels, labels_len) }.copy_from_slice(x.labels());
            }
            for (k, ob) in found.iter().take(capacity).enumerate() {
                let c = ObsdetObject {
                    id: ob.id,
                    points: ob.points as u64,
                    centroid: ob.centroid,
                    min: ob.min,
                    max: ob.max,
                    height_m: ob.height_m.unwrap_or(f64::NAN),
                    distance_m: ob.distance_m,
                    pixel_box: ob.pixel_box,
                };
                // SAFETY: k < capacity writable objects.
                unsafe { objects.add(k).write(c) };
            }
            // SAFETY: checked non-NULL above; frame is NULL or writable.
            unsafe {
                count.write(found.len());
                if let Some(f) = frame.as_mut() {
                    *f = frame_of(scene.frame);
                }
            }
            Ok(())
        })
    })
}

/// The laser scan of the last frame: obstacle points whose height above
/// the floor lies in [`band_lo`, `band_hi`] metres (NaN for the default,
/// H_T to 2 m; every obstacle point when the floor is unknown), one bin
/// every `increment_deg` degrees (NaN: 0.5). Writes `*info`, and the ranges
/// into `ranges` when `capacity` ≥ `info->count`; otherwise returns
/// `OBSDET_STATUS_BAD_INPUT` with `info->count` set, so the caller can size
/// its array and call again.
///
/// # Safety
/// `ranges` holds `capacity` writable floats (NULL when 0); `info` is writable.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detector_scan(
    detector: *mut ObsdetDetector,
    band_lo: f64,
    band_hi: f64,
    increment_deg: f64,
    ranges: *mut f32,
    capacity: usize,
    info: *mut ObsdetScanInfo,
) -> ObsdetStatus {
    guard(|| {
        if info.is_null() {
            return Err(null("info"));
        }
        let o = ScanOptions {
            band: (!band_lo.is_nan() || !band_hi.is_nan()).then_some((band_lo, band_hi)),
            increment_deg: if increment_deg.is_nan() { ScanOptions::default().increment_deg } else { increment_deg },
            ..ScanOptions::default()
        };
        with_scene(detector, &Options { scan: Some(o), ..Options::default() }, |_, _, found| {
            let s = found.scan.expect("asked for");
            let header = ObsdetScanInfo {
                frame: frame_of(s.frame),
                angle_min: s.angle_min,
                angle_max: s.angle_max,
                angle_increment: s.angle_increment,
                range_min: s.range_min,
                range_max: s.range_max,
                count: s.ranges.len() as u64,
            };
            // SAFETY: checked non-NULL above.
            unsafe { info.write(header) };
            // SAFETY: `ranges` holds `capacity` writable floats by contract.
            unsafe { copy_out(&s.ranges, ranges, capacity, "the scan's ranges") }
        })
    })
}

/// The occupancy grid of the last frame, `resolution` metres a cell (NaN:
/// 0.05). Writes `*info`, and the cells into `cells` when `capacity` ≥
/// width·height; otherwise returns `OBSDET_STATUS_BAD_INPUT` with `*info`
/// set, so the caller can size its array and call again.
///
/// # Safety
/// `cells` holds `capacity` writable bytes (NULL when 0); `info` is writable.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detector_grid(
    detector: *mut ObsdetDetector,
    resolution: f64,
    cells: *mut i8,
    capacity: usize,
    info: *mut ObsdetGridInfo,
) -> ObsdetStatus {
    guard(|| {
        if info.is_null() {
            return Err(null("info"));
        }
        let o = GridOptions {
            resolution: if resolution.is_nan() { GridOptions::default().resolution } else { resolution },
            ..GridOptions::default()
        };
        with_scene(detector, &Options { grid: Some(o), ..Options::default() }, |_, _, found| {
            let g: obstacles::Grid = found.grid.expect("asked for");
            let header = ObsdetGridInfo {
                frame: frame_of(g.frame),
                resolution: g.resolution,
                width: g.width as u64,
                height: g.height as u64,
                origin: g.origin,
            };
            // SAFETY: checked non-NULL above.
            unsafe { info.write(header) };
            // SAFETY: `cells` holds `capacity` writable bytes by contract.
            unsafe { copy_out(&g.cells, cells, capacity, "the grid's cells") }
        })
    })
}
