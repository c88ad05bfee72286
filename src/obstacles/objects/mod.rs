//! Objects: obstacle pixels grouped into connected components on the range
//! image. Two 8-neighbouring obstacle pixels join when their points are
//! closer than `gap_m + gap_per_m · z` (z the larger of their camera-frame
//! depths: the spacing of a range image's points grows with depth, and so
//! does its noise). An unorganized cloud has no neighbours in an image:
//! any two of its obstacle points join under the same rule, with a
//! scanner's range for z. Labels are deterministic: each component's root
//! is its first pixel in raster (input) order, and ids count components in
//! that order.
mod join;
mod space;
mod stats;

use super::{Pts, Scene};
use crate::error::Result;
use join::{find, Join, Rows, NONE};
use rayon::prelude::*;
use space::{link_in_space, Space};
use stats::{resolve, Acc};

/// How obstacle pixels join into objects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectOptions {
    /// The join distance at depth 0, metres.
    pub gap_m: f64,
    /// Its growth with depth, metres per metre.
    pub gap_per_m: f64,
    /// Components with fewer obstacle points are specks, not objects.
    pub min_points: usize,
}

impl Default for ObjectOptions {
    /// 3 cm + 3 cm per metre of depth (6 cm at 1 m, 12 cm at 3 m: several
    /// times a Kinect's point spacing and noise there, and less than the
    /// gaps between the objects of the shared frames); 50 points.
    fn default() -> Self {
        ObjectOptions { gap_m: 0.03, gap_per_m: 0.03, min_points: 50 }
    }
}

/// One object, in the scene's frame (metres).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Object {
    /// Label, 1-based, deterministic for a given mask.
    pub id: u32,
    /// Obstacle points of the object, its foot's halo included.
    pub points: usize,
    /// Mean, and axis-aligned bounds, of the object's own points: with a
    /// known floor, the points within H_T of it (the halo the definition
    /// marks around an object's foot) are left out, so the box is the
    /// physical object.
    pub centroid: [f64; 3],
    /// Lowest corner of its axis-aligned box.
    pub min: [f64; 3],
    /// Highest corner of its axis-aligned box.
    pub max: [f64; 3],
    /// Top above the floor, when the floor is known.
    pub height_m: Option<f64>,
    /// The nearest point's horizontal distance from the camera (x, z).
    pub distance_m: f64,
    /// [u0, v0, u1, v1], inclusive, over all its pixels.
    pub pixel_box: [u32; 4],
}

/// Buffers kept between frames.
#[derive(Default)]
pub struct Buffers {
    parent: Vec<u32>,
    /// Each pixel's object id, 0 for none.
    pub labels: Vec<u32>,
    acc: Vec<Acc>,
    ids: Vec<u32>,
    /// Unorganized clouds: the search in space.
    space: Space,
    /// Each row stripe's buffers.
    stripes: Vec<Stripe>,
    /// The rows of the joins across stripes.
    across: Rows,
    /// Each stripe's local components: the first's index in `comp`, and
    /// each one's component.
    first: Vec<u32>,
    comp: Vec<u32>,
}

/// Rows per stripe of the organized passes: fixed (not a thread count),
/// so the statistics' sums run in the same order on any machine.
const STRIPE_ROWS: usize = 16;

/// A stripe's buffers: its link rows, its local components' statistics
/// (in the order of their roots), roots and object ids.
#[derive(Default)]
pub(crate) struct Stripe {
    rows: Rows,
    /// Its runs (first pixel, length), in raster order.
    runs: Vec<(u32, u32)>,
    acc: Vec<Acc>,
    roots: Vec<u32>,
    /// The object id of each local component, after 0 for none.
    ids: Vec<u32>,
}

