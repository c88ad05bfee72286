use crate::args::{CameraArgs, LevelArgs, MethodArgs};
use clap::Args;
use obsdet::io::{self, report::Report};
use obsdet::render::Rgb;
use obsdet::{Detection, Detector, Params, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Detect obstacles in PCD files, depth/disparity images or ROS 2 bags:
/// one frame, several, folders of frames (a sequence, in name order), or
/// the depth image or cloud topic of a bag (.mcap, .db3 or a bag folder).
#[derive(Args, Debug)]
pub struct DetectArgs {
    /// Inputs: .pcd (organized, x y z fields), 16-bit .png/.tif/.tiff or
    /// float32 .tif/.tiff depth images (need intrinsics), folders of them,
    /// or rosbag2 bags (.mcap, .db3, a folder with metadata.yaml).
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
    /// Write one little-endian uint32 per input point, in input order: 0
    /// ground, 1 obstacle, 2 invalid (for scans: SemanticKITTI's layout).
    #[arg(long, value_name = "FILE")]
    pub labels_bin: Option<PathBuf>,
    /// Write a bird's-eye picture of the level frame: obstacles red, other
    /// valid points grey, a grid line every metre (every 10 m darker), the
    /// sensor at the centre, forward up (for scans, which have no image).
    #[arg(long, value_name = "FILE.png")]
    pub birdseye: Option<PathBuf>,
    #[command(flatten)]
    pub bags: crate::bags::BagArgs,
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
            ("--labels-bin", &self.labels_bin),
            ("--birdseye", &self.birdseye),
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

/// One frame to detect in, from a file or a bag.
struct Item {
    /// The input, for messages and the JSON `input`.
    name: String,
    /// `{stem}` in output paths: the file stem, or a bag frame's stamp.
    stem: String,
    frame: io::Frame,
    level: obsdet::Level,
    /// A bag frame's stamp and frame_id, for --out-bag.
    header: Option<obsdet::ros::msgs::Header>,
}

/// The inputs of a run: frame files, and bags with their frame stamps
/// (read only when per-frame output paths need them: the read is a pass
/// over the whole bag).
struct Inputs<'b> {
    files: Vec<PathBuf>,
    bags: Vec<(obsdet::ros::FrameTopic<'b>, Vec<obsdet::ros::msgs::Time>)>,
}

impl Inputs<'_> {
    fn stems(&self) -> Vec<String> {
        let files = self.files.iter().map(|p| stem_of(p));
        files.chain(self.bags.iter().flat_map(|(_, stamps)| stamps.iter().map(|s| s.to_string()))).collect()
    }
}

fn stem_of(path: &Path) -> String {
    path.file_stem().map_or(String::new(), |s| s.to_string_lossy().to_string())
}

pub fn run(a: DetectArgs) -> Result<()> {
    let backend = crate::backend(a.backend);
    a.camera.camera()?; // flag errors before any file is looked at
    let tolerance = a.bags.tolerance_ns()?;
    if let (Some(_), true) = (&a.bags.imu_topic, a.level.gives_orientation()) {
        return Err(obsdet::Error::param(
            "level",
            "--imu-topic and --down/--pitch/--accel/--orientations each give the orientation: give one",
        ));
    }
    if a.bags.imu_topic.is_some() {
        backend.check_takes_level()?;
    }
    let mut plan = a.level.plan(backend)?;
    let (bag_paths, plain): (Vec<&PathBuf>, Vec<&PathBuf>) = a.inputs.iter().partition(|p| obsdet::ros::is_bag(p));
    let opened: Vec<obsdet::ros::Bag> = bag_paths.iter().map(|p| obsdet::ros::Bag::open(p)).collect::<Result<_>>()?;
    let mut inputs = Inputs { files: vec![], bags: vec![] };
    for input in plain {
        inputs.files.extend(crate::args::frames_in(input)?);
    }
    if a.bags.out_bag.is_some() && !inputs.files.is_empty() {
        return Err(obsdet::Error::param(
            "out-bag",
            "--out-bag writes the frames of bag inputs, with their stamps; some inputs here are files, which have none",
        ));
    }
    if opened.is_empty() {
        if let Some(flag) = a.bags.bag_only_flags().first() {
            return Err(obsdet::Error::param("topic", format!("{flag} names a topic of a bag, and no input is a bag")));
        }
    }
    for bag in &opened {
        let topic = obsdet::ros::FrameTopic::open(bag, &a.bags.topics())?;
        let stamps = if a.outputs().is_empty() { vec![] } else { topic.stamps()? };
        inputs.bags.push((topic, stamps));
    }
    let stems = inputs.stems();
    let frames = inputs.files.len() + inputs.bags.iter().map(|(t, _)| t.topic.count as usize).sum::<usize>();
    let several = frames > 1;
    for (flag, path) in a.outputs().into_iter().chain(a.bags.out_bag.iter().map(|p| ("--out-bag", p))) {
        if path == Path::new("-") && (flag != "--mask" || several) {
            return Err(obsdet::Error::param(
                "outputs",
                match flag {
                    "--mask" => "--mask - writes one PNG to standard output: it takes a single frame".to_string(),
                    _ => format!("{flag} -: only --mask writes to standard output (-); give a file name"),
                },
            ));
        }
    }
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
    if opened.is_empty() {
        a.camera.check_applies(&inputs.files)?;
    }
    // Nothing is written over an input or another output: checked first.
    let mut files = crate::paths::Run::default();
    for path in &inputs.files {
        files.input(path);
        if let Some((Some(camera), _)) = a.camera.camera_file_for(path)? {
            files.input(&camera);
        }
    }
    for bag in &opened {
        files.input_tree(bag.path());
    }
    for path in [&a.rgb, &a.level.orientations, &a.camera.camera].into_iter().flatten() {
        files.input(path);
    }
    for stem in &stems {
        for (flag, template) in a.outputs().into_iter().filter(|(_, p)| *p != Path::new("-")) {
            files.output(flag, &output(template, stem));
            // Files written beside one: the grid's PGM, the scan's picture.
            match flag {
                "--grid" => files.output(flag, &io::map::image_path(&output(template, stem))),
                "--scan" => files.output(flag, &output(template, stem).with_extension("png")),
                _ => {}
            }
        }
    }
    if let Some(path) = &a.bags.out_bag {
        files.output("--out-bag", path);
    }
    files.check()?;
    let mut job = Job {
        rgb: a.rgb.as_deref().map(read_rgb).transpose()?,
        bar: crate::args::progress(frames, !several),
        out_bag: a.bags.out_bag.as_deref().map(obsdet::ros::OutBag::create).transpose()?,
        a: &a,
        backend,
        detector: None,
        extractor: obsdet::obstacles::Extractor::new(),
        times: vec![],
        scale_checked: false,
    };
    let wall = Instant::now();
    let cpu = cpu_ms();
    for path in &inputs.files {
        job.bar.set_message(path.display().to_string());
        // The depth scale is checked on the run's first depth image (a pass
        // over its depths; the flags are the same for every frame).
        let (frame, warning) =
            if job.scale_checked { (a.camera.load(path)?, None) } else { a.camera.load_checked(path)? };
        job.scale_checked |= frame.camera.is_some();
        job.scale_warning(&path.display().to_string(), warning);
        let level = plan.for_frame(path);
        let name = path.display().to_string();
        job.frame(Item { name, stem: stem_of(path), frame, level, header: None })?;
    }
    let camera = a.camera.camera()?;
    let depth_scale = a.camera.scale()?.or(camera.as_ref().map(|c| c.depth_scale));
    for (topic, _) in &inputs.bags {
        job.bar.suspend(|| job.say(crate::bags::summary(topic, topic.topic.count as usize)));
        let name = topic.bag_path().display().to_string();
        let scale = depth_scale.unwrap_or(io::camera::DEFAULT_DEPTH_SCALE);
        topic.frames(camera.as_ref(), scale, tolerance, a.camera.lidar(), |f| {
            let stem = f.stamp.to_string();
            job.bar.set_message(format!("{name} {stem}"));
            if f.frame.camera.is_some() && !job.scale_checked {
                job.scale_checked = true;
                let z = &f.frame.cloud.z;
                job.scale_warning(&format!("{name} {stem}"), obsdet::io::depth::scale_warning(z));
            }
            let level = match f.accel {
                Some([x, y, z]) => plan.remember(obsdet::Down::from_accel(x, y, z)?),
                None => plan.for_stem(&stem),
            };
            let header = obsdet::ros::msgs::Header { stamp: f.stamp, frame_id: f.frame_id };
            job.frame(Item { name: format!("{name} {stem}"), stem, frame: f.frame, level, header: Some(header) })
        })?;
    }
    job.bar.finish_and_clear();
    if let Some(bag) = job.out_bag.take() {
        bag.finish()?;
    }
    if several {
        let times = &job.times;
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        let max = times.iter().copied().fold(0.0, f64::max);
        let wall = wall.elapsed().as_secs_f64();
        // CPU time of every thread over the run, per frame (Linux only).
        let cpu = match (cpu, cpu_ms()) {
            (Some(start), Some(end)) => format!(", {:.1} ms of CPU time per frame", (end - start) / times.len() as f64),
            _ => String::new(),
        };
        println!(
            "{} frames: mean {mean:.2} ms, max {max:.2} ms per detection ({:.2} frames/s); {:.2} frames/s with reading and writing{cpu}",
            times.len(),
            1e3 / mean,
            times.len() as f64 / wall
        );
    }
    Ok(())
}

/// The process's CPU time so far (user + system, every thread), from
/// /proc/self/stat in the kernel's USER_HZ ticks (100 a second on Linux);
/// `None` elsewhere.
fn cpu_ms() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name's closing parenthesis: state is the
    // 3rd field of the line, utime the 14th and stime the 15th.
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let (utime, stime): (f64, f64) = (fields.get(11)?.parse().ok()?, fields.get(12)?.parse().ok()?);
    Some((utime + stime) * 10.0)
}

