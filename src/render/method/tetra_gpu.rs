//! `tetra-gpu`: the projected tetrahedra with the per-frame decomposition in a compute shader
//! (glsl/decompose.comp) instead of on the CPU, the paper's "future hardware". The shell's vertices and
//! tetrahedra live in static buffers uploaded once; each frame one dispatch projects the
//! vertices and one classifies every tetrahedron and writes its triangles (or its near-plane
//! faces), taking output slots with atomic counters that are also the two indirect draws.
//! No CPU decomposition, no per-frame upload. The triangles are the CPU's (same operations,
//! see the shader); their order is not deterministic.
//!
//! The output buffers are this renderer's, not a frame's: a frame's dispatch waits (barrier)
//! for the previous frame's draws that read them, on the one queue.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::gpu::descriptors::DescriptorSets;
use crate::gpu::frames::Frame;
use crate::gpu::memory::{memory_barrier, Buffer};
use crate::gpu::owned::Owned;
use crate::gpu::staging::Region;
use crate::gpu::{shaders, Device, GpuError};
use crate::layout::{
    DecomposePush, DecomposeTet, DecomposeVertex, NearVertex, PtVertex, DECOMPOSE_COUNTERS,
    DECOMPOSE_SET,
};
use crate::pt::DecomposeCounts;
use crate::render::method::emission::Emitted;
use crate::render::method::tet_table::TetTable;
use crate::render::method::{
    tetra, BuildContext, DrawMethod, MethodBindings, MethodId, PrepareContext, Prepared,
};
use crate::render::FrameView;
use crate::shell::Shell;

const GROUP: u32 = 64;

pub struct GpuDecomposer {
    device: Arc<Device>,
    _set_layout: Owned<vk::DescriptorSetLayout>,
    layout: Owned<vk::PipelineLayout>,
    /// The projection of the vertices, then the classification and emission.
    passes: [Owned<vk::Pipeline>; 2],
    sets: DescriptorSets,
    /// The shell's vertices and tetrahedra, and the vertices' clip positions.
    _inputs: [Buffer; 3],
    pub out_vertices: Buffer,
    pub out_indices: Buffer,
    pub out_near: Buffer,
    /// The counters and indirect draws ([`DECOMPOSE_COUNTERS`] words).
    pub counters: Buffer,
    vertex_count: u32,
    tet_count: u32,
}

fn pipeline(
    device: &Arc<Device>,
    layout: vk::PipelineLayout,
    pass: u32,
    name: &str,
) -> Result<Owned<vk::Pipeline>, GpuError> {
    let module = device.create_shader_module(shaders::DECOMPOSE_COMP, &format!("{name} cs"))?;
    let entries = [vk::SpecializationMapEntry {
        constant_id: crate::layout::spec::id::DECOMPOSE_PASS,
        offset: 0,
        size: 4,
    }];
    let data = pass.to_ne_bytes();
    let spec = vk::SpecializationInfo::default()
        .map_entries(&entries)
        .data(&data);
    let stage = vk::PipelineShaderStageCreateInfo::default()
        .stage(vk::ShaderStageFlags::COMPUTE)
        .module(module.raw())
        .name(c"main")
        .specialization_info(&spec);
    let info = vk::ComputePipelineCreateInfo::default()
        .flags(device.pipeline_capture_flags())
        .stage(stage)
        .layout(layout);
    device.create_compute_pipeline(&info, name)
}

