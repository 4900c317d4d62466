//! Benchmark output: results.json, results.csv, report.md (tables a person reads) and
//! the time-against-error plots (`plot`: plot and plot_smooth, SVG and PNG),
//! written into one folder.

use std::fmt::Write as _;
use std::path::Path;

use crate::bench::sweep::{ConfigResult, SweepSpec};
use crate::gpu::DeviceInfo;
use crate::{Error, Result};

/// Appends one formatted line (writing into a String cannot fail).
macro_rules! out {
    ($s:expr $(, $($t:tt)*)?) => {{
        let _ = writeln!($s $(, $($t)*)?);
    }};
}

/// p99 |Δdepth| / s against each reference (the equal-error tables' measure).
fn p99_vs_exact(r: &ConfigResult) -> f64 {
    r.vs_exact.as_ref().map_or(f64::NAN, |e| {
        e.depth_p99 / (r.scale.abs() as f64).max(1e-30)
    })
}

fn p99_vs_smooth(r: &ConfigResult) -> f64 {
    r.vs_smooth.as_ref().map_or(f64::NAN, |e| {
        e.depth_p99 / (r.scale.abs() as f64).max(1e-30)
    })
}

/// The targets of the equal-error tables: p99 |Δdepth| ≤ s/64 and ≤ s/256.
pub const TARGETS: [(f64, &str); 2] = [(1.0 / 64.0, "s/64"), (1.0 / 256.0, "s/256")];

/// Per target and reference, the cheapest configuration (GPU frame ms) of each method that
/// reaches it, its ratio to tetra's cheapest, and the coverage mismatch beside it.
fn equal_error(s: &mut String, rows: &[&ConfigResult]) {
    let mut methods: Vec<crate::render::method::MethodId> = rows.iter().map(|r| r.mode).collect();
    methods.sort();
    methods.dedup();
    // `\|` keeps the absolute-value bars from splitting the cell (GitHub-flavoured tables).
    out!(s, "| target p99 \\|Δdepth\\| | reference | method | cheapest reaching it | GPU frame ms | × tetra | coverage mismatch % | frags/px |");
    out!(s, "|---|---|---|---|---:|---:|---:|---:|");
    for (target, name) in TARGETS {
        for (reference, error_of, cov_of) in [
            (
                "exact",
                p99_vs_exact as fn(&ConfigResult) -> f64,
                (|r: &ConfigResult| {
                    r.vs_exact
                        .as_ref()
                        .map_or(f64::NAN, |e| e.coverage_mismatch_pct)
                }) as fn(&ConfigResult) -> f64,
            ),
            ("smooth", p99_vs_smooth, |r: &ConfigResult| {
                r.vs_smooth
                    .as_ref()
                    .map_or(f64::NAN, |e| e.coverage_mismatch_pct)
            }),
        ] {
            let cheapest = |m| {
                rows.iter()
                    .filter(|r| r.mode == m && error_of(r) <= target)
                    .min_by(|a, b| a.gpu_frame_ms_median.total_cmp(&b.gpu_frame_ms_median))
            };
            let tetra_ms =
                cheapest(crate::render::method::MethodId::Tetra).map(|r| r.gpu_frame_ms_median);
            for &m in &methods {
                match cheapest(m) {
                    Some(r) => out!(
                        s,
                        "| ≤ {name} | {reference} | {m} | {} | {:.2} | {} | {:.3} | {:.2} |",
                        r.sampling(),
                        r.gpu_frame_ms_median,
                        tetra_ms.map_or("—".into(), |t| format!(
                            "{:.2}",
                            r.gpu_frame_ms_median / t
                        )),
                        cov_of(r),
                        r.fragments_per_covered_pixel
                    ),
                    None => {
                        let best = rows
                            .iter()
                            .filter(|r| r.mode == m && error_of(r).is_finite())
                            .min_by(|a, b| error_of(a).total_cmp(&error_of(b)));
                        match best {
                            Some(r) => out!(
                                s,
                                "| ≤ {name} | {reference} | {m} | never reaches it (best: {} with p99/s {:.2e}) | {:.2} | — | {:.3} | {:.2} |",
                                r.sampling(),
                                error_of(r),
                                r.gpu_frame_ms_median,
                                cov_of(r),
                                r.fragments_per_covered_pixel
                            ),
                            None => out!(s, "| ≤ {name} | {reference} | {m} | no error data | | | | |"),
                        }
                    }
                }
            }
        }
    }
    out!(s);
}

