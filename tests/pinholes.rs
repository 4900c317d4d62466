//! No leaks: every preset at 500² from 50 orbit views (grazing ones included) against the
//! exact reference. A leak is an interior pixel (the exact reference hits it and its eight
//! neighbours) that the renderer leaves background although its own sampling rule, applied
//! exactly along the pixel's ray and along the rays ±1/256 px around it, must hit it
//! (`ExactReference::must_hit_jittered`: 1/256 px is twice the rasteriser's vertex snapping
//! error with 8 sub-pixel bits, the precision Vulkan's lavapipe uses; a crossing only a
//! sliver of a tetrahedron holds within that distance of a projected edge may go to the
//! neighbouring tetrahedron). Pixels the rule itself misses are undersampling (a ridge
//! thinner than the sample spacing), which only more or adaptive samples fix; they are
//! counted and reported, not failed. The depth, where both hit: within the renderer's own
//! rule to 1 % of a sample interval, and within the sample spacing of the exact reference in
//! every view where the rule finds the exact crossing (all but the grazing views of a rough
//! relief, which undersample). With a bound lowered below the surface the test must see
//! leaks (the negative control).

mod common;

use tetradisp::reference::exact::{ExactReference, SampledRule};
use tetradisp::reference::metrics::{depth_error, interior_holes};
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::FrameView;
use tetradisp::render::{MethodId, RenderOptions, ShellRenderer};
use tetradisp::scene::{presets, Samples, Scene};
use tetradisp::shell::Shell;

const SIZE: u32 = 500;

/// The hole-free methods: the projected tetrahedra (the paper's) and the traversal, which
/// samples the same segments per tetrahedron, so the same rule and bounds apply to both.
const METHODS: [MethodId; 2] = [MethodId::Tetra, MethodId::Traverse];

/// 50 views: 10 azimuths × 5 elevations above the plane through the target (2° and 6° are
/// grazing), at the preset's own eye distance.
fn orbit(view: &FrameView) -> Vec<FrameView> {
    common::orbit(view, &[2.0, 6.0, 20.0, 40.0, 65.0], 10, 0.3)
}

struct Counts {
    leaks: usize,
    undersampled: usize,
    interior_holes: usize,
    checked_depth: usize,
    /// Worst p99 |Δdepth| over the views against the exact reference and against the
    /// renderer's own rule, as fractions of the sample-spacing bound. Against the exact
    /// reference over the views where the sampled rule finds the exact crossing (within the
    /// bound) at all but 0.5 % of the pixels both hit, and separately over the others (the
    /// rule undersamples there: grazing views of a rough relief).
    worst_p99_exact: f64,
    worst_p99_exact_undersampled: f64,
    same_crossing_views: usize,
    worst_p99_rule: f64,
    worst_coverage_rule_pct: f64,
    /// The view of the worst p99 against the exact reference, and the first view with a
    /// leak, for the failure images.
    worst_exact: Option<ViewImages>,
    first_leak: Option<ViewImages>,
}

/// One view's rendered and exact depth.
struct ViewImages {
    view: usize,
    rendered: Vec<f32>,
    exact: Vec<f32>,
}

impl ViewImages {
    /// Writes the images under target/ (`common::save_depth_failure`); the paths, in words.
    fn save(&self, what: &str) -> String {
        format!(
            " (view {}): {}",
            self.view,
            common::save_depth_failure(
                &format!("pinholes/{what}_view{}", self.view),
                SIZE,
                SIZE,
                &self.rendered,
                &self.exact,
            )
        )
    }
}

