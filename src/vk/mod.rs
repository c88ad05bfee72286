//! The Vulkan compute engine, split by concern: `context` (instance, device
//! choice, limits), `memory` (gpu-allocator buffers), `upload` (padded SoA,
//! region copies), `pipeline` (SPIR-V, push and specialization constants),
//! `kernels` (K1/K2/K3 and the frame's commands), `profile` (timestamps).
//!
//! The vocabulary: an [`Engine`] owns a device; `run(kernel, cloud)` gives
//! a mask and its stage times. Unsafe code stays in these files, each block
//! with the reason it is sound.
pub mod context;
pub mod kernels;
pub mod memory;
pub mod pipeline;
pub mod profile;
pub mod upload;

use crate::cloud::Cloud;
use crate::error::{Error, Result};
use crate::method::Mask;
use crate::params::Derived;
use ash::vk;
pub use context::DeviceInfo;
use context::{Device, Instance};
use gpu_allocator::MemoryLocation;
use kernels::{FrameBuffers, Grid, Kernel};
use memory::{Buffer, Memory};
use pipeline::{Layout, Push, Shape};
pub use profile::StageTimes;
use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex};
use upload::PaddedLayout;

pub(crate) fn vk_err(what: &'static str) -> impl Fn(vk::Result) -> Error {
    move |r| Error::Vulkan(format!("{what} failed: {r}"))
}

/// Validation-layer messages collected by the debug messenger.
#[derive(Clone)]
pub struct Messages(Arc<Mutex<Vec<String>>>);

impl Messages {
    pub fn take(&self) -> Vec<String> {
        self.0.lock().map(|mut v| std::mem::take(&mut *v)).unwrap_or_default()
    }
}

/// How to open the engine.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// An index or part of a device name (see `obsdet info`).
    pub device: Option<String>,
    /// Enable the validation layers (and synchronization validation).
    pub validate: bool,
}

impl Options {
    /// Validation when `OBSDET_VK_VALIDATION=1`; the device from
    /// `OBSDET_VK_DEVICE` when set.
    pub fn from_env() -> Self {
        Options { device: std::env::var("OBSDET_VK_DEVICE").ok(), validate: context::validation_requested() }
    }
}

pub struct Engine {
    memory: ManuallyDrop<Memory>,
    layout: Layout,
    /// Each kernel's passes, in dispatch order.
    pipelines: Vec<(Kernel, Vec<(vk::Pipeline, Grid)>)>,
    shape: Shape,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
    commands: vk::CommandPool,
    cmd: vk::CommandBuffer,
    fence: vk::Fence,
    profiler: Option<profile::Profiler>,
    rounding: Option<Buffer>,
    frame: Option<FrameBuffers>,
    device: ManuallyDrop<Device>,
    instance: ManuallyDrop<Instance>,
}

/// Lists every device (for `obsdet info`).
pub fn devices() -> Result<Vec<DeviceInfo>> {
    let instance = Instance::new(false)?;
    Ok(instance.devices()?.into_iter().map(|(_, info, _)| info).collect())
}

impl Engine {
    pub fn new(options: &Options) -> Result<Self> {
        let instance = Instance::new(options.validate)?;
        let (physical, info) = instance.choose(options.device.as_deref())?;
        let device = Device::new(&instance, physical, info)?;
        let memory = Memory::new(&instance.raw, &device.raw, physical)?;
        let layout = match Layout::new(&device.raw, &device.info) {
            Ok(l) => l,
            Err(e) => {
                drop(memory);
                // SAFETY: nothing else was created on the device.
                unsafe { device.raw.destroy_device(None) };
                return Err(e);
            }
        };
        let shape = Shape::for_device(&device.info);
        let mut engine = Engine {
            memory: ManuallyDrop::new(memory),
            layout,
            pipelines: vec![],
            shape,
            pool: vk::DescriptorPool::null(),
            set: vk::DescriptorSet::null(),
            commands: vk::CommandPool::null(),
            cmd: vk::CommandBuffer::null(),
            fence: vk::Fence::null(),
            profiler: None,
            rounding: None,
            frame: None,
            device: ManuallyDrop::new(device),
            instance: ManuallyDrop::new(instance),
        };
        // From here on, Drop releases whatever was made.
        engine.init()?;
        Ok(engine)
    }

