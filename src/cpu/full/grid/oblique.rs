//! Oblique bounds: a box that rejects tilted planes. An axis-aligned box
//! of a plane sloping less than θ_T holds pairs of every height
//! difference its side allows, so boxes along a pitched camera's floor
//! match each other although none of their points do (generated room 01's
//! camera frame: 0.13 of the leaves whose boxes matched held a partner).
//! Along a horizontal direction u, a compatible pair has
//! |dy| > tan θ_T · h ≥ tan θ_T · |du| (h its horizontal distance), so
//! both `y + k·u` and `y − k·u` (k ≤ tan θ_T) grow from its lower point
//! to its higher one. Up a plane of slope below k one of them falls: two
//! leaves far enough apart on it hold no pair. Four directions
//! (0°, 45°, 90°, 135° from x towards z) leave any slope direction within
//! 22.5° of one of them.
use super::Leaf;

/// Per direction d: lanes d and 4 + d are `y + k·u_d` and `y − k·u_d`;
/// `lo` and `hi` bound them over a set of points, widened (see
/// [`Widen`]) so that comparing two sets' bounds is exact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oblique {
    pub lo: [f32; 8],
    pub hi: [f32; 8],
}

impl Default for Oblique {
    /// The empty set's (the identity of [`Oblique::union`]).
    fn default() -> Self {
        Oblique { lo: [f32::INFINITY; 8], hi: [f32::NEG_INFINITY; 8] }
    }
}

/// The slope k, each lane's coefficients of x and z, and the margin by
/// which each set's bounds are widened.
#[derive(Clone, Copy, Debug)]
pub struct Widen {
    k: f64,
    cx: [f32; 8],
    cz: [f32; 8],
    half_margin: f64,
}

impl Widen {
    /// `k`: a slope at most tan θ_T over the rounding
    /// ([`crate::cpu::bounds::Reach::slope`]); `half_margin`: half the
    /// slack a compatible pair may have on each difference.
    pub fn new(k: f64, half_margin: f64) -> Self {
        let (k32, r) = (k as f32, std::f32::consts::FRAC_1_SQRT_2);
        let kr = k32 * r;
        Widen {
            k,
            cx: [k32, kr, 0.0, -kr, -k32, -kr, 0.0, kr],
            cz: [0.0, kr, k32, kr, 0.0, -kr, -k32, -kr],
            half_margin,
        }
    }
}

impl Oblique {
    /// The bounds of the points `x, y, z` (not empty), whose tight box is
    /// `leaf`'s.
    ///
    /// Exact, as a bound: for a compatible pair, |dy| ≥ k·(h − pad) − pad
    /// ([`crate::cpu::bounds::Reach::slope`]), and |du| ≤ h for a unit u,
    /// so the pair's differences in both lanes of a direction are at least
    /// −(k + 1)·pad when dy > 0 (at most (k + 1)·pad when dy < 0). Each lane
    /// is computed in f32 (a product and a sum of at most three terms, each
    /// of magnitude at most M = |y| + k·(|x| + |z|), and u's rounding): its
    /// error is under 2^-20·M. Both bounds are widened by that and by the
    /// half margin, (k + 1)·pad / 2, in f32, by an amount that covers that
    /// subtraction's rounding too: two sets whose widened lanes do not
    /// overlap are more than (k + 1)·pad apart in the exact ones.
    #[inline(always)]
    pub fn of(x: &[f32], y: &[f32], z: &[f32], leaf: &Leaf, w: &Widen) -> Self {
        // Lane l: y + cx[l]·x + cz[l]·z.
        let (cx, cz) = (&w.cx, &w.cz);
        let (mut lo, mut hi) = ([f32::INFINITY; 8], [f32::NEG_INFINITY; 8]);
        for ((&x, &y), &z) in x.iter().zip(y).zip(z) {
            for l in 0..8 {
                let v = y + cx[l] * x + cz[l] * z;
                lo[l] = if v < lo[l] { v } else { lo[l] };
                hi[l] = if v > hi[l] { v } else { hi[l] };
            }
        }
        // The lanes' error (2^-20·M), the margin, and the rounding of the
        // widening itself (under 2^-24 of |v| + e, |v| ≤ M): one f32 for
        // every lane, rounded up.
        let big = |a: usize| leaf.lo[a].abs().max(leaf.hi[a].abs()) as f64;
        let m = big(1) + w.k * (big(0) + big(2));
        let e = up(m * (1.0 / (1u64 << 19) as f64) + w.half_margin * (1.0 + 1e-6));
        for l in 0..8 {
            (lo[l], hi[l]) = (lo[l] - e, hi[l] + e);
        }
        Oblique { lo, hi }
    }

