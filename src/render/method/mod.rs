//! The draw methods, one file each, and the one table that names them ([`METHODS`]).
//!
//! A method draws the shell into the renderer core's G-buffer (`render::core`); the core
//! owns what every method shares (G-buffer and resolve, textures and descriptor sets, the
//! ray-cast pipeline cache, instruments, wireframe, driver switches) and holds exactly one
//! method behind [`DrawMethod`]. Each frame the core asks the method to [`DrawMethod::prepare`]
//! (CPU work, transfers, pipeline variants) and records the [`Prepared`] draws it returns
//! inside its G-buffer pass. A method builds only what it uses and sees no other method.
//!
//! Adding a method is one file here plus one row of [`METHODS`] (`table.rs`): the CLI
//! (`--mode`, `--modes`), the bench, the perf tables and the plots read the table.
//!
//! Parts shared by several methods: `emission` and `retained` (the CPU decomposition and its
//! reuse, for `tetra`), `tet_table` (the per-tetrahedron table of the near-plane paths),
//! `static_geometry` and `geometry` (the static buffers of tess, pom and prism).

pub mod ceiling;
mod draw;
pub mod emission;
pub mod geometry;
pub mod pom;
pub mod prism;
pub mod retained;
pub mod slab;
pub mod static_geometry;
mod table;
pub mod tess;
pub mod tet_faces;
pub mod tet_table;
pub mod tetra;
pub mod tetra_gpu;
pub mod traverse;

use std::sync::Arc;

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::Device;
use crate::render::core::pipelines::{RaycastPipelines, RaycastVariant};
use crate::render::core::RenderOptions;
use crate::render::FrameView;
use crate::scene::Mesh;
use crate::shell::Shell;

pub use draw::{Draw, DrawCount, Draws, Prepared, Push, MAX_DRAWS};
pub use emission::UploadMode;
pub use static_geometry::{BaselineSettings, PomRefine, POM_BISECTIONS, POM_MAX_STEPS};
pub use table::{
    dedup_in_order, Build, KnobKind, Marker, MethodId, MethodInfo, ModeChoice, Opt, PlotStyle,
    METHODS,
};

/// What a method is built from: the shell and the scene's base mesh, the options, and the
/// device. Only the core makes one.
pub struct BuildContext<'a> {
    pub device: &'a Arc<Device>,
    pub shell: &'a Shell,
    /// The base mesh (tess, pom and prism draw from it); None for a renderer made from a
    /// shell alone.
    pub mesh: Option<&'a Mesh>,
    pub options: &'a RenderOptions,
    pub frames_in_flight: usize,
    /// The height map's width in texels (the ceiling's segment length).
    pub map_width: u32,
}

impl BuildContext<'_> {
    /// The base mesh, or the error a method that needs it gives without one.
    pub fn mesh(&self, method: MethodId) -> Result<&Mesh, crate::gpu::GpuError> {
        self.mesh.ok_or_else(|| {
            crate::gpu::GpuError::Limit(format!(
                "--mode {method} draws from the scene's base mesh, which a renderer built from \
                 a shell alone does not have"
            ))
        })
    }
}

/// What a method may use while it prepares a frame.
pub struct PrepareContext<'a> {
    pub shell: &'a Shell,
    pub pipelines: &'a mut RaycastPipelines,
    /// The ray-cast specialisation the frame's view, the shell and the instruments ask for.
    pub variant: RaycastVariant,
}

/// The texel-buffer views a method binds into the core's ray-cast set (None: the core's
/// placeholder).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MethodBindings {
    /// The per-tetrahedron table of the near-plane paths (set 2, binding 0).
    pub tetrahedra: Option<vk::BufferView>,
    /// The traversal's face adjacency (set 2, binding 4).
    pub neighbours: Option<vk::BufferView>,
}

impl MethodBindings {
    /// The bindings of a method whose only table is the tetrahedron table.
    pub fn tetrahedra(table: &tet_table::TetTable) -> Self {
        Self {
            tetrahedra: Some(table.view()),
            neighbours: None,
        }
    }
}

/// One way of drawing the shell into the core's G-buffer.
pub trait DrawMethod: Send {
    fn id(&self) -> MethodId;
    /// This frame's CPU work and transfers, recorded before the G-buffer pass, and the draws
    /// of that pass.
    fn prepare(
        &mut self,
        ctx: PrepareContext<'_>,
        frame: &mut Frame,
        view: &FrameView,
    ) -> crate::Result<Prepared>;
    /// Records `prepared` inside the G-buffer pass.
    fn record(
        &self,
        prepared: &Prepared,
        device: &Device,
        cmd: vk::CommandBuffer,
        sets: &[vk::DescriptorSet; 3],
    ) {
        for draw in prepared.draws.iter() {
            draw.record(device, cmd, sets);
        }
    }
    /// The method's buffers in the ray-cast set, bound by the core while no frame runs.
    fn bindings(&self) -> MethodBindings {
        MethodBindings::default()
    }
    /// How the CPU's triangles reach the GPU (methods that stage per frame).
    fn set_upload(&mut self, _upload: UploadMode) {}
    /// The baselines' knobs, from the next frame on.
    fn set_settings(&mut self, _settings: BaselineSettings) {}
}
