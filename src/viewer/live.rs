//! What the viewer holds once its window exists: the swapchain, the renderer and the knobs
//! the keys set, and how a renderer is built from them.

use std::sync::Arc;

use winit::window::Window;

use crate::gpu::swapchain::Swapchain;
use crate::gpu::Device;
use crate::render::frame_loop::FrameLoop;
use crate::render::method::{MethodId, METHODS};
use crate::render::{RenderOptions, ShellRenderer};
use crate::scene::Scene;
use crate::{Error, Result};

/// The live state once the window exists.
/// Fields drop in order: the swapchain (and its surface) before the window it was made for.
pub(super) struct Live {
    pub(super) swapchain: Swapchain,
    pub(super) renderer: ShellRenderer,
    pub(super) frames: FrameLoop,
    pub(super) device: Arc<Device>,
    pub(super) window: Arc<Window>,
    pub(super) knobs: Knobs,
}

/// What the viewer's keys set on the renderer besides the method.
#[derive(Clone, Copy)]
pub(super) struct Knobs {
    /// The shell keeps its empty tetrahedra (prism needs them).
    pub(super) keeps_empty: bool,
    pub(super) wireframe: bool,
    pub(super) handover: bool,
    pub(super) settings: crate::render::method::BaselineSettings,
    pub(super) switches: crate::gpu::switches::DriverSwitches,
}

impl Live {
    /// The renderer for `scene` and `method` with this viewer's knobs.
    pub(super) fn rebuild(&mut self, scene: &Scene, method: MethodId) -> Result<()> {
        self.renderer = build_renderer(&self.device, &self.frames, scene, method, &self.knobs)?;
        Ok(())
    }
}

/// The methods the viewer cycles through: every row the renderer core draws.
pub(super) fn methods() -> Vec<MethodId> {
    METHODS
        .iter()
        .filter(|m| m.build.is_some())
        .map(|m| m.id)
        .collect()
}

/// The shell renderer for `method`, with render's defaults (staged upload, reuse on) and
/// the viewer's knobs.
pub(super) fn build_renderer(
    device: &Arc<Device>,
    frames: &FrameLoop,
    scene: &Scene,
    method: MethodId,
    knobs: &Knobs,
) -> Result<ShellRenderer> {
    let options = RenderOptions {
        upload: crate::render::UploadMode::Staged,
        reuse: true,
        wireframe: knobs.wireframe,
        handover: knobs.handover,
        settings: knobs.settings,
        ..RenderOptions::for_device(device)
    }
    .with_method(method);
    let mut r = ShellRenderer::for_scene(device, frames, scene, options, knobs.keeps_empty)?
        .ok_or_else(|| {
            Error::input(format!(
                "view: scene {} has no displacement (nothing for the shell renderer to draw)",
                scene.name
            ))
        })?;
    r.set_switches(knobs.switches);
    Ok(r)
}
