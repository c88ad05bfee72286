//! ROS 2 bags, checked against an implementation not written here: the
//! input bags are written by the Python `rosbags` package from the shared
//! frames (both storages), obsdet's output bags are read back with it, and
//! every mask equals `obsdet detect` on the same depth image and
//! orientation. The virtual environment is made by `make venv` (part of
//! `make test`); without it these tests are skipped outside CI.
mod common;
use common::{obsdet, out_dir, shared, text};
use obsdet::io::{self, depth::Image16};
use std::path::{Path, PathBuf};
use std::process::Command;

const K: [f64; 9] = [525.0, 0.0, 319.5, 0.0, 525.0, 239.5, 0.0, 0.0, 1.0];
const INTRINSICS: [&str; 8] = ["--fx", "525", "--fy", "525", "--cx", "319.5", "--cy", "239.5"];
const T0: i64 = 1_700_000_000_000_000_000;
const PERIOD: i64 = 33_333_333;

fn script(python: &Path, name: &str, args: &[&Path]) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/ros").join(name);
    let out = Command::new(python).arg(path).args(args).output().expect("python runs");
    assert!(out.status.success(), "{name}: {}", text(&out));
    String::from_utf8(out.stdout).unwrap()
}

/// The three shared Kinect frames in millimetres, 640×480.
fn frames() -> Option<Vec<Image16>> {
    let milk = io::png::read_u16(&shared("kinect/milk_cartoon_depth_mm.png")?).unwrap();
    let grabber = io::tiff::read_u16(&shared("kinect/grabber_depth_mm.tiff")?).unwrap();
    let mut tum = io::png::read_u16(&shared("kinect/tum_depth.png")?).unwrap();
    for d in &mut tum.data {
        *d = ((*d as u32 + 2) / 5) as u16; // 1/5000 m to mm
    }
    Some(vec![milk, grabber, tum])
}

/// Accelerometer readings at rest (up, m/s², a camera pitched down): the
/// IMU logs one 10 ms before frames 0 and 2; frame 1 has none within the
/// 20 ms tolerance the test gives, so it keeps frame 0's.
const ACCEL: [Option<[f64; 3]>; 3] = [Some([0.0, -8.036_3, -5.627_0]), None, Some([0.42, -6.9, -6.96])];

struct Bags {
    dir: PathBuf,
    images: Vec<PathBuf>,
}

/// The input bags, written by rosbags, and the frames as 16-bit PNGs.
fn bags(name: &str) -> Option<(PathBuf, Bags)> {
    let python = common::venv_python()?;
    let frames = frames()?;
    let dir = out_dir(name);
    let mut list = vec![];
    let mut images = vec![];
    for (k, f) in frames.iter().enumerate() {
        let raw = dir.join(format!("frame{k}.u16"));
        std::fs::write(&raw, f.data.iter().flat_map(|d| d.to_le_bytes()).collect::<Vec<u8>>()).unwrap();
        let png = dir.join(format!("frame{k}.png"));
        io::png::write_u16(&png, f).unwrap();
        images.push(png);
        list.push(serde_json::json!({
            "raw": raw, "width": f.width, "height": f.height,
            "stamp_ns": T0 + k as i64 * PERIOD, "accel": ACCEL[k],
        }));
    }
    let manifest = dir.join("manifest.json");
    std::fs::write(&manifest, serde_json::json!({"k": K, "frames": list}).to_string()).unwrap();
    script(&python, "make_bags.py", &[&manifest, &dir]);
    Some((python, Bags { dir, images }))
}

fn stem(k: usize) -> String {
    let ns = T0 + k as i64 * PERIOD;
    format!("{}.{:09}", ns / 1_000_000_000, ns % 1_000_000_000)
}

fn run_ok(args: &[&str]) -> String {
    let o = obsdet(args);
    assert!(o.status.success(), "obsdet {args:?}: {}", text(&o));
    text(&o)
}

fn mask_pixels(path: &Path) -> Vec<u8> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    buf.truncate(info.buffer_size());
    buf
}

/// `obsdet detect` on frame `k`'s PNG with `level` flags: its mask.
fn reference(b: &Bags, k: usize, level: &[&str]) -> Vec<u8> {
    let out = b.dir.join(format!("ref{k}-{}.png", level.join("").replace(['-', ',', '.'], "")));
    let (image, out_s) = (b.images[k].to_str().unwrap(), out.to_str().unwrap());
    let mut args = vec!["detect", image, "--backend", "cpu", "--mask", out_s];
    args.extend(INTRINSICS);
    args.extend(level);
    run_ok(&args);
    mask_pixels(&out)
}

