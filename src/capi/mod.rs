//! The C API: `include/obsdet.h` is generated from this module by cbindgen
//! (tests/capi.rs fails when the committed header is out of date; run it
//! with `OBSDET_BLESS=1` to rewrite it).
//!
//! Every function returns an [`ObsdetStatus`]; on failure,
//! `obsdet_last_error()` gives the message. No panic crosses the boundary
//! (each call runs under `catch_unwind` and reports `OBSDET_STATUS_PANIC`).
//! The caller owns every buffer it passes; obsdet reads inputs only during
//! the call and keeps no pointer after it returns.
#![allow(clippy::missing_safety_doc)]
// the safety contract is in the header's comments
// Each raw-pointer operation in its own `unsafe` block with its reason.
#![deny(unsafe_op_in_unsafe_fn)]
use crate::backend::Backend;
use crate::cloud::Pinhole;
use crate::detector::Detection;
use crate::error::Error;
use crate::level::{Down, Level, Source};
use crate::params::{Params, Preset};
use crate::sensor::{Points, Sensor};
use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

mod obstacles;
pub use obstacles::*;

/// What a call did. On anything but `OBSDET_STATUS_OK`, `obsdet_last_error()`
/// names the problem.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObsdetStatus {
    /// Success.
    Ok = 0,
    /// A required pointer was NULL.
    NullPointer = 1,
    /// A parameter out of its domain (H_T, H_max, θ_T, f, scale, stride…).
    InvalidArgument = 2,
    /// An input or output of the wrong size for the detector, or malformed.
    BadInput = 3,
    /// A valid input the backend cannot process.
    Unsupported = 4,
    /// No such backend, or it is not available here.
    Backend = 5,
    /// A Vulkan call failed or no usable device.
    Vulkan = 6,
    /// A file could not be read or written.
    Io = 7,
    /// A bug in obsdet, caught at the boundary.
    Panic = 8,
    /// The Vulkan device was lost: free this detector and create another
    /// (or use a CPU backend).
    DeviceLost = 9,
    /// Another thread is using this detector right now; nothing was done.
    /// A detector serves one thread at a time: give each thread its own.
    Busy = 10,
}

/// The method's parameters (the paper's Table I).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct ObsdetParams {
    /// Minimum obstacle height H_T, metres.
    pub ht: f64,
    /// Maximum height difference H_max, metres.
    pub hmax: f64,
    /// Minimum slope θ_T, degrees.
    pub theta_deg: f64,
    /// Focal length f of the method, pixels.
    pub focal: f64,
}

/// Pinhole intrinsics, pixels.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct ObsdetCamera {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels (the method's default focal).
    pub fy: f64,
    /// Principal point column, pixels.
    pub cx: f64,
    /// Principal point row, pixels.
    pub cy: f64,
}

/// What a detection found and cost.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct ObsdetResult {
    /// Obstacle pixels (mask entries set to 1).
    pub obstacles: u64,
    /// Valid input points.
    pub valid: u64,
    /// The paper's Eq. (7) work: Σ w(p)·h(p) over valid points.
    pub np: u64,
    /// Wall time of the detection, milliseconds.
    pub ms: f64,
    /// GPU stage times from timestamps, milliseconds; -1 without them
    /// (CPU backends).
    pub upload_ms: f64,
    /// See `upload_ms`: the dispatches.
    pub compute_ms: f64,
    /// See `upload_ms`: the mask's copy back to the host.
    pub readback_ms: f64,
    /// The frame heights were measured in: `OBSDET_LEVEL_CAMERA`, or
    /// `OBSDET_LEVEL_AUTO` (the floor estimate, or the last one kept) or
    /// `OBSDET_LEVEL_GIVEN` (`obsdet_detector_set_down`).
    pub level: ObsdetLevel,
    /// Gravity's direction in the camera frame that was used ((0, 1, 0)
    /// in the camera frame).
    pub down: [f64; 3],
    /// The camera's height above the floor estimate, metres; NaN when this
    /// frame had no estimate.
    pub floor_height_m: f64,
    /// The floor estimate's share of `ms`, and the rotation's where it is a
    /// pass of its own (cpu-full and cpu rotate in their grid's first pass).
    pub level_ms: f64,
}

/// Where heights are measured along (docs/method.md, "The level frame").
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ObsdetLevel {
    /// The camera's y axis: no rotation (the paper's results).
    #[default]
    Camera = 0,
    /// Gravity, from a floor-plane estimate of each frame.
    Auto = 1,
    /// Gravity, from the down vector given with `obsdet_detector_set_down`.
    Given = 2,
}