impl GpuDecomposer {
    pub fn new(device: &Arc<Device>, shell: &Shell) -> Result<Self, GpuError> {
        if !device.features.shader_float64 {
            return Err(GpuError::Limit(format!(
                "--mode tetra-gpu evaluates the CPU's f64 predicate and needs shaderFloat64, which {} lacks",
                device.info.name
            )));
        }
        let verts: Vec<DecomposeVertex> = (0..shell.vertices.len() as u32)
            .map(|k| {
                let v = &shell.vertices[k as usize];
                let f = shell.frame_of(k);
                DecomposeVertex {
                    position: v.position.extend(1.0).into(),
                    tex: v.tex.extend(0.0).into(),
                    grad_u_sign: f.grad_u.extend(f.sign).into(),
                    grad_v: f.grad_v.extend(0.0).into(),
                }
            })
            .collect();
        let tets: Vec<DecomposeTet> = shell
            .tetrahedra
            .iter()
            .enumerate()
            .map(|(ti, t)| DecomposeTet {
                vertices: *t,
                meta: [
                    shell.flat.get(ti).copied().unwrap_or(-1.0).to_bits(),
                    shell.tet_id.get(ti).copied().unwrap_or(ti as u32),
                    ti as u32,
                    0,
                ],
            })
            .collect();
        let n = tets.len().max(1) as u64;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let vertices = Buffer::with_data(
            device,
            bytemuck::cast_slice(&verts),
            storage,
            "decompose shell vertices",
        )?;
        let tets_buf = Buffer::with_data(
            device,
            bytemuck::cast_slice(&tets),
            storage,
            "decompose tetrahedra",
        )?;
        let out = |bytes: u64, usage: vk::BufferUsageFlags, name: &str| {
            Buffer::new(
                device,
                bytes.max(16),
                storage | usage,
                MemoryLocation::GpuOnly,
                name,
            )
        };
        let clip = out(
            verts.len() as u64 * 16,
            vk::BufferUsageFlags::empty(),
            "decompose clip positions",
        )?;
        // At most 5 vertices and 12 indices per tetrahedron, or 12 near-path vertices.
        let out_vertices = out(
            n * 5 * std::mem::size_of::<PtVertex>() as u64,
            vk::BufferUsageFlags::VERTEX_BUFFER,
            "decompose PT vertices",
        )?;
        let out_indices = out(
            n * 12 * 4,
            vk::BufferUsageFlags::INDEX_BUFFER,
            "decompose PT indices",
        )?;
        let out_near = out(
            n * 12 * std::mem::size_of::<NearVertex>() as u64,
            vk::BufferUsageFlags::VERTEX_BUFFER,
            "decompose near-path vertices",
        )?;
        let counters = out(
            DECOMPOSE_COUNTERS as u64 * 4,
            vk::BufferUsageFlags::INDIRECT_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            "decompose counters and indirect draws",
        )?;
        let set_layout =
            device.create_descriptor_set_layout(DECOMPOSE_SET, "decompose set layout")?;
        let push = [vk::PushConstantRange {
            stage_flags: vk::ShaderStageFlags::COMPUTE,
            offset: 0,
            size: std::mem::size_of::<DecomposePush>() as u32,
        }];
        let layout = device.create_pipeline_layout(
            &[set_layout.raw()],
            &push,
            "decompose pipeline layout",
        )?;
        let project = pipeline(device, layout.raw(), 0, "decompose: project vertices")?;
        let classify = pipeline(device, layout.raw(), 1, "decompose: classify and emit")?;
        let sets = DescriptorSets::new(
            device,
            &[(&set_layout, DECOMPOSE_SET)],
            &["decompose set"],
            "decompose descriptor pool",
        )?;
        for (b, buf) in [
            &vertices,
            &tets_buf,
            &clip,
            &out_vertices,
            &out_indices,
            &out_near,
            &counters,
        ]
        .iter()
        .enumerate()
        {
            sets.write_buffer(0, b as u32, vk::DescriptorType::STORAGE_BUFFER, buf.raw());
        }
        Ok(Self {
            device: device.clone(),
            _set_layout: set_layout,
            layout,
            passes: [project, classify],
            sets,
            _inputs: [vertices, tets_buf, clip],
            out_vertices,
            out_indices,
            out_near,
            counters,
            vertex_count: verts.len() as u32,
            tet_count: tets.len() as u32,
        })
    }

