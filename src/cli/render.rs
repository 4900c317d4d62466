//! `tetradisp render`: one frame (after warm-up frames) to PNG/PFM and its frame report.

use std::path::PathBuf;
use std::sync::Arc;

use crate::cli::output::{self, Kind, Outputs};
use crate::cli::{check_validation, load_scene, values, Cli, SceneArgs};
use crate::gpu::Device;
use crate::image_io;
use crate::render::core::instrument::Instrument;
use crate::render::core::InnerLayerDraw;
use crate::render::frame_loop::FrameLoop;
use crate::render::mesh::MeshRenderer;
use crate::render::method::{
    BaselineSettings, MethodId, Opt, PomRefine, UploadMode, POM_MAX_STEPS,
};
use crate::render::{FrameView, RenderOptions, Renderer, ShellRenderer};
use crate::scene::Scene;
use crate::{Error, Result};

#[derive(clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Colour output (PNG); default `<scene>.png`.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// The draw method (one of the table in README's "Methods"; default traverse, or tetra
    /// for a mesh the traversal cannot walk).
    #[arg(long, value_parser = values::method())]
    pub mode: Option<MethodId>,
    #[command(flatten)]
    pub method: MethodArgs,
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
    #[arg(long, value_parser = values::heatmap_kind())]
    pub heatmap: Option<crate::heatmap::HeatmapKind>,
    /// Where the heat map goes (default `<output>-<kind>.png`).
    #[arg(long)]
    pub heatmap_out: Option<PathBuf>,
    /// Print the scene as TOML (a file that reproduces it) and exit.
    #[arg(long)]
    pub dump_scene: bool,
    /// Render the camera of this flight (JSON keyframes, `view --record-path`) at
    /// --path-time instead of the scene's.
    #[arg(long, requires = "path_time")]
    pub camera_path: Option<PathBuf>,
    /// Seconds into --camera-path (a keyframe's own time gives its camera exactly).
    #[arg(long, requires = "camera_path")]
    pub path_time: Option<f64>,
}

/// The options that only some methods read (each method's row of `render::method::METHODS`
/// lists its own); one given to a method that ignores it exits 2. Shared by `render` and
/// `perf frames`.
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct MethodArgs {
    /// tetra: how the per-frame triangles reach the GPU (default staged).
    #[arg(long, value_parser = values::upload())]
    pub upload: Option<UploadMode>,
    /// Overlay the tetrahedra's edges.
    #[arg(long)]
    pub wireframe: bool,
    /// tetra: emission order of the tetrahedra (default front-to-back).
    #[arg(long, value_enum)]
    pub order: Option<Order>,
    /// Keep tetrahedra that cannot contain the surface (for comparison; same image, slower).
    #[arg(long)]
    pub keep_empty: bool,
    /// tetra: draw the retained decomposition while the view does not change, on|off (no
    /// decomposition, no upload; default on for render, off for perf frames, whose frames
    /// share one view).
    #[arg(long, value_parser = clap::builder::BoolishValueParser::new(), value_name = "on|off")]
    pub reuse: Option<bool>,
    /// tetra: classify every tetrahedron, without culling clusters outside the frustum first.
    #[arg(long)]
    pub no_frustum_cull: bool,
    /// tetra, tetra-gpu, traverse: march the whole segment, without clipping it to its
    /// prism's height range first; slab: without skipping the air above the relief through
    /// the cell pyramid first (same image, more samples).
    #[arg(long)]
    pub no_height_clip: bool,
    /// Smooth mapping: hand points that a prism's own map places beyond its edges over to the
    /// neighbour prism (on|off, default on). Off misses parts of the relief on coarse meshes.
    #[arg(long, value_parser = clap::builder::BoolishValueParser::new(), value_name = "on|off")]
    pub handover: Option<bool>,
    /// traverse: when a closed shell's inner layer is drawn: skip (where none of its walks
    /// can win: the eye outside the volume it encloses; the default), draw (every frame),
    /// never (diagnostic: not even with the eye inside).
    #[arg(long, value_enum, value_name = "skip|draw|never")]
    pub inner_layer: Option<InnerLayerDraw>,
    /// Where the hits are shaded: auto (in the ray cast for the methods with about one
    /// fragment a covered pixel: traverse, slab, pom, ceiling; else in a resolve over the
    /// G-buffer; the default), deferred (always the resolve), forward (always the ray cast;
    /// not with a colour texture).
    #[arg(long, value_enum, value_name = "auto|deferred|forward")]
    pub shading: Option<crate::render::Shading>,
    /// ceiling (and perf frames' ceiling probes): the full-screen layer as an N × N grid of
    /// squares, two triangles each (default 1), pricing what a method drawn on small faces
    /// pays for partial 4×4 blocks.
    #[arg(long, value_name = "N")]
    pub ceiling_grid: Option<u32>,
    /// ceiling (and perf frames' ceiling probes): the segment every pixel marches, in
    /// texels of the map's width (default 4), to match a method's samples a pixel.
    #[arg(long, value_name = "TEXELS")]
    pub ceiling_texels: Option<f32>,
    #[command(flatten)]
    pub baseline: BaselineArgs,
}

