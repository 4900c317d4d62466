//! The references: the exact tetrahedral reference against closed-form surfaces, the GPU
//! renderer converging to it as samples grow, and the two references agreeing on a flat plane.

mod common;

use glam::{DVec3, Mat3, Vec3};
use tetradisp::reference::exact::ExactReference;
use tetradisp::reference::metrics::depth_error;
use tetradisp::reference::smooth;
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::mesh::MeshRenderer;
use tetradisp::render::FrameView;
use tetradisp::render::{RenderOptions, ShellRenderer};
use tetradisp::scene::heightmap::{HeightMap, Wrap};
use tetradisp::scene::{presets, Camera, Samples, Scene, SceneDesc};
use tetradisp::shell::{Shell, ShellOptions};

fn scene(toml: &str) -> Scene {
    SceneDesc::from_toml(toml, "test")
        .unwrap()
        .build("test", std::path::Path::new("."))
        .unwrap()
}

fn pixel_ray(cam: &Camera, w: u32, h: u32, px: u32, py: u32) -> Vec3 {
    let p = cam.proj(w as f32 / h as f32);
    let ndc = (
        (px as f32 + 0.5) / w as f32 * 2.0 - 1.0,
        (py as f32 + 0.5) / h as f32 * 2.0 - 1.0,
    );
    Mat3::from_mat4(cam.view()).transpose()
        * Vec3::new(ndc.0 / p.x_axis.x, ndc.1 / p.y_axis.y, -1.0)
}

fn shell_of(sc: &Scene) -> Shell {
    let h = sc.heights.as_ref().unwrap();
    Shell::build(
        &sc.mesh,
        h,
        sc.scale(),
        ShellOptions {
            loose: sc.desc.shell.loose,
            min_thickness: sc.desc.shell.min_thickness,
            ..Default::default()
        },
    )
}

const STEEP: &str = "[camera]\neye = [0.3, 2.5, 0.4]\ntarget = [0.0, 0.0, 0.0]\n";
const GRAZING: &str = "[camera]\neye = [2.6, 0.35, 0.9]\ntarget = [0.0, 0.1, 0.0]\n";
/// Grazing from the low end of the ramp (from the high end the ramp faces away).
const GRAZING_LOW: &str = "[camera]\neye = [-2.6, 0.35, 0.9]\ntarget = [0.0, 0.1, 0.0]\n";

/// Runs the reference on a plane with map `map` and compares each pixel with `analytic`
/// (None: the analytic model says nothing there). Tolerance: the reference solves in f64
/// but the shell comes from f32 vertices (relative 6e-8) and the depth is stored as f32;
/// 1e-6·z bounds both with margin.
/// On a failure the reference's and the analytic depth (NaN where not judged) go under
/// target/ as `name` (`common::save_depth_failure`).
fn check(
    name: &str,
    map: HeightMap,
    s: f32,
    camera: &str,
    size: u32,
    analytic: impl Fn(DVec3, DVec3) -> Option<Option<f64>>,
) -> usize {
    let mut sc = scene(&format!("[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 3\n[displacement]\nprocedural = \"constant\"\nscale = {s}\n{camera}[render]\nwidth = {size}\nheight = {size}\n"));
    sc.heights = Some(map);
    let shell = shell_of(&sc);
    let r = ExactReference::new(&shell, sc.heights.as_ref().unwrap(), None);
    let view = FrameView::from_scene(&sc);
    let img = r.render(&view);
    let cam = view.camera;
    // The reference's own f64 ray: the analytic depth must not carry the f32 ray's
    // rounding, which grazing views amplify past the tolerance.
    let expected: Vec<Option<Option<f64>>> = (0..size * size)
        .map(|i| {
            let (e, d) = cam.pixel_ray(i % size, i / size, size, size);
            analytic(e, d)
        })
        .collect();
    let saved = || {
        let image: Vec<f32> = expected
            .iter()
            .map(|a| match a {
                Some(Some(z)) => *z as f32,
                Some(None) => f32::INFINITY,
                None => f32::NAN,
            })
            .collect();
        common::save_depth_failure(name, size, size, &img.depth, &image)
    };
    let mut checked = 0;
    for py in 0..size {
        for px in 0..size {
            let got = img.depth[(py * size + px) as usize] as f64;
            match expected[(py * size + px) as usize] {
                Some(Some(z)) => {
                    assert!(
                        (got - z).abs() <= 1e-6 * z,
                        "pixel {px},{py}: reference {got}, analytic {z} (camera {:?}){}",
                        cam.eye,
                        saved()
                    );
                    checked += 1;
                }
                Some(None) => assert!(
                    got.is_infinite(),
                    "pixel {px},{py}: reference hit at {got} where nothing is{}",
                    saved()
                ),
                None => {}
            }
        }
    }
    checked
}

