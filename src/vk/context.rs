//! The Vulkan instance, the choice of device and its one compute queue.
//! Features and limits are read once into [`DeviceInfo`], a plain struct
//! the rest of the crate reads instead of querying Vulkan again.
use super::error::{vk_err, Messages};
use super::names::Names;
use crate::error::{Error, Result};
use ash::vk;
use std::ffi::{c_void, CStr};
use std::sync::{Arc, Mutex};

/// What obsdet needs to know about a device, read once.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DeviceInfo {
    /// Its index among the loader's devices.
    pub index: usize,
    /// The driver's device name.
    pub name: String,
    /// discrete gpu, integrated gpu, cpu…
    pub kind: String,
    /// The driver's name and version.
    pub driver: String,
    /// The Vulkan version it supports.
    pub api_version: String,
    /// The default subgroup size.
    pub subgroup_size: u32,
    /// The range VK_EXT_subgroup_size_control / Vulkan 1.3 allows to require.
    pub subgroup_min: u32,
    /// See `subgroup_min`.
    pub subgroup_max: u32,
    /// Whether a compute pipeline may require a subgroup size.
    pub subgroup_control: bool,
    /// The most invocations a work-group may have.
    pub max_workgroup_invocations: u32,
    /// The widest work-group along x.
    pub max_workgroup_size_x: u32,
    /// The most work-groups a dispatch may have, per dimension.
    pub max_workgroup_count: [u32; 3],
    /// Bytes of push constants it takes.
    pub max_push_constants: u32,
    /// The largest storage buffer a descriptor may cover, bytes.
    pub max_storage_buffer_range: u32,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period: f32,
    /// Valid bits of compute-queue timestamps (0 = no timestamps).
    pub timestamp_bits: u32,
    /// The queue family obsdet computes on.
    pub queue_family: u32,
}

impl DeviceInfo {
    fn rank(&self, ty: vk::PhysicalDeviceType) -> u32 {
        match ty {
            vk::PhysicalDeviceType::DISCRETE_GPU => 0,
            vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
            vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
            vk::PhysicalDeviceType::CPU => 3,
            _ => 4,
        }
    }
}

/// Whether validation layers are requested: in tests, or by
/// `OBSDET_VK_VALIDATION=1`.
pub fn validation_requested() -> bool {
    std::env::var("OBSDET_VK_VALIDATION").is_ok_and(|v| v == "1")
}

const VALIDATION: &CStr = c"VK_LAYER_KHRONOS_validation";

/// An instance, with its debug messenger when validating.
pub struct Instance {
    /// The loaded Vulkan loader.
    pub entry: ash::Entry,
    /// The instance.
    pub raw: ash::Instance,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// Shared with the messenger, which gets the Mutex's (stable) address.
    messages: Arc<Mutex<Vec<String>>>,
    /// Whether `VK_EXT_debug_utils` is enabled (object names, regions).
    pub debug_utils: bool,
}

