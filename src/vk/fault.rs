//! Injected Vulkan faults, so that tests can drive the paths a real
//! out-of-memory or device loss takes (they cannot be provoked on demand):
//! `OBSDET_VK_FAULT=out-of-memory:N` makes the Nth buffer allocation of an
//! engine fail with VK_ERROR_OUT_OF_DEVICE_MEMORY, `device-lost:N` its Nth
//! queue submit with VK_ERROR_DEVICE_LOST (N counts from 1). Each fault
//! comes back as the same error a driver's would, through the same code.
use crate::error::{Error, Result};
use ash::vk;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
/// Faults to inject: the n-th allocation fails, or the n-th submit loses the device.
pub struct Faults {
    /// The allocation (1-based) that fails as out of memory.
    pub out_of_memory_at: Option<u64>,
    /// The queue submit (1-based) that fails with a lost device.
    pub device_lost_at: Option<u64>,
}

impl Faults {
    /// `out-of-memory:N` and/or `device-lost:N`, comma-separated.
    pub fn parse(spec: &str) -> Result<Faults> {
        let bad = |why: String| Error::param("OBSDET_VK_FAULT", why);
        let mut faults = Faults::default();
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (kind, n) = part
                .split_once(':')
                .ok_or_else(|| bad(format!("{part:?}: expected out-of-memory:N or device-lost:N")))?;
            let n: u64 = n
                .parse()
                .ok()
                .filter(|&n| n > 0)
                .ok_or_else(|| bad(format!("{part:?}: N must be a whole number from 1")))?;
            match kind {
                "out-of-memory" => faults.out_of_memory_at = Some(n),
                "device-lost" => faults.device_lost_at = Some(n),
                other => return Err(bad(format!("unknown fault {other:?} (out-of-memory, device-lost)"))),
            }
        }
        Ok(faults)
    }

    /// From `OBSDET_VK_FAULT`; none when it is unset.
    pub fn from_env() -> Result<Faults> {
        std::env::var("OBSDET_VK_FAULT").map_or(Ok(Faults::default()), |s| Faults::parse(&s))
    }
}

/// Counts an engine's allocations and submits against its faults.
#[derive(Debug, Default)]
pub(crate) struct Injector {
    faults: Faults,
    allocations: u64,
    submits: u64,
}

impl Injector {
    pub fn new(faults: Faults) -> Self {
        Injector { faults, ..Injector::default() }
    }

    /// Before each buffer allocation (`what` names it): the error a failed
    /// allocation gives, when this one is to fail.
    pub fn allocation(&mut self, what: &str) -> Result<()> {
        self.allocations += 1;
        if self.faults.out_of_memory_at != Some(self.allocations) {
            return Ok(());
        }
        let r = vk::Result::ERROR_OUT_OF_DEVICE_MEMORY;
        Err(Error::VulkanCall { call: format!("allocating {what} {INJECTED}"), result: r })
    }

    /// Before each queue submit: the error vkQueueSubmit gives on a lost
    /// device (as `vk_err` words it), when this one is to fail.
    pub fn submit(&mut self) -> Result<()> {
        self.submits += 1;
        if self.faults.device_lost_at != Some(self.submits) {
            return Ok(());
        }
        Err(Error::DeviceLost(format!("vkQueueSubmit returned ERROR_DEVICE_LOST {INJECTED}")))
    }
}

const INJECTED: &str = "(injected by OBSDET_VK_FAULT)";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_or_say_what_is_wrong() {
        let f = Faults::parse("out-of-memory:3, device-lost:1").unwrap();
        assert_eq!(f, Faults { out_of_memory_at: Some(3), device_lost_at: Some(1) });
        assert_eq!(Faults::parse("").unwrap(), Faults::default());
        for (bad, says) in [("device-lost", "expected"), ("device-lost:0", "from 1"), ("melt:2", "unknown fault")] {
            let e = Faults::parse(bad).unwrap_err().to_string();
            assert!(e.contains("OBSDET_VK_FAULT") && e.contains(says), "{bad}: {e}");
        }
    }

    #[test]
    fn each_fault_fires_once_at_its_count() {
        let mut i = Injector::new(Faults { out_of_memory_at: Some(2), device_lost_at: Some(3) });
        let allocs: Vec<bool> = (0..4).map(|_| i.allocation("a buffer").is_err()).collect();
        let submits: Vec<bool> = (0..4).map(|_| i.submit().is_err()).collect();
        assert_eq!(allocs, [false, true, false, false]);
        assert_eq!(submits, [false, false, true, false]);
    }
}