/// Whether the ray's crossing p of the analytic surface lies inside the footprint. Not
/// judged within `margin` of its edge: a ray may enter the shell through its open side a
/// little below the surface, and within the entry tolerance that is a hit at the side by
/// DESIGN's rule. The margin is the horizontal distance a ray travels while crossing the
/// shell's thickness (0.01 in height units, the minimum thickness): s·0.01·|d_xz|/|d_y|.
fn inside(p: DVec3, d: DVec3, s: f64) -> Option<bool> {
    let margin = s * 0.01 * DVec3::new(d.x, 0.0, d.z).length() / d.y.abs() + 1e-3;
    let m = p.x.abs().max(p.z.abs());
    if (m - 1.0).abs() < margin {
        None
    } else {
        Some(m < 1.0)
    }
}

/// The ray eye + z·d misses the box [−1, 1] × [0, s] × [−1, 1] that holds the whole shell.
fn misses_box(e: DVec3, d: DVec3, s: f64) -> bool {
    let (lo, hi) = (DVec3::new(-1.0, 0.0, -1.0), DVec3::new(1.0, s, 1.0));
    let inv = DVec3::ONE / d;
    let (t0, t1) = ((lo - e) * inv, (hi - e) * inv);
    let (near, far) = (t0.min(t1).max_element(), t0.max(t1).min_element());
    near > far || far < 0.0
}

#[test]
fn exact_reference_matches_constant_and_ramp_planes() {
    for (view, camera, ramp_camera) in [("steep", STEEP, STEEP), ("grazing", GRAZING, GRAZING_LOW)]
    {
        let (c, s) = (0.35f64, 0.3f64);
        let n = check(
            &format!("exact_reference_matches_constant_and_ramp_planes/constant_{view}"),
            HeightMap::from_fn(8, 8, Wrap::Clamp, |_, _| c as f32),
            s as f32,
            camera,
            64,
            |e, d| {
                let z = (s * c - e.y) / d.y;
                inside(e + d * z, d, s).map(|i| (i && z > 0.0).then_some(z))
            },
        );
        assert!(n > 300, "{n} pixels checked");
        // D = u between the outermost texel centres (u in [1/32, 31/32] for 16 texels).
        let n = check(
            &format!("exact_reference_matches_constant_and_ramp_planes/ramp_{view}"),
            HeightMap::from_fn(16, 4, Wrap::Clamp, |u, _| u),
            s as f32,
            ramp_camera,
            64,
            |e, d| {
                // h − D along the ray changes at this rate; a hit needs it to fall (from above).
                let rate = d.y - s * d.x / 2.0;
                if rate >= 0.0 {
                    return None;
                }
                let z = (s * (e.x + 1.0) / 2.0 - e.y) / rate;
                let p = e + d * z;
                let u = (p.x + 1.0) / 2.0;
                // Where D is clamped (the outer half-texels) the surface leaves the analytic
                // plane, so a miss is asserted only for rays that miss the shell's box.
                match inside(p, d, s) {
                    Some(true)
                        if (1.0 / 32.0 + 1e-3..31.0 / 32.0 - 1e-3).contains(&u) && z > 0.0 =>
                    {
                        Some(Some(z))
                    }
                    _ if misses_box(e, d, s) => Some(None),
                    _ => None,
                }
            },
        );
        assert!(n > 200, "{n} pixels checked");
    }
}

