//! A window's surface and swapchain (the viewer), owned beside the frame contexts: the frame
//! is drawn into the offscreen target as every command draws it, and one extra pass blits it
//! into the acquired swapchain image. Re-created on resize, on OUT_OF_DATE and on SUBOPTIMAL;
//! a zero-sized (minimised) window has no swapchain and draws nothing.

use std::sync::Arc;

use ash::vk;
use raw_window_handle::{RawDisplayHandle, RawWindowHandle};

use crate::gpu::memory::image_barrier;
use crate::gpu::{Device, GpuError};

/// The one colour level and layer of a swapchain or offscreen image.
const COLOR_RANGE: vk::ImageSubresourceRange = vk::ImageSubresourceRange {
    aspect_mask: vk::ImageAspectFlags::COLOR,
    base_mip_level: 0,
    level_count: 1,
    base_array_layer: 0,
    layer_count: 1,
};

/// How the presentation engine queues images (`view --present`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PresentMode {
    Fifo,
    Mailbox,
    Immediate,
}

impl PresentMode {
    fn vk(self) -> vk::PresentModeKHR {
        match self {
            PresentMode::Fifo => vk::PresentModeKHR::FIFO,
            PresentMode::Mailbox => vk::PresentModeKHR::MAILBOX,
            PresentMode::Immediate => vk::PresentModeKHR::IMMEDIATE,
        }
    }
}

/// What acquiring an image gave.
pub enum Acquired {
    /// Image `index`, available once `semaphore` signals.
    Image {
        index: u32,
        semaphore: vk::Semaphore,
    },
    /// The swapchain no longer matches the surface (resize): re-create it, draw nothing.
    OutOfDate,
}

pub struct Swapchain {
    device: Arc<Device>,
    surface_fn: ash::khr::surface::Instance,
    swapchain_fn: ash::khr::swapchain::Device,
    surface: vk::SurfaceKHR,
    raw: vk::SwapchainKHR,
    images: Vec<vk::Image>,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    pub present_mode: vk::PresentModeKHR,
    /// Acquire semaphores, used in turn: more than the frames in flight, so one is reused
    /// only after the submission that waited for it has retired.
    acquire: Vec<vk::Semaphore>,
    next_acquire: usize,
    /// Render-finished semaphores, one per image (the present of an image waits for its own).
    rendered: Vec<vk::Semaphore>,
    /// Set by SUBOPTIMAL (acquire or present): re-create before the next frame.
    pub stale: bool,
}

