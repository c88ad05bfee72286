//! The Vulkan compute engine, split by concern: `context` (instance, device
//! choice, limits), `memory` (gpu-allocator buffers), `upload` (padded SoA,
//! region copies), `pipeline` (SPIR-V, push and specialization constants),
//! `layout` (the push block, bindings and scratch fields shared with GLSL),
//! `kernels` (the catalogue: K1/K2/K3 and vk-fast as passes), `record` (a
//! frame's commands), `slots` (frames in flight), `profile` (timestamps),
//! `error` (typed Vulkan errors), `fault` (fault injection).
//!
//! The vocabulary: an [`Engine`] owns a device; `run(kernel, cloud)` gives
//! a mask and its stage times; `submit` and `wait` keep up to three frames
//! in flight (`slots`). Unsafe code stays in these files, each block with
//! the reason it is sound.
pub mod context;
pub mod error;
pub mod fault;
pub mod kernels;
pub mod layout;
pub mod memory;
pub mod names;
pub mod pipeline;
pub mod profile;
pub mod record;
pub mod slots;
pub mod upload;

use crate::cloud::Cloud;
use crate::error::{Error, Result};
use crate::method::Mask;
use crate::params::Derived;
use ash::vk;
pub use context::DeviceInfo;
use context::{Device, Instance};
use error::vk_err;
pub use error::Messages;
pub use fault::Faults;
use fault::Injector;
use gpu_allocator::MemoryLocation;
use kernels::{Grid, Kernel};
use memory::{Buffer, Memory};
use pipeline::{Layouts, Push, Shape};
pub use profile::StageTimes;
use slots::{Slot, SLOTS};
use std::mem::ManuallyDrop;
use upload::PaddedLayout;

/// How to open the engine.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// An index or part of a device name (see `obsdet info`).
    pub device: Option<String>,
    /// Enable the validation layers (and synchronization validation).
    pub validate: bool,
    /// Faults to inject (tests of the error paths; see [`fault`]).
    pub faults: Faults,
    /// Lay the kernels out for this many lanes instead of the device's
    /// subgroup size: a power of two from 1 to 128. The masks are the same
    /// for any value; it lets a CPU device run the layouts of 32- and
    /// 64-lane GPUs (see [`pipeline::Shape`]).
    pub lanes: Option<u32>,
}

impl Options {
    /// Validation when `OBSDET_VK_VALIDATION=1`; the device from
    /// `OBSDET_VK_DEVICE` when set.
    /// Faults from `OBSDET_VK_FAULT`, the lane count from `OBSDET_VK_LANES`.
    pub fn from_env() -> Result<Self> {
        let lanes = match std::env::var("OBSDET_VK_LANES") {
            Ok(v) => Some(pipeline::parse_lanes(&v)?),
            Err(_) => None,
        };
        Ok(Options {
            device: std::env::var("OBSDET_VK_DEVICE").ok(),
            validate: context::validation_requested(),
            faults: Faults::from_env()?,
            lanes,
        })
    }
}

/// A Vulkan device with every kernel's pipelines and up to three frames in flight.
pub struct Engine {
    memory: ManuallyDrop<Memory>,
    layouts: Layouts,
    /// Each kernel's passes, in dispatch order.
    pipelines: Vec<(Kernel, Vec<(vk::Pipeline, Grid)>)>,
    shape: Shape,
    pool: vk::DescriptorPool,
    commands: vk::CommandPool,
    slots: Vec<Slot>,
    /// The slot of the last submit.
    last: Option<usize>,
    rounding: Option<Buffer>,
    device: ManuallyDrop<Device>,
    instance: ManuallyDrop<Instance>,
    faults: Injector,
    /// Why the device was lost, once it was: nothing runs after that.
    lost: Option<String>,
    /// vk-full's grid, built on the host into buffers kept between frames.
    full: crate::cpu::full::Full,
}

/// A submitted frame, redeemed by [`Engine::wait`].
#[derive(Debug)]
#[must_use = "a submitted frame must be waited on"]
pub struct Ticket {
    slot: usize,
    kernel: Kernel,
    width: u32,
    height: u32,
}

/// Words of vk-full's tables in `layout::full`'s layout.
fn full_words(t: &crate::cpu::full::Tables) -> usize {
    use layout::full::{CELL_WORDS, LEAF_WORDS, POINT_WORDS};
    (POINT_WORDS as usize + 1) * t.points.len()
        + CELL_WORDS as usize * t.cells.len()
        + t.candidates.len()
        + LEAF_WORDS as usize * t.leaves.len()
}

