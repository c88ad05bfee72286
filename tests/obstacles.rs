//! Objects, laser scan and occupancy grid: generated boxes seen by a
//! pitched camera, the scan and grid against brute force, and the shared
//! frames end to end through the CLI.
mod common;
use common::{level_scene, obsdet, out_dir, text, Object as Box3};
use obsdet::obstacles::{grid, scan, Extractor, GridOptions, ObjectOptions, Options, ScanOptions, Scene};
use obsdet::{Backend, Detection, Detector, Level, Params, Preset};
use std::path::Path;

fn boxes() -> Vec<Box3> {
    let b = |x0, x1, z0, z1, h| Box3 { x: [x0, x1], z: [z0, z1], height: h, ramp_deg: None };
    vec![b(-0.9, -0.5, 2.0, 2.4, 0.30), b(0.1, 0.5, 2.2, 2.5, 0.45), b(0.8, 1.1, 3.0, 3.3, 0.25)]
}

fn detect(cloud: &obsdet::Cloud, level: Level) -> (Params, Detection) {
    let params = Params { focal: 525.0, ..Preset::Kinect.params() };
    let d = Detector::new(Backend::CpuFull, params).unwrap().detect_with(cloud, level).unwrap();
    (params, d)
}

#[test]
fn boxes_seen_by_a_pitched_camera_are_objects_of_their_size() {
    for (pitch, roll) in [(20.0, 0.0), (30.0, 0.0), (45.0, 0.0), (30.0, 12.0)] {
        let s = level_scene(640, 480, 525.0, pitch, roll, &boxes(), None);
        let (params, d) = detect(&s.cloud, Level::Auto);
        assert!(d.level.plane.is_some(), "pitch {pitch}: no floor");
        let scene = Scene::new(&s.cloud, &d, params.ht, None).unwrap();
        let mut x = Extractor::new();
        let objects = x.objects(&scene, &ObjectOptions::default()).unwrap();
        let what = format!("pitch {pitch}°, roll {roll}°");
        assert_eq!(objects.len(), 3, "{what}: {objects:#?}");
        for (k, truth) in boxes().iter().enumerate() {
            // The object nearest the box's centre.
            let c = [(truth.x[0] + truth.x[1]) / 2.0, (truth.z[0] + truth.z[1]) / 2.0];
            let o = objects
                .iter()
                .min_by(|a, b| {
                    let d = |o: &obsdet::obstacles::Object| (o.centroid[0] - c[0]).hypot(o.centroid[2] - c[1]);
                    d(a).total_cmp(&d(b))
                })
                .unwrap();
            let top = o.height_m.expect("a known floor");
            assert!((top - truth.height).abs() <= 0.02, "{what}: box {k} top {top:.3} vs {}", truth.height);
            if roll == 0.0 {
                // Without roll the level frame is the rendering frame: the extents.
                for (axis, range) in [(0, truth.x), (2, truth.z)] {
                    let (lo, hi) = (o.min[axis], o.max[axis]);
                    assert!(
                        (lo - range[0]).abs() <= 0.03 && (hi - range[1]).abs() <= 0.03,
                        "{what}: box {k} axis {axis}: [{lo:.3}, {hi:.3}] vs {range:?}"
                    );
                }
            }
            assert!(o.distance_m > 1.5 && o.distance_m < 3.5, "{what}: {o:?}");
        }
        // Labels: each object's points carry its id; ids are 1..=n.
        let labels = x.labels();
        for o in &objects {
            assert_eq!(labels.iter().filter(|&&l| l == o.id).count(), o.points, "{what}: object {}", o.id);
        }
        assert!(labels.iter().all(|&l| l as usize <= objects.len()));
        // Deterministic: the same frame, the same objects.
        assert_eq!(x.objects(&scene, &ObjectOptions::default()).unwrap(), objects);
    }
}

