//! Conservative bounds on the compatibility predicate over a box of points,
//! for pruning: a box is skipped only when no point in it can be compatible
//! with the pivot. The bounds are taken in f64 with a relative slack far
//! wider than the f32 rounding of the predicate (~1e-7), so pruning never
//! drops a compatible pair; every pair that survives is decided by the exact
//! f32 predicate.
use crate::params::PredicateConsts;

/// Relative slack on every bound.
pub const SLACK: f64 = 1e-3;

/// How far from a pivot a compatible point can be.
#[derive(Clone, Copy, Debug)]
pub struct Reach {
    ht_lo: f64,
    hmax_hi: f64,
    /// dx² + dz² < dy² · cone²: cot θ_T widened, with room for the rounding
    /// even when cot θ_T is tiny.
    cone: f64,
    /// Absolute slack on distances (covers underflow of tiny squares).
    pad: f64,
}

impl Reach {
    /// The bounds of `c`, each widened by the absolute `pad`.
    pub fn new(c: &PredicateConsts, pad: f64) -> Self {
        let s2 = c.s2 as f64;
        Reach {
            ht_lo: c.ht as f64 * (1.0 - SLACK),
            hmax_hi: c.hmax as f64 * (1.0 + SLACK),
            cone: (((1.0 - s2) / s2) * (1.0 + SLACK) + 1e-5).sqrt(),
            pad,
        }
    }

    /// The largest |dy| a compatible point can have.
    pub fn max_dy(&self) -> f64 {
        self.hmax_hi + self.pad
    }

    /// Whether some |dy| in [dy_min, dy_max] can lie in (H_T, H_max).
    #[inline(always)]
    pub fn band_meets(&self, dy_min: f64, dy_max: f64) -> bool {
        dy_max > self.ht_lo && dy_min < self.hmax_hi
    }

    /// The horizontal distance within which a point whose |dy| is at most
    /// `dy_max` can be compatible.
    #[inline(always)]
    pub fn radius(&self, dy_max: f64) -> f64 {
        dy_max.min(self.hmax_hi) * self.cone + self.pad
    }

    /// Whether a point of the box `[lo, hi]` (x, y, z) can be compatible
    /// with the pivot `p`.
    #[inline(always)]
    pub fn may_match(&self, p: [f64; 3], lo: [f64; 3], hi: [f64; 3]) -> bool {
        self.boxes_may_match((p, p), (lo, hi))
    }

    /// Whether some point of box `a` can be compatible with some point of
    /// box `b` (each `(lo, hi)`). For a box `a`, false implies false for
    /// every point of it: each bound moves monotonically with the box (the
    /// |dy| range widens, the gaps shrink), and every f64 operation here is
    /// monotone under rounding.
    #[inline(always)]
    pub fn boxes_may_match(&self, (alo, ahi): ([f64; 3], [f64; 3]), (lo, hi): ([f64; 3], [f64; 3])) -> bool {
        let (dy_min, dy_max) = abs_range(lo[1] - ahi[1] - self.pad, hi[1] - alo[1] + self.pad);
        if !self.band_meets(dy_min, dy_max) {
            return false;
        }
        let r = self.radius(dy_max);
        let (dx, dz) = (interval_gap((lo[0], hi[0]), (alo[0], ahi[0])), interval_gap((lo[2], hi[2]), (alo[2], ahi[2])));
        dx * dx + dz * dz <= r * r
    }
}

/// Distance between the intervals `(lo, hi)` and `(vlo, vhi)`, 0 when they
/// meet.
#[inline(always)]
pub fn interval_gap((lo, hi): (f64, f64), (vlo, vhi): (f64, f64)) -> f64 {
    if vhi < lo {
        lo - vhi
    } else if vlo > hi {
        vlo - hi
    } else {
        0.0
    }
}

/// Distance from `v` to the interval `(lo, hi)`, 0 inside.
#[inline(always)]
pub fn gap(interval: (f64, f64), v: f64) -> f64 {
    interval_gap(interval, (v, v))
}

/// The range of |t| for t in [lo, hi].
#[inline(always)]
pub fn abs_range(lo: f64, hi: f64) -> (f64, f64) {
    if lo >= 0.0 {
        (lo, hi)
    } else if hi <= 0.0 {
        (-hi, -lo)
    } else {
        (0.0, (-lo).max(hi))
    }
}
