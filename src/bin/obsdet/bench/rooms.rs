//! Indoor scenes rendered by ray casting: a floor, walls and boxes seen by
//! a pinhole camera at some height, pitched down and rolled. `bench
//! --scaling` renders one fixed room at four sizes; `bench --scenes N`
//! renders N rooms drawn from a seed as Kinect-like depth images (axial
//! noise growing with the square of the depth, millimetre steps, nothing
//! nearer than 0.5 m or beyond 8 m), so the claims are measured on frames
//! nobody tuned for as well as on the shared ones.
use obsdet::io::{depth::Image16, CameraFile};
use obsdet::rng::SplitMix;
use obsdet::Cloud;

/// An axis-aligned box standing on the floor (level frame: y down, the
/// floor at y = 0, the camera above it).
pub struct Block {
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Block {
    /// A box over x0..x1, z0..z1 (metres), `h` high.
    fn standing(x0: f64, x1: f64, z0: f64, z1: f64, h: f64) -> Block {
        Block { lo: [x0, -h, z0], hi: [x1, 0.0, z1] }
    }

    /// Where the ray o + t·d first meets the box, t > 0.
    fn hit(&self, o: [f64; 3], d: [f64; 3]) -> Option<f64> {
        let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
        for k in 0..3 {
            if d[k].abs() < 1e-12 {
                if o[k] < self.lo[k] || o[k] > self.hi[k] {
                    return None;
                }
                continue;
            }
            let (a, c) = ((self.lo[k] - o[k]) / d[k], (self.hi[k] - o[k]) / d[k]);
            t0 = t0.max(a.min(c));
            t1 = t1.min(a.max(c));
        }
        (t0 <= t1 && t0 > 0.0).then_some(t0)
    }
}

/// A room and the camera in it.
pub struct Room {
    /// The camera's height above the floor, metres.
    pub camera_height: f64,
    /// Nose down, degrees.
    pub pitch_deg: f64,
    /// About the optical axis (right side down for > 0), degrees.
    pub roll_deg: f64,
    /// The back wall's distance ahead (level frame z), metres.
    pub wall_z: f64,
    /// Side walls at x = ±this, when there are.
    pub side_x: Option<f64>,
    pub blocks: Vec<Block>,
}

/// Kinect v1's axial noise at depth `z` (Nguyen, Izadi and Lovell 2012):
/// σ = 1.2 mm + 1.9 mm · (z − 0.4 m)².
fn kinect_sigma(z: f64) -> f64 {
    0.0012 + 0.0019 * (z - 0.4).powi(2)
}

/// The range a Kinect returns, metres.
const KINECT_RANGE: (f64, f64) = (0.5, 8.0);

/// The focal length of a generated scene's camera (a Kinect's) and its size.
pub const SCENE_FOCAL: f64 = 525.0;
pub const SCENE_SIZE: (u32, u32) = (640, 480);

impl Room {
    /// `bench --scaling`'s room: a camera 1 m up pitched 15° down, a back
    /// wall at 6 m, four boxes.
    pub fn scaling() -> Room {
        let b = Block::standing;
        Room {
            camera_height: 1.0,
            pitch_deg: 15.0,
            roll_deg: 0.0,
            wall_z: 6.0,
            side_x: None,
            blocks: vec![
                b(-1.2, -0.7, 2.0, 2.5, 0.4),
                b(-0.2, 0.3, 2.8, 3.2, 0.8),
                b(0.8, 1.4, 2.2, 2.6, 0.3),
                b(-2.0, 2.0, 4.8, 5.0, 0.9),
            ],
        }
    }

    /// Room `seed`: a camera 0.4–1.6 m up, pitched 0–35° down and rolled
    /// ±8°, a back wall 4–7 m ahead, side walls (two rooms in three), and
    /// 3–9 boxes from 3 cm (below any preset's H_T) to 1.2 m high.
    pub fn generated(seed: u64) -> Room {
        let mut r = SplitMix::new(seed ^ 0x6f62_7364_6574_0001);
        let wall_z = r.between(4.0, 7.0);
        let side_x = (r.below(3) > 0).then(|| r.between(1.5, 3.5));
        let half = side_x.unwrap_or(3.5);
        let blocks = (0..3 + r.below(7))
            .map(|_| {
                let (w, d) = (r.between(0.15, 1.2), r.between(0.15, 1.0));
                let x0 = r.between(-half, half - w);
                let z0 = r.between(1.0, wall_z - d);
                Block::standing(x0, x0 + w, z0, z0 + d, r.between(0.03, 1.2))
            })
            .collect();
        Room {
            camera_height: r.between(0.4, 1.6),
            pitch_deg: r.between(0.0, 35.0),
            roll_deg: r.between(-8.0, 8.0),
            wall_z,
            side_x,
            blocks,
        }
    }

    /// The depth along the camera's z of pixel (u, v)'s ray, or infinity.
    fn depth(&self, ray: [f64; 3]) -> f64 {
        let (sp, cp) = self.pitch_deg.to_radians().sin_cos();
        let (sr, cr) = self.roll_deg.to_radians().sin_cos();
        // Camera → level: the roll about z, then the pitch about x (the
        // camera looks down). A ray's camera z is 1: t is its depth.
        let r = [cr * ray[0] - sr * ray[1], sr * ray[0] + cr * ray[1], ray[2]];
        let d = [r[0], cp * r[1] + sp * r[2], -sp * r[1] + cp * r[2]];
        let origin = [0.0, -self.camera_height, 0.0];
        let mut t = f64::INFINITY;
        if d[1] > 1e-9 {
            t = self.camera_height / d[1]; // the floor, y = 0
        }
        if d[2] > 1e-9 {
            t = t.min((self.wall_z - origin[2]) / d[2]);
        }
        if let Some(side) = self.side_x {
            if d[0].abs() > 1e-9 {
                t = t.min(side / d[0].abs());
            }
        }
        for b in &self.blocks {
            if let Some(tb) = b.hit(origin, d) {
                t = t.min(tb);
            }
        }
        t
    }

