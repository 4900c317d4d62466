//! `tetradisp diff A.json B.json`: two timing results side by side. It matches their
//! configurations and, for each one both have, prints the GPU frame-time ratio B/A with its
//! 95 % bootstrap interval over the rounds and a verdict (faster, slower, no change within
//! noise: `bench::interval`). Configurations only one file has are listed, and so are the
//! environment fields and row attributes in which the two differ, since a verdict means
//! most when they differ in the one thing under study. It exits 0 whatever the verdicts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::bench::interval::{ratio_interval, verdict, Verdict, NOISE_THRESHOLD};
use crate::{Error, Result};

#[derive(clap::Args)]
pub struct DiffArgs {
    /// The baseline: a `perf frames --json` file or a bench's results.json.
    pub a: PathBuf,
    /// The candidate, of the same kind.
    pub b: PathBuf,
    /// Also write the comparison as JSON (`-` for standard output, instead of the table).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// What a results file holds: where its rows are, the fields that name a configuration,
/// and the attributes compared beside it.
struct Kind {
    rows: &'static str,
    key: &'static [&'static str],
    attributes: &'static [&'static str],
}

const PERF_FRAMES: Kind = Kind {
    rows: "rows",
    key: &["preset", "method", "width", "height"],
    attributes: &["samples", "tetrahedra", "base_triangles"],
};
const BENCH: Kind = Kind {
    rows: "results",
    key: &[
        "preset",
        "mode",
        "quality",
        "mapping",
        "refine_to",
        "subdivisions",
        "width",
        "height",
        "shell",
        "upload",
        "scale",
    ],
    attributes: &["tetrahedra", "base_triangles"],
};

struct Results {
    kind: &'static str,
    attributes: &'static [&'static str],
    environment: Value,
    rows: BTreeMap<String, Value>,
}

fn load(path: &Path) -> Result<Results> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, e))?;
    let v: Value =
        serde_json::from_str(&text).map_err(|e| Error::file(path, format!("not JSON: {e}")))?;
    let (name, kind) = match v.get("kind").and_then(Value::as_str) {
        Some("perf frames") => ("perf frames", PERF_FRAMES),
        Some("bench") => ("bench", BENCH),
        _ => {
            return Err(Error::file(
                path,
                "not a timing results file: diff reads `perf frames --json` files and bench's \
                 results.json (written since they record their rounds)",
            ))
        }
    };
    let rows = v
        .get(kind.rows)
        .and_then(Value::as_array)
        .ok_or_else(|| Error::file(path, format!("no \"{}\" array", kind.rows)))?;
    let mut by_key = BTreeMap::new();
    for row in rows {
        // The fields in order, absent ones (no refinement) left out, fractions to 4
        // significant digits (s = 0.12, not its f32 widened to 0.119999997…), and
        // width × height as one size.
        let mut parts: Vec<String> = Vec::new();
        for k in kind.key {
            let text = match &row[*k] {
                Value::Null => continue,
                Value::String(s) => s.clone(),
                Value::Number(n) if n.is_f64() => {
                    format!("{k} {}", format_significant(n.as_f64().unwrap_or(f64::NAN)))
                }
                other => other.to_string(),
            };
            if *k == "height" {
                let w = parts.pop().unwrap_or_default();
                parts.push(format!("{w}×{text}"));
            } else {
                parts.push(text);
            }
        }
        let key = parts.join(" ");
        if by_key.insert(key.clone(), row.clone()).is_some() {
            return Err(Error::file(
                path,
                format!("configuration {key} appears twice"),
            ));
        }
    }
    Ok(Results {
        kind: name,
        attributes: kind.attributes,
        environment: v.get("environment").cloned().unwrap_or(Value::Null),
        rows: by_key,
    })
}

/// `x` to 4 significant digits, without trailing zeros.
fn format_significant(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return x.to_string();
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Leaf fields of `v` as dotted paths.
fn flatten(prefix: &str, v: &Value, out: &mut BTreeMap<String, String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&p, x, out);
            }
        }
        other => {
            out.insert(prefix.to_string(), other.to_string());
        }
    }
}

/// The environment fields that differ, leaving out the date (two runs always differ in it).
fn environment_differences(a: &Value, b: &Value) -> Vec<(String, String, String)> {
    let (mut fa, mut fb) = (BTreeMap::new(), BTreeMap::new());
    flatten("", a, &mut fa);
    flatten("", b, &mut fb);
    let keys: std::collections::BTreeSet<&String> = fa.keys().chain(fb.keys()).collect();
    keys.into_iter()
        .filter(|k| *k != "date")
        .filter_map(|k| {
            let (x, y) = (fa.get(k), fb.get(k));
            (x != y).then(|| {
                let show = |v: Option<&String>| v.cloned().unwrap_or_else(|| "absent".into());
                (k.clone(), show(x), show(y))
            })
        })
        .collect()
}

