//! The per-pixel passes of the grid build: which pixels are usable, their
//! bounds, and each one's key (cell, then sub-cube). Branch-free loops over
//! plain slices, compiled twice: for any x86-64 and, chosen at run time,
//! for AVX2, where they run four or eight pixels a step (`floor` is then
//! one instruction; on the base x86-64 it is a libm call).
use crate::cloud::is_valid_for;
use crate::cpu::lanes::has_avx2;
use crate::threshold::{of_ordered, ordered};

/// `NONE` marks a pixel that is not in the grid (keys are below 2^28).
pub const NONE: u32 = u32::MAX;

/// The coordinates a build reads: the cloud (validity) and the
/// predicate's frame (`pts`: the cloud itself, or its rotation).
#[derive(Clone, Copy)]
pub struct Inputs<'a> {
    pub scanner: bool,
    pub cloud: [&'a [f32]; 3],
    pub pts: [&'a [f32]; 3],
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
    fn key(&self, p: [f32; 3]) -> u32 {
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
    let (mut count, mut lo, mut hi) = (0u32, [i32::MAX; 3], [i32::MIN; 3]);
    let n = v[0].len();
    let [cx, cy, cz, px, py, pz] = [&v[0][..n], &v[1][..n], &v[2][..n], &v[3][..n], &v[4][..n], &v[5][..n]];
    for i in 0..n {
        let p = [px[i], py[i], pz[i]];
        let u = usable::<SCANNER>([cx[i], cy[i], cz[i]], p);
        count += u as u32;
        for a in 0..3 {
            let o = ordered(p[a]);
            lo[a] = if u { lo[a].min(o) } else { lo[a] };
            hi[a] = if u { hi[a].max(o) } else { hi[a] };
        }
    }
    match count {
        0 => Survey { count, lo: [f32::INFINITY; 3], hi: [f32::NEG_INFINITY; 3] },
        _ => Survey {
            count,
            lo: [of_ordered(lo[0]), of_ordered(lo[1]), of_ordered(lo[2])],
            hi: [of_ordered(hi[0]), of_ordered(hi[1]), of_ordered(hi[2])],
        },
    }
}

/// Into `out` (one per pixel of `range`), each pixel's key, or [`NONE`].
pub fn keys(inputs: &Inputs, rule: &KeyRule, range: std::ops::Range<usize>, out: &mut [u32]) {
    let v = inputs.slices(range);
    #[cfg(target_arch = "x86_64")]
    if has_avx2() {
        // SAFETY: the CPU was just checked to support AVX2.
        return unsafe { keys_avx2(inputs.scanner, rule, v, out) };
    }
    match inputs.scanner {
        true => keys_in::<true>(rule, v, out),
        false => keys_in::<false>(rule, v, out),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn keys_avx2(scanner: bool, rule: &KeyRule, v: [&[f32]; 6], out: &mut [u32]) {
    match scanner {
        true => keys_in::<true>(rule, v, out),
        false => keys_in::<false>(rule, v, out),
    }
}

#[inline(always)]
fn keys_in<const SCANNER: bool>(rule: &KeyRule, v: [&[f32]; 6], out: &mut [u32]) {
    let n = out.len();
    let [cx, cy, cz, px, py, pz] = [&v[0][..n], &v[1][..n], &v[2][..n], &v[3][..n], &v[4][..n], &v[5][..n]];
    for i in 0..n {
        let p = [px[i], py[i], pz[i]];
        // A non-finite coordinate gives some key, thrown away here.
        let key = rule.key(p);
        out[i] = if usable::<SCANNER>([cx[i], cy[i], cz[i]], p) { key } else { NONE };
    }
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
