//! `--mode slab` (a flat base's shell as one affine cell) against the exact CPU reference,
//! which knows nothing of the cell: it intersects the shell's tetrahedra one by one.
//!
//! With the exact intersection the slab solves the same roots as the reference, so it is
//! held to the exact mode's bound, p99 |Δdepth| ≤ 1e-4·s (argued in tests/exact_intersect.rs:
//! f32 texture coordinates, texels and per-cell quadratics), and to the same coverage away
//! from silhouettes, from steep, oblique and grazing eyes, an eye beside the plane (rays in
//! through the side walls), an eye inside the box between the floor and the top of the
//! relief (the box's back-face path, entry at the near plane) and an eye below the plane
//! (the surface is two-sided), on clamped and repeating maps and with a negative scale
//! (the map turns the box inside out). Negative control: the paper's N = 4 misses the bound.
//!
//! With the default sampling rule (auto, one sample per texel), over orbit views of the
//! flat presets: no interior hole (a pixel the reference hits with all eight neighbours
//! that the slab leaves empty). The rule is the tetrahedral methods' rule on one long
//! segment instead of many short ones, so its samples sit elsewhere, and a ridge thinner
//! than a texel could fall between them; these maps have none, so a hole here is a crack in
//! the cell's faces or its entry. Negative control: N = 2 on the whole segment leaves holes.

mod common;

use common::ExactComparison;
use tetradisp::reference::exact::ExactReference;
use tetradisp::reference::metrics::interior_holes;
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::{FrameView, MethodId, RenderOptions, ShellRenderer};
use tetradisp::scene::heightmap::Wrap;
use tetradisp::scene::{presets, Samples, Scene, SceneDesc};
use tetradisp::shell::Shell;

const SIZE: u32 = 128;

fn slab_depth(t: &common::GpuTest, sc: &Scene, view: &FrameView) -> Vec<f32> {
    slab_depth_with(t, sc, view, true)
}

/// Pixels whose depths differ in any bit.
fn bits_differ(a: &[f32], b: &[f32]) -> usize {
    a.iter()
        .zip(b)
        .filter(|(x, y)| x.to_bits() != y.to_bits())
        .count()
}

/// `air_skip` false: the march from each entry, without the skip through the cell pyramid.
fn slab_depth_with(t: &common::GpuTest, sc: &Scene, view: &FrameView, air_skip: bool) -> Vec<f32> {
    let mut fl = FrameLoop::new(&t.device, view.width, view.height).unwrap();
    let options = RenderOptions {
        height_clip: air_skip,
        ..RenderOptions::for_device(&t.device).with_method(MethodId::Slab)
    };
    let mut r = ShellRenderer::for_scene(&t.device, &fl, sc, options, false)
        .unwrap()
        .unwrap();
    fl.render_one(&mut r, view).unwrap().depth
}

fn compare(t: &common::GpuTest, sc: &Scene, view: &FrameView) -> ExactComparison {
    ExactComparison::new(sc, view, slab_depth(t, sc, view))
}

/// tests/exact_intersect.rs's bound for the exact intersection.
const BOUND: f64 = 1e-4;

fn assert_exact(name: &str, o: &ExactComparison) {
    o.assert_within(&format!("slab/{name}"), BOUND);
}

