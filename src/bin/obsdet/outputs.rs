//! detect's robot outputs: objects (`--objects`, `--labels`, the overlay
//! coloured per object), the laser scan (`--scan`, with a polar picture
//! beside it), the occupancy grid (`--grid`, map_server YAML + PGM) and
//! the split clouds (`--points`, `--ground`).
use clap::Args;
use obsdet::obstacles::{Extractor, GridOptions, ObjectOptions, Obstacles, Options, Scan, ScanOptions, Scene};
use obsdet::render::Rgb;
use obsdet::{io, Cloud, Detection, Error, Params, Result};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

#[derive(Args, Debug, Clone, Default)]
pub struct ObstacleArgs {
    /// Write the objects as JSON: {"frame": "level"|"camera", "objects": [{id,
    /// points, centroid, min, max, height_m, distance_m, pixel_box}]}.
    #[arg(long, value_name = "FILE.json")]
    pub objects: Option<PathBuf>,
    /// Write the objects' 16-bit label image (0 = none, else the object id).
    #[arg(long, value_name = "FILE.png")]
    pub labels: Option<PathBuf>,
    /// Objects with fewer obstacle points are dropped as specks.
    #[arg(long, value_name = "N", default_value_t = ObjectOptions::default().min_points)]
    pub min_points: usize,
    /// Write a laser scan (ROS LaserScan fields) as JSON, and a polar
    /// picture of it beside it (same stem, .png).
    #[arg(long, value_name = "FILE.json")]
    pub scan: Option<PathBuf>,
    /// Heights above the floor the scan counts, metres (default H_T,2).
    #[arg(long, value_name = "LO,HI", value_parser = parse_pair, allow_hyphen_values = true)]
    pub scan_band: Option<(f64, f64)>,
    /// The scan's angle increment, degrees.
    #[arg(long, value_name = "DEG", default_value_t = ScanOptions::default().increment_deg)]
    pub scan_resolution: f64,
    /// Write an occupancy grid as map_server loads it: FILE.yaml and
    /// FILE.pgm beside it.
    #[arg(long, value_name = "FILE.yaml")]
    pub grid: Option<PathBuf>,
    /// The grid's cell side, metres.
    #[arg(long, value_name = "M", default_value_t = GridOptions::default().resolution)]
    pub grid_resolution: f64,
    /// Write the valid points that are not obstacles (PCD), in the frame
    /// of --points-frame.
    #[arg(long, value_name = "FILE.pcd")]
    pub ground: Option<PathBuf>,
    /// The camera's height above the floor, metres, for a given
    /// orientation (--down, --pitch, --accel): the floor of heights, scan
    /// band and halo. `--level auto` measures it.
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub camera_height: Option<f64>,
}

fn parse_pair(s: &str) -> std::result::Result<(f64, f64), String> {
    crate::args::parse_numbers::<2>(s).map(|[lo, hi]| (lo, hi))
}

/// What the flags ask for, from one detection (`level_cloud`: the
/// detector's level-frame points of it, when it has them).
pub fn extract(
    a: &ObstacleArgs,
    cloud: &Cloud,
    level_cloud: Option<&Cloud>,
    d: &Detection,
    params: &Params,
    x: &mut Extractor,
    scan_for_bag: bool,
) -> Result<Obstacles> {
    let options = Options {
        objects: (a.objects.is_some() || a.labels.is_some())
            .then_some(ObjectOptions { min_points: a.min_points, ..ObjectOptions::default() }),
        scan: (a.scan.is_some() || scan_for_bag).then(|| ScanOptions {
            band: a.scan_band,
            increment_deg: a.scan_resolution,
            ..ScanOptions::default()
        }),
        grid: a.grid.as_ref().map(|_| GridOptions { resolution: a.grid_resolution, ..GridOptions::default() }),
    };
    if options.objects.is_none() && options.scan.is_none() && options.grid.is_none() {
        return Ok(Obstacles::default());
    }
    let scene = Scene::new(cloud, d, params.ht, a.camera_height)?.with_level_cloud(level_cloud)?;
    x.extract(&scene, &options)
}