    /// The bounds of the union of two sets.
    pub fn union(&self, o: &Oblique) -> Oblique {
        let mut u = *self;
        for l in 0..8 {
            u.lo[l] = if o.lo[l] < u.lo[l] { o.lo[l] } else { u.lo[l] };
            u.hi[l] = if o.hi[l] > u.hi[l] { o.hi[l] } else { u.hi[l] };
        }
        u
    }

    /// Whether a point of `self` and one of `o` can be compatible: in every
    /// direction, `o` can lie above `self` in both lanes, or below it in
    /// both. False rules out every pair (see [`Oblique::of`]).
    #[inline(always)]
    pub fn may_match(&self, o: &Oblique) -> bool {
        let mut ok = true;
        for d in 0..4 {
            let above = (o.hi[d] >= self.lo[d]) & (o.hi[4 + d] >= self.lo[4 + d]);
            let below = (o.lo[d] <= self.hi[d]) & (o.lo[4 + d] <= self.hi[4 + d]);
            ok &= above | below;
        }
        ok
    }
}

/// Of a search with oblique bounds: the boxes (a cell's candidate against
/// the cell, a pivots' leaf against a cell, then against a leaf) that
/// matched, and how many of those the oblique bounds ruled out.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tally {
    pub matched: u64,
    pub ruled_out: u64,
}

impl Tally {
    /// Whether `b`'s oblique bounds rule out every pair with `a`'s (boxes
    /// that matched), counted.
    #[inline(always)]
    pub fn rules_out(&mut self, a: &Oblique, b: &Oblique) -> bool {
        let out = !a.may_match(b);
        self.matched += 1;
        self.ruled_out += out as u64;
        out
    }

    /// Both tallies together.
    pub fn add(self, o: Tally) -> Tally {
        Tally { matched: self.matched + o.matched, ruled_out: self.ruled_out + o.ruled_out }
    }
}

