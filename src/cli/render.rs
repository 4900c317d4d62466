//! `tetradisp render`: one frame (after warm-up frames) to PNG/PFM and its frame report.

use std::path::PathBuf;
use std::sync::Arc;

use crate::cli::output::{self, Kind, Outputs};
use crate::cli::{check_validation, load_scene, Cli, SceneArgs};
use crate::gpu::Device;
use crate::image_io;
use crate::render::baseline::{BaselineSettings, Method, PomRefine};
use crate::render::frame_loop::FrameLoop;
use crate::render::mesh::MeshRenderer;
use crate::render::tetra::instrument::Instrument;
use crate::render::tetra::{Decompose, TetraOptions, TetraRenderer, UploadMode};
use crate::render::{FrameView, Renderer};
use crate::scene::Scene;
use crate::{Error, Result};

#[derive(clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Colour output (PNG); default `<scene>.png`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Renderer.
    #[arg(long, value_enum, default_value_t = Mode::Tetra)]
    pub mode: Mode,
    /// How the per-frame triangles reach the GPU.
    #[arg(long, value_enum, default_value_t = UploadMode::Staged)]
    pub upload: UploadMode,
    /// Overlay the tetrahedra's edges.
    #[arg(long)]
    pub wireframe: bool,
    /// Emission order of the tetrahedra (default: front-to-back on GPUs, mesh order on CPU
    /// devices, where early depth is off anyway).
    #[arg(long, value_enum)]
    pub order: Option<Order>,
    /// Keep tetrahedra that cannot contain the surface (for comparison; same image, slower).
    #[arg(long)]
    pub keep_empty: bool,
    /// Decompose every frame, also when the view did not change (by default an unchanged
    /// view draws the retained decomposition: no decomposition, no upload).
    #[arg(long)]
    pub no_reuse: bool,
    /// Where the per-frame decomposition runs: the CPU (the paper) or a compute shader
    /// (static shell buffers, indirect draw, no per-frame upload).
    #[arg(long, value_enum, default_value_t = Decompose::Cpu)]
    pub decompose: Decompose,
    /// Classify every tetrahedron, without culling clusters outside the frustum first.
    #[arg(long)]
    pub no_frustum_cull: bool,
    /// Smooth mapping: hand points that a prism's own map places beyond its edges over to the
    /// neighbour prism (on|off, default on). Off misses parts of the relief on coarse meshes.
    #[arg(long, value_parser = clap::builder::BoolishValueParser::new(), value_name = "on|off")]
    pub handover: Option<bool>,
    /// Depth output: view-axis distance per pixel, PFM.
    #[arg(long)]
    pub depth_out: Option<PathBuf>,
    /// Frame report as JSON.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Frames rendered before the reported one (shader JIT and first-touch memory settle).
    #[arg(long, default_value_t = 3)]
    pub warmup: usize,
    /// Timed frames after the warm-up: their median, p5 and p95 per scope are printed (the
    /// image is the frame after them).
    #[arg(long, default_value_t = 0)]
    pub frames: usize,
    /// Every timed frame's scopes and pipeline statistics as CSV (needs --frames ≥ 1).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Also write a heat map of the reported frame: fragment-shader invocations or ray
    /// samples per pixel of the ray cast, with its colour scale written into the image
    /// (counted by one specialisation of the shader; the frame is timed as instrumented).
    #[arg(long, value_enum)]
    pub heatmap: Option<crate::heatmap::HeatmapKind>,
    /// Where the heat map goes (default `<output>-<kind>.png`).
    #[arg(long)]
    pub heatmap_out: Option<PathBuf>,
    #[command(flatten)]
    pub baseline: BaselineArgs,
    /// Print the scene as TOML (a file that reproduces it) and exit.
    #[arg(long)]
    pub dump_scene: bool,
}

/// The baselines' quality knobs (`render::baseline`).
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct BaselineArgs {
    /// tess: target projected length of a generated edge, pixels (levels are clamped to the
    /// device's maxTessellationGenerationLevel).
    #[arg(long, default_value_t = 8.0, value_name = "PX")]
    pub px_per_edge: f32,
    /// pom: linear steps at normal incidence.
    #[arg(long, default_value_t = 8)]
    pub pom_min: u32,
    /// pom: linear steps at grazing incidence.
    #[arg(long, default_value_t = 32)]
    pub pom_max: u32,
    /// pom: how the bracketing steps are refined.
    #[arg(long, value_enum, default_value_t = PomRefine::Secant)]
    pub pom_refine: PomRefine,
}

