//! Per-dispatch timestamps: a query pool of four, written around the
//! upload, the dispatch and the readback, converted with timestampPeriod.
//! `OBSDET_VK_PROFILE=1` logs every frame's stages to stderr.
use super::vk_err;
use crate::error::Result;
use ash::vk;

/// GPU time of each stage of one frame, in nanoseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StageTimes {
    pub upload_ns: f64,
    pub compute_ns: f64,
    pub readback_ns: f64,
}

impl StageTimes {
    pub fn total_ms(&self) -> f64 {
        (self.upload_ns + self.compute_ns + self.readback_ns) / 1e6
    }
}

impl std::fmt::Display for StageTimes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "upload {:.3} ms, compute {:.3} ms, readback {:.3} ms",
            self.upload_ns / 1e6,
            self.compute_ns / 1e6,
            self.readback_ns / 1e6
        )
    }
}

pub const STAMPS: u32 = 4;

pub struct Profiler {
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

    /// Reads the four stamps of the finished frame.
    pub fn read(&self, device: &ash::Device) -> Result<StageTimes> {
        let mut t = [0u64; STAMPS as usize];
        // SAFETY: the frame's fence was waited on, so all four are written.
        unsafe {
            device.get_query_pool_results(
                self.pool,
                0,
                &mut t,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .map_err(vk_err("vkGetQueryPoolResults"))?;
        let ns = |a: usize, b: usize| (t[b].wrapping_sub(t[a]) & self.mask) as f64 * self.period_ns;
        let times = StageTimes { upload_ns: ns(0, 1), compute_ns: ns(1, 2), readback_ns: ns(2, 3) };
        if std::env::var("OBSDET_VK_PROFILE").is_ok_and(|v| v == "1") {
            eprintln!("obsdet vk profile: {times}");
        }
        Ok(times)
    }

    pub fn destroy(&self, device: &ash::Device) {
        // SAFETY: no pending command buffer uses the pool (device idle).
        unsafe { device.destroy_query_pool(self.pool, None) };
    }
}
