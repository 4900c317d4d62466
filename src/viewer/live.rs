//! What the viewer holds once its window exists: the swapchain, the renderer it draws and
//! the state that renderer was built for, and the background builds that replace it. A key
//! that needs a new renderer or new pipelines starts a build on a worker thread; the window
//! keeps drawing the old renderer (the HUD says so) until the new one is built, its
//! pipelines compiled by a warm-up frame of its own, and swapped in between two frames.

use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Instant;

use winit::window::Window;

use crate::gpu::swapchain::Swapchain;
use crate::gpu::Device;
use crate::heatmap::{HeatStats, HeatmapKind};
use crate::render::core::instrument::Instrument;
use crate::render::frame_loop::{FrameLoop, FrameShape};
use crate::render::method::{MethodId, METHODS};
use crate::render::{FrameView, RenderOptions, ShellRenderer};
use crate::scene::Scene;
use crate::{Error, Result};

/// The live state once the window exists.
/// Fields drop in order: the swapchain (and its surface) before the window it was made for.
pub(super) struct Live {
    pub(super) swapchain: Swapchain,
    pub(super) renderer: ShellRenderer,
    /// What `renderer` was built for: the window draws this state until a build lands.
    pub(super) shown: Built,
    pub(super) pending: Option<Pending>,
    /// A change that arrived while a build ran: built once that one lands.
    pub(super) again: Option<String>,
    pub(super) frames: FrameLoop,
    pub(super) device: Arc<Device>,
    pub(super) window: Arc<Window>,
    /// What the keys asked for (the next build's knobs).
    pub(super) knobs: Knobs,
}

/// What the viewer's keys set on the renderer besides the method.
#[derive(Clone, Copy, PartialEq)]
pub(super) struct Knobs {
    /// The shell keeps its empty tetrahedra (prism needs them).
    pub(super) keeps_empty: bool,
    pub(super) wireframe: bool,
    pub(super) handover: bool,
    pub(super) shading: crate::render::Shading,
    pub(super) settings: crate::render::method::BaselineSettings,
    pub(super) switches: crate::gpu::switches::DriverSwitches,
    /// The heat map the window shows in place of the image (the ray cast counts every frame).
    pub(super) heatmap: Option<HeatmapKind>,
}

/// The state a renderer was built for, and what its counting frame measured.
#[derive(Clone, Copy)]
pub(super) struct Built {
    pub(super) method: MethodId,
    pub(super) knobs: Knobs,
    /// The view without its camera (sampling rule, size, scene-derived fields).
    pub(super) view: FrameView,
    pub(super) counts: Option<WorkCounts>,
}

/// Fragments and samples per covered pixel of one counted (heat-map) frame.
#[derive(Clone, Copy, Debug)]
pub(super) struct WorkCounts {
    pub(super) fragments: HeatStats,
    pub(super) samples: HeatStats,
    /// The drawn-frame number it was counted at (0: the build's own counting frame).
    pub(super) at_frame: u64,
}

impl WorkCounts {
    pub(super) fn of(renderer: &ShellRenderer, at_frame: u64) -> Option<Self> {
        let (f, s) = renderer.instrument()?.heatmap()?;
        Some(Self {
            fragments: crate::heatmap::stats(&f),
            samples: crate::heatmap::stats(&s),
            at_frame,
        })
    }
}

/// A build on the worker thread.
pub(super) struct Pending {
    handle: JoinHandle<Result<(ShellRenderer, Option<WorkCounts>)>>,
    built: Built,
    pub(super) what: String,
    pub(super) started: Instant,
    /// Frames the window drew (with the old renderer) while it ran.
    pub(super) frames_meanwhile: u64,
}

impl Live {
    /// Starts building the renderer for `scene`, `method`, the knobs and `view` on a worker
    /// thread; a build already running is let finish, and this one follows it.
    pub(super) fn request(
        &mut self,
        scene: &Scene,
        method: MethodId,
        view: FrameView,
        what: String,
    ) {
        if self.pending.is_some() {
            self.again = Some(what);
            return;
        }
        let built = Built {
            method,
            knobs: self.knobs,
            view,
            counts: None,
        };
        let (device, shape, scene) = (self.device.clone(), self.frames.shape(), scene.clone());
        let handle = std::thread::Builder::new()
            .name("renderer build".into())
            .spawn(move || build_and_warm(&device, shape, &scene, &built))
            .expect("spawning the renderer-build thread");
        self.pending = Some(Pending {
            handle,
            built,
            what,
            started: Instant::now(),
            frames_meanwhile: 0,
        });
    }

