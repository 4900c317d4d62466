//! Sampled textures uploaded once through a staging buffer, with their samplers.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::memory::{image_barrier, Buffer, Image};
use crate::gpu::owned::Owned;
use crate::gpu::{Device, GpuError};

/// Records `f` into a one-time command buffer, submits it and waits (load-time uploads only).
pub fn one_shot(
    device: &Arc<Device>,
    name: &str,
    f: impl FnOnce(vk::CommandBuffer),
) -> Result<(), GpuError> {
    let pool = device.create_command_pool(
        vk::CommandPoolCreateFlags::TRANSIENT,
        &format!("{name} command pool"),
    )?;
    let cmd = device.allocate_command_buffer(&pool, name)?;
    let fence = device.create_fence(&format!("{name} fence"))?;
    // SAFETY: `cmd` is fresh; it is recorded, submitted once and waited for below before
    // its pool (or anything `f` recorded) can be destroyed.
    unsafe {
        device.raw.begin_command_buffer(
            cmd,
            &vk::CommandBufferBeginInfo::default()
                .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
        )?;
        device.begin_label(cmd, name);
        f(cmd);
        device.end_label(cmd);
        device.raw.end_command_buffer(cmd)?;
        let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
        let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
        let queue = device.lock_queue();
        device
            .raw
            .queue_submit2(device.queue, &submit, fence.raw())?;
        drop(queue);
        device.raw.wait_for_fences(&[fence.raw()], true, u64::MAX)?;
    }
    Ok(())
}

#[derive(Clone, Copy, Debug)]
pub struct SamplerDesc {
    pub address_u: vk::SamplerAddressMode,
    pub address_v: vk::SamplerAddressMode,
    /// Trilinear (linear between mips) when true; else the base level only, bilinear.
    pub trilinear: bool,
}

/// An image with all its mips uploaded, in SHADER_READ_ONLY_OPTIMAL, and its sampler.
pub struct Texture {
    pub image: Image,
    sampler: Owned<vk::Sampler>,
}

impl Texture {
    /// `levels`: (width, height, bytes) per mip, level 0 first, tightly packed texels.
    pub fn new(
        device: &Arc<Device>,
        format: vk::Format,
        levels: &[(u32, u32, &[u8])],
        sampler: SamplerDesc,
        name: &str,
    ) -> Result<Self, GpuError> {
        // SAFETY: a plain query on the physical device.
        let props = unsafe {
            device
                .instance
                .raw
                .get_physical_device_format_properties(device.physical, format)
        };
        if !props
            .optimal_tiling_features
            .contains(vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR)
        {
            return Err(GpuError::Allocation(format!(
                "{name}: format {format:?} cannot be sampled with linear filtering on this device"
            )));
        }
        let Some(&(w0, h0, _)) = levels.first() else {
            return Err(GpuError::Allocation(format!("{name}: no texture data")));
        };
        let total: usize = levels.iter().map(|l| l.2.len()).sum();
        let mut staging = Buffer::new(
            device,
            total as u64,
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
            &format!("{name} staging"),
        )?;
        let mut regions = Vec::new();
        {
            let bytes = staging.mapped_mut().ok_or_else(|| {
                GpuError::Allocation(format!("{name}: staging memory is not host visible"))
            })?;
            let mut offset = 0;
            for (mip, (w, h, data)) in levels.iter().enumerate() {
                bytes[offset..offset + data.len()].copy_from_slice(data);
                regions.push(
                    vk::BufferImageCopy::default()
                        .buffer_offset(offset as u64)
                        .image_subresource(vk::ImageSubresourceLayers {
                            aspect_mask: vk::ImageAspectFlags::COLOR,
                            mip_level: mip as u32,
                            base_array_layer: 0,
                            layer_count: 1,
                        })
                        .image_extent(vk::Extent3D {
                            width: *w,
                            height: *h,
                            depth: 1,
                        }),
                );
                offset += data.len();
            }
        }
        let image = Image::new(
            device,
            vk::Extent2D {
                width: w0,
                height: h0,
            },
            format,
            vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST,
            levels.len() as u32,
            name,
        )?;
        one_shot(device, &format!("upload {name}"), |cmd| {
            image_barrier(
                device,
                cmd,
                image.raw(),
                image.full_range(),
                (
                    vk::PipelineStageFlags2::NONE,
                    vk::AccessFlags2::NONE,
                    vk::ImageLayout::UNDEFINED,
                ),
                (
                    vk::PipelineStageFlags2::COPY,
                    vk::AccessFlags2::TRANSFER_WRITE,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                ),
            );
            // SAFETY: the image is in TRANSFER_DST_OPTIMAL and the regions lie in `staging`.
            unsafe {
                device.raw.cmd_copy_buffer_to_image(
                    cmd,
                    staging.raw(),
                    image.raw(),
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    &regions,
                )
            };
            image_barrier(
                device,
                cmd,
                image.raw(),
                image.full_range(),
                (
                    vk::PipelineStageFlags2::COPY,
                    vk::AccessFlags2::TRANSFER_WRITE,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                ),
                (
                    vk::PipelineStageFlags2::FRAGMENT_SHADER,
                    vk::AccessFlags2::SHADER_SAMPLED_READ,
                    vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                ),
            );
        })?;
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::LINEAR)
            .min_filter(vk::Filter::LINEAR)
            .mipmap_mode(if sampler.trilinear {
                vk::SamplerMipmapMode::LINEAR
            } else {
                vk::SamplerMipmapMode::NEAREST
            })
            .address_mode_u(sampler.address_u)
            .address_mode_v(sampler.address_v)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .min_lod(0.0)
            .max_lod(if sampler.trilinear {
                levels.len() as f32
            } else {
                0.0
            });
        let sampler = device.create_sampler(&info, &format!("{name} sampler"))?;
        Ok(Self { image, sampler })
    }

    pub fn sampler(&self) -> vk::Sampler {
        self.sampler.raw()
    }

    pub fn view(&self) -> vk::ImageView {
        self.image.view()
    }
}

/// Box-filtered RGBA8 mip chain of a colour image (for trilinear sampling).
pub fn rgba8_mips(img: &image::RgbaImage) -> Vec<(u32, u32, Vec<u8>)> {
    let mut levels = vec![(img.width(), img.height(), img.as_raw().clone())];
    while let Some((w, h, prev)) = levels.last() {
        if *w == 1 && *h == 1 {
            break;
        }
        let (w, h) = (*w, *h);
        let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
        let mut next = vec![0u8; (nw * nh * 4) as usize];
        for y in 0..nh {
            for x in 0..nw {
                for c in 0..4 {
                    let mut acc = 0u32;
                    for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                        let (sx, sy) = ((2 * x + dx).min(w - 1), (2 * y + dy).min(h - 1));
                        acc += prev[((sy * w + sx) * 4 + c) as usize] as u32;
                    }
                    next[((y * nw + x) * 4 + c) as usize] = ((acc + 2) / 4) as u8;
                }
            }
        }
        levels.push((nw, nh, next));
    }
    levels
}
