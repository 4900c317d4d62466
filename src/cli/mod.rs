//! The `tetradisp` command line: argument definitions and one module per command. Each
//! command checks what it can before any work starts (scene, sizes, output paths), runs the
//! library, and writes its outputs under temporary names renamed at the end, so a failed run
//! leaves nothing half-written. Errors are `crate::Error`; user errors exit with code 2.

pub mod bench;
pub mod compare;
pub mod devices;
pub mod diff;
pub mod output;
pub mod perf;
pub mod probe;
pub mod reference;
pub mod render;
pub mod shaders;
pub mod shell;
pub mod soak;
pub mod stress;
pub mod values;
pub mod view;

use std::path::PathBuf;
use std::sync::Arc;

use clap::{Parser, Subcommand};

use crate::gpu::{Device, DeviceOptions, InstanceOptions};
use crate::scene::{load_scene as load_scene_file, presets, Scene};
use crate::{Error, Result};

// Numbers may be negative on every command (`--device -1`, `--pixel -1,5`): they reach the
// flag's own parser, whose message names the flag, instead of clap's "unexpected argument".
#[derive(Parser)]
#[command(
    allow_negative_numbers = true,
    name = "tetradisp",
    version,
    about = "Per-pixel displacement mapping with projected tetrahedra on Vulkan"
)]
pub struct Cli {
    /// Enable the Khronos validation layer (messages are printed to stderr; any message makes
    /// the command exit non-zero). Bare `--validate` adds synchronisation validation;
    /// `--validate=sync,gpu-assisted,best-practices` names the features.
    #[arg(long, global = true, value_parser = values::validation_mode(), num_args = 0..=1,
          require_equals = true, value_delimiter = ',', default_missing_value = "sync",
          value_name = "MODES")]
    pub validate: Option<Vec<crate::gpu::ValidationMode>>,
    /// Driver switch: drop the ray cast's conservative-depth layout (`depth_less`).
    #[arg(long, global = true)]
    pub no_conservative_depth: bool,
    /// Driver switch (diagnostic): force early fragment tests on the ray cast. The depth
    /// test then uses the front face, so the image is not the surface.
    #[arg(long, global = true)]
    pub early_fragment_tests: bool,
    /// Driver switch: fragments that miss demote to helpers (`demote`) instead of
    /// terminating.
    #[arg(long, global = true)]
    pub no_terminate: bool,
    /// Write a Chrome trace-event JSON (Perfetto, chrome://tracing): CPU scopes per thread,
    /// rayon workers included, and GPU scopes on the same clock (calibrated per frame where
    /// the device has VK_EXT_calibrated_timestamps).
    #[arg(long, global = true, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// RenderDoc frame capture of frames FRAMES (an index N or a range A-B, from 0, counted
    /// over every frame the command draws, warm-up included) into FILE (default
    /// `<command>-frame<N>.rdc`); render, bench, perf frames and soak. Needs the process
    /// started under RenderDoc (`renderdoccmd capture -w -d . tetradisp …`).
    #[arg(long, global = true, value_name = "FRAMES[:FILE]")]
    pub capture: Option<crate::gpu::capture::CaptureRequest>,
    /// Physical device index (see `tetradisp devices`); overrides TETRADISP_DEVICE.
    #[arg(long, global = true)]
    pub device: Option<usize>,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// List Vulkan devices and what this project depends on.
    #[command(allow_negative_numbers = true)]
    Devices {
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// List the built-in scenes.
    #[command(allow_negative_numbers = true)]
    Scenes,
    /// Render one frame to PNG (and optionally depth to PFM) and print its frame report.
    #[command(allow_negative_numbers = true)]
    Render(render::RenderArgs),
    /// Sweep configurations (presets, samples, subdivisions, sizes, shells, uploads) over an
    /// orbit of views: GPU time per pass and error against both references; writes
    /// results.json, results.csv, report.md and plot.svg. With no arguments: about a minute.
    #[command(allow_negative_numbers = true)]
    Bench(bench::BenchArgs),
    /// The renderer's own performance: decomposition throughput and per-preset frame breakdown.
    #[command(allow_negative_numbers = true)]
    Perf {
        #[command(subcommand)]
        what: perf::PerfCommand,
    },
    /// Render a reference: the exact tetrahedral surface solved on the CPU, or the smooth
    /// displaced surface tessellated on the GPU, to PNG and PFM.
    #[command(allow_negative_numbers = true)]
    Reference(reference::ReferenceArgs),
    /// Error metrics between two outputs: depth (PFM) and optionally colour (PNG).
    #[command(allow_negative_numbers = true)]
    Compare(compare::CompareArgs),
    /// Two timing results (`perf frames --json`) side by side: per shared configuration the
    /// frame-time ratio B/A with its 95 % interval and a verdict (faster, slower, no change).
    Diff(diff::DiffArgs),
    /// Thousands of frames with an orbiting camera under validation (synchronisation
    /// included): resident memory must stay flat and the layers silent.
    #[command(allow_negative_numbers = true)]
    Soak(soak::SoakArgs),
    /// The stress suite: adversarial scenes (grazing, inside, thin, thick, negative, tiny,
    /// huge, bad input) and the outcome each must have, at full size.
    #[command(allow_negative_numbers = true)]
    Stress(stress::StressArgs),
    /// Every tetrahedron fragment on one pixel's ray, as the GPU ran it: front and back
    /// points, each sample's h − D, the hit, the depth test, and the exact root beside them.
    #[command(allow_negative_numbers = true)]
    Probe(probe::ProbeArgs),
    /// The shaders: SPIR-V of every stage to a folder (--dump-spirv DIR) and each pipeline's
    /// executable statistics from the driver (--stats, VK_KHR_pipeline_executable_properties).
    #[command(allow_negative_numbers = true)]
    Shaders(shaders::ShadersArgs),
    /// The interactive viewer: a window showing the frame `render` writes, every method and
    /// switch on a key, a HUD with live GPU timings, scripted input for tests and demos.
    #[command(allow_negative_numbers = true)]
    View(view::ViewArgs),
    /// Build a scene's shell and print its statistics (prisms, tetrahedra, volume, time).
    #[command(allow_negative_numbers = true)]
    Shell {
        #[command(flatten)]
        scene: SceneArgs,
    },
}

