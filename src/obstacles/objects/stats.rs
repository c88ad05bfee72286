//! Each component's statistics: a run of pixels summed at once, the runs
//! of a stripe resolved to their components in raster order.
use super::{Pts, Scene, Stripe};

/// `Scene::is_halo` of a point at height `y` (y down), by the threshold
/// [`crate::obstacles::halo_from`] (NaN without a floor: then no point is
/// halo).
#[inline(always)]
fn is_halo(halo_from: f32, y: f32) -> bool {
    y >= halo_from
}

/// One component's statistics so far: its points, those of its body (not
/// halo), the body's sums and bounds, the squared horizontal distance of
/// its nearest body point, and its pixel box.
#[derive(Clone, Copy)]
pub(super) struct Acc {
    pub(super) points: usize,
    pub(super) body: usize,
    pub(super) sum: [f64; 3],
    pub(super) min: [f32; 3],
    pub(super) max: [f32; 3],
    pub(super) nearest: f64,
    pub(super) pixel_box: [u32; 4],
}

impl Acc {
    pub(super) const EMPTY: Acc = Acc {
        points: 0,
        body: 0,
        sum: [0.0; 3],
        min: [f32::INFINITY; 3],
        max: [f32::NEG_INFINITY; 3],
        nearest: f64::INFINITY,
        pixel_box: [u32::MAX, u32::MAX, 0, 0],
    };

