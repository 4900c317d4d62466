//! The G-buffer the ray cast writes (one texel per pixel: octahedral normal, view depth,
//! packed uv) and the resolve pass that shades it once per pixel into the target.

use std::sync::Arc;

use ash::vk;

use crate::gpu::descriptors::DescriptorSets;
use crate::gpu::frames::Frame;
use crate::gpu::memory::{image_barrier, Image};
use crate::gpu::owned::Owned;
use crate::gpu::pipeline::{Pipeline, PipelineCache, PipelineDesc};
use crate::gpu::target::{begin_attachments, OffscreenTarget};
use crate::gpu::{shaders, Device, GpuError};
use crate::layout::{spec, GBUFFER_SET};
use crate::render::core::pipelines::PipelineRef;

/// G-buffer format: 8 bytes a pixel (packed normal and uv, glsl/include/raycast.glsl). The
/// depth buffer holds the hit's depth; the resolve reads it as its coverage.
pub const GBUFFER_FORMAT: vk::Format = vk::Format::R32G32_UINT;

/// SHININESS_INT of glsl/include/shading.glsl: the shininess when it is a whole number in
/// 1..=1024 (exact powers by squaring), else 0 (pow).
pub fn shininess_constant(shininess: f32) -> u32 {
    if shininess.fract() == 0.0 && (1.0..=1024.0).contains(&shininess) {
        shininess as u32
    } else {
        0
    }
}

/// What the resolve is specialised on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ResolveVariant {
    /// A constant colour instead of the shading (glsl/plain.frag): the cost floor of the pass.
    pub plain: bool,
    pub color_texture: bool,
    /// See [`shininess_constant`].
    pub shininess_int: u32,
}

pub struct GBuffer {
    device: Arc<Device>,
    image: Image,
    /// Per pixel the nearest hit written so far (reverse-Z depth bits, R32_UINT): fragments
    /// whose front point lies behind it cannot win the depth test and skip their march.
    nearest: Image,
    _sampler: Owned<vk::Sampler>,
    layout: Owned<vk::DescriptorSetLayout>,
    sets: DescriptorSets,
    /// Set layouts 0 and 1 of the resolve pipelines (owned by the renderer's resources).
    frame_layout: vk::DescriptorSetLayout,
    texture_layout: vk::DescriptorSetLayout,
    resolve: PipelineCache<ResolveVariant>,
}

impl GBuffer {
    /// `frame_layout` and `texture_layout` are sets 0 and 1 of the resolve pipelines, and
    /// must outlive this object (the renderer owns both).
    pub fn new(
        device: &Arc<Device>,
        extent: vk::Extent2D,
        frame_layout: vk::DescriptorSetLayout,
        texture_layout: vk::DescriptorSetLayout,
    ) -> Result<Self, GpuError> {
        let image = Image::new(
            device,
            extent,
            GBUFFER_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED,
            1,
            "g-buffer",
        )?;
        let nearest = Image::new(
            device,
            extent,
            vk::Format::R32_UINT,
            vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_DST,
            1,
            "nearest hit",
        )?;
        // GENERAL from the start and for good: the ray-cast set binds it whether or not the
        // early-out runs, and a layout is part of what a bound descriptor promises.
        crate::gpu::texture::one_shot(device, "nearest-hit layout", |cmd| {
            image_barrier(
                device,
                cmd,
                nearest.raw(),
                nearest.full_range(),
                (
                    vk::PipelineStageFlags2::NONE,
                    vk::AccessFlags2::NONE,
                    vk::ImageLayout::UNDEFINED,
                ),
                (
                    vk::PipelineStageFlags2::FRAGMENT_SHADER,
                    vk::AccessFlags2::SHADER_STORAGE_READ,
                    vk::ImageLayout::GENERAL,
                ),
            );
        })?;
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
        Ok(Self {
            device: device.clone(),
            image,
            nearest,
            _sampler: sampler,
            layout,
            sets,
            frame_layout,
            texture_layout,
            resolve: PipelineCache::default(),
        })
    }

