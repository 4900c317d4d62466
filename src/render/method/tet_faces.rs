//! `tet-faces`: every tetrahedron drawn as its four faces, with no per-frame work at all. Of
//! each tetrahedron only the faces turned away from the eye survive culling, one fragment per
//! covered pixel, and the fragment shader intersects the view ray with the tetrahedron's four
//! planes (glsl/tetra_near.frag, the projected tetrahedra's near-plane path) before it
//! marches. The CPU decomposition's cost moves to the rasteriser: four triangles a
//! tetrahedron instead of the 3–4 the projection emits for the visible ones only.

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::memory::Buffer;
use crate::gpu::staging::Region;
use crate::layout::NearVertex;
use crate::pt::DecomposeCounts;
use crate::render::method::tet_table::TetTable;
use crate::render::method::{
    BuildContext, Draw, DrawCount, DrawMethod, MethodBindings, MethodId, PrepareContext, Prepared,
};
use crate::render::FrameView;
use crate::shell::tetra::FACES;

pub struct TetFaces {
    faces: Buffer,
    vertex_count: u32,
    table: TetTable,
}

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    let shell = ctx.shell;
    let tets = shell.tetrahedra.len();
    ctx.device.check_budget(
        TetTable::bytes(tets) + tets as u64 * 12 * std::mem::size_of::<NearVertex>() as u64,
        &format!("the faces of a shell of {tets} tetrahedra"),
    )?;
    let vertices: Vec<NearVertex> = shell
        .tetrahedra
        .iter()
        .enumerate()
        .flat_map(|(ti, t)| {
            FACES.iter().flat_map(move |face| {
                face.map(|k| NearVertex {
                    position: shell.vertices[t[k] as usize].position.into(),
                    tet: ti as u32,
                })
            })
        })
        .collect();
    Ok(Box::new(TetFaces {
        faces: Buffer::with_data(
            ctx.device,
            bytemuck::cast_slice(&vertices),
            vk::BufferUsageFlags::VERTEX_BUFFER,
            "tetrahedron faces",
        )?,
        vertex_count: vertices.len() as u32,
        table: TetTable::new(ctx.device, shell, ctx.options.height_clip_inflate())?,
    }))
}

impl DrawMethod for TetFaces {
    fn id(&self) -> MethodId {
        MethodId::TetFaces
    }

    fn prepare(
        &mut self,
        ctx: PrepareContext<'_>,
        _frame: &mut Frame,
        _view: &FrameView,
    ) -> crate::Result<Prepared> {
        // The near-plane path's pipeline: the same stages and culling (faces turned away).
        let (_, near) = crate::render::method::tetra::pipelines(ctx.pipelines, ctx.variant)?;
        let draws = (self.vertex_count > 0)
            .then(|| Draw {
                pipeline: near,
                vertices: Region::whole(&self.faces),
                indices: None,
                count: DrawCount::Vertices(self.vertex_count),
                push: None,
            })
            .into_iter()
            .collect();
        Ok(Prepared {
            counts: DecomposeCounts {
                tetrahedra: ctx.shell.tetrahedra.len(),
                near: ctx.shell.tetrahedra.len(),
                ..Default::default()
            },
            reused: false,
            draws,
        })
    }

    fn bindings(&self) -> MethodBindings {
        MethodBindings::tetrahedra(&self.table)
    }
}
