//! `tetradisp view`: the interactive viewer (src/viewer/).

use std::path::PathBuf;

use crate::cli::{load_scene, values, Cli, SceneArgs};
use crate::gpu::swapchain::PresentMode;
use crate::render::method::MethodId;
use crate::viewer::script::Script;
use crate::viewer::ViewConfig;
use crate::{Error, Result};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PresentArg {
    Fifo,
    Mailbox,
    Immediate,
}

#[derive(clap::Args)]
pub struct ViewArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// The draw method to start with (`m` and `n` switch through the table; default
    /// traverse, or tetra for a mesh the traversal cannot walk).
    #[arg(long, value_parser = values::method())]
    pub mode: Option<MethodId>,
    /// Swapchain present mode (default: mailbox where the surface offers it, else fifo).
    #[arg(long, value_enum)]
    pub present: Option<PresentArg>,
    /// Timed input events to replay (see src/viewer/script.rs): keys, drags, wheel, resize,
    /// minimise, restore, quit.
    #[arg(long)]
    pub script: Option<PathBuf>,
    /// Exit after this many drawn frames.
    #[arg(long)]
    pub frames: Option<u64>,
    /// On exit (and on the `o` key), write the current view here as `render` would: PNG, PFM
    /// and frame report beside it, and print the view as a scene file.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Write the keyframes the `k` key records here on exit (JSON; `view --play`,
    /// `bench --camera-path` and `render --camera-path` replay them).
    #[arg(long)]
    pub record_path: Option<PathBuf>,
    /// Follow this camera path and exit at its end.
    #[arg(long)]
    pub play: Option<PathBuf>,
}

pub fn run(cli: &Cli, args: &ViewArgs) -> Result<()> {
    let scene = load_scene(&args.scene, "crater")?;
    let mode = crate::cli::render::resolve_mode(args.mode, &scene);
    if mode.info().build.is_none() {
        return Err(Error::input(format!(
            "--mode {}: the viewer draws the shell renderer's methods",
            mode.info().name
        )));
    }
    if let Some(p) = &args.screenshot {
        crate::cli::output::check(p, crate::cli::output::Kind::Png, "--screenshot")?;
    }
    let script = args.script.as_deref().map(Script::load).transpose()?;
    if let Some(p) = &args.record_path {
        crate::cli::output::check(p, crate::cli::output::Kind::Json, "--record-path")?;
    }
    let play = args
        .play
        .as_deref()
        .map(crate::scene::camera_path::CameraPath::load)
        .transpose()?;
    if args.frames == Some(0) {
        return Err(Error::input(
            "--frames 0: the viewer draws at least one frame",
        ));
    }
    let present = args.present.map(|p| match p {
        PresentArg::Fifo => PresentMode::Fifo,
        PresentArg::Mailbox => PresentMode::Mailbox,
        PresentArg::Immediate => PresentMode::Immediate,
    });
    let reload: Option<crate::viewer::Reload> = args.scene.scene.as_ref().map(|_| {
        let scene_args = args.scene.clone();
        Box::new(move || load_scene(&scene_args, "crater")) as crate::viewer::Reload
    });
    crate::viewer::run(ViewConfig {
        reload,
        scene,
        scene_path: args.scene.scene.clone(),
        method: mode,
        present,
        script,
        frames: args.frames,
        screenshot: args.screenshot.clone(),
        device: cli.device_options(),
        record_path: args.record_path.clone(),
        play,
        capture: cli.capture.clone(),
    })
}
