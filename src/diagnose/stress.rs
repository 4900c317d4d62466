//! The stress suite: adversarial scenes, each with the outcome it must have — a clear user
//! error (exit code 2, a message that says what is wrong), or a render with no NaN, only
//! finite depth or +inf, colour alpha agreeing with depth, and no leak against the exact
//! reference (an interior pixel the renderer's own rule must hit, `tests/pinholes.rs`).
//! `tests/stress.rs` runs it small; `tetradisp stress` at full size.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::Serialize;

use crate::gpu::Device;
use crate::reference::exact::{ExactReference, SampledRule};
use crate::reference::metrics::interior_holes;
use crate::render::frame_loop::FrameLoop;
use crate::render::FrameView;
use crate::render::{RenderOptions, ShellRenderer};
use crate::scene::{load_scene, Scene};
use crate::shell::Shell;
use crate::{Error, Result};

/// What a case must do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Expect {
    /// Render cleanly, and show some surface.
    Renders,
    /// Render cleanly; the view may show nothing.
    RendersMaybeEmpty,
    /// Refuse with a user error whose message contains this.
    Refused(&'static str),
}

pub struct Case {
    pub name: &'static str,
    pub expect: Expect,
    /// The scene file; `{SIZE}` stands for the image side.
    pub toml: String,
    /// Extra files next to the scene (name, content).
    pub files: Vec<(&'static str, Vec<u8>)>,
}

#[derive(Clone, Debug, Serialize)]
pub struct CaseResult {
    pub name: &'static str,
    pub expect: Expect,
    pub passed: bool,
    /// What happened, in words (the error message, or the render's figures).
    pub outcome: String,
    pub hit_pixels: usize,
    /// Pixels the exact reference hits at this size: a thin band (the grazing view, the
    /// 179° view) can fall between the pixel centres of a tiny image, which is sampling,
    /// not a hole.
    pub reference_hits: usize,
    pub nan: usize,
    pub interior_holes: usize,
    pub leaks: usize,
    pub ms: f64,
}

const PLANE: &str = "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 8\n";
const CRATER_MAP: &str = "map = \"@assets/jacksboro_dem_16bit.png\"\n";

fn render(w: &str, h: &str, samples: u32) -> String {
    format!("[render]\nwidth = {w}\nheight = {h}\nsamples = {samples}\n")
}

fn disp(map: &str, scale: f64) -> String {
    format!("[displacement]\n{map}scale = {scale:e}\n")
}

fn cam(eye: [f64; 3], target: [f64; 3], extra: &str) -> String {
    format!(
        "[camera]\neye = [{:e}, {:e}, {:e}]\ntarget = [{:e}, {:e}, {:e}]\n{extra}",
        eye[0], eye[1], eye[2], target[0], target[1], target[2]
    )
}

/// A plane OBJ of n × n quads of `size`, offset by `offset`, with uvs; `flip` reverses the
/// winding; `normals` writes vn lines pointing up.
fn plane_obj(n: usize, size: f64, offset: [f64; 3], flip: bool, normals: bool) -> Vec<u8> {
    let mut s = String::new();
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (
                (i as f64 / n as f64 - 0.5) * size,
                (j as f64 / n as f64 - 0.5) * size,
            );
            s += &format!("v {} {} {}\n", x + offset[0], offset[1], z + offset[2]);
            s += &format!("vt {} {}\n", i as f64 / n as f64, 1.0 - j as f64 / n as f64);
            if normals {
                s += "vn 0 1 0\n";
            }
        }
    }
    let id = |i: usize, j: usize| j * (n + 1) + i + 1;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            let tris = if flip {
                [[a, b, c], [a, c, d]]
            } else {
                [[a, d, c], [a, c, b]]
            };
            for t in tris {
                if normals {
                    s += &format!("f {0}/{0}/{0} {1}/{1}/{1} {2}/{2}/{2}\n", t[0], t[1], t[2]);
                } else {
                    s += &format!("f {0}/{0} {1}/{1} {2}/{2}\n", t[0], t[1], t[2]);
                }
            }
        }
    }
    s.into_bytes()
}

