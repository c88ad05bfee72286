//! The level frame from the command line: orientation flags, their
//! agreement, the per-frame orientation file, the JSON and the outputs.
mod common;
use common::{level_objects, level_scene, obsdet, out_dir, text};
use obsdet::io::pcd;
use obsdet::Down;
use std::path::{Path, PathBuf};

fn scene_pcd(dir: &Path, name: &str, pitch: f64, roll: f64) -> PathBuf {
    let s = level_scene(160, 120, 131.25, pitch, roll, &level_objects(), Some(5));
    let path = dir.join(name);
    pcd::write(&path, 160, 120, [&s.cloud.x, &s.cloud.y, &s.cloud.z], pcd::Encoding::Binary).unwrap();
    path
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn run_ok(args: &[&str]) -> String {
    let o = obsdet(args);
    assert!(o.status.success(), "{args:?}: {}", text(&o));
    text(&o)
}

#[test]
fn pitch_roll_accel_and_down_give_the_same_mask() {
    let dir = out_dir("cli-level-same");
    let input = scene_pcd(&dir, "tilted.pcd", 30.0, -12.0);
    let d = Down::from_pitch_roll(30.0, -12.0).unwrap().vector();
    let down = format!("{},{},{}", d[0], d[1], d[2]);
    let accel = format!("{},{},{}", -9.81 * d[0], -9.81 * d[1], -9.81 * d[2]);
    let mut masks = vec![];
    for (name, flags) in [
        ("pitch", vec!["--pitch", "30", "--roll", "-12"]),
        ("down", vec!["--down", down.as_str()]),
        ("accel", vec!["--accel", accel.as_str()]),
    ] {
        let (mask, report) = (dir.join(format!("{name}.png")), dir.join(format!("{name}.json")));
        let mut args = vec!["detect", input.to_str().unwrap(), "--focal", "131.25"];
        args.extend(flags);
        args.extend(["--mask", mask.to_str().unwrap(), "--json", report.to_str().unwrap()]);
        let out = run_ok(&args);
        assert!(out.contains("level frame (given): tilt"), "{out}");
        let r = json(&report);
        assert_eq!(r["level"]["source"], "given", "{name}: {r}");
        assert!((r["level"]["pitch_deg"].as_f64().unwrap() - 30.0).abs() < 1e-6, "{name}: {r}");
        assert!((r["level"]["roll_deg"].as_f64().unwrap() + 12.0).abs() < 1e-6, "{name}: {r}");
        assert!(r["level"]["plane"].is_null() && r["level_ms"].as_f64().unwrap() <= r["ms"].as_f64().unwrap());
        masks.push((name, std::fs::read(&mask).unwrap(), r["obstacles"].as_u64().unwrap()));
    }
    for (name, mask, n) in &masks[1..] {
        assert!(*mask == masks[0].1 && *n == masks[0].2, "{name} gives another mask than --pitch/--roll");
    }
    // The camera frame marks more of this tilted floor.
    let report = dir.join("camera.json");
    run_ok(&["detect", input.to_str().unwrap(), "--level", "camera", "--json", report.to_str().unwrap()]);
    let r = json(&report);
    assert_eq!(r["level"]["source"], "camera");
    assert!(r["obstacles"].as_u64().unwrap() > masks[0].2, "{r}");
}

#[test]
fn detect_defaults_to_the_floor_estimate_and_the_full_definition() {
    let Some(input) = common::shared("kinect/grabber_depth_mm.tiff") else { return };
    let dir = out_dir("cli-level-default");
    let report = dir.join("r.json");
    let cameras = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/cameras");
    let base = ["detect", input.to_str().unwrap(), "--cameras", cameras.to_str().unwrap()];
    let out = run_ok(&[&base[..], &["--json", report.to_str().unwrap()]].concat());
    assert!(out.contains("level frame (floor estimate)") && out.contains("above the floor"), "{out}");
    let r = json(&report);
    assert_eq!(r["backend"], "cpu-full");
    assert_eq!(r["level"]["source"], "auto");
    let plane = &r["level"]["plane"];
    assert!(plane["inliers"].as_u64().unwrap() > 100_000, "{r}");
    assert!((0.5..1.0).contains(&plane["height_m"].as_f64().unwrap()), "{r}");
    let (valid, level_obstacles) = (r["valid"].as_u64().unwrap(), r["obstacles"].as_u64().unwrap());
    assert!(level_obstacles * 2 < valid, "the level frame leaves most of the floor: {r}");
    // The paper's configuration, one flag away: nearly everything is "obstacle".
    run_ok(&[&base[..], &["--level", "camera", "--backend", "cpu-multi", "--json", report.to_str().unwrap()]].concat());
    let r = json(&report);
    assert_eq!((r["backend"].as_str(), r["level"]["source"].as_str()), (Some("cpu-multi"), Some("camera")));
    assert!(r["obstacles"].as_u64().unwrap() * 100 > valid * 99, "{r}");
}

#[test]
fn an_orientation_file_gives_each_frame_its_own_and_carries_the_last() {
    let dir = out_dir("cli-level-file");
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    scene_pcd(&frames, "a.pcd", 30.0, 0.0);
    scene_pcd(&frames, "b.pcd", 30.0, 0.0);
    scene_pcd(&frames, "c.pcd", 20.0, 10.0);
    let d = Down::from_pitch_roll(30.0, 0.0).unwrap().vector();
    // c: a quaternion; the level optical frame (RPY −90°, 0, −90°) turned.
    let file = dir.join("orientations.txt");
    std::fs::write(
        &file,
        format!("# stem down or quaternion\na {} {} {}\nc, -0.5, 0.5, -0.5, 0.5\n", d[0], d[1], d[2]),
    )
    .unwrap();
    let json_out = dir.join("out/{stem}.json");
    run_ok(&[
        "detect",
        frames.to_str().unwrap(),
        "--orientations",
        file.to_str().unwrap(),
        "--json",
        json_out.to_str().unwrap(),
    ]);
    let [a, b, c] = ["a", "b", "c"].map(|s| json(&dir.join(format!("out/{s}.json"))));
    assert_eq!(a["level"]["source"], "given");
    assert_eq!(b["level"]["down"], a["level"]["down"], "b is not in the file: a's orientation carries over");
    let cd: Vec<f64> = c["level"]["down"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert!(cd[0].abs() < 1e-9 && (cd[1] - 1.0).abs() < 1e-9 && cd[2].abs() < 1e-9, "{cd:?}");
    // A malformed line names the file and line.
    std::fs::write(&file, "a 1 2\n").unwrap();
    let o = obsdet(&["detect", frames.to_str().unwrap(), "--orientations", file.to_str().unwrap()]);
    assert!(!o.status.success() && text(&o).contains("orientations.txt:1"), "{}", text(&o));
}

#[test]
fn orientation_flags_that_contradict_or_do_not_apply_are_refused() {
    let dir = out_dir("cli-level-bad");
    let input = scene_pcd(&dir, "s.pcd", 30.0, 0.0);
    let i = input.to_str().unwrap();
    for (args, want) in [
        (vec!["--level", "camera", "--pitch", "10"], "--level camera means no rotation"),
        (vec!["--down", "0,1,0", "--pitch", "3"], "give one"),
        (vec!["--down", "1,2"], "give three"),
        (vec!["--down", "0,0,0"], "non-zero"),
        (vec!["--accel", "0,-9.8,x"], "not a number"),
        (vec!["--backend", "vk-k1", "--level", "auto"], "camera frame only"),
        (vec!["--backend", "cpu-k2", "--pitch", "20"], "camera frame only"),
    ] {
        let o = obsdet(&[&["detect", i][..], &args[..]].concat());
        assert!(!o.status.success() && text(&o).contains(want), "{args:?}: {}", text(&o));
    }
    // The paper's kernels default to the camera frame.
    let out = run_ok(&["detect", i, "--backend", "cpu-k1"]);
    assert!(out.contains("camera frame"), "{out}");
}

#[test]
fn level_points_carry_their_rotation() {
    let dir = out_dir("cli-level-points");
    let input = scene_pcd(&dir, "s.pcd", 40.0, 0.0);
    let (cam, lvl, report) = (dir.join("cam.pcd"), dir.join("lvl.pcd"), dir.join("r.json"));
    let i = input.to_str().unwrap();
    run_ok(&["detect", i, "--pitch", "40", "--points", cam.to_str().unwrap(), "--json", report.to_str().unwrap()]);
    run_ok(&["detect", i, "--pitch", "40", "--points", lvl.to_str().unwrap(), "--points-frame", "level"]);
    let viewpoint = |p: &Path| {
        let bytes = std::fs::read(p).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        text.lines().find(|l| l.starts_with("VIEWPOINT")).unwrap().to_string()
    };
    assert_eq!(viewpoint(&cam), "VIEWPOINT 0 0 0 1 0 0 0");
    let q: Vec<f64> = viewpoint(&lvl).split_whitespace().skip(1).map(|v| v.parse().unwrap()).collect();
    // A 40° pitch about x: qw = cos 20°, qx = ±sin 20°.
    assert!(
        (q[3] - 20f64.to_radians().cos()).abs() < 1e-6 && (q[4].abs() - 20f64.to_radians().sin()).abs() < 1e-6,
        "{q:?}"
    );
    let (c, l) = (pcd::read(&cam).unwrap(), pcd::read(&lvl).unwrap());
    assert_eq!(c.len(), json(&report)["obstacles"].as_u64().unwrap() as usize);
    assert_eq!(c.len(), l.len());
    // Level points are the camera points rotated: same distances from the camera.
    for k in (0..c.len()).step_by(97) {
        let n = |p: [f32; 3]| p.iter().map(|v| (*v as f64).powi(2)).sum::<f64>().sqrt();
        assert!((n(c.point(k)) - n(l.point(k))).abs() < 1e-5);
    }
}
