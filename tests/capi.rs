//! The C API: the committed header is current, the C example builds with
//! the system compiler and gives the Rust API's mask, and bad calls return
//! status codes with messages.
mod common;
use obsdet::capi::*;
use obsdet::{io, Backend, Detector, Points, Preset, Sensor};
use std::ffi::{CStr, CString};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

// The header is generated from the default configuration (a CPU-only
// build exports the same functions, but cbindgen reads the default cfgs).
#[cfg(all(feature = "vulkan", feature = "cli"))]
#[test]
fn the_committed_header_is_current() {
    let mut config = cbindgen::Config::from_file(root().join("cbindgen.toml")).unwrap();
    // The version macros come from Cargo.toml, as obsdet_version() does.
    config.after_includes = Some(format!(
        "\n/* The version this header belongs to; obsdet_version() is the library's. */\n\
         #define OBSDET_VERSION_MAJOR {}\n#define OBSDET_VERSION_MINOR {}\n#define OBSDET_VERSION_PATCH {}\n\
         #define OBSDET_VERSION_STRING \"{}\"",
        env!("CARGO_PKG_VERSION_MAJOR"),
        env!("CARGO_PKG_VERSION_MINOR"),
        env!("CARGO_PKG_VERSION_PATCH"),
        env!("CARGO_PKG_VERSION")
    ));
    let mut generated = vec![];
    cbindgen::Builder::new()
        .with_crate(root())
        .with_config(config)
        .generate()
        .expect("cbindgen reads src/capi/")
        .write(&mut generated);
    let path = root().join("include/obsdet.h");
    if std::env::var_os("OBSDET_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let committed = std::fs::read(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "include/obsdet.h is out of date with src/capi/: run `OBSDET_BLESS=1 cargo test --release --test capi`"
    );
    let header = String::from_utf8(generated).unwrap();
    for name in ["obsdet_detector_new", "obsdet_detect_depth_u16", "obsdet_detect_xyz_interleaved", "OBSDET_STATUS_OK"]
    {
        assert!(header.contains(name), "header lacks {name}");
    }
    // Every name the header declares is obsdet's: nothing unprefixed leaks.
    for line in header.lines().filter(|l| l.starts_with("typedef ") || l.starts_with("} ") || l.starts_with("#define "))
    {
        let mut words = line.trim_end_matches(';').split_whitespace();
        let name = if line.starts_with("#define") { words.nth(1) } else { words.last() }.unwrap_or_default();
        let ok = name.starts_with("Obsdet")
            || name.starts_with("OBSDET_")
            || name == "{"
            || line.contains("OBSDET_H")
            || line.contains("extern \"C\"");
        assert!(ok, "unprefixed name in obsdet.h: {line:?}");
    }
}

/// The folder holding libobsdet.so (built beside the test binaries).
fn lib_dir() -> PathBuf {
    let release = Path::new(env!("CARGO_BIN_EXE_obsdet")).parent().unwrap().to_path_buf();
    [release.clone(), release.join("deps")]
        .into_iter()
        .find(|d| d.join("libobsdet.so").exists() || d.join("libobsdet.dylib").exists())
        .unwrap_or_else(|| panic!("no libobsdet shared library in {}", release.display()))
}

