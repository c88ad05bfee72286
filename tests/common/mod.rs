//! Shared helpers: the real frames of ../shared/data and generated scenes.
#![allow(dead_code)]
use obsdet::io::{self, CameraFile, ImageOptions};
use obsdet::{Cloud, Params, Preset};
use std::path::PathBuf;
use std::process::{Command, Output};

/// The obsdet binary run with `args`.
pub fn obsdet(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_obsdet")).args(args).output().expect("obsdet runs")
}

/// A fresh folder for one test's outputs.
pub fn out_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("obsdet-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// stdout and stderr of a run, for assertion messages.
pub fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// `../shared/data/<rel>`, or `None` (test skipped) when it is missing
/// outside CI. In CI a missing file fails the test with its name.
pub fn shared(rel: &str) -> Option<PathBuf> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(rel);
    if path.exists() {
        return Some(path);
    }
    if std::env::var_os("CI").is_some() {
        panic!("shared data file missing: {}", path.display());
    }
    eprintln!("skipped: shared data file missing: {}", path.display());
    None
}

pub fn kinect_camera() -> CameraFile {
    CameraFile { fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5, depth_scale: 1000.0, baseline: None }
}

/// The KITTI 2015 left camera and the rig's baseline (calib file).
pub fn kitti_camera() -> CameraFile {
    CameraFile { fx: 721.5377, fy: 721.5377, cx: 609.5593, cy: 172.854, depth_scale: 1000.0, baseline: Some(0.5327) }
}

/// A real frame with the preset and focal the README uses for it.
pub struct RealFrame {
    pub name: &'static str,
    pub cloud: Cloud,
    pub params: Params,
}

fn image(rel: &str, camera: CameraFile, disparity: bool) -> Option<Cloud> {
    let path = shared(rel)?;
    Some(io::load(&path, &ImageOptions { camera: Some(camera), disparity }).unwrap().cloud)
}

/// Every frame of ../shared/data that is present, as a cloud.
pub fn real_frames() -> Vec<RealFrame> {
    let kinect = Preset::Kinect.params();
    let stereo = Preset::Stereo.params();
    let mut frames = vec![];
    let mut add = |name, cloud: Option<Cloud>, params| {
        if let Some(cloud) = cloud {
            frames.push(RealFrame { name, cloud, params })
        }
    };
    add("milk_cartoon.pcd", shared("kinect/milk_cartoon.pcd").map(|p| io::pcd::read(&p).unwrap()), kinect);
    add("milk_cartoon_depth_mm.png", image("kinect/milk_cartoon_depth_mm.png", kinect_camera(), false), kinect);
    add(
        "tum_depth.png",
        image("kinect/tum_depth.png", CameraFile { depth_scale: 5000.0, ..kinect_camera() }, false),
        kinect,
    );
    let grabber = CameraFile { cx: 320.0, cy: 240.0, ..kinect_camera() };
    add("grabber_depth_mm.tiff", image("kinect/grabber_depth_mm.tiff", grabber, false), kinect);
    add("mug_table_stereo.pcd", shared("stereo/mug_table_stereo.pcd").map(|p| io::pcd::read(&p).unwrap()), stereo);
    let kitti = kitti_camera();
    add("kitti2015_000005_10_disparity.png", image("stereo/kitti2015_000005_10_disparity.png", kitti, true), stereo);
    frames
}

