//! Resources over time: creating and dropping Vulkan detectors leaks no
//! object (the validation layer reports leaks at device destruction) and
//! no memory (process RSS flat); long streams keep RSS flat. The long runs
//! are ignored tests, run alone (RSS is per process):
//! `cargo test --release --test soak -- --ignored --nocapture --test-threads=1`.
#![cfg(feature = "vulkan")]
mod common;
use obsdet::{Backend, Cloud, Preset};

/// Resident set size of this process, bytes (Linux).
fn rss() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    statm.split_whitespace().nth(1).and_then(|p| p.parse::<u64>().ok()).unwrap_or(0) * 4096
}

/// Creates, uses and drops a vk detector `times` times; the RSS after the
/// first few (allocator and driver caches warm up) and at the end. With
/// `validate`, every drop must leave no validation message (leaked objects
/// are reported while the device is destroyed).
fn create_drop(times: usize, validate: bool) -> Option<(u64, u64)> {
    let cloud = common::scene(64, 48, 3);
    let options =
        obsdet::vk::Options { device: std::env::var("OBSDET_VK_DEVICE").ok(), validate, ..Default::default() };
    common::vk_detector(Backend::VkFast, Preset::Kinect.params())?;
    let mut base = 0;
    for i in 0..times {
        let mut d = obsdet::Detector::with_vulkan(Backend::VkFast, Preset::Kinect.params(), &options).unwrap();
        d.detect(&cloud).unwrap();
        let messages = d.engine().unwrap().messages();
        drop(d);
        let m = messages.take();
        assert!(m.is_empty(), "iteration {i}: validation messages:\n{}", m.join("\n"));
        if i == 4 {
            base = rss();
        }
    }
    Some((base, rss()))
}

#[test]
fn creating_and_dropping_detectors_leaks_nothing() {
    if let Some((base, end)) = create_drop(30, true) {
        // 25 engines after the warm-up: a leak of one frame's buffers each
        // (≥ 1 MB) would show; allow allocator noise.
        assert!(end < base + (8 << 20), "RSS grew from {} to {} MB", base >> 20, end >> 20);
    }
}

/// 1000 engines with validation off, RSS flat; then 1000 with it on, no
/// leaked object. (Apart: the layer keeps state of its own per device,
/// about 12 KB each here, which would hide a leak of ours. RSS is the
/// process's, so run it alone: `-- --ignored --test-threads=1`.)
#[test]
#[ignore]
fn create_and_drop_1000_times() {
    let Some((base, end)) = create_drop(1000, false) else { return };
    println!("1000 vk-fast detectors, validation off: RSS {} KB after 5, {} KB after 1000", base >> 10, end >> 10);
    // 995 engines: 2 MB is 2 KB each, far below any buffer or pipeline.
    assert!(end < base + (2 << 20), "RSS grew from {} to {} KB", base >> 10, end >> 10);
    let (base, end) = create_drop(1000, true).expect("the device is still there");
    println!("1000 vk-fast detectors, validation on: RSS {} KB after 5, {} KB after 1000", base >> 10, end >> 10);
    assert!(end < base + (16 << 20));
}

/// A 640×480 frame whose valid points are one 32×32 patch of a tilted
/// plane (`seed` shifts it): every buffer and command of a full frame,
/// little compute, so a long stream measures resources, not the device.
fn sparse_frame(seed: u64) -> Cloud {
    let (w, h) = (640usize, 480usize);
    let mut c = Cloud::new(640, 480, vec![f32::NAN; w * h], vec![f32::NAN; w * h], vec![f32::NAN; w * h]).unwrap();
    let u0 = 300 + seed as usize * 4;
    for v in 224..256 {
        for u in u0..u0 + 32 {
            let i = v * w + u;
            let z = 1.0 + 0.002 * (u - u0) as f32 + 0.01 * (v - 224) as f32;
            (c.x[i], c.y[i], c.z[i]) = ((u as f32 - 320.0) / 525.0 * z, (v as f32 - 240.0) / 525.0 * z, z);
        }
    }
    c
}

#[test]
#[ignore]
fn soak_10000_frames() {
    // OBSDET_SOAK_FRAMES overrides the count (for a quick look).
    let frames: Vec<Cloud> = (1..=4).map(sparse_frame).collect();
    for backend in [Backend::VkFast, Backend::Cpu] {
        // Without validation: the synchronization checks of 1 440 copy
        // regions a frame would dominate; leaks of Vulkan objects are the
        // create/drop tests' part.
        let Ok(mut d) = obsdet::Detector::new(backend, Preset::Kinect.params()) else {
            assert!(std::env::var_os("CI").is_none(), "CI needs a Vulkan device");
            continue;
        };
        let start = std::time::Instant::now();
        let (mut base, mut peak) = (0, 0);
        let mut stream = d.pipelined(if backend.kernel().is_some() { 3 } else { 1 }).unwrap();
        let total: usize = std::env::var("OBSDET_SOAK_FRAMES").map_or(10_000, |v| v.parse().unwrap());
        for i in 0..total {
            stream.push(&frames[i % frames.len()]).unwrap();
            if i % 1000 == 999 {
                println!("{backend}: {} frames, {:.1} s, RSS {} MB", i + 1, start.elapsed().as_secs_f64(), rss() >> 20);
            }
            if i == 100 {
                base = rss();
            }
            if i > 100 {
                peak = peak.max(rss());
            }
        }
        stream.finish().unwrap();
        let s = start.elapsed().as_secs_f64();
        println!(
            "{backend}: {total} frames of 640×480 in {s:.1} s ({:.1} frames/s), RSS {} MB after 100 frames, peak {} MB after",
            total as f64 / s,
            base >> 20,
            peak >> 20
        );
        assert!(peak < base + (16 << 20), "{backend}: RSS grew from {} to {} MB", base >> 20, peak >> 20);
    }
}