/// What a run keeps from frame to frame.
struct Job<'a> {
    a: &'a DetectArgs,
    backend: obsdet::Backend,
    rgb: Option<Rgb>,
    bar: indicatif::ProgressBar,
    /// One detector for the sequence: a vk device is opened once.
    detector: Option<Detector>,
    extractor: obsdet::obstacles::Extractor,
    out_bag: Option<obsdet::ros::OutBag>,
    times: Vec<f64>,
    /// Whether the depth scale was checked (on the first depth image).
    scale_checked: bool,
}

impl Job<'_> {
    /// A line for the user: on standard output, unless the mask PNG goes there.
    fn say(&self, line: String) {
        if self.a.mask.as_deref() == Some(Path::new("-")) {
            eprintln!("{line}");
        } else {
            println!("{line}");
        }
    }

    fn scale_warning(&self, name: &str, warning: Option<String>) {
        if let Some(w) = warning {
            self.bar.suspend(|| eprintln!("obsdet: warning: {name}: {w}: {}", crate::args::SCALE_FLAGS));
        }
    }

    fn frame(&mut self, item: Item) -> Result<()> {
        let a = self.a;
        let frame = &item.frame;
        if let Some(rgb) = &self.rgb {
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
        let params = a.method.params_for(frame.camera.as_ref(), frame.cloud.is_scanner())?;
        let detector = match &mut self.detector {
            Some(d) => {
                d.set_params(params)?;
                d
            }
            None => self.detector.insert(Detector::new(self.backend, params)?),
        };
        let d = detector.detect_with(&frame.cloud, item.level)?;
        // suspend, not println: a hidden bar (one frame, no terminal) drops println.
        self.bar.suspend(|| {
            self.say(format!(
                "{}: {}×{}, {} valid, {} obstacles, {} in {:.2} ms ({:.3e} points/ms); {}",
                item.name,
                d.mask.width,
                d.mask.height,
                d.valid,
                d.mask.count(),
                d.backend,
                d.ms,
                d.points_per_ms(),
                crate::args::describe_level(&d.level)
            ))
        });
        let profile = a.profile || std::env::var("OBSDET_VK_PROFILE").is_ok_and(|v| v == "1");
        if let Some(stages) = d.stages.filter(|_| profile) {
            self.bar.suspend(|| self.say(format!("{} GPU stages: {stages}", d.backend)));
        }
        let level_cloud = self.detector.as_ref().and_then(|d| d.level_cloud());
        let found = write_outputs(
            a,
            &item,
            (&d, level_cloud),
            &params,
            self.rgb.as_ref(),
            &mut self.extractor,
            self.out_bag.is_some(),
        )?;
        if let (Some(bag), Some(header)) = (&mut self.out_bag, &item.header) {
            let (obstacles, ground) = crate::bags::split(&frame.cloud, &d);
            let scan = found.scan.as_ref().map(|s| crate::bags::laser_scan(header, s));
            let results = obsdet::ros::writer::Results {
                header,
                mask: &d.mask,
                obstacles: &obstacles,
                ground: &ground,
                scan: scan.as_ref(),
            };
            bag.write(&results)?;
        }
        self.times.push(d.ms);
        self.bar.inc(1);
        Ok(())
    }
}

