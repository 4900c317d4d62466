//! `traverse`: the single-pass tetrahedral traversal (glsl/traverse.frag). Built
//! once per shell: the face adjacency (`shell::adjacency`) and the boundary faces as
//! triangles. Per frame only the tetrahedra the near plane cuts are found on the CPU (a
//! projection of w alone) and staged as their four faces; nothing is decomposed.

use std::sync::Arc;

use ash::vk;
use glam::{Vec3, Vec4};

use crate::gpu::frames::Frame;
use crate::gpu::memory::Buffer;
use crate::gpu::pipeline::PipelineDesc;
use crate::gpu::shaders;
use crate::gpu::staging::Region;
use crate::gpu::texel_buffer::TexelBuffer;
use crate::gpu::{Device, GpuError};
use crate::layout::NearVertex;
use crate::pt::DecomposeCounts;
use crate::render::core::InnerLayerDraw;
use crate::render::method::tet_table::TetTable;
use crate::render::method::{
    BuildContext, Draw, DrawCount, DrawMethod, Draws, MethodBindings, MethodId, PrepareContext,
    Prepared,
};
use crate::render::FrameView;
use crate::shell::adjacency;
use crate::shell::inner_layer::{layer, InnerLayer, Layer};
use crate::shell::tetra::FACES;
use crate::shell::Shell;

/// Marks a boundary face's entry in the shader's adjacency table.
const BOUNDARY_BIT: u32 = 1 << 31;

pub struct Traversal {
    boundary: Buffer,
    pub boundary_vertices: u32,
    /// The faces off the inner layer (the first ones in `boundary`).
    not_inner_vertices: u32,
    /// Where the shell closes a volume off, its inner layer (whose faces need no drawing
    /// while the eye lies outside it and the near plane cuts no tetrahedron).
    inner_layer: Option<InnerLayer>,
    /// `InnerLayerDraw::Never`: left undrawn whatever the eye's side (a diagnostic).
    inner_never: bool,
    pub neighbours: TexelBuffer,
    /// Per-frame scratch of the near-plane cut, kept so a frame allocates nothing: each shell
    /// vertex's clip w, and the tetrahedra cut.
    clip_w: Vec<f32>,
    cut: Vec<u32>,
}

/// The three vertices of tetrahedron `ti`'s outward face `m`.
pub(crate) fn face(shell: &Shell, ti: u32, m: usize) -> [NearVertex; 3] {
    let t = &shell.tetrahedra[ti as usize];
    FACES[m].map(|k| NearVertex {
        position: shell.vertices[t[k] as usize].position.into(),
        tet: ti,
    })
}

impl Traversal {
    pub fn new(
        device: &Arc<Device>,
        shell: &Shell,
        positions: Option<&[Vec3]>,
        inner_layer: InnerLayerDraw,
    ) -> Result<Self, GpuError> {
        let neighbours = adjacency::neighbours(shell);
        let mut faces = adjacency::boundary_faces(&neighbours);
        // The inner layer's faces last, so that the others can be drawn alone (InnerLayer: a
        // closed shell seen from outside needs no walk from its inner layer); where all are
        // drawn, the outer layer's walks tend to write a pixel's hit before the walks behind
        // it start (the rasteriser keeps primitive order per pixel), for the nearest-hit
        // early-out where it is on.
        faces.sort_by_key(|&f| layer(shell, f));
        let not_inner = faces.partition_point(|&f| layer(shell, f) != Layer::Inner);
        let inner_never = inner_layer == InnerLayerDraw::Never;
        let inner_layer = (inner_layer != InnerLayerDraw::Draw)
            .then(|| InnerLayer::of(shell, &faces, positions))
            .flatten();
        let mut verts = Vec::with_capacity(faces.len() * 3);
        for &(ti, m) in &faces {
            verts.extend(face(shell, ti, m as usize));
        }
        // The table the shader reads: per tetrahedron its four entries, where a boundary face
        // is `BOUNDARY_BIT | row` of its edge-adjacent boundary faces, appended after the
        // tetrahedra (glsl/traverse.frag).
        let edges = adjacency::boundary_edge_neighbours(shell, &faces);
        let rows = neighbours.len() as u32;
        let mut words: Vec<[u32; 4]> = neighbours;
        for (b, &(ti, m)) in faces.iter().enumerate() {
            words[ti as usize][m as usize] = BOUNDARY_BIT | (rows + b as u32);
        }
        words.extend(
            edges
                .iter()
                .map(|e| [e[0], e[1], e[2], adjacency::BOUNDARY]),
        );
        if words.is_empty() {
            words.push([adjacency::BOUNDARY; 4]);
        }
        Ok(Self {
            boundary: Buffer::with_data(
                device,
                bytemuck::cast_slice(&verts),
                vk::BufferUsageFlags::VERTEX_BUFFER,
                "traversal boundary faces",
            )?,
            boundary_vertices: verts.len() as u32,
            not_inner_vertices: 3 * not_inner as u32,
            inner_layer,
            inner_never,
            neighbours: TexelBuffer::with_data(
                device,
                bytemuck::cast_slice(&words),
                "traversal face adjacency",
            )?,
            clip_w: Vec::new(),
            cut: Vec::new(),
        })
    }

    pub fn boundary(&self) -> Region {
        Region::whole(&self.boundary)
    }

    /// How many of the boundary faces' vertices a frame with its eye at `eye` and `cut`
    /// tetrahedra at the near plane draws: all but the inner layer's where the shell is closed,
    /// the near plane cuts nothing (so the eye is in no tetrahedron) and the eye lies outside
    /// the inner layer (or always, with `InnerLayerDraw::Never`); all of them otherwise.
    pub fn boundary_vertices_for(&mut self, eye: Vec3, cut: usize) -> u32 {
        let skip = self
            .inner_layer
            .as_mut()
            .is_some_and(|inner| self.inner_never || (cut == 0 && !inner.encloses(eye)));
        if skip {
            self.not_inner_vertices
        } else {
            self.boundary_vertices
        }
    }

