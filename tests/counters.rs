//! The work counters of issue 14 on lavapipe with validation: the heat map's fragment and
//! sample counts against the tetrahedra that cover each pixel, the probe's per-fragment
//! records against the analytic hit, and pom's own heat map.

mod common;

use tetradisp::render::core::instrument::Instrument;
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::FrameView;
use tetradisp::render::{RenderOptions, ShellRenderer};

/// Per pixel: how many of the shell's tetrahedra have a projection (the convex hull of their
/// four projected vertices, which their PT triangles cover exactly once) containing the pixel
/// centre; `None` where the centre lies within `margin` pixels of a projected edge (there the
/// rasteriser's fixed-point vertex snapping may decide either way) or a tetrahedron reaches
/// behind the near plane (the near path draws those).
fn covering_tetrahedra(
    shell: &tetradisp::shell::Shell,
    view: &FrameView,
    margin: f32,
) -> Vec<Option<u32>> {
    use glam::Vec2;
    let (w, h) = (view.width as usize, view.height as usize);
    let vp = view.view_proj();
    let mut count = vec![Some(0u32); w * h];
    for t in &shell.tetrahedra {
        let clip = t.map(|k| vp * shell.vertices[k as usize].position.extend(1.0));
        if clip.iter().any(|c| c.w <= view.camera.near) {
            continue;
        }
        let p = clip.map(|c| {
            Vec2::new(
                (c.x / c.w + 1.0) * 0.5 * w as f32,
                (c.y / c.w + 1.0) * 0.5 * h as f32,
            )
        });
        let lo = p.iter().fold(Vec2::splat(f32::INFINITY), |a, &b| a.min(b));
        let hi = p
            .iter()
            .fold(Vec2::splat(f32::NEG_INFINITY), |a, &b| a.max(b));
        let inside_tri = |q: Vec2, a: Vec2, b: Vec2, c: Vec2| {
            let e = |u: Vec2, v: Vec2| (v - u).perp_dot(q - u);
            let (d0, d1, d2) = (e(a, b), e(b, c), e(c, a));
            (d0 >= 0.0 && d1 >= 0.0 && d2 >= 0.0) || (d0 <= 0.0 && d1 <= 0.0 && d2 <= 0.0)
        };
        let near_edge = |q: Vec2| {
            (0..4).any(|i| {
                (i + 1..4).any(|j| {
                    let (a, b) = (p[i], p[j]);
                    let ab = b - a;
                    let s = ((q - a).dot(ab) / ab.length_squared().max(1e-20)).clamp(0.0, 1.0);
                    (a + ab * s).distance(q) < margin
                })
            })
        };
        let x0 = (lo.x - 1.0).floor().max(0.0) as usize;
        let y0 = (lo.y - 1.0).floor().max(0.0) as usize;
        let x1 = ((hi.x + 1.0).ceil() as usize).min(w);
        let y1 = ((hi.y + 1.0).ceil() as usize).min(h);
        for y in y0..y1 {
            for x in x0..x1 {
                let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let cell = &mut count[y * w + x];
                if near_edge(q) {
                    *cell = None;
                } else if let Some(n) = cell {
                    let [a, b, c, d] = p;
                    if inside_tri(q, a, b, c)
                        || inside_tri(q, a, b, d)
                        || inside_tri(q, a, c, d)
                        || inside_tri(q, b, c, d)
                    {
                        *n += 1;
                    }
                }
            }
        }
    }
    count
}

/// llvmpipe snaps vertices to 1/256 of a pixel (8 sub-pixel bits), so a projected edge moves
/// by at most ~0.003 px against the f32 projection here; 0.01 px leaves a factor 3.
const EDGE_MARGIN_PX: f32 = 0.01;

