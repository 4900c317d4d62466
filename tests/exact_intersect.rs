//! The exact intersection (`--intersect exact`) against the exact CPU reference: the same
//! roots, solved in f32 on the GPU and in f64 on the CPU, on flat analytic planes, bumpy maps
//! (clamped and repeating, which exercise the cell pyramid's padding and wrapping) and two
//! presets, from steep and grazing views.
//!
//! Tolerance: p99 |Δdepth| ≤ 1e-4·s (the float-precision goal), argued as follows.
//! The GPU's inputs are the fragment's front and back points in texture space, interpolated
//! in f32 (relative ~1e-6 of coordinates ≤ 1, i.e. ≤ 1e-6·W ≈ 5e-4 texels here); the texels
//! are the reference's own f32 values; the quadratic per cell is solved in f32 (a few ulps
//! of values ≤ 1). A uv error δ shifts the surface height by |∇D|·δ ≤ 0.1 height units per
//! texel × 5e-4 texel = 5e-5 height units, i.e. 5e-5·s in world, and the depth by that over
//! the ray's slope through the relief, which the p99 keeps away from the tangent rays where
//! it diverges. Coverage: a pixel whose neighbours are all covered alike in the reference
//! is away from a silhouette; there the two must agree exactly (the roots are the same, so
//! only a tangent ray could flip, and it would sit on a silhouette).
//!
//! Negative control: the paper's sampled rule at N = 4 on the bumpy maps is off by more than
//! the bound, so the comparison can tell a different intersection from the exact one.

mod common;

use common::ExactComparison;
use tetradisp::render::FrameView;
use tetradisp::scene::heightmap::{HeightMap, Wrap};
use tetradisp::scene::{presets, Samples, Scene};

const SIZE: u32 = 128;
const STEEP: &str = "[camera]\neye = [0.3, 2.5, 0.4]\ntarget = [0.0, 0.0, 0.0]\n";
const OBLIQUE: &str = "[camera]\neye = [1.4, 1.5, 1.9]\ntarget = [0.0, 0.0, 0.0]\n";
const GRAZING: &str = "[camera]\neye = [2.6, 0.35, 0.9]\ntarget = [0.0, 0.1, 0.0]\n";

fn compare(t: &common::GpuTest, sc: &Scene, samples: Samples) -> ExactComparison {
    let mut view = FrameView::from_scene(sc);
    view.samples = samples;
    // A fixed N is the paper's rule here, with its one secant step (the negative control).
    view.secant_steps = 0;
    ExactComparison::new(sc, &view, common::render_depth(t, sc, &view))
}

const BOUND: f64 = 1e-4;

fn assert_exact(name: &str, o: &ExactComparison) {
    o.assert_within(&format!("exact_intersect/{name}"), BOUND);
}

#[test]
fn exact_mode_equals_the_exact_reference_on_planes() {
    let t = common::gpu();
    let ramp = HeightMap::from_fn(40, 24, Wrap::Clamp, |u, v| 0.1 + 0.6 * u + 0.2 * v);
    let constant = HeightMap::from_fn(8, 8, Wrap::Clamp, |_, _| 0.4);
    for (name, map) in [("ramp", ramp), ("constant", constant)] {
        for (cam_name, cam) in [("steep", STEEP), ("oblique", OBLIQUE), ("grazing", GRAZING)] {
            for s in [0.2, -0.2] {
                let sc = common::plane(map.clone(), s, cam, SIZE);
                let o = compare(&t, &sc, Samples::Exact);
                assert_exact(&format!("{name} s={s} {cam_name}"), &o);
            }
        }
    }
    t.finish();
}

#[test]
fn exact_mode_equals_the_exact_reference_on_bumpy_maps() {
    let t = common::gpu();
    // 37 × 29 clamped: padded cells; 64 × 32 repeating: wrapped pyramid levels; 48 × 20
    // repeating in u only (three levels of 2^k dividing 48 and 20: 1, 2, 4).
    for (map_name, map) in [
        ("clamp 37x29", common::bumpy(37, 29, Wrap::Clamp)),
        ("repeat 64x32", common::bumpy(64, 32, Wrap::Repeat)),
        ("repeat-u 48x20", common::bumpy(48, 20, Wrap::RepeatU)),
    ] {
        for (cam_name, cam) in [("steep", STEEP), ("oblique", OBLIQUE), ("grazing", GRAZING)] {
            let sc = common::plane(map.clone(), 0.25, cam, SIZE);
            let name = format!("{map_name} {cam_name}");
            assert_exact(&name, &compare(&t, &sc, Samples::Exact));
            if cam_name == "oblique" {
                let sampled = compare(&t, &sc, Samples::Fixed(4));
                eprintln!(
                    "{name}: N=4 p99 {:.2e}·s (negative control)",
                    sampled.p99_over_s
                );
                assert!(
                    sampled.p99_over_s > BOUND,
                    "{name}: N=4 within the exact bound: the comparison cannot tell them apart{}",
                    sampled.save(&format!("exact_intersect/{name} N=4"))
                );
            }
        }
    }
    t.finish();
}

#[test]
fn exact_mode_equals_the_exact_reference_on_presets() {
    let t = common::gpu();
    for name in ["crater", "head"] {
        let mut sc = presets::scene(name).unwrap();
        sc.desc.render.width = SIZE;
        sc.desc.render.height = SIZE;
        assert_exact(name, &compare(&t, &sc, Samples::Exact));
    }
    t.finish();
}
