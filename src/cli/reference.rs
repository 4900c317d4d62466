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
            let img = r.render(&view);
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
