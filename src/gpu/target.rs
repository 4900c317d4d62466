//! Offscreen render target: RGBA8 sRGB colour and D32 reverse-Z depth, and the copies that
//! read them back into a frame's read-back ring (colour to an RGBA8 image, depth to
//! view-axis distance for PFM export).

use std::sync::Arc;

use crate::gpu::memory::{image_barrier, memory_barrier, Image};
use crate::gpu::staging::Region;
use crate::gpu::{Device, GpuError};
use ash::vk;

pub const COLOR_FORMAT: vk::Format = vk::Format::R8G8B8A8_SRGB;
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;
/// Reverse-Z: the depth buffer is cleared to 0 (= the far plane and beyond).
pub const DEPTH_CLEAR: f32 = 0.0;

pub struct OffscreenTarget {
    device: Arc<Device>,
    pub color: Image,
    pub depth: Image,
    pub extent: vk::Extent2D,
    pub clear_color: [f32; 4],
}

impl OffscreenTarget {
    pub fn new(device: &Arc<Device>, width: u32, height: u32) -> Result<Self, GpuError> {
        let extent = vk::Extent2D { width, height };
        let color = Image::new(
            device,
            extent,
            COLOR_FORMAT,
            // TRANSFER_DST: the viewer copies a heat map over the frame before showing it.
            vk::ImageUsageFlags::COLOR_ATTACHMENT
                | vk::ImageUsageFlags::TRANSFER_SRC
                | vk::ImageUsageFlags::TRANSFER_DST,
            1,
            "offscreen colour",
        )?;
        let depth = Image::new(
            device,
            extent,
            DEPTH_FORMAT,
            vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC,
            1,
            "offscreen depth",
        )?;
        Ok(Self {
            device: device.clone(),
            color,
            depth,
            extent,
            clear_color: [0.0, 0.0, 0.0, 0.0],
        })
    }

    /// A buffer ↔ image copy of the whole target (one aspect), rows packed from `offset`.
    fn whole_image(&self, aspect: vk::ImageAspectFlags, offset: u64) -> [vk::BufferImageCopy; 1] {
        [vk::BufferImageCopy::default()
            .buffer_offset(offset)
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: aspect,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_extent(vk::Extent3D {
                width: self.extent.width,
                height: self.extent.height,
                depth: 1,
            })]
    }

    /// After the frame's passes: replaces the colour with `buffer`'s texels at `offset`
    /// (RGBA8 sRGB, the target's extent, rows packed), leaving the image in
    /// TRANSFER_DST_OPTIMAL after a COPY write (what a blit from it must wait for).
    pub fn record_color_upload(&self, cmd: vk::CommandBuffer, buffer: vk::Buffer, offset: u64) {
        image_barrier(
            &self.device,
            cmd,
            self.color.raw(),
            self.color.full_range(),
            (
                vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            ),
            (
                vk::PipelineStageFlags2::COPY,
                vk::AccessFlags2::TRANSFER_WRITE,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            ),
        );
        let region = self.whole_image(vk::ImageAspectFlags::COLOR, offset);
        // SAFETY: the image is in TRANSFER_DST_OPTIMAL (barrier above); the caller staged
        // width·height·4 bytes at `offset` and keeps them until the frame retires.
        unsafe {
            self.device.raw.cmd_copy_buffer_to_image(
                cmd,
                buffer,
                self.color.raw(),
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &region,
            )
        };
    }

    /// Transitions both attachments (contents discarded) and begins dynamic rendering with
    /// cleared colour and depth (a forward pass).
    pub fn begin_rendering(&self, cmd: vk::CommandBuffer) {
        begin_attachments(
            &self.device,
            cmd,
            self.extent,
            &[(&self.color, Some(self.clear_color))],
            Some(&self.depth),
        );
    }

    /// Begins rendering into the colour target, cleared, with the depth buffer as the
    /// previous pass left it, for depth tests without writes (a deferred renderer's resolve,
    /// which shades only the pixels a hit was written to).
    pub fn begin_color_keep_depth(&self, cmd: vk::CommandBuffer) {
        image_barrier(
            &self.device,
            cmd,
            self.depth.raw(),
            self.depth.full_range(),
            (
                vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
                vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
                vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
            ),
            (
                vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS
                    | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
                vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ,
                vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
            ),
        );
        begin_attachments_with(
            &self.device,
            cmd,
            self.extent,
            &[(&self.color, Some(self.clear_color))],
            Some((&self.depth, vk::AttachmentLoadOp::LOAD)),
        );
    }

    pub fn end_rendering(&self, cmd: vk::CommandBuffer) {
        // SAFETY: paired with `begin_rendering`.
        unsafe { self.device.raw.cmd_end_rendering(cmd) };
    }

    /// Bytes of one read-back of colour (RGBA8) or depth (D32): w·h·4 each.
    pub fn readback_bytes(&self) -> u64 {
        self.extent.width as u64 * self.extent.height as u64 * 4
    }

