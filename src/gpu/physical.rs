//! The physical devices: what each offers that this project depends on
//! (`tetradisp devices`), and which one a command uses.

use std::ffi::CStr;

use ash::vk;
use serde::Serialize;

use crate::gpu::instance::Instance;
use crate::gpu::GpuError;

/// What this project depends on, per physical device (`tetradisp devices`).
#[derive(Clone, Debug, Serialize)]
pub struct DeviceInfo {
    pub index: usize,
    pub name: String,
    pub device_type: String,
    pub api_version: String,
    pub driver_name: String,
    pub driver_info: String,
    pub vendor_id: u32,
    pub device_id: u32,
    /// The driver's own version number (vendor-specific encoding; Mesa's is VK_MAKE_VERSION).
    pub driver_version: u32,
    /// The pipeline-cache UUID (hex): equal UUIDs accept each other's pipeline caches.
    pub pipeline_cache_uuid: String,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period: f32,
    /// Valid bits of timestamps on the chosen graphics queue family (0: no timestamps).
    pub timestamp_valid_bits: u32,
    pub pipeline_statistics: bool,
    pub geometry_shader: bool,
    pub tessellation_shader: bool,
    pub fill_mode_non_solid: bool,
    /// Stores and atomics in fragment shaders (the ray cast's nearest-hit early-out).
    pub fragment_stores_and_atomics: bool,
    /// f64 in shaders (the GPU decomposition's predicate, as the CPU's).
    pub shader_float64: bool,
    pub max_fragment_input_components: u32,
    pub max_push_constants_size: u32,
    /// Fractional bits of texel coordinates in filtering (bilinear weight precision).
    pub sub_texel_precision_bits: u32,
    pub memory_types: u32,
    /// All memory types are device-local and host-visible (lavapipe, integrated GPUs).
    pub unified_memory: bool,
    pub graphics_queue_family: Option<u32>,
    /// Meets the project's minimum (Vulkan 1.3, a graphics queue).
    pub usable: bool,
}

impl DeviceInfo {
    fn rank(&self) -> u32 {
        match self.device_type.as_str() {
            "discrete" => 0,
            "integrated" => 1,
            "virtual" => 2,
            "cpu" => 3,
            _ => 4,
        }
    }
}

fn type_name(t: vk::PhysicalDeviceType) -> &'static str {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => "discrete",
        vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated",
        vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual",
        vk::PhysicalDeviceType::CPU => "cpu",
        _ => "other",
    }
}

fn version_string(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

fn cstr_field(bytes: &[std::ffi::c_char]) -> String {
    // SAFETY: Vulkan guarantees these fixed arrays are NUL-terminated.
    unsafe { CStr::from_ptr(bytes.as_ptr()) }
        .to_string_lossy()
        .into_owned()
}

/// RenderDoc 1.24 reports a Vulkan 1.3 device as 1.2 when it lacks
/// bufferDeviceAddressCaptureReplay (lavapipe does), so that applications that need buffer
/// device addresses stay on 1.2 (renderdoc/driver/vulkan/wrappers/vk_get_funcs.cpp,
/// ClampPhysDevAPIVersion). tetradisp uses none; under RenderDoc such a device stays usable
/// when it reports every Vulkan 1.3 feature tetradisp enables (`--capture`, gpu::capture).
fn clamped_by_renderdoc(instance: &Instance, pd: vk::PhysicalDevice, api_version: u32) -> bool {
    if api_version != vk::API_VERSION_1_2 || !crate::gpu::capture::renderdoc_loaded() {
        return false;
    }
    let mut v13 = vk::PhysicalDeviceVulkan13Features::default();
    let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut v13);
    // SAFETY: a feature query on a physical device of this instance (1.3 instance).
    unsafe { instance.raw.get_physical_device_features2(pd, &mut f2) };
    [
        v13.dynamic_rendering,
        v13.synchronization2,
        v13.shader_demote_to_helper_invocation,
        v13.shader_terminate_invocation,
        v13.maintenance4,
    ]
    .iter()
    .all(|&f| f == vk::TRUE)
}