/// An f32 at least `v` (> 0, at least f32's smallest normal): rounding
/// to nearest is at most 2^-24 low, which the factor covers.
fn up(v: f64) -> f32 {
    (v * (1.0 + 1.0 / (1u64 << 22) as f64)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::bounds::Reach;
    use crate::method::compatible;
    use crate::params::{Params, Preset};

    fn tight(v: &[[f32; 3]]) -> Leaf {
        let lo = [0, 1, 2].map(|k| v.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min));
        let hi = [0, 1, 2].map(|k| v.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max));
        Leaf { start: 0, end: v.len() as u32, lo, hi }
    }

    fn bounds(v: &[[f32; 3]], w: &Widen) -> Oblique {
        let col = |k: usize| v.iter().map(|p| p[k]).collect::<Vec<_>>();
        Oblique::of(&col(0), &col(1), &col(2), &tight(v), w)
    }

    /// The widening the grid uses for a pad: (k + 1)·pad / 2.
    fn widen(reach: &Reach, pad: f64) -> Widen {
        let k = reach.slope();
        Widen::new(k, (k + 1.0) * pad / 2.0)
    }

    /// Pairs at the cone's edge, every direction, slopes from 10° to 80°,
    /// far from the origin too: whenever the f32 predicate holds, the
    /// bounds of the two points (and of clusters holding them) match.
    #[test]
    fn compatible_points_bounds_always_match() {
        let mut next = crate::test_rng::uniform(0x9e37_79b9_7f4a_7c15);
        let kinect = Preset::Kinect.params();
        let mut held = 0;
        for theta_deg in [10.0, 30.0, 45.0, 60.0, 80.0] {
            let c = Params { theta_deg, ..kinect }.derived().predicate;
            let pad = 1e-6;
            let reach = Reach::new(&c, pad);
            let w = widen(&reach, pad);
            let (ht, hmax) = (c.ht as f64, c.hmax as f64);
            let cot = theta_deg.to_radians().tan().recip();
            for _ in 0..20_000 {
                let dy = (ht + (hmax - ht) * next()) * if next() < 0.5 { 1.0 } else { -1.0 };
                // Just inside or just outside the cone.
                let side = dy.abs() * cot * (1.0 + 2e-6 * (next() - 0.5));
                let angle = next() * std::f64::consts::TAU;
                let far = if next() < 0.2 { 80.0 } else { 3.0 };
                let base = [0, 1, 2].map(|_| (next() - 0.5) * far);
                let p = base.map(|v| v as f32);
                let q = [base[0] + side * angle.cos(), base[1] + dy, base[2] + side * angle.sin()].map(|v| v as f32);
                if !compatible(&c, p, q) {
                    continue;
                }
                held += 1;
                assert!(bounds(&[p], &w).may_match(&bounds(&[q], &w)), "θ {theta_deg}: {p:?} {q:?}");
                let mut near = |v: [f32; 3]| v.map(|x| x + 0.01 * next() as f32);
                let (a, b) = ([p, near(p), near(p)], [near(q), q]);
                assert!(bounds(&a, &w).may_match(&bounds(&b, &w)), "θ {theta_deg}: clusters");
                assert!(bounds(&b, &w).may_match(&bounds(&a, &w)), "θ {theta_deg}: clusters, swapped");
            }
        }
        assert!(held > 10_000, "{held} compatible pairs");
    }

    /// Two patches of a plane sloping 40° (along any direction) 20 cm
    /// apart: no pair is compatible at 45°, their boxes match, their
    /// oblique bounds do not.
    #[test]
    fn a_tilted_planes_patches_are_ruled_out() {
        let c = Preset::Kinect.params().derived().predicate;
        let pad = 0.2 / 3.0 * crate::cpu::bounds::SLACK;
        let reach = Reach::new(&c, pad);
        let w = widen(&reach, pad);
        let slope = 40f64.to_radians().tan();
        for step in 0..16 {
            let angle = step as f64 * std::f64::consts::TAU / 16.0;
            let (u, v) = (angle.cos(), angle.sin());
            // A 2 cm patch of the plane y = slope · (u·x + v·z) at s.
            let patch = |s: f64| {
                let mut pts = vec![];
                for i in 0..3 {
                    for j in 0..3 {
                        let (x, z) = (s * u + 0.01 * i as f64, 1.5 + s * v + 0.01 * j as f64);
                        pts.push([x as f32, (slope * (u * x + v * z)) as f32, z as f32]);
                    }
                }
                pts
            };
            let (a, b) = (patch(0.0), patch(0.2));
            assert!(a.iter().all(|&p| b.iter().all(|&q| !compatible(&c, p, q))), "direction {step}: no pair");
            let (ta, tb) = (tight(&a), tight(&b));
            assert!(reach.boxes_may_match(ta.bounds(), tb.bounds()), "direction {step}: the boxes match");
            assert!(!bounds(&a, &w).may_match(&bounds(&b, &w)), "direction {step}: ruled out");
            // The union's bounds hold each part's.
            let u = bounds(&a, &w).union(&bounds(&b, &w));
            assert!(u.may_match(&bounds(&b, &w)), "direction {step}: a union holding b");
        }
    }
}
