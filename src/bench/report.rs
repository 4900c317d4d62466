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

fn p99_union_vs_exact(r: &ConfigResult) -> f64 {
    r.vs_exact
        .as_ref()
        .map_or(f64::NAN, |e| e.depth_p99_union_rel)
}

fn p99_union_vs_smooth(r: &ConfigResult) -> f64 {
    r.vs_smooth
        .as_ref()
        .map_or(f64::NAN, |e| e.depth_p99_union_rel)
}

/// The equal-error tables' metrics: the p99 over the pixels both images hit (the first
/// tables'), the p99 over their union with a miss counted as s, and the first with the
/// coverage mismatch held to ≤ 0.05 % (a silhouette lost or gained is then at most 1 pixel
/// in 2000).
#[derive(Clone, Copy, PartialEq)]
enum Metric {
    BothHit,
    Union,
    BothHitCoverage,
}

type ErrorOf = fn(&ConfigResult) -> f64;

/// The coverage mismatch the third table allows, %.
const COVERAGE_BOUND_PCT: f64 = 0.05;

/// The targets of the equal-error tables: p99 |Δdepth| ≤ s/64 and ≤ s/256.
pub const TARGETS: [(f64, &str); 2] = [(1.0 / 64.0, "s/64"), (1.0 / 256.0, "s/256")];

/// The work columns of a row: FS invocations (pipeline statistics; lavapipe counts whole
/// 4×4 blocks, a partial one's dead lanes included), then the heat map's samples and texel
/// fetches per covered pixel ("—" for a method without the counters).
fn work_cells(r: &ConfigResult) -> String {
    let (samples, texels) = r.work.as_ref().map_or(("—".into(), "—".into()), |w| {
        (
            format!("{:.2}", w.samples_per_covered_pixel),
            format!("{:.1}", w.texel_fetches_per_covered_pixel),
        )
    });
    format!(
        "{:.2} | {samples} | {texels}",
        r.fragments_per_covered_pixel
    )
}

/// Texel fetches within this fraction of each other rank as a tie: the counts are exact,
/// but a 1 % difference in work is no order that frame times noisy by ±10 % on a shared
/// host could confirm or contradict.
const WORK_TIE: f64 = 0.01;

/// The methods that reached one target, cheapest first by time, and the same methods
/// ordered by texel fetches per covered pixel (`≈` between a tie): the line under an
/// equal-error table that says whether the work ranks them as lavapipe's time does.
fn ranking_line(label: &str, reached: &[&ConfigResult]) -> Option<String> {
    let fetches = |r: &ConfigResult| {
        r.work
            .map_or(f64::NAN, |w| w.texel_fetches_per_covered_pixel)
    };
    let counted: Vec<&ConfigResult> = reached
        .iter()
        .copied()
        .filter(|r| r.work.is_some())
        .collect();
    if counted.len() < 2 {
        return None;
    }
    let tied = |a: f64, b: f64| (a - b).abs() <= WORK_TIE * a.max(b);
    let mut by_time = counted.clone();
    by_time.sort_by(|a, b| a.gpu_frame_ms_median.total_cmp(&b.gpu_frame_ms_median));
    let mut by_work = counted.clone();
    by_work.sort_by(|a, b| fetches(a).total_cmp(&fetches(b)));
    let time_names = by_time
        .iter()
        .map(|r| r.mode.to_string())
        .collect::<Vec<_>>()
        .join(" < ");
    let mut work_names = by_work[0].mode.to_string();
    for w in by_work.windows(2) {
        let sep = if tied(fetches(w[0]), fetches(w[1])) {
            " ≈ "
        } else {
            " < "
        };
        work_names.push_str(sep);
        work_names.push_str(&w[1].mode.to_string());
    }
    // The orders agree where no method faster than another does clearly more work.
    let agree = by_time.iter().enumerate().all(|(i, a)| {
        by_time[i + 1..]
            .iter()
            .all(|b| fetches(a) <= fetches(b) || tied(fetches(a), fetches(b)))
    });
    let uncounted: String = reached
        .iter()
        .filter(|r| r.work.is_none())
        .map(|r| {
            format!(
                "; {} ({:.2} ms) has no counters",
                r.mode, r.gpu_frame_ms_median
            )
        })
        .collect();
    let order = if agree {
        "the same order"
    } else {
        "a different order"
    };
    Some(format!(
        "- {label}: by GPU time {time_names}; by texel fetches / covered px {work_names} ({order}){uncounted}"
    ))
}

