//! CPU backends. `single` and `multi` walk the windows of any policy (the
//! paper's loops); `full` answers the `full` policy exactly with a spatial
//! grid instead of N² comparisons; `proper` (the `cpu` backend) answers
//! `proper` exactly with tile pruning; `bounds` is their shared pruning test.
pub mod bounds;
pub mod full;
pub(crate) mod lanes;
pub mod multi;
pub mod proper;
pub mod single;

use crate::cloud::Cloud;
use crate::method::PairRule;
use crate::window::{WindowConsts, WindowPolicy};

/// What the paper's loops read, laid out as plain loops want it: the
/// chosen frame's coordinates as three contiguous arrays and every pixel's
/// camera-frame validity computed once a frame (not once per visit).
pub(crate) struct Planes<'a> {
    x: &'a [f32],
    y: &'a [f32],
    z: &'a [f32],
    /// The camera-frame depth that sizes each pivot's window.
    window_z: &'a [f32],
    valid: Vec<bool>,
    pub w: usize,
    pub h: usize,
}

impl<'a> Planes<'a> {
    /// Validity and windows from the camera-frame `cloud`; the rule sees
    /// `pts`, the coordinates of the chosen frame (the cloud itself, or its
    /// level-frame rotation: docs/method.md).
    pub fn new(cloud: &'a Cloud, pts: &'a Cloud) -> Self {
        Planes {
            x: &pts.x,
            y: &pts.y,
            z: &pts.z,
            window_z: &cloud.z,
            valid: (0..cloud.len()).map(|i| cloud.is_valid(i)).collect(),
            w: cloud.width() as usize,
            h: cloud.height() as usize,
        }
    }

    /// Whether pixel `p` is valid.
    #[inline(always)]
    pub fn is_valid(&self, p: usize) -> bool {
        self.valid[p]
    }
}

/// The inner two loops of the paper for the valid pivot at (u, v): every
/// pixel of its window is visited (no pruning, no early exit), each valid
/// candidate `q` the rule accepts goes to `mark`, and the result says
/// whether any did (the pivot is then marked once). Each window row is one
/// contiguous run of the four arrays, zipped: no bounds check and no call
/// in the loop. The pivot meets itself in its window: dy = 0 is never
/// compatible (0 < H_T), so it needs no test.
#[inline]
pub(crate) fn walk_window(
    f: &Planes,
    policy: WindowPolicy,
    consts: &WindowConsts,
    rule: &impl PairRule,
    (u, v): (usize, usize),
    mut mark: impl FnMut(usize),
) -> bool {
    let p = v * f.w + u;
    let r = policy.window(consts, u as u32, v as u32, f.window_z[p], f.w as u32, f.h as u32);
    if r.is_empty() {
        return false;
    }
    let pivot = [f.x[p], f.y[p], f.z[p]];
    let mut hit = false;
    for vq in r.v0..=r.v1 {
        let (a, b) = (vq as usize * f.w + r.u0 as usize, vq as usize * f.w + r.u1 as usize + 1);
        let run = f.x[a..b].iter().zip(&f.y[a..b]).zip(&f.z[a..b]).zip(&f.valid[a..b]);
        for (k, (((&x, &y), &z), &valid)) in run.enumerate() {
            if valid && rule.holds(pivot, [x, y, z]) {
                mark(a + k);
                hit = true;
            }
        }
    }
    hit
}
