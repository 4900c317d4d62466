//! Buffers and images with memory from gpu-allocator. Each owns its handle(s) and allocation
//! and hands them to the deferred-destruction queue when dropped.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme};
use gpu_allocator::MemoryLocation;

use crate::gpu::deferred::Garbage;
use crate::gpu::owned::raw_object;
use crate::gpu::{Device, GpuError};

fn allocate(
    device: &Device,
    requirements: vk::MemoryRequirements,
    location: MemoryLocation,
    linear: bool,
    name: &str,
) -> Result<Allocation, GpuError> {
    device.fault_point("memory allocation")?;
    device
        .allocator()
        .allocate(&AllocationCreateDesc {
            name,
            requirements,
            location,
            linear,
            allocation_scheme: AllocationScheme::GpuAllocatorManaged,
        })
        .map_err(|e| GpuError::Allocation(format!("{name}: {e}")))
}

/// A buffer with its own memory. Constructed owner-first: the struct exists from the moment
/// the handle does, so an allocation or bind failure drops (and so frees) what was made.
pub struct Buffer {
    device: Arc<Device>,
    raw: vk::Buffer,
    allocation: Option<Allocation>,
    size: u64,
}

impl Buffer {
    pub fn new(
        device: &Arc<Device>,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
        name: &str,
    ) -> Result<Self, GpuError> {
        device.fault_point("buffer")?;
        let info = vk::BufferCreateInfo::default()
            .size(size.max(4))
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: valid create info on a live device.
        let raw = unsafe { device.raw.create_buffer(&info, None) }?;
        let mut buffer = Self {
            device: device.clone(),
            raw,
            allocation: None,
            size,
        };
        // SAFETY: `raw` was just created on this device.
        let requirements = unsafe { device.raw.get_buffer_memory_requirements(raw) };
        let allocation =
            buffer
                .allocation
                .insert(allocate(device, requirements, location, true, name)?);
        device.fault_point("bind buffer memory")?;
        // SAFETY: the allocation satisfies `requirements` of `raw` and is bound once.
        unsafe {
            device
                .raw
                .bind_buffer_memory(raw, allocation.memory(), allocation.offset())
        }?;
        device.set_name(raw, name);
        Ok(buffer)
    }

    /// A host-visible buffer holding `bytes` (static data written once at load).
    pub fn with_data(
        device: &Arc<Device>,
        bytes: &[u8],
        usage: vk::BufferUsageFlags,
        name: &str,
    ) -> Result<Self, GpuError> {
        let mut b = Self::new(
            device,
            bytes.len().max(16) as u64,
            usage,
            MemoryLocation::CpuToGpu,
            name,
        )?;
        let mapped = b
            .mapped_mut()
            .ok_or_else(|| GpuError::Allocation(format!("{name}: memory is not host visible")))?;
        mapped[..bytes.len()].copy_from_slice(bytes);
        Ok(b)
    }

    pub fn raw(&self) -> vk::Buffer {
        self.raw
    }

    pub fn size(&self) -> u64 {
        self.size
    }

    /// The mapped bytes, for host-visible buffers (None for device-only memory).
    pub fn mapped(&self) -> Option<&[u8]> {
        let a = self.allocation.as_ref()?;
        a.mapped_slice().map(|s| &s[..self.size as usize])
    }

    pub fn mapped_mut(&mut self) -> Option<&mut [u8]> {
        let size = self.size as usize;
        let a = self.allocation.as_mut()?;
        a.mapped_slice_mut().map(|s| &mut s[..size])
    }

    /// Pointer to the mapped bytes (persistently mapped host-visible memory).
    pub fn mapped_ptr(&self) -> Option<std::ptr::NonNull<u8>> {
        self.allocation
            .as_ref()?
            .mapped_ptr()
            .map(|p| p.cast::<u8>())
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        self.device.retire(Garbage {
            objects: vec![raw_object(self.raw)],
            allocation: self.allocation.take(),
        });
    }
}

/// A 2D image with one view over all its mips.
pub struct Image {
    device: Arc<Device>,
    raw: vk::Image,
    view: vk::ImageView,
    allocation: Option<Allocation>,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    pub mip_levels: u32,
    pub aspect: vk::ImageAspectFlags,
}

