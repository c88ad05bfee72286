//! Backends against each other: cpu-single == cpu-multi bit for bit, every
//! policy ⊆ full, and cpu-full's grid == the all-pairs definition.
mod common;
use obsdet::cpu::full;
use obsdet::{Backend, Cloud, Detector, Level, Mask, Params, Preset};
use std::sync::atomic::{AtomicU32, Ordering};

fn detect(cloud: &Cloud, params: Params, b: Backend) -> Mask {
    Detector::new(b, params).unwrap().detect(cloud).unwrap().mask
}

fn assert_same(a: &Mask, b: &Mask, what: &str) {
    assert!(a == b, "{what}: masks differ at {:?} ({} vs {} marked)", a.first_differences(b, 5), a.count(), b.count());
}

/// single == multi, k1/k2/multi ⊆ full, on one cloud.
fn check_invariants(name: &str, cloud: &Cloud, params: Params) {
    let full = detect(cloud, params, Backend::CpuFull);
    let multi = detect(cloud, params, Backend::CpuMulti);
    assert_same(&detect(cloud, params, Backend::CpuSingle), &multi, &format!("{name}: cpu-single vs cpu-multi"));
    assert_same(&detect(cloud, params, Backend::Cpu), &multi, &format!("{name}: cpu vs cpu-multi"));
    for (b, m) in [
        (Backend::CpuMulti, multi),
        (Backend::CpuK1, detect(cloud, params, Backend::CpuK1)),
        (Backend::CpuK2, detect(cloud, params, Backend::CpuK2)),
    ] {
        assert_eq!(m.count_not_in(&full), 0, "{name}: {b} marks {} pixels cpu-full does not", m.count_not_in(&full));
    }
    eprintln!(
        "{name}: full {} / proper {} obstacles of {} valid",
        full.count(),
        detect(cloud, params, Backend::CpuMulti).count(),
        cloud.valid_count()
    );
}

macro_rules! real_frame_test {
    ($test:ident, $name:expr) => {
        #[test]
        fn $test() {
            let Some(f) = common::real_frames().into_iter().find(|f| f.name == $name) else {
                return;
            };
            check_invariants(f.name, &f.cloud, f.params);
        }
    };
}
real_frame_test!(milk_cartoon_pcd, "milk_cartoon.pcd");
real_frame_test!(milk_cartoon_png, "milk_cartoon_depth_mm.png");
real_frame_test!(tum_depth, "tum_depth.png");
real_frame_test!(grabber_tiff, "grabber_depth_mm.tiff");
real_frame_test!(mug_table_stereo, "mug_table_stereo.pcd");
real_frame_test!(kitti_disparity, "kitti2015_000005_10_disparity.png");

#[test]
fn generated_scenes() {
    for (i, (w, h)) in [(97u32, 61u32), (64, 64), (1, 50), (50, 1), (1, 1), (131, 7)].into_iter().enumerate() {
        let cloud = common::scene(w, h, 7 + i as u64);
        check_invariants(&format!("scene {w}×{h}"), &cloud, Preset::Kinect.params());
        check_invariants(&format!("scene {w}×{h} stereo"), &cloud, Preset::Stereo.params());
    }
}

#[test]
fn all_invalid_frames_mark_nothing() {
    let n = 40 * 30;
    let cloud = Cloud::new(40, 30, vec![f32::NAN; n], vec![0.0; n], vec![0.0; n]).unwrap();
    for b in common::built_backends() {
        assert_eq!(detect(&cloud, Preset::Kinect.params(), b).count(), 0, "{b}");
    }
}

#[test]
fn full_grid_equals_all_pairs() {
    let kinect = Preset::Kinect.params();
    for seed in 1..6u64 {
        let cloud = common::scene(53, 41, seed);
        for params in [
            kinect,
            Preset::Stereo.params(),
            Params { theta_deg: 10.0, ..kinect },
            Params { theta_deg: 89.5, ..kinect },
        ] {
            let d = params.derived().predicate;
            assert_same(
                &full::detect(&cloud, &cloud, &d),
                &full::brute_force(&cloud, &cloud, &d),
                &format!("seed {seed} θ {}", params.theta_deg),
            );
        }
    }
    // An unorganized cloud of random points in a 0.6 m cube: dense pairs.
    let mut rng = common::Rng(99);
    let n = 3000;
    let mut pick = || (0..n).map(|_| rng.next_f32() * 0.6).collect::<Vec<_>>();
    let (x, y, z) = (pick(), pick(), pick());
    let cloud = Cloud::new(n as u32, 1, x, y, z.iter().map(|v| v + 0.5).collect()).unwrap().into_unorganized();
    let d = kinect.derived().predicate;
    let m = full::detect(&cloud, &cloud, &d);
    assert!(m.count() > 100);
    assert_same(&m, &full::brute_force(&cloud, &cloud, &d), "random cube");
}

