//! The soak: many tetrahedral frames with an orbiting camera, the process's resident memory
//! sampled along the way. A leak of a few hundred bytes a frame shows over 10,000 frames;
//! the frame contexts must recycle everything.

use std::sync::Arc;

use glam::{Quat, Vec3};
use serde::Serialize;

use crate::gpu::Device;
use crate::render::frame_loop::FrameLoop;
use crate::render::FrameView;
use crate::render::{RenderOptions, ShellRenderer};
use crate::scene::Scene;
use crate::{Error, Result};

/// Frames before the baseline sample: JIT compilation, allocator pools and the rings' first
/// growth happen in the first frames (measured: RSS settles within ~50 frames).
pub const WARMUP_FRAMES: usize = 100;

#[derive(Clone, Debug, Serialize)]
pub struct RssSample {
    pub frame: usize,
    pub rss_kb: u64,
}

#[derive(Clone, Debug, Serialize)]
pub struct SoakReport {
    pub preset: String,
    pub frames: usize,
    pub width: u32,
    pub height: u32,
    pub samples: Vec<RssSample>,
    /// RSS after the warm-up and at the end, and the growth per frame between them.
    pub baseline_kb: u64,
    pub last_kb: u64,
    pub growth_bytes_per_frame: f64,
    pub validation_messages: usize,
    pub wall_s: f64,
}

/// Resident set size of this process (Linux: /proc/self/status), in kB.
pub fn rss_kb() -> Result<u64> {
    let status = std::fs::read_to_string("/proc/self/status")
        .map_err(|e| Error::Runtime(format!("/proc/self/status: {e}")))?;
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .ok_or_else(|| Error::Runtime("no VmRSS in /proc/self/status".into()))
}

/// Renders `frames` frames of `scene` (after the warm-up) while the camera orbits once per
/// 360 frames, sampling RSS `points` times.
pub fn run(
    device: &Arc<Device>,
    scene: &Scene,
    frames: usize,
    points: usize,
    mut progress: impl FnMut(usize),
) -> Result<SoakReport> {
    let base = FrameView::from_scene(scene);
    let mut fl = FrameLoop::new(device, base.width, base.height)?;
    let method = crate::render::MethodId::default_for(scene).0;
    let options = RenderOptions::for_device(device).with_method(method);
    let mut r = ShellRenderer::for_scene(device, &fl, scene, options, false)?
        .ok_or_else(|| Error::input(format!("{} has no displacement", scene.name)))?;
    let target = Vec3::from(base.camera.target);
    let eye = Vec3::from(base.camera.eye) - target;
    let view_at = |k: usize| {
        let mut v = base;
        let q = Quat::from_rotation_y(std::f32::consts::TAU * (k % 360) as f32 / 360.0);
        v.camera.eye = (target + q * eye).into();
        v
    };
    let t0 = std::time::Instant::now();
    for k in 0..WARMUP_FRAMES {
        fl.frame(&mut r, &view_at(k), false)?;
    }
    fl.ring.finish()?;
    let every = (frames / points.max(1)).max(1);
    let mut samples = vec![RssSample {
        frame: 0,
        rss_kb: rss_kb()?,
    }];
    for k in 0..frames {
        fl.frame(&mut r, &view_at(WARMUP_FRAMES + k), false)?;
        if (k + 1) % every == 0 || k + 1 == frames {
            fl.ring.finish()?;
            samples.push(RssSample {
                frame: k + 1,
                rss_kb: rss_kb()?,
            });
            progress(k + 1);
        }
    }
    fl.ring.finish()?;
    let (baseline_kb, last_kb) = (samples[0].rss_kb, samples.last().map_or(0, |s| s.rss_kb));
    Ok(SoakReport {
        preset: scene.name.clone(),
        frames,
        width: base.width,
        height: base.height,
        growth_bytes_per_frame: (last_kb as f64 - baseline_kb as f64) * 1024.0
            / frames.max(1) as f64,
        samples,
        baseline_kb,
        last_kb,
        validation_messages: device.instance.log.count(),
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
