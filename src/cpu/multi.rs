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

/// `pts`: the coordinates the predicate sees (see [`super::Planes`]).
pub fn detect(cloud: &Cloud, pts: &Cloud, policy: WindowPolicy, consts: &WindowConsts, rule: &impl PairRule) -> Mask {
    let f = super::Planes::new(cloud, pts);
    let (w, h) = (f.w, f.h);
    let marks: Vec<AtomicU8> = (0..w * h).map(|_| AtomicU8::new(0)).collect();
    (0..h).into_par_iter().with_max_len(1).for_each(|v| {
        for u in 0..w {
            if f.is_valid(v * w + u)
                && super::walk_window(&f, policy, consts, rule, (u, v), |q| marks[q].store(1, Relaxed))
            {
                marks[v * w + u].store(1, Relaxed);
            }
        }
    });
    Mask::new(w as u32, h as u32, marks.into_iter().map(AtomicU8::into_inner).collect())
}
