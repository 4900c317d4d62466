//! The colour of a hit against the exact reference's: every method that casts rays through the
//! shell's tetrahedra shades its hit as the reference does (Phong, two-sided, with the shading
//! frame at the hit). Depth tests do not see a wrong frame: `tetra` interpolated the front
//! point's until 2026-12-24 with its depth within 1e-5·s, and lit near-grazing pixels of the
//! torus and head that the reference leaves in shadow (ꟻLIP 0.048 on torus, 9 darker pixels
//! on head, at this size). The traversal and the slab shade their hits in the ray cast by
//! default (`--shading auto`), the others in the resolve; the last tests hold the two ways to
//! the same image.

mod common;

use tetradisp::reference::exact::ExactReference;
use tetradisp::reference::metrics::{darker_pixels, flip_mean};
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::{FrameView, MethodId, RenderOptions, Shading, ShellRenderer};
use tetradisp::scene::Scene;
use tetradisp::shell::Shell;

const SIZE: u32 = 160;

/// Mean ꟻLIP against the exact reference. Where both hit the same surface their depths agree
/// to ~1e-5·s at the default rule, so the normals, and the 8-bit colours, agree to within 1/255,
/// which ꟻLIP scores ≲ 0.005; the rest is the few pixels whose hit differs (coverage mismatch
/// ≤ 0.05 %, each ≤ 0.9: ≤ 0.0005 of the mean). Measured: 0.0020 (head), 0.0044 (torus).
const FLIP_BOUND: f32 = 0.01;
/// Pixels darker than the reference by more than 0.25 luminance: neither preset has a colour
/// texture, so such a pixel is a lighting flip or a hit on another surface. The default rule
/// leaves none on either preset (nor does exact intersection); two allow for a grazing hit/miss
/// flip of another CPU's JIT (vector width, FMA contraction).
const DARKER_BOUND: usize = 2;

fn render(t: &common::GpuTest, sc: &Scene, method: MethodId) -> image::RgbaImage {
    let view = FrameView::from_scene(sc);
    let mut fl = FrameLoop::new(&t.device, SIZE, SIZE).unwrap();
    let mut r = ShellRenderer::for_scene(
        &t.device,
        &fl,
        sc,
        RenderOptions::for_device(&t.device).with_method(method),
        false,
    )
    .unwrap()
    .expect("the preset has displacement");
    fl.render_one(&mut r, &view).unwrap().color
}

fn preset(name: &str, scale: f32) -> Scene {
    let mut desc = tetradisp::scene::presets::scene(name).unwrap().desc;
    desc.render.width = SIZE;
    desc.render.height = SIZE;
    desc.displacement.as_mut().unwrap().scale *= scale;
    desc.build(name, std::path::Path::new(".")).unwrap()
}

/// Negative control: the same methods on a relief 10 % taller, against the reference of the
/// preset's own, exceed a bound.
#[test]
fn curved_presets_shade_their_hits_as_the_exact_reference() {
    let t = common::gpu();
    {
        // crater's base is flat: the slab draws it (`auto` shades its hits in the cast).
        // half-donut is left out: its hits agree as closely (p99 |Δdepth| 7e-7·s at this
        // size), but 56 % of its covered pixels, bright ones, round 1/255 away from the
        // reference's, which ꟻLIP scores 0.0097 in the mean: the bound's "≲ 0.005" is not
        // argued for that many.
        for name in ["head", "torus", "crater"] {
            let (methods, controls): (&[MethodId], &[MethodId]) =
                if name == "head" || name == "torus" {
                    (
                        &[MethodId::Tetra, MethodId::TetraGpu, MethodId::Traverse],
                        &[MethodId::Tetra, MethodId::Traverse],
                    )
                } else {
                    (&[MethodId::Slab], &[MethodId::Slab])
                };
            let sc = preset(name, 1.0);
            let view = FrameView::from_scene(&sc);
            let shell = Shell::for_scene(&sc, Some(view.entry_tolerance)).unwrap();
            let reference =
                ExactReference::new(&shell, sc.heights.as_ref().unwrap(), sc.texture.as_ref())
                    .render(&view)
                    .color;
            for &method in methods {
                let color = render(&t, &sc, method);
                let (flip, darker) = (
                    flip_mean(&reference, &color),
                    darker_pixels(&reference, &color, 0.25),
                );
                let m = method.info().name;
                assert!(
                    flip <= FLIP_BOUND && darker <= DARKER_BOUND,
                    "{name} {m}: FLIP {flip} (bound {FLIP_BOUND}), {darker} darker pixels \
                     (bound {DARKER_BOUND}){}",
                    common::save_color_failure(
                        &format!("curved_presets_shade_their_hits/{name}_{m}"),
                        &color,
                        &reference
                    )
                );
                eprintln!("{name} {m}: FLIP {flip:.5}, {darker} darker");
            }
            let taller = preset(name, 1.1);
            for &method in controls {
                let color = render(&t, &taller, method);
                let flip = flip_mean(&reference, &color);
                let darker = darker_pixels(&reference, &color, 0.25);
                assert!(
                    flip > FLIP_BOUND || darker > DARKER_BOUND,
                    "{name} {}: a 10 % taller relief went unnoticed (FLIP {flip}, {darker} \
                     darker)",
                    method.info().name
                );
                eprintln!(
                    "{name} {} ×1.1: FLIP {flip:.5}, {darker} darker",
                    method.info().name
                );
            }
        }
    }
    t.finish();
}