impl BaselineArgs {
    pub fn settings(&self) -> Result<BaselineSettings> {
        if !(self.px_per_edge.is_finite() && self.px_per_edge > 0.0) {
            return Err(Error::input(format!(
                "--px-per-edge {}: must be a positive number of pixels",
                self.px_per_edge
            )));
        }
        if self.pom_min == 0 || self.pom_max < self.pom_min {
            return Err(Error::input(format!(
                "--pom-min {} --pom-max {}: need 1 ≤ min ≤ max",
                self.pom_min, self.pom_max
            )));
        }
        Ok(BaselineSettings {
            px_per_edge: self.px_per_edge,
            pom_min: self.pom_min,
            pom_max: self.pom_max,
            pom_refine: self.pom_refine,
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Order {
    FrontToBack,
    Mesh,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// The paper's §4: projected tetrahedra with a per-pixel ray cast.
    Tetra,
    /// The plain base mesh, Phong lit (no displacement).
    Mesh,
    /// The shell's tetrahedra walked per pixel from its boundary faces (one fragment per
    /// pixel and entry instead of one per crossed tetrahedron).
    Traverse,
    /// Baseline: hardware tessellation of the base mesh (--px-per-edge).
    Tess,
    /// Baseline: parallax occlusion mapping on the shell's top (--pom-min/--pom-max).
    Pom,
    /// Baseline: the paper's §3 prisms, eight flat-assumed triangles each (N samples).
    Prism,
}

impl Mode {
    /// The method drawing the shell (None: the plain mesh).
    pub fn method(self) -> Option<Method> {
        match self {
            Mode::Tetra | Mode::Traverse => Some(Method::Tetra),
            Mode::Mesh => None,
            Mode::Tess => Some(Method::Tess),
            Mode::Pom => Some(Method::Pom),
            Mode::Prism => Some(Method::Prism),
        }
    }
}

/// The renderer `args` ask for (the plain mesh for a scene without displacement).
pub fn make_renderer(
    device: &Arc<Device>,
    frames: &FrameLoop,
    scene: &Scene,
    args: &RenderArgs,
) -> Result<Box<dyn Renderer>> {
    if let Some(r) = make_tetra(device, frames, scene, args)? {
        return Ok(Box::new(r));
    }
    Ok(Box::new(MeshRenderer::new(
        device,
        &frames.ring,
        &scene.mesh,
    )?))
}

/// The tetrahedral renderer `args` ask for; None for `--mode mesh` or a scene without
/// displacement (said on stderr).
pub fn make_tetra(
    device: &Arc<Device>,
    frames: &FrameLoop,
    scene: &Scene,
    args: &RenderArgs,
) -> Result<Option<TetraRenderer>> {
    if let Some(method) = args.mode.method() {
        let mut options = TetraOptions::for_device(device);
        options.method = method;
        options.baseline = args.baseline.settings()?;
        options.traverse = args.mode == Mode::Traverse;
        options.upload = args.upload;
        options.wireframe = args.wireframe;
        options.reuse = !args.no_reuse;
        options.frustum_cull = !args.no_frustum_cull;
        if let Some(h) = args.handover {
            options.handover = h;
        }
        options.decompose = args.decompose;
        if let Some(order) = args.order {
            options.front_to_back = order == Order::FrontToBack;
        }
        if let Some(r) = TetraRenderer::for_scene(device, frames, scene, options, args.keep_empty)?
        {
            return Ok(Some(r));
        }
        eprintln!(
            "note: scene {} has no displacement; drawing the plain mesh",
            scene.name
        );
    }
    Ok(None)
}

/// `<output stem>-<kind>.png` beside the colour output.
fn default_heatmap_path(output: &std::path::Path, kind: crate::heatmap::HeatmapKind) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "render".into());
    let name = match kind {
        crate::heatmap::HeatmapKind::Fragments => "fragments",
        crate::heatmap::HeatmapKind::Samples => "samples",
    };
    output.with_file_name(format!("{stem}-{name}.png"))
}

pub fn run(cli: &Cli, args: &RenderArgs) -> Result<()> {
    let scene = load_scene(&args.scene, "crater")?;
    if args.dump_scene {
        print!("{}", scene.desc.to_toml());
        return Ok(());
    }
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}.png", scene.name)));
    output::check(&output, Kind::Png, "-o")?;
    if let Some(p) = &args.depth_out {
        output::check(p, Kind::Pfm, "--depth-out")?;
    }
    if let Some(p) = &args.report {
        output::check(p, Kind::Json, "--report")?;
    }
    if let Some(p) = &args.csv {
        if args.frames == 0 {
            return Err(Error::input(
                "--csv writes the timed frames: give --frames N (N ≥ 1)",
            ));
        }
        output::check(p, Kind::Csv, "--csv")?;
    }
    let heatmap_path = args.heatmap.map(|k| {
        args.heatmap_out
            .clone()
            .unwrap_or_else(|| default_heatmap_path(&output, k))
    });
    if let Some(p) = &heatmap_path {
        output::check(p, Kind::Png, "--heatmap-out")?;
        if !matches!(args.mode, Mode::Tetra | Mode::Traverse) {
            return Err(Error::input(
                "--heatmap counts the ray cast: use --mode tetra or traverse",
            ));
        }
    }
    let view = FrameView::from_scene(&scene);
    let device = cli.device()?;
    let mut frames = FrameLoop::new(&device, view.width, view.height)?;
    let mut renderer: Box<dyn Renderer> = if args.heatmap.is_some() {
        Box::new(make_tetra(&device, &frames, &scene, args)?.ok_or_else(|| {
            Error::input(format!(
                "--heatmap: scene {} has no displacement",
                scene.name
            ))
        })?)
    } else {
        make_renderer(&device, &frames, &scene, args)?
    };
    frames.run(renderer.as_mut(), &view, 0, args.warmup)?;
    let timed = frames.run(renderer.as_mut(), &view, 0, args.frames)?;
    let mut heat = None;
    if let Some(kind) = args.heatmap {
        let tetra = renderer
            .as_tetra()
            .ok_or_else(|| Error::Runtime("--heatmap needs the tetrahedral renderer".into()))?;
        tetra.set_instrument(Some(Instrument::Heatmap), view.width, view.height)?;
        heat = Some(kind);
    }
    let out = frames.render_one(renderer.as_mut(), &view)?;
    let mut files = Outputs::default();
    let mut heat_line = None;
    if let (Some(kind), Some(path)) = (heat, &heatmap_path) {
        let tetra = renderer.as_tetra().expect("checked above");
        let (fragments, samples) = tetra
            .instrument()
            .and_then(|i| i.heatmap())
            .ok_or_else(|| Error::Runtime("the heat map's counts went missing".into()))?;
        let counts = match kind {
            crate::heatmap::HeatmapKind::Fragments => &fragments,
            crate::heatmap::HeatmapKind::Samples => &samples,
        };
        let image = crate::heatmap::render(counts, view.width, view.height, kind);
        image_io::write_png(&files.temp(path), &image)?;
        let st = crate::heatmap::stats(counts);
        let fs = out
            .report
            .pass_stats("draw")
            .map(|p| p.fragment_shader_invocations.to_string())
            .unwrap_or_else(|| "n/a".into());
        heat_line = Some(format!(
            "heat map ({}): total {} over {} covered pixels, mean {:.2}, max {} → {}; draw pass fragment invocations (pipeline statistics) {fs}",
            kind.title(),
            st.total,
            st.covered,
            st.mean_covered,
            st.max,
            path.display()
        ));
    }
    if let Some(p) = &args.csv {
        let tmp = files.temp(p);
        std::fs::write(&tmp, crate::bench::distribution::csv(&timed))
            .map_err(|e| Error::file(p, format!("writing: {e}")))?;
    }
    image_io::write_png(&files.temp(&output), &out.color)?;
    if let Some(p) = &args.depth_out {
        image_io::write_pfm(&files.temp(p), view.width, view.height, &out.depth)?;
    }
    if let Some(p) = &args.report {
        let json = serde_json::to_string_pretty(&out.report)
            .map_err(|e| Error::Runtime(format!("frame report: {e}")))?;
        let tmp = files.temp(p);
        std::fs::write(&tmp, json).map_err(|e| Error::file(p, format!("writing: {e}")))?;
    }
    drop(renderer);
    drop(frames);
    check_validation(&device)?;
    files.commit()?;
    println!("{}", out.report);
    if let Some(l) = heat_line {
        println!("{l}");
    }
    if !timed.is_empty() {
        println!("{}", crate::bench::distribution::summary(&timed));
    }
    Ok(())
}
