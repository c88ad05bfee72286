//! `obsdet bench --scaling`: how each backend's cost grows with the image.
//! One indoor scene (a floor, a back wall, boxes; a camera 1 m up, pitched
//! 15° down) is rendered by ray casting at 320×240, 640×480, 1280×960 and
//! 1920×1080 with the same horizontal field of view (f = 0.82·width, a
//! Kinect's), so every size sees the same scene with more points: not
//! resampled masks.
//! Each backend is timed at each size (the best of `--repeat`, after one
//! untimed detection: a size's first run pays for its buffers), in the
//! camera frame and, for backends that take it, in the level frame (the
//! floor estimate); the exponent b of ms ≈ a·valid^b is fitted by least
//! squares on the logarithms. Writes scaling.md and scaling.png.
use super::rooms::Room;
use super::BenchArgs;
use obsdet::{Backend, Cloud, Detector, Error, Level, Params, Result};
use std::fmt::Write as _;
use std::time::Instant;

/// The rendered sizes.
pub const SIZES: [(u32, u32); 4] = [(320, 240), (640, 480), (1280, 960), (1920, 1080)];

/// The focal length at `width` (a Kinect's 525 px at 640).
fn focal(width: u32) -> f64 {
    0.8203125 * width as f64
}

/// The scene at `width × height` ([`Room::scaling`], no noise).
pub fn scene(width: u32, height: u32) -> Cloud {
    Room::scaling().cloud(width, height, focal(width))
}

/// The exponent b of y ≈ a·x^b, least squares on ln x, ln y.
pub fn exponent(points: &[(f64, f64)]) -> f64 {
    let logs: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (x.ln(), y.ln())).collect();
    let n = logs.len() as f64;
    let (mx, my) = (logs.iter().map(|p| p.0).sum::<f64>() / n, logs.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

/// One timed series: a backend in one frame.
struct Series {
    name: String,
    /// (valid points, best ms) per size.
    points: Vec<(f64, f64)>,
}

pub fn run(a: &BenchArgs) -> Result<()> {
    let backends: Vec<Backend> = match &a.backends {
        Some(named) => named.iter().map(|b| b.0).collect(),
        None => {
            let mut b = vec![Backend::Cpu, Backend::CpuFull];
            b.extend(crate::demo::vulkan_backends().into_iter().filter(|b| *b == Backend::VkFast));
            b
        }
    };
    if backends.is_empty() {
        return Err(Error::param("backends", "the list is empty"));
    }
    let mut files = crate::paths::Run::default();
    for name in ["scaling.md", "scaling.png"] {
        files.output("--out", &a.out.join(name));
    }
    files.check()?;
    let clouds: Vec<Cloud> = SIZES.iter().map(|&(w, h)| scene(w, h)).collect();
    let base = a.method.params(None)?;
    let mut series = vec![];
    for &b in &backends {
        let frames: &[(Level, &str)] = if b.takes_level() {
            &[(Level::Camera, "camera"), (Level::Auto, "level")]
        } else {
            &[(Level::Camera, "camera")]
        };
        for &(level, frame) in frames {
            let mut detector: Option<Detector> = None;
            let mut points = vec![];
            for (cloud, &(w, _)) in clouds.iter().zip(&SIZES) {
                let params = Params { focal: focal(w), ..base };
                let d = match &mut detector {
                    Some(d) => {
                        d.set_params(params)?;
                        d
                    }
                    None => detector.insert(Detector::new(b, params)?),
                };
                // Untimed: the first detection at a size grows the buffers
                // and warms the thread pool, a cost a stream pays once.
                d.detect_with(cloud, level)?;
                let mut best = f64::INFINITY;
                for _ in 0..a.repeat {
                    let t = Instant::now();
                    d.detect_with(cloud, level)?;
                    best = best.min(t.elapsed().as_secs_f64() * 1e3);
                }
                points.push((cloud.valid_count() as f64, best));
                println!(
                    "obsdet bench --scaling: {b} ({frame} frame) {}×{}: {best:.2} ms",
                    cloud.width(),
                    cloud.height()
                );
            }
            series.push(Series { name: format!("{b} ({frame})"), points });
        }
    }
    std::fs::create_dir_all(&a.out).map_err(|e| Error::io(&a.out, e))?;
    obsdet::io::atomic::write(&a.out.join("scaling.md"), table(&clouds, &series, &base).as_bytes())?;
    let plotted: Vec<(String, Vec<(f64, f64)>)> = series.iter().map(|s| (s.name.clone(), s.points.clone())).collect();
    match super::plots::font() {
        Ok(()) => super::plots::log_log(
            &a.out.join("scaling.png"),
            "Time per frame against valid points (one scene, four sizes)",
            "valid points",
            &plotted,
        )?,
        Err(why) => println!("obsdet bench --scaling: no plot: {why}"),
    }
    println!("obsdet bench --scaling: wrote {}", a.out.join("scaling.md").display());
    Ok(())
}

fn table(clouds: &[Cloud], series: &[Series], p: &Params) -> String {
    let mut t = String::from("# Cost growth: one rendered scene at four sizes\n\n");
    let room = Room::scaling();
    let _ = writeln!(
        t,
        "Ray-cast floor, wall and boxes, camera {} m up pitched {}° down, f = 0.82·width \
         (the same field of view); H_T {} m, H_max {} m, θ_T {}°. Best of the repeats after one untimed \
         detection per size; the exponent b fits \
         ms ≈ a·valid^b by least squares on the logarithms.\n",
        room.camera_height, room.pitch_deg, p.ht, p.hmax, p.theta_deg
    );
    t.push_str("| backend (frame) |");
    for c in clouds {
        let _ = write!(t, " {}×{} ms |", c.width(), c.height());
    }
    t.push_str(" exponent b |\n|---|");
    t.push_str(&"---:|".repeat(clouds.len() + 1));
    t.push('\n');
    t.push_str("| valid points |");
    for c in clouds {
        let _ = write!(t, " {} |", c.valid_count());
    }
    t.push_str(" — |\n");
    for s in series {
        let _ = write!(t, "| {} |", s.name);
        for (_, ms) in &s.points {
            let _ = write!(t, " {ms:.2} |");
        }
        let _ = writeln!(t, " {:.2} |", exponent(&s.points));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exponent_of_a_power_law_is_its_power() {
        let law = |a: f64, b: f64| -> Vec<(f64, f64)> {
            [19_000.0, 77_000.0, 310_000.0, 520_000.0].iter().map(|&x: &f64| (x, a * x.powf(b))).collect()
        };
        for b in [0.5, 1.0, 1.37, 2.0] {
            assert!((exponent(&law(3e-4, b)) - b).abs() < 1e-9, "{b}");
        }
        // Noise about a line: the least-squares slope, not the end points'.
        let p = [(1.0f64.exp(), 1.0f64.exp()), (2.0f64.exp(), 3.0f64.exp()), (3.0f64.exp(), 2.0f64.exp())];
        assert!((exponent(&p) - 0.5).abs() < 1e-9);
    }
}
