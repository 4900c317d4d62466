//! `tetradisp view`: the interactive viewer. A window (winit, X11) whose swapchain shows the
//! frame `render` writes: the same renderer core, the same offscreen target, G-buffer and
//! resolve, then one blit into the swapchain image and the HUD's copy
//! (`FrameLoop::present_frame`). The frame keeps the size `--size` gives; the window shows it
//! scaled to its own size. Every method of the table, the knob, the sampling rule and the
//! wireframe switch on keys (script.rs lists them); mouse drags orbit and pan, the wheel
//! zooms, the arrow keys fly. `p` prints the view as a scene file, so `render --scene`
//! reproduces it, and `o` writes a screenshot (PNG, PFM, frame report) as `render` would.
//! A change that needs a new renderer is built on a worker thread (live.rs) while the
//! window keeps drawing the last one; frame.rs is one turn of the loop.

pub mod camera;
mod events;
mod frame;
pub mod hud;
mod keys;
mod live;
mod reload;
pub mod script;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use winit::dpi::PhysicalSize;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::Window;

use crate::cli::output::{self, Kind, Outputs};
use crate::gpu::swapchain::{PresentMode, Swapchain};
use crate::gpu::{Device, DeviceOptions};
use crate::image_io;
use crate::render::frame_loop::FrameLoop;
use crate::render::method::MethodId;
use crate::render::FrameView;
use crate::scene::Scene;
use crate::{Error, Result};

use camera::OrbitCamera;
use hud::Hud;
use live::{build_and_warm, Built, Knobs, Live};
use reload::watched_files;
use script::Script;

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
    /// (Whether it waited for a background build: then the frame that shows it is the
    /// first one after the build landed.)
    pending_input: Option<(Instant, bool)>,
    input_to_submit_ms: Vec<f64>,
    build_input_to_submit_ms: Vec<f64>,
    /// The scene file and its maps, with the modification times last loaded.
    watched: Vec<(PathBuf, Option<std::time::SystemTime>)>,
    recorded: crate::scene::camera_path::CameraPath,
    started: Instant,
    /// Set once the exit's outputs are written: the loop may still call back before it ends.
    finished: bool,
    /// The colour texture while `x` has it off.
    texture_stash: Option<(image::RgbaImage, crate::scene::file::TextureDesc)>,
    /// The heat map of the last counted frame, as the window shows it (RGBA8, frame-sized).
    heat_pixels: Option<Vec<u32>>,
}

/// The clock of scripted runs and flights: ticks at a nominal 30 per second, so a script
/// records and replays the same times on a machine of any speed.
const TICKS_PER_SECOND: f64 = 30.0;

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
        build_input_to_submit_ms: Vec::new(),
        watched: Vec::new(),
        recorded: Default::default(),
        started: Instant::now(),
        finished: false,
        texture_stash: None,
        heat_pixels: None,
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
    for (lat, which) in [
        (&app.input_to_submit_ms, "an input"),
        (
            &app.build_input_to_submit_ms,
            "an input that needed a build",
        ),
    ] {
        let mut lat = lat.clone();
        lat.sort_by(f64::total_cmp);
        if !lat.is_empty() {
            eprintln!(
                "view: CPU ms from {which} to the submit of the frame that shows it: median {:.3}, max {:.3} over {} inputs",
                lat[lat.len() / 2],
                lat[lat.len() - 1],
                lat.len()
            );
        }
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
            shading: crate::render::Shading::Auto,
            settings: Default::default(),
            switches: self.config.device.switches,
            heatmap: None,
        };
        let built = Built {
            method: self.method,
            knobs,
            view: self.view,
            counts: None,
        };
        let (renderer, counts) =
            build_and_warm(&device, frames.shape(), &self.config.scene, &built)?;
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
            shown: Built { counts, ..built },
            pending: None,
            again: None,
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
                live.shown.method.info().name,
                live.shown.view.samples
            ),
            format!("{} {}", live.device.info.name, live.device.info.driver_info),
        ];
        if let Some(c) = &live.shown.counts {
            s.push(format!(
                "fragments/px {:.2}  samples/px {:.2}  ({})",
                c.fragments.mean_covered,
                c.samples.mean_covered,
                match c.at_frame {
                    0 => "counted at the build".to_string(),
                    n => format!("counted at frame {n}"),
                }
            ));
        }
        if let Some(kind) = live.shown.knobs.heatmap {
            let max = live.shown.counts.map_or(0, |c| match kind {
                crate::heatmap::HeatmapKind::Fragments => c.fragments.max,
                crate::heatmap::HeatmapKind::Samples => c.samples.max,
            });
            s.push(format!(
                "heat map: {} 0..{max} (timings include the counters)",
                kind.title()
            ));
        }
        if let Some(p) = &live.pending {
            s.push(format!(
                "building {} ({:.0} ms; drawing the last renderer)",
                p.what,
                p.started.elapsed().as_secs_f64() * 1e3
            ));
        }
        if live.shown.knobs.wireframe {
            s.push("wireframe".into());
        }
        if live.shown.knobs.shading != crate::render::Shading::Auto {
            s.push(format!("shading {}", live.shown.knobs.shading.name()));
        }
        let names = live.shown.knobs.switches.names();
        if !names.is_empty() {
            s.push(format!("switches {}", names.join(" ")));
        }
        if let Some(n) = &self.note {
            s.push(n.clone());
        }
        s.extend(self.panel.iter().cloned());
        s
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
        crate::say!(
            "# view begin: {from}; reproduce with `tetradisp render --scene FILE --mode {}{wireframe}`\n{}# view end",
            self.method.info().name,
            desc.to_toml()
        );
    }

    /// The current view as `render` writes it: PNG, PFM beside it and the frame report,
    /// renamed into place together.
    fn screenshot(&mut self, png: &Path) -> Result<()> {
        output::check(png, Kind::Png, "--screenshot")?;
        self.settle()?;
        let view = self.current_view();
        let live = self.live.as_mut().expect("a screenshot needs the window");
        let out = live.frames.render_one(&mut live.renderer, &view)?;
        let mut files = Outputs::default();
        image_io::write_png(&files.temp(png), &out.color)?;
        // With the heat map on, the counts of this very frame, as `render --heatmap` writes them.
        if let (Some(kind), Some((fragments, samples))) = (
            live.shown.knobs.heatmap,
            live.renderer.instrument().and_then(|i| i.heatmap()),
        ) {
            let counts = match kind {
                crate::heatmap::HeatmapKind::Fragments => &fragments,
                crate::heatmap::HeatmapKind::Samples => &samples,
            };
            let path = crate::cli::render::default_heatmap_path(png, kind);
            crate::image_io::write_png(
                &files.temp(&path),
                &crate::heatmap::render(counts, view.width, view.height, kind),
            )?;
        }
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

    /// Lands every build asked for (the HUD's messages say what landed).
    fn settle(&mut self) -> Result<()> {
        let view = self.view;
        if let Some(live) = self.live.as_mut() {
            for m in live.settle(&self.config.scene, self.method, view)? {
                eprintln!("view: {m}");
                self.note = Some(m);
            }
        }
        Ok(())
    }

    fn finish(&mut self, event_loop: &ActiveEventLoop) -> Result<()> {
        if self.finished {
            return Ok(());
        }
        self.finished = true;
        self.settle()?;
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
}
