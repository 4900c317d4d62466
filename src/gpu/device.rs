//! The logical device, its queue, the memory allocator, deferred destruction and the
//! fault-injection hook (the physical device's description and choice: `gpu::physical`).

use std::ffi::CStr;
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

use crate::gpu::deferred::{DeferredQueue, Garbage};
use crate::gpu::instance::{Instance, InstanceOptions};
use crate::gpu::GpuError;

pub use crate::gpu::physical::{choose, enumerate, DeviceInfo};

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
    /// Texels of one texel-buffer view at most (`gpu::texel_buffer`; the spec's minimum is
    /// 65,536, lavapipe and desktop drivers give 2^27 or more).
    pub max_texel_buffer_elements: u32,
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
        let device_local_bytes: u64 = memory.memory_heaps[..memory.memory_heap_count as usize]
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .sum();
        // `TETRADISP_DEVICE_MEMORY=BYTES` plays a smaller device (a study of what fits a
        // 4 GB card, or a test of the memory checks without a map larger than the host).
        let device_local_bytes = std::env::var("TETRADISP_DEVICE_MEMORY")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
            .map_or(device_local_bytes, |b| b.min(device_local_bytes));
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
            max_texel_buffer_elements: props.limits.max_texel_buffer_elements,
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
