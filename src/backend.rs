//! The named backends: each is a window policy plus an engine that walks it.
use crate::error::{Error, Result};
use crate::window::{WindowPolicy, FIXED_SIZE};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Backend {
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
}

impl Backend {
    pub const ALL: [Backend; 5] = [
        Backend::CpuFull,
        Backend::CpuSingle,
        Backend::CpuMulti,
        Backend::CpuK1,
        Backend::CpuK2,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Backend::CpuFull => "cpu-full",
            Backend::CpuSingle => "cpu-single",
            Backend::CpuMulti => "cpu-multi",
            Backend::CpuK1 => "cpu-k1",
            Backend::CpuK2 => "cpu-k2",
        }
    }

    pub fn policy(self) -> WindowPolicy {
        match self {
            Backend::CpuFull => WindowPolicy::Full,
            Backend::CpuSingle | Backend::CpuMulti => WindowPolicy::Proper,
            Backend::CpuK1 => WindowPolicy::Fixed(FIXED_SIZE),
            Backend::CpuK2 => WindowPolicy::Classes,
        }
    }

    /// The backend used when none is named.
    pub fn best_available() -> Backend {
        Backend::CpuMulti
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
            .ok_or_else(|| {
                Error::Backend(format!(
                    "unknown backend {s:?}; known: {}",
                    Backend::names()
                ))
            })
    }
}