impl Instance {
    /// An instance, with validation and its messenger when `validate`.
    pub fn new(validate: bool) -> Result<Self> {
        // SAFETY: loading the system Vulkan loader runs its initializers;
        // the entry is kept alive as long as the instance (same struct).
        let entry = unsafe { ash::Entry::load() }
            .map_err(|e| Error::Vulkan(format!("no Vulkan loader (libvulkan.so.1) could be loaded: {e}")))?;
        let app = vk::ApplicationInfo::default()
            .application_name(c"obsdet")
            // The device's own version caps what is used; 1.3 brings
            // subgroup size control in core.
            .api_version(vk::API_VERSION_1_3);
        let mut layers = vec![];
        let mut extensions = vec![];
        // Debug utils whenever the loader offers it (it implements the
        // extension itself): names cost a call per object at creation.
        // SAFETY: a plain enumeration call on a loaded entry.
        let offered = unsafe { entry.enumerate_instance_extension_properties(None) }.unwrap_or_default();
        let debug_utils =
            validate || offered.iter().any(|e| e.extension_name_as_c_str() == Ok(ash::ext::debug_utils::NAME));
        if debug_utils {
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        if validate {
            // SAFETY: plain enumeration calls on a loaded entry.
            let available = unsafe { entry.enumerate_instance_layer_properties() }.map_err(vk_err("layers"))?;
            if !available.iter().any(|l| l.layer_name_as_c_str() == Ok(VALIDATION)) {
                return Err(Error::Vulkan(
                    "validation requested but VK_LAYER_KHRONOS_validation is not installed (Debian: vulkan-validationlayers)".into(),
                ));
            }
            layers.push(VALIDATION.as_ptr());
        }
        let sync = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&sync);
        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions);
        if validate {
            info = info.push_next(&mut features);
        }
        // SAFETY: every pointer in `info` outlives the call.
        let raw = unsafe { entry.create_instance(&info, None) }.map_err(vk_err("vkCreateInstance"))?;
        let messages: Arc<Mutex<Vec<String>>> = Arc::default();
        let debug = if validate {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &raw);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::WARNING | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(on_message))
                .user_data(Arc::as_ptr(&messages) as *mut c_void);
            // SAFETY: the user data (the Mutex inside the Arc this struct
            // holds) lives until the messenger is destroyed in Drop.
            let messenger = unsafe { loader.create_debug_utils_messenger(&info, None) };
            match messenger {
                Ok(m) => Some((loader, m)),
                Err(e) => {
                    // SAFETY: nothing was created from the instance yet.
                    unsafe { raw.destroy_instance(None) };
                    return Err(vk_err("vkCreateDebugUtilsMessengerEXT")(e));
                }
            }
        } else {
            None
        };
        Ok(Instance { entry, raw, debug, messages, debug_utils })
    }

    /// The validation messages seen so far.
    pub fn messages(&self) -> Messages {
        Messages(Arc::clone(&self.messages))
    }

    /// Every physical device with what obsdet needs of it.
    pub fn devices(&self) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo, vk::PhysicalDeviceType)>> {
        // SAFETY: queries on a live instance.
        let handles = unsafe { self.raw.enumerate_physical_devices() }.map_err(vk_err("vkEnumeratePhysicalDevices"))?;
        let mut out = vec![];
        for (index, pd) in handles.into_iter().enumerate() {
            if let Some((info, ty)) = self.describe(index, pd) {
                out.push((pd, info, ty));
            }
        }
        Ok(out)
    }

    fn describe(&self, index: usize, pd: vk::PhysicalDevice) -> Option<(DeviceInfo, vk::PhysicalDeviceType)> {
        let mut subgroup = vk::PhysicalDeviceSubgroupProperties::default();
        let mut control = vk::PhysicalDeviceSubgroupSizeControlProperties::default();
        let mut driver = vk::PhysicalDeviceDriverProperties::default();
        // SAFETY: queries on a live instance; the chained structs outlive them.
        let (props, families, control_features) = unsafe {
            let base = self.raw.get_physical_device_properties(pd);
            let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut subgroup);
            let has_12 = base.api_version >= vk::API_VERSION_1_2;
            let has_13 = base.api_version >= vk::API_VERSION_1_3;
            if has_12 {
                props2 = props2.push_next(&mut driver);
            }
            if has_13 {
                props2 = props2.push_next(&mut control);
            }
            self.raw.get_physical_device_properties2(pd, &mut props2);
            let families = self.raw.get_physical_device_queue_family_properties(pd);
            let mut control_f = vk::PhysicalDeviceSubgroupSizeControlFeatures::default();
            if has_13 {
                let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut control_f);
                self.raw.get_physical_device_features2(pd, &mut f2);
            }
            (base, families, control_f.subgroup_size_control == vk::TRUE)
        };
        let family = families.iter().position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))? as u32;
        let limits = props.limits;
        let v = props.api_version;
        let (min, max) = if control.max_subgroup_size > 0 {
            (control.min_subgroup_size, control.max_subgroup_size)
        } else {
            (subgroup.subgroup_size, subgroup.subgroup_size)
        };
        let info = DeviceInfo {
            index,
            name: props.device_name_as_c_str().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
            kind: format!("{:?}", props.device_type).to_lowercase().replace('_', " "),
            driver: driver
                .driver_name_as_c_str()
                .ok()
                .map(|n| n.to_string_lossy().into_owned())
                .filter(|n| !n.is_empty())
                .map(|n| {
                    format!("{n} {}", driver.driver_info_as_c_str().map(|s| s.to_string_lossy()).unwrap_or_default())
                })
                .unwrap_or_else(|| format!("version {:#x}", props.driver_version)),
            api_version: format!(
                "{}.{}.{}",
                vk::api_version_major(v),
                vk::api_version_minor(v),
                vk::api_version_patch(v)
            ),
            subgroup_size: subgroup.subgroup_size,
            subgroup_min: min,
            subgroup_max: max,
            subgroup_control: control_features
                && control.required_subgroup_size_stages.contains(vk::ShaderStageFlags::COMPUTE),
            max_workgroup_invocations: limits.max_compute_work_group_invocations,
            max_workgroup_size_x: limits.max_compute_work_group_size[0],
            max_workgroup_count: limits.max_compute_work_group_count,
            max_push_constants: limits.max_push_constants_size,
            max_storage_buffer_range: limits.max_storage_buffer_range,
            timestamp_period: limits.timestamp_period,
            timestamp_bits: families[family as usize].timestamp_valid_bits,
            queue_family: family,
        };
        Some((info, props.device_type))
    }

    /// The device named by `wanted` (an index or a part of its name), or
    /// the best kind: discrete > integrated > virtual > CPU.
    pub fn choose(&self, wanted: Option<&str>) -> Result<(vk::PhysicalDevice, DeviceInfo)> {
        let devices = self.devices()?;
        if devices.is_empty() {
            return Err(Error::Vulkan("no Vulkan device with a compute queue was found".into()));
        }
        let chosen = match wanted {
            Some(w) => devices
                .into_iter()
                .find(|(_, i, _)| w.parse() == Ok(i.index) || i.name.to_lowercase().contains(&w.to_lowercase())),
            None => devices.into_iter().min_by_key(|(_, i, ty)| (i.rank(*ty), i.index)),
        };
        chosen.map(|(pd, info, _)| (pd, info)).ok_or_else(|| {
            Error::Vulkan(format!("no Vulkan device matches {:?} (see `obsdet info`)", wanted.unwrap_or("")))
        })
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: the devices made from this instance are gone (Context
        // drops its Device first); nothing uses these handles after this.
        unsafe {
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.raw.destroy_instance(None);
        }
    }
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: Vulkan passes valid callback data for the call's duration;
    // `user` is the Mutex set at creation, alive while the messenger is.
    let text = unsafe { data.as_ref().and_then(|d| d.message_as_c_str()).map(|m| m.to_string_lossy().into_owned()) };
    let line = format!("{severity:?}: {}", text.unwrap_or_default());
    // SAFETY: `user` is the Mutex<Vec<String>> given at the messenger's
    // creation, which outlives the messenger (destroyed first).
    if let Some(store) = unsafe { (user as *const Mutex<Vec<String>>).as_ref() } {
        if let Ok(mut v) = store.lock() {
            v.push(line);
        }
    }
    vk::FALSE
}

