use crate::args::{CameraArgs, MethodArgs};
use clap::Args;
use obsdet::io::{self, report::Report};
use obsdet::render::Rgb;
use obsdet::{Detector, Result};
use std::path::{Path, PathBuf};

/// Detect obstacles in a PCD file or a 16-bit depth/disparity image.
#[derive(Args, Debug)]
pub struct DetectArgs {
    /// Input: .pcd (organized, x y z fields), or a 16-bit .png/.tif/.tiff
    /// depth image (needs intrinsics).
    pub input: PathBuf,
    /// Backend: cpu, cpu-full, cpu-single, cpu-multi, cpu-k1, cpu-k2, vk-k1, vk-k2,
    /// vk-k3, vk-fast. Default: cpu (exact, the fastest without a GPU).
    #[arg(long, value_name = "NAME")]
    pub backend: Option<String>,
    #[command(flatten)]
    pub method: MethodArgs,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// An RGB image (PNG or TIFF) to draw the overlay on.
    #[arg(long, value_name = "FILE")]
    pub rgb: Option<PathBuf>,
    /// Write the mask: 8-bit gray PNG, 255 = obstacle.
    #[arg(long, value_name = "FILE.png")]
    pub mask: Option<PathBuf>,
    /// Write obstacles in red over the depth image (or over --rgb).
    #[arg(long, value_name = "FILE.png")]
    pub overlay: Option<PathBuf>,
    /// Write the obstacle points as a PCD file.
    #[arg(long, value_name = "FILE.pcd")]
    pub points: Option<PathBuf>,
    /// Write a JSON summary (backend, size, counts, np, ms, points_per_ms).
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
    /// Print the per-stage GPU times (upload, compute, readback) of vk backends.
    #[arg(long)]
    pub profile: bool,
}

pub fn run(a: DetectArgs) -> Result<()> {
    let backend = crate::backend(a.backend.as_deref())?;
    let frame = io::load(&a.input, &a.camera.image_options()?)?;
    let params = a.method.params(frame.camera.as_ref())?;
    let mut detector = Detector::new(backend, params)?;
    let d = detector.detect(&frame.cloud)?;
    println!(
        "{}: {}×{}, {} valid, {} obstacles, {} in {:.2} ms ({:.3e} points/ms)",
        a.input.display(),
        d.mask.width,
        d.mask.height,
        d.valid,
        d.mask.count(),
        d.backend,
        d.ms,
        d.points_per_ms()
    );
    if let Some(stages) = d.stages.filter(|_| a.profile) {
        println!("{} GPU stages: {stages}", d.backend);
    }
    if let Some(path) = &a.mask {
        io::png::write_mask(path, &d.mask)?;
    }
    if let Some(path) = &a.overlay {
        let base = match &a.rgb {
            Some(rgb) => read_rgb(rgb)?,
            None => Rgb::from_depth(&frame.cloud),
        };
        io::png::write_rgb(path, &base.overlay(&d.mask)?)?;
    }
    if let Some(path) = &a.points {
        let c = &frame.cloud;
        let keep: Vec<usize> = (0..c.len()).filter(|&i| d.mask.data[i] != 0).collect();
        let pick = |v: &[f32]| keep.iter().map(|&i| v[i]).collect::<Vec<_>>();
        let (x, y, z) = (pick(&c.x), pick(&c.y), pick(&c.z));
        io::pcd::write(path, keep.len() as u32, 1, [&x, &y, &z], io::pcd::Encoding::Binary)?;
    }
    if let Some(path) = &a.json {
        Report::new(&a.input.display().to_string(), &d, &params).write(path)?;
    }
    Ok(())
}

/// An RGB picture from PNG or TIFF.
pub fn read_rgb(path: &Path) -> Result<Rgb> {
    match io::extension_of(path).as_str() {
        "tif" | "tiff" => io::tiff::read_rgb(path),
        _ => io::png::read_rgb(path),
    }
}
