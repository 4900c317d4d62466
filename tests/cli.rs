//! The command line: exit codes and messages a user sees.

use std::process::Command;

fn tetradisp() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tetradisp"))
}

#[test]
fn no_vulkan_device_is_a_clear_error_with_exit_code_2() {
    // Point the loader at a driver manifest that does not exist: it then finds no device.
    let out = tetradisp()
        .args(["devices"])
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(
        stderr.contains("tools/setup"),
        "the error must name the fix: {stderr}"
    );
}

#[test]
fn devices_lists_what_the_project_depends_on() {
    let out = tetradisp().args(["devices"]).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for key in [
        "timestampPeriod",
        "timestampValidBits",
        "pipeline statistics",
        "geometry shader",
        "max fragment inputs",
    ] {
        assert!(stdout.contains(key), "missing {key}: {stdout}");
    }
}

#[test]
fn render_plane_writes_png_pfm_and_report() {
    let dir = std::env::temp_dir().join(format!("tetradisp-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (png, pfm, json) = (dir.join("p.png"), dir.join("p.pfm"), dir.join("p.json"));
    let out = tetradisp()
        .args([
            "--validate",
            "render",
            "--preset",
            "plane",
            "--mode",
            "mesh",
            "--size",
            "96x64",
            "--warmup",
            "1",
            "-o",
        ])
        .arg(&png)
        .arg("--depth-out")
        .arg(&pfm)
        .arg("--report")
        .arg(&json)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("vulkan:"), "validation messages: {stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("gpu ms:") && stdout.contains("draw"),
        "{stdout}"
    );
    let img = image::open(&png).unwrap();
    assert_eq!((img.width(), img.height()), (96, 64));
    let (w, h, depth) = tetradisp::image_io::read_pfm(&pfm).unwrap();
    assert_eq!((w, h), (96, 64));
    assert!(
        depth.iter().any(|d| d.is_finite()) && depth.iter().all(|d| d.is_infinite() || *d > 0.0)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(report["gpu"].as_array().unwrap().len() >= 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unknown_preset_is_exit_code_2() {
    let out = tetradisp()
        .args(["render", "--preset", "nope", "-o", "/tmp/never.png"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope"));
}

#[test]
fn bad_baseline_knobs_are_exit_code_2() {
    for args in [
        ["--mode", "pom", "--pom-min", "9", "--pom-max", "4"],
        ["--mode", "tess", "--px-per-edge", "0", "--pom-max", "32"],
    ] {
        let out = tetradisp()
            .args(["render", "--preset", "crater", "-o", "/tmp/never.png"])
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(args[2]), "{args:?}: {stderr}");
    }
}

#[test]
fn wireframe_overlay_and_direct_upload_are_validation_clean() {
    let dir = std::env::temp_dir().join(format!("tetradisp-wire-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = tetradisp()
        .args([
            "--validate",
            "render",
            "--preset",
            "earth",
            "--size",
            "64x64",
            "--warmup",
            "1",
            "--wireframe",
            "--upload",
            "direct",
            "-o",
        ])
        .arg(dir.join("e.png"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("vulkan:"), "validation messages: {stderr}");
    assert!(image::open(dir.join("e.png")).is_ok());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn reference_compare_and_bench_commands_produce_their_outputs() {
    let dir = std::env::temp_dir().join(format!("tetradisp-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |args: &[&str]| {
        let out = tetradisp().args(args).current_dir(&dir).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{args:?}: {stderr}");
        assert!(
            !stderr.contains("vulkan:"),
            "{args:?}: validation messages: {stderr}"
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    run(&[
        "reference",
        "--preset",
        "crater",
        "--size",
        "48x48",
        "-o",
        "r.png",
        "--depth-out",
        "r.pfm",
    ]);
    run(&[
        "render",
        "--preset",
        "crater",
        "--size",
        "48x48",
        "--warmup",
        "0",
        "-o",
        "g.png",
        "--depth-out",
        "g.pfm",
    ]);
    let cmp = run(&[
        "compare",
        "r.pfm",
        "g.pfm",
        "--images",
        "r.png",
        "g.png",
        "--scale",
        "0.12",
        "--heatmap",
        "h.png",
    ]);
    assert!(
        cmp.contains("coverage mismatch") && cmp.contains("FLIP mean"),
        "{cmp}"
    );
    assert!(dir.join("h.png").exists());
    let report = run(&[
        "--validate",
        "bench",
        "--presets",
        "crater",
        "--samples",
        "2,4",
        "--sizes",
        "48x48",
        "--views",
        "2",
        "--warmup",
        "0",
        "--frames",
        "1",
        "--paths",
        "cpu,gpu,traverse",
        "--modes",
        "tetra,tess,pom,prism",
        "--px-per-edge",
        "8",
        "--pom-steps",
        "8",
        "--quiet",
        "--out",
        "b",
    ]);
    assert!(
        report.contains("## crater") && report.contains("## Mapping distortion"),
        "{report}"
    );
    for f in [
        "results.json",
        "results.csv",
        "report.md",
        "plot.svg",
        "plot.png",
        "plot_smooth.svg",
        "plot_smooth.png",
    ] {
        assert!(dir.join("b").join(f).exists(), "bench did not write {f}");
    }
    let csv = std::fs::read_to_string(dir.join("b/results.csv")).unwrap();
    // tetra: 2 sample counts × 3 paths; prism: 2 sample counts; tess and pom: one knob each.
    assert_eq!(
        csv.lines().count(),
        11,
        "header + one row per method, knob and path: {csv}"
    );
    for (mode, rows) in [
        ("crater,tetra,", 6),
        ("crater,prism,", 2),
        ("crater,tess,", 1),
        ("crater,pom,", 1),
    ] {
        assert_eq!(csv.matches(mode).count(), rows, "{mode} rows: {csv}");
    }
    for path in [",gpu,", ",traverse,"] {
        assert_eq!(csv.matches(path).count(), 2, "{path} rows: {csv}");
    }
    assert!(
        report.contains("### crater: equal error") && report.contains("| ≤ s/256 | smooth | pom |"),
        "{report}"
    );
    assert!(!report.contains("not drawn"), "{report}");
    assert!(report.contains("affine, traverse"), "{report}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `render --frames N --csv F`: one CSV row per timed frame (a header and N rows, every row as
/// wide as the header), the median/p5/p95 line printed; --csv without --frames is a user error.
#[test]
fn render_writes_every_timed_frame_as_csv() {
    let dir = std::env::temp_dir().join(format!("tetradisp-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("frames.csv");
    let png = dir.join("f.png");
    let out = tetradisp()
        .args([
            "--validate",
            "render",
            "--preset",
            "crater",
            "--size",
            "48x48",
        ])
        .args(["--no-reuse", "--frames", "5", "--csv"])
        .arg(&csv)
        .arg("-o")
        .arg(&png)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("over 5 frames: gpu frame "), "{stdout}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<usize> = text.lines().map(|l| l.split(',').count()).collect();
    assert_eq!(rows.len(), 6, "{text}");
    assert!(rows.iter().all(|&n| n == rows[0]), "{text}");
    assert!(text.lines().next().unwrap().contains("gpu frame/draw ms"));
    assert!(text.contains("frame/draw fragment_shader_invocations"));
    let refused = tetradisp()
        .args(["render", "--preset", "crater", "--csv"])
        .arg(dir.join("x.csv"))
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--frames"));
    std::fs::remove_dir_all(&dir).unwrap();
}
