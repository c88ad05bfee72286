//! Exact ceil/floor division by depth (docs/method.md): boundaries where
//! k·z == c exactly, tiny and huge z, and the cap.
use obsdet::window::{ceil_div, floor_div};

/// The definitions, by linear search.
fn ceil_ref(c: f32, z: f32, cap: u32) -> u32 {
    (0..=cap).find(|&k| k as f32 * z >= c).unwrap_or(cap)
}
/// The k that meet are 0..=answer (f32(k)·z grows with k), so the search
/// walks up: caps of 2^24 stay quick.
fn floor_ref(c: f32, z: f32, cap: u32) -> u32 {
    (0..=cap).take_while(|&k| k as f32 * z <= c).last().unwrap_or(0)
}

#[test]
fn exact_products_are_boundaries() {
    // 84 · 0.5 == 42 exactly: ceil and floor both give 84.
    assert_eq!(ceil_div(42.0, 0.5, 640), 84);
    assert_eq!(floor_div(42.0, 0.5, 640), 84);
    // One ulp above c: ceil moves up, floor stays.
    let above = f32::from_bits(42.0f32.to_bits() + 1);
    assert_eq!(ceil_div(above, 0.5, 640), 85);
    assert_eq!(floor_div(above, 0.5, 640), 84);
    // One ulp below c: ceil stays, floor moves down.
    let below = f32::from_bits(42.0f32.to_bits() - 1);
    assert_eq!(ceil_div(below, 0.5, 640), 84);
    assert_eq!(floor_div(below, 0.5, 640), 83);
}

#[test]
fn products_that_round_onto_c() {
    // c / z not representable; search many (c, z) near integer ratios where
    // f32(k)·z rounds to exactly c while the real product differs.
    let mut checked = 0;
    for k in 1..400u32 {
        for step in -3i32..=3 {
            let z = f32::from_bits((0.37f32).to_bits().wrapping_add_signed(step));
            let c = k as f32 * z; // rounded product: a boundary for k
            assert_eq!(ceil_div(c, z, 1000), ceil_ref(c, z, 1000), "ceil c={c} z={z}");
            assert_eq!(floor_div(c, z, 1000), floor_ref(c, z, 1000), "floor c={c} z={z}");
            checked += 1;
        }
    }
    assert_eq!(checked, 399 * 7);
}

#[test]
fn tiny_and_huge_depths_and_the_cap() {
    let c = 84.0f32;
    // z → 0: the window is larger than the image: capped at K.
    for z in [1e-30f32, f32::MIN_POSITIVE, 1e-45 /* subnormal */, 1e-3] {
        assert_eq!(ceil_div(c, z, 640), 640, "z={z}");
        assert_eq!(floor_div(c, z, 640), 640, "z={z}");
    }
    // Huge z: one step covers c; nothing fits under c.
    for z in [1e30f32, f32::MAX, 1e6] {
        assert_eq!(ceil_div(c, z, 640), 1, "z={z}");
        assert_eq!(floor_div(c, z, 640), 0, "z={z}");
    }
    // At the cap exactly: k = K satisfies, K - 1 does not.
    assert_eq!(ceil_div(640.0, 1.0, 640), 640);
    assert_eq!(floor_div(640.0, 1.0, 640), 640);
    assert_eq!(ceil_div(639.5, 1.0, 640), 640);
    assert_eq!(floor_div(639.5, 1.0, 640), 639);
}

#[test]
fn matches_the_definition_on_a_sweep() {
    let mut z = 0.05f32;
    while z < 12.0 {
        for c in [29.4f32, 84.0, 105.0, 176.4, 252.0] {
            assert_eq!(ceil_div(c, z, 480), ceil_ref(c, z, 480), "ceil c={c} z={z}");
            assert_eq!(floor_div(c, z, 480), floor_ref(c, z, 480), "floor c={c} z={z}");
        }
        z = f32::from_bits(z.to_bits() + 9973);
    }
}

#[test]
fn caps_beyond_two_steps_walk_to_the_same_answer() {
    // A cap of 2^22 or more (an unorganized cloud of millions of points)
    // takes the walking division; below it, the two-step one.
    for cap in [(1u32 << 22) - 1, 1 << 22, 1 << 24] {
        let mut z = 0.01f32;
        while z < 12.0 {
            for c in [29.4f32, 84.0, 252.0, f32::from_bits(84.0f32.to_bits() + 1)] {
                assert_eq!(ceil_div(c, z, cap), ceil_ref(c, z, cap), "ceil c={c} z={z} cap={cap}");
                assert_eq!(floor_div(c, z, cap), floor_ref(c, z, cap), "floor c={c} z={z} cap={cap}");
            }
            z = f32::from_bits(z.to_bits() + 199_999);
        }
    }
}