/// A detector for one backend, parameter set, camera and image size.
/// Opaque; create with `obsdet_detector_new`, free with
/// `obsdet_detector_free`. One thread at a time: a call while another
/// thread's call on the same detector runs returns `OBSDET_STATUS_BUSY`.
pub struct ObsdetDetector {
    inner: std::sync::Mutex<Inner>,
}

/// A detector's state: its sensor, and what `obsdet_detector_objects`,
/// `_scan` and `_grid` read: the last frame's detection.
struct Inner {
    sensor: Sensor,
    last: Option<Detection>,
    extractor: crate::obstacles::Extractor,
    camera_height: Option<f64>,
}

impl ObsdetDetector {
    /// The sensor, or BUSY when another thread holds it. A panic inside an
    /// earlier call poisons nothing worth refusing: the sensor's state is
    /// rebuilt by every frame.
    fn lock(&self) -> Result<std::sync::MutexGuard<'_, Inner>, Fail> {
        match self.inner.try_lock() {
            Ok(g) => Ok(g),
            Err(std::sync::TryLockError::Poisoned(p)) => Ok(p.into_inner()),
            Err(std::sync::TryLockError::WouldBlock) => Err(Fail(
                ObsdetStatus::Busy,
                "this detector is in use by another thread; give each thread its own detector".into(),
            )),
        }
    }
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_error(message: String) {
    let c = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

fn status_of(e: &Error) -> ObsdetStatus {
    match e {
        Error::Param { .. } => ObsdetStatus::InvalidArgument,
        Error::Io { .. } => ObsdetStatus::Io,
        Error::Format { .. } => ObsdetStatus::BadInput,
        Error::Unsupported(_) => ObsdetStatus::Unsupported,
        Error::Backend(_) => ObsdetStatus::Backend,
        Error::Vulkan(_) => ObsdetStatus::Vulkan,
        #[cfg(feature = "vulkan")]
        Error::VulkanCall { .. } => ObsdetStatus::Vulkan,
        Error::DeviceLost(_) => ObsdetStatus::DeviceLost,
    }
}

/// A failed check at the boundary.
struct Fail(ObsdetStatus, String);

impl From<Error> for Fail {
    fn from(e: Error) -> Self {
        Fail(status_of(&e), e.to_string())
    }
}

fn null(name: &str) -> Fail {
    Fail(ObsdetStatus::NullPointer, format!("{name} is NULL"))
}

/// Runs `f`, turning errors and panics into a status and a last error.
fn guard(f: impl FnOnce() -> Result<(), Fail>) -> ObsdetStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => {
            set_error(String::new());
            ObsdetStatus::Ok
        }
        Ok(Err(Fail(status, message))) => {
            set_error(message);
            status
        }
        Err(panic) => {
            let what =
                panic.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| panic.downcast_ref::<String>().cloned());
            set_error(format!("internal error (please report): {}", what.unwrap_or_default()));
            ObsdetStatus::Panic
        }
    }
}

