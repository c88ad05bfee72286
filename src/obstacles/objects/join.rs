//! Joining an organized cloud's neighbouring obstacle pixels: each row's
//! links computed for the whole row at once, then runs of linked pixels
//! joined to the row above through a union-find forest whose roots are
//! always a component's first pixel in raster order.
use super::{Pts, Stripe};

/// A parent that is no pixel: not an obstacle point.
pub(super) const NONE: u32 = u32::MAX;

/// The root of `i`'s component (path halving on the way).
pub(super) fn find(parent: &mut [u32], i: u32) -> u32 {
    find_in(parent, 0, i)
}

/// The next marked pixel of `mask` in `from..end` (`end` without one):
/// eight mask bytes at a time, since most of a frame is not obstacle.
#[inline(always)]
pub(super) fn next_marked(mask: &[u8], mut from: usize, end: usize) -> usize {
    while from + 8 <= end {
        let word = u64::from_le_bytes(mask[from..from + 8].try_into().expect("eight bytes"));
        if word != 0 {
            return from + (word.trailing_zeros() / 8) as usize;
        }
        from += 8;
    }
    while from < end && mask[from] == 0 {
        from += 1;
    }
    from
}

/// The joining rule of an organized cloud's neighbours.
pub(super) struct Join<'a> {
    pub(super) pts: Pts<'a>,
    /// Camera-frame depths (the gap grows with them).
    pub(super) cz: &'a [f32],
    pub(super) g0: f32,
    pub(super) g1: f32,
    pub(super) w: usize,
}

/// A row's link bits, one byte a pixel: bit 0 when it is an obstacle
/// point (a member of some component), and which of its visited
/// neighbours it joins.
const LEFT: u8 = 2;
const UP_LEFT: u8 = 4;
const UP: u8 = 8;
const UP_RIGHT: u8 = 16;

/// A stripe's rows: the members of this row and the one above, this
/// row's link bits and the links above that it needs to join; kept
/// between frames.
#[derive(Default)]
pub(super) struct Rows {
    member: Vec<u8>,
    above: Vec<u8>,
    bits: Vec<u8>,
    bits_above: Vec<u8>,
    need: Vec<u8>,
}

