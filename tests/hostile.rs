//! Hostile values on every backend: NaN and ±inf coordinates, z ≤ 0,
//! subnormal, tiny (windows beyond the image) and huge z, 1×N and N×1
//! images, a huge image. Every backend must agree with its CPU twin, stay
//! within the full mask, never mark an invalid pixel, and never panic.
mod common;
use obsdet::{Backend, Cloud, Detector, Mask, Params, Preset};

/// A generated scene with `value` written into `axis` of every 5th pixel.
fn poisoned(w: u32, h: u32, axis: usize, value: f32, seed: u64) -> Cloud {
    let mut c = common::scene(w, h, seed);
    for i in (0..c.len()).step_by(5) {
        [&mut c.x, &mut c.y, &mut c.z][axis][i] = value;
    }
    c
}

fn hostile() -> Vec<(String, Cloud)> {
    let mut v = vec![];
    let values: [(&str, usize, f32); 13] = [
        ("NaN x", 0, f32::NAN),
        ("NaN y", 1, f32::NAN),
        ("NaN z", 2, f32::NAN),
        ("+inf x", 0, f32::INFINITY),
        ("-inf y", 1, f32::NEG_INFINITY),
        ("+inf z", 2, f32::INFINITY),
        ("z = 0", 2, 0.0),
        ("z = -0", 2, -0.0),
        ("z < 0", 2, -1.5),
        ("subnormal z", 2, 1e-40),
        ("z = 1e-30", 2, 1e-30),
        ("z = 1e30", 2, 1e30),
        ("x = 3e38", 0, 3e38),
    ];
    for (i, (name, axis, value)) in values.into_iter().enumerate() {
        v.push((format!("48×36 {name}"), poisoned(48, 36, axis, value, i as u64 + 1)));
    }
    v.push(("1×97 z = 1e-30".into(), poisoned(1, 97, 2, 1e-30, 20)));
    v.push(("97×1 NaN y".into(), poisoned(97, 1, 1, f32::NAN, 21)));
    // Every point so near that every window covers the whole image.
    let mut near = common::scene(30, 22, 22);
    near.z.iter_mut().for_each(|z| *z *= 1e-6);
    v.push(("30×22 all near".into(), near));
    v
}

fn invalid_marked(cloud: &Cloud, mask: &Mask) -> usize {
    (0..cloud.len()).filter(|&i| !cloud.is_valid(i) && mask.data[i] != 0).count()
}

#[test]
fn every_backend_survives_hostile_values() {
    let clouds = hostile();
    for params in [Preset::Kinect.params(), Params { theta_deg: 80.0, ..Preset::Stereo.params() }] {
        for (name, cloud) in &clouds {
            let full = Detector::new(Backend::CpuFull, params).unwrap().detect(cloud).unwrap().mask;
            for backend in Backend::ALL {
                let mut d = match backend.kernel() {
                    Some(_) => match common::vk_detector(backend, params) {
                        Some(d) => d,
                        None => continue,
                    },
                    None => Detector::new(backend, params).unwrap(),
                };
                let mask = d.detect(cloud).unwrap_or_else(|e| panic!("{name}: {backend}: {e}")).mask;
                let twin = Detector::new(backend.cpu_twin(), params).unwrap().detect(cloud).unwrap().mask;
                assert!(mask == twin, "{name}: {backend} differs from {}", backend.cpu_twin());
                assert_eq!(mask.count_not_in(&full), 0, "{name}: {backend} marks what cpu-full does not");
                assert_eq!(invalid_marked(cloud, &mask), 0, "{name}: {backend} marks an invalid pixel");
                if backend.kernel().is_some() {
                    common::assert_no_validation_messages(&mut d);
                }
            }
        }
    }
}

#[test]
fn a_huge_image_works_or_is_refused_before_allocating() {
    // 8192×8192, nothing valid but one short wall: 805 MB of coordinates.
    let (w, h) = (8192u32, 8192u32);
    let n = (w * h) as usize;
    let mut cloud = Cloud::new(w, h, vec![f32::NAN; n], vec![f32::NAN; n], vec![f32::NAN; n]).unwrap();
    for v in 4000..4040usize {
        let i = v * w as usize + 4000;
        (cloud.x[i], cloud.y[i], cloud.z[i]) = (0.0, v as f32 * 0.003, 1.0);
    }
    let params = Preset::Kinect.params();
    let mask = Detector::new(Backend::Cpu, params).unwrap().detect(&cloud).unwrap().mask;
    assert_eq!(invalid_marked(&cloud, &mask), 0);
    assert!(mask.count() > 0, "the wall is an obstacle");
    if let Some(mut d) = common::vk_detector(Backend::VkFast, params) {
        match d.detect(&cloud) {
            Ok(got) => assert!(got.mask == mask),
            Err(e) => assert!(e.to_string().contains("beyond this device's"), "{e}"),
        }
        // The engine stays usable after a refusal.
        let small = common::scene(40, 30, 1);
        let want = Detector::new(Backend::Cpu, params).unwrap().detect(&small).unwrap().mask;
        assert!(d.detect(&small).unwrap().mask == want);
        common::assert_no_validation_messages(&mut d);
    }
}
