//! One error type for the whole crate: every message names what is wrong.
use std::path::PathBuf;

/// obsdet's result: [`Error`] unless said otherwise.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[derive(Debug, thiserror::Error)]
/// Everything that can go wrong, each naming what was wrong.
pub enum Error {
    /// A method or camera parameter out of its domain (the name comes first).
    #[error("invalid parameter {name}: {reason}")]
    Param {
        /// The parameter.
        name: &'static str,
        /// Why its value is refused.
        reason: String,
    },
    /// A file that could not be opened, read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// An input whose content is malformed or of a kind obsdet does not read.
    #[error("{what}: {message}")]
    Format {
        /// The input (file, topic, message).
        what: String,
        /// What is wrong with it.
        message: String,
    },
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
    VulkanCall {
        /// The Vulkan call, or what it was for.
        call: String,
        /// The driver's result.
        result: ash::vk::Result,
    },
    /// The Vulkan device was lost (driver reset, GPU fault, unplugged): the
    /// detector cannot run again; create a new one (or use a CPU backend).
    #[error("vulkan: device lost: {0}")]
    DeviceLost(String),
}

impl Error {
    /// A parameter out of its domain.
    pub fn param(name: &'static str, reason: impl Into<String>) -> Self {
        Error::Param { name, reason: reason.into() }
    }
    /// An input whose content is malformed.
    pub fn format(what: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Format { what: what.into(), message: message.into() }
    }
    /// A file that could not be read or written.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io { path: path.into(), source }
    }
}
