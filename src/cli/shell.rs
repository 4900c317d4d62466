//! `tetradisp shell`: build a scene's shell and print its statistics.

use crate::cli::{load_scene, SceneArgs};
use crate::shell::Shell;
use crate::{Error, Result};

pub fn run(args: &SceneArgs) -> Result<()> {
    let scene = load_scene(args, "crater")?;
    let shell = Shell::for_scene(&scene, None)
        .ok_or_else(|| Error::input(format!("scene {} has no displacement", scene.name)))?;
    let st = &shell.stats;
    crate::say!(
        "{}: {} triangles, {} prisms, {} tetrahedra, shell volume {:.6} (bounds: {}), mean thickness {:.6}, built in {:.3} ms",
        scene.name,
        st.triangles,
        st.prisms,
        st.tetrahedra,
        st.volume,
        if scene.desc.shell.loose { "loose [0,1]" } else { "tight" },
        st.mean_thickness,
        st.build_ms
    );
    if !shell.handover.is_empty() {
        // What mapping the points beyond an edge by the prism's own map would err, and what
        // the ray cast's fitted hand-over errs instead (f = h − D, height units).
        let max = |f: fn(&crate::shell::handover_fit::PrismHandover) -> f32| {
            shell.handover.iter().map(f).fold(0.0, f32::max)
        };
        let fitted: usize = shell
            .handover
            .iter()
            .map(|h| h.edges.iter().flatten().count())
            .sum();
        crate::say!(
            "  smooth mapping hand-over: {fitted} edges fitted; beyond an edge the prism's own map errs by up to {:.2e} in h − D, the fit by {:.2e}",
            max(|h| h.margin),
            max(|h| h.residual)
        );
    }
    if scene.mesh_fixes.degenerate_triangles_dropped > 0 {
        crate::say!(
            "  dropped {} degenerate triangles",
            scene.mesh_fixes.degenerate_triangles_dropped
        );
    }
    Ok(())
}
