//! The one frame loop every renderer and benchmark runs in.

use std::sync::Arc;

use ash::vk;

use crate::gpu::frames::{FrameRing, RetiredFrame, DEFAULT_FRAMES_IN_FLIGHT};
use crate::gpu::swapchain::{Acquired, Swapchain};
use crate::gpu::target::OffscreenTarget;
use crate::gpu::timing::FrameReport;
use crate::gpu::Device;
use crate::render::{FrameView, Renderer};
use crate::{Error, Result};

pub struct FrameLoop {
    pub device: Arc<Device>,
    pub ring: FrameRing,
    pub target: OffscreenTarget,
}

/// What a renderer is sized for: the frames' extent and how many are in flight. A renderer
/// built for one loop's shape draws in any loop of that shape.
#[derive(Clone, Copy, Debug)]
pub struct FrameShape {
    pub extent: vk::Extent2D,
    pub frames_in_flight: usize,
}

/// Pixels copied over the presented image after the blit (the viewer's HUD): `width` ×
/// `height` texels in the swapchain's byte order, at (x, y).
pub struct Overlay {
    pub pixels: Vec<u32>,
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

/// What a single rendered frame gives back.
pub struct RenderOutput {
    pub color: image::RgbaImage,
    /// View-axis distance per pixel, row 0 at the top, +inf where nothing was drawn.
    pub depth: Vec<f32>,
    pub report: FrameReport,
}

impl RenderOutput {
    fn from_retired(r: RetiredFrame) -> Option<Self> {
        let rb = r.readback?;
        Some(Self {
            color: rb.color,
            depth: rb.depth,
            report: r.report,
        })
    }
}

/// Begins a frame of `ring` and records `renderer`'s frame into `target`, leaving the
/// "record" CPU scope open for what the caller adds (a read-back, a present).
fn begin_recorded<'a>(
    ring: &'a mut FrameRing,
    target: &OffscreenTarget,
    renderer: &mut dyn Renderer,
    view: &FrameView,
) -> Result<(crate::gpu::frames::Frame<'a>, Option<RetiredFrame>)> {
    let (mut frame, retired) = ring.begin()?;
    frame.set_uniforms(&view.uniforms())?;
    frame.cpu().begin("prepare");
    let prepared = renderer.prepare(&mut frame, view);
    frame.cpu().end();
    prepared?;
    frame.cpu().begin("record");
    renderer.record(&mut frame, target, view);
    Ok((frame, retired))
}

impl FrameLoop {
    pub fn new(device: &Arc<Device>, width: u32, height: u32) -> Result<Self> {
        Self::with_frames_in_flight(device, width, height, DEFAULT_FRAMES_IN_FLIGHT)
    }

    pub fn with_frames_in_flight(
        device: &Arc<Device>,
        width: u32,
        height: u32,
        frames_in_flight: usize,
    ) -> Result<Self> {
        // Colour and depth (4 + 4 bytes), a renderer's G-buffer (16) and a read-back of
        // colour and depth per frame in flight (8 each): checked before anything is made.
        let pixels = width as u64 * height as u64;
        device.check_budget(
            pixels * (4 + 4 + 16 + 8 * frames_in_flight.max(1) as u64),
            &format!("a {width}×{height} frame (its size: --size, or [render] width and height)"),
        )?;
        Ok(Self {
            device: device.clone(),
            ring: FrameRing::new(device, frames_in_flight)?,
            target: OffscreenTarget::new(device, width, height)?,
        })
    }

    pub fn shape(&self) -> FrameShape {
        FrameShape {
            extent: self.target.extent,
            frames_in_flight: self.ring.frames_in_flight(),
        }
    }

    /// Records and submits one frame (with a read-back of its target when asked); returns
    /// what an earlier frame of the same context gave back, if one retired.
    pub fn frame(
        &mut self,
        renderer: &mut dyn Renderer,
        view: &FrameView,
        readback: bool,
    ) -> Result<Option<RetiredFrame>> {
        crate::gpu::capture::before_frame();
        let (mut frame, retired) = begin_recorded(&mut self.ring, &self.target, renderer, view)?;
        if readback {
            frame.read_back(&self.target, view.camera.near, view.camera.far)?;
        }
        frame.cpu().end();
        frame.submit()?;
        crate::gpu::capture::after_frame()?;
        Ok(retired)
    }

