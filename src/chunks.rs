//! Parallel passes over a frame: outputs cut into the pieces that each
//! chunk of the input writes, so the pieces can be filled in parallel and
//! still lie in the input's order.

/// `v` cut into consecutive pieces ending at `ends` (ascending, the last
/// is `v.len()`).
pub fn split_at_ends<'a, T>(mut v: &'a mut [T], ends: &[u32]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(ends.len());
    let mut at = 0;
    for &end in ends {
        let (piece, rest) = std::mem::take(&mut v).split_at_mut(end as usize - at);
        out.push(piece);
        v = rest;
        at = end as usize;
    }
    out
}

/// Chunk `c` of `size` items out of `n`: the last one is shorter.
#[inline(always)]
pub fn range(c: usize, size: usize, n: usize) -> std::ops::Range<usize> {
    c * size..(c * size + size).min(n)
}
