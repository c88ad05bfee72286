//! Object names and command regions through `VK_EXT_debug_utils`, so that
//! validation messages, RenderDoc and vendor profilers show "k3_proper" or
//! "cloud" instead of a bare handle. Without the extension every call here
//! does nothing. A failed naming call is ignored: names are a diagnostic,
//! never a reason for a frame to fail.
use ash::vk;
use std::ffi::CString;
#[cfg(feature = "test-hooks")]
use std::sync::{Arc, Mutex};

/// The device's naming entry points, when the instance has the extension.
#[derive(Clone)]
pub struct Names {
    loader: Option<ash::ext::debug_utils::Device>,
    /// Every name given, for the tests.
    #[cfg(feature = "test-hooks")]
    given: Arc<Mutex<Vec<String>>>,
}

impl Names {
    /// `enabled`: whether the instance was created with the extension.
    pub fn new(instance: &ash::Instance, device: &ash::Device, enabled: bool) -> Self {
        Names {
            loader: enabled.then(|| ash::ext::debug_utils::Device::new(instance, device)),
            #[cfg(feature = "test-hooks")]
            given: Arc::default(),
        }
    }

    /// Whether names reach the driver and tools.
    pub fn enabled(&self) -> bool {
        self.loader.is_some()
    }

    /// Names one object of this device.
    pub fn object<H: vk::Handle>(&self, handle: H, name: &str) {
        let Some(loader) = &self.loader else { return };
        let text = c_text(name);
        let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&text);
        // SAFETY: `handle` is a live object of the device the loader was
        // made for; `info` and the string outlive the call.
        let named = unsafe { loader.set_debug_utils_object_name(&info) }.is_ok();
        #[cfg(feature = "test-hooks")]
        if named {
            self.given.lock().expect("names lock").push(name.to_string());
        }
        let _ = named;
    }

    /// Opens a labelled region of `cmd` (closed by [`Names::end`]).
    pub fn begin(&self, cmd: vk::CommandBuffer, name: &str) {
        let Some(loader) = &self.loader else { return };
        let text = c_text(name);
        let label = vk::DebugUtilsLabelEXT::default().label_name(&text);
        // SAFETY: `cmd` is in the recording state; the label outlives the call.
        unsafe { loader.cmd_begin_debug_utils_label(cmd, &label) };
    }

    /// Closes the region [`Names::begin`] opened last.
    pub fn end(&self, cmd: vk::CommandBuffer) {
        if let Some(loader) = &self.loader {
            // SAFETY: `cmd` is recording, inside a region begun on it.
            unsafe { loader.cmd_end_debug_utils_label(cmd) };
        }
    }

    /// The names given so far.
    #[cfg(feature = "test-hooks")]
    pub fn given(&self) -> Vec<String> {
        self.given.lock().expect("names lock").clone()
    }
}

/// `name` as a C string (a NUL inside, never in obsdet's names, becomes a space).
fn c_text(name: &str) -> CString {
    CString::new(name.replace('\0', " ")).unwrap_or_default()
}