#[test]
fn heat_map_counts_one_fragment_per_covering_tetrahedron_and_bounds_the_statistics() {
    let t = common::gpu();
    let scene = common::fixed_n_preset("crater", 128);
    let view = FrameView::from_scene(&scene);
    {
        let mut fl = FrameLoop::new(&t.device, 128, 128).unwrap();
        let mut r = common::tetra_renderer(&t, &fl, &scene);
        let plain = fl.render_one(&mut r, &view).unwrap();
        r.set_instrument(Some(Instrument::Heatmap), 128, 128)
            .unwrap();
        let out = fl.render_one(&mut r, &view).unwrap();
        assert_eq!(
            r.counts().near,
            0,
            "the preset view has no near-plane tetrahedra"
        );
        // The instrument observes: the image is the same with it (depth bit for bit).
        assert!(
            plain
                .depth
                .iter()
                .zip(&out.depth)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "the heat map changed the depth{}",
            common::save_depth_failure(
                "heat_map_counts_one_fragment_per_covering_tetrahedron",
                128,
                128,
                &out.depth,
                &plain.depth
            )
        );
        let (fragments, samples) = r.instrument().unwrap().heatmap().unwrap();
        let expected = covering_tetrahedra(&r.shell, &view, EDGE_MARGIN_PX);
        let (mut checked, mut wrong) = (0, Vec::new());
        for (i, (&got, want)) in fragments.iter().zip(&expected).enumerate() {
            if let Some(want) = want {
                checked += 1;
                if got != *want {
                    wrong.push((i % 128, i / 128, got, *want));
                }
            }
        }
        assert!(
            checked > 128 * 128 * 9 / 10,
            "only {checked} pixels checked"
        );
        assert!(
            wrong.is_empty(),
            "{} pixels differ (x, y, gpu, cpu): {:?}",
            wrong.len(),
            &wrong[..wrong.len().min(20)]
        );
        // Negative control: the CPU count of the image shifted by one pixel does not match.
        let shifted = fragments[1..]
            .iter()
            .zip(&expected)
            .filter(|(g, w)| w.is_some_and(|w| w != **g))
            .count();
        assert!(shifted > 100, "a shifted count matches too: {shifted}");
        // N = 4 fixed: each fragment takes at most 4 samples (0 on the flat-plane path), and
        // the secant steps one more each where its samples found a bracket.
        let n = 4 + view.secant_steps;
        assert!(fragments.iter().zip(&samples).all(|(&f, &s)| s <= n * f));
        assert!(samples.iter().sum::<u32>() > 0);
        // Pipeline statistics count invocations before the depth test, so every heat-map
        // fragment is in them; lavapipe counts 16 per touched 4×4 block per triangle
        // (README, "lavapipe notes"), at most 4 triangles per tetrahedron, each within the
        // tetrahedron's projected box.
        let total: u64 = fragments.iter().map(|&f| f as u64).sum();
        let fs = out
            .report
            .pass_stats("draw")
            .unwrap()
            .fragment_shader_invocations;
        assert!(total <= fs, "heat map {total} > statistics {fs}");
        if t.device.info.driver_name.contains("llvmpipe") {
            assert_eq!(fs % 16, 0, "lavapipe counts whole 4×4 blocks");
            let vp = view.view_proj();
            let blocks: u64 = r
                .shell
                .tetrahedra
                .iter()
                .map(|tet| {
                    let p = tet.map(|k| {
                        let c = vp * r.shell.vertices[k as usize].position.extend(1.0);
                        glam::Vec2::new((c.x / c.w + 1.0) * 64.0, (c.y / c.w + 1.0) * 64.0)
                    });
                    let lo = p
                        .iter()
                        .fold(glam::Vec2::splat(f32::INFINITY), |a, &b| a.min(b));
                    let hi = p
                        .iter()
                        .fold(glam::Vec2::splat(f32::NEG_INFINITY), |a, &b| a.max(b));
                    let (lo, hi) = (lo.max(glam::Vec2::ZERO), hi.min(glam::Vec2::splat(128.0)));
                    if hi.x <= lo.x || hi.y <= lo.y {
                        return 0;
                    }
                    let bx = (hi.x / 4.0).ceil() as u64 - (lo.x / 4.0).floor() as u64;
                    let by = (hi.y / 4.0).ceil() as u64 - (lo.y / 4.0).floor() as u64;
                    4 * bx * by
                })
                .sum();
            assert!(
                fs <= 16 * blocks,
                "statistics {fs} > 16 × {blocks} block bound"
            );
        }
    }
    t.finish();
}