#[test]
fn the_scan_is_the_nearest_return_per_bin() {
    let s = level_scene(320, 240, 262.5, 30.0, 5.0, &boxes(), Some(4));
    let (params, d) = detect(&s.cloud, Level::Auto);
    let scene = Scene::new(&s.cloud, &d, params.ht, None).unwrap();
    let o = ScanOptions { band: Some((0.1, 0.4)), increment_deg: 1.0, range_min: 0.0 };
    let found = Extractor::new().extract(&scene, &Options { scan: Some(o), ..Default::default() }).unwrap();
    let sc = found.scan.unwrap();
    assert_eq!(sc.band, Some([0.1, 0.4]));
    let n = ((sc.angle_max - sc.angle_min) / sc.angle_increment).round() as usize + 1;
    assert_eq!(sc.ranges.len(), n);
    // Brute force: every obstacle point in the band, its bin, the minimum.
    let floor = d.level.plane.unwrap().height_m;
    let mut want = vec![f32::INFINITY; n];
    for i in 0..s.cloud.len() {
        if d.mask.data[i] == 0 || !s.cloud.is_valid(i) {
            continue;
        }
        let p = d.level.rotation.apply(s.cloud.point(i));
        let h = floor - p[1] as f64;
        if !(0.1..=0.4).contains(&h) {
            continue;
        }
        let a = scan::angle_of(p) as f64;
        assert!(a >= sc.angle_min - 1e-9 && a <= sc.angle_max + 1e-9, "a return outside the scan's span");
        let k = ((a - sc.angle_min) / sc.angle_increment).round() as usize;
        want[k] = want[k].min((p[0] * p[0] + p[2] * p[2]).sqrt());
    }
    assert_eq!(sc.ranges, want);
    assert!(want.iter().filter(|r| r.is_finite()).count() > 10);
    // Left is positive: box 0 (x < 0) lies at positive angles.
    let left = boxes()[0].x[1];
    let k = sc.ranges.iter().enumerate().filter(|(_, r)| r.is_finite()).map(|(k, _)| k).max().unwrap();
    let a = sc.angle_min + k as f64 * sc.angle_increment;
    assert!(a > 0.0 && left < 0.0, "the leftmost return is at {a} rad");
}

#[test]
fn the_grid_is_the_rasterized_points_as_map_server_reads_them() {
    let s = level_scene(320, 240, 262.5, 35.0, 0.0, &boxes(), None);
    let (params, d) = detect(&s.cloud, Level::Auto);
    let scene = Scene::new(&s.cloud, &d, params.ht, None).unwrap();
    let o = GridOptions { resolution: 0.1, max_range: None };
    let g = Extractor::new().extract(&scene, &Options { grid: Some(o), ..Default::default() }).unwrap().grid.unwrap();
    // Brute force: every valid point's cell, occupied over free.
    let floor = d.level.plane.unwrap().height_m;
    let mut want = vec![grid::UNKNOWN; g.width * g.height];
    let mut order: Vec<usize> = (0..s.cloud.len()).filter(|&i| s.cloud.is_valid(i)).collect();
    order.sort_by_key(|&i| d.mask.data[i]); // free first, then occupied over it
    for i in order {
        let p = d.level.rotation.apply(s.cloud.point(i));
        let (x, y) = grid::map_xy(p);
        let (c, row) = g.cell_of(x, y).expect("every point is on the grid");
        let h = floor - p[1] as f64;
        let cell = &mut want[row * g.width + c];
        if d.mask.data[i] != 0 && h >= params.ht {
            *cell = grid::OCCUPIED;
        } else if *cell == grid::UNKNOWN && (d.mask.data[i] != 0 || h.abs() < params.ht) {
            *cell = grid::FREE;
        }
    }
    assert!(g.cells == want, "the grid differs from the brute-force rasterization");
    for (v, n) in [(grid::OCCUPIED, 20), (grid::FREE, 200), (grid::UNKNOWN, 1)] {
        assert!(g.cells.iter().filter(|&&c| c == v).count() >= n, "too few cells of {v}");
    }
    // The written map, read as map_server does.
    let dir = out_dir("obstacles-grid");
    let yaml = dir.join("map.yaml");
    obsdet::io::map::write(&yaml, &g).unwrap();
    let text = std::fs::read_to_string(&yaml).unwrap();
    let field = |k: &str| text.lines().find_map(|l| l.strip_prefix(&format!("{k}: "))).unwrap().to_string();
    assert_eq!(field("image"), "map.pgm");
    assert_eq!(field("resolution"), "0.1");
    assert_eq!(
        (field("negate"), field("occupied_thresh"), field("free_thresh")),
        ("0".into(), "0.65".into(), "0.196".into())
    );
    let origin: Vec<f64> =
        field("origin").trim_matches(['[', ']']).split(',').map(|v| v.trim().parse().unwrap()).collect();
    let pgm = std::fs::read(dir.join("map.pgm")).unwrap();
    let header = format!("P5\n# obsdet occupancy grid, 0.1 m cells\n{} {}\n255\n", g.width, g.height);
    assert!(pgm.starts_with(header.as_bytes()));
    let pixels = &pgm[header.len()..];
    assert_eq!(pixels.len(), g.width * g.height);
    // A box top point: map x = level z, y = −level x; origin is the lower-left corner.
    let b = &boxes()[1];
    let (mx, my) = ((b.z[0] + b.z[1]) / 2.0, -(b.x[0] + b.x[1]) / 2.0);
    let col = ((mx - origin[0]) / 0.1).floor() as usize;
    let row = g.height - 1 - ((my - origin[1]) / 0.1).floor() as usize;
    let v = pixels[row * g.width + col];
    // map_server: p = (255 − v) / 255 occupied above 0.65; free below 0.196.
    let p = (255.0 - v as f64) / 255.0;
    assert!(p > 0.65 || g.at(col, row) == grid::FREE, "the box's centre cell reads {v}");
    for (k, &v) in pixels.iter().enumerate() {
        let p = (255.0 - v as f64) / 255.0;
        let reads = if p > 0.65 {
            grid::OCCUPIED
        } else if p < 0.196 {
            grid::FREE
        } else {
            grid::UNKNOWN
        };
        assert_eq!(reads, g.cells[k], "pixel {k} = {v}");
    }
}

