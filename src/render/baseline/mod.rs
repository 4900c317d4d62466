//! The methods the paper's renderer is measured against, drawn into the same G-buffer and
//! shaded by the same resolve as the tetrahedral renderer (so images, depth and timing scopes
//! compare like for like): hardware tessellation of the base mesh (`tess`), parallax
//! occlusion mapping on it (`pom`, Tatarchuk 2006) and the paper's own §3 prism renderer
//! (`prism`). `TetraRenderer` owns one of them in place of its projected tetrahedra and
//! builds its pipelines (`tetra::pipelines`).

pub mod geometry;

use std::sync::Arc;

use ash::vk;

use crate::gpu::memory::Buffer;
use crate::gpu::{Device, GpuError};
use crate::layout::BaselinePush;
use crate::scene::Mesh;
use crate::shell::Shell;

/// How a displaced mesh is drawn: the paper's method or one of the baselines.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Projected tetrahedra with the per-pixel ray cast (the paper's §4).
    Tetra,
    /// Hardware tessellation, vertices displaced along the interpolated normal.
    Tess,
    /// Parallax occlusion mapping on the shell's top (no silhouettes).
    Pom,
    /// The paper's §3: each prism's eight boundary triangles, flat faces assumed.
    Prism,
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Tetra => "tetra",
            Method::Tess => "tess",
            Method::Pom => "pom",
            Method::Prism => "prism",
        }
    }
}

/// How POM refines the bracket its linear search found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PomRefine {
    /// One secant step between the two bracketing samples (Tatarchuk's choice).
    Secant,
    /// Bisections of the bracket ([`POM_BISECTIONS`] of them).
    Binary,
}

/// Bisections of `--pom-refine binary`: the bracket shrinks to 1/256 of a step, below the
/// texel at every step count the bench sweeps.
pub const POM_BISECTIONS: i32 = 8;

/// The baselines' quality knobs (each one's own: tess pixels per edge, pom steps; prism
/// takes the frame's N like the tetrahedral renderer).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BaselineSettings {
    /// tess: target projected length of a generated edge, pixels.
    pub px_per_edge: f32,
    /// pom: linear steps at normal and at grazing incidence.
    pub pom_min: u32,
    pub pom_max: u32,
    pub pom_refine: PomRefine,
}

impl Default for BaselineSettings {
    fn default() -> Self {
        Self {
            px_per_edge: 8.0,
            pom_min: 8,
            pom_max: 32,
            pom_refine: PomRefine::Secant,
        }
    }
}

impl BaselineSettings {
    /// The knob `method` reads, in words ("8 px/edge", "8–32 steps"); None for the methods
    /// that take the frame's sampling rule (tetra, prism).
    pub fn describe(&self, method: Method) -> Option<String> {
        match method {
            Method::Tess => Some(format!("{} px/edge", self.px_per_edge)),
            Method::Pom => Some(format!("{}–{} steps", self.pom_min, self.pom_max)),
            Method::Tetra | Method::Prism => None,
        }
    }
}

/// One baseline's static geometry and settings.
pub struct Baseline {
    pub method: Method,
    pub settings: BaselineSettings,
    vertices: Buffer,
    indices: Buffer,
    index_count: u32,
    /// The device's largest tessellation level.
    max_level: f32,
    /// Prisms whose tetrahedra were incomplete (their faces drawn as found).
    pub incomplete_prisms: usize,
    /// Triangles or patches per draw call (see [`patches_per_draw`]).
    patches_per_draw: u32,
}

/// Vertices the tessellator makes of a triangle at level n on every edge (equal spacing,
/// n rounded up to even): n/2 concentric rings of 6·k vertices around the centre.
fn triangle_domain_vertices(level: u32) -> u32 {
    let half = level.div_ceil(2);
    1 + 3 * half * (half + 1)
}

/// How many tessellated patches one draw may hold. On a CPU device (lavapipe, Mesa 22.3)
/// a draw whose tessellation makes more than 65 535 vertices loses the rest silently
/// (measured: the 32-patch test plane at level 64, 3 169 vertices a patch, lost 44 % of its
/// pixels in one draw and none in draws of 16 patches; the limit matches the draw module's
/// 16-bit vertex indices). There each draw holds at most what the largest level keeps under
/// it; elsewhere one draw holds all.
fn patches_per_draw(device: &Device, method: Method) -> u32 {
    if method != Method::Tess || device.info.device_type != "cpu" {
        return u32::MAX / 3;
    }
    let level = device.limits.max_tessellation_generation_level.max(1);
    (65_535 / triangle_domain_vertices(level)).max(1)
}

