//! The draw methods, one file each, and the one table that names them ([`METHODS`]).
//!
//! A method draws the shell into the renderer core's G-buffer (`render::core`); the core
//! owns what every method shares (G-buffer and resolve, textures and descriptor sets, the
//! ray-cast pipeline cache, instruments, wireframe, driver switches) and holds exactly one
//! method behind [`DrawMethod`]. Each frame the core asks the method to [`DrawMethod::prepare`]
//! (CPU work, transfers, pipeline variants) and records the [`Prepared`] draws it returns
//! inside its G-buffer pass. A method builds only what it uses and sees no other method.
//!
//! Adding a method is one file here plus one row of [`METHODS`]: the CLI (`--mode`,
//! `--modes`), the bench, the perf tables and the plots read the table.
//!
//! Parts shared by several methods: `emission` and `retained` (the CPU decomposition and its
//! reuse, for `tetra`), `tet_table` (the per-tetrahedron table of the near-plane paths),
//! `static_geometry` and `geometry` (the static buffers of tess, pom and prism).

pub mod ceiling;
pub mod emission;
pub mod geometry;
pub mod pom;
pub mod prism;
pub mod retained;
pub mod static_geometry;
pub mod tess;
pub mod tet_faces;
pub mod tet_table;
pub mod tetra;
pub mod tetra_gpu;
pub mod traverse;

use std::sync::Arc;

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::staging::Region;
use crate::gpu::Device;
use crate::layout::BaselinePush;
use crate::pt::DecomposeCounts;
use crate::render::core::pipelines::{PipelineRef, RaycastPipelines, RaycastVariant};
use crate::render::core::RenderOptions;
use crate::render::FrameView;
use crate::scene::Mesh;
use crate::shell::Shell;

pub use emission::UploadMode;
pub use static_geometry::{BaselineSettings, PomRefine, POM_BISECTIONS, POM_MAX_STEPS};

/// Every draw method, by the name it has on every command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MethodId {
    Tetra,
    TetraGpu,
    Traverse,
    Tess,
    Pom,
    Prism,
    Ceiling,
    TetFaces,
    Mesh,
}

/// A method's own quality knob: what the bench sweeps for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KnobKind {
    /// The frame's ray sampling: N, auto or exact (`--samples`).
    Samples,
    /// tess: target projected length of a generated edge (`--px-per-edge`).
    PxPerEdge,
    /// pom: linear steps (`--pom-min`/`--pom-max`; the bench sweeps `--pom-steps`).
    PomSteps,
    /// No knob (the plain mesh).
    None,
}

/// An option that only some methods read. A command given one that its method ignores
/// exits 2 and names both (`MethodInfo::check`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Opt {
    Upload,
    Reuse,
    Order,
    FrustumCull,
    KeepEmpty,
    Wireframe,
    Heatmap,
    Handover,
    Samples,
    PxPerEdge,
    PomSteps,
    PomRefine,
}

impl Opt {
    /// The flag that sets it (as `render` spells it).
    pub fn flag(self) -> &'static str {
        match self {
            Opt::Upload => "--upload",
            Opt::Reuse => "--reuse",
            Opt::Order => "--order",
            Opt::FrustumCull => "--no-frustum-cull",
            Opt::KeepEmpty => "--keep-empty",
            Opt::Wireframe => "--wireframe",
            Opt::Heatmap => "--heatmap",
            Opt::Handover => "--handover",
            Opt::Samples => "--samples",
            Opt::PxPerEdge => "--px-per-edge",
            Opt::PomSteps => "--pom-min/--pom-max",
            Opt::PomRefine => "--pom-refine",
        }
    }
}

/// Marker of a method's points in the bench plots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
    Diamond,
}

/// How a method is drawn in the plots: a palette index and a marker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlotStyle {
    pub palette: usize,
    pub marker: Marker,
}

/// What builds a method's part of the renderer.
pub type Build = fn(&BuildContext) -> crate::Result<Box<dyn DrawMethod>>;

/// One row of the table.
pub struct MethodInfo {
    pub id: MethodId,
    /// The one spelling on every command.
    pub name: &'static str,
    pub summary: &'static str,
    pub knob: KnobKind,
    /// The options it reads besides its knob's.
    pub accepts: &'static [Opt],
    /// It casts the tetrahedral ray (so it has the ray cast's instruments and a ceiling
    /// of the same shader).
    pub ray_cast: bool,
    /// Its shell keeps the tetrahedra that cannot hold a hit (prism casts through whole
    /// prisms).
    pub keeps_empty: bool,
    /// It draws the scene (the ceiling draws a synthetic layer: a cost, with no error to
    /// measure against the references; the bench's `all` leaves it out).
    pub renders_scene: bool,
    /// None: not drawn by the renderer core (the plain mesh has a renderer of its own).
    pub build: Option<Build>,
    pub plot: PlotStyle,
}

