//! Clouds with known answers under the kinect preset, ray-cast through a
//! camera whose focal length is the preset's (420 px), 0.5 m above a floor.
mod common;
use common::{raycast, Surface};
use obsdet::method::compatible;
use obsdet::{Backend, Cloud, Detector, Mask, Preset};

const FLOOR: f32 = 0.5;

fn detect(cloud: &Cloud, backend: Backend) -> Mask {
    Detector::new(backend, Preset::Kinect.params()).unwrap().detect(cloud).unwrap().mask
}

fn scene(surfaces: &[Surface]) -> Cloud {
    raycast(48, 200, 420.0, surfaces)
}

/// The floor up to 1.5 m, then a step of `h` metres with its face.
fn step(h: f32) -> Cloud {
    scene(&[
        Surface::Horizontal { y: FLOOR, z0: 0.0, z1: 1.5 },
        Surface::Vertical { z: 1.5, y0: FLOOR - h, y1: FLOOR },
        Surface::Horizontal { y: FLOOR - h, z0: 1.5, z1: 100.0 },
    ])
}

/// The floor up to 1.5 m, then a ramp rising 15 cm at `deg`, then a top.
fn ramp(deg: f32) -> Cloud {
    let run = 0.15 / deg.to_radians().tan();
    scene(&[
        Surface::Horizontal { y: FLOOR, z0: 0.0, z1: 1.5 },
        Surface::Ramp { z0: 1.5, y0: FLOOR, deg, rise: 0.15 },
        Surface::Horizontal { y: FLOOR - 0.15, z0: 1.5 + run, z1: 100.0 },
    ])
}

/// The floor, and a shelf `h` above it from 1.5 m on (no face below it).
fn shelf(h: f32) -> Cloud {
    scene(&[
        Surface::Horizontal { y: FLOOR, z0: 0.0, z1: 100.0 },
        Surface::Horizontal { y: FLOOR - h, z0: 1.5, z1: 100.0 },
    ])
}

#[test]
fn a_ten_centimetre_step_is_an_obstacle_for_every_backend() {
    let cloud = step(0.10);
    for b in common::built_backends() {
        let m = detect(&cloud, b);
        assert!(m.count() > 48, "{b}: the step face is an obstacle ({} marked)", m.count());
        // Far floor (rows near the bottom, z < 1.3 m) is not.
        assert_eq!(m.data[190 * 48..].iter().filter(|&&v| v != 0).count(), 0, "{b}: near floor");
    }
}

#[test]
fn a_thirty_degree_ramp_is_not_an_obstacle() {
    let cloud = ramp(30.0);
    assert!(cloud.valid_count() > 5000);
    for b in common::built_backends() {
        assert_eq!(detect(&cloud, b).count(), 0, "{b}");
    }
}

#[test]
fn a_sixty_degree_ramp_is_an_obstacle() {
    let cloud = ramp(60.0);
    for b in common::built_backends() {
        assert!(detect(&cloud, b).count() > 48, "{b}");
    }
}

#[test]
fn steps_just_inside_and_outside_h_t() {
    for b in common::built_backends() {
        assert_eq!(detect(&step(0.068), b).count(), 0, "{b}: 6.8 cm < H_T");
        assert!(detect(&step(0.072), b).count() > 0, "{b}: 7.2 cm > H_T");
    }
}

#[test]
fn shelves_just_inside_and_outside_h_max() {
    // Floor seen under a shelf edge: height differences are the shelf
    // height alone (the floor is flat, the shelf too).
    for b in [Backend::CpuFull, Backend::CpuSingle, Backend::CpuMulti, Backend::CpuK1, Backend::CpuK2] {
        assert!(detect(&shelf(0.19), b).count() > 0, "{b}: 19 cm < H_max");
        assert_eq!(detect(&shelf(0.21), b).count(), 0, "{b}: 21 cm > H_max");
    }
}

#[test]
fn the_predicate_at_its_thresholds() {
    let c = Preset::Kinect.params().derived().predicate;
    let ulp = |v: f32, n: i32| f32::from_bits(v.to_bits().wrapping_add_signed(n));
    let vertical = |dy: f32| compatible(&c, [0.0, 0.0, 1.0], [0.0, dy, 1.0]);
    assert!(!vertical(c.ht), "|dy| = H_T is not enough (strict)");
    assert!(vertical(ulp(c.ht, 1)), "one ulp above H_T");
    assert!(!vertical(c.hmax), "|dy| = H_max is too much (strict)");
    assert!(vertical(ulp(c.hmax, -1)), "one ulp below H_max");
    assert!(vertical(-ulp(c.ht, 1)), "the sign of dy does not matter");
    // The slope: steeper than 45° passes, flatter fails.
    assert!(compatible(&c, [0.0, 0.0, 1.0], [0.0, 0.1, 1.099]));
    assert!(!compatible(&c, [0.0, 0.0, 1.0], [0.0, 0.1, 1.101]));
    assert!(!compatible(&c, [0.0, 0.0, 1.0], [0.101, 0.1, 1.0]));
}

#[test]
fn invalid_points_are_never_marked() {
    let mut cloud = step(0.10);
    let marked = detect(&cloud, Backend::CpuMulti);
    let hits: Vec<usize> = (0..cloud.len()).filter(|&i| marked.data[i] != 0).take(3).collect();
    cloud.z[hits[0]] = f32::NAN;
    cloud.z[hits[1]] = 0.0;
    cloud.x[hits[2]] = f32::INFINITY;
    for b in common::built_backends() {
        let m = detect(&cloud, b);
        for &i in &hits {
            assert_eq!(m.data[i], 0, "{b}: invalid point {i} marked");
        }
    }
}
