//! The cloud on the device: three structure-of-arrays planes (x, y, z),
//! each padded by the largest window reach on every side (none below: no
//! window reaches under its pivot's row), the padding filled once with a
//! NaN sentinel that is never valid. A frame copies only the image rows
//! into the interior: one vkCmdCopyBuffer with one region per row and
//! plane, from a persistently mapped staging buffer (the analogue of
//! OpenCL's clEnqueueWriteBufferRect).
use crate::cloud::Cloud;
use ash::vk;

/// The NaN written into the padding.
pub const SENTINEL: u32 = 0x7fc0_0000;

/// Where each pixel of each plane lives in the padded device buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PaddedLayout {
    pub width: u32,
    pub height: u32,
    /// Columns of padding left and right of the image.
    pub pad_x: u32,
    /// Rows of padding above the image.
    pub pad_top: u32,
    /// Floats per padded row.
    pub pitch: u32,
    /// Floats per plane.
    pub plane: u64,
}

impl PaddedLayout {
    /// The layout for a `width × height` image. Windows reach at most
    /// K = max(W, H) columns sideways (K1: 32) and K + 63 rows up (K1/K2:
    /// o_lo + s − 1 with s ≤ 64).
    pub fn new(width: u32, height: u32) -> Self {
        let k = width.max(height);
        let pad_x = k.max(32);
        let pad_top = k + 63;
        let pitch = width + 2 * pad_x;
        PaddedLayout { width, height, pad_x, pad_top, pitch, plane: pitch as u64 * (height + pad_top) as u64 }
    }

    /// Bytes of the device buffer holding the three planes.
    pub fn device_bytes(&self) -> u64 {
        3 * self.plane * 4
    }

    /// Bytes of the staging buffer: the three unpadded planes.
    pub fn staging_bytes(&self) -> u64 {
        3 * self.width as u64 * self.height as u64 * 4
    }

    /// Float index of pixel (u, v) of plane `k` in the device buffer.
    pub fn index(&self, k: u32, u: u32, v: u32) -> u64 {
        k as u64 * self.plane + (v + self.pad_top) as u64 * self.pitch as u64 + (u + self.pad_x) as u64
    }

    /// One region per image row of each plane: staging → padded interior.
    pub fn regions(&self) -> Vec<vk::BufferCopy> {
        let row = self.width as u64 * 4;
        let (w, h) = (self.width as u64, self.height as u64);
        (0..3u32)
            .flat_map(|k| {
                (0..self.height).map(move |v| vk::BufferCopy {
                    src_offset: (k as u64 * w * h + v as u64 * w) * 4,
                    dst_offset: self.index(k, 0, v) * 4,
                    size: row,
                })
            })
            .collect()
    }
}

/// Writes the cloud's planes into the mapped staging memory.
pub fn stage(cloud: &Cloud, staging: &mut [u8]) {
    let n = cloud.len() * 4;
    for (k, plane) in [&cloud.x, &cloud.y, &cloud.z].into_iter().enumerate() {
        staging[k * n..(k + 1) * n].copy_from_slice(bytemuck::cast_slice(plane));
    }
}