/// Which scene to use: a built-in preset or a TOML file.
#[derive(clap::Args, Clone)]
pub struct SceneArgs {
    /// Built-in scene (see `tetradisp scenes`).
    #[arg(long, conflicts_with = "scene")]
    pub preset: Option<String>,
    /// Scene file (TOML, see README.md).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Image size WIDTHxHEIGHT (overrides the scene).
    #[arg(long, value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Ray samples per fragment: N, or "auto" (from the segment's length in texels;
    /// overrides the scene).
    #[arg(long)]
    pub samples: Option<crate::scene::Samples>,
    /// How the ray meets the height map: "sampled" (the --samples rule) or "exact" (the
    /// segment walked through the texel cells, closed-form root per cell; the same as
    /// --samples exact).
    #[arg(long, value_enum)]
    pub intersect: Option<Intersect>,
    /// With --samples auto: the longest step between samples, in texels (default 1).
    #[arg(long)]
    pub max_step: Option<f32>,
    /// With --samples auto: the most samples a fragment takes (default 64).
    #[arg(long)]
    pub max_samples: Option<u32>,
    /// With --samples N or auto: regula falsi steps inside the bracket of the first sign
    /// change, one height sample each per hit (0: the paper's single secant step).
    #[arg(long, value_name = "K")]
    pub secant_steps: Option<u32>,
    /// The paper's [0, 1] shell instead of tight per-vertex bounds.
    #[arg(long)]
    pub loose_shell: bool,
    /// How points inside a prism map to texture space: "affine" per tetrahedron (the paper)
    /// or "smooth" (through the prism's smooth shell; overrides the scene).
    #[arg(long, value_parser = values::mapping())]
    pub mapping: Option<crate::shell::Mapping>,
    /// Split base triangles until each one's tetrahedral distortion is at most E·s (the
    /// alternative to --mapping smooth; see README).
    #[arg(long, value_name = "E")]
    pub refine_to: Option<f32>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Intersect {
    Sampled,
    Exact,
}

/// Parses WIDTHxHEIGHT within the renderer's limits.
pub fn parse_size(s: &str) -> std::result::Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("size {s:?} is not WIDTHxHEIGHT"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("bad width in {s:?}"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("bad height in {s:?}"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(format!("size {s:?} must be between 1x1 and 16384x16384"));
    }
    Ok((w, h))
}

impl Cli {
    pub fn device_options(&self) -> DeviceOptions {
        DeviceOptions {
            instance: InstanceOptions {
                validation: self.validate.is_some(),
                modes: self.validate.clone().unwrap_or_default(),
                echo_messages: self.validate.is_some(),
                surface_extensions: Vec::new(),
            },
            device_index: self.device,
            switches: self.switches(),
            swapchain: false,
        }
    }

    /// The driver-debugging switches the command line turned on.
    pub fn switches(&self) -> crate::gpu::switches::DriverSwitches {
        crate::gpu::switches::DriverSwitches {
            no_conservative_depth: self.no_conservative_depth,
            early_fragment_tests: self.early_fragment_tests,
            no_terminate: self.no_terminate,
        }
    }

    /// The device the command runs on.
    pub fn device(&self) -> Result<Arc<Device>> {
        let device = Device::new(&self.device_options())?;
        self.arm_capture(&device)?;
        Ok(device)
    }

    /// Attaches `--capture` to `device`'s instance (exit 2 without RenderDoc); every
    /// command that makes its own device for a frame loop calls it.
    pub fn arm_capture(&self, device: &Device) -> Result<()> {
        let Some(request) = &self.capture else {
            return Ok(());
        };
        let first = request.frames.start;
        let comments = format!(
            "tetradisp {}\ncommand line: {}\ndevice: {} ({})",
            env!("CARGO_PKG_VERSION"),
            std::env::args().collect::<Vec<_>>().join(" "),
            device.info.name,
            device.info.driver_info
        );
        crate::gpu::capture::arm(
            request.clone(),
            device.instance.raw.handle(),
            &PathBuf::from(format!("{}-frame{first}.rdc", self.command.name())),
            comments,
        )
    }
}

impl Command {
    /// The command's name as typed (for messages and default file names).
    pub fn name(&self) -> &'static str {
        match self {
            Command::Devices { .. } => "devices",
            Command::Scenes => "scenes",
            Command::Render(_) => "render",
            Command::Bench(_) => "bench",
            Command::Perf {
                what: perf::PerfCommand::Frames(_),
            } => "perf-frames",
            Command::Perf { .. } => "perf",
            Command::Reference(_) => "reference",
            Command::Compare(_) => "compare",
            Command::Diff(_) => "diff",
            Command::Soak(_) => "soak",
            Command::Stress(_) => "stress",
            Command::Probe(_) => "probe",
            Command::Shaders(_) => "shaders",
            Command::Shell { .. } => "shell",
            Command::View(_) => "view",
        }
    }

    /// Whether the command runs a frame loop that `--capture` can bracket.
    pub fn runs_frames(&self) -> bool {
        matches!(
            self,
            Command::Render(_)
                | Command::View(_)
                | Command::Bench(_)
                | Command::Soak(_)
                | Command::Perf {
                    what: perf::PerfCommand::Frames(_)
                }
        )
    }
}

/// A built-in scene by name (the one preset lookup of the command line).
pub fn preset_scene(name: &str) -> Result<Scene> {
    Ok(presets::scene(name)?)
}

/// The scene `args` name (default preset `default_preset`) with its overrides applied.
pub fn load_scene(args: &SceneArgs, default_preset: &str) -> Result<Scene> {
    let mut scene = match (&args.preset, &args.scene) {
        (_, Some(path)) => load_scene_file(path)?,
        (preset, None) => preset_scene(preset.as_deref().unwrap_or(default_preset))?,
    };
    if let Some((w, h)) = args.size {
        scene.desc.render.width = w;
        scene.desc.render.height = h;
    }
    if let Some(n) = args.samples {
        scene.desc.render.samples = n;
    }
    match (args.intersect, args.samples) {
        (Some(Intersect::Exact), Some(n)) if n != crate::scene::Samples::Exact => {
            return Err(Error::input(format!(
                "--intersect exact takes no samples, but --samples {n} was given"
            )));
        }
        (Some(Intersect::Sampled), Some(crate::scene::Samples::Exact)) => {
            return Err(Error::input(
                "--intersect sampled --samples exact: exact is the other intersection; give \
                 --samples N|auto with --intersect sampled, or --intersect exact alone",
            ));
        }
        (Some(Intersect::Exact), _) => scene.desc.render.samples = crate::scene::Samples::Exact,
        (Some(Intersect::Sampled), None)
            if scene.desc.render.samples == crate::scene::Samples::Exact =>
        {
            scene.desc.render.samples = crate::scene::file::RenderDesc::default().samples;
        }
        _ => {}
    }
    let r = &mut scene.desc.render;
    r.max_step = args.max_step.unwrap_or(r.max_step);
    r.max_samples = args.max_samples.unwrap_or(r.max_samples);
    crate::scene::file::check_adaptive(r.max_step, r.max_samples)
        .map_err(|m| Error::input(format!("--{}", m.replace('_', "-"))))?;
    r.secant_steps = args.secant_steps.unwrap_or(r.secant_steps);
    crate::scene::samples::check_secant_steps(r.secant_steps)
        .map_err(|m| Error::input(format!("--{}", m.replace('_', "-"))))?;
    if args.loose_shell {
        scene.desc.shell.loose = true;
    }
    if let Some(m) = args.mapping {
        scene.desc.shell.mapping = m;
    }
    if let Some(e) = args.refine_to {
        scene
            .refine(e)
            .map_err(|m| Error::input(format!("--refine-to {m}")))?;
    }
    Ok(scene)
}

/// After a command that used the device: under `--validate`, any validation message is a
/// failure (the messages were printed as they came).
pub fn check_validation(device: &Device) -> Result<()> {
    let n = device.instance.log.count();
    if device.instance.validation && n > 0 {
        return Err(Error::Runtime(format!(
            "{n} validation message(s) under --validate (printed above)"
        )));
    }
    Ok(())
}

/// Runs the parsed command (recording a trace around it under `--trace`).
pub fn run(cli: &Cli) -> Result<()> {
    if let Some(request) = &cli.capture {
        if !cli.command.runs_frames() {
            return Err(Error::input(format!(
                "--capture: `{}` draws no frames to capture (render, bench, perf frames and soak do)",
                cli.command.name()
            )));
        }
        if let Some(f) = &request.file {
            output::check(f, output::Kind::Rdc, "--capture")?;
        }
    }
    run_with_trace(cli)?;
    if let Some(done) = crate::gpu::capture::finish() {
        let (written, path) = done?;
        std::fs::rename(&written, &path)
            .map_err(|e| Error::file(&path, format!("moving RenderDoc's capture here: {e}")))?;
        eprintln!(
            "capture: {} (open it with qrenderdoc, or replay it with python3-renderdoc)",
            path.display()
        );
    }
    Ok(())
}

fn run_with_trace(cli: &Cli) -> Result<()> {
    let Some(path) = &cli.trace else {
        return run_command(cli);
    };
    output::check(path, output::Kind::Json, "--trace")?;
    crate::trace::enable();
    // One transaction: the command's files are renamed with the trace's, or not at all.
    output::defer_commits();
    if let Err(e) = run_command(cli) {
        output::discard_deferred();
        return Err(e);
    }
    let (events, threads) = crate::trace::take();
    let alignment = crate::trace::alignment();
    let mut files = output::Outputs::default();
    // Errors name the user's path, not the temporary's.
    let written = crate::trace::json_text(&events, &threads, &alignment).and_then(|text| {
        std::fs::write(files.temp(path), text)
            .map_err(|e| Error::file(path, format!("writing: {e}")))
    });
    if let Err(e) = written {
        output::discard_deferred();
        return Err(e);
    }
    output::commit_deferred(files)?;
    let gpu = events
        .iter()
        .filter(|e| e.pid == crate::trace::GPU_PID && e.tid == 0)
        .count();
    eprintln!(
        "trace: {} events ({gpu} GPU scopes, {} threads) → {}; GPU clock: {}",
        events.len(),
        threads.len(),
        path.display(),
        alignment_line(&alignment)
    );
    Ok(())
}

fn alignment_line(a: &crate::trace::ClockAlignment) -> String {
    if a.calibrations == 0 {
        return if a.method.is_empty() {
            "no GPU frames".into()
        } else {
            a.method.clone()
        };
    }
    let ppm = if a.span_s > 0.0 {
        a.drift_ns as f64 / (a.span_s * 1e3)
    } else {
        0.0
    };
    format!(
        "{} calibrations, max deviation {} ns, drift {} ns over {:.3} s ({ppm:.2} ppm)",
        a.calibrations, a.max_deviation_ns, a.drift_ns, a.span_s
    )
}

fn run_command(cli: &Cli) -> Result<()> {
    match &cli.command {
        Command::Devices { json } => devices::run(cli, *json),
        Command::Scenes => {
            for (name, what) in presets::PRESETS {
                crate::say!("{name:12} {what}");
            }
            Ok(())
        }
        Command::Render(args) => render::run(cli, args),
        Command::Shell { scene } => shell::run(scene),
        Command::View(args) => view::run(cli, args),
        Command::Perf { what } => perf::run(cli, what),
        Command::Bench(args) => bench::run(cli, args),
        Command::Reference(args) => reference::run(cli, args),
        Command::Compare(args) => compare::run(args),
        Command::Diff(args) => diff::run(args),
        Command::Soak(args) => soak::run(cli, args),
        Command::Stress(args) => stress::run(cli, args),
        Command::Probe(args) => probe::run(cli, args),
        Command::Shaders(args) => shaders::run(cli, args),
    }
}