/// Writes the objects, labels, scan and grid asked for; `path` expands a
/// template for this frame.
pub fn write(
    a: &ObstacleArgs,
    input: &str,
    found: &Obstacles,
    x: &Extractor,
    path: &dyn Fn(&Path) -> PathBuf,
) -> Result<()> {
    if let (Some(t), Some(objects)) = (&a.objects, &found.objects) {
        let frame = found.frame();
        let json = serde_json::json!({"input": input, "frame": frame, "objects": objects});
        let text = serde_json::to_string_pretty(&json).expect("objects serialize") + "\n";
        io::atomic::write(&path(t), text.as_bytes())?;
    }
    if let (Some(t), Some(objects)) = (&a.labels, &found.objects) {
        if objects.len() > u16::MAX as usize {
            return Err(Error::Unsupported(format!("{} objects do not fit a 16-bit label image", objects.len())));
        }
        let (w, h) = found.size.unwrap_or((0, 0));
        let data = x.labels().iter().map(|&l| l as u16).collect();
        io::png::write_u16(&path(t), &io::depth::Image16 { width: w, height: h, data })?;
    }
    if let (Some(t), Some(scan)) = (&a.scan, &found.scan) {
        let text = serde_json::to_string_pretty(scan).expect("a scan serializes") + "\n";
        io::atomic::write(&path(t), text.as_bytes())?;
        io::png::write_rgb(&path(t).with_extension("png"), &polar(scan))?;
    }
    if let (Some(t), Some(grid)) = (&a.grid, &found.grid) {
        io::map::write(&path(t), grid)?;
    }
    Ok(())
}

/// Points of `cloud` picked by `keep`, in the camera frame or (`level`) the
/// detection's level frame with its rotation as the PCD VIEWPOINT.
pub fn write_points(path: &Path, c: &Cloud, d: &Detection, level: bool, keep: impl Fn(usize) -> bool) -> Result<()> {
    let r = &d.level.rotation;
    let points: Vec<[f32; 3]> =
        (0..c.len()).filter(|&i| keep(i)).map(|i| if level { r.apply(c.point(i)) } else { c.point(i) }).collect();
    let pick = |a: usize| points.iter().map(|p| p[a]).collect::<Vec<_>>();
    let (x, y, z) = (pick(0), pick(1), pick(2));
    // The sensor's pose in the points' frame: the rotation for level points.
    let viewpoint = match level {
        true => {
            let [w, qx, qy, qz] = r.quaternion();
            [0.0, 0.0, 0.0, w, qx, qy, qz]
        }
        false => io::pcd::IDENTITY_VIEWPOINT,
    };
    io::pcd::write_viewpoint(path, points.len() as u32, 1, [&x, &y, &z], io::pcd::Encoding::Binary, &viewpoint)
}

/// A colour per object id (golden-angle hues), the same id the same colour.
pub fn object_colour(id: u32) -> [u8; 3] {
    let hue = (id as f64 * 137.508) % 360.0;
    let (s, v) = (0.85, 0.95);
    let c = v * s;
    let x = c * (1.0 - ((hue / 60.0) % 2.0 - 1.0).abs());
    let (r, g, b) = match (hue / 60.0) as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|t| ((t + m) * 255.0) as u8)
}

/// The overlay with each object in its colour and its id at its box.
pub fn object_overlay(base: &Rgb, labels: &[u32], objects: &[obsdet::obstacles::Object]) -> Result<Rgb> {
    let mut out = base.paint_labels(labels, object_colour)?;
    if crate::bench::plots::font().is_ok() {
        let (w, h) = (out.width, out.height);
        let root = BitMapBackend::with_buffer(&mut out.data, (w, h)).into_drawing_area();
        for o in objects {
            let [u0, v0, ..] = o.pixel_box;
            let style = ("sans-serif", 14).into_font().color(&WHITE);
            let _ = root.draw(&Text::new(o.id.to_string(), (u0 as i32 + 2, v0 as i32 + 1), style));
        }
        let _ = root.present();
    }
    Ok(out)
}

