//! Hand-written Vulkan: instance, device, memory, frames in flight, targets, pipelines and
//! the timing layer. Every Vulkan object has exactly one Rust owner that destroys it.

pub mod device;
pub mod frames;
pub mod instance;
pub mod memory;
pub mod pipeline;
pub mod shaders;
pub mod spirv;
pub mod target;
pub mod texture;
pub mod timing;

pub use device::{Device, DeviceInfo, DeviceOptions};
pub use instance::{DebugMessage, InstanceOptions, MessageLog};

use ash::vk;

/// Errors of the GPU layer. `NoLoader`, `NoDevice` and `NoValidationLayer` mean the machine
/// lacks the Vulkan stack: the command line maps them to exit code 2.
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
    #[error("Vulkan call failed: {0}")]
    Vk(#[from] vk::Result),
}

impl GpuError {
    /// True when the machine has no working Vulkan stack (exit code 2 on the command line).
    pub fn is_missing_vulkan(&self) -> bool {
        matches!(
            self,
            GpuError::NoLoader(_) | GpuError::NoDevice | GpuError::NoValidationLayer
        )
    }
}
