//! The smooth mapping (`--mapping smooth`, src/shell/mapping.rs) on lavapipe with validation
//! on: identical to the affine map on a flat plane, and on a coarse sphere and cylinder with a
//! constant height map equal to the closed form of the smooth surface P(b) + s·c·N̂(b) over
//! each flat base triangle, intersected with each pixel's ray by Newton's method in f64 in
//! this file (not through the library's inversion). The zero-hole / zero-NaN check over the
//! closed-sphere views lives in tests/tetra.rs beside the affine one.

mod common;

use glam::{DVec2, DVec3};
use tetradisp::render::FrameView;
use tetradisp::scene::{Samples, Scene};
use tetradisp::shell::{Mapping, Shell};

const SIZE: u32 = 96;

use common::scene;

fn with_mapping(sc: &Scene, mapping: Mapping) -> Scene {
    let mut sc = sc.clone();
    sc.desc.shell.mapping = mapping;
    sc
}

fn render(t: &common::GpuTest, sc: &Scene, samples: Samples) -> Vec<f32> {
    let mut view = FrameView::from_scene(sc);
    view.samples = samples;
    common::render_depth(t, sc, &view)
}

/// Pixels whose 3 × 3 neighbourhood is covered alike in `depth` (away from silhouettes).
fn interior(depth: &[f32], x: i64, y: i64) -> bool {
    let (w, h) = (SIZE as i64, SIZE as i64);
    if x < 1 || y < 1 || x >= w - 1 || y >= h - 1 {
        return false;
    }
    let c = depth[(y * w + x) as usize].is_finite();
    (-1..=1).all(|dy| (-1..=1).all(|dx| depth[((y + dy) * w + x + dx) as usize].is_finite() == c))
}

/// On a plane every vertex normal is the same, so X(b, h) = P(b) + s·h·N is affine and the
/// smooth map is the tetrahedra's own. The renderer knows it: over a flat prism the smooth
/// march's correction δ is exactly 0 (a select), its shell is not widened, and its samples
/// are the affine march's mix(tf, tb, t) + 0. The depth is then the same up to how the
/// compiler contracts that sum (a different FMA grouping: ≤ 1 ulp per sample coordinate,
/// which moves the secant root by a few ulps of the depth). Bound: 8 ulps of the deepest
/// hit, 8 · 2^-23 · z_max. (Before the flat-prism rule, the f32 Newton steps on the same
/// plane differed by up to 7e-4: rounding of the ray-reconstructed sample points.)
#[test]
fn both_mappings_agree_on_a_plane() {
    let t = common::gpu();
    let sc = scene(&format!(
        "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 6\n\
         [displacement]\nprocedural = \"sine\"\nparam = 3.0\nresolution = 64\nscale = 0.2\n\
         [camera]\neye = [1.3, 1.4, 1.8]\ntarget = [0.0, 0.0, 0.0]\n\
         [render]\nwidth = {SIZE}\nheight = {SIZE}\nsamples = 16\n"
    ));
    let affine = render(&t, &with_mapping(&sc, Mapping::Affine), Samples::Fixed(16));
    let smooth = render(&t, &with_mapping(&sc, Mapping::Smooth), Samples::Fixed(16));
    let (mut worst, mut checked, mut mismatched) = (0.0f32, 0, 0);

    for y in 0..SIZE as i64 {
        for x in 0..SIZE as i64 {
            if !interior(&affine, x, y) {
                continue;
            }
            let i = (y * SIZE as i64 + x) as usize;
            match (affine[i].is_finite(), smooth[i].is_finite()) {
                (true, true) => {
                    checked += 1;
                    worst = worst.max((affine[i] - smooth[i]).abs());
                }
                (false, false) => {}
                _ => mismatched += 1,
            }
        }
    }
    eprintln!(
        "plane: max |Δdepth| {worst:.2e} over {checked} pixels, {mismatched} coverage mismatches"
    );

    let saved = || {
        common::save_depth_failure(
            "both_mappings_agree_on_a_plane",
            SIZE,
            SIZE,
            &smooth,
            &affine,
        )
    };
    assert!(checked > 2000, "only {checked} pixels compared");
    assert_eq!(
        mismatched,
        0,
        "coverage differs away from silhouettes{}",
        saved()
    );
    let z_max = affine
        .iter()
        .copied()
        .filter(|z| z.is_finite())
        .fold(0.0f32, f32::max);
    let bound = 8.0 * f32::EPSILON * z_max;
    assert!(
        worst <= bound,
        "max |Δdepth| {worst:.3e} above {bound:.3e} (8 ulps of {z_max}){}",
        saved()
    );
    t.finish();
}

