//! What the renderer skips must not change what it draws: frustum culling of clusters (a
//! closed sphere from 50 views, same image with and without), reuse of an unchanged view's
//! decomposition, and adaptive sampling (no step longer than --max-step texels, checked on
//! a map of one-texel spikes).

mod common;

use glam::{DVec3, Vec3};
use tetradisp::render::frame_loop::{FrameLoop, RenderOutput};
use tetradisp::render::FrameView;
use tetradisp::render::{RenderOptions, ShellRenderer};
use tetradisp::scene::heightmap::HeightMap;
use tetradisp::scene::{Samples, Scene};

use common::scene;

fn render_all(
    t: &common::GpuTest,
    sc: &Scene,
    views: &[FrameView],
    options: RenderOptions,
) -> (Vec<RenderOutput>, Vec<usize>) {
    let mut fl = FrameLoop::new(&t.device, views[0].width, views[0].height).unwrap();
    let mut r = ShellRenderer::for_scene(&t.device, &fl, sc, options, false)
        .unwrap()
        .unwrap();
    let mut culled = Vec::new();
    let outs = views
        .iter()
        .map(|v| {
            let out = fl.render_one(&mut r, v).unwrap();
            culled.push(r.counts().frustum_culled);
            out
        })
        .collect();
    (outs, culled)
}

/// The pixels whose depths differ in their bits.
fn differing_depths(a: &RenderOutput, b: &RenderOutput) -> usize {
    a.depth
        .iter()
        .zip(&b.depth)
        .filter(|(x, y)| x.to_bits() != y.to_bits())
        .count()
}

fn rng(seed: u64) -> impl FnMut() -> f32 {
    let mut s = seed | 1;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % 1_000_000) as f32 / 1_000_000.0
    }
}

fn random_unit(r: &mut impl FnMut() -> f32) -> Vec3 {
    loop {
        let v = Vec3::new(r() * 2.0 - 1.0, r() * 2.0 - 1.0, r() * 2.0 - 1.0);
        if v.length_squared() > 0.01 && v.length_squared() <= 1.0 {
            return v.normalize();
        }
    }
}

fn sphere() -> Scene {
    scene(
        "[mesh]\nkind = \"sphere\"\nsize = [1.0]\nsubdivisions = [48, 24]\n\
         [displacement]\nprocedural = \"sphere-bumps\"\nparam = 6.0\nresolution = 64\nscale = 0.15\nwrap = \"repeat-u\"\n\
         [camera]\neye = [3.0, 0.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\n\
         [render]\nwidth = 96\nheight = 96\n[shell]\nloose = true\n",
    )
}

/// 50 views: 30 close-ups from outside (narrow fields of view aimed at points on the
/// surface, most of the sphere off screen), 10 wide views from outside, 10 from inside the
/// shell looking along the surface (clusters behind the eye and beyond the sides).
fn sphere_views(sc: &Scene) -> Vec<FrameView> {
    let base = FrameView::from_scene(sc);
    let mut r = rng(77);
    (0..50)
        .map(|k| {
            let mut v = base;
            let (eye, target, fov) = if k < 30 {
                let at = random_unit(&mut r) * 1.05;
                (
                    at * (1.6 + r()),
                    at + random_unit(&mut r) * 0.1,
                    8.0 + 12.0 * r(),
                )
            } else if k < 40 {
                (
                    random_unit(&mut r) * (2.0 + 2.0 * r()),
                    random_unit(&mut r) * 0.3,
                    45.0,
                )
            } else {
                let at = random_unit(&mut r);
                let along = at.any_orthonormal_vector();
                (at * 1.12, at * 1.05 + along, 60.0)
            };
            v.camera.eye = eye.into();
            v.camera.target = target.into();
            v.camera.fov_y_deg = fov;
            let dir = (target - eye).normalize();
            v.camera.up = if dir.dot(Vec3::Y).abs() > 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            };
            v
        })
        .collect()
}

