//! Live reload: the files a scene came from, watched, and the scene loaded again when one
//! of them changes; and the pixel probe the viewer's click runs.

use std::path::{Path, PathBuf};

use super::{output, App, Outputs};
use crate::render::frame_loop::FrameLoop;
use crate::render::FrameView;
use crate::scene::Scene;
use crate::{Error, Result};

/// The files a scene was read from: the scene file and the maps it names (not built-in
/// assets), relative to its folder.
pub(super) fn watched_files(
    scene: &Scene,
    path: Option<&Path>,
) -> Vec<(PathBuf, Option<std::time::SystemTime>)> {
    let Some(path) = path else {
        return Vec::new();
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut files = vec![path.to_path_buf()];
    let maps = [
        scene.desc.displacement.as_ref().and_then(|d| d.map.clone()),
        scene.desc.texture.as_ref().map(|t| t.map.clone()),
    ];
    files.extend(
        maps.into_iter()
            .flatten()
            .filter(|m| !m.starts_with('@'))
            .map(|m| dir.join(m)),
    );
    files
        .into_iter()
        .map(|f| {
            let t = std::fs::metadata(&f).and_then(|m| m.modified()).ok();
            (f, t)
        })
        .collect()
}

impl App {
    /// Live reload: when the scene file or one of its maps changed, load it again and build
    /// its renderer; an edit that does not load keeps the last good scene and says why.
    pub(super) fn reload_if_changed(&mut self) -> Result<()> {
        let changed = self
            .watched
            .iter()
            .any(|(f, t)| std::fs::metadata(f).and_then(|m| m.modified()).ok() != *t);
        let (Some(reload), true) = (&self.config.reload, changed) else {
            return Ok(());
        };
        let loaded = reload();
        // Whatever the outcome, this edit has been seen.
        let path = self.config.scene_path.clone();
        match loaded {
            Err(e) => {
                for (f, t) in &mut self.watched {
                    *t = std::fs::metadata(&*f).and_then(|m| m.modified()).ok();
                }
                eprintln!("view: reload failed, keeping the last good scene: {e}");
                self.note = Some(format!("reload failed: {e}"));
            }
            Ok(scene) => {
                let live = self.live.as_mut().expect("reloads run after the window");
                let (w, h) = (scene.desc.render.width, scene.desc.render.height);
                let camera = self.camera.camera();
                let resized = (w, h) != (self.view.width, self.view.height);
                self.view = FrameView {
                    camera,
                    ..FrameView::from_scene(&scene)
                };
                if resized {
                    // The last renderer cannot draw frames of the new size: built here.
                    live.settle(&self.config.scene, self.method, self.view)?;
                    live.frames = FrameLoop::new(&live.device, w, h)?;
                    live.rebuild_now(&scene, self.method, self.view)?;
                    self.heat_pixels = None;
                } else {
                    live.request(
                        &scene,
                        self.method,
                        self.view,
                        format!("reload {}", scene.name),
                    );
                }
                self.watched = watched_files(&scene, path.as_deref());
                eprintln!("view: reloaded {}", scene.name);
                self.note = Some(format!("reloaded {}", scene.name));
                self.config.scene = scene;
            }
        }
        Ok(())
    }

    /// The pixel probe on frame pixel (x, y) of the current view: the fragments on its ray,
    /// their samples, the hit and the exact root, printed, written as `probe-N.json` and
    /// shown in the HUD's panel.
    pub(super) fn probe(&mut self, x: u32, y: u32) -> Result<()> {
        let live = self.live.as_ref().expect("clicks arrive after the window");
        let mut scene = self.config.scene.clone();
        scene.desc.camera = self.camera.camera();
        scene.desc.render.samples = self.view.samples;
        let report = crate::diagnose::probe::probe(&live.device, &scene, x, y)?;
        let json = PathBuf::from(format!("probe-{}.json", self.probes));
        self.probes += 1;
        let mut files = Outputs::default();
        let text = serde_json::to_string_pretty(&report)
            .map_err(|e| Error::Runtime(format!("probe report: {e}")))?;
        std::fs::write(files.temp(&json), text).map_err(|e| Error::file(&json, e))?;
        let written = files.commit()?;
        let shown = report.to_string();
        crate::say!("{shown}");
        eprintln!("view: probe ({x}, {y}): {}", output::wrote(&written));
        self.panel = shown.lines().take(10).map(str::to_string).collect();
        Ok(())
    }
}
