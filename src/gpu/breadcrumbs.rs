//! Breadcrumbs: before each pass a frame writes a marker into a host-visible buffer of its
//! own (vkCmdFillBuffer of one word, after a barrier on everything recorded before it), so
//! that a lost device or a frame that never finishes can say which pass began last: marker k
//! is written only once every command before it completed, so the last marker written names
//! the pass that was running (or about to run) when the GPU stopped.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::memory::{memory_barrier, Buffer};
use crate::gpu::{Device, GpuError};

/// Most markers one frame writes.
pub const MAX_BREADCRUMBS: usize = 32;

pub struct Breadcrumbs {
    buffer: Buffer,
    names: Vec<String>,
}

impl Breadcrumbs {
    pub fn new(device: &Arc<Device>, label: &str) -> Result<Self, GpuError> {
        let mut buffer = Buffer::new(
            device,
            MAX_BREADCRUMBS as u64 * 4,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
            &format!("{label} breadcrumbs"),
        )?;
        if let Some(m) = buffer.mapped_mut() {
            m.fill(0);
        }
        Ok(Self {
            buffer,
            names: Vec::new(),
        })
    }

    /// Records marker `name` (outside a render pass instance). Markers past the buffer's
    /// capacity are not written (the report then ends at the last one that fits).
    pub fn mark(&mut self, device: &Device, cmd: vk::CommandBuffer, name: &str) {
        let k = self.names.len();
        if k >= MAX_BREADCRUMBS {
            return;
        }
        self.names.push(name.to_string());
        memory_barrier(
            device,
            cmd,
            (
                vk::PipelineStageFlags2::ALL_COMMANDS,
                vk::AccessFlags2::MEMORY_WRITE,
            ),
            (
                vk::PipelineStageFlags2::ALL_TRANSFER,
                vk::AccessFlags2::TRANSFER_WRITE,
            ),
        );
        // SAFETY: `cmd` is recording outside rendering; word k of this frame's own buffer,
        // written once per frame (the host zeroes it only after the frame's fence).
        unsafe {
            device
                .raw
                .cmd_fill_buffer(cmd, self.buffer.raw(), k as u64 * 4, 4, k as u32 + 1)
        };
    }

    /// At the end of the frame: the markers visible to the host.
    pub fn finish(&self, device: &Device, cmd: vk::CommandBuffer) {
        memory_barrier(
            device,
            cmd,
            (
                vk::PipelineStageFlags2::ALL_TRANSFER,
                vk::AccessFlags2::TRANSFER_WRITE,
            ),
            (vk::PipelineStageFlags2::HOST, vk::AccessFlags2::HOST_READ),
        );
    }

    /// The passes whose markers the GPU wrote, in order, and the ones it did not.
    pub fn read(&self) -> (Vec<String>, Vec<String>) {
        let words: Vec<u32> = self
            .buffer
            .mapped()
            .map(bytemuck::pod_collect_to_vec)
            .unwrap_or_default();
        let written = |k: usize| words.get(k).copied() == Some(k as u32 + 1);
        let (mut done, mut not) = (Vec::new(), Vec::new());
        for (k, n) in self.names.iter().enumerate() {
            if written(k) {
                done.push(n.clone());
            } else {
                not.push(n.clone());
            }
        }
        (done, not)
    }

    /// After the frame retired: forget its markers and zero the words for the next one.
    pub fn reset(&mut self) {
        self.names.clear();
        if let Some(m) = self.buffer.mapped_mut() {
            m.fill(0);
        }
    }
}

/// What a frame that never finished left behind.
pub fn describe(frame: u64, done: &[String], not: &[String]) -> String {
    let last = done
        .last()
        .map(|s| format!("the last pass that began: {s}"))
        .unwrap_or_else(|| "no pass began".into());
    let rest = if not.is_empty() {
        format!("; not begun: {}", not.join(", "))
    } else {
        String::new()
    };
    let before = if done.len() > 1 {
        format!(
            " (completed before it: {})",
            done[..done.len() - 1].join(", ")
        )
    } else {
        String::new()
    };
    format!("frame {frame}: {last}{before}{rest}")
}