    /// The principal point of a `width × height` render: the image's middle.
    fn centre(width: u32, height: u32) -> (f64, f64) {
        ((width as f64 - 1.0) / 2.0, (height as f64 - 1.0) / 2.0)
    }

    fn ray(width: u32, height: u32, f: f64, u: u32, v: u32) -> [f64; 3] {
        let (cx, cy) = Self::centre(width, height);
        [(u as f64 - cx) / f, (v as f64 - cy) / f, 1.0]
    }

    /// Camera-frame points (x right, y down, z forward), depth quantized
    /// to millimetres, nothing beyond 8 m; no noise.
    pub fn cloud(&self, width: u32, height: u32, f: f64) -> Cloud {
        let n = (width * height) as usize;
        let (mut x, mut y, mut z) = (vec![f32::NAN; n], vec![f32::NAN; n], vec![f32::NAN; n]);
        for v in 0..height {
            for u in 0..width {
                let ray = Self::ray(width, height, f, u, v);
                let depth = (self.depth(ray) * 1000.0).round() / 1000.0;
                if depth.is_finite() && depth < KINECT_RANGE.1 {
                    let i = (v * width + u) as usize;
                    (x[i], y[i], z[i]) = ((ray[0] * depth) as f32, (ray[1] * depth) as f32, depth as f32);
                }
            }
        }
        Cloud::new(width, height, x, y, z).expect("a rendered cloud is well formed")
    }

    /// A Kinect-like depth image (millimetres, 0 where nothing returns)
    /// of the room at [`SCENE_SIZE`], its noise drawn from `seed`, and its
    /// camera.
    pub fn kinect_image(&self, seed: u64) -> (Image16, CameraFile) {
        let ((width, height), f) = (SCENE_SIZE, SCENE_FOCAL);
        let mut r = SplitMix::new(seed ^ 0x6e6f_6973_6500_0002);
        let mut data = vec![0u16; (width * height) as usize];
        for v in 0..height {
            for u in 0..width {
                let z = self.depth(Self::ray(width, height, f, u, v));
                // Millimetres first, the range on them: every value kept is
                // 500 to 7999 (a miss, infinite, is NaN or infinite here).
                let mm = ((z + kinect_sigma(z) * r.normal()) * 1000.0).round();
                if (KINECT_RANGE.0 * 1000.0..KINECT_RANGE.1 * 1000.0).contains(&mm) {
                    data[(v * width + u) as usize] = mm as u16;
                }
            }
        }
        let (cx, cy) = Self::centre(width, height);
        let camera =
            CameraFile { fx: f, fy: f, cx, cy, depth_scale: 1000.0, baseline: None, size: Some([width, height]) };
        (Image16 { width, height, data }, camera)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rooms differ by seed and repeat for one; each is inside its walls
    /// and the camera sees mostly valid, in-range depth.
    #[test]
    fn generated_rooms_are_seeded_and_sane() {
        let a = Room::generated(1);
        assert_eq!(a.kinect_image(1).0.data, Room::generated(1).kinect_image(1).0.data);
        assert_ne!(a.kinect_image(1).0.data, Room::generated(2).kinect_image(2).0.data);
        // The same room with another noise: other values, the same picture.
        let (n1, n2) = (a.kinect_image(1).0, a.kinect_image(7).0);
        let differ = n1.data.iter().zip(&n2.data).filter(|(p, q)| p != q).count();
        assert!(differ > n1.data.len() / 4, "{differ}");
        for seed in 0..12 {
            let room = Room::generated(seed);
            assert!((3..=9).contains(&room.blocks.len()));
            assert!((0.0..=35.0).contains(&room.pitch_deg) && room.roll_deg.abs() <= 8.0);
            let (image, camera) = room.kinect_image(seed);
            assert_eq!((image.width, image.height), SCENE_SIZE);
            assert_eq!(camera.size, Some([640, 480]));
            let valid = image.data.iter().filter(|&&d| d > 0).count();
            assert!(valid > image.data.len() / 2, "room {seed}: {valid} valid");
            assert!(image.data.iter().all(|&d| d == 0 || (500..8000).contains(&d)));
        }
    }

    /// The noise grows with the depth as the model says: on a flat wall
    /// straight ahead (no pitch), the spread about the wall's depth.
    #[test]
    fn the_noise_follows_the_kinect_model() {
        for wall in [1.0, 3.0] {
            let room =
                Room { camera_height: 0.5, pitch_deg: 0.0, roll_deg: 0.0, wall_z: wall, side_x: None, blocks: vec![] };
            let (image, _) = room.kinect_image(5);
            // The image's middle row sees the wall; its depth along z is `wall`.
            let row = &image.data[240 * 640..241 * 640];
            let errors: Vec<f64> = row.iter().map(|&d| d as f64 / 1000.0 - wall).collect();
            let sd = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
            let want = kinect_sigma(wall);
            // mm steps add 0.29 mm of spread; 640 draws: a few per cent.
            let expect = (want * want + 0.001f64.powi(2) / 12.0).sqrt();
            assert!((sd / expect - 1.0).abs() < 0.15, "wall {wall}: sd {sd}, model {expect}");
        }
    }
}