impl MethodArgs {
    /// The options the user gave (for `MethodInfo::check`).
    pub fn given(&self) -> Vec<Opt> {
        let b = &self.baseline;
        [
            (self.upload.is_some(), Opt::Upload),
            (self.wireframe, Opt::Wireframe),
            (self.order.is_some(), Opt::Order),
            (self.keep_empty, Opt::KeepEmpty),
            (self.reuse.is_some(), Opt::Reuse),
            (self.no_frustum_cull, Opt::FrustumCull),
            (self.no_height_clip, Opt::HeightClip),
            (self.handover.is_some(), Opt::Handover),
            (self.inner_layer.is_some(), Opt::InnerLayer),
            (
                self.ceiling_grid.is_some() || self.ceiling_texels.is_some(),
                Opt::CeilingShape,
            ),
            (b.px_per_edge.is_some(), Opt::PxPerEdge),
            (b.pom_min.is_some() || b.pom_max.is_some(), Opt::PomSteps),
            (b.pom_refine.is_some(), Opt::PomRefine),
        ]
        .into_iter()
        .filter_map(|(given, o)| given.then_some(o))
        .collect()
    }

    /// That `method` reads every option given, and the knobs' values.
    pub fn check(&self, method: MethodId) -> Result<()> {
        method.info().check(&self.given()).map_err(Error::input)?;
        self.ceiling_shape()?;
        self.baseline.settings().map(|_| ())
    }

    /// The ceiling's layer as given (`CeilingShape::PLAIN` where not).
    pub fn ceiling_shape(&self) -> Result<crate::render::CeilingShape> {
        let plain = crate::render::CeilingShape::PLAIN;
        crate::render::CeilingShape::new(
            self.ceiling_grid.unwrap_or(plain.grid),
            self.ceiling_texels.unwrap_or(plain.texels),
        )
        .map_err(Error::input)
    }

    /// For a list of methods (`--modes`): every option given is read by at least one of them
    /// (the others ignore it, as their rows say), and the knobs' values.
    pub fn check_list(&self, methods: &[MethodId]) -> Result<()> {
        for o in self.given() {
            if !methods.iter().any(|m| m.info().accepts(o)) {
                let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
                return Err(Error::input(format!(
                    "{} has no effect with --modes {}: no method of the list reads it",
                    o.flag(),
                    names.join(",")
                )));
            }
        }
        self.ceiling_shape()?;
        self.baseline.settings().map(|_| ())
    }

