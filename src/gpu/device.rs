//! Physical-device choice, the logical device, its queue, the memory allocator, deferred
//! destruction and the fault-injection hook.

use std::ffi::CStr;
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};
use serde::Serialize;

use crate::gpu::deferred::{DeferredQueue, Garbage};
use crate::gpu::instance::{Instance, InstanceOptions};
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

#[derive(Clone, Debug, Default)]
pub struct DeviceOptions {
    pub instance: InstanceOptions,
    /// Physical-device index; `None` = automatic (see [`choose`]).
    pub device_index: Option<usize>,
    /// Driver-debugging switches every renderer on this device honours.
    pub switches: crate::gpu::switches::DriverSwitches,
    /// Enable VK_KHR_swapchain (the viewer); offscreen commands leave it off.
    pub swapchain: bool,
}

/// Counts every object creation and memory allocation (a "fault point") and can make the
/// k-th one fail: the test hook that proves every constructor leak-free on its error paths.
#[derive(Default)]
pub struct FaultInjector {
    calls: AtomicU64,
    fail_at: AtomicU64,
    /// The next fence wait reports a lost device (after the frame really finished).
    lose_device: std::sync::atomic::AtomicBool,
}

/// Owns the logical device, its queue, the allocator and the deferred-destruction queue.
/// Everything created from the device holds an `Arc<Device>`, so the device is destroyed
/// last (then the instance). Teardown order (Drop): wait idle, destroy the deferred garbage
/// (it may still hold allocations), drop the allocator (its memory blocks go back through
/// this device), destroy the device.
pub struct Device {
    pub instance: Arc<Instance>,
    pub physical: vk::PhysicalDevice,
    pub info: DeviceInfo,
    pub raw: ash::Device,
    /// Submits, presents and waits for idle go through [`Device::queue`]: Vulkan requires the
    /// queue's host access to be externally synchronised, and the viewer builds renderers
    /// (uploads, a warm-up frame) on a second thread.
    pub queue: vk::Queue,
    queue_lock: Mutex<()>,
    pub queue_family: u32,
    pub allocator: ManuallyDrop<Mutex<Allocator>>,
    pub debug_utils: Option<ash::ext::debug_utils::Device>,
    /// VK_EXT_calibrated_timestamps, where offered (see `gpu::calibration`).
    pub calibrated_timestamps: Option<ash::ext::calibrated_timestamps::Device>,
    /// VK_KHR_pipeline_executable_properties, where offered (`tetradisp shaders --stats`).
    pub executable_properties: Option<ash::khr::pipeline_executable_properties::Device>,
    pub(crate) labels: crate::gpu::debug::LabelLog,
    /// Pipelines created while `capture_executables` is on (`tetradisp shaders --stats`).
    pub(crate) captured: Mutex<Option<Vec<(String, vk::Pipeline)>>>,
    pub features: EnabledFeatures,
    pub limits: DeviceLimits,
    pub switches: crate::gpu::switches::DriverSwitches,
    deferred: DeferredQueue,
    faults: FaultInjector,
}

/// Optional features that were present and switched on.
#[derive(Clone, Copy, Debug, Default)]
pub struct EnabledFeatures {
    pub pipeline_statistics: bool,
    pub fill_mode_non_solid: bool,
    pub fragment_stores_and_atomics: bool,
    pub timestamps: bool,
    pub shader_float64: bool,
    pub tessellation_shader: bool,
}

/// Limits the project sizes things by.
#[derive(Clone, Copy, Debug)]
pub struct DeviceLimits {
    pub max_image_dimension_2d: u32,
    /// Bytes of the device-local heaps, and of one allocation at most.
    pub device_local_bytes: u64,
    pub max_allocation_bytes: u64,
    pub min_storage_buffer_offset_alignment: u64,
    pub min_uniform_buffer_offset_alignment: u64,
    /// Largest tessellation level (0 without tessellation shaders).
    pub max_tessellation_generation_level: u32,
}