impl Swapchain {
    /// The surface of a window, and its swapchain at `size` (none yet if zero-sized).
    pub fn new(
        device: &Arc<Device>,
        display: RawDisplayHandle,
        window: RawWindowHandle,
        size: (u32, u32),
        mode: Option<PresentMode>,
        frames_in_flight: usize,
    ) -> Result<Self, GpuError> {
        let inst = &device.instance;
        // SAFETY: the handles come from a live winit window that outlives the swapchain
        // (the viewer drops the swapchain before the window).
        let surface =
            unsafe { ash_window::create_surface(&inst.entry, &inst.raw, display, window, None) }?;
        let surface_fn = ash::khr::surface::Instance::new(&inst.entry, &inst.raw);
        // SAFETY: a query on the device's own queue family and this surface.
        let supported = unsafe {
            surface_fn.get_physical_device_surface_support(
                device.physical,
                device.queue_family,
                surface,
            )
        }?;
        if !supported {
            // SAFETY: created above, never used.
            unsafe { surface_fn.destroy_surface(surface, None) };
            return Err(GpuError::Unsuitable(format!(
                "{} (its graphics queue cannot present to this window)",
                device.info.name
            )));
        }
        // SAFETY: as above.
        let modes = unsafe {
            surface_fn.get_physical_device_surface_present_modes(device.physical, surface)
        }?;
        let present_mode = match mode {
            Some(m) if modes.contains(&m.vk()) => m.vk(),
            Some(m) => {
                // SAFETY: created above, never used.
                unsafe { surface_fn.destroy_surface(surface, None) };
                return Err(GpuError::Limit(format!(
                    "--present {m:?}: the surface offers {modes:?}"
                )));
            }
            // Mailbox where offered (no tearing, no wait), else FIFO, which every device has.
            None if modes.contains(&vk::PresentModeKHR::MAILBOX) => vk::PresentModeKHR::MAILBOX,
            None => vk::PresentModeKHR::FIFO,
        };
        // SAFETY: as above.
        let formats =
            unsafe { surface_fn.get_physical_device_surface_formats(device.physical, surface) }?;
        // An sRGB swapchain: the blit from the sRGB offscreen target then keeps the bytes.
        let format = formats
            .iter()
            .find(|f| {
                matches!(
                    f.format,
                    vk::Format::B8G8R8A8_SRGB | vk::Format::R8G8B8A8_SRGB
                ) && f.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR
            })
            .copied()
            .ok_or_else(|| {
                // SAFETY: created above, never used.
                unsafe { surface_fn.destroy_surface(surface, None) };
                GpuError::Unsuitable(format!(
                    "{} (no sRGB swapchain format among {formats:?})",
                    device.info.name
                ))
            })?;
        let swapchain_fn = ash::khr::swapchain::Device::new(&inst.raw, &device.raw);
        let semaphore = |name: String| -> Result<vk::Semaphore, GpuError> {
            // SAFETY: a plain semaphore on this device, destroyed in Drop.
            let s = unsafe {
                device
                    .raw
                    .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
            }?;
            device.set_name(s, &name);
            Ok(s)
        };
        let acquire = (0..frames_in_flight + 1)
            .map(|i| semaphore(format!("swapchain acquire {i}")))
            .collect::<Result<Vec<_>, _>>()?;
        let mut s = Self {
            device: device.clone(),
            surface_fn,
            swapchain_fn,
            surface,
            raw: vk::SwapchainKHR::null(),
            images: Vec::new(),
            format: format.format,
            extent: vk::Extent2D::default(),
            present_mode,
            acquire,
            next_acquire: 0,
            rendered: Vec::new(),
            stale: false,
        };
        s.recreate(size)?;
        Ok(s)
    }

    /// Whether there is a swapchain to draw into (not while minimised).
    pub fn ready(&self) -> bool {
        self.raw != vk::SwapchainKHR::null()
    }

    /// Re-creates the swapchain for the window's `size`; none while it is zero-sized.
    pub fn recreate(&mut self, size: (u32, u32)) -> Result<(), GpuError> {
        self.device.wait_idle()?;
        self.destroy_swapchain();
        self.stale = false;
        // SAFETY: a query on a live surface.
        let caps = unsafe {
            self.surface_fn
                .get_physical_device_surface_capabilities(self.device.physical, self.surface)
        }?;
        let extent = if caps.current_extent.width != u32::MAX {
            caps.current_extent
        } else {
            vk::Extent2D {
                width: size
                    .0
                    .clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: size
                    .1
                    .clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        };
        if extent.width == 0 || extent.height == 0 {
            return Ok(()); // minimised: nothing to present until it is restored
        }
        let count = if caps.max_image_count == 0 {
            caps.min_image_count + 1
        } else {
            (caps.min_image_count + 1).min(caps.max_image_count)
        };
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(self.surface)
            .min_image_count(count)
            .image_format(self.format)
            .image_color_space(vk::ColorSpaceKHR::SRGB_NONLINEAR)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::COLOR_ATTACHMENT)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(vk::CompositeAlphaFlagsKHR::OPAQUE)
            .present_mode(self.present_mode)
            .clipped(true);
        // SAFETY: the surface is live and supported by this device's queue family.
        self.raw = unsafe { self.swapchain_fn.create_swapchain(&info, None) }?;
        // SAFETY: the swapchain was just created.
        self.images = unsafe { self.swapchain_fn.get_swapchain_images(self.raw) }?;
        for (i, &img) in self.images.iter().enumerate() {
            self.device.set_name(img, &format!("swapchain image {i}"));
        }
        self.rendered = (0..self.images.len())
            .map(|i| {
                // SAFETY: a plain semaphore on this device, destroyed with the swapchain.
                let s = unsafe {
                    self.device
                        .raw
                        .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
                }?;
                self.device
                    .set_name(s, &format!("swapchain image {i} rendered"));
                Ok(s)
            })
            .collect::<Result<Vec<_>, GpuError>>()?;
        self.extent = extent;
        self.device.set_name(self.raw, "swapchain");
        Ok(())
    }