#[test]
fn every_shared_frame_end_to_end() {
    let cameras = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/cameras");
    let dir = out_dir("obstacles-shared");
    let mut frames = vec![];
    for f in ["kinect/milk_cartoon_depth_mm.png", "kinect/tum_depth.png", "kinect/grabber_depth_mm.tiff"] {
        if let Some(p) = common::shared(f) {
            frames.push((p, vec!["--cameras", cameras.to_str().unwrap()]));
        }
    }
    if let Some(p) = common::shared("kinect/milk_cartoon.pcd") {
        frames.push((p, vec![]));
    }
    if let Some(p) = common::shared("stereo/kitti2015_000005_10_disparity.png") {
        let k =
            vec!["--preset", "stereo", "--disparity", "--baseline", "0.5327", "--fx", "721.5377", "--fy", "721.5377"];
        frames.push((p, [k, vec!["--cx", "609.5593", "--cy", "172.854"]].concat()));
    }
    for (input, extra) in frames {
        let stem = input.file_stem().unwrap().to_string_lossy().to_string();
        let out = |f: &str| dir.join(format!("{stem}.{f}"));
        let args: Vec<String> = [
            vec!["detect".into(), input.display().to_string()],
            extra.iter().map(|s| s.to_string()).collect(),
            ["objects.json", "labels.png", "scan.json", "grid.yaml", "ground.pcd", "points.pcd", "overlay.png"]
                .iter()
                .zip(["--objects", "--labels", "--scan", "--grid", "--ground", "--points", "--overlay"])
                .flat_map(|(f, flag)| [flag.to_string(), out(f).display().to_string()])
                .collect(),
        ]
        .concat();
        let o = obsdet(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(o.status.success(), "{stem}: {}", text(&o));
        let objects: serde_json::Value = serde_json::from_slice(&std::fs::read(out("objects.json")).unwrap()).unwrap();
        let list = objects["objects"].as_array().unwrap();
        assert!(["level", "camera"].contains(&objects["frame"].as_str().unwrap()));
        let labels = obsdet::io::png::read_u16(&out("labels.png")).unwrap();
        for (k, obj) in list.iter().enumerate() {
            assert_eq!(obj["id"].as_u64().unwrap() as usize, k + 1, "{stem}: ids count up");
            let n = labels.data.iter().filter(|&&l| l as usize == k + 1).count();
            assert_eq!(n as u64, obj["points"].as_u64().unwrap(), "{stem}: object {} pixels", k + 1);
        }
        let points = obsdet::io::pcd::read(&out("points.pcd")).unwrap().len();
        let ground = obsdet::io::pcd::read(&out("ground.pcd")).unwrap().len();
        let t = text(&o);
        let valid: usize = t.split(" valid").next().unwrap().rsplit(' ').next().unwrap().parse().unwrap();
        assert_eq!(points + ground, valid, "{stem}: obstacle and ground clouds split the valid points");
        let scan: serde_json::Value = serde_json::from_slice(&std::fs::read(out("scan.json")).unwrap()).unwrap();
        let n = ((scan["angle_max"].as_f64().unwrap() - scan["angle_min"].as_f64().unwrap())
            / scan["angle_increment"].as_f64().unwrap())
        .round() as usize
            + 1;
        assert_eq!(scan["ranges"].as_array().unwrap().len(), n, "{stem}");
        assert!(out("scan.png").is_file() && out("grid.pgm").is_file(), "{stem}");
        eprintln!("{stem}: {} objects ({})", list.len(), objects["frame"]);
    }
}

/// The detector's level-frame points, handed to the scene, give the very
/// outputs the extractor gets by rotating the cloud itself; a level cloud
/// of another size is refused, and one given in the camera frame is not used.
#[test]
fn the_detectors_level_cloud_gives_the_same_outputs() {
    let s = level_scene(320, 240, 262.5, 30.0, 5.0, &boxes(), None);
    let params = Params { focal: 262.5, ..Preset::Kinect.params() };
    let mut detector = Detector::new(Backend::CpuFull, params).unwrap();
    let d = detector.detect_with(&s.cloud, Level::Auto).unwrap();
    let level_cloud = detector.level_cloud().expect("a level-frame detection keeps its points");
    let options = Options {
        objects: Some(ObjectOptions { min_points: 5, ..ObjectOptions::default() }),
        scan: Some(ScanOptions::default()),
        grid: Some(GridOptions::default()),
    };
    let own = Scene::new(&s.cloud, &d, params.ht, None).unwrap();
    let given = Scene::new(&s.cloud, &d, params.ht, None).unwrap().with_level_cloud(Some(level_cloud)).unwrap();
    let (mut a, mut b) = (Extractor::new(), Extractor::new());
    let (from_own, from_given) = (a.extract(&own, &options).unwrap(), b.extract(&given, &options).unwrap());
    assert!(from_own.objects.as_ref().is_some_and(|o| !o.is_empty()), "{from_own:?}");
    assert_eq!(from_own.objects, from_given.objects);
    assert_eq!(from_own.scan, from_given.scan);
    assert_eq!(from_own.grid, from_given.grid);
    assert_eq!(a.labels(), b.labels());

    let small = level_scene(32, 24, 26.25, 30.0, 5.0, &boxes(), None).cloud;
    let e = Scene::new(&s.cloud, &d, params.ht, None).unwrap().with_level_cloud(Some(&small)).err().unwrap();
    assert!(e.to_string().contains("32×24") && e.to_string().contains("320×240"), "{e}");

    let camera = detector.detect_with(&s.cloud, Level::Camera).unwrap();
    assert!(detector.level_cloud().is_none(), "a camera-frame detection has no level cloud");
    let plain = Scene::new(&s.cloud, &camera, params.ht, None).unwrap();
    let ignored = Scene::new(&s.cloud, &camera, params.ht, None).unwrap().with_level_cloud(Some(&s.cloud)).unwrap();
    assert_eq!(a.extract(&plain, &options).unwrap().grid, b.extract(&ignored, &options).unwrap().grid);
}

/// Objects and labels do not depend on the threads: the rows are labelled
/// in stripes of sixteen, joined along their first rows. Random masks
/// (blobs that cross every stripe boundary, diagonal-only contacts) and a
/// shared frame, on 1 to 8 threads, against one thread.
#[test]
fn objects_are_the_same_on_any_number_of_threads() {
    let params = Params { focal: 525.0, ..Preset::Kinect.params() };
    let (w, h) = (97u32, 61u32);
    let n = (w * h) as usize;
    // A fronto-parallel plane 1.5 m away: every neighbour within the gap.
    let x = (0..n).map(|i| ((i % w as usize) as f32 - 48.0) * 0.004).collect();
    let y = (0..n).map(|i| ((i / w as usize) as f32 - 30.0) * 0.004).collect();
    let plane = obsdet::Cloud::new(w, h, x, y, vec![1.5; n]).unwrap();
    let mut cases = vec![];
    for seed in 1..6u64 {
        let mut rng = common::Rng(seed * 7919);
        let mut d = Detector::new(Backend::CpuFull, params).unwrap().detect(&plane).unwrap();
        let density = 0.35 + 0.1 * seed as f32;
        d.mask.data = (0..n).map(|_| (rng.next_f32() < density) as u8).collect();
        cases.push((plane.clone(), d));
    }
    for frame in common::real_frames().into_iter().take(2) {
        let (_, d) = detect(&frame.cloud, Level::Camera);
        cases.push((frame.cloud, d));
    }
    for (k, (cloud, d)) in cases.iter().enumerate() {
        let scene = Scene::new(cloud, d, params.ht, None).unwrap();
        let options = ObjectOptions { min_points: 1, ..ObjectOptions::default() };
        let mut one = None;
        for threads in [1, 2, 3, 5, 8] {
            let mut detector = Detector::new(Backend::CpuFull, params).unwrap();
            detector.set_threads(threads).unwrap();
            let mut x = Extractor::new();
            let objects = detector.install(|| x.objects(&scene, &options).unwrap());
            let got = (objects, x.labels().to_vec());
            assert!(!got.0.is_empty(), "case {k}: no objects");
            match &one {
                None => one = Some(got),
                Some(want) => assert!(*want == got, "case {k}: {threads} threads differ from one"),
            }
        }
    }
}

/// Objects against a plain flood fill of the definition (8-neighbours
/// join when closer than gap_m + gap_per_m · the larger depth): random
/// masks and depths, NaN holes, on frames whose objects cross the row
/// stripes; every label, count, box and bound equal, centroids to 1e-9 m.
#[test]
fn objects_are_the_components_of_a_flood_fill() {
    let params = Params { focal: 525.0, ..Preset::Kinect.params() };
    let options = ObjectOptions { min_points: 1, ..ObjectOptions::default() };
    for (seed, (w, h)) in [(3u64, (83usize, 71usize)), (5, (64, 40)), (9, (1, 50)), (11, (120, 3))] {
        let mut rng = common::Rng(seed * 104_729);
        let n = w * h;
        // Depths in steps and noise: neighbours join or not, by the rule.
        let (mut x, mut y, mut z) = (vec![0f32; n], vec![0f32; n], vec![0f32; n]);
        for i in 0..n {
            let (u, v) = ((i % w) as f32, (i / w) as f32);
            // Noise near the gap (6 cm at 1 m): links that are not transitive.
            let d = 1.0 + 0.5 * ((u / 9.0).floor() % 3.0) + 0.09 * rng.next_f32();
            (x[i], y[i], z[i]) = ((u - w as f32 / 2.0) * 0.004 * d, (v - h as f32 / 2.0) * 0.004 * d, d);
            if rng.next_f32() < 0.03 {
                x[i] = f32::NAN;
            }
        }
        let cloud = obsdet::Cloud::new(w as u32, h as u32, x, y, z).unwrap();
        let mut d = Detector::new(Backend::CpuFull, params).unwrap().detect(&cloud).unwrap();
        d.mask.data = (0..n).map(|_| (rng.next_f32() < 0.6) as u8).collect();
        let scene = Scene::new(&cloud, &d, params.ht, None).unwrap();
        let mut ex = Extractor::new();
        let objects = ex.objects(&scene, &options).unwrap();
        // The flood fill: components numbered by their first pixel.
        let member = |i: usize| d.mask.data[i] != 0 && cloud.is_valid(i);
        let close = |i: usize, j: usize| {
            let (p, q) = (cloud.point(i), cloud.point(j));
            let gap = options.gap_m as f32 + options.gap_per_m as f32 * p[2].max(q[2]);
            let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
            dx * dx + dy * dy + dz * dz < gap * gap
        };
        let mut want = vec![0u32; n];
        let mut count = 0;
        for start in 0..n {
            if !member(start) || want[start] != 0 {
                continue;
            }
            count += 1;
            want[start] = count;
            let mut stack = vec![start];
            while let Some(i) = stack.pop() {
                let (u, v) = ((i % w) as i64, (i / w) as i64);
                for (du, dv) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
                    let (a, b) = (u + du, v + dv);
                    if a < 0 || b < 0 || a >= w as i64 || b >= h as i64 {
                        continue;
                    }
                    let j = (b as usize) * w + a as usize;
                    if member(j) && want[j] == 0 && close(i, j) {
                        want[j] = count;
                        stack.push(j);
                    }
                }
            }
        }
        assert_eq!(ex.labels(), &want[..], "seed {seed}: labels");
        assert_eq!(objects.len(), count as usize, "seed {seed}");
        for o in &objects {
            let pixels: Vec<usize> = (0..n).filter(|&i| want[i] == o.id).collect();
            let pts: Vec<[f32; 3]> = pixels.iter().map(|&i| cloud.point(i)).collect();
            assert_eq!(o.points, pixels.len(), "seed {seed} object {}", o.id);
            let (us, vs) = (pixels.iter().map(|i| (i % w) as u32), pixels.iter().map(|i| (i / w) as u32));
            let pixel_box =
                [us.clone().min().unwrap(), vs.clone().min().unwrap(), us.max().unwrap(), vs.max().unwrap()];
            assert_eq!(o.pixel_box, pixel_box, "seed {seed} object {}", o.id);
            for c in 0..3 {
                let (lo, hi) =
                    pts.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), p| (l.min(p[c]), h.max(p[c])));
                assert_eq!((o.min[c], o.max[c]), (lo as f64, hi as f64), "seed {seed} object {} axis {c}", o.id);
                let mean = pts.iter().map(|p| p[c] as f64).sum::<f64>() / pts.len() as f64;
                assert!(
                    (o.centroid[c] - mean).abs() < 1e-9,
                    "seed {seed} object {}: {} vs {mean}",
                    o.id,
                    o.centroid[c]
                );
            }
            let near = pts.iter().map(|p| (p[0] as f64).powi(2) + (p[2] as f64).powi(2)).fold(f64::INFINITY, f64::min);
            assert_eq!(o.distance_m, near.sqrt(), "seed {seed} object {}", o.id);
        }
    }
}

