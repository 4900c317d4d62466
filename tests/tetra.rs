//! The tetrahedral renderer on lavapipe with validation on: analytic depth and coverage on
//! flat planes, no pinholes on a closed displaced sphere from many views (outside, inside the
//! shell, near plane through the shell), and per-preset images against checked-in references.

mod common;

use glam::{Mat3, Vec3};
use tetradisp::render::frame_loop::{FrameLoop, RenderOutput};
use tetradisp::render::FrameView;
use tetradisp::render::{RenderOptions, ShellRenderer, UploadMode};
use tetradisp::scene::{Camera, Scene};

use common::scene;
use common::sphere::{inner_radius, sphere_entry, sphere_scene};

fn render_views(
    t: &common::GpuTest,
    scene: &Scene,
    views: &[FrameView],
    upload: UploadMode,
) -> Vec<RenderOutput> {
    render_views_with(t, scene, views, upload, false)
}

fn render_views_with(
    t: &common::GpuTest,
    scene: &Scene,
    views: &[FrameView],
    upload: UploadMode,
    traverse: bool,
) -> Vec<RenderOutput> {
    let (w, h) = (views[0].width, views[0].height);
    let mut frames = FrameLoop::new(&t.device, w, h).unwrap();
    let mut options =
        RenderOptions::for_device(&t.device).with_method(tetradisp::render::MethodId::Tetra);
    options.upload = upload;
    if traverse {
        options.method = tetradisp::render::MethodId::Traverse;
    }
    let mut r = ShellRenderer::for_scene(&t.device, &frames, scene, options, false)
        .unwrap()
        .unwrap();
    views
        .iter()
        .map(|v| frames.render_one(&mut r, v).unwrap())
        .collect()
}

/// World-space direction of the ray through pixel centre (px, py), scaled so that the point
/// at view depth z is eye + z·d (the fragment shader's own construction).
fn pixel_ray(cam: &Camera, w: u32, h: u32, px: u32, py: u32) -> Vec3 {
    let p = cam.proj(w as f32 / h as f32);
    let ndc = (
        (px as f32 + 0.5) / w as f32 * 2.0 - 1.0,
        (py as f32 + 0.5) / h as f32 * 2.0 - 1.0,
    );
    let d_view = Vec3::new(ndc.0 / p.x_axis.x, ndc.1 / p.y_axis.y, -1.0);
    Mat3::from_mat4(cam.view()).transpose() * d_view
}

const PLANE: &str = "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 4\n";
const CAMERA: &str = "[camera]\neye = [1.3, 1.6, 2.1]\ntarget = [0.0, 0.1, 0.0]\n[render]\nwidth = 96\nheight = 96\n";

#[derive(Clone, Copy, PartialEq)]
enum Expect {
    /// The analytic surface is hit at this view depth, within this tolerance.
    Hit(f32, f32),
    Miss,
    /// Not checked (where the analytic model does not apply).
    Skip,
}

/// Compares every pixel with `expected`; pixels next to a hit/miss change are boundary
/// pixels (rasterisation of the footprint's edge) and are skipped. Returns pixels checked.
/// On a failure the rendered and analytic depth (NaN where not judged) go under target/ as
/// `name` (`common::save_depth_failure`).
fn check_plane(
    name: &str,
    out: &RenderOutput,
    w: u32,
    h: u32,
    expected: impl Fn(u32, u32) -> Expect,
) -> usize {
    let hit = |e: Expect| matches!(e, Expect::Hit(..));
    let judged = |px: u32, py: u32| {
        let e = expected(px, py);
        let boundary = (-1i32..=1).any(|dy| {
            (-1i32..=1)
                .any(|dx| hit(expected((px as i32 + dx) as u32, (py as i32 + dy) as u32)) != hit(e))
        });
        (!boundary).then_some(e)
    };
    // The analytic image: the depth where a hit is expected, +inf where a miss is, NaN where
    // nothing is judged.
    let analytic: Vec<f32> = (0..h)
        .flat_map(|py| (0..w).map(move |px| (px, py)))
        .map(|(px, py)| {
            let inner = px >= 1 && py >= 1 && px < w - 1 && py < h - 1;
            match inner.then(|| judged(px, py)).flatten() {
                Some(Expect::Hit(z, _)) => z,
                Some(Expect::Miss) => f32::INFINITY,
                _ => f32::NAN,
            }
        })
        .collect();
    let saved = || common::save_depth_failure(name, w, h, &out.depth, &analytic);
    let mut checked = 0;
    for py in 1..h - 1 {
        for px in 1..w - 1 {
            let Some(e) = judged(px, py) else {
                continue;
            };
            let got = out.depth[(py * w + px) as usize];
            match e {
                Expect::Hit(z, tol) => {
                    assert!(
                        (got - z).abs() <= tol,
                        "pixel {px},{py}: depth {got}, analytic {z} (tolerance {tol}){}",
                        saved()
                    );
                    checked += 1;
                }
                Expect::Miss => assert!(
                    got.is_infinite(),
                    "pixel {px},{py} outside the footprint has depth {got}{}",
                    saved()
                ),
                Expect::Skip => {}
            }
        }
    }
    checked
}

