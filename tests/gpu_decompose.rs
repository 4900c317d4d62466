//! The paper's future work on lavapipe with validation: `--decompose gpu` against the CPU
//! decomposition (the same depth, bit for bit, for the presets from an orbit of views and
//! with the near plane cut through the shell, and the same number of triangles), and
//! `--mode traverse` against the projected tetrahedra (the same surface to float precision).

mod common;

use tetradisp::bench::sweep::orbit;
use tetradisp::render::frame_loop::{FrameLoop, RenderOutput};
use tetradisp::render::tetra::{Decompose, TetraOptions, TetraRenderer};
use tetradisp::render::FrameView;
use tetradisp::scene::presets;

/// One output per view, and the near-path tetrahedra of the last (CPU path only).
fn render(
    t: &common::GpuTest,
    scene: &tetradisp::scene::Scene,
    views: &[FrameView],
    decompose: Decompose,
) -> (Vec<RenderOutput>, usize) {
    render_with(t, scene, views, decompose, false)
}

fn render_with(
    t: &common::GpuTest,
    scene: &tetradisp::scene::Scene,
    views: &[FrameView],
    decompose: Decompose,
    traverse: bool,
) -> (Vec<RenderOutput>, usize) {
    let (w, h) = (views[0].width, views[0].height);
    let mut fl = FrameLoop::new(&t.device, w, h).unwrap();
    let mut options = TetraOptions::for_device(&t.device);
    options.decompose = decompose;
    options.traverse = traverse;
    let mut r = TetraRenderer::for_scene(&t.device, &fl, scene, options, false)
        .unwrap()
        .unwrap();
    let out = views
        .iter()
        .map(|v| fl.render_one(&mut r, v).unwrap())
        .collect();
    (out, r.counts.near)
}

/// Preset `name` at 96²: three orbit views, and its own view with the near plane through the
/// shell (most of the surface in front of it, the rest drawn by the near path).
fn preset_views(name: &str) -> (tetradisp::scene::Scene, Vec<FrameView>) {
    let mut scene = presets::scene(name).unwrap();
    scene.desc.render.width = 96;
    scene.desc.render.height = 96;
    let base = FrameView::from_scene(&scene);
    let mut views = orbit(&base, 3);
    let mut cut = base;
    let eye = glam::Vec3::from(base.camera.eye);
    let target = glam::Vec3::from(base.camera.target);
    cut.camera.near = (target - eye).length() * 0.97;
    views.push(cut);
    (scene, views)
}

fn differing(a: &[f32], b: &[f32]) -> usize {
    a.iter()
        .zip(b)
        .filter(|(x, y)| x.to_bits() != y.to_bits())
        .count()
}

/// The compute shader repeats the CPU's operations in the same order (f64 where it uses
/// f64, `precise` against fused multiply-adds), so the triangles are identical and only
/// their order differs; the depth buffer keeps the nearest hit whatever the order, so the
/// depth must be identical bit for bit.
#[test]
fn gpu_decomposition_draws_the_cpu_decomposition() {
    let t = common::gpu();
    for name in ["crater", "head", "earth", "half-donut"] {
        let (scene, views) = preset_views(name);
        let (cpu, near) = render(&t, &scene, &views, Decompose::Cpu);
        assert!(
            near > 0,
            "{name}: the cut view has no near-plane tetrahedra"
        );
        let (gpu, _) = render(&t, &scene, &views, Decompose::Gpu);
        for (k, (c, g)) in cpu.iter().zip(&gpu).enumerate() {
            let n = differing(&c.depth, &g.depth);
            assert_eq!(n, 0, "{name} view {k}: {n} pixels differ");
            let hits = c.depth.iter().filter(|d| d.is_finite()).count();
            assert!(hits > 500, "{name} view {k}: only {hits} pixels hit");
            let prims = |o: &RenderOutput| {
                o.report
                    .pass_stats("draw")
                    .map(|s| s.input_assembly_primitives)
            };
            assert_eq!(
                prims(c),
                prims(g),
                "{name} view {k}: triangle counts differ"
            );
        }
        // Negative control: the comparison sees a difference where there is one (the CPU
        // path of the next view).
        assert!(differing(&cpu[0].depth, &gpu[1].depth) > 100);
    }
    t.finish();
}

