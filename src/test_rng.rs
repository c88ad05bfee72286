//! A tiny deterministic generator for unit tests (xorshift64).

/// Uniform f64 in [0, 1), 53 bits, from `seed` (not 0).
pub fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}
