//! The tetrahedral renderer (the paper's §4): per frame the CPU decomposes the visible
//! tetrahedra into triangles straight into the frame's mapped staging ring, the GPU copies
//! them (or draws them in place), the fragment shader casts the ray through the height map
//! into a G-buffer, and a resolve pass shades each covered pixel once.
//!
//! Parts: `resources` (textures, tetrahedron table, descriptor sets), `pipelines` (ray-cast
//! pipelines cached per specialisation), `gbuffer` (G-buffer and resolve), `emission`
//! (per-frame decomposition and upload), `retained` (the last decomposition, drawn again
//! while the view does not change), `wireframe` (the edge overlay). Clusters of tetrahedra
//! outside the frustum are skipped before the decomposition (`pt::cull`). A baseline
//! (`render::baseline`: tess, pom, prism) can take the tetrahedra's place: it draws its own
//! static geometry into the same G-buffer, and the same resolve shades it.
//!
//! Near plane: a tetrahedron with a vertex in front of the near plane (or behind the eye)
//! cannot be projected. Those few are drawn as their four faces (clipped by the rasteriser)
//! with a per-fragment ray/tetrahedron intersection against the static table of face planes
//! and affine maps (`glsl/tetra_near.frag`), entry clamped to the near plane, so a camera
//! inside or at the shell sees no holes.

pub mod emission;
pub mod gbuffer;
pub mod gpu_decompose;
pub mod instrument;
pub mod options;
pub mod pipelines;
pub mod resources;
pub mod retained;
pub mod traverse;
pub mod wireframe;

use std::sync::Arc;

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::target::OffscreenTarget;
use crate::gpu::{Device, GpuError};
use crate::pt::DecomposeCounts;
use crate::render::baseline::{Baseline, BaselineSettings, Method};
use crate::render::frame_loop::FrameLoop;
use crate::render::{FrameView, Renderer};
use crate::scene::heightmap::HeightMap;
use crate::shell::Shell;

pub use emission::UploadMode;
use emission::{Emission, Emitted};
use gbuffer::{GBuffer, ResolveVariant};
use instrument::{Instrument, InstrumentBuffer};
use pipelines::{
    ActivePipelines, DriverSwitches, InstrumentKey, RaycastVariant, SampleMapping, TetraPipelines,
};
use resources::TetraResources;
use retained::{Retained, ViewKey};
use wireframe::Wireframe;

pub use options::{Decompose, DrawPath, TetraOptions};

pub struct TetraRenderer {
    device: Arc<Device>,
    pub shell: Shell,
    /// Builds variants lazily from set layouts that `resources` owns.
    pipelines: TetraPipelines,
    gbuffer: GBuffer,
    wireframe: Option<Wireframe>,
    resources: TetraResources,
    emission: Emission,
    /// This frame's draw and resolve pipelines, between `prepare` and `record`.
    current: Option<(Emitted, ActivePipelines, (vk::Pipeline, vk::PipelineLayout))>,
    color_texture: bool,
    /// What the last prepared frame decomposed (or reused).
    pub counts: DecomposeCounts,
    /// The last decomposition, for frames whose view is unchanged (None: reuse off).
    retained: Option<Retained>,
    /// Whether the last prepared frame drew the retained decomposition (no decomposition,
    /// no upload).
    pub reused: bool,
    early_out: bool,
    probe: bool,
    /// A constant-colour pass in place of the resolve (perf frames' floor of a full-screen
    /// pass).
    plain_resolve: bool,
    map_width: u32,
    wrap: crate::scene::heightmap::Wrap,
    /// The map varies (a constant one needs no bump mapping).
    bump: bool,
    /// How samples map to texture space: the shell's mapping, and under the smooth one
    /// whether the hand-over is built in (`TetraOptions::handover`, and some prism of the
    /// shell needs it).
    mapping: SampleMapping,
    /// The heat map or pixel probe in use (None: the plain ray cast).
    instrument: Option<InstrumentBuffer>,
    switches: DriverSwitches,
    /// The compute decomposition (`--decompose gpu`), in place of `emission`.
    gpu_decomposer: Option<gpu_decompose::GpuDecomposer>,
    /// The single-pass traversal (`--mode traverse`), in place of both.
    traversal: Option<traverse::Traversal>,
    /// This frame's traversal pipelines (boundary, near), between `prepare` and `record`.
    traverse_pipelines: Option<[(vk::Pipeline, vk::PipelineLayout); 2]>,
    /// A baseline drawn in place of the tetrahedra (`render::baseline`), and this frame's
    /// pipeline and resolve for it, between `prepare` and `record`.
    baseline: Option<Baseline>,
    baseline_frame: Option<[(vk::Pipeline, vk::PipelineLayout); 2]>,
}

