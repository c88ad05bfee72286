use crate::args::LevelArgs;
use crate::legend::with_legend;
use clap::Args;
use obsdet::io::{self, camera::CameraFile, depth};
use obsdet::render::{self, Rgb};
use obsdet::{Backend, Cloud, Detection, Detector, Level, Params, Result};
use std::path::{Path, PathBuf};

/// The bundled real frame (PCL's milk_cartoon, Kinect v1; data/README.md).
const FRAME: &[u8] = include_bytes!("../../../data/milk_cartoon_depth_mm.png");
const CAMERA: &str = include_str!("../../../data/cameras/milk_cartoon_depth_mm.toml");

/// Obstacles on a bundled Kinect frame: first the definition (cpu-full)
/// in the level frame with its pictures, within seconds; then the paper's
/// backends and their timing table (skip them with --quick).
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Folder for mask.png, overlay.png, frames.png and compare.png.
    #[arg(long, value_name = "DIR", default_value = "obsdet-demo")]
    pub out: PathBuf,
    /// Only the quick answer and its pictures, without the paper's slow
    /// baselines (cpu-single and cpu-multi take tens of seconds).
    #[arg(long)]
    pub quick: bool,
    #[command(flatten)]
    pub level: LevelArgs,
}

pub fn run(a: DemoArgs) -> Result<()> {
    // The output folder is checked before any work.
    std::fs::create_dir_all(&a.out).map_err(|e| obsdet::Error::io(&a.out, e))?;
    io::atomic::write(&a.out.join(".obsdet-demo-check"), b"")?;
    let _ = std::fs::remove_file(a.out.join(".obsdet-demo-check"));
    let mut plan = a.level.plan(Backend::CpuFull)?;
    let camera: CameraFile = toml::from_str(CAMERA).expect("the bundled camera file parses");
    let image = io::png::decode_u16("bundled milk_cartoon_depth_mm.png", FRAME)?;
    let cloud = Cloud::from_depth(
        image.width,
        image.height,
        &depth::scale_depth(&image, camera.depth_scale)?,
        &camera.pinhole()?,
    )?;
    let params = Params { focal: camera.fy, ..obsdet::Preset::Kinect.params() };
    println!(
        "obsdet demo: milk_cartoon (Kinect v1, {}×{}, {} valid points), H_T {} m, H_max {} m, θ_T {}°, f {} px",
        cloud.width(),
        cloud.height(),
        cloud.valid_count(),
        params.ht,
        params.hmax,
        params.theta_deg,
        params.focal
    );
    // The answer: the definition in the level frame, against the camera frame.
    let mut full = Detector::new(Backend::CpuFull, params)?;
    let level = full.detect_with(&cloud, plan.for_frame(Path::new("milk_cartoon")))?;
    let camera_frame = full.detect_with(&cloud, Level::Camera)?;
    let given = match level.level.is_camera() {
        true => Level::Camera,
        false => Level::Given(level.level.down),
    };
    let proper = Detector::new(Backend::Cpu, params)?.detect_with(&cloud, given)?;
    println!("\n{}", crate::args::describe_level(&level.level));
    let on_plane = |d: &Detection| -> String {
        match &level.level.plane {
            Some(p) => {
                let floor: Vec<usize> =
                    (0..cloud.len()).filter(|&i| cloud.is_valid(i) && p.holds(cloud.point(i))).collect();
                let marked = floor.iter().filter(|&&i| d.mask.data[i] != 0).count();
                format!(", {:.1} % of the floor plane's points", 100.0 * marked as f64 / floor.len().max(1) as f64)
            }
            None => String::new(),
        }
    };
    for (what, d) in [("level frame ", &level), ("camera frame", &camera_frame)] {
        println!("cpu-full, {what}: {:>7} obstacles{} in {:.1} ms", d.mask.count(), on_plane(d), d.ms);
    }
    println!(
        "cpu (proper windows), level frame: {} obstacles in {:.1} ms, recall {:.1} % of cpu-full's",
        proper.mask.count(),
        proper.ms,
        100.0 * proper.mask.count_common(&level.mask) as f64 / level.mask.count().max(1) as f64
    );
    let base = Rgb::from_depth(&cloud);
    io::png::write_mask(&a.out.join("mask.png"), &level.mask)?;
    io::png::write_rgb(&a.out.join("overlay.png"), &base.overlay(&level.mask)?)?;
    let (frames, font) = with_legend(&base.frames(&camera_frame.mask, &level.mask)?, &crate::legend::FRAMES);
    io::png::write_rgb(&a.out.join("frames.png"), &frames)?;
    let (compare, _) = with_legend(
        &base.compare(&proper.mask, &level.mask)?,
        &[(render::BOTH, "cpu and cpu-full"), (render::ONLY_REFERENCE, "cpu-full only")],
    );
    io::png::write_rgb(&a.out.join("compare.png"), &compare)?;
    println!(
        "wrote mask.png, overlay.png (level frame), frames.png (camera against level frame) and compare.png \
         (proper windows against the definition) to {}/",
        a.out.display()
    );
    if let Some(why) = font {
        println!("(the legends have no text: {why})");
    }
    if a.quick {
        return Ok(());
    }
    baselines(&cloud, params)
}