#[test]
fn the_c_example_builds_runs_and_matches_the_rust_api() {
    let dir = common::out_dir("capi-example");
    let exe = dir.join("detect_depth");
    let lib = lib_dir();
    // The program asks for the library by its SONAME, as an installed one
    // would be found (`make install` makes the same link).
    let soname = format!("libobsdet.so.{}", env!("CARGO_PKG_VERSION_MAJOR"));
    let runtime = dir.join("lib");
    std::fs::create_dir_all(&runtime).unwrap();
    #[cfg(target_os = "linux")]
    std::os::unix::fs::symlink(lib.join("libobsdet.so"), runtime.join(&soname)).unwrap();
    let dynamic = Command::new("readelf").arg("-d").arg(lib.join("libobsdet.so")).output();
    if let Some(d) = dynamic.ok().filter(|d| d.status.success()) {
        let text = String::from_utf8_lossy(&d.stdout).to_string();
        assert!(text.contains(&format!("Library soname: [{soname}]")), "{text}");
    }
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let build = Command::new(&cc)
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"])
        .arg(root().join("examples/detect_depth.c"))
        .arg("-I")
        .arg(root().join("include"))
        .arg("-L")
        .arg(&lib)
        .arg(format!("-Wl,-rpath,{}", runtime.display()))
        .args(["-lobsdet", "-o"])
        .arg(&exe)
        .output()
        .expect("a C compiler (cc) is installed");
    assert!(build.status.success(), "cc failed:\n{}", common::text(&build));

    // The bundled Kinect frame as raw little-endian u16.
    let image = io::png::read_u16(&root().join("data/milk_cartoon_depth_mm.png")).unwrap();
    let raw: Vec<u8> = image.data.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(dir.join("depth.raw"), raw).unwrap();
    let camera = io::CameraFile::read(&root().join("data/cameras/milk_cartoon_depth_mm.toml")).unwrap();
    let (w, h) = (image.width.to_string(), image.height.to_string());
    let out = dir.join("mask.bin");
    let c = |v: f64| v.to_string();
    let run = Command::new(&exe)
        .args([&w, &h, dir.join("depth.raw").to_str().unwrap(), &c(camera.depth_scale)])
        .args([c(camera.fx), c(camera.fy), c(camera.cx), c(camera.cy)])
        .args(["default", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", common::text(&run));
    let text = common::text(&run);
    assert_eq!(text.matches("rejected").count(), 9, "every bad call is reported: {text}");
    assert!(text.contains("one thread, rows of 1286 bytes: the same mask"), "{text}");
    assert!(text.contains("is NULL") && text.contains("needs"), "{text}");

    // The same frame through the Rust API: io::load and a Detector.
    let frame = io::load(
        &root().join("data/milk_cartoon_depth_mm.png"),
        &io::ImageOptions { camera: Some(camera.clone()), disparity: false, ..Default::default() },
    )
    .unwrap();
    let params = obsdet::Params { focal: camera.fy, ..Preset::Kinect.params() };
    let want = Detector::new(Backend::Cpu, params).unwrap().detect(&frame.cloud).unwrap().mask;
    let got = std::fs::read(&out).unwrap();
    assert!(want.count() > 1000);
    assert!(got == want.data, "C mask differs from the Rust API's");
    assert!(text.contains(&format!("{} obstacles", want.count())), "{text}");
    // The level frame through C equals the Rust API's floor estimate.
    let mut level = Detector::new(Backend::Cpu, params).unwrap();
    let want = level.detect_with(&frame.cloud, obsdet::Level::Auto).unwrap();
    let got = std::fs::read(out.with_extension("bin.level")).unwrap();
    assert!(got == want.mask.data, "C level-frame mask differs from the Rust API's");
    let floor_h: f64 = want.level.plane.map(|p| p.height_m).unwrap();
    assert!(text.contains(&format!("level frame: {} obstacles", want.mask.count())), "{text}");
    assert!(text.contains(&format!("camera {floor_h:.3} m above the floor")), "{text}");
    // The C example's objects are the Rust API's.
    let scene = obsdet::obstacles::Scene::new(&frame.cloud, &want, params.ht, None).unwrap();
    let objects = obsdet::obstacles::Extractor::new().objects(&scene, &Default::default()).unwrap();
    assert!(text.contains(&format!("{} objects in the level frame", objects.len())), "{text}");
    for o in &objects {
        let line = format!("object {}: {} points, {:.3} m high", o.id, o.points, o.height_m.unwrap());
        assert!(text.contains(&line), "{line:?} missing: {text}");
    }
    assert!(text.contains("scan: ") && text.contains("grid: "), "{text}");

    // A lost GPU (injected) reaches C as OBSDET_STATUS_DEVICE_LOST.
    if common::vk_detector(Backend::VkFast, params).is_some() {
        let run = Command::new(&exe)
            .args([&w, &h, dir.join("depth.raw").to_str().unwrap(), &c(camera.depth_scale)])
            .args([c(camera.fx), c(camera.fy), c(camera.cx), c(camera.cy)])
            .args(["vk-fast", out.to_str().unwrap()])
            .env("OBSDET_VK_FAULT", "device-lost:1")
            .output()
            .unwrap();
        let text = common::text(&run);
        assert_eq!(run.status.code(), Some(2), "{text}");
        assert!(text.contains("the GPU was lost (vulkan: device lost: vkQueueSubmit"), "{text}");
    }
}

fn kinect() -> ObsdetParams {
    let p = Preset::Kinect.params();
    ObsdetParams { ht: p.ht, hmax: p.hmax, theta_deg: p.theta_deg, focal: p.focal }
}

fn last_error() -> String {
    // SAFETY: obsdet returns a valid NUL-terminated string.
    unsafe { CStr::from_ptr(obsdet_last_error()) }.to_string_lossy().into_owned()
}

/// A detector through the C entry points.
fn new_detector(backend: Option<&str>, camera: Option<ObsdetCamera>, w: u32, h: u32) -> *mut ObsdetDetector {
    let name = backend.map(|b| CString::new(b).unwrap());
    let mut d = std::ptr::null_mut();
    let cam = camera.as_ref().map_or(std::ptr::null(), |c| c as *const _);
    // SAFETY: valid pointers for the duration of the call.
    let s = unsafe {
        obsdet_detector_new(name.as_ref().map_or(std::ptr::null(), |n| n.as_ptr()), &kinect(), cam, w, h, &mut d)
    };
    assert_eq!(s, ObsdetStatus::Ok, "{}", last_error());
    d
}

#[test]
fn xyz_input_separate_and_interleaved_equals_the_detector() {
    let cloud = common::scene(97, 61, 11);
    let n = cloud.len();
    let want = Detector::new(Backend::Cpu, Preset::Kinect.params()).unwrap().detect(&cloud).unwrap();
    let d = new_detector(Some("cpu"), None, 97, 61);
    let mut mask = vec![9u8; n];
    let mut r = ObsdetResult::default();
    // SAFETY: every pointer covers the length passed with it.
    unsafe {
        let s =
            obsdet_detect_xyz(d, cloud.x.as_ptr(), cloud.y.as_ptr(), cloud.z.as_ptr(), n, mask.as_mut_ptr(), n, &mut r);
        assert_eq!(s, ObsdetStatus::Ok, "{}", last_error());
        assert_eq!(last_error(), "");
        assert!(mask == want.mask.data);
        assert_eq!((r.obstacles, r.valid, r.np), (want.mask.count() as u64, want.valid as u64, want.np));
        assert_eq!(r.compute_ms, -1.0, "no GPU stages on the CPU");
        for stride in [3usize, 4, 8] {
            let mut xyz = vec![f32::NAN; (n - 1) * stride + 3];
            for i in 0..n {
                xyz[i * stride..i * stride + 3].copy_from_slice(&cloud.point(i));
            }
            mask.fill(7);
            let s = obsdet_detect_xyz_interleaved(d, xyz.as_ptr(), xyz.len(), stride, mask.as_mut_ptr(), n, &mut r);
            assert_eq!(s, ObsdetStatus::Ok, "stride {stride}: {}", last_error());
            assert!(mask == want.mask.data, "stride {stride}");
        }
        obsdet_detector_free(d);
    }
}

#[test]
fn bad_calls_return_codes_with_messages_and_never_crash() {
    let camera = ObsdetCamera { fx: 80.0, fy: 80.0, cx: 20.0, cy: 15.0 };
    let d = new_detector(None, Some(camera), 40, 30);
    let no_camera = new_detector(None, None, 40, 30);
    let n = 1200;
    let (depth, depth_m, mut mask) = (vec![1000u16; n], vec![1.0f32; n], vec![0u8; n]);
    let xyz = vec![1.0f32; n * 3];
    let m = mask.as_mut_ptr();
    let null_f = std::ptr::null::<f32>();
    // Each call's status and, right after it, its message.
    let check = |got: ObsdetStatus, want: ObsdetStatus, needle: &str| {
        let message = last_error();
        assert_eq!(got, want, "{needle}: {message}");
        assert!(message.contains(needle), "{message:?} lacks {needle:?}");
    };
    // SAFETY: lengths match the buffers wherever a pointer is not NULL;
    // the wrong lengths passed are smaller than the buffers (or refused
    // before any read: usize::MAX).
    unsafe {
        check(
            obsdet_detect_depth_u16(std::ptr::null_mut(), depth.as_ptr(), n, 1000.0, m, n, std::ptr::null_mut()),
            ObsdetStatus::NullPointer,
            "detector",
        );
        check(
            obsdet_detect_depth_u16(d, std::ptr::null(), n, 1000.0, m, n, std::ptr::null_mut()),
            ObsdetStatus::NullPointer,
            "depth",
        );
        check(
            obsdet_detect_depth_u16(d, depth.as_ptr(), n, 1000.0, std::ptr::null_mut(), n, std::ptr::null_mut()),
            ObsdetStatus::NullPointer,
            "mask",
        );
        check(
            obsdet_detect_depth_u16(d, depth.as_ptr(), n - 40, 1000.0, m, n, std::ptr::null_mut()),
            ObsdetStatus::BadInput,
            "40×30",
        );
        check(
            obsdet_detect_depth_u16(d, depth.as_ptr(), n, 1000.0, m, n - 1, std::ptr::null_mut()),
            ObsdetStatus::BadInput,
            "mask has 1199",
        );
        check(
            obsdet_detect_depth_u16(d, depth.as_ptr(), n, 0.0, m, n, std::ptr::null_mut()),
            ObsdetStatus::InvalidArgument,
            "depth-scale",
        );
        check(
            obsdet_detect_depth_u16(d, depth.as_ptr(), n, f64::NAN, m, n, std::ptr::null_mut()),
            ObsdetStatus::InvalidArgument,
            "depth-scale",
        );
        check(
            obsdet_detect_depth_u16(no_camera, depth.as_ptr(), n, 1000.0, m, n, std::ptr::null_mut()),
            ObsdetStatus::InvalidArgument,
            "camera",
        );
        check(
            obsdet_detect_depth_f32(d, depth_m.as_ptr(), usize::MAX, m, n, std::ptr::null_mut()),
            ObsdetStatus::BadInput,
            "addressable",
        );
        check(
            obsdet_detect_xyz(d, xyz.as_ptr(), null_f, xyz.as_ptr(), n, m, n, std::ptr::null_mut()),
            ObsdetStatus::NullPointer,
            "y is NULL",
        );
        check(
            obsdet_detect_xyz(d, xyz.as_ptr(), xyz.as_ptr(), xyz.as_ptr(), n + 1, m, n, std::ptr::null_mut()),
            ObsdetStatus::BadInput,
            "1201 values",
        );
        check(
            obsdet_detect_xyz_interleaved(d, xyz.as_ptr(), xyz.len(), 2, m, n, std::ptr::null_mut()),
            ObsdetStatus::InvalidArgument,
            "stride",
        );
        check(
            obsdet_detect_xyz_interleaved(d, xyz.as_ptr(), xyz.len(), 4, m, n, std::ptr::null_mut()),
            ObsdetStatus::BadInput,
            "stride 4 need",
        );
        check(obsdet_params_preset(c"sonar".as_ptr(), &mut kinect()), ObsdetStatus::InvalidArgument, "sonar");
        check(obsdet_params_preset(std::ptr::null(), &mut kinect()), ObsdetStatus::NullPointer, "name");
    }
    let mut out = std::ptr::dangling_mut();
    let bad = |p: ObsdetParams, out: &mut *mut ObsdetDetector| unsafe {
        obsdet_detector_new(std::ptr::null(), &p, std::ptr::null(), 40, 30, out)
    };
    assert_eq!(bad(ObsdetParams { hmax: 0.01, ..kinect() }, &mut out), ObsdetStatus::InvalidArgument);
    assert!(out.is_null(), "a failed create leaves NULL");
    // SAFETY: NULL params and out are refused, not dereferenced.
    unsafe {
        assert_eq!(
            obsdet_detector_new(std::ptr::null(), std::ptr::null(), std::ptr::null(), 4, 4, &mut out),
            ObsdetStatus::NullPointer
        );
        assert_eq!(
            obsdet_detector_new(std::ptr::null(), &kinect(), std::ptr::null(), 4, 4, std::ptr::null_mut()),
            ObsdetStatus::NullPointer
        );
        assert_eq!(
            obsdet_detector_new(std::ptr::null(), &kinect(), std::ptr::null(), 0, 4, &mut out),
            ObsdetStatus::BadInput
        );
        assert_eq!(
            obsdet_detector_new(c"vk-magic".as_ptr(), &kinect(), std::ptr::null(), 4, 4, &mut out),
            ObsdetStatus::Backend
        );
        obsdet_detector_free(std::ptr::null_mut());
        obsdet_detector_free(d);
        obsdet_detector_free(no_camera);
    }
}

#[test]
fn the_sensor_stream_equals_one_shot_calls_and_survives_size_changes() {
    let camera = obsdet::Pinhole::new(60.0, 60.0, 32.0, 24.0).unwrap();
    let params = Preset::Kinect.params();
    let mut sensor = Sensor::new(Backend::Cpu, params, Some(camera), 64, 48).unwrap();
    let mut one_shot = Detector::new(Backend::Cpu, params).unwrap();
    for seed in 1..6 {
        let scene = common::scene(64, 48, seed);
        let depth: Vec<u16> =
            scene.z.iter().map(|z| if z.is_finite() && *z > 0.0 { (z * 1000.0) as u16 } else { 0 }).collect();
        let got = sensor.detect_depth_u16(&depth, 1000.0).unwrap();
        let metres =
            io::depth::scale_depth(&io::depth::Image16 { width: 64, height: 48, data: depth }, 1000.0).unwrap();
        let cloud = obsdet::Cloud::from_depth(64, 48, &metres, &camera).unwrap();
        assert_eq!(got.mask, one_shot.detect(&cloud).unwrap().mask, "frame {seed}");
        let pts = sensor.detect_points(Points::Separate { x: &scene.x, y: &scene.y, z: &scene.z }).unwrap();
        assert_eq!(pts.mask, one_shot.detect(&scene).unwrap().mask, "points {seed}");
    }
    // A frame of another size is refused, naming both sizes.
    let other = common::scene(32, 48, 9);
    let e = sensor.detect_points(Points::Separate { x: &other.x, y: &other.y, z: &other.z }).unwrap_err();
    assert!(e.to_string().contains("1536 values") && e.to_string().contains("64×48"), "{e}");
    // One Vulkan detector fed frames whose size changes mid-stream.
    let Some(mut vk) = common::vk_detector(Backend::VkFast, params) else { return };
    for (w, h, seed) in [(64u32, 48u32, 1u64), (64, 48, 2), (33, 71, 3), (64, 48, 4), (5, 5, 5)] {
        let cloud = common::scene(w, h, seed);
        assert_eq!(vk.detect(&cloud).unwrap().mask, one_shot.detect(&cloud).unwrap().mask, "{w}×{h}");
    }
    common::assert_no_validation_messages(&mut vk);
}

#[test]
fn a_detector_in_use_by_another_thread_answers_busy() {
    let params = ObsdetParams { ht: 0.07, hmax: 0.2, theta_deg: 45.0, focal: 300.0 };
    let (w, h) = (640u32, 480u32);
    let mut det: *mut ObsdetDetector = std::ptr::null_mut();
    // SAFETY: valid pointers for the call.
    let status = unsafe { obsdet_detector_new(c"cpu-multi".as_ptr(), &params, std::ptr::null(), w, h, &mut det) };
    assert_eq!(status, ObsdetStatus::Ok);
    let scene = common::scene(w, h, 11);
    let n = (w * h) as usize;
    struct Shared(*mut ObsdetDetector);
    // SAFETY: the detector is built to be called from any thread, one at a time.
    unsafe impl Sync for Shared {}
    let shared = Shared(det);
    let start = std::sync::Barrier::new(4);
    let statuses: Vec<ObsdetStatus> = std::thread::scope(|s| {
        let runs: Vec<_> = (0..4)
            .map(|_| {
                let (shared, scene, start) = (&shared, &scene, &start);
                s.spawn(move || {
                    let mut mask = vec![0u8; n];
                    start.wait(); // all four at once: a detection takes far longer than a call's start
                                  // SAFETY: the arrays hold n values each; the mask n bytes.
                    let st = unsafe {
                        obsdet_detect_xyz(
                            shared.0,
                            scene.x.as_ptr(),
                            scene.y.as_ptr(),
                            scene.z.as_ptr(),
                            n,
                            mask.as_mut_ptr(),
                            n,
                            std::ptr::null_mut(),
                        )
                    };
                    (st, mask)
                })
            })
            .collect();
        let want = Detector::new(Backend::CpuMulti, obsdet::Params { focal: 300.0, ..Preset::Kinect.params() })
            .unwrap()
            .detect(&scene)
            .unwrap()
            .mask;
        runs.into_iter()
            .map(|r| {
                let (st, mask) = r.join().unwrap();
                if st == ObsdetStatus::Ok {
                    assert!(mask == want.data, "a detection that says OK is exact");
                }
                st
            })
            .collect()
    });
    assert!(statuses.contains(&ObsdetStatus::Ok) && statuses.contains(&ObsdetStatus::Busy), "{statuses:?}");
    assert!(statuses.iter().all(|s| matches!(s, ObsdetStatus::Ok | ObsdetStatus::Busy)), "{statuses:?}");
    // The C API refuses sizes beyond the frame cap before allocating.
    let mut none: *mut ObsdetDetector = std::ptr::null_mut();
    // SAFETY: valid pointers for the call.
    let st = unsafe { obsdet_detector_new(c"cpu".as_ptr(), &params, std::ptr::null(), 65535, 65535, &mut none) };
    assert_eq!(st, ObsdetStatus::BadInput);
    assert!(none.is_null());
    // SAFETY: from obsdet_detector_new, not used afterwards.
    unsafe { obsdet_detector_free(det) };
}

#[test]
fn robot_outputs_from_c_need_a_frame_and_report_their_sizes() {
    let params = ObsdetParams { ht: 0.07, hmax: 0.2, theta_deg: 45.0, focal: 131.25 };
    let s = common::level_scene(160, 120, 131.25, 30.0, 0.0, &common::level_objects(), None);
    let n = s.cloud.len();
    let mut det: *mut ObsdetDetector = std::ptr::null_mut();
    let mut count = 0usize;
    let mut info = ObsdetScanInfo::default();
    // SAFETY: every pointer is valid for the call; arrays hold what is passed.
    unsafe {
        assert_eq!(
            obsdet_detector_new(c"cpu-full".as_ptr(), &params, std::ptr::null(), 160, 120, &mut det),
            ObsdetStatus::Ok
        );
        let none = obsdet_detector_objects(
            det,
            0,
            std::ptr::null_mut(),
            0,
            &mut count,
            std::ptr::null_mut(),
            0,
            std::ptr::null_mut(),
        );
        assert_eq!(none, ObsdetStatus::BadInput);
        assert!(CStr::from_ptr(obsdet_last_error()).to_str().unwrap().contains("no frame yet"));
        assert_eq!(obsdet_detector_set_down(det, s.down[0], s.down[1], s.down[2]), ObsdetStatus::Ok);
        assert_eq!(obsdet_detector_set_camera_height(det, s.height), ObsdetStatus::Ok);
        assert_eq!(obsdet_detector_set_camera_height(det, -1.0), ObsdetStatus::InvalidArgument);
        let mut mask = vec![0u8; n];
        let st = obsdet_detect_xyz(
            det,
            s.cloud.x.as_ptr(),
            s.cloud.y.as_ptr(),
            s.cloud.z.as_ptr(),
            n,
            mask.as_mut_ptr(),
            n,
            std::ptr::null_mut(),
        );
        assert_eq!(st, ObsdetStatus::Ok);
        // Objects: the count even beyond the capacity; labels of the frame's size.
        let mut labels = vec![0u32; n];
        let mut frame = ObsdetObstacleFrame::Camera;
        let st =
            obsdet_detector_objects(det, 0, std::ptr::null_mut(), 0, &mut count, labels.as_mut_ptr(), n, &mut frame);
        assert_eq!(st, ObsdetStatus::Ok);
        assert!(count > 0 && frame == ObsdetObstacleFrame::Level && labels.contains(&1));
        let mut objects = vec![ObsdetObject::default(); count];
        let st = obsdet_detector_objects(
            det,
            0,
            objects.as_mut_ptr(),
            count,
            &mut count,
            labels.as_mut_ptr(),
            n - 1,
            &mut frame,
        );
        assert_eq!(st, ObsdetStatus::BadInput, "a label array of the wrong size");
        let st = obsdet_detector_objects(
            det,
            0,
            objects.as_mut_ptr(),
            count,
            &mut count,
            std::ptr::null_mut(),
            0,
            &mut frame,
        );
        assert_eq!(st, ObsdetStatus::Ok);
        assert!(objects.iter().all(|o| o.height_m.is_finite() && o.points > 0), "camera height given: heights known");
        // Scan: a first call reports its size.
        assert_eq!(
            obsdet_detector_scan(det, f64::NAN, f64::NAN, 1.0, std::ptr::null_mut(), 0, &mut info),
            ObsdetStatus::BadInput
        );
        let mut ranges = vec![0f32; info.count as usize];
        let st = obsdet_detector_scan(det, f64::NAN, f64::NAN, 1.0, ranges.as_mut_ptr(), ranges.len(), &mut info);
        assert_eq!(st, ObsdetStatus::Ok);
        assert!(ranges.iter().any(|r| r.is_finite()) && (info.angle_increment - 1f64.to_radians()).abs() < 1e-12);
        let mut g = ObsdetGridInfo::default();
        assert_eq!(obsdet_detector_grid(det, 0.1, std::ptr::null_mut(), 0, &mut g), ObsdetStatus::BadInput);
        let mut cells = vec![0i8; (g.width * g.height) as usize];
        assert_eq!(obsdet_detector_grid(det, 0.1, cells.as_mut_ptr(), cells.len(), &mut g), ObsdetStatus::Ok);
        assert!(cells.contains(&100) && cells.contains(&0) && g.resolution == 0.1);
        obsdet_detector_free(det);
    }
}
