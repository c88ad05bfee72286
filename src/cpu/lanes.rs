//! The compatibility predicate for eight candidates at once: the same f32
//! operations as [`crate::method::compatible`], in the same order, per lane.
//! `&` combines the three tests instead of `&&`, which changes no boolean.
//!
//! Two forms: portable code (LLVM splits it into two SSE halves) and AVX2
//! intrinsics, one 256-bit register per quantity. Wider registers change no
//! rounding: each lane is one IEEE f32 operation, with no fused
//! multiply-add (neither form asks for one). NaN lanes (invalid candidates
//! carry a NaN y) fail every ordered comparison in both.
use crate::params::PredicateConsts;

pub const LANES: usize = 8;

/// Whether this CPU runs the AVX2 copies of the vectorized loops (the
/// answer is cached by the standard library after the first call).
#[inline]
pub fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}
pub type Row = [f32; LANES];

/// Bit i set when candidate i (x[i], y[i], z[i]) is compatible with `p`.
#[inline(always)]
pub fn portable(c: &PredicateConsts, p: [f32; 3], x: &Row, y: &Row, z: &Row) -> u32 {
    let mut hit = [false; LANES];
    for i in 0..LANES {
        let dx = x[i] - p[0];
        let dy = y[i] - p[1];
        let dz = z[i] - p[2];
        let ady = dy.abs();
        hit[i] = (c.ht < ady) & (ady < c.hmax) & (ady * ady > c.s2 * ((dx * dx + dy * dy) + dz * dz));
    }
    hit.iter().enumerate().fold(0, |m, (i, &h)| m | (h as u32) << i)
}

/// [`portable`] with AVX2 intrinsics.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn avx2(c: &PredicateConsts, p: [f32; 3], x: &Row, y: &Row, z: &Row) -> u32 {
    use std::arch::x86_64::*;
    // SAFETY (loads): each Row is eight contiguous f32; unaligned loads.
    let (x, y, z) = unsafe { (_mm256_loadu_ps(x.as_ptr()), _mm256_loadu_ps(y.as_ptr()), _mm256_loadu_ps(z.as_ptr())) };
    let dx = _mm256_sub_ps(x, _mm256_set1_ps(p[0]));
    let dy = _mm256_sub_ps(y, _mm256_set1_ps(p[1]));
    let dz = _mm256_sub_ps(z, _mm256_set1_ps(p[2]));
    // |dy|: clear the sign bit, as f32::abs does.
    let ady = _mm256_andnot_ps(_mm256_set1_ps(-0.0), dy);
    let sum = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz));
    let slope = _mm256_cmp_ps::<_CMP_GT_OQ>(_mm256_mul_ps(ady, ady), _mm256_mul_ps(_mm256_set1_ps(c.s2), sum));
    let low = _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_set1_ps(c.ht), ady);
    let high = _mm256_cmp_ps::<_CMP_LT_OQ>(ady, _mm256_set1_ps(c.hmax));
    _mm256_movemask_ps(_mm256_and_ps(_mm256_and_ps(low, high), slope)) as u32
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::method::compatible;

    /// Both forms agree with the scalar predicate lane by lane, on values
    /// near every threshold and on NaN, ±inf, zero and subnormals.
    #[test]
    fn forms_agree_with_the_predicate() {
        let c = crate::params::Preset::Kinect.params().derived().predicate;
        let special = [0.0, -0.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e-40, -1e-40, 1e30, 0.07, 0.2];
        let mut seed = 0x9e37_79b9u32;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            seed
        };
        for round in 0..20_000 {
            let mut pick = |scale: f32| {
                let r = next();
                if r % 17 == 0 {
                    special[(r / 17) as usize % special.len()]
                } else {
                    (r as f32 / u32::MAX as f32 - 0.5) * scale
                }
            };
            let p = [pick(1.0), pick(0.5), 1.0 + pick(1.0)];
            let (mut x, mut y, mut z) = ([0f32; LANES], [0f32; LANES], [0f32; LANES]);
            for i in 0..LANES {
                (x[i], y[i], z[i]) = (p[0] + pick(0.3), p[1] + pick(0.5), p[2] + pick(0.3));
            }
            let want = (0..LANES).fold(0u32, |m, i| m | (compatible(&c, p, [x[i], y[i], z[i]]) as u32) << i);
            assert_eq!(portable(&c, p, &x, &y, &z), want, "portable, round {round}");
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: AVX2 was just detected.
                assert_eq!(unsafe { avx2(&c, p, &x, &y, &z) }, want, "avx2, round {round}");
            }
        }
    }
}
