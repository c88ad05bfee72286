//! Frames in flight: each slot owns what one frame needs on the device (its
//! buffers, descriptor set, command buffer, fence and timestamp pool), so
//! the host can stage frame n+1 and read frame n−1 back while the device
//! works on frame n.
use super::context::DeviceInfo;
use super::error::vk_err;
use super::layout;
use super::memory::{Buffer, Memory};
use super::pipeline;
use super::profile::Profiler;
use super::record::SizedBuffers;
use super::upload::PaddedLayout;
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::MemoryLocation;

/// Slots an engine keeps: up to three frames in flight (upload, compute,
/// readback of three consecutive frames).
pub const SLOTS: usize = 3;

/// One frame in flight: its commands, fence, bindings and buffers.
pub struct Slot {
    /// Its descriptor set.
    pub set: vk::DescriptorSet,
    /// Its command buffer.
    pub cmd: vk::CommandBuffer,
    /// Signalled when its frame is done.
    pub fence: vk::Fence,
    /// Its timestamps, when the queue has them.
    pub profiler: Option<Profiler>,
    /// Its buffers for the last image size.
    pub buffers: Option<SizedBuffers>,
    /// vk-full's grid tables, host-written each frame: sized by the frame's
    /// content, grown when a frame needs more.
    pub full: Option<Buffer>,
    /// Submitted and not yet waited on.
    pub busy: bool,
}

