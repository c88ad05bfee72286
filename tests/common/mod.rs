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

/// The Python of the virtual environment `make venv` makes (rosbags,
/// pypatchworkpp), or `None` (test skipped) outside CI; in CI a missing
/// one fails the test.
pub fn venv_python() -> Option<PathBuf> {
    let python = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/ros-venv/bin/python");
    if python.exists() {
        return Some(python);
    }
    if std::env::var_os("CI").is_some() {
        panic!("{} missing: `make venv` makes it (rosbags and pypatchworkpp from PyPI)", python.display());
    }
    eprintln!("skipped: no Python environment ({}); run `make venv`", python.display());
    None
}

pub fn kinect_camera() -> CameraFile {
    CameraFile { fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5, depth_scale: 1000.0, baseline: None, size: None }
}

/// The KITTI 2015 left camera and the rig's baseline (calib file).
pub fn kitti_camera() -> CameraFile {
    CameraFile {
        fx: 721.5377,
        fy: 721.5377,
        cx: 609.5593,
        cy: 172.854,
        depth_scale: 1000.0,
        baseline: Some(0.5327),
        size: None,
    }
}

/// A real frame with the preset and focal the README uses for it.
pub struct RealFrame {
    pub name: &'static str,
    pub cloud: Cloud,
    pub params: Params,
}

fn image(rel: &str, camera: CameraFile, disparity: bool) -> Option<Cloud> {
    let path = shared(rel)?;
    Some(io::load(&path, &ImageOptions { camera: Some(camera), disparity, ..Default::default() }).unwrap().cloud)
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

/// Without the `vulkan` feature there is no vk detector: the tests that
/// want one skip it (a CPU-only build runs the CPU tests).
#[cfg(not(feature = "vulkan"))]
pub fn vk_detector_for(_: obsdet::Backend, _: Params, _: Option<u32>) -> Option<obsdet::Detector> {
    None
}

/// [`vk_detector`] with the kernels laid out for `lanes` lanes.
#[cfg(feature = "vulkan")]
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
#[cfg(feature = "vulkan")]
pub fn assert_no_validation_messages(d: &mut obsdet::Detector) {
    let messages = d.engine().expect("a vk detector").messages().take();
    assert!(messages.is_empty(), "validation messages:\n{}", messages.join("\n"));
}

/// What a pixel of a [`level_scene`] shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Hit {
    None,
    Floor,
    /// `objects[i]`, on its top or a side.
    Object(usize),
    /// The sloped face of `objects[i]` (a ramp).
    Slope(usize),
}

/// A box or a ramp standing on the floor, in the level frame (x right,
/// z forward; heights up from the floor).
#[derive(Clone, Copy, Debug)]
pub struct Object {
    pub x: [f64; 2],
    pub z: [f64; 2],
    pub height: f64,
    /// A ramp rising along +z at this angle (degrees) from z[0] to
    /// `height`, then flat to z[1]; `None`: a box.
    pub ramp_deg: Option<f64>,
}

/// A generated scene seen through a tilted camera: the floor and its
/// objects, the camera `height` m above the floor, pitched nose-down by
/// `pitch_deg` and rolled by `roll_deg`.
pub struct LevelScene {
    pub cloud: Cloud,
    pub hits: Vec<Hit>,
    pub objects: Vec<Object>,
    pub height: f64,
    /// Gravity in the camera frame (docs/method.md's pitch/roll formula).
    pub down: [f64; 3],
    /// camera → level rotation used to render (f64), for ground truth.
    pub to_level: [[f64; 3]; 3],
}

/// The steps and ramps of the level-frame tests, for the kinect preset
/// (H_T 0.07, H_max 0.20, θ_T 45°): steps at H_T ± 1 cm and H_max ± 1 cm,
/// ramps at θ_T ± 2°, 0.8 m wide with 0.6 m of flat top.
pub fn level_objects() -> Vec<Object> {
    let step = |x0: f64, x1: f64, h: f64| Object { x: [x0, x1], z: [1.9, 2.3], height: h, ramp_deg: None };
    let ramp = |x0: f64, x1: f64, deg: f64| {
        let run = 0.25 / f64::tan(deg.to_radians());
        Object { x: [x0, x1], z: [3.2, 3.2 + run + 0.6], height: 0.25, ramp_deg: Some(deg) }
    };
    vec![
        step(-1.0, -0.62, 0.06),
        step(-0.4, -0.02, 0.08),
        step(0.2, 0.52, 0.19),
        step(0.72, 1.05, 0.21),
        ramp(-1.3, -0.5, 43.0),
        ramp(0.3, 1.1, 47.0),
    ]
}

