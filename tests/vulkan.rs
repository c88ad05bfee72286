//! Vulkan kernels on lavapipe (or whatever device there is), validation on:
//! vk-k1 == cpu-k1, vk-k2 == cpu-k2, vk-k3 == cpu-multi, vk-fast == cpu
//! (== cpu-multi), bit for bit.
#![cfg(feature = "vulkan")]
mod common;
use obsdet::vk::upload::{PaddedLayout, PLANES, SENTINEL};
use obsdet::{Backend, Cloud, Detector, Down, Level, Mask, Params, Preset};

fn cpu(cloud: &Cloud, params: Params, b: Backend) -> Mask {
    Detector::new(b, params).unwrap().detect(cloud).unwrap().mask
}

/// Each vk backend against its CPU twin on `clouds`; one detector (and
/// engine) per backend and parameter set, reused across clouds.
fn check(backends: &[Backend], clouds: &[(String, Cloud, Params)]) {
    check_laid_out(backends, clouds, None)
}

/// [`check`] with the kernels laid out for `lanes` lanes.
fn check_laid_out(backends: &[Backend], clouds: &[(String, Cloud, Params)], lanes: Option<u32>) {
    for &b in backends {
        let mut detectors: Vec<(Params, Detector)> = vec![];
        for (name, cloud, params) in clouds {
            if !detectors.iter().any(|(p, _)| p == params) {
                let Some(mut d) = common::vk_detector_for(b, *params, lanes) else { return };
                if let Some(l) = lanes {
                    let shape = d.engine().expect("a vk detector").shape();
                    assert_eq!((shape.lanes, shape.workgroup), (l, 4 * l), "{b}: {shape:?}");
                }
                detectors.push((*params, d));
            }
            let det = &mut detectors.iter_mut().find(|(p, _)| p == params).unwrap().1;
            let got = det.detect(cloud).unwrap();
            let want = cpu(cloud, *params, b.cpu_twin());
            assert!(
                got.mask == want,
                "{name}: {b} vs {}: differ at {:?} ({} vs {})",
                b.cpu_twin(),
                got.mask.first_differences(&want, 5),
                got.mask.count(),
                want.count()
            );
            let stages = got.stages.expect("lavapipe has timestamps");
            assert!(stages.compute_ns > 0.0, "{name}: {stages:?}");
            // One stamp per dispatch, named after its shader, within compute.
            let names: Vec<&str> = stages.dispatches().iter().map(|d| d.0).collect();
            let want_names: Vec<&str> = b.kernel().unwrap().passes().iter().map(|p| p.name).collect();
            assert_eq!(names, want_names, "{name}: {stages:?}");
            let sum: f64 = stages.dispatches().iter().map(|d| d.1).sum();
            assert!(sum > 0.0 && sum <= stages.compute_ns * (1.0 + 1e-9), "{name}: {stages:?}");
            common::assert_no_validation_messages(det);
        }
    }
}

fn scenes() -> Vec<(String, Cloud, Params)> {
    let k = Preset::Kinect.params();
    let mut v = vec![];
    for (w, h, seed) in [(637u32, 479u32, 1u64), (97, 61, 2), (1, 1, 3), (1, 40, 4), (40, 1, 5), (13, 200, 6)] {
        v.push((format!("scene {w}×{h}"), common::scene(w, h, seed), k));
    }
    // Near points: windows larger than 64 and than the image.
    let mut near = common::scene(120, 90, 7);
    for z in near.z.iter_mut().step_by(3) {
        *z *= 0.05;
    }
    v.push(("near".into(), near, k));
    let n = 30 * 20;
    v.push(("all invalid".into(), Cloud::new(30, 20, vec![f32::NAN; n], vec![0.0; n], vec![-1.0; n]).unwrap(), k));
    v
}

#[test]
fn k1_on_generated_scenes() {
    check(&[Backend::VkK1], &scenes());
}

#[test]
fn k2_on_generated_scenes() {
    check(&[Backend::VkK2], &scenes());
}