pub fn write_all(
    dir: &Path,
    spec: &SweepSpec,
    device: &DeviceInfo,
    environment: &crate::bench::environment::Environment,
    results: &[ConfigResult],
    wall_s: f64,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, format!("creating: {e}")))?;
    let w = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| Error::file(&p, format!("writing: {e}")))
    };
    let json = serde_json::to_string_pretty(
        &serde_json::json!({ "environment": environment, "device": device, "results": results }),
    )
    .map_err(|e| Error::Runtime(format!("results.json: {e}")))?;
    w("results.json", json)?;
    w("results.csv", csv(results))?;
    let mut plots = Vec::new();
    for (stem, error_of, what) in [
        (
            "plot",
            p99_vs_exact as fn(&ConfigResult) -> f64,
            "exact reference",
        ),
        ("plot_smooth", p99_vs_smooth, "smooth-shell reference"),
    ] {
        plots.push((
            stem,
            what,
            crate::bench::plot::write(
                dir,
                stem,
                results,
                error_of,
                &format!("GPU time against error vs the {what}"),
                &format!("p99 |Δdepth| / s vs {what}"),
            ),
        ));
    }
    let mut md = markdown(spec, device, results, wall_s);
    out!(md, "\n{}", environment.markdown());
    for (stem, what, written) in &plots {
        match written {
            Ok(_) => out!(
                md,
                "\n![GPU time against p99 error vs the {what}]({stem}.png) ([SVG]({stem}.svg))"
            ),
            Err(e) => out!(md, "\n(plot {stem} not drawn: {e})"),
        }
    }
    w("report.md", md)?;
    Ok(())
}

fn csv(results: &[ConfigResult]) -> String {
    let mut s = String::from("preset,mode,quality,mapping,refine_to,base_triangles,scale,samples,subdivisions,width,height,shell,upload,tetrahedra,pt_triangles,gpu_frame_ms_median,gpu_frame_ms_p95,gpu_upload_ms,gpu_draw_ms,gpu_draw_ms_p95,gpu_resolve_ms,cpu_decompose_ms,fragment_invocations,fragments_per_covered_px,exact_coverage_mismatch_pct,exact_holes,exact_depth_mean,exact_depth_p99,exact_depth_max,exact_depth_mean_rel,exact_flip,exact_psnr,smooth_coverage_mismatch_pct,smooth_holes,smooth_depth_mean,smooth_depth_p99,smooth_depth_max,smooth_depth_mean_rel,smooth_flip,smooth_psnr\n");
    for r in results {
        let e = |x: &Option<crate::bench::sweep::ErrorSummary>| match x {
            Some(e) => format!(
                "{},{},{},{},{},{},{},{}",
                e.coverage_mismatch_pct,
                e.holes,
                e.depth_mean,
                e.depth_p99,
                e.depth_max,
                e.depth_mean_rel,
                e.flip_mean,
                e.psnr_db
            ),
            None => ",,,,,,,".into(),
        };
        out!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{:?},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.preset,
            r.mode,
            r.quality,
            r.mapping,
            r.refine_to.map_or(String::new(), |e| e.to_string()),
            r.base_triangles,
            r.scale,
            r.sampling(),
            r.subdivisions,
            r.width,
            r.height,
            r.shell,
            r.upload,
            r.tetrahedra,
            r.pt_triangles_mean,
            r.gpu_frame_ms_median,
            r.gpu_frame_ms_p95,
            r.gpu_upload_ms_median,
            r.gpu_draw_ms_median,
            r.gpu_draw_ms_p95,
            r.gpu_resolve_ms_median,
            r.cpu_decompose_ms_median,
            r.fragment_invocations_mean,
            r.fragments_per_covered_pixel,
            e(&r.vs_exact),
            e(&r.vs_smooth)
        );
    }
    s
}

