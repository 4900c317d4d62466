//! `tetradisp perf`: decomposition throughput and the per-preset frame breakdown.

use std::path::PathBuf;

use crate::bench::perf;
use crate::cli::output::{self, Kind};
use crate::cli::{check_validation, parse_size, preset_scene, Cli};
use crate::render::tetra::UploadMode;
use crate::scene::presets;
use crate::{Error, Result};

#[derive(clap::Subcommand)]
pub enum PerfCommand {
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

pub fn run(cli: &Cli, what: &PerfCommand) -> Result<()> {
    match what {
        PerfCommand::Decompose {
            presets,
            reps,
            subdivisions,
        } => decompose(presets, *reps, subdivisions),
        PerfCommand::Frames {
            presets,
            rounds,
            frames,
            upload,
            size,
            json,
        } => frames_table(
            cli,
            presets,
            *rounds,
            *frames,
            *upload,
            *size,
            json.as_ref(),
        ),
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
    println!("| preset | threads | tetrahedra | PT triangles | ms (median) | M tetrahedra/s | M tetrahedra/s per thread | bytes staged / tetrahedron |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for scene in &scenes {
        for threads in [1, cores] {
            let r = perf::decompose(scene, threads, reps)?;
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

#[allow(clippy::too_many_arguments)]
fn frames_table(
    cli: &Cli,
    names: &[String],
    rounds: usize,
    frames: usize,
    upload: UploadMode,
    size: Option<(u32, u32)>,
    json: Option<&PathBuf>,
) -> Result<()> {
    if rounds == 0 || frames == 0 {
        return Err(Error::input("--rounds and --frames must be at least 1"));
    }
    if let Some(p) = json {
        output::check(p, Kind::Json, "--json")?;
    }
    let mut scenes = Vec::new();
    for name in names {
        let mut scene = preset_scene(name)?;
        if let Some((w, h)) = size {
            scene.desc.render.width = w;
            scene.desc.render.height = h;
        }
        scenes.push(scene);
    }
    let device = cli.device()?;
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
    for scene in &scenes {
        let r = perf::frames(&device, scene, upload, rounds, frames)?;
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
    check_validation(&device)?;
    if let Some(p) = json {
        let text = serde_json::to_string_pretty(&all)
            .map_err(|e| Error::Runtime(format!("perf results: {e}")))?;
        std::fs::write(p, text).map_err(|e| Error::file(p, format!("writing: {e}")))?;
    }
    Ok(())
}