/// A top-down picture of a scan: the camera at the bottom centre, forward
/// up, left to the left, a ring every metre, each return a dot.
pub fn polar(scan: &Scan) -> Rgb {
    const SIDE: u32 = 600;
    let mut data = vec![255u8; (SIDE * SIDE * 3) as usize];
    let far = scan.ranges.iter().filter(|r| r.is_finite()).fold(1.0f32, |m, &r| m.max(r)).ceil() as f64;
    let scale = (SIDE as f64 - 40.0) / far;
    let (cx, cy) = (SIDE as i32 / 2, SIDE as i32 - 20);
    {
        let root = BitMapBackend::with_buffer(&mut data, (SIDE, SIDE)).into_drawing_area();
        for ring in 1..=far as i32 {
            let _ = root.draw(&Circle::new((cx, cy), (ring as f64 * scale) as i32, RGBColor(210, 210, 210)));
        }
        for (a, style) in [(scan.angle_min, &BLUE), (scan.angle_max, &BLUE)] {
            let end = (cx - (far * scale * a.sin()) as i32, cy - (far * scale * a.cos()) as i32);
            let _ = root.draw(&PathElement::new([(cx, cy), end], style.mix(0.4)));
        }
        for (k, r) in scan.ranges.iter().enumerate() {
            if r.is_finite() {
                let a = scan.angle_min + k as f64 * scan.angle_increment;
                // Positive angles to the left: −sin to the picture's x.
                let p = (cx - (*r as f64 * scale * a.sin()) as i32, cy - (*r as f64 * scale * a.cos()) as i32);
                let _ = root.draw(&Circle::new(p, 2, RED.filled()));
            }
        }
        let _ = root.draw(&Circle::new((cx, cy), 4, BLACK.filled()));
        let _ = root.present();
    }
    Rgb { width: SIDE, height: SIDE, data }
}

/// A top-down picture of a detection in its level frame (the camera frame
/// without an orientation): 10 px a metre, at most 80 m across, the sensor
/// at the centre, forward (z) up, left (−x) to the left; a grid line every
/// metre, darker every 10 m; valid points grey, obstacles red on top.
pub fn birdseye(c: &Cloud, d: &Detection) -> Rgb {
    const PX_PER_M: f64 = 10.0;
    let r = &d.level.rotation;
    let level = !d.level.is_camera();
    let point = |i: usize| if level { r.apply(c.point(i)) } else { c.point(i) };
    let valid: Vec<usize> = (0..c.len()).filter(|&i| c.is_valid(i)).collect();
    let reach =
        valid.iter().map(|&i| point(i)).fold(1.0f64, |m, p| m.max((p[0] as f64).abs()).max((p[2] as f64).abs()));
    let half = reach.ceil().min(40.0);
    let side = (2.0 * half * PX_PER_M) as u32 + 1;
    let mut data = vec![255u8; (side * side * 3) as usize];
    let centre = side as f64 / 2.0;
    for k in 0..=(2 * half as i64) {
        let at = (k as f64 * PX_PER_M) as u32;
        let shade = if (k - half as i64) % 10 == 0 { 170 } else { 225 };
        for t in 0..side {
            for (x, y) in [(at.min(side - 1), t), (t, at.min(side - 1))] {
                let o = ((y * side + x) * 3) as usize;
                data[o..o + 3].copy_from_slice(&[shade; 3]);
            }
        }
    }
    let mut plot = |i: usize, colour: [u8; 3]| {
        let p = point(i);
        let (x, y) = (centre + p[0] as f64 * PX_PER_M, centre - p[2] as f64 * PX_PER_M);
        if x >= 0.0 && y >= 0.0 && x < side as f64 && y < side as f64 {
            let o = ((y as u32 * side + x as u32) * 3) as usize;
            data[o..o + 3].copy_from_slice(&colour);
        }
    };
    for &i in valid.iter().filter(|&&i| d.mask.data[i] == 0) {
        plot(i, [120, 120, 120]);
    }
    for &i in valid.iter().filter(|&&i| d.mask.data[i] != 0) {
        plot(i, [220, 30, 30]);
    }
    Rgb { width: side, height: side, data }
}
