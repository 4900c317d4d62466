//! `tetradisp probe`: every tetrahedron fragment on one pixel's ray (see `diagnose::probe`).

use std::path::PathBuf;

use crate::cli::output::{self, Kind, Outputs};
use crate::cli::{check_validation, load_scene, Cli, SceneArgs};
use crate::{Error, Result};

#[derive(clap::Args)]
pub struct ProbeArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// The pixel X,Y (framebuffer coordinates, 0,0 at the top left). A leading '-' is the
    /// value's (its parser names the flag), not another flag.
    #[arg(long, value_parser = parse_pixel, allow_hyphen_values = true)]
    pub pixel: (u32, u32),
    /// The report as JSON too.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

fn parse_pixel(s: &str) -> std::result::Result<(u32, u32), String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("pixel {s:?} is not X,Y"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<u32>()
            .map_err(|_| format!("bad coordinate {v:?} in {s:?}"))
    };
    Ok((p(x)?, p(y)?))
}

pub fn run(cli: &Cli, args: &ProbeArgs) -> Result<()> {
    let scene = load_scene(&args.scene, "crater")?;
    if let Some(p) = &args.json {
        output::check(p, Kind::Json, "--json")?;
    }
    let device = cli.device()?;
    let report = crate::diagnose::probe::probe(&device, &scene, args.pixel.0, args.pixel.1)?;
    let mut files = Outputs::default();
    if let Some(p) = &args.json {
        let json = serde_json::to_string_pretty(&report)
            .map_err(|e| Error::Runtime(format!("probe report: {e}")))?;
        std::fs::write(files.temp(p), json).map_err(|e| Error::file(p, format!("writing: {e}")))?;
    }
    drop(device.wait_idle());
    check_validation(&device)?;
    files.commit()?;
    crate::say!("{report}");
    Ok(())
}