impl Baseline {
    pub fn new(
        device: &Arc<Device>,
        method: Method,
        settings: BaselineSettings,
        mesh: &Mesh,
        shell: &Shell,
    ) -> Result<Self, GpuError> {
        let name = method.name();
        let (vertex_bytes, indices, incomplete) = match method {
            Method::Tetra => {
                return Err(GpuError::Limit(
                    "the tetrahedral renderer is not a baseline".into(),
                ))
            }
            Method::Tess | Method::Pom => {
                if method == Method::Tess && !device.features.tessellation_shader {
                    return Err(GpuError::Limit(
                        "--mode tess: the device has no tessellation shaders".into(),
                    ));
                }
                let (v, i) = geometry::base_mesh(mesh, shell);
                (bytemuck::cast_slice(&v).to_vec(), i, 0)
            }
            Method::Prism => {
                let (v, i, incomplete) = geometry::prisms(mesh, shell);
                (bytemuck::cast_slice(&v).to_vec(), i, incomplete)
            }
        };
        // Written once at load and read every frame: host-visible memory is device-local on
        // UMA devices (lavapipe); a staging copy buys nothing for static geometry there.
        let vertices = Buffer::with_data(
            device,
            &vertex_bytes,
            vk::BufferUsageFlags::VERTEX_BUFFER,
            &format!("{name} vertices"),
        )?;
        let indices_buf = Buffer::with_data(
            device,
            bytemuck::cast_slice(&indices),
            vk::BufferUsageFlags::INDEX_BUFFER,
            &format!("{name} indices"),
        )?;
        Ok(Self {
            method,
            settings,
            vertices,
            indices: indices_buf,
            index_count: indices.len() as u32,
            max_level: device.limits.max_tessellation_generation_level.max(1) as f32,
            incomplete_prisms: incomplete,
            patches_per_draw: patches_per_draw(device, method),
        })
    }

    /// Triangles (patches for tess) drawn per frame.
    pub fn primitives(&self) -> usize {
        self.index_count as usize / 3
    }

    pub fn push(&self) -> BaselinePush {
        let s = &self.settings;
        BaselinePush {
            px_per_edge: s.px_per_edge.max(1e-3),
            max_level: self.max_level,
            pom_min: s.pom_min.max(1) as i32,
            pom_max: s.pom_max.max(s.pom_min).max(1) as i32,
            pom_refine: match s.pom_refine {
                PomRefine::Secant => 0,
                PomRefine::Binary => POM_BISECTIONS,
            },
        }
    }

    /// Records the draw inside the G-buffer pass with `pipeline` and the bound `sets`.
    pub fn record(
        &self,
        device: &Device,
        cmd: vk::CommandBuffer,
        pipeline: (vk::Pipeline, vk::PipelineLayout),
        sets: &[vk::DescriptorSet],
    ) {
        if self.index_count == 0 {
            return;
        }
        let d = &device.raw;
        let push = self.push();
        // SAFETY: inside the G-buffer rendering; the buffers are this baseline's (the renderer
        // defers their destruction past the frames that use them), the pipeline its cache's.
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline.0);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                pipeline.1,
                0,
                sets,
                &[],
            );
            d.cmd_push_constants(
                cmd,
                pipeline.1,
                vk::ShaderStageFlags::ALL_GRAPHICS,
                0,
                bytemuck::bytes_of(&push),
            );
            d.cmd_bind_vertex_buffers(cmd, 0, &[self.vertices.raw()], &[0]);
            d.cmd_bind_index_buffer(cmd, self.indices.raw(), 0, vk::IndexType::UINT32);
            let chunk = 3 * self.patches_per_draw;
            let mut first = 0;
            while first < self.index_count {
                let count = chunk.min(self.index_count - first);
                d.cmd_draw_indexed(cmd, count, 1, first, 0, 0);
                first += count;
            }
        }
    }
}
