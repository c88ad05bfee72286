//! `obsdet bench` as a user runs it: every file written, the Markdown
//! tables parse and agree with report.json, Ctrl-C leaves a partial report.
mod common;
use common::{obsdet, out_dir, text};
use obsdet::io::{self, depth::Image16};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A log folder with two generated frames (a PCD and a depth PNG with its
/// camera.toml beside it) and a one-frame log file.
fn inputs(dir: &Path) -> (PathBuf, PathBuf) {
    let log = dir.join("walk");
    std::fs::create_dir_all(&log).unwrap();
    let c = common::scene(40, 30, 7);
    io::pcd::write(&log.join("000.pcd"), 40, 30, [&c.x, &c.y, &c.z], io::pcd::Encoding::Binary).unwrap();
    let depth = common::scene(36, 28, 9);
    let mm = depth.z.iter().map(|z| if z.is_finite() && *z > 0.0 { (z * 1000.0) as u16 } else { 0 }).collect();
    io::png::write_u16(&log.join("001.png"), &Image16 { width: 36, height: 28, data: mm }).unwrap();
    std::fs::write(log.join("camera.toml"), "fx = 30.0\nfy = 30.0\ncx = 18.0\ncy = 14.0\n").unwrap();
    let one = dir.join("one.pcd");
    let c = common::scene(23, 17, 3);
    io::pcd::write(&one, 23, 17, [&c.x, &c.y, &c.z], io::pcd::Encoding::Ascii).unwrap();
    (log, one)
}

/// The data rows of a Markdown table, as cells.
fn rows(markdown: &str) -> Vec<Vec<String>> {
    let table: Vec<&str> = markdown.lines().filter(|l| l.starts_with('|')).collect();
    assert!(table.len() >= 2, "no table in {markdown}");
    assert!(table[1].chars().all(|c| "|-: ".contains(c)), "second line is not a separator: {}", table[1]);
    let width = table[0].matches('|').count();
    table[2..]
        .iter()
        .map(|l| {
            assert_eq!(l.matches('|').count(), width, "ragged row {l}");
            l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect()
        })
        .collect()
}

/// Each call fails, without a panic, with a message holding its needle.
fn fails_naming(cases: &[(&[&str], &str)]) {
    for (args, needle) in cases {
        let o = obsdet(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

fn num(cell: &str) -> f64 {
    cell.trim_end_matches('×').parse().unwrap_or_else(|_| panic!("not a number: {cell:?}"))
}

/// A table's cell (three decimals) is the JSON value rounded: within half
/// its last place, and a hair more for the value's own binary rounding (a
/// value on a half, 0.0255, prints as 0.026 or 0.025).
fn close(cell: &str, value: &Value) -> bool {
    let v = value.as_f64().unwrap();
    (num(cell) - v).abs() <= 5e-4 * v.abs().max(1.0) + 1e-9
}

#[test]
fn bench_writes_every_file_and_the_tables_agree_with_the_json() {
    let dir = out_dir("bench-all");
    let (log, one) = inputs(&dir);
    let out = dir.join("out");
    let o = obsdet(&[
        "bench",
        log.to_str().unwrap(),
        one.to_str().unwrap(),
        "--backends",
        "cpu-single,cpu-multi,cpu,cpu-k1",
        "--reference",
        "cpu-full",
        "--repeat",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("reference cpu-full: about"), "no estimate: {}", text(&o));
    for f in ["table-iv.md", "table-ii.md", "fidelity.md", "report.json", "times.png", "points.png"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    for b in ["cpu-single", "cpu-multi", "cpu", "cpu-k1"] {
        // The 40×30 frame with a legend strip under it.
        let picture = io::png::read_rgb(&out.join(format!("compare-{b}.png"))).unwrap();
        assert!(picture.width >= 40 && picture.height == 30 + 28, "{b}: {}×{}", picture.width, picture.height);
    }
    for f in ["times.png", "points.png"] {
        assert!(io::png::read_rgb(&out.join(f)).unwrap().width > 100, "{f} is not a picture");
    }
    let r: Value = serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(r["partial"], false);
    assert_eq!((r["runs_done"].as_u64(), r["runs_planned"].as_u64()), (Some(12), Some(12)));
    for key in ["git_revision", "cpu", "threads", "devices"] {
        assert!(r["system"].get(key).is_some(), "system lacks {key}");
    }
    let frames = r["frames"].as_array().unwrap();
    let logs: Vec<&str> = frames.iter().map(|f| f["log"].as_str().unwrap()).collect();
    assert_eq!(logs, ["walk", "walk", "one"], "frames in name order, logs in input order");
    assert_eq!(frames[1]["width"], 36, "the PNG found its camera.toml");

    // The runs: two repetitions each, and the proper backends agree.
    let runs = r["runs"].as_array().unwrap();
    for run in runs {
        assert_eq!(run["ms"].as_array().unwrap().len(), 2);
    }
    for frame in 0..3 {
        let count =
            |b: &str| runs.iter().find(|x| x["frame"] == frame && x["backend"] == b).unwrap()["obstacles"].clone();
        assert_eq!(count("cpu-single"), count("cpu-multi"));
        assert_eq!(count("cpu"), count("cpu-multi"));
    }

    // Table IV: each row is the JSON row, and the JSON row is the runs' statistics.
    let iv = rows(&std::fs::read_to_string(out.join("table-iv.md")).unwrap());
    let json_iv = r["table_iv"].as_array().unwrap();
    assert_eq!(iv.len(), 8, "2 logs × 4 backends");
    for (row, j) in iv.iter().zip(json_iv) {
        assert_eq!((row[0].as_str(), row[1].as_str()), (j["log"].as_str().unwrap(), j["backend"].as_str().unwrap()));
        assert_eq!(num(&row[2]), j["frames"].as_f64().unwrap());
        assert!(
            close(&row[3], &j["mean_ms"]) && close(&row[4], &j["max_ms"]) && close(&row[5], &j["min_ms"]),
            "{row:?}"
        );
        assert!(close(&row[6], &j["speedup"]) || (num(&row[6]) - j["speedup"].as_f64().unwrap()).abs() < 0.006);
        let samples: Vec<f64> = runs
            .iter()
            .filter(|x| {
                x["backend"] == j["backend"] && frames[x["frame"].as_u64().unwrap() as usize]["log"] == j["log"]
            })
            .flat_map(|x| x["ms"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect::<Vec<_>>())
            .collect();
        let mean = samples.iter().sum::<f64>() / samples.len() as f64;
        assert!((mean - j["mean_ms"].as_f64().unwrap()).abs() < 1e-9);
        assert_eq!(samples.iter().copied().fold(f64::MIN, f64::max), j["max_ms"].as_f64().unwrap());
        if j["backend"] == "cpu-single" {
            assert_eq!(row[6], "1.00×");
        }
    }

    // Table II and the fidelity table.
    let ii = rows(&std::fs::read_to_string(out.join("table-ii.md")).unwrap());
    let json_ii = r["table_ii"].as_array().unwrap();
    assert_eq!(ii.len(), 4);
    for (row, j) in ii.iter().zip(json_ii) {
        assert_eq!(row[0], j["backend"].as_str().unwrap());
        assert!(close(&row[1], &j["points_per_ms"]), "{row:?} vs {j}");
    }
    let fidelity = rows(&std::fs::read_to_string(out.join("fidelity.md")).unwrap());
    let json_f = r["fidelity"].as_array().unwrap();
    assert_eq!(fidelity.len(), 8);
    for (row, j) in fidelity.iter().zip(json_f) {
        assert_eq!(row[1], j["backend"].as_str().unwrap());
        assert_eq!(num(&row[3]), j["reference_pixels"].as_f64().unwrap());
        assert_eq!(num(&row[4]), j["found"].as_f64().unwrap());
        assert_eq!(row[6], "0", "a projected policy never marks what full does not: {row:?}");
        assert!(num(&row[5]) <= 100.0);
    }

    // The options: four a frame, each row its JSON row; the camera-frame
    // rows are the runs' masks (proper: cpu's; full: the reference's, whose
    // count the fidelity rows give per log: the one-frame log's).
    let options = rows(&std::fs::read_to_string(out.join("options.md")).unwrap());
    let json_o = r["options"].as_array().unwrap();
    assert_eq!((options.len(), json_o.len()), (12, 12), "3 frames × 4 options");
    for (row, j) in options.iter().zip(json_o) {
        assert_eq!((row[1].as_str(), row[2].as_str()), (j["option"].as_str().unwrap(), j["backend"].as_str().unwrap()));
        assert_eq!(num(&row[4]), j["obstacles"].as_f64().unwrap());
        let (best, mean) = (j["best_ms"].as_f64().unwrap(), j["mean_ms"].as_f64().unwrap());
        assert!((num(&row[6]) - best).abs() <= 0.006 && (num(&row[7]) - mean).abs() <= 0.006, "{row:?} vs {j}");
        assert!(best <= mean && best > 0.0, "{row:?}");
        let frame = j["frame"].as_u64().unwrap();
        match row[1].as_str() {
            "1: camera, proper" => {
                let cpu = runs.iter().find(|x| x["frame"] == frame && x["backend"] == "cpu").unwrap();
                assert_eq!(j["obstacles"], cpu["obstacles"], "{row:?}");
            }
            "camera, full" if frames[frame as usize]["log"] == "one" => {
                let f = json_f.iter().find(|x| x["log"] == "one").unwrap();
                assert_eq!(j["obstacles"], f["reference_pixels"], "{row:?}");
            }
            _ => {}
        }
    }
}

#[test]
fn ctrl_c_stops_cleanly_with_a_partial_report() {
    let dir = out_dir("bench-interrupt");
    let log = dir.join("long");
    std::fs::create_dir_all(&log).unwrap();
    for i in 0..200 {
        let c = common::scene(40, 30, i + 1);
        io::pcd::write(&log.join(format!("{i:03}.pcd")), 40, 30, [&c.x, &c.y, &c.z], io::pcd::Encoding::Binary)
            .unwrap();
    }
    let out = dir.join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_obsdet"))
        .args(["bench", log.to_str().unwrap(), "--backends", "cpu-single,cpu", "--repeat", "20"])
        .args(["--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The report is rewritten (atomically) after each run; wait for the first run.
    let report = out.join("report.json");
    let done = || -> u64 {
        std::fs::read(&report).ok().and_then(|b| serde_json::from_slice::<Value>(&b).ok()).map_or(0, |r| {
            assert_eq!(r["partial"], true, "finished before the interrupt");
            r["runs_done"].as_u64().unwrap()
        })
    };
    let start = std::time::Instant::now();
    while done() == 0 {
        assert!(start.elapsed().as_secs() < 120, "no run reported after 2 minutes");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("partial"));
    let r: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    assert_eq!(r["partial"], true);
    assert!(r["runs_done"].as_u64() < r["runs_planned"].as_u64());
    let iv = std::fs::read_to_string(out.join("table-iv.md")).unwrap();
    assert!(iv.contains("> partial:"), "{iv}");
    assert_eq!(rows(&iv).len(), r["table_iv"].as_array().unwrap().len());
}

#[test]
fn bad_bench_calls_name_what_is_wrong() {
    let dir = out_dir("bench-errors");
    let (log, one) = inputs(&dir);
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let bare = dir.join("bare");
    std::fs::create_dir_all(&bare).unwrap();
    std::fs::copy(log.join("001.png"), bare.join("001.png")).unwrap();
    let (log, one, out) = (log.to_str().unwrap(), one.to_str().unwrap(), dir.join("out"));
    let out = out.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["bench", empty.to_str().unwrap(), "--out", out], "no frames"),
        (&["bench", "/nonexistent/log", "--out", out], "/nonexistent/log"),
        (&["bench", one, "--backends", "cpu,gpu-magic", "--out", out], "invalid value 'gpu-magic'"),
        (&["bench", one, "--backends", "cpu,cpu", "--out", out], "listed twice"),
        (&["bench", one, "--repeat", "0", "--out", out], "repeat"),
        (&["bench", one, "--reference", "nope", "--out", out], "invalid value 'nope'"),
        (&["bench", bare.to_str().unwrap(), "--backends", "cpu", "--out", out], "intrinsics"),
        (&["bench", log, "--cameras", "/nonexistent", "--backends", "cpu", "--out", out], "intrinsics"),
    ];
    fails_naming(cases);
}

/// Without --backends, the vk backends are the bench's own choice (the
/// device named, so lavapipe counts): one that fails mid-run (the device
/// lost at its second frame) is dropped with a line and the bench finishes
/// with the others. A vk backend the user listed fails the bench instead.
#[test]
fn a_failing_vk_backend_is_dropped_unless_it_was_asked_for() {
    if common::vk_detector(obsdet::Backend::VkFast, obsdet::Preset::Kinect.params()).is_none() {
        return;
    }
    let dir = out_dir("bench-fault");
    let (log, one) = inputs(&dir);
    let device = std::env::var("OBSDET_VK_DEVICE").unwrap_or("0".into());
    let run = |extra: &[&str], out: &Path| {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_obsdet"));
        cmd.args(["bench", log.to_str().unwrap(), one.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        cmd.args(extra).env("OBSDET_VK_DEVICE", &device).env("OBSDET_VK_FAULT", "device-lost:2");
        cmd.output().unwrap()
    };
    let out = dir.join("chosen");
    let o = run(&[], &out);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    let report: Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["partial"], false, "{t}");
    let dropped: Vec<&str> =
        report["dropped"].as_array().unwrap().iter().map(|d| d["backend"].as_str().unwrap()).collect();
    assert_eq!(dropped, ["vk-k1", "vk-k2", "vk-k3", "vk-fast", "vk-full"], "{t}");
    for d in report["dropped"].as_array().unwrap() {
        assert!(d["error"].as_str().unwrap().contains("device lost"), "{d}");
        let b = d["backend"].as_str().unwrap();
        assert!(t.contains(&format!("obsdet bench: {b}: vulkan: device lost")), "no line for {b}: {t}");
    }
    let runs = report["runs"].as_array().unwrap();
    let count = |b: &str| runs.iter().filter(|r| r["backend"] == b).count();
    // Three frames: the CPU backends ran them all, each vk one only its first.
    assert_eq!((count("cpu"), count("cpu-single"), count("vk-fast"), count("vk-k3")), (3, 3, 1, 1), "{t}");
    let table = std::fs::read_to_string(out.join("table-iv.md")).unwrap();
    assert!(table.contains("> dropped: vk-fast (vulkan: device lost"), "{table}");

    let o = run(&["--backends", "cpu,vk-fast"], &dir.join("asked"));
    assert!(!o.status.success(), "a listed backend that fails fails the bench: {}", text(&o));
    assert!(text(&o).contains("device lost"), "{}", text(&o));
}

/// `--scaling` renders one scene at four sizes and fits the exponent of
/// time against valid points for each backend and frame.
#[test]
fn scaling_renders_four_sizes_and_fits_an_exponent() {
    let dir = out_dir("scaling");
    let out = dir.join("report");
    let o = obsdet(&["bench", "--scaling", "--backends", "cpu-full", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(out.join("scaling.md")).unwrap();
    let header = md.lines().find(|l| l.starts_with("| backend")).unwrap();
    for size in ["320×240", "640×480", "1280×960", "1920×1080"] {
        assert!(header.contains(size), "{header}");
    }
    let rows = rows(&md);
    // Valid points grow with the pixels (rendered, not resampled).
    let valid: Vec<f64> = rows[0][1..5].iter().map(|c| num(c)).collect();
    assert!(valid.windows(2).all(|w| w[1] > 1.5 * w[0]), "{valid:?}");
    assert!(valid[3] > 20.0 * valid[0], "{valid:?}");
    let names: Vec<&str> = rows[1..].iter().map(|r| r[0].as_str()).collect();
    assert_eq!(names, ["cpu-full (camera)", "cpu-full (level)"], "{md}");
    for r in &rows[1..] {
        let ms: Vec<f64> = r[1..5].iter().map(|c| num(c)).collect();
        assert!(ms.iter().all(|m| m.is_finite() && *m > 0.0), "{r:?}");
        // The exponent is the least-squares slope of the printed numbers'
        // logarithms (what the times are is the machine's business, not a
        // test's): recomputed here from the table, to its rounding.
        let logs: Vec<(f64, f64)> = valid.iter().zip(&ms).map(|(v, m)| (v.ln(), m.ln())).collect();
        let (mx, my) = (logs.iter().map(|p| p.0).sum::<f64>() / 4.0, logs.iter().map(|p| p.1).sum::<f64>() / 4.0);
        let slope = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
            / logs.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
        assert!((num(&r[5]) - slope).abs() < 0.02, "{r:?}: the fit of the row is {slope:.3}");
    }
    assert!(out.join("scaling.png").exists() || text(&o).contains("no plot"), "{}", text(&o));
    // No logs with --scaling.
    let o = obsdet(&["bench", "--scaling", "x.pcd"]);
    assert!(!o.status.success() && text(&o).contains("cannot be used with"), "{}", text(&o));
}

/// `--cxx` builds the independent C++ loops and runs them beside
/// cpu-single and cpu-multi on the same frames: the masks are identical.
#[test]
fn cxx_loops_give_the_same_mask_beside_the_fair_baselines() {
    if Command::new("g++").arg("--version").output().is_err() {
        assert!(std::env::var_os("CI").is_none(), "CI lacks g++ (the Makefile installs it)");
        return;
    }
    let dir = out_dir("cxx");
    let mut frames = vec![];
    for (k, (w, h)) in [(64u32, 48u32), (37, 23)].into_iter().enumerate() {
        let c = common::scene(w, h, k as u64 + 3);
        let path = dir.join(format!("f{k}.pcd"));
        obsdet::io::pcd::write(&path, w, h, [&c.x, &c.y, &c.z], obsdet::io::pcd::Encoding::Binary).unwrap();
        frames.push(path);
    }
    let out = dir.join("report");
    let mut args = vec!["bench", "--cxx", "--repeat", "2", "--out", out.to_str().unwrap()];
    args.extend(frames.iter().map(|p| p.to_str().unwrap()));
    let o = obsdet(&args);
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(out.join("cxx.md")).unwrap();
    let rows = rows(&md);
    assert_eq!(rows.len(), 2, "{md}");
    for r in &rows {
        assert_eq!(r[7], "identical", "{md}");
        for c in [1, 2, 4, 5] {
            assert!(num(&r[c]) >= 0.0, "{md}");
        }
        for c in [3, 6] {
            assert!(num(&r[c]) > 0.0, "{md}");
        }
    }
    let o = obsdet(&["bench", "--cxx", "--scaling"]);
    assert!(!o.status.success() && text(&o).contains("cannot be used with"), "{}", text(&o));
}

/// `--scenes N` renders N generated rooms as Kinect-like depth images with
/// their cameras into --out/scenes and benches them as one more log; the
/// same N renders the same files; bad calls name what is wrong.
#[test]
fn scenes_are_rendered_as_kinect_frames_and_benched_as_one_more_log() {
    let dir = out_dir("bench-scenes");
    let (_, one) = inputs(&dir);
    let out = dir.join("out");
    let args =
        ["bench", "--scenes", "2", "--backends", "cpu-full", "--out", out.to_str().unwrap(), one.to_str().unwrap()];
    let o = obsdet(&args);
    assert!(o.status.success(), "{}", text(&o));
    let scenes = out.join("scenes");
    let report: Value = serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let frames = report["frames"].as_array().unwrap();
    let logs: Vec<&str> = frames.iter().map(|f| f["log"].as_str().unwrap()).collect();
    assert_eq!(logs, ["one", "scenes", "scenes"], "{report}");
    for (k, f) in frames[1..].iter().enumerate() {
        let png = scenes.join(format!("room-{:02}.png", k + 1));
        assert_eq!(f["path"].as_str().unwrap(), png.display().to_string());
        assert_eq!((f["width"].as_u64(), f["height"].as_u64()), (Some(640), Some(480)));
        assert!(f["valid"].as_u64().unwrap() > 150_000, "{f}");
        // The camera beside it is the one the frame was read with.
        let camera = io::CameraFile::read(&png.with_extension("toml")).unwrap();
        assert_eq!((camera.fx, camera.fy, camera.size), (525.0, 525.0, Some([640, 480])));
        assert_eq!(f["focal"].as_f64(), Some(525.0));
        let depth = io::png::read_u16(&png).unwrap();
        assert!(depth.data.iter().all(|&d| d == 0 || (500..8000).contains(&d)));
        // Boxes and walls stand in every room: obstacles, not the whole frame.
        let run =
            report["runs"].as_array().unwrap().iter().find(|r| r["frame"].as_u64() == Some(k as u64 + 1)).unwrap();
        let obstacles = run["obstacles"].as_u64().unwrap();
        assert!(obstacles > 1000 && obstacles < f["valid"].as_u64().unwrap(), "{run}");
    }
    let first = std::fs::read(scenes.join("room-01.png")).unwrap();
    assert_ne!(first, std::fs::read(scenes.join("room-02.png")).unwrap(), "two rooms, two pictures");
    // Again: the same files, rewritten whole.
    let o = obsdet(&args);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(first, std::fs::read(scenes.join("room-01.png")).unwrap());
    // The camera flags are the inputs'; a scene keeps its own camera.
    let other = dir.join("other");
    let args = ["bench", "--scenes", "1", "--fx", "500", "--backends", "cpu-full", "--out", other.to_str().unwrap()];
    let o = obsdet(&args);
    assert!(o.status.success(), "{}", text(&o));
    let report: Value = serde_json::from_str(&std::fs::read_to_string(other.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["frames"][0]["focal"].as_f64(), Some(525.0), "{report}");
    let out = out.to_str().unwrap();
    let taken = scenes.join("room-01.png");
    let cases: &[(&[&str], &str)] = &[
        (&["bench", "--scenes", "0", "--out", out], "scenes: must be 1 to 99, not 0"),
        (&["bench", "--scenes", "100", "--out", out], "1 to 99"),
        (&["bench", "--scenes", "1", "--scaling", "--out", out], "cannot be used with"),
        (&["bench", "--scenes", "1", taken.to_str().unwrap(), "--out", out], "would overwrite the input"),
    ];
    fails_naming(cases);
}
