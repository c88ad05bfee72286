//! The named backends, as one table: each row is a name, the engine that
//! computes its mask, its window policy, its CPU twin and a line of help.
//! Everything that lists or dispatches backends (the detector, the CLI's
//! `--backend`, bench, demo, info, the C API's names) reads this table, so
//! adding a backend is one row plus its engine.
use crate::error::{Error, Result};
use crate::window::{WindowPolicy, FIXED_SIZE};

/// The Vulkan kernels: K1, K2, K3 of the paper and vk-fast, each the twin
/// of a CPU backend (their passes: `vk::kernels`). Named here so that the
/// table stands without the `vulkan` feature.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// The paper's K1: a fixed 64 × 64 window.
    K1,
    /// The paper's K2: windows of 16, 32 or 64 by the pivot's depth.
    K2,
    /// The paper's K3: the proper window, rounded for the lanes.
    K3,
    /// The `proper` policy decided per pixel with tile pruning (the GPU
    /// twin of the `cpu` backend): four passes.
    Fast,
    /// The `full` policy over cpu-full's grid (its GPU twin): one pass.
    Full,
}

impl Kernel {
    /// Every kernel, in the order of the paper.
    pub const ALL: [Kernel; 5] = [Kernel::K1, Kernel::K2, Kernel::K3, Kernel::Fast, Kernel::Full];

    /// Whether the kernel takes level-frame coordinates (vk-fast,
    /// vk-full); the paper's K1–K3 stay in the camera frame.
    pub fn takes_level(self) -> bool {
        matches!(self, Kernel::Fast | Kernel::Full)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
/// A named backend: one row of the table below.
pub enum Backend {
    /// `cpu`: the proper policy with exact pruning (the default).
    Cpu,
    /// `cpu-full`: the full definition (every pair of the cloud).
    CpuFull,
    /// `cpu-single`: the paper's proper loops on one thread.
    CpuSingle,
    /// `cpu-multi`: the paper's proper loops on every core.
    CpuMulti,
    /// `cpu-k1`: the fixed(64) policy on the CPU (vk-k1's twin).
    CpuK1,
    /// `cpu-k2`: the classes(16,32,64) policy on the CPU (vk-k2's twin).
    CpuK2,
    /// `vk-k1`: the paper's K1 on Vulkan.
    VkK1,
    /// `vk-k2`: the paper's K2 on Vulkan.
    VkK2,
    /// `vk-k3`: the paper's K3 on Vulkan (the proper policy).
    VkK3,
    /// `vk-fast`: the proper policy with tile pruning on Vulkan (cpu's twin).
    VkFast,
    /// `vk-full`: the full definition over cpu-full's grid on Vulkan (cpu-full's twin).
    VkFull,
}

/// How a backend computes its mask.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// `cpu::proper`: the proper policy with exact pruning.
    CpuProper,
    /// `cpu::full`: the full policy with a 3-D grid.
    CpuFull,
    /// `cpu::single`: the paper's loops on one thread, any policy.
    CpuSingle,
    /// `cpu::multi`: the paper's loops on every core, any policy.
    CpuMulti,
    /// A Vulkan kernel.
    Vulkan(Kernel),
}

/// One backend.
#[derive(Clone, Copy, Debug)]
pub struct Row {
    /// The backend this row describes.
    pub backend: Backend,
    /// Its name on the command line and in the C API.
    pub name: &'static str,
    /// What computes its mask.
    pub engine: Engine,
    /// The window policy its mask follows.
    pub policy: WindowPolicy,
    /// The CPU backend that computes the same mask bit for bit.
    pub twin: Backend,
    /// One line for `--help`, `obsdet info` and the README.
    pub help: &'static str,
}

const fn row(
    backend: Backend,
    name: &'static str,
    engine: Engine,
    policy: WindowPolicy,
    twin: Backend,
    help: &'static str,
) -> Row {
    Row { backend, name, engine, policy, twin, help }
}

use Backend as B;
use WindowPolicy as P;

/// Every backend, in `Backend`'s order.
pub const TABLE: [Row; 11] = [
    row(
        B::Cpu,
        "cpu",
        Engine::CpuProper,
        P::Proper,
        B::Cpu,
        "proper windows, bit-identical to cpu-multi, with exact pruning: the fastest without a GPU",
    ),
    row(
        B::CpuFull,
        "cpu-full",
        Engine::CpuFull,
        P::Full,
        B::CpuFull,
        "the definition itself (every pair), with a 3-D grid",
    ),
    row(
        B::CpuSingle,
        "cpu-single",
        Engine::CpuSingle,
        P::Proper,
        B::CpuSingle,
        "the paper's four loops on one thread (baseline)",
    ),
    row(
        B::CpuMulti,
        "cpu-multi",
        Engine::CpuMulti,
        P::Proper,
        B::CpuMulti,
        "the paper's loops on every core, rows scheduled dynamically",
    ),
    row(
        B::CpuK1,
        "cpu-k1",
        Engine::CpuMulti,
        P::Fixed(FIXED_SIZE),
        B::CpuK1,
        "CPU twin of the paper's K1 (a 64×64 window)",
    ),
    row(B::CpuK2, "cpu-k2", Engine::CpuMulti, P::Classes, B::CpuK2, "CPU twin of the paper's K2 (16/32/64 windows)"),
    row(B::VkK1, "vk-k1", Engine::Vulkan(Kernel::K1), P::Fixed(FIXED_SIZE), B::CpuK1, "the paper's K1 on Vulkan"),
    row(B::VkK2, "vk-k2", Engine::Vulkan(Kernel::K2), P::Classes, B::CpuK2, "the paper's K2 on Vulkan"),
    row(
        B::VkK3,
        "vk-k3",
        Engine::Vulkan(Kernel::K3),
        P::Proper,
        B::CpuMulti,
        "the paper's K3 on Vulkan (proper windows rounded for the lanes)",
    ),
    row(B::VkFast, "vk-fast", Engine::Vulkan(Kernel::Fast), P::Proper, B::Cpu, "the cpu backend's search on Vulkan"),
    row(
        B::VkFull,
        "vk-full",
        Engine::Vulkan(Kernel::Full),
        P::Full,
        B::CpuFull,
        "the definition itself on Vulkan: cpu-full's grid, searched per point",
    ),
];

// Row i describes variant i.
const _: () = {
    let mut i = 0;
    while i < TABLE.len() {
        assert!(TABLE[i].backend as usize == i, "TABLE rows follow Backend's order");
        i += 1;
    }
};

const fn all() -> [Backend; 11] {
    let mut out = [Backend::Cpu; 11];
    let mut i = 0;
    while i < TABLE.len() {
        out[i] = TABLE[i].backend;
        i += 1;
    }
    out
}

impl Backend {
    /// Every backend, in table order.
    pub const ALL: [Backend; 11] = all();
    /// The backends that need no GPU.
    pub const CPU: [Backend; 6] =
        [Backend::Cpu, Backend::CpuFull, Backend::CpuSingle, Backend::CpuMulti, Backend::CpuK1, Backend::CpuK2];
    /// The Vulkan backends (feature `vulkan`).
    pub const VULKAN: [Backend; 5] = [Backend::VkK1, Backend::VkK2, Backend::VkK3, Backend::VkFast, Backend::VkFull];

