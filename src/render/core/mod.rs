//! The renderer core: what every draw method shares, and exactly one method
//! (`render::method`) behind [`DrawMethod`].
//!
//! Each frame the method prepares its draws (CPU work, transfers, pipeline variants from the
//! core's cache), the core records them inside its G-buffer pass, a resolve pass shades each
//! covered pixel once (or, where [`Shading`] says so, the draws shade their hits into the
//! target themselves and there is no G-buffer pass), and the wireframe overlay and the
//! instruments follow. Switching methods ([`ShellRenderer::set_method`]) keeps the shared
//! parts: textures, tables, the G-buffer, the pipelines built so far.
//!
//! Parts: `resources` (textures, the prism and hand-over tables, descriptor sets),
//! `pipelines` (G-buffer pipelines cached per specialisation), `gbuffer` (G-buffer and
//! resolve), `instrument` (heat map, pixel probe), `wireframe` (the edge overlay),
//! `options`, `checks` (what the core refuses, and why).

mod checks;
pub mod gbuffer;
pub mod instrument;
pub mod options;
pub mod pipelines;
pub mod resources;
pub mod wireframe;

use std::sync::Arc;

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::target::OffscreenTarget;
use crate::gpu::{Device, GpuError};
use crate::pt::DecomposeCounts;
use crate::render::frame_loop::{FrameLoop, FrameShape};
use crate::render::method::{
    BaselineSettings, BuildContext, DrawMethod, MethodId, PrepareContext, Prepared, UploadMode,
};
use crate::render::{FrameView, Renderer};
use crate::scene::heightmap::{HeightMap, Wrap};
use crate::scene::Mesh;
use crate::shell::Shell;

use checks::{check_exact, check_map_fits, check_shading};
use gbuffer::{GBuffer, ResolveVariant};
use instrument::{Instrument, InstrumentBuffer};
use pipelines::{DriverSwitches, InstrumentKey, RaycastPipelines, RaycastVariant, SampleMapping};
use resources::CoreResources;
use wireframe::Wireframe;

pub use options::{CeilingShape, InnerLayerDraw, RenderOptions, Shading};

/// What the core was built with and what it derived from the shell and the device.
struct Config {
    options: RenderOptions,
    /// The scene's base mesh, for the methods that draw from it (None: built from a shell).
    mesh: Option<Mesh>,
    early_out: bool,
    color_texture: bool,
    /// A constant-colour pass in place of the resolve (perf frames' floor of a full-screen
    /// pass).
    plain_resolve: bool,
    map_width: u32,
    wrap: Wrap,
    /// The map varies (a constant one needs no bump mapping).
    bump: bool,
    /// How samples map to texture space: the shell's mapping, and under the smooth one
    /// whether the hand-over is built in (`RenderOptions::handover`, and some prism of the
    /// shell needs it).
    mapping: SampleMapping,
    switches: DriverSwitches,
    frames_in_flight: usize,
    /// The shell kept every tetrahedron, those that cannot hold a hit too (what prism
    /// needs).
    keeps_empty: bool,
}

/// What the last prepared frame drew.
#[derive(Clone, Copy, Debug, Default)]
struct Last {
    counts: DecomposeCounts,
    reused: bool,
}

pub struct ShellRenderer {
    device: Arc<Device>,
    pub shell: Shell,
    config: Config,
    resources: CoreResources,
    pipelines: RaycastPipelines,
    gbuffer: GBuffer,
    wireframe: Option<Wireframe>,
    /// The heat map or pixel probe in use (None: the plain ray cast).
    instrument: Option<InstrumentBuffer>,
    method: Box<dyn DrawMethod>,
    /// This frame's draws and resolve pipeline (None: shaded in the ray cast), between
    /// `prepare` and `record`.
    plan: Option<(Prepared, Option<pipelines::PipelineRef>)>,
    last: Last,
}

impl ShellRenderer {
    /// The renderer for `shell` (no base mesh: the methods that draw from it are refused);
    /// the pipelines of `first` (a view it will render) are built now, other sampling rules
    /// on first use.
    pub fn new(
        device: &Arc<Device>,
        frames: &FrameLoop,
        shell: Shell,
        heights: &HeightMap,
        color: Option<&image::RgbaImage>,
        first: &FrameView,
        options: RenderOptions,
    ) -> crate::Result<Self> {
        Self::with_mesh(
            device,
            frames.shape(),
            shell,
            None,
            heights,
            color,
            first,
            options,
        )
    }

