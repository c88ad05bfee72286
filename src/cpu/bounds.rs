//! Conservative bounds on the compatibility predicate over a box of points,
//! for pruning: a box is skipped only when no point in it can be compatible
//! with the pivot. The bounds are taken in f64 with a relative slack far
//! wider than the f32 rounding of the predicate (~1e-7), so pruning never
//! drops a compatible pair; every pair that survives is decided by the exact
//! f32 predicate.
use crate::params::PredicateConsts;

/// A box (lo, hi) of f32 points: their min and max, exact in f32, so kept
/// in f32 (half the bytes) and widened when tested.
pub type Box32 = ([f32; 3], [f32; 3]);

/// An f32 corner in f64, as the bounds take it (exact).
#[inline(always)]
pub fn wide(v: [f32; 3]) -> [f64; 3] {
    v.map(f64::from)
}

/// A [`Box32`] in f64 (exact).
#[inline(always)]
pub fn wide_box(b: &Box32) -> ([f64; 3], [f64; 3]) {
    (wide(b.0), wide(b.1))
}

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
    /// The other way round, for [`Reach::boxes_surely_match`]: |dy| above
    /// `sure_lo` and below `sure_hi`, and dx² + dz² below dy² · `sure_cone2`
    /// (0 where θ_T is so steep that the f32 rounding is not covered).
    sure_lo: f64,
    sure_hi: f64,
    sure_cone2: f64,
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
            // Narrowed by SLACK, far more than the f32 rounding of the
            // predicate: its right side is at most (1 + u)^6 / (1 − u)^3 ≈
            // 1 + 9u (u = 2^-24) too large, which a narrowing of cot²θ_T by
            // 9u / (1 − s2) covers; 1 − s2 ≥ 0.01 keeps that under SLACK /
            // 10. |dy| ≥ 1e-6 keeps dy² normal; |dy| < 1e15 and the
            // horizontal squares < 1e30 keep every f32 square finite.
            sure_lo: (c.ht as f64 * (1.0 + SLACK)).max(1e-6),
            sure_hi: (c.hmax as f64 * (1.0 - SLACK)).min(1e15),
            sure_cone2: if 1.0 - s2 >= 0.01 { (1.0 - s2) / s2 * (1.0 - SLACK) } else { 0.0 },
        }
    }

    /// A slope k with |dy| ≥ k·(h − pad) − pad for every compatible pair
    /// (h its horizontal distance): what [`Reach::boxes_may_match`] relies
    /// on, h ≤ (|dy| + pad)·cone + pad, with k = 1 / cone (a hair less,
    /// for the division's rounding).
    pub fn slope(&self) -> f64 {
        (1.0 - 1e-9) / self.cone
    }

    /// The middle of the |dy| band.
    pub fn mid_dy(&self) -> f64 {
        (self.ht_lo + self.hmax_hi) / 2.0
    }

    /// The largest |dy| a compatible point can have.
    pub fn max_dy(&self) -> f64 {
        self.hmax_hi + self.pad
    }

    /// The range of |dy| between heights in `(alo, ahi)` and in `(lo, hi)`,
    /// widened by the pad.
    #[inline(always)]
    pub fn dy_range(&self, (alo, ahi): (f64, f64), (lo, hi): (f64, f64)) -> (f64, f64) {
        abs_range(lo - ahi - self.pad, hi - alo + self.pad)
    }

    /// The absolute slack on distances.
    pub fn pad(&self) -> f64 {
        self.pad
    }

    /// Whether some |dy| in [dy_min, dy_max] can lie in (H_T, H_max).
    #[inline(always)]
    pub fn band_meets(&self, dy_min: f64, dy_max: f64) -> bool {
        (dy_max > self.ht_lo) & (dy_min < self.hmax_hi)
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
        let (dy_min, dy_max) = self.dy_range((alo[1], ahi[1]), (lo[1], hi[1]));
        let r = self.radius(dy_max);
        let (dx, dz) = (interval_gap((lo[0], hi[0]), (alo[0], ahi[0])), interval_gap((lo[2], hi[2]), (alo[2], ahi[2])));
        // `&`, not `&&`: both sides are cheap, a branch on each is not.
        self.band_meets(dy_min, dy_max) & (dx * dx + dz * dz <= r * r)
    }
}

impl Reach {
    /// Whether every point of box `a` is compatible with every point of box
    /// `b` under the f32 predicate (the boxes bound f32 points tightly; two
    /// such boxes are disjoint, for |dy| > 0 on every pair): the widest
    /// |dy| and horizontal spread and the narrowest |dy| over the two boxes,
    /// inside the bounds narrowed by SLACK. A true answer marks both boxes'
    /// points without looking at one pair.
    #[inline(always)]
    pub fn boxes_surely_match(&self, (alo, ahi): ([f64; 3], [f64; 3]), (lo, hi): ([f64; 3], [f64; 3])) -> bool {
        let dy_min = (lo[1] - ahi[1]).max(alo[1] - hi[1]);
        let dy_max = (hi[1] - alo[1]).max(ahi[1] - lo[1]);
        let (dx, dz) = ((hi[0] - alo[0]).max(ahi[0] - lo[0]), (hi[2] - alo[2]).max(ahi[2] - lo[2]));
        let spread = dx * dx + dz * dz;
        dy_min > self.sure_lo && dy_max < self.sure_hi && spread < 1e30 && spread < dy_min * dy_min * self.sure_cone2
    }
}