/// The suite. Surfaces of the plane cases lie in y ∈ [0, s] (D in [0, 1]).
pub fn cases() -> Vec<Case> {
    let sz = "{SIZE}";
    let r4 = render(sz, sz, 4);
    let crater = disp(CRATER_MAP, 0.12);
    let c = |name, expect, toml: String| Case {
        name,
        expect,
        toml,
        files: vec![],
    };
    let obj = |name, expect, file: Vec<u8>, map: &str, camera: String| Case {
        name,
        expect,
        toml: format!(
            "[mesh]\nkind = \"obj\"\npath = \"mesh.obj\"\n{map}{camera}{r4}",
            r4 = render("{SIZE}", "{SIZE}", 4)
        ),
        files: vec![("mesh.obj", file)],
    };
    let default_cam = cam([1.3, 1.3, 1.7], [0.0, 0.0, 0.0], "");
    vec![
        c("grazing 1e-4 above a plane", Expect::Renders, format!("{PLANE}{}{}{r4}",
            disp("procedural = \"constant\"\nparam = 0.5\nresolution = 16\n", 0.1),
            // The eye 1e-4 above the surface (y = 0.05), rays falling 1° or less.
            cam([0.9, 0.05 + 1e-4, 0.9], [-1.0, 0.0, -1.0], ""))),
        c("camera on the surface", Expect::RendersMaybeEmpty, format!("{PLANE}{}{}{r4}",
            disp("procedural = \"constant\"\nparam = 0.5\nresolution = 16\n", 0.1),
            cam([0.1, 0.05, 0.2], [-1.0, -0.3, -1.0], ""))),
        c("camera inside the shell", Expect::Renders, format!("{PLANE}{}{}{r4}",
            disp(CRATER_MAP, 0.12),
            cam([0.0, 0.11, 0.0], [0.8, 0.0, 0.6], "fov_y_deg = 80.0\n"))),
        c("camera below the terrain", Expect::Renders, format!("{PLANE}{crater}{}{r4}",
            cam([1.3, -1.3, 1.7], [0.0, 0.0, 0.0], ""))),
        c("camera inside a sphere", Expect::Renders, format!(
            "[mesh]\nkind = \"sphere\"\nsize = [1.0]\nsubdivisions = [32, 16]\n{}{}{r4}",
            disp("map = \"@assets/earth_etopo5_1024x512_16bit.png\"\nwrap = \"repeat-u\"\n", 0.06),
            cam([0.0, 0.0, 0.0], [1.0, 0.3, 0.2], ""))),
        c("near plane through the shell", Expect::Renders, format!("{PLANE}{crater}{}{r4}",
            cam([0.3, 0.35, 0.4], [0.0, 0.0, 0.0], "near = 0.3\n"))),
        // The f32 floor of this 2×2 plane is 2^-14 · 2√2 = 1.73e-4 (`shell::MIN_SCALE_FRACTION`).
        c("thin shell (s = 2e-4, at the f32 floor)", Expect::Renders, format!("{PLANE}{}{default_cam}{r4}", disp(CRATER_MAP, 2e-4))),
        c("scale below the f32 floor (s = 1e-5)", Expect::Refused("f32 floor"), format!("{PLANE}{}{default_cam}{r4}", disp(CRATER_MAP, 1e-5))),
        c("1e5-wide plane, s = 0.1 (below its floor 8.6)", Expect::Refused("f32 floor"), format!(
            "[mesh]\nkind = \"plane\"\nsize = [1e5, 1e5]\nsubdivisions = 16\n{}{}{r4}",
            disp(CRATER_MAP, 0.1), cam([1.0, 2.0, 3.0], [0.0, 0.0, 0.0], ""))),
        c("1e20-wide plane", Expect::Refused("more than 1e6"), format!(
            "[mesh]\nkind = \"plane\"\nsize = [1e20, 1e20]\nsubdivisions = 16\n{}{}{r4}",
            disp(CRATER_MAP, 1e17), cam([1.0, 2.0, 3.0], [0.0, 0.0, 0.0], ""))),
        c("thick shell (s = 1 > edge 0.25)", Expect::Renders, format!("{PLANE}{}{default_cam}{}", disp(CRATER_MAP, 1.0), render(sz, sz, 32))),
        c("negative scale (engraving)", Expect::Renders, format!("{PLANE}{}{default_cam}{r4}", disp(CRATER_MAP, -0.12))),
        c("zero scale", Expect::Renders, format!("{PLANE}{}{default_cam}{r4}", disp(CRATER_MAP, 0.0))),
        c("sub-pixel triangles (512² quads)", Expect::Renders, format!(
            "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 256\n{crater}{default_cam}{r4}")),
        c("huge triangles (one quad, 1e3 wide)", Expect::Renders, format!(
            "[mesh]\nkind = \"plane\"\nsize = [1000.0, 1000.0]\nsubdivisions = 1\n{}{}{r4}",
            disp(CRATER_MAP, 30.0), cam([30.0, 80.0, 40.0], [0.0, 0.0, 0.0], "far = 5000.0\n"))),
        obj("mesh offset by 1e6", Expect::Refused("from the origin"),
            plane_obj(4, 2.0, [1e6, 0.0, 1e6], false, true),
            &disp(CRATER_MAP, 0.12), cam([1e6 + 300.0, 300.0, 1e6 + 300.0], [1e6, 0.0, 1e6], "far = 1000.0\n")),
        obj("1e-6-sized mesh", Expect::Renders, plane_obj(8, 2e-6, [0.0; 3], false, true),
            &disp(CRATER_MAP, 1.2e-7),
            cam([1.3e-6, 1.3e-6, 1.7e-6], [0.0, 0.0, 0.0], "near = 1e-8\nfar = 1e-4\n")),
        c("one-texel spikes", Expect::Renders, format!("{PLANE}{}{default_cam}{}",
            disp("procedural = \"spikes\"\nresolution = 64\nparam = 8.0\n", 0.3), render(sz, sz, 16))),
        c("constant map", Expect::Renders, format!("{PLANE}{}{default_cam}{r4}",
            disp("procedural = \"constant\"\nparam = 0.3\nresolution = 4\n", 0.2))),
        c("2×2 map", Expect::Renders, format!("{PLANE}{}{default_cam}{r4}",
            disp("procedural = \"ramp\"\nresolution = 2\n", 0.3))),
        c("fov 0.01°", Expect::Renders, format!("{PLANE}{crater}{}{r4}",
            cam([1.3, 1.3, 1.7], [0.0, 0.0, 0.0], "fov_y_deg = 0.01\n"))),
        c("fov 179°", Expect::Renders, format!("{PLANE}{crater}{}{r4}",
            cam([0.6, 0.5, 0.7], [0.0, 0.0, 0.0], "fov_y_deg = 179.0\n"))),
        c("1×1 image", Expect::RendersMaybeEmpty, format!("{PLANE}{crater}{default_cam}{}", render("1", "1", 4))),
        c("16384×1 image", Expect::Renders, format!("{PLANE}{crater}{}{}",
            cam([1.3, 1.3, 1.7], [0.0, 0.0, 0.0], "fov_y_deg = 0.5\n"), render("16384", "1", 4))),
        obj("degenerate OBJ (all triangles flat)", Expect::Refused("no triangles left"),
            b"v 0 0 0\nv 1 0 0\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 1 1\nf 1/1 2/2 3/3\n".to_vec(),
            &disp(CRATER_MAP, 0.1), default_cam.clone()),
        obj("non-manifold OBJ (three triangles on one edge)", Expect::Renders,
            b"v -1 0 -1\nv 1 0 -1\nv 0 0 1\nv 0 1 0\nv 0 -1 0\nvt 0 0\nvt 1 0\nvt 0.5 1\nvt 0.5 0.5\nvt 0.2 0.8\nf 1/1 2/2 3/3\nf 1/1 2/2 4/4\nf 2/2 1/1 5/5\n".to_vec(),
            &disp(CRATER_MAP, 0.1), cam([0.5, 1.5, 2.5], [0.0, 0.0, 0.0], "")),
        obj("inverted winding, no normals", Expect::Renders, plane_obj(8, 2.0, [0.0; 3], true, false),
            &disp(CRATER_MAP, 0.12), default_cam.clone()),
        c("scale 1e30", Expect::Refused("exceeds the limit"), format!("{PLANE}{}{default_cam}{r4}", disp(CRATER_MAP, 1e30))),
        c("NaN light direction", Expect::Refused("direction"), format!(
            "{PLANE}{crater}{default_cam}{r4}[light]\ndirection = [nan, 1.0, 0.0]\n")),
        c("zero light direction", Expect::Refused("direction"), format!(
            "{PLANE}{crater}{default_cam}{r4}[light]\ndirection = [0.0, 0.0, 0.0]\n")),
        c("NaN uv_scale", Expect::Refused("uv_scale"), format!(
            "{PLANE}{crater}{default_cam}{r4}[texture]\nmap = \"@assets/bluemarble_1024x512.png\"\nuv_scale = [nan, 1.0]\n")),
    ]
}

