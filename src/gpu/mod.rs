//! Hand-written Vulkan: instance, device, owned handles and deferred destruction, memory,
//! frame contexts with their staging rings, targets, pipelines and the timing layer.
//!
//! Ownership map: the `Device` owns the allocator and the deferred-destruction queue; every
//! other Vulkan object has exactly one Rust owner (`Owned<T>`, `Buffer`, `Image`, …) that
//! hands it to that queue when dropped; the queue destroys it once every frame that was
//! begun before the drop has retired (its fence signalled). A `FrameContext` owns what one
//! frame in flight needs (command pool and buffer, fence, query pools, uniforms, staging,
//! scratch and read-back rings) and recycles all of it when its fence signals.

pub mod breadcrumbs;
pub mod calibration;
pub mod capture;
pub mod debug;
pub mod deferred;
pub mod descriptors;
pub mod device;
pub mod frames;
pub mod instance;
pub mod memory;
pub mod owned;
pub mod physical;
pub mod pipeline;
pub mod shaders;
pub mod spirv;
pub mod staging;
pub mod swapchain;
pub mod switches;
pub mod target;
pub mod texel_buffer;
pub mod texture;
pub mod timing;

pub use device::{Device, DeviceInfo, DeviceOptions};
pub use instance::{DebugMessage, InstanceOptions, MessageLog, ValidationMode};
pub use owned::Owned;

use ash::vk;

/// Errors of the GPU layer. `NoLoader`, `NoDevice`, `NoValidationLayer` and `BadDeviceIndex`
/// mean the machine or the user's choice of device cannot work: the command line maps them
/// to exit code 2.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("no Vulkan loader (libvulkan.so.1) could be loaded: {0}. Install the Vulkan stack with `tools/setup` (Debian: libvulkan1 mesa-vulkan-drivers)")]
    NoLoader(String),
    #[error("no usable Vulkan 1.3 device with a graphics queue was found. Install a driver with `tools/setup` (Debian: mesa-vulkan-drivers gives lavapipe, a CPU device); `tetradisp devices` lists what the loader sees")]
    NoDevice,
    #[error("the Khronos validation layer (VK_LAYER_KHRONOS_validation) is not installed. Install it with `tools/setup` (Debian: vulkan-validationlayers)")]
    NoValidationLayer,
    #[error("device index {0} is not valid: there are {1} devices (see `tetradisp devices`)")]
    BadDeviceIndex(String, usize),
    #[error("device \"{0}\" does not meet the minimum (Vulkan 1.3 with a graphics queue)")]
    Unsuitable(String),
    #[error("GPU memory allocation failed: {0}")]
    Allocation(String),
    /// What was asked for exceeds what the device offers (image size, memory): the user's
    /// choice of size, not a failure.
    #[error("{0}")]
    Limit(String),
    #[error("bad shader: {0}")]
    Shader(String),
    #[error("injected failure at fault point {call} ({what})")]
    Injected { call: u64, what: &'static str },
    /// The device was lost, or a frame did not finish within the ring's fence timeout:
    /// what the frame's breadcrumbs say (`gpu::breadcrumbs`).
    #[error("{what}: {breadcrumbs}")]
    Hung { what: String, breadcrumbs: String },
    #[error("Vulkan call failed: {0}")]
    Vk(#[from] vk::Result),
}

impl GpuError {
    /// True when the machine has no working Vulkan stack, the user named a device that does
    /// not exist, or asked for more than the device offers (exit code 2 on the command line).
    pub fn is_missing_vulkan(&self) -> bool {
        matches!(
            self,
            GpuError::NoLoader(_)
                | GpuError::NoDevice
                | GpuError::NoValidationLayer
                | GpuError::BadDeviceIndex(..)
                | GpuError::Unsuitable(_)
                | GpuError::Limit(_)
        )
    }
}