/// First view depth z at which eye + z·d meets the smooth offset surface
/// X(b) = P(b) + k·N̂(b) (k = s·c) over some base triangle, by Newton's method on the three
/// unknowns (b0, b1, z) from four starts per triangle (its centre and near each corner),
/// accepted when the residual is below 1e-11 and b lies on the triangle.
fn closed_form_depth(sc: &Scene, k: f64, eye: DVec3, d: DVec3) -> Option<f64> {
    let m = &sc.mesh;
    let mut best: Option<f64> = None;
    for t in &m.triangles {
        let p = t.map(|i| m.positions[i as usize].as_dvec3());
        let n = t.map(|i| m.normals[i as usize].as_dvec3());
        let (e0, e1, f0, f1) = (p[0] - p[2], p[1] - p[2], n[0] - n[2], n[1] - n[2]);
        let surface = |b: DVec2| {
            let nb = n[2] + f0 * b.x + f1 * b.y;
            (p[2] + e0 * b.x + e1 * b.y + nb.normalize() * k, nb)
        };
        for start in [
            DVec2::splat(1.0 / 3.0),
            DVec2::new(0.7, 0.15),
            DVec2::new(0.15, 0.7),
            DVec2::new(0.15, 0.15),
        ] {
            let mut b = start;
            let mut z = (surface(b).0 - eye).dot(d) / d.length_squared();
            let mut converged = false;
            for _ in 0..40 {
                let (x, nb) = surface(b);
                let f = x - (eye + d * z);
                if f.length() < 1e-11 {
                    converged = true;
                    break;
                }
                let len = nb.length();
                let nh = nb / len;
                let dn = |g: DVec3| (g - nh * nh.dot(g)) * (k / len);
                let (j0, j1, j2) = (e0 + dn(f0), e1 + dn(f1), -d);
                let det = j0.dot(j1.cross(j2));
                if det.abs() < 1e-14 {
                    break;
                }
                // Cramer's rule for J·δ = −f.
                let delta = DVec3::new(
                    (-f).dot(j1.cross(j2)) / det,
                    j0.dot((-f).cross(j2)) / det,
                    j0.dot(j1.cross(-f)) / det,
                );
                b += delta.truncate().clamp_length_max(0.5);
                z += delta.z;
                if !(b.is_finite() && z.is_finite()) {
                    break;
                }
            }
            let on = b.x >= -1e-9 && b.y >= -1e-9 && b.x + b.y <= 1.0 + 1e-9;
            if converged && on && z > 0.0 && best.is_none_or(|z0| z < z0) {
                best = Some(z);
            }
        }
    }
    best
}

struct Against {
    checked: usize,
    over_bound: usize,
    worst_over_bound: f64,
    mean: f64,
    interior_misses: usize,
    /// The closed form's depth (+inf where it misses), for the failure images.
    closed_form: Vec<f32>,
}

