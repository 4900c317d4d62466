//! `tetradisp perf`: decomposition throughput and the per-preset frame breakdown.

use std::path::PathBuf;

use crate::bench::perf;
use crate::cli::output::{self, Kind};
use crate::cli::{check_validation, parse_size, preset_scene, Cli};
use crate::render::method::MethodId;
use crate::render::method::ModeChoice;
use crate::scene::presets;
use crate::{Error, Result};

#[derive(clap::Subcommand)]
pub enum PerfCommand {
    /// Tetrahedra per second of the per-frame decomposition, on one core and on all cores.
    #[command(allow_negative_numbers = true)]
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
    /// Frame breakdown per preset (CPU decomposition, upload, draw, resolve, fragments),
    /// interleaved in one run with the plain base mesh and the ceiling.
    #[command(allow_negative_numbers = true)]
    Frames(FramesArgs),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PerfView {
    Preset,
    Closeup,
    Grazing,
}

#[derive(clap::Args)]
pub struct FramesArgs {
    #[arg(
        long,
        default_value = "half-donut,crater,head,earth",
        value_delimiter = ','
    )]
    presets: Vec<String>,
    /// Rounds: each runs the plain mesh's frames, then every method's (with its ceiling's
    /// and the plain pass's) in an order shuffled from --seed. 6: the fewest whose median
    /// interval reaches 95 %.
    #[arg(long, default_value_t = 6)]
    rounds: usize,
    /// The seed of the rounds' order.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Frames per renderer per round.
    #[arg(long, default_value_t = 10)]
    frames: usize,
    /// Image size WIDTHxHEIGHT (default: each preset's own, 500x500).
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Ray samples per fragment, N, "auto" or "exact" (closed-form intersection per texel cell) (default: each preset's own, auto).
    #[arg(long)]
    samples: Option<crate::scene::Samples>,
    /// With --samples auto: the longest step between samples, in texels (default 1).
    #[arg(long)]
    max_step: Option<f32>,
    /// With --samples N or auto: regula falsi steps after the bracket (`render --secant-steps`).
    #[arg(long, value_name = "K")]
    secant_steps: Option<u32>,
    /// Re-mesh each preset with this many subdivisions.
    #[arg(long)]
    subdivisions: Option<u32>,
    /// The presets' own views, a close-up (field of view narrowed 6×) or a grazing one (the
    /// eye lowered to 8° over the base plane).
    #[arg(long, value_enum, default_value_t = PerfView::Preset)]
    view: PerfView,
    /// Methods, one row each per preset (names as `render --mode`, all, or default: each
    /// preset's own default method, what `render` draws there): each is timed interleaved
    /// with the plain mesh and, for the ray-casting ones, the ceiling.
    #[arg(long, value_parser = crate::cli::values::method_all_or_default(), value_delimiter = ',',
          default_value = "default")]
    modes: Vec<ModeChoice>,
    /// The options of the methods (as `render`'s; each refused for a method that ignores
    /// it). Upload default: direct on unified memory, else staged; reuse default off.
    #[command(flatten)]
    method: crate::cli::render::MethodArgs,
    /// Time each method once per shading (`--shading`'s values), interleaved in the same
    /// rounds: e.g. `--shadings deferred,forward`, the A/B of shading in the ray cast.
    #[arg(long, value_enum, value_delimiter = ',', conflicts_with = "shading")]
    shadings: Vec<crate::render::Shading>,
    /// The shell's mapping (default: each preset's own, affine).
    #[arg(long, value_parser = crate::cli::values::mapping())]
    mapping: Option<crate::shell::Mapping>,
    /// Fly this camera path (JSON keyframes, as `view --record-path` writes) instead of
    /// holding the preset's view: each round's frames of each renderer at equal steps of
    /// its time. One path for every preset of the run.
    #[arg(long, conflicts_with = "view")]
    camera_path: Option<PathBuf>,
    /// Also write the results as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

pub fn run(cli: &Cli, what: &PerfCommand) -> Result<()> {
    match what {
        PerfCommand::Decompose {
            presets,
            reps,
            subdivisions,
        } => decompose(presets, *reps, subdivisions),
        PerfCommand::Frames(args) => frames_table(cli, args),
    }
}

