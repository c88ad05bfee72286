//! `obsdet bench`: the paper's evaluation (Tables II and IV, Figs. 10–14)
//! over logs of frames, written as Markdown, PNG and JSON.
mod cxx;
mod options;
pub(crate) mod peer;
pub(crate) mod plots;
mod record;
mod rooms;
pub(crate) mod scaling;
mod system;
mod tables;

use crate::args::{CameraArgs, MethodArgs};
use clap::Args;
use obsdet::io;
use obsdet::render::Rgb;
use obsdet::{Backend, Detector, Error, Result};
use record::{Agreement, Dropped, FrameInfo, Record, Run, Stages};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Time backends over logs of frames and write the paper's tables and
/// figures: table-iv.md, table-ii.md, fidelity.md (with --reference),
/// times.png, points.png and report.json.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Frames (.pcd, 16-bit .png/.tif/.tiff) or directories. A directory is a
    /// log whose frames run in name order; a file is a log of one frame.
    #[arg(required_unless_present_any = ["scaling", "scenes"], value_name = "INPUT")]
    pub inputs: Vec<PathBuf>,
    /// Backends to time, comma-separated. Default: every backend but
    /// cpu-full, with the vk ones only on a GPU (not on a CPU device).
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_enum)]
    pub backends: Option<Vec<crate::args::BackendArg>>,
    /// Detections per frame and backend.
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub repeat: usize,
    /// Compare every backend's mask with this one's (untimed), e.g. cpu-full.
    #[arg(long, value_name = "NAME", value_enum)]
    pub reference: Option<crate::args::BackendArg>,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "obsdet-bench")]
    pub out: PathBuf,
    #[command(flatten)]
    pub method: MethodArgs,
    #[command(flatten)]
    pub camera: CameraArgs,
    /// Run a peer on the same LiDAR scans (KITTI .bin) in this run and set
    /// it beside obsdet: `patchwork` (Patchwork++, the Python package
    /// pypatchworkpp of `make venv`): times per scan, and the precision,
    /// recall and F1 of obsdet's obstacles against its non-ground. Writes
    /// peer.md.
    #[arg(long, value_name = "NAME", value_parser = ["patchwork"])]
    pub peer: Option<String>,
    /// Cost growth instead of logs: one indoor scene rendered at 320×240,
    /// 640×480, 1280×960 and 1920×1080 (the same field of view), each
    /// backend timed at each size (camera frame, and level frame where it
    /// takes it), with the fitted exponent of time against valid points.
    /// Default backends: cpu, cpu-full (and vk-fast on a GPU). Writes
    /// scaling.md and scaling.png.
    #[arg(long, conflicts_with_all = ["inputs", "peer", "reference"])]
    pub scaling: bool,
    /// The fair baselines against an independent C++ version of the same
    /// loops (tools/paper_loops.cpp, built here with g++ -O3 -march=native
    /// -ffp-contract=off -fopenmp): cpu-single and cpu-multi against its
    /// single-threaded and OpenMP runs on each frame, masks checked bit for
    /// bit. Writes cxx.md.
    #[arg(long, conflicts_with_all = ["scaling", "peer", "reference", "backends"])]
    pub cxx: bool,
    /// Also N generated indoor scenes, one more log after the inputs
    /// (with --cxx too): rooms drawn from seeds 1 to N (a camera 0.4–1.6 m
    /// up, pitched 0–35° down and rolled ±8°, walls, 3–9 boxes of 3 cm to
    /// 1.2 m), rendered as Kinect-like 640×480 depth images (its axial
    /// noise, millimetres, 0.5–8 m) into --out/scenes: room-01.png with
    /// room-01.toml, its camera, and so on. They are read with that
    /// camera whatever the camera flags say (those are for the inputs).
    #[arg(long, value_name = "N", conflicts_with_all = ["scaling", "peer"])]
    pub scenes: Option<usize>,
}

/// The most scenes `--scenes` renders (two digits in their names).
const MAX_SCENES: usize = 99;

/// Renders `--scenes`' rooms into `--out/scenes`; their frames, in order.
fn write_scenes(a: &BenchArgs) -> Result<Vec<PathBuf>> {
    let Some(n) = a.scenes else { return Ok(vec![]) };
    if !(1..=MAX_SCENES).contains(&n) {
        return Err(Error::param("scenes", format!("must be 1 to {MAX_SCENES}, not {n}")));
    }
    let dir = a.out.join("scenes");
    let names: Vec<PathBuf> = (1..=n).map(|k| dir.join(format!("room-{k:02}"))).collect();
    let mut files = crate::paths::Run::default();
    for f in frames_of(&a.inputs)? {
        files.input(&f);
    }
    for name in &names {
        files.output("--out", &name.with_extension("png"));
        files.output("--out", &name.with_extension("toml"));
    }
    files.check()?;
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    for (seed, name) in (1u64..).zip(&names) {
        let (image, camera) = rooms::Room::generated(seed).kinect_image(seed);
        let toml = toml::to_string(&camera).expect("a camera always serializes");
        // The camera first: a depth image never stands without its own.
        io::atomic::write(&name.with_extension("toml"), toml.as_bytes())?;
        io::png::write_u16(&name.with_extension("png"), &image)?;
    }
    println!("obsdet bench: rendered {n} scene(s) into {}", dir.display());
    Ok(names.iter().map(|n| n.with_extension("png")).collect())
}

