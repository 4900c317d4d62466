//! Vulkan instance, validation layers and the debug-message collector.

use std::ffi::{c_void, CStr};
use std::sync::{Arc, Mutex};

use ash::vk;

use crate::gpu::GpuError;

pub const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// One message from the validation layer or the loader.
#[derive(Clone, Debug)]
pub struct DebugMessage {
    pub severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    pub kind: vk::DebugUtilsMessageTypeFlagsEXT,
    pub id_name: String,
    pub text: String,
}

impl std::fmt::Display for DebugMessage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "[{:?} {:?}] {}: {}",
            self.severity, self.kind, self.id_name, self.text
        )
    }
}

/// Every warning and error the messenger saw. Tests hold a clone of the `Arc` past the
/// device's destruction, so that leak reports made at `vkDestroyDevice` are seen too.
#[derive(Default, Debug)]
pub struct MessageLog {
    messages: Mutex<Vec<DebugMessage>>,
    /// Also echo each message to stderr as it arrives (interactive use).
    echo: bool,
}

impl MessageLog {
    /// The messages, also after a panic elsewhere poisoned the lock (a push is atomic).
    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<DebugMessage>> {
        self.messages.lock().unwrap_or_else(|e| e.into_inner())
    }
    pub fn messages(&self) -> Vec<DebugMessage> {
        self.lock().clone()
    }
    pub fn count(&self) -> usize {
        self.lock().len()
    }
    pub fn take(&self) -> Vec<DebugMessage> {
        std::mem::take(&mut *self.lock())
    }
}

unsafe extern "system" fn debug_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    kind: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: `user` is the `MessageLog` that `Instance` keeps alive until after the
    // messenger is destroyed; `data` is valid for the duration of the callback.
    unsafe {
        let log = &*(user as *const MessageLog);
        let data = &*data;
        let cstr = |p: *const std::ffi::c_char| {
            if p.is_null() {
                String::new()
            } else {
                CStr::from_ptr(p).to_string_lossy().into_owned()
            }
        };
        let msg = DebugMessage {
            severity,
            kind,
            id_name: cstr(data.p_message_id_name),
            text: cstr(data.p_message),
        };
        if log.echo {
            eprintln!("vulkan: {msg}");
        }
        log.lock().push(msg);
    }
    vk::FALSE
}

/// Owns the loader entry, the `VkInstance` and the debug messenger.
pub struct Instance {
    pub entry: ash::Entry,
    pub raw: ash::Instance,
    pub debug_utils: Option<ash::ext::debug_utils::Instance>,
    messenger: vk::DebugUtilsMessengerEXT,
    pub log: Arc<MessageLog>,
    pub validation: bool,
}

/// What the validation layer checks besides its core checks (`--validate=…`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ValidationMode {
    /// Synchronisation validation: hazards between commands, submissions and the host (on
    /// whenever no mode is named).
    Sync,
    /// GPU-assisted validation: out-of-bounds descriptor and buffer accesses checked by
    /// instrumented shaders (slow).
    GpuAssisted,
    /// The layer's best-practices warnings.
    BestPractices,
}

#[derive(Clone, Debug, Default)]
pub struct InstanceOptions {
    /// Enable VK_LAYER_KHRONOS_validation; an error if the layer is not installed.
    pub validation: bool,
    /// Validation features on top of the core checks; empty means [`ValidationMode::Sync`].
    pub modes: Vec<ValidationMode>,
    /// Print each debug message to stderr as it arrives.
    pub echo_messages: bool,
    /// Instance extensions a window surface needs (`ash_window::enumerate_required_extensions`;
    /// empty offscreen).
    pub surface_extensions: Vec<&'static CStr>,
}