    /// The next image to draw into.
    pub fn acquire(&mut self) -> Result<Acquired, GpuError> {
        let semaphore = self.acquire[self.next_acquire];
        self.next_acquire = (self.next_acquire + 1) % self.acquire.len();
        // SAFETY: the semaphore is unsignalled: its last wait was in a submission that has
        // retired (more semaphores than frames in flight, see `acquire`).
        match unsafe {
            self.swapchain_fn
                .acquire_next_image(self.raw, u64::MAX, semaphore, vk::Fence::null())
        } {
            Ok((index, suboptimal)) => {
                self.stale |= suboptimal;
                Ok(Acquired::Image { index, semaphore })
            }
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => Ok(Acquired::OutOfDate),
            Err(e) => Err(e.into()),
        }
    }

    /// The semaphore the frame drawing into image `index` signals.
    pub fn rendered(&self, index: u32) -> vk::Semaphore {
        self.rendered[index as usize]
    }

    /// Records the blit of `color` (an sRGB image of `src` extent in COLOR_ATTACHMENT_OPTIMAL,
    /// left in TRANSFER_SRC_OPTIMAL) into image `index`, which is left in
    /// TRANSFER_DST_OPTIMAL for an overlay copy; [`Self::record_to_present`] finishes it.
    /// `copied`: the colour was last written by a copy (a heat map over the frame,
    /// `OffscreenTarget::record_color_upload`), not by the frame's passes.
    pub fn record_blit(
        &self,
        cmd: vk::CommandBuffer,
        color: vk::Image,
        src: vk::Extent2D,
        index: u32,
        copied: bool,
    ) {
        let d = &self.device;
        let range = COLOR_RANGE;
        let dst = self.images[index as usize];
        image_barrier(
            d,
            cmd,
            color,
            range,
            if copied {
                (
                    vk::PipelineStageFlags2::COPY,
                    vk::AccessFlags2::TRANSFER_WRITE,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                )
            } else {
                (
                    vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                    vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                    vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                )
            },
            (
                vk::PipelineStageFlags2::BLIT,
                vk::AccessFlags2::TRANSFER_READ,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            ),
        );
        image_barrier(
            d,
            cmd,
            dst,
            range,
            (
                // The acquire semaphore's wait is at this stage (see the viewer's submit).
                vk::PipelineStageFlags2::BLIT,
                vk::AccessFlags2::NONE,
                vk::ImageLayout::UNDEFINED,
            ),
            (
                vk::PipelineStageFlags2::BLIT,
                vk::AccessFlags2::TRANSFER_WRITE,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            ),
        );
        let layers = vk::ImageSubresourceLayers {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            mip_level: 0,
            base_array_layer: 0,
            layer_count: 1,
        };
        let corner = |e: vk::Extent2D| vk::Offset3D {
            x: e.width as i32,
            y: e.height as i32,
            z: 1,
        };
        // The frame at its own size, scaled to the window: at the same size a 1:1 copy with
        // the format conversion (RGBA → BGRA, both sRGB, so the bytes are kept).
        let region = [vk::ImageBlit::default()
            .src_subresource(layers)
            .src_offsets([vk::Offset3D::default(), corner(src)])
            .dst_subresource(layers)
            .dst_offsets([vk::Offset3D::default(), corner(self.extent)])];
        let filter = if src == self.extent {
            vk::Filter::NEAREST
        } else {
            vk::Filter::LINEAR
        };
        // SAFETY: both images are in the layouts the barriers above set; the regions are
        // their whole extents.
        unsafe {
            d.raw.cmd_blit_image(
                cmd,
                color,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                dst,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &region,
                filter,
            )
        };
        // The offscreen colour goes back to the layout its next frame's pass expects to
        // discard (it begins from UNDEFINED), so nothing more is needed for it.
    }

