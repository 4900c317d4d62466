//! The `tetradisp` command.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::{Parser, Subcommand};

use tetradisp::bench::perf;
use tetradisp::gpu::{self, Device, DeviceOptions, GpuError, InstanceOptions};
use tetradisp::image_io;
use tetradisp::reference::{exact::ExactReference, metrics};
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::mesh::MeshRenderer;
use tetradisp::render::tetra::{TetraOptions, TetraRenderer, UploadMode};
use tetradisp::render::{FrameView, Renderer};
use tetradisp::scene::file::Subdivisions;
use tetradisp::scene::{load_scene as load_scene_file, presets, Scene};
use tetradisp::shell::Shell;

#[derive(Parser)]
#[command(
    name = "tetradisp",
    version,
    about = "Per-pixel displacement mapping with projected tetrahedra on Vulkan"
)]
struct Cli {
    /// Enable the Khronos validation layer (messages are printed to stderr).
    #[arg(long, global = true)]
    validate: bool,
    /// Physical device index (see `tetradisp devices`); overrides TETRADISP_DEVICE.
    #[arg(long, global = true)]
    device: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List Vulkan devices and what this project depends on.
    Devices {
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// List the built-in scenes.
    Scenes,
    /// Render one frame to PNG (and optionally depth to PFM) and print its frame report.
    Render(RenderArgs),
    /// Sweep configurations (presets, samples, subdivisions, sizes, shells, uploads) over an
    /// orbit of views: GPU time per pass and error against both references; writes
    /// results.json, results.csv, report.md and plot.svg. With no arguments: about a minute.
    Bench(BenchArgs),
    /// The renderer's own performance: decomposition throughput and per-preset frame breakdown.
    Perf {
        #[command(subcommand)]
        what: PerfCommand,
    },
    /// Render the exact tetrahedral reference on the CPU (same shell and surface rule, exact
    /// first root per pixel) to PNG and PFM.
    Reference {
        #[command(flatten)]
        scene: SceneArgs,
        /// exact: the tetrahedral surface solved exactly (CPU); smooth: the continuous
        /// displaced surface P + s·N·D tessellated below half a texel (GPU).
        #[arg(long, value_enum, default_value_t = RefKind::Exact)]
        kind: RefKind,
        #[arg(short, long)]
        output: Option<PathBuf>,
        #[arg(long)]
        depth_out: Option<PathBuf>,
    },
    /// Error metrics between two outputs: depth (PFM) and optionally colour (PNG).
    Compare {
        /// Reference depth (PFM).
        reference: PathBuf,
        /// Tested depth (PFM).
        test: PathBuf,
        /// Reference and tested colour images (PNG), for ꟻLIP and PSNR.
        #[arg(long, num_args = 2, value_names = ["REF_PNG", "TEST_PNG"])]
        images: Option<Vec<PathBuf>>,
        /// Displacement scale s, to report depth errors relative to it.
        #[arg(long)]
        scale: Option<f64>,
        /// Write a heat map of |Δ depth| (magenta: coverage differs).
        #[arg(long)]
        heatmap: Option<PathBuf>,
    },
    /// Build a scene's shell and print its statistics (prisms, tetrahedra, volume, time).
    Shell {
        #[command(flatten)]
        scene: SceneArgs,
    },
}

/// Which scene to use: a built-in preset or a TOML file.
#[derive(clap::Args, Clone)]
struct SceneArgs {
    /// Built-in scene (see `tetradisp scenes`).
    #[arg(long, conflicts_with = "scene")]
    preset: Option<String>,
    /// Scene file (TOML, see README.md).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Image size WIDTHxHEIGHT (overrides the scene).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Ray samples per fragment (overrides the scene).
    #[arg(long)]
    samples: Option<u32>,
    /// The paper's [0, 1] shell instead of tight per-vertex bounds.
    #[arg(long)]
    loose_shell: bool,
}

#[derive(clap::Args)]
struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Colour output (PNG); default `<scene>.png`.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Renderer.
    #[arg(long, value_enum, default_value_t = Mode::Tetra)]
    mode: Mode,
    /// How the per-frame triangles reach the GPU.
    #[arg(long, value_enum, default_value_t = UploadMode::Staged)]
    upload: UploadMode,
    /// Overlay the tetrahedra's edges.
    #[arg(long)]
    wireframe: bool,
    /// Emission order of the tetrahedra (default: front-to-back on GPUs, mesh order on CPU
    /// devices, where early depth is off anyway).
    #[arg(long, value_enum)]
    order: Option<Order>,
    /// Keep tetrahedra that cannot contain the surface (for comparison; same image, slower).
    #[arg(long)]
    keep_empty: bool,
    /// Depth output: view-axis distance per pixel, PFM.
    #[arg(long)]
    depth_out: Option<PathBuf>,
    /// Frame report as JSON.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Frames rendered before the reported one (shader JIT and first-touch memory settle).
    #[arg(long, default_value_t = 3)]
    warmup: usize,
    /// Print the scene as TOML (a file that reproduces it) and exit.
    #[arg(long)]
    dump_scene: bool,
}