fn markdown(
    spec: &SweepSpec,
    device: &DeviceInfo,
    results: &[ConfigResult],
    wall_s: f64,
) -> String {
    let mut s = String::new();
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    out!(s, "# tetradisp bench\n");
    out!(
        s,
        "- device: {} ({}, {}), Vulkan {}, timestampPeriod {} ns",
        device.name,
        device.device_type,
        device.driver_info,
        device.api_version,
        device.timestamp_period
    );
    out!(
        s,
        "- machine: {cpus} CPU threads visible; {}",
        std::env::consts::ARCH
    );
    let handover = match spec.handover {
        Some(true) => "on",
        Some(false) => "off",
        None => "on (the default)",
    };
    out!(
        s,
        "- sweep: presets {:?}, samples {:?}, subdivisions {:?}, sizes {:?}, loose shell {:?}, scale factors {:?}, uploads {:?}, mappings {:?} (smooth hand-over: {handover}), refine to {:?}; {} views on an orbit, {} warm-up + {} timed frames per view; {:.0} s in all",
        spec.presets, spec.samples, spec.subdivisions, spec.sizes, spec.loose, spec.scale_factors, spec.uploads, spec.mappings, spec.refine_to, spec.views, spec.warmup, spec.frames, wall_s
    );
    out!(s, "- GPU times are medians (p95 in brackets) of the timestamp scopes over all timed frames of all views; errors are means over the views (max: over all views) against the exact tetrahedral reference and the smooth-shell reference. Depth errors are world units along the view axis; `rel` divides the mean by the displacement scale s. Against the smooth-shell reference only coverage and depth are compared: it is shaded from its own fine geometry without the colour texture, so its image metrics (in results.json) are not a like-for-like comparison. On a CPU device the timings are noisy (±10–20 %): compare rows of one run.\n");
    let mut presets: Vec<&str> = results.iter().map(|r| r.preset.as_str()).collect();
    presets.dedup();
    for p in presets {
        out!(s, "## {p}\n");
        out!(s, "| method / N | mapping | s | subdiv | size | shell | upload | tets | GPU frame ms | draw ms | resolve ms | CPU decomp ms | frags/px | exact: cov % | holes | depth mean | p99 | max | rel | ꟻLIP | PSNR | smooth: cov % | holes | depth mean | p99 | rel | off edges: rel | p99 / s |");
        out!(s, "|---:|---|---:|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
        for r in results.iter().filter(|r| r.preset == p) {
            let (e, m) = (
                r.vs_exact.clone().unwrap_or_default(),
                r.vs_smooth.clone().unwrap_or_default(),
            );
            out!(
                s,
                "| {} | {} | {:.4} | {} | {}×{} | {} | {:?} | {} | {:.2} ({:.2}) | {:.2} | {:.2} | {:.3} | {:.2} | {:.3} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.4} | {:.1} | {:.3} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |",
                r.sampling(),
                r.shape(),
                r.scale,
                r.subdivisions,
                r.width,
                r.height,
                r.shell,
                r.upload,
                r.tetrahedra,
                r.gpu_frame_ms_median,
                r.gpu_frame_ms_p95,
                r.gpu_draw_ms_median,
                r.gpu_resolve_ms_median,
                r.cpu_decompose_ms_median,
                r.fragments_per_covered_pixel,
                e.coverage_mismatch_pct,
                e.holes,
                e.depth_mean,
                e.depth_p99,
                e.depth_max,
                e.depth_mean_rel,
                e.flip_mean,
                e.psnr_db,
                m.coverage_mismatch_pct,
                m.holes,
                m.depth_mean,
                m.depth_p99,
                m.depth_mean_rel,
                m.off_edge_mean_rel,
                m.off_edge_p99_rel
            );
        }
        out!(s);
        let rows: Vec<&ConfigResult> = results.iter().filter(|r| r.preset == p).collect();
        if rows.iter().any(|r| r.vs_exact.is_some()) {
            out!(s, "### {p}: equal error\n");
            out!(s, "The cheapest configuration of each method whose p99 |Δdepth| / s (over the pixels both images hit, mean over the views) reaches the target, against the exact tetrahedral reference (what tetra and prism converge to) and the smooth-shell reference (what tess approximates); the coverage mismatch beside it shows what p99 cannot (POM's missing silhouettes, prism's holes).\n");
            equal_error(&mut s, &rows);
        }
    }
    out!(s, "## Mapping distortion (exact reference of each mapping against the smooth shell of the preset's mesh)\n");
    out!(
        s,
        "| preset | mapping | base triangles | s | subdiv | shell | coverage mismatch % | depth mean | p99 | max | mean / s | p99 / s | off edges: mean / s | p99 / s |"
    );
    out!(
        s,
        "|---|---|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    let mut seen = Vec::new();
    for r in results {
        let key = (
            r.preset.clone(),
            r.scale.to_bits(),
            r.subdivisions.clone(),
            r.shell,
            r.width,
            r.shape(),
        );
        if seen.contains(&key) {
            continue;
        }
        seen.push(key);
        if let Some(d) = &r.tetra_distortion {
            out!(
                s,
                "| {} | {} | {} | {:.4} | {} | {} | {:.3} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |",
                r.preset,
                r.shape(),
                r.base_triangles,
                r.scale,
                r.subdivisions,
                r.shell,
                d.coverage_mismatch_pct,
                d.depth_mean,
                d.depth_p99,
                d.depth_max,
                d.depth_mean_rel,
                d.depth_p99 / (r.scale.abs() as f64).max(1e-30),
                d.off_edge_mean_rel,
                d.off_edge_p99_rel
            );
        }
    }
    s
}
