//! Read-only tables a fragment shader indexes per lane, as uniform texel buffers of
//! R32G32B32A32_UINT texels (a format the spec requires every device to support for
//! uniform texel buffers) (`usamplerBuffer`, read with `texelFetch`). llvmpipe loads a
//! storage buffer one lane at a time with a bounds check per component, where a texel fetch
//! takes the sampler's vector gather (docs/lavapipe.md); the texels are raw 32-bit words, so
//! floats go through `uintBitsToFloat` untouched (no denormal flush).

use std::sync::Arc;

use ash::vk;

use crate::gpu::memory::Buffer;
use crate::gpu::owned::Owned;
use crate::gpu::{Device, GpuError};

/// The texel format every table uses: four raw 32-bit words.
pub const TEXEL_FORMAT: vk::Format = vk::Format::R32G32B32A32_UINT;
/// Bytes per texel.
pub const TEXEL_BYTES: usize = 16;

/// A host-written buffer and the view the shaders read it through. The view is declared
/// first so that it is dropped (queued for destruction) before its buffer.
pub struct TexelBuffer {
    view: Owned<vk::BufferView>,
    _buffer: Buffer,
}

impl TexelBuffer {
    /// A table of `bytes` (a whole number of texels; at least one texel is allocated).
    pub fn with_data(device: &Arc<Device>, bytes: &[u8], name: &str) -> Result<Self, GpuError> {
        assert_eq!(
            bytes.len() % TEXEL_BYTES,
            0,
            "{name}: a texel buffer holds whole texels"
        );
        let texels = bytes.len() / TEXEL_BYTES;
        let max = device.limits.max_texel_buffer_elements as usize;
        if texels > max {
            return Err(GpuError::Limit(format!(
                "{name}: {texels} texels exceed the device's maxTexelBufferElements ({max}); \
                 use a coarser base mesh"
            )));
        }
        let buffer = Buffer::with_data(
            device,
            bytes,
            vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
            name,
        )?;
        let info = vk::BufferViewCreateInfo::default()
            .buffer(buffer.raw())
            .format(TEXEL_FORMAT)
            .offset(0)
            .range(vk::WHOLE_SIZE);
        let view = device.create_buffer_view(&info, &format!("{name} view"))?;
        Ok(Self {
            view,
            _buffer: buffer,
        })
    }

    pub fn view(&self) -> vk::BufferView {
        self.view.raw()
    }
}
