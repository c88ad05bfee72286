//! Nothing lost: no output overwrites an input or another output of the
//! run, every output is written whole or not at all, and inputs are
//! checked before any work.
mod common;
use common::{obsdet, out_dir, text};
use std::path::{Path, PathBuf};

/// A small depth PNG with its camera TOML beside it.
fn depth_frame(dir: &Path, stem: &str) -> PathBuf {
    let cloud = common::scene(64, 48, 3);
    let data = cloud.z.iter().map(|z| if z.is_finite() && *z > 0.0 { (z * 1000.0) as u16 } else { 0 }).collect();
    let path = dir.join(format!("{stem}.png"));
    obsdet::io::png::write_u16(&path, &obsdet::io::depth::Image16 { width: 64, height: 48, data }).unwrap();
    std::fs::write(dir.join(format!("{stem}.toml")), "fx = 51.2\nfy = 51.2\ncx = 32\ncy = 24\n").unwrap();
    path
}

fn pcd_frame(dir: &Path, stem: &str) -> PathBuf {
    let c = common::scene(40, 30, 5);
    let path = dir.join(format!("{stem}.pcd"));
    obsdet::io::pcd::write(&path, 40, 30, [&c.x, &c.y, &c.z], obsdet::io::pcd::Encoding::Binary).unwrap();
    path
}

fn refused(args: &[&str], want: &str) {
    let o = obsdet(args);
    assert!(!o.status.success(), "{args:?} succeeded: {}", text(&o));
    assert!(text(&o).contains(want), "{args:?}: wanted {want:?} in {}", text(&o));
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn an_output_never_overwrites_an_input() {
    let dir = out_dir("outputs-inputs");
    let v = depth_frame(&dir, "v");
    let p = pcd_frame(&dir, "p");
    let before: Vec<Vec<u8>> = [&v, &p].iter().map(|f| std::fs::read(f).unwrap()).collect();
    refused(&["detect", s(&v), "--mask", s(&v)], "would overwrite the input");
    refused(&["detect", s(&p), "--points", s(&p)], "would overwrite the input");
    refused(&["detect", s(&p), "--json", &format!("{}/./p.pcd", dir.display())], "would overwrite the input");
    refused(&["compare", s(&p), "--backend", "cpu", "--image", s(&p)], "would overwrite the input");
    // The camera file beside the frame is an input too.
    refused(&["detect", s(&v), "--json", s(&dir.join("v.toml"))], "would overwrite the input");
    // Through a symbolic link and a hard link.
    #[cfg(unix)]
    {
        let link = dir.join("link.png");
        std::os::unix::fs::symlink(&v, &link).unwrap();
        refused(&["detect", s(&v), "--mask", s(&link)], "would overwrite the input");
        let hard = dir.join("hard.png");
        std::fs::hard_link(&v, &hard).unwrap();
        refused(&["detect", s(&v), "--overlay", s(&hard)], "would overwrite the input");
    }
    // A sequence whose outputs land on its own frames.
    let seq = dir.join("seq");
    std::fs::create_dir_all(&seq).unwrap();
    depth_frame(&seq, "a");
    depth_frame(&seq, "b");
    refused(&["detect", s(&seq), "--mask", &format!("{}/{{stem}}.png", seq.display())], "would overwrite the input");
    for (f, b) in [&v, &p].iter().zip(&before) {
        assert_eq!(&std::fs::read(f).unwrap(), b, "{} changed", f.display());
    }
}

#[test]
fn two_outputs_never_share_a_file() {
    let dir = out_dir("outputs-collide");
    let a = depth_frame(&dir, "a");
    std::fs::copy(&a, dir.join("a.tiff")).unwrap(); // not read: the stem collides first
    let p = pcd_frame(&dir, "p");
    let q = dir.join("sub");
    std::fs::create_dir_all(&q).unwrap();
    let p2 = pcd_frame(&q, "p");
    let out = dir.join("o/{stem}.png");
    refused(&["detect", s(&p), s(&p2), "--mask", s(&out)], "two frames with one {stem}");
    let same = dir.join("same.out");
    refused(&["detect", s(&p), "--json", s(&same), "--mask", s(&same)], "are the same file");
    assert!(!dir.join("o").join("p.png").exists() && !same.exists(), "nothing was written");
}

#[test]
fn inputs_are_checked_before_any_output_is_written() {
    let dir = out_dir("outputs-early");
    let v = depth_frame(&dir, "v");
    let mask = dir.join("mask.png");
    // An RGB picture of the wrong size fails before the mask is written.
    let rgb = dir.join("small.png");
    obsdet::io::png::write_rgb(&rgb, &obsdet::render::Rgb { width: 4, height: 4, data: vec![9; 48] }).unwrap();
    refused(&["detect", s(&v), "--rgb", s(&rgb), "--mask", s(&mask), "--overlay", s(&dir.join("o.png"))], "4×4");
    assert!(!mask.exists(), "the mask was written before the --rgb check");
    refused(&["detect", s(&v), "--rgb", s(&dir.join("missing.png")), "--mask", s(&mask)], "missing.png");
    assert!(!mask.exists());
    // An output folder that cannot be made (a file is in the way).
    let blocker = dir.join("blocker");
    std::fs::write(&blocker, b"x").unwrap();
    refused(&["detect", s(&v), "--mask", s(&blocker.join("m.png"))], "blocker");
    let o = obsdet(&["demo", "--quick", "--out", s(&blocker.join("demo"))]);
    assert!(!o.status.success() && text(&o).contains("blocker"), "{}", text(&o));
    // Refused before its work: no detection was run or reported.
    assert!(
        !text(&o).contains("obstacles") && !text(&o).contains(" ms"),
        "demo checks --out before its work: {}",
        text(&o)
    );
}

/// Files of `dir` whose name marks a temporary file.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.contains(".obsdet-"))
        .collect()
}