/// Destroys a freshly created `ash::Device` unless construction completes.
struct DeviceGuard(Option<ash::Device>);

impl Drop for DeviceGuard {
    fn drop(&mut self) {
        if let Some(d) = self.0.take() {
            // SAFETY: nothing was created from the device yet (construction failed).
            unsafe { d.destroy_device(None) };
        }
    }
}

impl Device {
    pub fn new(options: &DeviceOptions) -> Result<Arc<Self>, GpuError> {
        let instance = Instance::new(&options.instance)?;
        let devices = enumerate(&instance)?;
        let chosen = choose(&devices, options.device_index)?;
        let (physical, info) = devices[chosen].clone();
        let queue_family = info
            .graphics_queue_family
            .ok_or_else(|| GpuError::Unsuitable(info.name.clone()))?;
        // SAFETY: a plain query on a physical device of this instance.
        let props = unsafe { instance.raw.get_physical_device_properties(physical) };
        // SAFETY: plain queries on a physical device of this instance.
        let (memory, max_allocation_bytes) = unsafe {
            let mut v11 = vk::PhysicalDeviceVulkan11Properties::default();
            let mut p2 = vk::PhysicalDeviceProperties2::default().push_next(&mut v11);
            instance
                .raw
                .get_physical_device_properties2(physical, &mut p2);
            (
                instance.raw.get_physical_device_memory_properties(physical),
                v11.max_memory_allocation_size,
            )
        };
        let device_local_bytes = memory.memory_heaps[..memory.memory_heap_count as usize]
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .sum();
        let limits = DeviceLimits {
            max_image_dimension_2d: props.limits.max_image_dimension2_d,
            device_local_bytes,
            max_allocation_bytes,
            min_storage_buffer_offset_alignment: props.limits.min_storage_buffer_offset_alignment,
            min_uniform_buffer_offset_alignment: props.limits.min_uniform_buffer_offset_alignment,
            max_tessellation_generation_level: if info.tessellation_shader {
                props.limits.max_tessellation_generation_level
            } else {
                0
            },
        };

        let features = EnabledFeatures {
            pipeline_statistics: info.pipeline_statistics,
            fill_mode_non_solid: info.fill_mode_non_solid,
            fragment_stores_and_atomics: info.fragment_stores_and_atomics,
            timestamps: info.timestamp_valid_bits > 0,
            shader_float64: info.shader_float64,
            tessellation_shader: info.tessellation_shader,
        };
        let core = vk::PhysicalDeviceFeatures::default()
            .pipeline_statistics_query(features.pipeline_statistics)
            .fill_mode_non_solid(features.fill_mode_non_solid)
            .fragment_stores_and_atomics(features.fragment_stores_and_atomics)
            .shader_float64(features.shader_float64)
            .tessellation_shader(features.tessellation_shader);
        let mut v12 = vk::PhysicalDeviceVulkan12Features::default().host_query_reset(true);
        let mut v13 = vk::PhysicalDeviceVulkan13Features::default()
            .dynamic_rendering(true)
            .synchronization2(true)
            // END_FRAGMENT's `demote` and `terminateInvocation` (core in Vulkan 1.3).
            .shader_demote_to_helper_invocation(true)
            .shader_terminate_invocation(true)
            // Debian's glslang 12 declares every compute stage's workgroup size with
            // OpExecutionModeId LocalSizeId under SPIR-V 1.6, which needs maintenance4 (a
            // feature every Vulkan 1.3 device supports); shaderc's glslang 15 emits LocalSize.
            .maintenance4(true);
        // SAFETY: enumeration on a physical device of this instance.
        let extensions = unsafe { instance.raw.enumerate_device_extension_properties(physical) }?;
        let has_extension = |name: &CStr| {
            extensions
                .iter()
                .any(|e| e.extension_name_as_c_str().ok() == Some(name))
        };
        let calibrated = crate::gpu::calibration::supported(&instance, physical, &extensions);
        let executable_properties = has_extension(ash::khr::pipeline_executable_properties::NAME)
            && {
                let mut f = vk::PhysicalDevicePipelineExecutablePropertiesFeaturesKHR::default();
                let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut f);
                // SAFETY: a feature query on a physical device offering the extension.
                unsafe {
                    instance
                        .raw
                        .get_physical_device_features2(physical, &mut f2)
                };
                f.pipeline_executable_info == vk::TRUE
            };
        let mut device_extensions = Vec::new();
        if options.swapchain {
            if !has_extension(ash::khr::swapchain::NAME) {
                return Err(GpuError::Unsuitable(format!(
                    "{} (no VK_KHR_swapchain: it cannot present to a window)",
                    info.name
                )));
            }
            device_extensions.push(ash::khr::swapchain::NAME.as_ptr());
        }
        if calibrated {
            device_extensions.push(ash::ext::calibrated_timestamps::NAME.as_ptr());
        }
        if executable_properties {
            device_extensions.push(ash::khr::pipeline_executable_properties::NAME.as_ptr());
        }
        let mut executable_features =
            vk::PhysicalDevicePipelineExecutablePropertiesFeaturesKHR::default()
                .pipeline_executable_info(executable_properties);
        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let create = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_features(&core)
            .enabled_extension_names(&device_extensions)
            .push_next(&mut v12)
            .push_next(&mut v13);
        let create = if executable_properties {
            create.push_next(&mut executable_features)
        } else {
            create
        };
        // SAFETY: `physical` comes from this instance; the create info outlives the call.
        let raw = unsafe { instance.raw.create_device(physical, &create, None) }?;
        let mut guard = DeviceGuard(Some(raw.clone()));
        // SAFETY: queue 0 of a family we asked one queue of.
        let queue = unsafe { raw.get_device_queue(queue_family, 0) };

        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.raw.clone(),
            device: raw.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: false,
            allocation_sizes: Default::default(),
        })
        .map_err(|e| GpuError::Allocation(e.to_string()))?;
        guard.0 = None; // the Device below owns it now
        let debug_utils = instance
            .debug_utils
            .as_ref()
            .map(|_| ash::ext::debug_utils::Device::new(&instance.raw, &raw));
        let calibrated_timestamps =
            calibrated.then(|| ash::ext::calibrated_timestamps::Device::new(&instance.raw, &raw));
        let executable_properties = executable_properties
            .then(|| ash::khr::pipeline_executable_properties::Device::new(&instance.raw, &raw));
        let device = Arc::new(Self {
            instance,
            physical,
            info,
            raw,
            queue,
            queue_lock: Mutex::new(()),
            queue_family,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            debug_utils,
            calibrated_timestamps,
            executable_properties,
            labels: crate::gpu::debug::LabelLog::default(),
            captured: Mutex::new(None),
            features,
            limits,
            switches: options.switches,
            deferred: DeferredQueue::default(),
            faults: FaultInjector::default(),
        });
        device.set_name(device.queue, "graphics queue");
        Ok(device)
    }

    /// Waits until the GPU is idle (teardown, single-shot renders).
    pub fn wait_idle(&self) -> Result<(), GpuError> {
        let _queue = self.lock_queue();
        // SAFETY: the queue lock is held, so no other thread submits while we wait.
        unsafe { self.raw.device_wait_idle() }?;
        Ok(())
    }

    /// Exclusive host access to the queue, held across a submit or a present.
    pub fn lock_queue(&self) -> std::sync::MutexGuard<'_, ()> {
        // A panic while holding it leaves nothing half-done on the queue's side.
        self.queue_lock
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// The allocator, also when a panic poisoned its lock (its state stays consistent:
    /// gpu-allocator updates it before returning).
    pub fn allocator(&self) -> MutexGuard<'_, Allocator> {
        self.allocator.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Refuses a plan that needs more than 90 % of the device-local memory (the rest is
    /// headroom for the allocator's blocks and the driver): a user error with the figures.
    pub fn check_budget(&self, bytes: u64, what: &str) -> Result<(), GpuError> {
        let budget = self.limits.device_local_bytes / 10 * 9;
        if bytes > budget {
            return Err(GpuError::Limit(format!(
                "{what} needs {:.1} MB of GPU memory, more than this device offers ({:.1} MB of {:.1} MB device-local); use a smaller size or mesh",
                bytes as f64 / 1e6,
                budget as f64 / 1e6,
                self.limits.device_local_bytes as f64 / 1e6
            )));
        }
        Ok(())
    }

    /// Live allocations of the allocator (leak checks in tests).
    pub fn live_allocations(&self) -> usize {
        self.allocator().generate_report().allocations.len()
    }

    /// Objects dropped but not yet destroyed (waiting for frames in flight).
    pub fn pending_destruction(&self) -> usize {
        self.deferred.pending()
    }

    /// Hands an owner's objects to the deferred queue (destroyed at once when nothing in
    /// flight can use them).
    pub(crate) fn retire(&self, garbage: Garbage) {
        if let Some(g) = self.deferred.push(garbage) {
            self.destroy(g);
        }
    }

    /// A frame begins; its serial tags what is dropped while it may run.
    pub(crate) fn frame_begun(&self) -> u64 {
        self.deferred.begin_frame()
    }

    /// Frame `serial` retired (fence signalled or never submitted): destroys what waited on it.
    pub(crate) fn frame_retired(&self, serial: u64) {
        for g in self.deferred.end_frame(serial) {
            self.destroy(g);
        }
    }

    fn destroy(&self, garbage: Garbage) {
        for o in garbage.objects {
            // SAFETY: the deferred queue released it: no frame in flight uses it.
            unsafe { (o.destroy)(&self.raw, o.raw) };
        }
        if let Some(a) = garbage.allocation {
            // Freeing an allocation the allocator made cannot fail but for its own bugs;
            // there is nothing a destructor could do about one.
            let _ = self.allocator().free(a);
        }
    }

    /// Passes a fault point: counts it, and fails if a test asked for this one.
    pub fn fault_point(&self, what: &'static str) -> Result<(), GpuError> {
        let n = self.faults.calls.fetch_add(1, Ordering::Relaxed) + 1;
        if self.faults.fail_at.load(Ordering::Relaxed) == n {
            return Err(GpuError::Injected { call: n, what });
        }
        Ok(())
    }

    /// Makes the next frame retirement report a lost device (test hook for the report).
    pub fn inject_device_lost(&self) {
        self.faults.lose_device.store(true, Ordering::Relaxed);
    }

    /// Takes an injected device loss, if one is pending.
    pub(crate) fn lost_device_injected(&self) -> Option<String> {
        self.faults
            .lose_device
            .swap(false, Ordering::Relaxed)
            .then(|| "the device was lost (injected)".to_string())
    }

    /// Fault points passed so far.
    pub fn fault_points(&self) -> u64 {
        self.faults.calls.load(Ordering::Relaxed)
    }

    /// Makes fault point number `k` (counted from device creation, 1-based) fail; 0: none.
    pub fn inject_failure_at(&self, k: u64) {
        self.faults.fail_at.store(k, Ordering::Relaxed);
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // SAFETY: every child object holds an Arc<Device>, so all owners are gone and their
        // objects sit in the deferred queue; after the wait nothing uses them. The
        // allocator's memory must be freed before the device it was allocated from.
        unsafe {
            let _ = self.raw.device_wait_idle();
            for g in self.deferred.drain() {
                self.destroy(g);
            }
            ManuallyDrop::drop(&mut self.allocator);
            self.raw.destroy_device(None);
        }
    }
}