/// The paper's configuration (camera frame) on every backend, timed.
fn baselines(cloud: &Cloud, params: Params) -> Result<()> {
    // cpu-single first: the other rows compare with it.
    let mut backends =
        vec![Backend::CpuSingle, Backend::CpuMulti, Backend::Cpu, Backend::CpuK1, Backend::CpuK2, Backend::CpuFull];
    backends.extend(vulkan_backends());
    println!("\nThe paper's backends, camera frame (option 1); `obsdet demo --quick` skips them:");
    let bar = crate::args::progress(backends.len(), false);
    let mut rows = vec![];
    let mut single_ms = None;
    for b in backends {
        bar.set_message(b.name());
        // The vk rows are there because a device is: when one fails (out of
        // memory, device lost), the demo says so and goes on with the CPU.
        let d = match Detector::new(b, params).and_then(|mut d| d.detect(cloud)) {
            Ok(d) => d,
            Err(e) if b.kernel().is_some() => {
                rows.push(format!("| {:<10} | failed: {e}; going on with the CPU backends", b.name()));
                bar.inc(1);
                continue;
            }
            Err(e) => return Err(e),
        };
        let single = *single_ms.get_or_insert(d.ms);
        rows.push(format!(
            "| {:<10} | {:<17} | {:>7.1} | {:>9} | {:>10.3e} | {:>12.2}× |",
            d.backend.name(),
            d.backend.policy().to_string(),
            d.ms,
            d.mask.count(),
            d.points_per_ms(),
            single / d.ms
        ));
        if let Some(stages) = d.stages {
            rows.push(format!("|            | {}: {stages}", d.backend));
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    println!("| backend    | policy            |      ms | obstacles |  points/ms | vs cpu-single |");
    println!("|------------|-------------------|--------:|----------:|-----------:|--------------:|");
    for row in rows {
        println!("{row}");
    }
    Ok(())
}

/// The vk backends when a GPU is there (or OBSDET_VK_DEVICE names a
/// device). Without one, or with only CPU devices (lavapipe), one line says
/// why and the demo goes on with the CPU.
/// Only the device list is read here: each vk detector opens its own.
#[cfg(not(feature = "vulkan"))]
pub fn vulkan_backends() -> Vec<Backend> {
    println!("vulkan: this obsdet was built without the `vulkan` feature; running the CPU backends only");
    vec![]
}

/// (With the `vulkan` feature.)
#[cfg(feature = "vulkan")]
pub fn vulkan_backends() -> Vec<Backend> {
    // A device named in OBSDET_VK_DEVICE is used even when it is a CPU one.
    let named = std::env::var_os("OBSDET_VK_DEVICE").is_some();
    match obsdet::vk::devices() {
        Ok(devices) if named || devices.iter().any(|d| d.kind != "cpu") => Backend::VULKAN.to_vec(),
        Ok(devices) if !devices.is_empty() => {
            let names: Vec<_> = devices.iter().map(|d| d.name.as_str()).collect();
            println!(
                "vulkan: {} is a CPU device; the demo skips the vk backends there (`obsdet detect --backend vk-fast` runs them)",
                names.join(", ")
            );
            vec![]
        }
        Ok(_) => {
            println!("vulkan: no device found; running the CPU backends only");
            vec![]
        }
        Err(e) => {
            println!("{e}; running the CPU backends only");
            vec![]
        }
    }
}