/// One bilinear cell: a 2×2 map has texel centres at u, v = 1/4 and 3/4, and between them
/// D(u, v) = bilinear in (2u − 1/2, 2v − 1/2). Along a ray h − D is a quadratic in the
/// view depth z, solved here independently of the reference's cell walk.
#[test]
fn exact_reference_solves_a_single_bilinear_bump() {
    let t = [0.1f64, 0.9, 0.6, 0.2]; // texels (0,0), (1,0), (0,1), (1,1)
    for (view, camera) in [("steep", STEEP), ("grazing", GRAZING)] {
        let s = 0.4f64;
        let map = HeightMap {
            width: 2,
            height: 2,
            data: t.iter().map(|&x| x as f32).collect(),
            wrap: Wrap::Clamp,
        };
        let name = format!("exact_reference_solves_a_single_bilinear_bump/{view}");
        let n = check(&name, map, s as f32, camera, 128, |e, d| {
            // World (x, z) → uv = ((x + 1)/2, (z + 1)/2); cell coordinates fx = 2u − 1/2.
            let f = |z: f64| {
                let p = e + d * z;
                let (u, v) = ((p.x + 1.0) / 2.0, (p.z + 1.0) / 2.0);
                let (fx, fy) = (2.0 * u - 0.5, 2.0 * v - 0.5);
                let dv = t[0] * (1.0 - fx) * (1.0 - fy)
                    + t[1] * fx * (1.0 - fy)
                    + t[2] * (1.0 - fx) * fy
                    + t[3] * fx * fy;
                (p.y / s - dv, fx, fy)
            };
            // f(z) is quadratic: fit through three depths, take the smallest positive root.
            let (z0, z1, z2) = (0.5, 2.0, 3.5);
            let (a0, a1, a2) = (f(z0).0, f(z1).0, f(z2).0);
            let a = (a2 - 2.0 * a1 + a0) / ((z1 - z0) * (z1 - z0) * 2.0);
            let b = (a1 - a0) / (z1 - z0) - a * (z0 + z1);
            let c = a0 - a * z0 * z0 - b * z0;
            let disc = b * b - 4.0 * a * c;
            if disc < 0.0 {
                return None;
            }
            let r = [
                (-b - disc.sqrt()) / (2.0 * a),
                (-b + disc.sqrt()) / (2.0 * a),
            ];
            let z = r
                .iter()
                .copied()
                .filter(|&z| z > 0.0)
                .fold(f64::INFINITY, f64::min);
            if !z.is_finite() {
                return None;
            }
            let (_, fx, fy) = f(z);
            // Judge only hits strictly inside the bilinear cell (away from its clamped rim)
            // where the ray comes from above.
            let margin = 0.02;
            ((margin..1.0 - margin).contains(&fx)
                && (margin..1.0 - margin).contains(&fy)
                && f(z - 1e-3).0 > 0.0)
                .then_some(Some(z))
        });
        assert!(n > 100, "{n} pixels checked");
    }
}

fn gpu_depth(t: &common::GpuTest, sc: &Scene, samples: u32) -> Vec<f32> {
    let mut view = FrameView::from_scene(sc);
    view.samples = Samples::Fixed(samples);
    let mut fl = FrameLoop::new(&t.device, view.width, view.height).unwrap();
    let mut sc = sc.clone();
    sc.desc.render.samples = Samples::Fixed(samples);
    let mut r = ShellRenderer::for_scene(
        &t.device,
        &fl,
        &sc,
        RenderOptions::for_device(&t.device),
        false,
    )
    .unwrap()
    .unwrap();
    fl.render_one(&mut r, &view).unwrap().depth
}

/// The GPU's error against the exact reference falls as samples grow, and at N = 64 it is
/// below one sample interval: where both find the same crossing, the secant root lies in the
/// bracketing interval, whose depth extent is at most (longest tetrahedron edge)/(N − 1);
/// a crossing missed between samples (a feature thinner than the spacing) breaks the bound,
/// so it is asserted for the mean and the 99th percentile, not the maximum.
#[test]
fn gpu_converges_to_the_exact_reference() {
    let t = common::gpu();
    for name in ["crater", "half-donut"] {
        let mut sc = presets::scene(name).unwrap();
        sc.desc.render.width = 128;
        sc.desc.render.height = 128;
        let mut shell = shell_of(&sc);
        let view = FrameView::from_scene(&sc);
        shell.drop_empty_tetrahedra(sc.heights.as_ref().unwrap(), view.entry_tolerance);
        let exact = ExactReference::new(&shell, sc.heights.as_ref().unwrap(), None).render(&view);
        let gpu4 = gpu_depth(&t, &sc, 4);
        let gpu64 = gpu_depth(&t, &sc, 64);
        let e4 = depth_error(&exact.depth, &gpu4, 128);
        let e64 = depth_error(&exact.depth, &gpu64, 128);
        let saved = |what: &str, gpu: &[f32]| {
            common::save_depth_failure(
                &format!("gpu_converges_to_the_exact_reference/{name}_{what}"),
                128,
                128,
                gpu,
                &exact.depth,
            )
        };
        let longest = common::longest_tetrahedron_edge(&shell);
        let bound = longest / 63.0;
        eprintln!("{name}: N=4 {e4:?}\n{name}: N=64 {e64:?}\nbound {bound:.3e}");
        assert!(
            e64.mean < e4.mean,
            "{name}: error did not fall with samples ({} → {}){}{}",
            e4.mean,
            e64.mean,
            saved("N4", &gpu4),
            saved("N64", &gpu64)
        );
        assert!(
            e64.mean <= bound && e64.p99 <= bound,
            "{name}: N=64 error mean {} p99 {} above the sample-spacing bound {bound}{}",
            e64.mean,
            e64.p99,
            saved("N64", &gpu64)
        );
        assert!(
            e64.coverage_mismatch_pct < 1.0,
            "{name}: {} % coverage mismatch{}",
            e64.coverage_mismatch_pct,
            saved("N64", &gpu64)
        );
    }
    t.finish();
}

