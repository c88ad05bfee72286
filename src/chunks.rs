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
    use super::Slots;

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
