//! The named backends: each is a window policy plus an engine that walks it.
use crate::error::{Error, Result};
use crate::vk::kernels::Kernel;
use crate::window::{WindowPolicy, FIXED_SIZE};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Backend {
    /// `proper`, bit-identical to cpu-multi, with exact pruning: the default.
    Cpu,
    /// `full`, exact, with a spatial grid: the fidelity reference.
    CpuFull,
    /// `proper`, the paper's four loops on one thread.
    CpuSingle,
    /// `proper` on all cores, rows scheduled dynamically.
    CpuMulti,
    /// `fixed(64)` on all cores: the CPU twin of K1.
    CpuK1,
    /// `classes(16,32,64)` on all cores: the CPU twin of K2.
    CpuK2,
    /// The paper's K1 on Vulkan (`fixed(64)`).
    VkK1,
    /// The paper's K2 on Vulkan (`classes(16,32,64)`).
    VkK2,
    /// The paper's K3 on Vulkan (`proper`).
    VkK3,
    /// `proper` on Vulkan, decided per pixel with tile pruning: the GPU
    /// twin of `cpu`, bit-identical to cpu-multi.
    VkFast,
}

impl Backend {
    pub const ALL: [Backend; 10] = [
        Backend::Cpu,
        Backend::CpuFull,
        Backend::CpuSingle,
        Backend::CpuMulti,
        Backend::CpuK1,
        Backend::CpuK2,
        Backend::VkK1,
        Backend::VkK2,
        Backend::VkK3,
        Backend::VkFast,
    ];
    pub const CPU: [Backend; 6] =
        [Backend::Cpu, Backend::CpuFull, Backend::CpuSingle, Backend::CpuMulti, Backend::CpuK1, Backend::CpuK2];
    pub const VULKAN: [Backend; 4] = [Backend::VkK1, Backend::VkK2, Backend::VkK3, Backend::VkFast];

    pub fn name(self) -> &'static str {
        match self {
            Backend::Cpu => "cpu",
            Backend::CpuFull => "cpu-full",
            Backend::CpuSingle => "cpu-single",
            Backend::CpuMulti => "cpu-multi",
            Backend::CpuK1 => "cpu-k1",
            Backend::CpuK2 => "cpu-k2",
            Backend::VkK1 => "vk-k1",
            Backend::VkK2 => "vk-k2",
            Backend::VkK3 => "vk-k3",
            Backend::VkFast => "vk-fast",
        }
    }

    pub fn policy(self) -> WindowPolicy {
        match self {
            Backend::CpuFull => WindowPolicy::Full,
            Backend::Cpu | Backend::CpuSingle | Backend::CpuMulti | Backend::VkK3 | Backend::VkFast => {
                WindowPolicy::Proper
            }
            Backend::CpuK1 | Backend::VkK1 => WindowPolicy::Fixed(FIXED_SIZE),
            Backend::CpuK2 | Backend::VkK2 => WindowPolicy::Classes,
        }
    }

    /// The Vulkan kernel of a vk backend.
    pub fn kernel(self) -> Option<Kernel> {
        match self {
            Backend::VkK1 => Some(Kernel::K1),
            Backend::VkK2 => Some(Kernel::K2),
            Backend::VkK3 => Some(Kernel::K3),
            Backend::VkFast => Some(Kernel::Fast),
            _ => None,
        }
    }

    /// Whether the backend takes the level frame (docs/method.md): the
    /// `full` and `proper` engines but the paper's K3 kernel; K1, K2 and
    /// their CPU twins stay in the camera frame.
    pub fn takes_level(self) -> bool {
        match self.kernel() {
            Some(k) => k.takes_level(),
            None => matches!(self.policy(), WindowPolicy::Full | WindowPolicy::Proper),
        }
    }

    /// The CPU backend that computes the same mask bit for bit.
    pub fn cpu_twin(self) -> Backend {
        match self {
            Backend::VkK1 => Backend::CpuK1,
            Backend::VkK2 => Backend::CpuK2,
            Backend::VkK3 => Backend::CpuMulti,
            Backend::VkFast => Backend::Cpu,
            b => b,
        }
    }

    /// The backend used when none is named: the fastest exact one that
    /// needs no device.
    pub fn best_available() -> Backend {
        Backend::Cpu
    }

    pub fn names() -> String {
        Backend::ALL.map(Backend::name).join(", ")
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Backend {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Backend::ALL
            .into_iter()
            .find(|b| b.name() == s)
            .ok_or_else(|| Error::Backend(format!("unknown backend {s:?}; known: {}", Backend::names())))
    }
}
