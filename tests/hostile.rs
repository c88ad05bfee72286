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

/// Files whose headers claim far more than they hold, each read by the
/// obsdet binary in a child process limited to 1 GiB of address space:
/// a clean error (exit 1), never an abort (`memory allocation failed`,
/// exit 134) or a signal.
#[test]
fn hostile_files_never_abort_under_a_memory_limit() {
    let dir = common::out_dir("hostile-rlimit");
    let header = |w: u32, h: u32, data: &str| {
        format!(
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {w}\nHEIGHT {h}\nPOINTS {}\nDATA {data}\n",
            w as u64 * h as u64
        )
        .into_bytes()
    };
    let compressed = |w: u32, h: u32| {
        let mut b = header(w, h, "binary_compressed");
        b.extend_from_slice(&16u32.to_le_bytes());
        b.extend_from_slice(&(w.wrapping_mul(h).wrapping_mul(12)).to_le_bytes());
        b.extend_from_slice(&[0u8; 16]);
        b
    };
    let files: Vec<(&str, Vec<u8>)> = vec![
        ("16384sq-compressed.pcd", compressed(16384, 16384)),
        ("8192sq-compressed.pcd", compressed(8192, 8192)),
        ("8192sq-binary.pcd", [header(8192, 8192, "binary"), vec![0u8; 64]].concat()),
        ("8192sq-ascii.pcd", [header(8192, 8192, "ascii"), b"1 2 3\n".to_vec()].concat()),
        (
            "huge-height.png",
            std::fs::read(
                std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz-regressions/png16-huge-height.png"),
            )
            .unwrap(),
        ),
    ];
    for (name, bytes) in files {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let o = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!(
                "ulimit -v 1048576 && exec '{}' detect '{}' {}",
                env!("CARGO_BIN_EXE_obsdet"),
                path.display(),
                if name.ends_with(".png") { "--fx 500 --fy 500 --cx 1 --cy 1" } else { "" }
            ))
            .output()
            .unwrap();
        let t = common::text(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {:?} {t}", o.status);
        assert!(t.contains("obsdet: error:") && !t.contains("memory allocation"), "{name}: {t}");
    }
}