/// On a flat plane the tetrahedral map is affine, so the two references describe the same
/// surface; what separates them is the smooth reference's tessellation (sub-edges ≤ 1/2
/// texel), which errs by at most J/8 + |twist|/16 in height (src/reference/smooth.rs: J the
/// map's largest second difference, the slope jump at a cell boundary), s times that in
/// world, which a ray turns into a depth difference of that divided by |d_y| (d scaled per
/// view depth); plus the float bound 1e-5·z of the GPU depth (see tests/tetra.rs).
#[test]
fn references_agree_on_a_flat_plane() {
    let t = common::gpu();
    {
        let s = 0.2f32;
        let sc = scene(&format!(
            "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 4\n[displacement]\nprocedural = \"sine\"\nparam = 2.0\nresolution = 64\nscale = {s}\n[camera]\neye = [1.4, 1.5, 1.9]\ntarget = [0.0, 0.0, 0.0]\n[render]\nwidth = 96\nheight = 96\n"
        ));
        let map = sc.heights.as_ref().unwrap();
        let twist = (0..64i64)
            .flat_map(|j| (0..64i64).map(move |i| (i, j)))
            .map(|(i, j)| {
                (map.texel(i, j) - map.texel(i + 1, j) - map.texel(i, j + 1)
                    + map.texel(i + 1, j + 1))
                .abs()
            })
            .fold(0.0f32, f32::max);
        let second = (0..64i64)
            .flat_map(|j| (0..64i64).map(move |i| (i, j)))
            .map(|(i, j)| {
                let c = map.texel(i, j);
                let dx = (map.texel(i - 1, j) - 2.0 * c + map.texel(i + 1, j)).abs();
                let dy = (map.texel(i, j - 1) - 2.0 * c + map.texel(i, j + 1)).abs();
                dx + dy
            })
            .fold(0.0f32, f32::max);
        let shell = shell_of(&sc);
        let view = FrameView::from_scene(&sc);
        let exact = ExactReference::new(&shell, map, None).render(&view);
        let fine = smooth::tessellate(&sc.mesh, map, s, 0.5);
        let mut fl = FrameLoop::new(&t.device, 96, 96).unwrap();
        let mut mesh = MeshRenderer::new(&t.device, &fl.ring, &fine).unwrap();
        let out = fl.render_one(&mut mesh, &view).unwrap();
        let cam = view.camera;
        let saved = || {
            common::save_depth_failure(
                "references_agree_on_a_flat_plane",
                96,
                96,
                &out.depth,
                &exact.depth,
            )
        };
        let (mut checked, mut mismatch) = (0, 0);
        for py in 0..96 {
            for px in 0..96 {
                let i = (py * 96 + px) as usize;
                let (a, b) = (exact.depth[i], out.depth[i]);
                match (a.is_finite(), b.is_finite()) {
                    (true, true) => {
                        let d = pixel_ray(&cam, 96, 96, px, py);
                        let bound = s * (second / 8.0 + twist / 16.0) / d.y.abs() + 1e-5 * a;
                        assert!(
                            (a - b).abs() <= bound,
                            "pixel {px},{py}: exact {a}, smooth {b}, bound {bound}{}",
                            saved()
                        );
                        checked += 1;
                    }
                    (false, false) => {}
                    _ => mismatch += 1,
                }
            }
        }
        assert!(checked > 3000, "{checked} pixels compared");
        // Coverage may differ only along the plane's outline (one pixel ring ≈ 4·96).
        assert!(
            mismatch <= 4 * 96,
            "{mismatch} pixels differ in coverage{}",
            saved()
        );
    }
    t.finish();
}
