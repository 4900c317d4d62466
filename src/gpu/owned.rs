//! Owning wrappers for plain Vulkan handles, and the device's creation functions that return
//! them. Every handle this project creates is wrapped the moment it exists, so a constructor
//! that fails half-way drops what it made and leaks nothing; dropping hands the handle to the
//! deferred-destruction queue (`gpu::deferred`), which destroys it once no frame in flight can
//! use it. Each creation passes a fault point (`Device::fault_point`), which a test can make
//! fail to prove the error paths clean.

use std::sync::Arc;

use ash::vk;

use crate::gpu::deferred::{Garbage, RawObject};
use crate::gpu::{Device, GpuError};

/// A handle type with its destroy function.
pub trait DeviceObject: vk::Handle + Copy {
    /// # Safety
    /// `raw` was created on `device` and no pending GPU work uses it.
    unsafe fn destroy(device: &ash::Device, raw: Self);
}

macro_rules! device_objects {
    ($($t:ident => $f:ident),* $(,)?) => {$(
        impl DeviceObject for vk::$t {
            unsafe fn destroy(device: &ash::Device, raw: Self) {
                // SAFETY: forwarded from the caller's contract.
                unsafe { device.$f(raw, None) }
            }
        }
    )*};
}

device_objects!(
    Fence => destroy_fence,
    Semaphore => destroy_semaphore,
    CommandPool => destroy_command_pool,
    DescriptorPool => destroy_descriptor_pool,
    DescriptorSetLayout => destroy_descriptor_set_layout,
    PipelineLayout => destroy_pipeline_layout,
    Pipeline => destroy_pipeline,
    Sampler => destroy_sampler,
    QueryPool => destroy_query_pool,
    ImageView => destroy_image_view,
    BufferView => destroy_buffer_view,
    ShaderModule => destroy_shader_module,
    Buffer => destroy_buffer,
    Image => destroy_image,
);

unsafe fn destroy_raw<T: DeviceObject>(device: &ash::Device, raw: u64) {
    // SAFETY: `raw` came from `T::as_raw` of a handle of this device (see `raw_object`).
    unsafe { T::destroy(device, T::from_raw(raw)) }
}

/// The queue entry for `handle`.
pub(crate) fn raw_object<T: DeviceObject>(handle: T) -> RawObject {
    RawObject {
        raw: handle.as_raw(),
        destroy: destroy_raw::<T>,
    }
}

/// Sole owner of one handle; destroys it (deferred) when dropped.
pub struct Owned<T: DeviceObject> {
    device: Arc<Device>,
    raw: T,
}

impl<T: DeviceObject> Owned<T> {
    /// Takes ownership of `raw`, created on `device`, and names it for capture tools.
    pub fn new(device: &Arc<Device>, raw: T, name: &str) -> Self {
        device.set_name(raw, name);
        Self {
            device: device.clone(),
            raw,
        }
    }

    pub fn raw(&self) -> T {
        self.raw
    }
}

impl<T: DeviceObject> Drop for Owned<T> {
    fn drop(&mut self) {
        self.device.retire(Garbage {
            objects: vec![raw_object(self.raw)],
            allocation: None,
        });
    }
}

/// Creation functions: a fault point, the Vulkan call, the owner.
impl Device {
    pub fn create_fence(self: &Arc<Self>, name: &str) -> Result<Owned<vk::Fence>, GpuError> {
        self.fault_point("fence")?;
        // SAFETY: a plain create info on a live device.
        let raw = unsafe { self.raw.create_fence(&vk::FenceCreateInfo::default(), None) }?;
        Ok(Owned::new(self, raw, name))
    }

    pub fn create_command_pool(
        self: &Arc<Self>,
        flags: vk::CommandPoolCreateFlags,
        name: &str,
    ) -> Result<Owned<vk::CommandPool>, GpuError> {
        self.fault_point("command pool")?;
        let info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(self.queue_family)
            .flags(flags);
        // SAFETY: the queue family is this device's.
        let raw = unsafe { self.raw.create_command_pool(&info, None) }?;
        Ok(Owned::new(self, raw, name))
    }

    /// A primary command buffer of `pool` (freed with the pool).
    pub fn allocate_command_buffer(
        &self,
        pool: &Owned<vk::CommandPool>,
        name: &str,
    ) -> Result<vk::CommandBuffer, GpuError> {
        self.fault_point("command buffer")?;
        let info = vk::CommandBufferAllocateInfo::default()
            .command_pool(pool.raw())
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: `pool` is a live pool of this device; one buffer is asked for.
        let cmd = unsafe { self.raw.allocate_command_buffers(&info) }?[0];
        self.set_name(cmd, name);
        Ok(cmd)
    }