fn accel_flag(a: [f64; 3]) -> String {
    format!("{:?},{:?},{:?}", a[0], a[1], a[2])
}

#[test]
fn depth_bags_in_both_storages_give_the_masks_of_their_images() {
    let Some((python, b)) = bags("bag-depth16") else { return };
    // The orientation of each frame: its IMU reading, or the previous one.
    let used = [ACCEL[0].unwrap(), ACCEL[0].unwrap(), ACCEL[2].unwrap()];
    let expected: Vec<Vec<u8>> = (0..3)
        .map(|k| {
            let flag = accel_flag(used[k]);
            reference(&b, k, &["--accel", &flag])
        })
        .collect();
    let mut db3 = std::fs::read_dir(b.dir.join("depth16_db3")).unwrap().flatten().map(|e| e.path());
    let db3_file = db3.find(|p| io::extension_of(p) == "db3").unwrap();
    let mut mcap = std::fs::read_dir(b.dir.join("depth16_mcap")).unwrap().flatten().map(|e| e.path());
    let mcap_file = mcap.find(|p| io::extension_of(p) == "mcap").unwrap();
    for (k, input) in [b.dir.join("depth16_mcap"), b.dir.join("depth16_db3"), mcap_file, db3_file].iter().enumerate() {
        let out = b.dir.join(format!("run{k}"));
        let out_bag = out.join("out.mcap");
        let masks = out.join("{stem}.png");
        let printed = run_ok(&[
            "detect",
            input.to_str().unwrap(),
            "--backend",
            "cpu",
            "--imu-topic",
            "/imu/data",
            "--imu-tolerance",
            "20",
            "--mask",
            masks.to_str().unwrap(),
            "--out-bag",
            out_bag.to_str().unwrap(),
        ]);
        assert!(printed.contains("3 frames of /camera/depth/image_raw"), "{printed}");
        assert!(printed.contains("camera from /camera/depth/camera_info"), "{printed}");
        let json = script(&python, "read_bag.py", &[&out_bag, &out.join("read")]);
        let topics: serde_json::Value = serde_json::from_str(&json).unwrap();
        for topic in ["/obsdet/mask", "/obsdet/obstacles", "/obsdet/ground", "/obsdet/scan"] {
            let messages = topics[topic]["messages"].as_array().unwrap_or_else(|| panic!("{topic} in {json}"));
            assert_eq!(messages.len(), 3, "{topic}");
            for (f, m) in messages.iter().enumerate() {
                let ns = T0 + f as i64 * PERIOD;
                assert_eq!(m["log_time"].as_i64().unwrap(), ns, "{topic} {f}");
                assert_eq!(m["sec"].as_i64().unwrap() * 1_000_000_000 + m["nanosec"].as_i64().unwrap(), ns);
                assert_eq!(m["frame_id"], "camera_depth_optical_frame");
            }
        }
        for f in 0..3 {
            let mask = &topics["/obsdet/mask"]["messages"][f];
            assert_eq!((mask["width"].as_u64(), mask["height"].as_u64()), (Some(640), Some(480)));
            assert_eq!(mask["encoding"], "mono8");
            let (sec, nsec) = stem(f).split_once('.').map(|(a, b)| (a.to_string(), b.to_string())).unwrap();
            let pixels = std::fs::read(out.join("read").join(format!("mask_{sec}_{nsec}.bin"))).unwrap();
            assert!(
                pixels == expected[f],
                "input {k}, frame {f}: the bag's mask differs from obsdet detect on the PNG"
            );
            assert_eq!(mask_pixels(&out.join(format!("{}.png", stem(f)))), expected[f]);
            let marked = pixels.iter().filter(|&&p| p == 255).count() as u64;
            assert!(marked > 1000, "frame {f}: {marked} obstacles");
            let obstacles = &topics["/obsdet/obstacles"]["messages"][f];
            assert_eq!(obstacles["width"].as_u64(), Some(marked));
            assert_eq!(obstacles["fields"], serde_json::json!(["x", "y", "z"]));
            assert!(topics["/obsdet/ground"]["messages"][f]["width"].as_u64().unwrap() > 1000);
            assert!(topics["/obsdet/scan"]["messages"][f]["finite"].as_u64().unwrap() > 0);
        }
    }
}

