//! What the numbers were measured on.
use super::record::{Device, System};

/// A Vulkan device as the report names it.
#[cfg(feature = "vulkan")]
pub fn device(d: &obsdet::vk::DeviceInfo) -> Device {
    Device {
        name: d.name.clone(),
        kind: d.kind.clone(),
        driver: d.driver.clone(),
        api_version: d.api_version.clone(),
        subgroup_size: d.subgroup_size,
    }
}

pub fn system(devices: Vec<Device>) -> System {
    System {
        obsdet: env!("CARGO_PKG_VERSION").into(),
        git_revision: env!("OBSDET_GIT_REVISION").into(),
        cpu: cpu_model(),
        threads: rayon::current_num_threads(),
        devices,
    }
}

/// The CPU's model name from /proc/cpuinfo (Linux), else the architecture.
fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string())
}