/// Writes vk-full's tables into `out` (exactly [`full_words`] long):
/// points, their cells, cell records, candidate lists, leaf records.
fn write_full(t: &crate::cpu::full::Tables, out: &mut [u32]) {
    use layout::full::*;
    let leaf_base = (out.len() - LEAF_WORDS as usize * t.leaves.len()) as u32;
    let (points, rest) = out.split_at_mut(POINT_WORDS as usize * t.points.len());
    let (cells_of, rest) = rest.split_at_mut(t.points.len());
    let (cells, rest) = rest.split_at_mut(CELL_WORDS as usize * t.cells.len());
    let (candidates, leaves) = rest.split_at_mut(t.candidates.len());
    for (w, (p, pixel)) in points.chunks_exact_mut(POINT_WORDS as usize).zip(&t.points) {
        w.copy_from_slice(&[p[0].to_bits(), p[1].to_bits(), p[2].to_bits(), *pixel]);
    }
    cells_of.copy_from_slice(&t.point_cell);
    let bits = |lo: &[f32; 3], hi: &[f32; 3]| -> [u32; 6] {
        std::array::from_fn(|k| if k < 3 { lo[k] } else { hi[k - 3] }.to_bits())
    };
    for (w, (range, lo, hi)) in cells.chunks_exact_mut(CELL_WORDS as usize).zip(&t.cells) {
        w[..4].copy_from_slice(&range[..4]);
        w[CELL_LO as usize..CELL_LO as usize + 6].copy_from_slice(&bits(lo, hi));
        w[CELL_LEAF as usize] = leaf_base + LEAF_WORDS * range[4];
        w[CELL_LEAF_COUNT as usize] = range[5];
    }
    candidates.copy_from_slice(&t.candidates);
    for (w, (range, lo, hi)) in leaves.chunks_exact_mut(LEAF_WORDS as usize).zip(&t.leaves) {
        w[..2].copy_from_slice(range);
        w[LEAF_LO as usize..LEAF_LO as usize + 6].copy_from_slice(&bits(lo, hi));
    }
}

/// Lists every device (for `obsdet info`).
pub fn devices() -> Result<Vec<DeviceInfo>> {
    let instance = Instance::new(false)?;
    Ok(instance.devices()?.into_iter().map(|(_, info, _)| info).collect())
}

impl Engine {
    /// Opens the device `options` choose and builds every pipeline.
    pub fn new(options: &Options) -> Result<Self> {
        if let Some(l) = options.lanes {
            pipeline::check_lanes(l)?;
        }
        let instance = Instance::new(options.validate)?;
        let (physical, info) = instance.choose(options.device.as_deref())?;
        let device = Device::new(&instance, physical, info)?;
        let names = device.names.clone();
        let memory = Memory::new(&instance.raw, &device.raw, physical, Injector::new(options.faults), names)?;
        let layouts = match Layouts::new(&device.raw, &device.info) {
            Ok(l) => l,
            Err(e) => {
                drop(memory);
                // SAFETY: nothing else was created on the device.
                unsafe { device.raw.destroy_device(None) };
                return Err(e);
            }
        };
        let shape = Shape::for_device(&device.info, options.lanes);
        let mut engine = Engine {
            memory: ManuallyDrop::new(memory),
            layouts,
            pipelines: vec![],
            shape,
            pool: vk::DescriptorPool::null(),
            commands: vk::CommandPool::null(),
            slots: vec![],
            last: None,
            rounding: None,
            device: ManuallyDrop::new(device),
            instance: ManuallyDrop::new(instance),
            faults: Injector::new(options.faults),
            lost: None,
            full: crate::cpu::full::Full::new(),
        };
        // From here on, Drop releases whatever was made.
        engine.init()?;
        Ok(engine)
    }

