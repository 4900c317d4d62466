//! `slab`: the shell of a flat base as one affine cell (`shell::slab`, glsl/slab.frag).
//! Built once: the shell's boundary faces, the cell's box as twelve triangles, and the
//! cell's map, uv rectangle, height range and frame as push constants. Per frame one draw
//! and no CPU work but a test of the eye against the box. Under `auto` and the exact rule,
//! the box's back faces: one fragment per pixel on twelve large triangles (llvmpipe shades
//! every 4×4 block a triangle touches, and the shell's small faces touched 1.7–2.0 blocks'
//! worth a covered pixel against 1.2–1.35 for the box), the segment from where the ray
//! enters the box (or the near plane), and the air above the relief passed by the air skip
//! or the exact walk's pyramid instead of samples. Under the paper's fixed N, whose N
//! samples span the whole segment, from outside the shell's boundary faces that face the
//! eye, so the segment starts where the ray enters the tight shell, at the top of the
//! relief beneath it; with the near plane in the box, the box again.

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::memory::Buffer;
use crate::gpu::pipeline::PipelineDesc;
use crate::gpu::shaders;
use crate::gpu::staging::Region;
use crate::layout::{NearVertex, SlabPush};
use crate::pt::DecomposeCounts;
use crate::render::method::{
    traverse, BuildContext, Draw, DrawCount, DrawMethod, Draws, MethodId, PrepareContext, Prepared,
    Push,
};
use crate::render::FrameView;
use crate::shell::adjacency;
use crate::shell::slab::{SlabCell, SMOOTH_REFUSED};

/// Slack of the air skip's node test (glsl/slab.frag, `air_skip`), in height units (the
/// map's [0, 1]). The walk through the pyramid's nodes and the march's samples compute the
/// ray's points apart, so rounding (t to ~1e-7 over a segment of up to ~10^3 cells) can put
/// a sample up to ~1e-4 cells inside the neighbour of the node it was tested in; the
/// bilinear sample there mixes that cell's texels with a weight ≤ 1e-4, so it lies within
/// 1e-4 of the node's range for texel steps up to the map's whole range. Ten times that
/// costs nothing: the skip ends 1e-3 of the relief's height early.
pub const NODE_SLACK: f32 = 1e-3;

pub struct Slab {
    cell_box: SlabCell,
    box_faces: Buffer,
    box_vertices: u32,
    shell_faces: Buffer,
    shell_vertices: u32,
    push: SlabPush,
}

/// The slab draws a flat base under the affine mapping (`shell::slab::flat_base`).
pub fn applies(scene: &crate::scene::Scene) -> Result<(), String> {
    if scene.desc.shell.mapping != crate::shell::Mapping::Affine {
        return Err(SMOOTH_REFUSED.into());
    }
    let prisms = crate::shell::mapping::prisms_of(&scene.mesh);
    let scale = crate::shell::geometric_scale(scene.scale(), &scene.mesh);
    crate::shell::slab::flat_base(&prisms, scale).map(|_| ())
}

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    let shell = ctx.shell;
    // The cell's heights are the prisms' ranges' union whether or not the march clips
    // (`--no-height-clip` turns off the air skip alone), so that both march one segment.
    let inflate = ctx.options.height_range_inflate;
    let cell = SlabCell::of(shell, |p| shell.clip_range(p, Some(inflate))).map_err(|why| {
        crate::Error::input(format!(
            "--mode slab draws the shell of a flat base as one cell, and this one is not: \
             {why}. The traversal (--mode traverse) or the projected tetrahedra (--mode \
             tetra) draw it"
        ))
    })?;
    // The frame is the same at every vertex (`SlabCell::of`).
    let frame = shell.frames[0];
    let push = SlabPush {
        tex_rows: [0, 1, 2].map(|r| cell.world_to_tex.row(r).as_vec4().to_array()),
        uv_rect: cell.uv_rect,
        grad_u_sign: frame.grad_u.extend(frame.sign).to_array(),
        grad_v: frame.grad_v.extend(0.0).to_array(),
        h_range: [cell.h_range.0, cell.h_range.1],
        air_skip: u32::from(ctx.options.height_clip),
        node_slack: NODE_SLACK + inflate,
    };
    let box_verts: Vec<NearVertex> = cell
        .triangles()
        .iter()
        .flatten()
        .map(|p| NearVertex {
            position: (*p).into(),
            tet: 0,
        })
        .collect();
    let shell_verts: Vec<NearVertex> = adjacency::boundary_faces(&adjacency::neighbours(shell))
        .into_iter()
        .flat_map(|(ti, m)| traverse::face(shell, ti, m as usize))
        .collect();
    let vertex_buffer = |verts: &[NearVertex], name: &str| {
        Buffer::with_data(
            ctx.device,
            bytemuck::cast_slice(verts),
            vk::BufferUsageFlags::VERTEX_BUFFER,
            name,
        )
    };
    Ok(Box::new(Slab {
        box_faces: vertex_buffer(&box_verts, "slab box faces")?,
        box_vertices: box_verts.len() as u32,
        shell_faces: vertex_buffer(&shell_verts, "slab shell boundary faces")?,
        shell_vertices: shell_verts.len() as u32,
        push,
        cell_box: cell,
    }))
}

impl DrawMethod for Slab {
    fn id(&self) -> MethodId {
        MethodId::Slab
    }

    fn prepare(
        &mut self,
        ctx: PrepareContext<'_>,
        _frame: &mut Frame,
        view: &FrameView,
    ) -> crate::Result<Prepared> {
        // The near plane's corners (reverse-Z: depth 1) and the eye: where one of the box's
        // planes has them all outside, no ray starts inside the box, so every ray that meets
        // the shell enters it through a boundary face turned towards the eye.
        let clip_to_world = view.view_proj().inverse();
        let mut near = [view.camera.eye(); 5];
        for (k, c) in near.iter_mut().skip(1).enumerate() {
            let (x, y) = ((k & 1) as f32 * 2.0 - 1.0, (k >> 1) as f32 * 2.0 - 1.0);
            *c = clip_to_world.project_point3(glam::Vec3::new(x, y, 1.0));
        }
        let from_outside = self.cell_box.separated_from(&near);
        // The faces only where the rule spends a fixed N on the whole segment; `auto` and
        // the exact rule pass the box's air without samples, on one fragment a pixel.
        let faces = matches!(view.samples, crate::scene::Samples::Fixed(_)) && from_outside;
        let (stage, buffer, count) = if faces {
            ("slab shell faces", &self.shell_faces, self.shell_vertices)
        } else {
            ("slab box back faces", &self.box_faces, self.box_vertices)
        };
        let pipeline = ctx.pipelines.get(stage, ctx.variant, |name| {
            let mut desc = PipelineDesc::new(name, shaders::TETRA_NEAR_VERT, shaders::SLAB_FRAG)
                .vertices::<NearVertex>();
            desc.push_constant_bytes = std::mem::size_of::<SlabPush>() as u32;
            desc.cull_mode = if faces {
                vk::CullModeFlags::BACK
            } else {
                vk::CullModeFlags::FRONT
            };
            desc
        })?;
        let mut draws = Draws::default();
        draws.push(Draw {
            pipeline,
            vertices: Region::whole(buffer),
            indices: None,
            count: DrawCount::Vertices(count),
            push: Some(Push::Slab(self.push)),
        });
        Ok(Prepared {
            counts: DecomposeCounts {
                tetrahedra: ctx.shell.tetrahedra.len(),
                near: usize::from(!from_outside),
                ..Default::default()
            },
            reused: false,
            draws,
        })
    }
}
