//! Frame captures for RenderDoc (`--capture`), checked by replaying them: `render --capture 3`
//! runs under `renderdoccmd capture` (Debian's RenderDoc 1.24, on lavapipe, validation on),
//! and tests/capture_replay.py opens the capture with python3-renderdoc's replay API. The
//! capture must hold the frame as `render` drew and reported it: the labelled passes in the
//! order of the frame report's GPU scopes, the ray cast's index count equal to the report's
//! input-assembly count, the depth attachment at the end of the frame equal to the depth
//! `render` wrote, and the debug names of the shell's buffers and pipelines. Negative control:
//! a capture of another method fails the count check against tetra's report. A machine
//! without RenderDoc fails these tests with the package to install; they never skip.

use std::path::Path;
use std::process::Command;

use serde_json::Value;

const SIZE: u32 = 64;

mod common;

use common::{bin, fresh_dir};

/// `renderdoccmd capture` of `tetradisp --validate render --capture 3:f.rdc …` in `dir`;
/// returns the frame report `render` wrote.
fn capture(dir: &Path, render_args: &[&str]) -> Value {
    let mut cmd = Command::new("renderdoccmd");
    cmd.args(["capture", "-w", "-d"])
        .arg(dir)
        .arg("-c")
        .arg(dir.join("renderdoc-template"))
        .arg(bin())
        .args(["--validate", "render", "--capture", "3:f.rdc"])
        .args(["--size", &format!("{SIZE}x{SIZE}")])
        .args(["-o", "f.png", "--depth-out", "f.pfm", "--report", "f.json"])
        .args(render_args);
    let out = cmd.output().unwrap_or_else(|e| {
        panic!("renderdoccmd: {e}: install RenderDoc with tools/setup (Debian: renderdoccmd, python3-renderdoc)")
    });
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "renderdoccmd: {stdout}\n{stderr}");
    assert!(!stderr.contains("vulkan:"), "validation messages: {stderr}");
    assert!(
        dir.join("f.rdc").is_file(),
        "no capture written: {stdout}\n{stderr}"
    );
    let report = std::fs::read_to_string(dir.join("f.json"))
        .unwrap_or_else(|e| panic!("render wrote no report ({e}): {stdout}\n{stderr}"));
    serde_json::from_str(&report).unwrap()
}