    /// Stages the four faces of every tetrahedron with a vertex in front of the near plane
    /// (their walks start inside the shell); returns the region and the tetrahedron count.
    pub fn stage_near(
        &mut self,
        frame: &mut Frame,
        shell: &Shell,
        view: &FrameView,
    ) -> Result<(Region, usize), GpuError> {
        let row_w = view.view_proj().row(3);
        let near = view.camera.near;
        self.clip_w.clear();
        self.clip_w.extend(
            shell
                .vertices
                .iter()
                .map(|v| row_w.dot(Vec4::from((v.position, 1.0)))),
        );
        let w = &self.clip_w;
        // Negated on purpose, as pt::classify: a NaN w takes the near path too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let cut_here = |t: &[u32; 4]| t.iter().any(|&k| !(w[k as usize] >= near));
        self.cut.clear();
        self.cut.extend(
            shell
                .tetrahedra
                .iter()
                .enumerate()
                .filter(|(_, t)| cut_here(t))
                .map(|(i, _)| i as u32),
        );
        if self.cut.is_empty() {
            return Ok((Region::EMPTY, 0));
        }
        // Written straight into the frame's staging memory (four faces per tetrahedron).
        let staged = frame.stage::<NearVertex>(self.cut.len() * 12)?;
        for (faces, &ti) in staged.data.chunks_exact_mut(12).zip(&self.cut) {
            for (m, out) in faces.chunks_exact_mut(3).enumerate() {
                out.copy_from_slice(&face(shell, ti, m));
            }
        }
        Ok((staged.region, self.cut.len()))
    }
}

/// The method: the walk's static tables and the near-plane path's tetrahedron table.
pub struct Traverse {
    traversal: Traversal,
    table: TetTable,
}

/// The traversal walks an oriented manifold mesh (`scene::walkable`).
pub fn applies(scene: &crate::scene::Scene) -> Result<(), String> {
    crate::scene::walkable::defect(&scene.mesh).map_or(Ok(()), Err)
}

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    // A renderer built from a bare shell (tests) has no mesh to check; its shell is the
    // generators' own, which are walkable.
    if let Some(why) = ctx.mesh.and_then(crate::scene::walkable::defect) {
        return Err(crate::Error::input(format!(
            "--mode traverse walks the shell across shared faces, which needs an oriented \
             manifold mesh, and this one is not: {why}. The projected tetrahedra \
             (--mode tetra) draw it"
        )));
    }
    let tets = ctx.shell.tetrahedra.len();
    // The tetrahedron table, the adjacency (16 B a tetrahedron) and at most all four faces
    // of every tetrahedron as boundary (4 × 3 × 16 B).
    ctx.device.check_budget(
        TetTable::bytes(tets) + tets as u64 * (16 + 192),
        &format!("the traversal of a shell of {tets} tetrahedra"),
    )?;
    Ok(Box::new(Traverse {
        traversal: Traversal::new(
            ctx.device,
            ctx.shell,
            ctx.mesh.map(|m| m.positions.as_slice()),
            ctx.options.inner_layer,
        )?,
        table: TetTable::new(ctx.device, ctx.shell, ctx.options.height_clip_inflate())?,
    }))
}

impl DrawMethod for Traverse {
    fn id(&self) -> MethodId {
        MethodId::Traverse
    }

    fn prepare(
        &mut self,
        ctx: PrepareContext<'_>,
        frame: &mut Frame,
        view: &FrameView,
    ) -> crate::Result<Prepared> {
        let mut pipelines = [None; 2];
        for (k, near) in [false, true].into_iter().enumerate() {
            let stage = if near {
                "tetra traverse near-plane"
            } else {
                "tetra traverse boundary"
            };
            pipelines[k] = Some(ctx.pipelines.get(stage, ctx.variant, |name| {
                let mut desc =
                    PipelineDesc::new(name, shaders::TETRA_NEAR_VERT, shaders::TRAVERSE_FRAG)
                        .vertices::<NearVertex>();
                // Boundary faces turned towards the eye start the walks from outside; the
                // cut tetrahedra's faces turned away (one per pixel of each) from inside.
                desc.cull_mode = if near {
                    vk::CullModeFlags::FRONT
                } else {
                    vk::CullModeFlags::BACK
                };
                desc
            })?);
        }
        let [Some(boundary), Some(near)] = pipelines else {
            unreachable!("both pipelines were built above")
        };
        frame.cpu().begin("near-plane cut");
        let staged = self.traversal.stage_near(frame, ctx.shell, view);
        frame.cpu().end();
        let (near_faces, cut) = staged?;
        let boundary_vertices = self.traversal.boundary_vertices_for(view.camera.eye(), cut);
        let mut draws = Draws::default();
        for (pipeline, vertices, count) in [
            (boundary, self.traversal.boundary(), boundary_vertices),
            (near, near_faces, 12 * cut as u32),
        ] {
            if count > 0 {
                draws.push(Draw {
                    pipeline,
                    vertices,
                    indices: None,
                    count: DrawCount::Vertices(count),
                    push: None,
                });
            }
        }
        Ok(Prepared {
            counts: DecomposeCounts {
                tetrahedra: ctx.shell.tetrahedra.len(),
                near: cut,
                ..Default::default()
            },
            reused: false,
            draws,
        })
    }

    fn bindings(&self) -> MethodBindings {
        MethodBindings {
            tetrahedra: Some(self.table.view()),
            neighbours: Some(self.traversal.neighbours.view()),
        }
    }
}
