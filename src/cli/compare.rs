//! `tetradisp compare`: coverage, depth and image error between two outputs.

use std::path::PathBuf;

use crate::cli::output::{self, Kind};
use crate::image_io;
use crate::reference::metrics;
use crate::{Error, Result};

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Reference depth (PFM).
    pub reference: PathBuf,
    /// Tested depth (PFM).
    pub test: PathBuf,
    /// Reference and tested colour images (PNG), for ꟻLIP and PSNR.
    #[arg(long, num_args = 2, value_names = ["REF_PNG", "TEST_PNG"])]
    pub images: Option<Vec<PathBuf>>,
    /// Displacement scale s, to report depth errors relative to it.
    #[arg(long)]
    pub scale: Option<f64>,
    /// Write a heat map of |Δ depth| (magenta: coverage differs).
    #[arg(long)]
    pub heatmap: Option<PathBuf>,
}

fn read_png(path: &std::path::Path) -> Result<image::RgbaImage> {
    Ok(crate::input::read_image(path)
        .map_err(|e| Error::file(path, format!("not a readable image: {e}")))?
        .to_rgba8())
}

pub fn run(args: &CompareArgs) -> Result<()> {
    if let Some(s) = args.scale {
        // Errors are divided by s: one whose reciprocal overflows (a subnormal) would print inf.
        if !(s.is_finite() && s > 0.0 && (1.0 / s).is_finite()) {
            return Err(Error::input(format!(
                "--scale {s}: the displacement scale must be a positive finite number whose \
                 reciprocal is finite (at least {:e})",
                f64::MIN_POSITIVE
            )));
        }
    }
    if let Some(p) = &args.heatmap {
        output::check(p, Kind::Png, "--heatmap")?;
    }
    let (w, h, a) = image_io::read_pfm(&args.reference)?;
    let (w2, h2, b) = image_io::read_pfm(&args.test)?;
    check_depths(&args.reference, w, &a)?;
    check_depths(&args.test, w2, &b)?;
    if (w, h) != (w2, h2) {
        return Err(Error::input(format!(
            "{} is {w}×{h} but {} is {w2}×{h2}",
            args.reference.display(),
            args.test.display()
        )));
    }
    let e = metrics::depth_error(&a, &b, w);
    crate::say!(
        "coverage mismatch {:.3} % | holes {} | depth over {} pixels hit in both: mean {:.3e}, p99 {:.3e}, max {:.3e}",
        e.coverage_mismatch_pct, e.holes, e.hit_both, e.mean, e.p99, e.max
    );
    crate::say!(
        "off depth edges ({} pixels): mean {:.3e}, p99 {:.3e}",
        e.off_edge_pixels,
        e.off_edge_mean,
        e.off_edge_p99
    );
    if let Some(s) = args.scale {
        let (m, p, x) = e.relative_to(s);
        crate::say!(
            "relative to s = {s}: mean {m:.3e}, p99 {p:.3e}, max {x:.3e}; off depth edges: mean {:.3e}, p99 {:.3e}",
            e.off_edge_mean / s,
            e.off_edge_p99 / s
        );
    }
    if let Some(paths) = &args.images {
        let (ra, tb) = (&paths[0], &paths[1]);
        let (ia, ib) = (read_png(ra)?, read_png(tb)?);
        if ia.dimensions() != ib.dimensions() {
            return Err(Error::input(format!(
                "{} and {} differ in size",
                ra.display(),
                tb.display()
            )));
        }
        crate::say!(
            "FLIP mean {:.5} | PSNR {:.2} dB | darker by > 0.25 luminance: {} pixels",
            metrics::flip_mean(&ia, &ib),
            metrics::psnr(&ia, &ib),
            metrics::darker_pixels(&ia, &ib, 0.25)
        );
    }
    if let Some(p) = &args.heatmap {
        let max = if e.max > 0.0 {
            e.p99.max(e.max * 0.1) as f32
        } else {
            1.0
        };
        // Written under a temporary name and renamed, as every output (one transaction).
        let mut files = output::Outputs::default();
        metrics::depth_error_image(&a, &b, w, h, max)
            .save_with_format(files.temp(p), image::ImageFormat::Png)
            .map_err(|e| Error::file(p, format!("writing PNG: {e}")))?;
        crate::say!("{} (|Δdepth| heat map)", output::wrote(&files.commit()?));
    }
    Ok(())
}

/// A depth file holds view-axis distances: positive where a surface was hit, +inf where none
/// (DESIGN §4). NaN, zero, negative or −inf values are not depths, and would turn the metrics
/// into "100 % mismatch" or nonsense instead of an error.
fn check_depths(path: &std::path::Path, width: u32, depth: &[f32]) -> Result<()> {
    let bad = depth
        .iter()
        .position(|&d| !(d > 0.0 && (d.is_finite() || d == f32::INFINITY)));
    match bad {
        None => Ok(()),
        Some(i) => {
            let n = depth
                .iter()
                .filter(|&&d| !(d > 0.0 && (d.is_finite() || d == f32::INFINITY)))
                .count();
            let w = width.max(1) as usize;
            Err(Error::input(format!(
                "{}: {n} value(s) are not depths (positive distances, or +inf for no surface); \
                 the first, {}, at pixel ({}, {}) counted from the top left",
                path.display(),
                depth[i],
                i % w,
                i / w
            )))
        }
    }
}