#[derive(clap::Args)]
struct BenchArgs {
    #[arg(
        long,
        default_value = "half-donut,crater,head,earth",
        value_delimiter = ','
    )]
    presets: Vec<String>,
    /// Ray samples per fragment.
    #[arg(long, default_value = "2,4,8,16", value_delimiter = ',')]
    samples: Vec<u32>,
    /// Base-mesh subdivisions (plane: n × n quads; cylinder/sphere: n around × n/2 along);
    /// default: each preset's own.
    #[arg(long, value_delimiter = ',')]
    subdivisions: Vec<u32>,
    /// Image sizes WIDTHxHEIGHT.
    #[arg(long, default_value = "320x320", value_delimiter = ',', value_parser = parse_size)]
    sizes: Vec<(u32, u32)>,
    /// Shells: tight and/or loose.
    #[arg(long, default_value = "tight", value_delimiter = ',')]
    shell: Vec<String>,
    /// Multipliers of each preset's displacement scale (thicker shells).
    #[arg(long, default_value = "1", value_delimiter = ',')]
    scale_factors: Vec<f32>,
    #[arg(long, default_value = "staged", value_delimiter = ',', value_enum)]
    upload: Vec<UploadMode>,
    /// Views on the camera orbit.
    #[arg(long, default_value_t = 4)]
    views: usize,
    /// Warm-up frames per view.
    #[arg(long, default_value_t = 3)]
    warmup: usize,
    /// Timed frames per view (views × frames per configuration).
    #[arg(long, default_value_t = 8)]
    frames: usize,
    /// Skip the references (timing only).
    #[arg(long)]
    no_errors: bool,
    #[arg(long, default_value = "bench-out")]
    out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

