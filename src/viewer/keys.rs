//! The viewer's keys and scripted events: what each one changes, and the changes that
//! rebuild the shell between frames.

use std::path::PathBuf;
use std::time::Instant;

use winit::dpi::PhysicalSize;
use winit::event_loop::ActiveEventLoop;

use super::script::{Event, Key};
use super::{live::methods, App, TICKS_PER_SECOND};
use crate::render::method::MethodId;
use crate::render::FrameView;
use crate::scene::{Samples, Scene};
use crate::Result;

impl App {
    pub(super) fn apply(&mut self, event_loop: &ActiveEventLoop, e: Event) -> Result<()> {
        self.pending_input
            .get_or_insert_with(|| (Instant::now(), false));
        match e {
            Event::Key(k) => self.key(event_loop, k)?,
            Event::Drag(dx, dy) => self.camera.orbit(dx, dy),
            Event::Pan(dx, dy) => self.camera.pan(dx, dy),
            Event::Wheel(s) => self.camera.zoom(s),
            Event::Click(x, y) => self.probe(x, y)?,
            Event::Resize(w, h) => {
                if let Some(l) = &self.live {
                    let _ = l.window.request_inner_size(PhysicalSize::new(w, h));
                }
            }
            // Without a window manager (Xvfb) a window is never really iconified: the script
            // stands in for the WM's notification as well as asking the window.
            Event::Minimise => {
                if let Some(l) = &self.live {
                    l.window.set_minimized(true);
                }
                self.minimised = true;
            }
            Event::Restore => {
                if let Some(l) = &self.live {
                    l.window.set_minimized(false);
                }
                self.minimised = false;
            }
            Event::Quit => self.finish(event_loop)?,
        }
        Ok(())
    }