/// Renders `views` with `shell` on the GPU and counts leaks against the references of
/// `truth` (the correct shell of the same scene).
fn count(
    t: &common::GpuTest,
    scene: &Scene,
    shell: Shell,
    truth: &Shell,
    views: &[FrameView],
    method: MethodId,
) -> Counts {
    let heights = scene.heights.as_ref().unwrap();
    let mut fl = FrameLoop::new(&t.device, SIZE, SIZE).unwrap();
    let first = FrameView::from_scene(scene);
    let samples = match first.samples {
        Samples::Fixed(n) => n,
        Samples::Auto | Samples::Exact => panic!("the pinhole test uses the presets' fixed N"),
    };
    let mut r = ShellRenderer::new(
        &t.device,
        &fl,
        shell,
        heights,
        scene.texture.as_ref(),
        &first,
        RenderOptions::for_device(&t.device).with_method(method),
    )
    .unwrap();
    let outs = fl.render_many(&mut r, views).unwrap();
    let exact = ExactReference::new(truth, heights, None);
    let rule = SampledRule::for_view(&first, t.device.info.sub_texel_precision_bits);
    // The depth bound: where the renderer and the exact reference find the same crossing,
    // the secant root lies in the bracketing sample interval, whose depth extent is at most
    // the longest tetrahedron edge over N − 1.
    let longest = common::longest_tetrahedron_edge(truth);
    let bound = longest / (samples.max(2) - 1) as f64;
    let mut c = Counts {
        leaks: 0,
        undersampled: 0,
        interior_holes: 0,
        checked_depth: 0,
        worst_p99_exact: 0.0,
        worst_p99_exact_undersampled: 0.0,
        same_crossing_views: 0,
        worst_p99_rule: 0.0,
        worst_coverage_rule_pct: 0.0,
        worst_exact: None,
        first_leak: None,
    };
    for (k, (v, out)) in views.iter().zip(&outs).enumerate() {
        assert!(out.depth.iter().all(|d| !d.is_nan()), "NaN depth");
        let reference = exact.render(v);
        let holes = interior_holes(&reference.depth, &out.depth, SIZE);
        c.interior_holes += holes.len();
        let leaks_before = c.leaks;
        for (x, y) in holes {
            if exact.must_hit_jittered(v, x, y, rule, 1.0 / 256.0) {
                c.leaks += 1;
            } else {
                c.undersampled += 1;
            }
        }
        let images = || ViewImages {
            view: k,
            rendered: out.depth.clone(),
            exact: reference.depth.clone(),
        };
        if c.leaks > leaks_before && c.first_leak.is_none() {
            c.first_leak = Some(images());
        }
        let e = depth_error(&reference.depth, &out.depth, SIZE);
        let rule_depth = exact.render_sampled(v, rule).depth;
        let er = depth_error(&rule_depth, &out.depth, SIZE);
        // Where the rule itself (the CPU's sampled reference) finds another crossing than the
        // exact one: farther from it than the bound.
        let (mut both, mut other) = (0usize, 0usize);
        for (a, b) in reference.depth.iter().zip(&rule_depth) {
            if a.is_finite() && b.is_finite() {
                both += 1;
                other += ((a - b).abs() as f64 > bound) as usize;
            }
        }
        if e.hit_both > 0 {
            c.checked_depth += 1;
            if other * 200 < both {
                c.same_crossing_views += 1;
                if c.worst_exact.is_none() || e.p99 / bound > c.worst_p99_exact {
                    c.worst_exact = Some(images());
                }
                c.worst_p99_exact = c.worst_p99_exact.max(e.p99 / bound);
            } else {
                c.worst_p99_exact_undersampled = c.worst_p99_exact_undersampled.max(e.p99 / bound);
            }
            c.worst_p99_rule = c.worst_p99_rule.max(er.p99 / bound);
            c.worst_coverage_rule_pct = c.worst_coverage_rule_pct.max(er.coverage_mismatch_pct);
        }
    }
    c
}