/// One frame of `method` with the hits shaded where `shading` says.
fn render_shaded(
    t: &common::GpuTest,
    sc: &Scene,
    view: &FrameView,
    method: MethodId,
    shading: Shading,
) -> tetradisp::render::frame_loop::RenderOutput {
    let mut fl = FrameLoop::new(&t.device, SIZE, SIZE).unwrap();
    let options = RenderOptions {
        shading,
        ..RenderOptions::for_device(&t.device).with_method(method)
    };
    let mut r = ShellRenderer::for_scene(&t.device, &fl, sc, options, false)
        .unwrap()
        .expect("the preset has displacement");
    fl.render_one(&mut r, view).unwrap()
}

/// The largest difference of any channel, in 8-bit steps, and the pixels that differ.
fn channel_difference(a: &image::RgbaImage, b: &image::RgbaImage) -> (u8, usize) {
    let mut worst = 0;
    let mut pixels = 0;
    for (p, q) in a.pixels().zip(b.pixels()) {
        let d =
            p.0.iter()
                .zip(q.0)
                .map(|(x, y)| x.abs_diff(y))
                .max()
                .unwrap();
        worst = worst.max(d);
        pixels += (d > 0) as usize;
    }
    (worst, pixels)
}

/// Shading a hit in the ray cast (`--shading forward`) instead of in the resolve changes no
/// depth bit (the march is the same; only what the fragment writes differs) and no colour
/// beyond what the G-buffer rounds: its octahedral normal of two 16-bit snorms is off by
/// ≲ 1e-4 rad (glsl/include/surface.glsl), and Phong's slope in the normal's angle is at most
/// diffuse + 2·shininess·specular per radian (the highlight's (r·v)^k), times the light's
/// colour. The sRGB encoding steepens a linear difference by at most 12.92 (its linear toe),
/// and each image rounds once more: one 8-bit step. The frame has no resolve pass, and
/// `auto` shades the methods of `MethodInfo::forward` in the cast. Negative control: the
/// forward frame with the light turned by 10° exceeds the bound.
#[test]
fn shading_in_the_ray_cast_is_the_resolve_s_image() {
    let t = common::gpu();
    let cases = [
        ("crater", MethodId::Slab),
        ("half-donut", MethodId::Slab),
        ("crater", MethodId::Pom),
        ("torus", MethodId::Traverse),
        ("head", MethodId::Tetra),
        ("crater", MethodId::Ceiling),
    ];
    for (name, method) in cases {
        let sc = preset(name, 1.0);
        let view = FrameView::from_scene(&sc);
        let l = view.light;
        let slope = l.diffuse + 2.0 * l.shininess * l.specular;
        let brightest = l.color.iter().fold(0.0f32, |a, &c| a.max(c));
        let bound = (1e-4 * slope * brightest * 12.92 * 255.0).ceil() as u8 + 1;
        let deferred = render_shaded(&t, &sc, &view, method, Shading::Deferred);
        let forward = render_shaded(&t, &sc, &view, method, Shading::Forward);
        let m = method.info().name;
        assert!(deferred.report.gpu_ms("resolve").is_some(), "{name} {m}");
        assert!(
            forward.report.gpu_ms("resolve").is_none(),
            "{name} {m}: a forward frame has no resolve pass"
        );
        let depth_bits = forward
            .depth
            .iter()
            .zip(&deferred.depth)
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert_eq!(depth_bits, 0, "{name} {m}: depths differ");
        let (worst, pixels) = channel_difference(&deferred.color, &forward.color);
        eprintln!(
            "{name} {m}: forward against deferred: {pixels} pixels differ, by at most \
             {worst} of 255 (bound {bound})"
        );
        assert!(
            worst <= bound,
            "{name} {m}: forward shading differs by {worst}/255 (bound {bound}){}",
            common::save_color_failure(
                &format!("shading_in_the_ray_cast/{name}_{m}"),
                &forward.color,
                &deferred.color
            )
        );
        let auto = render_shaded(&t, &sc, &view, method, Shading::Auto);
        assert_eq!(
            auto.report.gpu_ms("resolve").is_none(),
            method.info().forward,
            "{name} {m}: auto follows the method's row"
        );
        if method == MethodId::Slab {
            let mut turned = view;
            let d = glam::Vec3::from(l.direction);
            let axis = d.any_orthonormal_vector();
            turned.light.direction =
                (glam::Quat::from_axis_angle(axis, 10f32.to_radians()) * d).into();
            let moved = render_shaded(&t, &sc, &turned, method, Shading::Forward);
            let (worst, _) = channel_difference(&deferred.color, &moved.color);
            assert!(
                worst > bound,
                "{name} {m}: a light turned by 10° went unnoticed ({worst}/255)"
            );
        }
    }
    t.finish();
}

/// A colour texture's screen derivatives need the neighbours' final hits, which a lane of
/// the ray cast does not have: `--shading forward` is refused with the way out named, and
/// `auto` keeps the resolve there even for a method that shades in the cast elsewhere.
#[test]
fn forward_shading_is_refused_with_a_colour_texture() {
    let t = common::gpu();
    let sc = preset("earth", 1.0);
    assert!(sc.texture.is_some(), "earth has a colour texture");
    let fl = FrameLoop::new(&t.device, SIZE, SIZE).unwrap();
    let options = RenderOptions {
        shading: Shading::Forward,
        ..RenderOptions::for_device(&t.device).with_method(MethodId::Traverse)
    };
    let e = ShellRenderer::for_scene(&t.device, &fl, &sc, options, false)
        .err()
        .expect("forward shading with a colour texture is refused")
        .to_string();
    assert!(e.contains("--shading deferred"), "{e}");
    drop(fl);
    let view = FrameView::from_scene(&sc);
    let auto = render_shaded(&t, &sc, &view, MethodId::Traverse, Shading::Auto);
    assert!(auto.report.gpu_ms("resolve").is_some());
    t.finish();
}
