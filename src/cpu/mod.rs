//! CPU backends. `single` and `multi` walk the windows of any policy (the
//! paper's loops); `full` answers the `full` policy exactly with a spatial
//! grid instead of N² comparisons; `proper` (the `cpu` backend) answers
//! `proper` exactly with tile pruning; `bounds` is their shared pruning test.
pub mod bounds;
pub mod full;
mod lanes;
pub mod multi;
pub mod proper;
pub mod single;

use crate::cloud::Cloud;
use crate::method::PairRule;
use crate::window::{WindowConsts, WindowPolicy};

/// The inner two loops of the paper: every valid candidate `q` in the
/// window of the valid pivot `p`; `mark` gets both ends of each pair that
/// the rule accepts. Validity and windows come from the camera-frame
/// `cloud`; the rule sees `pts`, the coordinates of the chosen frame (the
/// cloud itself, or its level-frame rotation: docs/method.md).
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn walk_window(
    cloud: &Cloud,
    pts: &Cloud,
    policy: WindowPolicy,
    consts: &WindowConsts,
    rule: &impl PairRule,
    p: usize,
    mut mark: impl FnMut(usize, usize),
) {
    let w = cloud.width() as usize;
    let r = policy.window(consts, (p % w) as u32, (p / w) as u32, cloud.z[p], w as u32, cloud.height());
    for vq in r.v0..=r.v1 {
        for uq in r.u0..=r.u1 {
            let q = vq as usize * w + uq as usize;
            if q != p && cloud.is_valid(q) && rule.holds(pts, p, q) {
                mark(p, q);
            }
        }
    }
}