/// One set of cpu-full buffers over frames that change size, spread and
/// layout (as a stream's do): each mask equals all pairs. The lattice puts
/// points exactly on cell and sub-cell faces (H_max / 12 apart), the far
/// outliers force coarser cells, negative coordinates test the floor.
#[test]
fn full_buffers_reused_across_frames_equal_all_pairs() {
    let params = Preset::Kinect.params();
    let d = params.derived().predicate;
    let step = params.hmax as f32 / 12.0;
    let lattice = |n: usize, origin: f32| {
        let (mut x, mut y, mut z) = (vec![], vec![], vec![]);
        for i in 0..n * n * n {
            let (a, b, c) = (i % n, i / n % n, i / n / n);
            x.push(origin + a as f32 * step);
            y.push(origin + b as f32 * step * 1.5);
            z.push(1.0 + c as f32 * step);
        }
        Cloud::new(x.len() as u32, 1, x, y, z).unwrap().into_unorganized()
    };
    let mut spread = common::scene(40, 30, 7);
    for i in 0..6 {
        let far = 50.0 + 40.0 * i as f32;
        (spread.x[i], spread.y[i], spread.z[i]) = (-far, far * 0.3, far);
    }
    let empty = Cloud::new(4, 1, vec![f32::NAN; 4], vec![0.0; 4], vec![0.0; 4]).unwrap();
    let frames = [common::scene(53, 41, 3), lattice(9, -0.4), spread, empty, lattice(5, 0.0), common::scene(20, 12, 9)];
    let mut buffers = full::Full::new();
    for (k, cloud) in frames.iter().enumerate() {
        let m = buffers.detect(cloud, cloud, &d);
        assert_same(&m, &full::brute_force(cloud, cloud, &d), &format!("frame {k}"));
        assert_same(&m, &full::detect(cloud, cloud, &d), &format!("frame {k}, fresh buffers"));
    }
}

#[test]
fn projected_backends_refuse_unorganized_clouds() {
    let cloud = common::scene(30, 1, 3).into_unorganized();
    for b in [Backend::CpuSingle, Backend::CpuMulti, Backend::CpuK1, Backend::CpuK2] {
        let e = Detector::new(b, Preset::Kinect.params()).unwrap().detect(&cloud).unwrap_err();
        assert!(e.to_string().contains("unorganized"), "{b}: {e}");
    }
    assert!(Detector::new(Backend::CpuFull, Preset::Kinect.params()).unwrap().detect(&cloud).is_ok());
}

#[test]
fn np_is_the_sum_of_paper_window_areas() {
    let cloud = common::scene(20, 10, 5);
    let params = Preset::Kinect.params();
    let d = Detector::new(Backend::CpuMulti, params).unwrap().detect(&cloud).unwrap();
    let c = params.derived().window;
    let expected: u64 = (0..cloud.len())
        .filter(|&i| cloud.is_valid(i))
        .map(|i| {
            let s = c.sizes(cloud.z[i], 20);
            s.w as u64 * s.h as u64
        })
        .sum();
    assert_eq!(d.np, expected);
    assert!(d.np > 0 && d.points_per_ms() > 0.0);
}

/// Every backend reports the frame's valid points and Eq. (7) work, in
/// both frames and on kept buffers (a larger frame's before: the level
/// frame's report reads the floor estimate's copies of the valid points):
/// frames of several of the pass's chunks, a scanner's (whose work is its
/// pairs) among them.
#[test]
fn every_backend_reports_the_frames_valid_points_and_work() {
    let params = Preset::Kinect.params();
    let window = params.derived().window;
    let image = common::scene(256, 200, 7);
    let scan = common::scene(300, 120, 8).into_scanner();
    let larger = common::scene(400, 300, 9);
    let cases: [(&Cloud, &[Backend]); 2] =
        [(&image, &[Backend::CpuMulti, Backend::Cpu, Backend::CpuFull, Backend::CpuK2]), (&scan, &[Backend::CpuFull])];
    for (cloud, backends) in cases {
        let want = obsdet::window::valid_and_work(cloud, &window);
        let valid = (0..cloud.len()).filter(|&i| cloud.is_valid(i)).count();
        assert!(cloud.len() > 1 << 15 && valid > 1000 && want.0 == valid, "{} valid of {}", want.0, cloud.len());
        if cloud.is_scanner() {
            assert_eq!(want.1, (valid * (valid - 1)) as u64);
        } else {
            let c = |z: f32| window.sizes(z, 256);
            let sum: u64 = (0..cloud.len())
                .filter(|&i| cloud.is_valid(i))
                .map(|i| c(cloud.z[i]).w as u64 * c(cloud.z[i]).h as u64)
                .sum();
            assert_eq!(want.1, sum);
        }
        for &b in backends {
            let mut d = Detector::new(b, params).unwrap();
            let levels: &[Level] = if b.takes_level() { &[Level::Camera, Level::Auto] } else { &[Level::Camera] };
            d.detect_with(&larger, levels[levels.len() - 1]).unwrap();
            for &level in levels {
                for _ in 0..2 {
                    let r = d.detect_with(cloud, level).unwrap();
                    assert_eq!((r.valid, r.np), want, "{b} {level:?}");
                }
            }
        }
    }
}

