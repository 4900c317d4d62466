//! Timing studies from the command line: perf frames (its rows, a flight, its work counts
//! against the heat map), `diff` on real runs, and `tools/gpu-study`.

mod common;

use std::process::Command;

use common::{refused, runs};

fn tetradisp() -> Command {
    Command::new(common::bin())
}

/// `perf frames ARGS --json JSON` under validation: asserts it succeeds with no validation
/// message, returns its stdout and the JSON it wrote.
fn perf_frames(args: &[&str], json: &std::path::Path) -> (String, serde_json::Value) {
    let out = tetradisp()
        .args(["--validate", "perf", "frames"])
        .args(args)
        .arg("--json")
        .arg(json)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("vulkan:"), "validation messages: {stderr}");
    let v = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    (stdout, v)
}

/// `perf frames` runs (its table and JSON row), also flying a camera path, which it names;
/// a path file that is not one is refused with its name, before any device work.
#[test]
fn perf_frames_times_the_preset_view_and_a_flight() {
    let dir = common::fresh_dir("perf-frames");
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/paths/crater.json");
    for flight in [None, Some(path)] {
        let json = dir.join("perf.json");
        let mut args = vec!["--presets", "crater", "--size", "48x40", "--rounds", "1"];
        args.extend(["--frames", "2"]);
        if let Some(p) = flight {
            args.extend(["--camera-path", p]);
        }
        let (stdout, v) = perf_frames(&args, &json);
        assert_eq!(stdout.contains("flight: "), flight.is_some(), "{stdout}");
        // perf frames' default, `--modes default`: what render draws there, the slab.
        assert!(stdout.contains("| crater | slab | 48×40 |"), "{stdout}");
        let rows = &v["rows"];
        assert_eq!(rows.as_array().map(Vec::len), Some(1));
        assert!(rows[0]["gpu_frame_ms"].as_f64().is_some_and(|ms| ms > 0.0));
        assert_eq!(
            rows[0]["gpu_frame_ms_rounds"].as_array().map(Vec::len),
            Some(1)
        );
        assert!(v["environment"]["device"]["name"].is_string());
        // The work counts are the heat map's totals of the same view and method (perf
        // frames' default list, each preset's default method: render's, without --mode):
        // what `render --heatmap` counts.
        if flight.is_none() {
            for (kind, field) in [
                ("fragments", "fragments_total"),
                ("samples", "samples_total"),
            ] {
                let out = tetradisp()
                    .current_dir(&dir)
                    .args([
                        "--validate",
                        "render",
                        "--preset",
                        "crater",
                        "--size",
                        "48x40",
                    ])
                    .args(["--heatmap", kind, "-o", "heat.png"])
                    .output()
                    .unwrap();
                let stdout = String::from_utf8_lossy(&out.stdout).into_owned()
                    + &String::from_utf8_lossy(&out.stderr);
                let total: u64 = stdout
                    .split("): total ")
                    .nth(1)
                    .and_then(|t| t.split_whitespace().next())
                    .and_then(|t| t.parse().ok())
                    .unwrap_or_else(|| panic!("no heat-map total: {stdout}"));
                assert_eq!(rows[0]["work"][field].as_u64(), Some(total), "{kind}");
            }
        }
    }
    let bad = dir.join("not-a-path.json");
    std::fs::write(&bad, "{\"keyframes\": 3}").unwrap();
    let stderr = refused(
        tetradisp()
            .args(["perf", "frames", "--presets", "crater", "--camera-path"])
            .arg(&bad),
    );
    assert!(stderr.contains("not-a-path.json"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `perf frames --shadings deferred,forward` times each method once per shading in the same
/// rounds: two rows of the slab, named by the last column and in the JSON; the deferred one
/// has a resolve pass, and so has its ceiling (the ceiling is shaded where its method is),
/// the forward one neither. Control: `--shading` and `--shadings` together are refused.
#[test]
fn perf_frames_times_both_shadings_in_one_run() {
    let dir = common::fresh_dir("perf-shadings");
    let json = dir.join("perf.json");
    let (stdout, v) = perf_frames(
        &[
            "--presets",
            "crater",
            "--modes",
            "slab",
            "--size",
            "48x40",
            "--rounds",
            "1",
            "--frames",
            "2",
            "--shadings",
            "deferred,forward",
        ],
        &json,
    );
    for shading in ["deferred", "forward"] {
        assert!(
            stdout
                .lines()
                .any(|l| l.starts_with("| crater | slab |")
                    && l.ends_with(&format!("| {shading} |"))),
            "no {shading} row: {stdout}"
        );
    }
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        let deferred = r["shading"] == "deferred";
        // serde_json writes a NaN (no such pass) as null.
        let resolve = r["gpu_resolve_ms"].as_f64().filter(|ms| *ms > 0.0);
        let ceiling_resolve = r["ceiling_gpu_resolve_ms"].as_f64().filter(|ms| *ms > 0.0);
        assert_eq!(resolve.is_some(), deferred, "{r:#}");
        assert_eq!(ceiling_resolve.is_some(), deferred, "{r:#}");
    }
    let stderr = refused(
        tetradisp()
            .args([
                "perf",
                "frames",
                "--presets",
                "crater",
                "--shading",
                "forward",
            ])
            .args(["--shadings", "deferred,forward"]),
    );
    assert!(stderr.contains("--shadings"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The ceiling's shape (`--ceiling-grid`, `--ceiling-texels`) changes its triangles and its
/// samples, not its pixels. At 64² a 16 × 16 grid's squares are llvmpipe's 4×4 blocks, each
/// cut by its diagonal, so every block is shaded twice: 2 invocations a pixel, against the
/// two-triangle layer's one plus the diagonal's blocks (≤ 1.25: 31 of 256 blocks). Both
/// cover every pixel once (shared edges rasterise watertight: no crack, no pixel twice) and
/// take the same samples: the segments are 4.5 texels, so the sample count ceil(texels) + 1
/// is safe from the ~1e-7 by which another triangle's interpolation moves the length (at
/// the default 4 it flips some pixels' count to 6), and a sample changes its side only where
/// |h − D| < 1e-6 (~0.03 of the 4096 pixels' ~8 samples: two pixels allowed). A segment
/// 3 × as long takes 3 × the grid samples before the first crossing at the same height
/// fraction: at least one more a pixel. The control is the two-triangle layer's own row.
/// An option only the ceiling reads is refused for a method without a ceiling probe.
#[test]
fn the_ceiling_s_shape_changes_its_triangles_and_samples_not_its_pixels() {
    let dir = common::fresh_dir("ceiling-shape");
    let json = dir.join("perf.json");
    let row = |shape: &[&str]| {
        let mut args = vec![
            "--presets",
            "crater",
            "--modes",
            "ceiling",
            "--size",
            "64x64",
        ];
        args.extend(["--rounds", "1", "--frames", "1"]);
        args.extend(shape);
        let (_, v) = perf_frames(&args, &json);
        let r = &v["rows"][0];
        let px = 64.0 * 64.0;
        assert_eq!(r["covered_pixels"], 64 * 64, "{r:#}");
        assert_eq!(r["work"]["fragments_per_covered_pixel"], 1.0, "{r:#}");
        (
            r["fragment_invocations"].as_f64().unwrap() / px,
            r["work"]["samples_per_covered_pixel"].as_f64().unwrap(),
        )
    };
    let (plain_fs, plain_samples) = row(&["--ceiling-texels", "4.5"]);
    let (grid_fs, grid_samples) = row(&["--ceiling-texels", "4.5", "--ceiling-grid", "16"]);
    let (_, long_samples) = row(&["--ceiling-texels", "13.5"]);
    assert!(plain_fs <= 1.25, "{plain_fs}");
    assert_eq!(grid_fs, 2.0);
    assert!(
        (grid_samples - plain_samples).abs() <= 2.0 / 4096.0,
        "same segment, same samples: {plain_samples} {grid_samples}"
    );
    assert!(
        long_samples >= plain_samples + 1.0,
        "{plain_samples} {long_samples}"
    );
    for (args, named) in [
        (
            &["--modes", "pom", "--ceiling-grid", "4"][..],
            "--ceiling-grid",
        ),
        (&["--ceiling-grid", "0"][..], "--ceiling-grid 0"),
        (&["--ceiling-texels", "-1"][..], "--ceiling-texels -1"),
    ] {
        let stderr = refused(
            tetradisp()
                .args(["perf", "frames", "--presets", "crater"])
                .args(args),
        );
        assert!(stderr.contains(named), "{args:?}: {stderr}");
    }
    let stderr = refused(
        tetradisp()
            .args([
                "render",
                "--preset",
                "crater",
                "--mode",
                "slab",
                "--ceiling-grid",
                "4",
            ])
            .arg("-o")
            .arg(dir.join("x.png")),
    );
    assert!(stderr.contains("--ceiling-grid"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `diff` on two real runs: N = 64 against N = 4 on crater is slower, a run against itself
/// is no change, and the attribute that differs (samples) is named. A file that is not a
/// perf-frames result is refused with its name. The contrast is chosen to dwarf the noise:
/// with the height clip off every fragment takes all its N samples, 16 × as many, and the
/// frame measured 4.3× [4.0, 5.5] (N = 16 against 4 was only 1.14× [0.98, 1.20] once the
/// clip and the lighter affine ray cast had cut the fixed cost, and failed in CI).
#[test]
fn diff_calls_more_samples_slower_and_a_run_against_itself_no_change() {
    let dir = std::env::temp_dir().join(format!("tetradisp-diff-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for n in ["4", "64"] {
        runs(
            tetradisp()
                .args(["--validate", "perf", "frames", "--presets", "crater"])
                .args(["--size", "160x120", "--rounds", "6", "--frames", "3"])
                .args(["--no-height-clip", "--samples", n, "--json"])
                .arg(dir.join(format!("n{n}.json"))),
        );
    }
    let diff = |a: &str, b: &str| {
        let out = tetradisp()
            .arg("diff")
            .arg(dir.join(a))
            .arg(dir.join(b))
            .args(["--json", "-"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v
    };
    let slower = diff("n4.json", "n64.json");
    let c = &slower["compared"][0];
    assert_eq!(c["verdict"], "slower", "{slower:#}");
    assert_eq!(c["differs_in"][0][0], "samples", "{slower:#}");
    let same = diff("n4.json", "n4.json");
    assert_eq!(same["compared"][0]["verdict"], "no_change", "{same:#}");
    assert_eq!(same["compared"][0]["ratio"], 1.0);
    assert_eq!(
        same["environment_differs"].as_array().map(Vec::len),
        Some(0)
    );
    let table = tetradisp()
        .arg("diff")
        .arg(dir.join("n4.json"))
        .arg(dir.join("n64.json"))
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&table.stdout);
    assert!(
        table.contains("| crater traverse 160×120 |") && table.contains("| slower |"),
        "{table}"
    );
    std::fs::write(dir.join("other.json"), "[]").unwrap();
    let stderr = refused(
        tetradisp()
            .arg("diff")
            .arg(dir.join("other.json"))
            .arg(dir.join("n4.json")),
    );
    assert!(stderr.contains("other.json"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `tools/gpu-study` runs from a built binary (smoke sizes, validation on) and leaves one
/// folder: the devices, perf frames of every method with its JSON, the bench's report,
/// plots and results, perf decompose, and a README with the environment and the tables.
#[test]
fn the_gpu_study_script_writes_its_folder() {
    let dir = std::env::temp_dir().join(format!("tetradisp-study-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tools/gpu-study"))
        .arg(env!("CARGO_BIN_EXE_tetradisp"))
        .arg(&dir)
        .env("TETRADISP_STUDY", "smoke")
        .env("TETRADISP_STUDY_VALIDATE", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let log = std::fs::read_to_string(dir.join("study.log")).unwrap();
    assert!(!log.contains("vulkan:"), "validation messages: {log}");
    for f in [
        "devices.txt",
        "devices.json",
        "perf-frames.md",
        "perf-frames.json",
        "perf-decompose.md",
        "bench/report.md",
        "bench/results.json",
        "bench/plot.png",
        "README.md",
    ] {
        assert!(dir.join(f).exists(), "the study wrote no {f}: {stderr}");
    }
    let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
    assert!(
        readme.contains("## Environment") && readme.contains("- device: "),
        "{readme}"
    );
    // Every method the renderer core draws has its perf-frames row.
    for m in ["tetra", "tetra-gpu", "traverse", "prism", "tess", "pom"] {
        assert!(
            readme.contains(&format!("| crater | {m} |")),
            "{m}: {readme}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