#[test]
fn frustum_culling_never_removes_a_visible_prism() {
    let t = common::gpu();
    let sc = sphere();
    let views = sphere_views(&sc);
    // The projected tetrahedra: the method that culls prisms against the frustum.
    let on = RenderOptions::for_device(&t.device).with_method(tetradisp::render::MethodId::Tetra);
    let off = RenderOptions {
        frustum_cull: false,
        ..on
    };
    let (with, culled) = render_all(&t, &sc, &views, on);
    let (without, none) = render_all(&t, &sc, &views, off);
    assert!(none.iter().all(|&c| c == 0));
    let tol = views[0].entry_tolerance;
    let tets = tetradisp::shell::Shell::for_scene(&sc, Some(tol))
        .unwrap()
        .tetrahedra
        .len();
    // The close-ups must actually cull most of the sphere, or the test checks nothing.
    let busy = culled.iter().filter(|&&c| 2 * c > tets).count();
    eprintln!("tetrahedra {tets}; culled per view: {culled:?}");
    assert!(
        busy >= 20,
        "only {busy} views culled more than half the shell"
    );
    for (k, (a, b)) in with.iter().zip(&without).enumerate() {
        assert!(a.color.pixels().any(|p| p[3] > 0), "view {k} shows nothing");
        assert!(
            a.color == b.color
                && a.depth
                    .iter()
                    .zip(&b.depth)
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
            "view {k} ({:?} → {:?}) differs with culling ({} tetrahedra culled){}{}",
            views[k].camera.eye,
            views[k].camera.target,
            culled[k],
            common::save_color_failure(
                &format!("frustum_culling_never_removes_a_visible_prism/view{k}_color"),
                &a.color,
                &b.color
            ),
            common::save_depth_failure(
                &format!("frustum_culling_never_removes_a_visible_prism/view{k}_depth"),
                views[k].width,
                views[k].height,
                &a.depth,
                &b.depth
            )
        );
    }
    // Negative control: boxes shrunk by 30 % of their diagonal drop visible prisms, and the
    // comparison sees it.
    let shrunk = RenderOptions {
        cluster_inflate: -0.3,
        ..on
    };
    let (broken, _) = render_all(&t, &sc, &views, shrunk);
    let differ = broken
        .iter()
        .zip(&without)
        .filter(|(a, b)| a.color != b.color)
        .count();
    assert!(differ > 0, "shrunken cluster boxes went unnoticed");
    eprintln!("negative control: {differ} of 50 views differ with shrunken boxes");
    t.finish();
}

#[test]
fn an_unchanged_view_reuses_the_decomposition() {
    let t = common::gpu();
    let sc = scene(
        "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 8\n[displacement]\n\
         procedural = \"crater\"\nresolution = 64\nscale = 0.2\n\
         [camera]\neye = [1.3, 1.3, 1.7]\ntarget = [0.0, 0.0, 0.0]\n[render]\nwidth = 64\nheight = 64\n",
    );
    let view = FrameView::from_scene(&sc);
    let mut moved = view;
    moved.camera.eye = [1.2, 1.4, 1.7];
    let mut fl = FrameLoop::new(&t.device, 64, 64).unwrap();
    // The projected tetrahedra: the method that decomposes, and so can reuse.
    let mut r = ShellRenderer::for_scene(
        &t.device,
        &fl,
        &sc,
        RenderOptions::for_device(&t.device).with_method(tetradisp::render::MethodId::Tetra),
        false,
    )
    .unwrap()
    .unwrap();
    let decomposed = |out: &RenderOutput| out.report.cpu_ms("decompose").is_some();
    let uploaded = |out: &RenderOutput| out.report.gpu_ms("upload").is_some();
    let first = fl.render_one(&mut r, &view).unwrap();
    assert!(!r.reused() && decomposed(&first) && uploaded(&first));
    let second = fl.render_one(&mut r, &view).unwrap();
    assert!(r.reused(), "the same view decomposed again");
    assert!(
        !decomposed(&second) && !uploaded(&second),
        "report: {}",
        second.report
    );
    assert!(first.color == second.color && first.depth == second.depth);
    assert!(first.color.pixels().any(|p| p[3] > 0));
    // Reuse across frames in flight: several repeats, then a change, then the change again.
    let again: Vec<_> = fl.run(&mut r, &view, 0, 5).unwrap();
    assert!(again.iter().all(|rep| rep.cpu_ms("decompose").is_none()));
    let changed = fl.render_one(&mut r, &moved).unwrap();
    assert!(
        !r.reused() && decomposed(&changed),
        "a moved camera reused the old view"
    );
    assert!(changed.depth != first.depth);
    let changed_again = fl.render_one(&mut r, &moved).unwrap();
    assert!(r.reused() && changed_again.depth == changed.depth);
    // And back: the original view decomposes again and draws what it drew first.
    let back = fl.render_one(&mut r, &view).unwrap();
    assert!(!r.reused() && back.color == first.color && back.depth == first.depth);
    drop(r);
    drop(fl);
    t.finish();
}