    /// `base` (the command's defaults) with the options given applied for `method` (checked
    /// against its row, or for a list by `check_list`, first).
    pub fn apply(&self, method: MethodId, base: RenderOptions) -> Result<RenderOptions> {
        let mut o = base.with_method(method);
        o.settings = self.baseline.settings()?;
        o.upload = self.upload.unwrap_or(base.upload);
        o.wireframe = self.wireframe;
        o.reuse = self.reuse.unwrap_or(base.reuse);
        o.frustum_cull = !self.no_frustum_cull;
        o.height_clip = !self.no_height_clip;
        if let Some(h) = self.handover {
            o.handover = h;
        }
        o.inner_layer = self.inner_layer.unwrap_or(base.inner_layer);
        o.shading = self.shading.unwrap_or(base.shading);
        o.ceiling = self.ceiling_shape()?;
        if let Some(order) = self.order {
            o.front_to_back = order == Order::FrontToBack;
        }
        Ok(o)
    }
}

/// The baselines' quality knobs (`render::method`: tess, pom).
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct BaselineArgs {
    /// tess: target projected length of a generated edge, pixels (default 8; levels are
    /// clamped to the device's maxTessellationGenerationLevel).
    #[arg(long, value_name = "PX")]
    pub px_per_edge: Option<f32>,
    /// pom: linear steps at normal incidence (default 8).
    #[arg(long)]
    pub pom_min: Option<u32>,
    /// pom: linear steps at grazing incidence (default 32).
    #[arg(long)]
    pub pom_max: Option<u32>,
    /// pom: how the bracketing steps are refined (default secant).
    #[arg(long, value_parser = values::pom_refine())]
    pub pom_refine: Option<PomRefine>,
}

