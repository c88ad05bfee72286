//! A test of an f32 that is monotonic in it (an f64 expression of it
//! compared with a bound, as the halo's and the band's `fy − y as f64 <
//! ht`) is the same as comparing the f32 itself with a threshold: found
//! once per frame by a binary search over the f32s, it turns four-lane f64
//! arithmetic per point into one eight-lane f32 comparison.

/// The f32s in the order of their values (−inf first, +inf last; −0 just
/// before +0), as keys that are plain integers.
pub(crate) fn key(v: f32) -> u32 {
    let b = v.to_bits();
    if b >> 31 == 1 {
        !b
    } else {
        b | 1 << 31
    }
}

pub(crate) fn of_key(k: u32) -> f32 {
    f32::from_bits(if k >> 31 == 1 { k & !(1 << 31) } else { !k })
}

/// The least f32 (−inf to +inf) where `pred`, false below some value and
/// true from it on, is true; `None` where it never is. (A binary search
/// over the keys between: 32 tests.)
pub(crate) fn switch(pred: impl Fn(f32) -> bool) -> Option<f32> {
    let (mut lo, mut hi) = (key(f32::NEG_INFINITY), key(f32::INFINITY));
    if !pred(of_key(hi)) {
        return None;
    }
    if pred(of_key(lo)) {
        return Some(f32::NEG_INFINITY);
    }
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if pred(of_key(mid)) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(of_key(hi))
}

/// The greatest f32 (−inf to +inf) where `pred`, true up to some value
/// and false above it, is true; NaN where it never is.
pub(crate) fn last(pred: impl Fn(f32) -> bool) -> f32 {
    below(switch(|v| !pred(v)))
}

/// The greatest f32 below a switch (+inf where there is none, NaN where
/// it is at −inf: nothing lies below).
pub(crate) fn below(switch: Option<f32>) -> f32 {
    match switch {
        None => f32::INFINITY,
        Some(v) if v == f32::NEG_INFINITY => f32::NAN,
        // (The switch is never at +0: −0, the same value, comes first.)
        Some(v) => of_key(key(v) - 1),
    }
}

/// Whether a point at `y` (y down) is the halo at an object's foot,
/// within H_T of the floor at `floor_y` (`floor_y − y as f64 < ht`; no
/// floor, a NaN `floor_y`: never): `y ≥` [`halo_from`].
pub(crate) fn halo_from(floor_y: f64, ht: f64) -> f32 {
    switch(|y| floor_y - (y as f64) < ht).unwrap_or(f32::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The keys order the f32s as their values, and switches fall where
    /// the predicate turns.
    #[test]
    fn keys_order_values_and_switches_find_the_turn() {
        let v = [f32::NEG_INFINITY, -1e30, -1.0, -f32::MIN_POSITIVE, -0.0, 0.0, 1e-45, 1.0, 3.5, f32::INFINITY];
        for w in v.windows(2) {
            assert!(key(w[0]) < key(w[1]) && of_key(key(w[0])).to_bits() == w[0].to_bits(), "{w:?}");
        }
        for t in v {
            assert_eq!(switch(|x| x >= t), Some(if t == 0.0 { -0.0 } else { t }));
            if t < f32::INFINITY {
                assert_eq!(below(switch(|x| x > t)), t);
            }
        }
        assert_eq!(switch(|_| false), None);
        assert_eq!(below(None), f32::INFINITY);
        assert!(below(Some(f32::NEG_INFINITY)).is_nan());
        // The halo: floors at random heights, points beside the threshold.
        let mut random = crate::test_rng::uniform(5);
        for _ in 0..200 {
            let (fy, ht) = (random() * 3.0 - 0.5, 0.01 + random() * 0.1);
            let t = halo_from(fy, ht);
            for k in key(t) - 5..key(t) + 5 {
                let y = of_key(k);
                assert_eq!(y >= t, fy - (y as f64) < ht, "floor {fy}, H_T {ht}, y {y:e}");
            }
        }
        assert!(halo_from(f64::NAN, 0.05).is_nan());
    }
}