/// The traversal marches the same segments as the projected tetrahedra, with the segment
/// ends from f32 plane intersections instead of the rasteriser's f32 interpolation: the
/// sample points move by float rounding (~1e-7 of the depth), so a secant root moves by as
/// much times the secant's conditioning. 1e-5 relative for the 99th percentile is two orders
/// above that (measured: ≤ 1.1e-6 on the presets at 256²); coverage must match exactly, and
/// so must the surface hit (no pixel off by more than 1e-4 relative: a different surface).
#[test]
fn traversal_draws_the_projected_tetrahedras_surface() {
    let t = common::gpu();
    for name in ["crater", "head", "earth", "half-donut"] {
        let (scene, views) = preset_views(name);
        let (pt, _) = render_with(&t, &scene, &views, Decompose::Cpu, false);
        let (tr, _) = render_with(&t, &scene, &views, Decompose::Cpu, true);
        for (k, (a, b)) in pt.iter().zip(&tr).enumerate() {
            let coverage = a
                .depth
                .iter()
                .zip(&b.depth)
                .filter(|(x, y)| x.is_finite() != y.is_finite())
                .count();
            assert_eq!(
                coverage, 0,
                "{name} view {k}: coverage differs at {coverage} pixels"
            );
            let mut rel: Vec<f32> = a
                .depth
                .iter()
                .zip(&b.depth)
                .filter(|(x, _)| x.is_finite())
                .map(|(x, y)| (x - y).abs() / x)
                .collect();
            assert!(
                rel.len() > 500,
                "{name} view {k}: only {} pixels hit",
                rel.len()
            );
            rel.sort_by(f32::total_cmp);
            let p99 = rel[rel.len() * 99 / 100];
            assert!(
                p99 <= 1e-5,
                "{name} view {k}: p99 relative depth difference {p99}"
            );
            let off = rel.iter().filter(|&&r| r > 1e-4).count();
            assert_eq!(off, 0, "{name} view {k}: {off} pixels on another surface");
            // Far fewer fragments: one per pixel and entry, not one per crossed tetrahedron.
            let fs = |o: &RenderOutput| {
                o.report
                    .pass_stats("draw")
                    .unwrap()
                    .fragment_shader_invocations
            };
            assert!(
                fs(b) < fs(a),
                "{name} view {k}: traversal {} vs {} fragment invocations",
                fs(b),
                fs(a)
            );
        }
        // Negative control: the check sees another view's surface.
        let other = pt[0]
            .depth
            .iter()
            .zip(&tr[1].depth)
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (*x - *y).abs() / *x > 1e-4)
            .count();
        assert!(
            other > 100,
            "{name}: views 0 and 1 agree at all but {other} pixels"
        );
    }
    // Earth at 256² from its own camera: pixel (116, 20)'s ray leaves the shell and enters
    // it again at a fold of the boundary, with the pixel centre on the re-entry face's
    // silhouette edge (no boundary fragment there): the walk must continue across the edge
    // (before it did, this pixel showed the far side of the sphere).
    let mut scene = presets::scene("earth").unwrap();
    scene.desc.render.width = 256;
    scene.desc.render.height = 256;
    let view = FrameView::from_scene(&scene);
    let (pt, _) = render_with(&t, &scene, &[view], Decompose::Cpu, false);
    let (tr, _) = render_with(&t, &scene, &[view], Decompose::Cpu, true);
    let at = 20 * 256 + 116;
    assert!(
        (pt[0].depth[at] - tr[0].depth[at]).abs() <= 1e-5 * pt[0].depth[at],
        "fold pixel: projected tetrahedra {} vs traversal {}",
        pt[0].depth[at],
        tr[0].depth[at]
    );
    t.finish();
}

