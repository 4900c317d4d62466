//! `--decompose gpu` against the CPU decomposition on lavapipe with validation: the same
//! depth, bit for bit, for the presets from an orbit of views and with the near plane cut
//! through the shell (the per-fragment near path), and the same number of triangles.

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
    let (w, h) = (views[0].width, views[0].height);
    let mut fl = FrameLoop::new(&t.device, w, h).unwrap();
    let mut options = TetraOptions::for_device(&t.device);
    options.decompose = decompose;
    let mut r = TetraRenderer::for_scene(&t.device, &fl, scene, options, false)
        .unwrap()
        .unwrap();
    let out = views
        .iter()
        .map(|v| fl.render_one(&mut r, v).unwrap())
        .collect();
    (out, r.counts.near)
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
        let mut scene = presets::scene(name).unwrap();
        scene.desc.render.width = 96;
        scene.desc.render.height = 96;
        let base = FrameView::from_scene(&scene);
        let mut views = orbit(&base, 3);
        // The near plane through the shell: most of the surface in front of it, the rest
        // drawn by the near path.
        let mut cut = base;
        let eye = glam::Vec3::from(base.camera.eye);
        let target = glam::Vec3::from(base.camera.target);
        cut.camera.near = (target - eye).length() * 0.97;
        views.push(cut);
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
