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

/// `n` items of weights `weight(0..n)` cut into `parts` (≥ 1) runs of
/// about equal weight, in order: into `cuts`, `parts + 1` ascending
/// indices, the first 0 and the last `n`. An item goes to the run before a
/// cut when its middle lies at or before the cut's share of the total, so
/// each cut's prefix weight is within half the largest weight of its share
/// (a frame's valid points gather in a few rows: KITTI's stereo frame
/// holds most in its lower half, which equal runs of chunks left to one
/// thread).
pub fn balanced_cuts(n: usize, weight: impl Fn(usize) -> u64, parts: usize, cuts: &mut Vec<usize>) {
    let total: u64 = (0..n).map(&weight).sum();
    cuts.clear();
    cuts.push(0);
    let (mut i, mut sum) = (0, 0u64);
    for p in 1..parts.max(1) {
        let share = (total as u128 * p as u128 / parts as u128) as u64;
        while i < n && 2 * sum + weight(i) <= 2 * share {
            sum += weight(i);
            i += 1;
        }
        cuts.push(i);
    }
    cuts.push(n);
}

/// A buffer kept between frames whose first `len` items are the current
/// frame's: it only grows, so a frame writes only the items it fills (a
/// `Vec` cut to a count and grown again would clear the difference, each
/// frame).
#[derive(Clone, Debug, Default)]
pub struct Slots<T> {
    buf: Vec<T>,
    len: usize,
}

impl<T: Copy + Default> Slots<T> {
    /// `n` slots to be overwritten (their old contents, not cleared).
    pub fn reset(&mut self, n: usize) -> &mut [T] {
        if self.buf.len() < n {
            self.buf.resize(n, T::default());
        }
        self.len = n;
        &mut self.buf[..n]
    }

    /// Keeps the first `k` (at most the current count).
    pub fn truncate(&mut self, k: usize) {
        self.len = self.len.min(k);
    }

    /// The current items.
    pub fn as_slice(&self) -> &[T] {
        &self.buf[..self.len]
    }

    /// The current items, to write.
    pub fn as_mut_slice(&mut self) -> &mut [T] {
        &mut self.buf[..self.len]
    }

    /// How many there are.
    pub fn len(&self) -> usize {
        self.len
    }
}

#[cfg(test)]
mod tests {
    use super::{balanced_cuts, Slots};

    /// Cuts are ordered, cover every item, and each cut's prefix is within
    /// half the largest weight of its share; a heavy run is cut inside it.
    #[test]
    fn cuts_balance_the_weights() {
        let mut next = crate::test_rng::uniform(3);
        let mut cuts = vec![];
        for trial in 0..300 {
            let n = (next() * 40.0) as usize;
            let parts = 1 + (next() * 8.0) as usize;
            // Mostly light items, a few heavy (rows of sky, rows of points).
            let w: Vec<u64> = (0..n)
                .map(|_| if next() < 0.3 { 1000 + (next() * 9000.0) as u64 } else { (next() * 10.0) as u64 })
                .collect();
            balanced_cuts(n, |i| w[i], parts, &mut cuts);
            assert_eq!((cuts.len(), cuts[0], cuts[parts]), (parts + 1, 0, n), "trial {trial}");
            assert!(cuts.windows(2).all(|c| c[0] <= c[1]), "trial {trial}: {cuts:?}");
            let total: u64 = w.iter().sum();
            let most = w.iter().copied().max().unwrap_or(0);
            for (p, &c) in cuts.iter().enumerate() {
                let prefix: u64 = w[..c].iter().sum();
                let share = total as f64 * p as f64 / parts as f64;
                assert!(
                    (prefix as f64 - share).abs() <= most as f64 / 2.0 + 1.0,
                    "trial {trial}: cut {p} at {c}, {prefix} for {share}"
                );
            }
        }
        // The weight in the second half only: two parts cut inside it.
        let w = [0, 0, 0, 0, 5, 5, 5, 5];
        balanced_cuts(8, |i| w[i], 2, &mut cuts);
        assert_eq!(cuts, [0, 6, 8]);
    }

    /// Only the current count is seen; growing keeps what was written.
    #[test]
    fn slots_keep_a_count() {
        let mut s = Slots::<u32>::default();
        s.reset(4).copy_from_slice(&[1, 2, 3, 4]);
        s.truncate(2);
        assert_eq!(s.as_slice(), &[1, 2]);
        s.truncate(9);
        assert_eq!(s.len(), 2);
        assert_eq!(s.reset(3), &[1, 2, 3]);
        assert_eq!(s.reset(5).len(), 5);
        s.truncate(0);
        assert_eq!(s.as_slice(), &[] as &[u32]);
    }
}
