//! Per-dispatch timestamps: one query pool per slot, written before the
//! upload, after it, after each dispatch and after the readback, converted
//! with timestampPeriod. The times reach callers in `Detection::stages`;
//! the library prints nothing (the CLI's `--profile` or
//! `OBSDET_VK_PROFILE=1` prints them).
use super::error::vk_err;
use crate::error::Result;
use ash::vk;

pub use crate::stages::{StageTimes, MAX_DISPATCHES};
/// Start, after the upload, after each dispatch, after the readback.
pub const STAMPS: u32 = MAX_DISPATCHES as u32 + 3;

/// A timestamp query pool for one frame slot.
pub struct Profiler {
    /// Its query pool.
    pub pool: vk::QueryPool,
    period_ns: f64,
    mask: u64,
}

impl Profiler {
    /// `None` when the queue has no timestamps (valid bits 0).
    pub fn new(device: &ash::Device, valid_bits: u32, period_ns: f32) -> Result<Option<Self>> {
        if valid_bits == 0 {
            return Ok(None);
        }
        let info = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(STAMPS);
        // SAFETY: plain create on a live device.
        let pool = unsafe { device.create_query_pool(&info, None) }.map_err(vk_err("vkCreateQueryPool"))?;
        let mask = if valid_bits >= 64 { u64::MAX } else { (1u64 << valid_bits) - 1 };
        Ok(Some(Profiler { pool, period_ns: period_ns as f64, mask }))
    }

    /// Reads the stamps of the finished frame, whose dispatches were named
    /// `passes` (at most [`MAX_DISPATCHES`], as recorded). Names only: the
    /// profiler knows nothing of kernels.
    pub fn read(&self, device: &ash::Device, passes: &[&'static str]) -> Result<StageTimes> {
        let n = passes.len();
        assert!(n <= MAX_DISPATCHES, "{n} dispatches recorded, the pool holds stamps for {MAX_DISPATCHES}");
        let mut t = [0u64; STAMPS as usize];
        // SAFETY: the frame's fence was waited on, so the n + 3 stamps it
        // recorded are written.
        unsafe {
            device.get_query_pool_results(
                self.pool,
                0,
                &mut t[..n + 3],
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .map_err(vk_err("vkGetQueryPoolResults"))?;
        let ns = |a: usize, b: usize| (t[b].wrapping_sub(t[a]) & self.mask) as f64 * self.period_ns;
        let mut times = StageTimes {
            upload_ns: ns(0, 1),
            compute_ns: ns(1, n + 1),
            readback_ns: ns(n + 1, n + 2),
            dispatch_count: n,
            ..StageTimes::default()
        };
        for (i, &name) in passes.iter().enumerate() {
            times.dispatch[i] = (name, ns(i + 1, i + 2));
        }
        Ok(times)
    }

    /// Destroys the pool (the device must be idle).
    pub fn destroy(&self, device: &ash::Device) {
        // SAFETY: no pending command buffer uses the pool (device idle).
        unsafe { device.destroy_query_pool(self.pool, None) };
    }
}