const RAY_CAST_OPTS: &[Opt] = &[Opt::Samples, Opt::Handover, Opt::Wireframe, Opt::KeepEmpty];

/// The methods. The order is the order of the tables and of `--modes all`.
pub const METHODS: &[MethodInfo] = &[
    MethodInfo {
        id: MethodId::Tetra,
        name: "tetra",
        summary: "projected tetrahedra decomposed on the CPU every frame (the paper's §4)",
        knob: KnobKind::Samples,
        accepts: &[
            Opt::Samples,
            Opt::Handover,
            Opt::Wireframe,
            Opt::KeepEmpty,
            Opt::Upload,
            Opt::Reuse,
            Opt::Order,
            Opt::FrustumCull,
            Opt::Heatmap,
        ],
        ray_cast: true,
        keeps_empty: false,
        renders_scene: true,
        build: Some(tetra::build),
        plot: PlotStyle {
            palette: 0,
            marker: Marker::Circle,
        },
    },
    MethodInfo {
        id: MethodId::TetraGpu,
        name: "tetra-gpu",
        summary: "projected tetrahedra decomposed in a compute shader, drawn indirectly",
        knob: KnobKind::Samples,
        accepts: &[
            Opt::Samples,
            Opt::Handover,
            Opt::Wireframe,
            Opt::KeepEmpty,
            Opt::Heatmap,
        ],
        ray_cast: true,
        keeps_empty: false,
        renders_scene: true,
        build: Some(tetra_gpu::build),
        plot: PlotStyle {
            palette: 4,
            marker: Marker::Circle,
        },
    },
    MethodInfo {
        id: MethodId::Traverse,
        name: "traverse",
        summary: "the shell's tetrahedra walked per pixel from its boundary faces",
        knob: KnobKind::Samples,
        accepts: &[
            Opt::Samples,
            Opt::Handover,
            Opt::Wireframe,
            Opt::KeepEmpty,
            Opt::Heatmap,
        ],
        ray_cast: true,
        keeps_empty: false,
        renders_scene: true,
        build: Some(traverse::build),
        plot: PlotStyle {
            palette: 5,
            marker: Marker::Diamond,
        },
    },
    MethodInfo {
        id: MethodId::Tess,
        name: "tess",
        summary: "hardware tessellation of the base mesh, displaced along the normals",
        knob: KnobKind::PxPerEdge,
        accepts: &[Opt::PxPerEdge, Opt::Wireframe],
        ray_cast: false,
        keeps_empty: false,
        renders_scene: true,
        build: Some(tess::build),
        plot: PlotStyle {
            palette: 1,
            marker: Marker::Triangle,
        },
    },
    MethodInfo {
        id: MethodId::Pom,
        name: "pom",
        summary: "parallax occlusion mapping on the shell's top (no silhouettes)",
        knob: KnobKind::PomSteps,
        accepts: &[Opt::PomSteps, Opt::PomRefine, Opt::Wireframe],
        ray_cast: false,
        keeps_empty: false,
        renders_scene: true,
        build: Some(pom::build),
        plot: PlotStyle {
            palette: 2,
            marker: Marker::Square,
        },
    },
    MethodInfo {
        id: MethodId::Prism,
        name: "prism",
        summary: "the paper's §3: each prism's eight boundary faces, flat faces assumed",
        knob: KnobKind::Samples,
        accepts: &[Opt::Samples, Opt::Handover, Opt::Wireframe],
        ray_cast: false,
        keeps_empty: true,
        renders_scene: true,
        build: Some(prism::build),
        plot: PlotStyle {
            palette: 3,
            marker: Marker::Cross,
        },
    },
    MethodInfo {
        id: MethodId::Ceiling,
        name: "ceiling",
        summary: "ceiling: one full-screen layer of the same ray cast, one fragment a pixel",
        knob: KnobKind::Samples,
        accepts: RAY_CAST_OPTS,
        ray_cast: true,
        keeps_empty: false,
        renders_scene: false,
        build: Some(ceiling::build),
        plot: PlotStyle {
            palette: 6,
            marker: Marker::Diamond,
        },
    },
    MethodInfo {
        id: MethodId::TetFaces,
        name: "tet-faces",
        summary: "every tetrahedron's faces, clipped per fragment; no per-frame work",
        knob: KnobKind::Samples,
        accepts: &[
            Opt::Samples,
            Opt::Handover,
            Opt::Wireframe,
            Opt::KeepEmpty,
            Opt::Heatmap,
        ],
        ray_cast: true,
        keeps_empty: false,
        renders_scene: true,
        build: Some(tet_faces::build),
        plot: PlotStyle {
            palette: 8,
            marker: Marker::Triangle,
        },
    },
    MethodInfo {
        id: MethodId::Mesh,
        name: "mesh",
        summary: "the plain base mesh, Phong lit (no displacement)",
        knob: KnobKind::None,
        accepts: &[],
        ray_cast: false,
        keeps_empty: false,
        renders_scene: true,
        build: None,
        plot: PlotStyle {
            palette: 7,
            marker: Marker::Square,
        },
    },
];

