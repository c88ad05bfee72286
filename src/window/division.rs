//! Exact integer division of an f32 constant by a depth, with
//! multiplications only: Vulkan's float division is not correctly rounded,
//! but `f32(k) * z` is, so every backend agrees on these integers.

/// The least `k ≥ 0` with `f32(k) * z ≥ c`, capped at `cap`.
#[inline]
pub fn ceil_div(c: f32, z: f32, cap: u32) -> u32 {
    let meets = |k: u32| (k as f32) * z >= c;
    let mut k = estimate(c, z, cap, f64::ceil);
    // The estimate is within one or two of the answer; walk to it.
    while k > 0 && meets(k - 1) {
        k -= 1;
    }
    while k < cap && !meets(k) {
        k += 1;
    }
    k
}

/// The greatest `k ≥ 0` with `f32(k) * z ≤ c`, capped at `cap`.
#[inline]
pub fn floor_div(c: f32, z: f32, cap: u32) -> u32 {
    let meets = |k: u32| (k as f32) * z <= c;
    let mut k = estimate(c, z, cap, f64::floor);
    while k > 0 && !meets(k) {
        k -= 1;
    }
    while k < cap && meets(k + 1) {
        k += 1;
    }
    k
}

/// A starting point in [0, cap]: the real quotient, rounded.
#[inline]
fn estimate(c: f32, z: f32, cap: u32, round: fn(f64) -> f64) -> u32 {
    let q = round(c as f64 / z as f64);
    // NaN (never for valid z) and negatives go to 0; `as` saturates.
    if q.is_nan() {
        0
    } else {
        q.clamp(0.0, cap as f64) as u32
    }
}
