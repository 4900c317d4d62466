//! `tetradisp soak`: thousands of frames with validation (synchronisation included) on,
//! resident memory sampled along the way; fails on growth or on any validation message.

use crate::cli::{load_scene, Cli, SceneArgs};
use crate::diagnose::soak;
use crate::gpu::{Device, DeviceOptions, InstanceOptions};
use crate::{Error, Result};

#[derive(clap::Args)]
pub struct SoakArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Frames after the warm-up.
    #[arg(long, default_value_t = 10_000)]
    pub frames: usize,
    /// RSS samples along the run.
    #[arg(long, default_value_t = 20)]
    pub points: usize,
    /// Largest growth accepted, bytes per frame (the leak this guards against grew by
    /// ~700,000).
    #[arg(long, default_value_t = 1024.0)]
    pub max_growth: f64,
}

pub fn run(cli: &Cli, args: &SoakArgs) -> Result<()> {
    let mut scene = load_scene(&args.scene, "crater")?;
    if args.scene.size.is_none() {
        scene.desc.render.width = 64;
        scene.desc.render.height = 64;
    }
    check(args)?;
    // Validation is the point of a soak: always on, with synchronisation validation.
    let device = Device::new(&DeviceOptions {
        instance: InstanceOptions {
            validation: true,
            modes: cli.validate.clone().unwrap_or_default(),
            echo_messages: true,
            surface_extensions: Vec::new(),
        },
        device_index: cli.device,
        switches: cli.switches(),
        swapchain: false,
    })?;
    cli.arm_capture(&device)?;
    eprintln!(
        "soak: {} at {}×{}, {} frames after {} warm-up, validation + synchronisation validation on",
        scene.name,
        scene.desc.render.width,
        scene.desc.render.height,
        args.frames,
        soak::WARMUP_FRAMES
    );
    let r = soak::run(&device, &scene, args.frames, args.points, |k| {
        eprint!("\r{k}/{} frames", args.frames);
    })?;
    eprintln!();
    crate::say!("| frame | RSS MB |");
    crate::say!("|---:|---:|");
    for s in &r.samples {
        crate::say!("| {} | {:.1} |", s.frame, s.rss_kb as f64 / 1024.0);
    }
    crate::say!(
        "{} frames in {:.0} s: RSS {:.1} MB after warm-up, {:.1} MB at the end, {:+.1} bytes/frame; {} validation messages",
        r.frames,
        r.wall_s,
        r.baseline_kb as f64 / 1024.0,
        r.last_kb as f64 / 1024.0,
        r.growth_bytes_per_frame,
        r.validation_messages
    );
    if r.validation_messages > 0 {
        return Err(Error::Runtime(format!(
            "{} validation messages (printed above)",
            r.validation_messages
        )));
    }
    if r.growth_bytes_per_frame > args.max_growth {
        return Err(Error::Runtime(format!(
            "resident memory grew {:.0} bytes per frame (limit {})",
            r.growth_bytes_per_frame, args.max_growth
        )));
    }
    Ok(())
}

/// The soak's own arguments, before any work: the growth is a line fitted through the RSS
/// samples, so it needs at least two samples, each at least a frame apart; a limit that is
/// NaN would accept everything and a negative one nothing.
fn check(args: &SoakArgs) -> Result<()> {
    if !(args.max_growth.is_finite() && args.max_growth >= 0.0) {
        return Err(Error::input(format!(
            "--max-growth {}: must be a finite number of bytes per frame, ≥ 0",
            args.max_growth
        )));
    }
    if args.points < 2 {
        return Err(Error::input(format!(
            "--points {}: the growth is fitted through the samples, so at least 2",
            args.points
        )));
    }
    if args.frames < args.points {
        return Err(Error::input(format!(
            "--frames {} --points {}: need at least one frame per sample",
            args.frames, args.points
        )));
    }
    Ok(())
}