/// The camera flags frame `path` is read with: none for a scene of
/// `--scenes` (its camera file beside it), the command's for the others.
fn camera_of<'a>(a: &'a BenchArgs, scenes: &[PathBuf], path: &Path) -> std::borrow::Cow<'a, CameraArgs> {
    match scenes.iter().any(|s| s == path) {
        true => std::borrow::Cow::Owned(CameraArgs::default()),
        false => std::borrow::Cow::Borrowed(&a.camera),
    }
}

/// Every frame of `inputs` (folders in name order).
fn frames_of(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut frames = vec![];
    for input in inputs {
        frames.extend(crate::args::frames_in(input)?);
    }
    Ok(frames)
}

/// For a mode that writes `report` in `--out` and its files in
/// `--out/work`: checks that neither overwrites a frame, then makes the work
/// folder.
fn prepare_out(a: &BenchArgs, frames: &[PathBuf], report: &str, work: &str) -> Result<PathBuf> {
    let mut files = crate::paths::Run::default();
    for f in frames {
        files.input(f);
    }
    files.output("--out", &a.out.join(report));
    files.check()?;
    let dir = a.out.join(work);
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    Ok(dir)
}

/// A log: a name and its frames in order.
struct Log {
    name: String,
    frames: Vec<PathBuf>,
}

fn logs(inputs: &[PathBuf]) -> Result<Vec<Log>> {
    let mut logs: Vec<Log> = vec![];
    for input in inputs {
        let frames = crate::args::frames_in(input)?;
        let stem = input.file_stem().or(input.file_name()).map_or("log".into(), |s| s.to_string_lossy().to_string());
        logs.push(Log { name: unique(&logs, stem), frames });
    }
    Ok(logs)
}

/// `stem`, or `stem#2`, `stem#3`… when `logs` has it: two inputs with one
/// name stay two logs.
fn unique(logs: &[Log], stem: String) -> String {
    match logs.iter().filter(|l| l.name == stem || l.name.starts_with(&format!("{stem}#"))).count() {
        0 => stem,
        n => format!("{stem}#{}", n + 1),
    }
}

impl BenchArgs {
    /// The backends to time, in the order given, and whether the list was
    /// chosen here (no --backends: the vk ones only when a device is there).
    fn backends(&self) -> Result<(Vec<Backend>, bool)> {
        let backends: Vec<Backend> = match &self.backends {
            Some(named) => named.iter().map(|b| b.0).collect(),
            None => {
                let mut b = vec![Backend::CpuSingle, Backend::CpuMulti, Backend::Cpu, Backend::CpuK1, Backend::CpuK2];
                b.extend(crate::demo::vulkan_backends());
                b
            }
        };
        if backends.is_empty() {
            return Err(Error::param("backends", "the list is empty"));
        }
        if let Some(dup) = backends.iter().enumerate().find(|(i, b)| backends[..*i].contains(b)) {
            return Err(Error::param("backends", format!("{} is listed twice", dup.1)));
        }
        Ok((backends, self.backends.is_none()))
    }
}

/// Whether a failure of `backend` drops it and the bench goes on: only for
/// vk backends the bench chose itself; a backend the user listed fails the
/// bench.
fn may_drop(backend: Backend, chosen_here: bool) -> bool {
    chosen_here && backend.kernel().is_some()
}

