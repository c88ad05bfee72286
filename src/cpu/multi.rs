//! The paper's multi-core projected algorithm: the loops of `single`, pivot
//! rows handed out one at a time to rayon's work-stealing pool (the OpenMP
//! dynamic schedule). A pair marks two pixels that may belong to rows of
//! other threads, so marks are relaxed atomic stores: the mask is the union
//! of all marks, the same whatever the interleaving.
use crate::cloud::Cloud;
use crate::method::{Mask, PairRule};
use crate::window::{WindowConsts, WindowPolicy};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU8, Ordering::Relaxed};

/// `pts`: the coordinates the predicate sees (see `walk_window`).
pub fn detect(cloud: &Cloud, pts: &Cloud, policy: WindowPolicy, consts: &WindowConsts, rule: &impl PairRule) -> Mask {
    let (w, h) = (cloud.width() as usize, cloud.height() as usize);
    let marks: Vec<AtomicU8> = (0..w * h).map(|_| AtomicU8::new(0)).collect();
    (0..h).into_par_iter().with_max_len(1).for_each(|v| {
        for p in v * w..(v + 1) * w {
            if cloud.is_valid(p) {
                super::walk_window(cloud, pts, policy, consts, rule, p, |p, q| {
                    marks[p].store(1, Relaxed);
                    marks[q].store(1, Relaxed);
                });
            }
        }
    });
    Mask::new(w as u32, h as u32, marks.into_iter().map(AtomicU8::into_inner).collect())
}