#[test]
fn probe_on_a_flat_plane_reports_the_analytic_hit_and_each_covering_tetrahedron() {
    let t = common::gpu();
    let (c, s) = (0.4f32, 0.3f32);
    let desc = format!(
        "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 4\n\
         [displacement]\nprocedural = \"constant\"\nparam = {c}\nresolution = 16\nscale = {s}\n\
         [camera]\neye = [1.3, 1.6, 2.1]\ntarget = [0.0, 0.1, 0.0]\n\
         [render]\nwidth = 96\nheight = 96\n"
    );
    let scene = tetradisp::scene::SceneDesc::from_toml(&desc, "probe plane")
        .unwrap()
        .build("probe plane", std::path::Path::new("."))
        .unwrap();
    let view = FrameView::from_scene(&scene);
    let shell = tetradisp::shell::Shell::for_scene(&scene, Some(view.entry_tolerance)).unwrap();
    let expected = covering_tetrahedra(&shell, &view, EDGE_MARGIN_PX);
    let mut probed = 0;
    for (px, py) in [(48, 48), (30, 60), (70, 40), (20, 80), (60, 70), (48, 20)] {
        let Some(want) = expected[py * 96 + px] else {
            continue; // on a projected edge
        };
        let report =
            tetradisp::diagnose::probe::probe(&t.device, &scene, px as u32, py as u32).unwrap();
        assert_eq!(report.total, want as usize, "pixel {px},{py}: {report}");
        assert_eq!(report.fragments.len(), want as usize);
        let (eye, d) = view.camera.pixel_ray(px as u32, py as u32, 96, 96);
        let z = (s as f64 * c as f64 - eye.y) / d.y;
        let on_plane = eye + d * z;
        if on_plane.x.abs() > 1.0 || on_plane.z.abs() > 1.0 {
            assert_eq!(want, 0);
            assert!(report.exact.is_none() && report.fragments.is_empty());
            continue;
        }
        probed += 1;
        // One fragment wins, on the analytic plane (tolerance of the constant-plane test in
        // tests/tetra.rs: 1e-5·z from f32 perspective division, the plane solve and the
        // depth round trip), and the exact reference agrees with it.
        let won: Vec<_> = report.fragments.iter().filter(|f| f.won).collect();
        assert_eq!(won.len(), 1, "{report}");
        let hit = won[0].hit_view_depth.unwrap() as f64;
        assert!((hit - z).abs() <= 1e-5 * z, "gpu {hit} vs analytic {z}");
        let (ez, _) = report.exact.unwrap();
        // The reference solves in f64, but on a shell whose vertices are f32: the plane's
        // height carries f32 rounding (2^-24 relative), which moves z by about as much.
        assert!((ez - z).abs() <= 1e-7 * z, "exact {ez} vs analytic {z}");
        for f in &report.fragments {
            // Flat map: every fragment takes the analytic plane path, no samples.
            assert!(f
                .record
                .has(tetradisp::render::core::instrument::PROBE_FLAT));
            assert_eq!(f.record.samples, 0);
            // Front and back points lie on the pixel's ray, in order.
            assert!(f.record.front[3] <= f.record.back[3]);
            let fw = glam::DVec3::from(f.front_world);
            assert!((fw - (eye + d * f.record.front[3] as f64)).length() < 1e-9);
        }
        // Ordered along the ray.
        assert!(report
            .fragments
            .windows(2)
            .all(|w| w[0].record.front[3] <= w[1].record.front[3]));
    }
    assert!(probed >= 4, "only {probed} pixels probed on the plane");
    // Negative control: a background pixel records no fragment.
    let corner = tetradisp::diagnose::probe::probe(&t.device, &scene, 0, 0).unwrap();
    assert_eq!(expected[0], Some(0));
    assert_eq!(corner.total, 0, "{corner}");
    t.finish();
}