/// The larger of `a` and `b` (`b` when they compare equal or either is
/// NaN): one `maxsd`, where `f64::max` costs a NaN check besides.
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

/// Distance between the intervals `(lo, hi)` and `(vlo, vhi)`, 0 when they
/// meet. Without a branch (the pruning tests are unpredictable ones): on
/// ordered intervals at most one of the two differences is positive, and it
/// is the gap.
#[inline(always)]
pub fn interval_gap((lo, hi): (f64, f64), (vlo, vhi): (f64, f64)) -> f64 {
    larger(larger(lo - vhi, vlo - hi), 0.0)
}

/// Distance from `v` to the interval `(lo, hi)`, 0 inside.
#[inline(always)]
pub fn gap(interval: (f64, f64), v: f64) -> f64 {
    interval_gap(interval, (v, v))
}

/// The range of |t| for t in [lo, hi] (lo ≤ hi), without a branch: the
/// nearest to 0 of lo, −hi and 0 that lies in the range, and the farther
/// of −lo and hi.
#[inline(always)]
pub fn abs_range(lo: f64, hi: f64) -> (f64, f64) {
    (larger(larger(lo, -hi), 0.0), larger(-lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::method::compatible;
    use crate::params::{Params, Preset};

    /// Two clusters of points a height difference apart, near the
    /// thresholds: whenever their tight boxes "surely match", every pair
    /// is compatible under the f32 predicate, and the test does fire.
    #[test]
    fn surely_matching_boxes_hold_only_compatible_pairs() {
        let mut next = crate::test_rng::uniform(0x2545_f491_4f6c_dd1d);
        let kinect = Preset::Kinect.params();
        for params in [
            kinect,
            Preset::Stereo.params(),
            Params { theta_deg: 10.0, ..kinect },
            Params { theta_deg: 80.0, ..kinect },
        ] {
            let c = params.derived().predicate;
            let reach = Reach::new(&c, 1e-6);
            let (ht, hmax) = (c.ht as f64, c.hmax as f64);
            let cot = (params.theta_deg.to_radians()).tan().recip();
            let mut fired = 0;
            for _ in 0..4000 {
                // Cluster b above a by dy, within the cone or just outside.
                let dy = ht * 0.98 + (hmax * 1.02 - ht * 0.98) * next();
                let side = dy * cot * (0.9 + 0.12 * next());
                let spread = 0.02 * next() * next();
                let base = [next() * 4.0 - 2.0, next() * 2.0 - 1.0, 0.5 + next() * 4.0];
                let angle = next() * std::f64::consts::TAU;
                let off = [side * angle.cos(), dy, side * angle.sin()];
                let mut a = vec![];
                let mut b = vec![];
                for _ in 0..6 {
                    a.push([0, 1, 2].map(|k| (base[k] + spread * next()) as f32));
                    b.push([0, 1, 2].map(|k| (base[k] + off[k] + spread * next()) as f32));
                }
                let tight = |v: &[[f32; 3]]| {
                    let lo = [0, 1, 2].map(|k| v.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min) as f64);
                    let hi = [0, 1, 2].map(|k| v.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max) as f64);
                    (lo, hi)
                };
                if reach.boxes_surely_match(tight(&a), tight(&b)) {
                    fired += 1;
                    for p in &a {
                        for q in &b {
                            assert!(compatible(&c, *p, *q) && compatible(&c, *q, *p), "{params:?}: {p:?} {q:?}");
                        }
                    }
                }
            }
            assert!(fired > 100, "{params:?}: the test fired {fired} times");
        }
    }

    /// Where θ_T is so steep that the rounding is not covered, it never
    /// fires.
    #[test]
    fn surely_match_is_off_for_steep_slopes() {
        let c = Params { theta_deg: 89.5, ..Preset::Kinect.params() }.derived().predicate;
        let reach = Reach::new(&c, 1e-6);
        let a = ([0.0, 0.0, 1.0], [0.0, 0.0, 1.0]);
        let b = ([0.0, 0.1, 1.0], [0.0, 0.1, 1.0]);
        assert!(!reach.boxes_surely_match(a, b));
        let c = Preset::Kinect.params().derived().predicate;
        assert!(Reach::new(&c, 1e-6).boxes_surely_match(a, b), "a vertical pair 10 cm apart");
    }
}