#[test]
fn float_images_and_organized_clouds_read_as_their_files() {
    let Some((_, b)) = bags("bag-float") else { return };
    let out = b.dir.join("float");
    run_ok(&[
        "detect",
        b.dir.join("depth32_mcap").to_str().unwrap(),
        "--backend",
        "cpu",
        "--mask",
        out.join("{stem}.png").to_str().unwrap(),
    ]);
    for k in 0..3 {
        assert!(mask_pixels(&out.join(format!("{}.png", stem(k)))) == reference(&b, k, &[]), "32FC1 frame {k}");
    }
    let cloud = b.dir.join("cloud");
    run_ok(&[
        "detect",
        b.dir.join("cloud_mcap").to_str().unwrap(),
        "--backend",
        "cpu",
        "--mask",
        cloud.join("bag.png").to_str().unwrap(),
    ]);
    let pcd = b.dir.join("cloud.pcd");
    run_ok(&["detect", pcd.to_str().unwrap(), "--backend", "cpu", "--mask", cloud.join("pcd.png").to_str().unwrap()]);
    let (from_bag, from_pcd) = (mask_pixels(&cloud.join("bag.png")), mask_pixels(&cloud.join("pcd.png")));
    assert!(from_bag.iter().filter(|&&p| p != 0).count() > 1000);
    assert!(from_bag == from_pcd, "the PointCloud2 topic and the PCD of the same points differ");
}

#[test]
fn info_lists_topics_and_bad_requests_are_one_line() {
    let Some((_, b)) = bags("bag-errors") else { return };
    let bag = b.dir.join("depth16_db3");
    let bag_s = bag.to_str().unwrap();
    let info = run_ok(&["info", bag_s]);
    for want in [
        ["/camera/depth/image_raw", "sensor_msgs/msg/Image", "3 messages"],
        ["/camera/depth/camera_info", "sensor_msgs/msg/CameraInfo", "3 messages"],
        ["/imu/data", "sensor_msgs/msg/Imu", "2 messages"],
    ] {
        assert!(info.lines().any(|l| want.iter().all(|w| l.contains(w))), "{want:?} in {info}");
    }
    let cases: [(&[&str], &str); 5] = [
        (&["--topic", "/nope"], "no topic /nope; the bag has /camera/depth/camera_info"),
        (&["--topic", "/imu/data"], "--topic /imu/data is sensor_msgs/msg/Imu"),
        (
            &["--imu-topic", "/camera/depth/image_raw"],
            "--imu-topic /camera/depth/image_raw is sensor_msgs/msg/Image, not sensor_msgs/msg/Imu",
        ),
        (
            &["--imu-topic", "/imu/data", "--pitch", "30"],
            "--imu-topic and --down/--pitch/--accel/--orientations each give the orientation",
        ),
        (&["--imu-tolerance", "-1"], "imu-tolerance: -1 ms"),
    ];
    for (flags, message) in cases {
        let mut args = vec!["detect", bag_s];
        args.extend(flags);
        let o = obsdet(&args);
        assert!(!o.status.success() && text(&o).contains(message), "{flags:?}: {}", text(&o));
        assert_eq!(String::from_utf8_lossy(&o.stderr).lines().count(), 1, "{}", text(&o));
    }
    let o = obsdet(&["detect", bag_s, b.images[0].to_str().unwrap(), "--out-bag", "never.mcap"]);
    assert!(!o.status.success() && text(&o).contains("--out-bag writes the frames of bag inputs"), "{}", text(&o));
    assert!(!Path::new("never.mcap").exists());
    let o = obsdet(&["detect", b.images[0].to_str().unwrap(), "--topic", "/x"]);
    assert!(
        !o.status.success() && text(&o).contains("--topic names a topic of a bag, and no input is a bag"),
        "{}",
        text(&o)
    );
    // A bag that cannot be finished leaves nothing behind.
    let out = b.dir.join("failed");
    std::fs::create_dir_all(&out).unwrap();
    let out_bag = out.join("out.mcap");
    let o = Command::new(env!("CARGO_BIN_EXE_obsdet"))
        .args(["detect", bag_s, "--backend", "cpu", "--out-bag", out_bag.to_str().unwrap()])
        .env("OBSDET_FAULT_WRITE", "20000")
        .output()
        .unwrap();
    assert!(!o.status.success() && text(&o).contains("no space left"), "{}", text(&o));
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0, "a partial bag or temporary file remains");
    // And an output bag never replaces an input.
    let input_file =
        std::fs::read_dir(&bag).unwrap().flatten().map(|e| e.path()).find(|p| io::extension_of(p) == "db3").unwrap();
    let o = obsdet(&["detect", bag_s, "--out-bag", input_file.to_str().unwrap()]);
    assert!(!o.status.success() && text(&o).contains("would overwrite the input"), "{}", text(&o));
}
