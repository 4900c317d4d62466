//! Scene files, presets and OBJ input: clear errors that name the key, line or problem.

use std::path::PathBuf;
use std::process::Command;

use tetradisp::scene::{load_scene, presets, SceneDesc};

struct TempDir(PathBuf);
impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("tetradisp-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }
    fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const CAMERA: &str = "[camera]\neye = [1.6, 1.1, 1.9]\ntarget = [0.0, 0.0, 0.0]\n";

fn err_of(dir: &TempDir, name: &str, text: &str) -> String {
    let p = dir.write(name, text);
    match load_scene(&p) {
        Ok(_) => panic!("{name} should not load"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn unknown_key_names_the_key_and_line() {
    let d = TempDir::new("unknown-key");
    let msg = err_of(
        &d,
        "s.toml",
        &format!("[mesh]\nkind = \"plane\"\nsubdivison = 8\n{CAMERA}"),
    );
    assert!(
        msg.contains("subdivison") && msg.contains("line 3"),
        "{msg}"
    );
    let msg = err_of(
        &d,
        "t.toml",
        &format!("[mesh]\nkind = \"plane\"\n{CAMERA}fov = 30\n"),
    );
    assert!(msg.contains("fov") && msg.contains("line 6"), "{msg}");
}

#[test]
fn cli_rejects_a_bad_scene_with_exit_2_and_writes_nothing() {
    let d = TempDir::new("cli-bad");
    let scene = d.write(
        "bad.toml",
        &format!("[mesh]\nkind = \"plane\"\ncolour = 1\n{CAMERA}"),
    );
    let out_png = d.0.join("never.png");
    let out = Command::new(env!("CARGO_BIN_EXE_tetradisp"))
        .args(["render", "--scene"])
        .arg(&scene)
        .arg("-o")
        .arg(&out_png)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("colour") && stderr.contains("line 3"),
        "{stderr}"
    );
    assert!(!out_png.exists(), "no output file may be written");
}

#[test]
fn semantic_errors_name_the_section() {
    let d = TempDir::new("semantic");
    let msg = err_of(
        &d,
        "a.toml",
        "[mesh]\nkind = \"plane\"\n[camera]\neye = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\n",
    );
    assert!(
        msg.contains("[camera]") && msg.contains("coincide"),
        "{msg}"
    );
    let msg = err_of(&d, "b.toml", &format!("[mesh]\nkind = \"plane\"\n[displacement]\nprocedural = \"wobble\"\nscale = 0.1\n{CAMERA}"));
    assert!(
        msg.contains("[displacement]") && msg.contains("wobble"),
        "{msg}"
    );
    let msg = err_of(&d, "c.toml", &format!("[mesh]\nkind = \"plane\"\n[displacement]\nmap = \"missing.png\"\nscale = 0.1\n{CAMERA}"));
    assert!(msg.contains("missing.png"), "{msg}");
    let msg = err_of(
        &d,
        "e.toml",
        &format!("[mesh]\nkind = \"plane\"\n[render]\nsamples = 0\n{CAMERA}"),
    );
    assert!(msg.contains("samples"), "{msg}");
    // More secant steps than f32 can use (MAX_SECANT_STEPS) are a mistake, not a wish.
    let msg = err_of(
        &d,
        "f.toml",
        &format!("[mesh]\nkind = \"plane\"\n[render]\nsecant_steps = 9\n{CAMERA}"),
    );
    assert!(
        msg.contains("[render]") && msg.contains("secant_steps = 9") && msg.contains("0..=8"),
        "{msg}"
    );
}

#[test]
fn colour_height_map_needs_a_channel() {
    let d = TempDir::new("channel");
    image::RgbImage::from_pixel(4, 4, image::Rgb([10, 200, 30]))
        .save(d.0.join("rgb.png"))
        .unwrap();
    let body = format!(
        "[mesh]\nkind = \"plane\"\n[displacement]\nmap = \"rgb.png\"\nscale = 0.1\n{CAMERA}"
    );
    let msg = err_of(&d, "a.toml", &body);
    assert!(msg.contains("channel"), "{msg}");
    let p = d.write(
        "b.toml",
        &body.replace("scale = 0.1", "scale = 0.1\nchannel = \"g\""),
    );
    let scene = load_scene(&p).unwrap();
    let h = scene.heights.unwrap();
    assert!((h.data[0] - 200.0 / 255.0).abs() < 1e-6);
}

#[test]
fn relative_paths_and_16_bit_maps() {
    let d = TempDir::new("rel");
    std::fs::create_dir_all(d.0.join("maps")).unwrap();
    let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_fn(3, 2, |x, y| {
        image::Luma([(x * 20000 + y) as u16])
    });
    img.save(d.0.join("maps/h.png")).unwrap();
    let p = d.write(
        "s.toml",
        &format!(
            "[mesh]\nkind = \"plane\"\n[displacement]\nmap = \"maps/h.png\"\nscale = 0.2\n{CAMERA}"
        ),
    );
    let h = load_scene(&p).unwrap().heights.unwrap();
    assert_eq!((h.width, h.height), (3, 2));
    // Row 0 of the file is row 0 of the map; 16-bit values divide by 65535.
    assert_eq!(h.data[1], 20000.0 / 65535.0);
    assert_eq!(h.data[3], 1.0 / 65535.0);
}

#[test]
fn obj_errors_name_the_problem() {
    let d = TempDir::new("obj");
    let scene = |obj: &str, disp: bool| {
        let extra = if disp {
            "[displacement]\nprocedural = \"sine\"\nscale = 0.1\n"
        } else {
            ""
        };
        d.write(
            "s.toml",
            &format!("[mesh]\nkind = \"obj\"\npath = \"m.obj\"\n{extra}{CAMERA}"),
        );
        d.write("m.obj", obj);
        load_scene(&d.0.join("s.toml"))
    };
    let msg = scene("v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 9\n", false)
        .err()
        .unwrap()
        .to_string();
    assert!(
        msg.to_lowercase().contains("index") || msg.contains("bounds"),
        "{msg}"
    );
    let msg = scene("v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n", true)
        .err()
        .unwrap()
        .to_string();
    assert!(msg.contains("texture coordinates"), "{msg}");
    let msg = scene("v nan 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\n", false)
        .err()
        .unwrap()
        .to_string();
    assert!(msg.contains("non-finite"), "{msg}");
    // A degenerate triangle is dropped and counted; missing normals are computed.
    let ok = scene("v 0 0 0\nv 1 0 0\nv 0 0 1\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nf 1/1 3/3 2/2\nf 1/1 2/2 4/4\n", true).unwrap();
    assert_eq!(ok.mesh_fixes.degenerate_triangles_dropped, 1);
    assert!(ok.mesh_fixes.normals_computed);
    assert!(
        (ok.mesh.normals[0] - glam::Vec3::Y).length() < 1e-6,
        "normal {:?}",
        ok.mesh.normals[0]
    );
}

#[test]
fn presets_dump_to_toml_that_rebuilds_them() {
    for (name, _) in presets::PRESETS {
        let desc = presets::lookup(name).unwrap();
        let text = desc.to_toml();
        let back =
            SceneDesc::from_toml(&text, "dump").unwrap_or_else(|e| panic!("{name}: {e}\n{text}"));
        let a = desc.build(name, std::path::Path::new(".")).unwrap();
        let b = back.build(name, std::path::Path::new(".")).unwrap();
        assert_eq!(a.mesh.triangles.len(), b.mesh.triangles.len());
        assert_eq!(a.heights.map(|h| h.data), b.heights.map(|h| h.data));
    }
}

/// Fixed-length arrays are read strictly (serde alone took the first N numbers of a longer
/// array and dropped the rest) and a procedural parameter must be finite: each error names
/// the line or the key. Control: the same file with the right values loads.
#[test]
fn wrong_length_arrays_and_non_finite_values_are_refused() {
    let d = TempDir::new("arrays");
    let plane = "[mesh]\nkind = \"plane\"\n[displacement]\nprocedural = \"sine\"\nscale = 0.1\n";
    for (name, text, named) in [
        (
            "eye.toml",
            format!("{plane}[camera]\neye = [1, 1, 1, 5, 5]\ntarget = [0, 0, 0]\n"),
            "expected 3 numbers, found 5",
        ),
        (
            "light.toml",
            format!("{plane}{CAMERA}[light]\ndirection = [0, 1, 0, 1]\n"),
            "expected 3 numbers, found 4",
        ),
        (
            "albedo.toml",
            format!("{plane}{CAMERA}[light]\nalbedo = [0.5, 0.5, nan]\n"),
            "not a finite number",
        ),
        (
            // Once "eye and target coincide": the f32 length of their difference overflowed.
            "far.toml",
            format!("{plane}[camera]\neye = [1.7e20, 1, 1]\ntarget = [0, 0, 0]\n"),
            "must lie within ±1e18",
        ),
        (
            "param.toml",
            format!("{plane}param = inf\n{CAMERA}"),
            "param = inf must be a finite number",
        ),
    ] {
        let msg = err_of(&d, name, &text);
        assert!(msg.contains(named), "{name}: {msg}");
        assert!(msg.contains(name) || msg.contains("line"), "{name}: {msg}");
    }
    let ok = d.write(
        "ok.toml",
        &format!("{plane}param = 3.0\n{CAMERA}[light]\ndirection = [0, 1, 0]\nalbedo = [0.5, 0.5, 0.5]\n"),
    );
    assert!(load_scene(&ok).is_ok());
}
