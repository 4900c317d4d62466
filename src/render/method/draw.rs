//! What a method hands the core for one frame: its draws of the G-buffer pass, each a
//! pipeline of the core's cache with its vertex and index regions and counts, recorded by
//! the core ([`Draw::record`]).

use ash::vk;

use crate::gpu::staging::Region;
use crate::gpu::Device;
use crate::layout::{BaselinePush, SlabPush};
use crate::pt::DecomposeCounts;
use crate::render::core::pipelines::PipelineRef;

/// How many vertices, indices or commands one draw takes.
#[derive(Clone, Copy, Debug)]
pub enum DrawCount {
    Vertices(u32),
    /// Indexed, split into draws of at most `chunk` indices (tess on CPU devices, see
    /// `static_geometry::patches_per_draw`).
    Indexed {
        count: u32,
        chunk: u32,
    },
    /// Parameters in `buffer` at `offset`: a `VkDrawIndirectCommand`…
    Indirect {
        buffer: vk::Buffer,
        offset: u64,
    },
    /// …or a `VkDrawIndexedIndirectCommand`.
    IndexedIndirect {
        buffer: vk::Buffer,
        offset: u64,
    },
}

/// One draw of the G-buffer pass.
#[derive(Clone, Copy, Debug)]
pub struct Draw {
    pub pipeline: PipelineRef,
    pub vertices: Region,
    pub indices: Option<Region>,
    pub count: DrawCount,
    /// Push constants, pushed to every graphics stage.
    pub push: Option<Push>,
}

/// A draw's push constants: the baselines' knobs or the slab's cell.
#[derive(Clone, Copy, Debug)]
pub enum Push {
    Baseline(BaselinePush),
    Slab(SlabPush),
}

impl Push {
    pub fn bytes(&self) -> &[u8] {
        match self {
            Push::Baseline(p) => bytemuck::bytes_of(p),
            Push::Slab(p) => bytemuck::bytes_of(p),
        }
    }
}

impl Draw {
    /// Records the draw; `sets` are the frame, texture and ray-cast sets.
    pub fn record(&self, device: &Device, cmd: vk::CommandBuffer, sets: &[vk::DescriptorSet; 3]) {
        let d = &device.raw;
        let (pipeline, layout) = (self.pipeline.pipeline, self.pipeline.layout);
        // SAFETY: called inside the core's G-buffer rendering; the pipeline belongs to the
        // core's cache and the regions to the method or to this frame's memory, all of which
        // outlive the frame (destruction is deferred past it); the push constants match the
        // layout's range, which covers every graphics stage.
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            d.cmd_bind_descriptor_sets(cmd, vk::PipelineBindPoint::GRAPHICS, layout, 0, sets, &[]);
            if let Some(push) = &self.push {
                d.cmd_push_constants(
                    cmd,
                    layout,
                    vk::ShaderStageFlags::ALL_GRAPHICS,
                    0,
                    push.bytes(),
                );
            }
            d.cmd_bind_vertex_buffers(cmd, 0, &[self.vertices.buffer], &[self.vertices.offset]);
            if let Some(i) = self.indices {
                d.cmd_bind_index_buffer(cmd, i.buffer, i.offset, vk::IndexType::UINT32);
            }
            match self.count {
                DrawCount::Vertices(n) => d.cmd_draw(cmd, n, 1, 0, 0),
                DrawCount::Indexed { count, chunk } => {
                    let mut first = 0;
                    while first < count {
                        let n = chunk.min(count - first);
                        d.cmd_draw_indexed(cmd, n, 1, first, 0, 0);
                        first += n;
                    }
                }
                DrawCount::Indirect { buffer, offset } => {
                    d.cmd_draw_indirect(cmd, buffer, offset, 1, 16)
                }
                DrawCount::IndexedIndirect { buffer, offset } => {
                    d.cmd_draw_indexed_indirect(cmd, buffer, offset, 1, 20)
                }
            }
        }
    }
}

/// What a method prepared for this frame: what it decomposed, and the draws of the G-buffer
/// pass (in order).
#[derive(Clone, Copy, Debug, Default)]
pub struct Prepared {
    pub counts: DecomposeCounts,
    /// The frame draws a decomposition kept from an earlier frame (no decomposition, no
    /// upload).
    pub reused: bool,
    pub draws: Draws,
}

/// The most draws a method's frame has (the projected triangles and the near-plane faces).
pub const MAX_DRAWS: usize = 2;

/// A frame's draws in order, held inline: preparing a frame allocates nothing for them.
#[derive(Clone, Copy, Debug, Default)]
pub struct Draws {
    items: [Option<Draw>; MAX_DRAWS],
}

impl Draws {
    /// Appends `draw`; a method has at most [`MAX_DRAWS`] (a bug otherwise).
    pub fn push(&mut self, draw: Draw) {
        let slot = self
            .items
            .iter_mut()
            .find(|d| d.is_none())
            .expect("at most MAX_DRAWS draws a frame");
        *slot = Some(draw);
    }

    pub fn iter(&self) -> impl Iterator<Item = &Draw> {
        self.items.iter().flatten()
    }
}

impl FromIterator<Draw> for Draws {
    fn from_iter<I: IntoIterator<Item = Draw>>(iter: I) -> Self {
        let mut draws = Draws::default();
        for d in iter {
            draws.push(d);
        }
        draws
    }
}