/// Describes every physical device the loader reports.
pub fn enumerate(instance: &Instance) -> Result<Vec<(vk::PhysicalDevice, DeviceInfo)>, GpuError> {
    // SAFETY: enumeration on a live instance.
    let devices = unsafe { instance.raw.enumerate_physical_devices() }?;
    let mut out = Vec::new();
    for (index, &pd) in devices.iter().enumerate() {
        let mut driver = vk::PhysicalDeviceDriverProperties::default();
        let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
        // SAFETY: queries on a physical device of this instance; props2 chain is well formed.
        let (props, features, queues, memory) = unsafe {
            instance
                .raw
                .get_physical_device_properties2(pd, &mut props2);
            (
                props2.properties,
                instance.raw.get_physical_device_features(pd),
                instance.raw.get_physical_device_queue_family_properties(pd),
                instance.raw.get_physical_device_memory_properties(pd),
            )
        };
        let graphics = queues
            .iter()
            .position(|q| q.queue_flags.contains(vk::QueueFlags::GRAPHICS));
        let types = &memory.memory_types[..memory.memory_type_count as usize];
        let unified = types.iter().all(|t| {
            t.property_flags.contains(
                vk::MemoryPropertyFlags::DEVICE_LOCAL | vk::MemoryPropertyFlags::HOST_VISIBLE,
            )
        });
        let info = DeviceInfo {
            index,
            name: cstr_field(&props.device_name),
            device_type: type_name(props.device_type).into(),
            api_version: version_string(props.api_version),
            driver_name: cstr_field(&driver.driver_name),
            driver_info: cstr_field(&driver.driver_info),
            vendor_id: props.vendor_id,
            device_id: props.device_id,
            driver_version: props.driver_version,
            pipeline_cache_uuid: props
                .pipeline_cache_uuid
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect(),
            timestamp_period: props.limits.timestamp_period,
            timestamp_valid_bits: graphics
                .map(|g| queues[g].timestamp_valid_bits)
                .unwrap_or(0),
            pipeline_statistics: features.pipeline_statistics_query == vk::TRUE,
            geometry_shader: features.geometry_shader == vk::TRUE,
            tessellation_shader: features.tessellation_shader == vk::TRUE,
            fill_mode_non_solid: features.fill_mode_non_solid == vk::TRUE,
            fragment_stores_and_atomics: features.fragment_stores_and_atomics == vk::TRUE,
            shader_float64: features.shader_float64 == vk::TRUE,
            max_fragment_input_components: props.limits.max_fragment_input_components,
            max_push_constants_size: props.limits.max_push_constants_size,
            sub_texel_precision_bits: props.limits.sub_texel_precision_bits,
            memory_types: memory.memory_type_count,
            unified_memory: unified,
            graphics_queue_family: graphics.map(|g| g as u32),
            usable: graphics.is_some()
                && (props.api_version >= vk::API_VERSION_1_3
                    || clamped_by_renderdoc(instance, pd, props.api_version)),
        };
        out.push((pd, info));
    }
    Ok(out)
}

/// Picks a device: an explicit index (`--device N`, else `TETRADISP_DEVICE`) wins; otherwise
/// discrete, then integrated, then virtual, then CPU (lavapipe).
pub fn choose(
    devices: &[(vk::PhysicalDevice, DeviceInfo)],
    explicit: Option<usize>,
) -> Result<usize, GpuError> {
    if devices.is_empty() {
        return Err(GpuError::NoDevice);
    }
    let explicit = match explicit {
        Some(i) => Some(i),
        None => match std::env::var("TETRADISP_DEVICE") {
            Ok(s) if !s.trim().is_empty() => Some(
                s.trim()
                    .parse()
                    .map_err(|_| GpuError::BadDeviceIndex(s.clone(), devices.len()))?,
            ),
            _ => None,
        },
    };
    if let Some(i) = explicit {
        let (_, info) = devices
            .get(i)
            .ok_or_else(|| GpuError::BadDeviceIndex(i.to_string(), devices.len()))?;
        if !info.usable {
            return Err(GpuError::Unsuitable(info.name.clone()));
        }
        return Ok(i);
    }
    devices
        .iter()
        .enumerate()
        .filter(|(_, (_, info))| info.usable)
        .min_by_key(|(_, (_, info))| info.rank())
        .map(|(i, _)| i)
        .ok_or(GpuError::NoDevice)
}