pub fn run(a: BenchArgs) -> Result<()> {
    if a.repeat == 0 {
        return Err(Error::param("repeat", "must be at least 1"));
    }
    if a.peer.is_some() {
        return peer::run(&a);
    }
    if a.scaling {
        return scaling::run(&a);
    }
    let scenes = write_scenes(&a)?;
    if a.cxx {
        return cxx::run(&a, &scenes);
    }
    let mut logs = logs(&a.inputs)?;
    if !scenes.is_empty() {
        logs.push(Log { name: unique(&logs, "scenes".into()), frames: scenes.clone() });
    }
    // The report's files never overwrite a frame or a camera file.
    let mut files = crate::paths::Run::default();
    let all: Vec<PathBuf> = logs.iter().flat_map(|l| l.frames.clone()).collect();
    for path in &all {
        files.input(path);
        if let Some((Some(camera), _)) = camera_of(&a, &scenes, path).camera_file_for(path)? {
            files.input(&camera);
        }
    }
    for name in ["table-iv.md", "table-ii.md", "options.md", "fidelity.md", "report.json", "times.png", "points.png"] {
        files.output("--out", &a.out.join(name));
    }
    files.check()?;
    a.camera.check_applies(&all)?;
    let (mut backends, chosen_here) = a.backends()?;
    let reference: Option<Backend> = a.reference.map(|b| b.0);
    // Detectors are built once; vk ones open their device here.
    let defaults = a.method.params(None)?;
    let mut dropped = vec![];
    let mut detectors: Vec<Detector> = vec![];
    for &b in &backends {
        match Detector::new(b, defaults) {
            Ok(d) => detectors.push(d),
            Err(e) if may_drop(b, chosen_here) => {
                println!("obsdet bench: {b}: {e}; going on without it");
                dropped.push(Dropped { backend: b.name().into(), error: e.to_string() });
            }
            Err(e) => return Err(e),
        }
    }
    backends.retain(|b| detectors.iter().any(|d| d.backend() == *b));
    let mut reference_detector = reference.map(|r| Detector::new(r, defaults)).transpose()?;
    std::fs::create_dir_all(&a.out).map_err(|e| Error::io(&a.out, e))?;

    let frames_total: usize = logs.iter().map(|l| l.frames.len()).sum();
    #[cfg(feature = "vulkan")]
    let devices: Vec<record::Device> =
        detectors.iter_mut().filter_map(|d| d.engine().map(|e| system::device(e.info()))).collect();
    #[cfg(not(feature = "vulkan"))]
    let devices = vec![];
    let mut record = Record {
        partial: true,
        runs_planned: frames_total * backends.len(),
        system: system::system(devices),
        backends: backends.iter().map(|b| b.name().to_string()).collect(),
        reference: reference.map(|r| r.name().to_string()),
        repeat: a.repeat,
        dropped,
        ..Record::default()
    };
    let mut agreements: Vec<Agreement> = vec![];
    println!(
        "obsdet bench: {} log(s), {frames_total} frame(s), backends {}, repeat {}",
        logs.len(),
        record.backends.join(", "),
        a.repeat
    );
    if let (Some(r), Some(first)) = (reference_detector.as_mut(), logs.first().map(|l| &l.frames[0])) {
        estimate_reference(&a, &camera_of(&a, &scenes, first), r, first, frames_total)?;
    }

    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    // The first Ctrl-C finishes the current detection and writes a partial
    // report; a second one exits at once.
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        eprintln!("\nobsdet bench: stopping after the current detection (Ctrl-C again to quit now)");
    });
    let steps = frames_total * (backends.len() + usize::from(reference.is_some()));
    let bar = crate::args::progress(steps, false);

    // A report exists from the start: a kill at any point leaves one marked partial.
    write_outputs(&a.out, &mut record, &agreements)?;
    'logs: for log in &logs {
        for path in &log.frames {
            bar.set_message(format!("{}: loading {}", log.name, path.display()));
            let frame = camera_of(&a, &scenes, path).load(path)?;
            let params = a.method.params(frame.camera.as_ref())?;
            let first_frame = record.frames.is_empty();
            let index = record.frames.len();
            record.frames.push(FrameInfo {
                log: log.name.clone(),
                path: path.display().to_string(),
                width: frame.cloud.width(),
                height: frame.cloud.height(),
                valid: frame.cloud.valid_count(),
                np: obsdet::detector::np(&frame.cloud, &params.derived()),
                ht: params.ht,
                hmax: params.hmax,
                theta_deg: params.theta_deg,
                focal: params.focal,
            });
            let reference_mask = match reference_detector.as_mut() {
                Some(r) => {
                    bar.set_message(format!("{}: reference {}", log.name, r.backend()));
                    r.set_params(params)?;
                    let mask = r.detect(&frame.cloud)?.mask;
                    bar.inc(1);
                    Some(mask)
                }
                None => None,
            };
            bar.set_message(format!("{}: the paper's options on {}", log.name, file_name(path)));
            record.options.extend(options::run(index, &frame.cloud, params, a.repeat)?);
            for detector in &mut detectors {
                detector.set_params(params)?;
                bar.set_message(format!("{}: {} on {}", log.name, detector.backend(), file_name(path)));
                let mut run = Run {
                    frame: index,
                    backend: detector.backend().name().into(),
                    obstacles: 0,
                    ms: vec![],
                    stages: vec![],
                };
                let mut mask = None;
                for _ in 0..a.repeat {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let d = match detector.detect(&frame.cloud) {
                        Ok(d) => d,
                        Err(e) if may_drop(detector.backend(), chosen_here) => {
                            let b = detector.backend();
                            bar.suspend(|| println!("obsdet bench: {b}: {e}; going on without it"));
                            record.dropped.push(Dropped { backend: b.name().into(), error: e.to_string() });
                            // Its runs not made yet are no longer planned.
                            let done = record.runs.iter().filter(|r| r.backend == b.name()).count();
                            record.runs_planned -= frames_total - done;
                            break;
                        }
                        Err(e) => return Err(e),
                    };
                    run.ms.push(d.ms);
                    run.stages.extend(d.stages.map(Stages::from));
                    run.obstacles = d.mask.count();
                    mask = Some(d.mask);
                }
                if run.ms.len() == a.repeat {
                    if let (Some(m), Some(r)) = (&mask, &reference_mask) {
                        agreements.push(Agreement {
                            frame: index,
                            backend: run.backend.clone(),
                            reference_pixels: r.count(),
                            found: m.count_common(r),
                            extra: m.count_not_in(r),
                        });
                        if first_frame {
                            let image = a.out.join(format!("compare-{}.png", run.backend));
                            let (picture, _) = crate::legend::with_legend(
                                &Rgb::from_depth(&frame.cloud).compare(m, r)?,
                                &crate::legend::COMPARE,
                            );
                            io::png::write_rgb(&image, &picture)?;
                        }
                    }
                    record.runs.push(run);
                    record.runs_done += 1;
                    bar.inc(1);
                }
                write_outputs(&a.out, &mut record, &agreements)?;
                if stop.load(Ordering::SeqCst) {
                    break 'logs;
                }
            }
            detectors.retain(|d| !record.dropped.iter().any(|x| x.backend == d.backend().name()));
        }
    }
    bar.finish_and_clear();
    record.partial = record.runs_done < record.runs_planned;
    write_outputs(&a.out, &mut record, &agreements)?;
    print!("{}", tables::table_iv(&record));
    println!();
    print!("{}", tables::table_ii(&record));
    if record.reference.is_some() {
        println!();
        print!("{}", tables::fidelity(&record));
    }
    println!();
    print!("{}", options::table(&record));
    println!(
        "\nwrote table-iv.md, table-ii.md, options.md, {}report.json to {}/",
        plots_written(&record),
        a.out.display()
    );
    if record.partial {
        eprintln!(
            "obsdet bench: stopped; the report is partial ({} of {} runs)",
            record.runs_done, record.runs_planned
        );
        std::process::exit(130);
    }
    Ok(())
}