/// At 500² from each preset's own view, the traversal and the projected tetrahedra agree to
/// 1e-4 relative depth except at a handful of pixels (measured: head 1, earth 2, torus 1 of
/// ~10⁵). Each of those must be one of:
/// - the traversal no farther from the exact reference's root than the projected tetrahedra
///   (plus 1e-4 relative: the agreement bound above);
/// - a grazing contact: along the ray from the exact root to the traversal's hit, σ(h − D)
///   never falls below −1e-4 height units (64 points: the ray does not pass under the surface,
///   so the traversal skipped no crossing, only touches), and at the traversal's hit
///   |h − D| ≤ 1e-4 (it is on the surface). Whether a ray that only touches the surface at a
///   shared face (or at a silhouette) counts as a hit is decided by the last bits of two
///   tetrahedra's f32 maps there; 1e-4 is 100× those maps' rounding (~1e-6 of values ≤ 1)
///   and 10× below the entry tolerance, so both answers are hits by the renderer's own rule;
/// - a tie at a face: the exact root lies on the face where the ray enters its tetrahedron
///   (`ExactReference::pixel_hit_on_face`), so the entry rule decides it on σ(h − D) ≈ 0
///   there — the traversal from the previous tetrahedron's exit value, the projected
///   tetrahedra from the next one's own map, 1e-6 apart — and the traversal's hit is on the
///   surface (|h − D| ≤ 1e-4), found by its sampling rule after the face.
///
/// A walk that loses its way lands on another surface or skips a stretch below the surface,
/// and fails both.
#[test]
fn traversal_and_projected_tetrahedra_differ_only_where_the_ray_grazes_the_surface() {
    use tetradisp::reference::exact::ExactReference;
    let t = common::gpu();
    let size = 500u32;
    for name in ["crater", "head", "earth", "half-donut", "torus"] {
        let mut scene = presets::scene(name).unwrap();
        scene.desc.render.width = size;
        scene.desc.render.height = size;
        scene.desc.shell.mapping = tetradisp::shell::Mapping::Affine;
        let view = FrameView::from_scene(&scene);
        let (pt, _) = render_with(&t, &scene, &[view], Decompose::Cpu, false);
        let (tr, _) = render_with(&t, &scene, &[view], Decompose::Cpu, true);
        let shell = tetradisp::shell::Shell::for_scene(&scene, Some(view.entry_tolerance)).unwrap();
        let exact = ExactReference::new(&shell, scene.heights.as_ref().unwrap(), None);
        let (a, b) = (&pt[0].depth, &tr[0].depth);
        // The lowest σ(h − D) at 65 points of [z0, z1] on pixel (px, py)'s ray; a point
        // outside the shell counts as far below.
        let lowest_gap = |px: u32, py: u32, z0: f64, z1: f64| {
            (0..=64)
                .map(|k| {
                    let z = z0 + (z1 - z0) * k as f64 / 64.0;
                    exact
                        .gap_on_ray(&view, px, py, z)
                        .unwrap_or(f64::NEG_INFINITY)
                })
                .fold(f64::INFINITY, f64::min)
        };
        let mut differing = 0;
        for i in 0..a.len() {
            let (x, y) = (a[i] as f64, b[i] as f64);
            let agree = if x.is_finite() {
                y.is_finite() && (x - y).abs() <= 1e-4 * x
            } else {
                !y.is_finite()
            };
            if agree {
                continue;
            }
            differing += 1;
            let (px, py) = (i as u32 % size, i as u32 / size);
            let root_on_face = exact.pixel_hit_on_face(&view, px, py);
            let root = root_on_face.map(|(z, _)| z);
            let face_tie = root_on_face.is_some_and(|(_, on_face)| on_face);
            let no_worse = match (root, x.is_finite() && y.is_finite()) {
                (Some(r), true) => (y - r).abs() <= (x - r).abs() + 1e-4 * r,
                _ => false,
            };
            // The stretch from the exact root to the traversal's hit, or, where the traversal
            // misses, 1 % around the projected tetrahedra's hit (which must then be a touch,
            // the ray above the surface on both sides).
            let (z0, z1, hit) = if y.is_finite() {
                let from = root.unwrap_or(y);
                (from.min(y), from.max(y), y)
            } else {
                (x * 0.99, x * 1.01, x)
            };
            let lowest = lowest_gap(px, py, z0, z1);
            let at_hit = exact
                .gap_on_ray(&view, px, py, hit)
                .map_or(f64::INFINITY, f64::abs);
            let grazing = lowest >= -1e-4 && at_hit <= 1e-4;
            let tie = face_tie && at_hit <= 1e-4;
            eprintln!(
                "{name} ({px}, {py}): projected tetrahedra {x}, traversal {y}, exact {root:?} \
                 (on a face: {face_tie}); lowest σ(h − D) {lowest:.2e}, |h − D| at the hit \
                 {at_hit:.2e}"
            );
            assert!(
                no_worse || grazing || tie,
                "{name} ({px}, {py}): traversal {y} vs projected tetrahedra {x}, exact {root:?}: \
                 neither no worse, a grazing contact nor a tie at a face (lowest σ(h − D) {lowest:.2e}, \
                 |h − D| at the hit {at_hit:.2e})"
            );
        }
        let covered = a.iter().filter(|z| z.is_finite()).count();
        assert!(
            differing * 10_000 <= covered,
            "{name}: {differing} pixels differ"
        );
        // Negative control: a depth 1 % past a hit is not on the surface, and the stretch
        // to it passes below (the check does not pass a depth that is merely near).
        let i = (size / 2 * size + size / 2) as usize;
        if a[i].is_finite() {
            let (px, py) = (i as u32 % size, i as u32 / size);
            let z = a[i] as f64;
            let lowest = lowest_gap(px, py, z, z * 1.01);
            let at = exact
                .gap_on_ray(&view, px, py, z * 1.01)
                .map_or(f64::INFINITY, f64::abs);
            assert!(lowest < -1e-4 || at > 1e-4, "{name}: the control passes");
        }
    }
    t.finish();
}
