//! The default method: what `render` draws when no `--mode` is given.

mod common;

use std::process::Command;

fn tetradisp() -> Command {
    Command::new(common::bin())
}

/// With no `--mode`, `render` draws a flat base with the slab and a curved one with the
/// traversal, and says which (stdout and the report); under the smooth mapping (which the
/// slab refuses) or the paper's fixed N the flat base goes to the traversal; a mesh the traversal cannot walk (an
/// edge of three triangles) is drawn by the projected tetrahedra, with the reason on
/// stderr; an option only tetra reads, given without `--mode`, exits 2 saying that the
/// default was chosen. Control: `--mode tetra` on the walkable preset draws tetra with no
/// note.
#[test]
fn the_default_method_is_the_slab_or_the_traversal_where_they_can_draw_the_mesh() {
    let dir = std::env::temp_dir().join(format!("tetradisp-default-mode-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("mesh.obj"),
        "v -1 0 -1\nv 1 0 -1\nv 0 0 1\nv 0 1 0\nv 0 -1 0\nvt 0 0\nvt 1 0\nvt 0.5 1\n\
         vt 0.5 0.5\nvt 0.2 0.8\nf 1/1 2/2 3/3\nf 1/1 2/2 4/4\nf 2/2 1/1 5/5\n",
    )
    .unwrap();
    let fan = dir.join("fan.toml");
    std::fs::write(
        &fan,
        "[mesh]\nkind = \"obj\"\npath = \"mesh.obj\"\n\
         [displacement]\nprocedural = \"sine\"\nparam = 2.0\nresolution = 16\nscale = 0.1\n\
         [camera]\neye = [0.5, 1.5, 2.5]\ntarget = [0.0, 0.0, 0.0]\n\
         [render]\nwidth = 32\nheight = 32\n",
    )
    .unwrap();
    let render = |scene: &[&str], extra: &[&str]| {
        let report = dir.join("r.json");
        let _ = std::fs::remove_file(&report);
        let out = tetradisp()
            .args(["--validate", "render", "--size", "32x32", "--warmup", "0"])
            .args(scene)
            .args(extra)
            .arg("-o")
            .arg(dir.join("r.png"))
            .arg("--report")
            .arg(&report)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        let method = std::fs::read_to_string(&report).ok().map(|t| {
            let v: serde_json::Value = serde_json::from_str(&t).unwrap();
            v["method"].as_str().unwrap().to_owned()
        });
        (out.status.code(), stdout, stderr, method)
    };
    let fan = fan.to_str().unwrap();
    for (scene, extra, chosen) in [
        ("crater", &[][..], "slab"),
        ("crater", &["--mapping", "smooth"][..], "traverse"),
        // The paper's N counts samples per tetrahedron, which the slab has none of.
        ("crater", &["--samples", "4"][..], "traverse"),
        ("crater", &["--samples", "exact"][..], "slab"),
        ("head", &[][..], "traverse"),
    ] {
        let (code, stdout, stderr, method) = render(&["--preset", scene], extra);
        assert_eq!(code, Some(0), "{scene} {extra:?}: {stderr}");
        assert_eq!(
            method.as_deref(),
            Some(chosen),
            "{scene} {extra:?}: {stdout}"
        );
        // Both defaults have one fragment a pixel, so `--shading auto` shades in the cast.
        assert!(
            stdout.contains(&format!(
                "method: {chosen} (no --mode given), shaded in the ray cast"
            )),
            "{stdout}"
        );
        assert!(!stderr.contains("note: drawing"), "{stderr}");
    }

    let (code, stdout, stderr, method) = render(&["--scene", fan], &[]);
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(method.as_deref(), Some("tetra"), "{stdout}");
    assert!(
        stderr.contains("with --mode tetra") && stderr.contains("not a manifold"),
        "{stderr}"
    );
    // Control: the traversal, named, refuses that mesh.
    let (code, _, stderr, _) = render(&["--scene", fan], &["--mode", "traverse"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("oriented manifold"), "{stderr}");

    let (code, _, stderr, method) = render(&["--preset", "crater"], &["--order", "mesh"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(method.is_none());
    assert!(
        stderr.contains("--order") && stderr.contains("no --mode was given"),
        "{stderr}"
    );
    let (code, stdout, stderr, method) = render(
        &["--preset", "crater"],
        &["--mode", "tetra", "--order", "mesh"],
    );
    assert_eq!(code, Some(0), "{stderr}");
    assert_eq!(method.as_deref(), Some("tetra"));
    // Named, so no "(no --mode given)"; the tetrahedra's many fragments keep the resolve.
    assert!(
        stdout.contains("method: tetra, shaded in the resolve\n"),
        "{stdout}"
    );
    // The commands it suggests next draw the same method.
    assert!(
        stdout.contains("`tetradisp view --preset crater --size 32x32 --mode tetra`")
            && stdout.contains("`tetradisp render --preset crater --size 32x32 --mode tetra -o"),
        "{stdout}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `bench` with no `--modes` (`default`) sweeps each scene's own method, what `render`
/// draws there: the slab on crater under the affine mapping, the traversal on crater under
/// the smooth one (which the slab refuses) and on head, one method a scene for all its
/// sampling rules (the paper's fixed N among them, which would send `render` to the
/// traversal: the scene's own settings decide, not the swept rule). Control: `--modes
/// traverse` sweeps the traversal on crater too.
#[test]
fn the_bench_sweeps_each_scene_s_own_method_by_default() {
    let dir = common::fresh_dir("default-bench");
    let bench = |extra: &[&str]| {
        let out = tetradisp()
            .args([
                "--validate",
                "bench",
                "--presets",
                "crater,head",
                "--samples",
                "4,auto",
            ])
            .args([
                "--mappings",
                "affine,smooth",
                "--sizes",
                "32x32",
                "--views",
                "1",
            ])
            .args([
                "--warmup", "0", "--frames", "1", "--rounds", "1", "--quiet", "--out",
            ])
            .arg(&dir)
            .args(extra)
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(dir.join("results.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let mut rows: Vec<(String, String, String, String)> = v["results"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                // Strings, but for a fixed N, which is a number.
                let s = |k: &str| match &r[k] {
                    serde_json::Value::String(t) => t.clone(),
                    other => other.to_string(),
                };
                (s("preset"), s("mapping"), s("mode"), s("samples"))
            })
            .collect();
        rows.sort();
        rows
    };
    let rows = bench(&[]);
    let expect = |preset: &str, mapping: &str, mode: &str| {
        ["4", "auto"].map(|n| (preset.into(), mapping.into(), mode.into(), n.into()))
    };
    let mut want: Vec<_> = [
        expect("crater", "affine", "slab"),
        expect("crater", "smooth", "traverse"),
        expect("head", "affine", "traverse"),
        expect("head", "smooth", "traverse"),
    ]
    .concat();
    want.sort();
    assert_eq!(rows, want);
    let named = bench(&["--modes", "traverse"]);
    assert!(
        named.iter().all(|r| r.2 == "traverse") && named.len() == want.len(),
        "{named:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
