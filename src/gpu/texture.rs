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
        upload_levels(device, &image, levels, name)?;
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

/// The most bytes a texture upload stages at once. A whole-texture staging buffer would
/// double the peak memory of a large map (on lavapipe, where device memory is host memory,
/// a 4096² map's cell pyramid and its staging copy were 0.7 GB each); chunks of 16 MiB cost
/// one submit and fence wait each, a few milliseconds per chunk at load time.
pub const STAGING_CHUNK_BYTES: usize = 16 << 20;

/// One copy of `rows` rows of mip `level`, starting at row `first_row`.
struct Piece {
    level: usize,
    first_row: u32,
    rows: u32,
}

/// Splits the levels into pieces of whole rows that fit the staging chunk (a row longer
/// than the chunk is its own piece; the staging buffer grows to it).
fn pieces(levels: &[(u32, u32, &[u8])]) -> Vec<Piece> {
    let mut out = Vec::new();
    for (level, (_, h, data)) in levels.iter().enumerate() {
        let row_bytes = data.len() / (*h).max(1) as usize;
        let per_piece = (STAGING_CHUNK_BYTES / row_bytes.max(1)).max(1) as u32;
        let mut first_row = 0;
        while first_row < *h {
            let rows = per_piece.min(h - first_row);
            out.push(Piece {
                level,
                first_row,
                rows,
            });
            first_row += rows;
        }
    }
    out
}

/// Copies every level into `image` through one staging buffer of at most
/// [`STAGING_CHUNK_BYTES`] (or one row), reused across submits: each batch of pieces is
/// written, submitted and waited for before the next overwrites the buffer. The image ends
/// in SHADER_READ_ONLY_OPTIMAL.
fn upload_levels(
    device: &Arc<Device>,
    image: &Image,
    levels: &[(u32, u32, &[u8])],
    name: &str,
) -> Result<(), GpuError> {
    let pieces = pieces(levels);
    let piece_bytes = |p: &Piece| {
        let (_, h, data) = levels[p.level];
        data.len() / h as usize * p.rows as usize
    };
    let capacity = pieces
        .iter()
        .map(piece_bytes)
        .max()
        .unwrap_or(0)
        .max(STAGING_CHUNK_BYTES.min(levels.iter().map(|l| l.2.len()).sum()));
    let mut staging = Buffer::new(
        device,
        capacity as u64,
        vk::BufferUsageFlags::TRANSFER_SRC,
        MemoryLocation::CpuToGpu,
        &format!("{name} staging"),
    )?;
    let mut next = 0;
    let mut first_batch = true;
    while next < pieces.len() {
        let mut regions = Vec::new();
        let mut offset = 0;
        {
            let bytes = staging.mapped_mut().ok_or_else(|| {
                GpuError::Allocation(format!("{name}: staging memory is not host visible"))
            })?;
            while next < pieces.len() && offset + piece_bytes(&pieces[next]) <= capacity {
                let p = &pieces[next];
                let (w, h, data) = levels[p.level];
                let row_bytes = data.len() / h as usize;
                let src = &data[p.first_row as usize * row_bytes..][..piece_bytes(p)];
                bytes[offset..offset + src.len()].copy_from_slice(src);
                regions.push(
                    vk::BufferImageCopy::default()
                        .buffer_offset(offset as u64)
                        .image_subresource(vk::ImageSubresourceLayers {
                            aspect_mask: vk::ImageAspectFlags::COLOR,
                            mip_level: p.level as u32,
                            base_array_layer: 0,
                            layer_count: 1,
                        })
                        .image_offset(vk::Offset3D {
                            x: 0,
                            y: p.first_row as i32,
                            z: 0,
                        })
                        .image_extent(vk::Extent3D {
                            width: w,
                            height: p.rows,
                            depth: 1,
                        }),
                );
                offset += src.len();
                next += 1;
            }
        }
        let last_batch = next == pieces.len();
        let to_copy = (
            vk::PipelineStageFlags2::COPY,
            vk::AccessFlags2::TRANSFER_WRITE,
            vk::ImageLayout::TRANSFER_DST_OPTIMAL,
        );
        // The first batch transitions the image; later ones order their copies after the
        // earlier batches' (the same layout: a dependency, no transition).
        let before = if first_batch {
            (
                vk::PipelineStageFlags2::NONE,
                vk::AccessFlags2::NONE,
                vk::ImageLayout::UNDEFINED,
            )
        } else {
            to_copy
        };
        one_shot(device, &format!("upload {name}"), |cmd| {
            image_barrier(
                device,
                cmd,
                image.raw(),
                image.full_range(),
                before,
                to_copy,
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
            if last_batch {
                image_barrier(
                    device,
                    cmd,
                    image.raw(),
                    image.full_range(),
                    to_copy,
                    (
                        vk::PipelineStageFlags2::FRAGMENT_SHADER,
                        vk::AccessFlags2::SHADER_SAMPLED_READ,
                        vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
                    ),
                );
            }
        })?;
        first_batch = false;
    }
    Ok(())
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