impl Join<'_> {
    /// Into `r.bits`, row `v`'s link bits: each pixel's member bit (an
    /// obstacle with a valid point), and which of its visited neighbours
    /// (left, and when `up` the three above) it joins. [`Join::join_bits`]
    /// over whole rows, without a branch, so the loops vectorize (AVX2 when
    /// present); the union-find then reads only the bits.
    fn link_bits(&self, mask: &[u8], v: usize, up: bool, r: &mut Rows) {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::lanes::has_avx2() {
            // SAFETY: the CPU was just checked to support AVX2.
            return unsafe { self.link_bits_avx2(mask, v, up, r) };
        }
        self.link_bits_in(mask, v, up, r)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn link_bits_avx2(&self, mask: &[u8], v: usize, up: bool, r: &mut Rows) {
        self.link_bits_in(mask, v, up, r)
    }

    #[inline(always)]
    fn link_bits_in(&self, mask: &[u8], v: usize, up: bool, r: &mut Rows) {
        let (w, row) = (self.w, v * self.w);
        // This row's members and bits become the next row's `above`.
        std::mem::swap(&mut r.member, &mut r.above);
        std::mem::swap(&mut r.bits, &mut r.bits_above);
        // One byte more than the row: past its end nothing is linked (the
        // row loop reads its right neighbour above without a test).
        for b in [&mut r.member, &mut r.above, &mut r.bits, &mut r.bits_above] {
            b.resize(w + 1, 0);
        }
        let (x, y, z) = (&self.pts.x[row..row + w], &self.pts.y[row..row + w], &self.pts.z[row..row + w]);
        let (mask, member) = (&mask[row..row + w], &mut r.member[..w]);
        for u in 0..w {
            member[u] = ((mask[u] != 0) & self.pts.valid([x[u], y[u], z[u]])) as u8;
        }
        let (member, above, bits) = (&r.member[..w], &r.above[..w], &mut r.bits[..w]);
        bits.copy_from_slice(member);
        if up {
            self.up_bits(row, member, above, bits);
        }
        if w >= 2 {
            self.join_bits(row + 1, row, &member[1..], &member[..w - 1], &mut bits[1..], LEFT);
        }
        // The links above that a pixel needs to join: not those already
        // known to be in its run's component, what its left pixel in the
        // run joined (its up is this one's up-left, its up-right this
        // one's up), and the neighbours of a joined pixel above that it is
        // linked to (their LEFT bits in the row above). Without a branch,
        // for the whole row.
        r.need.resize(w, 0);
        let (bits, above, need) = (&r.bits[..w], &r.bits_above[..w + 1], &mut r.need[..w]);
        let known = |b: u8, left: u8, above_here: u8, above_right: u8| {
            let mut known = if b & LEFT != 0 { (left & (UP | UP_RIGHT)) >> 1 } else { 0 };
            known |= if (b & UP_LEFT != 0) & (above_here & LEFT != 0) { UP } else { 0 };
            known |= if (b & UP != 0) & (above_right & LEFT != 0) { UP_RIGHT } else { 0 };
            b & !known & (UP_LEFT | UP | UP_RIGHT)
        };
        // (The first pixel has no left: LEFT is never set there.)
        if w > 0 {
            need[0] = known(bits[0], 0, above[0], above[1]);
        }
        for u in 1..w {
            need[u] = known(bits[u], bits[u - 1], above[u], above[u + 1]);
        }
    }

    /// Into `bits`, the links of the row at `row` (its `member`s) to the
    /// row above (its `above` members): UP, UP_LEFT and UP_RIGHT.
    #[inline(always)]
    fn up_bits(&self, row: usize, member: &[u8], above: &[u8], bits: &mut [u8]) {
        let (w, a) = (self.w, row - self.w);
        self.join_bits(row, a, member, above, bits, UP);
        if w >= 2 {
            self.join_bits(row + 1, a, &member[1..], &above[..w - 1], &mut bits[1..], UP_LEFT);
            self.join_bits(row, a + 1, &member[..w - 1], &above[1..], &mut bits[..w - 1], UP_RIGHT);
        }
    }

    /// `bit` into `out[k]` where pixels `i0 + k` and `j0 + k` are both
    /// members (`mi`, `mj`) and close: their squared distance below the
    /// squared gap, `g0 + g1 ·` the larger of their camera-frame depths.
    #[inline(always)]
    fn join_bits(&self, i0: usize, j0: usize, mi: &[u8], mj: &[u8], out: &mut [u8], bit: u8) {
        let n = out.len().min(mi.len()).min(mj.len());
        let (x, y, z, c) = (self.pts.x, self.pts.y, self.pts.z, self.cz);
        let (xi, yi, zi, ci) = (&x[i0..i0 + n], &y[i0..i0 + n], &z[i0..i0 + n], &c[i0..i0 + n]);
        let (xj, yj, zj, cj) = (&x[j0..j0 + n], &y[j0..j0 + n], &z[j0..j0 + n], &c[j0..j0 + n]);
        let (mi, mj, out) = (&mi[..n], &mj[..n], &mut out[..n]);
        for k in 0..n {
            let (dx, dy, dz) = (xi[k] - xj[k], yi[k] - yj[k], zi[k] - zj[k]);
            let gap = self.g0 + self.g1 * if cj[k] > ci[k] { cj[k] } else { ci[k] };
            let close = dx * dx + dy * dy + dz * dz < gap * gap;
            out[k] |= (mi[k] & mj[k] & close as u8) * bit;
        }
    }

    /// Row `v`'s obstacle pixels, each joined to its visited neighbours:
    /// left, and (when `up`) up-left, up and up-right. `part` holds the
    /// parents of pixels `base..`, every neighbour looked at among them.
    /// Pixels joined to their left neighbour, one after the other, are one
    /// run (one component): each run goes to `st.runs` (first pixel, length),
    /// and its pixels' parent is its root.
    pub(super) fn row(&self, mask: &[u8], part: &mut [u32], base: usize, v: usize, up: bool, st: &mut Stripe) {
        let (r, runs) = (&mut st.rows, &mut st.runs);
        self.link_bits(mask, v, up, r);
        let (w, row) = (self.w, v * self.w);
        let (bits, need) = (&r.bits[..w], &r.need[..w]);
        let mut u = next_marked(bits, 0, w);
        while u < w {
            let start = u;
            let mut root = NONE;
            loop {
                let i = row + u;
                let mut ups = need[u];
                while ups != 0 {
                    // UP_LEFT, UP, UP_RIGHT: bits 2, 3, 4, pixels i − w − 1 …
                    let j = (i + ups.trailing_zeros() as usize) - w - 3;
                    ups &= ups - 1;
                    // Already in this run's component (a parent equal to its
                    // root): joining changes nothing.
                    let pj = part[j - base];
                    let r = if pj == root { root } else { find_in(part, base, j as u32) };
                    root = if root == NONE { r } else { meet(part, base, root, r) };
                }
                u += 1;
                if u == w || bits[u] & LEFT == 0 {
                    break;
                }
            }
            // Roots above are earlier pixels: a run joined to none is its
            // own component, rooted at its first pixel.
            let first = row + start;
            let root = if root == NONE { first as u32 } else { root };
            part[first - base..row + u - base].fill(root);
            runs.push((first as u32, (u - start) as u32));
            u = next_marked(bits, u, w);
        }
    }

    /// Row `v`'s obstacle pixels joined to the row above (a stripe's first
    /// row to the stripe before it): the links found for the whole row at
    /// once, as in [`Join::row`], then a union per link whose target is not
    /// already in the pixel's component. `r`: buffers kept between frames.
    pub(super) fn across(&self, parent: &mut [u32], v: usize, r: &mut Rows) {
        let (w, row) = (self.w, v * self.w);
        let a = row - w;
        for b in [&mut r.member, &mut r.above, &mut r.bits] {
            b.resize(w, 0);
        }
        let (member, above, bits) = (&mut r.member[..w], &mut r.above[..w], &mut r.bits[..w]);
        for (m, &p) in member.iter_mut().zip(&parent[row..row + w]) {
            *m = (p != NONE) as u8;
        }
        for (m, &p) in above.iter_mut().zip(&parent[a..a + w]) {
            *m = (p != NONE) as u8;
        }
        bits.fill(0);
        self.up_bits(row, member, above, bits);
        let mut u = next_marked(bits, 0, w);
        while u < w {
            let i = row + u;
            let mut root = find(parent, i as u32);
            let mut ups = bits[u];
            while ups != 0 {
                let j = (i + ups.trailing_zeros() as usize) - w - 3;
                ups &= ups - 1;
                if parent[j] == root {
                    continue;
                }
                let rj = find(parent, j as u32);
                root = meet(parent, 0, root, rj);
            }
            u = next_marked(bits, u + 1, w);
        }
    }
}

/// Two roots of the parents of pixels `base..` joined: the later joins the
/// earlier (so a root is always its component's first pixel), the root.
#[inline(always)]
fn meet(part: &mut [u32], base: usize, a: u32, b: u32) -> u32 {
    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
    if lo != hi {
        part[hi as usize - base] = lo;
    }
    lo
}

/// [`find`] in the parents of pixels `base..` (every index given is there).
fn find_in(part: &mut [u32], base: usize, mut i: u32) -> u32 {
    let at = |i: u32| i as usize - base;
    while part[at(i)] != i {
        let p = part[at(i)];
        part[at(i)] = part[at(p)]; // path halving
        i = p;
    }
    i
}