/// An unorganized scan's objects against all pairs: clusters from 1 to
/// 60 m away (gaps from 6 cm to 1.8 m, so every level of the search in
/// space), spread about their gap so that some points join and some not.
#[test]
fn objects_in_space_are_the_components_of_all_pairs() {
    let params = Params { focal: 525.0, ..Preset::Lidar.params() };
    let options = ObjectOptions { min_points: 1, ..ObjectOptions::default() };
    let (g0, g1) = (options.gap_m as f32, options.gap_per_m as f32);
    for seed in [2u64, 7] {
        let mut rng = common::Rng(seed * 15_485_863);
        let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
        for _ in 0..40 {
            let (r, a, e) =
                (1.0 + 59.0 * rng.next_f32(), std::f32::consts::TAU * rng.next_f32(), 0.6 * rng.next_f32() - 0.3);
            let c = [r * a.cos() * e.cos(), r * e.sin(), r * a.sin() * e.cos()];
            let spread = 2.0 * (g0 + g1 * r);
            for _ in 0..35 {
                let o = [0, 1, 2].map(|_| spread * (rng.next_f32() - 0.5));
                x.push(if rng.next_f32() < 0.02 { f32::NAN } else { c[0] + o[0] });
                y.push(c[1] + o[1]);
                z.push(c[2] + o[2]);
            }
        }
        let n = x.len();
        let cloud = obsdet::Cloud::new(n as u32, 1, x, y, z).unwrap().into_unorganized().into_scanner();
        let mut d = Detector::new(Backend::CpuFull, params).unwrap().detect_with(&cloud, Level::Camera).unwrap();
        d.mask.data = (0..n).map(|_| (rng.next_f32() < 0.8) as u8).collect();
        let scene = Scene::new(&cloud, &d, params.ht, None).unwrap();
        let mut ex = Extractor::new();
        let objects = ex.objects(&scene, &options).unwrap();
        // All pairs, the rule as documented: the gap at the larger range.
        let member: Vec<bool> = (0..n).map(|i| d.mask.data[i] != 0 && cloud.is_valid(i)).collect();
        let range = |i: usize| {
            let p = cloud.point(i);
            ((p[0] * p[0] + p[1] * p[1]) + p[2] * p[2]).sqrt()
        };
        let mut parent: Vec<usize> = (0..n).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                i = parent[i];
            }
            i
        }
        for i in (0..n).filter(|&i| member[i]) {
            for j in (i + 1..n).filter(|&j| member[j]) {
                let (p, q) = (cloud.point(i), cloud.point(j));
                let gap = g0 + g1 * range(i).max(range(j));
                let (dx, dy, dz) = (p[0] - q[0], p[1] - q[1], p[2] - q[2]);
                if dx * dx + dy * dy + dz * dz < gap * gap {
                    let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
        let (mut want, mut ids) = (vec![0u32; n], std::collections::HashMap::new());
        for i in (0..n).filter(|&i| member[i]) {
            let r = root(&mut parent, i);
            let next = ids.len() as u32 + 1;
            want[i] = *ids.entry(r).or_insert(next);
        }
        assert_eq!(ex.labels(), &want[..], "seed {seed}");
        assert_eq!(objects.len(), ids.len(), "seed {seed}");
        assert!(
            objects.len() > 40 && objects.len() < member.iter().filter(|&&m| m).count() / 3,
            "seed {seed}: {}",
            objects.len()
        );
    }
}
