//! The command line: exit codes and messages a user sees.

mod common;

use std::process::Command;

use common::{refused, runs};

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
    for (args, named) in [
        (
            &["--mode", "pom", "--pom-min", "9", "--pom-max", "4"][..],
            "--pom-min",
        ),
        (
            &["--mode", "tess", "--px-per-edge", "0"][..],
            "--px-per-edge",
        ),
    ] {
        let out = tetradisp()
            .args(["render", "--preset", "crater", "-o", "/tmp/never.png"])
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(named), "{args:?}: {stderr}");
    }
}

/// An option the method ignores exits 2 naming both flags (the method's row of the table
/// says what it reads), before any work; the same option with a method that reads it runs.
#[test]
fn options_a_method_ignores_are_exit_code_2() {
    let dir = std::env::temp_dir().join(format!("tetradisp-opt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let never = dir.join("never.png");
    for (args, flag) in [
        (&["--mode", "pom", "--upload", "direct"][..], "--upload"),
        (&["--mode", "traverse", "--reuse", "off"][..], "--reuse"),
        (&["--mode", "tetra-gpu", "--order", "mesh"][..], "--order"),
        (
            &["--mode", "tetra", "--px-per-edge", "4"][..],
            "--px-per-edge",
        ),
        (
            &["--mode", "tess", "--pom-max", "16"][..],
            "--pom-min/--pom-max",
        ),
        (&["--mode", "tess", "--handover", "off"][..], "--handover"),
        (&["--mode", "mesh", "--wireframe"][..], "--wireframe"),
        (
            &["--mode", "prism", "--heatmap", "fragments"][..],
            "--heatmap",
        ),
    ] {
        let out = tetradisp()
            .args(["render", "--preset", "crater", "-o"])
            .arg(&never)
            .args(args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        let mode = format!("--mode {}", args[1]);
        assert!(
            stderr.contains(flag) && stderr.contains(&mode),
            "{args:?} must name {flag} and {mode}: {stderr}"
        );
        assert!(!never.exists(), "{args:?} wrote its output");
    }
    // Control: the option with a method that reads it is accepted.
    let out = tetradisp()
        .args([
            "render", "--preset", "crater", "--size", "32x32", "--warmup", "0",
        ])
        .args([
            "--mode", "tetra", "--upload", "direct", "--reuse", "off", "-o",
        ])
        .arg(dir.join("ok.png"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The shell's tetrahedron edges projected to framebuffer coordinates (row 0 at the top) by
/// the library's camera: what the wireframe overlay must draw.
fn projected_edges(
    shell: &tetradisp::shell::Shell,
    view: &tetradisp::render::FrameView,
) -> Vec<(glam::Vec2, glam::Vec2)> {
    let vp = view.view_proj();
    let (w, h) = (view.width as f32, view.height as f32);
    let at = |k: u32| {
        let c = vp * shell.vertices[k as usize].position.extend(1.0);
        (c.w > view.camera.near)
            .then(|| glam::Vec2::new((c.x / c.w + 1.0) * 0.5 * w, (c.y / c.w + 1.0) * 0.5 * h))
    };
    shell
        .edges()
        .iter()
        .filter_map(|&[a, b]| Some((at(a)?, at(b)?)))
        .collect()
}

/// Distance from `q` to the segment (a, b), its `trim` px at each end left out (a segment
/// shorter than that counts as far).
fn segment_distance(q: glam::Vec2, (a, b): (glam::Vec2, glam::Vec2), trim: f32) -> f32 {
    let ab = b - a;
    let len = ab.length();
    if len <= 2.0 * trim || len == 0.0 {
        return if trim > 0.0 {
            f32::INFINITY
        } else {
            a.distance(q)
        };
    }
    let t = ((q - a).dot(ab) / (len * len)).clamp(trim / len, 1.0 - trim / len);
    (a + ab * t).distance(q)
}

/// Where the overlay changed the image, against projected edges.
#[derive(Debug)]
struct WireCheck {
    /// Pixels that differ with the overlay.
    changed: usize,
    /// Of them, those farther than 1.5 px from every edge.
    far: usize,
    /// Pixels whose centre lies within 0.25 px of an edge (1 px from its ends left out), and
    /// of them those that changed.
    on_edge: usize,
    on_edge_changed: usize,
}

fn wire_check(
    plain: &image::RgbaImage,
    wired: &image::RgbaImage,
    edges: &[(glam::Vec2, glam::Vec2)],
) -> WireCheck {
    let mut c = WireCheck {
        changed: 0,
        far: 0,
        on_edge: 0,
        on_edge_changed: 0,
    };
    for (x, y, p) in wired.enumerate_pixels() {
        let q = glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
        let nearest = |trim: f32| {
            edges
                .iter()
                .map(|&e| segment_distance(q, e, trim))
                .fold(f32::INFINITY, f32::min)
        };
        let changed = plain.get_pixel(x, y) != p;
        if changed {
            c.changed += 1;
            if nearest(0.0) > 1.5 {
                c.far += 1;
            }
        }
        if nearest(1.0) <= 0.25 {
            c.on_edge += 1;
            c.on_edge_changed += changed as usize;
        }
    }
    c
}

/// `render --wireframe --upload direct` is validation-clean and draws the shell's edges where
/// they project. A coarse displaced plane (2 × 2 quads, 24 tetrahedra) at 96², rendered with
/// and without the overlay, the same view otherwise (a scene file, so that the library builds
/// the same scene, shell and camera here; the preset earth at 64² would put an edge within
/// 1.5 px of nearly every pixel, which no misplaced line could fail): every pixel that changed
/// lies within 1.5 px of an edge projected here, and at least 90 % of the pixels whose centre
/// lies within 0.25 px of an edge changed. The 1.5 px: every line rasterisation Vulkan allows
/// at width 1 (Bresenham's diamond-exit rule, or a parallelogram one pixel wide across the
/// line or along its minor axis) covers only pixels whose centre lies within √2/2 ≈ 0.71 px of
/// the segment; vertices snap to 1/256 px, and this f32 projection agrees with the GPU's to
/// ~1e-4 px; 1.5 px is twice that. The 0.25 px: within it, each of those rules covers the
/// pixel (away from the segment's ends, which are left out). Negative control: the same
/// check against the edges of the camera moved sideways by ~5 px fails.
#[test]
fn wireframe_overlay_and_direct_upload_are_validation_clean() {
    let dir = std::env::temp_dir().join(format!("tetradisp-wire-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene_file = dir.join("coarse.toml");
    std::fs::write(
        &scene_file,
        "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 2\n\
         [displacement]\nprocedural = \"sine\"\nparam = 2.0\nresolution = 64\nscale = 0.2\n\
         [camera]\neye = [1.3, 1.6, 2.1]\ntarget = [0.0, 0.1, 0.0]\n\
         [render]\nwidth = 96\nheight = 96\nsamples = 4\n",
    )
    .unwrap();
    let render = |wireframe: bool, png: &std::path::Path| {
        let mut cmd = tetradisp();
        cmd.args(["--validate", "render", "--scene"])
            .arg(&scene_file)
            .args(["--mode", "tetra", "--warmup", "1", "--upload", "direct"]);
        if wireframe {
            cmd.arg("--wireframe");
        }
        let out = cmd.arg("-o").arg(png).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "wireframe {wireframe}: {stderr}");
        assert!(
            !stderr.contains("vulkan:"),
            "wireframe {wireframe}: validation messages: {stderr}"
        );
        image::open(png)
            .unwrap_or_else(|e| panic!("{}: {e}", png.display()))
            .to_rgba8()
    };
    let wired = render(true, &dir.join("wired.png"));
    let plain = render(false, &dir.join("plain.png"));
    assert_eq!(wired.dimensions(), (96, 96));
    assert_eq!(plain.dimensions(), wired.dimensions());

    // The scene, shell and camera as the command builds them (the tetra method drops the
    // empty tetrahedra with the entry tolerance).
    let scene = tetradisp::scene::load_scene(&scene_file).unwrap();
    let view = tetradisp::render::FrameView::from_scene(&scene);
    let shell = tetradisp::shell::Shell::for_scene(&scene, Some(view.entry_tolerance)).unwrap();
    let edges = projected_edges(&shell, &view);
    assert!(edges.len() >= 20, "only {} edges in view", edges.len());
    let c = wire_check(&plain, &wired, &edges);
    eprintln!("wireframe: {c:?}, {} edges", edges.len());
    assert!(
        c.changed > 200,
        "the overlay changed only {} pixels",
        c.changed
    );
    assert_eq!(
        c.far, 0,
        "{} of {} changed pixels lie farther than 1.5 px from every projected edge",
        c.far, c.changed
    );
    assert!(
        c.on_edge > 200,
        "only {} pixels on the projected edges",
        c.on_edge
    );
    assert!(
        c.on_edge_changed * 10 >= c.on_edge * 9,
        "only {} of the {} pixels on projected edges changed",
        c.on_edge_changed,
        c.on_edge
    );

    // Negative control: eye and target moved sideways so that the target moves 5 px.
    let cam = view.camera;
    let (eye, target) = (glam::Vec3::from(cam.eye), glam::Vec3::from(cam.target));
    let right = (target - eye).cross(glam::Vec3::from(cam.up)).normalize();
    let shift = 5.0 * (target - eye).length() * (cam.fov_y_deg.to_radians() / 2.0).tan()
        / (view.height as f32 / 2.0);
    let mut moved = view;
    moved.camera.eye = (eye + right * shift).into();
    moved.camera.target = (target + right * shift).into();
    let shifted = wire_check(&plain, &wired, &projected_edges(&shell, &moved));
    eprintln!("against the shifted camera: {shifted:?}");
    assert!(
        shifted.far * 10 > shifted.changed,
        "the check passes against a camera 5 px off: {shifted:?}"
    );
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
        "--rounds",
        "2",
        "--modes",
        "tetra,tetra-gpu,traverse,tess,pom,prism",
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
    // The environment block: every field filled, or "unknown: <why>"; on lavapipe the
    // device, driver, Mesa and loader are known, and so is the build (a git checkout).
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("b/results.json")).unwrap())
            .unwrap();
    let env = &results["environment"];
    fn leaves<'a>(
        v: &'a serde_json::Value,
        path: String,
        out: &mut Vec<(String, &'a serde_json::Value)>,
    ) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    leaves(x, format!("{path}.{k}"), out);
                }
            }
            _ => out.push((path, v)),
        }
    }
    let mut fields = Vec::new();
    leaves(env, "environment".into(), &mut fields);
    assert!(fields.len() >= 20, "{env}");
    for (path, v) in &fields {
        match v {
            serde_json::Value::String(t) => {
                assert!(!t.is_empty(), "{path} is empty");
                if t.starts_with("unknown") {
                    assert!(
                        t.len() > "unknown: ".len() && t.contains(':'),
                        "{path} = {t:?} gives no reason"
                    );
                }
            }
            serde_json::Value::Number(_) => {}
            other => panic!("{path} = {other}: neither a value nor unknown-with-a-reason"),
        }
    }
    for known in ["device", "mesa_version", "loader_version", "build"] {
        let mut sub = Vec::new();
        leaves(&env[known], known.into(), &mut sub);
        for (path, v) in sub {
            assert!(
                !v.as_str().is_some_and(|t| t.starts_with("unknown")),
                "{path} should be known on lavapipe: {v}"
            );
        }
    }
    assert!(
        std::fs::read_to_string(dir.join("b/report.md"))
            .unwrap()
            .contains("## Environment"),
        "report.md has no environment block"
    );
    let csv = std::fs::read_to_string(dir.join("b/results.csv")).unwrap();
    // tetra, tetra-gpu, traverse and prism: 2 sample counts each; tess and pom: one knob each.
    assert_eq!(
        csv.lines().count(),
        11,
        "header + one row per method and knob: {csv}"
    );
    for (mode, rows) in [
        ("crater,tetra,", 2),
        ("crater,tetra-gpu,", 2),
        ("crater,traverse,", 2),
        ("crater,prism,", 2),
        ("crater,tess,", 1),
        ("crater,pom,", 1),
    ] {
        assert_eq!(csv.matches(mode).count(), rows, "{mode} rows: {csv}");
    }
    assert!(
        report.contains("### crater: equal error") && report.contains("| ≤ s/256 | smooth | pom |"),
        "{report}"
    );
    assert!(!report.contains("not drawn"), "{report}");
    assert!(report.contains("| exact | traverse |"), "{report}");
    // Rounds: each row carries its two rounds' medians and their interval, and the report
    // the union-metric and coverage-bound tables.
    for row in results["results"].as_array().unwrap() {
        let rounds = row["gpu_frame_ms_rounds"].as_array().unwrap();
        assert_eq!(rounds.len(), 2, "{row}");
        let (lo, hi) = (
            row["gpu_frame_ms_interval"][0].as_f64(),
            row["gpu_frame_ms_interval"][1].as_f64(),
        );
        assert!(lo.is_some_and(|lo| hi.is_some_and(|hi| lo <= hi)), "{row}");
        assert!(
            row["warmup_frames"].as_u64().is_some_and(|n| n >= 10),
            "{row}"
        );
        assert!(
            row["vs_exact"]["depth_p99_union_rel"].as_f64().is_some(),
            "{row}"
        );
        // Work counts: every method with the heat-map counters has them; tess and prism,
        // whose shaders have none, have none. The
        // totals obey the shaders' own bounds: a projected tetrahedron's fragment takes at
        // most N samples (its segment's grid) and the secant steps, pom's at most its 8
        // steps and the sample at the top (its default refinement, one secant, samples none); a texel fetch is 4 a bilinear sample plus the
        // pyramid's nodes; every covered pixel had a fragment.
        let work = &row["work"];
        if row["mode"] == "tess" || row["mode"] == "prism" {
            assert!(work.is_null(), "{row}");
            continue;
        }
        let total = |k: &str| work[k].as_u64().unwrap_or_else(|| panic!("{k}: {row}"));
        let per = |k: &str| work[k].as_f64().unwrap_or_else(|| panic!("{k}: {row}"));
        let (covered, fragments, samples) = (
            total("covered_pixels"),
            total("fragments_total"),
            total("samples_total"),
        );
        assert!(covered > 0 && fragments >= covered && samples > 0, "{row}");
        let bound = match row["mode"].as_str().unwrap() {
            "tetra" | "tetra-gpu" => {
                Some(row["samples"].as_u64().unwrap() + row["secant_steps"].as_u64().unwrap())
            }
            "pom" => Some(9),
            _ => None,
        };
        if let Some(n) = bound {
            assert!(
                samples <= n * fragments,
                "{samples} samples, {fragments} fragments: {row}"
            );
        }
        let texels = (4 * samples + total("pyramid_fetches_total")) as f64 / covered as f64;
        // Both sides are sums of integers divided by one count: equal to f64 rounding.
        assert!(
            (per("texel_fetches_per_covered_pixel") - texels).abs() <= 1e-9 * texels,
            "{row}"
        );
    }
    let header = csv.lines().next().unwrap();
    assert!(
        header.contains(",samples_per_covered_px,texel_fetches_per_covered_px,"),
        "{header}"
    );
    assert!(
        report.contains("| samples / covered px | texel fetches / covered px |"),
        "{report}"
    );
    assert!(
        report.contains("### crater: equal error, counting silhouettes"),
        "{report}"
    );
    assert!(
        report.contains("### crater: equal error at coverage mismatch ≤ 0.05 %"),
        "{report}"
    );
    // --no-work: no counted frames, so no counts, and the columns say so.
    run(&[
        "--validate",
        "bench",
        "--presets",
        "crater",
        "--modes",
        "slab",
        "--samples",
        "auto",
        "--sizes",
        "32x32",
        "--views",
        "1",
        "--rounds",
        "1",
        "--no-errors",
        "--no-work",
        "--quiet",
        "--out",
        "b-no-work",
    ]);
    let uncounted: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("b-no-work/results.json")).unwrap())
            .unwrap();
    let rows = uncounted["results"].as_array().unwrap();
    assert!(
        !rows.is_empty() && rows.iter().all(|r| r["work"].is_null()),
        "{uncounted}"
    );
    // diff reads bench results too: a run against itself is no change throughout.
    let same = run(&["diff", "b/results.json", "b/results.json", "--json", "-"]);
    let same: serde_json::Value = serde_json::from_str(&same).unwrap();
    let compared = same["compared"].as_array().unwrap();
    assert_eq!(compared.len(), 10, "{same:#}");
    assert!(
        compared.iter().all(|c| c["verdict"] == "no_change"),
        "{same:#}"
    );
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
        .args([
            "--mode", "tetra", "--reuse", "off", "--frames", "5", "--csv",
        ])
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