#[test]
fn the_exact_slab_is_the_exact_reference() {
    let t = common::gpu();
    let eyes: [(&str, [f32; 3], [f32; 3]); 6] = [
        ("steep", [0.3, 2.5, 0.4], [0.0, 0.0, 0.0]),
        ("oblique", [1.4, 1.5, 1.9], [0.0, 0.0, 0.0]),
        ("grazing", [2.6, 0.35, 0.9], [0.0, 0.1, 0.0]),
        // Level with the relief, beyond the plane's edge: in through the side walls.
        ("beside", [0.2, 0.1, 2.4], [0.0, 0.05, 0.0]),
        // Inside the box, above the relief's lowest texel (0.2 of s = 0.25): the back faces.
        ("inside", [0.85, 0.07, 0.9], [0.0, 0.06, 0.0]),
        ("below", [0.5, -1.5, 1.2], [0.0, 0.0, 0.0]),
    ];
    for (map_name, map) in [
        ("clamp 37x29", common::bumpy(37, 29, Wrap::Clamp)),
        ("repeat 64x32", common::bumpy(64, 32, Wrap::Repeat)),
    ] {
        for (eye_name, eye, target) in eyes {
            for s in [0.25f32, -0.25] {
                // A negative scale puts the relief below the plane: mirror the eye's height.
                let flip = |p: [f32; 3]| [p[0], p[1] * s.signum(), p[2]];
                let camera = format!(
                    "[camera]\neye = {:?}\ntarget = {:?}\n",
                    flip(eye),
                    flip(target)
                );
                let sc = common::plane(map.clone(), s, &camera, SIZE);
                let mut view = FrameView::from_scene(&sc);
                view.samples = Samples::Exact;
                if eye_name == "inside" || eye_name == "beside" {
                    // These rays run inside the solid (from the eye, or in through a side
                    // wall below the surface), where the reference's tetrahedra take a face
                    // that a ray crosses within the entry tolerance below the surface for a
                    // hit there (the tetrahedral rule, against pinholes at shared faces);
                    // the cell has no inner faces (seen: 1.9e-3·s, along the faces' lines).
                    // Without the tolerance both solve the surface alone.
                    view.entry_tolerance = 0.0;
                }
                let name = format!("{map_name} s={s} {eye_name}");
                assert_exact(&name, &compare(&t, &sc, &view));
                if eye_name == "oblique" && s > 0.0 {
                    view.samples = Samples::Fixed(4);
                    view.secant_steps = 0;
                    let sampled = compare(&t, &sc, &view);
                    eprintln!(
                        "{name}: N=4 p99 {:.2e}·s (negative control)",
                        sampled.p99_over_s
                    );
                    assert!(
                        sampled.p99_over_s > BOUND,
                        "{name}: N=4 within the exact bound: the comparison cannot tell them apart"
                    );
                }
            }
        }
    }
    for name in ["crater", "half-donut"] {
        let mut sc = presets::scene(name).unwrap();
        sc.desc.render.width = SIZE;
        sc.desc.render.height = SIZE;
        let mut view = FrameView::from_scene(&sc);
        view.samples = Samples::Exact;
        assert_exact(name, &compare(&t, &sc, &view));
    }
    t.finish();
}

/// The air skip (glsl/slab.frag: the stretch above the relief walked through the cell
/// pyramid's nodes instead of sampled) skips samples, not hits: on a clamped and a repeating
/// bumpy map, both signs of s and the six eyes of the exact test (outside, grazing, beside,
/// inside and below the box), the default `auto` and `auto` at 4-texel steps (nodes 32 cells
/// across) give the same depth bit for bit with the skip as without. tests/skipping.rs
/// counts the samples it saves and narrows the ranges as its negative control.
#[test]
fn the_air_skip_skips_samples_not_hits() {
    let t = common::gpu();
    let eyes: [[f32; 3]; 6] = [
        [0.3, 2.5, 0.4],
        [1.4, 1.5, 1.9],
        [2.6, 0.35, 0.9],
        [0.2, 0.1, 2.4],
        [0.85, 0.07, 0.9],
        [0.5, -1.5, 1.2],
    ];
    for (map_name, map) in [
        ("clamp 37x29", common::bumpy(37, 29, Wrap::Clamp)),
        ("repeat 64x32", common::bumpy(64, 32, Wrap::Repeat)),
    ] {
        for eye in eyes {
            for s in [0.25f32, -0.25] {
                let flip = |p: [f32; 3]| [p[0], p[1] * s.signum(), p[2]];
                let camera = format!(
                    "[camera]\neye = {:?}\ntarget = {:?}\n",
                    flip(eye),
                    flip([0.0, 0.05, 0.0])
                );
                let sc = common::plane(map.clone(), s, &camera, SIZE);
                for max_step in [1.0, 4.0] {
                    let view = FrameView {
                        samples: Samples::Auto,
                        max_step,
                        ..FrameView::from_scene(&sc)
                    };
                    let skipped = slab_depth_with(&t, &sc, &view, true);
                    let marched = slab_depth_with(&t, &sc, &view, false);
                    let differing = bits_differ(&skipped, &marched);
                    let hits = skipped.iter().filter(|d| d.is_finite()).count();
                    let name = format!("{map_name} s={s} eye {eye:?} auto/{max_step}");
                    eprintln!("{name}: {differing} of {hits} hit pixels differ");
                    assert!(hits > 0, "{name}: nothing drawn to compare");
                    assert_eq!(differing, 0, "{name}: the air skip changed the depth");
                }
            }
        }
    }
    t.finish();
}

/// 20 views: 5 azimuths × 4 elevations (3° is grazing) at the preset's eye distance.
fn orbit(view: &FrameView) -> Vec<FrameView> {
    common::orbit(view, &[3.0, 12.0, 35.0, 70.0], 5, 0.4)
}

