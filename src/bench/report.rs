//! Benchmark output: results.json, results.csv, report.md (tables a person reads) and
//! plot.svg and plot_smooth.svg (GPU time against error vs each reference, Pareto fronts marked),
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

/// Indices of the configurations on the Pareto front of (time, error) within `group`:
/// no other point is at least as fast and at least as accurate, and strictly one of them.
pub fn pareto(points: &[(f64, f64)]) -> Vec<usize> {
    (0..points.len())
        .filter(|&i| {
            let (t, e) = points[i];
            t.is_finite()
                && e.is_finite()
                && !points
                    .iter()
                    .any(|&(t2, e2)| t2 <= t && e2 <= e && (t2 < t || e2 < e))
        })
        .collect()
}

fn error_vs_exact(r: &ConfigResult) -> f64 {
    r.vs_exact.as_ref().map_or(f64::NAN, |e| e.depth_mean_rel)
}

fn error_vs_smooth(r: &ConfigResult) -> f64 {
    r.vs_smooth.as_ref().map_or(f64::NAN, |e| e.depth_mean_rel)
}

/// One plotted series: the preset, and the mapping when the sweep has several.
fn series(results: &[ConfigResult], r: &ConfigResult) -> String {
    let mut shapes: Vec<String> = results.iter().map(|r| r.shape()).collect();
    shapes.sort();
    shapes.dedup();
    if shapes.len() > 1 {
        format!("{} ({})", r.preset, r.shape())
    } else {
        r.preset.clone()
    }
}

pub fn write_all(
    dir: &Path,
    spec: &SweepSpec,
    device: &DeviceInfo,
    results: &[ConfigResult],
    wall_s: f64,
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, format!("creating: {e}")))?;
    let w = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| Error::file(&p, format!("writing: {e}")))
    };
    let json =
        serde_json::to_string_pretty(&serde_json::json!({ "device": device, "results": results }))
            .map_err(|e| Error::Runtime(format!("results.json: {e}")))?;
    w("results.json", json)?;
    w("results.csv", csv(results))?;
    w("report.md", markdown(spec, device, results, wall_s))?;
    w(
        "plot.svg",
        svg(
            results,
            error_vs_exact,
            "mean |Δdepth| / s vs exact reference",
        ),
    )?;
    w(
        "plot_smooth.svg",
        svg(
            results,
            error_vs_smooth,
            "mean |Δdepth| / s vs smooth-shell reference",
        ),
    )?;
    Ok(())
}

fn csv(results: &[ConfigResult]) -> String {
    let mut s = String::from("preset,mapping,refine_to,base_triangles,scale,samples,subdivisions,width,height,shell,upload,path,tetrahedra,pt_triangles,gpu_frame_ms_median,gpu_frame_ms_p95,gpu_upload_ms,gpu_draw_ms,gpu_draw_ms_p95,gpu_resolve_ms,cpu_decompose_ms,fragment_invocations,fragments_per_covered_px,exact_coverage_mismatch_pct,exact_holes,exact_depth_mean,exact_depth_p99,exact_depth_max,exact_depth_mean_rel,exact_flip,exact_psnr,smooth_coverage_mismatch_pct,smooth_holes,smooth_depth_mean,smooth_depth_p99,smooth_depth_max,smooth_depth_mean_rel,smooth_flip,smooth_psnr\n");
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
            "{},{},{},{},{},{},{},{},{},{},{:?},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.preset,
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
            r.path,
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
    out!(
        s,
        "- sweep: presets {:?}, samples {:?}, subdivisions {:?}, sizes {:?}, loose shell {:?}, scale factors {:?}, uploads {:?}, paths {:?}, mappings {:?}, refine to {:?}; {} views on an orbit, {} warm-up + {} timed frames per view; {:.0} s in all",
        spec.presets, spec.samples, spec.subdivisions, spec.sizes, spec.loose, spec.scale_factors, spec.uploads, spec.paths, spec.mappings, spec.refine_to, spec.views, spec.warmup, spec.frames, wall_s
    );
    out!(s, "- GPU times are medians (p95 in brackets) of the timestamp scopes over all timed frames of all views; errors are means over the views (max: over all views) against the exact tetrahedral reference and the smooth-shell reference. Depth errors are world units along the view axis; `rel` divides the mean by the displacement scale s. Against the smooth-shell reference only coverage and depth are compared: it is shaded from its own fine geometry without the colour texture, so its image metrics (in results.json) are not a like-for-like comparison. On a CPU device the timings are noisy (±10–20 %): compare rows of one run.\n");
    let mut presets: Vec<&str> = results.iter().map(|r| r.preset.as_str()).collect();
    presets.dedup();
    for p in presets {
        out!(s, "## {p}\n");
        out!(s, "| N | mapping | s | subdiv | size | shell | upload | tets | GPU frame ms | draw ms | resolve ms | CPU decomp ms | frags/px | exact: cov % | holes | depth mean | p99 | max | rel | ꟻLIP | PSNR | smooth: cov % | holes | depth mean | p99 | rel | off edges: rel | p99 / s |");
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
    out!(
        s,
        "\n![GPU time against error vs the exact reference](plot.svg)\n"
    );
    out!(s, "![GPU time against error vs the smooth-shell reference (what the mappings approximate)](plot_smooth.svg)");
    s
}

const COLORS: [&str; 10] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2",
    "#7f7f7f", "#bcbd22",
];