/// Arguments that are wrong in themselves exit 2 before any work, and the message names the
/// flag: negative numbers reach the flag's own parser (not clap's "unexpected argument"),
/// contradictory sampling flags are refused, and the soak's own arguments are checked (a NaN
/// limit would accept any growth). Control: the same flags with valid values run.
#[test]
fn hostile_arguments_name_their_flag() {
    let dir = std::env::temp_dir().join(format!("tetradisp-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("a.png");
    let png = png.to_str().unwrap();
    let afile = dir.join("afile");
    std::fs::write(&afile, "").unwrap();
    let afile = afile.to_str().unwrap();
    let same = dir.join("same.json");
    let same = same.to_str().unwrap();
    for (args, named) in [
        // Two outputs on one file: the trace would overwrite the report.
        (
            vec!["--trace", same, "render", "--report", same, "-o", png],
            "--report and --trace both write",
        ),
        (
            vec![
                "render",
                "--heatmap",
                "fragments",
                "--heatmap-out",
                png,
                "-o",
                png,
            ],
            "-o and --heatmap-out both write",
        ),
        (vec!["stress", "--size", "16", "--out", afile], "--out"),
        // The scene is checked before the SPIR-V folder is written (the assert below).
        (
            vec![
                "shaders",
                "--dump-spirv",
                png,
                "--stats",
                "--preset",
                "bogus",
            ],
            "bogus",
        ),
        (
            vec![
                "bench",
                "--presets",
                "crater",
                "--scale-factors",
                "1e30",
                "--out",
                afile,
            ],
            "--scale-factors",
        ),
        (vec!["--device", "-1", "devices"], "--device"),
        (vec!["render", "--samples", "-1", "-o", png], "--samples"),
        (
            vec!["render", "--refine-to", "-1", "-o", png],
            "--refine-to",
        ),
        (vec!["probe", "--pixel", "-1,5"], "--pixel"),
        (vec!["render", "-o", ".png"], "no name"),
        (
            vec![
                "render",
                "--intersect",
                "sampled",
                "--samples",
                "exact",
                "-o",
                png,
            ],
            "--intersect sampled --samples exact",
        ),
        (vec!["soak", "--max-growth", "nan"], "--max-growth"),
        (vec!["soak", "--max-growth=-1e9"], "--max-growth"),
        (vec!["soak", "--frames", "2"], "--frames 2 --points 20"),
        (vec!["soak", "--points", "1"], "--points"),
    ] {
        let out = tetradisp().args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(named),
            "{args:?} must name {named:?}: {stderr}"
        );
        assert!(
            !stderr.contains("unexpected argument"),
            "{args:?}: {stderr}"
        );
    }
    assert!(
        !std::path::Path::new(png).exists(),
        "a refused run wrote its image"
    );
    // Control: valid values of the same flags run.
    runs(
        tetradisp()
            .args([
                "render",
                "--size",
                "16x16",
                "--warmup",
                "0",
                "--samples",
                "2",
            ])
            .args(["--intersect", "sampled", "--refine-to", "0.5", "-o", png]),
    );
    runs(tetradisp().args(["probe", "--size", "16x16", "--pixel", "3,5"]));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `compare` refuses inputs that are not depths (NaN, zero, negative; +inf is "no surface")
/// and a scale whose reciprocal overflows, naming the file and pixel or the flag; exit 2.
/// Control: the same files with valid depths compare.
#[test]
fn compare_refuses_what_is_not_a_depth() {
    let dir = std::env::temp_dir().join(format!("tetradisp-cmpin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, d: &[f32]| {
        let p = dir.join(name);
        tetradisp::image_io::write_pfm(&p, 2, 2, d).unwrap();
        p
    };
    let good = write("good.pfm", &[1.0, 2.0, f32::INFINITY, 3.0]);
    let nan = write("nan.pfm", &[f32::NAN; 4]);
    let negative = write("neg.pfm", &[1.0, -2.0, 1.0, 1.0]);
    for (test, named) in [(&nan, "nan.pfm"), (&negative, "neg.pfm")] {
        let stderr = refused(tetradisp().arg("compare").arg(&good).arg(test));
        assert!(
            stderr.contains(named) && stderr.contains("not depths"),
            "{stderr}"
        );
    }
    let stderr = refused(
        tetradisp()
            .arg("compare")
            .arg(&good)
            .arg(&good)
            .args(["--scale", "1e-320"]),
    );
    assert!(stderr.contains("--scale"), "{stderr}");
    runs(
        tetradisp()
            .arg("compare")
            .arg(&good)
            .arg(&good)
            .args(["--scale", "0.1"]),
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Inputs that are not regular files exit 2 at once instead of blocking (a FIFO with no
/// writer) or reading until memory runs out (`/dev/zero`): as the scene file and as a depth
/// file of `compare`. Each run must end within 20 s (a blocked read would never end; the
/// child is killed and the test fails). Control: a regular scene file renders.
#[test]
fn pipes_and_devices_are_refused_at_once() {
    let dir = std::env::temp_dir().join(format!("tetradisp-fifo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("scene.toml");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path; mkfifo only creates the node.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
    let png = dir.join("a.png");
    let runs: Vec<Vec<std::ffi::OsString>> = vec![
        vec![
            "render".into(),
            "--scene".into(),
            fifo.clone().into(),
            "-o".into(),
            png.clone().into(),
        ],
        vec![
            "render".into(),
            "--scene".into(),
            "/dev/zero".into(),
            "-o".into(),
            png.clone().into(),
        ],
        vec!["compare".into(), "/dev/zero".into(), fifo.clone().into()],
    ];
    for args in runs {
        let mut child = tetradisp()
            .args(&args)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let t0 = std::time::Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if t0.elapsed() > std::time::Duration::from_secs(20) {
                child.kill().unwrap();
                panic!("{args:?} did not end within 20 s");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        };
        let mut stderr = String::new();
        std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
        assert_eq!(status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains("not a regular file"), "{args:?}: {stderr}");
    }
    let scene = dir.join("ok.toml");
    let text = tetradisp()
        .args(["render", "--preset", "crater", "--dump-scene"])
        .output()
        .unwrap()
        .stdout;
    std::fs::write(&scene, text).unwrap();
    let out = tetradisp()
        .args(["render", "--size", "16x16", "--warmup", "0", "--scene"])
        .arg(&scene)
        .arg("-o")
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
