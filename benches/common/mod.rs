//! The shared Kinect frames for the benches. `OBSDET_BENCH_FRAMES=milk,tum`
//! picks frames (default: all three), `OBSDET_BENCH_HALF=1` halves their
//! resolution and the focal length (the same scene, a quarter the pixels,
//! windows half as wide: for quick runs on slow devices). [`kitti`] is the
//! KITTI stereo frame.
use obsdet::io::{self, CameraFile, ImageOptions};
use obsdet::{Cloud, Params, Preset};
use std::path::PathBuf;

pub struct Frame {
    pub name: &'static str,
    pub cloud: Cloud,
    pub params: Params,
}

pub fn frames() -> Vec<Frame> {
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/kinect");
    let kinect =
        CameraFile { fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5, depth_scale: 1000.0, baseline: None, size: None };
    let wanted = std::env::var("OBSDET_BENCH_FRAMES").unwrap_or_else(|_| "milk,tum,grabber".into());
    let half = std::env::var("OBSDET_BENCH_HALF").is_ok_and(|v| v == "1");
    let all = [
        ("milk", "milk_cartoon_depth_mm.png", kinect.clone()),
        ("tum", "tum_depth.png", CameraFile { depth_scale: 5000.0, ..kinect.clone() }),
        ("grabber", "grabber_depth_mm.tiff", CameraFile { cx: 320.0, cy: 240.0, ..kinect }),
    ];
    let params = Params { focal: 525.0, ..Preset::Kinect.params() };
    all.into_iter()
        .filter(|(name, ..)| wanted.split(',').any(|w| w == *name))
        .filter_map(|(name, file, camera)| {
            match io::load(
                &data.join(file),
                &ImageOptions { camera: Some(camera), disparity: false, ..Default::default() },
            ) {
                Ok(f) if half => Some(Frame {
                    name,
                    cloud: f.cloud.decimated(2).unwrap(),
                    params: Params { focal: 262.5, ..params },
                }),
                Ok(f) => Some(Frame { name, cloud: f.cloud, params }),
                Err(e) => {
                    eprintln!("skipping {name}: {e}");
                    None
                }
            }
        })
        .collect()
}

/// The KITTI stereo frame (1242×375 disparities, a fifth of them valid)
/// with the kinect preset's thresholds and the frame's own focal length,
/// as the README's KITTI timings; `None` (and a line saying why) if it
/// cannot be read, or when `OBSDET_BENCH_FRAMES` does not name `kitti`
/// (it is then not wanted; the default names it). Never halved.
// Only benches/cpu.rs times it; the other benches share this module.
#[allow(dead_code)]
pub fn kitti() -> Option<Frame> {
    let wanted = std::env::var("OBSDET_BENCH_FRAMES").map_or(true, |w| w.split(',').any(|w| w == "kitti"));
    if !wanted {
        return None;
    }
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/stereo/kitti2015_000005_10_disparity.png");
    let (fx, cx, cy) = (721.5377, 609.5593, 172.854);
    let camera = CameraFile { fx, fy: fx, cx, cy, depth_scale: 1000.0, baseline: Some(0.5327), size: None };
    match io::load(&path, &ImageOptions { camera: Some(camera), disparity: true, ..Default::default() }) {
        Ok(f) => Some(Frame { name: "kitti", cloud: f.cloud, params: Params { focal: fx, ..Preset::Kinect.params() } }),
        Err(e) => {
            eprintln!("skipping kitti: {e}");
            None
        }
    }
}
