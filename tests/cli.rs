//! The obsdet binary as a user runs it.
mod common;
use common::{obsdet, out_dir, text};
use std::process::Command;

#[test]
fn detect_writes_every_output() {
    let Some(input) = common::shared("kinect/grabber_depth_mm.tiff") else {
        return;
    };
    let Some(xml) = common::shared("kinect/grabber_intrinsics.xml") else {
        return;
    };
    let Some(rgb) = common::shared("kinect/grabber_rgb.tiff") else {
        return;
    };
    let dir = out_dir("cli-detect");
    let [mask, overlay, points, json] = ["mask.png", "overlay.png", "points.pcd", "report.json"].map(|f| dir.join(f));
    let o = obsdet(&[
        "detect",
        input.to_str().unwrap(),
        "--camera",
        xml.to_str().unwrap(),
        "--backend",
        "cpu-k2",
        "--rgb",
        rgb.to_str().unwrap(),
        "--mask",
        mask.to_str().unwrap(),
        "--overlay",
        overlay.to_str().unwrap(),
        "--points",
        points.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    for key in ["backend", "width", "height", "valid", "obstacles", "np", "ms", "points_per_ms"] {
        assert!(report.get(key).is_some(), "json lacks {key}");
    }
    assert_eq!(report["backend"], "cpu-k2");
    assert_eq!((report["width"].as_u64(), report["height"].as_u64()), (Some(640), Some(480)));
    // The mask PNG is exactly the mask: as many 255 pixels as obstacles.
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&mask).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    reader.next_frame(&mut buf).unwrap();
    let obstacles = report["obstacles"].as_u64().unwrap() as usize;
    assert!(obstacles > 0);
    let line = format!("{obstacles} obstacles, cpu-k2 in");
    assert!(String::from_utf8_lossy(&o.stdout).contains(&line), "stdout lacks {line:?}: {}", text(&o));
    assert_eq!(buf.iter().filter(|&&v| v == 255).count(), obstacles);
    assert_eq!(buf.iter().filter(|&&v| v == 0).count(), 640 * 480 - obstacles);
    // The points file holds exactly the obstacle points.
    assert_eq!(obsdet::io::pcd::read(&points).unwrap().len(), obstacles);
    assert_eq!(obsdet::io::png::read_rgb(&overlay).unwrap().width, 640);
}

#[test]
fn compare_prints_counts_and_recall() {
    let Some(input) = common::shared("stereo/kitti2015_000005_10_disparity.png") else {
        return;
    };
    let image = out_dir("compare").join("cmp.png");
    let o = obsdet(&[
        "compare",
        input.to_str().unwrap(),
        "--backend",
        "cpu-k1",
        "--reference",
        "cpu-full",
        "--image",
        image.to_str().unwrap(),
        "--preset",
        "stereo",
        "--disparity",
        "--baseline",
        "0.5327",
        "--fx",
        "721.5377",
        "--fy",
        "721.5377",
        "--cx",
        "609.5593",
        "--cy",
        "172.854",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("recall:") && t.contains("only cpu-k1: 0"), "{t}");
    assert!(obsdet::io::png::read_rgb(&image).unwrap().width == 1242);
}

/// The demo on the bundled frame. With a Vulkan device, the device is
/// named (so its vk rows run even on lavapipe) and lost at its first
/// submit: each vk row then says so and the CPU rows still run.
#[test]
fn demo_runs_on_the_bundled_frame_and_goes_on_when_a_vk_backend_fails() {
    let dir = out_dir("cli-demo");
    let device = common::vk_detector(obsdet::Backend::VkFast, obsdet::Preset::Kinect.params()).is_some();
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_obsdet"));
    cmd.args(["demo", "--out", dir.to_str().unwrap()]);
    if device {
        cmd.env("OBSDET_VK_DEVICE", std::env::var("OBSDET_VK_DEVICE").unwrap_or("0".into()));
        cmd.env("OBSDET_VK_FAULT", "device-lost:1");
    }
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    for b in ["cpu-full", "cpu-single", "cpu-multi", "cpu-k1", "cpu-k2"] {
        assert!(t.contains(&format!("| {b}")), "table lacks {b}: {t}");
    }
    assert!(t.contains("vulkan"), "the demo says what it did with Vulkan: {t}");
    if device {
        for b in ["vk-k1", "vk-k2", "vk-k3", "vk-fast"] {
            let line =
                t.lines().find(|l| l.starts_with(&format!("| {b} "))).unwrap_or_else(|| panic!("no {b} row: {t}"));
            assert!(line.contains("failed: vulkan: device lost") && line.contains("CPU backends"), "{line}");
        }
    }
    for f in ["mask.png", "overlay.png", "compare.png"] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
}

#[test]
fn errors_are_one_line_and_exit_non_zero() {
    let cases: &[(&[&str], &str)] = &[
        (&["detect", "/nonexistent/frame.pcd"], "/nonexistent/frame.pcd"),
        (&["detect", "x.png", "--fx", "500"], "--fy is missing"),
        (
            &[
                "detect",
                "data/milk_cartoon_depth_mm.png",
                "--camera",
                "data/cameras/milk_cartoon_depth_mm.toml",
                "--ht",
                "0.3",
            ],
            "H_max",
        ),
        (
            &[
                "detect",
                "data/milk_cartoon_depth_mm.png",
                "--camera",
                "data/cameras/milk_cartoon_depth_mm.toml",
                "--theta",
                "95",
            ],
            "theta_T",
        ),
        (&["detect", "data/milk_cartoon_depth_mm.png"], "intrinsics"),
        (
            &[
                "detect",
                "data/cameras/milk_cartoon_depth_mm.toml",
                "--camera",
                "data/cameras/milk_cartoon_depth_mm.toml",
            ],
            "unknown input type",
        ),
    ];
    for (args, needle) in cases {
        let o = Command::new(env!("CARGO_BIN_EXE_obsdet"))
            .args(*args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err:?}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn backend_names_come_from_the_table() {
    // An unknown name is a usage error (exit 2, like --preset) listing every name.
    for args in [
        &["detect", "/nonexistent/a.pcd", "--backend", "gpu-magic"][..],
        &["compare", "/nonexistent/a.pcd", "--backend", "gpu-magic", "--image", "x.png"][..],
        &["bench", "/nonexistent/a.pcd", "--backends", "cpu,gpu-magic"][..],
    ] {
        let o = obsdet(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        let t = text(&o);
        assert!(t.contains("invalid value 'gpu-magic'"), "{t}");
        for row in obsdet::backend::TABLE {
            assert!(t.contains(row.name), "{args:?} does not list {}: {t}", row.name);
        }
    }
    // --help lists each with its line of help.
    let t = text(&obsdet(&["detect", "--help"]));
    for row in obsdet::backend::TABLE {
        assert!(t.contains(row.name) && t.contains(row.help), "detect --help lacks {}: {t}", row.name);
    }
}

#[test]
fn help_is_complete_for_every_subcommand() {
    for (sub, flags) in [
        (
            "detect",
            &[
                "--backend",
                "--preset",
                "--ht",
                "--hmax",
                "--theta",
                "--focal",
                "--fx",
                "--camera",
                "--depth-scale",
                "--disparity",
                "--rgb",
                "--mask",
                "--overlay",
                "--points",
                "--json",
            ][..],
        ),
        ("compare", &["--backend", "--reference", "--image"][..]),
        ("demo", &["--out"][..]),
        ("bench", &["--backends", "--repeat", "--reference", "--out", "--cameras"][..]),
    ] {
        let o = obsdet(&[sub, "--help"]);
        let t = text(&o);
        for f in flags {
            assert!(t.contains(f), "{sub} --help lacks {f}");
        }
    }
}

#[test]
fn detect_runs_a_sequence_with_per_frame_outputs_and_a_summary() {
    let dir = out_dir("cli-sequence");
    let log = dir.join("log");
    std::fs::create_dir_all(&log).unwrap();
    for i in 0..3u64 {
        let c = common::scene(30, 20, i + 1);
        obsdet::io::pcd::write(
            &log.join(format!("f{i}.pcd")),
            30,
            20,
            [&c.x, &c.y, &c.z],
            obsdet::io::pcd::Encoding::Binary,
        )
        .unwrap();
    }
    let single = common::scene(25, 15, 9);
    let extra = dir.join("extra.pcd");
    obsdet::io::pcd::write(&extra, 25, 15, [&single.x, &single.y, &single.z], obsdet::io::pcd::Encoding::Ascii)
        .unwrap();
    let masks = dir.join("out/{stem}-mask.png");
    let json = dir.join("out/{stem}.json");
    let o = obsdet(&[
        "detect",
        log.to_str().unwrap(),
        extra.to_str().unwrap(),
        "--mask",
        masks.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("4 frames: mean") && t.contains("frames/s"), "{t}");
    if cfg!(target_os = "linux") {
        let summary = t.lines().find(|l| l.contains("frames: mean")).expect(&t);
        let cpu = summary.split(", ").find_map(|p| p.strip_suffix(" ms of CPU time per frame")).expect(&t);
        assert!(cpu.trim().parse::<f64>().is_ok_and(|ms| ms >= 0.0), "{t}");
    }
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).matches(" obstacles, cpu-full in ").count(),
        4,
        "a line per frame: {t}"
    );
    for stem in ["f0", "f1", "f2", "extra"] {
        assert!(dir.join(format!("out/{stem}-mask.png")).is_file(), "{stem} mask missing");
        let r: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join(format!("out/{stem}.json"))).unwrap()).unwrap();
        assert_eq!(r["backend"], "cpu-full");
    }
    // Several frames need {stem} in every output path.
    let o = obsdet(&["detect", log.to_str().unwrap(), "--mask", dir.join("one.png").to_str().unwrap()]);
    assert!(!o.status.success() && text(&o).contains("{stem}"), "{}", text(&o));
}

#[test]
fn vulkan_variables_are_not_read_for_cpu_backends() {
    let input = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/milk_cartoon_depth_mm.png");
    let cameras = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/cameras");
    let run = |backend: &str| {
        Command::new(env!("CARGO_BIN_EXE_obsdet"))
            .args(["detect", input.to_str().unwrap(), "--cameras", cameras.to_str().unwrap()])
            .args(["--backend", backend, "--level", "camera"])
            .env("OBSDET_VK_LANES", "banana")
            .env("OBSDET_VK_FAULT", "nonsense")
            .output()
            .unwrap()
    };
    let o = run("cpu");
    assert!(o.status.success(), "a cpu detector reads no OBSDET_VK_* variable: {}", text(&o));
    let o = run("vk-fast");
    let want = if cfg!(feature = "vulkan") { "OBSDET_VK_" } else { "without the `vulkan` feature" };
    assert!(!o.status.success() && text(&o).contains(want), "{}", text(&o));
}
