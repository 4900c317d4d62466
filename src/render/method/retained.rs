//! The last decomposition, kept in a device-local buffer that the renderer owns: a frame
//! whose view equals the previous frame's draws it again with no decomposition and no upload.
//!
//! A decomposition is staged in the frame's ring as before and then copied here (with the
//! staged upload this is the copy that went to the frame's scratch; with the direct upload
//! it is one copy more). The ring cannot be drawn from again later: it is rewritten when its
//! frame context comes round, possibly while a later frame still reads it. One buffer serves
//! every frame in flight: a copy into it waits (pipeline barrier, same queue) for the draws
//! of earlier submissions that read it; a larger one replaces it through deferred
//! destruction.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::frames::Frame;
use crate::gpu::memory::{memory_barrier, Buffer};
use crate::gpu::staging::Region;
use crate::gpu::{Device, GpuError};
use crate::render::method::emission::Emitted;
use crate::render::FrameView;

/// What the decomposition of a view depends on besides the shell: the projection of the
/// shell vertices and the near and far planes (bit patterns: "unchanged" means identical).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ViewKey([u32; 18]);

impl ViewKey {
    pub fn of(view: &FrameView) -> Self {
        let mut k = [0u32; 18];
        for (d, m) in k.iter_mut().zip(view.view_proj().to_cols_array()) {
            *d = m.to_bits();
        }
        k[16] = view.camera.near.to_bits();
        k[17] = view.camera.far.to_bits();
        Self(k)
    }
}

/// Offsets within the buffer: index and vertex offsets need 4-byte alignment; 256 keeps
/// each region on its own cache lines.
const ALIGN: u64 = 256;

fn aligned(n: u64) -> u64 {
    n.div_ceil(ALIGN) * ALIGN
}

pub struct Retained {
    device: Arc<Device>,
    buffer: Option<Buffer>,
    last: Option<(ViewKey, Emitted)>,
}

impl Retained {
    pub fn new(device: &Arc<Device>) -> Self {
        Self {
            device: device.clone(),
            buffer: None,
            last: None,
        }
    }

    /// The retained decomposition if it was made for `key`.
    pub fn get(&self, key: ViewKey) -> Option<Emitted> {
        self.last.filter(|(k, _)| *k == key).map(|(_, e)| e)
    }

    /// Forgets the retained decomposition (the next frame decomposes again).
    pub fn invalidate(&mut self) {
        self.last = None;
    }

    /// Records the copy of `staged` (this frame's staging) into the retained buffer, growing
    /// it if needed, and returns the regions there.
    pub fn store(
        &mut self,
        frame: &mut Frame,
        key: ViewKey,
        staged: Emitted,
    ) -> Result<Emitted, GpuError> {
        self.last = None;
        let parts = [staged.vertices, staged.indices, staged.near];
        let needed: u64 = parts.iter().map(|r| aligned(r.size)).sum();
        if self.buffer.as_ref().is_none_or(|b| b.size() < needed) {
            let capacity = needed.max(self.buffer.as_ref().map_or(0, |b| b.size() * 3 / 2));
            // The old buffer goes to deferred destruction: frames in flight may still draw it.
            self.buffer = Some(Buffer::new(
                &self.device,
                capacity,
                vk::BufferUsageFlags::VERTEX_BUFFER
                    | vk::BufferUsageFlags::INDEX_BUFFER
                    | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuOnly,
                "retained decomposition",
            )?);
        }
        let dst = self.buffer.as_ref().map_or(vk::Buffer::null(), |b| b.raw());
        let input = (
            vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT | vk::PipelineStageFlags2::INDEX_INPUT,
            vk::AccessFlags2::VERTEX_ATTRIBUTE_READ | vk::AccessFlags2::INDEX_READ,
        );
        let copy = (
            vk::PipelineStageFlags2::COPY,
            vk::AccessFlags2::TRANSFER_WRITE,
        );
        frame.breadcrumb("upload");
        frame.gpu_begin("upload");
        // Earlier frames' draws read what this copy overwrites (write after read).
        memory_barrier(&frame.device, frame.cmd(), input, copy);
        let mut out = [Region::EMPTY; 3];
        let mut offset = 0;
        for (src, o) in parts.iter().zip(out.iter_mut()) {
            if src.size == 0 {
                continue;
            }
            // SAFETY: the source is this frame's staging, written before submission; the
            // destination range lies within the retained buffer, which the barrier above
            // orders after every earlier read of it.
            unsafe {
                frame.device.raw.cmd_copy_buffer(
                    frame.cmd(),
                    src.buffer,
                    dst,
                    &[vk::BufferCopy {
                        src_offset: src.offset,
                        dst_offset: offset,
                        size: src.size,
                    }],
                );
            }
            *o = Region {
                buffer: dst,
                offset,
                size: src.size,
            };
            offset += aligned(src.size);
        }
        memory_barrier(&frame.device, frame.cmd(), copy, input);
        frame.gpu_end();
        let kept = Emitted {
            counts: staged.counts,
            vertices: out[0],
            indices: out[1],
            near: out[2],
            indirect: None,
        };
        self.last = Some((key, kept));
        Ok(kept)
    }
}