impl Slot {
    /// A slot without buffers (they come with the first frame's size).
    pub fn new(
        device: &ash::Device,
        set: vk::DescriptorSet,
        cmd: vk::CommandBuffer,
        timestamps: (u32, f32),
    ) -> Result<Self> {
        // SAFETY: plain create on a live device.
        let fence =
            unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }.map_err(vk_err("vkCreateFence"))?;
        let profiler = match Profiler::new(device, timestamps.0, timestamps.1) {
            Ok(p) => p,
            Err(e) => {
                // SAFETY: the fence was never submitted.
                unsafe { device.destroy_fence(fence, None) };
                return Err(e);
            }
        };
        Ok(Slot { set, cmd, fence, profiler, buffers: None, full: None, busy: false })
    }

    /// Buffers for a `width × height` frame, reused when the size did not
    /// change. The slot must be idle.
    #[allow(clippy::too_many_arguments)]
    pub fn buffers_for(
        &mut self,
        device: &ash::Device,
        memory: &mut Memory,
        rounding: &Buffer,
        info: &DeviceInfo,
        width: u32,
        height: u32,
        with_cloud: bool,
    ) -> Result<()> {
        let fits =
            |f: &SizedBuffers| (f.layout.width, f.layout.height) == (width, height) && f.with_cloud >= with_cloud;
        if self.buffers.as_ref().is_some_and(fits) {
            return Ok(());
        }
        if let Some(old) = self.buffers.take() {
            free_buffers(memory, old);
        }
        let layout = PaddedLayout::new(width, height);
        let marks = layout::mark_bytes(width, height);
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        // TRANSFER_SRC on the marks, copied to the readback buffer, and on
        // the cloud when tests read the device copy back (`download_cloud`).
        let cloud_usage =
            if cfg!(feature = "test-hooks") { storage | vk::BufferUsageFlags::TRANSFER_SRC } else { storage };
        // vk-full reads its own tables, not the padded image: its frames
        // (a LiDAR scan is 124 k × 1, whose padding for K = 124 k windows
        // would not fit) get placeholder cloud, staging and scratch buffers.
        let sized = |bytes: u64| if with_cloud { bytes } else { 4 };
        let wanted = [
            ("cloud", sized(layout.device_bytes()), cloud_usage, MemoryLocation::GpuOnly),
            ("staging", sized(layout.staging_bytes()), vk::BufferUsageFlags::TRANSFER_SRC, MemoryLocation::CpuToGpu),
            ("marks", marks, storage | vk::BufferUsageFlags::TRANSFER_SRC, MemoryLocation::GpuOnly),
            ("readback", marks, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu),
            (
                "scratch",
                sized(layout::scratch_bytes(width, height)),
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::GpuOnly,
            ),
        ];
        // A storage binding may not exceed the device's range: refuse the
        // frame before allocating anything.
        let limit = info.max_storage_buffer_range as u64;
        if let Some((name, size, ..)) = wanted
            .iter()
            .find(|(_, size, usage, _)| usage.contains(vk::BufferUsageFlags::STORAGE_BUFFER) && *size > limit)
        {
            return Err(Error::Unsupported(format!(
                "a {width}×{height} frame needs a {} MiB {name} buffer, beyond this device's {} MiB storage buffers",
                size >> 20,
                limit >> 20
            )));
        }
        let mut made = vec![];
        for (name, size, usage, location) in wanted {
            match memory.buffer(name, size, usage, location) {
                Ok(b) => made.push(b),
                Err(e) => {
                    made.into_iter().for_each(|b| memory.free(b));
                    return Err(e);
                }
            }
        }
        let [cloud, staging, marks, readback, scratch]: [Buffer; 5] = made.try_into().ok().expect("five buffers");
        let buffers =
            SizedBuffers { layout, cloud, staging, marks, readback, scratch, with_cloud, needs_sentinel: true };
        let whole = |b: &Buffer| [vk::DescriptorBufferInfo { buffer: b.raw, offset: 0, range: vk::WHOLE_SIZE }];
        let infos = [whole(&buffers.cloud), whole(&buffers.marks), whole(rounding), whole(&buffers.scratch)];
        let writes: Vec<_> = layout::BINDINGS.iter().zip(&infos).map(|(b, info)| write(self.set, b, info)).collect();
        // SAFETY: the set is not in use: the slot is idle (its last submit
        // was waited on).
        unsafe { device.update_descriptor_sets(&writes, &[]) };
        self.buffers = Some(buffers);
        Ok(())
    }

    /// A `full` buffer of at least `bytes`, bound as vk-full's tables;
    /// kept while frames fit, grown (to a power of two) when one does not.
    /// The slot must be idle.
    pub fn full_for(&mut self, device: &ash::Device, memory: &mut Memory, info: &DeviceInfo, bytes: u64) -> Result<()> {
        if self.full.as_ref().is_some_and(|b| b.size >= bytes) {
            return Ok(());
        }
        // Whole words: the tables are written through a u32 view.
        let limit = info.max_storage_buffer_range as u64 & !3;
        if bytes > limit {
            return Err(Error::Unsupported(format!(
                "vk-full's grid tables need {} MiB, beyond this device's {} MiB storage buffers",
                bytes >> 20,
                limit >> 20
            )));
        }
        let size = bytes.max(256).next_power_of_two().min(limit);
        let made =
            memory.buffer("vk-full tables", size, vk::BufferUsageFlags::STORAGE_BUFFER, MemoryLocation::CpuToGpu)?;
        if let Some(old) = self.full.replace(made) {
            memory.free(old);
        }
        let full = self.full.as_ref().expect("made above");
        let info = [vk::DescriptorBufferInfo { buffer: full.raw, offset: 0, range: vk::WHOLE_SIZE }];
        // SAFETY: the set is not in use: the slot is idle.
        unsafe { device.update_descriptor_sets(&[write(self.set, &layout::FULL, &info)], &[]) };
        Ok(())
    }

    /// Frees everything the slot made. The device must be idle.
    pub fn destroy(&mut self, device: &ash::Device, memory: &mut Memory) {
        if let Some(b) = self.full.take() {
            memory.free(b);
        }
        if let Some(f) = self.buffers.take() {
            free_buffers(memory, f);
        }
        if let Some(p) = self.profiler.take() {
            p.destroy(device);
        }
        // SAFETY: the device is idle, so the fence is not in use.
        unsafe { device.destroy_fence(self.fence, None) };
    }
}

/// The descriptor write that binds `info` (one whole buffer) as `b` of `set`.
fn write<'a>(
    set: vk::DescriptorSet,
    b: &layout::Binding,
    info: &'a [vk::DescriptorBufferInfo; 1],
) -> vk::WriteDescriptorSet<'a> {
    vk::WriteDescriptorSet::default()
        .dst_set(set)
        .dst_binding(b.binding)
        .descriptor_type(pipeline::descriptor_type(b.kind))
        .buffer_info(info)
}

fn free_buffers(memory: &mut Memory, f: SizedBuffers) {
    for b in [f.cloud, f.staging, f.marks, f.readback, f.scratch] {
        memory.free(b);
    }
}