/// GPU depth at N samples against the closed form. Bound per pixel: the secant root and the
/// true root lie in the same sample interval, one N-th of the ray's segment through its
/// tetrahedron, which is no longer than the ray's chord through the shell: T / cos θ for a
/// shell of thickness ≤ T met at angle θ to the normal (a slab; the shell's curvature adds
/// O(T²/R) ≈ 1e-4 of it on these radii). Pixels with cos θ < 0.3 (chords ≥ 3.3 T, near the
/// silhouette) are left out. 1e-5 covers f32 depth (ulps of z ≤ 4 plus interpolation).
fn against_closed_form(sc: &Scene, depth: &[f32], c: f64, n: u32) -> Against {
    let view = FrameView::from_scene(sc);
    let shell = Shell::for_scene(sc, None).unwrap();
    let base = shell.vertices.len() / 2;
    let thickness = (0..base)
        .map(|i| (shell.vertices[base + i].position - shell.vertices[i].position).length() as f64)
        .fold(0.0, f64::max);
    let k = shell.geometric_scale as f64 * c;
    let mut out = Against {
        checked: 0,
        over_bound: 0,
        worst_over_bound: 0.0,
        mean: 0.0,
        interior_misses: 0,
        closed_form: Vec::new(),
    };
    let exact: Vec<Option<f64>> = (0..SIZE * SIZE)
        .map(|i| {
            let (eye, d) = view.camera.pixel_ray(i % SIZE, i / SIZE, SIZE, SIZE);
            closed_form_depth(sc, k, eye, d)
        })
        .collect();
    let exact_depth: Vec<f32> = exact
        .iter()
        .map(|z| z.map_or(f32::INFINITY, |z| z as f32))
        .collect();
    for (i, z) in exact.iter().enumerate() {
        let (x, y) = ((i as u32 % SIZE) as i64, (i as u32 / SIZE) as i64);
        let Some(z) = *z else { continue };
        let g = depth[i];
        if !g.is_finite() {
            if interior(&exact_depth, x, y) {
                out.interior_misses += 1;
            }
            continue;
        }
        let (eye, d) = view.camera.pixel_ray(x as u32, y as u32, SIZE, SIZE);
        let hit = eye + d * z;
        // The offset surface's normal at the hit is within O(k/R) of N̂ there; the nearest
        // vertex normal stands in for it in the angle (only to exclude grazing pixels).
        let normal = sc
            .mesh
            .positions
            .iter()
            .zip(&sc.mesh.normals)
            .min_by(|a, b| {
                (a.0.as_dvec3() - hit)
                    .length_squared()
                    .total_cmp(&(b.0.as_dvec3() - hit).length_squared())
            })
            .map(|(_, n)| n.as_dvec3())
            .unwrap();
        let cos = d.normalize().dot(normal).abs();
        if cos < 0.3 {
            continue;
        }
        let bound = thickness / (cos * n as f64) + 1e-5;
        let err = (g as f64 - z).abs();
        out.checked += 1;
        out.mean += err;
        if err > bound {
            out.over_bound += 1;
            out.worst_over_bound = out.worst_over_bound.max(err / bound);
        }
    }
    out.mean /= out.checked.max(1) as f64;
    out.closed_form = exact_depth;
    out
}

fn check_curved(name: &str, toml: &str, c: f64) {
    const N: u32 = 32;
    let t = common::gpu();
    let sc = scene(toml);
    let smooth_scene = with_mapping(&sc, Mapping::Smooth);
    let smooth_depth = render(&t, &smooth_scene, Samples::Fixed(N));
    let smooth = against_closed_form(&smooth_scene, &smooth_depth, c, N);
    let saved = |what: &str, depth: &[f32], closed_form: &[f32]| {
        common::save_depth_failure(
            &format!("smooth_mapping_closed_form/{name}_{what}"),
            SIZE,
            SIZE,
            depth,
            closed_form,
        )
    };
    eprintln!(
        "{name} smooth: {} pixels, mean |Δ| {:.2e}, {} over the bound (worst {:.2}× it), {} interior misses",
        smooth.checked, smooth.mean, smooth.over_bound, smooth.worst_over_bound, smooth.interior_misses
    );
    assert!(
        smooth.checked > 1500,
        "{name}: only {} pixels checked",
        smooth.checked
    );
    assert_eq!(
        smooth.interior_misses,
        0,
        "{name}: the smooth surface is missing where the closed form has it{}",
        saved("smooth", &smooth_depth, &smooth.closed_form)
    );
    assert_eq!(
        smooth.over_bound,
        0,
        "{name}: depth off the closed form by more than the sample spacing{}",
        saved("smooth", &smooth_depth, &smooth.closed_form)
    );
    // Negative control: the affine map's flat-faced surface is off the smooth one by the
    // tetrahedral distortion, far more than the sample spacing on these coarse meshes.
    let affine_scene = with_mapping(&sc, Mapping::Affine);
    let affine_depth = render(&t, &affine_scene, Samples::Fixed(N));
    let affine = against_closed_form(&smooth_scene, &affine_depth, c, N);
    eprintln!(
        "{name} affine (negative control): mean |Δ| {:.2e}, {} of {} over the bound",
        affine.mean, affine.over_bound, affine.checked
    );
    assert!(
        affine.over_bound * 4 > affine.checked,
        "{name}: the affine map passes the closed-form check, so it cannot tell the mappings \
         apart{}",
        saved("affine", &affine_depth, &affine.closed_form)
    );
    t.finish();
}