impl Image {
    pub fn new(
        device: &Arc<Device>,
        extent: vk::Extent2D,
        format: vk::Format,
        usage: vk::ImageUsageFlags,
        mip_levels: u32,
        name: &str,
    ) -> Result<Self, GpuError> {
        let max = device.limits.max_image_dimension_2d;
        if extent.width > max || extent.height > max {
            return Err(GpuError::Limit(format!(
                "{name}: {}×{} exceeds the device's maxImageDimension2D ({max})",
                extent.width, extent.height
            )));
        }
        let aspect = match format {
            vk::Format::D32_SFLOAT | vk::Format::D16_UNORM => vk::ImageAspectFlags::DEPTH,
            _ => vk::ImageAspectFlags::COLOR,
        };
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(vk::Extent3D {
                width: extent.width,
                height: extent.height,
                depth: 1,
            })
            .mip_levels(mip_levels)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        device.fault_point("image")?;
        // SAFETY: valid create info on a live device.
        let raw = unsafe { device.raw.create_image(&info, None) }?;
        let mut image = Self {
            device: device.clone(),
            raw,
            view: vk::ImageView::null(),
            allocation: None,
            format,
            extent,
            mip_levels,
            aspect,
        };
        // SAFETY: `raw` was just created on this device.
        let requirements = unsafe { device.raw.get_image_memory_requirements(raw) };
        let allocation = image.allocation.insert(allocate(
            device,
            requirements,
            MemoryLocation::GpuOnly,
            false,
            name,
        )?);
        device.fault_point("bind image memory")?;
        // SAFETY: the allocation satisfies `requirements` of `raw` and is bound once.
        unsafe {
            device
                .raw
                .bind_image_memory(raw, allocation.memory(), allocation.offset())
        }?;
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format)
            .subresource_range(image.full_range());
        device.fault_point("image view")?;
        // SAFETY: `raw` is bound to memory; the view matches its format and mips.
        image.view = unsafe { device.raw.create_image_view(&view_info, None) }?;
        device.set_name(raw, name);
        device.set_name(image.view, &format!("{name} view"));
        Ok(image)
    }

    pub fn raw(&self) -> vk::Image {
        self.raw
    }

    pub fn view(&self) -> vk::ImageView {
        self.view
    }

    pub fn full_range(&self) -> vk::ImageSubresourceRange {
        vk::ImageSubresourceRange {
            aspect_mask: self.aspect,
            base_mip_level: 0,
            level_count: self.mip_levels,
            base_array_layer: 0,
            layer_count: 1,
        }
    }
}

impl Drop for Image {
    fn drop(&mut self) {
        let mut objects = Vec::with_capacity(2);
        if self.view != vk::ImageView::null() {
            objects.push(raw_object(self.view));
        }
        objects.push(raw_object(self.raw));
        self.device.retire(Garbage {
            objects,
            allocation: self.allocation.take(),
        });
    }
}

/// One image layout transition with synchronization2.
#[allow(clippy::too_many_arguments)]
pub fn image_barrier(
    device: &Device,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    range: vk::ImageSubresourceRange,
    (src_stage, src_access, old_layout): (
        vk::PipelineStageFlags2,
        vk::AccessFlags2,
        vk::ImageLayout,
    ),
    (dst_stage, dst_access, new_layout): (
        vk::PipelineStageFlags2,
        vk::AccessFlags2,
        vk::ImageLayout,
    ),
) {
    let barrier = [vk::ImageMemoryBarrier2::default()
        .src_stage_mask(src_stage)
        .src_access_mask(src_access)
        .dst_stage_mask(dst_stage)
        .dst_access_mask(dst_access)
        .old_layout(old_layout)
        .new_layout(new_layout)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(range)];
    let dep = vk::DependencyInfo::default().image_memory_barriers(&barrier);
    // SAFETY: `cmd` is recording; the barrier names a live image of this device.
    unsafe { device.raw.cmd_pipeline_barrier2(cmd, &dep) };
}

/// A global memory barrier (buffer copies before use, device writes before host reads).
pub fn memory_barrier(
    device: &Device,
    cmd: vk::CommandBuffer,
    (src_stage, src_access): (vk::PipelineStageFlags2, vk::AccessFlags2),
    (dst_stage, dst_access): (vk::PipelineStageFlags2, vk::AccessFlags2),
) {
    let barrier = [vk::MemoryBarrier2::default()
        .src_stage_mask(src_stage)
        .src_access_mask(src_access)
        .dst_stage_mask(dst_stage)
        .dst_access_mask(dst_access)];
    let dep = vk::DependencyInfo::default().memory_barriers(&barrier);
    // SAFETY: `cmd` is recording.
    unsafe { device.raw.cmd_pipeline_barrier2(cmd, &dep) };
}