/// `{stem}` in an output path becomes the frame's file stem (its folder
/// is made by the path check before any work).
fn output(template: &Path, stem: &str) -> PathBuf {
    PathBuf::from(template.to_string_lossy().replace("{stem}", stem))
}

fn write_outputs(
    a: &DetectArgs,
    item: &Item,
    (d, level_cloud): (&Detection, Option<&obsdet::Cloud>),
    params: &Params,
    rgb: Option<&Rgb>,
    extractor: &mut obsdet::obstacles::Extractor,
    scan_for_bag: bool,
) -> Result<obsdet::obstacles::Obstacles> {
    let (frame, stem) = (&item.frame, item.stem.as_str());
    match &a.mask {
        Some(path) if path == Path::new("-") => {
            let mut out = std::io::stdout().lock();
            io::png::encode_mask(&mut out, &d.mask)
                .and_then(|_| std::io::Write::flush(&mut out))
                .map_err(|e| obsdet::Error::io("standard output", e))?;
        }
        Some(path) => io::png::write_mask(&output(path, stem), &d.mask)?,
        None => {}
    }
    let found = crate::outputs::extract(&a.obstacles, &frame.cloud, level_cloud, d, params, extractor, scan_for_bag)?;
    if let Some(path) = &a.overlay {
        let base = match rgb {
            Some(rgb) => rgb.clone(),
            None => Rgb::from_depth(&frame.cloud),
        };
        let picture = match &found.objects {
            Some(objects) => crate::outputs::object_overlay(&base, extractor.labels(), objects)?,
            None => base.overlay(&d.mask)?,
        };
        io::png::write_rgb(&output(path, stem), &picture)?;
    }
    let level = a.points_frame == PointsFrame::Level;
    if let Some(path) = &a.points {
        crate::outputs::write_points(&output(path, stem), &frame.cloud, d, level, |i| d.mask.data[i] != 0)?;
    }
    if let Some(path) = &a.obstacles.ground {
        let c = &frame.cloud;
        crate::outputs::write_points(&output(path, stem), c, d, level, |i| d.mask.data[i] == 0 && c.is_valid(i))?;
    }
    crate::outputs::write(&a.obstacles, &item.name, &found, extractor, &|t| output(t, stem))?;
    if let Some(path) = &a.labels_bin {
        io::lidar::write_labels(&output(path, stem), &io::lidar::labels(&frame.cloud, &d.mask))?;
    }
    if let Some(path) = &a.birdseye {
        io::png::write_rgb(&output(path, stem), &crate::outputs::birdseye(&frame.cloud, d))?;
    }
    if let Some(path) = &a.json {
        Report::new(&item.name, d, params).with_model(frame.model).write(&output(path, stem))?;
    }
    Ok(found)
}

/// An RGB picture from PNG or TIFF.
pub fn read_rgb(path: &Path) -> Result<Rgb> {
    match io::extension_of(path).as_str() {
        "tif" | "tiff" => io::tiff::read_rgb(path),
        _ => io::png::read_rgb(path),
    }
}