    fn init(&mut self) -> Result<()> {
        let d = &self.device.raw;
        for k in Kernel::ALL {
            self.pipelines.push((k, vec![]));
            for &(spirv, grid) in k.passes() {
                let p = pipeline::compute(d, &self.layout, spirv, self.shape)?;
                self.pipelines.last_mut().expect("pushed above").1.push((p, grid));
            }
        }
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_BUFFER, descriptor_count: 3 },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: 1 },
        ];
        // SAFETY: create calls on a live device with local data.
        unsafe {
            self.pool = d
                .create_descriptor_pool(&vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes), None)
                .map_err(vk_err("vkCreateDescriptorPool"))?;
            let layouts = [self.layout.set_layout];
            self.set = d
                .allocate_descriptor_sets(
                    &vk::DescriptorSetAllocateInfo::default().descriptor_pool(self.pool).set_layouts(&layouts),
                )
                .map_err(vk_err("vkAllocateDescriptorSets"))?[0];
            self.commands = d
                .create_command_pool(
                    &vk::CommandPoolCreateInfo::default()
                        .queue_family_index(self.device.info.queue_family)
                        .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                    None,
                )
                .map_err(vk_err("vkCreateCommandPool"))?;
            self.cmd = d
                .allocate_command_buffers(
                    &vk::CommandBufferAllocateInfo::default().command_pool(self.commands).command_buffer_count(1),
                )
                .map_err(vk_err("vkAllocateCommandBuffers"))?[0];
            self.fence = d.create_fence(&vk::FenceCreateInfo::default(), None).map_err(vk_err("vkCreateFence"))?;
        }
        self.profiler = profile::Profiler::new(d, self.device.info.timestamp_bits, self.device.info.timestamp_period)?;
        let table = pipeline::rounding_table(self.shape.lanes);
        let mut rounding = self.memory.buffer(
            "rounding table",
            std::mem::size_of_val(&table) as u64,
            vk::BufferUsageFlags::UNIFORM_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        rounding.mapped()[..128].copy_from_slice(bytemuck::cast_slice(&table));
        self.rounding = Some(rounding);
        Ok(())
    }

    pub fn info(&self) -> &DeviceInfo {
        &self.device.info
    }

    /// Work-group size and lanes the kernels were specialized for.
    pub fn shape(&self) -> Shape {
        self.shape
    }

    /// Validation messages since the last call.
    pub fn messages(&self) -> Messages {
        self.instance.messages()
    }

    /// The padded layout of the current frame size, if any frame ran.
    pub fn layout(&self) -> Option<PaddedLayout> {
        self.frame.as_ref().map(|f| f.layout)
    }

    /// Buffers for this size: reused when it did not change.
    fn frame_for(&mut self, width: u32, height: u32) -> Result<()> {
        if self.frame.as_ref().is_some_and(|f| (f.layout.width, f.layout.height) == (width, height)) {
            return Ok(());
        }
        if let Some(old) = self.frame.take() {
            self.free_frame(old);
        }
        let layout = PaddedLayout::new(width, height);
        let marks = kernels::mark_bytes(width, height);
        let m = &mut self.memory;
        let usage = vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        // TRANSFER_SRC: tests read the device copy back (`download_cloud`).
        let cloud = m.buffer(
            "cloud",
            layout.device_bytes(),
            usage | vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::GpuOnly,
        )?;
        let rest = (|| {
            let staging = m.buffer(
                "staging",
                layout.staging_bytes(),
                vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::CpuToGpu,
            )?;
            let mut made = vec![staging];
            let more = [
                ("marks", marks, usage | vk::BufferUsageFlags::TRANSFER_SRC, MemoryLocation::GpuOnly),
                ("readback", marks, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu),
                (
                    "scratch",
                    kernels::scratch_bytes(width, height),
                    vk::BufferUsageFlags::STORAGE_BUFFER,
                    MemoryLocation::GpuOnly,
                ),
            ];
            for (name, size, usage, location) in more {
                match m.buffer(name, size, usage, location) {
                    Ok(b) => made.push(b),
                    Err(e) => {
                        made.into_iter().for_each(|b| m.free(b));
                        return Err(e);
                    }
                }
            }
            let [staging, marks, readback, scratch]: [Buffer; 4] = made.try_into().ok().expect("four buffers");
            Ok((staging, marks, readback, scratch))
        })();
        let (staging, marks_b, readback, scratch) = match rest {
            Ok(t) => t,
            Err(e) => {
                m.free(cloud);
                return Err(e);
            }
        };
        let frame = FrameBuffers { layout, cloud, staging, marks: marks_b, readback, scratch, needs_sentinel: true };
        let rounding = self.rounding.as_ref().expect("made in init");
        let infos = [
            [vk::DescriptorBufferInfo { buffer: frame.cloud.raw, offset: 0, range: vk::WHOLE_SIZE }],
            [vk::DescriptorBufferInfo { buffer: frame.marks.raw, offset: 0, range: vk::WHOLE_SIZE }],
            [vk::DescriptorBufferInfo { buffer: rounding.raw, offset: 0, range: vk::WHOLE_SIZE }],
            [vk::DescriptorBufferInfo { buffer: frame.scratch.raw, offset: 0, range: vk::WHOLE_SIZE }],
        ];
        let writes: Vec<_> = pipeline::BINDINGS
            .iter()
            .zip(&infos)
            .map(|(&(b, ty), info)| {
                vk::WriteDescriptorSet::default().dst_set(self.set).dst_binding(b).descriptor_type(ty).buffer_info(info)
            })
            .collect();
        // SAFETY: the set is not in use (the previous frame's fence was
        // waited on before `run` returned).
        unsafe { self.device.raw.update_descriptor_sets(&writes, &[]) };
        self.frame = Some(frame);
        Ok(())
    }

    fn free_frame(&mut self, f: FrameBuffers) {
        for b in [f.cloud, f.staging, f.marks, f.readback, f.scratch] {
            self.memory.free(b);
        }
    }

    /// Runs `kernel` on `cloud`: the mask and the GPU time of each stage.
    pub fn run(&mut self, kernel: Kernel, cloud: &Cloud, derived: &Derived) -> Result<(Mask, Option<StageTimes>)> {
        let (w, h) = (cloud.width(), cloud.height());
        let limits = self.device.info.max_workgroup_count;
        let stages = &self.pipelines.iter().find(|(k, _)| *k == kernel).expect("every kernel is built").1;
        let passes: Vec<(vk::Pipeline, [u32; 3])> =
            stages.iter().map(|&(p, grid)| (p, grid.groups(w, h, self.shape.workgroup))).collect();
        if let Some((_, g)) = passes.iter().find(|(_, g)| (0..3).any(|i| g[i] > limits[i])) {
            return Err(Error::Unsupported(format!(
                "a {w}×{h} image needs {}×{}×{} work-groups, beyond this device's limits {}×{}×{}",
                g[0], g[1], g[2], limits[0], limits[1], limits[2]
            )));
        }
        self.frame_for(w, h)?;
        let frame = self.frame.as_mut().expect("allocated above");
        upload::stage(cloud, frame.staging.mapped());
        let l = frame.layout;
        let c = derived.window;
        let p = derived.predicate;
        let push = Push {
            width: w,
            height: h,
            pitch: l.pitch,
            pad_x: l.pad_x,
            plane: u32::try_from(l.plane)
                .map_err(|_| Error::Unsupported(format!("a {w}×{h} image is too large for 32-bit indexing")))?,
            cap: w.max(h),
            fixed_size: crate::window::FIXED_SIZE,
            pad_top: l.pad_top,
            c_lo: c.c_lo,
            c_hi: c.c_hi,
            c_h: c.c_h,
            c_w: c.c_w,
            c_a: c.c_a,
            ht: p.ht,
            hmax: p.hmax,
            s2: p.s2,
        };
        let d = &self.device.raw;
        // SAFETY: the command buffer is idle (the last submit was waited
        // on); the fence is unsignalled (reset after each wait).
        unsafe {
            d.begin_command_buffer(
                self.cmd,
                &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .map_err(vk_err("vkBeginCommandBuffer"))?;
            kernels::record(
                d,
                self.cmd,
                frame,
                &passes,
                self.layout.pipeline_layout,
                self.set,
                &push,
                self.profiler.as_ref(),
            );
            d.end_command_buffer(self.cmd).map_err(vk_err("vkEndCommandBuffer"))?;
            let cmds = [self.cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            d.queue_submit(self.device.queue, &submit, self.fence).map_err(vk_err("vkQueueSubmit"))?;
            let waited = d.wait_for_fences(&[self.fence], true, u64::MAX);
            d.reset_fences(&[self.fence]).map_err(vk_err("vkResetFences"))?;
            waited.map_err(vk_err("vkWaitForFences"))?;
        }
        let n = (w * h) as usize;
        let bytes = frame.readback.mapped()[..n].to_vec();
        let times = match &self.profiler {
            Some(p) => Some(p.read(d)?),
            None => None,
        };
        Ok((Mask::new(w, h, bytes), times))
    }

    /// The device's copy of the cloud (all three padded planes), for tests
    /// of the upload.
    pub fn download_cloud(&mut self) -> Result<Vec<f32>> {
        let frame = self.frame.as_ref().ok_or_else(|| Error::Vulkan("no frame uploaded yet".into()))?;
        let size = frame.cloud.size;
        let mut host =
            self.memory.buffer("download", size, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)?;
        let d = &self.device.raw;
        // SAFETY: as in `run`: idle command buffer, unsignalled fence.
        let result = unsafe {
            (|| {
                d.begin_command_buffer(self.cmd, &vk::CommandBufferBeginInfo::default())
                    .map_err(vk_err("vkBeginCommandBuffer"))?;
                d.cmd_copy_buffer(
                    self.cmd,
                    frame.cloud.raw,
                    host.raw,
                    &[vk::BufferCopy { src_offset: 0, dst_offset: 0, size }],
                );
                let b = [vk::MemoryBarrier::default()
                    .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                    .dst_access_mask(vk::AccessFlags::HOST_READ)];
                d.cmd_pipeline_barrier(
                    self.cmd,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::PipelineStageFlags::HOST,
                    vk::DependencyFlags::empty(),
                    &b,
                    &[],
                    &[],
                );
                d.end_command_buffer(self.cmd).map_err(vk_err("vkEndCommandBuffer"))?;
                let cmds = [self.cmd];
                d.queue_submit(self.device.queue, &[vk::SubmitInfo::default().command_buffers(&cmds)], self.fence)
                    .map_err(vk_err("vkQueueSubmit"))?;
                let waited = d.wait_for_fences(&[self.fence], true, u64::MAX);
                d.reset_fences(&[self.fence]).map_err(vk_err("vkResetFences"))?;
                waited.map_err(vk_err("vkWaitForFences"))
            })()
        };
        let out = result.map(|_| bytemuck::cast_slice::<u8, f32>(&host.mapped()[..size as usize]).to_vec());
        self.memory.free(host);
        out
    }
}

impl Drop for Engine {
    fn drop(&mut self) {
        // SAFETY: after device_wait_idle nothing is in flight; objects are
        // destroyed children first, the allocator before the device, the
        // device before the instance.
        unsafe {
            let d = &self.device.raw;
            let _ = d.device_wait_idle();
            if let Some(f) = self.frame.take() {
                self.free_frame(f);
            }
            if let Some(r) = self.rounding.take() {
                self.memory.free(r);
            }
            let d = &self.device.raw;
            for (p, _) in self.pipelines.drain(..).flat_map(|(_, passes)| passes) {
                d.destroy_pipeline(p, None);
            }
            if let Some(p) = &self.profiler {
                p.destroy(d);
            }
            d.destroy_fence(self.fence, None);
            d.destroy_command_pool(self.commands, None);
            d.destroy_descriptor_pool(self.pool, None);
            self.layout.destroy(d);
            ManuallyDrop::drop(&mut self.memory);
            self.device.raw.destroy_device(None);
            ManuallyDrop::drop(&mut self.device);
            ManuallyDrop::drop(&mut self.instance);
        }
    }
}