    #[allow(clippy::too_many_arguments)]
    fn with_mesh(
        device: &Arc<Device>,
        frames: FrameShape,
        shell: Shell,
        mesh: Option<Mesh>,
        heights: &HeightMap,
        color: Option<&image::RgbaImage>,
        first: &FrameView,
        options: RenderOptions,
    ) -> crate::Result<Self> {
        check_shading(options.shading, color.is_some())?;
        // The prism table (144 B each) and the height map's textures; a method checks its
        // own tables when it is built.
        let map = check_map_fits(device, heights)?;
        device.check_budget(
            shell.prisms.len() as u64 * 144 + map.device_bytes(),
            &format!(
                "a shell of {} prisms on a {}×{} height map ({})",
                shell.prisms.len(),
                heights.width,
                heights.height,
                map.describe_device()
            ),
        )?;
        let resources = {
            let _span = crate::trace::span("build: core resources");
            CoreResources::new(
                device,
                &shell,
                heights,
                color,
                options.height_clip_inflate(),
            )?
        };
        let frame_layout = resources.frame_layout.raw();
        let pipelines = RaycastPipelines::new(
            device,
            [
                frame_layout,
                resources.texture_layout.raw(),
                resources.raycast_layout.raw(),
            ],
        );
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
        check_exact(&resources, first, mapping != SampleMapping::Affine)?;
        let gbuffer = GBuffer::new(
            device,
            frames.extent,
            frame_layout,
            resources.texture_layout.raw(),
        )?;
        resources.bind_nearest_hit(gbuffer.nearest_view());
        let wireframe = if options.wireframe {
            Some(Wireframe::new(device, &shell, frame_layout)?)
        } else {
            None
        };
        let config = Config {
            options,
            mesh,
            early_out: options.early_out && device.features.fragment_stores_and_atomics,
            color_texture: color.is_some(),
            plain_resolve: false,
            map_width: heights.width,
            wrap: heights.wrap,
            bump: heights.data.iter().any(|&d| d != heights.data[0]),
            mapping,
            switches: DriverSwitches::default(),
            frames_in_flight: frames.frames_in_flight,
            keeps_empty: shell.stats.empty_dropped == 0,
        };
        let method = build_method(device, &shell, &config, &options)?;
        resources.bind_method(method.bindings());
        let mut r = Self {
            device: device.clone(),
            shell,
            config,
            resources,
            pipelines,
            gbuffer,
            wireframe,
            instrument: None,
            method,
            plan: None,
            last: Last::default(),
        };
        // Only the ray-casting methods' pipelines are worth building ahead (a baseline
        // builds its own on first use).
        if options.method.info().ray_cast {
            r.build_pipelines(first)?;
        }
        Ok(r)
    }

    /// Builds the scene's shell (dropping empty tetrahedra unless `keep_empty` or the method
    /// keeps them) and the renderer for it. None when the scene has no displacement.
    pub fn for_scene(
        device: &Arc<Device>,
        frames: &FrameLoop,
        scene: &crate::scene::Scene,
        options: RenderOptions,
        keep_empty: bool,
    ) -> crate::Result<Option<Self>> {
        let first = FrameView::from_scene(scene);
        Self::for_scene_view(device, frames.shape(), scene, &first, options, keep_empty)
    }

    /// As [`Self::for_scene`], for frames of `frames`' shape, with the pipelines of `first`
    /// built now: the viewer builds a renderer on another thread for the view it shows.
    pub fn for_scene_view(
        device: &Arc<Device>,
        frames: FrameShape,
        scene: &crate::scene::Scene,
        first: &FrameView,
        options: RenderOptions,
        keep_empty: bool,
    ) -> crate::Result<Option<Self>> {
        let Some(heights) = &scene.heights else {
            return Ok(None);
        };
        if options.method.info().build.is_none() {
            return Err(crate::Error::input(format!(
                "--mode {} is not drawn by the shell renderer",
                options.method
            )));
        }
        // Before the shell, whose bounds alone take seconds on a map this check refuses.
        check_map_fits(device, heights)?;
        let keep_empty = keep_empty || options.method.info().keeps_empty;
        let shell = {
            let _span = crate::trace::span("build: shell");
            Shell::for_scene(scene, (!keep_empty).then_some(first.entry_tolerance))
        };
        let Some(shell) = shell else {
            return Ok(None);
        };
        Ok(Some(Self::with_mesh(
            device,
            frames,
            shell,
            Some(scene.mesh.clone()),
            heights,
            scene.texture.as_ref(),
            first,
            options,
        )?))
    }