    /// The statistics of a run's points (its pixel box is the caller's);
    /// those within H_T of the floor (at `y ≥ halo_from`) are
    /// left out of the body. Four lanes, each its own sums and bounds, then
    /// the lanes in order: the same values on any machine.
    fn of_run(x: &[f32], y: &[f32], z: &[f32], halo_from: f32) -> Acc {
        #[cfg(target_arch = "x86_64")]
        if crate::cpu::lanes::has_avx2() {
            // SAFETY: the CPU was just checked to support AVX2.
            return unsafe { Self::of_run_avx2(x, y, z, halo_from) };
        }
        Self::of_run_in(x, y, z, halo_from)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn of_run_avx2(x: &[f32], y: &[f32], z: &[f32], halo_from: f32) -> Acc {
        Self::of_run_in(x, y, z, halo_from)
    }

    #[inline(always)]
    fn of_run_in(x: &[f32], y: &[f32], z: &[f32], halo_from: f32) -> Acc {
        // Most runs hold no halo point: their loop has no test and no select.
        let n = x.len().min(y.len()).min(z.len());
        if y[..n].iter().all(|&y| !is_halo(halo_from, y)) {
            Self::lanes::<false>(x, y, z, halo_from)
        } else {
            Self::lanes::<true>(x, y, z, halo_from)
        }
    }

    /// [`Acc::of_run`]'s lanes; `HALO`: whether some point may be halo
    /// (without, every point is body and the selects fold away).
    #[inline(always)]
    fn lanes<const HALO: bool>(x: &[f32], y: &[f32], z: &[f32], halo_from: f32) -> Acc {
        const INF: f32 = f32::INFINITY;
        let n = x.len().min(y.len()).min(z.len());
        let (mut sx, mut sy, mut sz) = ([0f64; 4], [0f64; 4], [0f64; 4]);
        let (mut lx, mut ly, mut lz) = ([INF; 4], [INF; 4], [INF; 4]);
        let (mut hx, mut hy, mut hz) = ([-INF; 4], [-INF; 4], [-INF; 4]);
        let (mut near, mut body) = ([f64::INFINITY; 4], [0u32; 4]);
        let whole = n - n % 4;
        for j0 in (0..whole).step_by(4) {
            let (x, y, z) = (&x[j0..j0 + 4], &y[j0..j0 + 4], &z[j0..j0 + 4]);
            for l in 0..4 {
                // A halo point adds −0.0 (the identity) and bounds nothing:
                // selects, no branch.
                let keep = !HALO || !is_halo(halo_from, y[l]);
                body[l] += keep as u32;
                let (px, py, pz) = (x[l], y[l], z[l]);
                sx[l] += if keep { px as f64 } else { -0.0 };
                sy[l] += if keep { py as f64 } else { -0.0 };
                sz[l] += if keep { pz as f64 } else { -0.0 };
                let (ax, ay, az) = if keep { (px, py, pz) } else { (INF, INF, INF) };
                let (bx, by, bz) = if keep { (px, py, pz) } else { (-INF, -INF, -INF) };
                (lx[l], ly[l], lz[l]) = (
                    if ax < lx[l] { ax } else { lx[l] },
                    if ay < ly[l] { ay } else { ly[l] },
                    if az < lz[l] { az } else { lz[l] },
                );
                (hx[l], hy[l], hz[l]) = (
                    if bx > hx[l] { bx } else { hx[l] },
                    if by > hy[l] { by } else { hy[l] },
                    if bz > hz[l] { bz } else { hz[l] },
                );
                // The squared distance here, its root once per object: the
                // root is monotonic, so the nearest is the same.
                let d = if keep { (px as f64).powi(2) + (pz as f64).powi(2) } else { f64::INFINITY };
                near[l] = if d < near[l] { d } else { near[l] };
            }
        }
        for j in whole..n {
            if !HALO || !is_halo(halo_from, y[j]) {
                body[0] += 1;
                (sx[0], sy[0], sz[0]) = (sx[0] + x[j] as f64, sy[0] + y[j] as f64, sz[0] + z[j] as f64);
                (lx[0], ly[0], lz[0]) = (lx[0].min(x[j]), ly[0].min(y[j]), lz[0].min(z[j]));
                (hx[0], hy[0], hz[0]) = (hx[0].max(x[j]), hy[0].max(y[j]), hz[0].max(z[j]));
                near[0] = near[0].min((x[j] as f64).powi(2) + (z[j] as f64).powi(2));
            }
        }
        let sum = |s: [f64; 4]| ((s[0] + s[1]) + s[2]) + s[3];
        let fold = |v: [f32; 4], f: fn(f32, f32) -> f32| v.into_iter().reduce(f).expect("four lanes");
        Acc {
            points: n,
            body: body.iter().sum::<u32>() as usize,
            sum: [sum(sx), sum(sy), sum(sz)],
            min: [fold(lx, f32::min), fold(ly, f32::min), fold(lz, f32::min)],
            max: [fold(hx, f32::max), fold(hy, f32::max), fold(hz, f32::max)],
            nearest: near.into_iter().fold(f64::INFINITY, f64::min),
            pixel_box: [u32::MAX, u32::MAX, 0, 0],
        }
    }

    /// The statistics of both parts (sums in the order: self, then `o`).
    pub(super) fn merge(&mut self, o: &Acc) {
        self.points += o.points;
        self.body += o.body;
        for k in 0..3 {
            self.sum[k] += o.sum[k];
            self.min[k] = if o.min[k] < self.min[k] { o.min[k] } else { self.min[k] };
            self.max[k] = if o.max[k] > self.max[k] { o.max[k] } else { self.max[k] };
        }
        self.nearest = self.nearest.min(o.nearest);
        let (b, c) = (&mut self.pixel_box, o.pixel_box);
        *b = [b[0].min(c[0]), b[1].min(c[1]), b[2].max(c[2]), b[3].max(c[3])];
    }
}

/// Resolves a part's runs (pixels `base..` of `part` and `labels`, in
/// raster order): each run's first pixel's parent becomes its root, its
/// label its component's number in this part (1-based, by root,
/// in raster order), and each component's statistics go to `st.acc`, its
/// root to `st.roots`. A root is always a run's first pixel and never
/// follows the runs it roots (links go to earlier pixels, unions to the
/// smaller root), so replacing each run's parent by its parent's (already
/// final) root resolves every run without a search.
pub(super) fn resolve(
    s: &Scene,
    pts: &Pts,
    part: &mut [u32],
    labels: &mut [u32],
    base: usize,
    w: usize,
    st: &mut Stripe,
) {
    let (acc, roots) = (&mut st.acc, &mut st.roots);
    acc.clear();
    roots.clear();
    let halo_from = crate::obstacles::halo_from(s.floor_y, s.ht);
    for &(first, len) in &st.runs {
        let (i0, i1) = (first as usize, first as usize + len as usize);
        let parent = part[i0 - base];
        let k = if parent == first {
            acc.push(Acc::EMPTY);
            roots.push(first);
            acc.len() as u32
        } else {
            let root = part[parent as usize - base];
            part[i0 - base] = root;
            labels[root as usize - base]
        };
        // (Its first pixel's label only: the final ids fill whole runs.)
        labels[i0 - base] = k;
        let (u, v) = ((i0 % w.max(1)) as u32, (i0 / w.max(1)) as u32);
        let mut run = Acc::of_run(&pts.x[i0..i1], &pts.y[i0..i1], &pts.z[i0..i1], halo_from);
        run.pixel_box = [u, v, u + len - 1, v];
        acc[k as usize - 1].merge(&run);
    }
}
