//! The baselines of issue 12 (`render::method`: tess, pom, prism): each against a truth it must reach, with a
//! negative control that shows the check can fail. Every test runs under validation with
//! synchronisation validation (`common::gpu`), so "all modes validation-clean" is checked by
//! each of them.
//!
//! - tess: on a flat plane (y = 0, N = +Y, u = x/2 + 1/2) with a constant, a linear-ramp and a
//!   quadratic map the depth equals the analytic surface y = s·D(u) at the finest level; a
//!   single level on the quadratic map misses it by its chord sag (the control). On the closed
//!   sphere no crack opens between patches: every pixel whose ray meets a sphere the surface
//!   encloses shows a surface in front of that sphere (the plain mesh, inside it, fails).
//! - pom: on a flat plane seen from above its depth equals the exact one within one linear
//!   step (the control: a 10 % thicker relief misses that bound).
//! - prism: on a flat plane with the paper's [0, 1] shell (flat prism faces, affine maps) the
//!   depth equals the exact reference within the sample spacing.

mod common;

use glam::Vec3;
use tetradisp::reference::exact::ExactReference;
use tetradisp::reference::metrics::depth_error;
use tetradisp::render::frame_loop::{FrameLoop, RenderOutput};
use tetradisp::render::method::{BaselineSettings, MethodId as Method, PomRefine};
use tetradisp::render::FrameView;
use tetradisp::render::{RenderOptions, ShellRenderer};
use tetradisp::scene::heightmap::{HeightMap, Wrap};
use tetradisp::scene::{Samples, Scene};
use tetradisp::shell::Shell;

const SIZE: u32 = 96;
const MAP: u32 = 256;

use common::scene;
use common::sphere::{inner_radius, sphere_entry, sphere_scene};

/// The 2 × 2 plane (4 × 4 quads) with map `map` and scale `s`, seen from `eye`.
fn plane(map: HeightMap, s: f32, eye: [f32; 3], loose: bool) -> Scene {
    let mut sc = scene(&format!(
        "[mesh]\nkind = \"plane\"\nsize = [2.0, 2.0]\nsubdivisions = 4\n[displacement]\n\
         procedural = \"constant\"\nscale = {s}\n[camera]\neye = {eye:?}\ntarget = [0.0, 0.0, 0.0]\n\
         [render]\nwidth = {SIZE}\nheight = {SIZE}\nsamples = 16\n[shell]\nloose = {loose}\n"
    ));
    sc.heights = Some(map);
    sc
}

fn render(
    t: &common::GpuTest,
    sc: &Scene,
    views: &[FrameView],
    method: Method,
    settings: BaselineSettings,
) -> Vec<RenderOutput> {
    let mut fl = FrameLoop::new(&t.device, views[0].width, views[0].height).unwrap();
    let mut options = RenderOptions::for_device(&t.device);
    options.method = method;
    options.settings = settings;
    let mut r = ShellRenderer::for_scene(&t.device, &fl, sc, options, false)
        .unwrap()
        .expect("the scene has displacement");
    fl.render_many(&mut r, views).unwrap()
}

