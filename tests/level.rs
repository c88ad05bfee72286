//! The level frame (docs/method.md, "The level frame"): scenes seen by a
//! pitched and rolled camera, bit-identity of the backends in that frame,
//! and the floor estimate's accuracy.
mod common;
use common::{footprint_distance, level_objects, level_scene, Hit, LevelScene};
use obsdet::level::{floor, Down, Level, Source};
use obsdet::{cpu, Backend, Cloud, Detector, Mask, Params, Preset};

fn kinect(focal: f64) -> Params {
    Params { focal, ..Preset::Kinect.params() }
}

fn down(s: &LevelScene) -> Down {
    Down::new(s.down[0], s.down[1], s.down[2]).unwrap()
}

/// The level-frame coordinates (f64, rendering rotation) of pixel i.
fn level_xz(s: &LevelScene, i: usize) -> (f64, f64) {
    let p = s.cloud.point(i).map(|v| v as f64);
    let r = s.to_level;
    (r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2], r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2])
}

fn detect(backend: Backend, params: Params, cloud: &Cloud, level: Level) -> Mask {
    Detector::new(backend, params).unwrap().detect_with(cloud, level).unwrap().mask
}

/// What the definition must give on a tilted scene, in the level frame.
fn check_scene(s: &LevelScene, mask: &Mask, what: &str) {
    let halo = Preset::Kinect.params().hmax / Preset::Kinect.params().theta_deg.to_radians().tan() + 0.01;
    let objects = &s.objects;
    let near_other = |i: usize, me: Option<usize>, margin: f64| {
        let (x, z) = level_xz(s, i);
        objects.iter().enumerate().any(|(k, o)| Some(k) != me && footprint_distance(o, x, z) <= margin)
    };
    let (mut far_floor, mut far_floor_marked) = (0, 0);
    let mut per_object = vec![(0usize, 0usize); objects.len()];
    let (mut steep, mut steep_marked, mut gentle, mut gentle_marked) = (0, 0, 0, 0);
    for (i, hit) in s.hits.iter().enumerate() {
        let marked = mask.data[i] != 0;
        match *hit {
            Hit::Floor if !near_other(i, None, halo) => {
                far_floor += 1;
                far_floor_marked += marked as usize;
            }
            Hit::Object(k) | Hit::Slope(k) => {
                per_object[k].0 += 1;
                per_object[k].1 += marked as usize;
                if let (Hit::Slope(_), Some(deg)) = (*hit, objects[k].ramp_deg) {
                    let (x, _) = level_xz(s, i);
                    let o = &objects[k];
                    // The middle of the slope: its sides' halo cannot reach.
                    if x - o.x[0] > 0.25 && o.x[1] - x > 0.25 && !near_other(i, Some(k), 0.25) {
                        if deg > 45.0 {
                            (steep, steep_marked) = (steep + 1, steep_marked + marked as usize);
                        } else {
                            (gentle, gentle_marked) = (gentle + 1, gentle_marked + marked as usize);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    assert!(far_floor > 1000, "{what}: {far_floor} floor points in view");
    assert_eq!(far_floor_marked, 0, "{what}: floor points farther than H_max·cot θ_T from every object marked");
    for (k, o) in objects.iter().enumerate() {
        let (seen, marked) = per_object[k];
        assert!(seen >= 20, "{what}: object {k} ({o:?}) shows {seen} points");
        if o.ramp_deg.is_none() && o.height < 0.07 {
            // H_T − 1 cm: no pair of its own; others' halos excluded.
            let lone = (0..s.hits.len())
                .filter(|&i| s.hits[i] == Hit::Object(k) && mask.data[i] != 0 && !near_other(i, Some(k), halo))
                .count();
            assert_eq!(lone, 0, "{what}: the step of {} m (below H_T) has obstacle points", o.height);
        } else if o.ramp_deg.is_none() {
            assert!(marked >= 10, "{what}: the step of {} m has {marked} obstacle points of {seen}", o.height);
        }
    }
    assert!(steep >= 20 && steep_marked * 10 >= steep * 9, "{what}: steep ramp {steep_marked} of {steep} marked");
    assert!(gentle >= 20, "{what}: gentle ramp's middle shows {gentle} points");
    assert_eq!(gentle_marked, 0, "{what}: gentle ramp (θ_T − 2°) marked at {gentle_marked} of {gentle} points");
}

#[test]
fn tilted_cameras_see_boxes_steps_and_ramps_by_gravity() {
    let (w, h, f) = (320, 240, 262.5);
    for (pitch, roll) in [(0.0, 0.0), (20.0, 0.0), (46.0, 0.0), (60.0, 0.0), (30.0, 30.0), (30.0, -30.0), (46.0, 12.0)]
    {
        let s = level_scene(w, h, f, pitch, roll, &level_objects(), None);
        let what = format!("pitch {pitch}°, roll {roll}°");
        let level = detect(Backend::CpuFull, kinect(f), &s.cloud, Level::Given(down(&s)));
        check_scene(&s, &level, &what);
        if pitch >= 46.0 {
            // The camera frame (option 1) calls that floor an obstacle.
            let camera = detect(Backend::CpuFull, kinect(f), &s.cloud, Level::Camera);
            let floor: Vec<usize> = (0..s.hits.len()).filter(|&i| s.hits[i] == Hit::Floor).collect();
            let marked = floor.iter().filter(|&&i| camera.data[i] != 0).count();
            assert!(marked * 2 > floor.len(), "{what}: camera frame marks {marked} of {} floor points", floor.len());
        }
    }
}

#[test]
fn a_level_camera_gives_the_camera_frame_mask() {
    let s = level_scene(160, 120, 131.25, 0.0, 0.0, &level_objects(), Some(3));
    assert_eq!(Down::LEVEL.rotation(), obsdet::level::Rotation::IDENTITY);
    for b in [Backend::CpuFull, Backend::Cpu, Backend::CpuMulti] {
        let p = kinect(131.25);
        assert_eq!(detect(b, p, &s.cloud, Level::Given(Down::LEVEL)), detect(b, p, &s.cloud, Level::Camera), "{b}");
    }
}

/// Pixels where two masks differ, for messages.
fn same(a: &Mask, b: &Mask, what: &str) {
    assert!(a == b, "{what}: masks differ at {:?}", a.first_differences(b, 8));
}

#[test]
fn full_equals_all_pairs_in_the_level_frame() {
    for (pitch, roll, seed) in [(46.0, 0.0, 1), (25.0, -20.0, 2), (60.0, 30.0, 3)] {
        let s = level_scene(80, 60, 65.6, pitch, roll, &level_objects(), Some(seed));
        let d = Params { focal: 65.6, ..Preset::Kinect.params() }.derived().predicate;
        let r = down(&s).rotation();
        let mut pts = s.cloud.clone();
        obsdet::level::rotate_into(&s.cloud, &r, &mut pts).unwrap();
        let what = format!("pitch {pitch}, roll {roll}");
        same(&cpu::full::detect(&s.cloud, &pts, &d), &cpu::full::brute_force(&s.cloud, &pts, &d), &what);
        same(
            &detect(Backend::CpuFull, kinect(65.6), &s.cloud, Level::Given(down(&s))),
            &cpu::full::brute_force(&s.cloud, &pts, &d),
            &what,
        );
    }
}

#[test]
fn proper_backends_agree_in_the_level_frame() {
    let mut cases: Vec<(String, Cloud, Params, Level)> = vec![];
    for (pitch, roll, seed) in [(46.0, 0.0, 7), (15.0, 25.0, 8)] {
        let s = level_scene(320, 240, 262.5, pitch, roll, &level_objects(), Some(seed));
        cases.push((format!("scene {pitch}/{roll}"), s.cloud.clone(), kinect(262.5), Level::Given(down(&s))));
    }
    for frame in common::real_frames() {
        let level = match floor::estimate(&frame.cloud) {
            Ok(p) => Level::Given(p.down()),
            Err(_) => Level::Given(Down::from_pitch_roll(20.0, 5.0).unwrap()),
        };
        cases.push((frame.name.to_string(), frame.cloud, frame.params, level));
    }
    for (name, cloud, params, level) in &cases {
        let multi = detect(Backend::CpuMulti, *params, cloud, *level);
        same(&detect(Backend::Cpu, *params, cloud, *level), &multi, &format!("{name}: cpu vs cpu-multi"));
        if cloud.len() <= 320 * 240 {
            same(&detect(Backend::CpuSingle, *params, cloud, *level), &multi, &format!("{name}: cpu-single"));
        }
        // Every policy's mask is within the full one's.
        let full = detect(Backend::CpuFull, *params, cloud, *level);
        assert_eq!(multi.count_not_in(&full), 0, "{name}: proper ⊄ full in the level frame");
    }
}

#[test]
fn the_paper_kernels_refuse_the_level_frame() {
    let s = level_scene(40, 30, 33.0, 30.0, 0.0, &level_objects(), None);
    for b in [Backend::CpuK1, Backend::CpuK2] {
        let mut d = Detector::new(b, kinect(33.0)).unwrap();
        let e = d.detect_with(&s.cloud, Level::Auto).unwrap_err().to_string();
        assert!(e.contains("camera frame only") && e.contains(b.name()), "{b}: {e}");
        assert!(d.detect_with(&s.cloud, Level::Camera).is_ok());
    }
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot: f64 = (0..3).map(|i| a[i] * b[i]).sum();
    let (na, nb) = (a.iter().map(|v| v * v).sum::<f64>().sqrt(), b.iter().map(|v| v * v).sum::<f64>().sqrt());
    (dot / (na * nb)).clamp(-1.0, 1.0).acos().to_degrees()
}

#[test]
fn the_floor_estimate_is_within_half_a_degree_and_2_cm_on_noisy_scenes() {
    for (i, (pitch, roll)) in
        [(0.0, 0.0), (10.0, 0.0), (30.0, 0.0), (46.0, 0.0), (60.0, 0.0), (30.0, 30.0), (30.0, -30.0), (50.0, 20.0)]
            .into_iter()
            .enumerate()
    {
        let s = level_scene(640, 480, 525.0, pitch, roll, &level_objects(), Some(100 + i as u64));
        let plane = floor::estimate(&s.cloud).unwrap_or_else(|e| panic!("pitch {pitch} roll {roll}: {e}"));
        let up = s.down.map(|v| -v);
        let err = angle_deg(plane.normal, up);
        assert!(err <= 0.5, "pitch {pitch}, roll {roll}: normal {err:.3}° off");
        assert!((plane.height_m - s.height).abs() <= 0.02, "pitch {pitch}: height {} vs {}", plane.height_m, s.height);
        let again = floor::estimate(&s.cloud).unwrap();
        assert_eq!(again, plane, "the estimate is deterministic");
        let d = plane.down();
        assert!((d.pitch_deg() - pitch).abs() < 0.5 && (d.roll_deg() - roll).abs() < 0.6, "{pitch}/{roll}: {d:?}");
    }
}

/// The least-squares plane (PCA) through points, written here apart from
/// the estimator: its unit normal.
fn lsq_normal(points: &[[f64; 3]]) -> [f64; 3] {
    let n = points.len() as f64;
    let c: [f64; 3] = std::array::from_fn(|a| points.iter().map(|p| p[a]).sum::<f64>() / n);
    let m = nalgebra::Matrix3::from_fn(|r, k| points.iter().map(|p| (p[r] - c[r]) * (p[k] - c[k])).sum::<f64>());
    let e = nalgebra::SymmetricEigen::new(m);
    let v = e.eigenvectors.column(e.eigenvalues.imin()).into_owned();
    [v.x, v.y, v.z]
}

#[test]
fn the_floor_estimate_on_the_shared_kinect_frames() {
    for frame in common::real_frames().into_iter().filter(|f| f.params == Preset::Kinect.params()) {
        let plane = floor::estimate(&frame.cloud).unwrap_or_else(|e| panic!("{}: {e}", frame.name));
        // Every point of the plane's surface (twice the estimator's band),
        // fitted by least squares apart from the estimator.
        let on: Vec<[f64; 3]> = (0..frame.cloud.len())
            .filter(|&i| frame.cloud.is_valid(i))
            .map(|i| frame.cloud.point(i))
            .filter(|p| plane.height_of(*p).abs() <= 2.0 * floor::tolerance(p[2] as f64))
            .map(|p| p.map(|v| v as f64))
            .collect();
        let n = lsq_normal(&on);
        let err = angle_deg(plane.normal, n).min(angle_deg(plane.normal, n.map(|v| -v)));
        eprintln!(
            "{}: tilt {:.2}°, camera {:.3} m above the plane, {} inliers; {err:.3}° from the least-squares plane",
            frame.name,
            plane.tilt_deg(),
            plane.height_m,
            plane.inliers
        );
        assert!(err <= 1.0, "{}: {err:.3}° from the least-squares plane of its {} points", frame.name, on.len());
    }
}

#[test]
fn no_floor_means_the_camera_frame_or_the_last_estimate() {
    // A wall facing the camera: no plane below it.
    let (w, h) = (64u32, 48u32);
    let n = (w * h) as usize;
    let wall = Cloud::new(
        w,
        h,
        (0..n).map(|i| (i % 64) as f32 * 0.01).collect(),
        (0..n).map(|i| (i / 64) as f32 * 0.01).collect(),
        vec![2.0; n],
    )
    .unwrap();
    let e = floor::estimate(&wall).unwrap_err();
    assert!(e.starts_with("no floor plane"), "{e}");
    let mut d = Detector::new(Backend::CpuFull, kinect(50.0)).unwrap();
    let r = d.detect_with(&wall, Level::Auto).unwrap();
    assert_eq!(r.level.source, Source::Camera);
    assert!(r.level.note.as_deref().unwrap().contains("camera frame is used"), "{:?}", r.level.note);
    // After a frame with a floor, the estimate carries over.
    let s = level_scene(64, 48, 52.5, 30.0, 0.0, &level_objects(), None);
    let first = d.detect_with(&s.cloud, Level::Auto).unwrap();
    assert_eq!(first.level.source, Source::Auto);
    assert!(first.level.plane.is_some());
    let carried = d.detect_with(&wall, Level::Auto).unwrap();
    assert_eq!(carried.level.source, Source::Auto);
    assert_eq!(carried.level.down, first.level.down);
    assert!(carried.level.plane.is_none() && carried.level.note.unwrap().contains("last estimate"));
}

#[test]
fn orientation_sources_agree() {
    let d = Down::from_pitch_roll(30.0, -12.0).unwrap();
    let v = d.vector();
    assert_eq!(Down::from_accel(-9.81 * v[0], -9.81 * v[1], -9.81 * v[2]).unwrap().rotation(), d.rotation());
    assert!((d.pitch_deg() - 30.0).abs() < 1e-9 && (d.roll_deg() + 12.0).abs() < 1e-9);
    // ROS: a level optical frame in a z-up world is RPY (−90°, 0, −90°).
    let ros = Down::from_quaternion(-0.5, 0.5, -0.5, 0.5).unwrap().vector();
    assert!(angle_deg(ros, [0.0, 1.0, 0.0]) < 1e-9, "{ros:?}");
    // The rotation takes the down vector to +y.
    let r = d.rotation();
    let p = r.apply([v[0] as f32, v[1] as f32, v[2] as f32]);
    assert!((p[0].abs() < 1e-6) && (p[1] - 1.0).abs() < 1e-6 && p[2].abs() < 1e-6, "{p:?}");
    // Upside down.
    assert_eq!(Down::new(0.0, -1.0, 0.0).unwrap().rotation().0, [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]);
    for bad in [(0.0, 0.0, 0.0), (f64::NAN, 1.0, 0.0), (f64::INFINITY, 0.0, 0.0)] {
        assert!(Down::new(bad.0, bad.1, bad.2).unwrap_err().to_string().contains("down"));
    }
}

/// The level cloud a detection keeps is `rotate_into`'s, bit for bit, frame
/// after frame of one detector, whatever rotates it (cpu-full and cpu in
/// the pass that surveys their grid, the others apart): frames whose
/// invalid pixels move (sparse rows, a dense frame, holes), a point whose
/// rotation overflows f32, and a scanner's cloud. The masks are cpu-full's
/// on those points.
#[test]
fn the_level_cloud_is_the_rotation_frame_after_frame() {
    let s = level_scene(320, 240, 262.5, 30.0, 5.0, &level_objects(), Some(4));
    let n = s.cloud.len();
    let holes = |keep: &dyn Fn(usize) -> bool| {
        let mut c = s.cloud.clone();
        for i in (0..n).filter(|&i| !keep(i)) {
            c.z[i] = [f32::NAN, 0.0, -1.0][i % 3];
        }
        c
    };
    let mut overflow = holes(&|i| i % 7 != 0);
    let far = (0..n).find(|&i| overflow.is_valid(i)).unwrap();
    (overflow.x[far], overflow.y[far], overflow.z[far]) = (3e38, 3e38, 3e38);
    let frames = [
        holes(&|i| (i / 320) % 5 == 0 || i % 11 == 0), // sparse: a stereo frame's rows
        s.cloud.clone(),                               // dense
        holes(&|i| (i / 4000) % 2 == 1),               // holes in other places
        overflow,
        holes(&|i| i % 3 != 1),
    ];
    let params = kinect(262.5);
    let down = down(&s);
    let c = params.derived().predicate;
    for backend in [Backend::CpuFull, Backend::Cpu, Backend::CpuMulti] {
        let mut detector = Detector::new(backend, params).unwrap();
        for (k, cloud) in frames.iter().chain([&frames[1], &frames[0]]).enumerate() {
            let d = detector.detect_with(cloud, Level::Given(down)).unwrap();
            let mut want = Cloud::new(1, 1, vec![0.0], vec![0.0], vec![0.0]).unwrap();
            obsdet::level::rotate_into(cloud, &down.rotation(), &mut want).unwrap();
            let got = detector.level_cloud().expect("a level-frame detection keeps its points");
            for (a, (g, w)) in [(&got.x, &want.x), (&got.y, &want.y), (&got.z, &want.z)].into_iter().enumerate() {
                let bits = |v: &Vec<f32>| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert!(bits(g) == bits(w), "{backend}, frame {k}: axis {a} differs from rotate_into");
            }
            if backend == Backend::CpuFull {
                same(&d.mask, &cpu::full::detect(cloud, &want, &c), &format!("frame {k}"));
            }
        }
    }
    // A scanner: valid by range, all around.
    let scan = s.cloud.clone().into_scanner();
    let mut detector = Detector::new(Backend::CpuFull, Preset::Lidar.params()).unwrap();
    let d = detector.detect_with(&scan, Level::Given(down)).unwrap();
    let mut want = scan.clone();
    obsdet::level::rotate_into(&scan, &down.rotation(), &mut want).unwrap();
    let got = detector.level_cloud().unwrap();
    assert!(got.z.iter().zip(&want.z).all(|(g, w)| g.to_bits() == w.to_bits()), "scanner");
    same(&d.mask, &cpu::full::detect(&scan, &want, &Preset::Lidar.params().derived().predicate), "scanner");
}