    /// Records the copy of an overlay (`pixels` BGRA8 or RGBA8 as the swapchain's format,
    /// `w`×`h` at (x, y)) from `buffer` at `offset` into image `index` after the blit.
    #[allow(clippy::too_many_arguments)]
    pub fn record_overlay(
        &self,
        cmd: vk::CommandBuffer,
        index: u32,
        buffer: vk::Buffer,
        offset: u64,
        (x, y, w, h): (u32, u32, u32, u32),
    ) {
        let dst = self.images[index as usize];
        // Clipped to the image; the buffer keeps its rows of `w` texels.
        let row = w;
        let w = w.min(self.extent.width.saturating_sub(x));
        let h = h.min(self.extent.height.saturating_sub(y));
        if w == 0 || h == 0 {
            return;
        }
        let region = [vk::BufferImageCopy::default()
            .buffer_offset(offset)
            .buffer_row_length(row)
            .image_subresource(vk::ImageSubresourceLayers {
                aspect_mask: vk::ImageAspectFlags::COLOR,
                mip_level: 0,
                base_array_layer: 0,
                layer_count: 1,
            })
            .image_offset(vk::Offset3D {
                x: x as i32,
                y: y as i32,
                z: 0,
            })
            .image_extent(vk::Extent3D {
                width: w,
                height: h,
                depth: 1,
            })];
        let range = COLOR_RANGE;
        // The blit and the copy both write the image: order them.
        image_barrier(
            &self.device,
            cmd,
            dst,
            range,
            (
                vk::PipelineStageFlags2::BLIT,
                vk::AccessFlags2::TRANSFER_WRITE,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            ),
            (
                vk::PipelineStageFlags2::COPY,
                vk::AccessFlags2::TRANSFER_WRITE,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            ),
        );
        // SAFETY: the image is in TRANSFER_DST_OPTIMAL; the region lies inside it and the
        // buffer holds w·h·4 bytes from `offset` (the caller staged them).
        unsafe {
            self.device.raw.cmd_copy_buffer_to_image(
                cmd,
                buffer,
                dst,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &region,
            )
        };
    }

    /// Records the transition of image `index` to PRESENT_SRC_KHR.
    pub fn record_to_present(&self, cmd: vk::CommandBuffer, index: u32) {
        let range = COLOR_RANGE;
        image_barrier(
            &self.device,
            cmd,
            self.images[index as usize],
            range,
            (
                vk::PipelineStageFlags2::ALL_TRANSFER,
                vk::AccessFlags2::TRANSFER_WRITE,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            ),
            (
                vk::PipelineStageFlags2::NONE,
                vk::AccessFlags2::NONE,
                vk::ImageLayout::PRESENT_SRC_KHR,
            ),
        );
    }

    /// Presents image `index` once its frame signalled `rendered(index)`.
    pub fn present(&mut self, index: u32) -> Result<(), GpuError> {
        let waits = [self.rendered[index as usize]];
        let swapchains = [self.raw];
        let indices = [index];
        let info = vk::PresentInfoKHR::default()
            .wait_semaphores(&waits)
            .swapchains(&swapchains)
            .image_indices(&indices);
        let queue = self.device.lock_queue();
        // SAFETY: the image was acquired and its frame submitted with `waits` to signal; the
        // queue lock is held.
        let presented = unsafe { self.swapchain_fn.queue_present(self.device.queue, &info) };
        drop(queue);
        match presented {
            Ok(suboptimal) => {
                self.stale |= suboptimal;
                Ok(())
            }
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => {
                self.stale = true;
                Ok(())
            }
            Err(e) => Err(e.into()),
        }
    }

    fn destroy_swapchain(&mut self) {
        // SAFETY: the device is idle (callers wait first); these objects are ours.
        unsafe {
            for s in self.rendered.drain(..) {
                self.device.raw.destroy_semaphore(s, None);
            }
            if self.raw != vk::SwapchainKHR::null() {
                self.swapchain_fn.destroy_swapchain(self.raw, None);
            }
        }
        self.raw = vk::SwapchainKHR::null();
        self.images.clear();
    }
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        let _ = self.device.wait_idle();
        self.destroy_swapchain();
        // SAFETY: idle device; the surface and semaphores are owned here alone.
        unsafe {
            for s in self.acquire.drain(..) {
                self.device.raw.destroy_semaphore(s, None);
            }
            self.surface_fn.destroy_surface(self.surface, None);
        }
    }
}
