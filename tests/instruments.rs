//! The instruments of issue 14 on lavapipe with validation: the trace's timeline, the command
//! buffer labels, the lost-device report, the driver switches (the work counters are in
//! tests/counters.rs).

mod common;

use tetradisp::bench::sweep::orbit;
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::FrameView;

/// GPU scopes (pid 2, track 0) that do not lie inside their frame's submit→fence window
/// (pid 2, tracks ≥ 1), widened by `slack_us` each side.
fn scopes_outside_their_window(trace: &serde_json::Value, slack_us: f64) -> Vec<String> {
    let events = trace["traceEvents"].as_array().unwrap();
    let complete = || events.iter().filter(|e| e["ph"] == "X" && e["pid"] == 2);
    let window = |frame: &serde_json::Value| {
        complete()
            .find(|e| e["tid"].as_u64() >= Some(1) && &e["args"]["frame"] == frame)
            .map(|e| {
                let ts = e["ts"].as_f64().unwrap();
                (ts, ts + e["dur"].as_f64().unwrap())
            })
    };
    let mut bad = Vec::new();
    for e in complete().filter(|e| e["tid"] == 0) {
        let (b, d) = (e["ts"].as_f64().unwrap(), e["dur"].as_f64().unwrap());
        match window(&e["args"]["frame"]) {
            Some((w0, w1)) if b >= w0 - slack_us && b + d <= w1 + slack_us => {}
            w => bad.push(format!("{e} vs window {w:?}")),
        }
    }
    bad
}

#[test]
fn trace_puts_every_gpu_scope_inside_its_frames_submit_to_fence_window() {
    let t = common::gpu();
    tetradisp::trace::enable();
    let scene = common::fixed_n_preset("head", 160);
    let views = orbit(&FrameView::from_scene(&scene), 6);
    {
        let mut fl = FrameLoop::new(&t.device, 160, 160).unwrap();
        let mut r = common::tetra_renderer(&t, &fl, &scene);
        fl.render_many(&mut r, &views).unwrap();
    }
    let (events, threads) = tetradisp::trace::take();
    let alignment = tetradisp::trace::alignment();
    let text = tetradisp::trace::json_text(&events, &threads, &alignment).unwrap();
    let trace: serde_json::Value = serde_json::from_str(&text).unwrap();

    if t.device.calibrated_timestamps.is_some() {
        assert!(alignment.method.starts_with("calibrated"), "{alignment:?}");
        assert_eq!(alignment.calibrations, views.len() as u64);
    }
    let gpu_scopes = trace["traceEvents"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["ph"] == "X" && e["pid"] == 2 && e["tid"] == 0)
        .count();
    // frame, upload, draw, resolve, readback per frame at least.
    assert!(gpu_scopes >= 5 * views.len(), "{gpu_scopes} GPU scopes");
    // The driver's bound on the calibration, plus the f64 µs rounding of the file (ns
    // integers below 2^53 divided by 1e3: far below 1 ns).
    let slack_us = alignment.max_deviation_ns as f64 / 1e3 + 1e-3;
    let bad = scopes_outside_their_window(&trace, slack_us);
    assert!(
        bad.is_empty(),
        "{} GPU scopes outside:\n{}",
        bad.len(),
        bad.join("\n")
    );

    // Negative control: the same file with one GPU scope moved past its frame's fence.
    let mut moved = trace.clone();
    let evs = moved["traceEvents"].as_array_mut().unwrap();
    let fence_of_first = evs
        .iter()
        .find(|e| e["ph"] == "X" && e["pid"] == 2 && e["tid"] == 1)
        .map(|e| e["ts"].as_f64().unwrap() + e["dur"].as_f64().unwrap())
        .unwrap();
    let frame = evs
        .iter()
        .find(|e| e["ph"] == "X" && e["pid"] == 2 && e["tid"] == 1)
        .unwrap()["args"]["frame"]
        .clone();
    let scope = evs
        .iter_mut()
        .find(|e| e["ph"] == "X" && e["pid"] == 2 && e["tid"] == 0 && e["args"]["frame"] == frame)
        .unwrap();
    scope["ts"] = serde_json::json!(fence_of_first + 10.0);
    assert_eq!(scopes_outside_their_window(&moved, slack_us).len(), 1);

    // The CPU side: the frame's scopes on the main thread, decomposition chunks on rayon's
    // workers (head has more tetrahedra than one chunk).
    let names: Vec<&str> = threads.iter().map(|(_, n)| n.as_str()).collect();
    assert!(
        names.iter().any(|n| n.starts_with("rayon worker")),
        "{names:?}"
    );
    for scope in ["frame", "prepare", "record", "submit", "classify chunk"] {
        assert!(
            events.iter().any(|e| e.name == scope),
            "no CPU scope {scope}"
        );
    }
    t.finish();
}

