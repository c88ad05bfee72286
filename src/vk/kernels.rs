//! The paper's three kernels, vk-fast, and the command buffer of one
//! frame: upload (region copies) → dispatches → readback.
use super::memory::Buffer;
use super::pipeline::Push;
use super::profile::Profiler;
use super::upload::{PaddedLayout, SENTINEL};
use crate::window::{WindowPolicy, FIXED_SIZE};
use ash::vk;

/// K1, K2, K3 of the paper and vk-fast, each the twin of a CPU backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kernel {
    K1,
    K2,
    K3,
    /// The `proper` policy decided per pixel with tile pruning (the GPU
    /// twin of the `cpu` backend): four passes.
    Fast,
}

/// What a pass's dispatch covers: one work-group per pixel (the paper's
/// kernels), or one invocation per tile, tile row or pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Grid {
    GroupPerPixel,
    PerTile,
    PerTileRow,
    PerPixel,
}

/// vk-fast's tile side (`TILE` in glsl/fast.glsl).
pub const TILE: u32 = 8;

impl Grid {
    /// Work-groups to dispatch for a `width × height` image.
    pub fn groups(self, width: u32, height: u32, workgroup: u32) -> [u32; 3] {
        let (across, down) = (width.div_ceil(TILE), height.div_ceil(TILE));
        match self {
            Grid::GroupPerPixel => [width, height, 1],
            Grid::PerTile => [across.div_ceil(workgroup), down, 1],
            Grid::PerTileRow => [down.div_ceil(workgroup), 1, 1],
            Grid::PerPixel => [width.div_ceil(workgroup), height, 1],
        }
    }
}

impl Kernel {
    pub const ALL: [Kernel; 4] = [Kernel::K1, Kernel::K2, Kernel::K3, Kernel::Fast];

    /// The passes in dispatch order: SPIR-V and grid of each.
    pub fn passes(self) -> &'static [(&'static [u32], Grid)] {
        use crate::shaders::*;
        match self {
            Kernel::K1 => &[(K1_FIXED, Grid::GroupPerPixel)],
            Kernel::K2 => &[(K2_CLASSES, Grid::GroupPerPixel)],
            Kernel::K3 => &[(K3_PROPER, Grid::GroupPerPixel)],
            Kernel::Fast => &[
                (FAST_TILES, Grid::PerTile),
                (FAST_ROWS, Grid::PerTileRow),
                (FAST_UP, Grid::PerPixel),
                (FAST_DOWN, Grid::PerPixel),
            ],
        }
    }

    pub fn policy(self) -> WindowPolicy {
        match self {
            Kernel::K1 => WindowPolicy::Fixed(FIXED_SIZE),
            Kernel::K2 => WindowPolicy::Classes,
            Kernel::K3 | Kernel::Fast => WindowPolicy::Proper,
        }
    }
}

/// Bytes of vk-fast's scratch buffer (layout in glsl/fast.glsl): per pixel
/// 4 words, per tile 12, per tile row 2.
pub fn scratch_bytes(width: u32, height: u32) -> u64 {
    let (w, h) = (width as u64, height as u64);
    let (across, down) = (w.div_ceil(TILE as u64), h.div_ceil(TILE as u64));
    4 * (4 * w * h + 12 * across * down + 2 * down)
}

/// The buffers one frame size needs.
pub struct FrameBuffers {
    pub layout: PaddedLayout,
    pub cloud: Buffer,
    pub staging: Buffer,
    pub marks: Buffer,
    pub readback: Buffer,
    /// vk-fast's windows and tile bounds.
    pub scratch: Buffer,
    /// The padding still has to be filled (first frame of this size).
    pub needs_sentinel: bool,
}

/// Bytes of the mark buffer: one per pixel, in whole words.
pub fn mark_bytes(width: u32, height: u32) -> u64 {
    (width as u64 * height as u64).div_ceil(4) * 4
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

/// Records one frame: sentinel fill (once), row copies, mark clearing,
/// the dispatches (each pass sees the previous one's writes) and the mark
/// readback, with timestamps between stages.
#[allow(clippy::too_many_arguments)]
pub fn record(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    frame: &mut FrameBuffers,
    passes: &[(vk::Pipeline, [u32; 3])],
    pipeline_layout: vk::PipelineLayout,
    set: vk::DescriptorSet,
    push: &Push,
    profiler: Option<&Profiler>,
) {
    let compute =
        (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE);
    let transfer = (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_WRITE);
    let l = frame.layout;
    // SAFETY: `cmd` is in the recording state; every handle is alive until
    // the frame's fence signals (the engine waits before reuse or drop).
    unsafe {
        if let Some(p) = profiler {
            device.cmd_reset_query_pool(cmd, p.pool, 0, super::profile::STAMPS);
            device.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, p.pool, 0);
        }
        if frame.needs_sentinel {
            device.cmd_fill_buffer(cmd, frame.cloud.raw, 0, vk::WHOLE_SIZE, SENTINEL);
            barrier(device, cmd, transfer, transfer);
            frame.needs_sentinel = false;
        }
        device.cmd_copy_buffer(cmd, frame.staging.raw, frame.cloud.raw, &l.regions());
        device.cmd_fill_buffer(cmd, frame.marks.raw, 0, vk::WHOLE_SIZE, 0);
        barrier(device, cmd, transfer, compute);
        if let Some(p) = profiler {
            device.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TRANSFER, p.pool, 1);
        }
        device.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::COMPUTE, pipeline_layout, 0, &[set], &[]);
        device.cmd_push_constants(cmd, pipeline_layout, vk::ShaderStageFlags::COMPUTE, 0, bytemuck::bytes_of(push));
        for (i, &(pipeline, [x, y, z])) in passes.iter().enumerate() {
            if i > 0 {
                barrier(device, cmd, compute, compute);
            }
            device.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
            device.cmd_dispatch(cmd, x, y, z);
        }
        if let Some(p) = profiler {
            device.cmd_write_timestamp(cmd, vk::PipelineStageFlags::COMPUTE_SHADER, p.pool, 2);
        }
        barrier(
            device,
            cmd,
            (vk::PipelineStageFlags::COMPUTE_SHADER, vk::AccessFlags::SHADER_WRITE),
            (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::TRANSFER_READ),
        );
        let size = frame.marks.size;
        device.cmd_copy_buffer(
            cmd,
            frame.marks.raw,
            frame.readback.raw,
            &[vk::BufferCopy { src_offset: 0, dst_offset: 0, size }],
        );
        barrier(device, cmd, transfer, (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ));
        if let Some(p) = profiler {
            device.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TRANSFER, p.pool, 3);
        }
    }
}
