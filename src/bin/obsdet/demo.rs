use clap::Args;
use obsdet::io::{self, camera::CameraFile, depth};
use obsdet::render::Rgb;
use obsdet::{Backend, Cloud, Detection, Detector, Params, Result};
use std::path::PathBuf;

/// The bundled real frame (PCL's milk_cartoon, Kinect v1; data/README.md).
const FRAME: &[u8] = include_bytes!("../../../data/milk_cartoon_depth_mm.png");
const CAMERA: &str = include_str!("../../../data/cameras/milk_cartoon_depth_mm.toml");

/// Run every backend on a bundled Kinect frame, write its mask and overlay,
/// and print a timing table.
#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Folder for mask.png, overlay.png and compare.png.
    #[arg(long, value_name = "DIR", default_value = "obsdet-demo")]
    pub out: PathBuf,
}

pub fn run(a: DemoArgs) -> Result<()> {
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
    // cpu-single first: the other rows compare with it.
    let mut backends =
        vec![Backend::CpuSingle, Backend::CpuMulti, Backend::Cpu, Backend::CpuK1, Backend::CpuK2, Backend::CpuFull];
    backends.extend(vulkan_backends());
    println!("\n| backend    | policy            |      ms | obstacles |  points/ms | vs cpu-single |");
    println!("|------------|-------------------|--------:|----------:|-----------:|--------------:|");
    let mut runs: Vec<Detection> = Vec::new();
    for b in backends {
        // The vk rows are there because a device is: when one fails (out of
        // memory, device lost), the demo says so and goes on with the CPU.
        let d = match Detector::new(b, params).and_then(|mut d| d.detect(&cloud)) {
            Ok(d) => d,
            Err(e) if b.kernel().is_some() => {
                println!("| {:<10} | failed: {e}; going on with the CPU backends", b.name());
                continue;
            }
            Err(e) => return Err(e),
        };
        let single_ms = runs.first().map_or(d.ms, |s: &Detection| s.ms);
        println!(
            "| {:<10} | {:<17} | {:>7.1} | {:>9} | {:>10.3e} | {:>12.2}× |",
            d.backend.name(),
            d.backend.policy().to_string(),
            d.ms,
            d.mask.count(),
            d.points_per_ms(),
            single_ms / d.ms
        );
        std::io::Write::flush(&mut std::io::stdout()).ok();
        runs.push(d);
    }
    for d in runs.iter().filter(|d| d.stages.is_some()) {
        println!("{}: {}", d.backend, d.stages.unwrap());
    }
    let best = runs.iter().find(|d| d.backend == Backend::best_available()).expect("best backend ran");
    let full = runs.iter().find(|d| d.backend == Backend::CpuFull).expect("cpu-full ran");
    std::fs::create_dir_all(&a.out).map_err(|e| obsdet::Error::io(&a.out, e))?;
    let base = Rgb::from_depth(&cloud);
    io::png::write_mask(&a.out.join("mask.png"), &best.mask)?;
    io::png::write_rgb(&a.out.join("overlay.png"), &base.overlay(&best.mask)?)?;
    io::png::write_rgb(&a.out.join("compare.png"), &base.compare(&best.mask, &full.mask)?)?;
    println!(
        "\n{}: recall {:.1} % of cpu-full's obstacles. Wrote mask.png, overlay.png and compare.png (blue: both, red: cpu-full only) to {}/",
        best.backend,
        100.0 * best.mask.count_common(&full.mask) as f64 / full.mask.count().max(1) as f64,
        a.out.display()
    );
    Ok(())
}

/// The vk backends when a GPU is there (or OBSDET_VK_DEVICE names a
/// device). Without one, or with only CPU devices (lavapipe), one line says
/// why and the demo goes on with the CPU.
/// Only the device list is read here: each vk detector opens its own.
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
