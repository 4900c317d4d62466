//! Descriptor sets: a pool sized for a list of set layouts, the sets allocated from it, and
//! writes. Layouts come from the binding tables in `layout`, the one place the Rust side
//! declares them (checked against the SPIR-V in the layout test).

use std::sync::Arc;

use ash::vk;

use crate::gpu::owned::Owned;
use crate::gpu::{Device, GpuError};
use crate::layout::SetBinding;

/// A pool with one set per layout it was made for (the sets are freed with the pool).
pub struct DescriptorSets {
    device: Arc<Device>,
    _pool: Owned<vk::DescriptorPool>,
    sets: Vec<vk::DescriptorSet>,
}

impl DescriptorSets {
    /// One set for each (layout, its bindings), named `names[i]`.
    pub fn new(
        device: &Arc<Device>,
        layouts: &[(&Owned<vk::DescriptorSetLayout>, &[SetBinding])],
        names: &[&str],
        pool_name: &str,
    ) -> Result<Self, GpuError> {
        let mut sizes: Vec<vk::DescriptorPoolSize> = Vec::new();
        for (_, bindings) in layouts {
            for b in *bindings {
                match sizes.iter_mut().find(|s| s.ty == b.ty) {
                    Some(s) => s.descriptor_count += 1,
                    None => sizes.push(vk::DescriptorPoolSize {
                        ty: b.ty,
                        descriptor_count: 1,
                    }),
                }
            }
        }
        let pool = device.create_descriptor_pool(layouts.len() as u32, &sizes, pool_name)?;
        let raw_layouts: Vec<vk::DescriptorSetLayout> =
            layouts.iter().map(|(l, _)| l.raw()).collect();
        let sets = device.allocate_descriptor_sets(&pool, &raw_layouts)?;
        for (set, name) in sets.iter().zip(names) {
            device.set_name(*set, name);
        }
        Ok(Self {
            device: device.clone(),
            _pool: pool,
            sets,
        })
    }

    pub fn set(&self, i: usize) -> vk::DescriptorSet {
        self.sets[i]
    }

    /// Points binding `binding` of set `i` at a sampled image.
    pub fn write_image(&self, i: usize, binding: u32, view: vk::ImageView, sampler: vk::Sampler) {
        let info = [vk::DescriptorImageInfo {
            sampler,
            image_view: view,
            image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        }];
        let write = [vk::WriteDescriptorSet::default()
            .dst_set(self.sets[i])
            .dst_binding(binding)
            .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
            .image_info(&info)];
        // SAFETY: the set is not in use by pending GPU work (sets are written before their
        // first frame and never rewritten); view and sampler are live.
        unsafe { self.device.raw.update_descriptor_sets(&write, &[]) };
    }

    /// Points binding `binding` of set `i` at a uniform texel buffer's view.
    pub fn write_texel_buffer(&self, i: usize, binding: u32, view: vk::BufferView) {
        let views = [view];
        let write = [vk::WriteDescriptorSet::default()
            .dst_set(self.sets[i])
            .dst_binding(binding)
            .descriptor_type(vk::DescriptorType::UNIFORM_TEXEL_BUFFER)
            .texel_buffer_view(&views)];
        // SAFETY: as for `write_image`; the view is live.
        unsafe { self.device.raw.update_descriptor_sets(&write, &[]) };
    }

    /// Points binding `binding` of set `i` at a storage image in GENERAL layout.
    pub fn write_storage_image(&self, i: usize, binding: u32, view: vk::ImageView) {
        let info = [vk::DescriptorImageInfo {
            sampler: vk::Sampler::null(),
            image_view: view,
            image_layout: vk::ImageLayout::GENERAL,
        }];
        let write = [vk::WriteDescriptorSet::default()
            .dst_set(self.sets[i])
            .dst_binding(binding)
            .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
            .image_info(&info)];
        // SAFETY: as for `write_image`.
        unsafe { self.device.raw.update_descriptor_sets(&write, &[]) };
    }

    /// Points binding `binding` of set `i` at a whole buffer.
    pub fn write_buffer(&self, i: usize, binding: u32, ty: vk::DescriptorType, buffer: vk::Buffer) {
        let info = [vk::DescriptorBufferInfo {
            buffer,
            offset: 0,
            range: vk::WHOLE_SIZE,
        }];
        let write = [vk::WriteDescriptorSet::default()
            .dst_set(self.sets[i])
            .dst_binding(binding)
            .descriptor_type(ty)
            .buffer_info(&info)];
        // SAFETY: as for `write_image`.
        unsafe { self.device.raw.update_descriptor_sets(&write, &[]) };
    }
}