impl TetraRenderer {
    /// The renderer for `shell`; the pipelines of `first` (a view it will render) are built
    /// now, other sampling rules on first use (a frame whose view asks for them).
    pub fn new(
        device: &Arc<Device>,
        frames: &FrameLoop,
        shell: Shell,
        heights: &HeightMap,
        color: Option<&image::RgbaImage>,
        first: &FrameView,
        options: TetraOptions,
    ) -> crate::Result<Self> {
        // Static: the tetrahedron table (304 B each), the prism table (144 B each), the
        // height map (16 B a texel, with its mips 4/3 of that); per frame in flight: at most
        // 5 vertices of 80 B and 12 indices of 4 B per tetrahedron, staged and copied (twice).
        let tets = shell.tetrahedra.len() as u64;
        let texels = heights.width as u64 * heights.height as u64;
        let frames_in_flight = frames.ring.frames_in_flight() as u64;
        device.check_budget(
            tets * 304
                + shell.prisms.len() as u64 * 144
                + texels * 16 * 4 / 3
                + frames_in_flight * 2 * tets * (5 * 80 + 12 * 4),
            &format!("a shell of {tets} tetrahedra"),
        )?;
        let resources = TetraResources::new(device, &shell, heights, color)?;
        let frame_layout = resources.frame_layout.raw();
        let mut pipelines = TetraPipelines::new(
            device,
            frame_layout,
            resources.texture_layout.raw(),
            resources.raycast_layout.raw(),
        );
        let early_out = options.early_out && device.features.fragment_stores_and_atomics;
        let mapping = match shell.mapping {
            crate::shell::Mapping::Affine => SampleMapping::Affine,
            crate::shell::Mapping::Smooth => SampleMapping::Smooth {
                handover: options.handover
                    && shell
                        .handover
                        .iter()
                        .any(|h| h.edges.iter().any(Option::is_some)),
            },
        };
        Self::check_exact(&resources, first, mapping != SampleMapping::Affine)?;
        let bump = heights.data.iter().any(|&d| d != heights.data[0]);
        let variant = RaycastVariant::for_view(
            first,
            early_out,
            heights.wrap,
            bump,
            mapping,
            InstrumentKey::default(),
            DriverSwitches::default(),
        );
        // A baseline builds its own pipeline on first use; the ray cast's is not needed.
        if options.method == Method::Tetra {
            pipelines.get(variant)?;
        }
        let gbuffer = GBuffer::new(
            device,
            frames.target.extent,
            frame_layout,
            resources.texture_layout.raw(),
        )?;
        resources.bind_nearest_hit(gbuffer.nearest_view());
        let wireframe = if options.wireframe {
            Some(Wireframe::new(device, &shell, frame_layout)?)
        } else {
            None
        };
        let traversal = if options.traverse {
            let t = traverse::Traversal::new(device, &shell)?;
            resources.bind_neighbours(t.neighbours.raw());
            Some(t)
        } else {
            None
        };
        let gpu_decomposer = match options.decompose {
            Decompose::Gpu => Some(gpu_decompose::GpuDecomposer::new(device, &shell)?),
            Decompose::Cpu => None,
        };
        let emission = Emission::new(
            options.upload,
            options.front_to_back,
            options
                .frustum_cull
                .then(|| crate::pt::Clusters::new(&shell, options.cluster_inflate)),
        );
        Ok(Self {
            device: device.clone(),
            shell,
            pipelines,
            gbuffer,
            wireframe,
            resources,
            emission,
            current: None,
            counts: DecomposeCounts::default(),
            retained: options.reuse.then(|| Retained::new(device)),
            reused: false,
            early_out,
            color_texture: color.is_some(),
            probe: false,
            plain_resolve: false,
            map_width: heights.width,
            wrap: heights.wrap,
            bump,
            mapping,
            instrument: None,
            switches: device.switches,
            gpu_decomposer,
            traversal,
            traverse_pipelines: None,
            baseline: None,
            baseline_frame: None,
        })
    }

