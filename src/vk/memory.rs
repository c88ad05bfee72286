//! Buffers through gpu-allocator: each [`Buffer`] owns its VkBuffer and its
//! allocation and is freed by [`Memory::free`], deterministically, before
//! the device goes.
use super::error::vk_err;
use super::fault::Injector;
use super::names::Names;
use crate::error::{Error, Result};
use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator, AllocatorCreateDesc};
use gpu_allocator::MemoryLocation;

/// A VkBuffer with its own allocation.
pub struct Buffer {
    /// The Vulkan handle.
    pub raw: vk::Buffer,
    /// Bytes.
    pub size: u64,
    allocation: Option<Allocation>,
}

impl Buffer {
    /// The host mapping of a host-visible buffer.
    pub fn mapped(&mut self) -> &mut [u8] {
        let a = self.allocation.as_mut().expect("live buffer");
        a.mapped_slice_mut().expect("a host-visible buffer is persistently mapped")
    }
}

/// The allocator of every buffer of an engine.
pub struct Memory {
    allocator: Allocator,
    device: ash::Device,
    faults: Injector,
    names: Names,
}

impl Memory {
    pub(crate) fn new(
        instance: &ash::Instance,
        device: &ash::Device,
        physical: vk::PhysicalDevice,
        faults: Injector,
        names: Names,
    ) -> Result<Self> {
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        })
        .map_err(|e| Error::Vulkan(format!("gpu-allocator: {e}")))?;
        Ok(Memory { allocator, device: device.clone(), faults, names })
    }

    /// A buffer of `size` bytes for `usage`, in `location` (host-visible
    /// locations stay mapped for the buffer's life).
    pub fn buffer(
        &mut self,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Buffer> {
        self.faults.allocation(&format!("cannot allocate {size} bytes for {name}"))?;
        let info =
            vk::BufferCreateInfo::default().size(size.max(4)).usage(usage).sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: a plain create call on a live device.
        let raw = unsafe { self.device.create_buffer(&info, None) }.map_err(vk_err("vkCreateBuffer"))?;
        self.names.object(raw, name);
        // SAFETY: `raw` was just created on this device.
        let requirements = unsafe { self.device.get_buffer_memory_requirements(raw) };
        let allocation = self.allocator.allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear: true,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        });
        let allocation = match allocation {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: unused, unbound buffer.
                unsafe { self.device.destroy_buffer(raw, None) };
                return Err(Error::Vulkan(format!("cannot allocate {size} bytes for {name}: {e}")));
            }
        };
        // SAFETY: memory and offset come from the allocator for these
        // requirements; the buffer is unbound.
        if let Err(e) = unsafe { self.device.bind_buffer_memory(raw, allocation.memory(), allocation.offset()) } {
            let _ = self.allocator.free(allocation);
            // SAFETY: the bind failed, so the buffer is unbound and unused.
            unsafe { self.device.destroy_buffer(raw, None) };
            return Err(vk_err("vkBindBufferMemory")(e));
        }
        Ok(Buffer { raw, size, allocation: Some(allocation) })
    }

    /// Frees the buffer; the caller makes sure the GPU no longer uses it.
    pub fn free(&mut self, mut buffer: Buffer) {
        if let Some(a) = buffer.allocation.take() {
            let _ = self.allocator.free(a);
        }
        // SAFETY: no pending GPU work uses it (callers wait for idle first).
        unsafe { self.device.destroy_buffer(buffer.raw, None) };
    }
}