#[test]
fn k3_on_generated_scenes() {
    let mut s = scenes();
    s[0].1 = s[0].1.decimated(2).unwrap(); // 318×239: K3 on lavapipe is slow
    check(&[Backend::VkK3], &s);
}

/// The layouts of 32- and 64-lane GPUs (NVIDIA, AMD) on this device:
/// work-groups of 128 and 256 invocations and K3's rounding for L = 32 and
/// 64. No shader relies on the hardware's subgroups, so every mask must be
/// the same as its CPU twin's.
#[test]
fn every_kernel_laid_out_for_32_and_64_lanes() {
    let mut s = scenes();
    s[0].1 = s[0].1.decimated(2).unwrap();
    for lanes in [32, 64] {
        check_laid_out(
            &[Backend::VkK1, Backend::VkK2, Backend::VkK3, Backend::VkFast, Backend::VkFull],
            &s,
            Some(lanes),
        );
    }
}

#[test]
fn fast_on_generated_and_adversarial_scenes() {
    let mut s = scenes();
    let k = Preset::Kinect.params();
    for (name, cloud) in common::adversarial_scenes() {
        for params in [k, Preset::Stereo.params(), Params { theta_deg: 80.0, ..k }, Params { theta_deg: 5.0, ..k }] {
            s.push((format!("{name} θ {}", params.theta_deg), cloud.clone(), params));
        }
    }
    check(&[Backend::VkFast], &s);
}

#[test]
fn fast_on_every_shared_frame_equals_cpu_multi() {
    let frames = real(true);
    if frames.is_empty() {
        return;
    }
    check(&[Backend::VkFast], &frames);
    // The twin is `cpu`; the policy's reference is cpu-multi.
    let (name, cloud, params) = &frames[0];
    let mut d = common::vk_detector(Backend::VkFast, *params).unwrap();
    assert!(d.detect(cloud).unwrap().mask == cpu(cloud, *params, Backend::CpuMulti), "{name}");
}

fn real(full_res: bool) -> Vec<(String, Cloud, Params)> {
    common::real_frames()
        .into_iter()
        .map(|f| {
            if full_res {
                (f.name.to_string(), f.cloud, f.params)
            } else {
                // Half resolution with half the focal length: the same scene.
                let params = Params { focal: f.params.focal / 2.0, ..f.params };
                (format!("{} (half)", f.name), f.cloud.decimated(2).unwrap(), params)
            }
        })
        .collect()
}

#[test]
fn k1_k2_on_every_shared_frame() {
    let frames = real(true);
    if !frames.is_empty() {
        check(&[Backend::VkK1, Backend::VkK2], &frames);
    }
}

#[test]
fn k3_on_every_shared_frame() {
    let frames = real(false);
    if !frames.is_empty() {
        check(&[Backend::VkK3], &frames);
    }
}

#[test]
fn region_copy_upload_keeps_the_sentinel_padding() {
    let Some(mut d) = common::vk_detector(Backend::VkK1, Preset::Kinect.params()) else { return };
    for (w, h) in [(37u32, 23u32), (64, 64), (37, 23), (5, 90)] {
        let cloud = common::scene(w, h, (w * h) as u64);
        d.detect(&cloud).unwrap();
        let engine = d.engine().unwrap();
        let layout = engine.padded_layout().unwrap();
        assert_eq!(layout, PaddedLayout::new(w, h));
        let device = engine.download_cloud().unwrap();
        assert_eq!(device.len() as u64, PLANES as u64 * layout.plane);
        let planes = [&cloud.x, &cloud.y, &cloud.z];
        let mut interior = 0;
        for (i, &v) in device.iter().enumerate() {
            let (k, rest) = ((i as u64 / layout.plane) as u32, i as u64 % layout.plane);
            let (row, col) = (
                (rest / layout.pitch as u64) as i64 - layout.pad_top as i64,
                (rest % layout.pitch as u64) as i64 - layout.pad_x as i64,
            );
            // Plane 3 (the level frame's window depth) is never written
            // in the camera frame.
            if k < 3 && row >= 0 && col >= 0 && col < w as i64 {
                let host = planes[k as usize][(row as u32 * w + col as u32) as usize];
                assert!(v.to_bits() == host.to_bits(), "{w}×{h} plane {k} ({col}, {row}): {v} vs {host}");
                interior += 1;
            } else {
                assert_eq!(v.to_bits(), SENTINEL, "{w}×{h}: padding at plane {k} ({col}, {row}) overwritten");
            }
        }
        assert_eq!(interior, 3 * (w * h) as usize);
        common::assert_no_validation_messages(&mut d);
    }
}