    /// This backend's row of [`TABLE`].
    pub fn row(self) -> &'static Row {
        &TABLE[self as usize]
    }

    /// Its name, as `--backend` takes it.
    pub fn name(self) -> &'static str {
        self.row().name
    }

    /// The window policy of its mask.
    pub fn policy(self) -> WindowPolicy {
        self.row().policy
    }

    /// What computes its mask.
    pub fn engine(self) -> Engine {
        self.row().engine
    }

    /// The Vulkan kernel of a vk backend.
    pub fn kernel(self) -> Option<Kernel> {
        match self.engine() {
            Engine::Vulkan(k) => Some(k),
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

    /// An error unless the backend [takes the level frame](Backend::takes_level).
    pub fn check_takes_level(self) -> Result<()> {
        if self.takes_level() {
            return Ok(());
        }
        Err(Error::Unsupported(format!(
            "backend {self} runs in the camera frame only (the paper's windows of K1/K2/K3); \
             use --level camera, or a backend that takes the level frame (cpu-full, cpu, cpu-multi, vk-fast)"
        )))
    }

    /// The CPU backend that computes the same mask bit for bit.
    pub fn cpu_twin(self) -> Backend {
        self.row().twin
    }

    /// The library's default backend when none is named (the C API's
    /// NULL): the fastest exact one that needs no device.
    pub fn best_available() -> Backend {
        Backend::Cpu
    }

    /// Every backend name, comma-separated (for error messages).
    pub fn names() -> String {
        TABLE.map(|r| r.name).join(", ")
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
        TABLE
            .iter()
            .find(|r| r.name == s)
            .map(|r| r.backend)
            .ok_or_else(|| Error::Backend(format!("unknown backend {s:?}; known: {}", Backend::names())))
    }
}