    /// Replaces the draw method (built now) and keeps everything shared: the textures,
    /// tables, G-buffer, instruments and the pipelines built so far. The shell stays the one
    /// this renderer was built with (it keeps the empty tetrahedra only if built so).
    pub fn set_method(&mut self, method: MethodId) -> crate::Result<()> {
        let built = self.build_method(method)?;
        self.swap_method(built)?;
        Ok(())
    }

    /// Puts `method` in place of the current one and returns that (perf frames keeps the
    /// ceiling aside and swaps it in for its rounds). Waits for the device to be idle
    /// when the tables bound in the ray-cast set change.
    pub fn swap_method(
        &mut self,
        method: Box<dyn DrawMethod>,
    ) -> Result<Box<dyn DrawMethod>, GpuError> {
        if method.bindings() != self.method.bindings() {
            // The set is rewritten below: no frame may still use it.
            self.device.wait_idle()?;
            self.resources.bind_method(method.bindings());
        }
        self.config.options.method = method.id();
        self.plan = None;
        Ok(std::mem::replace(&mut self.method, method))
    }

    /// Builds `method` for this renderer's shell, with its options, without installing it
    /// (see [`Self::swap_method`]).
    pub fn build_method(&self, method: MethodId) -> crate::Result<Box<dyn DrawMethod>> {
        if method.info().keeps_empty && !self.config.keeps_empty {
            return Err(crate::Error::input(format!(
                "--mode {method} casts through whole prisms: its shell keeps the empty \
                 tetrahedra, which this renderer's shell dropped (build it for {method})"
            )));
        }
        let options = self.config.options.with_method(method);
        build_method(&self.device, &self.shell, &self.config, &options)
    }

    /// The method drawing the shell.
    pub fn method(&self) -> MethodId {
        self.method.id()
    }

    /// The knobs of the baselines (tess, pom), from the next frame on.
    pub fn set_baseline_settings(&mut self, settings: BaselineSettings) {
        self.config.options.settings = settings;
        self.method.set_settings(settings);
    }

    /// What the last prepared frame decomposed (or reused).
    pub fn counts(&self) -> DecomposeCounts {
        self.last.counts
    }

    /// Whether the last prepared frame drew a decomposition kept from an earlier one (no
    /// decomposition, no upload).
    pub fn reused(&self) -> bool {
        self.last.reused
    }

    /// Bytes staged per frame for the last decomposition.
    pub fn staged_bytes(&self) -> usize {
        crate::render::method::emission::staged_bytes(&self.last.counts)
    }

    /// Where the hits are shaded from the next frame on (`Shading`).
    pub fn set_shading(&mut self, shading: Shading) {
        self.config.options.shading = shading;
    }

    /// Draws a constant colour in place of the resolve (same triangle, depth test and
    /// target), from the next frame on: what a plain full-screen pass costs.
    pub fn set_plain_resolve(&mut self, on: bool) {
        self.config.plain_resolve = on;
    }

    /// Switches how the CPU's triangles reach the GPU (from the next frame on).
    pub fn set_upload(&mut self, upload: UploadMode) {
        self.config.options.upload = upload;
        self.method.set_upload(upload);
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
        self.config.switches = switches;
    }

    /// Whether the early-out (nearest hit per pixel) is on: allowed by the options and the
    /// device, and paying for the method (`MethodInfo::early_out`).
    pub fn early_out(&self) -> bool {
        self.config.early_out && self.method.id().info().early_out
    }

    /// Whether the pipelines `view` needs (with the current instrument and switches) are
    /// built: a frame of it compiles nothing.
    pub fn has_pipelines_for(&self, view: &FrameView) -> bool {
        self.pipelines
            .has_variant(&self.variant(view, self.config.switches))
    }

    /// G-buffer pipelines built so far (one per stage and specialisation used).
    pub fn pipeline_variants(&self) -> usize {
        self.pipelines.len()
    }

    /// Whether this frame shades its hits in the ray cast instead of the resolve
    /// (`Shading`). The plain-pass probe keeps the resolve it stands in for.
    pub fn shades_in_cast(&self) -> bool {
        let c = &self.config;
        if c.plain_resolve || c.color_texture {
            return false;
        }
        match c.options.shading {
            Shading::Auto => self.method.id().info().forward,
            Shading::Deferred => false,
            Shading::Forward => true,
        }
    }

