use clap::Args;
use obsdet::Result;

/// List every Vulkan device: type, driver, Vulkan version, subgroup size
/// and range, work-group and push-constant limits, timestamps, and how the
/// kernels are laid out on it (`OBSDET_VK_LANES` overrides the lanes).
/// With a bag: its topics, their types and message counts.
#[derive(Args, Debug)]
pub struct InfoArgs {
    /// A rosbag2 bag (.mcap, .db3, or a folder with metadata.yaml).
    #[arg(value_name = "BAG")]
    pub bag: Option<std::path::PathBuf>,
}

pub fn run(a: InfoArgs) -> Result<()> {
    match &a.bag {
        Some(path) => {
            let bag = obsdet::ros::Bag::open(path)?;
            println!("{}: {} topics", path.display(), bag.topics().len());
            for line in crate::bags::describe(&bag) {
                println!("  {line}");
            }
            Ok(())
        }
        None => devices(),
    }
}

#[cfg(not(feature = "vulkan"))]
fn devices() -> Result<()> {
    println!("this obsdet was built without the `vulkan` feature: CPU backends only");
    Ok(())
}

#[cfg(feature = "vulkan")]
fn devices() -> Result<()> {
    let lanes = obsdet::vk::Options::from_env()?.lanes;
    let devices = match obsdet::vk::devices() {
        Ok(d) => d,
        Err(e) => {
            println!("no Vulkan device: {e}; CPU backends only");
            return Ok(());
        }
    };
    if devices.is_empty() {
        println!("no Vulkan device: the loader found none; CPU backends only");
    }
    for d in devices {
        println!("[{}] {} ({})", d.index, d.name, d.kind);
        println!("    driver: {}, Vulkan {}", d.driver, d.api_version);
        println!(
            "    subgroup size {} (range {}..={}, {}), max work-group {} invocations ({} in x)",
            d.subgroup_size,
            d.subgroup_min,
            d.subgroup_max,
            if d.subgroup_control { "can be required" } else { "fixed" },
            d.max_workgroup_invocations,
            d.max_workgroup_size_x
        );
        let ts = if d.timestamp_bits > 0 {
            format!("{} valid bits, {} ns per tick", d.timestamp_bits, d.timestamp_period)
        } else {
            "none".into()
        };
        println!(
            "    push constants {} bytes, storage buffers up to {} MiB, timestamps: {ts}",
            d.max_push_constants,
            d.max_storage_buffer_range >> 20
        );
        let shape = obsdet::vk::pipeline::Shape::for_device(&d, lanes);
        println!(
            "    kernels laid out for {} lanes: work-groups of {}{}",
            shape.lanes,
            shape.workgroup,
            if shape.required { ", subgroup size required" } else { "" }
        );
    }
    Ok(())
}
