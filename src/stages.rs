//! The GPU time of each stage of a frame, as the vk backends measure it
//! with timestamps (`vk::profile`): plain data, so detections carry it with
//! or without the `vulkan` feature.

/// The most dispatches one frame records (vk-fast has four passes).
pub const MAX_DISPATCHES: usize = 4;

/// GPU time of each stage of one frame, in nanoseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StageTimes {
    /// The padded upload (region copies).
    pub upload_ns: f64,
    /// All dispatches (and the barriers between them).
    pub compute_ns: f64,
    /// The mask's copy back.
    pub readback_ns: f64,
    /// Each dispatch in order: its pass name and time; the first
    /// `dispatch_count` entries are used.
    pub dispatch: [(&'static str, f64); MAX_DISPATCHES],
    /// How many `dispatch` entries are used.
    pub dispatch_count: usize,
}

impl StageTimes {
    /// All stages, milliseconds.
    pub fn total_ms(&self) -> f64 {
        (self.upload_ns + self.compute_ns + self.readback_ns) / 1e6
    }

    /// (pass name, ns) of each dispatch, in order.
    pub fn dispatches(&self) -> &[(&'static str, f64)] {
        &self.dispatch[..self.dispatch_count]
    }

    /// The mean of several frames' times of the same kernel.
    pub fn mean(times: &[StageTimes]) -> Option<StageTimes> {
        let first = times.first()?;
        let n = times.len() as f64;
        let avg = |f: &dyn Fn(&StageTimes) -> f64| times.iter().map(f).sum::<f64>() / n;
        let mut mean = StageTimes {
            upload_ns: avg(&|s| s.upload_ns),
            compute_ns: avg(&|s| s.compute_ns),
            readback_ns: avg(&|s| s.readback_ns),
            ..*first
        };
        for i in 0..first.dispatch_count {
            mean.dispatch[i].1 = avg(&|s| s.dispatch[i].1);
        }
        Some(mean)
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
        )?;
        if self.dispatch_count > 1 {
            let parts: Vec<String> = self.dispatches().iter().map(|(n, t)| format!("{n} {:.3}", t / 1e6)).collect();
            write!(f, "; dispatches (ms): {}", parts.join(", "))?;
        }
        Ok(())
    }
}
