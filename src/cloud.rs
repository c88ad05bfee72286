//! The organized point cloud every backend takes: structure of arrays,
//! row-major, camera frame (x right, y down, z forward), metres.
use crate::error::{Error, Result};
use nalgebra::{Matrix3, Vector3};

#[derive(Clone, Debug, PartialEq)]
/// Points in struct-of-arrays form, row-major: an organized W × H range image, or an unorganized list (height 1).
pub struct Cloud {
    width: u32,
    height: u32,
    /// False for PCD files with HEIGHT 1 (PCL's unorganized convention):
    /// then neighbourhoods in the image mean nothing.
    organized: bool,
    /// A scanner that sees all around (a spinning LiDAR): a point is valid
    /// by its range, not by z > 0 (docs/method.md, "Scanners that see all around").
    scanner: bool,
    /// x of every point, metres.
    pub x: Vec<f32>,
    /// y of every point, metres.
    pub y: Vec<f32>,
    /// z of every point, metres.
    pub z: Vec<f32>,
}

/// Valid iff x, y, z are finite and z > 0 (docs/method.md, input). `&`,
/// not `&&`: every pass over the pixels asks this, and without a branch
/// those passes vectorize.
#[inline(always)]
pub fn is_valid_point(x: f32, y: f32, z: f32) -> bool {
    x.is_finite() & y.is_finite() & z.is_finite() & (z > 0.0)
}

/// Whether, by [`is_valid_point`], no point with these depths is valid
/// whatever its x and y: no z is positive. A pass over a camera's pixels
/// skips such a block before reading its x and y (a stereo frame's holes
/// and sky are most of KITTI's pixels).
#[inline(always)]
pub fn no_valid_depth(z: &[f32]) -> bool {
    !z.iter().fold(false, |any, &z| any | (z > 0.0))
}

/// A scanner's rule: finite and `(x·x + y·y) + z·z > 0` (f32, this order).
#[inline(always)]
pub fn is_valid_range_point(x: f32, y: f32, z: f32) -> bool {
    x.is_finite() & y.is_finite() & z.is_finite() & ((x * x + y * y) + z * z > 0.0)
}

/// The validity rule of a sensor model: `scanner` by range, else z > 0.
#[inline(always)]
pub fn is_valid_for(scanner: bool, x: f32, y: f32, z: f32) -> bool {
    if scanner {
        is_valid_range_point(x, y, z)
    } else {
        is_valid_point(x, y, z)
    }
}

impl Cloud {
    /// An organized `width × height` cloud from three arrays.
    pub fn new(width: u32, height: u32, x: Vec<f32>, y: Vec<f32>, z: Vec<f32>) -> Result<Self> {
        let n = pixel_count(width, height)?;
        for (name, len) in [("x", x.len()), ("y", y.len()), ("z", z.len())] {
            if len != n {
                return Err(Error::format(
                    "cloud",
                    format!("{name} has {len} values, a {width}×{height} cloud needs {n}"),
                ));
            }
        }
        Ok(Cloud { width, height, organized: true, scanner: false, x, y, z })
    }

    /// No points: what an empty, unorganized PCD holds (its `WIDTH 0`).
    pub fn empty() -> Self {
        Cloud { width: 0, height: 1, organized: false, scanner: false, x: vec![], y: vec![], z: vec![] }
    }

    /// A cloud of the same size as one already checked.
    pub(crate) fn new_unchecked(width: u32, height: u32, x: Vec<f32>, y: Vec<f32>, z: Vec<f32>) -> Self {
        Cloud { width, height, organized: true, scanner: false, x, y, z }
    }

    /// The same points, marked as unorganized (no image neighbourhoods).
    pub fn into_unorganized(mut self) -> Self {
        self.organized = false;
        self
    }

    /// The same points from a scanner that sees all around: valid by range.
    pub fn into_scanner(mut self) -> Self {
        self.scanner = true;
        self
    }

    /// Whether validity is by range (a scanner) rather than z > 0.
    pub fn is_scanner(&self) -> bool {
        self.scanner
    }

    /// Columns (points, when unorganized).
    pub fn width(&self) -> u32 {
        self.width
    }
    /// Rows.
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Points, valid or not.
    pub fn len(&self) -> usize {
        self.z.len()
    }
    /// Whether it holds no point.
    pub fn is_empty(&self) -> bool {
        self.z.is_empty()
    }
    /// Whether image neighbourhoods mean something (not a HEIGHT 1 PCD).
    pub fn is_organized(&self) -> bool {
        self.organized
    }

    #[inline(always)]
    /// Point `i` as [x, y, z].
    pub fn point(&self, i: usize) -> [f32; 3] {
        [self.x[i], self.y[i], self.z[i]]
    }

    #[inline(always)]
    /// Whether point `i` is valid (docs/method.md: finite, and z > 0 or in range for scanners).
    pub fn is_valid(&self, i: usize) -> bool {
        is_valid_for(self.scanner, self.x[i], self.y[i], self.z[i])
    }

    /// How many points are valid.
    pub fn valid_count(&self) -> usize {
        // Every detection reports it: in parallel chunks, each a plain
        // slice loop without a branch (a sum of 0/1), which vectorizes.
        use rayon::prelude::*;
        const CHUNK: usize = 1 << 15;
        let n = self.len();
        let (xs, ys, zs) = (&self.x[..n], &self.y[..n], &self.z[..n]);
        let count = |x: &[f32], y: &[f32], z: &[f32]| -> usize {
            let m = x.len().min(y.len()).min(z.len());
            let (x, y, z) = (&x[..m], &y[..m], &z[..m]);
            let mut c = 0;
            for i in 0..m {
                c += is_valid_for(self.scanner, x[i], y[i], z[i]) as usize;
            }
            c
        };
        xs.par_chunks(CHUNK).zip(ys.par_chunks(CHUNK)).zip(zs.par_chunks(CHUNK)).map(|((x, y), z)| count(x, y, z)).sum()
    }

