//! One error type for the whole crate: every message names what is wrong.
use std::path::PathBuf;

pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A method or camera parameter out of its domain (the name comes first).
    #[error("invalid parameter {name}: {reason}")]
    Param { name: &'static str, reason: String },
    /// A file that could not be opened, read or written.
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    /// An input whose content is malformed or of a kind obsdet does not read.
    #[error("{what}: {message}")]
    Format { what: String, message: String },
    /// A valid input that the chosen backend cannot process.
    #[error("{0}")]
    Unsupported(String),
    /// No such backend, or it is not available on this machine.
    #[error("{0}")]
    Backend(String),
    /// No usable Vulkan loader or device, or a Vulkan-side limit.
    #[error("vulkan: {0}")]
    Vulkan(String),
    /// A Vulkan call failed (out of memory among them): the call, or what
    /// it was for, and the driver's result.
    #[cfg(feature = "vulkan")]
    #[error("vulkan: {call} failed: {result} ({result:?})")]
    VulkanCall { call: String, result: ash::vk::Result },
    /// The Vulkan device was lost (driver reset, GPU fault, unplugged): the
    /// detector cannot run again; create a new one (or use a CPU backend).
    #[error("vulkan: device lost: {0}")]
    DeviceLost(String),
}

impl Error {
    pub fn param(name: &'static str, reason: impl Into<String>) -> Self {
        Error::Param { name, reason: reason.into() }
    }
    pub fn format(what: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Format { what: what.into(), message: message.into() }
    }
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
}