    pub(super) fn key(&mut self, event_loop: &ActiveEventLoop, k: Key) -> Result<()> {
        let all = methods(&self.config.scene);
        let at = all.iter().position(|&m| m == self.method).unwrap_or(0);
        match k {
            Key::NextMethod => self.switch_method(all[(at + 1) % all.len()])?,
            Key::PreviousMethod => self.switch_method(all[(at + all.len() - 1) % all.len()])?,
            Key::KnobUp | Key::KnobDown => {
                let up = k == Key::KnobUp;
                match self.method.info().knob {
                    crate::render::method::KnobKind::PxPerEdge => {
                        let live = self.live.as_mut().expect("keys arrive after the window");
                        let f = if up { 1.0 / 2f32.sqrt() } else { 2f32.sqrt() };
                        live.knobs.settings.px_per_edge =
                            (live.knobs.settings.px_per_edge * f).clamp(0.5, 256.0);
                        live.renderer.set_baseline_settings(live.knobs.settings);
                        live.shown.knobs.settings = live.knobs.settings;
                        self.note = Some(format!(
                            "tess {:.2} px/edge",
                            live.knobs.settings.px_per_edge
                        ));
                    }
                    crate::render::method::KnobKind::PomSteps => {
                        let live = self.live.as_mut().expect("keys arrive after the window");
                        let s = &mut live.knobs.settings;
                        if up {
                            s.pom_min = (s.pom_min * 2)
                                .min(crate::render::method::static_geometry::POM_MAX_STEPS);
                            s.pom_max = (s.pom_max * 2)
                                .min(crate::render::method::static_geometry::POM_MAX_STEPS);
                        } else {
                            s.pom_min = (s.pom_min / 2).max(1);
                            s.pom_max = (s.pom_max / 2).max(s.pom_min);
                        }
                        live.renderer.set_baseline_settings(live.knobs.settings);
                        live.shown.knobs.settings = live.knobs.settings;
                        self.note = Some(format!(
                            "pom steps {}..{}",
                            live.knobs.settings.pom_min, live.knobs.settings.pom_max
                        ));
                    }
                    _ => {
                        let n = match self.view.samples {
                            Samples::Fixed(n) => n,
                            _ => 4,
                        };
                        let n = if up { n + 1 } else { n.saturating_sub(1) };
                        self.resample(Samples::Fixed(n.clamp(1, 1024)));
                    }
                }
            }
            Key::Mapping => self.edit_scene(|s| {
                s.desc.shell.mapping = match s.desc.shell.mapping {
                    crate::shell::Mapping::Affine => crate::shell::Mapping::Smooth,
                    crate::shell::Mapping::Smooth => crate::shell::Mapping::Affine,
                };
                format!("mapping {:?}", s.desc.shell.mapping)
            })?,
            Key::LooseShell => self.edit_scene(|s| {
                s.desc.shell.loose = !s.desc.shell.loose;
                format!(
                    "{} shell",
                    if s.desc.shell.loose { "loose" } else { "tight" }
                )
            })?,
            Key::ScaleUp | Key::ScaleDown => {
                let f = if k == Key::ScaleUp { 1.25 } else { 0.8 };
                self.edit_scene(|s| match s.desc.displacement.as_mut() {
                    Some(d) => {
                        d.scale *= f;
                        format!("displacement scale {}", d.scale)
                    }
                    None => "no displacement to scale".into(),
                })?
            }
            Key::ColorTexture => {
                let stash = self.texture_stash.take();
                let taken = (
                    self.config.scene.texture.take(),
                    self.config.scene.desc.texture.take(),
                );
                match (stash, taken) {
                    (Some((img, desc)), _) => {
                        self.config.scene.texture = Some(img);
                        self.config.scene.desc.texture = Some(desc);
                    }
                    (None, (Some(img), Some(desc))) => self.texture_stash = Some((img, desc)),
                    (None, _) => {}
                }
                let on = self.config.scene.texture.is_some();
                self.edit_scene(move |_| {
                    format!("colour texture {}", if on { "on" } else { "off" })
                })?;
            }
            Key::Handover => {
                let live = self.live.as_mut().expect("keys arrive after the window");
                live.knobs.handover = !live.knobs.handover;
                let on = live.knobs.handover;
                self.edit_scene(move |_| format!("hand-over {}", if on { "on" } else { "off" }))?;
            }
            Key::Auto => self.resample(Samples::Auto),
            Key::Exact => self.resample(Samples::Exact),
            Key::Shading => {
                use crate::render::Shading;
                let live = self.live.as_mut().expect("keys arrive after the window");
                live.knobs.shading = match live.knobs.shading {
                    Shading::Auto => Shading::Deferred,
                    Shading::Deferred => Shading::Forward,
                    Shading::Forward => Shading::Auto,
                };
                let name = live.knobs.shading.name();
                self.request(format!("shading {name}"));
            }
            Key::Wireframe => {
                let live = self.live.as_mut().expect("keys arrive after the window");
                live.knobs.wireframe = !live.knobs.wireframe;
                let on = live.knobs.wireframe;
                self.request(format!("wireframe {}", if on { "on" } else { "off" }));
            }
            Key::Heatmap => {
                use crate::heatmap::HeatmapKind;
                let live = self.live.as_mut().expect("keys arrive after the window");
                live.knobs.heatmap = match live.knobs.heatmap {
                    None => Some(HeatmapKind::Fragments),
                    Some(HeatmapKind::Fragments) => Some(HeatmapKind::Samples),
                    Some(HeatmapKind::Samples) => None,
                };
                if !super::live::counts_work(self.method) {
                    self.note = Some(format!(
                        "heat maps count the ray cast: {} has no counters",
                        self.method.info().name
                    ));
                }
                let what = live.knobs.heatmap.map_or("off", |k| k.title());
                self.heat_pixels = None;
                self.request(format!("heat map {what}"));
            }
            Key::Hud => self.hud.on = !self.hud.on,
            Key::Capture => match crate::gpu::capture::trigger_next_presented_frame() {
                Ok(()) => self.note = Some("renderdoc: capturing the next frame".into()),
                // Not fatal in a viewer: the HUD says how to get RenderDoc.
                Err(e) => {
                    eprintln!("view: {e}");
                    self.note = Some("capture: start the viewer under renderdoccmd".into());
                }
            },
            Key::Keyframe => {
                let t = self.time();
                let t = match self.recorded.keyframes.last() {
                    Some(k) if t <= k.t => k.t + 1.0 / TICKS_PER_SECOND,
                    _ => t,
                };
                self.recorded
                    .keyframes
                    .push(crate::scene::camera_path::Keyframe {
                        t,
                        camera: self.camera.camera(),
                    });
                self.note = Some(format!(
                    "keyframe {} at {t:.2} s",
                    self.recorded.keyframes.len()
                ));
            }
            Key::NoConservativeDepth | Key::EarlyFragmentTests | Key::NoTerminate => {
                let live = self.live.as_mut().expect("keys arrive after the window");
                let mut sw = live.knobs.switches;
                match k {
                    Key::NoConservativeDepth => sw.no_conservative_depth ^= true,
                    Key::EarlyFragmentTests => sw.early_fragment_tests ^= true,
                    _ => sw.no_terminate ^= true,
                }
                live.knobs.switches = sw;
                let names = sw.names();
                self.request(format!(
                    "switches {}",
                    if names.is_empty() {
                        "off".to_string()
                    } else {
                        names.join(" ")
                    }
                ));
            }
            Key::PrintView => self.print_view(),
            Key::Screenshot => {
                let path = self
                    .config
                    .screenshot
                    .clone()
                    .unwrap_or_else(|| PathBuf::from(format!("view-{}.png", self.screenshots)));
                self.screenshots += 1;
                self.screenshot(&path)?;
            }
            Key::Forward => self.camera.fly(1.0, 0.0),
            Key::Back => self.camera.fly(-1.0, 0.0),
            Key::Left => self.camera.fly(0.0, -1.0),
            Key::Right => self.camera.fly(0.0, 1.0),
            Key::Quit => self.finish(event_loop)?,
        }
        Ok(())
    }

