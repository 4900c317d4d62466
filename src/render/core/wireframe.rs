//! The wireframe overlay: every tetrahedron edge drawn over the resolved image without depth,
//! as the paper's figures show the tetrahedral mesh.

use std::sync::Arc;

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::memory::Buffer;
use crate::gpu::pipeline::{Pipeline, PipelineDesc};
use crate::gpu::{shaders, Device, GpuError};
use crate::layout::WireVertex;
use crate::shell::Shell;

pub struct Wireframe {
    device: Arc<Device>,
    pipeline: Pipeline,
    vertices: Buffer,
    edges: Buffer,
    index_count: u32,
}

impl Wireframe {
    pub fn new(
        device: &Arc<Device>,
        shell: &Shell,
        frame_layout: vk::DescriptorSetLayout,
    ) -> Result<Self, GpuError> {
        let mut desc = PipelineDesc::new("tetra wireframe", shaders::WIRE_VERT, shaders::WIRE_FRAG)
            .vertices::<WireVertex>();
        desc.set_layouts = vec![frame_layout];
        desc.topology = vk::PrimitiveTopology::LINE_LIST;
        desc.depth_test = false;
        desc.depth_write = false;
        let pipeline = Pipeline::new(device, &desc)?;
        let edges = shell.edges();
        let positions: Vec<WireVertex> = shell
            .vertices
            .iter()
            .map(|v| WireVertex {
                position: v.position.into(),
            })
            .collect();
        let vertices = Buffer::with_data(
            device,
            bytemuck::cast_slice(&positions),
            vk::BufferUsageFlags::VERTEX_BUFFER,
            "wireframe vertices",
        )?;
        let index_buffer = Buffer::with_data(
            device,
            bytemuck::cast_slice(&edges),
            vk::BufferUsageFlags::INDEX_BUFFER,
            "wireframe edges",
        )?;
        Ok(Self {
            device: device.clone(),
            pipeline,
            vertices,
            edges: index_buffer,
            index_count: edges.len() as u32 * 2,
        })
    }

    /// Draws the edges inside the target's open rendering.
    pub fn record(&self, frame: &mut Frame) {
        let cmd = frame.cmd();
        frame.gpu_begin("wireframe");
        let d = &self.device.raw;
        // SAFETY: inside an open rendering with one colour attachment; static buffers owned
        // here (destruction deferred past this frame).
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
            d.cmd_bind_index_buffer(cmd, self.edges.raw(), 0, vk::IndexType::UINT32);
            d.cmd_draw_indexed(cmd, self.index_count, 1, 0, 0, 0);
        }
        frame.gpu_end();
    }
}