#[test]
fn the_sampled_slab_leaves_no_interior_hole() {
    let t = common::gpu();
    for name in ["crater", "half-donut"] {
        let mut sc = presets::scene(name).unwrap();
        sc.desc.render.width = 160;
        sc.desc.render.height = 160;
        let base = FrameView::from_scene(&sc);
        let shell = Shell::for_scene(&sc, Some(base.entry_tolerance)).unwrap();
        let reference = ExactReference::new(&shell, sc.heights.as_ref().unwrap(), None);
        let (mut holes, mut control_holes) = (0, 0);
        for (k, view) in orbit(&base).iter().enumerate() {
            let exact = reference.render(view).depth;
            let gpu = slab_depth(&t, &sc, view);
            let h = interior_holes(&exact, &gpu, view.width).len();
            if h > 0 {
                common::save_depth_failure(
                    &format!("slab/holes {name} {k}"),
                    160,
                    160,
                    &gpu,
                    &exact,
                );
            }
            holes += h;
            let mut coarse = *view;
            coarse.samples = Samples::Fixed(2);
            control_holes +=
                interior_holes(&exact, &slab_depth(&t, &sc, &coarse), view.width).len();
        }
        eprintln!("{name}: {holes} interior holes over 20 views; N = 2: {control_holes}");
        assert_eq!(holes, 0, "{name}: the default rule leaves interior holes");
        assert!(
            control_holes > 0,
            "{name}: N = 2 leaves none: the count cannot see holes"
        );
    }
    t.finish();
}

/// The stress suite's flat cases (camera on the surface, inside the shell, below the
/// terrain, a near plane through the shell, the f32-floor and thick shells, a negative and
/// a zero scale, sub-pixel and huge triangles) drawn by the slab with the exact rule (its
/// own undersampling aside): no NaN, no negative depth, no interior hole against the exact
/// reference, validation silent (`finish`); and with the default `auto` rule, the same
/// depth bit for bit with the air skip as without (glsl/slab.frag: it skips samples, not
/// hits), no NaN, no negative depth. Control: the suite has such cases to draw.
#[test]
fn the_slab_survives_the_stress_suites_flat_cases() {
    use tetradisp::diagnose::stress::{cases, Expect};
    let t = common::gpu();
    let mut drawn = Vec::new();
    for case in cases() {
        if !matches!(case.expect, Expect::Renders | Expect::RendersMaybeEmpty) {
            continue;
        }
        // The suite's size placeholder: 96² as a quick `stress` run draws.
        let Ok(sc) = SceneDesc::from_toml(&case.toml.replace("{SIZE}", "96"), "stress")
            .map_err(|e| e.to_string())
            .and_then(|d| {
                d.build("stress", std::path::Path::new("."))
                    .map_err(|e| e.to_string())
            })
        else {
            continue;
        };
        if sc.heights.is_none() || (MethodId::Slab.info().applies)(&sc).is_err() {
            continue;
        }
        let mut view = FrameView::from_scene(&sc);
        view.samples = Samples::Exact;
        let shell = Shell::for_scene(&sc, Some(view.entry_tolerance)).unwrap();
        let exact = ExactReference::new(&shell, sc.heights.as_ref().unwrap(), None).render(&view);
        let gpu = slab_depth(&t, &sc, &view);
        let nan = gpu.iter().filter(|d| d.is_nan()).count();
        let negative = gpu.iter().filter(|d| **d < 0.0).count();
        let holes = interior_holes(&exact.depth, &gpu, view.width).len();
        eprintln!(
            "{}: {nan} NaN, {negative} negative, {holes} interior holes",
            case.name
        );
        assert_eq!((nan, negative, holes), (0, 0, 0), "{}", case.name);
        // The default adaptive rule (the skip runs under `auto` only).
        let sampled = FrameView {
            samples: Samples::Auto,
            ..FrameView::from_scene(&sc)
        };
        let skipped = slab_depth_with(&t, &sc, &sampled, true);
        let marched = slab_depth_with(&t, &sc, &sampled, false);
        let bad = skipped.iter().filter(|d| d.is_nan() || **d < 0.0).count();
        let differing = bits_differ(&skipped, &marched);
        eprintln!(
            "{} (auto): {bad} NaN or negative; {differing} pixels differ with the air skip",
            case.name
        );
        assert_eq!((bad, differing), (0, 0), "{} auto", case.name);
        drawn.push(case.name);
    }
    assert!(drawn.len() >= 8, "only {drawn:?}");
    t.finish();
}