/// Runs one case at `size` (square; the cases with their own size keep it) in `dir`.
pub fn run_case(device: &Arc<Device>, case: &Case, size: u32, dir: &Path) -> CaseResult {
    let t0 = std::time::Instant::now();
    let mut res = CaseResult {
        name: case.name,
        expect: case.expect,
        passed: false,
        outcome: String::new(),
        hit_pixels: 0,
        reference_hits: 0,
        nan: 0,
        interior_holes: 0,
        leaks: 0,
        ms: 0.0,
    };
    let outcome = (|| -> Result<String> {
        let case_dir = dir.join(case.name.replace(|c: char| !c.is_ascii_alphanumeric(), "_"));
        std::fs::create_dir_all(&case_dir).map_err(|e| Error::file(&case_dir, e))?;
        for (name, bytes) in &case.files {
            let p = case_dir.join(name);
            std::fs::write(&p, bytes).map_err(|e| Error::file(&p, e))?;
        }
        let path: PathBuf = case_dir.join("scene.toml");
        let text = case.toml.replace("{SIZE}", &size.to_string());
        std::fs::write(&path, text).map_err(|e| Error::file(&path, e))?;
        let scene = load_scene(&path)?;
        render_checked(device, &scene, &mut res)
    })();
    match (outcome, case.expect) {
        (Ok(what), Expect::Renders | Expect::RendersMaybeEmpty) => {
            // "Renders" means some surface wherever the exact reference sees some: at 2² to
            // 16² the grazing view's band of hits (rays falling 0° to 0.57° reach the surface
            // beyond the near plane, under one pixel's 2.8° at 16²) misses every pixel centre
            // in the reference too. Holes against the reference are counted either way.
            let visible = res.hit_pixels > 0
                || case.expect == Expect::RendersMaybeEmpty
                || res.reference_hits == 0;
            res.passed = res.nan == 0 && res.leaks == 0 && visible && what.is_empty();
            res.outcome = if what.is_empty() {
                format!(
                    "rendered: {} pixels hit (exact reference: {}), {} NaN, {} interior holes ({} leaks)",
                    res.hit_pixels, res.reference_hits, res.nan, res.interior_holes, res.leaks
                )
            } else {
                what
            };
        }
        (Ok(_), Expect::Refused(_)) => {
            res.outcome = "rendered, but should have been refused".into();
        }
        (Err(e), Expect::Refused(want)) => {
            let msg = e.to_string();
            res.passed = e.is_user_error() && msg.contains(want);
            res.outcome = format!("refused (exit {}): {msg}", e.exit_code());
        }
        (Err(e), _) => {
            res.outcome = format!("failed (exit {}): {e}", e.exit_code());
        }
    }
    res.ms = t0.elapsed().as_secs_f64() * 1e3;
    res
}