#[test]
fn every_timing_scope_is_a_balanced_debug_label_of_the_same_name() {
    let t = common::gpu();
    let scene = common::fixed_n_preset("crater", 96);
    let view = FrameView::from_scene(&scene);
    let report = {
        let mut fl = FrameLoop::new(&t.device, 96, 96).unwrap();
        let mut r = common::tetra_renderer(&t, &fl, &scene);
        // Labels from construction (uploads) are not part of the frame.
        t.device.log_labels(true);
        let out = fl.render_one(&mut r, &view).unwrap();
        t.device.log_labels(false);
        out.report
    };
    let labels = t.device.take_labels();
    let mut depth = 0i32;
    let mut opened = Vec::new();
    for l in &labels {
        if let Some(name) = l.strip_prefix("begin ") {
            depth += 1;
            opened.push(name.to_string());
        } else {
            assert_eq!(l, "end");
            depth -= 1;
        }
        assert!(depth >= 0, "a label ended that was not begun: {labels:?}");
    }
    assert_eq!(depth, 0, "labels left open: {labels:?}");
    // Scope paths are nested names ("frame/draw"); labels carry the leaf, in the same order.
    let scopes: Vec<String> = report
        .gpu
        .iter()
        .map(|s| s.name.rsplit('/').next().unwrap().to_string())
        .collect();
    let mut sorted_labels = opened.clone();
    let mut sorted_scopes = scopes.clone();
    sorted_labels.sort();
    sorted_scopes.sort();
    assert_eq!(
        sorted_labels, sorted_scopes,
        "labels {opened:?} vs scopes {scopes:?}"
    );
    for pass in ["frame", "draw", "resolve", "readback"] {
        assert!(
            opened.iter().any(|l| l == pass),
            "no label {pass}: {opened:?}"
        );
    }
    t.finish();
}

#[test]
fn a_lost_device_reports_the_last_pass_that_began() {
    // A real hang cannot be staged on lavapipe: a vkCmdWaitEvents2 on a host event blocks
    // the host's own calls too (measured: the fence wait never returns). So the loss is
    // injected when a real frame has finished, and the report must list that frame's
    // markers as the GPU wrote them.
    let t = common::gpu();
    let scene = common::fixed_n_preset("crater", 64);
    let view = FrameView::from_scene(&scene);
    {
        let mut fl = FrameLoop::new(&t.device, 64, 64).unwrap();
        let mut r = common::tetra_renderer(&t, &fl, &scene);
        t.device.inject_device_lost();
        let msg = fl
            .render_one(&mut r, &view)
            .err()
            .expect("injected loss")
            .to_string();
        assert!(msg.contains("the device was lost (injected)"), "{msg}");
        assert!(msg.contains("the last pass that began: readback"), "{msg}");
        assert!(
            msg.contains("completed before it: frame, upload, draw, resolve"),
            "{msg}"
        );
        // Negative control: a frame that did not lose the device retires normally, and its
        // markers were reset (the next report would not repeat the old ones).
        assert!(fl.ring.finish().is_ok());
        assert!(fl.render_one(&mut r, &view).is_ok());
    }
    t.finish();
}

/// The driver-debugging switches change how the driver may run the ray cast, not the image:
/// with --no-conservative-depth or --no-terminate the depth is the same bit for bit, and
/// each frame report names its switches and each switch gets a pipeline of its own (a new
/// specialisation, so the switch reaches pipeline creation). "Same depth" holds for a switch
/// that does nothing too; that --no-terminate can act at all (every miss of every fragment
/// stage ends through the TERMINATE constant it sets) is read from the SPIR-V in
/// tests/switches.rs. Control: early fragment tests, the diagnostic switch, change the depth.
#[test]
fn driver_switches_keep_the_image_except_the_diagnostic_one() {
    use tetradisp::gpu::switches::DriverSwitches;
    let t = common::gpu();
    let scene = common::fixed_n_preset("crater", 96);
    let view = FrameView::from_scene(&scene);
    {
        let mut fl = FrameLoop::new(&t.device, 96, 96).unwrap();
        let mut r = common::tetra_renderer(&t, &fl, &scene);
        let mut depth_with = |s: DriverSwitches| {
            r.set_switches(s);
            let before = r.pipeline_variants();
            let out = fl.render_one(&mut r, &view).unwrap();
            let names: Vec<String> = s.names().iter().map(|n| n.to_string()).collect();
            (
                out.depth,
                out.report.switches == names,
                r.pipeline_variants() > before,
            )
        };
        let (base, named, _) = depth_with(DriverSwitches::default());
        assert!(named, "the report names no switch when none is on");
        for s in [
            DriverSwitches {
                no_conservative_depth: true,
                ..Default::default()
            },
            DriverSwitches {
                no_terminate: true,
                ..Default::default()
            },
        ] {
            let (d, named, built) = depth_with(s);
            assert!(named, "the report does not name {s:?}");
            assert!(
                built,
                "{s:?} built no pipeline of its own: it does not reach the driver"
            );
            let same = base.iter().zip(&d).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(
                same,
                "{s:?} changed the depth{}",
                common::save_depth_failure(
                    &format!("driver_switches_keep_the_image/{}", s.names().join("_")),
                    96,
                    96,
                    &d,
                    &base
                )
            );
        }
        // Early fragment tests take the front face's depth: the diagnostic's image differs
        // (the control that the switch reaches the driver at all).
        let (d, named, _) = depth_with(DriverSwitches {
            early_fragment_tests: true,
            ..Default::default()
        });
        assert!(named, "the report names the switches");
        let differ = base
            .iter()
            .zip(&d)
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert!(
            differ > 100,
            "early fragment tests changed only {differ} pixels"
        );
    }
    t.finish();
}