#[test]
fn constant_height_plane_has_analytic_depth_and_footprint() {
    let t = common::gpu();
    {
        let (c, s) = (0.4f32, 0.3f32);
        let sc = scene(&format!("{PLANE}[displacement]\nprocedural = \"constant\"\nparam = {c}\nresolution = 16\nscale = {s}\n{CAMERA}"));
        let view = FrameView::from_scene(&sc);
        for upload in [UploadMode::Staged, UploadMode::Direct] {
            let out = &render_views(&t, &sc, &[view], upload)[0];
            let cam = view.camera;
            let eye = cam.eye();
            // Tolerance: the depth is mix(z_front, z_back, t) with z from an f32 perspective
            // division (~1e-7 relative) and t from the secant step, exact for a linear
            // h − D but for f32 rounding of h (~1e-7) over a difference of order the shell
            // half-thickness (5e-3): ~1e-5 of a segment no longer than ~0.02. The depth
            // buffer round trip (reverse-Z, f32) adds ~1e-7 relative. 1e-5·z bounds it all.
            let n = check_plane(
                &format!("constant_height_plane_has_analytic_depth_and_footprint/{upload:?}"),
                out,
                96,
                96,
                |px, py| {
                    let d = pixel_ray(&cam, 96, 96, px, py);
                    let z = (s * c - eye.y) / d.y;
                    let p = eye + d * z;
                    if z > 0.0 && p.x.abs() <= 1.0 && p.z.abs() <= 1.0 {
                        Expect::Hit(z, 1e-5 * z)
                    } else {
                        Expect::Miss
                    }
                },
            );
            assert!(n > 2000, "too few pixels checked: {n}");
        }
    }
    t.finish();
}

#[test]
fn linear_ramp_plane_has_analytic_depth() {
    let t = common::gpu();
    {
        let (s, n) = (0.3f32, 64u32);
        let sc = scene(&format!(
            "{PLANE}[displacement]\nprocedural = \"ramp\"\nresolution = {n}\nscale = {s}\n{CAMERA}"
        ));
        let view = FrameView::from_scene(&sc);
        let out = &render_views(&t, &sc, &[view], UploadMode::Staged)[0];
        let cam = view.camera;
        let eye = cam.eye();
        // D = u exactly between the outermost texel centres (u in [0.5/n, 1 − 0.5/n]), so the
        // surface is the plane y = s·(x + 1)/2 there; the clamp flattens D beyond, and those
        // pixels are skipped. The secant step is exact for a linear h − D; on top of the
        // constant-plane bound (1e-5·z) comes the sampler: bilinear weights carry
        // subTexelPrecisionBits fractional bits, so D may err by (1/n)·2^−bits, i.e.
        // s·(1/n)·2^−bits in world height, which the ray turns into Δz = Δy / |d_y − s·d_x/2|.
        let bits = t.device.info.sub_texel_precision_bits;
        let dy_world = s / n as f32 * 2f32.powi(-(bits as i32));
        let checked = check_plane(
            "linear_ramp_plane_has_analytic_depth",
            out,
            96,
            96,
            |px, py| {
                let d = pixel_ray(&cam, 96, 96, px, py);
                let rate = d.y - s * d.x / 2.0;
                let z = (s * (eye.x + 1.0) / 2.0 - eye.y) / rate;
                let p = eye + d * z;
                let u = (p.x + 1.0) / 2.0;
                if !(z > 0.0 && p.x.abs() <= 1.0 && p.z.abs() <= 1.0) {
                    Expect::Miss
                } else if (0.5 / n as f32..=1.0 - 0.5 / n as f32).contains(&u) {
                    Expect::Hit(z, 1e-5 * z + dy_world / rate.abs())
                } else {
                    Expect::Skip
                }
            },
        );
        assert!(checked > 1500, "too few pixels checked: {checked}");
    }
    t.finish();
}

