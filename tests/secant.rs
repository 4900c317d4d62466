//! The secant steps (`--secant-steps K`, raycast.glsl `refine_bracket`): regula falsi inside
//! the bracket the samples found. They may move a hit's depth, never whether a pixel is hit;
//! the renderer follows the CPU's emulation of the refined rule to rounding; and against the
//! exact reference they shrink the depth error.

mod common;

use tetradisp::reference::exact::{ExactReference, SampledRule};
use tetradisp::reference::metrics::depth_error;
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::{FrameView, MethodId, RenderOptions, ShellRenderer};
use tetradisp::scene::{presets, Samples};
use tetradisp::shell::Shell;

const SIZE: u32 = 160;
/// Enough steps to move most depths by far more than rounding, few enough that each one
/// still counts (one sample per hit each).
const STEPS: u32 = 3;

/// Crater and half-donut with the paper's N = 4 (its sample spacing is the bound below),
/// through both ray casts that march (the projected tetrahedra and the traversal).
#[test]
fn secant_steps_move_depths_toward_the_surface_and_never_a_hit() {
    let t = common::gpu();
    for preset in ["crater", "half-donut"] {
        let mut scene = presets::scene(preset).unwrap();
        scene.desc.render.width = SIZE;
        scene.desc.render.height = SIZE;
        scene.desc.render.samples = Samples::Fixed(4);
        let plain = FrameView {
            secant_steps: 0,
            ..FrameView::from_scene(&scene)
        };
        let refined = FrameView {
            secant_steps: STEPS,
            ..plain
        };
        let shell = Shell::for_scene(&scene, Some(plain.entry_tolerance)).unwrap();
        let heights = scene.heights.as_ref().unwrap();
        let exact = ExactReference::new(&shell, heights, None);
        let truth = exact.render(&plain).depth;
        let bits = t.device.info.sub_texel_precision_bits;
        let rule = |v: &FrameView| {
            exact
                .render_sampled(v, SampledRule::for_view(v, bits))
                .depth
        };
        let (rule_plain, rule_refined) = (rule(&plain), rule(&refined));
        // The sample spacing in depth, as tests/pinholes.rs bounds it: a segment through a
        // tetrahedron is no longer than its longest edge, so N = 4 samples are at most a
        // third of that apart.
        let longest = common::longest_tetrahedron_edge(&shell);
        let spacing = longest / 3.0;
        for method in [MethodId::Tetra, MethodId::Traverse] {
            let mut fl = FrameLoop::new(&t.device, SIZE, SIZE).unwrap();
            let options = RenderOptions::for_device(&t.device).with_method(method);
            let mut r = ShellRenderer::for_scene(&t.device, &fl, &scene, options, false)
                .unwrap()
                .unwrap();
            let gpu_plain = fl.render_one(&mut r, &plain).unwrap().depth;
            let gpu_refined = fl.render_one(&mut r, &refined).unwrap().depth;
            let what = format!("{preset} {method:?}");
            // The bracket only shrinks, so a hit stays a hit and a miss a miss: the same
            // pixels are covered, bit for bit.
            let covered = |d: &[f32]| d.iter().map(|v| v.is_finite()).collect::<Vec<_>>();
            assert!(
                covered(&gpu_plain) == covered(&gpu_refined),
                "{what}: the secant steps changed which pixels are hit"
            );
            let moved = gpu_plain
                .iter()
                .zip(&gpu_refined)
                .filter(|(a, b)| a.is_finite() && a.to_bits() != b.to_bits())
                .count();
            let hits = gpu_plain.iter().filter(|d| d.is_finite()).count();
            // The renderer against the CPU's refined rule, and (the negative control: the
            // comparison tells the refined rule from the plain one) against the plain rule.
            // 1 % of the spacing: the bilinear weights' quantisation (2^-8 of a cell's
            // relief) moves a root by about that fraction of its bracket, and each secant
            // step's bracket lies inside the first (tests/pinholes.rs makes the same bound).
            let to_rule = depth_error(&rule_refined, &gpu_refined, SIZE).p99 / spacing;
            let to_plain_rule = depth_error(&rule_plain, &gpu_refined, SIZE).p99 / spacing;
            let e_plain = depth_error(&truth, &gpu_plain, SIZE);
            let e_refined = depth_error(&truth, &gpu_refined, SIZE);
            eprintln!(
                "{what}: {moved} of {hits} hits moved; p99 against the refined rule {to_rule:.2e} and the plain rule {to_plain_rule:.2e} of the spacing; against the exact reference p99 {:.3e} → {:.3e} (s = {})",
                e_plain.p99, e_refined.p99, scene.scale()
            );
            // Hits with no bracket keep their depth: entry hits, and tetrahedra over a flat
            // region, which meet an analytic plane with no sample (half-donut's flat floor:
            // 56 % of its hits moved, crater's 99 %, measured).
            assert!(
                moved * 4 > hits,
                "{what}: only {moved} of {hits} depths moved"
            );
            assert!(
                to_rule <= 0.01,
                "{what}: p99 against the refined rule {to_rule:.3e} of the spacing"
            );
            assert!(
                to_plain_rule > 0.01,
                "{what}: the refined depth is within rounding of the plain rule's too ({to_plain_rule:.3e}): the comparison cannot tell them apart"
            );
            // Where the plain rule brackets the exact crossing, the secant root's error is
            // the bracket's curvature term; Illinois steps shrink it superlinearly (order
            // ≈ 1.44 per step on a smooth piece). A bracket across a texel line has a kink
            // the steps converge on only linearly, and a ridge the samples step over is no
            // bracket at all: neither gets worse. Halving the p99 is a conservative claim
            // three steps must meet on both maps (measured: 11× on crater, where N = 4 steps
            // over ridges and the wrong crossings set the p99, 360× on half-donut).
            assert!(
                e_refined.p99 * 2.0 <= e_plain.p99,
                "{what}: p99 against the exact reference {:.3e} with {STEPS} secant steps, {:.3e} without",
                e_refined.p99,
                e_plain.p99
            );
        }
    }
    t.finish();
}
