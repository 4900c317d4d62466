//! The stress suite at 96² (the square cases; two keep their own size), validation on:
//! every adversarial scene has its stated outcome. `tetradisp stress` runs it at 500².

mod common;

#[test]
fn every_stress_case_has_its_expected_outcome() {
    let t = common::gpu();
    let dir = std::env::temp_dir().join(format!("tetradisp-stress-{}", std::process::id()));
    let results = tetradisp::bench::stress::run_all(&t.device, 96, &dir, |r| {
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
