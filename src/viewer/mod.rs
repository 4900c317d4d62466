//! `tetradisp view`: the interactive viewer. A window (winit, X11) whose swapchain shows the
//! frame `render` writes: the same renderer core, the same offscreen target, G-buffer and
//! resolve, then one blit into the swapchain image and the HUD's copy
//! (`FrameLoop::present_frame`). The frame keeps the size `--size` gives; the window shows it
//! scaled to its own size. Every method of the table, the knob, the sampling rule and the
//! wireframe switch on keys (script.rs lists them); mouse drags orbit and pan, the wheel
//! zooms, the arrow keys fly. `p` prints the view as a scene file, so `render --scene`
//! reproduces it, and `o` writes a screenshot (PNG, PFM, frame report) as `render` would.

pub mod camera;
pub mod hud;
pub mod script;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{Key as WKey, NamedKey};
use winit::raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::{Window, WindowId};

use crate::cli::output::{self, Kind, Outputs};
use crate::gpu::swapchain::{PresentMode, Swapchain};
use crate::gpu::{Device, DeviceOptions};
use crate::image_io;
use crate::render::frame_loop::FrameLoop;
use crate::render::method::{MethodId, METHODS};
use crate::render::{FrameView, RenderOptions, ShellRenderer};
use crate::scene::{Samples, Scene};
use crate::{Error, Result};

use camera::OrbitCamera;
use hud::Hud;
use script::{Event, Key, Script};

/// Loads the scene again (the same file and command-line overrides): live reload.
pub type Reload = Box<dyn Fn() -> Result<Scene>>;

/// What `view` was asked for.
pub struct ViewConfig {
    /// Where an edit of the scene file or its maps is reloaded from (None for a preset).
    pub reload: Option<Reload>,
    pub scene: Scene,
    /// Where a scene file came from (printed views refer to it), None for a preset.
    pub scene_path: Option<PathBuf>,
    pub method: MethodId,
    pub present: Option<PresentMode>,
    pub script: Option<Script>,
    /// Exit after this many drawn frames.
    pub frames: Option<u64>,
    /// Write a screenshot here when the viewer exits (and where the `o` key writes).
    pub screenshot: Option<PathBuf>,
    pub device: DeviceOptions,
    /// Where the keyframes the `k` key records go when the viewer exits.
    pub record_path: Option<PathBuf>,
    /// A flight to follow (the camera keys then do nothing); the viewer exits at its end.
    pub play: Option<crate::scene::camera_path::CameraPath>,
    /// `--capture`: armed on the device once the window made it.
    pub capture: Option<crate::gpu::capture::CaptureRequest>,
}

/// The live state once the window exists.
/// Fields drop in order: the swapchain (and its surface) before the window it was made for.
struct Live {
    swapchain: Swapchain,
    renderer: ShellRenderer,
    frames: FrameLoop,
    device: Arc<Device>,
    window: Arc<Window>,
    knobs: Knobs,
}

/// What the viewer's keys set on the renderer besides the method.
#[derive(Clone, Copy)]
struct Knobs {
    /// The shell keeps its empty tetrahedra (prism needs them).
    keeps_empty: bool,
    wireframe: bool,
    handover: bool,
    settings: crate::render::method::BaselineSettings,
    switches: crate::gpu::switches::DriverSwitches,
}

impl Live {
    /// The renderer for `scene` and `method` with this viewer's knobs.
    fn rebuild(&mut self, scene: &Scene, method: MethodId) -> Result<()> {
        self.renderer = build_renderer(&self.device, &self.frames, scene, method, &self.knobs)?;
        Ok(())
    }
}

struct App {
    config: ViewConfig,
    live: Option<Live>,
    camera: OrbitCamera,
    view: FrameView,
    method: MethodId,
    hud: Hud,
    /// Loop iterations (the script's clock) and frames drawn.
    tick: u64,
    drawn: u64,
    drawn_minimised: u64,
    minimised: bool,
    last_frame: Option<Instant>,
    /// Mouse state: the buttons held and the last cursor position.
    left: bool,
    right: bool,
    cursor: Option<(f64, f64)>,
    screenshots: u32,
    probes: u32,
    /// The last probe's report, shown under the HUD's status.
    panel: Vec<String>,
    /// Where the left button went down (a release there is a click: probe).
    pressed_at: Option<(f64, f64)>,
    note: Option<String>,
    error: Option<Error>,
    /// When the oldest input not yet shown arrived, and the CPU ms from each input to the
    /// submit of the frame that shows it.
    pending_input: Option<Instant>,
    input_to_submit_ms: Vec<f64>,
    /// The scene file and its maps, with the modification times last loaded.
    watched: Vec<(PathBuf, Option<std::time::SystemTime>)>,
    recorded: crate::scene::camera_path::CameraPath,
    started: Instant,
    /// Set once the exit's outputs are written: the loop may still call back before it ends.
    finished: bool,
    /// The colour texture while `x` has it off.
    texture_stash: Option<(image::RgbaImage, crate::scene::file::TextureDesc)>,
}