fn rounds(row: &Value) -> Vec<f64> {
    row["gpu_frame_ms_rounds"]
        .as_array()
        .map(|v| v.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default()
}

#[derive(serde::Serialize)]
struct Compared {
    configuration: String,
    a_ms: f64,
    b_ms: f64,
    ratio: f64,
    interval: (f64, f64),
    verdict: Verdict,
    a_rounds: usize,
    b_rounds: usize,
    /// Row attributes that differ: (name, A's, B's).
    differs_in: Vec<(String, String, String)>,
}

pub fn run(args: &DiffArgs) -> Result<()> {
    if let Some(p) = args.json.as_deref().filter(|p| p.as_os_str() != "-") {
        crate::cli::output::check(p, crate::cli::output::Kind::Json, "--json")?;
    }
    let (a, b) = (load(&args.a)?, load(&args.b)?);
    if a.kind != b.kind {
        return Err(Error::input(format!(
            "diff: {} is a {} result and {} a {} one: compare results of one kind",
            args.a.display(),
            a.kind,
            args.b.display(),
            b.kind
        )));
    }
    let mut compared = Vec::new();
    for (key, ra) in &a.rows {
        let Some(rb) = b.rows.get(key) else { continue };
        let (xa, xb) = (rounds(ra), rounds(rb));
        let (ratio, lo, hi) = ratio_interval(&xa, &xb);
        let differs_in = a
            .attributes
            .iter()
            .filter(|f| ra[**f] != rb[**f])
            .map(|f| (f.to_string(), ra[*f].to_string(), rb[*f].to_string()))
            .collect();
        compared.push(Compared {
            configuration: key.clone(),
            a_ms: crate::bench::interval::median(&xa),
            b_ms: crate::bench::interval::median(&xb),
            ratio,
            interval: (lo, hi),
            verdict: verdict(lo, hi),
            a_rounds: xa.len(),
            b_rounds: xb.len(),
            differs_in,
        });
    }
    let only = |x: &Results, y: &Results| -> Vec<String> {
        x.rows
            .keys()
            .filter(|k| !y.rows.contains_key(*k))
            .cloned()
            .collect()
    };
    let (only_a, only_b) = (only(&a, &b), only(&b, &a));
    let environment = environment_differences(&a.environment, &b.environment);
    if let Some(p) = &args.json {
        let text = serde_json::to_string_pretty(&serde_json::json!({
            "a": args.a, "b": args.b,
            "noise_threshold": NOISE_THRESHOLD,
            "compared": compared,
            "only_in_a": only_a, "only_in_b": only_b,
            "environment_differs": environment,
        }))
        .map_err(|e| Error::Runtime(format!("diff: {e}")))?;
        if p.as_os_str() == "-" {
            crate::say!("{text}");
            return Ok(());
        }
        let mut files = crate::cli::output::Outputs::default();
        std::fs::write(files.temp(p), text).map_err(|e| Error::file(p, e))?;
        files.commit()?;
    }
    crate::say!(
        "B = {}, A = {}: GPU frame ms, median over the rounds' medians; B/A with a 95 % bootstrap interval; changes under {:.0} % are no change",
        args.b.display(),
        args.a.display(),
        NOISE_THRESHOLD * 100.0
    );
    crate::say!(
        "| configuration | A ms | B ms | B / A [95 % CI] | verdict | rounds (A, B) | differs in |"
    );
    crate::say!("|---|---:|---:|---:|---|---:|---|");
    for c in &compared {
        let differs: Vec<String> = c
            .differs_in
            .iter()
            .map(|(f, x, y)| format!("{f} {x} → {y}"))
            .collect();
        crate::say!(
            "| {} | {:.3} | {:.3} | {:.3} [{:.3}, {:.3}] | {} | {}, {} | {} |",
            c.configuration,
            c.a_ms,
            c.b_ms,
            c.ratio,
            c.interval.0,
            c.interval.1,
            c.verdict,
            c.a_rounds,
            c.b_rounds,
            differs.join("; ")
        );
    }
    for (name, list) in [("A", &only_a), ("B", &only_b)] {
        if !list.is_empty() {
            crate::say!("only in {name}: {}", list.join(", "));
        }
    }
    if environment.is_empty() {
        crate::say!("environments: the same (the date aside)");
    } else {
        crate::say!(
            "warning: the environments differ in {} fields; a verdict may reflect them as well as the change under study:",
            environment.len()
        );
        for (k, x, y) in &environment {
            crate::say!("  {k}: {x} → {y}");
        }
    }
    Ok(())
}
