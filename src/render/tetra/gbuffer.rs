//! The G-buffer the ray cast writes (one texel per pixel: octahedral normal, view depth,
//! packed uv) and the resolve pass that shades it once per pixel into the target.

use std::sync::Arc;

use ash::vk;

use crate::gpu::descriptors::DescriptorSets;
use crate::gpu::frames::Frame;
use crate::gpu::memory::{image_barrier, Image};
use crate::gpu::owned::Owned;
use crate::gpu::pipeline::{Pipeline, PipelineDesc};
use crate::gpu::target::{begin_attachments, OffscreenTarget};
use crate::gpu::{shaders, Device, GpuError};
use crate::layout::GBUFFER_SET;

/// G-buffer format: f32 keeps the view depth and uv exact for export and texturing.
pub const GBUFFER_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

pub struct GBuffer {
    device: Arc<Device>,
    image: Image,
    _sampler: Owned<vk::Sampler>,
    _layout: Owned<vk::DescriptorSetLayout>,
    sets: DescriptorSets,
    resolve: Pipeline,
}

impl GBuffer {
    /// `frame_layout` and `texture_layout` are sets 0 and 1 of the resolve pipeline;
    /// `color_texture` says whether the scene has one (a specialisation of the resolve).
    pub fn new(
        device: &Arc<Device>,
        extent: vk::Extent2D,
        frame_layout: vk::DescriptorSetLayout,
        texture_layout: vk::DescriptorSetLayout,
        color_texture: bool,
    ) -> Result<Self, GpuError> {
        let image = Image::new(
            device,
            extent,
            GBUFFER_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED,
            1,
            "g-buffer",
        )?;
        let sampler = device.create_sampler(
            &vk::SamplerCreateInfo::default()
                .mag_filter(vk::Filter::NEAREST)
                .min_filter(vk::Filter::NEAREST)
                .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
                .max_lod(0.0),
            "g-buffer sampler",
        )?;
        let layout = device.create_descriptor_set_layout(GBUFFER_SET, "g-buffer set layout")?;
        let sets = DescriptorSets::new(
            device,
            &[(&layout, GBUFFER_SET)],
            &["g-buffer set"],
            "g-buffer descriptor pool",
        )?;
        sets.write_image(0, 0, image.view(), sampler.raw());
        let mut desc = PipelineDesc::new(
            "tetra resolve",
            shaders::FULLSCREEN_VERT,
            shaders::RESOLVE_FRAG,
        );
        desc.set_layouts = vec![frame_layout, texture_layout, layout.raw()];
        desc.fragment_constants = vec![(0, color_texture as u32)];
        desc.depth_test = false;
        desc.depth_write = false;
        desc.depth_format = None;
        let resolve = Pipeline::new(device, &desc)?;
        Ok(Self {
            device: device.clone(),
            image,
            _sampler: sampler,
            _layout: layout,
            sets,
            resolve,
        })
    }

    /// Begins the ray-cast pass: G-buffer (cleared) and the target's depth (cleared).
    pub fn begin_raycast(&self, cmd: vk::CommandBuffer, target: &OffscreenTarget) {
        begin_attachments(
            &self.device,
            cmd,
            target.extent,
            &[(&self.image, [0.0; 4])],
            Some(&target.depth),
        );
    }

    /// Ends the ray-cast pass and shades the G-buffer into the target's colour; leaves the
    /// target's rendering open for overlays (the caller ends it).
    pub fn resolve(
        &self,
        frame: &mut Frame,
        target: &OffscreenTarget,
        texture_set: vk::DescriptorSet,
    ) {
        let cmd = frame.cmd();
        target.end_rendering(cmd);
        image_barrier(
            &self.device,
            cmd,
            self.image.raw(),
            self.image.full_range(),
            (
                vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            ),
            (
                vk::PipelineStageFlags2::FRAGMENT_SHADER,
                vk::AccessFlags2::SHADER_SAMPLED_READ,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            ),
        );
        target.begin_color_only(cmd);
        frame.pass_begin("resolve");
        let d = &self.device.raw;
        // SAFETY: inside the resolve rendering; the G-buffer is in SHADER_READ_ONLY_OPTIMAL;
        // pipeline and sets are owned by the renderer (destruction deferred past this frame).
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.resolve.raw());
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.resolve.layout(),
                0,
                &[frame.frame_set(), texture_set, self.sets.set(0)],
                &[],
            );
            d.cmd_draw(cmd, 3, 1, 0, 0);
        }
        frame.pass_end();
    }
}
