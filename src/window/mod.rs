//! The framework of the paper: every valid pivot gets a window of pixels
//! sized by its depth; a pairwise rule (the Talukder predicate, `method`)
//! decides inside it. This module knows nothing of the rule.
mod division;
mod policy;
mod work;

pub use division::{ceil_div, floor_div};
pub(crate) use division::{ceil_div_in_two_steps, floor_div_in_two_steps, in_two_steps, integer};
pub use policy::{Rect, WindowPolicy, CLASS_SIZES, FIXED_SIZE};
pub use work::{valid_and_work, valid_and_work_of};

/// The f32 numerators that size windows (docs/method.md, derived constants).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowConsts {
    /// f·H_T: rows above the pivot where the band starts (floor).
    pub c_lo: f32,
    /// f·H_max: rows above the pivot where the band ends (ceil).
    pub c_hi: f32,
    /// f·(H_max − H_T): the paper's window height, Eq. (1).
    pub c_h: f32,
    /// 2·f·tan(90° − θ_T)·H_max: the paper's window width, Eq. (2).
    pub c_w: f32,
    /// c_w / 2: the proper window's half width.
    pub c_a: f32,
}

/// Window sizes of one pivot, in pixels, each capped at K = max(W, H).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PivotSizes {
    /// The nearest row distance of the window.
    pub o_lo: u32,
    /// The farthest row distance of the window.
    pub o_hi: u32,
    /// The half width, in columns.
    pub a: u32,
    /// Eq. (2) width.
    pub w: u32,
    /// Eq. (1) height.
    pub h: u32,
}

impl WindowConsts {
    /// All sizes of a pivot at depth `z` (valid, so z > 0 and finite) in an
    /// image whose larger side is `k`.
    pub fn sizes(&self, z: f32, k: u32) -> PivotSizes {
        PivotSizes {
            o_lo: floor_div(self.c_lo, z, k),
            o_hi: ceil_div(self.c_hi, z, k),
            a: ceil_div(self.c_a, z, k),
            w: ceil_div(self.c_w, z, k),
            h: ceil_div(self.c_h, z, k),
        }
    }

    /// The paper's Eq. (7) work of a pivot: w(p)·h(p).
    pub fn work(&self, z: f32, k: u32) -> u64 {
        ceil_div(self.c_w, z, k) as u64 * ceil_div(self.c_h, z, k) as u64
    }
}
