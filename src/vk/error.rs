//! How Vulkan failures become obsdet errors, and the validation layer's
//! messages: what every module of `vk/` reports through, kept apart from
//! the engine so that none of them reaches back into `vk/mod.rs`.
use crate::error::Error;
use ash::vk;
use std::sync::{Arc, Mutex};

/// The error of a failed call `what`: device loss as such (the detector
/// cannot run again), anything else with the call and its `vk::Result`.
pub(crate) fn vk_err(what: &'static str) -> impl Fn(vk::Result) -> Error {
    move |r| match r {
        vk::Result::ERROR_DEVICE_LOST => Error::DeviceLost(format!("{what} returned {r:?}")),
        result => Error::VulkanCall { call: what.to_string(), result },
    }
}

/// Validation-layer messages collected by the debug messenger.
#[derive(Clone, Default)]
pub struct Messages(pub(crate) Arc<Mutex<Vec<String>>>);

impl Messages {
    /// The messages seen since the last call, emptied.
    pub fn take(&self) -> Vec<String> {
        self.0.lock().map(|mut v| std::mem::take(&mut *v)).unwrap_or_default()
    }
}
