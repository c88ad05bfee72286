//! Scanners that see all around: the exact axis conversion, validity by
//! range, the KITTI reader, the sensor model an input is read with, the
//! full definition on 360° clouds (against all pairs), a generated ring
//! scanner over a floor with boxes on a tilted mount, the per-point label
//! file, and the SemanticKITTI evaluation on generated labels.
mod common;
use common::{obsdet, out_dir, shared, text};
use obsdet::io::lidar::{self, Axes, Model, SensorKind, Wanted};
use obsdet::{cpu, Backend, Cloud, Detector, Down, Level, Preset};
use std::path::Path;

#[test]
fn rep103_becomes_camera_axes_exactly_and_validity_is_by_range() {
    let c = Cloud::new(4, 1, vec![1.5, -2.0, 0.0, f32::NAN], vec![0.25, 3.0, 0.0, 1.0], vec![-0.75, 0.5, 0.0, 1.0])
        .unwrap()
        .into_unorganized();
    let m = Model { sensor: SensorKind::Lidar, axes: Axes::Rep103 };
    let s = lidar::apply(c, m);
    // x_c = −y, y_c = −z, z_c = x.
    assert_eq!((s.x[0], s.y[0], s.z[0]), (-0.25, 0.75, 1.5));
    assert_eq!((s.x[1], s.y[1], s.z[1]), (-3.0, -0.5, -2.0));
    assert!(s.is_scanner());
    // Behind the sensor (z_c < 0) is valid for a scanner; the origin and NaN are not.
    assert_eq!((0..4).map(|i| s.is_valid(i)).collect::<Vec<_>>(), [true, true, false, false]);
    assert!(!obsdet::cloud::is_valid_point(s.x[1], s.y[1], s.z[1]), "a camera's rule: z > 0");
}

