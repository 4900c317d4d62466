//! The paper's future work on lavapipe with validation: `--mode tetra-gpu` against the CPU
//! decomposition (the same depth, bit for bit, for the presets from an orbit of views and
//! with the near plane cut through the shell, and the same number of triangles), and
//! `--mode traverse` against the projected tetrahedra (the same surface to float precision).
//! Every negative control compares the same view as the comparison it controls, and none can
//! be skipped: a missing device feature or statistic fails with its name.

mod common;

use tetradisp::bench::sweep::orbit;
use tetradisp::pt::DecomposeCounts;
use tetradisp::render::frame_loop::{FrameLoop, RenderOutput};
use tetradisp::render::FrameView;
use tetradisp::render::{MethodId, RenderOptions, ShellRenderer};
use tetradisp::scene::{presets, Samples};
use tetradisp::shell::Shell;

/// One output per view, and the near-path tetrahedra of the last (CPU path only).
fn render(
    t: &common::GpuTest,
    scene: &tetradisp::scene::Scene,
    views: &[FrameView],
    method: MethodId,
) -> (Vec<RenderOutput>, usize) {
    let out = render_counted(t, scene, views, method);
    let near = out.last().map_or(0, |(_, c)| c.near);
    (out.into_iter().map(|(o, _)| o).collect(), near)
}

fn render_with(
    t: &common::GpuTest,
    scene: &tetradisp::scene::Scene,
    views: &[FrameView],
    method: MethodId,
) -> (Vec<RenderOutput>, usize) {
    render(t, scene, views, method)
}

/// One output per view with what the CPU decomposed for it (zero counts on the GPU path).
fn render_counted(
    t: &common::GpuTest,
    scene: &tetradisp::scene::Scene,
    views: &[FrameView],
    method: MethodId,
) -> Vec<(RenderOutput, DecomposeCounts)> {
    let (w, h) = (views[0].width, views[0].height);
    let mut fl = FrameLoop::new(&t.device, w, h).unwrap();
    let mut options = RenderOptions::for_device(&t.device);
    options.method = method;
    let mut r = ShellRenderer::for_scene(&t.device, &fl, scene, options, false)
        .unwrap()
        .unwrap();
    views
        .iter()
        .map(|v| {
            let out = fl.render_one(&mut r, v).unwrap();
            (out, r.counts())
        })
        .collect()
}