    /// Records this frame's decomposition (outside rendering, before the draws that read it).
    pub fn record(&self, frame: &mut Frame, view: &FrameView) {
        let d = &self.device;
        let cmd = frame.cmd();
        frame.breadcrumb("decompose");
        frame.gpu_begin("decompose");
        // The previous frame's draws and dispatches are done with these buffers.
        memory_barrier(
            d,
            cmd,
            (
                vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT
                    | vk::PipelineStageFlags2::INDEX_INPUT
                    | vk::PipelineStageFlags2::DRAW_INDIRECT
                    | vk::PipelineStageFlags2::COMPUTE_SHADER,
                vk::AccessFlags2::VERTEX_ATTRIBUTE_READ
                    | vk::AccessFlags2::INDEX_READ
                    | vk::AccessFlags2::INDIRECT_COMMAND_READ
                    | vk::AccessFlags2::SHADER_STORAGE_READ
                    | vk::AccessFlags2::SHADER_STORAGE_WRITE,
            ),
            (
                vk::PipelineStageFlags2::COPY | vk::PipelineStageFlags2::COMPUTE_SHADER,
                vk::AccessFlags2::TRANSFER_WRITE
                    | vk::AccessFlags2::SHADER_STORAGE_READ
                    | vk::AccessFlags2::SHADER_STORAGE_WRITE,
            ),
        );
        // Counters zero, both draws' instance counts 1.
        let mut init = [0u32; DECOMPOSE_COUNTERS];
        init[1] = 1;
        init[6] = 1;
        let push = |count: u32| DecomposePush {
            view_proj: view.view_proj().to_cols_array_2d(),
            near: view.camera.near,
            far: view.camera.far,
            count,
            pad: 0,
        };
        // SAFETY: `cmd` is recording outside rendering; every buffer and pipeline is owned by
        // this renderer, whose drop defers their destruction past the frames that use them.
        unsafe {
            d.raw
                .cmd_update_buffer(cmd, self.counters.raw(), 0, bytemuck::cast_slice(&init));
        }
        memory_barrier(
            d,
            cmd,
            (
                vk::PipelineStageFlags2::COPY,
                vk::AccessFlags2::TRANSFER_WRITE,
            ),
            (
                vk::PipelineStageFlags2::COMPUTE_SHADER,
                vk::AccessFlags2::SHADER_STORAGE_READ | vk::AccessFlags2::SHADER_STORAGE_WRITE,
            ),
        );
        let set = [self.sets.set(0)];
        for (pipeline, count, scope) in [
            (self.passes[0].raw(), self.vertex_count, "project"),
            (self.passes[1].raw(), self.tet_count, "classify"),
        ] {
            let p = push(count);
            frame.gpu_begin(scope);
            // SAFETY: as above; the push constants match the layout's range.
            unsafe {
                d.raw
                    .cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, pipeline);
                d.raw.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::COMPUTE,
                    self.layout.raw(),
                    0,
                    &set,
                    &[],
                );
                d.raw.cmd_push_constants(
                    cmd,
                    self.layout.raw(),
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    bytemuck::bytes_of(&p),
                );
                d.raw.cmd_dispatch(cmd, count.div_ceil(GROUP), 1, 1);
            }
            // The projection before the classification; the emission before the draws.
            memory_barrier(
                d,
                cmd,
                (
                    vk::PipelineStageFlags2::COMPUTE_SHADER,
                    vk::AccessFlags2::SHADER_STORAGE_WRITE,
                ),
                (
                    vk::PipelineStageFlags2::COMPUTE_SHADER
                        | vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT
                        | vk::PipelineStageFlags2::INDEX_INPUT
                        | vk::PipelineStageFlags2::DRAW_INDIRECT,
                    vk::AccessFlags2::SHADER_STORAGE_READ
                        | vk::AccessFlags2::SHADER_STORAGE_WRITE
                        | vk::AccessFlags2::VERTEX_ATTRIBUTE_READ
                        | vk::AccessFlags2::INDEX_READ
                        | vk::AccessFlags2::INDIRECT_COMMAND_READ,
                ),
            );
            frame.gpu_end();
        }
        frame.gpu_end();
    }

    pub fn tetrahedra(&self) -> usize {
        self.tet_count as usize
    }
}

/// The method: the decomposer and the near-plane path's tetrahedron table.
pub struct TetraGpu {
    decomposer: GpuDecomposer,
    table: TetTable,
}

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    let n = ctx.shell.tetrahedra.len().max(1) as u64;
    ctx.device.check_budget(
        TetTable::bytes(ctx.shell.tetrahedra.len())
            + n * (5 * std::mem::size_of::<PtVertex>() as u64 + 12 * 4 + 12 * 16),
        &format!("the GPU decomposition of a shell of {n} tetrahedra"),
    )?;
    Ok(Box::new(TetraGpu {
        decomposer: GpuDecomposer::new(ctx.device, ctx.shell)?,
        table: TetTable::new(ctx.device, ctx.shell, ctx.options.height_clip_inflate())?,
    }))
}

impl DrawMethod for TetraGpu {
    fn id(&self) -> MethodId {
        MethodId::TetraGpu
    }

    fn prepare(
        &mut self,
        ctx: PrepareContext<'_>,
        frame: &mut Frame,
        view: &FrameView,
    ) -> crate::Result<Prepared> {
        let pipelines = tetra::pipelines(ctx.pipelines, ctx.variant)?;
        let g = &self.decomposer;
        g.record(frame, view);
        let emitted = Emitted {
            counts: DecomposeCounts {
                tetrahedra: g.tetrahedra(),
                ..Default::default()
            },
            vertices: Region::whole(&g.out_vertices),
            indices: Region::whole(&g.out_indices),
            near: Region::whole(&g.out_near),
            indirect: Some(g.counters.raw()),
        };
        Ok(Prepared {
            counts: emitted.counts,
            reused: false,
            draws: tetra::draws(&emitted, pipelines),
        })
    }

    fn bindings(&self) -> MethodBindings {
        MethodBindings::tetrahedra(&self.table)
    }
}