#[test]
fn smooth_mapping_on_a_sphere_is_the_closed_form() {
    check_curved(
        "sphere",
        &format!(
            "[mesh]\nkind = \"sphere\"\nsize = [1.0]\nsubdivisions = [8, 4]\n\
             [displacement]\nprocedural = \"constant\"\nparam = 0.5\nresolution = 8\nscale = 0.3\n\
             [camera]\neye = [0.5, 0.9, 3.2]\ntarget = [0.0, 0.0, 0.0]\n\
             [render]\nwidth = {SIZE}\nheight = {SIZE}\n"
        ),
        0.5,
    );
}

#[test]
fn smooth_mapping_on_a_cylinder_is_the_closed_form() {
    check_curved(
        "cylinder",
        &format!(
            "[mesh]\nkind = \"cylinder\"\nsize = [0.5, 1.0]\nsubdivisions = [6, 2]\n\
             [displacement]\nprocedural = \"constant\"\nparam = 0.5\nresolution = 8\nscale = 0.2\n\
             [camera]\neye = [1.8, 0.7, 2.0]\ntarget = [0.0, 0.0, 0.0]\n\
             [render]\nwidth = {SIZE}\nheight = {SIZE}\n"
        ),
        0.5,
    );
}

/// Pixels hit in both `a` and `b` whose depths differ by more than `limit`.
fn layer_flips(a: &[f32], b: &[f32], limit: f32) -> usize {
    a.iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() && y.is_finite() && (*x - *y).abs() > limit)
        .count()
}