/// A map of one-texel spikes (height 1 on a floor of 0; bilinear tents two texels wide) on a
/// plane, seen at a grazing angle: rays cross many texels per tetrahedron. With adaptive
/// sampling the GPU's samples along a ray are never more than --max-step texels apart (within
/// a tetrahedron by the sample count, and the segments' ends are samples), so any stretch of
/// the ray inside a spike longer than that holds a sample: the pixel must show a hit no
/// farther than that stretch's end. The stretches are found on the CPU by walking the f64 ray
/// in 1/64-texel steps; a quarter texel is added to the required length for the GPU's own
/// rounding (8-bit bilinear weights move the spike's flank by ≤ 2^-8 height, a few hundredths
/// of a texel along these rays).
#[test]
fn adaptive_sampling_hits_every_spike_a_ray_crosses() {
    let t = common::gpu();
    let (size, w) = (128u32, 32u32);
    let s = 0.25f64;
    let sc = scene(&format!(
        "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 4\n[displacement]\n\
         procedural = \"spikes\"\nresolution = {w}\nparam = 5\nscale = {s}\n\
         [camera]\neye = [2.0, 0.45, 1.1]\ntarget = [0.0, 0.05, 0.0]\n\
         [render]\nwidth = {size}\nheight = {size}\n"
    ));
    let heights: HeightMap = sc.heights.clone().unwrap();
    let d_at = |u: f64, v: f64| {
        let (x, y) = (u * w as f64 - 0.5, v * w as f64 - 0.5);
        let (i, j) = (x.floor(), y.floor());
        let (fx, fy) = (x - i, y - j);
        let (i, j) = (i as i64, j as i64);
        let tx = |a, b| heights.texel(a, b) as f64;
        tx(i, j) * (1.0 - fx) * (1.0 - fy)
            + tx(i + 1, j) * fx * (1.0 - fy)
            + tx(i, j + 1) * (1.0 - fx) * fy
            + tx(i + 1, j + 1) * fx * fy
    };
    let view = FrameView::from_scene(&sc);
    let cam = view.camera;
    // (pixels whose ray runs ≥ `need` texels inside a spike, how many of them `depth` misses)
    let check = |depth: &[f32], need: f64| {
        let (mut required, mut missed) = (0, 0);
        for py in 0..size {
            for px in 0..size {
                let (e, d) = cam.pixel_ray(px, py, size, size);
                if d.y >= 0.0 {
                    continue;
                }
                // Texture space along the ray: u = (x + 1)/2, v = (z + 1)/2, h = y/s; from
                // h = 1 (the spikes' tips) down to h = 0 (the floor).
                let tex = |z: f64| {
                    let p = e + d * z;
                    DVec3::new((p.x + 1.0) / 2.0, (p.z + 1.0) / 2.0, p.y / s)
                };
                let (z_top, z_floor) = ((s - e.y) / d.y, -e.y / d.y);
                let texels_per_z = (DVec3::new(d.x, 0.0, d.z).length() / 2.0) * w as f64;
                let dz = 1.0 / 64.0 / texels_per_z;
                let (mut z, mut run_start, mut deadline) = (z_top.max(0.0), None, None);
                while z < z_floor {
                    let p = tex(z);
                    // Away from the plane's open sides (entries through them are the entry
                    // rule's business).
                    let inner = (0.05..0.95).contains(&p.x) && (0.05..0.95).contains(&p.y);
                    if inner && p.z <= d_at(p.x, p.y) {
                        let start: f64 = *run_start.get_or_insert(z);
                        if (z - start) * texels_per_z >= need {
                            deadline = Some(z);
                            break;
                        }
                    } else {
                        run_start = None;
                    }
                    z += dz;
                }
                let Some(deadline) = deadline else { continue };
                required += 1;
                let got = depth[(py * size + px) as usize];
                if !(got.is_finite() && got as f64 <= deadline * (1.0 + 1e-5)) {
                    missed += 1;
                }
            }
        }
        (required, missed)
    };
    let render = |samples: Samples, max_step: f32| {
        let mut v = view;
        v.samples = samples;
        v.max_step = max_step;
        render_all(&t, &sc, &[v], RenderOptions::for_device(&t.device))
            .0
            .remove(0)
            .depth
    };
    for max_step in [1.0f32, 0.5] {
        let need = max_step as f64 + 0.25;
        let (required, missed) = check(&render(Samples::Auto, max_step), need);
        eprintln!(
            "max step {max_step}: {required} pixels whose ray runs ≥ {need} texels inside a \
             spike; auto missed {missed}"
        );
        assert!(required > 200, "only {required} pixels cross a spike");
        assert_eq!(
            missed, 0,
            "auto with max step {max_step} missed {missed} spikes"
        );
    }
    // Negative controls: steps longer than the requirement miss spikes, and so does the
    // paper's fixed N = 4 on these long segments.
    for (samples, max_step) in [(Samples::Auto, 4.0), (Samples::Fixed(4), 1.0)] {
        let (required, missed) = check(&render(samples, max_step), 1.25);
        eprintln!("{samples} (max step {max_step}): missed {missed} of {required}");
        assert!(
            missed > 0,
            "{samples} with max step {max_step} missed no spike"
        );
    }
    t.finish();
}