impl BaselineArgs {
    pub fn settings(&self) -> Result<BaselineSettings> {
        let d = BaselineSettings::default();
        let px_per_edge = self.px_per_edge.unwrap_or(d.px_per_edge);
        let (pom_min, pom_max) = (
            self.pom_min.unwrap_or(d.pom_min),
            self.pom_max.unwrap_or(d.pom_max),
        );
        if !(px_per_edge.is_finite() && px_per_edge > 0.0) {
            return Err(Error::input(format!(
                "--px-per-edge {px_per_edge}: must be a positive number of pixels"
            )));
        }
        if pom_min == 0 || pom_max < pom_min || pom_max > POM_MAX_STEPS {
            return Err(Error::input(format!(
                "--pom-min {pom_min} --pom-max {pom_max}: need 1 ≤ min ≤ max ≤ {POM_MAX_STEPS} \
                 (one step per texel along the largest map's diagonal)"
            )));
        }
        Ok(BaselineSettings {
            px_per_edge,
            pom_min,
            pom_max,
            pom_refine: self.pom_refine.unwrap_or(d.pom_refine),
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Order {
    FrontToBack,
    Mesh,
}

/// The shell renderer `args` ask for; None for `--mode mesh` or a scene without
/// displacement (said on stderr).
pub fn make_shell_renderer(
    device: &Arc<Device>,
    frames: &FrameLoop,
    scene: &Scene,
    args: &RenderArgs,
    mode: MethodId,
) -> Result<Option<ShellRenderer>> {
    args.method.check(mode)?;
    // render's defaults: the staged upload on every device (what `--upload` has always
    // defaulted to here, unlike perf frames' device default), reuse on.
    let defaults = RenderOptions {
        upload: UploadMode::Staged,
        reuse: true,
        ..RenderOptions::for_device(device)
    };
    let options = args.method.apply(mode, defaults)?;
    if mode.info().build.is_none() {
        return Ok(None);
    }
    if let Some(r) =
        ShellRenderer::for_scene(device, frames, scene, options, args.method.keep_empty)?
    {
        return Ok(Some(r));
    }
    eprintln!(
        "note: scene {} has no displacement; drawing the plain mesh",
        scene.name
    );
    Ok(None)
}

/// What a render draws with: the shell renderer (whose instruments the heat map reads) or
/// the plain mesh.
enum Drawn {
    Shell(Box<ShellRenderer>),
    Mesh(Box<MeshRenderer>),
}

impl Drawn {
    fn renderer(&mut self) -> &mut dyn Renderer {
        match self {
            Drawn::Shell(r) => r.as_mut(),
            Drawn::Mesh(m) => m.as_mut(),
        }
    }
}

/// `<output stem>-<kind>.png` beside the colour output.
pub(crate) fn default_heatmap_path(
    output: &std::path::Path,
    kind: crate::heatmap::HeatmapKind,
) -> PathBuf {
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

/// The method a command draws `scene` with: `--mode`, else the default for its mesh
/// ([`MethodId::default_for`], said on stderr where it falls back to the projected
/// tetrahedra).
pub fn resolve_mode(mode: Option<MethodId>, scene: &Scene) -> MethodId {
    if let Some(m) = mode {
        return m;
    }
    let (m, why) = MethodId::default_for(scene);
    if let Some(why) = why {
        eprintln!(
            "note: drawing {} with --mode {}: the default --mode {} cannot walk this mesh \
             ({why})",
            scene.name,
            m.info().name,
            MethodId::DEFAULT.info().name
        );
    }
    m
}

/// `MethodArgs::check` for the method `resolve_mode` gave: where the command chose it (no
/// `--mode`), a refused option's error also says so.
pub fn check_chosen(method: &MethodArgs, mode: MethodId, named: bool) -> Result<()> {
    mode.info().check(&method.given()).map_err(|e| {
        if named {
            Error::input(e)
        } else {
            Error::input(format!(
                "{e} (no --mode was given, so the default --mode {} was chosen: name the \
                 method the option is for)",
                mode.info().name
            ))
        }
    })?;
    method.check(mode)
}

pub fn run(cli: &Cli, args: &RenderArgs) -> Result<()> {
    let mut scene = load_scene(&args.scene, "crater")?;
    let mode = resolve_mode(args.mode, &scene);
    if let (Some(p), Some(t)) = (&args.camera_path, args.path_time) {
        if !t.is_finite() {
            return Err(Error::input(format!(
                "--path-time {t}: a finite time in seconds"
            )));
        }
        scene.desc.camera = crate::scene::camera_path::CameraPath::load(p)?.camera_at(t);
    }
    if args.dump_scene {
        crate::say_inline!("{}", scene.desc.to_toml());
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
        mode.info().check(&[Opt::Heatmap]).map_err(Error::input)?;
    }
    // Checked before any work, also where the scene turns out to have no displacement.
    check_chosen(&args.method, mode, args.mode.is_some())?;
    let mut outputs: Vec<(&str, &std::path::Path)> = vec![("-o", output.as_path())];
    for (flag, p) in [
        ("--depth-out", args.depth_out.as_deref()),
        ("--report", args.report.as_deref()),
        ("--csv", args.csv.as_deref()),
        ("--heatmap-out", heatmap_path.as_deref()),
        ("--trace", cli.trace.as_deref()),
    ] {
        if let Some(p) = p {
            outputs.push((flag, p));
        }
    }
    output::check_distinct(&outputs)?;
    let view = FrameView::from_scene(&scene);
    let device = cli.device()?;
    crate::gpu::capture::comment(&format!(
        "scene: {}; method: {}; samples: {}; size: {}x{}; switches: {:?}",
        scene.name,
        mode.info().name,
        scene.desc.render.samples,
        view.width,
        view.height,
        device.switches
    ));
    let mut frames = FrameLoop::new(&device, view.width, view.height)?;
    let mut drawn = match make_shell_renderer(&device, &frames, &scene, args, mode)? {
        Some(r) => Drawn::Shell(Box::new(r)),
        None if args.heatmap.is_some() => {
            return Err(Error::input(format!(
                "--heatmap: scene {} has no displacement",
                scene.name
            )))
        }
        None => Drawn::Mesh(Box::new(MeshRenderer::new(
            &device,
            &frames.ring,
            &scene.mesh,
        )?)),
    };
    frames.run(drawn.renderer(), &view, 0, args.warmup)?;
    let timed = frames.run(drawn.renderer(), &view, 0, args.frames)?;
    if let (Some(_), Drawn::Shell(r)) = (args.heatmap, &mut drawn) {
        r.set_instrument(Some(Instrument::Heatmap), view.width, view.height)?;
    }
    let out = frames.render_one(drawn.renderer(), &view)?;
    let mut files = Outputs::default();
    let mut heat_line = None;
    if let (Some(kind), Some(path), Drawn::Shell(shell)) = (args.heatmap, &heatmap_path, &drawn) {
        let (fragments, samples) = shell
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
    // The method drawn, which the command may have chosen itself (`resolve_mode`), or the
    // plain mesh of a scene without displacement.
    let drawn_name = match &drawn {
        Drawn::Shell(_) => mode.info().name,
        Drawn::Mesh(_) => MethodId::Mesh.info().name,
    };
    // Where the hits were shaded (`--shading`); the plain mesh shades its own fragments.
    let shading = match &drawn {
        Drawn::Shell(r) if r.shades_in_cast() => "in the ray cast",
        Drawn::Shell(_) => "in the resolve",
        Drawn::Mesh(_) => "per fragment",
    };
    if let Some(p) = &args.report {
        let mut value = serde_json::to_value(&out.report)
            .map_err(|e| Error::Runtime(format!("frame report: {e}")))?;
        if let Some(fields) = value.as_object_mut() {
            fields.insert("method".into(), drawn_name.into());
            fields.insert("shading".into(), shading.into());
        }
        let json = serde_json::to_string_pretty(&value)
            .map_err(|e| Error::Runtime(format!("frame report: {e}")))?;
        let tmp = files.temp(p);
        std::fs::write(&tmp, json).map_err(|e| Error::file(p, format!("writing: {e}")))?;
    }
    drop(drawn);
    drop(frames);
    check_validation(&device)?;
    let written = files.commit()?;
    let chosen = if args.mode.is_none() {
        " (no --mode given)"
    } else {
        ""
    };
    crate::say!("method: {drawn_name}{chosen}, shaded {shading}");
    crate::say!("{}", out.report);
    if let Some(l) = heat_line {
        crate::say!("{l}");
    }
    if !timed.is_empty() {
        crate::say!("{}", crate::bench::distribution::summary(&timed));
    }
    crate::say!("{}", output::wrote(&written));
    crate::say!("{}", next_commands(args, &scene.name, &output));
    Ok(())
}

/// One line of what to run next on the same scene: the viewer, time against error (presets),
/// and the exact reference to judge this image by.
fn next_commands(args: &RenderArgs, name: &str, output: &std::path::Path) -> String {
    let mut pick = match (&args.scene.preset, &args.scene.scene) {
        (_, Some(file)) => format!("--scene {}", file.display()),
        (Some(p), None) => format!("--preset {p}"),
        (None, None) => format!("--preset {name}"),
    };
    if let Some((w, h)) = args.scene.size {
        pick += &format!(" --size {w}x{h}");
    }
    // The method, where one was named: without it the commands draw the default one.
    let mode = |m: MethodId| format!(" --mode {}", m.info().name);
    let again_mode = args.mode.map(mode).unwrap_or_default();
    let view_mode = args
        .mode
        .filter(|m| m.info().build.is_some())
        .map(mode)
        .unwrap_or_default();
    let bench = if args.scene.scene.is_none() {
        format!("`tetradisp bench --presets {name}` (time against error) · ")
    } else {
        String::new()
    };
    let (depth, again) = match &args.depth_out {
        Some(d) => (d.display().to_string(), String::new()),
        None => {
            let d = output.with_extension("pfm").display().to_string();
            let again = format!(
                "`tetradisp render {pick}{again_mode} -o {} --depth-out {d}`, ",
                output.display()
            );
            (d, again)
        }
    };
    format!(
        "next: `tetradisp view {pick}{view_mode}` (interactive; X11 or xvfb-run) · {bench}`tetradisp reference {pick} -o ref.png --depth-out ref.pfm`, {again}`tetradisp compare ref.pfm {depth} --images ref.png {}` (how far this image is from the exact surface)",
        output.display()
    )
}
