//! The draw methods as parts of one renderer core: switching the method of a live renderer
//! keeps the shared parts and draws what a renderer built for that method draws.

mod common;

use tetradisp::render::frame_loop::FrameLoop;
use tetradisp::render::{FrameView, MethodId, RenderOptions, ShellRenderer};
use tetradisp::scene::{presets, Scene};

fn crater(size: u32) -> Scene {
    let mut sc = presets::scene("crater").unwrap();
    sc.desc.render.width = size;
    sc.desc.render.height = size;
    sc
}

/// Every method the core draws (prism too: no preset's tight shell has a tetrahedron that
/// cannot hold a hit, so its shell is whole).
const SWITCHED: [MethodId; 9] = [
    MethodId::TetraGpu,
    MethodId::TetFaces,
    MethodId::Traverse,
    MethodId::Slab,
    MethodId::Tess,
    MethodId::Pom,
    MethodId::Prism,
    MethodId::Ceiling,
    MethodId::Tetra,
];

/// One renderer switched through the methods gives, per method, the depth of a renderer
/// built for it (bit for bit: the same shell, textures and pipelines' specialisation), and
/// the validation layer stays silent across the switches (descriptor rebinding while frames
/// are in flight would show there). Negative control: a switch that did nothing would keep
/// drawing tetra, and at least the three methods whose surfaces are not tetra's (tess, pom,
/// the ceiling's layer) differ from tetra's depth, so the equality can fail.
#[test]
fn switching_methods_keeps_the_shared_parts() {
    let t = common::gpu();
    let sc = crater(64);
    let view = FrameView::from_scene(&sc);
    {
        let mut fl = FrameLoop::new(&t.device, 64, 64).unwrap();
        let fresh = |fl: &mut FrameLoop, m: MethodId| {
            let o = RenderOptions::for_device(&t.device).with_method(m);
            let mut r = ShellRenderer::for_scene(&t.device, fl, &sc, o, false)
                .unwrap()
                .unwrap();
            fl.render_one(&mut r, &view).unwrap().depth
        };
        let mut live = ShellRenderer::for_scene(
            &t.device,
            &fl,
            &sc,
            RenderOptions::for_device(&t.device),
            false,
        )
        .unwrap()
        .unwrap();
        let tetra = fl.render_one(&mut live, &view).unwrap().depth;
        let mut unlike_tetra = Vec::new();
        for m in SWITCHED {
            live.set_method(m).unwrap();
            assert_eq!(live.method(), m);
            let switched = fl.render_one(&mut live, &view).unwrap().depth;
            let built = fresh(&mut fl, m);
            let same = switched
                .iter()
                .zip(&built)
                .all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(
                same,
                "{m}: the switched renderer's depth differs from a fresh one's"
            );
            if tetra
                .iter()
                .zip(&switched)
                .any(|(a, b)| a.to_bits() != b.to_bits())
            {
                unlike_tetra.push(m);
            }
        }
        assert!(
            tetradisp::shell::Shell::for_scene(&sc, Some(view.entry_tolerance))
                .is_some_and(|s| s.stats.empty_dropped == 0),
            "the shell is whole, as prism needs"
        );
        for m in [MethodId::Tess, MethodId::Pom, MethodId::Ceiling] {
            assert!(
                unlike_tetra.contains(&m),
                "{m} drew tetra's depth: {unlike_tetra:?}"
            );
        }
    }
    t.finish();
}