#[test]
fn the_cli_falls_back_to_the_cpu_without_a_device() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_obsdet"))
        .args([
            "detect",
            "data/milk_cartoon_depth_mm.png",
            "--camera",
            "data/cameras/milk_cartoon_depth_mm.toml",
            "--backend",
            "vk-k3",
        ])
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "an explicit vk backend without a device must fail");
    assert!(err.contains("vulkan:") && err.trim_end().lines().count() == 1, "{err}");
    let info = std::process::Command::new(env!("CARGO_BIN_EXE_obsdet"))
        .args(["info"])
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .output()
        .unwrap();
    assert!(
        String::from_utf8_lossy(&info.stdout).contains("no Vulkan device"),
        "{}",
        String::from_utf8_lossy(&info.stdout)
    );
}

#[test]
fn info_shows_the_layout_and_its_lanes_override() {
    let info = |lanes: Option<&str>| {
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_obsdet"));
        cmd.arg("info");
        if let Some(l) = lanes {
            cmd.env("OBSDET_VK_LANES", l);
        }
        cmd.output().unwrap()
    };
    let bad = info(Some("48"));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && err.contains("OBSDET_VK_LANES") && err.contains("\"48\""), "{err}");
    let plain = String::from_utf8_lossy(&info(None).stdout).to_string();
    if plain.contains("no Vulkan device") {
        assert!(std::env::var_os("CI").is_none(), "CI needs a Vulkan device: {plain}");
        return;
    }
    assert!(plain.contains("kernels laid out for"), "{plain}");
    let out = String::from_utf8_lossy(&info(Some("64")).stdout).to_string();
    assert!(out.contains("kernels laid out for 64 lanes: work-groups of 256"), "{out}");
}

#[test]
fn pipelined_stream_equals_one_shot_calls_and_survives_size_changes() {
    let params = Preset::Kinect.params();
    let Some(mut d) = common::vk_detector(Backend::VkFast, params) else { return };
    let frames: Vec<Cloud> = [(64u32, 48u32), (64, 48), (33, 71), (64, 48), (5, 5), (64, 48), (97, 61)]
        .iter()
        .enumerate()
        .map(|(i, &(w, h))| common::scene(w, h, i as u64 + 1))
        .collect();
    let want: Vec<Mask> = frames.iter().map(|c| cpu(c, params, Backend::CpuMulti)).collect();
    for depth in 1..=3 {
        let mut stream = d.pipelined(depth).unwrap();
        let mut got = vec![];
        for (i, cloud) in frames.iter().enumerate() {
            got.extend(stream.push(cloud).unwrap());
            assert_eq!(got.len(), (i + 2).saturating_sub(depth), "depth {depth}: frames in flight after push {i}");
        }
        got.extend(stream.finish().unwrap());
        assert_eq!(got.len(), frames.len(), "depth {depth}: every frame comes back");
        for (i, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!(g.mask == *w, "depth {depth}, frame {i}: differs from cpu-multi");
            assert!(g.stages.is_some());
        }
    }
    // Frames left in flight are collected when the stream is dropped.
    let mut stream = d.pipelined(3).unwrap();
    assert!(stream.push(&frames[0]).unwrap().is_none());
    assert!(stream.push(&frames[1]).unwrap().is_none());
    drop(stream);
    assert!(d.detect(&frames[2]).unwrap().mask == want[2]);
    assert!(d.pipelined(0).is_err() && d.pipelined(4).is_err());
    common::assert_no_validation_messages(&mut d);
    // A CPU backend returns each detection at once.
    let mut cpu_d = Detector::new(Backend::Cpu, params).unwrap();
    let mut s = cpu_d.pipelined(1).unwrap();
    assert!(s.push(&frames[0]).unwrap().unwrap().mask == want[0]);
}

