//! One frame's command buffer: sentinel fill (first frame of a size), the
//! padded upload by region copies, mark clearing, a kernel's dispatches and
//! the mark readback, with timestamps between stages.
use super::kernels::Kernel;
use super::layout::Push;
use super::memory::Buffer;
use super::names::Names;
use super::profile::Profiler;
use super::upload::{PaddedLayout, SENTINEL};
use ash::vk;

/// A slot's buffers for one image size (made again when the size changes).
pub struct SizedBuffers {
    /// The padded planes' layout.
    pub layout: PaddedLayout,
    /// The padded cloud on the device.
    pub cloud: Buffer,
    /// The host's copy the region copies read.
    pub staging: Buffer,
    /// The marks on the device.
    pub marks: Buffer,
    /// The host's copy of the marks.
    pub readback: Buffer,
    /// vk-fast's windows and tile bounds.
    pub scratch: Buffer,
    /// Whether `cloud`, `staging` and `scratch` are sized for the padded
    /// image (false: placeholders, for vk-full).
    pub with_cloud: bool,
    /// The padding still has to be filled (first frame of this size).
    pub needs_sentinel: bool,
}

fn barrier(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    src: (vk::PipelineStageFlags, vk::AccessFlags),
    dst: (vk::PipelineStageFlags, vk::AccessFlags),
) {
    let b = [vk::MemoryBarrier::default().src_access_mask(src.1).dst_access_mask(dst.1)];
    // SAFETY: recording into a command buffer in the recording state.
    unsafe { device.cmd_pipeline_barrier(cmd, src.0, dst.0, vk::DependencyFlags::empty(), &b, &[], &[]) };
}

/// What one frame runs: a kernel's pipelines with their work-group counts,
/// the bindings and constants they read, and the planes uploaded.
pub struct Work<'a> {
    /// The kernel whose passes run.
    pub kernel: Kernel,
    /// `kernel`'s pipelines and work-group counts, pass by pass.
    pub passes: &'a [(vk::Pipeline, [u32; 3])],
    /// The layout the pipelines were made with.
    pub pipeline_layout: vk::PipelineLayout,
    /// The slot's descriptor set.
    pub set: vk::DescriptorSet,
    /// The frame's constants.
    pub push: &'a Push,
    /// Coordinate planes in the staging buffer (3, or 4 in the level frame).
    pub planes: u32,
    /// Labels each stage as a command region.
    pub names: &'a Names,
}

/// Records one frame into `cmd`: sentinel fill (once), row copies, mark
/// clearing, the dispatches (each pass sees the previous one's writes) and
/// the mark readback, with timestamps between stages when profiling.
pub fn record(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    buffers: &mut SizedBuffers,
    work: &Work,
    profiler: Option<&Profiler>,
) {
    let Work { kernel, passes, pipeline_layout, set, push, planes, names } = *work;
    let compute =
        (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE);
    let transfer = (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE);
    let l = buffers.layout;
    // SAFETY: `cmd` is in the recording state; every handle is alive until
    // the frame's fence signals (the engine waits before reuse or drop).
    unsafe {
        if let Some(p) = profiler {
            device.cmd_reset_query_pool(cmd, p.pool, 0, super::profile::STAMPS);
            device.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, p.pool, 0);
        }
        names.begin(cmd, "upload");
        if kernel.reads_cloud() && buffers.needs_sentinel {
            device.cmd_fill_buffer(cmd, buffers.cloud.raw, 0, vk::WHOLE_SIZE, SENTINEL);
            barrier(device, cmd, transfer, transfer);
            buffers.needs_sentinel = false;
        }
        if kernel.reads_cloud() {
            device.cmd_copy_buffer(cmd, buffers.staging.raw, buffers.cloud.raw, &l.regions(planes));
        }
        device.cmd_fill_buffer(cmd, buffers.marks.raw, 0, vk::WHOLE_SIZE, 0);
        barrier(device, cmd, transfer, compute);
        names.end(cmd);
        if let Some(p) = profiler {
            device.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TRANSFER, p.pool, 1);
        }
        device.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::COMPUTE, pipeline_layout, 0, &[set], &[]);
        device.cmd_push_constants(cmd, pipeline_layout, vk::ShaderStageFlags::COMPUTE, 0, bytemuck::bytes_of(push));
        for (i, (&(pipeline, [x, y, z]), pass)) in passes.iter().zip(kernel.passes()).enumerate() {
            if i > 0 {
                barrier(device, cmd, compute, compute);
            }
            names.begin(cmd, pass.name);
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
            device.cmd_dispatch(cmd, x, y, z);
            names.end(cmd);
            if let Some(p) = profiler {
                device.cmd_write_timestamp(cmd, vk::PipelineStageFlags::COMPUTE_SHADER, p.pool, 2 + i as u32);
            }
        }
        let last = 2 + passes.len() as u32;
        barrier(
            device,
            cmd,
            (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_WRITE),
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_READ),
        );
        let size = buffers.marks.size;
        names.begin(cmd, "readback");
        device.cmd_copy_buffer(
            cmd,
            buffers.marks.raw,
            buffers.readback.raw,
            &[vk::BufferCopy { src_offset: 0, dst_offset: 0, size }],
        );
        barrier(device, cmd, transfer, (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ));
        names.end(cmd);
        if let Some(p) = profiler {
            device.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TRANSFER, p.pool, last);
        }
    }
}