fn write_bin(path: &Path, pts: &[[f32; 3]]) {
    let bytes: Vec<u8> = pts.iter().flat_map(|p| [p[0], p[1], p[2], 0.5]).flat_map(f32::to_le_bytes).collect();
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn inputs_say_what_sensor_they_come_from() {
    let dir = out_dir("lidar-sensor");
    let bin = dir.join("scan.bin");
    write_bin(&bin, &[[1.0, 2.0, 3.0], [-4.0, 5.0, -6.0]]);
    let f = obsdet::io::load(&bin, &Default::default()).unwrap();
    assert_eq!(f.model, Model { sensor: SensorKind::Lidar, axes: Axes::Rep103 });
    assert_eq!(
        (f.cloud.x.clone(), f.cloud.y.clone(), f.cloud.z.clone()),
        (vec![-2.0, -5.0], vec![-3.0, 6.0], vec![1.0, -4.0])
    );
    let optical = Wanted { sensor: None, axes: Some(Axes::Optical) };
    let f = obsdet::io::load(&bin, &obsdet::io::ImageOptions { lidar: optical, ..Default::default() }).unwrap();
    assert_eq!((f.cloud.x[1], f.cloud.z[1]), (-4.0, -6.0));
    std::fs::write(dir.join("bad.bin"), [0u8; 20]).unwrap();
    let e = obsdet::io::load(&dir.join("bad.bin"), &Default::default()).unwrap_err().to_string();
    assert!(e.contains("20 bytes: a KITTI scan is 16 bytes a point"), "{e}");
    // A PCD with a ring field is a LiDAR's; one in front of a camera is not.
    let ring = dir.join("ring.pcd");
    std::fs::write(&ring, "VERSION 0.7\nFIELDS x y z ring\nSIZE 4 4 4 2\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA ascii\n1 2 3 0\n4 5 6 1\n").unwrap();
    assert_eq!(obsdet::io::load(&ring, &Default::default()).unwrap().model.sensor, SensorKind::Lidar);
    if let Some(milk) = shared("kinect/milk_cartoon.pcd") {
        assert_eq!(obsdet::io::load(&milk, &Default::default()).unwrap().model, Model::default());
    }
    let json = dir.join("scan.json");
    let o = obsdet(&["detect", bin.to_str().unwrap(), "--json", json.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!((report["sensor"].as_str(), report["axes"].as_str()), (Some("lidar"), Some("rep103")));
    assert_eq!(report["ht"].as_f64(), Some(Preset::Lidar.params().ht), "a LiDAR input defaults to the lidar preset");
    let o = obsdet(&["detect", bin.to_str().unwrap(), "--backend", "cpu"]);
    assert!(!o.status.success() && text(&o).contains("needs an organized cloud"), "{}", text(&o));
}

/// Boxes (world: x forward, y left, z up; floor at z = −height):
/// [x0, x1, y0, y1, top above the floor].
const BOXES: [[f64; 5]; 3] = [[5.0, 6.0, 1.5, 2.5, 0.8], [-6.0, -5.4, -3.0, -2.4, 1.2], [2.0, 2.8, -6.0, -5.0, 0.5]];

/// The horizontal distance of world point (x, y) from the nearest box.
fn from_boxes(x: f64, y: f64) -> f64 {
    BOXES
        .iter()
        .map(|b| (b[0] - x).max(x - b[1]).max(0.0).hypot((b[2] - y).max(y - b[3]).max(0.0)))
        .fold(f64::MAX, f64::min)
}

type Scene = (Vec<[f32; 3]>, Vec<bool>, Vec<[f64; 2]>);

/// A ring scanner `height` m above a floor, pitched and rolled, seeing
/// boxes all around: its points in REP 103 sensor axes, per point whether
/// it lies on a box, and where it lies on the world's ground plane.
fn ring_scene(height: f64, pitch_deg: f64, roll_deg: f64) -> Scene {
    let boxes = BOXES;
    let (p, r) = (pitch_deg.to_radians(), roll_deg.to_radians());
    // The sensor's axes in the world: roll about x, then pitch about y.
    let rot = |v: [f64; 3]| {
        let [x, y, z] = v;
        let (y, z) = (y * r.cos() - z * r.sin(), y * r.sin() + z * r.cos());
        let (x, z) = (x * p.cos() + z * p.sin(), -x * p.sin() + z * p.cos());
        [x, y, z]
    };
    let (mut pts, mut on_box, mut world) = (vec![], vec![], vec![]);
    for ring in 0..40 {
        let elevation = (-30.0 + ring as f64 * 1.0f64).to_radians();
        for step in 0..900 {
            let azimuth = (step as f64 * 0.4).to_radians();
            let d = [elevation.cos() * azimuth.cos(), elevation.cos() * azimuth.sin(), elevation.sin()];
            let w = rot(d);
            let mut best: Option<(f64, bool)> = (w[2] < -1e-6).then(|| (-height / w[2], false));
            for b in &boxes {
                let lo = [b[0], b[2], -height];
                let hi = [b[1], b[3], -height + b[4]];
                let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
                for a in 0..3 {
                    if w[a].abs() < 1e-12 {
                        if 0.0 < lo[a] || 0.0 > hi[a] {
                            t0 = f64::INFINITY;
                        }
                        continue;
                    }
                    let (ta, tb) = (lo[a] / w[a], hi[a] / w[a]);
                    t0 = t0.max(ta.min(tb));
                    t1 = t1.min(ta.max(tb));
                }
                if t0 <= t1 && t0 > 0.0 && best.is_none_or(|(t, _)| t0 < t) {
                    best = Some((t0, true));
                }
            }
            if let Some((t, boxed)) = best.filter(|(t, _)| *t < 40.0) {
                pts.push([d[0] * t, d[1] * t, d[2] * t].map(|v| v as f32));
                on_box.push(boxed);
                world.push([w[0] * t, w[1] * t]);
            }
        }
    }
    (pts, on_box, world)
}

#[test]
fn a_tilted_ring_scanner_finds_its_boxes_and_not_its_floor() {
    let dir = out_dir("lidar-ring");
    let (pts, on_box, world) = ring_scene(1.6, 12.0, -7.0);
    let bin = dir.join("ring.bin");
    write_bin(&bin, &pts);
    let labels = dir.join("ring.labels");
    let json = dir.join("ring.json");
    let objects = dir.join("ring-objects.json");
    let o = obsdet(&[
        "detect",
        bin.to_str().unwrap(),
        "--labels-bin",
        labels.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "--objects",
        objects.to_str().unwrap(),
        "--birdseye",
        dir.join("ring.png").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let got = lidar::read_labels(&labels).unwrap();
    assert_eq!(got.len(), pts.len(), "one label a point, in input order");
    // The bird's-eye picture: 10 px a metre around the sensor, the 40 m
    // reach of the generated rays at most.
    let picture = obsdet::io::png::read_rgb(&dir.join("ring.png")).unwrap();
    assert!(picture.width == picture.height && picture.width <= 801 && picture.width > 200, "{}", picture.width);
    assert!(picture.data.chunks(3).any(|p| p == [220, 30, 30]), "obstacles are drawn red");
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let height = report["level"]["plane"]["height_m"].as_f64().unwrap();
    assert!((height - 1.6).abs() < 0.02, "sensor height {height}");
    let boxed: Vec<usize> = (0..pts.len()).filter(|&i| on_box[i]).collect();
    let found = boxed.iter().filter(|&&i| got[i] == 1).count();
    assert!(boxed.len() > 300 && found as f64 >= 0.9 * boxed.len() as f64, "{found} of {} box points", boxed.len());
    // Floor points are marked only in the halo the definition marks at a
    // box's foot: within H_max·cot θ_T = 0.6 m of it.
    for i in (0..pts.len()).filter(|&i| !on_box[i] && got[i] == 1) {
        let [x, y] = world[i];
        assert!(from_boxes(x, y) <= 0.6 + 1e-3, "a floor point {:.2} m from every box is marked", from_boxes(x, y));
    }
    let floor_marked = (0..pts.len()).filter(|&i| !on_box[i] && got[i] == 1).count();
    let floor = (0..pts.len()).filter(|&i| !on_box[i]).count();
    assert!(floor > 10_000);
    assert!((floor_marked as f64) < 0.02 * floor as f64, "{floor_marked} of {floor} floor points marked");
    assert!(got.iter().all(|&l| l <= 1), "every generated point is valid");
    // The boxes are the objects, clustered in space (a scan has no image):
    // tops and footprints as generated (level frame: x right, z forward).
    let found: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&objects).unwrap()).unwrap();
    let list = found["objects"].as_array().unwrap();
    assert_eq!(list.len(), BOXES.len(), "{found}");
    for b in BOXES {
        let o = list
            .iter()
            .find(|o| (o["height_m"].as_f64().unwrap() - b[4]).abs() < 0.06)
            .unwrap_or_else(|| panic!("no object {} m high in {found}", b[4]));
        let extent = |axis: usize| o["max"][axis].as_f64().unwrap() - o["min"][axis].as_f64().unwrap();
        let (forward, left) = (b[1] - b[0], b[3] - b[2]);
        assert!((extent(2) - forward).abs() < 0.15 && (extent(0) - left).abs() < 0.15, "box {b:?}: {o}");
    }
}

#[test]
fn full_equals_all_pairs_on_360_degree_scans() {
    let Some(scan) = shared("lidar/000000.bin") else { return };
    let f = obsdet::io::load(&scan, &Default::default()).unwrap();
    let pick = |v: &[f32]| v.iter().step_by(41).copied().collect::<Vec<f32>>();
    let (x, y, z) = (pick(&f.cloud.x), pick(&f.cloud.y), pick(&f.cloud.z));
    let n = x.len() as u32;
    let small = Cloud::new(n, 1, x, y, z).unwrap().into_unorganized().into_scanner();
    let d = Preset::Lidar.params().derived().predicate;
    let same =
        |a: &obsdet::Mask, b: &obsdet::Mask, what: &str| assert!(a == b, "{what}: {:?}", a.first_differences(b, 8));
    same(&cpu::full::detect(&small, &small, &d), &cpu::full::brute_force(&small, &small, &d), "camera frame");
    let r = Down::new(0.05, 1.0, -0.03).unwrap().rotation();
    let mut pts = small.clone();
    obsdet::level::rotate_into(&small, &r, &mut pts).unwrap();
    same(&cpu::full::detect(&small, &pts, &d), &cpu::full::brute_force(&small, &pts, &d), "level frame");
    // The detector on the whole scan: behind the sensor counts.
    let mut det = Detector::new(Backend::CpuFull, Preset::Lidar.params()).unwrap();
    let m = det.detect_with(&f.cloud, Level::Auto).unwrap();
    assert_eq!(m.valid, f.cloud.len());
    let behind = (0..f.cloud.len()).filter(|&i| f.cloud.z[i] < 0.0 && m.mask.data[i] != 0).count();
    assert!(behind > 1000, "{behind} obstacle points behind the sensor");
    let again = det.detect_with(&f.cloud, Level::Auto).unwrap();
    assert!(again.mask == m.mask);
}

#[test]
fn semantickitti_evaluation_follows_patchworks_protocol() {
    let dir = out_dir("lidar-eval");
    for sub in ["velodyne", "labels"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    let (pts, on_box, _) = ring_scene(1.6, 0.0, 0.0);
    write_bin(&dir.join("velodyne/000000.bin"), &pts);
    // Boxes are cars (10), the floor is road (40), every 10th floor point
    // vegetation (70, left out), with an instance id in the high 16 bits.
    let labels: Vec<u32> = (0..pts.len())
        .map(|i| {
            (7 << 16)
                | if on_box[i] {
                    10
                } else if i % 10 == 0 {
                    70
                } else {
                    40
                }
        })
        .collect();
    lidar::write_labels(&dir.join("labels/000000.label"), &labels).unwrap();
    let o = obsdet(&["eval", "semantickitti", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    let line = out.lines().find(|l| l.starts_with("1 scans:")).unwrap_or_else(|| panic!("{out}"));
    // The same numbers from obsdet's own labels of the scan and the protocol.
    let mine = dir.join("mine.labels");
    let o =
        obsdet(&["detect", dir.join("velodyne/000000.bin").to_str().unwrap(), "--labels-bin", mine.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let (mut tp, mut fp, mut fneg) = (0.0, 0.0, 0.0);
    for (&truth, &got) in labels.iter().zip(&lidar::read_labels(&mine).unwrap()) {
        match (truth & 0xffff, got == 1) {
            (70, _) => {}
            (10, true) => tp += 1.0,
            (40, true) => fp += 1.0,
            (10, false) => fneg += 1.0,
            _ => {}
        }
    }
    let (p, r) = (tp / (tp + fp), tp / (tp + fneg));
    let want = format!("precision {p:.3}, recall {r:.3}, F1 {:.3}", 2.0 * p * r / (p + r));
    assert!(line.contains(&want), "{line} ≠ {want}");
    assert!(r > 0.95, "{line}");
    let counted: usize = line.split("; ").nth(1).unwrap().split_whitespace().next().unwrap().parse().unwrap();
    assert_eq!(counted, labels.iter().filter(|&&l| l & 0xffff != 70).count(), "vegetation is left out");
    std::fs::write(dir.join("labels/000000.label"), [0u8; 8]).unwrap();
    let o = obsdet(&["eval", "semantickitti", dir.to_str().unwrap()]);
    assert!(!o.status.success() && text(&o).contains("2 labels for the"), "{}", text(&o));
}

#[test]
fn the_peer_bench_sets_patchwork_beside_obsdet_on_the_same_scans() {
    let Some(scan) = shared("lidar/000000.bin") else { return };
    if common::venv_python().is_none() {
        return;
    }
    let dir = out_dir("lidar-peer");
    let o = obsdet(&["bench", scan.to_str().unwrap(), "--peer", "patchwork", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let table = std::fs::read_to_string(dir.join("peer.md")).unwrap();
    let row = table.lines().find(|l| l.starts_with("| 000000 |")).unwrap_or_else(|| panic!("{table}"));
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    assert_eq!(cells[2], "124668", "every point of the scan");
    let f1: f64 = cells[8].parse().unwrap();
    assert!(f1 >= 0.85, "agreement with Patchwork++'s non-ground: F1 {f1}");
    let o = obsdet(&[
        "bench",
        "../shared/data/kinect/milk_cartoon.pcd",
        "--peer",
        "patchwork",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!o.status.success() && text(&o).contains("--peer patchwork takes KITTI .bin scans"), "{}", text(&o));
}