#[test]
fn decimation_keeps_every_nth_pixel() {
    let n = 5 * 3;
    let v: Vec<f32> = (0..n).map(|i| i as f32).collect();
    let c = Cloud::new(5, 3, v.clone(), v.clone(), v).unwrap();
    let d = c.decimated(2).unwrap();
    assert_eq!((d.width(), d.height()), (2, 1));
    assert_eq!(d.z, vec![0.0, 2.0]);
    assert!(c.decimated(0).is_err());
    assert!(!c.into_unorganized().decimated(1).unwrap().is_organized());
}

/// Adversarial scenes for the pruning of `cpu`: dense walls, steps at every
/// height near H_T and H_max, noise, NaN holes, tiny and huge depths.
#[test]
fn cpu_equals_cpu_multi_on_adversarial_scenes() {
    let k = Preset::Kinect.params();
    let scenes = common::adversarial_scenes();
    let n = scenes[0].1.len();
    for (name, cloud) in &scenes {
        for params in [k, Preset::Stereo.params(), Params { theta_deg: 80.0, ..k }, Params { theta_deg: 5.0, ..k }] {
            let multi = detect(cloud, params, Backend::CpuMulti);
            assert_same(&detect(cloud, params, Backend::Cpu), &multi, &format!("{name} θ {}", params.theta_deg));
            assert_eq!(multi.count_not_in(&detect(cloud, params, Backend::CpuFull)), 0, "{name}: proper ⊆ full");
        }
    }
    // The scenes must exercise the predicate: the wall is an obstacle.
    assert!(detect(&scenes[0].1, k, Backend::Cpu).count() > n / 2);
}

/// The Kinect preset for a generated scene of `width` columns (its focal
/// length is 0.8·width): windows of a few pixels to tens.
fn scene_params(width: u32) -> Params {
    Params { focal: 0.8 * width as f64, ..Preset::Kinect.params() }
}

/// One cpu detector over frames that change size and content (a stream's
/// reused tables and marks): each mask equals cpu-multi's.
#[test]
fn cpu_buffers_reused_across_frames_equal_cpu_multi() {
    // An empty frame after one of its size: a mark left over would show.
    let empty = |w: u32, h: u32| {
        let n = (w * h) as usize;
        Cloud::new(w, h, vec![f32::NAN; n], vec![0.0; n], vec![0.0; n]).unwrap()
    };
    let frames = [
        common::scene(64, 48, 3),
        empty(64, 48),
        common::scene(37, 21, 5),
        common::scene(80, 60, 9),
        empty(40, 30),
        common::scene(37, 21, 4),
    ];
    let mut reused = Detector::new(Backend::Cpu, scene_params(64)).unwrap();
    for (k, cloud) in frames.iter().enumerate() {
        let params = scene_params(cloud.width());
        reused.set_params(params).unwrap();
        let m = reused.detect(cloud).unwrap().mask;
        let multi = detect(cloud, params, Backend::CpuMulti);
        assert_same(&m, &multi, &format!("frame {k}"));
        assert_eq!(multi.count() == 0, cloud.valid_count() == 0, "frame {k} has obstacles unless empty");
    }
}

/// The partners the cpu backend tries first are hints: wrong ones (other
/// pixels, invalid ones, past the image) or none change nothing.
#[test]
fn cpu_partner_hints_do_not_change_the_mask() {
    // Windows a quarter of the scene's: some pairs fall outside them.
    let params = Params { focal: 0.2 * 72.0, ..Preset::Kinect.params() };
    let derived = params.derived();
    let cloud = common::scene(72, 54, 11);
    let multi = detect(&cloud, params, Backend::CpuMulti);
    let full_count = detect(&cloud, params, Backend::CpuFull).count();
    assert!(multi.count() > 100 && full_count > multi.count() + 20, "obstacles, some only in the full mask");
    let mut buffers = full::Full::new();
    let (full_mask, found) = buffers.detect_with_partners(&cloud, &cloud, &derived.predicate);
    let found: Vec<u32> = found.iter().map(|p| p.load(Ordering::Relaxed)).collect();
    let n = cloud.len() as u32;
    let hints: [Vec<u32>; 4] = [
        found,
        vec![full::NO_PARTNER; cloud.len()],
        (0..n).map(|i| (i * 7919 + 13) % n).collect(),
        (0..n).map(|i| if i % 3 == 0 { n + i } else { n - 1 - i }).collect(),
    ];
    let hints = hints.map(|h| h.into_iter().map(AtomicU32::new).collect::<Vec<_>>());
    let mut proper = obsdet::cpu::proper::Proper::default();
    for (k, hint) in hints.iter().enumerate() {
        let m = proper.detect_within(&cloud, &cloud, &derived.window, &derived.predicate, full_mask, hint);
        assert_same(&m, &multi, &format!("hints {k}"));
    }
}

/// The cpu backend's function on a cloud without points (an empty PCD's)
/// gives an empty mask.
#[test]
fn cpu_of_an_empty_cloud_is_empty() {
    let d = Preset::Kinect.params().derived();
    let empty = Cloud::empty();
    assert_eq!(obsdet::cpu::proper::detect(&empty, &empty, &d.window, &d.predicate).data, Vec::<u8>::new());
}