#[test]
fn presets_have_no_leaks_from_fifty_views() {
    let t = common::gpu();
    for (method, name) in METHODS
        .iter()
        .flat_map(|&m| ["half-donut", "crater", "head", "earth"].map(|n| (m, n)))
    {
        let mut scene = presets::scene(name).unwrap();
        scene.desc.render.width = SIZE;
        scene.desc.render.height = SIZE;
        // The paper's fixed N: the depth bounds below are its sample spacing (the presets'
        // default is auto, whose spacing differs per segment).
        scene.desc.render.samples = Samples::Fixed(4);
        let view = FrameView::from_scene(&scene);
        let views = orbit(&view);
        let truth = Shell::for_scene(&scene, Some(view.entry_tolerance)).unwrap();
        let shell = Shell::for_scene(&scene, Some(view.entry_tolerance)).unwrap();
        let c = count(&t, &scene, shell, &truth, &views, method);
        let name = format!("{name} ({method:?})");
        eprintln!(
            "{name}: {} views, interior holes {} = leaks {} + undersampled {}; worst p99 |Δdepth| / sample-spacing bound: {:.3} against the exact reference ({} views where the rule finds the exact crossing; {:.3} in the {} others), {:.2e} against the rule (coverage {:.3} %)",
            views.len(), c.interior_holes, c.leaks, c.undersampled, c.worst_p99_exact, c.same_crossing_views, c.worst_p99_exact_undersampled, views.len() - c.same_crossing_views, c.worst_p99_rule, c.worst_coverage_rule_pct
        );
        assert_eq!(
            c.leaks,
            0,
            "{name}: {} leaks{}",
            c.leaks,
            c.first_leak
                .as_ref()
                .map_or(String::new(), |v| v.save(&format!("{name}_first_leak")))
        );
        assert!(
            c.checked_depth >= 45,
            "{name}: only {} views see the surface",
            c.checked_depth
        );
        // Against the exact reference the bound is the sample spacing itself (1.0 here, as
        // the depths are over `bound`): where the renderer and the reference find the same
        // crossing, the renderer's secant root and the exact root lie in the same bracketing
        // sample interval, whose depth extent is at most the longest tetrahedron edge over
        // N − 1 (a segment through a tetrahedron is no longer than its longest edge, and its
        // depth extent no longer than the segment). The other errors are far smaller: f32
        // depth (~1e-7 of the depth, orders of magnitude below the bound on these presets),
        // the bilinear weights' quantisation (≤ 0.01 of the interval, the rule check below)
        // and the entry tolerance (1e-3 height units, i.e. 1e-3·s of height, which a ray at
        // angle θ to the surface turns into 1e-3·s/sin θ of depth: about 0.03·s at the
        // orbit's lowest 2°, 0.02 (earth) to 0.11 (head) of the bound; smaller angles occur
        // only at silhouettes). A pixel where the sampled rule finds another crossing than
        // the exact one (a ridge thinner than the spacing) is off by more, and the 99th
        // percentile leaves those out only while they are few: so the bound is asserted over
        // the views where the rule (the CPU's, which the renderer follows to 1 % of the
        // interval: the check below) finds another crossing at under 0.5 % of the pixels
        // both hit, which leaves the renderer's own deviations the other 0.5 %. On crater's
        // 2° and 6° views the rule misses crossings at 1.6–7 % of the hits (measured, p99 up
        // to 13× the bound, the renderer's the same as the rule's), which only more or
        // adaptive samples fix; the other presets and elevations stay under 0.5 % (measured:
        // crater 28 of 50 views, the others all 50). At least half the views must qualify,
        // so the assertion cannot pass by excluding them.
        assert!(
            c.same_crossing_views * 2 >= views.len(),
            "{name}: the rule finds the exact crossing in only {} of {} views",
            c.same_crossing_views,
            views.len()
        );
        assert!(
            c.worst_p99_exact <= 1.0,
            "{name}: depth p99 against the exact reference {:.3}× the sample-spacing bound{}",
            c.worst_p99_exact,
            c.worst_exact.as_ref().map_or(String::new(), |v| v
                .save(&format!("{name}_worst_p99_exact")))
        );
        // Against its own rule the renderer differs by rounding: the bilinear weights'
        // quantisation (2^-8 of a cell's relief) moves a secant root by about that fraction of
        // its sample interval; 1 % of the interval (the bound) covers it 2.5 times, and
        // coverage may differ only where a sample sits within that rounding of the surface.
        assert!(
            c.worst_p99_rule <= 0.01,
            "{name}: depth p99 against the rule {}",
            c.worst_p99_rule
        );
        assert!(
            c.worst_coverage_rule_pct <= 0.01,
            "{name}: coverage against the rule {} %",
            c.worst_coverage_rule_pct
        );
    }
    t.finish();
}

/// The negative control: crater with the top bound of the vertex under its highest point
/// lowered by half its thickness: the surface pokes out of the shell there, rays enter it
/// below the surface, and the renderer (whose shell it is) leaves pixels that the correct
/// shell's rule must hit.
#[test]
fn a_lowered_bound_is_caught() {
    let t = common::gpu();
    let mut scene = presets::scene("crater").unwrap();
    scene.desc.render.width = SIZE;
    scene.desc.render.height = SIZE;
    // The paper's fixed N: the depth bounds below are its sample spacing (the presets'
    // default is auto, whose spacing differs per segment).
    scene.desc.render.samples = Samples::Fixed(4);
    let view = FrameView::from_scene(&scene);
    let truth = Shell::for_scene(&scene, Some(view.entry_tolerance)).unwrap();
    // One broken shell per method (Shell is not Clone).
    let broken_shell = || {
        let mut broken = Shell::for_scene(&scene, None).unwrap();
        let n = broken.base_vertex_count();
        let i = (0..n)
            .max_by(|&a, &b| broken.bounds[a].1.total_cmp(&broken.bounds[b].1))
            .unwrap();
        let (lo, hi) = broken.bounds[i];
        let lowered = lo + 0.5 * (hi - lo);
        let base = scene.mesh.positions[i];
        let normal = scene.mesh.normals[i];
        // Every top vertex of that base vertex's welded position (seam duplicates alike).
        for k in 0..n {
            if scene.mesh.weld[k] == scene.mesh.weld[i] {
                let top = &mut broken.vertices[n + k];
                top.tex.z = lowered;
                top.position = base + normal * (broken.geometric_scale * lowered);
            }
        }
        broken
    };
    let views: Vec<FrameView> = orbit(&view).into_iter().step_by(5).collect();
    for method in METHODS {
        let c = count(&t, &scene, broken_shell(), &truth, &views, method);
        eprintln!(
            "lowered bound ({method:?}): {} leaks over {} views",
            c.leaks,
            views.len()
        );
        assert!(
            c.leaks > 0,
            "{method:?}: a surface poking out of its shell went unnoticed"
        );
    }
    t.finish();
}
