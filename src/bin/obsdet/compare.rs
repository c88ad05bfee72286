use crate::args::{CameraArgs, LevelArgs, MethodArgs};
use crate::legend::with_legend;
use clap::Args;
use obsdet::render::Rgb;
use obsdet::{io, Error, Level};
use obsdet::{Backend, Detector, Result};
use std::path::PathBuf;

/// Compare a backend's mask with a reference's (the paper's Fig. 10/11:
/// blue = found by both, red = found only by the reference); or, with an
/// orientation (--level, --down, --pitch/--roll, --accel), one backend's
/// camera-frame mask with its level-frame mask.
#[derive(Args, Debug)]
pub struct CompareArgs {
    pub input: PathBuf,
    /// The backend to evaluate (default with an orientation: cpu-full).
    #[arg(long, value_name = "NAME", value_enum)]
    pub backend: Option<crate::args::BackendArg>,
    /// The reference backend.
    #[arg(long, value_name = "NAME", value_enum, default_value = "cpu-full")]
    pub reference: crate::args::BackendArg,
    /// Where to write the comparison picture.
    #[arg(long, value_name = "OUT.png")]
    pub image: PathBuf,
    #[command(flatten)]
    pub method: MethodArgs,
    #[command(flatten)]
    pub camera: CameraArgs,
    #[command(flatten)]
    pub level: LevelArgs,
    /// An RGB image to draw on instead of the depth.
    #[arg(long, value_name = "FILE")]
    pub rgb: Option<PathBuf>,
}

pub fn run(a: CompareArgs) -> Result<()> {
    let l = &a.level;
    let frames_mode =
        l.level.is_some() || l.down.is_some() || l.pitch.is_some() || l.roll.is_some() || l.accel.is_some();
    if l.orientations.is_some() {
        return Err(Error::param("orientations", "compare takes one frame: give --down, --pitch/--roll or --accel"));
    }
    let mut files = crate::paths::Run::default();
    files.input(&a.input);
    if let Some((Some(camera), _)) = a.camera.camera_file_for(&a.input)? {
        files.input(&camera);
    }
    if let Some(rgb) = &a.rgb {
        files.input(rgb);
    }
    files.output("--image", &a.image);
    files.check()?;
    a.camera.check_applies(std::slice::from_ref(&a.input))?;
    let frame = a.camera.load(&a.input)?;
    let params = a.method.params(frame.camera.as_ref())?;
    let base = match &a.rgb {
        Some(path) => crate::detect::read_rgb(path)?,
        None => Rgb::from_depth(&frame.cloud),
    };
    if frames_mode {
        let backend = crate::backend(a.backend);
        let mut plan = l.plan(backend)?;
        let mut d = Detector::new(backend, params)?;
        let level = d.detect_with(&frame.cloud, plan.for_frame(&a.input))?;
        let camera = d.detect_with(&frame.cloud, Level::Camera)?;
        let (picture, _) = with_legend(&base.frames(&camera.mask, &level.mask)?, &crate::legend::FRAMES);
        io::png::write_rgb(&a.image, &picture)?;
        println!("{}", crate::args::describe_level(&level.level));
        println!(
            "{backend}: {} obstacles in the camera frame, {} in the level frame; camera frame only: {}, level frame only: {}",
            camera.mask.count(),
            level.mask.count(),
            camera.mask.count_not_in(&level.mask),
            level.mask.count_not_in(&camera.mask)
        );
        println!("wrote {}", a.image.display());
        return Ok(());
    }
    let named = a.backend.ok_or_else(|| {
        Error::param("backend", "compare needs --backend NAME (or an orientation, for camera against level frame)")
    })?;
    let (backend, reference): (Backend, Backend) = (named.0, a.reference.0);
    let d = Detector::new(backend, params)?.detect(&frame.cloud)?;
    let r = Detector::new(reference, params)?.detect(&frame.cloud)?;
    let (picture, _) = with_legend(&base.compare(&d.mask, &r.mask)?, &crate::legend::COMPARE);
    io::png::write_rgb(&a.image, &picture)?;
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