/// Renders `objects` on a floor through a `width × height` pinhole camera
/// (focal `f`, principal point at the centre); `noise`: Kinect-like depth
/// noise σ(z) = 1.2 mm + 1.9 mm·(z − 0.4)² with this seed.
pub fn level_scene(
    width: u32,
    height: u32,
    f: f64,
    pitch_deg: f64,
    roll_deg: f64,
    objects: &[Object],
    noise: Option<u64>,
) -> LevelScene {
    let (a, b) = (pitch_deg.to_radians(), roll_deg.to_radians());
    // Camera axes in the level frame: R = Rx(−α)·Rz(β), built here
    // independently of the library's shortest-arc rotation.
    let rz = [[b.cos(), -b.sin(), 0.0], [b.sin(), b.cos(), 0.0], [0.0, 0.0, 1.0]];
    let rx = [[1.0, 0.0, 0.0], [0.0, a.cos(), a.sin()], [0.0, -a.sin(), a.cos()]];
    let r: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| rx[i][k] * rz[k][j]).sum()));
    // The camera's height: the optical axis meets the floor 2.5 m ahead
    // (0.8 m for a level camera), so the objects are in view at any pitch.
    let cam_h = if pitch_deg > 1.0 { 2.5 * a.tan() } else { 0.8 };
    let n = (width * height) as usize;
    let (mut x, mut y, mut z) = (vec![f32::NAN; n], vec![f32::NAN; n], vec![f32::NAN; n]);
    let mut hits = vec![Hit::None; n];
    let mut rng = Rng(0x5eed ^ noise.unwrap_or(1) | 1);
    let (cx, cy) = ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0);
    for v in 0..height {
        for u in 0..width {
            let dc = [(u as f64 - cx) / f, (v as f64 - cy) / f, 1.0];
            let d: [f64; 3] = std::array::from_fn(|i| (0..3).map(|k| r[i][k] * dc[k]).sum());
            // Level frame: y down, floor at y = cam_h; heights are cam_h − y.
            let mut best = (f64::INFINITY, Hit::None);
            if d[1] > 1e-9 {
                best = (cam_h / d[1], Hit::Floor);
            }
            for (i, o) in objects.iter().enumerate() {
                if let Some((t, slope)) = hit_object(o, cam_h, d) {
                    if t < best.0 {
                        best = (t, if slope { Hit::Slope(i) } else { Hit::Object(i) });
                    }
                }
            }
            if best.0.is_finite() && best.0 < 40.0 {
                let i = (v * width + u) as usize;
                let mut t = best.0; // camera z = t, since dc.z = 1
                if noise.is_some() {
                    let sigma = 0.0012 + 0.0019 * (t - 0.4).powi(2);
                    t += sigma * gaussian(&mut rng);
                }
                (x[i], y[i], z[i]) = ((dc[0] * t) as f32, (dc[1] * t) as f32, t as f32);
                hits[i] = best.1;
            }
        }
    }
    let down = [b.sin() * a.cos(), b.cos() * a.cos(), a.sin()];
    LevelScene {
        cloud: Cloud::new(width, height, x, y, z).unwrap(),
        hits,
        objects: objects.to_vec(),
        height: cam_h,
        down,
        to_level: r,
    }
}

/// The nearest hit of the ray `t·d` (level frame, camera at the origin,
/// floor at y = cam_h) with an object: (t, on the ramp's slope).
fn hit_object(o: &Object, cam_h: f64, d: [f64; 3]) -> Option<(f64, bool)> {
    let inside = |p: [f64; 3], eps: f64| {
        p[0] >= o.x[0] - eps && p[0] <= o.x[1] + eps && p[2] >= o.z[0] - eps && p[2] <= o.z[1] + eps
    };
    // The surface height above the floor at z (0 outside the footprint).
    let top = |zz: f64| match o.ramp_deg {
        None => o.height,
        Some(deg) => ((zz - o.z[0]) * deg.to_radians().tan()).clamp(0.0, o.height),
    };
    let mut best: Option<(f64, bool)> = None;
    let mut take = |t: f64, slope: bool| {
        if t > 1e-9 && best.is_none_or(|(b, _)| t < b) {
            best = Some((t, slope));
        }
    };
    // Top (flat part): y = cam_h − height.
    if d[1] > 1e-12 {
        let t = (cam_h - o.height) / d[1];
        let p = d.map(|c| c * t);
        let flat_from = o.ramp_deg.map_or(o.z[0], |deg| o.z[0] + o.height / deg.to_radians().tan());
        if inside(p, 1e-12) && p[2] >= flat_from {
            take(t, false);
        }
    }
    // The slope: y = cam_h − (z − z0)·tan θ.
    if let Some(deg) = o.ramp_deg {
        let k = deg.to_radians().tan();
        let denom = d[1] + d[2] * k;
        if denom.abs() > 1e-12 {
            let t = (cam_h + o.z[0] * k) / denom;
            let p = d.map(|c| c * t);
            if inside(p, 1e-12) && p[2] <= o.z[0] + o.height / k {
                take(t, true);
            }
        }
    }
    // Vertical sides x = x0, x1 and z = z0 (boxes), z1 (both).
    for (axis, value) in [(0, o.x[0]), (0, o.x[1]), (2, o.z[0]), (2, o.z[1])] {
        if d[axis].abs() < 1e-12 || (axis == 2 && value == o.z[0] && o.ramp_deg.is_some()) {
            continue;
        }
        let t = value / d[axis];
        let p = d.map(|c| c * t);
        let h = cam_h - p[1];
        if inside(p, 1e-9) && h >= 0.0 && h <= top(p[2]) {
            take(t, false);
        }
    }
    best
}

/// A standard normal deviate (Box–Muller).
fn gaussian(rng: &mut Rng) -> f64 {
    let u1 = (rng.next_f32() as f64).max(1e-7);
    let u2 = rng.next_f32() as f64;
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// Horizontal distance (level x, z) from a point to an object's footprint.
pub fn footprint_distance(o: &Object, x: f64, z: f64) -> f64 {
    let gap = |v: f64, lo: f64, hi: f64| (lo - v).max(v - hi).max(0.0);
    gap(x, o.x[0], o.x[1]).hypot(gap(z, o.z[0], o.z[1]))
}

/// Without the `vulkan` feature no vk detector exists to have messages.
#[cfg(not(feature = "vulkan"))]
pub fn assert_no_validation_messages(_: &mut obsdet::Detector) {}

/// Every backend this build has: all of them with the `vulkan` feature,
/// the CPU ones without it.
pub fn built_backends() -> Vec<obsdet::Backend> {
    obsdet::Backend::ALL.into_iter().filter(|b| cfg!(feature = "vulkan") || b.kernel().is_none()).collect()
}