fn pinholes(out: &RenderOutput, cam: &Camera, r_in: f32, w: u32, h: u32) -> (usize, usize) {
    let (mut holes, mut inside) = (0, 0);
    for py in 0..h {
        for px in 0..w {
            let d = pixel_ray(cam, w, h, px, py);
            // Pixels whose ray meets the inner sphere in front of the near plane must show a
            // surface; a hit nearer than the inner sphere is what we expect.
            if let Some(z) = sphere_entry(cam.eye(), d, r_in) {
                if z > cam.near {
                    inside += 1;
                    if out.color.get_pixel(px, py)[3] == 0 {
                        holes += 1;
                    }
                }
            }
        }
    }
    (holes, inside)
}

fn rng(seed: u64) -> impl FnMut() -> f32 {
    let mut s = seed | 1;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % 1_000_000) as f32 / 1_000_000.0
    }
}

fn random_unit(r: &mut impl FnMut() -> f32) -> Vec3 {
    loop {
        let v = Vec3::new(r() * 2.0 - 1.0, r() * 2.0 - 1.0, r() * 2.0 - 1.0);
        if v.length_squared() > 0.01 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

#[test]
fn closed_sphere_has_no_pinholes_from_fifty_views() {
    let t = common::gpu();
    closed_sphere_views(&t, "affine", false);
    t.finish();
}

/// The single-pass traversal (`--mode traverse`, issue 13) from the same views: walks that
/// lose their way through the adjacency, or a camera inside the shell that no walk starts
/// from, show as pinholes here.
#[test]
fn closed_sphere_has_no_pinholes_with_the_traversal() {
    let t = common::gpu();
    closed_sphere_views(&t, "affine", true);
    t.finish();
}

/// The same views under the smooth mapping (issue 10): its surface bulges out of the flat
/// tetrahedra, so this checks that the widened bounds still contain it, and that Newton's
/// fallback never lets a NaN through.
#[test]
fn closed_sphere_has_no_pinholes_or_nan_with_the_smooth_mapping() {
    let t = common::gpu();
    closed_sphere_views(&t, "smooth", false);
    t.finish();
}

fn no_nan(out: &RenderOutput, what: &str) {
    let nan = out.depth.iter().filter(|z| z.is_nan()).count();
    assert_eq!(nan, 0, "{nan} NaN depths {what}");
}

fn closed_sphere_views(t: &common::GpuTest, mapping: &str, traverse: bool) {
    {
        let mut r = rng(2024);
        // 40 views from outside (tight shell).
        let sc = sphere_scene(false, 0.01, mapping);
        let r_in = inner_radius(&sc);
        let base = FrameView::from_scene(&sc);
        let views: Vec<FrameView> = (0..40)
            .map(|_| {
                let eye = random_unit(&mut r) * (2.0 + 2.0 * r());
                let target = random_unit(&mut r) * 0.3;
                let mut v = base;
                v.camera.eye = eye.into();
                v.camera.target = target.into();
                v.camera.up = if eye.normalize().dot(Vec3::Y).abs() > 0.95 {
                    [1.0, 0.0, 0.0]
                } else {
                    [0.0, 1.0, 0.0]
                };
                v
            })
            .collect();
        let outs = render_views_with(t, &sc, &views, UploadMode::Staged, traverse);
        for (v, out) in views.iter().zip(&outs) {
            no_nan(out, &format!("({mapping}) from {:?}", v.camera.eye));
            let (holes, inside) = pinholes(out, &v.camera, r_in, 64, 64);
            assert!(
                inside > 50,
                "view {:?} does not see the sphere",
                v.camera.eye
            );
            assert_eq!(
                holes, 0,
                "{holes} pinholes in {inside} pixels from outside at {:?} looking at {:?}",
                v.camera.eye, v.camera.target
            );
        }
        // 10 views from inside the (loose, [0, 1]) shell, above the surface, looking down at
        // it; half of them with the near plane pushed out so that it cuts through the shell.
        for (k, near) in [0.01f32, 0.04].into_iter().enumerate() {
            let sc = sphere_scene(true, near, mapping);
            let heights = sc.heights.as_ref().unwrap();
            let s = sc.scale();
            let base = FrameView::from_scene(&sc);
            let views: Vec<FrameView> = (0..5)
                .map(|_| {
                    // A direction where the surface is at most 0.5 (u, v of the direction in
                    // the sphere_point convention), the eye at 0.95 of the shell's height
                    // there: inside the shell and s·0.45 − (chord sag < 0.005) ≥ 0.06 above
                    // the surface, so a near plane at 0.04 cuts the shell but not the surface.
                    let dir = loop {
                        let d = random_unit(&mut r);
                        let (u, v) = (
                            0.5 + (-d.z).atan2(d.x) / std::f32::consts::TAU,
                            0.5 - d.y.asin() / std::f32::consts::PI,
                        );
                        if heights.sample(u, v) < 0.5 {
                            break d;
                        }
                    };
                    let eye = dir * (1.0 + s * 0.95);
                    let target = dir * 0.2 + random_unit(&mut r) * 0.3;
                    let mut vw = base;
                    vw.camera.eye = eye.into();
                    vw.camera.target = target.into();
                    vw.camera.up = random_unit(&mut r).cross(dir).normalize().into();
                    vw.camera.fov_y_deg = 70.0;
                    vw
                })
                .collect();
            let outs = render_views_with(t, &sc, &views, UploadMode::Direct, traverse);
            for (v, out) in views.iter().zip(&outs) {
                no_nan(out, &format!("({mapping}) inside at {:?}", v.camera.eye));
                let (holes, inside) = pinholes(out, &v.camera, inner_radius(&sc), 64, 64);
                assert!(inside > 50, "inside view {k} does not see the sphere");
                assert_eq!(holes, 0, "{holes} pinholes in {inside} pixels from inside the shell at {:?} (near {near})", v.camera.eye);
            }
        }
    }
}

/// Each preset at 128² against its checked-in image (`tools/update-expected` made them, on
/// lavapipe). Threshold on mean ꟻLIP: a rerun on another CPU differs only by llvmpipe's JIT
/// (vector width, FMA contraction): shading within 1/255, which ꟻLIP scores ≲ 0.005, and a
/// few hit/miss flips where a ray grazes a sample boundary (≤ 0.9 each; 0.1 % of pixels is
/// ≤ 0.001 of mean). 0.01 covers both with margin. A 10 % change of the relief must exceed
/// it (checked below), so the threshold still sees a real change.
#[test]
fn presets_match_their_reference_images() {
    const THRESHOLD: f32 = 0.01;
    let t = common::gpu();
    {
        for name in ["half-donut", "crater", "head", "earth"] {
            let mut sc = tetradisp::scene::presets::scene(name).unwrap();
            sc.desc.render.width = 128;
            sc.desc.render.height = 128;
            let view = FrameView::from_scene(&sc);
            let out = &render_views(&t, &sc, &[view], UploadMode::Staged)[0];
            let path = format!("{}/tests/expected/{name}.png", env!("CARGO_MANIFEST_DIR"));
            let expected = image::open(&path)
                .unwrap_or_else(|e| panic!("{path}: {e}"))
                .to_rgba8();
            let err = tetradisp::reference::metrics::flip_mean(&expected, &out.color);
            assert!(
                err <= THRESHOLD,
                "{name}: mean FLIP {err} > {THRESHOLD} against {path}{}",
                common::save_color_failure(
                    &format!("presets_match_their_reference_images/{name}"),
                    &out.color,
                    &expected
                )
            );
            // Negative control: the same frame with the relief 10 % higher (shell rebuilt).
            let mut desc = sc.desc.clone();
            desc.displacement.as_mut().unwrap().scale *= 1.1;
            let taller = desc.build(name, std::path::Path::new(".")).unwrap();
            let changed = &render_views(
                &t,
                &taller,
                &[FrameView::from_scene(&taller)],
                UploadMode::Staged,
            )[0];
            let err_changed = tetradisp::reference::metrics::flip_mean(&expected, &changed.color);
            assert!(
                err_changed > THRESHOLD,
                "{name}: a 10 % taller relief went unnoticed (FLIP {err_changed}){}",
                common::save_color_failure(
                    &format!("presets_match_their_reference_images/{name}_taller"),
                    &changed.color,
                    &expected
                )
            );
            eprintln!("{name}: FLIP {err:.5}, with scale ×1.1: {err_changed:.5}");
        }
    }
    t.finish();
}