/// GPU frame time (x, linear) against a mean depth error relative to s (y, log10), one
/// colour per series (preset, and mapping when there are several), its Pareto front as a
/// line.
fn svg(results: &[ConfigResult], error_of: fn(&ConfigResult) -> f64, y_label: &str) -> String {
    let (w, h, m) = (720.0, 480.0, 60.0);
    let pts: Vec<(f64, f64)> = results
        .iter()
        .map(|r| (r.gpu_frame_ms_median, error_of(r)))
        .collect();
    let finite: Vec<&(f64, f64)> = pts
        .iter()
        .filter(|p| p.0.is_finite() && p.1.is_finite() && p.1 > 0.0)
        .collect();
    let mut s = format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
    if finite.is_empty() {
        s.push_str(
            "<text x=\"20\" y=\"40\">no error data (run without --no-errors)</text></svg>\n",
        );
        return s;
    }
    let xmax = finite.iter().map(|p| p.0).fold(0.0, f64::max) * 1.1;
    let (ylo, yhi) = finite
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1.log10()), b.max(p.1.log10()))
        });
    let (ylo, yhi) = (ylo.floor(), yhi.ceil().max(ylo.floor() + 1.0));
    let px = |x: f64| m + (x / xmax) * (w - 2.0 * m);
    let py = |y: f64| h - m - ((y.log10() - ylo) / (yhi - ylo)) * (h - 2.0 * m);
    out!(
        s,
        "<line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>",
        h - m,
        w - m,
        h - m
    );
    out!(
        s,
        "<line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>",
        h - m
    );
    for k in 0..=5 {
        let x = xmax * k as f64 / 5.0;
        out!(
            s,
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{x:.1}</text>",
            px(x),
            h - m + 18.0
        );
    }
    for e in ylo as i32..=yhi as i32 {
        let y = 10f64.powi(e);
        out!(s, "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">1e{e}</text><line x1=\"{m}\" y1=\"{:.1}\" x2=\"{}\" y2=\"{:.1}\" stroke=\"#ddd\"/>", m - 6.0, py(y) + 4.0, py(y), w - m, py(y));
    }
    out!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">GPU frame time, ms (median)</text>",
        w / 2.0,
        h - 15.0
    );
    out!(s, "<text x=\"15\" y=\"{}\" transform=\"rotate(-90 15 {})\" text-anchor=\"middle\">{y_label}</text>", h / 2.0, h / 2.0);
    let labels: Vec<String> = results.iter().map(|r| series(results, r)).collect();
    let mut presets: Vec<&str> = labels.iter().map(|l| l.as_str()).collect();
    presets.dedup();
    for (ci, p) in presets.iter().enumerate() {
        let color = COLORS[ci % COLORS.len()];
        let idx: Vec<usize> = (0..results.len())
            .filter(|&i| labels[i] == *p && pts[i].1 > 0.0 && pts[i].1.is_finite())
            .collect();
        let group: Vec<(f64, f64)> = idx.iter().map(|&i| pts[i]).collect();
        let mut front: Vec<usize> = pareto(&group).into_iter().map(|k| idx[k]).collect();
        front.sort_by(|&a, &b| pts[a].0.total_cmp(&pts[b].0));
        let line: Vec<String> = front
            .iter()
            .map(|&i| format!("{:.1},{:.1}", px(pts[i].0), py(pts[i].1)))
            .collect();
        out!(s, "<polyline points=\"{}\" fill=\"none\" stroke=\"{color}\" stroke-width=\"2\" stroke-dasharray=\"6 3\"/>", line.join(" "));
        for &i in &idx {
            let on = front.contains(&i);
            out!(
                s,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"{}\" fill=\"{}\" stroke=\"{color}\" stroke-width=\"2\"/><text x=\"{:.1}\" y=\"{:.1}\" fill=\"{color}\">{}</text>",
                px(pts[i].0),
                py(pts[i].1),
                if on { 5 } else { 4 },
                if on { color } else { "white" },
                px(pts[i].0) + 7.0,
                py(pts[i].1) - 6.0,
                results[i].sampling()
            );
        }
        out!(s, "<rect x=\"{}\" y=\"{}\" width=\"12\" height=\"12\" fill=\"{color}\"/><text x=\"{}\" y=\"{}\">{p}</text>", w - m - 230.0, m + 18.0 * ci as f64, w - m - 212.0, m + 18.0 * ci as f64 + 11.0);
    }
    out!(
        s,
        "<text x=\"{}\" y=\"{}\">filled, dashed: Pareto front</text>",
        w - m - 230.0,
        m + 18.0 * presets.len() as f64 + 14.0
    );
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let pts = [(1.0, 10.0), (2.0, 5.0), (3.0, 6.0), (4.0, 1.0), (2.0, 5.0)];
        let f = super::pareto(&pts);
        assert_eq!(f, vec![0, 1, 3, 4]);
    }
}
