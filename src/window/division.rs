//! Exact integer division of an f32 constant by a depth, with
//! multiplications only: Vulkan's float division is not correctly rounded,
//! but `f32(k) * z` is, so every backend agrees on these integers.

/// The least `k ≥ 0` with `f32(k) * z ≥ c`, capped at `cap`.
#[inline]
pub fn ceil_div(c: f32, z: f32, cap: u32) -> u32 {
    if in_two_steps(c, cap) && z > 0.0 {
        return ceil_div_in_two_steps(c, z, 1.0 / z, cap as f32) as u32;
    }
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
    if in_two_steps(c, cap) && z > 0.0 {
        return floor_div_in_two_steps(c, z, 1.0 / z, cap as f32) as u32;
    }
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

/// Whether [`ceil_div_in_two_steps`] is exact for `c` and `cap`: a cap
/// below 2^22 and a normal `c` far from the subnormals.
#[inline(always)]
pub(crate) fn in_two_steps(c: f32, cap: u32) -> bool {
    cap < 1 << 22 && c >= 1e-30 && c.is_finite()
}

/// [`ceil_div`] without a loop or a branch for z > 0 (any other `z` gives
/// some k in [0, cap], for callers that mask it out), given `recip` =
/// `1.0 / z` in f32 (a frame's sizes share it). The estimate ⌈c·recip⌉ is
/// within one of the answer, so one step down and one up reach it. Why:
/// with u = 2^-24 and q = c/z, a normal product rounds within u of itself,
/// so k meets (`f32(k)·z ≥ c`) only if k ≥ q/(1+u), and surely if
/// k ≥ q/(1−u): the answer a lies in [q/(1+u), q/(1−u) + 1). The estimate
/// k0 rounds twice, within e ≤ 2^-23 + 2^-48 of q, so k0 ∈ [q(1−e),
/// q(1+e) + 1), and |a − k0| < 1 + q(u + e) < 2 when q < 2^22 (`in_two_steps`;
/// a larger q clamps to the cap, which is then the answer). Products below
/// the normals are below c (normal, ≥ 1e-30) and never meet; a z below 2^-128
/// has an infinite `recip`, clamped to the cap. `cap` as an f32 (exact below
/// 2^24). Returns k as an f32, exact.
#[inline(always)]
pub(crate) fn ceil_div_in_two_steps(c: f32, z: f32, recip: f32, cap: f32) -> f32 {
    // A NaN estimate (NaN z) goes to 0: max and min take the number.
    let mut k = (c * recip).ceil().max(0.0).min(cap);
    k = if k > 0.0 && (k - 1.0) * z >= c { k - 1.0 } else { k };
    // `meets` false for a NaN product (0·∞): ∞ is met from k = 1.
    let meets = k * z >= c;
    if k < cap && !meets {
        k + 1.0
    } else {
        k
    }
}

/// [`floor_div`] without a loop or a branch for z > 0, as
/// [`ceil_div_in_two_steps`] is for [`ceil_div`], and for the same reason:
/// k meets (`f32(k)·z ≤ c`, true for every k up to the answer b, since
/// rounding is monotone) surely if k ≤ q/(1+u) and only if k ≤ q/(1−u), so
/// b lies in (q/(1+u) − 1, q/(1−u)], the estimate ⌊c·recip⌋ in
/// (q(1−e) − 1, q(1+e)], and |b − k0| < 1 + q(u + e) < 2. One step down
/// (k0 does not meet) or one up (k0 + 1 does) reaches b. A product below the
/// normals is below c and meets, as its real value does; an infinite
/// `recip` clamps to the cap, which then meets. Returns k as an f32, exact.
#[inline(always)]
pub(crate) fn floor_div_in_two_steps(c: f32, z: f32, recip: f32, cap: f32) -> f32 {
    // A NaN estimate (NaN z) goes to 0.
    let mut k = (c * recip).floor().max(0.0).min(cap);
    // `meets` is false for a NaN product, which then steps down.
    let meets = k * z <= c;
    k = if k > 0.0 && !meets { k - 1.0 } else { k };
    if k < cap && (k + 1.0) * z <= c {
        k + 1.0
    } else {
        k
    }
}

/// An integer-valued f32 in [0, 2^23) as an integer: k + 2^23 is exact and
/// its mantissa is k. A bit operation, where `as` (saturating) would not
/// vectorize.
#[inline(always)]
pub(crate) fn integer(k: f32) -> u32 {
    (k + 8_388_608.0).to_bits() & 0x7f_ffff
}