/// The renderer's shell of `scene` (empty tetrahedra dropped, as `for_scene` does) with a
/// second copy of one tetrahedron that `view` draws through the projected tetrahedra: the
/// largest in projection of those wholly inside the image and beyond the near plane.
/// A decomposition of the same view with that tetrahedron's triangles twice (the depth is the
/// same: the copy has the same hits).
fn with_a_doubled_tetrahedron(scene: &tetradisp::scene::Scene, view: &FrameView) -> Shell {
    let mut shell = Shell::for_scene(scene, Some(view.entry_tolerance)).unwrap();
    let vp = view.view_proj();
    let (w, h) = (view.width as f32, view.height as f32);
    let projected_area = |t: &[u32; 4]| {
        let mut p = [glam::Vec2::ZERO; 4];
        for (k, &i) in t.iter().enumerate() {
            let c = vp * shell.vertices[i as usize].position.extend(1.0);
            // In front of the near plane by 1 % (not straddling it: the near path draws those).
            if c.w <= 1.01 * view.camera.near {
                return 0.0;
            }
            p[k] = glam::Vec2::new((c.x / c.w + 1.0) * 0.5 * w, (c.y / c.w + 1.0) * 0.5 * h);
            if p[k].x < 1.0 || p[k].y < 1.0 || p[k].x > w - 1.0 || p[k].y > h - 1.0 {
                return 0.0;
            }
        }
        [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)]
            .iter()
            .map(|&(a, b, c)| 0.5 * (p[b] - p[a]).perp_dot(p[c] - p[a]).abs())
            .fold(0.0f32, f32::max)
    };
    let (i, area) = shell
        .tetrahedra
        .iter()
        .enumerate()
        .map(|(i, t)| (i, projected_area(t)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert!(area >= 1.0, "no tetrahedron of {} px² wholly in view", area);
    // Every per-tetrahedron table gets the copy's row.
    let n = shell.tetrahedra.len();
    for (len, what) in [
        (shell.flat.len(), "flat"),
        (shell.prism_of.len(), "prism_of"),
        (shell.tet_id.len(), "tet_id"),
    ] {
        assert_eq!(len, n, "Shell::{what} is not one row per tetrahedron");
    }
    shell.tetrahedra.push(shell.tetrahedra[i]);
    shell.flat.push(shell.flat[i]);
    shell.prism_of.push(shell.prism_of[i]);
    shell.tet_id.push(shell.tet_id[i]);
    shell
}

/// Preset `name` at 96²: three orbit views, and its own view with the near plane through the
/// shell (most of the surface in front of it, the rest drawn by the near path).
fn preset_views(name: &str) -> (tetradisp::scene::Scene, Vec<FrameView>) {
    let mut scene = presets::scene(name).unwrap();
    scene.desc.render.width = 96;
    scene.desc.render.height = 96;
    // The paper's fixed N, not the presets' default (auto): the negative controls below add
    // one sample to move the secant roots.
    scene.desc.render.samples = Samples::Fixed(4);
    let base = FrameView::from_scene(&scene);
    let mut views = orbit(&base, 3);
    let mut cut = base;
    let eye = glam::Vec3::from(base.camera.eye);
    let target = glam::Vec3::from(base.camera.target);
    cut.camera.near = (target - eye).length() * 0.97;
    views.push(cut);
    (scene, views)
}

/// The same views (camera, near plane, size) with one more ray sample per fragment: the same
/// decomposition, the surface sampled at other points (other secant roots), for the negative
/// controls of the comparisons below.
fn one_more_sample(views: &[FrameView]) -> Vec<FrameView> {
    views
        .iter()
        .map(|v| {
            let Samples::Fixed(n) = v.samples else {
                panic!("the presets sample a fixed N, not {:?}", v.samples);
            };
            FrameView {
                samples: Samples::Fixed(n + 1),
                ..*v
            }
        })
        .collect()
}

fn differing(a: &[f32], b: &[f32]) -> usize {
    a.iter()
        .zip(b)
        .filter(|(x, y)| x.to_bits() != y.to_bits())
        .count()
}

/// A missing device feature fails the test with its name; it never passes by skipping.
fn require_float64(t: &common::GpuTest) {
    assert!(
        t.device.features.shader_float64,
        "{} lacks shaderFloat64, which --mode tetra-gpu needs (it evaluates the CPU's f64 \
         predicate): the GPU decomposition cannot be checked on this device",
        t.device.info.name
    );
}

/// The compute shader repeats the CPU's operations in the same order (f64 where it uses
/// f64, `precise` against fused multiply-adds), so the triangles are identical and only
/// their order differs; the depth buffer keeps the nearest hit whatever the order, so the
/// depth must be identical bit for bit, and the draw pass must assemble as many triangles:
/// the CPU's own count of the view (its triangles and 4 per near-plane tetrahedron, whose
/// faces the near path draws), from pipeline statistics, which must be there. A device
/// without shaderFloat64 fails. Negative controls, each in the same view as the comparison it
/// controls: the GPU path with one more ray sample (the same triangles, other roots) differs
/// in depth and not in its count, and with one tetrahedron of the view doubled (a different
/// decomposition) in its count.
#[test]
fn gpu_decomposition_draws_the_cpu_decomposition() {
    let t = common::gpu();
    require_float64(&t);
    for name in ["crater", "head", "earth", "half-donut"] {
        let (scene, views) = preset_views(name);
        let counted_cpu = render_counted(&t, &scene, &views, MethodId::Tetra);
        let near = counted_cpu.last().map_or(0, |(_, c)| c.near);
        assert!(
            near > 0,
            "{name}: the cut view has no near-plane tetrahedra"
        );
        let (gpu, _) = render(&t, &scene, &views, MethodId::TetraGpu);
        let (resampled, _) = render(&t, &scene, &one_more_sample(&views), MethodId::TetraGpu);
        let prims = |o: &RenderOutput| {
            o.report
                .pass_stats("draw")
                .map(|s| s.input_assembly_primitives)
        };
        for (k, ((c, decomposed), g)) in counted_cpu.iter().zip(&gpu).enumerate() {
            let saved = |what: &str, other: &RenderOutput| {
                common::save_depth_failure(
                    &format!("gpu_decomposition_draws_the_cpu_decomposition/{name}_view{k}_{what}"),
                    96,
                    96,
                    &other.depth,
                    &c.depth,
                )
            };
            let n = differing(&c.depth, &g.depth);
            assert_eq!(
                n,
                0,
                "{name} view {k}: {n} pixels differ{}",
                saved("gpu", g)
            );
            let hits = c.depth.iter().filter(|d| d.is_finite()).count();
            assert!(hits > 500, "{name} view {k}: only {hits} pixels hit");
            let counted = prims(c);
            assert!(
                counted.is_some_and(|p| p > 0),
                "{name} view {k}: the draw pass has no triangle count ({counted:?}): without \
                 pipeline statistics the counts cannot be compared"
            );
            assert_eq!(
                counted,
                Some((decomposed.triangles + 4 * decomposed.near) as u64),
                "{name} view {k}: the statistic is not the CPU decomposition's count ({decomposed:?})"
            );
            assert_eq!(counted, prims(g), "{name} view {k}: triangle counts differ");
            // Negative controls, this view.
            let n = differing(&c.depth, &resampled[k].depth);
            assert!(
                n >= 10,
                "{name} view {k}: one more sample changes only {n} pixels: the depth \
                 comparison cannot see a different image{}",
                saved("one_more_sample", &resampled[k])
            );
            assert_eq!(
                prims(&resampled[k]),
                counted,
                "{name} view {k}: one more sample changed the triangles"
            );
            let view = views[k];
            let mut fl = FrameLoop::new(&t.device, view.width, view.height).unwrap();
            let options = RenderOptions::for_device(&t.device).with_method(MethodId::TetraGpu);
            let mut r = ShellRenderer::new(
                &t.device,
                &fl,
                with_a_doubled_tetrahedron(&scene, &view),
                scene.heights.as_ref().unwrap(),
                scene.texture.as_ref(),
                &view,
                options,
            )
            .unwrap();
            let doubled = fl.render_one(&mut r, &view).unwrap();
            assert!(
                prims(&doubled) > counted,
                "{name} view {k}: a decomposition with a tetrahedron twice assembles {:?} \
                 triangles, this one {counted:?}: the count comparison cannot see it",
                prims(&doubled)
            );
        }
    }
    t.finish();
}

/// How the traversal's depth `b` differs from the projected tetrahedra's `a`.
#[derive(Debug)]
struct SurfaceDiff {
    /// Pixels covered in one image only.
    coverage: usize,
    /// Pixels `a` hits, and the 99th percentile of |a − b| / a over them.
    hits: usize,
    p99: f32,
    /// Pixels more than 1e-4 apart, relative: another surface.
    off: usize,
}

fn surface_diff(a: &[f32], b: &[f32]) -> SurfaceDiff {
    let coverage = a
        .iter()
        .zip(b)
        .filter(|(x, y)| x.is_finite() != y.is_finite())
        .count();
    let mut rel: Vec<f32> = a
        .iter()
        .zip(b)
        .filter(|(x, _)| x.is_finite())
        .map(|(x, y)| (x - y).abs() / x)
        .collect();
    rel.sort_by(f32::total_cmp);
    SurfaceDiff {
        coverage,
        hits: rel.len(),
        p99: rel.get(rel.len() * 99 / 100).copied().unwrap_or(0.0),
        off: rel.iter().filter(|&&r| r > 1e-4).count(),
    }
}

impl SurfaceDiff {
    /// The bounds of the test below.
    fn same_surface(&self) -> bool {
        self.coverage == 0 && self.p99 <= 1e-5 && self.off == 0
    }
}

/// The traversal marches the same segments as the projected tetrahedra, with the segment
/// ends from f32 plane intersections instead of the rasteriser's f32 interpolation: the
/// sample points move by float rounding (~1e-7 of the depth), so a secant root moves by as
/// much times the secant's conditioning. 1e-5 relative for the 99th percentile is two orders
/// above that (measured: ≤ 1.1e-6 on the presets at 256²); coverage must match exactly, and
/// so must the surface hit (no pixel off by more than 1e-4 relative: a different surface).
/// Negative control, view by view: the traversal of the same view with one more ray sample
/// (the same surface sampled elsewhere) fails these bounds.
#[test]
fn traversal_draws_the_projected_tetrahedras_surface() {
    let t = common::gpu();
    // torus and earth are closed, so their inner layer is left undrawn (traverse.rs); the
    // torus' texture seams are not welded, so its walks also cross seam walls.
    for name in ["crater", "head", "earth", "half-donut", "torus"] {
        let (scene, views) = preset_views(name);
        let (pt, _) = render_with(&t, &scene, &views, MethodId::Tetra);
        let (tr, _) = render_with(&t, &scene, &views, MethodId::Traverse);
        let (resampled, _) = render_with(&t, &scene, &one_more_sample(&views), MethodId::Traverse);
        for (k, (a, b)) in pt.iter().zip(&tr).enumerate() {
            let saved = |what: &str, other: &RenderOutput| {
                common::save_depth_failure(
                    &format!(
                        "traversal_draws_the_projected_tetrahedras_surface/{name}_view{k}_{what}"
                    ),
                    96,
                    96,
                    &other.depth,
                    &a.depth,
                )
            };
            let d = surface_diff(&a.depth, &b.depth);
            assert_eq!(
                d.coverage,
                0,
                "{name} view {k}: coverage differs at {} pixels{}",
                d.coverage,
                saved("traverse", b)
            );
            assert!(d.hits > 500, "{name} view {k}: only {} pixels hit", d.hits);
            assert!(
                d.p99 <= 1e-5,
                "{name} view {k}: p99 relative depth difference {}{}",
                d.p99,
                saved("traverse", b)
            );
            assert_eq!(
                d.off,
                0,
                "{name} view {k}: {} pixels on another surface{}",
                d.off,
                saved("traverse", b)
            );
            assert!(d.same_surface());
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
            // Negative control, this view: the same check sees the other sampling.
            let control = surface_diff(&a.depth, &resampled[k].depth);
            assert!(
                !control.same_surface(),
                "{name} view {k}: the traversal with one more sample passes too ({control:?}): \
                 the check cannot tell the surfaces apart{}",
                saved("one_more_sample", &resampled[k])
            );
        }
    }
    // Earth at 256² from its own camera: pixel (116, 20)'s ray leaves the shell and enters
    // it again at a fold of the boundary, with the pixel centre on the re-entry face's
    // silhouette edge (no boundary fragment there): the walk must continue across the edge
    // (before it did, this pixel showed the far side of the sphere).
    let mut scene = presets::scene("earth").unwrap();
    scene.desc.render.width = 256;
    scene.desc.render.height = 256;
    let view = FrameView::from_scene(&scene);
    let (pt, _) = render_with(&t, &scene, &[view], MethodId::Tetra);
    let (tr, _) = render_with(&t, &scene, &[view], MethodId::Traverse);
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
///   surface (|h − D| ≤ 1e-4), found by its sampling rule after the face;
/// - a crossing both stepped over: the exact root lies before both hits and the ray passes
///   under the surface between it and the nearer one (a ridge thinner than the default
///   rule's one-texel step), so both found later crossings, which rounding decides.
///
/// A walk that loses its way lands on another surface or skips a stretch below the surface,
/// and fails both. Negative control, in the same view: a depth 1 % past the hit nearest the
/// image centre fails the grazing-contact check.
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
        let (pt, _) = render_with(&t, &scene, &[view], MethodId::Tetra);
        let (tr, _) = render_with(&t, &scene, &[view], MethodId::Traverse);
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
        let (mut differing, mut undersampled) = (0, 0);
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
            // Both stepped over the first crossing: the exact root lies before both hits and
            // the ray passes under the surface (by more than the 1e-4 above) between it and
            // the nearer hit, a ridge thinner than the sampling rule's step. Neither walk is
            // lost; which later crossing of that stretch each one lands on is the rounding of
            // its sample positions (the two march the same segments from f32 ends computed
            // apart).
            let both_undersampled = match root {
                Some(r) if x.is_finite() && y.is_finite() => {
                    let near = x.min(y);
                    near > r && lowest_gap(px, py, r, near) < -1e-4
                }
                _ => false,
            };
            undersampled += both_undersampled as usize;
            eprintln!(
                "{name} ({px}, {py}): projected tetrahedra {x}, traversal {y}, exact {root:?} \
                 (on a face: {face_tie}); lowest σ(h − D) {lowest:.2e}, |h − D| at the hit \
                 {at_hit:.2e}"
            );
            assert!(
                no_worse || grazing || tie || both_undersampled,
                "{name} ({px}, {py}): traversal {y} vs projected tetrahedra {x}, exact {root:?}: \
                 neither no worse, a grazing contact, a tie at a face nor a crossing both \
                 stepped over (lowest σ(h − D) {lowest:.2e}, |h − D| at the hit {at_hit:.2e})"
            );
        }
        let covered = a.iter().filter(|z| z.is_finite()).count();
        eprintln!("{name}: {differing} of {covered} pixels differ, {undersampled} of them a crossing both stepped over");
        assert!(
            differing * 10_000 <= covered,
            "{name}: {differing} pixels differ"
        );
        // Negative control, this view: a depth 1 % past a hit is not on the surface, and the
        // stretch to it passes below (the check does not pass a depth that is merely near).
        // At the hit pixel nearest the image centre: one there always is (asserted), so the
        // control never goes unchecked.
        let centre = (size / 2) as i64;
        let i = (0..a.len())
            .filter(|&i| a[i].is_finite())
            .min_by_key(|&i| {
                let (x, y) = ((i as u32 % size) as i64, (i as u32 / size) as i64);
                (x - centre).pow(2) + (y - centre).pow(2)
            })
            .unwrap_or_else(|| panic!("{name}: the view hits nothing"));
        let (px, py) = (i as u32 % size, i as u32 / size);
        let z = a[i] as f64;
        let lowest = lowest_gap(px, py, z, z * 1.01);
        let at = exact
            .gap_on_ray(&view, px, py, z * 1.01)
            .map_or(f64::INFINITY, f64::abs);
        assert!(
            lowest < -1e-4 || at > 1e-4,
            "{name}: the control passes at ({px}, {py})"
        );
    }
    t.finish();
}
