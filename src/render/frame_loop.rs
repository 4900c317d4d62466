//! The one frame loop every renderer and benchmark runs in.

use std::sync::Arc;

use crate::gpu::frames::FrameRing;
use crate::gpu::target::OffscreenTarget;
use crate::gpu::timing::FrameReport;
use crate::gpu::{Device, GpuError};
use crate::render::{FrameView, Renderer};

pub struct FrameLoop {
    pub device: Arc<Device>,
    pub ring: FrameRing,
    pub target: OffscreenTarget,
}

/// What a single rendered frame gives back.
pub struct RenderOutput {
    pub color: image::RgbaImage,
    /// View-axis distance per pixel, row 0 at the top, +inf where nothing was drawn.
    pub depth: Vec<f32>,
    pub report: FrameReport,
}

impl FrameLoop {
    pub fn new(device: &Arc<Device>, width: u32, height: u32) -> Result<Self, GpuError> {
        Ok(Self {
            device: device.clone(),
            ring: FrameRing::new(device)?,
            target: OffscreenTarget::new(device, width, height)?,
        })
    }

    /// Records and submits one frame; returns the report of an earlier frame that retired.
    pub fn frame(
        &mut self,
        renderer: &mut dyn Renderer,
        view: &FrameView,
        readback: bool,
    ) -> anyhow::Result<Option<FrameReport>> {
        let (mut frame, retired) = self.ring.begin()?;
        frame.set_uniforms(&view.uniforms());
        frame.cpu().begin("prepare");
        let prepared = renderer.prepare(&mut frame, view);
        frame.cpu().end();
        prepared?;
        frame.cpu().begin("record");
        let cmd = frame.cmd();
        renderer.record(&mut frame, &self.target, view);
        if readback {
            frame.gpu_begin("readback");
            self.target.record_readback(cmd);
            frame.gpu_end();
        }
        frame.cpu().end();
        frame.submit()?;
        Ok(retired)
    }

    /// Renders `warmup + frames` frames through the ring (two in flight) and returns the
    /// reports of the last `frames`, in order.
    pub fn run(
        &mut self,
        renderer: &mut dyn Renderer,
        view: &FrameView,
        warmup: usize,
        frames: usize,
    ) -> anyhow::Result<Vec<FrameReport>> {
        let mut reports = Vec::new();
        for _ in 0..warmup + frames {
            reports.extend(self.frame(renderer, view, false)?);
        }
        reports.extend(self.ring.finish()?);
        Ok(reports.split_off(reports.len().saturating_sub(frames)))
    }

    /// Renders one frame and reads back colour and depth.
    pub fn render_one(
        &mut self,
        renderer: &mut dyn Renderer,
        view: &FrameView,
    ) -> anyhow::Result<RenderOutput> {
        // Earlier frames in flight retire first, so the read-back is this frame's.
        self.ring.finish()?;
        self.frame(renderer, view, true)?;
        let report = self.ring.finish()?.pop().expect("the frame just submitted");
        Ok(RenderOutput {
            color: self.target.read_color(),
            depth: self.target.read_depth(view.camera.near, view.camera.far),
            report,
        })
    }
}
