//! The static geometry of the methods the paper's renderer is measured against (tess, pom,
//! prism): built once from the base mesh and the shell, drawn every frame into the core's
//! G-buffer with the method's pipeline and knobs, so that images, depth and timing scopes
//! compare like for like with the ray cast.

use std::sync::Arc;

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::memory::Buffer;
use crate::gpu::pipeline::PipelineDesc;
use crate::gpu::staging::Region;
use crate::gpu::{Device, GpuError};
use crate::layout::BaselinePush;
use crate::pt::DecomposeCounts;
use crate::render::core::pipelines::{InstrumentKey, PipelineRef, RaycastVariant};
use crate::render::method::geometry;
use crate::render::method::{
    BuildContext, Draw, DrawCount, DrawMethod, KnobKind, MethodId, PrepareContext, Prepared, Push,
};
use crate::render::FrameView;
use crate::scene::Mesh;
use crate::shell::Shell;

/// How POM refines the bracket its linear search found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PomRefine {
    /// One secant step between the two bracketing samples (Tatarchuk's choice).
    Secant,
    /// Bisections of the bracket ([`POM_BISECTIONS`] of them).
    Binary,
}

/// The most linear steps pom takes: one step per texel along the diagonal of the largest
/// map the loader accepts (`MAX_MAP_SIDE` 16384, diagonal ≈ 23,170 texels), rounded up to a
/// power of two. A finer step is shorter than a texel, where the bilinear map adds nothing,
/// and the count stays far from the shader's i32 limit.
pub const POM_MAX_STEPS: u32 = 32_768;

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
    /// The knob of `kind` in words ("8 px/edge", "8–32 steps"); None for the methods that
    /// take the frame's sampling rule.
    pub fn describe(&self, kind: KnobKind) -> Option<String> {
        match kind {
            KnobKind::PxPerEdge => Some(format!("{} px/edge", self.px_per_edge)),
            KnobKind::PomSteps => Some(match self.pom_refine {
                PomRefine::Secant => format!("{}–{} steps", self.pom_min, self.pom_max),
                PomRefine::Binary => format!(
                    "{}–{} steps, {POM_BISECTIONS} bisections",
                    self.pom_min, self.pom_max
                ),
            }),
            KnobKind::Samples | KnobKind::None => None,
        }
    }
}

/// One baseline's static geometry and knobs.
pub struct StaticGeometry {
    pub settings: BaselineSettings,
    vertices: Buffer,
    indices: Buffer,
    index_count: u32,
    /// The device's largest tessellation level.
    max_level: f32,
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
fn patches_per_draw(device: &Device, tessellated: bool) -> u32 {
    if !tessellated || device.info.device_type != "cpu" {
        return u32::MAX / 3;
    }
    let level = device.limits.max_tessellation_generation_level.max(1);
    (65_535 / triangle_domain_vertices(level)).max(1)
}

/// A baseline method (tess, pom, prism): its static geometry drawn with one pipeline, whose
/// stages its own file describes.
pub struct Baseline {
    id: MethodId,
    geometry: StaticGeometry,
    describe: for<'a> fn(&'a str) -> PipelineDesc<'a>,
    /// What of the frame's ray-cast specialisation the stages read (a variant they ignore
    /// would rebuild the pipeline for nothing).
    variant: fn(RaycastVariant) -> RaycastVariant,
}

impl Baseline {
    /// `method`'s geometry from the build context (its base mesh, shell and knobs).
    pub fn build(
        ctx: &BuildContext,
        method: MethodId,
        vertices: Vertices,
        tessellated: bool,
        describe: for<'a> fn(&'a str) -> PipelineDesc<'a>,
        variant: fn(RaycastVariant) -> RaycastVariant,
    ) -> crate::Result<Box<dyn DrawMethod>> {
        let geometry = StaticGeometry::new(
            ctx.device,
            method.name(),
            vertices,
            tessellated,
            ctx.options.settings,
            ctx.mesh(method)?,
            ctx.shell,
        )?;
        Ok(Box::new(Self {
            id: method,
            geometry,
            describe,
            variant,
        }))
    }
}

impl DrawMethod for Baseline {
    fn id(&self) -> MethodId {
        self.id
    }

    fn prepare(
        &mut self,
        ctx: PrepareContext<'_>,
        _frame: &mut Frame,
        _view: &FrameView,
    ) -> crate::Result<Prepared> {
        let describe = self.describe;
        let pipeline = ctx
            .pipelines
            .get(self.id.name(), (self.variant)(ctx.variant), |name| {
                let mut d = describe(name);
                d.push_constant_bytes = std::mem::size_of::<BaselinePush>() as u32;
                d
            })?;
        Ok(self.geometry.prepared(pipeline))
    }

    fn set_settings(&mut self, settings: BaselineSettings) {
        self.geometry.settings = settings;
    }
}

/// What a baseline's vertex buffer holds.
pub enum Vertices {
    /// The base mesh (tess, pom: `geometry::base_mesh`).
    BaseMesh,
    /// Each prism's eight boundary faces (prism: `geometry::prisms`).
    Prisms,
}

impl StaticGeometry {
    /// `name` labels the buffers; `tessellated`: drawn as patches by the tessellator.
    pub fn new(
        device: &Arc<Device>,
        name: &str,
        vertices: Vertices,
        tessellated: bool,
        settings: BaselineSettings,
        mesh: &Mesh,
        shell: &Shell,
    ) -> Result<Self, GpuError> {
        // The count of incomplete prisms is geometry's test's; nothing here reads it.
        let (vertex_bytes, indices) = match vertices {
            Vertices::BaseMesh => {
                let (v, i) = geometry::base_mesh(mesh, shell);
                (bytemuck::cast_slice(&v).to_vec(), i)
            }
            Vertices::Prisms => {
                let (v, i, _incomplete) = geometry::prisms(mesh, shell);
                (bytemuck::cast_slice(&v).to_vec(), i)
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
            settings,
            vertices,
            indices: indices_buf,
            index_count: indices.len() as u32,
            max_level: device.limits.max_tessellation_generation_level.max(1) as f32,
            patches_per_draw: patches_per_draw(device, tessellated),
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

    /// This frame's draw with `pipeline` (none for an empty mesh), and its counts.
    pub fn prepared(&self, pipeline: PipelineRef) -> Prepared {
        let draws = (self.index_count > 0)
            .then(|| Draw {
                pipeline,
                vertices: Region::whole(&self.vertices),
                indices: Some(Region::whole(&self.indices)),
                count: DrawCount::Indexed {
                    count: self.index_count,
                    chunk: 3 * self.patches_per_draw,
                },
                push: Some(Push::Baseline(self.push())),
            })
            .into_iter()
            .collect();
        Prepared {
            counts: DecomposeCounts {
                triangles: self.primitives(),
                ..Default::default()
            },
            reused: false,
            draws,
        }
    }
}

/// The variant a baseline that reads only the bump and termination switches is built for:
/// the rest is normalised away, so that an N sweep does not rebuild it.
pub fn shading_only(variant: RaycastVariant) -> RaycastVariant {
    RaycastVariant {
        samples: 0,
        max_step_1024: 0,
        max_samples: 0,
        early_out: false,
        exact: false,
        smooth: false,
        handover: false,
        instrument: InstrumentKey::default(),
        ..variant
    }
}
