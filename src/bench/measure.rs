//! One configuration's untimed frames: per view its triangles, fragment invocations and
//! errors against both references, and its work counts (`bench::work`). The timing is
//! `bench::rounds`'.

use crate::bench::knob::SampleRule;
use crate::bench::references::References;
use crate::bench::sweep::ConfigResult;
use crate::reference::metrics::{depth_error, flip_mean, psnr, union_p99, DepthError};
use crate::render::frame_loop::FrameLoop;
use crate::render::{FrameView, ShellRenderer};
use crate::Result;

/// What one configuration measured over the views: its timing fields (the rest of the
/// result is filled by the caller) and the per-view errors against both references.
pub(crate) struct Measured {
    pub timing: ConfigResult,
    pub exact: Vec<(DepthError, f64, f64)>,
    pub smooth: Vec<(DepthError, f64, f64)>,
}

/// Untimed: one frame per view, its work and its errors against both references (the
/// timing is `bench::rounds`').
pub(crate) fn measure(
    fl: &mut FrameLoop,
    r: &mut ShellRenderer,
    views: &[FrameView],
    rule: SampleRule,
    refs: Option<&References>,
    scale: f64,
    count_work: bool,
) -> Result<Measured> {
    let (mut tris, mut fs, mut covered) = (Vec::new(), Vec::new(), 0usize);
    let (mut ex, mut sm) = (Vec::new(), Vec::new());
    let width = views[0].width;
    let views: Vec<FrameView> = views.iter().map(|v| rule.on(v)).collect();
    for (vi, v) in views.iter().enumerate() {
        let out = fl.render_one(r, v)?;
        tris.push(r.counts().triangles as f64);
        fs.push(
            out.report
                .pass_stats("draw")
                .map_or(0, |s| s.fragment_shader_invocations) as f64,
        );
        covered += out.color.pixels().filter(|p| p[3] > 0).count();
        if let Some(refs) = refs {
            for (images, errs) in [(&refs.exact, &mut ex), (&refs.smooth, &mut sm)] {
                let (d, c) = &images[vi];
                errs.push((
                    DepthError {
                        union_p99: union_p99(d, &out.depth, scale),
                        ..depth_error(d, &out.depth, width)
                    },
                    flip_mean(c, &out.color) as f64,
                    psnr(c, &out.color),
                ));
            }
        }
    }
    let work = if count_work {
        crate::bench::work::count(fl, r, &views)?
    } else {
        None
    };
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    Ok(Measured {
        timing: ConfigResult {
            pt_triangles_mean: mean(&tris),
            fragment_invocations_mean: mean(&fs),
            fragments_per_covered_pixel: fs.iter().sum::<f64>() / covered.max(1) as f64,
            work,
            ..ConfigResult::default()
        },
        exact: ex,
        smooth: sm,
    })
}
