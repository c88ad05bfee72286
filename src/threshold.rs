//! The f32s as integers in the order of their values, and what that buys:
//! a test of an f32 that is monotonic in it (an f64 expression of it
//! compared with a bound, as the obstacles' halo and band, `fy − y as f64
//! < ht`) is the same as comparing the f32 itself with a threshold. Found
//! once per frame by a binary search over the f32s, it turns four-lane f64
//! arithmetic per point into one eight-lane f32 comparison.

/// A finite or infinite f32 as an i32 of the same order (−0 just below
/// +0, the NaNs outside −inf..=+inf): the sign and magnitude bits, the
/// magnitude flipped for negative values. Its own inverse ([`of_ordered`]).
#[inline(always)]
pub(crate) fn ordered(v: f32) -> i32 {
    let b = v.to_bits() as i32;
    b ^ ((b >> 31) as u32 >> 1) as i32
}

/// The f32 of an [`ordered`] key.
#[inline(always)]
pub(crate) fn of_ordered(o: i32) -> f32 {
    f32::from_bits(ordered(f32::from_bits(o as u32)) as u32)
}

/// The least f32 (−inf to +inf) where `pred`, false below some value and
/// true from it on, is true; `None` where it never is. (A binary search
/// over the keys between: 32 tests.)
pub(crate) fn switch(pred: impl Fn(f32) -> bool) -> Option<f32> {
    let (mut lo, mut hi) = (ordered(f32::NEG_INFINITY), ordered(f32::INFINITY));
    if !pred(of_ordered(hi)) {
        return None;
    }
    if pred(of_ordered(lo)) {
        return Some(f32::NEG_INFINITY);
    }
    // (lo < 0 < hi: their difference fits an i64, their midpoint an i32.)
    while hi as i64 - lo as i64 > 1 {
        let mid = ((lo as i64 + hi as i64) >> 1) as i32;
        if pred(of_ordered(mid)) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(of_ordered(hi))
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
        Some(v) => of_ordered(ordered(v) - 1),
    }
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
            assert!(ordered(w[0]) < ordered(w[1]) && of_ordered(ordered(w[0])).to_bits() == w[0].to_bits(), "{w:?}");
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
        // The halo's test: floors at random heights, points beside the threshold.
        let mut random = crate::test_rng::uniform(5);
        for _ in 0..200 {
            let (fy, ht) = (random() * 3.0 - 0.5, 0.01 + random() * 0.1);
            let t = crate::obstacles::halo_from(Some(fy), ht);
            for k in ordered(t) - 5..ordered(t) + 5 {
                let y = of_ordered(k);
                assert_eq!(y >= t, fy - (y as f64) < ht, "floor {fy}, H_T {ht}, y {y:e}");
            }
        }
        assert!(crate::obstacles::halo_from(None, 0.05).is_nan());
    }
}