/// Per target and reference, the cheapest configuration (GPU frame ms) of each method that
/// reaches it, its ratio to tetra's cheapest, the coverage mismatch and its work beside it,
/// then, per target and reference, the methods that reached it ranked by time and by work.
fn equal_error(s: &mut String, rows: &[&ConfigResult], metric: Metric) {
    let mut methods: Vec<crate::render::method::MethodId> = rows.iter().map(|r| r.mode).collect();
    methods.sort();
    methods.dedup();
    let mut rankings = Vec::new();
    // `\|` keeps the absolute-value bars from splitting the cell (GitHub-flavoured tables).
    out!(s, "| target p99 \\|Δdepth\\| | reference | method | cheapest reaching it | GPU frame ms | × tetra | coverage mismatch % | FS invocations / covered px | samples / covered px | texel fetches / covered px |");
    out!(s, "|---|---|---|---|---:|---:|---:|---:|---:|---:|");
    for (target, name) in TARGETS {
        let (exact_error, smooth_error): (ErrorOf, ErrorOf) = match metric {
            Metric::Union => (p99_union_vs_exact, p99_union_vs_smooth),
            _ => (p99_vs_exact, p99_vs_smooth),
        };
        for (reference, error_of, cov_of) in [
            (
                "exact",
                exact_error,
                (|r: &ConfigResult| {
                    r.vs_exact
                        .as_ref()
                        .map_or(f64::NAN, |e| e.coverage_mismatch_pct)
                }) as fn(&ConfigResult) -> f64,
            ),
            ("smooth", smooth_error, |r: &ConfigResult| {
                r.vs_smooth
                    .as_ref()
                    .map_or(f64::NAN, |e| e.coverage_mismatch_pct)
            }),
        ] {
            let allowed = |r: &ConfigResult| {
                metric != Metric::BothHitCoverage || cov_of(r) <= COVERAGE_BOUND_PCT
            };
            let cheapest = |m| {
                rows.iter()
                    .copied()
                    .filter(|r| r.mode == m && error_of(r) <= target && allowed(r))
                    .min_by(|a, b| a.gpu_frame_ms_median.total_cmp(&b.gpu_frame_ms_median))
            };
            let tetra_ms =
                cheapest(crate::render::method::MethodId::Tetra).map(|r| r.gpu_frame_ms_median);
            let mut reached = Vec::new();
            for &m in &methods {
                match cheapest(m) {
                    Some(r) => {
                        reached.push(r);
                        out!(
                            s,
                            "| ≤ {name} | {reference} | {m} | {} | {:.2} | {} | {:.3} | {} |",
                            r.sampling(),
                            r.gpu_frame_ms_median,
                            tetra_ms.map_or("—".into(), |t| format!(
                                "{:.2}",
                                r.gpu_frame_ms_median / t
                            )),
                            cov_of(r),
                            work_cells(r)
                        )
                    }
                    None => {
                        let best = rows
                            .iter()
                            .filter(|r| r.mode == m && error_of(r).is_finite() && allowed(r))
                            .min_by(|a, b| error_of(a).total_cmp(&error_of(b)));
                        match best {
                            Some(r) => out!(
                                s,
                                "| ≤ {name} | {reference} | {m} | never reaches it (best: {} with p99/s {:.2e}) | {:.2} | — | {:.3} | {} |",
                                r.sampling(),
                                error_of(r),
                                r.gpu_frame_ms_median,
                                cov_of(r),
                                work_cells(r)
                            ),
                            None => {
                                // Nothing within the coverage bound: say how close it came.
                                let least = rows
                                    .iter()
                                    .filter(|r| r.mode == m && cov_of(r).is_finite())
                                    .min_by(|a, b| cov_of(a).total_cmp(&cov_of(b)));
                                match (metric, least) {
                                    (Metric::BothHitCoverage, Some(r)) => out!(
                                        s,
                                        "| ≤ {name} | {reference} | {m} | never within {COVERAGE_BOUND_PCT} % coverage mismatch (least: {} with {:.3} %) | {:.2} | — | {:.3} | {} |",
                                        r.sampling(),
                                        cov_of(r),
                                        r.gpu_frame_ms_median,
                                        cov_of(r),
                                        work_cells(r)
                                    ),
                                    _ => out!(s, "| ≤ {name} | {reference} | {m} | no error data | | | | | | |"),
                                }
                            }
                        }
                    }
                }
            }
            rankings.extend(ranking_line(&format!("≤ {name}, {reference}"), &reached));
        }
    }
    if !rankings.is_empty() {
        out!(s);
        out!(s, "The methods that reach each target, cheapest first:");
        out!(s);
        for line in rankings {
            out!(s, "{line}");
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
    // Every file under a temporary name, all renamed together at the end: an interrupted
    // or failed bench leaves none of them (`cli::output::Outputs`).
    let mut files = crate::cli::output::Outputs::default();
    let w = |files: &mut crate::cli::output::Outputs, name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(files.temp(&p), text).map_err(|e| Error::file(&p, format!("writing: {e}")))
    };
    let json = serde_json::to_string_pretty(
        &serde_json::json!({ "kind": "bench", "environment": environment, "device": device, "results": results }),
    )
    .map_err(|e| Error::Runtime(format!("results.json: {e}")))?;
    w(&mut files, "results.json", json)?;
    w(&mut files, "results.csv", csv(results))?;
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
                &mut files,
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
    w(&mut files, "report.md", md)?;
    files.commit()?;
    Ok(())
}

/// A CSV text field: quoted (RFC 4180) where it holds a comma, a quote or a line break, as
/// "8–32 steps, 8 bisections" does.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv(results: &[ConfigResult]) -> String {
    let mut s = String::from("preset,mode,quality,mapping,refine_to,base_triangles,scale,samples,subdivisions,width,height,shell,upload,tetrahedra,pt_triangles,gpu_frame_ms_median,gpu_frame_ms_ci_lo,gpu_frame_ms_ci_hi,rounds,warmup_frames,outliers,gpu_frame_ms_p95,gpu_upload_ms,gpu_draw_ms,gpu_draw_ms_p95,gpu_resolve_ms,cpu_decompose_ms,fragment_invocations,fragments_per_covered_px,samples_per_covered_px,texel_fetches_per_covered_px,pyramid_fetches_per_covered_px,hits_per_covered_px,exact_coverage_mismatch_pct,exact_holes,exact_depth_mean,exact_depth_p99,exact_depth_max,exact_depth_mean_rel,exact_flip,exact_psnr,exact_depth_p99_union_rel,smooth_coverage_mismatch_pct,smooth_holes,smooth_depth_mean,smooth_depth_p99,smooth_depth_max,smooth_depth_mean_rel,smooth_flip,smooth_psnr,smooth_depth_p99_union_rel\n");
    for r in results {
        let e = |x: &Option<crate::bench::sweep::ErrorSummary>| match x {
            Some(e) => format!(
                "{},{},{},{},{},{},{},{},{}",
                e.coverage_mismatch_pct,
                e.holes,
                e.depth_mean,
                e.depth_p99,
                e.depth_max,
                e.depth_mean_rel,
                e.flip_mean,
                e.psnr_db,
                e.depth_p99_union_rel
            ),
            None => ",,,,,,,,".into(),
        };
        // Empty cells for a method without the heat-map counters.
        let work = r.work.map_or(",,,".into(), |w| {
            format!(
                "{},{},{},{}",
                w.samples_per_covered_pixel,
                w.texel_fetches_per_covered_pixel,
                w.pyramid_fetches_per_covered_pixel,
                w.hits_per_covered_pixel
            )
        });
        out!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{:?},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            csv_field(&r.preset),
            r.mode,
            csv_field(&r.quality),
            r.mapping,
            r.refine_to.map_or(String::new(), |e| e.to_string()),
            r.base_triangles,
            r.scale,
            csv_field(&r.sampling()),
            csv_field(&r.subdivisions),
            r.width,
            r.height,
            r.shell,
            r.upload,
            r.tetrahedra,
            r.pt_triangles_mean,
            r.gpu_frame_ms_median,
            r.gpu_frame_ms_interval.0,
            r.gpu_frame_ms_interval.1,
            r.rounds,
            r.warmup_frames,
            r.outliers,
            r.gpu_frame_ms_p95,
            r.gpu_upload_ms_median,
            r.gpu_draw_ms_median,
            r.gpu_draw_ms_p95,
            r.gpu_resolve_ms_median,
            r.cpu_decompose_ms_median,
            r.fragment_invocations_mean,
            r.fragments_per_covered_pixel,
            work,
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
        "- sweep: presets {:?}, samples {:?}, subdivisions {:?}, sizes {:?}, loose shell {:?}, scale factors {:?}, uploads {:?}, mappings {:?} (smooth hand-over: {handover}), refine to {:?}; {} views on an orbit; each configuration warmed up until steady, then {} rounds of {} timed frames per view (after {} dropped on switching in), the configurations of a scene in an order shuffled from seed {} each round; {:.0} s in all",
        spec.presets, spec.samples, spec.subdivisions, spec.sizes, spec.loose, spec.scale_factors, spec.uploads, spec.mappings, spec.refine_to, spec.views, spec.rounds.rounds, spec.rounds.frames, spec.rounds.switch_in, spec.rounds.seed, wall_s
    );
    out!(s, "- GPU frame: the median over every timed frame, [the 95 % order-statistic interval of the rounds' medians], (p95); a row marked `noisy` has more than 5 % of its frames beyond Tukey's far fence (3 IQR). Draw, resolve and decomposition are medians over every timed frame.");
    out!(s, "- Work, one untimed frame per view, over the pixels any fragment reached: FS inv/px is the draw's fragment-shader invocations (pipeline statistics; lavapipe counts whole 4×4 blocks, a partial one's dead lanes included), samples/px the height samples (each a bilinear fetch of {} texels) and texel fetches/px those texels plus the cell-pyramid nodes read (the heat map's counters; — for a method without them). Work that a GPU pays per sample ranks the methods as these columns do; lavapipe also pays per 4×4 block.", crate::bench::work::TEXELS_PER_SAMPLE);
    out!(s, "- GPU times are medians of the timestamp scopes over all timed frames of all views; errors are means over the views (max: over all views) against the exact tetrahedral reference and the smooth-shell reference. Depth errors are world units along the view axis; `rel` divides the mean by the displacement scale s. Against the smooth-shell reference only coverage and depth are compared: it is shaded from its own fine geometry without the colour texture, so its image metrics (in results.json) are not a like-for-like comparison. On a CPU device the timings are noisy (±10–20 %): compare rows of one run.\n");
    let mut presets: Vec<&str> = results.iter().map(|r| r.preset.as_str()).collect();
    presets.dedup();
    for p in presets {
        out!(s, "## {p}\n");
        out!(s, "| method / N | mapping | s | subdiv | size | shell | upload | tets | GPU frame ms [95 % CI] (p95) | draw ms | resolve ms | CPU decomp ms | FS inv/px | samples/px | texel fetches/px | exact: cov % | holes | depth mean | p99 | max | rel | ꟻLIP | PSNR | smooth: cov % | holes | depth mean | p99 | rel | off edges: rel | p99 / s |");
        out!(s, "|---:|---|---:|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
        for r in results.iter().filter(|r| r.preset == p) {
            let (e, m) = (
                r.vs_exact.clone().unwrap_or_default(),
                r.vs_smooth.clone().unwrap_or_default(),
            );
            out!(
                s,
                "| {} | {} | {:.4} | {} | {}×{} | {} | {:?} | {} | {:.2} [{:.2}, {:.2}] ({:.2}){} | {:.2} | {:.2} | {:.3} | {} | {:.3} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.4} | {:.1} | {:.3} | {} | {:.2e} | {:.2e} | {:.2e} | {:.2e} | {:.2e} |",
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
                r.gpu_frame_ms_interval.0,
                r.gpu_frame_ms_interval.1,
                r.gpu_frame_ms_p95,
                if r.noisy { " noisy" } else { "" },
                r.gpu_draw_ms_median,
                r.gpu_resolve_ms_median,
                r.cpu_decompose_ms_median,
                work_cells(r),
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
            equal_error(&mut s, &rows, Metric::BothHit);
            out!(s, "### {p}: equal error, counting silhouettes\n");
            out!(s, "The same targets for the p99 over the union of the pixels either image hits, where a pixel only one of them hits counts as an error of one shell thickness s: a method that loses more than 1 % of the union's pixels cannot reach any target.\n");
            equal_error(&mut s, &rows, Metric::Union);
            out!(
                s,
                "### {p}: equal error at coverage mismatch ≤ {COVERAGE_BOUND_PCT} %\n"
            );
            out!(s, "The first table's metric, among the configurations whose coverage mismatch against that reference is at most {COVERAGE_BOUND_PCT} % of the pixels.\n");
            equal_error(&mut s, &rows, Metric::BothHitCoverage);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::work::WorkCounts;
    use crate::render::method::MethodId;

    fn row(mode: MethodId, ms: f64, samples: u64, pyramid: u64) -> ConfigResult {
        ConfigResult {
            mode,
            gpu_frame_ms_median: ms,
            work: Some(WorkCounts::from_totals(100, 120, samples, pyramid, 90)),
            ..ConfigResult::default()
        }
    }

    /// The line says which order each ranking gives and whether they agree; texel fetches
    /// count the pyramid's nodes beside 4 a sample, so they can reorder what samples alone
    /// rank; a method without counters is left out of both rankings.
    #[test]
    fn the_ranking_line_orders_by_time_and_by_texel_fetches() {
        let slab = row(MethodId::Slab, 3.6, 800, 0);
        let pom = row(MethodId::Pom, 3.0, 1500, 0);
        let line = ranking_line("≤ s/64, exact", &[&slab, &pom]).unwrap();
        assert_eq!(
            line,
            "- ≤ s/64, exact: by GPU time pom < slab; by texel fetches / covered px slab < pom (a different order)"
        );
        // Fewer samples than pom, but 4 × 900 + 2500 nodes = 6100 fetches against its 6000.
        let slab_walk = row(MethodId::Slab, 3.6, 900, 2500);
        let line = ranking_line("t", &[&slab_walk, &pom]).unwrap();
        assert!(
            line.ends_with("by texel fetches / covered px pom < slab (the same order)"),
            "{line}"
        );
        // Within 1 %: a tie, which agrees with either time order.
        let slab_tie = row(MethodId::Slab, 3.6, 1490, 0);
        let line = ranking_line("t", &[&slab_tie, &pom]).unwrap();
        assert!(
            line.ends_with("pom ≈ slab (the same order)")
                || line.ends_with("slab ≈ pom (the same order)"),
            "{line}"
        );
        let mut tess = row(MethodId::Tess, 1.0, 0, 0);
        tess.work = None;
        assert_eq!(ranking_line("t", &[&tess, &pom]), None);
        let line = ranking_line("t", &[&tess, &slab, &pom]).unwrap();
        assert!(
            line.ends_with("slab < pom (a different order); tess (1.00 ms) has no counters"),
            "{line}"
        );
    }
}
