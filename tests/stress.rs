//! The stress suite at 96² (the square cases; two keep their own size), validation on:
//! every adversarial scene has its stated outcome. `tetradisp stress` runs it at 500².

mod common;

use tetradisp::diagnose::stress::Expect;

/// The 31 cases of the suite, in order, each with the outcome it must have: a case that
/// goes missing, is renamed, moves, is added or changes its expectation fails here.
const CASES: [(&str, Expect); 31] = [
    ("grazing 1e-4 above a plane", Expect::Renders),
    ("camera on the surface", Expect::RendersMaybeEmpty),
    ("camera inside the shell", Expect::Renders),
    ("camera below the terrain", Expect::Renders),
    ("camera inside a sphere", Expect::Renders),
    ("near plane through the shell", Expect::Renders),
    ("thin shell (s = 2e-4, at the f32 floor)", Expect::Renders),
    (
        "scale below the f32 floor (s = 1e-5)",
        Expect::Refused("f32 floor"),
    ),
    (
        "1e5-wide plane, s = 0.1 (below its floor 8.6)",
        Expect::Refused("f32 floor"),
    ),
    ("1e20-wide plane", Expect::Refused("more than 1e6")),
    ("thick shell (s = 1 > edge 0.25)", Expect::Renders),
    ("negative scale (engraving)", Expect::Renders),
    ("zero scale", Expect::Renders),
    ("sub-pixel triangles (512² quads)", Expect::Renders),
    ("huge triangles (one quad, 1e3 wide)", Expect::Renders),
    ("mesh offset by 1e6", Expect::Refused("from the origin")),
    ("1e-6-sized mesh", Expect::Renders),
    ("one-texel spikes", Expect::Renders),
    ("constant map", Expect::Renders),
    ("2×2 map", Expect::Renders),
    ("fov 0.01°", Expect::Renders),
    ("fov 179°", Expect::Renders),
    ("1×1 image", Expect::RendersMaybeEmpty),
    ("16384×1 image", Expect::Renders),
    (
        "degenerate OBJ (all triangles flat)",
        Expect::Refused("no triangles left"),
    ),
    (
        "non-manifold OBJ (three triangles on one edge)",
        Expect::Renders,
    ),
    ("inverted winding, no normals", Expect::Renders),
    ("scale 1e30", Expect::Refused("exceeds the limit")),
    ("NaN light direction", Expect::Refused("direction")),
    ("zero light direction", Expect::Refused("direction")),
    ("NaN uv_scale", Expect::Refused("uv_scale")),
];

/// Differences between `got` (name, expectation, in suite order) and [`CASES`], in words.
fn differences_from_the_list(got: &[(&str, Expect)]) -> Vec<String> {
    let mut out = Vec::new();
    for (k, (name, expect)) in CASES.iter().enumerate() {
        match got.iter().position(|(n, _)| n == name) {
            None => out.push(format!("case {k} {name:?} is missing")),
            Some(at) => {
                if at != k {
                    out.push(format!("case {name:?} is number {at}, listed as {k}"));
                }
                if got[at].1 != *expect {
                    out.push(format!(
                        "case {name:?} expects {:?}, listed as {expect:?}",
                        got[at].1
                    ));
                }
            }
        }
    }
    for (name, _) in got {
        if !CASES.iter().any(|(n, _)| n == name) {
            out.push(format!("case {name:?} is not listed"));
        }
    }
    if got.len() != CASES.len() {
        out.push(format!("{} cases, {} listed", got.len(), CASES.len()));
    }
    out
}

/// The suite's table is the list above, case by case (no GPU). Negative control: the list
/// with one case dropped, one expectation changed and one case renamed shows all three.
#[test]
fn the_stress_suite_is_the_listed_cases() {
    let cases = tetradisp::diagnose::stress::cases();
    let got: Vec<(&str, Expect)> = cases.iter().map(|c| (c.name, c.expect)).collect();
    let diff = differences_from_the_list(&got);
    assert!(diff.is_empty(), "the suite changed:\n{}", diff.join("\n"));

    let mut broken = got.clone();
    broken.remove(5);
    broken[0].1 = Expect::RendersMaybeEmpty;
    broken[1].0 = "camera on the surfaces";
    let diff = differences_from_the_list(&broken);
    for what in [
        "\"near plane through the shell\" is missing",
        "\"grazing 1e-4 above a plane\" expects RendersMaybeEmpty",
        "\"camera on the surface\" is missing",
        "\"camera on the surfaces\" is not listed",
    ] {
        assert!(
            diff.iter().any(|d| d.contains(what)),
            "the comparison misses {what}: {diff:?}"
        );
    }
}