impl MethodId {
    /// Its row of [`METHODS`].
    pub fn info(self) -> &'static MethodInfo {
        METHODS
            .iter()
            .find(|m| m.id == self)
            .expect("every method has a row")
    }

    pub fn name(self) -> &'static str {
        self.info().name
    }

    /// The method spelled `name` on the command line.
    pub fn parse(name: &str) -> Result<Self, String> {
        METHODS
            .iter()
            .find(|m| m.name == name)
            .map(|m| m.id)
            .ok_or_else(|| {
                let names: Vec<&str> = METHODS.iter().map(|m| m.name).collect();
                format!("unknown method {name:?}: one of {}", names.join(", "))
            })
    }

    /// Every method's name, in table order.
    pub fn names() -> Vec<&'static str> {
        METHODS.iter().map(|m| m.name).collect()
    }
}

impl MethodInfo {
    /// Whether it reads `opt` (its knob's options included).
    pub fn accepts(&self, opt: Opt) -> bool {
        self.accepts.contains(&opt)
    }

    /// The first of `given` (options the user set) that this method ignores, as the message
    /// a command exits 2 with: both flags named.
    pub fn check(&self, given: &[Opt]) -> Result<(), String> {
        match given.iter().find(|o| !self.accepts(**o)) {
            None => Ok(()),
            Some(o) => Err(format!(
                "{} has no effect with --mode {}: it is read only by {}",
                o.flag(),
                self.name,
                readers(*o)
            )),
        }
    }
}

/// The methods that read `opt`, in words.
fn readers(opt: Opt) -> String {
    let names: Vec<&str> = METHODS
        .iter()
        .filter(|m| m.accepts(opt))
        .map(|m| m.name)
        .collect();
    if names.is_empty() {
        "no method".into()
    } else {
        names.join(", ")
    }
}

impl std::fmt::Display for MethodId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl serde::Serialize for MethodId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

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
    /// The baselines' knobs (`layout::BaselinePush`), pushed to every graphics stage.
    pub push: Option<BaselinePush>,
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
                    bytemuck::bytes_of(push),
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
#[derive(Clone, Debug, Default)]
pub struct Prepared {
    pub counts: DecomposeCounts,
    /// The frame draws a decomposition kept from an earlier frame (no decomposition, no
    /// upload).
    pub reused: bool,
    pub draws: Vec<Draw>,
}

/// The buffers a method binds into the core's ray-cast set (None: the core's placeholder).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MethodBindings {
    /// The per-tetrahedron table of the near-plane paths (set 2, binding 0).
    pub tetrahedra: Option<vk::Buffer>,
    /// The traversal's face adjacency (set 2, binding 4).
    pub neighbours: Option<vk::Buffer>,
}

impl MethodBindings {
    /// The bindings of a method whose only table is the tetrahedron table.
    pub fn tetrahedra(table: &tet_table::TetTable) -> Self {
        Self {
            tetrahedra: Some(table.raw()),
            neighbours: None,
        }
    }
}

/// One way of drawing the shell into the core's G-buffer.
pub trait DrawMethod {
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
        for draw in &prepared.draws {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The table is well formed: ids and names unique, every name parses back to its row,
    /// and only the plain mesh lacks a build (it has a renderer of its own).
    #[test]
    fn one_row_per_method() {
        for (k, a) in METHODS.iter().enumerate() {
            for b in &METHODS[k + 1..] {
                assert!(a.id != b.id && a.name != b.name, "{} twice", a.name);
            }
            assert_eq!(MethodId::parse(a.name), Ok(a.id));
            assert_eq!(a.id.info().name, a.name);
            assert_eq!(a.build.is_none(), a.id == MethodId::Mesh, "{}", a.name);
        }
        assert!(MethodId::parse("cpu").is_err());
    }

    /// An option a method ignores is refused with both flags named; one it reads passes.
    #[test]
    fn ignored_options_name_both_flags() {
        let pom = MethodId::Pom.info();
        let e = pom.check(&[Opt::PomSteps, Opt::Upload]).unwrap_err();
        assert!(e.contains("--upload") && e.contains("--mode pom"), "{e}");
        assert!(e.contains("tetra"), "says who reads it: {e}");
        assert!(pom.check(&[Opt::PomSteps, Opt::PomRefine]).is_ok());
        assert!(MethodId::Traverse.info().check(&[Opt::Upload]).is_err());
        assert!(MethodId::Tetra
            .info()
            .check(&[Opt::Upload, Opt::Reuse])
            .is_ok());
    }
}