    /// The ray-cast specialisation `view` asks for, with the current instrument and switches.
    fn variant(&self, view: &FrameView, switches: DriverSwitches) -> RaycastVariant {
        let c = &self.config;
        let forward = self.shades_in_cast();
        let variant = RaycastVariant::for_view(
            view,
            self.early_out(),
            c.wrap,
            c.bump,
            c.mapping,
            self.instrument
                .as_ref()
                .map(|i| i.instrument.key())
                .unwrap_or_default(),
            switches,
        );
        RaycastVariant {
            forward,
            shininess_int: if forward {
                gbuffer::shininess_constant(view.light.shininess)
            } else {
                0
            },
            ..variant
        }
    }

    /// Builds the projected tetrahedra's pipelines for `view` ahead of the first frame (the
    /// other methods build theirs on first use).
    fn build_pipelines(&mut self, view: &FrameView) -> crate::Result<()> {
        let variant = RaycastVariant {
            instrument: InstrumentKey::default(),
            ..self.variant(view, DriverSwitches::default())
        };
        use crate::render::method::tetra;
        match self.method.id() {
            MethodId::Tetra | MethodId::TetraGpu => {
                tetra::pipelines(&mut self.pipelines, variant).map(|_| ())
            }
            MethodId::Ceiling => tetra::raycast_pipeline(&mut self.pipelines, variant).map(|_| ()),
            _ => Ok(()),
        }
    }
}

/// Builds `options.method` for `shell`.
fn build_method(
    device: &Arc<Device>,
    shell: &Shell,
    config: &Config,
    options: &RenderOptions,
) -> crate::Result<Box<dyn DrawMethod>> {
    let _span = crate::trace::span("build: draw method");
    let info = options.method.info();
    let build = info.build.ok_or_else(|| {
        crate::Error::input(format!(
            "--mode {} is not drawn by the shell renderer",
            info.name
        ))
    })?;
    build(&BuildContext {
        device,
        shell,
        mesh: config.mesh.as_ref(),
        options,
        frames_in_flight: config.frames_in_flight,
        map_width: config.map_width,
    })
}

impl Renderer for ShellRenderer {
    fn name(&self) -> &'static str {
        self.method.id().name()
    }

    fn prepare(&mut self, frame: &mut Frame, view: &FrameView) -> crate::Result<()> {
        self.plan = None;
        check_exact(
            &self.resources,
            view,
            self.config.mapping != SampleMapping::Affine,
        )?;
        let variant = self.variant(view, self.config.switches);
        let resolve_variant = ResolveVariant {
            plain: self.config.plain_resolve,
            color_texture: self.config.color_texture,
            shininess_int: gbuffer::shininess_constant(view.light.shininess),
        };
        frame.note_switches(&self.config.switches.names());
        let prepared = self.method.prepare(
            PrepareContext {
                shell: &self.shell,
                pipelines: &mut self.pipelines,
                variant,
            },
            frame,
            view,
        )?;
        self.last = Last {
            counts: prepared.counts,
            reused: prepared.reused,
        };
        let resolve = if variant.forward {
            None
        } else {
            Some(self.gbuffer.resolve_pipeline(resolve_variant)?)
        };
        self.plan = Some((prepared, resolve));
        Ok(())
    }

    fn record(&mut self, frame: &mut Frame, target: &OffscreenTarget, _view: &FrameView) {
        let cmd = frame.cmd();
        if let Some(i) = &self.instrument {
            i.record_clear(&self.device, cmd);
        }
        frame.breadcrumb("draw");
        let plan = self.plan.take();
        let forward = matches!(plan, Some((_, None)));
        if forward {
            self.gbuffer.begin_forward(cmd, target, self.early_out());
        } else {
            self.gbuffer
                .begin_raycast(cmd, target, self.early_out(), self.config.color_texture);
        }
        frame.pass_begin("draw");
        if let Some((prepared, _)) = &plan {
            let sets: [vk::DescriptorSet; 3] = [
                frame.frame_set(),
                self.resources.texture_set(),
                self.resources.raycast_set(),
            ];
            self.method.record(prepared, &self.device, cmd, &sets);
        }
        frame.pass_end();
        if let Some((_, Some(resolve))) = plan {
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