/// Every case runs and has its listed outcome, by name: a render shows no NaN, no leak and
/// (unless it may be empty) some surface; a refusal is a user error (exit 2) whose message
/// contains the listed words.
#[test]
fn every_stress_case_has_its_expected_outcome() {
    let t = common::gpu();
    let dir = std::env::temp_dir().join(format!("tetradisp-stress-{}", std::process::id()));
    let results = tetradisp::diagnose::stress::run_all(&t.device, 96, &dir, |r| {
        eprintln!(
            "{:50} {} {} ({:.0} ms)",
            r.name,
            if r.passed { "PASS" } else { "FAIL" },
            r.outcome,
            r.ms
        );
    });
    let _ = std::fs::remove_dir_all(&dir);
    assert!(results.len() >= 20, "only {} cases", results.len());
    let got: Vec<(&str, Expect)> = results.iter().map(|r| (r.name, r.expect)).collect();
    let diff = differences_from_the_list(&got);
    assert!(
        diff.is_empty(),
        "the cases run are not the listed ones:\n{}",
        diff.join("\n")
    );
    for (name, expect) in CASES {
        let r = results
            .iter()
            .find(|r| r.name == name)
            .unwrap_or_else(|| panic!("{name}: not run"));
        match expect {
            Expect::Renders | Expect::RendersMaybeEmpty => {
                assert!(
                    r.outcome.starts_with("rendered: "),
                    "{name} must render: {}",
                    r.outcome
                );
                assert_eq!(r.nan, 0, "{name}: {}", r.outcome);
                assert_eq!(r.leaks, 0, "{name}: {}", r.outcome);
                if expect == Expect::Renders {
                    assert!(r.hit_pixels > 0, "{name} shows nothing: {}", r.outcome);
                }
            }
            Expect::Refused(words) => {
                assert!(
                    r.outcome.starts_with("refused (exit 2): ") && r.outcome.contains(words),
                    "{name} must be refused as a user error saying {words:?}: {}",
                    r.outcome
                );
            }
        }
        assert!(r.passed, "{name}: {}", r.outcome);
    }
    let failed: Vec<_> = results
        .iter()
        .filter(|r| !r.passed)
        .map(|r| format!("{}: {}", r.name, r.outcome))
        .collect();
    assert!(
        failed.is_empty(),
        "{} failed:\n{}",
        failed.len(),
        failed.join("\n")
    );
    t.finish();
}

/// At 8² the grazing case's band of hits (rays falling 0° to 0.57°, against 5.6° a pixel)
/// misses every pixel centre, in the exact reference as in the render: the case passes on
/// the reference's word, not on an empty image alone. Control: at 96² both see the band.
#[test]
fn a_tiny_grazing_view_is_judged_by_the_exact_reference() {
    let t = common::gpu();
    let dir = std::env::temp_dir().join(format!("tetradisp-grazing-{}", std::process::id()));
    let cases = tetradisp::diagnose::stress::cases();
    let grazing = cases
        .iter()
        .find(|c| c.name == "grazing 1e-4 above a plane")
        .expect("the grazing case");
    let tiny = tetradisp::diagnose::stress::run_case(&t.device, grazing, 8, &dir);
    assert_eq!(
        (tiny.hit_pixels, tiny.reference_hits),
        (0, 0),
        "{}",
        tiny.outcome
    );
    assert!(tiny.passed, "{}", tiny.outcome);
    let full = tetradisp::diagnose::stress::run_case(&t.device, grazing, 96, &dir);
    assert!(
        full.reference_hits > 0 && full.hit_pixels > 0 && full.passed,
        "{}",
        full.outcome
    );
    let _ = std::fs::remove_dir_all(&dir);
    t.finish();
}