/// A slice from a C pointer and element count, refusing NULL and sizes
/// beyond what one allocation can hold.
///
/// SAFETY: the caller (the C side) guarantees `len` readable elements at `ptr`.
unsafe fn input<'a, T>(ptr: *const T, len: usize, name: &str) -> Result<&'a [T], Fail> {
    if ptr.is_null() {
        return Err(null(name));
    }
    if len.checked_mul(size_of::<T>()).is_none_or(|b| b > isize::MAX as usize) {
        return Err(Fail(ObsdetStatus::BadInput, format!("{name}: {len} elements exceed addressable memory")));
    }
    // SAFETY: non-NULL (checked), `len` readable elements by the caller's
    // contract, and at most isize::MAX bytes (checked).
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

/// The version string, e.g. "0.1.0". Static; never free it.
#[no_mangle]
pub extern "C" fn obsdet_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

/// The message of this thread's last failed call ("" after a success).
/// Valid until the next obsdet call on this thread; never free it.
#[no_mangle]
pub extern "C" fn obsdet_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// Writes the Table I preset `name` ("kinect" or "stereo") into `*out`.
///
/// # Safety
/// `name` is a NUL-terminated string; `out` points to writable memory.
#[no_mangle]
pub unsafe extern "C" fn obsdet_params_preset(name: *const c_char, out: *mut ObsdetParams) -> ObsdetStatus {
    guard(|| {
        if name.is_null() {
            return Err(null("name"));
        }
        if out.is_null() {
            return Err(null("out"));
        }
        // SAFETY: non-NULL (checked), NUL-terminated by the caller's contract.
        let name = unsafe { CStr::from_ptr(name) }
            .to_str()
            .map_err(|_| Fail(ObsdetStatus::InvalidArgument, "name is not UTF-8".into()))?;
        let p = name.parse::<Preset>()?.params();
        // SAFETY: non-NULL (checked), writable by the caller's contract.
        unsafe { out.write(ObsdetParams { ht: p.ht, hmax: p.hmax, theta_deg: p.theta_deg, focal: p.focal }) };
        Ok(())
    })
}

/// Creates a detector for `width × height` frames and stores it in `*out`
/// (NULL on failure). `backend` names one ("cpu", "vk-fast", … as the CLI
/// lists them) or is NULL for the default, `cpu`. `camera` may be NULL when
/// only x/y/z input is used. A vk backend opens its device here.
///
/// # Safety
/// `backend` is NULL or a NUL-terminated string; `params` points to an
/// `ObsdetParams`; `camera` is NULL or points to an `ObsdetCamera`; `out`
/// points to writable memory. Nothing is kept from them after the call.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detector_new(
    backend: *const c_char,
    params: *const ObsdetParams,
    camera: *const ObsdetCamera,
    width: u32,
    height: u32,
    out: *mut *mut ObsdetDetector,
) -> ObsdetStatus {
    guard(|| {
        if out.is_null() {
            return Err(null("out"));
        }
        // SAFETY: non-NULL (checked), writable by the caller's contract.
        unsafe { out.write(std::ptr::null_mut()) };
        if params.is_null() {
            return Err(null("params"));
        }
        let backend = match backend.is_null() {
            true => Backend::best_available(),
            // SAFETY: non-NULL (this arm), NUL-terminated by the caller's contract.
            false => unsafe { CStr::from_ptr(backend) }
                .to_str()
                .map_err(|_| Fail(ObsdetStatus::InvalidArgument, "backend is not UTF-8".into()))?
                .parse()?,
        };
        // SAFETY: non-NULL (checked), an ObsdetParams by the caller's contract.
        let p = unsafe { &*params };
        let params = Params::new(p.ht, p.hmax, p.theta_deg, p.focal)?;
        // SAFETY: NULL or an ObsdetCamera by the caller's contract.
        let camera = match unsafe { camera.as_ref() } {
            Some(c) => Some(Pinhole::new(c.fx, c.fy, c.cx, c.cy)?),
            None => None,
        };
        let sensor = Sensor::new(backend, params, camera, width, height)?;
        let inner = Inner { sensor, last: None, extractor: Default::default(), camera_height: None };
        // SAFETY: as above; the box is owned by the caller until obsdet_detector_free.
        unsafe { out.write(Box::into_raw(Box::new(ObsdetDetector { inner: std::sync::Mutex::new(inner) }))) };
        Ok(())
    })
}

/// Frees a detector (and its device buffers). NULL is ignored.
///
/// # Safety
/// `detector` comes from `obsdet_detector_new` and is not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detector_free(detector: *mut ObsdetDetector) {
    if !detector.is_null() {
        // SAFETY: from obsdet_detector_new (Box::into_raw) and not used
        // afterwards, by the caller's contract.
        let _ = catch_unwind(AssertUnwindSafe(|| drop(unsafe { Box::from_raw(detector) })));
    }
}

/// Measures heights of the next frames in the camera frame
/// (`OBSDET_LEVEL_CAMERA`, the default) or along the floor estimate's
/// normal (`OBSDET_LEVEL_AUTO`). For `OBSDET_LEVEL_GIVEN` use
/// `obsdet_detector_set_down`. The paper's K1/K2/K3 backends refuse
/// anything but the camera frame (`OBSDET_STATUS_UNSUPPORTED`).
///
/// # Safety
/// `detector` comes from `obsdet_detector_new`.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detector_set_level(detector: *mut ObsdetDetector, level: ObsdetLevel) -> ObsdetStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a detector from obsdet_detector_new.
        let d = unsafe { detector.as_ref() }.ok_or_else(|| null("detector"))?;
        let level = match level {
            ObsdetLevel::Camera => Level::Camera,
            ObsdetLevel::Auto => Level::Auto,
            ObsdetLevel::Given => {
                return Err(Fail(
                    ObsdetStatus::InvalidArgument,
                    "give the down vector with obsdet_detector_set_down".into(),
                ))
            }
        };
        Ok(d.lock()?.sensor.set_level(level)?)
    })
}

