//! The paper's three kernels, vk-fast, and the command buffer of one
//! frame: upload (region copies) → dispatches → readback.
use super::memory::Buffer;
use super::pipeline::Push;
use super::profile::Profiler;
use super::upload::{PaddedLayout, SENTINEL};
use ash::vk;

pub use crate::backend::Kernel;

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

// Every frame's stamps fit the profiler's query pool.
const _: () = {
    let mut i = 0;
    while i < Kernel::ALL.len() {
        assert!(Kernel::ALL[i].passes().len() <= super::profile::MAX_DISPATCHES);
        i += 1;
    }
};

/// One dispatch of a kernel: its shader (named after its glsl/ file), its
/// SPIR-V and its grid.
#[derive(Clone, Copy, Debug)]
pub struct Pass {
    pub name: &'static str,
    pub spirv: &'static [u32],
    pub grid: Grid,
}

impl Kernel {
    /// The passes in dispatch order.
    pub const fn passes(self) -> &'static [Pass] {
        use crate::shaders::*;
        match self {
            Kernel::K1 => &[Pass { name: "k1_fixed", spirv: K1_FIXED, grid: Grid::GroupPerPixel }],
            Kernel::K2 => &[Pass { name: "k2_classes", spirv: K2_CLASSES, grid: Grid::GroupPerPixel }],
            Kernel::K3 => &[Pass { name: "k3_proper", spirv: K3_PROPER, grid: Grid::GroupPerPixel }],
            Kernel::Fast => &[
                Pass { name: "fast_tiles", spirv: FAST_TILES, grid: Grid::PerTile },
                Pass { name: "fast_rows", spirv: FAST_ROWS, grid: Grid::PerTileRow },
                Pass { name: "fast_up", spirv: FAST_UP, grid: Grid::PerPixel },
                Pass { name: "fast_down", spirv: FAST_DOWN, grid: Grid::PerPixel },
            ],
        }
    }
}

/// Bytes of vk-fast's scratch buffer (layout in glsl/fast.glsl): per pixel
/// 4 words, per tile 12, per tile row 2.
pub fn scratch_bytes(width: u32, height: u32) -> u64 {
    let (w, h) = (width as u64, height as u64);
    let (across, down) = (w.div_ceil(TILE as u64), h.div_ceil(TILE as u64));
    4 * (3 * w * h + 12 * across * down + 2 * down)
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
    planes: u32,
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
        device.cmd_copy_buffer(cmd, frame.staging.raw, frame.cloud.raw, &l.regions(planes));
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
        let size = frame.marks.size;
        device.cmd_copy_buffer(
            cmd,
            frame.marks.raw,
            frame.readback.raw,
            &[vk::BufferCopy { src_offset: 0, dst_offset: 0, size }],
        );
        barrier(device, cmd, transfer, (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ));
        if let Some(p) = profiler {
            device.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TRANSFER, p.pool, last);
        }
    }
}
