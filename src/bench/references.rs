//! The bench's references: the exact and smooth-shell images of a scene over the views, the
//! distortion between them, and the summary of a configuration's errors against one.

use std::sync::Arc;

use crate::bench::sweep::ErrorSummary;
use crate::gpu::Device;
use crate::reference::exact::ExactReference;
use crate::reference::metrics::{depth_error, flip_mean, psnr, union_p99, DepthError};
use crate::reference::smooth;
use crate::render::FrameView;
use crate::scene::Scene;
use crate::shell::Shell;
use crate::{Error, Result};

pub(crate) type Images = Vec<(Vec<f32>, image::RgbaImage)>;

/// The references of one scene over the views: the exact one (of the row's mapping and
/// mesh), the smooth-shell one, and the distortion between them.
pub(crate) struct References {
    pub(crate) exact: Images,
    pub(crate) smooth: Images,
    pub(crate) distortion: ErrorSummary,
}

/// One configuration's per-view errors against a reference, averaged (max: over all views).
pub(crate) fn summarize(
    errs: &[(crate::reference::metrics::DepthError, f64, f64)],
    scale: f64,
) -> ErrorSummary {
    let n = errs.len().max(1) as f64;
    let mut s = ErrorSummary::default();
    for (e, flip, p) in errs {
        s.coverage_mismatch_pct += e.coverage_mismatch_pct / n;
        s.holes += e.holes;
        s.depth_mean += e.mean / n;
        s.depth_p99 += e.p99 / n;
        s.depth_p99_union_rel += e.union_p99 / n / scale.abs().max(1e-30);
        s.depth_max = s.depth_max.max(e.max);
        s.off_edge_mean_rel += e.off_edge_mean / n / scale.abs().max(1e-30);
        s.off_edge_p99_rel += e.off_edge_p99 / n / scale.abs().max(1e-30);
        s.flip_mean += flip / n;
        s.psnr_db += if p.is_finite() { p / n } else { 100.0 / n };
    }
    s.depth_mean_rel = s.depth_mean / scale.abs().max(1e-30);
    s
}

/// The smooth-shell reference of `scene` over the views.
pub(crate) fn smooth_references(
    device: &Arc<Device>,
    scene: &Scene,
    views: &[FrameView],
) -> Result<Images> {
    Ok(smooth::render_views(device, scene, views)?
        .into_iter()
        .map(|o| (o.depth, o.color))
        .collect())
}

/// The exact reference of `scene` (its mapping and mesh) beside the given smooth reference,
/// and the distortion between them.
pub(crate) fn references(scene: &Scene, views: &[FrameView], smooth: Images) -> Result<References> {
    let heights = scene
        .heights
        .as_ref()
        .ok_or_else(|| Error::input(format!("{} has no displacement", scene.name)))?;
    let shell = Shell::for_scene(scene, Some(views[0].entry_tolerance))
        .ok_or_else(|| Error::input(format!("{} has no displacement", scene.name)))?;
    let exact = ExactReference::new(&shell, heights, scene.texture.as_ref());
    let exact: Vec<_> = views
        .iter()
        .map(|v| {
            let img = exact.render(v);
            (img.depth, img.color)
        })
        .collect();
    let w = views[0].width;
    let d: Vec<_> = exact
        .iter()
        .zip(&smooth)
        .map(|((de, ce), (ds, cs))| {
            (
                DepthError {
                    union_p99: union_p99(ds, de, scene.scale() as f64),
                    ..depth_error(ds, de, w)
                },
                flip_mean(cs, ce) as f64,
                psnr(cs, ce),
            )
        })
        .collect();
    let distortion = summarize(&d, scene.scale() as f64);
    Ok(References {
        exact,
        smooth,
        distortion,
    })
}