    /// Every `factor`-th pixel of every `factor`-th row: the same scene at
    /// a lower resolution (use a focal length divided by `factor` with it).
    pub fn decimated(&self, factor: u32) -> Result<Cloud> {
        if factor == 0 {
            return Err(Error::param("factor", "decimation factor must be ≥ 1"));
        }
        let (w, h) = (self.width / factor, self.height / factor);
        let pick = |v: &[f32]| -> Vec<f32> {
            (0..h as usize)
                .flat_map(|r| {
                    (0..w as usize).map(move |c| v[r * factor as usize * self.width as usize + c * factor as usize])
                })
                .collect()
        };
        let cloud = Cloud::new(w, h, pick(&self.x), pick(&self.y), pick(&self.z))?;
        Ok(Cloud { organized: self.organized, scanner: self.scanner, ..cloud })
    }

    /// Back-projects a depth image (metres; 0, negative or non-finite =
    /// invalid) through a pinhole camera.
    pub fn from_depth(width: u32, height: u32, depth_m: &[f32], camera: &Pinhole) -> Result<Self> {
        let n = pixel_count(width, height)?;
        let nan = || try_filled(n, f32::NAN, "cloud");
        let mut cloud = Cloud::new(width, height, nan()?, nan()?, nan()?)?;
        cloud.fill_from_depth(depth_m, camera)?;
        Ok(cloud)
    }

    /// [`Cloud::from_depth`] into this cloud's buffers (same size), so a
    /// stream of frames allocates nothing.
    pub fn fill_from_depth(&mut self, depth_m: &[f32], camera: &Pinhole) -> Result<()> {
        let (width, height) = (self.width, self.height);
        if depth_m.len() != self.len() {
            return Err(Error::format("depth", format!("{} values for a {width}×{height} image", depth_m.len())));
        }
        self.organized = true;
        for (i, &d) in depth_m.iter().enumerate() {
            if d.is_finite() && d > 0.0 {
                let p = camera.unproject((i % width as usize) as f64, (i / width as usize) as f64, d as f64);
                (self.x[i], self.y[i], self.z[i]) = (p.x as f32, p.y as f32, d);
            } else {
                (self.x[i], self.y[i], self.z[i]) = (f32::NAN, f32::NAN, f32::NAN);
            }
        }
        Ok(())
    }
}

/// The largest frame obsdet takes, in points (8192 × 8192; its cloud
/// alone is 768 MiB): readers, the Rust API and the C API refuse larger
/// sizes before allocating anything.
pub const MAX_PIXELS: usize = 1 << 26;

/// `width × height`, refusing empty sizes and sizes beyond [`MAX_PIXELS`].
pub fn pixel_count(width: u32, height: u32) -> Result<usize> {
    if width == 0 || height == 0 {
        return Err(Error::format("image", format!("size {width}×{height} is empty")));
    }
    let n = width as usize * height as usize; // u32 × u32 fits in a 64-bit usize
    if n > MAX_PIXELS {
        return Err(Error::format(
            "image",
            format!("size {width}×{height} = {n} points is more than obsdet takes ({MAX_PIXELS})"),
        ));
    }
    Ok(n)
}

/// `n` copies of `value`, or an error instead of aborting when memory is
/// short (sizes that come from input).
pub fn try_filled<T: Clone>(n: usize, value: T, what: &str) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| Error::format(what, format!("cannot allocate {n} values: out of memory")))?;
    v.resize(n, value);
    Ok(v)
}

/// The pinhole camera: intrinsic matrix K = [fx 0 cx; 0 fy cy; 0 0 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    k: Matrix3<f64>,
}

impl Pinhole {
    /// A pinhole camera; every value finite, focal lengths positive.
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64) -> Result<Self> {
        for (name, v) in [("fx", fx), ("fy", fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::param(name, format!("{v} px must be a finite number > 0")));
            }
        }
        for (name, v) in [("cx", cx), ("cy", cy)] {
            if !v.is_finite() {
                return Err(Error::param(name, format!("{v} px is not a finite number")));
            }
        }
        Ok(Pinhole { k: Matrix3::new(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0) })
    }

    /// Focal length along x, pixels.
    pub fn fx(&self) -> f64 {
        self.k[(0, 0)]
    }
    /// Focal length along y, pixels.
    pub fn fy(&self) -> f64 {
        self.k[(1, 1)]
    }
    /// Principal point column, pixels.
    pub fn cx(&self) -> f64 {
        self.k[(0, 2)]
    }
    /// Principal point row, pixels.
    pub fn cy(&self) -> f64 {
        self.k[(1, 2)]
    }

    /// The 3-D point at pixel (u, v) with depth z: `z · K⁻¹ (u, v, 1)`,
    /// i.e. x = (u − cx) z / fx, y = (v − cy) z / fy.
    pub fn unproject(&self, u: f64, v: f64, z: f64) -> Vector3<f64> {
        Vector3::new((u - self.cx()) * z / self.fx(), (v - self.cy()) * z / self.fy(), z)
    }

    /// The pixel of a camera-frame point (z > 0).
    pub fn project(&self, p: &Vector3<f64>) -> (f64, f64) {
        let h = self.k * p;
        (h.x / h.z, h.y / h.z)
    }
}