/// vk-fast in the level frame equals `cpu` there, on every shared frame
/// (its floor estimate's orientation), tilted scenes and the adversarial
/// scenes under a tilt, laid out for the device's lanes and for 32 and 64.
#[test]
fn fast_in_the_level_frame_equals_cpu() {
    use obsdet::level::floor;
    let k = Preset::Kinect.params();
    let tilt = Level::Given(Down::from_pitch_roll(35.0, -10.0).unwrap());
    let mut cases: Vec<(String, Cloud, Params, Level)> = vec![];
    for (pitch, roll) in [(46.0, 0.0), (20.0, 25.0)] {
        let s = common::level_scene(320, 240, 262.5, pitch, roll, &common::level_objects(), Some(9));
        let down = Down::new(s.down[0], s.down[1], s.down[2]).unwrap();
        cases.push((format!("scene {pitch}/{roll}"), s.cloud, Params { focal: 262.5, ..k }, Level::Given(down)));
    }
    for (name, cloud) in common::adversarial_scenes() {
        cases.push((format!("{name} tilted"), cloud, k, tilt));
    }
    for (name, cloud, params) in real(true) {
        let level = floor::estimate(&cloud).map_or(tilt, |p| Level::Given(p.down()));
        cases.push((name, cloud, params, level));
    }
    for lanes in [None, Some(32), Some(64)] {
        let mut detectors: Vec<(Params, Detector)> = vec![];
        for (i, (name, cloud, params, level)) in cases.iter().enumerate() {
            if lanes.is_some() && i >= 2 + common::adversarial_scenes().len() {
                break; // the shared frames once, at the device's own layout
            }
            if !detectors.iter().any(|(p, _)| p == params) {
                let Some(d) = common::vk_detector_for(Backend::VkFast, *params, lanes) else { return };
                detectors.push((*params, d));
            }
            let det = &mut detectors.iter_mut().find(|(p, _)| p == params).unwrap().1;
            let got = det.detect_with(cloud, *level).unwrap().mask;
            let want = Detector::new(Backend::Cpu, *params).unwrap().detect_with(cloud, *level).unwrap().mask;
            assert!(got == want, "{name} ({lanes:?} lanes): differ at {:?}", got.first_differences(&want, 5));
            // The camera frame right after a level frame: the planes switch back.
            let camera = det.detect_with(cloud, Level::Camera).unwrap().mask;
            assert!(camera == cpu(cloud, *params, Backend::Cpu), "{name}: camera frame after the level frame");
            common::assert_no_validation_messages(det);
        }
    }
}

/// With VK_EXT_debug_utils (the loader offers it on every Vulkan 1.3
/// system), pipelines, buffers and frame slots carry names for validation
/// messages and GPU profilers.
#[test]
fn vulkan_objects_carry_names() {
    let Some(mut d) = common::vk_detector(Backend::VkFast, Preset::Kinect.params()) else { return };
    d.detect(&common::scene(40, 30, 7)).unwrap();
    let names = d.engine().unwrap().object_names();
    if names.is_empty() {
        // Only a loader without the extension gives no names: say so in CI.
        assert!(std::env::var_os("CI").is_none(), "no object was named");
        return;
    }
    for kernel in obsdet::vk::kernels::Kernel::ALL {
        for pass in kernel.passes() {
            assert!(names.iter().any(|n| n == pass.name), "pipeline {}: {names:?}", pass.name);
        }
    }
    for wanted in ["cloud", "staging", "marks", "readback", "scratch", "rounding table", "frame slot 0 commands"] {
        assert!(names.iter().any(|n| n == wanted), "{wanted}: {names:?}");
    }
}