/// The analytic surface y = s·D(u), u = x/2 + 1/2, of the plane: the first root along the
/// pixel's ray (view depth z, bisected to 1e-9 of the range) and the slope |df/dz| of
/// f = y − s·D there, or None where the ray misses it or hits outside `u, v ∈ [lo, 1 − lo]`.
fn analytic_hit(
    view: &FrameView,
    px: u32,
    py: u32,
    s: f64,
    d: &dyn Fn(f64) -> f64,
    lo: f64,
) -> Option<(f64, f64)> {
    let (eye, dir) = view.camera.pixel_ray(px, py, view.width, view.height);
    let f = |z: f64| {
        let p = eye + dir * z;
        p.y - s * d(p.x / 2.0 + 0.5)
    };
    let (z_max, steps) = (10.0, 20_000);
    let mut prev = (0.0, f(0.0));
    for i in 1..=steps {
        let z = z_max * i as f64 / steps as f64;
        let fz = f(z);
        if (fz <= 0.0) != (prev.1 <= 0.0) {
            let (mut a, mut b) = (prev.0, z);
            while b - a > 1e-9 * z_max {
                let m = 0.5 * (a + b);
                if (f(m) <= 0.0) == (prev.1 <= 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            let z = 0.5 * (a + b);
            let p = eye + dir * z;
            let (u, v) = (p.x / 2.0 + 0.5, p.z / 2.0 + 0.5);
            if u < lo || u > 1.0 - lo || v < lo || v > 1.0 - lo {
                return None;
            }
            let slope = ((f(z + 1e-6) - f(z - 1e-6)) / 2e-6).abs();
            return Some((z, slope));
        }
        prev = (z, fz);
    }
    None
}

/// Largest |Δdepth| over the bound (≤ 1 passes) over the pixels of the analytic surface,
/// and how many there were. Bound per pixel: the map's error δD moved along the ray by the
/// slope of f, s·δD / |df/dz|, plus f32 depth: the rasteriser interpolates depth with f32
/// plane equations and the reverse-Z value n/z holds 24 bits, 1e-5 of z covers both with
/// an order of magnitude to spare.
/// Also returns the analytic depth image (NaN where not judged) for the failure images.
fn worst_over_bound(
    view: &FrameView,
    out: &RenderOutput,
    s: f64,
    d: &dyn Fn(f64) -> f64,
    delta_d: f64,
) -> (f64, usize, Vec<f32>) {
    // Half a texel inside the edges, where clamp-to-edge flattens the bilinear map.
    let lo = 1.0 / MAP as f64;
    let hits: Vec<Option<(f64, f64)>> = (0..SIZE * SIZE)
        .map(|i| analytic_hit(view, i % SIZE, i / SIZE, s, d, lo))
        .collect();
    let analytic: Vec<f32> = hits
        .iter()
        .map(|h| h.map_or(f32::NAN, |(z, _)| z as f32))
        .collect();
    let (mut worst, mut n) = (0f64, 0);
    for py in 0..SIZE {
        for px in 0..SIZE {
            let Some((z, slope)) = hits[(py * SIZE + px) as usize] else {
                continue;
            };
            let got = out.depth[(py * SIZE + px) as usize] as f64;
            assert!(
                got.is_finite(),
                "pixel ({px}, {py}) missed the plane{}",
                common::save_depth_failure(
                    "worst_over_bound_missed_the_plane",
                    SIZE,
                    SIZE,
                    &out.depth,
                    &analytic
                )
            );
            let bound = s * delta_d / slope.max(1e-9) + 1e-5 * z;
            worst = worst.max((got - z).abs() / bound);
            n += 1;
        }
    }
    (worst, n, analytic)
}

/// A height profile D(u) and its name.
type Map = Box<dyn Fn(f64) -> f64>;

fn fine_tess() -> BaselineSettings {
    // Every edge at the device's largest level.
    BaselineSettings {
        px_per_edge: 1e-3,
        ..Default::default()
    }
}

#[test]
fn tess_on_a_flat_plane_gives_the_analytic_depth() {
    let t = common::gpu();
    {
        let s = 0.1f64;
        let bits = t.device.info.sub_texel_precision_bits as f64;
        let level = t.device.limits.max_tessellation_generation_level as f64;
        assert!(level >= 8.0, "maxTessellationGenerationLevel {level}");
        let (c, k) = (0.2, 0.6);
        let maps: [(&str, Map, f64); 3] = [
            // A constant map has no filtering error.
            ("constant", Box::new(move |_| c), 0.0),
            // A ramp: bilinear weights rounded to `bits` sub-texel bits err by half a step,
            // k/MAP·2^-(bits+1) in D; linear interpolation is exact for it.
            (
                "ramp",
                Box::new(move |u| c + k * u),
                k / MAP as f64 * 0.5f64.powf(bits + 1.0),
            ),
            // A quadratic: the weights' rounding with the largest slope 2k, bilinear
            // interpolation between texel centres (D''/8 per texel², 2k/8/MAP²) and the
            // tessellation's chord sag, k·Δu²/4 over a triangle of u-range Δu, which at the
            // largest level is at most two edge segments of a base triangle: Δu ≤ 2·(1/4)/L.
            (
                "quadratic",
                Box::new(move |u| c + k * u * u),
                2.0 * k / MAP as f64 * 0.5f64.powf(bits + 1.0)
                    + 2.0 * k / 8.0 / (MAP * MAP) as f64
                    + k * (0.5 / level).powi(2) / 4.0,
            ),
        ];
        for (name, d, delta_d) in &maps {
            let map = HeightMap::from_fn(MAP, MAP, Wrap::Clamp, |u, _| d(u as f64) as f32);
            let sc = plane(map, s as f32, [0.4, 2.2, 1.3], false);
            let view = FrameView::from_scene(&sc);
            let out = &render(&t, &sc, &[view], Method::Tess, fine_tess())[0];
            let (worst, n, analytic) = worst_over_bound(&view, out, s, d.as_ref(), *delta_d);
            eprintln!("tess {name}: worst |Δdepth| / bound = {worst:.3} over {n} pixels");
            assert!(n > 2000, "{name}: only {n} pixels see the plane");
            assert!(
                worst <= 1.0,
                "{name}: {worst:.2}× the bound{}",
                common::save_depth_failure(
                    &format!("tess_on_a_flat_plane_gives_the_analytic_depth/{name}"),
                    SIZE,
                    SIZE,
                    &out.depth,
                    &analytic
                )
            );
            if *name == "quadratic" {
                // The control: one level per edge leaves the chord of each base triangle,
                // sagging by up to k·(1/4)²/4 in D.
                let coarse = BaselineSettings {
                    px_per_edge: 1e6,
                    ..Default::default()
                };
                let out = &render(&t, &sc, &[view], Method::Tess, coarse)[0];
                let (worst, _, analytic) = worst_over_bound(&view, out, s, d.as_ref(), *delta_d);
                eprintln!("tess quadratic at level 1: {worst:.1}× the bound");
                assert!(
                    worst > 10.0,
                    "level 1 within {worst:.2}× the fine bound{}",
                    common::save_depth_failure(
                        "tess_on_a_flat_plane_gives_the_analytic_depth/quadratic_level_1",
                        SIZE,
                        SIZE,
                        &out.depth,
                        &analytic
                    )
                );
            }
        }
    }
    t.finish();
}

/// Pixels whose ray meets the inner sphere, and of them those that show no surface in front
/// of it (background, or the far side through a crack).
fn cracks(view: &FrameView, out: &RenderOutput, r_in: f32) -> (usize, usize) {
    let (w, h) = (view.width, view.height);
    let (mut bad, mut inside) = (0, 0);
    for py in 0..h {
        for px in 0..w {
            let (eye, d) = view.camera.pixel_ray(px, py, w, h);
            if let Some(z) = sphere_entry(eye.as_vec3(), d.as_vec3(), r_in) {
                inside += 1;
                let shown = out.depth[(py * w + px) as usize];
                // NaN or +inf (background) fail too.
                if shown.is_nan() || shown > z {
                    bad += 1;
                }
            }
        }
    }
    (bad, inside)
}

#[test]
fn tess_closed_sphere_has_no_cracks() {
    let t = common::gpu();
    {
        let sc = sphere_scene(false, 0.01, "affine");
        // The enclosed sphere's argument holds for the tessellated surface at any level: its
        // vertices are P(b) + s·D·N̂(b) with P(b) on a base triangle's plane, and a flat facet
        // between such points lies no nearer than that plane scaled by them.
        let r_in = inner_radius(&sc);
        let base = FrameView::from_scene(&sc);
        let mut seed = 2024u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            ((seed >> 40) as f32) / (1u64 << 24) as f32
        };
        let mut unit = move || loop {
            let v = Vec3::new(rnd(), rnd(), rnd()) * 2.0 - 1.0;
            if v.length_squared() > 0.01 && v.length_squared() <= 1.0 {
                break (v.normalize(), rnd());
            }
        };
        let views: Vec<FrameView> = (0..40)
            .map(|_| {
                let (dir, r) = unit();
                let (target, _) = unit();
                let mut v = base;
                v.camera.eye = (dir * (2.0 + 2.0 * r)).into();
                v.camera.target = (target * 0.3).into();
                v.camera.up = if dir.dot(Vec3::Y).abs() > 0.95 {
                    [1.0, 0.0, 0.0]
                } else {
                    [0.0, 1.0, 0.0]
                };
                v
            })
            .collect();
        // Levels vary per edge with distance here (4 px per edge at 64²), which is what a
        // crack needs: neighbours with different levels.
        let settings = BaselineSettings {
            px_per_edge: 4.0,
            ..Default::default()
        };
        let outs = render(&t, &sc, &views, Method::Tess, settings);
        for (v, out) in views.iter().zip(&outs) {
            let (bad, inside) = cracks(v, out, r_in);
            assert!(
                inside > 50,
                "view {:?} does not see the sphere",
                v.camera.eye
            );
            assert_eq!(
                bad, 0,
                "{bad} of {inside} pixels cracked from {:?}",
                v.camera.eye
            );
        }
        // The control: the plain base mesh lies inside the inner sphere (min D > 0), so the
        // same check must fail everywhere on it.
        let mut fl = FrameLoop::new(&t.device, 64, 64).unwrap();
        let mut mesh =
            tetradisp::render::mesh::MeshRenderer::new(&t.device, &fl.ring, &sc.mesh).unwrap();
        let out = fl.render_one(&mut mesh, &views[0]).unwrap();
        let (bad, inside) = cracks(&views[0], &out, r_in);
        assert!(bad * 2 > inside, "the plain mesh passes: {bad} of {inside}");
    }
    t.finish();
}

/// A smooth map (no ridge thinner than a step, so a linear search cannot skip a crossing).
fn waves() -> HeightMap {
    HeightMap::from_fn(MAP, MAP, Wrap::Clamp, |u, v| {
        0.5 + 0.3 * (u * 9.0).sin() * (v * 7.0).cos()
    })
}

#[test]
fn pom_on_a_flat_plane_from_above_equals_the_exact_depth_within_a_step() {
    let t = common::gpu();
    {
        let s = 0.12f32;
        let sc = plane(waves(), s, [0.25, 2.4, 0.35], false);
        let view = FrameView::from_scene(&sc);
        let steps = 16;
        let settings = BaselineSettings {
            pom_min: steps,
            pom_max: steps,
            pom_refine: PomRefine::Secant,
            ..Default::default()
        };
        let pom = &render(&t, &sc, &[view], Method::Pom, settings)[0];
        let heights = sc.heights.as_ref().unwrap();
        let shell = Shell::for_scene(&sc, None).unwrap();
        let exact = ExactReference::new(&shell, heights, None).render(&view);
        // One linear step spans (h_top − h_bottom)/steps of height, s·Δh/steps/|d·N| of view
        // depth along a ray of direction d (view depth z ↦ eye + z·d); the secant root and the
        // true one share the bracketing step.
        let dh = (0..shell.vertices.len() / 2)
            .map(|i| shell.vertices[shell.vertices.len() / 2 + i].tex.z - shell.vertices[i].tex.z)
            .fold(0f32, f32::max) as f64;
        let (mut worst, mut n) = (0f64, 0);
        let check = |depth: &[f32], worst: &mut f64, n: &mut usize| {
            for py in 0..SIZE {
                for px in 0..SIZE {
                    let i = (py * SIZE + px) as usize;
                    let (a, b) = (exact.depth[i] as f64, depth[i] as f64);
                    if !(a.is_finite() && b.is_finite()) {
                        continue;
                    }
                    let (_, d) = view.camera.pixel_ray(px, py, SIZE, SIZE);
                    let bound = s as f64 * dh / steps as f64 / d.y.abs() + 1e-5 * a;
                    *worst = worst.max((a - b).abs() / bound);
                    *n += 1;
                }
            }
        };
        check(&pom.depth, &mut worst, &mut n);
        let covered = exact.depth.iter().filter(|z| z.is_finite()).count();
        eprintln!("pom: worst |Δdepth| / step bound = {worst:.3} over {n} of {covered} pixels");
        let saved = |what: &str, depth: &[f32]| {
            common::save_depth_failure(
                &format!(
                    "pom_on_a_flat_plane_from_above_equals_the_exact_depth_within_a_step/{what}"
                ),
                SIZE,
                SIZE,
                depth,
                &exact.depth,
            )
        };
        assert!(
            n * 10 > covered * 9,
            "pom covers only {n} of {covered} pixels{}",
            saved("pom", &pom.depth)
        );
        assert!(
            worst <= 1.0,
            "pom: {worst:.2}× the step bound{}",
            saved("pom", &pom.depth)
        );
        // The control: a 10 % thicker relief, drawn by POM, leaves the bound.
        let thicker = plane(waves(), s * 1.1, [0.25, 2.4, 0.35], false);
        let other = &render(
            &t,
            &thicker,
            &[FrameView::from_scene(&thicker)],
            Method::Pom,
            settings,
        )[0];
        let (mut worst, mut n) = (0f64, 0);
        check(&other.depth, &mut worst, &mut n);
        assert!(
            worst > 1.0,
            "a 10 % thicker relief stays within {worst:.2}× the bound{}",
            saved("thicker", &other.depth)
        );
    }
    t.finish();
}

#[test]
fn prism_on_a_flat_plane_equals_the_exact_reference_within_the_sample_spacing() {
    let t = common::gpu();
    {
        let sc = plane(waves(), 0.12, [1.3, 1.6, 1.7], true);
        let mut view = FrameView::from_scene(&sc);
        let n = 16u32;
        view.samples = Samples::Fixed(n);
        let prism = &render(&t, &sc, &[view], Method::Prism, BaselineSettings::default())[0];
        let heights = sc.heights.as_ref().unwrap();
        let shell = Shell::for_scene(&sc, None).unwrap();
        let exact = ExactReference::new(&shell, heights, None).render(&view);
        // The secant root lies in the bracketing sample interval, whose depth extent is at most
        // the longest segment through a prism over N − 1: its longest diagonal, bottom corner to
        // the opposite top corner.
        let longest = (0..shell.vertices.len() / 2)
            .flat_map(|i| (0..shell.vertices.len() / 2).map(move |j| (i, j)))
            .filter(|(i, j)| {
                let a = shell.vertices[*i].position;
                let b = shell.vertices[*j].position;
                (a - b).length() < 0.75 // vertices of one prism: the quads' diagonal is 0.71
            })
            .map(|(i, j)| {
                (shell.vertices[i].position - shell.vertices[shell.vertices.len() / 2 + j].position)
                    .length()
            })
            .fold(0f32, f32::max) as f64;
        let bound = longest / (n - 1) as f64;
        let e = depth_error(&exact.depth, &prism.depth, SIZE);
        eprintln!(
            "prism (loose shell): p99 {:.3e} (bound {bound:.3e}), coverage mismatch {:.3} %, {} holes",
            e.p99, e.coverage_mismatch_pct, e.holes
        );
        let saved = |what: &str, depth: &[f32], exact: &[f32]| {
            common::save_depth_failure(
                &format!(
                    "prism_on_a_flat_plane_equals_the_exact_reference_within_the_sample_spacing/{what}"
                ),
                SIZE,
                SIZE,
                depth,
                exact,
            )
        };
        assert!(
            e.p99 <= bound,
            "p99 {:.3e} over the bound {bound:.3e}{}",
            e.p99,
            saved("loose", &prism.depth, &exact.depth)
        );
        // Flat faces and affine maps: the entry and exit agree with the neighbours', so no ray
        // slips between prisms.
        assert_eq!(
            e.holes,
            0,
            "{} interior holes{}",
            e.holes,
            saved("loose", &prism.depth, &exact.depth)
        );
        // The control: with the tight shell the prism faces are not flat nor its maps affine,
        // the paper's reason to drop it; the same check must see it.
        let tight = plane(waves(), 0.12, [1.3, 1.6, 1.7], false);
        let prism = &render(
            &t,
            &tight,
            &[view],
            Method::Prism,
            BaselineSettings::default(),
        )[0];
        let shell = Shell::for_scene(&tight, None).unwrap();
        let exact =
            ExactReference::new(&shell, tight.heights.as_ref().unwrap(), None).render(&view);
        let e = depth_error(&exact.depth, &prism.depth, SIZE);
        eprintln!(
            "prism (tight shell): p99 {:.3e}, coverage mismatch {:.3} %, {} holes",
            e.p99, e.coverage_mismatch_pct, e.holes
        );
        assert!(
            e.holes > 0 || e.p99 > bound,
            "the tight shell's non-flat prisms pass too{}",
            saved("tight", &prism.depth, &exact.depth)
        );
    }
    t.finish();
}
