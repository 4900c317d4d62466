//! The colour of a hit against the exact reference's: every method that casts rays through the
//! shell's tetrahedra shades its hit as the reference does (Phong, two-sided, with the shading
//! frame at the hit). Depth tests do not see a wrong frame: `tetra` interpolated the front
//! point's until 2026-12-24 with its depth within 1e-5·s, and lit near-grazing pixels of the
//! torus and head that the reference leaves in shadow (ꟻLIP 0.048 on torus, 9 darker pixels
//! on head, at this size).

mod common;

use tetradisp::reference::exact::ExactReference;
use tetradisp::reference::metrics::{darker_pixels, flip_mean};
use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::{FrameView, MethodId, RenderOptions, ShellRenderer};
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
        for name in ["head", "torus"] {
            let sc = preset(name, 1.0);
            let view = FrameView::from_scene(&sc);
            let shell = Shell::for_scene(&sc, Some(view.entry_tolerance)).unwrap();
            let reference =
                ExactReference::new(&shell, sc.heights.as_ref().unwrap(), sc.texture.as_ref())
                    .render(&view)
                    .color;
            for method in [MethodId::Tetra, MethodId::TetraGpu, MethodId::Traverse] {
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
            for method in [MethodId::Tetra, MethodId::Traverse] {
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