    /// The exact intersection needs the cell pyramid, which very wide clamped maps lack, and
    /// the affine mapping (it walks a straight line through texture space).
    fn check_exact(
        resources: &TetraResources,
        view: &FrameView,
        smooth: bool,
    ) -> Result<(), GpuError> {
        if view.samples != crate::scene::Samples::Exact {
            return Ok(());
        }
        if smooth {
            return Err(GpuError::Limit(
                "the exact intersection walks straight lines through texture space, which \
                 only the affine mapping gives: use --mapping affine with --intersect exact"
                    .into(),
            ));
        }
        match &resources.exact_unavailable {
            Some(why) => Err(GpuError::Limit(why.clone())),
            None => Ok(()),
        }
    }

    /// Builds the scene's shell (dropping empty tetrahedra unless `keep_empty`) and the
    /// renderer for it. None when the scene has no displacement.
    pub fn for_scene(
        device: &Arc<Device>,
        frames: &FrameLoop,
        scene: &crate::scene::Scene,
        options: TetraOptions,
        keep_empty: bool,
    ) -> crate::Result<Option<Self>> {
        let Some(heights) = &scene.heights else {
            return Ok(None);
        };
        let tol = FrameView::from_scene(scene).entry_tolerance;
        // The prism baseline casts through whole prisms, empty tetrahedra included.
        let keep_empty = keep_empty || options.method == Method::Prism;
        let Some(shell) = Shell::for_scene(scene, (!keep_empty).then_some(tol)) else {
            return Ok(None);
        };
        let mut r = Self::new(
            device,
            frames,
            shell,
            heights,
            scene.texture.as_ref(),
            &FrameView::from_scene(scene),
            options,
        )?;
        if options.method != Method::Tetra {
            r.baseline = Some(Baseline::new(
                device,
                options.method,
                options.baseline,
                &scene.mesh,
                &r.shell,
            )?);
        }
        Ok(Some(r))
    }

    /// What draws the shell: the paper's method or a baseline.
    pub fn method(&self) -> Method {
        self.baseline.as_ref().map_or(Method::Tetra, |b| b.method)
    }

    /// The baseline's quality knobs, from the next frame on (no effect on tetra).
    pub fn set_baseline_settings(&mut self, settings: BaselineSettings) {
        if let Some(b) = &mut self.baseline {
            b.settings = settings;
        }
    }

    /// Bytes staged per frame for the last decomposition.
    pub fn staged_bytes(&self) -> usize {
        emission::staged_bytes(&self.counts)
    }

    /// Renders the ceiling probe (one full-screen layer of the same ray cast, see
    /// `Emission::emit_probe`) instead of the shell, from the next frame on.
    pub fn set_probe(&mut self, on: bool) {
        self.probe = on;
    }

    /// Draws a constant colour in place of the resolve (same triangle, depth test and
    /// target), from the next frame on: what a plain full-screen pass costs.
    pub fn set_plain_resolve(&mut self, on: bool) {
        self.plain_resolve = on;
    }

    /// Switches how the triangles reach the GPU (from the next frame on).
    pub fn set_upload(&mut self, upload: UploadMode) {
        self.emission.upload = upload;
    }

    /// Records a heat map or probes a pixel from the next frame on (None: stop). The counts
    /// or records of the last frame drawn are in [`Self::instrument`] once it retired.
    pub fn set_instrument(
        &mut self,
        instrument: Option<Instrument>,
        width: u32,
        height: u32,
    ) -> Result<(), GpuError> {
        // The descriptor set is rewritten below: no frame may still use it.
        self.device.wait_idle()?;
        self.instrument = match instrument {
            Some(i) => Some(InstrumentBuffer::new(&self.device, i, width, height)?),
            None => None,
        };
        match &self.instrument {
            Some(b) => self.resources.bind_instrument(b.raw()),
            None => self.resources.bind_instrument_placeholder(),
        }
        Ok(())
    }

    /// The instrument in use, for reading its results.
    pub fn instrument(&self) -> Option<&InstrumentBuffer> {
        self.instrument.as_ref()
    }