    /// Builds the renderer for what the keys asked for, in the background (live.rs).
    pub(super) fn request(&mut self, what: String) {
        let live = self.live.as_mut().expect("keys arrive after the window");
        live.request(&self.config.scene, self.method, self.view, what);
    }

    /// A new sampling rule: drawn from the next frame on where the renderer has its
    /// pipelines, else built in the background.
    pub(super) fn resample(&mut self, samples: Samples) {
        self.view.samples = samples;
        let live = self.live.as_mut().expect("keys arrive after the window");
        let drawn = FrameView {
            samples,
            ..live.shown.view
        };
        if live.pending.is_none() && live.renderer.has_pipelines_for(&drawn) {
            live.shown.view = drawn;
            self.note = Some(format!("samples {samples}"));
        } else {
            self.request(format!("samples {samples}"));
        }
    }

    /// Switches the method: a renderer for it is built in the background (prism's shell
    /// keeps the empty tetrahedra, and each method compiles its own pipelines).
    pub(super) fn switch_method(&mut self, m: MethodId) -> Result<()> {
        let live = self.live.as_mut().expect("keys arrive after the window");
        live.knobs.keeps_empty = m.info().keeps_empty;
        self.method = m;
        self.request(format!("method {}", m.info().name));
        Ok(())
    }

    /// Changes the scene (`edit` returns what to tell the user) and builds its shell and
    /// renderer in the background; the camera, size and sampling rule stay.
    pub(super) fn edit_scene(&mut self, edit: impl FnOnce(&mut Scene) -> String) -> Result<()> {
        let mut what = edit(&mut self.config.scene);
        // A method that cannot draw the edited scene (the slab under the smooth mapping)
        // gives way to the scene's default, as `render` would choose, instead of a failed
        // rebuild that keeps the old scene on screen.
        if let Err(why) = (self.method.info().applies)(&self.config.scene) {
            let (m, _) = MethodId::default_for(&self.config.scene);
            what = format!("{what}; {} cannot draw it ({why}): {}", self.method, m);
            let live = self.live.as_mut().expect("keys arrive after the window");
            live.knobs.keeps_empty = m.info().keeps_empty;
            self.method = m;
        }
        let fresh = FrameView::from_scene(&self.config.scene);
        self.view = FrameView {
            camera: self.view.camera,
            samples: self.view.samples,
            max_step: self.view.max_step,
            max_samples: self.view.max_samples,
            width: self.view.width,
            height: self.view.height,
            ..fresh
        };
        self.request(what);
        Ok(())
    }
}