/// `pts`: every pixel's point in the scene's frame.
pub(crate) fn objects(s: &Scene, pts: Pts, o: &ObjectOptions, b: &mut Buffers) -> Result<Vec<Object>> {
    for (name, v) in [("gap", o.gap_m), ("gap per metre", o.gap_per_m)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(crate::Error::param("objects", format!("{name} {v} must be a finite number ≥ 0")));
        }
    }
    let (w, h) = (s.cloud.width() as usize, s.cloud.height() as usize);
    let n = s.cloud.len();
    let mask = &s.mask.data[..n];
    for v in [&mut b.parent, &mut b.labels] {
        v.truncate(n);
        v.resize(n, 0);
    }
    let (g0, g1) = (o.gap_m as f32, o.gap_per_m as f32);
    let cz = &s.cloud.z[..n];
    // Stripes of rows (the whole cloud when unorganized).
    let rows = if s.cloud.is_organized() { STRIPE_ROWS } else { h.max(1) };
    let stripe = (rows * w).max(1);
    let stripes = n.div_ceil(stripe);
    b.stripes.resize_with(stripes.max(1), Stripe::default);
    let (parent, labels) = (&mut b.parent[..n], &mut b.labels[..n]);
    if s.cloud.is_organized() {
        // Each stripe in parallel: its pixels start unlinked, join their
        // already visited neighbours inside it, and are resolved. Then each
        // stripe's first row joins the row above it. Links only go to
        // earlier pixels and unions keep the smaller root, so the
        // components and roots are those of one raster pass.
        let join = Join { pts, cz, g0, g1, w };
        parent.par_chunks_mut(stripe).zip(labels.par_chunks_mut(stripe)).zip(&mut b.stripes).enumerate().for_each(
            |(k, ((part, labels), st))| {
                part.fill(NONE);
                let (v0, base) = (k * rows, k * stripe);
                st.runs.clear();
                for v in v0..(v0 + rows).min(h) {
                    join.row(mask, part, base, v, v > v0, st);
                }
                resolve(s, &pts, part, labels, base, w, st);
            },
        );
        for v in (rows..h).step_by(rows) {
            join.across(parent, v, &mut b.across);
        }
    } else {
        parent.fill(NONE);
        link_in_space(s, pts, (g0, g1), &mut b.space, parent);
        // Each point a run of its own.
        let st = &mut b.stripes[0];
        st.runs.clear();
        st.runs.extend((0..n).filter(|&i| parent[i] != NONE).map(|i| (i as u32, 1)));
        resolve(s, &pts, parent, labels, 0, w, st);
    }
    // The components, numbered by their roots in raster order: the stripes'
    // local components in order, each either a root of its own (a new
    // component) or part of an earlier one, whose statistics it joins.
    b.acc.clear();
    b.comp.clear();
    b.first.clear();
    for st in &b.stripes[..stripes] {
        b.first.push(b.comp.len() as u32);
        for (a, &r) in st.acc.iter().zip(&st.roots) {
            let g = find(parent, r);
            let c = if g == r {
                b.acc.push(*a);
                b.acc.len() as u32 - 1
            } else {
                // An earlier local root: its stripe's component was numbered.
                let k = g as usize / stripe;
                let c = b.comp[(b.first[k] + labels[g as usize] - 1) as usize];
                b.acc[c as usize].merge(a);
                c
            };
            b.comp.push(c);
        }
    }
    for a in b.acc.iter_mut() {
        a.nearest = a.nearest.sqrt();
    }
    // Objects: enough points and a physical body (a component of halo
    // alone is marked floor, not a thing).
    b.ids.clear();
    b.ids.resize(b.acc.len(), 0);
    let ids = &mut b.ids;
    let mut out = vec![];
    for (k, a) in b.acc.iter().enumerate() {
        if a.points < o.min_points || a.body == 0 {
            continue;
        }
        let id = out.len() as u32 + 1;
        ids[k] = id;
        let mean = a.sum.map(|v| v / a.body as f64);
        out.push(Object {
            id,
            points: a.points,
            centroid: mean,
            min: a.min.map(f64::from),
            max: a.max.map(f64::from),
            height_m: s.floor_y.map(|f| f - a.min[1] as f64),
            distance_m: a.nearest,
            pixel_box: a.pixel_box,
        });
    }
    // Each run's pixels get its object's id (0: none), through its
    // stripe's table from the local number its first pixel holds.
    let (ids, comp, first) = (&b.ids, &b.comp, &b.first);
    b.labels[..n].par_chunks_mut(stripe).zip(&mut b.stripes).enumerate().for_each(|(k, (labels, st))| {
        st.ids.clear();
        st.ids.push(0);
        st.ids.extend((0..st.roots.len()).map(|l| ids[comp[first[k] as usize + l] as usize]));
        let (table, base) = (&st.ids[..], k * stripe);
        // The runs in raster order, and 0 between them: every label
        // written once (the stripes' passes cleared none).
        let mut at = 0;
        for &(i0, len) in &st.runs {
            let i0 = i0 as usize - base;
            let id = table[labels[i0] as usize];
            labels[at..i0].fill(0);
            labels[i0..i0 + len as usize].fill(id);
            at = i0 + len as usize;
        }
        labels[at..].fill(0);
    });
    Ok(out)
}
