//! One turn of the viewer's loop: the script's due events, live reload, a flight's camera,
//! a finished background build swapped in, and the frame drawn and presented with the HUD
//! (and, under the heat map or on a counting frame, the ray cast's counters read back).

use std::time::Instant;

use winit::event_loop::{ActiveEventLoop, ControlFlow};

use super::camera::OrbitCamera;
use super::live::{counts_work, WorkCounts};
use super::App;
use crate::render::FrameView;
use crate::Result;

/// With the heat map off, one frame in this many is drawn with the ray cast's counters on
/// (and left out of the HUD's timings), so the HUD's work counts follow the view.
const COUNT_EVERY: u64 = 60;

/// A heat map's counts coloured as `render --heatmap` colours them (against their own
/// maximum), as RGBA8 texels for the offscreen target.
fn heat_rgba(counts: &[u32]) -> Vec<u32> {
    let max = counts.iter().copied().max().unwrap_or(0);
    counts
        .iter()
        .map(|&c| {
            let [r, g, b] = crate::heatmap::color(c, max);
            u32::from_le_bytes([r, g, b, 255])
        })
        .collect()
}

impl App {
    /// Swaps in a build that finished, and starts the one asked for meanwhile.
    pub(super) fn land_build(&mut self) -> Result<()> {
        let view = self.view;
        let Some(live) = self.live.as_mut() else {
            return Ok(());
        };
        if let Some(m) = live.land(false)? {
            eprintln!("view: {m}");
            self.note = Some(m);
            if let Some(what) = live.again.take() {
                live.request(&self.config.scene, self.method, view, what);
            }
        }
        Ok(())
    }

    pub(super) fn draw(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let due = match &mut self.config.script {
            Some(s) => s.due(self.tick),
            None => Vec::new(),
        };
        self.tick += 1;
        for e in due {
            self.apply(event_loop, e)?;
        }
        if self.finished {
            return Ok(());
        }
        if self.tick.is_multiple_of(15) {
            self.reload_if_changed()?;
        }
        if let Some(path) = &self.config.play {
            let t = self.time();
            self.camera = OrbitCamera::new(path.camera_at(t));
            if t > path.duration() {
                return self.finish(event_loop);
            }
        }
        if self.minimised {
            // Nothing drawn; a script still needs its clock, anything else waits for input.
            if self.config.script.is_some() {
                event_loop.set_control_flow(ControlFlow::WaitUntil(
                    Instant::now() + std::time::Duration::from_millis(16),
                ));
            } else {
                event_loop.set_control_flow(ControlFlow::Wait);
            }
            return Ok(());
        }
        event_loop.set_control_flow(ControlFlow::Poll);
        self.land_build()?;
        let status = self.status();
        let camera = self.camera.camera();
        let Some(live) = self.live.as_mut() else {
            return Ok(());
        };
        let view = FrameView {
            camera,
            ..live.shown.view
        };
        if live.swapchain.stale || !live.swapchain.ready() {
            let s = live.window.inner_size();
            live.swapchain.recreate((s.width, s.height))?;
            if !live.swapchain.ready() {
                return Ok(()); // zero-sized: nothing to draw into
            }
        }
        let bgra = live.swapchain.format == ash::vk::Format::B8G8R8A8_SRGB;
        let overlay = self.hud.overlay(&status, bgra, live.swapchain.extent.width);
        let heat = live.shown.knobs.heatmap;
        // The counters run every frame under the heat map, else one frame in COUNT_EVERY.
        let counted = counts_work(live.shown.method)
            && (heat.is_some() || (self.drawn + 1).is_multiple_of(COUNT_EVERY));
        if counted && heat.is_none() {
            live.renderer.set_instrument(
                Some(crate::render::core::instrument::Instrument::Heatmap),
                view.width,
                view.height,
            )?;
        }
        let counted_frame = live.frames.ring.next_frame();
        let (retired, _shown) = live.frames.present_frame(
            &mut live.renderer,
            &view,
            &mut live.swapchain,
            overlay.as_ref(),
            if heat.is_some() {
                self.heat_pixels.as_deref()
            } else {
                None
            },
        )?;
        if live.pending.is_some() {
            if let Some(p) = self.pending_input.as_mut() {
                p.1 = true;
            }
        } else if let Some((t, built)) = self.pending_input.take() {
            let ms = t.elapsed().as_secs_f64() * 1e3;
            match built {
                true => self.build_input_to_submit_ms.push(ms),
                false => self.input_to_submit_ms.push(ms),
            }
        }
        let mut reports: Vec<_> = retired.into_iter().collect();
        if counted {
            // The counts are read once the frame retired; the next frame's clear must not
            // race the read, so the ring drains here (a counted frame is not pipelined).
            reports.extend(live.frames.ring.finish()?);
            live.shown.counts =
                WorkCounts::of(&live.renderer, self.drawn + 1).or(live.shown.counts);
            if let (Some(kind), Some(c)) =
                (heat, live.renderer.instrument().and_then(|i| i.heatmap()))
            {
                let counts = match kind {
                    crate::heatmap::HeatmapKind::Fragments => c.0,
                    crate::heatmap::HeatmapKind::Samples => c.1,
                };
                self.heat_pixels = Some(heat_rgba(&counts));
            }
            if heat.is_none() {
                live.renderer
                    .set_instrument(None, view.width, view.height)?;
            }
        }
        for r in reports {
            // A counted frame's timings are the instrument's, not the method's.
            if !(counted && heat.is_none() && r.report.frame == counted_frame) {
                self.hud.push(r.report);
            }
        }
        if let Some(p) = live.pending.as_mut() {
            p.frames_meanwhile += 1;
        }
        let now = Instant::now();
        if let Some(t) = self.last_frame.replace(now) {
            self.hud.push_frame_time((now - t).as_secs_f64());
        }
        self.drawn += 1;
        if self.minimised {
            self.drawn_minimised += 1;
        }
        if self.config.frames.is_some_and(|n| self.drawn >= n) {
            self.finish(event_loop)?;
        }
        Ok(())
    }
}
