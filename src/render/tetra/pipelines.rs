//! The ray-cast pipelines of the tetrahedral renderer, cached by specialisation: the
//! projected-tetrahedra pass and the near-plane pass share one variant key, so a sweep over
//! N builds each N once and rebuilds nothing else.

use std::sync::Arc;

use ash::vk;

use crate::gpu::pipeline::{Pipeline, PipelineCache, PipelineDesc};
use crate::gpu::{shaders, Device, GpuError};
use crate::layout::{NearVertex, PtVertex};
use crate::render::tetra::gbuffer::GBUFFER_FORMAT;

/// What the ray cast is specialised on (specialisation constants of the fragment shaders).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RaycastVariant {
    /// Ray samples N per fragment (N < 2 acts as 2).
    pub samples: u32,
}

/// Handles of one variant, for recording (the cache owns the pipelines).
#[derive(Clone, Copy, Debug)]
pub struct ActivePipelines {
    pub raycast: (vk::Pipeline, vk::PipelineLayout),
    pub near: (vk::Pipeline, vk::PipelineLayout),
}

pub struct TetraPipelines {
    device: Arc<Device>,
    /// Set layouts of the pipeline layouts: frame, textures, tetrahedron table.
    frame_layout: vk::DescriptorSetLayout,
    texture_layout: vk::DescriptorSetLayout,
    tet_layout: vk::DescriptorSetLayout,
    raycast: PipelineCache<RaycastVariant>,
    near: PipelineCache<RaycastVariant>,
}

impl TetraPipelines {
    /// The set layouts must outlive this object (the renderer owns both).
    pub fn new(
        device: &Arc<Device>,
        frame_layout: vk::DescriptorSetLayout,
        texture_layout: vk::DescriptorSetLayout,
        tet_layout: vk::DescriptorSetLayout,
    ) -> Self {
        Self {
            device: device.clone(),
            frame_layout,
            texture_layout,
            tet_layout,
            raycast: PipelineCache::default(),
            near: PipelineCache::default(),
        }
    }

    /// The pipelines of `variant`, built on first use.
    pub fn get(&mut self, variant: RaycastVariant) -> Result<ActivePipelines, GpuError> {
        let constants = vec![(0, variant.samples.max(1))];
        let (device, frame, texture, tet) = (
            &self.device,
            self.frame_layout,
            self.texture_layout,
            self.tet_layout,
        );
        let raycast = self.raycast.get_or_build(variant, |v| {
            let name = format!("tetra ray cast N={}", v.samples);
            let mut desc = PipelineDesc::new(&name, shaders::TETRA_VERT, shaders::TETRA_FRAG)
                .vertices::<PtVertex>();
            desc.set_layouts = vec![frame, texture];
            desc.fragment_constants = constants.clone();
            desc.color_formats = vec![GBUFFER_FORMAT];
            Pipeline::new(device, &desc)
        })?;
        let raycast = (raycast.raw(), raycast.layout());
        let near = self.near.get_or_build(variant, |v| {
            let name = format!("tetra near-plane N={}", v.samples);
            let mut desc =
                PipelineDesc::new(&name, shaders::TETRA_NEAR_VERT, shaders::TETRA_NEAR_FRAG)
                    .vertices::<NearVertex>();
            desc.set_layouts = vec![frame, texture, tet];
            desc.fragment_constants = constants.clone();
            desc.color_formats = vec![GBUFFER_FORMAT];
            // Only the faces turned away from the eye: each pixel of the tetrahedron is
            // covered by exactly one of them, also with the eye inside (culling the other set
            // leaves holes there, which the closed-sphere test shows).
            desc.cull_mode = vk::CullModeFlags::FRONT;
            Pipeline::new(device, &desc)
        })?;
        Ok(ActivePipelines {
            raycast,
            near: (near.raw(), near.layout()),
        })
    }

    /// Variants built so far.
    pub fn variants(&self) -> usize {
        self.raycast.len()
    }
}