fn file_name(path: &Path) -> String {
    path.file_name().map_or(String::new(), |n| n.to_string_lossy().to_string())
}

fn plots_written(r: &Record) -> &'static str {
    match (plots::font(), r.reference.is_some()) {
        (Ok(()), true) => "fidelity.md, compare-*.png, times.png, points.png, ",
        (Ok(()), false) => "times.png, points.png, ",
        (Err(_), true) => "fidelity.md, compare-*.png, ",
        (Err(_), false) => "",
    }
}

/// Every file of the report from what is measured so far.
fn write_outputs(out: &Path, record: &mut Record, agreements: &[Agreement]) -> Result<()> {
    record.tabulate(agreements);
    // Written aside and renamed, so a reader never sees half a file.
    let write = |name: &str, text: String| io::atomic::write(&out.join(name), text.as_bytes());
    write("table-iv.md", tables::table_iv(record))?;
    write("table-ii.md", tables::table_ii(record))?;
    write("options.md", options::table(record))?;
    if record.reference.is_some() {
        write("fidelity.md", tables::fidelity(record))?;
    }
    write("report.json", serde_json::to_string_pretty(record).expect("a record always serializes") + "\n")?;
    match plots::font() {
        Ok(()) => {
            plots::times(&out.join("times.png"), record)?;
            plots::points(&out.join("points.png"), record)?;
        }
        Err(why) => {
            static WARNED: std::sync::Once = std::sync::Once::new();
            WARNED.call_once(|| eprintln!("obsdet bench: times.png and points.png not drawn: {why}"));
        }
    }
    Ok(())
}

/// Prints how long the untimed reference will take, from one detection on
/// the first frame at half resolution (a quarter of the points, each with
/// about a quarter of the neighbours: 16× less work).
fn estimate_reference(
    a: &BenchArgs,
    camera: &CameraArgs,
    reference: &mut Detector,
    first: &Path,
    frames: usize,
) -> Result<()> {
    let frame = camera.load(first)?;
    let half = frame.cloud.decimated(2)?;
    let mut params = a.method.params(frame.camera.as_ref())?;
    params.focal /= 2.0;
    reference.set_params(params)?;
    let start = Instant::now();
    reference.detect(&half)?;
    let estimate_s = start.elapsed().as_secs_f64() * 16.0 * frames as f64;
    println!(
        "reference {}: about {estimate_s:.1} s for {frames} frame(s), untimed (estimated from {} at half resolution)",
        reference.backend(),
        file_name(first)
    );
    Ok(())
}