/// Measures heights of the next frames along gravity `(x, y, z)`, given in
/// the camera frame (x right, y down, z forward; any finite non-zero
/// length). An accelerometer at rest reads the opposite. Call it before
/// each frame for a moving camera.
///
/// # Safety
/// `detector` comes from `obsdet_detector_new`.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detector_set_down(
    detector: *mut ObsdetDetector,
    x: f64,
    y: f64,
    z: f64,
) -> ObsdetStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a detector from obsdet_detector_new.
        let d = unsafe { detector.as_ref() }.ok_or_else(|| null("detector"))?;
        Ok(d.lock()?.sensor.set_level(Level::Given(Down::new(x, y, z)?))?)
    })
}

/// Runs `detect` on the detector and writes the mask and the result.
unsafe fn run(
    detector: *mut ObsdetDetector,
    mask: *mut u8,
    mask_len: usize,
    result: *mut ObsdetResult,
    detect: impl FnOnce(&mut Sensor) -> Result<Detection, Fail>,
) -> ObsdetStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a detector from obsdet_detector_new.
        let d = unsafe { detector.as_ref() }.ok_or_else(|| null("detector"))?;
        let mut inner = d.lock()?;
        let sensor = &mut inner.sensor;
        if mask.is_null() {
            return Err(null("mask"));
        }
        let n = sensor.width() as usize * sensor.height() as usize;
        if mask_len != n {
            return Err(Fail(
                ObsdetStatus::BadInput,
                format!("mask has {mask_len} bytes, a {}×{} frame needs {n}", sensor.width(), sensor.height()),
            ));
        }
        inner.last = None; // a failed frame leaves nothing to read
        let detection = detect(&mut inner.sensor)?;
        // SAFETY: non-NULL (checked), `mask_len` = n writable bytes by the
        // caller's contract (the length checked above).
        unsafe { std::slice::from_raw_parts_mut(mask, n) }.copy_from_slice(&detection.mask.data);
        // SAFETY: NULL or a writable ObsdetResult by the caller's contract.
        if let Some(r) = unsafe { result.as_mut() } {
            let stage =
                |f: fn(&crate::stages::StageTimes) -> f64| detection.stages.as_ref().map_or(-1.0, |s| f(s) * 1e-6);
            let used = &detection.level;
            *r = ObsdetResult {
                obstacles: detection.mask.count() as u64,
                valid: detection.valid as u64,
                np: detection.np,
                ms: detection.ms,
                upload_ms: stage(|s| s.upload_ns),
                compute_ms: stage(|s| s.compute_ns),
                readback_ms: stage(|s| s.readback_ns),
                level: match used.source {
                    Source::Camera => ObsdetLevel::Camera,
                    Source::Auto => ObsdetLevel::Auto,
                    Source::Given => ObsdetLevel::Given,
                },
                down: used.down.vector(),
                floor_height_m: used.plane.map_or(f64::NAN, |p| p.height_m),
                level_ms: used.ms,
            };
        }
        inner.last = Some(detection);
        Ok(())
    })
}

/// Detects obstacles in a 16-bit depth image of `len` = width·height
/// values, row-major, `scale` raw units per metre (1000 = millimetres);
/// 0 = invalid. Writes 1 (obstacle) or 0 into the caller's `mask` of
/// `mask_len` = width·height bytes, and `*result` unless it is NULL. Needs
/// a camera.
///
/// # Safety
/// `depth` points to `len` readable values, `mask` to `mask_len` writable
/// bytes, `result` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detect_depth_u16(
    detector: *mut ObsdetDetector,
    depth: *const u16,
    len: usize,
    scale: f64,
    mask: *mut u8,
    mask_len: usize,
    result: *mut ObsdetResult,
) -> ObsdetStatus {
    // SAFETY: the pointers as documented; `run` and `input` check NULLs.
    unsafe { run(detector, mask, mask_len, result, |s| Ok(s.detect_depth_u16(input(depth, len, "depth")?, scale)?)) }
}

/// As `obsdet_detect_depth_u16` for depth in metres (float); 0, negative or
/// non-finite = invalid.
///
/// # Safety
/// As `obsdet_detect_depth_u16`.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detect_depth_f32(
    detector: *mut ObsdetDetector,
    depth_m: *const f32,
    len: usize,
    mask: *mut u8,
    mask_len: usize,
    result: *mut ObsdetResult,
) -> ObsdetStatus {
    // SAFETY: the pointers as documented; `run` and `input` check NULLs.
    unsafe { run(detector, mask, mask_len, result, |s| Ok(s.detect_depth(input(depth_m, len, "depth_m")?)?)) }
}

