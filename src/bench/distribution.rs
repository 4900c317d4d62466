//! Distributions over frames, not single frames: every frame's scopes and statistics as CSV
//! (`render --frames N --csv F`), and median, p5 and p95 per scope.

use std::fmt::Write as _;

use crate::gpu::timing::FrameReport;

/// Nearest-rank quantile q ∈ [0, 1] of `v` (NaN when empty).
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize]
}

/// The columns of a set of frames: every scope name in order of first appearance (a scope
/// can be missing from some frames, e.g. the upload of a reused view).
fn names<'a>(
    reports: &'a [FrameReport],
    of: impl Fn(&'a FrameReport) -> Vec<&'a str>,
) -> Vec<&'a str> {
    let mut out: Vec<&str> = Vec::new();
    for r in reports {
        for n in of(r) {
            if !out.contains(&n) {
                out.push(n);
            }
        }
    }
    out
}

const STATS: [&str; 6] = [
    "input_assembly_vertices",
    "input_assembly_primitives",
    "vertex_shader_invocations",
    "clipping_invocations",
    "clipping_primitives",
    "fragment_shader_invocations",
];

fn stat(s: &crate::gpu::timing::PipelineStats, k: usize) -> u64 {
    [
        s.input_assembly_vertices,
        s.input_assembly_primitives,
        s.vertex_shader_invocations,
        s.clipping_invocations,
        s.clipping_primitives,
        s.fragment_shader_invocations,
    ][k]
}

/// One row per frame: frame number, CPU scopes (ms), GPU scopes (ms), pipeline statistics
/// per pass, submit→fence (ms). Absent values are empty cells.
pub fn csv(reports: &[FrameReport]) -> String {
    let cpu = names(reports, |r| r.cpu.iter().map(|s| s.name.as_str()).collect());
    let gpu = names(reports, |r| r.gpu.iter().map(|s| s.name.as_str()).collect());
    let passes = names(reports, |r| {
        r.stats.iter().map(|s| s.pass.as_str()).collect()
    });
    let mut s = String::from("frame");
    for n in &cpu {
        let _ = write!(s, ",cpu {n} ms");
    }
    for n in &gpu {
        let _ = write!(s, ",gpu {n} ms");
    }
    for p in &passes {
        for k in STATS {
            let _ = write!(s, ",{p} {k}");
        }
    }
    s.push_str(",submit to fence ms\n");
    for r in reports {
        let _ = write!(s, "{}", r.frame);
        for n in &cpu {
            s.push(',');
            if let Some(t) = r.cpu.iter().find(|t| t.name == *n) {
                let _ = write!(s, "{}", t.ms);
            }
        }
        for n in &gpu {
            s.push(',');
            if let Some(t) = r.gpu.iter().find(|t| t.name == *n) {
                let _ = write!(s, "{}", t.ms);
            }
        }
        for p in &passes {
            let st = r.stats.iter().find(|t| t.pass == *p);
            for k in 0..STATS.len() {
                s.push(',');
                if let Some(st) = st {
                    let _ = write!(s, "{}", stat(&st.stats, k));
                }
            }
        }
        let _ = writeln!(s, ",{}", r.submit_to_fence_ms);
    }
    s
}

/// "gpu frame 12.3 ms (p5 11.9, p95 13.0), gpu frame/draw …, cpu …": every scope's median and
/// spread over the frames.
/// Consecutive frames per batch of `summary`'s interval.
const BATCH: usize = 5;

pub fn summary(reports: &[FrameReport]) -> String {
    let mut parts = Vec::new();
    for (kind, list) in [
        (
            "gpu",
            names(reports, |r| r.gpu.iter().map(|s| s.name.as_str()).collect()),
        ),
        (
            "cpu",
            names(reports, |r| r.cpu.iter().map(|s| s.name.as_str()).collect()),
        ),
    ] {
        for n in list {
            let v: Vec<f64> = reports
                .iter()
                .filter_map(|r| {
                    let scopes = if kind == "gpu" { &r.gpu } else { &r.cpu };
                    scopes.iter().find(|t| t.name == n).map(|t| t.ms)
                })
                .collect();
            // The frame's median gets the order-statistic interval over the medians of
            // batches of BATCH consecutive frames: neighbouring frames share the host's
            // state, batches much less so, and 6 batches reach the nominal 95 %.
            let interval = if kind == "gpu" && n == "frame" {
                let batches: Vec<f64> = v
                    .chunks_exact(BATCH)
                    .map(crate::bench::interval::median)
                    .collect();
                if batches.len() >= 6 {
                    let (lo, hi) = crate::bench::interval::median_interval(&batches);
                    format!(
                        " [95 % CI {lo:.3}, {hi:.3} over {} batches of {BATCH}]",
                        batches.len()
                    )
                } else {
                    format!(" [no interval: it needs ≥ {} frames]", 6 * BATCH)
                }
            } else {
                String::new()
            };
            parts.push(format!(
                "{kind} {n} {:.3} ms{interval} (p5 {:.3}, p95 {:.3})",
                quantile(&v, 0.5),
                quantile(&v, 0.05),
                quantile(&v, 0.95)
            ));
        }
    }
    format!("over {} frames: {}", reports.len(), parts.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::timing::ScopeTime;

    fn report(frame: u64, draw: Option<f64>) -> FrameReport {
        let mut gpu = vec![ScopeTime {
            name: "frame".into(),
            depth: 0,
            ms: frame as f64,
        }];
        if let Some(ms) = draw {
            gpu.push(ScopeTime {
                name: "frame/draw".into(),
                depth: 1,
                ms,
            });
        }
        FrameReport {
            frame,
            gpu,
            ..Default::default()
        }
    }

    #[test]
    fn quantiles_are_nearest_rank() {
        let v: Vec<f64> = (1..=101).map(f64::from).collect();
        assert_eq!(quantile(&v, 0.5), 51.0);
        assert_eq!(quantile(&v, 0.05), 6.0);
        assert_eq!(quantile(&v, 0.95), 96.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    /// Every frame gets a row; a scope missing from a frame is an empty cell, not a shifted one.
    #[test]
    fn csv_has_one_row_per_frame_and_keeps_columns_aligned() {
        let reports = [report(1, Some(0.5)), report(2, None), report(3, Some(0.7))];
        let text = csv(&reports);
        let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), 4);
        assert!(rows.iter().all(|r| r.len() == rows[0].len()));
        let draw = rows[0]
            .iter()
            .position(|c| *c == "gpu frame/draw ms")
            .unwrap();
        assert_eq!(rows[1][draw], "0.5");
        assert_eq!(rows[2][draw], "");
        assert_eq!(rows[3][draw], "0.7");
        let s = summary(&reports);
        assert!(
            s.starts_with(
                "over 3 frames: gpu frame 2.000 ms [no interval: it needs ≥ 30 frames] (p5 1.000, p95 3.000)"
            ),
            "{s}"
        );
        // 30 frames: 6 batches of 5, medians 3, 8, …, 28; 6 batches give the range.
        let many: Vec<FrameReport> = (1..=30).map(|f| report(f, None)).collect();
        let s = summary(&many);
        assert!(
            s.contains("gpu frame 16.000 ms [95 % CI 3.000, 28.000 over 6 batches of 5]"),
            "{s}"
        );
    }
}
