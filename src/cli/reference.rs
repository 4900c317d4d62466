//! `tetradisp reference`: the exact tetrahedral reference (CPU) or the smooth-shell
//! reference (GPU) of a scene, to PNG and PFM.

use std::path::PathBuf;

use crate::cli::output::{self, Kind, Outputs};
use crate::cli::{check_validation, load_scene, Cli, SceneArgs};
use crate::image_io;
use crate::reference::{exact::ExactReference, smooth};
use crate::render::FrameView;
use crate::shell::Shell;
use crate::{Error, Result};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RefKind {
    Exact,
    Smooth,
}

#[derive(clap::Args)]
pub struct ReferenceArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// exact: the tetrahedral surface solved exactly (CPU); smooth: the continuous
    /// displaced surface P + s·N·D tessellated below half a texel (GPU).
    #[arg(long, value_enum, default_value_t = RefKind::Exact)]
    pub kind: RefKind,
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    #[arg(long)]
    pub depth_out: Option<PathBuf>,
}

pub fn run(cli: &Cli, args: &ReferenceArgs) -> Result<()> {
    let scene = load_scene(&args.scene, "crater")?;
    let heights = scene
        .heights
        .as_ref()
        .ok_or_else(|| Error::input(format!("scene {} has no displacement", scene.name)))?;
    let suffix = match args.kind {
        RefKind::Exact => "reference",
        RefKind::Smooth => "smooth",
    };
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}-{suffix}.png", scene.name)));
    output::check(&out, Kind::Png, "-o")?;
    if let Some(p) = &args.depth_out {
        output::check(p, Kind::Pfm, "--depth-out")?;
    }
    let view = FrameView::from_scene(&scene);
    if args.kind == RefKind::Exact {
        check_exact_memory(view.width, view.height)?;
    }
    let t0 = std::time::Instant::now();
    let mut files = Outputs::default();
    match args.kind {
        RefKind::Smooth => {
            let device = cli.device()?;
            let r = smooth::render_views(&device, &scene, &[view])?;
            let Some(img) = r.into_iter().next() else {
                return Err(Error::Runtime("no smooth reference frame".into()));
            };
            image_io::write_png(&files.temp(&out), &img.color)?;
            if let Some(p) = &args.depth_out {
                image_io::write_pfm(&files.temp(p), view.width, view.height, &img.depth)?;
            }
            check_validation(&device)?;
            let written = files.commit()?;
            crate::say!(
                "{}: smooth-shell reference in {:.0} ms",
                scene.name,
                t0.elapsed().as_secs_f64() * 1e3
            );
            crate::say!("{}", output::wrote(&written));
        }
        RefKind::Exact => {
            let shell = Shell::for_scene(&scene, Some(view.entry_tolerance))
                .ok_or_else(|| Error::input(format!("scene {} has no displacement", scene.name)))?;
            let r = ExactReference::new(&shell, heights, scene.texture.as_ref());
            let img = r.render_with_progress(&view, &progress(view.height));
            image_io::write_png(&files.temp(&out), &img.color)?;
            if let Some(p) = &args.depth_out {
                image_io::write_pfm(&files.temp(p), img.width, img.height, &img.depth)?;
            }
            let written = files.commit()?;
            let hits = img.depth.iter().filter(|d| d.is_finite()).count();
            crate::say!(
                "{}: exact reference {}×{} in {:.0} ms ({} threads), {hits} pixels hit",
                scene.name,
                img.width,
                img.height,
                t0.elapsed().as_secs_f64() * 1e3,
                rayon::current_num_threads()
            );
            crate::say!("{}", output::wrote(&written));
        }
    }
    Ok(())
}

/// The exact reference holds about 144 bytes a pixel at its peak (`image_bytes`): a 16384²
/// image needs 39 GB. Refused before the shell is built where the host has less available.
fn check_exact_memory(width: u32, height: u32) -> Result<()> {
    let need = ExactReference::image_bytes(width, height);
    match crate::scene::map_memory::host_available_bytes() {
        Some(available) if need > available => Err(Error::input(format!(
            "an exact reference of {width}×{height} needs about {:.1} GB of host memory ({} \
             bytes a pixel), more than the {:.1} GB available; use a smaller --size",
            need as f64 / 1e9,
            need / (width as u64 * height as u64),
            available as f64 / 1e9
        ))),
        _ => Ok(()),
    }
}

/// Rows done, on stderr where it is a terminal (indicatif draws nothing otherwise): a large
/// reference takes minutes (500² of crater: 0.5 s on 2 cores, so 16384² about 9 min).
fn progress(rows: u32) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(rows as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "exact reference {elapsed_precise} [{bar:30}] {pos}/{len} rows, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}