/// The height clip skips samples, not hits: tetra, traverse and slab on crater and
/// half-donut at 128² draw the same image with the clip as without, depth bit for bit (the
/// samples taken are the whole march's from the last one before the clipped part on:
/// march_range; the slab's clip is its air skip through the cell pyramid, glsl/slab.frag),
/// and the heat map counts fewer samples with it. Negative control: ranges narrowed by 0.05
/// of the height (the prisms', and the slab's nodes'; real crossings then lie outside them)
/// change the depth, and the comparison sees it.
#[test]
fn the_height_clip_skips_samples_not_hits() {
    use tetradisp::render::core::instrument::Instrument;
    use tetradisp::render::MethodId;
    let t = common::gpu();
    // The default rule, and half-texel steps with the paper's one secant step (where a
    // clipped march's first sample once rounded apart from the whole march's: segment_at).
    let rules = [(None, None), (Some(0.5), Some(0))];
    for (preset, (max_step, secant_steps)) in ["crater", "half-donut"]
        .into_iter()
        .flat_map(|p| rules.map(|r| (p, r)))
    {
        let mut sc = tetradisp::scene::presets::scene(preset).unwrap();
        sc.desc.render.width = 128;
        sc.desc.render.height = 128;
        let mut view = FrameView::from_scene(&sc);
        view.max_step = max_step.unwrap_or(view.max_step);
        view.secant_steps = secant_steps.unwrap_or(view.secant_steps);
        for method in [MethodId::Tetra, MethodId::Traverse, MethodId::Slab] {
            let mut fl = FrameLoop::new(&t.device, 128, 128).unwrap();
            let base = RenderOptions::for_device(&t.device).with_method(method);
            let mut run = |options: RenderOptions| {
                let mut r = ShellRenderer::for_scene(&t.device, &fl, &sc, options, false)
                    .unwrap()
                    .unwrap();
                let out = fl.render_one(&mut r, &view).unwrap();
                r.set_instrument(Some(Instrument::Heatmap), 128, 128)
                    .unwrap();
                fl.render_one(&mut r, &view).unwrap();
                let (_, samples) = r.instrument().unwrap().heatmap().unwrap();
                (out, samples.iter().map(|&s| s as u64).sum::<u64>())
            };
            let (clipped, clipped_samples) = run(base);
            let (whole, whole_samples) = run(RenderOptions {
                height_clip: false,
                ..base
            });
            let (narrowed, _) = run(RenderOptions {
                height_range_inflate: -0.05,
                ..base
            });
            let what = format!(
                "{preset} {method:?} auto/{}+{}s",
                view.max_step, view.secant_steps
            );
            eprintln!(
                "{what}: samples {whole_samples} → {clipped_samples} with the clip; narrowed ranges change {} pixels",
                differing_depths(&narrowed, &whole)
            );
            assert_eq!(
                differing_depths(&clipped, &whole),
                0,
                "{what}: the clip changed the depth{}",
                common::save_depth_failure(
                    &format!(
                        "the_height_clip_skips_samples_not_hits/{preset}_{method:?}_{}",
                        view.max_step
                    ),
                    128,
                    128,
                    &clipped.depth,
                    &whole.depth
                )
            );
            assert!(
                clipped.color == whole.color,
                "{what}: the clip changed the colour"
            );
            assert!(
                clipped_samples < whole_samples,
                "{what}: {clipped_samples} samples with the clip, {whole_samples} without"
            );
            assert!(
                differing_depths(&narrowed, &whole) > 0,
                "{what}: narrowed ranges went unnoticed"
            );
        }
    }
    t.finish();
}