    /// Driver-debugging switches of the ray cast, from the next frame on.
    pub fn set_switches(&mut self, switches: DriverSwitches) {
        self.switches = switches;
    }

    /// Whether the early-out (nearest hit per pixel) is on.
    pub fn early_out(&self) -> bool {
        self.early_out
    }

    /// Pipeline variants built so far (one per sample count used).
    pub fn pipeline_variants(&self) -> usize {
        self.pipelines.variants()
    }
}

impl Renderer for TetraRenderer {
    fn name(&self) -> &'static str {
        self.method().name()
    }

    fn as_tetra(&mut self) -> Option<&mut TetraRenderer> {
        Some(self)
    }

    fn prepare(&mut self, frame: &mut Frame, view: &FrameView) -> crate::Result<()> {
        self.current = None;
        Self::check_exact(&self.resources, view, self.mapping != SampleMapping::Affine)?;
        let variant = RaycastVariant::for_view(
            view,
            self.early_out,
            self.wrap,
            self.bump,
            self.mapping,
            self.instrument
                .as_ref()
                .map(|i| i.instrument.key())
                .unwrap_or_default(),
            self.switches,
        );
        let resolve_variant = ResolveVariant {
            plain: self.plain_resolve,
            color_texture: self.color_texture,
            shininess_int: gbuffer::shininess_constant(view.light.shininess),
        };
        self.baseline_frame = None;
        frame.note_switches(&self.switches.names());
        if let Some(b) = &self.baseline {
            let pipeline = self.pipelines.get_baseline(b.method, variant)?;
            let resolve = self.gbuffer.resolve_pipeline(resolve_variant)?;
            self.baseline_frame = Some([pipeline, resolve]);
            self.reused = false;
            self.counts = DecomposeCounts {
                triangles: b.primitives(),
                ..Default::default()
            };
            return Ok(());
        }
        let pipelines = self.pipelines.get(variant)?;
        self.reused = false;
        self.traverse_pipelines = None;
        let emitted = if self.probe {
            self.emission.emit_probe(frame, self.map_width)?
        } else if let Some(tr) = &mut self.traversal {
            self.traverse_pipelines = Some(self.pipelines.get_traverse(variant)?);
            frame.cpu().begin("near-plane cut");
            let staged = tr.stage_near(frame, &self.shell, view);
            frame.cpu().end();
            let (near, cut) = staged?;
            Emitted {
                counts: DecomposeCounts {
                    tetrahedra: self.shell.tetrahedra.len(),
                    near: cut,
                    ..Default::default()
                },
                vertices: tr.boundary(),
                indices: crate::gpu::staging::Region::EMPTY,
                near,
                indirect: None,
            }
        } else if let Some(g) = &self.gpu_decomposer {
            g.record(frame, view);
            Emitted {
                counts: DecomposeCounts {
                    tetrahedra: g.tetrahedra(),
                    ..Default::default()
                },
                vertices: whole(&g.out_vertices),
                indices: whole(&g.out_indices),
                near: whole(&g.out_near),
                indirect: Some(g.counters.raw()),
            }
        } else if let Some(retained) = &mut self.retained {
            // The check is a scope of its own, so a reused frame's report says so (and
            // lists no decompose and no upload).
            frame.cpu().begin("reuse check");
            let key = ViewKey::of(view);
            let kept = retained.get(key);
            frame.cpu().end();
            match kept {
                Some(e) => {
                    self.reused = true;
                    e
                }
                None => {
                    let staged = self.emission.decompose(frame, &self.shell, view)?;
                    retained.store(frame, key, staged)?
                }
            }
        } else {
            self.emission.emit(frame, &self.shell, view)?
        };
        self.counts = emitted.counts;
        let resolve = self.gbuffer.resolve_pipeline(resolve_variant)?;
        self.current = Some((emitted, pipelines, resolve));
        Ok(())
    }

    fn record(&mut self, frame: &mut Frame, target: &OffscreenTarget, _view: &FrameView) {
        let cmd = frame.cmd();
        let d = &self.device.raw;
        if let Some(i) = &self.instrument {
            i.record_clear(&self.device, cmd);
        }
        frame.breadcrumb("draw");
        self.gbuffer
            .begin_raycast(cmd, target, self.early_out, self.color_texture);
        frame.pass_begin("draw");
        let current = self.current.take();
        let baseline_frame = self.baseline_frame.take();
        if let (Some(b), Some([pipeline, _])) = (&self.baseline, baseline_frame) {
            let sets = [
                frame.frame_set(),
                self.resources.texture_set(),
                self.resources.raycast_set(),
            ];
            b.record(&self.device, cmd, pipeline, &sets);
        } else if let (Some((e, _, _)), Some(tp), Some(tr)) =
            (&current, self.traverse_pipelines, &self.traversal)
        {
            let sets = [
                frame.frame_set(),
                self.resources.texture_set(),
                self.resources.raycast_set(),
            ];
            // SAFETY: inside the ray-cast rendering; the boundary buffer and adjacency are this
            // renderer's, the near faces this frame's staging (valid until it retires).
            unsafe {
                for (k, (pipeline, layout)) in tp.iter().enumerate() {
                    let (region, count) = if k == 0 {
                        (e.vertices, tr.boundary_vertices)
                    } else {
                        (e.near, 12 * e.counts.near as u32)
                    };
                    if count == 0 {
                        continue;
                    }
                    d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, *pipeline);
                    d.cmd_bind_descriptor_sets(
                        cmd,
                        vk::PipelineBindPoint::GRAPHICS,
                        *layout,
                        0,
                        &sets,
                        &[],
                    );
                    d.cmd_bind_vertex_buffers(cmd, 0, &[region.buffer], &[region.offset]);
                    d.cmd_draw(cmd, count, 1, 0, 0);
                }
            }
        } else if let Some((e, p, _)) = &current {
            let texture_set = self.resources.texture_set();
            // SAFETY: inside the ray-cast rendering; the regions are this frame's staging or
            // scratch memory (valid until it retires); pipelines and sets are owned by this
            // renderer, and dropping it defers their destruction past this frame.
            unsafe {
                if e.counts.triangles > 0 || e.indirect.is_some() {
                    d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p.raycast.0);
                    d.cmd_bind_descriptor_sets(
                        cmd,
                        vk::PipelineBindPoint::GRAPHICS,
                        p.raycast.1,
                        0,
                        &[frame.frame_set(), texture_set, self.resources.raycast_set()],
                        &[],
                    );
                    d.cmd_bind_vertex_buffers(cmd, 0, &[e.vertices.buffer], &[e.vertices.offset]);
                    d.cmd_bind_index_buffer(
                        cmd,
                        e.indices.buffer,
                        e.indices.offset,
                        vk::IndexType::UINT32,
                    );
                    match e.indirect {
                        Some(ind) => d.cmd_draw_indexed_indirect(cmd, ind, 0, 1, 20),
                        None => d.cmd_draw_indexed(cmd, e.counts.indices() as u32, 1, 0, 0, 0),
                    }
                }
                if e.counts.near > 0 || e.indirect.is_some() {
                    d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p.near.0);
                    d.cmd_bind_descriptor_sets(
                        cmd,
                        vk::PipelineBindPoint::GRAPHICS,
                        p.near.1,
                        0,
                        &[frame.frame_set(), texture_set, self.resources.raycast_set()],
                        &[],
                    );
                    d.cmd_bind_vertex_buffers(cmd, 0, &[e.near.buffer], &[e.near.offset]);
                    match e.indirect {
                        Some(ind) => d.cmd_draw_indirect(cmd, ind, 20, 1, 16),
                        None => d.cmd_draw(cmd, e.counts.near_vertices() as u32, 1, 0, 0),
                    }
                }
            }
        }
        frame.pass_end();
        let resolve = baseline_frame
            .map(|[_, resolve]| resolve)
            .or(current.map(|(_, _, resolve)| resolve));
        if let Some(resolve) = resolve {
            self.gbuffer
                .resolve(frame, target, self.resources.texture_set(), resolve);
        }
        if let Some(w) = &self.wireframe {
            w.record(frame);
        }
        target.end_rendering(cmd);
        if let Some(i) = &self.instrument {
            i.record_host_visible(&self.device, cmd);
        }
    }
}

/// A whole buffer as a region (the GPU decomposition's outputs).
fn whole(b: &crate::gpu::memory::Buffer) -> crate::gpu::staging::Region {
    crate::gpu::staging::Region {
        buffer: b.raw(),
        offset: 0,
        size: b.size(),
    }
}
