//! The Talukder et al. (2002) obstacle definition: the compatibility
//! predicate, and the mask it induces through a window policy.
use crate::params::PredicateConsts;

/// A pairwise rule the window framework evaluates for (pivot, candidate).
/// Implementations must be symmetric: the engines mark both points.
pub trait PairRule: Sync {
    /// Whether the pair of points (p, q) is compatible.
    fn holds(&self, p: [f32; 3], q: [f32; 3]) -> bool;
}

/// Condition 2 of the paper without the square root, every operation one
/// f32 rounding and no fused multiply-add (Rust never fuses plain `*`/`+`).
/// The GLSL twin is `compatible()` in `glsl/common.glsl`; keep them in step.
#[inline(always)]
pub fn compatible(c: &PredicateConsts, p: [f32; 3], q: [f32; 3]) -> bool {
    let dx = q[0] - p[0];
    let dy = q[1] - p[1];
    let dz = q[2] - p[2];
    let ady = dy.abs();
    c.ht < ady && ady < c.hmax && ady * ady > c.s2 * ((dx * dx + dy * dy) + dz * dz)
}

/// The Talukder rule on a cloud. Symmetric: f32 subtraction is exactly
/// antisymmetric, so swapping p and q changes only signs that are squared
/// or taken absolute.
#[derive(Clone, Copy, Debug)]
pub struct Talukder(pub PredicateConsts);

impl PairRule for Talukder {
    #[inline(always)]
    fn holds(&self, p: [f32; 3], q: [f32; 3]) -> bool {
        compatible(&self.0, p, q)
    }
}

/// One byte per pixel, row-major: 1 = obstacle, 0 = anything else.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Mask {
    /// Columns.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// One byte a pixel, row-major: 1 where an obstacle, else 0.
    pub data: Vec<u8>,
}

impl Mask {
    /// A mask of `width × height` bytes.
    pub fn new(width: u32, height: u32, data: Vec<u8>) -> Self {
        debug_assert_eq!(data.len(), width as usize * height as usize);
        Mask { width, height, data }
    }

    /// Pixels marked.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&m| m != 0).count()
    }

    /// Whether pixel (u, v) is marked.
    pub fn get(&self, u: u32, v: u32) -> bool {
        self.data[(v * self.width + u) as usize] != 0
    }

    /// Pixels set here but not in `other` (0 when self ⊆ other).
    pub fn count_not_in(&self, other: &Mask) -> usize {
        self.data.iter().zip(&other.data).filter(|(a, b)| **a != 0 && **b == 0).count()
    }

    /// Pixels set in both.
    pub fn count_common(&self, other: &Mask) -> usize {
        self.data.iter().zip(&other.data).filter(|(a, b)| **a != 0 && **b != 0).count()
    }

    /// Indices of the first few pixels where the two masks differ, for
    /// test messages.
    pub fn first_differences(&self, other: &Mask, n: usize) -> Vec<(u32, u32)> {
        let w = self.width.max(1);
        (0..self.data.len().min(other.data.len()))
            .filter(|&i| self.data[i] != other.data[i])
            .take(n)
            .map(|i| (i as u32 % w, i as u32 / w))
            .collect()
    }
}