#[test]
fn a_failed_write_leaves_no_partial_file_and_keeps_the_old_one() {
    let dir = out_dir("outputs-atomic");
    let p = pcd_frame(&dir, "p");
    let (points, json) = (dir.join("points.pcd"), dir.join("r.json"));
    std::fs::write(&points, b"the previous points").unwrap();
    for out in [&points, &json] {
        let flag = if out == &points { "--points" } else { "--json" };
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_obsdet"))
            .args(["detect", s(&p), flag, s(out)])
            .env("OBSDET_FAULT_WRITE", "100")
            .output()
            .unwrap();
        assert!(!o.status.success() && text(&o).contains("no space left"), "{}", text(&o));
    }
    assert_eq!(std::fs::read(&points).unwrap(), b"the previous points", "the old file is untouched");
    assert!(!json.exists(), "no partial JSON");
    assert!(temporaries(&dir).is_empty(), "temporary files left: {:?}", temporaries(&dir));
    // Without the fault, the same run writes both.
    let o = obsdet(&["detect", s(&p), "--points", s(&points), "--json", s(&json)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(obsdet::io::pcd::read(&points).is_ok() && json.exists());
}

#[test]
fn a_full_filesystem_leaves_no_partial_file() {
    let dir = out_dir("outputs-tmpfs");
    let mnt = dir.join("small");
    std::fs::create_dir_all(&mnt).unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=64k", "tmpfs", s(&mnt)])
        .output()
        .is_ok_and(|o| o.status.success());
    if !mounted {
        eprintln!("skipped: cannot mount a tmpfs here (the injected-fault test covers the path)");
        return;
    }
    let Some(input) = common::shared("kinect/grabber_depth_mm.tiff") else {
        let _ = std::process::Command::new("umount").arg(&mnt).status();
        return;
    };
    let cameras = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/cameras");
    let points = mnt.join("points.pcd");
    let o = obsdet(&["detect", s(&input), "--cameras", s(&cameras), "--level", "camera", "--points", s(&points)]);
    let listing = temporaries(&mnt);
    let exists = points.exists();
    let _ = std::process::Command::new("umount").arg(&mnt).status();
    assert!(!o.status.success(), "3 MB of points fit in 64 kB? {}", text(&o));
    assert!(!exists && listing.is_empty(), "partial files left: {exists} {listing:?}");
}

#[test]
fn a_run_reads_what_an_earlier_run_wrote_beside_its_frames() {
    let dir = out_dir("outputs-beside");
    let p = pcd_frame(&dir, "p");
    // A PCD looks up no camera file: its own JSON summary beside it is harmless.
    let o = obsdet(&["detect", s(&p), "--json", s(&dir.join("p.json"))]);
    assert!(o.status.success(), "{}", text(&o));
    let o = obsdet(&["detect", s(&p)]);
    assert!(o.status.success(), "{}", text(&o));
    // A depth image with a summary JSON beside it and its camera TOML.
    let v = depth_frame(&dir, "v");
    std::fs::remove_file(dir.join("v.toml")).unwrap();
    std::fs::write(dir.join("camera.toml"), "fx = 51.2\nfy = 51.2\ncx = 32\ncy = 24\n").unwrap();
    let o = obsdet(&["detect", s(&v), "--json", s(&dir.join("v.json"))]);
    assert!(o.status.success(), "{}", text(&o));
    let o = obsdet(&["detect", s(&v)]);
    assert!(o.status.success(), "v.json (a summary) is not taken for the camera: {}", text(&o));
    // Image flags on a PCD are refused, naming them.
    refused(&["detect", s(&p), "--fx", "500", "--fy", "500", "--cx", "1", "--cy", "1"], "--fx, --fy, --cx, --cy");
    refused(&["detect", s(&p), "--depth-scale", "5000"], "--depth-scale");
}

#[test]
fn negative_values_reach_the_parameter_checks() {
    let dir = out_dir("outputs-negative");
    let p = pcd_frame(&dir, "p");
    refused(&["detect", s(&p), "--ht", "-0.1"], "H_T");
    refused(&["detect", s(&p), "--theta", "-5"], "theta_T");
    let o = obsdet(&["detect", s(&p), "--pitch", "-10", "--roll", "-3"]);
    assert!(o.status.success(), "{}", text(&o));
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 24, ..Default::default() })]
    /// Any spelling of an input's path as any output is refused: `./`,
    /// `sub/../`, doubled slashes, an absolute or relative path, through a
    /// symlink or a hard link.
    #[test]
    fn every_spelling_of_an_input_as_an_output_is_refused(
        flag in 0usize..4,
        dots in 0usize..3,
        absolute in proptest::bool::ANY,
        link in 0usize..3,
    ) {
        let dir = out_dir(&format!("outputs-prop-{flag}-{dots}-{absolute}-{link}"));
        let p = pcd_frame(&dir, "p");
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        let target = match link {
            #[cfg(unix)]
            1 => { let l = dir.join("sym.pcd"); std::os::unix::fs::symlink(&p, &l).unwrap(); l }
            2 => { let l = dir.join("hard.pcd"); std::fs::hard_link(&p, &l).unwrap(); l }
            _ => p.clone(),
        };
        let name = target.file_name().unwrap().to_string_lossy().to_string();
        let prefix = ["", "./", "sub/../"][dots];
        let spelled = if absolute {
            format!("{}//{prefix}{name}", dir.display())
        } else {
            format!("{prefix}{name}")
        };
        let before = std::fs::read(&p).unwrap();
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_obsdet"))
            .current_dir(&dir)
            .args(["detect", "p.pcd", ["--mask", "--overlay", "--points", "--json"][flag], &spelled])
            .output()
            .unwrap();
        proptest::prop_assert!(!o.status.success() && text(&o).contains("would overwrite the input"), "{}: {}", spelled, text(&o));
        proptest::prop_assert_eq!(std::fs::read(&p).unwrap(), before);
    }
}

#[test]
fn the_baseline_flag_is_honoured_with_a_cameras_folder() {
    let dir = out_dir("outputs-baseline");
    let cameras = dir.join("cameras");
    std::fs::create_dir_all(&cameras).unwrap();
    std::fs::write(cameras.join("d.toml"), "fx = 700\nfy = 700\ncx = 32\ncy = 24\n").unwrap();
    // Disparity 20 px everywhere (×256 as KITTI stores it).
    let data = vec![20 * 256u16; 64 * 48];
    let d = dir.join("d.png");
    obsdet::io::png::write_u16(&d, &obsdet::io::depth::Image16 { width: 64, height: 48, data }).unwrap();
    let base = ["detect", s(&d), "--disparity", "--cameras", s(&cameras), "--level", "camera"];
    refused(&base, "needs --baseline");
    let o = obsdet(&[&base[..], &["--baseline", "0.5"]].concat());
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("3072 valid"), "{}", text(&o));
}