/// Neighbouring prisms' smooth shells meet in the ruled surface over their shared edge, their
/// tetrahedra in its flat two-triangle split, so on a coarse curved mesh parts of one
/// prism's relief lie in its neighbour's tetrahedra. The smooth mapping hands such a point
/// over to the prism whose shell it is on (the exact reference by `Prism::cross_over`, the ray
/// cast by the fitted correction of `shell::handover_fit`). On the torus preset (256
/// triangles, a shell of 20 % of the tube's radius) the exact smooth reference and the GPU at
/// N = 32, both its projected tetrahedra (the records passed from the vertex stage) and its
/// traversal (read from the table per fragment), must then draw the surface that the
/// tessellated smooth reference draws: no pixel hit by both may lie more than half the
/// shell's scale s away from it in depth. That limit is not a precision bound but a
/// topological one: the tessellation errs by at most s/8 along the normal (module doc of
/// reference::smooth) and the GPU by a sample interval, while a pixel past s/2 has met a
/// different part of the surface (a bump of the relief present in one image and missing in
/// the other). Negative control: without
/// the hand-over (the renderer's `RenderOptions::handover` off; the CPU's shell stripped of its
/// neighbours) all three miss bumps there.
#[test]
fn smooth_mapping_hands_points_over_to_the_neighbouring_prism() {
    use tetradisp::reference::exact::ExactReference;
    use tetradisp::render::frame_loop::FrameLoop;
    use tetradisp::render::{RenderOptions, ShellRenderer};
    use tetradisp::shell::handover::NO_NEIGHBOUR;
    const N: u32 = 32;
    let t = common::gpu();
    let mut sc = tetradisp::scene::presets::scene("torus").unwrap();
    sc.desc.shell.mapping = Mapping::Smooth;
    sc.desc.render.width = 320;
    sc.desc.render.height = 320;
    let mut view = FrameView::from_scene(&sc);
    view.samples = Samples::Fixed(N);
    let heights = sc.heights.as_ref().unwrap();
    let limit = 0.5 * sc.scale().abs();
    let tessellated = tetradisp::reference::smooth::render_views(&t.device, &sc, &[view])
        .unwrap()
        .remove(0)
        .depth;
    let shell = || Shell::for_scene(&sc, Some(view.entry_tolerance)).unwrap();
    let flips = |hand_over: bool| {
        // The CPU's hand-over has no switch: without neighbours it has nowhere to go.
        let mut exact_shell = shell();
        if !hand_over {
            for n in &mut exact_shell.prism_neighbours {
                *n = [NO_NEIGHBOUR; 3];
            }
        }
        let exact = ExactReference::new(&exact_shell, heights, None).render(&view);
        let gpu = |traverse: bool| {
            let mut fl = FrameLoop::new(&t.device, view.width, view.height).unwrap();
            let mut options = RenderOptions::for_device(&t.device);
            options.handover = hand_over;
            if traverse {
                options.method = tetradisp::render::MethodId::Traverse;
            }
            let mut r =
                ShellRenderer::new(&t.device, &fl, shell(), heights, None, &view, options).unwrap();
            fl.render_one(&mut r, &view).unwrap().depth
        };
        let (projected, traversed) = (gpu(false), gpu(true));
        (
            layer_flips(&tessellated, &exact.depth, limit),
            layer_flips(&tessellated, &projected, limit),
            layer_flips(&tessellated, &traversed, limit),
            projected.iter().filter(|z| z.is_finite()).count(),
            [exact.depth, projected, traversed],
        )
    };
    let (exact, gpu, traversal, hit, images) = flips(true);
    let (exact_without, gpu_without, traversal_without, _, images_without) = flips(false);
    // The images against the tessellated reference, for a failure.
    let saved = |images: &[Vec<f32>; 3], which: usize| {
        let what = ["exact", "projected", "traversal"][which];
        let hand_over = if std::ptr::eq(images, &images_without) {
            "without_handover"
        } else {
            "with_handover"
        };
        common::save_depth_failure(
            &format!(
                "smooth_mapping_hands_points_over_to_the_neighbouring_prism/{hand_over}_{what}"
            ),
            view.width,
            view.height,
            &images[which],
            &tessellated,
        )
    };
    eprintln!(
        "torus, {hit} pixels hit: pixels more than s/2 off the tessellated reference: exact \
         {exact}, GPU {gpu}, traversal {traversal}; without the hand-over (negative control): \
         exact {exact_without}, GPU {gpu_without}, traversal {traversal_without}"
    );
    assert!(hit > 20_000, "only {hit} pixels hit");
    assert_eq!(
        exact,
        0,
        "the exact smooth reference misses parts of the surface{}",
        saved(&images, 0)
    );
    assert_eq!(
        gpu,
        0,
        "the smooth mapping misses parts of the surface{}",
        saved(&images, 1)
    );
    assert_eq!(
        traversal,
        0,
        "the traversal misses parts of the surface{}",
        saved(&images, 2)
    );
    assert!(
        exact_without > 0 && gpu_without > 0 && traversal_without > 0,
        "without the hand-over the images agree as well, so this view cannot show it{}{}{}",
        saved(&images_without, 0),
        saved(&images_without, 1),
        saved(&images_without, 2)
    );
    t.finish();
}
