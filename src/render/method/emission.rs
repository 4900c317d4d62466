//! Per-frame emission: classify the shell's tetrahedra for this view, write the triangles
//! straight into the frame's mapped staging ring, and (staged upload) copy them into the
//! frame's device-local scratch ring for the draw.

use std::mem::size_of;

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::memory::memory_barrier;
use crate::gpu::staging::Region;
use crate::gpu::GpuError;
use crate::layout::{NearVertex, PtVertex};
use crate::pt::{Clusters, DecomposeCounts, Decomposer};
use crate::render::FrameView;
use crate::shell::Shell;

/// How triangles reach the GPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum UploadMode {
    /// Copy the host-visible staging into device-local memory (what a discrete GPU needs).
    Staged,
    /// Draw from the host-visible staging ring (what a UMA device allows).
    Direct,
}

/// Where this frame's triangles are.
#[derive(Clone, Copy, Debug)]
pub struct Emitted {
    pub counts: DecomposeCounts,
    pub vertices: Region,
    pub indices: Region,
    pub near: Region,
    /// Drawn indirectly from this buffer's two commands (`gpu_decompose`): the indexed
    /// draw at offset 0, the near path's at 20. None: the counts say what to draw.
    pub indirect: Option<vk::Buffer>,
}

pub struct Emission {
    decomposer: Decomposer,
    pub upload: UploadMode,
}

impl Emission {
    pub fn new(upload: UploadMode, front_to_back: bool, clusters: Option<Clusters>) -> Self {
        let decomposer = Decomposer::new(front_to_back);
        Self {
            decomposer: match clusters {
                Some(c) => decomposer.with_clusters(c),
                None => decomposer,
            },
            upload,
        }
    }

    /// Decomposes `shell` for `view` into `frame`'s memory and records the upload.
    pub fn emit(
        &mut self,
        frame: &mut Frame,
        shell: &Shell,
        view: &FrameView,
    ) -> Result<Emitted, GpuError> {
        let staged = self.decompose(frame, shell, view)?;
        self.upload(frame, staged)
    }

    /// Decomposes `shell` for `view` into `frame`'s staging ring (no upload recorded).
    pub fn decompose(
        &mut self,
        frame: &mut Frame,
        shell: &Shell,
        view: &FrameView,
    ) -> Result<Emitted, GpuError> {
        frame.cpu().begin("decompose");
        let counts =
            self.decomposer
                .classify(shell, view.view_proj(), view.camera.near, view.camera.far);
        let staged = (|| {
            let vertices = frame.stage::<PtVertex>(counts.vertices())?;
            let indices = frame.stage::<u32>(counts.indices())?;
            let near = frame.stage::<NearVertex>(counts.near_vertices())?;
            self.decomposer
                .emit(shell, vertices.data, indices.data, near.data);
            Ok::<_, GpuError>((vertices.region, indices.region, near.region))
        })();
        frame.cpu().end();
        let (vertices, indices, near) = staged?;
        Ok(Emitted {
            counts,
            vertices,
            indices,
            near,
            indirect: None,
        })
    }

    /// The upload of a staged decomposition: none when drawing from the staging ring, else
    /// a copy into the frame's device-local scratch.
    fn upload(&mut self, frame: &mut Frame, staged: Emitted) -> Result<Emitted, GpuError> {
        let Emitted {
            counts,
            mut vertices,
            mut indices,
            near,
            ..
        } = staged;
        if self.upload == UploadMode::Staged && vertices.size > 0 {
            let dst_v = frame.scratch(vertices.size)?;
            let dst_i = frame.scratch(indices.size)?;
            frame.breadcrumb("upload");
            frame.gpu_begin("upload");
            let d = &frame.device.raw;
            // SAFETY: source regions were written by the CPU before submission (made visible
            // by the submit); destinations are this frame's scratch, which no other frame in
            // flight uses; sizes match.
            unsafe {
                for (src, dst) in [(vertices, dst_v), (indices, dst_i)] {
                    d.cmd_copy_buffer(
                        frame.cmd(),
                        src.buffer,
                        dst.buffer,
                        &[vk::BufferCopy {
                            src_offset: src.offset,
                            dst_offset: dst.offset,
                            size: src.size,
                        }],
                    );
                }
            }
            memory_barrier(
                &frame.device,
                frame.cmd(),
                (
                    vk::PipelineStageFlags2::COPY,
                    vk::AccessFlags2::TRANSFER_WRITE,
                ),
                (
                    vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT
                        | vk::PipelineStageFlags2::INDEX_INPUT,
                    vk::AccessFlags2::VERTEX_ATTRIBUTE_READ | vk::AccessFlags2::INDEX_READ,
                ),
            );
            frame.gpu_end();
            vertices = dst_v;
            indices = dst_i;
        }
        Ok(Emitted {
            counts,
            vertices,
            indices,
            near,
            indirect: None,
        })
    }
}

/// Bytes staged for one decomposition.
pub fn staged_bytes(counts: &DecomposeCounts) -> usize {
    counts.vertices() * size_of::<PtVertex>()
        + counts.indices() * 4
        + counts.near_vertices() * size_of::<NearVertex>()
}