fn decompose(names: &[String], reps: usize, subdivisions: &[u32]) -> Result<()> {
    if reps == 0 {
        return Err(Error::input("--reps must be at least 1"));
    }
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut scenes = Vec::new();
    for name in names {
        scenes.push(preset_scene(name)?);
        for &n in subdivisions {
            let desc = presets::lookup(name)?.with_subdivisions(n);
            scenes.push(desc.build(&format!("{name}@{n}"), std::path::Path::new("."))?);
        }
    }
    crate::say!("| preset | threads | tetrahedra | PT triangles | ms (median) | M tetrahedra/s | M tetrahedra/s per thread | bytes staged / tetrahedron |");
    crate::say!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for scene in &scenes {
        for threads in [1, cores] {
            let r = perf::decompose(scene, threads, reps)?;
            crate::say!(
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

/// The methods `modes` gives `scene` (`ModeChoice::methods_for`): `all` every method the
/// shell renderer builds.
fn scene_methods(modes: &[ModeChoice], scene: &crate::scene::Scene) -> Vec<MethodId> {
    ModeChoice::methods_for(modes, scene, |m| m.info().build.is_some())
}

fn frames_table(cli: &Cli, a: &FramesArgs) -> Result<()> {
    if a.rounds == 0 || a.frames == 0 {
        return Err(Error::input("--rounds and --frames must be at least 1"));
    }
    if let Some(p) = &a.json {
        output::check(p, Kind::Json, "--json")?;
    }
    let mut scenes = Vec::new();
    for name in &a.presets {
        let mut desc = presets::lookup(name)?;
        if let Some(n) = a.subdivisions {
            desc = desc.with_subdivisions(n);
        }
        if let Some((w, h)) = a.size {
            desc.render.width = w;
            desc.render.height = h;
        }
        if let Some(n) = a.samples {
            desc.render.samples = n;
        }
        if let Some(m) = a.max_step {
            desc.render.max_step = m;
        }
        if let Some(k) = a.secant_steps {
            crate::scene::samples::check_secant_steps(k)
                .map_err(|m| Error::input(format!("--{}", m.replace('_', "-"))))?;
            desc.render.secant_steps = k;
        }
        if let Some(m) = a.mapping {
            desc.shell.mapping = m;
        }
        desc.camera = match a.view {
            PerfView::Preset => desc.camera,
            PerfView::Closeup => desc.camera.zoomed(6.0),
            PerfView::Grazing => desc.camera.grazing(8.0),
        };
        let mut label = match a.subdivisions {
            Some(n) => format!("{name}@{n}"),
            None => name.clone(),
        };
        if a.view != PerfView::Preset {
            label = format!("{label} {:?}", a.view).to_lowercase();
        }
        scenes.push(desc.build(&label, std::path::Path::new("."))?);
    }
    // `all`: every method the shell renderer draws (the plain mesh is every row's
    // companion already).
    for choice in &a.modes {
        if let ModeChoice::One(m) = choice {
            if m.info().build.is_none() {
                return Err(Error::input(format!(
                    "--modes {m}: perf frames times the shell renderer's methods (the plain mesh is in every row)"
                )));
            }
        }
    }
    // Each preset's methods (`default` stands for its own), and every option given read by
    // one of them.
    let methods_of: Vec<Vec<MethodId>> =
        scenes.iter().map(|s| scene_methods(&a.modes, s)).collect();
    let mut union: Vec<MethodId> = methods_of.iter().flatten().copied().collect();
    // A ray-casting row's ceiling probe reads the ceiling's options too.
    if union.iter().any(|m| m.info().ray_cast) {
        union.push(MethodId::Ceiling);
    }
    union.sort();
    union.dedup();
    a.method.check_list(&union)?;
    let flight = a
        .camera_path
        .as_deref()
        .map(crate::scene::camera_path::CameraPath::load)
        .transpose()?;
    let device = cli.device()?;
    crate::say!(
        "device: {} ({}), {}",
        device.info.name,
        device.info.driver_info,
        if device.instance.validation {
            "validation ON (slow)"
        } else {
            "validation off"
        }
    );
    crate::say!(
        "{}",
        crate::bench::environment::Environment::of(&device).markdown()
    );
    crate::say!(
        "rounds: {} of {} frames per renderer, the methods of a preset interleaved in an order shuffled from seed {}",
        a.rounds, a.frames, a.seed
    );
    let shape = a.method.ceiling_shape()?;
    if shape != crate::render::CeilingShape::PLAIN {
        crate::say!(
            "ceiling: the layer as a {g} × {g} grid ({} triangles), a {}-texel segment a pixel",
            2 * shape.grid * shape.grid,
            shape.texels,
            g = shape.grid
        );
    }
    if let (Some(p), Some(f)) = (&a.camera_path, &flight) {
        crate::say!(
            "flight: {} ({} keyframes over {:.2} s), each renderer's {} frames a round at equal steps of it",
            p.display(),
            f.keyframes.len(),
            f.duration(),
            a.frames
        );
    }
    crate::say!("| preset | method | size | N | tetrahedra | frustum-culled | PT triangles | CPU decompose ms | GPU decompose ms (M tetrahedra/s) | GPU upload ms | GPU draw ms | GPU resolve ms | GPU frame ms median [95 % CI] / p95 | warm-up frames | outliers | fps (wall) | fragments / covered px (heat map) | hits / covered px | samples / covered px | texel fetches / covered px | pipeline-statistics FS invocations (lavapipe: per 4×4 block) | per covered px | resolve fragments | mesh GPU frame ms | method / mesh [95 % CI] | ceiling frame ms (draw, resolve) | method / ceiling [95 % CI] | plain full-screen pass ms | resolve / plain | shading |");
    crate::say!(
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"
    );
    let mut all = Vec::new();
    // perf frames' defaults: the device's upload, every frame decomposes (no reuse).
    use crate::render::RenderOptions;
    let defaults = RenderOptions {
        reuse: false,
        ..RenderOptions::for_device(&device)
    };
    let mut breakdowns = Vec::new();
    for (scene, methods) in scenes.iter().zip(&methods_of) {
        let mut rows = Vec::new();
        for &m in methods {
            let options = a.method.apply(m, defaults)?;
            if a.shadings.is_empty() {
                rows.push((options, a.method.keep_empty));
            }
            for &shading in &a.shadings {
                rows.push((RenderOptions { shading, ..options }, a.method.keep_empty));
            }
        }
        // The methods that cannot draw this scene are left out of its rows, with the reason.
        let rows: Vec<_> = rows
            .into_iter()
            .filter(|(o, _)| match (o.method.info().applies)(scene) {
                Ok(()) => true,
                Err(why) => {
                    eprintln!(
                        "note: perf frames: --mode {} skips {}: {why}",
                        o.method, scene.name
                    );
                    false
                }
            })
            .collect();
        breakdowns.extend(perf::frames(
            &device,
            scene,
            &rows,
            a.rounds,
            a.frames,
            flight.as_ref(),
            a.seed,
        )?);
    }
    for r in breakdowns {
        // NaN: a figure the row has none of (no ceiling for a baseline, no resolve for a
        // method shading in the ray cast).
        let interval = |(lo, hi): (f64, f64)| {
            if lo.is_nan() {
                String::new()
            } else {
                format!("[{lo:.2}, {hi:.2}]")
            }
        };
        let fixed = |x: f64, digits: usize| {
            if x.is_nan() {
                "–".to_string()
            } else {
                format!("{x:.digits$}")
            }
        };
        let work = |f: fn(&crate::bench::work::WorkCounts) -> f64| {
            r.work
                .as_ref()
                .map_or("–".to_string(), |w| format!("{:.2}", f(w)))
        };
        crate::say!(
            "| {} | {} | {}×{} | {} | {} | {} | {} | {:.3} | {:.3} ({:.1}) | {:.3} | {:.3} | {} | {:.2} {} / {:.2} | {} | {}{} | {:.1} | {} | {} | {} | {} | {} | {:.2} | {} | {:.3} | {:.1} {} | {} ({}, {}) | {} {} | {} | {} | {} |",
            r.preset,
            r.method,
            r.width,
            r.height,
            r.samples,
            r.tetrahedra,
            r.frustum_culled,
            r.pt_triangles,
            r.cpu_decompose_ms,
            r.gpu_decompose_ms,
            if r.gpu_decompose_ms > 0.0 {
                r.tetrahedra as f64 / (r.gpu_decompose_ms * 1e3)
            } else {
                0.0
            },
            r.gpu_upload_ms,
            r.gpu_draw_ms,
            fixed(r.gpu_resolve_ms, 3),
            r.gpu_frame_ms,
            interval(r.gpu_frame_ms_interval),
            r.gpu_frame_p95_ms,
            r.warmup_frames,
            r.outliers,
            if r.noisy { " (noisy)" } else { "" },
            r.wall_fps,
            work(|w| w.fragments_per_covered_pixel),
            work(|w| w.hits_per_covered_pixel),
            work(|w| w.samples_per_covered_pixel),
            work(|w| w.texel_fetches_per_covered_pixel),
            r.fragment_invocations,
            r.fragments_per_covered_pixel,
            r.resolve_fragment_invocations,
            r.mesh_gpu_frame_ms,
            r.ratio_to_mesh,
            interval(r.ratio_to_mesh_interval),
            fixed(r.ceiling_gpu_frame_ms, 2),
            fixed(r.ceiling_gpu_draw_ms, 2),
            fixed(r.ceiling_gpu_resolve_ms, 2),
            fixed(r.ratio_to_ceiling, 2),
            interval(r.ratio_to_ceiling_interval),
            fixed(r.plain_pass_ms, 2),
            fixed(r.resolve_over_plain, 2),
            r.shading
        );
        all.push(r);
    }
    check_validation(&device)?;
    if let Some(p) = &a.json {
        // The rows with the run's environment, as `tetradisp diff` reads them.
        let text = serde_json::to_string_pretty(&serde_json::json!({
            "kind": "perf frames",
            "environment": crate::bench::environment::Environment::of(&device),
            "rows": all,
        }))
        .map_err(|e| Error::Runtime(format!("perf results: {e}")))?;
        let mut files = output::Outputs::default();
        std::fs::write(files.temp(p), text).map_err(|e| Error::file(p, format!("writing: {e}")))?;
        files.commit()?;
    }
    Ok(())
}