/// Detects obstacles in an organized cloud given as three arrays of `len`
/// = width·height floats each (metres, camera frame: x right, y down, z
/// forward); a point is valid iff finite with z > 0.
///
/// # Safety
/// `x`, `y`, `z` each point to `len` readable floats; `mask` and `result`
/// as in `obsdet_detect_depth_u16`.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detect_xyz(
    detector: *mut ObsdetDetector,
    x: *const f32,
    y: *const f32,
    z: *const f32,
    len: usize,
    mask: *mut u8,
    mask_len: usize,
    result: *mut ObsdetResult,
) -> ObsdetStatus {
    // SAFETY: the pointers as documented; `run` and `input` check NULLs.
    unsafe {
        run(detector, mask, mask_len, result, |s| {
            let (x, y, z) = (input(x, len, "x")?, input(y, len, "y")?, input(z, len, "z")?);
            Ok(s.detect_points(Points::Separate { x, y, z })?)
        })
    }
}

/// As `obsdet_detect_xyz` for interleaved points: `xyz` holds `len` floats,
/// point i at `xyz[i·stride]` (x, y, z, then stride − 3 ignored floats:
/// stride 3 for packed xyz, 4 for xyzw or PCL's PointXYZ). `len` must be at
/// least (width·height − 1)·stride + 3.
///
/// # Safety
/// `xyz` points to `len` readable floats; `mask` and `result` as in
/// `obsdet_detect_depth_u16`.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detect_xyz_interleaved(
    detector: *mut ObsdetDetector,
    xyz: *const f32,
    len: usize,
    stride: usize,
    mask: *mut u8,
    mask_len: usize,
    result: *mut ObsdetResult,
) -> ObsdetStatus {
    // SAFETY: the pointers as documented; `run` and `input` check NULLs.
    unsafe {
        run(detector, mask, mask_len, result, |s| {
            Ok(s.detect_points(Points::Interleaved { xyz: input(xyz, len, "xyz")?, stride })?)
        })
    }
}

/// As `obsdet_detect_depth_u16` for an image whose rows start every `step`
/// bytes (ROS `sensor_msgs/Image.step`, padding allowed): `data` holds
/// `len` bytes, at least step·(height − 1) + 2·width, native byte order,
/// any alignment.
///
/// # Safety
/// `data` points to `len` readable bytes; `mask` and `result` as in
/// `obsdet_detect_depth_u16`.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detect_depth_u16_step(
    detector: *mut ObsdetDetector,
    data: *const u8,
    len: usize,
    step: usize,
    scale: f64,
    mask: *mut u8,
    mask_len: usize,
    result: *mut ObsdetResult,
) -> ObsdetStatus {
    // SAFETY: the pointers as documented; `run` and `input` check NULLs.
    unsafe {
        run(detector, mask, mask_len, result, |s| {
            Ok(s.detect_depth_u16_rows(input(data, len, "data")?, step, scale)?)
        })
    }
}

/// As `obsdet_detect_depth_u16_step` for float depth in metres (ROS
/// `32FC1`): rows of `width` floats every `step` bytes.
///
/// # Safety
/// As `obsdet_detect_depth_u16_step`.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detect_depth_f32_step(
    detector: *mut ObsdetDetector,
    data: *const u8,
    len: usize,
    step: usize,
    mask: *mut u8,
    mask_len: usize,
    result: *mut ObsdetResult,
) -> ObsdetStatus {
    // SAFETY: the pointers as documented; `run` and `input` check NULLs.
    unsafe { run(detector, mask, mask_len, result, |s| Ok(s.detect_depth_rows(input(data, len, "data")?, step)?)) }
}

/// Bounds the threads this detector uses to `threads` (detection, floor
/// estimate, objects, scan, grid), so a robot keeps cores for its other
/// nodes; 0 (the default) uses every core. Each detector with a bound has
/// its own threads.
///
/// # Safety
/// `detector` comes from `obsdet_detector_new`.
#[no_mangle]
pub unsafe extern "C" fn obsdet_detector_set_threads(detector: *mut ObsdetDetector, threads: u32) -> ObsdetStatus {
    guard(|| {
        // SAFETY: the caller passes NULL or a detector from obsdet_detector_new.
        let d = unsafe { detector.as_ref() }.ok_or_else(|| null("detector"))?;
        Ok(d.lock()?.sensor.set_threads(threads as usize)?)
    })
}
