//! The per-pixel passes of the grid build: which pixels are usable, their
//! bounds, and each one's key (cell, then sub-cube). Branch-free loops over
//! plain slices, compiled twice: for any x86-64 and, chosen at run time,
//! for AVX2, where they run four or eight pixels a step (`floor` is then
//! one instruction; on the base x86-64 it is a libm call).
use crate::cloud::{is_valid_for, no_valid_depth, Cloud};
use crate::cpu::lanes::has_avx2;
use crate::level::Rotation;
use crate::threshold::{of_ordered, ordered};

/// The coordinates a build reads: the cloud (validity) and the
/// predicate's frame (`pts`: the cloud itself, or its rotation).
#[derive(Clone, Copy)]
pub struct Inputs<'a> {
    pub scanner: bool,
    pub cloud: [&'a [f32]; 3],
    pub pts: [&'a [f32]; 3],
    /// `pts` is NaN wherever the cloud is invalid ([`rotate_and_survey`]
    /// wrote it): a pixel is usable where its `pts` are finite, and the
    /// keys read `pts` alone.
    pub rotated: bool,
}

impl<'a> Inputs<'a> {
    /// The six coordinate slices of pixels `range`.
    #[inline(always)]
    fn slices(&self, range: std::ops::Range<usize>) -> [&'a [f32]; 6] {
        let ([cx, cy, cz], [px, py, pz]) = (self.cloud, self.pts);
        [cx, cy, cz, px, py, pz].map(|v| &v[range.clone()])
    }
}

/// Valid, and finite in the predicate's frame (an f32 overflow of the
/// rotation is compatible with nothing, so it stays out). `&`, not `&&`:
/// no branch.
#[inline(always)]
fn usable<const SCANNER: bool>(c: [f32; 3], p: [f32; 3]) -> bool {
    is_valid_for(SCANNER, c[0], c[1], c[2]) & p[0].is_finite() & p[1].is_finite() & p[2].is_finite()
}

/// A range of pixels' usable points: their count and f32 bounds.
#[derive(Clone, Copy, Debug)]
pub struct Survey {
    pub count: u32,
    pub lo: [f32; 3],
    pub hi: [f32; 3],
}

/// How a point's key is made: the fine coordinates ⌊v · inv⌋ from `lo`,
/// cells of `1 << shift` of them and sub-cubes of `1 << sub_shift`.
#[derive(Clone, Copy)]
pub struct KeyRule {
    pub inv: f64,
    pub lo: [i32; 3],
    pub shift: u32,
    pub sub_shift: u32,
    pub dims: [usize; 3],
}

/// Sub-cubes per cell side, and the bits of a sub-cube in a key.
pub const SUB: usize = 4;
pub const SUB_BITS: u32 = 6;

impl KeyRule {
    /// The key of a usable point: cell index << SUB_BITS | sub-cube.
    /// In wrapping u32 arithmetic (four lanes of it a step with AVX2): a
    /// usable point's terms are below the cell count, < 2^22; a point
    /// outside the bounds (not usable, its key thrown away) must not trip
    /// an overflow check.
    #[inline(always)]
    pub(super) fn key(&self, p: [f32; 3]) -> u32 {
        // (No `array::map` here or below: it is not inlined into the AVX2
        // copies, and a call per pixel stops the vectorizer.)
        let r = |a: usize| fine_of(p[a] as f64, self.inv).wrapping_sub(self.lo[a]) as u32;
        let r = [r(0), r(1), r(2)];
        let (shift, sub) = (self.shift, self.sub_shift);
        let [d0, d1] = [self.dims[0] as u32, self.dims[1] as u32];
        let k =
            ((r[2] >> shift).wrapping_mul(d1).wrapping_add(r[1] >> shift)).wrapping_mul(d0).wrapping_add(r[0] >> shift);
        let m = SUB as u32 - 1;
        let s = ((((r[2] >> sub) & m) << 2 | ((r[1] >> sub) & m)) << 2) | ((r[0] >> sub) & m);
        (k << SUB_BITS) | s
    }
}

/// The usable points of pixels `range`.
pub fn survey(inputs: &Inputs, range: std::ops::Range<usize>) -> Survey {
    let v = inputs.slices(range);
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU was just checked to support AVX2.
        return unsafe { survey_avx2(inputs.scanner, v) };
    }
    match inputs.scanner {
        true => survey_in::<true>(v),
        false => survey_in::<false>(v),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn survey_avx2(scanner: bool, v: [&[f32]; 6]) -> Survey {
    match scanner {
        true => survey_in::<true>(v),
        false => survey_in::<false>(v),
    }
}

#[inline(always)]
fn survey_in<const SCANNER: bool>(v: [&[f32]; 6]) -> Survey {
    // The bounds as integers of the same order (`ordered`): an integer
    // min and max vectorize, a float one does not without fast-math.
    let mut b = Bounds::new();
    let n = v[0].len();
    let [cx, cy, cz, px, py, pz] = [&v[0][..n], &v[1][..n], &v[2][..n], &v[3][..n], &v[4][..n], &v[5][..n]];
    for start in (0..n).step_by(SKIP) {
        let r = start..(start + SKIP).min(n);
        if !SCANNER && no_valid_depth(&cz[r.clone()]) {
            continue;
        }
        for i in r {
            let p = [px[i], py[i], pz[i]];
            b.add(usable::<SCANNER>([cx[i], cy[i], cz[i]], p), p);
        }
    }
    b.survey()
}

/// A survey being made: the count and [`ordered`] bounds of the points
/// added as usable, without a branch.
struct Bounds {
    count: u32,
    lo: [i32; 3],
    hi: [i32; 3],
}

impl Bounds {
    #[inline(always)]
    fn new() -> Self {
        Bounds { count: 0, lo: [i32::MAX; 3], hi: [i32::MIN; 3] }
    }

    #[inline(always)]
    fn add(&mut self, u: bool, p: [f32; 3]) {
        self.count += u as u32;
        for (a, &v) in p.iter().enumerate() {
            let o = ordered(v);
            self.lo[a] = if u { self.lo[a].min(o) } else { self.lo[a] };
            self.hi[a] = if u { self.hi[a].max(o) } else { self.hi[a] };
        }
    }

    #[inline(always)]
    fn survey(self) -> Survey {
        let Bounds { count, lo, hi } = self;
        match count {
            0 => Survey { count, lo: [f32::INFINITY; 3], hi: [f32::NEG_INFINITY; 3] },
            _ => Survey {
                count,
                lo: [of_ordered(lo[0]), of_ordered(lo[1]), of_ordered(lo[2])],
                hi: [of_ordered(hi[0]), of_ordered(hi[1]), of_ordered(hi[2])],
            },
        }
    }
}

/// The level frame's rotation of pixels `range` of `cloud` into `out`
/// (NaN where invalid: [`crate::level::rotate_into`]'s values) and, in the
/// same pass, the [`survey`] of the rotated points: one read of the cloud
/// and one write of its rotation, where a rotation and then a survey read
/// both (the survey was a tenth of the level frame's grid on KITTI).
pub fn rotate_and_survey(cloud: &Cloud, r: &Rotation, range: std::ops::Range<usize>, out: [&mut [f32]; 3]) -> Survey {
    let c = [&cloud.x[range.clone()], &cloud.y[range.clone()], &cloud.z[range]];
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU was just checked to support AVX2.
        return unsafe { rotate_and_survey_avx2(cloud.is_scanner(), r, c, out) };
    }
    match cloud.is_scanner() {
        true => rotate_and_survey_in::<true>(r, c, out),
        false => rotate_and_survey_in::<false>(r, c, out),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn rotate_and_survey_avx2(scanner: bool, r: &Rotation, c: [&[f32]; 3], out: [&mut [f32]; 3]) -> Survey {
    match scanner {
        true => rotate_and_survey_in::<true>(r, c, out),
        false => rotate_and_survey_in::<false>(r, c, out),
    }
}

#[inline(always)]
fn rotate_and_survey_in<const SCANNER: bool>(
    r: &Rotation,
    [cx, cy, cz]: [&[f32]; 3],
    [ox, oy, oz]: [&mut [f32]; 3],
) -> Survey {
    let n = cx.len().min(cy.len()).min(cz.len()).min(ox.len()).min(oy.len()).min(oz.len());
    let (cx, cy, cz, ox, oy, oz) = (&cx[..n], &cy[..n], &cz[..n], &mut ox[..n], &mut oy[..n], &mut oz[..n]);
    let mut b = Bounds::new();
    for start in (0..n).step_by(SKIP) {
        let rg = start..(start + SKIP).min(n);
        if !SCANNER && no_valid_depth(&cz[rg.clone()]) {
            for o in [&mut ox[rg.clone()], &mut oy[rg.clone()], &mut oz[rg.clone()]] {
                o.fill(f32::NAN);
            }
            continue;
        }
        for i in rg {
            let c = [cx[i], cy[i], cz[i]];
            // Inlined into the AVX2 copy and vectorized (no call in it).
            let q = r.apply(c);
            let valid = is_valid_for(SCANNER, c[0], c[1], c[2]);
            let q = if valid { q } else { [f32::NAN; 3] };
            (ox[i], oy[i], oz[i]) = (q[0], q[1], q[2]);
            b.add(usable::<SCANNER>(c, q), q);
        }
    }
    b.survey()
}

/// Into the front of `out`, in pixel order, the (key, pixel) pair of each
/// usable pixel of `range`; how many. `out` holds at least that many (a
/// [`survey`] of the range counts them).
pub fn keys(inputs: &Inputs, rule: &KeyRule, range: std::ops::Range<usize>, out: &mut [(u32, u32)]) -> usize {
    let first = range.start as u32;
    let v = inputs.slices(range);
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU was just checked to support AVX2.
        return unsafe { keys_avx2(inputs.scanner, inputs.rotated, rule, v, first, out) };
    }
    match (inputs.rotated, inputs.scanner) {
        (true, _) => keys_in::<false, false, true>(rule, v, first, out),
        (false, true) => keys_in::<true, false, false>(rule, v, first, out),
        (false, false) => keys_in::<false, false, false>(rule, v, first, out),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn keys_avx2(
    scanner: bool,
    rotated: bool,
    rule: &KeyRule,
    v: [&[f32]; 6],
    first: u32,
    out: &mut [(u32, u32)],
) -> usize {
    match (rotated, scanner) {
        (true, _) => keys_in::<false, true, true>(rule, v, first, out),
        (false, true) => keys_in::<true, true, false>(rule, v, first, out),
        (false, false) => keys_in::<false, true, false>(rule, v, first, out),
    }
}

/// Pixels a test of [`no_valid_depth`] in the survey and the rotation: a
/// block without a valid depth is not read further (KITTI's stereo frame:
/// 0.96–0.975 of cpu-full's time in the camera frame, 0.95–0.97 of its CPU
/// time in the level frame, with the keys' skip; the Kinect frames
/// unchanged).
const SKIP: usize = 64;

/// Pixels a step of [`keys_in`].
const BLOCK: usize = 256;

/// A block's usable points, packed (eight places past the block: a packing
/// step stores eight lanes).
struct Packed {
    x: [f32; BLOCK + 8],
    y: [f32; BLOCK + 8],
    z: [f32; BLOCK + 8],
    pixel: [u32; BLOCK + 8],
}

/// `ROTATED`: usable where `pts` are finite (see [`Inputs::rotated`]);
/// the cloud's coordinates are not read (half of the pass's reads).
#[inline(always)]
fn keys_in<const SCANNER: bool, const AVX2: bool, const ROTATED: bool>(
    rule: &KeyRule,
    v: [&[f32]; 6],
    first: u32,
    out: &mut [(u32, u32)],
) -> usize {
    let n = v[0].len();
    let [cx, cy, cz, px, py, pz] = [&v[0][..n], &v[1][..n], &v[2][..n], &v[3][..n], &v[4][..n], &v[5][..n]];
    let mut k = 0;
    let mut packed = Packed { x: [0.0; BLOCK + 8], y: [0.0; BLOCK + 8], z: [0.0; BLOCK + 8], pixel: [0; BLOCK + 8] };
    for start in (0..n).step_by(BLOCK) {
        let m = BLOCK.min(n - start);
        // A block without a point skipped on one column (most of KITTI's
        // stereo pixels are holes or sky): NaN where invalid (`ROTATED`),
        // else a camera's depth not positive.
        let r = start..start + m;
        let none = match ROTATED {
            true => !pz[r].iter().fold(false, |any, z| any | z.is_finite()),
            false => !SCANNER && no_valid_depth(&cz[r]),
        };
        if none {
            continue;
        }
        // All ones where usable: a lane mask.
        let (mut usable_at, mut count) = ([0u32; BLOCK], 0);
        for (j, at) in usable_at[..m].iter_mut().enumerate() {
            let i = start + j;
            let p = [px[i], py[i], pz[i]];
            let u = match ROTATED {
                true => p[0].is_finite() & p[1].is_finite() & p[2].is_finite(),
                false => usable::<SCANNER>([cx[i], cy[i], cz[i]], p),
            };
            *at = (u as u32).wrapping_neg();
            count += u as usize;
        }
        let dst = &mut out[k..k + count];
        if count == m {
            // A surface seen whole (most of a depth camera's blocks).
            for (j, d) in dst.iter_mut().enumerate() {
                let i = start + j;
                *d = (rule.key([px[i], py[i], pz[i]]), first + i as u32);
            }
        } else if count != 0 {
            // The usable points packed, then their keys: no key is made
            // for the others (four fifths of KITTI's stereo pixels).
            let r = start..start + m;
            pack::<AVX2>(&usable_at[..m], [&px[r.clone()], &py[r.clone()], &pz[r]], first + start as u32, &mut packed);
            for (t, d) in dst.iter_mut().enumerate() {
                *d = (rule.key([packed.x[t], packed.y[t], packed.z[t]]), packed.pixel[t]);
            }
        }
        k += count;
    }
    k
}

/// For each of the 256 masks of eight lanes, the set lanes in order, then
/// zeros: a permutation that packs the set lanes to the front.
#[cfg(target_arch = "x86_64")]
const PACK: [[u32; 8]; 256] = {
    let mut table = [[0u32; 8]; 256];
    let mut mask = 0;
    while mask < 256 {
        let (mut lane, mut k) = (0, 0);
        while lane < 8 {
            if mask >> lane & 1 == 1 {
                table[mask][k] = lane as u32;
                k += 1;
            }
            lane += 1;
        }
        mask += 1;
    }
    table
};

/// Into the front of `out`, in order, the points (and pixels, from
/// `first`) whose `usable` lane mask is set.
#[inline(always)]
fn pack<const AVX2: bool>(usable: &[u32], [x, y, z]: [&[f32]; 3], first: u32, out: &mut Packed) {
    let m = usable.len();
    let (x, y, z) = (&x[..m], &y[..m], &z[..m]);
    #[cfg(target_arch = "x86_64")]
    let (mut h, done) = if AVX2 { pack_lanes(usable, [x, y, z], first, out) } else { (0, 0) };
    #[cfg(not(target_arch = "x86_64"))]
    let (mut h, done) = (0, 0);
    // Each pixel's values go to the next free place, which only a usable
    // one takes: no branch per pixel (KITTI's sparse disparities alternate).
    for j in done..m {
        (out.x[h], out.y[h], out.z[h], out.pixel[h]) = (x[j], y[j], z[j], first + j as u32);
        h += (usable[j] & 1) as usize;
    }
}

/// [`pack`] eight pixels a step, as far as whole steps go: how many points
/// it packed, and how many pixels it looked at. Only where the CPU has
/// AVX2 (the caller's `AVX2`, from `keys`).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn pack_lanes(usable: &[u32], [x, y, z]: [&[f32]; 3], first: u32, out: &mut Packed) -> (usize, usize) {
    use std::arch::x86_64::*;
    fn lanes(v: &[f32], j: usize) -> &[f32; 8] {
        v[j..j + 8].try_into().expect("eight lanes")
    }
    let m = usable.len().min(x.len()).min(y.len()).min(z.len());
    let (mut h, mut j) = (0, 0);
    while j + 8 <= m {
        let mask = &usable[j..j + 8];
        // SAFETY (what it buys: a scalar loop storing each pixel's four
        // values made a depth camera's frames 1–5 % slower than keying
        // every pixel; eight pixels a step, KITTI's stereo frame gains
        // 4–8 % and the others are unchanged): AVX2 is only asked for when
        // the CPU has it (`keys`); every load reads eight lanes of a slice
        // of eight; every store writes eight places from h ≤ j ≤ m − 8,
        // below the `BLOCK + 8` of `out` (the slices are checked).
        unsafe {
            let bits = _mm256_movemask_ps(_mm256_loadu_ps(mask.as_ptr() as *const f32)) as usize;
            let perm = _mm256_loadu_si256(PACK[bits].as_ptr() as *const __m256i);
            for (v, o) in [(lanes(x, j), &mut out.x), (lanes(y, j), &mut out.y), (lanes(z, j), &mut out.z)] {
                let packed = _mm256_permutevar8x32_ps(_mm256_loadu_ps(v.as_ptr()), perm);
                _mm256_storeu_ps(o[h..h + 8].as_mut_ptr(), packed);
            }
            let pixels = _mm256_add_epi32(_mm256_set1_epi32((first + j as u32) as i32), perm);
            _mm256_storeu_si256(out.pixel[h..h + 8].as_mut_ptr() as *mut __m256i, pixels);
            h += bits.count_ones() as usize;
        }
        j += 8;
    }
    (h, j)
}

/// The fine coordinate of `v`: ⌊v · inv⌋, clamped to ±2^30. Monotone in
/// `v` (a product by a positive constant, a clamp and a floor are), and
/// no libm call: without SSE4.1 `f64::floor` is one, a fifth of the
/// grid's time.
#[inline(always)]
#[allow(clippy::manual_clamp)] // `clamp` keeps a NaN; this must not
pub fn fine_of(v: f64, inv: f64) -> i32 {
    const LIMIT: f64 = (1 << 30) as f64;
    // `max` and `min` drop a NaN operand: t is never NaN.
    let t = (v * inv).max(-LIMIT).min(LIMIT);
    // SAFETY (what it buys: the saturating `as` costs a fifth of the key
    // pass, by instruction count): t is finite and within ±2^30, so the
    // truncation toward zero fits an i32.
    let i: i32 = unsafe { t.to_int_unchecked() };
    // Toward zero, then down for negative non-integers: the floor.
    i - ((i as f64) > t) as i32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The keys of the usable pixels, pixel by pixel.
    fn reference(scanner: bool, rule: &KeyRule, v: [&[f32]; 6], first: u32) -> Vec<(u32, u32)> {
        (0..v[0].len())
            .filter(|&i| {
                let u = |a: usize| [v[a][i], v[a + 1][i], v[a + 2][i]];
                if scanner {
                    usable::<true>(u(0), u(3))
                } else {
                    usable::<false>(u(0), u(3))
                }
            })
            .map(|i| (rule.key([v[3][i], v[4][i], v[5][i]]), first + i as u32))
            .collect()
    }

    /// Packed or not, eight lanes a step or one, every block's usable
    /// pixels get their keys, in order: blocks all usable, none, a few,
    /// most, every one of the 256 masks of eight lanes, and a last block
    /// short of a block and of eight lanes.
    #[test]
    fn keys_are_each_usable_pixels_key_in_order() {
        let mut next = crate::test_rng::uniform(7);
        // After four blocks, every mask of eight lanes once (step s's lane
        // l usable iff bit l of s is set), over eight blocks.
        let masks = 4 * BLOCK;
        let n = masks + 8 * BLOCK + 13;
        let mut v: [Vec<f32>; 6] = Default::default();
        for a in v.iter_mut().take(3) {
            *a = (0..n).map(|_| (next() * 4.0 - 1.0) as f32).collect();
        }
        for (i, z) in v[2].iter_mut().enumerate() {
            let keep = match i / BLOCK {
                0 => next() < 1.0, // all usable
                1 => next() < 0.0, // none
                2 => next() < 0.2, // sparse
                3 => next() < 0.7, // mostly
                _ if i < masks + 8 * BLOCK => ((i - masks) / 8) >> (i % 8) & 1 == 1,
                _ => next() < 0.5, // a short last block
            };
            *z = if keep { 0.5 + z.abs() } else { [f32::NAN, 0.0, -1.0][i % 3] };
        }
        // The predicate's frame: the same points, one not finite.
        for a in 0..3 {
            v[a + 3] = v[a].clone();
        }
        v[4][3 * BLOCK + 5] = f32::INFINITY;
        let rule = KeyRule { inv: 12.0, lo: [-12, -12, -12], shift: 3, sub_shift: 1, dims: [7, 7, 7] };
        for scanner in [false, true] {
            let inputs = Inputs { scanner, cloud: [&v[0], &v[1], &v[2]], pts: [&v[3], &v[4], &v[5]], rotated: false };
            for range in [0..n, 3..n - 2, BLOCK + 5..2 * BLOCK + 9, masks..n] {
                let s = inputs.slices(range.clone());
                let want = reference(scanner, &rule, s, range.start as u32);
                let mut got = vec![(0, 0); range.len()];
                let k = keys(&inputs, &rule, range.clone(), &mut got);
                assert_eq!(&got[..k], &want[..], "scanner {scanner}, range {range:?}");
                let mut portable = vec![(0, 0); range.len()];
                let k = match scanner {
                    true => keys_in::<true, false, false>(&rule, s, range.start as u32, &mut portable),
                    false => keys_in::<false, false, false>(&rule, s, range.start as u32, &mut portable),
                };
                assert_eq!(&portable[..k], &want[..], "portable, scanner {scanner}, range {range:?}");
            }
        }
    }

    /// The rotation with its survey writes `rotate_into`'s values and
    /// surveys them as [`survey`] does, on either path: invalid pixels
    /// (NaN, zero and negative depths), one whose rotation overflows, a
    /// scanner's validity.
    #[test]
    fn the_rotation_pass_surveys_what_it_writes() {
        let mut next = crate::test_rng::uniform(11);
        let n = 3 * BLOCK + 7;
        let mut v: [Vec<f32>; 3] = Default::default();
        for a in v.iter_mut() {
            *a = (0..n).map(|_| (next() * 6.0 - 3.0) as f32).collect();
        }
        for i in 0..n {
            // A run of whole blocks without a valid depth (of the survey's
            // and of the keys' steps), skipped unread.
            if next() < 0.3 || (BLOCK..600).contains(&i) {
                v[2][i] = [f32::NAN, 0.0, -1.0][i % 3];
            }
        }
        (v[0][9], v[1][9], v[2][9]) = (3e38, 3e38, 3e38);
        let r = crate::level::Down::from_pitch_roll(35.0, -10.0).unwrap().rotation();
        for scanner in [false, true] {
            let mut cloud = Cloud::new(n as u32, 1, v[0].clone(), v[1].clone(), v[2].clone()).unwrap();
            if scanner {
                cloud = cloud.into_scanner();
            }
            let mut want = cloud.clone();
            crate::level::rotate_into(&cloud, &r, &mut want).unwrap();
            let inputs = Inputs {
                scanner,
                cloud: [&cloud.x, &cloud.y, &cloud.z],
                pts: [&want.x, &want.y, &want.z],
                rotated: false,
            };
            for range in [0..n, 5..n - 3] {
                // The count and bounds of the usable points, one by one.
                let mut expected = Survey { count: 0, lo: [f32::INFINITY; 3], hi: [f32::NEG_INFINITY; 3] };
                for i in range.clone() {
                    let (c, q) = ([cloud.x[i], cloud.y[i], cloud.z[i]], [want.x[i], want.y[i], want.z[i]]);
                    if is_valid_for(scanner, c[0], c[1], c[2]) && q.iter().all(|v| v.is_finite()) {
                        expected.count += 1;
                        for (a, &v) in q.iter().enumerate() {
                            (expected.lo[a], expected.hi[a]) = (expected.lo[a].min(v), expected.hi[a].max(v));
                        }
                    }
                }
                let surveyed = survey(&inputs, range.clone());
                assert_eq!((surveyed.count, surveyed.lo, surveyed.hi), (expected.count, expected.lo, expected.hi));
                let c = [&cloud.x[range.clone()], &cloud.y[range.clone()], &cloud.z[range.clone()]];
                let mut outs = vec![];
                let mut out = [vec![0.0; range.len()], vec![0.0; range.len()], vec![0.0; range.len()]];
                let [ox, oy, oz] = &mut out;
                let fast = rotate_and_survey(&cloud, &r, range.clone(), [ox, oy, oz]);
                outs.push((fast, out.clone()));
                let [ox, oy, oz] = &mut out;
                let portable = match scanner {
                    true => rotate_and_survey_in::<true>(&r, c, [ox, oy, oz]),
                    false => rotate_and_survey_in::<false>(&r, c, [ox, oy, oz]),
                };
                outs.push((portable, out));
                for (k, (got, out)) in outs.iter().enumerate() {
                    let what = format!("scanner {scanner}, range {range:?}, path {k}");
                    assert_eq!((got.count, got.lo, got.hi), (expected.count, expected.lo, expected.hi), "{what}");
                    for (o, w) in out.iter().zip([&want.x, &want.y, &want.z]) {
                        let bits = |v: &[f32]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                        assert_eq!(bits(o), bits(&w[range.clone()]), "{what}");
                    }
                }
                assert!(expected.count > 0 && (expected.count as usize) < range.len(), "some usable, not all");
                // Its output keyed from itself alone: the same pairs.
                let rule = KeyRule { inv: 8.0, lo: [-60, -60, -60], shift: 3, sub_shift: 1, dims: [16, 16, 16] };
                let want_keys = reference(scanner, &rule, inputs.slices(range.clone()), range.start as u32);
                let rotated = Inputs { rotated: true, ..inputs };
                let mut got = vec![(0, 0); range.len()];
                let k = keys(&rotated, &rule, range.clone(), &mut got);
                assert_eq!(&got[..k], &want_keys[..], "rotated keys, scanner {scanner}, range {range:?}");
                let k =
                    keys_in::<false, false, true>(&rule, inputs.slices(range.clone()), range.start as u32, &mut got);
                assert_eq!(&got[..k], &want_keys[..], "rotated portable keys, scanner {scanner}, range {range:?}");
            }
        }
    }
}