/// A renderer for `options` that has drawn `view` once plain and once with the heat map,
/// and the second frame, after checking that the instrument left the depth bit for bit.
fn heat_mapped(
    t: &common::GpuTest,
    fl: &mut FrameLoop,
    scene: &tetradisp::scene::Scene,
    view: &FrameView,
    options: RenderOptions,
    what: &str,
) -> (ShellRenderer, tetradisp::render::frame_loop::RenderOutput) {
    let mut r = ShellRenderer::for_scene(&t.device, fl, scene, options, false)
        .unwrap()
        .unwrap();
    let plain = fl.render_one(&mut r, view).unwrap();
    r.set_instrument(Some(Instrument::Heatmap), view.width, view.height)
        .unwrap();
    let out = fl.render_one(&mut r, view).unwrap();
    assert!(
        plain
            .depth
            .iter()
            .zip(&out.depth)
            .all(|(a, b)| a.to_bits() == b.to_bits()),
        "{what}: the heat map changed the depth"
    );
    (r, out)
}

/// pom's heat map counts its own work: with N linear steps (min = max, secant refinement)
/// a fragment going down reads the height at its entry and at most N more times, so every
/// covered pixel's samples lie within [fragments, fragments × (N + 1)]; the instrument does
/// not change the image (depth bit for bit). Control: 16 steps count more samples than 8.
#[test]
fn pom_heat_map_counts_its_steps() {
    use tetradisp::render::method::{BaselineSettings, MethodId, PomRefine};
    let t = common::gpu();
    let scene = common::fixed_n_preset("crater", 96);
    let view = FrameView::from_scene(&scene);
    let mut fl = FrameLoop::new(&t.device, 96, 96).unwrap();
    let mut run = |steps: u32| {
        let options = RenderOptions {
            settings: BaselineSettings {
                pom_min: steps,
                pom_max: steps,
                pom_refine: PomRefine::Secant,
                ..BaselineSettings::default()
            },
            ..RenderOptions::for_device(&t.device).with_method(MethodId::Pom)
        };
        let (r, out) = heat_mapped(&t, &mut fl, &scene, &view, options, "pom");
        let (fragments, samples) = r.instrument().unwrap().heatmap().unwrap();
        let mut covered = 0;
        for (i, (&f, &s)) in fragments.iter().zip(&samples).enumerate() {
            if out.depth[i].is_finite() {
                covered += 1;
                assert!(
                    f >= 1 && s >= f && s <= f * (steps + 1),
                    "pixel {i}: {f} fragments, {s} samples with {steps} steps"
                );
            }
        }
        assert!(covered > 96 * 96 / 4, "only {covered} pixels covered");
        samples.iter().map(|&s| s as u64).sum::<u64>()
    };
    let (eight, sixteen) = (run(8), run(16));
    drop(fl);
    eprintln!("pom samples: {eight} with 8 steps, {sixteen} with 16");
    assert!(
        sixteen > eight,
        "{sixteen} samples with 16 steps, {eight} with 8"
    );
    t.finish();
}

