use crate::args::{CameraArgs, LevelArgs, MethodArgs};
use clap::Args;
use obsdet::io::{self, report::Report};
use obsdet::render::Rgb;
use obsdet::{Detection, Detector, Params, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Detect obstacles in PCD files or 16-bit depth/disparity images: one
/// frame, several, or folders of frames (a sequence, in name order).
#[derive(Args, Debug)]
pub struct DetectArgs {
    /// Inputs: .pcd (organized, x y z fields), 16-bit .png/.tif/.tiff depth
    /// images (need intrinsics), or folders of them.
    #[arg(required = true, value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Backend (default: cpu-full, the definition itself). The paper's
    /// configuration: --level camera --backend cpu-multi.
    #[arg(long, value_name = "NAME", value_enum)]
    pub backend: Option<crate::args::BackendArg>,
    #[command(flatten)]
    pub method: MethodArgs,
    #[command(flatten)]
    pub level: LevelArgs,
    /// The frame of the --points cloud: camera (default) or level (the
    /// rotation recorded in the PCD VIEWPOINT).
    #[arg(long, value_enum, default_value = "camera")]
    pub points_frame: PointsFrame,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// An RGB image (PNG or TIFF) to draw the overlay on.
    #[arg(long, value_name = "FILE")]
    pub rgb: Option<PathBuf>,
    /// Write the mask: 8-bit gray PNG, 255 = obstacle. With several frames
    /// every output path needs `{stem}` (the frame's name), e.g.
    /// `masks/{stem}.png`; missing folders are created.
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
    #[command(flatten)]
    pub obstacles: crate::outputs::ObstacleArgs,
}

impl DetectArgs {
    /// Every output flag given, with its path template.
    fn outputs(&self) -> Vec<(&'static str, &PathBuf)> {
        let o = &self.obstacles;
        [
            ("--mask", &self.mask),
            ("--overlay", &self.overlay),
            ("--points", &self.points),
            ("--json", &self.json),
            ("--objects", &o.objects),
            ("--labels", &o.labels),
            ("--scan", &o.scan),
            ("--grid", &o.grid),
            ("--ground", &o.ground),
        ]
        .into_iter()
        .filter_map(|(flag, path)| path.as_ref().map(|p| (flag, p)))
        .collect()
    }
}

/// `--points-frame`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointsFrame {
    Camera,
    Level,
}