    fn init(&mut self) -> Result<()> {
        let d = &self.device.raw;
        let names = &self.device.names;
        names.object(self.layouts.set_layout, "obsdet set 0 (cloud, marks, rounding, scratch, full)");
        names.object(self.layouts.pipeline_layout, "obsdet pipeline layout");
        for k in Kernel::ALL {
            self.pipelines.push((k, vec![]));
            for pass in k.passes() {
                let p = pipeline::compute(d, &self.layouts, pass.spirv, self.shape)?;
                names.object(p, pass.name);
                self.pipelines.last_mut().expect("pushed above").1.push((p, pass.grid));
            }
        }
        let n = SLOTS as u32;
        let sizes = [
            vk::DescriptorPoolSize { ty: vk::DescriptorType::STORAGE_BUFFER, descriptor_count: 4 * n },
            vk::DescriptorPoolSize { ty: vk::DescriptorType::UNIFORM_BUFFER, descriptor_count: n },
        ];
        // SAFETY: create calls on a live device with local data.
        let (sets, cmds) = unsafe {
            self.pool = d
                .create_descriptor_pool(&vk::DescriptorPoolCreateInfo::default().max_sets(n).pool_sizes(&sizes), None)
                .map_err(vk_err("vkCreateDescriptorPool"))?;
            let layouts = [self.layouts.set_layout; SLOTS];
            let sets = d
                .allocate_descriptor_sets(
                    &vk::DescriptorSetAllocateInfo::default().descriptor_pool(self.pool).set_layouts(&layouts),
                )
                .map_err(vk_err("vkAllocateDescriptorSets"))?;
            self.commands = d
                .create_command_pool(
                    &vk::CommandPoolCreateInfo::default()
                        .queue_family_index(self.device.info.queue_family)
                        .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                    None,
                )
                .map_err(vk_err("vkCreateCommandPool"))?;
            let cmds = d
                .allocate_command_buffers(
                    &vk::CommandBufferAllocateInfo::default().command_pool(self.commands).command_buffer_count(n),
                )
                .map_err(vk_err("vkAllocateCommandBuffers"))?;
            (sets, cmds)
        };
        names.object(self.pool, "obsdet descriptor pool");
        names.object(self.commands, "obsdet command pool");
        let stamps = (self.device.info.timestamp_bits, self.device.info.timestamp_period);
        for (i, (set, cmd)) in sets.into_iter().zip(cmds).enumerate() {
            names.object(set, &format!("frame slot {i} set"));
            names.object(cmd, &format!("frame slot {i} commands"));
            let slot = Slot::new(d, set, cmd, stamps)?;
            names.object(slot.fence, &format!("frame slot {i} fence"));
            self.slots.push(slot);
        }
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

    /// What the device can do.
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

    /// The padded layout of the last frame submitted, if any.
    pub fn padded_layout(&self) -> Option<PaddedLayout> {
        self.last.and_then(|s| self.slots[s].buffers.as_ref()).map(|f| f.layout)
    }

    /// Frames that can be in flight at once.
    pub fn slots(&self) -> usize {
        self.slots.len()
    }

    /// Runs `kernel` on `cloud`: the mask and the GPU time of each stage.
    /// `level`: the cloud's level-frame rotation (NaN where invalid), for a
    /// kernel that [takes it](Kernel::takes_level); `None`: the camera frame.
    pub fn run(
        &mut self,
        kernel: Kernel,
        cloud: &Cloud,
        level: Option<&Cloud>,
        derived: &Derived,
    ) -> Result<(Mask, Option<StageTimes>)> {
        let ticket = self.submit(kernel, cloud, level, derived)?;
        self.wait(ticket)
    }

    /// Stages `cloud` into an idle slot and submits its frame without
    /// waiting; the host may stage the next frame while the device works.
    /// Fails when that slot still holds a frame not waited on (more than
    /// [`Engine::slots`] frames in flight).
    pub fn submit(
        &mut self,
        kernel: Kernel,
        cloud: &Cloud,
        level: Option<&Cloud>,
        derived: &Derived,
    ) -> Result<Ticket> {
        if let Some(why) = &self.lost {
            return Err(Error::DeviceLost(format!(
                "{why} on an earlier frame; this engine cannot run again: create a new detector"
            )));
        }
        if level.is_some() && !kernel.takes_level() {
            return Err(Error::Unsupported(format!("{kernel:?} runs in the camera frame only")));
        }
        if let Some(l) = level.filter(|l| (l.width(), l.height()) != (cloud.width(), cloud.height())) {
            return Err(Error::format(
                "level cloud",
                format!("{}×{} for a {}×{} frame", l.width(), l.height(), cloud.width(), cloud.height()),
            ));
        }
        let submitted = self.submit_frame(kernel, cloud, level, derived);
        self.note_loss(submitted)
    }

    /// Remembers a device loss: every later submit is refused.
    fn note_loss<T>(&mut self, result: Result<T>) -> Result<T> {
        if let Err(Error::DeviceLost(why)) = &result {
            self.lost.get_or_insert_with(|| why.clone());
        }
        result
    }

    fn submit_frame(
        &mut self,
        kernel: Kernel,
        cloud: &Cloud,
        level: Option<&Cloud>,
        derived: &Derived,
    ) -> Result<Ticket> {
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
        // The first idle slot: a lone `run` always reuses slot 0's buffers.
        let Some(index) = self.slots.iter().position(|s| !s.busy) else {
            return Err(Error::Vulkan(format!(
                "{} frames already in flight: wait for one before submitting another",
                self.slots.len()
            )));
        };
        let rounding = self.rounding.as_ref().expect("made in init");
        let slot = &mut self.slots[index];
        let with_cloud = kernel.reads_cloud();
        slot.buffers_for(&self.device.raw, &mut self.memory, rounding, &self.device.info, w, h, with_cloud)?;
        // vk-full: cpu-full's grid as tables, written straight into the
        // slot's host-visible buffer (the kernel reads them once).
        let (mut full_count, mut full_cells, mut full_cands) = (0u32, 0u32, 0u32);
        if kernel == Kernel::Full {
            let t = self.full.tables(cloud, level.unwrap_or(cloud), &derived.predicate);
            let words = full_words(&t);
            slot.full_for(&self.device.raw, &mut self.memory, &self.device.info, 4 * words as u64)?;
            let mapped = slot.full.as_mut().expect("made above").mapped();
            // The mapping is aligned far beyond 4 bytes (gpu-allocator).
            write_full(&t, &mut bytemuck::cast_slice_mut(mapped)[..words]);
            full_count = t.points.len() as u32;
            full_cells = layout::full::POINT_WORDS * full_count + full_count;
            full_cands = full_cells + layout::full::CELL_WORDS * t.cells.len() as u32;
        }
        let buffers = slot.buffers.as_mut().expect("allocated above");
        let planes = if with_cloud { upload::stage(cloud, level, buffers.staging.mapped()) } else { 0 };
        let l = buffers.layout;
        let c = derived.window;
        let p = derived.predicate;
        let push = Push {
            width: w,
            height: h,
            pitch: l.pitch,
            pad_x: l.pad_x,
            // vk-full has no padded planes.
            plane: match with_cloud {
                true => u32::try_from(l.plane)
                    .map_err(|_| Error::Unsupported(format!("a {w}×{h} image is too large for 32-bit indexing")))?,
                false => 0,
            },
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
            level: level.is_some() as u32,
            zplane: if level.is_some() { 3 } else { 2 },
            full_count,
            full_cells,
            full_cands,
        };
        let d = &self.device.raw;
        // SAFETY: the slot is idle (not busy: its last submit was waited
        // on), so its command buffer can be re-recorded and its fence is
        // unsignalled (reset after each wait).
        unsafe {
            d.begin_command_buffer(
                slot.cmd,
                &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .map_err(vk_err("vkBeginCommandBuffer"))?;
            let work = record::Work {
                kernel,
                passes: &passes,
                pipeline_layout: self.layouts.pipeline_layout,
                set: slot.set,
                push: &push,
                planes,
                names: &self.device.names,
            };
            record::record(d, slot.cmd, buffers, &work, slot.profiler.as_ref());
            d.end_command_buffer(slot.cmd).map_err(vk_err("vkEndCommandBuffer"))?;
            let cmds = [slot.cmd];
            let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
            self.faults.submit()?;
            d.queue_submit(self.device.queue, &submit, slot.fence).map_err(vk_err("vkQueueSubmit"))?;
        }
        slot.busy = true;
        self.last = Some(index);
        Ok(Ticket { slot: index, kernel, width: w, height: h })
    }

    /// Waits for a submitted frame: its mask and stage times.
    pub fn wait(&mut self, ticket: Ticket) -> Result<(Mask, Option<StageTimes>)> {
        let waited = self.wait_frame(ticket);
        match (self.note_loss(waited), &self.lost) {
            // A frame still in flight when the device was lost is not
            // trusted, even when its fence signalled.
            (Ok(_), Some(why)) => Err(Error::DeviceLost(format!("{why} while this frame was in flight"))),
            (waited, _) => waited,
        }
    }

    fn wait_frame(&mut self, ticket: Ticket) -> Result<(Mask, Option<StageTimes>)> {
        let d = &self.device.raw;
        let slot = &mut self.slots[ticket.slot];
        // SAFETY: the fence belongs to the slot's submit; it is reset after
        // the wait so the next submit finds it unsignalled.
        unsafe {
            let waited = d.wait_for_fences(&[slot.fence], true, u64::MAX);
            slot.busy = false;
            d.reset_fences(&[slot.fence]).map_err(vk_err("vkResetFences"))?;
            waited.map_err(vk_err("vkWaitForFences"))?;
        }
        let (w, h) = (ticket.width, ticket.height);
        let buffers = slot.buffers.as_mut().expect("a submitted slot has buffers");
        let bytes = buffers.readback.mapped()[..(w * h) as usize].to_vec();
        let times = match &slot.profiler {
            Some(p) => {
                let mut names = [""; crate::stages::MAX_DISPATCHES];
                let passes = ticket.kernel.passes();
                for (name, pass) in names.iter_mut().zip(passes) {
                    *name = pass.name;
                }
                Some(p.read(d, &names[..passes.len()])?)
            }
            None => None,
        };
        Ok((Mask::new(w, h, bytes), times))
    }

    /// The names given to Vulkan objects (empty without debug utils).
    #[cfg(feature = "test-hooks")]
    pub fn object_names(&self) -> Vec<String> {
        self.device.names.given()
    }

    /// The device's copy of the last frame's cloud (all padded planes),
    /// for tests of the upload (feature `test-hooks`).
    #[cfg(feature = "test-hooks")]
    pub fn download_cloud(&mut self) -> Result<Vec<f32>> {
        let index = self.last.ok_or_else(|| Error::Vulkan("no frame uploaded yet".into()))?;
        let slot = &self.slots[index];
        if slot.busy {
            return Err(Error::Vulkan("the last frame is still in flight".into()));
        }
        let buffers = slot.buffers.as_ref().expect("a submitted slot has buffers");
        let size = buffers.cloud.size;
        let mut host =
            self.memory.buffer("download", size, vk::BufferUsageFlags::TRANSFER_DST, MemoryLocation::GpuToCpu)?;
        let d = &self.device.raw;
        let (cmd, fence) = (slot.cmd, slot.fence);
        // SAFETY: as in `submit`: the slot is idle, its fence unsignalled.
        let result = unsafe {
            (|| {
                d.begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default())
                    .map_err(vk_err("vkBeginCommandBuffer"))?;
                d.cmd_copy_buffer(
                    cmd,
                    buffers.cloud.raw,
                    host.raw,
                    &[vk::BufferCopy { src_offset: 0, dst_offset: 0, size }],
                );
                let b = [vk::MemoryBarrier::default()
                    .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                    .dst_access_mask(vk::AccessFlags::HOST_READ)];
                d.cmd_pipeline_barrier(
                    cmd,
                    vk::PipelineStageFlags::TRANSFER,
                    vk::PipelineStageFlags::HOST,
                    vk::DependencyFlags::empty(),
                    &b,
                    &[],
                    &[],
                );
                d.end_command_buffer(cmd).map_err(vk_err("vkEndCommandBuffer"))?;
                let cmds = [cmd];
                d.queue_submit(self.device.queue, &[vk::SubmitInfo::default().command_buffers(&cmds)], fence)
                    .map_err(vk_err("vkQueueSubmit"))?;
                let waited = d.wait_for_fences(&[fence], true, u64::MAX);
                d.reset_fences(&[fence]).map_err(vk_err("vkResetFences"))?;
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
            for mut slot in std::mem::take(&mut self.slots) {
                slot.destroy(&self.device.raw, &mut self.memory);
            }
            if let Some(r) = self.rounding.take() {
                self.memory.free(r);
            }
            let d = &self.device.raw;
            for (p, _) in self.pipelines.drain(..).flat_map(|(_, passes)| passes) {
                d.destroy_pipeline(p, None);
            }
            d.destroy_command_pool(self.commands, None);
            d.destroy_descriptor_pool(self.pool, None);
            self.layouts.destroy(d);
            ManuallyDrop::drop(&mut self.memory);
            self.device.raw.destroy_device(None);
            ManuallyDrop::drop(&mut self.device);
            ManuallyDrop::drop(&mut self.instance);
        }
    }
}