/// The replay's account of a capture (tests/capture_replay.py).
fn replay(capture: &Path) -> Value {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/capture_replay.py");
    // Debian's module is in /usr/lib/python3/dist-packages: its own interpreter sees it.
    let out = Command::new("/usr/bin/python3")
        .arg(script)
        .arg(capture)
        .arg(SIZE.to_string())
        .arg(SIZE.to_string())
        .output()
        .expect("/usr/bin/python3: install python3 with tools/setup");
    assert!(
        out.status.success(),
        "replaying {}: {} (python3-renderdoc is installed by tools/setup)",
        capture.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn actions(replay: &Value) -> &Vec<Value> {
    replay["actions"].as_array().unwrap()
}

/// Whether the capture holds the frame `report` describes: the passes (the GPU scopes under
/// "frame", as debug labels, in order) and the ray cast's and resolve's vertex counts (the
/// draws inside each label: indices × instances, against the pass's input-assembly count).
fn matches_report(replay: &Value, report: &Value) -> Result<(), String> {
    let scopes: Vec<&str> = report["gpu"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["depth"] == 1)
        .map(|s| s["name"].as_str().unwrap().trim_start_matches("frame/"))
        .collect();
    let all = actions(replay);
    let frame = all
        .iter()
        .position(|a| a["marker"] == true && a["name"] == "frame")
        .ok_or("no \"frame\" label in the capture")?;
    let depth = all[frame]["depth"].as_u64().unwrap();
    let inside: Vec<&Value> = all[frame + 1..]
        .iter()
        .take_while(|a| a["depth"].as_u64().unwrap() > depth)
        .collect();
    let passes: Vec<&str> = inside
        .iter()
        .filter(|a| a["marker"] == true && a["depth"].as_u64() == Some(depth + 1))
        .map(|a| a["name"].as_str().unwrap())
        .collect();
    if passes != scopes {
        return Err(format!("passes {passes:?}, the report's scopes {scopes:?}"));
    }
    for stat in report["stats"].as_array().unwrap() {
        let pass = stat["pass"].as_str().unwrap().trim_start_matches("frame/");
        let at = inside
            .iter()
            .position(|a| a["marker"] == true && a["name"] == pass)
            .ok_or(format!("no {pass:?} label"))?;
        let d = inside[at]["depth"].as_u64().unwrap();
        let vertices: u64 = inside[at + 1..]
            .iter()
            .take_while(|a| a["depth"].as_u64().unwrap() > d)
            .filter(|a| a["draw"] == true)
            .map(|a| a["num_indices"].as_u64().unwrap() * a["num_instances"].as_u64().unwrap())
            .sum();
        let want = stat["input_assembly_vertices"].as_u64().unwrap();
        if vertices != want {
            return Err(format!(
                "{pass}: the capture's draws assemble {vertices} vertices, the report {want}"
            ));
        }
    }
    Ok(())
}

/// The depth `render` wrote (PFM, read back top row first; view-axis distance).
fn render_depth(path: &Path) -> Vec<f32> {
    let (w, h, d) = tetradisp::image_io::read_pfm(path).unwrap();
    assert_eq!((w, h), (SIZE, SIZE));
    d
}

#[test]
fn a_captured_frame_replays_as_render_drew_it() {
    let dir = fresh_dir("capture-tetra");
    // tetra, --reuse off: frame 3 decomposes and uploads, so every pass a method can have is
    // in it.
    let report = capture(
        &dir,
        &["--preset", "crater", "--mode", "tetra", "--reuse", "off"],
    );
    let r = replay(&dir.join("f.rdc"));
    matches_report(&r, &report).unwrap();
    let passes: Vec<&str> = actions(&r)
        .iter()
        .filter(|a| a["marker"] == true)
        .map(|a| a["name"].as_str().unwrap())
        .collect();
    assert_eq!(passes, ["frame", "upload", "draw", "resolve", "readback"]);

    // The depth attachment after the last command, through the project's own reverse-Z
    // inverse, is what render read back and wrote: the same texels, so the same bits.
    let texels: Vec<f32> = r["depth"]["texels"]
        .as_array()
        .expect("the capture has a D32 attachment of the frame's size")
        .iter()
        .map(|v| v.as_f64().unwrap() as f32)
        .collect();
    let scene = tetradisp::scene::presets::scene("crater").unwrap();
    let cam = scene.desc.camera;
    let written = render_depth(&dir.join("f.pfm"));
    let mut compared = 0;
    for y in 0..SIZE as usize {
        for x in 0..SIZE as usize {
            let d = texels[y * SIZE as usize + x];
            let z = tetradisp::gpu::target::view_depth_from_reverse_z(d, cam.near, cam.far);
            let want = written[y * SIZE as usize + x];
            assert_eq!(
                z.to_bits(),
                want.to_bits(),
                "pixel ({x}, {y}): {z} vs {want}"
            );
            compared += z.is_finite() as usize;
        }
    }
    assert!(compared > 1000, "only {compared} covered pixels");

    let names: Vec<&str> = r["resources"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    for want in [
        "tetrahedron table",
        "prism table",
        "g-buffer",
        "offscreen depth",
        "tetra resolve",
    ] {
        assert!(
            names.contains(&want),
            "no resource named {want:?} in {names:?}"
        );
    }
    assert!(
        names.iter().any(|n| n.starts_with("tetra ray cast")),
        "no ray-cast pipeline among {names:?}"
    );
    let comments = r["comments"].as_str().expect("the capture has comments");
    assert!(
        comments.contains("scene: crater; method: tetra"),
        "{comments}"
    );
}

/// The negative control: a capture of another method (every tetrahedron's faces, drawn
/// without a decomposition) does not match tetra's report.
#[test]
fn a_capture_of_another_method_fails_the_count_check() {
    let tetra_dir = fresh_dir("capture-control-tetra");
    // Both shade in the resolve (`--shading auto` for either), so their passes agree and the
    // vertex counts are what tells them apart.
    let tetra = capture(&tetra_dir, &["--preset", "crater", "--mode", "tetra"]);
    let dir = fresh_dir("capture-control-tet-faces");
    let other = capture(&dir, &["--preset", "crater", "--mode", "tet-faces"]);
    let r = replay(&dir.join("f.rdc"));
    matches_report(&r, &other).unwrap();
    let e = matches_report(&r, &tetra).expect_err("tet-faces' capture matches tetra's report");
    assert!(e.contains("vertices"), "{e}");
}

/// Without RenderDoc in the process, --capture exits 2 before any work and says how to
/// start it; a command without a frame loop refuses the flag.
#[test]
fn capture_without_renderdoc_says_how_to_start_it() {
    let dir = fresh_dir("capture-refused");
    let out = Command::new(bin())
        .current_dir(&dir)
        .args(["render", "--capture", "3", "--size", "16x16"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("renderdoccmd capture"), "{stderr}");
    assert!(!dir.join("crater.png").exists(), "render ran anyway");
    let out = Command::new(bin())
        .current_dir(&dir)
        .args(["shell", "--capture", "3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    for bad in ["x", "4-2", "3:f.png"] {
        let out = Command::new(bin())
            .current_dir(&dir)
            .args(["render", "--capture", bad])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "--capture {bad}");
    }
}