    /// Records copies of colour and depth into `color` and `depth` (regions of at least
    /// [`Self::readback_bytes`] in host-visible memory), after `end_rendering`, with the
    /// barrier that makes them visible to the host once the frame's fence signalled.
    pub fn record_readback(&self, cmd: vk::CommandBuffer, color: Region, depth: Region) {
        let d = &self.device;
        image_barrier(
            d,
            cmd,
            self.color.raw(),
            self.color.full_range(),
            (
                vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            ),
            (
                vk::PipelineStageFlags2::COPY,
                vk::AccessFlags2::TRANSFER_READ,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            ),
        );
        image_barrier(
            d,
            cmd,
            self.depth.raw(),
            self.depth.full_range(),
            (
                vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
                vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE,
                vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
            ),
            (
                vk::PipelineStageFlags2::COPY,
                vk::AccessFlags2::TRANSFER_READ,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            ),
        );
        let region = |aspect, offset| self.whole_image(aspect, offset);
        // SAFETY: images are in TRANSFER_SRC_OPTIMAL; the regions hold w·h·4 bytes each.
        unsafe {
            d.raw.cmd_copy_image_to_buffer(
                cmd,
                self.color.raw(),
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                color.buffer,
                &region(vk::ImageAspectFlags::COLOR, color.offset),
            );
            d.raw.cmd_copy_image_to_buffer(
                cmd,
                self.depth.raw(),
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                depth.buffer,
                &region(vk::ImageAspectFlags::DEPTH, depth.offset),
            );
        }
        memory_barrier(
            d,
            cmd,
            (
                vk::PipelineStageFlags2::COPY,
                vk::AccessFlags2::TRANSFER_WRITE,
            ),
            (vk::PipelineStageFlags2::HOST, vk::AccessFlags2::HOST_READ),
        );
    }
}

/// Transitions `colors` and `depth` from UNDEFINED (contents discarded; the source stage
/// ALL_COMMANDS orders this after every earlier use, also by frames still in flight) to
/// attachment layouts, begins dynamic rendering with the depth and the colours that have a
/// clear value cleared (None: every pixel that is read will be written, so no clear), and
/// sets the viewport and scissor to `extent`.
pub fn begin_attachments(
    device: &Device,
    cmd: vk::CommandBuffer,
    extent: vk::Extent2D,
    colors: &[(&Image, Option<[f32; 4]>)],
    depth: Option<&Image>,
) {
    if let Some(depth) = depth {
        image_barrier(
            device,
            cmd,
            depth.raw(),
            depth.full_range(),
            (
                vk::PipelineStageFlags2::ALL_COMMANDS,
                vk::AccessFlags2::empty(),
                vk::ImageLayout::UNDEFINED,
            ),
            (
                vk::PipelineStageFlags2::EARLY_FRAGMENT_TESTS
                    | vk::PipelineStageFlags2::LATE_FRAGMENT_TESTS,
                vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_WRITE
                    | vk::AccessFlags2::DEPTH_STENCIL_ATTACHMENT_READ,
                vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL,
            ),
        );
    }
    begin_attachments_with(
        device,
        cmd,
        extent,
        colors,
        depth.map(|d| (d, vk::AttachmentLoadOp::CLEAR)),
    );
}

/// [`begin_attachments`] with the depth attachment's load op given (its layout barrier is
/// the caller's).
fn begin_attachments_with(
    device: &Device,
    cmd: vk::CommandBuffer,
    extent: vk::Extent2D,
    colors: &[(&Image, Option<[f32; 4]>)],
    depth: Option<(&Image, vk::AttachmentLoadOp)>,
) {
    for (image, _) in colors {
        image_barrier(
            device,
            cmd,
            image.raw(),
            image.full_range(),
            (
                vk::PipelineStageFlags2::ALL_COMMANDS,
                vk::AccessFlags2::empty(),
                vk::ImageLayout::UNDEFINED,
            ),
            (
                vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                vk::AccessFlags2::COLOR_ATTACHMENT_WRITE | vk::AccessFlags2::COLOR_ATTACHMENT_READ,
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            ),
        );
    }
    let color_infos: Vec<vk::RenderingAttachmentInfo> = colors
        .iter()
        .map(|(image, clear)| {
            vk::RenderingAttachmentInfo::default()
                .image_view(image.view())
                .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .load_op(if clear.is_some() {
                    vk::AttachmentLoadOp::CLEAR
                } else {
                    vk::AttachmentLoadOp::DONT_CARE
                })
                .store_op(vk::AttachmentStoreOp::STORE)
                .clear_value(vk::ClearValue {
                    color: vk::ClearColorValue {
                        float32: clear.unwrap_or_default(),
                    },
                })
        })
        .collect();
    let depth_info = depth.map(|(d, load)| {
        vk::RenderingAttachmentInfo::default()
            .image_view(d.view())
            .image_layout(vk::ImageLayout::DEPTH_ATTACHMENT_OPTIMAL)
            .load_op(load)
            .store_op(vk::AttachmentStoreOp::STORE)
            .clear_value(vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: DEPTH_CLEAR,
                    stencil: 0,
                },
            })
    });
    let area = vk::Rect2D {
        offset: vk::Offset2D::default(),
        extent,
    };
    let mut info = vk::RenderingInfo::default()
        .render_area(area)
        .layer_count(1)
        .color_attachments(&color_infos);
    if let Some(d) = depth_info.as_ref() {
        info = info.depth_attachment(d);
    }
    let viewport = [vk::Viewport {
        x: 0.0,
        y: 0.0,
        width: extent.width as f32,
        height: extent.height as f32,
        min_depth: 0.0,
        max_depth: 1.0,
    }];
    // SAFETY: `cmd` is recording outside any render pass; the attachments were just moved
    // to the layouts named in `info`.
    unsafe {
        device.raw.cmd_begin_rendering(cmd, &info);
        device.raw.cmd_set_viewport(cmd, 0, &viewport);
        device.raw.cmd_set_scissor(cmd, 0, &[area]);
    }
}

/// Inverse of the reverse-Z mapping d = n (f − z) / (z (f − n)): z = n f / (d (f − n) + n).
/// The cleared value 0 (nothing drawn) maps to +inf.
pub fn view_depth_from_reverse_z(d: f32, near: f32, far: f32) -> f32 {
    if d <= DEPTH_CLEAR {
        return f32::INFINITY;
    }
    let (n, f) = (near as f64, far as f64);
    (n * f / (d as f64 * (f - n) + n)) as f32
}