    /// The resolve pipeline of `variant` (built on first use).
    pub fn resolve_pipeline(&mut self, variant: ResolveVariant) -> Result<PipelineRef, GpuError> {
        let (device, layouts) = (
            &self.device,
            [self.frame_layout, self.texture_layout, self.layout.raw()],
        );
        let p = self.resolve.get_or_build(variant, |v| {
            let (name, frag) = if v.plain {
                ("tetra resolve (plain probe)", shaders::PLAIN_FRAG)
            } else {
                ("tetra resolve", shaders::RESOLVE_FRAG)
            };
            let mut desc = PipelineDesc::new(name, shaders::FULLSCREEN_VERT, frag);
            desc.set_layouts = layouts.to_vec();
            desc.constants = vec![
                (spec::id::COLOR_TEXTURE, v.color_texture as u32),
                (spec::id::SHININESS_INT, v.shininess_int),
            ];
            // Read-only depth test against the ray cast's hits: the full-screen triangle lies
            // at depth 0 (the cleared "nothing"), so LESS passes exactly where a hit was
            // written, and early depth rejection skips the background.
            desc.depth_test = true;
            desc.depth_write = false;
            desc.depth_compare = vk::CompareOp::LESS;
            Pipeline::new(device, &desc)
        })?;
        Ok(PipelineRef::of(p))
    }

    /// The nearest-hit image's view (for the ray-cast set).
    pub fn nearest_view(&self) -> vk::ImageView {
        self.nearest.view()
    }

    /// Begins the ray-cast pass: the target's depth (cleared) and the G-buffer, cleared only
    /// when the resolve takes screen derivatives of it (`clear_gbuffer`: a colour texture's
    /// uv); otherwise the resolve reads only texels a hit wrote, which the depth test
    /// guarantees. With the early-out, first clears the nearest-hit image (to 0: depth 0 is
    /// "nothing").
    pub fn begin_raycast(
        &self,
        cmd: vk::CommandBuffer,
        target: &OffscreenTarget,
        early_out: bool,
        clear_gbuffer: bool,
    ) {
        if early_out {
            self.clear_nearest(cmd);
        }
        begin_attachments(
            &self.device,
            cmd,
            target.extent,
            &[(&self.image, clear_gbuffer.then_some([0.0; 4]))],
            Some(&target.depth),
        );
    }

    /// Begins the ray cast that shades its hits itself (`Shading`): into the target's colour
    /// and depth, both cleared; the G-buffer is not touched. With the early-out, first clears
    /// the nearest-hit image.
    pub fn begin_forward(&self, cmd: vk::CommandBuffer, target: &OffscreenTarget, early_out: bool) {
        if early_out {
            self.clear_nearest(cmd);
        }
        target.begin_rendering(cmd);
    }

    fn clear_nearest(&self, cmd: vk::CommandBuffer) {
        let range = self.nearest.full_range();
        // The previous frame's fragments (storage reads and atomics) come first: this
        // frame's clear overwrites what they used.
        image_barrier(
            &self.device,
            cmd,
            self.nearest.raw(),
            range,
            (
                vk::PipelineStageFlags2::FRAGMENT_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_READ | vk::AccessFlags2::SHADER_STORAGE_WRITE,
                vk::ImageLayout::GENERAL,
            ),
            (
                vk::PipelineStageFlags2::CLEAR,
                vk::AccessFlags2::TRANSFER_WRITE,
                vk::ImageLayout::GENERAL,
            ),
        );
        // SAFETY: the image is in GENERAL, which clears accept; `cmd` is outside rendering.
        unsafe {
            self.device.raw.cmd_clear_color_image(
                cmd,
                self.nearest.raw(),
                vk::ImageLayout::GENERAL,
                &vk::ClearColorValue { uint32: [0; 4] },
                &[range],
            );
        }
        image_barrier(
            &self.device,
            cmd,
            self.nearest.raw(),
            range,
            (
                vk::PipelineStageFlags2::CLEAR,
                vk::AccessFlags2::TRANSFER_WRITE,
                vk::ImageLayout::GENERAL,
            ),
            (
                vk::PipelineStageFlags2::FRAGMENT_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_READ | vk::AccessFlags2::SHADER_STORAGE_WRITE,
                vk::ImageLayout::GENERAL,
            ),
        );
    }

    /// Ends the ray-cast pass and shades the G-buffer into the target's colour; leaves the
    /// target's rendering open for overlays (the caller ends it).
    pub fn resolve(
        &self,
        frame: &mut Frame,
        target: &OffscreenTarget,
        texture_set: vk::DescriptorSet,
        PipelineRef { pipeline, layout }: PipelineRef,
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
        frame.breadcrumb("resolve");
        target.begin_color_keep_depth(cmd);
        frame.pass_begin("resolve");
        let d = &self.device.raw;
        // SAFETY: inside the resolve rendering; the G-buffer is in SHADER_READ_ONLY_OPTIMAL;
        // pipeline and sets are owned by the renderer (destruction deferred past this frame).
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                layout,
                0,
                &[frame.frame_set(), texture_set, self.sets.set(0)],
                &[],
            );
            d.cmd_draw(cmd, 3, 1, 0, 0);
        }
        frame.pass_end();
    }
}
