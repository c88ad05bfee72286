//! The paper's single-core projected algorithm: four nested loops (pivot
//! row, pivot column, then the window's rows and columns in `walk_window`)
//! on one thread. It is the paper-faithful baseline: keep it plain.
use crate::cloud::Cloud;
use crate::method::{Mask, PairRule};
use crate::window::{WindowConsts, WindowPolicy};

/// `pts`: the coordinates the predicate sees (see `walk_window`).
pub fn detect(cloud: &Cloud, pts: &Cloud, policy: WindowPolicy, consts: &WindowConsts, rule: &impl PairRule) -> Mask {
    let (w, h) = (cloud.width() as usize, cloud.height() as usize);
    let mut marks = vec![0u8; w * h];
    for v in 0..h {
        for u in 0..w {
            let p = v * w + u;
            if cloud.is_valid(p) {
                super::walk_window(cloud, pts, policy, consts, rule, p, |p, q| {
                    marks[p] = 1;
                    marks[q] = 1;
                });
            }
        }
    }
    Mask::new(w as u32, h as u32, marks)
}