/// The logical device with its compute queue.
pub struct Device {
    /// The logical device.
    pub raw: ash::Device,
    /// Its compute queue.
    pub queue: vk::Queue,
    /// The physical device it was made from.
    pub physical: vk::PhysicalDevice,
    /// What it can do.
    pub info: DeviceInfo,
    /// Object names and command regions (no-ops without debug utils).
    pub names: Names,
}

impl Device {
    /// A device with one compute queue (subgroup size control when it has it).
    pub fn new(instance: &Instance, physical: vk::PhysicalDevice, info: DeviceInfo) -> Result<Self> {
        let priorities = [1.0];
        let queues =
            [vk::DeviceQueueCreateInfo::default().queue_family_index(info.queue_family).queue_priorities(&priorities)];
        let mut control = vk::PhysicalDeviceSubgroupSizeControlFeatures::default().subgroup_size_control(true);
        let mut create = vk::DeviceCreateInfo::default().queue_create_infos(&queues);
        if info.subgroup_control {
            create = create.push_next(&mut control);
        }
        // SAFETY: `create` and what it points to outlive the call.
        let raw = unsafe { instance.raw.create_device(physical, &create, None) }.map_err(vk_err("vkCreateDevice"))?;
        // SAFETY: the family was created above with one queue.
        let queue = unsafe { raw.get_device_queue(info.queue_family, 0) };
        let names = Names::new(&instance.raw, &raw, instance.debug_utils);
        names.object(queue, "obsdet compute queue");
        Ok(Device { raw, queue, physical, info, names })
    }
}