    /// Records and submits one frame and shows it in `swapchain`: the frame `frame` draws,
    /// then the blit into the acquired image (GPU scope "present") and `overlay`'s copy
    /// (scope "hud"), then the present. `instead`: texels (RGBA8 sRGB, the frame's size)
    /// shown in place of the frame's colour, which is drawn all the same (the viewer's heat
    /// map). Where the swapchain is out of date or the window minimised, the frame is drawn
    /// offscreen only and `shown` is false (the caller re-creates the swapchain).
    pub fn present_frame(
        &mut self,
        renderer: &mut dyn Renderer,
        view: &FrameView,
        swapchain: &mut Swapchain,
        overlay: Option<&Overlay>,
        instead: Option<&[u32]>,
    ) -> Result<(Option<RetiredFrame>, bool)> {
        crate::gpu::capture::before_frame();
        let (mut frame, retired) = begin_recorded(&mut self.ring, &self.target, renderer, view)?;
        let acquired = if swapchain.ready() && !swapchain.stale {
            swapchain.acquire()?
        } else {
            Acquired::OutOfDate
        };
        let shown = match acquired {
            Acquired::Image { index, semaphore } => {
                frame.breadcrumb("present");
                frame.gpu_begin("present");
                let extent = self.target.extent;
                let texels = extent.width as usize * extent.height as usize;
                let instead = instead.filter(|t| t.len() == texels);
                if let Some(t) = instead {
                    let staged = frame.stage::<u32>(t.len())?;
                    staged.data.copy_from_slice(t);
                    let (buffer, offset) = (staged.region.buffer, staged.region.offset);
                    self.target.record_color_upload(frame.cmd(), buffer, offset);
                }
                swapchain.record_blit(
                    frame.cmd(),
                    self.target.color.raw(),
                    extent,
                    index,
                    instead.is_some(),
                );
                frame.gpu_end();
                if let Some(o) = overlay {
                    let staged = frame.stage::<u32>(o.pixels.len())?;
                    staged.data.copy_from_slice(&o.pixels);
                    frame.gpu_begin("hud");
                    swapchain.record_overlay(
                        frame.cmd(),
                        index,
                        staged.region.buffer,
                        staged.region.offset,
                        (o.x, o.y, o.width, o.height),
                    );
                    frame.gpu_end();
                }
                swapchain.record_to_present(frame.cmd(), index);
                frame.cpu().end();
                frame.submit_presenting(Some((
                    semaphore,
                    vk::PipelineStageFlags2::ALL_TRANSFER,
                    swapchain.rendered(index),
                )))?;
                swapchain.present(index)?;
                true
            }
            Acquired::OutOfDate => {
                swapchain.stale = true;
                frame.cpu().end();
                frame.submit()?;
                false
            }
        };
        crate::gpu::capture::after_frame()?;
        Ok((retired, shown))
    }

    /// Draws one frame of `view` and waits for it, outside the capture hooks and timings
    /// anyone keeps: what builds the pipelines a renderer compiles on first use (the
    /// viewer's background builds). Returns the frame's report.
    pub fn warm(&mut self, renderer: &mut dyn Renderer, view: &FrameView) -> Result<FrameReport> {
        let (mut frame, _) = begin_recorded(&mut self.ring, &self.target, renderer, view)?;
        frame.cpu().end();
        frame.submit()?;
        self.ring
            .finish()?
            .pop()
            .map(|r| r.report)
            .ok_or_else(|| Error::Runtime("the warm-up frame did not retire".into()))
    }

    /// Renders `warmup + frames` frames through the ring and returns the reports of the
    /// last `frames`, in order.
    pub fn run(
        &mut self,
        renderer: &mut dyn Renderer,
        view: &FrameView,
        warmup: usize,
        frames: usize,
    ) -> Result<Vec<FrameReport>> {
        self.run_views(renderer, std::slice::from_ref(view), warmup, frames)
    }

    /// As [`Self::run`], frame i drawing `views[i % len]` (a camera flight: `perf frames
    /// --camera-path`), counted from the first kept frame.
    pub fn run_views(
        &mut self,
        renderer: &mut dyn Renderer,
        views: &[FrameView],
        warmup: usize,
        frames: usize,
    ) -> Result<Vec<FrameReport>> {
        assert!(!views.is_empty(), "run_views needs a view");
        let mut reports = Vec::with_capacity(frames);
        let first_kept = self.ring_next() + warmup as u64;
        for i in 0..warmup + frames {
            let view = &views[(i + views.len() - warmup % views.len()) % views.len()];
            if let Some(r) = self.frame(renderer, view, false)? {
                if r.report.frame >= first_kept {
                    reports.push(r.report);
                }
            }
        }
        reports.extend(
            self.ring
                .finish()?
                .into_iter()
                .map(|r| r.report)
                .filter(|r| r.frame >= first_kept),
        );
        Ok(reports)
    }

    fn ring_next(&self) -> u64 {
        self.ring.next_frame()
    }

    /// Renders one frame, reads back colour and depth, and waits for it.
    pub fn render_one(
        &mut self,
        renderer: &mut dyn Renderer,
        view: &FrameView,
    ) -> Result<RenderOutput> {
        let mut out = None;
        if let Some(r) = self.frame(renderer, view, true)? {
            out = RenderOutput::from_retired(r);
        }
        for r in self.ring.finish()? {
            if let Some(o) = RenderOutput::from_retired(r) {
                out = Some(o);
            }
        }
        out.ok_or_else(|| Error::Runtime("the frame's read-back went missing".into()))
    }

    /// Renders one frame per view, up to the ring's depth in flight, each read back:
    /// outputs in view order.
    pub fn render_many(
        &mut self,
        renderer: &mut dyn Renderer,
        views: &[FrameView],
    ) -> Result<Vec<RenderOutput>> {
        let mut out = Vec::with_capacity(views.len());
        for v in views {
            if let Some(r) = self.frame(renderer, v, true)? {
                out.extend(RenderOutput::from_retired(r));
            }
        }
        out.extend(
            self.ring
                .finish()?
                .into_iter()
                .filter_map(RenderOutput::from_retired),
        );
        out.sort_by_key(|o| o.report.frame);
        Ok(out)
    }
}