/// The clock of scripted runs and flights: ticks at a nominal 30 per second, so a script
/// records and replays the same times on a machine of any speed.
const TICKS_PER_SECOND: f64 = 30.0;

/// The files a scene was read from: the scene file and the maps it names (not built-in
/// assets), relative to its folder.
fn watched_files(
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

/// The methods the viewer cycles through: every row the renderer core draws.
fn methods() -> Vec<MethodId> {
    METHODS
        .iter()
        .filter(|m| m.build.is_some())
        .map(|m| m.id)
        .collect()
}

pub fn run(config: ViewConfig) -> Result<()> {
    let event_loop = EventLoop::new().map_err(|e| {
        Error::input(format!(
            "view: no window system ({e}); run it under X11 (DISPLAY), e.g. `xvfb-run -a tetradisp view`"
        ))
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let view = FrameView::from_scene(&config.scene);
    let mut app = App {
        camera: OrbitCamera::new(view.camera),
        method: config.method,
        view,
        config,
        live: None,
        hud: Hud::new(),
        tick: 0,
        drawn: 0,
        drawn_minimised: 0,
        minimised: false,
        last_frame: None,
        left: false,
        right: false,
        cursor: None,
        screenshots: 0,
        probes: 0,
        panel: Vec::new(),
        pressed_at: None,
        note: None,
        error: None,
        pending_input: None,
        input_to_submit_ms: Vec::new(),
        watched: Vec::new(),
        recorded: Default::default(),
        started: Instant::now(),
        finished: false,
        texture_stash: None,
    };
    app.watched = watched_files(&app.config.scene, app.config.scene_path.as_deref());
    event_loop
        .run_app(&mut app)
        .map_err(|e| Error::Runtime(format!("view: the event loop failed: {e}")))?;
    if let Some(e) = app.error {
        return Err(e);
    }
    if let Some(live) = &app.live {
        crate::cli::check_validation(&live.device)?;
    }
    eprintln!(
        "view: {} frames drawn; {} loop ticks, {} frames drawn while minimised",
        app.drawn, app.tick, app.drawn_minimised
    );
    let passes: Vec<String> = app
        .hud
        .pass_stats()
        .iter()
        .map(|(p, m, q)| format!("{p} {m:.3} (p95 {q:.3})"))
        .collect();
    eprintln!(
        "view: GPU ms over the last 120 frames: {}",
        passes.join(", ")
    );
    let mut lat = app.input_to_submit_ms.clone();
    lat.sort_by(f64::total_cmp);
    if !lat.is_empty() {
        eprintln!(
            "view: CPU ms from an input to the submit of the frame that shows it: median {:.3}, max {:.3} over {} inputs",
            lat[lat.len() / 2],
            lat[lat.len() - 1],
            lat.len()
        );
    }
    Ok(())
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: Error) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }

    fn start(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        let (w, h) = (self.view.width, self.view.height);
        let window = Arc::new(
            event_loop
                .create_window(
                    Window::default_attributes()
                        .with_title(format!("tetradisp — {}", self.config.scene.name))
                        .with_inner_size(PhysicalSize::new(w, h)),
                )
                .map_err(|e| Error::Runtime(format!("view: creating the window: {e}")))?,
        );
        let display = window
            .display_handle()
            .map_err(|e| Error::Runtime(format!("view: display handle: {e}")))?
            .as_raw();
        let handle = window
            .window_handle()
            .map_err(|e| Error::Runtime(format!("view: window handle: {e}")))?
            .as_raw();
        let mut options = self.config.device.clone();
        options.swapchain = true;
        options.instance.surface_extensions = ash_window::enumerate_required_extensions(display)
            .map_err(|e| Error::Runtime(format!("view: surface extensions: {e}")))?
            .iter()
            // SAFETY: ash-window returns pointers to static NUL-terminated extension names.
            .map(|&p| unsafe { std::ffi::CStr::from_ptr(p) })
            .collect();
        let device = Device::new(&options)?;
        if let Some(request) = &self.config.capture {
            crate::gpu::capture::arm(
                request.clone(),
                device.instance.raw.handle(),
                &PathBuf::from(format!("view-frame{}.rdc", request.frames.start)),
                format!(
                    "tetradisp view\ncommand line: {}\ndevice: {} ({})\nscene: {}; method: {}",
                    std::env::args().collect::<Vec<_>>().join(" "),
                    device.info.name,
                    device.info.driver_info,
                    self.config.scene.name,
                    self.method.info().name
                ),
            )?;
        }
        let frames = FrameLoop::new(&device, w, h)?;
        let knobs = Knobs {
            keeps_empty: self.method.info().keeps_empty,
            wireframe: false,
            handover: true,
            settings: Default::default(),
            switches: self.config.device.switches,
        };
        let renderer = build_renderer(&device, &frames, &self.config.scene, self.method, &knobs)?;
        let size = window.inner_size();
        let swapchain = Swapchain::new(
            &device,
            display,
            handle,
            (size.width, size.height),
            self.config.present,
            crate::gpu::frames::DEFAULT_FRAMES_IN_FLIGHT,
        )?;
        eprintln!(
            "view: {} on {} ({}), {}×{} frames, present mode {:?}, swapchain {:?}",
            self.config.scene.name,
            device.info.name,
            device.info.driver_info,
            w,
            h,
            swapchain.present_mode,
            swapchain.format
        );
        self.live = Some(Live {
            window,
            device,
            frames,
            renderer,
            swapchain,
            knobs,
        });
        Ok(())
    }

    fn status(&self) -> Vec<String> {
        let Some(live) = &self.live else {
            return Vec::new();
        };
        let mut s = vec![
            format!(
                "{} {}  samples {}",
                self.config.scene.name,
                self.method.info().name,
                self.view.samples
            ),
            format!("{} {}", live.device.info.name, live.device.info.driver_info),
        ];
        if live.knobs.wireframe {
            s.push("wireframe".into());
        }
        let names = live.knobs.switches.names();
        if !names.is_empty() {
            s.push(format!("switches {}", names.join(" ")));
        }
        if let Some(n) = &self.note {
            s.push(n.clone());
        }
        s.extend(self.panel.iter().cloned());
        s
    }

    fn apply(&mut self, event_loop: &ActiveEventLoop, e: Event) -> Result<()> {
        self.pending_input.get_or_insert_with(Instant::now);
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

    fn key(&mut self, event_loop: &ActiveEventLoop, k: Key) -> Result<()> {
        let all = methods();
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
                        self.view.samples = Samples::Fixed(n.clamp(1, 1024));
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
            Key::Auto => self.view.samples = Samples::Auto,
            Key::Exact => self.view.samples = Samples::Exact,
            Key::Wireframe => {
                let live = self.live.as_mut().expect("keys arrive after the window");
                live.knobs.wireframe = !live.knobs.wireframe;
                live.rebuild(&self.config.scene, self.method)?;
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
                live.renderer.set_switches(sw);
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

    /// Switches the live renderer; a method that needs the empty tetrahedra kept (prism)
    /// rebuilds it between frames, and the HUD says so.
    fn switch_method(&mut self, m: MethodId) -> Result<()> {
        let live = self.live.as_mut().expect("keys arrive after the window");
        let t0 = Instant::now();
        if m.info().keeps_empty != live.knobs.keeps_empty {
            live.knobs.keeps_empty = m.info().keeps_empty;
            live.rebuild(&self.config.scene, m)?;
            self.note = Some(format!(
                "rebuilt the shell for {} in {:.0} ms",
                m.info().name,
                t0.elapsed().as_secs_f64() * 1e3
            ));
        } else {
            live.renderer.set_method(m)?;
            self.note = Some(format!(
                "switched to {} in {:.0} ms (pipelines build on first use)",
                m.info().name,
                t0.elapsed().as_secs_f64() * 1e3
            ));
        }
        self.method = m;
        Ok(())
    }

    /// Live reload: when the scene file or one of its maps changed, load it again and build
    /// its renderer; an edit that does not load keeps the last good scene and says why.
    fn reload_if_changed(&mut self) -> Result<()> {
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
                if (w, h) != (self.view.width, self.view.height) {
                    live.frames = FrameLoop::new(&live.device, w, h)?;
                }
                live.rebuild(&scene, self.method)?;
                let camera = self.camera.camera();
                self.view = FrameView {
                    camera,
                    ..FrameView::from_scene(&scene)
                };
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
    fn probe(&mut self, x: u32, y: u32) -> Result<()> {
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
        println!("{shown}");
        eprintln!("view: probe ({x}, {y}): {}", output::wrote(&written));
        self.panel = shown.lines().take(10).map(str::to_string).collect();
        Ok(())
    }

    /// Changes the scene (`edit` returns what to tell the user) and rebuilds its shell and
    /// renderer between frames; the camera, size and sampling rule stay.
    fn edit_scene(&mut self, edit: impl FnOnce(&mut Scene) -> String) -> Result<()> {
        let t0 = Instant::now();
        let what = edit(&mut self.config.scene);
        let live = self.live.as_mut().expect("keys arrive after the window");
        live.rebuild(&self.config.scene, self.method)?;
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
        self.note = Some(format!(
            "{what}: rebuilt in {:.0} ms",
            t0.elapsed().as_secs_f64() * 1e3
        ));
        Ok(())
    }

    /// Seconds on the path clock: ticks for scripts and flights, the wall clock otherwise.
    fn time(&self) -> f64 {
        if self.config.script.is_some() || self.config.play.is_some() {
            self.tick.saturating_sub(1) as f64 / TICKS_PER_SECOND
        } else {
            self.started.elapsed().as_secs_f64()
        }
    }

    fn current_view(&self) -> FrameView {
        FrameView {
            camera: self.camera.camera(),
            ..self.view
        }
    }

    /// The view as a scene file `render --scene` reads, between two marker lines.
    fn print_view(&self) {
        let mut desc = self.config.scene.desc.clone();
        desc.camera = self.camera.camera();
        desc.render.samples = self.view.samples;
        let from = match &self.config.scene_path {
            Some(p) => format!("scene file {}", p.display()),
            None => format!("preset {}", self.config.scene.name),
        };
        let wireframe = match &self.live {
            Some(l) if l.knobs.wireframe => " --wireframe",
            _ => "",
        };
        println!(
            "# view begin: {from}; reproduce with `tetradisp render --scene FILE --mode {}{wireframe}`\n{}# view end",
            self.method.info().name,
            desc.to_toml()
        );
    }

    /// The current view as `render` writes it: PNG, PFM beside it and the frame report,
    /// renamed into place together.
    fn screenshot(&mut self, png: &Path) -> Result<()> {
        output::check(png, Kind::Png, "--screenshot")?;
        let view = self.current_view();
        let live = self.live.as_mut().expect("a screenshot needs the window");
        let out = live.frames.render_one(&mut live.renderer, &view)?;
        let mut files = Outputs::default();
        image_io::write_png(&files.temp(png), &out.color)?;
        let pfm = png.with_extension("pfm");
        image_io::write_pfm(&files.temp(&pfm), view.width, view.height, &out.depth)?;
        let json = png.with_extension("json");
        let report = serde_json::to_string_pretty(&out.report)
            .map_err(|e| Error::Runtime(format!("frame report: {e}")))?;
        std::fs::write(files.temp(&json), report).map_err(|e| Error::file(&json, e))?;
        let written = files.commit()?;
        eprintln!("view: screenshot: {}", output::wrote(&written));
        Ok(())
    }

    fn finish(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        if self.finished {
            return Ok(());
        }
        self.finished = true;
        if let Some(p) = self.config.record_path.clone() {
            let mut files = Outputs::default();
            std::fs::write(files.temp(&p), self.recorded.to_json())
                .map_err(|e| Error::file(&p, format!("writing: {e}")))?;
            let written = files.commit()?;
            eprintln!(
                "view: {} keyframes: {}",
                self.recorded.keyframes.len(),
                output::wrote(&written)
            );
        }
        if let Some(p) = self.config.screenshot.clone() {
            self.screenshot(&p)?;
            self.print_view();
        }
        event_loop.exit();
        Ok(())
    }

    fn draw(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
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
        let view = self.current_view();
        let status = self.status();
        let Some(live) = self.live.as_mut() else {
            return Ok(());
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
        let (retired, _shown) = live.frames.present_frame(
            &mut live.renderer,
            &view,
            &mut live.swapchain,
            overlay.as_ref(),
        )?;
        if let Some(t) = self.pending_input.take() {
            self.input_to_submit_ms
                .push(t.elapsed().as_secs_f64() * 1e3);
        }
        if let Some(r) = retired {
            self.hud.push(r.report);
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

/// The shell renderer for `method`, with render's defaults (staged upload, reuse on) and
/// the viewer's knobs.
fn build_renderer(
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

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.live.is_none() {
            if let Err(e) = self.start(event_loop) {
                self.fail(event_loop, e);
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        if matches!(
            event,
            WindowEvent::KeyboardInput { .. }
                | WindowEvent::MouseWheel { .. }
                | WindowEvent::CursorMoved { .. }
        ) {
            self.pending_input.get_or_insert_with(Instant::now);
        }
        let r = match event {
            WindowEvent::CloseRequested => self.finish(event_loop),
            WindowEvent::Resized(size) => {
                // Zero-sized is how a minimised window reports itself.
                self.minimised = size.width == 0 || size.height == 0;
                match self.live.as_mut() {
                    Some(l) if !self.minimised => l
                        .swapchain
                        .recreate((size.width, size.height))
                        .map_err(Error::from),
                    _ => Ok(()),
                }
            }
            WindowEvent::Occluded(hidden) => {
                self.minimised = hidden;
                Ok(())
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let down = state == ElementState::Pressed;
                if button == MouseButton::Left {
                    if down {
                        self.pressed_at = self.cursor;
                    } else if let (Some((x0, y0)), Some((x, y))) =
                        (self.pressed_at.take(), self.cursor)
                    {
                        // A release where the press was (within 2 px) is a click: probe the
                        // frame pixel under it (the window shows the frame scaled).
                        if (x - x0).abs() <= 2.0 && (y - y0).abs() <= 2.0 {
                            if let Some(l) = &self.live {
                                let s = l.window.inner_size();
                                let px =
                                    (x / s.width.max(1) as f64 * self.view.width as f64) as u32;
                                let py =
                                    (y / s.height.max(1) as f64 * self.view.height as f64) as u32;
                                let (px, py) =
                                    (px.min(self.view.width - 1), py.min(self.view.height - 1));
                                if let Err(e) = self.probe(px, py) {
                                    self.fail(event_loop, e);
                                }
                            }
                        }
                    }
                }
                match button {
                    MouseButton::Left => self.left = down,
                    MouseButton::Right => self.right = down,
                    _ => {}
                }
                Ok(())
            }
            WindowEvent::CursorMoved { position, .. } => {
                if let Some((x, y)) = self.cursor.replace((position.x, position.y)) {
                    let (dx, dy) = ((position.x - x) as f32, (position.y - y) as f32);
                    if self.left {
                        self.camera.orbit(dx, dy);
                    } else if self.right {
                        self.camera.pan(dx, dy);
                    }
                }
                Ok(())
            }
            WindowEvent::MouseWheel { delta, .. } => {
                let steps = match delta {
                    MouseScrollDelta::LineDelta(_, y) => y,
                    MouseScrollDelta::PixelDelta(p) => (p.y / 40.0) as f32,
                };
                self.camera.zoom(steps);
                Ok(())
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                let name = match &event.logical_key {
                    WKey::Named(NamedKey::ArrowUp) => Some("up".to_string()),
                    WKey::Named(NamedKey::ArrowDown) => Some("down".to_string()),
                    WKey::Named(NamedKey::ArrowLeft) => Some("left".to_string()),
                    WKey::Named(NamedKey::ArrowRight) => Some("right".to_string()),
                    WKey::Named(NamedKey::Escape) => Some("escape".to_string()),
                    WKey::Character(c) => Some(c.to_string()),
                    _ => None,
                };
                match name.as_deref().and_then(Key::parse) {
                    Some(k) => self.key(event_loop, k),
                    None => Ok(()),
                }
            }
            _ => Ok(()),
        };
        if let Err(e) = r {
            self.fail(event_loop, e);
        }
    }

    fn about_to_wait(&mut self, event_loop: &ActiveEventLoop) {
        if self.live.is_none() || self.error.is_some() || self.finished {
            return;
        }
        if let Err(e) = self.draw(event_loop) {
            self.fail(event_loop, e);
        }
    }

    fn exiting(&mut self, _event_loop: &ActiveEventLoop) {
        // The swapchain (and its surface) go before the window they were made for.
        if let Some(live) = self.live.as_mut() {
            let _ = live.device.wait_idle();
        }
    }
}
