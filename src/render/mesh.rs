//! The plain base mesh, Phong lit: the cost floor every displacement renderer is compared to.

use std::sync::Arc;

use ash::vk;

use crate::gpu::frames::{Frame, FrameRing};
use crate::gpu::memory::Buffer;
use crate::gpu::pipeline::{Pipeline, PipelineDesc};
use crate::gpu::shaders;
use crate::gpu::target::OffscreenTarget;
use crate::gpu::Device;
use crate::layout::MeshVertex;
use crate::render::{FrameView, Renderer};
use crate::scene::Mesh;

pub struct MeshRenderer {
    device: Arc<Device>,
    pipeline: Pipeline,
    vertices: Buffer,
    indices: Buffer,
    index_count: u32,
}

impl MeshRenderer {
    pub fn new(device: &Arc<Device>, ring: &FrameRing, mesh: &Mesh) -> crate::Result<Self> {
        let mut desc = PipelineDesc::new("plain mesh", shaders::MESH_VERT, shaders::MESH_FRAG)
            .vertices::<MeshVertex>();
        desc.set_layouts = vec![ring.frame_set_layout()];
        let pipeline = Pipeline::new(device, &desc)?;

        let verts: Vec<MeshVertex> = (0..mesh.vertex_count())
            .map(|i| MeshVertex {
                position: mesh.positions[i].into(),
                normal: mesh.normals[i].into(),
                uv: mesh.uvs.get(i).copied().unwrap_or_default().into(),
            })
            .collect();
        let idx: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
        // Written once at load: host-visible memory is device-local on UMA devices (lavapipe)
        // and a static mesh is read once per frame, so no staging copy is worth it here.
        let vertices = Buffer::with_data(
            device,
            bytemuck::cast_slice(&verts),
            vk::BufferUsageFlags::VERTEX_BUFFER,
            "plain mesh vertices",
        )?;
        let indices = Buffer::with_data(
            device,
            bytemuck::cast_slice(&idx),
            vk::BufferUsageFlags::INDEX_BUFFER,
            "plain mesh indices",
        )?;
        Ok(Self {
            device: device.clone(),
            pipeline,
            vertices,
            indices,
            index_count: idx.len() as u32,
        })
    }
}

impl Renderer for MeshRenderer {
    fn name(&self) -> &'static str {
        "mesh"
    }

    fn prepare(&mut self, _frame: &mut Frame, _view: &FrameView) -> crate::Result<()> {
        Ok(())
    }

    fn record(&mut self, frame: &mut Frame, target: &OffscreenTarget, _view: &FrameView) {
        let cmd = frame.cmd();
        frame.breadcrumb("draw");
        target.begin_rendering(cmd);
        let d = &self.device.raw;
        frame.pass_begin("draw");
        // SAFETY: `cmd` is inside the target's rendering; the buffers and pipeline are owned
        // by this renderer, and dropping it defers their destruction past this frame.
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline.raw());
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.pipeline.layout(),
                0,
                &[frame.frame_set()],
                &[],
            );
            d.cmd_bind_vertex_buffers(cmd, 0, &[self.vertices.raw()], &[0]);
            d.cmd_bind_index_buffer(cmd, self.indices.raw(), 0, vk::IndexType::UINT32);
            d.cmd_draw_indexed(cmd, self.index_count, 1, 0, 0, 0);
        }
        frame.pass_end();
        target.end_rendering(cmd);
    }
}
