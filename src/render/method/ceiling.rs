//! `ceiling`: the ceiling. In place of the shell, one full-screen layer (two
//! triangles) whose every pixel carries the segment from height 1 down to 0 while u advances
//! 4 texels of the map's width (a segment as long as the presets' tetrahedra give a 45° ray),
//! uv spanning the map across the screen. The same ray-cast shader as `tetra` then runs
//! exactly once per pixel, with no triangle setup to speak of: the cost floor of a frame,
//! which `perf frames` divides the other methods' frames by.

use crate::gpu::frames::Frame;
use crate::layout::PtVertex;
use crate::pt::DecomposeCounts;
use crate::render::method::{
    tetra, BuildContext, Draw, DrawCount, DrawMethod, MethodId, PrepareContext, Prepared,
};
use crate::render::FrameView;

pub struct CeilingProbe {
    map_width: u32,
}

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    Ok(Box::new(CeilingProbe {
        map_width: ctx.map_width,
    }))
}

impl DrawMethod for CeilingProbe {
    fn id(&self) -> MethodId {
        MethodId::Ceiling
    }

    fn prepare(
        &mut self,
        ctx: PrepareContext<'_>,
        frame: &mut Frame,
        _view: &FrameView,
    ) -> crate::Result<Prepared> {
        let du = 4.0 / self.map_width.max(1) as f32;
        let vertices = frame.stage::<PtVertex>(4)?;
        for (k, v) in vertices.data.iter_mut().enumerate() {
            let (x, y) = ((k & 1) as f32, (k >> 1) as f32);
            let (u, vv) = (x * (1.0 - du), y);
            *v = PtVertex {
                clip: [x * 2.0 - 1.0, y * 2.0 - 1.0, 0.5, 1.0],
                front_tex: [u, vv, 1.0],
                back_w: 1.0,
                back_tex: [u + du, vv, 0.0],
                sign: 1.0,
                grad_u: [1.0, 0.0, 0.0],
                grad_v: [0.0, 0.0, 1.0],
                grad_u_back: [1.0, 0.0, 0.0],
                grad_v_back: [0.0, 0.0, 1.0],
                // −2: not flat, and no prism's height range clips the layer's segment
                // (tetra.vert): it keeps its whole height 1 → 0.
                flat: -2.0,
                tetrahedron: 0,
            };
        }
        let indices = frame.stage::<u32>(6)?;
        indices.data.copy_from_slice(&[0, 1, 2, 1, 3, 2]);
        let raycast = tetra::raycast_pipeline(ctx.pipelines, ctx.variant)?;
        Ok(Prepared {
            counts: DecomposeCounts {
                tetrahedra: 1,
                class1: 1,
                triangles: 2,
                vertices: 4,
                ..Default::default()
            },
            reused: false,
            draws: std::iter::once(Draw {
                pipeline: raycast,
                vertices: vertices.region,
                indices: Some(indices.region),
                count: DrawCount::Indexed { count: 6, chunk: 6 },
                push: None,
            })
            .collect(),
        })
    }
}
