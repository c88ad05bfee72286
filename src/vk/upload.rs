//! The cloud on the device: structure-of-arrays planes (x, y, z as the
//! predicate sees them, then, in the level frame, the camera-frame z that
//! sizes the windows),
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

/// Planes of the device buffer: x, y, z, and the window depth of the level
/// frame (unused, all sentinel, in the camera frame, where z sizes windows).
pub const PLANES: u32 = 4;

/// Where each pixel of each plane lives in the padded device buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PaddedLayout {
    /// Image columns.
    pub width: u32,
    /// Image rows.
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

    /// Bytes of the device buffer holding the planes.
    pub fn device_bytes(&self) -> u64 {
        PLANES as u64 * self.plane * 4
    }

    /// Bytes of the staging buffer: the unpadded planes.
    pub fn staging_bytes(&self) -> u64 {
        PLANES as u64 * self.width as u64 * self.height as u64 * 4
    }

    /// Float index of pixel (u, v) of plane `k` in the device buffer.
    pub fn index(&self, k: u32, u: u32, v: u32) -> u64 {
        k as u64 * self.plane + (v + self.pad_top) as u64 * self.pitch as u64 + (u + self.pad_x) as u64
    }

    /// One region per image row of each of the first `planes` planes:
    /// staging → padded interior.
    pub fn regions(&self, planes: u32) -> Vec<vk::BufferCopy> {
        let row = self.width as u64 * 4;
        let (w, h) = (self.width as u64, self.height as u64);
        (0..planes.min(PLANES))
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

/// Writes the planes into the mapped staging memory: the cloud's x, y, z
/// in the camera frame; with `level` (its rotation, NaN where invalid), the
/// level x, y, z and then the cloud's z. Returns the planes written.
pub fn stage(cloud: &Cloud, level: Option<&Cloud>, staging: &mut [u8]) -> u32 {
    let n = cloud.len() * 4;
    let planes = match level {
        None => vec![&cloud.x, &cloud.y, &cloud.z],
        Some(l) => vec![&l.x, &l.y, &l.z, &cloud.z],
    };
    for (k, plane) in planes.iter().enumerate() {
        staging[k * n..(k + 1) * n].copy_from_slice(bytemuck::cast_slice(plane));
    }
    planes.len() as u32
}
