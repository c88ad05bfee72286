//! Compute pipelines from the embedded SPIR-V: one descriptor layout for
//! every kernel (cloud, marks, rounding table, scratch), the [`Push`] constants, and
//! the work-group size and lane count as specialization constants.
use super::context::DeviceInfo;
use super::error::vk_err;
use crate::error::{Error, Result};
use ash::vk;

use super::layout::{Kind, BINDINGS};
pub use super::layout::{Push, ROUNDING_ENTRIES};

/// The Vulkan descriptor type of a binding kind.
pub fn descriptor_type(kind: Kind) -> vk::DescriptorType {
    match kind {
        Kind::Storage => vk::DescriptorType::STORAGE_BUFFER,
        Kind::Uniform => vk::DescriptorType::UNIFORM_BUFFER,
    }
}

/// K3's look-up table for L lanes: the row step that makes an `rw × rh`
/// block (rw = 4j) a multiple of L cells, indexed by j mod L/4:
/// `L / gcd(4j, L)` (32 entries: L ≤ 128).
pub fn rounding_table(lanes: u32) -> [u32; ROUNDING_ENTRIES] {
    let lanes = lanes.max(4);
    let gcd = |mut a: u32, mut b: u32| {
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    };
    std::array::from_fn(|j| {
        let rw = 4 * j as u32;
        if rw == 0 {
            1
        } else {
            lanes / gcd(rw, lanes)
        }
    })
}

/// How a kernel is laid out on a device: work-group size and lanes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape {
    /// Invocations a work-group.
    pub workgroup: u32,
    /// The lane count K3's rounding and the work-group follow.
    pub lanes: u32,
    /// Whether the pipeline requires `lanes` as its subgroup size.
    pub required: bool,
}

impl Shape {
    /// Four subgroups a work-group, within the device's limits. The lane
    /// count is the device's default subgroup size (never one it does not
    /// list), or `lanes` when given (checked by [`check_lanes`]): no shader
    /// relies on the hardware's subgroups, only K3's rounding and the
    /// work-group size follow the lane count, so any count gives the same
    /// masks. The pipeline requires it as its subgroup size only when the
    /// device lists it.
    pub fn for_device(info: &DeviceInfo, lanes: Option<u32>) -> Shape {
        let lanes = lanes.unwrap_or(info.subgroup_size).clamp(1, MAX_LANES);
        let cap = info.max_workgroup_invocations.min(info.max_workgroup_size_x).max(1);
        let workgroup = (4 * lanes).min(cap);
        let required = info.subgroup_control && (info.subgroup_min..=info.subgroup_max).contains(&lanes);
        Shape { workgroup, lanes, required }
    }
}

/// The most lanes the rounding table covers.
pub const MAX_LANES: u32 = 128;

/// A lane count a layout can be made for: a power of two up to 128.
pub fn check_lanes(lanes: u32) -> Result<u32> {
    if lanes.is_power_of_two() && lanes <= MAX_LANES {
        Ok(lanes)
    } else {
        Err(Error::param("lanes", format!("{lanes}: a power of two from 1 to {MAX_LANES}")))
    }
}

/// `OBSDET_VK_LANES`: a lane count, as [`check_lanes`] takes it.
pub fn parse_lanes(text: &str) -> Result<u32> {
    let bad = || Error::param("OBSDET_VK_LANES", format!("{text:?}: a power of two from 1 to {MAX_LANES}"));
    let lanes: u32 = text.trim().parse().map_err(|_| bad())?;
    check_lanes(lanes).map_err(|_| bad())
}

/// The descriptor set layout and the pipeline layout every kernel shares.
pub struct Layouts {
    /// Set 0's layout.
    pub set_layout: vk::DescriptorSetLayout,
    /// Set 0 and the push block.
    pub pipeline_layout: vk::PipelineLayout,
}

impl Layouts {
    /// Both layouts, once the push block is known to fit the device.
    pub fn new(device: &ash::Device, info: &DeviceInfo) -> Result<Self> {
        let size = std::mem::size_of::<Push>() as u32;
        if size > info.max_push_constants {
            return Err(Error::Vulkan(format!(
                "{size} bytes of push constants exceed the device's {}",
                info.max_push_constants
            )));
        }
        let bindings: Vec<_> = BINDINGS
            .iter()
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b.binding)
                    .descriptor_type(descriptor_type(b.kind))
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        // SAFETY: create calls on a live device with local arrays.
        unsafe {
            let set_layout = device
                .create_descriptor_set_layout(&vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings), None)
                .map_err(vk_err("vkCreateDescriptorSetLayout"))?;
            let ranges = [vk::PushConstantRange::default().stage_flags(vk::ShaderStageFlags::COMPUTE).size(size)];
            let layouts = [set_layout];
            let info = vk::PipelineLayoutCreateInfo::default().set_layouts(&layouts).push_constant_ranges(&ranges);
            match device.create_pipeline_layout(&info, None) {
                Ok(pipeline_layout) => Ok(Layouts { set_layout, pipeline_layout }),
                Err(e) => {
                    device.destroy_descriptor_set_layout(set_layout, None);
                    Err(vk_err("vkCreatePipelineLayout")(e))
                }
            }
        }
    }

    /// Destroys both (no pipeline using them may be alive).
    pub fn destroy(&self, device: &ash::Device) {
        // SAFETY: no pipeline using them is alive (destroyed first).
        unsafe {
            device.destroy_pipeline_layout(self.pipeline_layout, None);
            device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

/// A compute pipeline for one kernel's SPIR-V.
pub fn compute(device: &ash::Device, layouts: &Layouts, spirv: &[u32], shape: Shape) -> Result<vk::Pipeline> {
    // SAFETY: the SPIR-V was produced by shaderc at build time; create
    // calls with local data; the module is destroyed once the pipeline is.
    unsafe {
        let module = device
            .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(spirv), None)
            .map_err(vk_err("vkCreateShaderModule"))?;
        let entries = [
            vk::SpecializationMapEntry { constant_id: 0, offset: 0, size: 4 },
            vk::SpecializationMapEntry { constant_id: 1, offset: 4, size: 4 },
        ];
        let data: [u32; 2] = [shape.workgroup, shape.lanes];
        let spec = vk::SpecializationInfo::default().map_entries(&entries).data(bytemuck::cast_slice(&data));
        let mut subgroup =
            vk::PipelineShaderStageRequiredSubgroupSizeCreateInfo::default().required_subgroup_size(shape.lanes);
        let mut stage = vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::COMPUTE)
            .module(module)
            .name(c"main")
            .specialization_info(&spec);
        if shape.required {
            stage = stage.push_next(&mut subgroup);
        }
        let info = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(layouts.pipeline_layout)];
        let result = device.create_compute_pipelines(vk::PipelineCache::null(), &info, None);
        device.destroy_shader_module(module, None);
        result.map(|p| p[0]).map_err(|(_, e)| vk_err("vkCreateComputePipelines")(e))
    }
}
