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
