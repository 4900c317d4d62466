//! `ceiling`: the ceiling. In place of the shell, one full-screen layer (two
//! triangles) whose every pixel carries the segment from height 1 down to 0 while u advances
//! 4 texels of the map's width (a segment as long as the presets' tetrahedra give a 45° ray),
//! uv spanning the map across the screen. The same ray-cast shader as `tetra` then runs
//! exactly once per pixel, with no triangle setup to speak of: the cost floor of a frame,
//! which `perf frames` divides the other methods' frames by.
//!
//! `CeilingShape` reshapes the layer without changing its pixels' work: cut into a grid of
//! small triangles it prices the partial 4×4 blocks of a method drawn on small faces, and a
//! longer segment takes a method's samples a pixel, so that a method's distance from the
//! ceiling splits into rasterisation, samples and the rest.

use crate::gpu::frames::Frame;
use crate::layout::PtVertex;
use crate::pt::DecomposeCounts;
use crate::render::method::{
    tetra, BuildContext, Draw, DrawCount, DrawMethod, MethodId, PrepareContext, Prepared,
};
use crate::render::{CeilingShape, FrameView};

pub struct CeilingProbe {
    map_width: u32,
    shape: CeilingShape,
}

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    Ok(Box::new(CeilingProbe {
        map_width: ctx.map_width,
        shape: ctx.options.ceiling,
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
        let du = self.shape.texels / self.map_width.max(1) as f32;
        // (g + 1)² grid points over the screen, the layer's attributes affine in them, so
        // every pixel carries the same segment whichever square it falls in.
        let g = self.shape.grid as usize;
        let n = g + 1;
        let vertices = frame.stage::<PtVertex>(n * n)?;
        for (k, v) in vertices.data.iter_mut().enumerate() {
            let (x, y) = ((k % n) as f32 / g as f32, (k / n) as f32 / g as f32);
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
        let count = 6 * g * g;
        let indices = frame.stage::<u32>(count)?;
        for (square, out) in indices.data.chunks_exact_mut(6).enumerate() {
            let corner = (square / g * n + square % g) as u32;
            let (right, up) = (corner + 1, corner + n as u32);
            out.copy_from_slice(&[corner, right, up, right, up + 1, up]);
        }
        let raycast = tetra::raycast_pipeline(ctx.pipelines, ctx.variant)?;
        Ok(Prepared {
            counts: DecomposeCounts {
                tetrahedra: 1,
                class1: 1,
                triangles: 2 * g * g,
                vertices: n * n,
                ..Default::default()
            },
            reused: false,
            draws: std::iter::once(Draw {
                pipeline: raycast,
                vertices: vertices.region,
                indices: Some(indices.region),
                count: DrawCount::Indexed {
                    count: count as u32,
                    chunk: count as u32,
                },
                push: None,
            })
            .collect(),
        })
    }
}
