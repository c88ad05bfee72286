//! Window policies: which pixels a pivot is compared with. One policy per
//! kernel of the paper, each with a CPU twin (docs/method.md, window policies).
use super::{PivotSizes, WindowConsts};
use crate::error::{Error, Result};

/// K1's window side.
pub const FIXED_SIZE: u32 = 64;
/// K2's window classes (Eq. 3).
pub const CLASS_SIZES: [u32; 3] = [16, 32, 64];

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
/// How a pivot's window is sized: the paper's kernels, one policy each.
pub enum WindowPolicy {
    /// Every pixel of the image: the O(N²) reference.
    Full,
    /// The smallest rectangle holding the cone between H_T and H_max.
    Proper,
    /// `s × s` pixels above the band start, `s` = 64 for K1.
    Fixed(u32),
    /// `s × s` with `s` the smallest class ≥ max(w, h) (64 beyond), K2.
    Classes,
}

impl std::fmt::Display for WindowPolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WindowPolicy::Full => write!(f, "full"),
            WindowPolicy::Proper => write!(f, "proper"),
            WindowPolicy::Fixed(s) => write!(f, "fixed({s})"),
            WindowPolicy::Classes => write!(f, "classes(16,32,64)"),
        }
    }
}

/// An inclusive pixel rectangle; empty when `u0 > u1` or `v0 > v1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    /// First column.
    pub u0: i64,
    /// Last column.
    pub u1: i64,
    /// First row.
    pub v0: i64,
    /// Last row.
    pub v1: i64,
}

impl Rect {
    /// Clipped to a `width × height` image.
    fn clipped(self, width: u32, height: u32) -> Rect {
        Rect {
            u0: self.u0.max(0),
            u1: self.u1.min(width as i64 - 1),
            v0: self.v0.max(0),
            v1: self.v1.min(height as i64 - 1),
        }
    }

    /// Whether it holds no pixel.
    pub fn is_empty(&self) -> bool {
        self.u0 > self.u1 || self.v0 > self.v1
    }

    /// Whether pixel (u, v) lies in it.
    pub fn contains(&self, u: i64, v: i64) -> bool {
        (self.u0..=self.u1).contains(&u) && (self.v0..=self.v1).contains(&v)
    }
}

/// Eq. (3): the class of a window whose larger paper size is `m`.
pub fn class_size(m: u32) -> u32 {
    CLASS_SIZES.into_iter().find(|&s| m <= s).unwrap_or(CLASS_SIZES[2])
}

impl WindowPolicy {
    /// Whether the policy needs the image structure (all but `full`).
    pub fn is_projected(self) -> bool {
        self != WindowPolicy::Full
    }

    /// The window of a valid pivot at `(u, v)` with depth `z`, clipped to
    /// the image. The pivot itself lies in it for some policies; callers
    /// skip it (it is never compatible with itself: dy = 0).
    pub fn window(self, c: &WindowConsts, u: u32, v: u32, z: f32, width: u32, height: u32) -> Rect {
        let k = width.max(height);
        let (u, v) = (u as i64, v as i64);
        let rect = match self {
            WindowPolicy::Full => Rect { u0: 0, u1: width as i64 - 1, v0: 0, v1: height as i64 - 1 },
            WindowPolicy::Proper => {
                let PivotSizes { o_lo, o_hi, a, .. } = c.sizes(z, k);
                let (o_lo, o_hi, a) = (o_lo as i64, o_hi as i64, a as i64);
                Rect { u0: u - a, u1: u + a, v0: v - o_hi, v1: v - o_lo }
            }
            WindowPolicy::Fixed(s) => square(u, v, super::floor_div(c.c_lo, z, k), s),
            WindowPolicy::Classes => {
                let s = c.sizes(z, k);
                square(u, v, s.o_lo, class_size(s.w.max(s.h)))
            }
        };
        rect.clipped(width, height)
    }

    /// Rejects policies other than the four of docs/method.md.
    pub fn check(self) -> Result<Self> {
        match self {
            WindowPolicy::Fixed(s) if s == 0 || s % 2 != 0 => {
                Err(Error::param("window", format!("fixed window side {s} must be even and > 0")))
            }
            p => Ok(p),
        }
    }
}

/// Columns `u − s/2 … u + s/2 − 1`, rows `v − o_lo − s + 1 … v − o_lo`.
fn square(u: i64, v: i64, o_lo: u32, s: u32) -> Rect {
    let (o_lo, s) = (o_lo as i64, s as i64);
    Rect { u0: u - s / 2, u1: u + s / 2 - 1, v0: v - o_lo - s + 1, v1: v - o_lo }
}