#[derive(Subcommand)]
enum PerfCommand {
    /// Tetrahedra per second of the per-frame decomposition, on one core and on all cores.
    Decompose {
        /// Presets, comma separated.
        #[arg(long, default_value = "crater,earth", value_delimiter = ',')]
        presets: Vec<String>,
        /// Timed repetitions per configuration (the median is reported).
        #[arg(long, default_value_t = 200)]
        reps: usize,
        /// Also measure each preset re-meshed at these subdivisions (throughput at scale).
        #[arg(long, value_delimiter = ',')]
        subdivisions: Vec<u32>,
    },
    /// Frame breakdown per preset (CPU decomposition, upload, draw, resolve, fragments) and
    /// the ratio to the plain base mesh, interleaved in one run.
    Frames {
        #[arg(
            long,
            default_value = "half-donut,crater,head,earth",
            value_delimiter = ','
        )]
        presets: Vec<String>,
        /// Rounds of interleaving (tetra frames, then mesh frames).
        #[arg(long, default_value_t = 6)]
        rounds: usize,
        /// Frames per renderer per round.
        #[arg(long, default_value_t = 10)]
        frames: usize,
        #[arg(long, value_enum, default_value_t = UploadMode::Staged)]
        upload: UploadMode,
        /// Image size WIDTHxHEIGHT (default: each preset's own, 500x500).
        #[arg(long, value_parser = parse_size)]
        size: Option<(u32, u32)>,
        /// Also write the results as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum RefKind {
    Exact,
    Smooth,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Order {
    FrontToBack,
    Mesh,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum Mode {
    /// The paper's §4: projected tetrahedra with a per-pixel ray cast.
    Tetra,
    /// The plain base mesh, Phong lit (no displacement).
    Mesh,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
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

/// An error in what the user gave us (exit code 2), as opposed to a failure while running.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct InputError(String);

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            let missing_vulkan = e
                .downcast_ref::<GpuError>()
                .is_some_and(GpuError::is_missing_vulkan);
            if missing_vulkan || e.downcast_ref::<InputError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

fn device_options(cli: &Cli) -> DeviceOptions {
    DeviceOptions {
        instance: InstanceOptions {
            validation: cli.validate,
            echo_messages: cli.validate,
        },
        device_index: cli.device,
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match &cli.command {
        Command::Devices { json } => devices(&cli, *json),
        Command::Scenes => {
            for (name, what) in presets::PRESETS {
                println!("{name:12} {what}");
            }
            Ok(())
        }
        Command::Render(args) => render(&cli, args),
        Command::Shell { scene } => shell(scene),
        Command::Perf { what } => perf(&cli, what),
        Command::Bench(args) => bench(&cli, args),
        Command::Reference {
            scene,
            kind,
            output,
            depth_out,
        } => reference(&cli, scene, *kind, output.as_ref(), depth_out.as_ref()),
        Command::Compare {
            reference,
            test,
            images,
            scale,
            heatmap,
        } => compare(reference, test, images.as_deref(), *scale, heatmap.as_ref()),
    }
}

fn devices(cli: &Cli, json: bool) -> anyhow::Result<()> {
    let instance = gpu::instance::Instance::new(&device_options(cli).instance)?;
    let list = gpu::device::enumerate(&instance)?;
    if list.is_empty() {
        return Err(GpuError::NoDevice.into());
    }
    let chosen = gpu::device::choose(&list, cli.device).ok();
    if json {
        let infos: Vec<_> = list.iter().map(|(_, i)| i).collect();
        println!("{}", serde_json::to_string_pretty(&infos)?);
        return Ok(());
    }
    for (_, d) in &list {
        let mark = if Some(d.index) == chosen { "*" } else { " " };
        println!(
            "{mark}[{}] {} ({}, Vulkan {})",
            d.index, d.name, d.device_type, d.api_version
        );
        println!(
            "     driver                 {} — {}",
            d.driver_name, d.driver_info
        );
        println!("     timestampPeriod        {} ns", d.timestamp_period);
        println!("     timestampValidBits     {}", d.timestamp_valid_bits);
        println!("     pipeline statistics    {}", d.pipeline_statistics);
        println!("     geometry shader        {}", d.geometry_shader);
        println!("     tessellation shader    {}", d.tessellation_shader);
        println!("     wireframe (non-solid)  {}", d.fill_mode_non_solid);
        println!(
            "     max fragment inputs    {} components",
            d.max_fragment_input_components
        );
        println!(
            "     max push constants     {} bytes",
            d.max_push_constants_size
        );
        println!(
            "     memory types           {} ({})",
            d.memory_types,
            if d.unified_memory {
                "unified: all device-local + host-visible"
            } else {
                "discrete"
            }
        );
        if !d.usable {
            println!("     (not usable: needs Vulkan 1.3 and a graphics queue)");
        }
    }
    Ok(())
}

fn load_scene(args: &SceneArgs, default_preset: &str) -> anyhow::Result<Scene> {
    let mut scene = match (&args.preset, &args.scene) {
        (_, Some(path)) => load_scene_file(path).map_err(|e| InputError(e.to_string()))?,
        (preset, None) => {
            let name = preset.as_deref().unwrap_or(default_preset);
            presets::preset(name)
                .ok_or_else(|| {
                    InputError(format!(
                        "unknown preset {name:?}; `tetradisp scenes` lists them"
                    ))
                })?
                .map_err(|e| InputError(e.to_string()))?
        }
    };
    if let Some((w, h)) = args.size {
        scene.desc.render.width = w;
        scene.desc.render.height = h;
    }
    if let Some(n) = args.samples {
        if n == 0 || n > 1024 {
            return Err(InputError(format!("--samples {n} must be within 1..=1024")).into());
        }
        scene.desc.render.samples = n;
    }
    if args.loose_shell {
        scene.desc.shell.loose = true;
    }
    Ok(scene)
}

fn frame_view(scene: &Scene) -> FrameView {
    FrameView::from_scene(scene)
}

fn bench(cli: &Cli, a: &BenchArgs) -> anyhow::Result<()> {
    for p in &a.presets {
        preset_scene(p)?;
    }
    let loose = a
        .shell
        .iter()
        .map(|s| match s.as_str() {
            "tight" => Ok(false),
            "loose" => Ok(true),
            other => Err(InputError(format!(
                "--shell {other:?}: expected tight or loose"
            ))),
        })
        .collect::<Result<Vec<_>, _>>()?;
    if a.samples.iter().any(|&n| n == 0 || n > 1024) {
        return Err(InputError("--samples must lie within 1..=1024".into()).into());
    }
    let spec = tetradisp::bench::sweep::SweepSpec {
        presets: a.presets.clone(),
        samples: a.samples.clone(),
        subdivisions: a.subdivisions.clone(),
        sizes: a.sizes.clone(),
        loose,
        scale_factors: a.scale_factors.clone(),
        uploads: a.upload.clone(),
        views: a.views,
        warmup: a.warmup,
        frames: a.frames,
        errors: !a.no_errors,
    };
    let total = spec.presets.len()
        * spec.samples.len()
        * spec.subdivisions.len().max(1)
        * spec.sizes.len()
        * spec.loose.len()
        * spec.uploads.len();
    let device = Device::new(&device_options(cli))?;
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(total as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let results = tetradisp::bench::sweep::run(&device, &spec, |r| {
        bar.set_message(format!(
            "{} N={} {:.1} ms",
            r.preset, r.samples, r.gpu_frame_ms_median
        ));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    tetradisp::bench::report::write_all(&a.out, &spec, &device.info, &results, wall)?;
    print!("{}", std::fs::read_to_string(a.out.join("report.md"))?);
    println!(
        "\nwrote {}/results.json, results.csv, report.md, plot.svg in {wall:.0} s",
        a.out.display()
    );
    Ok(())
}

fn preset_scene(name: &str) -> anyhow::Result<Scene> {
    Ok(presets::preset(name)
        .ok_or_else(|| {
            InputError(format!(
                "unknown preset {name:?}; `tetradisp scenes` lists them"
            ))
        })?
        .map_err(|e| InputError(e.to_string()))?)
}

fn perf(cli: &Cli, what: &PerfCommand) -> anyhow::Result<()> {
    match what {
        PerfCommand::Decompose {
            presets,
            reps,
            subdivisions,
        } => {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            println!("| preset | threads | tetrahedra | PT triangles | ms (median) | M tetrahedra/s | M tetrahedra/s per thread | bytes staged / tetrahedron |");
            println!("|---|---:|---:|---:|---:|---:|---:|---:|");
            let mut scenes = Vec::new();
            for name in presets {
                scenes.push(preset_scene(name)?);
                for &n in subdivisions {
                    let mut desc = presets::preset_desc(name).unwrap();
                    desc.mesh.subdivisions = Some(match desc.mesh.kind {
                        tetradisp::scene::file::MeshKind::Plane => Subdivisions::One(n),
                        _ => Subdivisions::Two([n, n / 2]),
                    });
                    scenes.push(
                        desc.build(&format!("{name}@{n}"), std::path::Path::new("."))
                            .map_err(|e| InputError(e.to_string()))?,
                    );
                }
            }
            for scene in &scenes {
                for threads in [1, cores] {
                    let r = perf::decompose(scene, threads, *reps)?;
                    println!(
                        "| {} | {} | {} | {} | {:.3} | {:.2} | {:.2} | {:.0} |",
                        r.preset,
                        r.threads,
                        r.tetrahedra,
                        r.triangles,
                        r.ms,
                        r.tetrahedra_per_s / 1e6,
                        r.tetrahedra_per_s / 1e6 / threads as f64,
                        r.bytes_staged_per_tetrahedron
                    );
                }
            }
            Ok(())
        }
        PerfCommand::Frames {
            presets,
            rounds,
            frames,
            upload,
            size,
            json,
        } => {
            let device = Device::new(&device_options(cli))?;
            println!(
                "device: {} ({}), {}",
                device.info.name,
                device.info.driver_info,
                if device.instance.validation {
                    "validation ON (slow)"
                } else {
                    "validation off"
                }
            );
            println!("| preset | size | N | tetrahedra | PT triangles | CPU decompose ms | GPU upload ms | GPU draw ms | GPU resolve ms | GPU frame ms (median / p95) | fps (wall) | fragment invocations | fragments / covered px | mesh GPU frame ms | tetra / mesh |");
            println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
            let mut all = Vec::new();
            for name in presets {
                let mut scene = preset_scene(name)?;
                if let Some((w, h)) = size {
                    scene.desc.render.width = *w;
                    scene.desc.render.height = *h;
                }
                let r = perf::frames(&device, &scene, *upload, *rounds, *frames)?;
                println!(
                    "| {} | {}×{} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} / {:.2} | {:.1} | {} | {:.2} | {:.3} | {:.1} |",
                    r.preset,
                    r.width,
                    r.height,
                    r.samples,
                    r.tetrahedra,
                    r.pt_triangles,
                    r.cpu_decompose_ms,
                    r.gpu_upload_ms,
                    r.gpu_draw_ms,
                    r.gpu_resolve_ms,
                    r.gpu_frame_ms,
                    r.gpu_frame_p95_ms,
                    r.wall_fps,
                    r.fragment_invocations,
                    r.fragments_per_covered_pixel,
                    r.mesh_gpu_frame_ms,
                    r.ratio_to_mesh
                );
                all.push(r);
            }
            if let Some(p) = json {
                std::fs::write(p, serde_json::to_string_pretty(&all)?)
                    .with_context(|| format!("writing {}", p.display()))?;
            }
            Ok(())
        }
    }
}

fn reference(
    cli: &Cli,
    args: &SceneArgs,
    kind: RefKind,
    output: Option<&PathBuf>,
    depth_out: Option<&PathBuf>,
) -> anyhow::Result<()> {
    let scene = load_scene(args, "crater")?;
    let heights = scene
        .heights
        .as_ref()
        .ok_or_else(|| InputError(format!("scene {} has no displacement", scene.name)))?;
    if kind == RefKind::Smooth {
        let view = frame_view(&scene);
        let t0 = std::time::Instant::now();
        let fine =
            tetradisp::reference::smooth::tessellate(&scene.mesh, heights, scene.scale(), 0.5);
        let device = Device::new(&device_options(cli))?;
        let mut frames = FrameLoop::new(&device, view.width, view.height)?;
        let mut r = MeshRenderer::new(&device, &frames.ring, &fine)?;
        let out = frames.render_one(&mut r, &view)?;
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let path = output
            .cloned()
            .unwrap_or_else(|| PathBuf::from(format!("{}-smooth.png", scene.name)));
        image_io::write_png(&path, &out.color)?;
        if let Some(p) = depth_out {
            image_io::write_pfm(p, view.width, view.height, &out.depth)?;
        }
        println!(
            "{}: smooth-shell reference, {} triangles, in {ms:.0} ms",
            scene.name,
            fine.triangles.len()
        );
        return Ok(());
    }
    let view = frame_view(&scene);
    let shell = Shell::for_scene(&scene, Some(view.entry_tolerance)).expect("has displacement");
    let t0 = std::time::Instant::now();
    let r = ExactReference::new(&shell, heights, scene.texture.as_ref());
    let img = r.render(&view);
    let ms = t0.elapsed().as_secs_f64() * 1e3;
    let out = output
        .cloned()
        .unwrap_or_else(|| PathBuf::from(format!("{}-reference.png", scene.name)));
    image_io::write_png(&out, &img.color)?;
    if let Some(p) = depth_out {
        image_io::write_pfm(p, img.width, img.height, &img.depth)?;
    }
    let hits = img.depth.iter().filter(|d| d.is_finite()).count();
    println!(
        "{}: exact reference {}×{} in {ms:.0} ms ({} threads), {hits} pixels hit",
        scene.name,
        img.width,
        img.height,
        rayon::current_num_threads()
    );
    Ok(())
}

fn compare(
    reference: &std::path::Path,
    test: &std::path::Path,
    images: Option<&[PathBuf]>,
    scale: Option<f64>,
    heatmap: Option<&PathBuf>,
) -> anyhow::Result<()> {
    let (w, h, a) = image_io::read_pfm(reference).map_err(|e| InputError(e.to_string()))?;
    let (w2, h2, b) = image_io::read_pfm(test).map_err(|e| InputError(e.to_string()))?;
    if (w, h) != (w2, h2) {
        return Err(InputError(format!("sizes differ: {w}×{h} vs {w2}×{h2}")).into());
    }
    let e = metrics::depth_error(&a, &b);
    println!("coverage mismatch {:.3} % | depth over {} pixels hit in both: mean {:.3e}, p99 {:.3e}, max {:.3e}", e.coverage_mismatch_pct, e.hit_both, e.mean, e.p99, e.max);
    if let Some(s) = scale {
        let (m, p, x) = e.relative_to(s);
        println!("relative to s = {s}: mean {m:.3e}, p99 {p:.3e}, max {x:.3e}");
    }
    if let Some([ra, tb]) = images {
        let ia = image::open(ra)
            .map_err(|e| InputError(format!("{}: {e}", ra.display())))?
            .to_rgba8();
        let ib = image::open(tb)
            .map_err(|e| InputError(format!("{}: {e}", tb.display())))?
            .to_rgba8();
        if ia.dimensions() != ib.dimensions() {
            return Err(InputError("images differ in size".into()).into());
        }
        println!(
            "FLIP mean {:.5} | PSNR {:.2} dB",
            metrics::flip_mean(&ia, &ib),
            metrics::psnr(&ia, &ib)
        );
    }
    if let Some(p) = heatmap {
        let max = if e.max > 0.0 {
            e.p99.max(e.max * 0.1) as f32
        } else {
            1.0
        };
        metrics::depth_error_image(&a, &b, w, h, max)
            .save(p)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

fn shell(args: &SceneArgs) -> anyhow::Result<()> {
    let scene = load_scene(args, "crater")?;
    let shell = Shell::for_scene(&scene, None)
        .ok_or_else(|| InputError(format!("scene {} has no displacement", scene.name)))?;
    let st = &shell.stats;
    println!(
        "{}: {} triangles, {} prisms, {} tetrahedra, shell volume {:.6} (bounds: {}), mean thickness {:.6}, built in {:.3} ms",
        scene.name,
        st.triangles,
        st.prisms,
        st.tetrahedra,
        st.volume,
        if scene.desc.shell.loose { "loose [0,1]" } else { "tight" },
        st.mean_thickness,
        st.build_ms
    );
    if scene.mesh_fixes.degenerate_triangles_dropped > 0 {
        println!(
            "  dropped {} degenerate triangles",
            scene.mesh_fixes.degenerate_triangles_dropped
        );
    }
    Ok(())
}

fn make_renderer(
    device: &std::sync::Arc<Device>,
    frames: &FrameLoop,
    scene: &Scene,
    args: &RenderArgs,
) -> anyhow::Result<Box<dyn Renderer>> {
    if args.mode == Mode::Tetra {
        let mut options = TetraOptions::for_device(device, scene.desc.render.samples);
        options.upload = args.upload;
        options.wireframe = args.wireframe;
        if let Some(order) = args.order {
            options.front_to_back = order == Order::FrontToBack;
        }
        if let Some(r) = TetraRenderer::for_scene(device, frames, scene, options, args.keep_empty)?
        {
            return Ok(Box::new(r));
        }
        eprintln!(
            "note: scene {} has no displacement; drawing the plain mesh",
            scene.name
        );
    }
    Ok(Box::new(MeshRenderer::new(
        device,
        &frames.ring,
        &scene.mesh,
    )?))
}

fn render(cli: &Cli, args: &RenderArgs) -> anyhow::Result<()> {
    let scene = load_scene(&args.scene, "crater")?;
    if args.dump_scene {
        print!("{}", scene.desc.to_toml());
        return Ok(());
    }
    let output = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}.png", scene.name)));
    let view = frame_view(&scene);
    let device = Device::new(&device_options(cli))?;
    let mut frames = FrameLoop::new(&device, view.width, view.height)?;
    let mut renderer = make_renderer(&device, &frames, &scene, args)?;
    frames.run(renderer.as_mut(), &view, 0, args.warmup)?;
    let out = frames.render_one(renderer.as_mut(), &view)?;
    image_io::write_png(&output, &out.color)?;
    if let Some(p) = &args.depth_out {
        image_io::write_pfm(p, view.width, view.height, &out.depth)?;
    }
    if let Some(p) = &args.report {
        std::fs::write(p, serde_json::to_string_pretty(&out.report)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    println!("{}", out.report);
    drop(renderer);
    drop(frames);
    let messages = device.instance.log.count();
    if messages > 0 {
        eprintln!("warning: {messages} validation/debug messages (see above)");
    }
    Ok(())
}