/// The heat map's third plane counts the cell-pyramid nodes read, texel reads that are no
/// height sample: the slab's air skip reads at least one node per fragment that has a
/// segment, so every covered pixel counts at least its fragments; the exact walk reads them
/// too (not per fragment: a hit at the entry returns before the walk). Controls: with the
/// skip off (`height_clip` false) and for the traversal, which reads no pyramid, the plane is
/// 0 everywhere; the instrument leaves the slab's depth bit for bit.
#[test]
fn the_heat_map_counts_cell_pyramid_fetches() {
    use tetradisp::render::MethodId;
    use tetradisp::scene::Samples;
    let t = common::gpu();
    let mut scene = tetradisp::scene::presets::scene("crater").unwrap();
    scene.desc.render.width = 96;
    scene.desc.render.height = 96;
    let mut fl = FrameLoop::new(&t.device, 96, 96).unwrap();
    let mut run = |method: MethodId, height_clip: bool, samples: Samples| {
        let view = FrameView {
            samples,
            ..FrameView::from_scene(&scene)
        };
        let options = RenderOptions {
            height_clip,
            ..RenderOptions::for_device(&t.device).with_method(method)
        };
        let what = format!("{method:?}");
        let (r, out) = heat_mapped(&t, &mut fl, &scene, &view, options, &what);
        let (fragments, _) = r.instrument().unwrap().heatmap().unwrap();
        let fetches = r.instrument().unwrap().pyramid_fetches().unwrap();
        let covered: Vec<usize> = (0..fragments.len())
            .filter(|&i| out.depth[i].is_finite())
            .collect();
        assert!(
            covered.len() > 96 * 96 / 4,
            "only {} covered",
            covered.len()
        );
        (fragments, fetches, covered)
    };
    for samples in [Samples::Auto, Samples::Exact] {
        let (fragments, fetches, covered) = run(MethodId::Slab, true, samples);
        let short = covered
            .iter()
            .filter(|&&i| fetches[i] < fragments[i])
            .count();
        let total: u64 = fetches.iter().map(|&c| c as u64).sum();
        eprintln!(
            "slab {samples}: {total} pyramid fetches over {} covered pixels",
            covered.len()
        );
        assert!(total > 0, "slab {samples}: no pyramid fetch counted");
        if samples == Samples::Auto {
            assert_eq!(
                short, 0,
                "slab {samples}: covered pixels with fewer fetches than fragments"
            );
        }
    }
    for (method, clip) in [(MethodId::Slab, false), (MethodId::Traverse, true)] {
        let (_, fetches, _) = run(method, clip, Samples::Auto);
        assert!(
            fetches.iter().all(|&c| c == 0),
            "{method:?} (height clip {clip}): pyramid fetches counted where none are read"
        );
    }
    drop(fl);
    t.finish();
}

/// The heat map's fourth plane counts the fragments that wrote a hit: every pixel the depth
/// buffer kept a hit on counts at least one, every other pixel none, and no pixel more than
/// its fragments. Controls, so that the plane is neither the coverage nor the fragment
/// count: tetra on head has pixels with two hits or more (the shading overdraw that keeps it
/// in the resolve, `MethodInfo::forward`) and pixels whose fragments all missed.
#[test]
fn the_heat_map_counts_the_hits() {
    use tetradisp::render::MethodId;
    let t = common::gpu();
    let mut fl = FrameLoop::new(&t.device, 96, 96).unwrap();
    for (preset, method) in [
        ("crater", MethodId::Slab),
        ("torus", MethodId::Traverse),
        ("head", MethodId::Tetra),
    ] {
        let mut scene = tetradisp::scene::presets::scene(preset).unwrap();
        scene.desc.render.width = 96;
        scene.desc.render.height = 96;
        let view = FrameView::from_scene(&scene);
        let options = RenderOptions::for_device(&t.device).with_method(method);
        let what = format!("{preset} {method:?}");
        let (r, out) = heat_mapped(&t, &mut fl, &scene, &view, options, &what);
        let (fragments, _) = r.instrument().unwrap().heatmap().unwrap();
        let hits = r.instrument().unwrap().hits().unwrap();
        let covered = out.depth.iter().filter(|d| d.is_finite()).count();
        assert!(covered > 96 * 96 / 8, "{what}: only {covered} covered");
        for (i, d) in out.depth.iter().enumerate() {
            assert_eq!(
                hits[i] > 0,
                d.is_finite(),
                "{what}: pixel {i} has {} hits, depth {d}",
                hits[i]
            );
            assert!(hits[i] <= fragments[i], "{what}: pixel {i}");
        }
        let overdrawn = hits.iter().filter(|&&h| h >= 2).count();
        let all_missed = (0..hits.len())
            .filter(|&i| hits[i] == 0 && fragments[i] > 0)
            .count();
        eprintln!("{what}: {covered} covered, {overdrawn} with ≥ 2 hits, {all_missed} all missed");
        if method == MethodId::Tetra {
            assert!(overdrawn > 0 && all_missed > 0, "{what}");
        }
    }
    drop(fl);
    t.finish();
}