impl Instance {
    pub fn new(options: &InstanceOptions) -> Result<Arc<Self>, GpuError> {
        // SAFETY: loading libvulkan runs its initialisers; this is the documented way in.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| GpuError::NoLoader(e.to_string()))?;

        // SAFETY: plain enumeration calls on a loaded entry.
        let layers = unsafe { entry.enumerate_instance_layer_properties() }?;
        let has_layer = |name: &CStr| {
            layers
                .iter()
                .any(|l| l.layer_name_as_c_str().ok() == Some(name))
        };
        if options.validation && !has_layer(VALIDATION_LAYER) {
            return Err(GpuError::NoValidationLayer);
        }
        // SAFETY: as above.
        let extensions = unsafe { entry.enumerate_instance_extension_properties(None) }?;
        let has_debug_utils = extensions
            .iter()
            .any(|e| e.extension_name_as_c_str().ok() == Some(ash::ext::debug_utils::NAME));

        let app_name = c"tetradisp";
        let app = vk::ApplicationInfo::default()
            .application_name(app_name)
            .application_version(1)
            .engine_name(app_name)
            .api_version(vk::API_VERSION_1_3);
        let layer_names: Vec<*const std::ffi::c_char> = if options.validation {
            vec![VALIDATION_LAYER.as_ptr()]
        } else {
            vec![]
        };
        let mut ext_names: Vec<*const std::ffi::c_char> = options
            .surface_extensions
            .iter()
            .map(|e| e.as_ptr())
            .collect();
        if has_debug_utils {
            ext_names.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        // Synchronisation validation (hazards between commands, submissions and the host)
        // comes with the layer's VK_EXT_validation_features.
        let sync_validation = if options.validation {
            // SAFETY: enumeration of the extensions a present layer provides.
            let layer_exts =
                unsafe { entry.enumerate_instance_extension_properties(Some(VALIDATION_LAYER)) }?;
            layer_exts.iter().any(|e| {
                e.extension_name_as_c_str().ok() == Some(ash::ext::validation_features::NAME)
            })
        } else {
            false
        };
        if options.validation && !sync_validation {
            return Err(GpuError::NoValidationLayer);
        }
        if sync_validation {
            ext_names.push(ash::ext::validation_features::NAME.as_ptr());
        }
        let modes = if options.modes.is_empty() {
            vec![ValidationMode::Sync]
        } else {
            options.modes.clone()
        };
        let enabled_features: Vec<vk::ValidationFeatureEnableEXT> = modes
            .iter()
            .flat_map(|m| match m {
                ValidationMode::Sync => {
                    vec![vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION]
                }
                ValidationMode::GpuAssisted => vec![
                    vk::ValidationFeatureEnableEXT::GPU_ASSISTED,
                    vk::ValidationFeatureEnableEXT::GPU_ASSISTED_RESERVE_BINDING_SLOT,
                ],
                ValidationMode::BestPractices => {
                    vec![vk::ValidationFeatureEnableEXT::BEST_PRACTICES]
                }
            })
            .collect();
        let mut validation_features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled_features);

        let log = Arc::new(MessageLog {
            messages: Mutex::new(Vec::new()),
            echo: options.echo_messages,
        });
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(
                vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                    | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
            )
            .message_type(
                vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                    | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                    | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
            )
            .pfn_user_callback(Some(debug_callback))
            .user_data(Arc::as_ptr(&log) as *mut c_void);

        let mut create = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_names)
            .enabled_extension_names(&ext_names);
        if has_debug_utils {
            // Chained so that messages from vkCreateInstance/vkDestroyInstance are caught too.
            create = create.push_next(&mut messenger_info);
        }
        if sync_validation {
            create = create.push_next(&mut validation_features);
        }
        // SAFETY: every pointer in `create` outlives the call.
        let raw = unsafe { entry.create_instance(&create, None) }.map_err(|e| match e {
            // The loader found no driver manifest at all.
            vk::Result::ERROR_INCOMPATIBLE_DRIVER => GpuError::NoDevice,
            e => GpuError::Vk(e),
        })?;

        let (debug_utils, messenger) = if has_debug_utils {
            let du = ash::ext::debug_utils::Instance::new(&entry, &raw);
            // SAFETY: `messenger_info`'s user data (the log) lives as long as `Instance`.
            match unsafe { du.create_debug_utils_messenger(&messenger_info, None) } {
                Ok(m) => (Some(du), m),
                Err(e) => {
                    // No `Instance` owns `raw` yet, so its Drop would not run: destroy it here.
                    // SAFETY: nothing was created from `raw` (the messenger failed).
                    unsafe { raw.destroy_instance(None) };
                    return Err(e.into());
                }
            }
        } else {
            (None, vk::DebugUtilsMessengerEXT::null())
        };
        Ok(Arc::new(Self {
            entry,
            raw,
            debug_utils,
            messenger,
            log,
            validation: options.validation,
        }))
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: every device made from this instance holds an Arc to it, so none is left.
        unsafe {
            if let Some(du) = &self.debug_utils {
                du.destroy_debug_utils_messenger(self.messenger, None);
            }
            self.raw.destroy_instance(None);
        }
    }
}