    pub fn create_descriptor_set_layout(
        self: &Arc<Self>,
        bindings: &[crate::layout::SetBinding],
        name: &str,
    ) -> Result<Owned<vk::DescriptorSetLayout>, GpuError> {
        self.fault_point("descriptor set layout")?;
        let vk_bindings: Vec<vk::DescriptorSetLayoutBinding> = bindings
            .iter()
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b.binding)
                    .descriptor_type(b.ty)
                    .descriptor_count(1)
                    .stage_flags(b.stages)
            })
            .collect();
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&vk_bindings);
        // SAFETY: `vk_bindings` outlives the call.
        let raw = unsafe { self.raw.create_descriptor_set_layout(&info, None) }?;
        Ok(Owned::new(self, raw, name))
    }

    pub fn create_descriptor_pool(
        self: &Arc<Self>,
        max_sets: u32,
        sizes: &[vk::DescriptorPoolSize],
        name: &str,
    ) -> Result<Owned<vk::DescriptorPool>, GpuError> {
        self.fault_point("descriptor pool")?;
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(max_sets)
            .pool_sizes(sizes);
        // SAFETY: `sizes` outlives the call.
        let raw = unsafe { self.raw.create_descriptor_pool(&info, None) }?;
        Ok(Owned::new(self, raw, name))
    }

    /// Sets from `pool`, one per layout (freed with the pool).
    pub fn allocate_descriptor_sets(
        &self,
        pool: &Owned<vk::DescriptorPool>,
        layouts: &[vk::DescriptorSetLayout],
    ) -> Result<Vec<vk::DescriptorSet>, GpuError> {
        self.fault_point("descriptor sets")?;
        let info = vk::DescriptorSetAllocateInfo::default()
            .descriptor_pool(pool.raw())
            .set_layouts(layouts);
        // SAFETY: the pool and layouts are live objects of this device.
        Ok(unsafe { self.raw.allocate_descriptor_sets(&info) }?)
    }

    pub fn create_pipeline_layout(
        self: &Arc<Self>,
        set_layouts: &[vk::DescriptorSetLayout],
        push_constants: &[vk::PushConstantRange],
        name: &str,
    ) -> Result<Owned<vk::PipelineLayout>, GpuError> {
        self.fault_point("pipeline layout")?;
        let info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(set_layouts)
            .push_constant_ranges(push_constants);
        // SAFETY: the set layouts are live for the call.
        let raw = unsafe { self.raw.create_pipeline_layout(&info, None) }?;
        Ok(Owned::new(self, raw, name))
    }

    pub fn create_sampler(
        self: &Arc<Self>,
        info: &vk::SamplerCreateInfo,
        name: &str,
    ) -> Result<Owned<vk::Sampler>, GpuError> {
        self.fault_point("sampler")?;
        // SAFETY: a valid create info on a live device.
        let raw = unsafe { self.raw.create_sampler(info, None) }?;
        Ok(Owned::new(self, raw, name))
    }

    pub fn create_query_pool(
        self: &Arc<Self>,
        info: &vk::QueryPoolCreateInfo,
        name: &str,
    ) -> Result<Owned<vk::QueryPool>, GpuError> {
        self.fault_point("query pool")?;
        // SAFETY: the caller only asks for query types the device supports.
        let raw = unsafe { self.raw.create_query_pool(info, None) }?;
        Ok(Owned::new(self, raw, name))
    }

    pub fn create_image_view(
        self: &Arc<Self>,
        info: &vk::ImageViewCreateInfo,
        name: &str,
    ) -> Result<Owned<vk::ImageView>, GpuError> {
        self.fault_point("image view")?;
        // SAFETY: the caller's image is bound to memory and matches the view's format.
        let raw = unsafe { self.raw.create_image_view(info, None) }?;
        Ok(Owned::new(self, raw, name))
    }

    pub fn create_buffer_view(
        self: &Arc<Self>,
        info: &vk::BufferViewCreateInfo,
        name: &str,
    ) -> Result<Owned<vk::BufferView>, GpuError> {
        self.fault_point("buffer view")?;
        // SAFETY: the caller's buffer is bound to memory, has the texel-buffer usage and
        // a format whose texel-buffer feature the device has.
        let raw = unsafe { self.raw.create_buffer_view(info, None) }?;
        Ok(Owned::new(self, raw, name))
    }

    /// A shader module from SPIR-V compiled by build.rs.
    pub fn create_shader_module(
        self: &Arc<Self>,
        spirv: &[u8],
        name: &str,
    ) -> Result<Owned<vk::ShaderModule>, GpuError> {
        self.fault_point("shader module")?;
        let words = ash::util::read_spv(&mut std::io::Cursor::new(spirv))
            .map_err(|e| GpuError::Shader(format!("{name}: {e}")))?;
        // SAFETY: `words` is SPIR-V produced by glslang at build time.
        let raw = unsafe {
            self.raw
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)
        }?;
        Ok(Owned::new(self, raw, name))
    }

    /// One graphics pipeline.
    pub fn create_graphics_pipeline(
        self: &Arc<Self>,
        info: &vk::GraphicsPipelineCreateInfo,
        name: &str,
    ) -> Result<Owned<vk::Pipeline>, GpuError> {
        self.fault_point("graphics pipeline")?;
        // SAFETY: every state struct `info` points to lives until the call returns.
        let raw = unsafe {
            self.raw.create_graphics_pipelines(
                vk::PipelineCache::null(),
                std::slice::from_ref(info),
                None,
            )
        }
        .map_err(|(_, e)| e)?[0];
        self.note_pipeline(raw, name);
        Ok(Owned::new(self, raw, name))
    }

    pub fn create_compute_pipeline(
        self: &Arc<Self>,
        info: &vk::ComputePipelineCreateInfo,
        name: &str,
    ) -> Result<Owned<vk::Pipeline>, GpuError> {
        self.fault_point("compute pipeline")?;
        // SAFETY: the stage and layout `info` points to live until the call returns.
        let raw = unsafe {
            self.raw.create_compute_pipelines(
                vk::PipelineCache::null(),
                std::slice::from_ref(info),
                None,
            )
        }
        .map_err(|(_, e)| e)?[0];
        self.note_pipeline(raw, name);
        Ok(Owned::new(self, raw, name))
    }
}