pub fn run(a: DetectArgs) -> Result<()> {
    let backend = crate::backend(a.backend);
    a.camera.camera()?; // flag errors before any file is looked at
    let mut plan = a.level.plan(backend)?;
    let mut frames = vec![];
    for input in &a.inputs {
        frames.extend(crate::args::frames_in(input)?);
    }
    let several = frames.len() > 1;
    for (flag, path) in a.outputs() {
        if let Some(path) = Some(path).filter(|p| several && !p.to_string_lossy().contains("{stem}")) {
            return Err(obsdet::Error::param(
                "outputs",
                format!(
                    "{flag} {}: with several frames the path needs {{stem}}, e.g. out/{{stem}}.png",
                    path.display()
                ),
            ));
        }
    }
    if several && a.rgb.is_some() {
        return Err(obsdet::Error::param("rgb", "--rgb names one picture; it takes a single input frame"));
    }
    a.camera.check_applies(&frames)?;
    // Nothing is written over an input or another output: checked first.
    let mut files = crate::paths::Run::default();
    for path in &frames {
        files.input(path);
        if let Some((Some(camera), _)) = a.camera.camera_file_for(path)? {
            files.input(&camera);
        }
    }
    for path in [&a.rgb, &a.level.orientations].into_iter().flatten() {
        files.input(path);
    }
    for path in &frames {
        for (flag, template) in a.outputs() {
            files.output(flag, &output(template, path));
            // Files written beside one: the grid's PGM, the scan's picture.
            match flag {
                "--grid" => files.output(flag, &io::map::image_path(&output(template, path))),
                "--scan" => files.output(flag, &output(template, path).with_extension("png")),
                _ => {}
            }
        }
    }
    files.check()?;
    let rgb = a.rgb.as_deref().map(read_rgb).transpose()?;
    let bar = crate::args::progress(frames.len(), !several);
    let mut detector: Option<Detector> = None;
    let mut extractor = obsdet::obstacles::Extractor::new();
    let mut times = vec![];
    let wall = Instant::now();
    for path in &frames {
        bar.set_message(path.display().to_string());
        let frame = a.camera.load(path)?;
        if let Some(rgb) = &rgb {
            if (rgb.width, rgb.height) != (frame.cloud.width(), frame.cloud.height()) {
                return Err(obsdet::Error::format(
                    "--rgb",
                    format!(
                        "the picture is {}×{}, the frame {}×{}",
                        rgb.width,
                        rgb.height,
                        frame.cloud.width(),
                        frame.cloud.height()
                    ),
                ));
            }
        }
        let params = a.method.params(frame.camera.as_ref())?;
        // One detector for the sequence: a vk device is opened once.
        let detector = match &mut detector {
            Some(d) => {
                d.set_params(params)?;
                d
            }
            None => detector.insert(Detector::new(backend, params)?),
        };
        let d = detector.detect_with(&frame.cloud, plan.for_frame(path))?;
        // suspend, not println: a hidden bar (one frame, no terminal) drops println.
        bar.suspend(|| {
            println!(
                "{}: {}×{}, {} valid, {} obstacles, {} in {:.2} ms ({:.3e} points/ms); {}",
                path.display(),
                d.mask.width,
                d.mask.height,
                d.valid,
                d.mask.count(),
                d.backend,
                d.ms,
                d.points_per_ms(),
                crate::args::describe_level(&d.level)
            )
        });
        let profile = a.profile || std::env::var("OBSDET_VK_PROFILE").is_ok_and(|v| v == "1");
        if let Some(stages) = d.stages.filter(|_| profile) {
            bar.suspend(|| println!("{} GPU stages: {stages}", d.backend));
        }
        write_outputs(&a, path, &frame, &d, &params, rgb.as_ref(), &mut extractor)?;
        times.push(d.ms);
        bar.inc(1);
    }
    bar.finish_and_clear();
    if several {
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        let max = times.iter().copied().fold(0.0, f64::max);
        let wall = wall.elapsed().as_secs_f64();
        println!(
            "{} frames: mean {mean:.2} ms, max {max:.2} ms per detection ({:.2} frames/s); {:.2} frames/s with reading and writing",
            times.len(),
            1e3 / mean,
            times.len() as f64 / wall
        );
    }
    Ok(())
}

/// `{stem}` in an output path becomes the frame's file stem (its folder
/// is made by the path check before any work).
fn output(template: &Path, frame: &Path) -> PathBuf {
    let stem = frame.file_stem().map_or(String::new(), |s| s.to_string_lossy().to_string());
    PathBuf::from(template.to_string_lossy().replace("{stem}", &stem))
}

fn write_outputs(
    a: &DetectArgs,
    input: &Path,
    frame: &io::Frame,
    d: &Detection,
    params: &Params,
    rgb: Option<&Rgb>,
    extractor: &mut obsdet::obstacles::Extractor,
) -> Result<()> {
    if let Some(path) = &a.mask {
        io::png::write_mask(&output(path, input), &d.mask)?;
    }
    let found = crate::outputs::extract(&a.obstacles, &frame.cloud, d, params, extractor)?;
    if let Some(path) = &a.overlay {
        let base = match rgb {
            Some(rgb) => rgb.clone(),
            None => Rgb::from_depth(&frame.cloud),
        };
        let picture = match &found.objects {
            Some(objects) => crate::outputs::object_overlay(&base, extractor.labels(), objects)?,
            None => base.overlay(&d.mask)?,
        };
        io::png::write_rgb(&output(path, input), &picture)?;
    }
    let level = a.points_frame == PointsFrame::Level;
    if let Some(path) = &a.points {
        crate::outputs::write_points(&output(path, input), &frame.cloud, d, level, |i| d.mask.data[i] != 0)?;
    }
    if let Some(path) = &a.obstacles.ground {
        let c = &frame.cloud;
        crate::outputs::write_points(&output(path, input), c, d, level, |i| d.mask.data[i] == 0 && c.is_valid(i))?;
    }
    crate::outputs::write(&a.obstacles, input, &found, extractor, &|t| output(t, input))?;
    if let Some(path) = &a.json {
        Report::new(&input.display().to_string(), d, params).write(&output(path, input))?;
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