/// The traversal leaves a shell's inner layer undrawn where none of its walks can win (the
/// eye outside the volume it closes off): torus, earth and head at 128² from the preset's view
/// and three more around it draw the same image as with the layer drawn, depth bit for bit,
/// with fewer fragments (heat map). From an eye inside that volume the layer is drawn again
/// (the same image as drawn). Negative control: from that eye, never drawing it
/// (`InnerLayerDraw::Never`) changes pixels, and the comparison sees it.
#[test]
fn the_inner_layer_is_skipped_only_where_it_cannot_win() {
    use tetradisp::render::core::instrument::Instrument;
    use tetradisp::render::core::InnerLayerDraw;
    use tetradisp::render::MethodId;
    let t = common::gpu();
    // An eye inside the torus' tube, one inside the sphere and one inside the head's
    // cylinder (open at both ends, closed off by their planes), each looking along the inside.
    for (preset, inside_eye, inside_target) in [
        ("torus", [1.0, 0.0, 0.05], [0.0, 0.0, 0.0]),
        ("earth", [0.0, 0.1, 0.3], [0.0, 0.0, 1.0]),
        ("head", [0.0, -0.02, 0.0], [0.0, -0.02, 1.0]),
    ] {
        let mut sc = tetradisp::scene::presets::scene(preset).unwrap();
        sc.desc.render.width = 128;
        sc.desc.render.height = 128;
        let view = FrameView::from_scene(&sc);
        let outside: Vec<FrameView> = (0..4)
            .map(|k| {
                let mut v = view;
                let eye = Vec3::from(v.camera.eye);
                let turned = glam::Quat::from_rotation_y(k as f32 * 1.3) * eye;
                // Raised a little (by 2 % of the distance a view): above its top, the head's
                // cylinder is open to the eye, and the layer is drawn.
                let raise = 0.02 * eye.length() * k as f32;
                v.camera.eye = (turned + Vec3::new(0.0, raise, 0.0)).into();
                v
            })
            .collect();
        let mut inside = view;
        inside.camera.eye = inside_eye;
        inside.camera.target = inside_target;
        let mut fl = FrameLoop::new(&t.device, 128, 128).unwrap();
        let mut run = |draw: InnerLayerDraw, v: &FrameView| {
            let mut options = RenderOptions::for_device(&t.device).with_method(MethodId::Traverse);
            options.inner_layer = draw;
            let mut r = ShellRenderer::for_scene(&t.device, &fl, &sc, options, false)
                .unwrap()
                .unwrap();
            let out = fl.render_one(&mut r, v).unwrap();
            r.set_instrument(Some(Instrument::Heatmap), 128, 128)
                .unwrap();
            fl.render_one(&mut r, v).unwrap();
            let (fragments, _) = r.instrument().unwrap().heatmap().unwrap();
            (out, fragments.iter().map(|&f| f as u64).sum::<u64>())
        };
        for (k, v) in outside.iter().enumerate() {
            let (skipped, skipped_fragments) = run(InnerLayerDraw::Skip, v);
            let (drawn, drawn_fragments) = run(InnerLayerDraw::Draw, v);
            eprintln!("{preset} view {k}: fragments {drawn_fragments} drawn → {skipped_fragments} skipped");
            assert_eq!(
                differing_depths(&skipped, &drawn),
                0,
                "{preset} view {k}: depth changed"
            );
            assert!(
                skipped.color == drawn.color,
                "{preset} view {k}: colour changed"
            );
            assert!(
                skipped_fragments < drawn_fragments,
                "{preset} view {k}: nothing skipped ({skipped_fragments} fragments)"
            );
        }
        let (skipped, _) = run(InnerLayerDraw::Skip, &inside);
        let (drawn, _) = run(InnerLayerDraw::Draw, &inside);
        let (never, _) = run(InnerLayerDraw::Never, &inside);
        let lost = differing_depths(&never, &drawn);
        eprintln!("{preset} from inside: never drawing the inner layer changes {lost} pixels");
        assert_eq!(
            differing_depths(&skipped, &drawn),
            0,
            "{preset} from inside: depth changed"
        );
        assert!(
            lost > 0,
            "{preset} from inside: the comparison saw no inner layer"
        );
    }
    t.finish();
}
