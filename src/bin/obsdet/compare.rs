use crate::args::{CameraArgs, MethodArgs};
use clap::Args;
use obsdet::io;
use obsdet::render::Rgb;
use obsdet::{Backend, Detector, Result};
use std::path::PathBuf;

/// Compare a backend's mask with a reference's (the paper's Fig. 10/11):
/// blue = found by both, red = found only by the reference.
#[derive(Args, Debug)]
pub struct CompareArgs {
    pub input: PathBuf,
    /// The backend to evaluate.
    #[arg(long, value_name = "NAME")]
    pub backend: String,
    /// The reference backend (usually cpu-full).
    #[arg(long, value_name = "NAME", default_value = "cpu-full")]
    pub reference: String,
    /// Where to write the comparison picture.
    #[arg(long, value_name = "OUT.png")]
    pub image: PathBuf,
    #[command(flatten)]
    pub method: MethodArgs,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// An RGB image to draw on instead of the depth.
    #[arg(long, value_name = "FILE")]
    pub rgb: Option<PathBuf>,
}

pub fn run(a: CompareArgs) -> Result<()> {
    let (backend, reference): (Backend, Backend) = (a.backend.parse()?, a.reference.parse()?);
    let frame = io::load(&a.input, &a.camera.image_options()?)?;
    let params = a.method.params(frame.camera.as_ref())?;
    let d = Detector::new(backend, params)?.detect(&frame.cloud)?;
    let r = Detector::new(reference, params)?.detect(&frame.cloud)?;
    let base = match &a.rgb {
        Some(path) => crate::detect::read_rgb(path)?,
        None => Rgb::from_depth(&frame.cloud),
    };
    io::png::write_rgb(&a.image, &base.compare(&d.mask, &r.mask)?)?;
    let both = d.mask.count_common(&r.mask);
    let only_ref = r.mask.count_not_in(&d.mask);
    let only_backend = d.mask.count_not_in(&r.mask);
    let recall = if r.mask.count() > 0 { both as f64 / r.mask.count() as f64 } else { 1.0 };
    println!(
        "{backend}: {} obstacles in {:.2} ms; {reference}: {} obstacles in {:.2} ms",
        d.mask.count(),
        d.ms,
        r.mask.count(),
        r.ms
    );
    println!(
        "both: {both}  only {reference}: {only_ref}  only {backend}: {only_backend}  recall: {:.2} %",
        recall * 100.0
    );
    println!("wrote {}", a.image.display());
    Ok(())
}