/// vk-full's mask against cpu-full's, bit for bit, in `level`: one detector
/// of each per parameter set, both fed the same frames in the same order
/// (a frame without a floor keeps the last estimate).
fn check_full(cases: &[(String, Cloud, Params, Level)]) {
    let mut pairs: Vec<(Params, Detector, Detector)> = vec![];
    for (name, cloud, params, level) in cases {
        if !pairs.iter().any(|(p, ..)| p == params) {
            let Some(d) = common::vk_detector(Backend::VkFull, *params) else { return };
            pairs.push((*params, d, Detector::new(Backend::CpuFull, *params).unwrap()));
        }
        let (_, d, reference) = pairs.iter_mut().find(|(p, ..)| p == params).unwrap();
        let got = d.detect_with(cloud, *level).unwrap();
        let want = reference.detect_with(cloud, *level).unwrap();
        assert_eq!(got.level.rotation, want.level.rotation, "{name}: the same orientation");
        assert!(
            got.mask == want.mask,
            "{name}: vk-full vs cpu-full differ at {:?} ({} vs {})",
            got.mask.first_differences(&want.mask, 5),
            got.mask.count(),
            want.mask.count()
        );
        common::assert_no_validation_messages(d);
    }
}

/// vk-full is cpu-full on the GPU: generated and adversarial scenes (and
/// the all-pairs definition on small ones), every shared frame in the camera
/// and the level frame, tilted scenes.
#[test]
fn full_equals_cpu_full_in_both_frames() {
    let k = Preset::Kinect.params();
    let mut cases = vec![];
    for (name, cloud, params) in scenes() {
        cases.push((name.clone(), cloud.clone(), params, Level::Camera));
        cases.push((format!("{name}, level"), cloud, params, Level::Auto));
    }
    for (name, cloud) in common::adversarial_scenes() {
        for params in [k, Preset::Stereo.params(), Params { theta_deg: 80.0, ..k }, Params { theta_deg: 5.0, ..k }] {
            cases.push((format!("{name} θ {}", params.theta_deg), cloud.clone(), params, Level::Camera));
        }
    }
    for (pitch, roll) in [(30.0, 0.0), (45.0, 12.0)] {
        let s = common::level_scene(320, 240, 262.5, pitch, roll, &[], Some(3));
        let down = Level::Given(Down::from_pitch_roll(pitch, roll).unwrap());
        cases.push((format!("tilted {pitch}/{roll}"), s.cloud, Params { focal: 262.5, ..k }, down));
    }
    for (name, cloud, params) in real(true) {
        cases.push((name.clone(), cloud.clone(), params, Level::Camera));
        cases.push((format!("{name}, level"), cloud, params, Level::Auto));
    }
    check_full(&cases);
    // Small clouds against the definition itself (every pair).
    let Some(mut d) = common::vk_detector(Backend::VkFull, k) else { return };
    for (w, h, seed) in [(23u32, 17u32, 11u64), (40, 9, 12)] {
        let c = common::scene(w, h, seed);
        let all = obsdet::cpu::full::brute_force(&c, &c, &k.derived().predicate);
        assert!(d.detect(&c).unwrap().mask == all, "{w}×{h}: vk-full vs all pairs");
    }
}

/// The six KITTI scans (unorganized, 360°, valid by range) in the level
/// frame of the floor estimate, lidar preset: vk-full equals cpu-full.
#[test]
fn full_on_the_lidar_scans_equals_cpu_full() {
    let mut cases = vec![];
    for i in 0..6 {
        let Some(scan) = common::shared(&format!("lidar/{i:06}.bin")) else { return };
        let f = obsdet::io::load(&scan, &Default::default()).unwrap();
        cases.push((format!("scan {i}"), f.cloud, Preset::Lidar.params(), Level::Auto));
    }
    check_full(&cases);
}