/// A tiny deterministic generator (xorshift), so scenes need no crate.
pub struct Rng(pub u64);
impl Rng {
    pub fn next_f32(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A generated scene: a tilted floor with boxes, steps and ramps, noise,
/// NaN holes and zero depths, seen by a pinhole camera.
pub fn scene(width: u32, height: u32, seed: u64) -> Cloud {
    let mut rng = Rng(seed | 1);
    let (fx, cx, cy) = (width as f32 * 0.8, width as f32 / 2.0, height as f32 / 2.0);
    let n = (width * height) as usize;
    let (mut x, mut y, mut z) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    for v in 0..height {
        for u in 0..width {
            let i = (v * width + u) as usize;
            let (fu, fv) = ((u as f32 - cx) / fx, (v as f32 - cy) / fx);
            // Floor 0.5 m below the camera axis, seen from above; boxes in
            // vertical bands, closer to the camera.
            let band = (u * 7 / width) as f32;
            let mut depth = if fv > 0.05 { 0.5 / fv.max(0.08) } else { 4.0 + fu };
            if (u * 7 / width) % 2 == 1 && fv > -0.2 {
                depth = depth.min(0.8 + 0.4 * band);
            }
            depth += 0.004 * (rng.next_f32() - 0.5);
            let r = rng.next_f32();
            if r < 0.02 {
                depth = f32::NAN;
            } else if r < 0.03 {
                depth = 0.0;
            }
            z[i] = depth;
            x[i] = fu * depth;
            y[i] = fv * depth;
        }
    }
    Cloud::new(width, height, x, y, z).unwrap()
}

/// Adversarial scenes for pruning: a dense wall, steps whose heights
/// straddle H_T and H_max by ulps and by millimetres, noise, NaN holes,
/// zero, negative, tiny and huge depths. The wall comes first.
pub fn adversarial_scenes() -> Vec<(String, Cloud)> {
    let mut scenes: Vec<(String, Cloud)> = vec![];
    // A wall 0.8 m away facing the camera: every vertical pair in the band
    // is compatible.
    let (w, h) = (96u32, 120u32);
    let n = (w * h) as usize;
    let f = 420.0f32;
    let wall = |z: f32| -> Cloud {
        let x = (0..n).map(|i| ((i % w as usize) as f32 - 48.0) * z / f).collect();
        let y = (0..n).map(|i| (i / w as usize) as f32 * z / f).collect();
        Cloud::new(w, h, x, y, vec![z; n]).unwrap()
    };
    scenes.push(("wall".into(), wall(0.8)));
    // Steps whose heights straddle H_T and H_max by a few ulps and by mm.
    for rise in [0.0695f32, 0.07, 0.0705, 0.1995, 0.2, 0.2005, 0.35] {
        let mut c = wall(1.0);
        for i in 0..n {
            let row = i / w as usize;
            c.y[i] = if row < 60 { 0.5 - rise } else { 0.5 };
            c.z[i] = 1.0 + row as f32 * 0.002;
        }
        scenes.push((format!("step {rise}"), c));
    }
    // Noise, NaN holes, zero and negative depths, tiny and huge depths.
    let mut rng = Rng(4242);
    let mut noisy = scene(w, h, 77);
    for i in 0..n {
        let r = rng.next_f32();
        if r < 0.05 {
            noisy.y[i] = f32::NAN;
        } else if r < 0.07 {
            noisy.z[i] = -1.0;
        } else if r < 0.09 {
            noisy.z[i] = 1e-30;
        } else if r < 0.11 {
            noisy.z[i] = 1e30;
        } else if r < 0.12 {
            noisy.x[i] = f32::INFINITY;
        } else {
            noisy.y[i] += 0.05 * (rng.next_f32() - 0.5);
        }
    }
    scenes.push(("noise".into(), noisy));
    scenes
}

/// One surface of a ray-cast scene, in the camera frame (y down, metres).
#[derive(Clone, Copy, Debug)]
pub enum Surface {
    /// The plane y = `y` for z in [z0, z1).
    Horizontal { y: f32, z0: f32, z1: f32 },
    /// The plane z = `z` for y in [y0, y1] (a wall facing the camera).
    Vertical { z: f32, y0: f32, y1: f32 },
    /// Rising from (z0, y0) at `deg` degrees until `rise` metres higher.
    Ramp { z0: f32, y0: f32, deg: f32, rise: f32 },
}

/// Ray-casts `surfaces` through a pinhole camera at the origin with focal
/// `f` and principal point (width/2, 0): a consistent organized cloud, so
/// that image windows and 3-D geometry agree as for a real sensor.
pub fn raycast(width: u32, height: u32, f: f32, surfaces: &[Surface]) -> Cloud {
    let n = (width * height) as usize;
    let (mut x, mut y, mut z) = (vec![f32::NAN; n], vec![f32::NAN; n], vec![f32::NAN; n]);
    for v in 0..height {
        for u in 0..width {
            let (dx, dy) = ((u as f32 - width as f32 / 2.0) / f, v as f32 / f);
            let hit = surfaces
                .iter()
                .filter_map(|s| match *s {
                    Surface::Horizontal { y, z0, z1 } => (dy > 0.0).then(|| y / dy).filter(|&t| t >= z0 && t < z1),
                    Surface::Vertical { z, y0, y1 } => Some(z).filter(|&t| (y0..=y1).contains(&(t * dy))),
                    Surface::Ramp { z0, y0, deg, rise } => {
                        let k = deg.to_radians().tan();
                        let t = (y0 + z0 * k) / (dy + k);
                        (t >= z0 && t <= z0 + rise / k).then_some(t)
                    }
                })
                .fold(f32::INFINITY, f32::min);
            if hit.is_finite() {
                let i = (v * width + u) as usize;
                (x[i], y[i], z[i]) = (dx * hit, dy * hit, hit);
            }
        }
    }
    Cloud::new(width, height, x, y, z).unwrap()
}

/// A Vulkan detector with validation (synchronization included) on, or
/// `None` (skipped) when there is no device. With `CI` set, no device fails.
pub fn vk_detector(backend: obsdet::Backend, params: Params) -> Option<obsdet::Detector> {
    vk_detector_for(backend, params, None)
}

/// [`vk_detector`] with the kernels laid out for `lanes` lanes.
pub fn vk_detector_for(backend: obsdet::Backend, params: Params, lanes: Option<u32>) -> Option<obsdet::Detector> {
    let options = obsdet::vk::Options {
        device: std::env::var("OBSDET_VK_DEVICE").ok(),
        validate: true,
        lanes,
        ..Default::default()
    };
    match obsdet::Detector::with_vulkan(backend, params, &options) {
        Ok(d) => Some(d),
        Err(e) if std::env::var_os("CI").is_some() => panic!("CI needs a Vulkan device (lavapipe): {e}"),
        Err(e) => {
            eprintln!("skipped: no Vulkan device: {e}");
            None
        }
    }
}

/// Fails on any validation message the engine collected.
pub fn assert_no_validation_messages(d: &mut obsdet::Detector) {
    let messages = d.engine().expect("a vk detector").messages().take();
    assert!(messages.is_empty(), "validation messages:\n{}", messages.join("\n"));
}
