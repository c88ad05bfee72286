//! The paper's single-core projected algorithm: four nested loops (pivot
//! row, pivot column, then the window's rows and columns in `walk_window`)
//! on one thread. It is the paper-faithful baseline: keep it plain.
use crate::cloud::Cloud;
use crate::method::{Mask, PairRule};
use crate::window::{WindowConsts, WindowPolicy};

/// `pts`: the coordinates the predicate sees (see [`super::Planes`]).
pub fn detect(cloud: &Cloud, pts: &Cloud, policy: WindowPolicy, consts: &WindowConsts, rule: &impl PairRule) -> Mask {
    let f = super::Planes::new(cloud, pts);
    let mut marks = vec![0u8; f.w * f.h];
    for v in 0..f.h {
        for u in 0..f.w {
            if f.is_valid(v * f.w + u) && super::walk_window(&f, policy, consts, rule, (u, v), |q| marks[q] = 1) {
                marks[v * f.w + u] = 1;
            }
        }
    }
    Mask::new(f.w as u32, f.h as u32, marks)
}