/// Renders `scene` and checks the image against the references; an empty string when all
/// checks pass, else what failed.
fn render_checked(device: &Arc<Device>, scene: &Scene, res: &mut CaseResult) -> Result<String> {
    let view = FrameView::from_scene(scene);
    let heights = scene
        .heights
        .as_ref()
        .ok_or_else(|| Error::input("the case has no displacement"))?;
    let shell = Shell::for_scene(scene, Some(view.entry_tolerance))
        .ok_or_else(|| Error::input("the case has no displacement"))?;
    let mut fl = FrameLoop::new(device, view.width, view.height)?;
    // The method `render` would draw the case with (a mesh the traversal cannot walk falls
    // back to the projected tetrahedra there too).
    let method = crate::render::MethodId::default_for(scene).0;
    let options = RenderOptions::for_device(device).with_method(method);
    let mut r = ShellRenderer::for_scene(device, &fl, scene, options, false)?
        .ok_or_else(|| Error::input("the case has no displacement"))?;
    let out = fl.render_one(&mut r, &view)?;
    drop(r);
    drop(fl);
    let mut problems = Vec::new();
    res.nan = out.depth.iter().filter(|d| d.is_nan()).count();
    res.hit_pixels = out.depth.iter().filter(|d| d.is_finite()).count();
    if out
        .depth
        .iter()
        .any(|d| *d < 0.0 || *d == f32::NEG_INFINITY)
    {
        problems.push("negative depth".to_string());
    }
    let alpha_disagrees = out
        .color
        .pixels()
        .zip(&out.depth)
        .filter(|(p, d)| (p[3] > 0) != d.is_finite())
        .count();
    if alpha_disagrees > 0 {
        problems.push(format!(
            "{alpha_disagrees} pixels' alpha disagree with depth"
        ));
    }
    let exact = ExactReference::new(&shell, heights, None);
    let reference = exact.render(&view);
    res.reference_hits = reference.depth.iter().filter(|d| d.is_finite()).count();
    let rule = SampledRule::for_view(&view, device.info.sub_texel_precision_bits);
    let holes = interior_holes(&reference.depth, &out.depth, view.width);
    res.interior_holes = holes.len();
    res.leaks = holes
        .iter()
        .filter(|&&(x, y)| exact.must_hit_jittered(&view, x, y, rule, 1.0 / 256.0))
        .count();
    let messages = device.instance.log.take();
    if !messages.is_empty() {
        problems.push(format!(
            "{} validation messages: {}",
            messages.len(),
            messages[0]
        ));
    }
    Ok(problems.join("; "))
}

/// Runs every case; results in suite order.
pub fn run_all(
    device: &Arc<Device>,
    size: u32,
    dir: &Path,
    mut progress: impl FnMut(&CaseResult),
) -> Vec<CaseResult> {
    cases()
        .iter()
        .map(|c| {
            let r = run_case(device, c, size, dir);
            progress(&r);
            r
        })
        .collect()
}