    /// Swaps a finished build in (between frames). Returns what to tell the user when one
    /// landed or failed; the old renderer stays on a failure.
    pub(super) fn land(&mut self, wait: bool) -> Result<Option<String>> {
        match &self.pending {
            Some(p) if wait || p.handle.is_finished() => {}
            _ => return Ok(None),
        }
        let p = self.pending.take().expect("checked above");
        let ms = p.started.elapsed().as_secs_f64() * 1e3;
        let joined = p
            .handle
            .join()
            .map_err(|_| Error::Runtime("view: the renderer build panicked".into()))?;
        let message = match joined {
            Ok((mut renderer, counts)) => {
                // The baselines' knobs act at once, also while a build ran: the newest win.
                renderer.set_baseline_settings(self.knobs.settings);
                self.renderer = renderer;
                self.shown = Built { counts, ..p.built };
                self.shown.knobs.settings = self.knobs.settings;
                format!(
                    "{}: built in {ms:.0} ms in the background ({} frames drawn meanwhile)",
                    p.what, p.frames_meanwhile
                )
            }
            Err(e) => format!(
                "{}: the build failed, keeping the last renderer: {e}",
                p.what
            ),
        };
        Ok(Some(message))
    }

    /// Waits for every build asked for to land, so the renderer is what the keys asked for
    /// (screenshots, printed views, exit).
    pub(super) fn settle(
        &mut self,
        scene: &Scene,
        method: MethodId,
        view: FrameView,
    ) -> Result<Vec<String>> {
        let mut said = Vec::new();
        while self.pending.is_some() {
            said.extend(self.land(true)?);
            if let Some(what) = self.again.take() {
                self.request(scene, method, view, what);
            }
        }
        Ok(said)
    }

    /// Builds between frames, on this thread (a new frame size: the old renderer cannot
    /// draw into the new frames).
    pub(super) fn rebuild_now(
        &mut self,
        scene: &Scene,
        method: MethodId,
        view: FrameView,
    ) -> Result<()> {
        self.settle(scene, method, view)?;
        let built = Built {
            method,
            knobs: self.knobs,
            view,
            counts: None,
        };
        let (renderer, counts) = build_and_warm(&self.device, self.frames.shape(), scene, &built)?;
        self.renderer = renderer;
        self.shown = Built { counts, ..built };
        Ok(())
    }
}

/// The methods the viewer cycles through: every row the renderer core draws that can draw
/// `scene` (the slab only a flat base, the traversal only a mesh it can walk).
pub(super) fn methods(scene: &Scene) -> Vec<MethodId> {
    METHODS
        .iter()
        .filter(|m| m.build.is_some() && (m.applies)(scene).is_ok())
        .map(|m| m.id)
        .collect()
}

/// Whether `method` has the heat-map instrument (the ray-casting methods do).
pub(super) fn counts_work(method: MethodId) -> bool {
    method.info().accepts(crate::render::method::Opt::Heatmap)
}

/// The shell renderer for `built`, with render's defaults (staged upload, reuse on) and the
/// viewer's knobs, its pipelines compiled by warm-up frames of its own (a counting one, whose
/// heat map gives the HUD its work counts and compiles the instrumented variant the viewer's
/// periodic counting uses, then one as the window will draw it).
pub(super) fn build_and_warm(
    device: &Arc<Device>,
    shape: FrameShape,
    scene: &Scene,
    built: &Built,
) -> Result<(ShellRenderer, Option<WorkCounts>)> {
    let knobs = &built.knobs;
    let options = RenderOptions {
        upload: crate::render::UploadMode::Staged,
        reuse: true,
        wireframe: knobs.wireframe,
        handover: knobs.handover,
        shading: knobs.shading,
        settings: knobs.settings,
        ..RenderOptions::for_device(device)
    }
    .with_method(built.method);
    let view = &built.view;
    let mut r =
        ShellRenderer::for_scene_view(device, shape, scene, view, options, knobs.keeps_empty)?
            .ok_or_else(|| {
                Error::input(format!(
                    "view: scene {} has no displacement (nothing for the shell renderer to draw)",
                    scene.name
                ))
            })?;
    r.set_switches(knobs.switches);
    let (w, h) = (shape.extent.width, shape.extent.height);
    let mut frames = FrameLoop::with_frames_in_flight(device, w, h, 1)?;
    let mut counts = None;
    if counts_work(built.method) {
        r.set_instrument(Some(Instrument::Heatmap), w, h)?;
        frames.warm(&mut r, view)?;
        counts = WorkCounts::of(&r, 0);
    }
    if knobs.heatmap.is_none() || !counts_work(built.method) {
        r.set_instrument(None, w, h)?;
    }
    frames.warm(&mut r, view)?;
    Ok((r, counts))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cycle skips what a scene's method would refuse: the slab on a curved base.
    #[test]
    fn the_method_cycle_holds_what_can_draw_the_scene() {
        let crater = crate::scene::presets::scene("crater").unwrap();
        let head = crate::scene::presets::scene("head").unwrap();
        assert!(methods(&crater).contains(&MethodId::Slab));
        assert!(methods(&crater).contains(&MethodId::Traverse));
        assert!(!methods(&head).contains(&MethodId::Slab));
        assert!(methods(&head).contains(&MethodId::Traverse));
        assert!(!methods(&head).contains(&MethodId::Mesh));
    }
}
