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
use crate::shell::tetra::FACES;
use crate::shell::Shell;

/// Marks a boundary face's entry in the shader's adjacency table.
const BOUNDARY_BIT: u32 = 1 << 31;

pub struct Traversal {
    boundary: Buffer,
    pub boundary_vertices: u32,
    /// The faces off the inner layer (the first ones in `boundary`).
    not_inner_vertices: u32,
    /// Where the shell is closed, its inner layer (whose faces need no drawing while the eye
    /// lies outside it and the near plane cuts no tetrahedron).
    inner_layer: Option<InnerLayer>,
    pub neighbours: TexelBuffer,
    /// Per-frame scratch of the near-plane cut, kept so a frame allocates nothing: each shell
    /// vertex's clip w, and the tetrahedra cut.
    clip_w: Vec<f32>,
    cut: Vec<u32>,
}

/// The three vertices of tetrahedron `ti`'s outward face `m`.
fn face(shell: &Shell, ti: u32, m: usize) -> [NearVertex; 3] {
    let t = &shell.tetrahedra[ti as usize];
    FACES[m].map(|k| NearVertex {
        position: shell.vertices[t[k] as usize].position.into(),
        tet: ti,
    })
}

/// Where a boundary face lies: on the shell's outer layer (the top for an outward
/// displacement, the base for an inward one), on neither (a side wall at an open mesh's rim
/// or a texture seam; every face of a shell built from parts, which has no layers), or on
/// its inner layer; in the order the boundary faces are drawn. Shell vertices are n base
/// vertices, then their n top vertices.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
enum Layer {
    Outer,
    Side,
    Inner,
}

fn layer(shell: &Shell, (ti, m): (u32, u32)) -> Layer {
    let n = shell.base_vertex_count() as u32;
    if shell.vertices.len() as u32 != 2 * n {
        return Layer::Side;
    }
    let t = &shell.tetrahedra[ti as usize];
    let on_top = FACES[m as usize].map(|k| t[k] >= n);
    let outer_is_top = shell.geometric_scale >= 0.0;
    if on_top.iter().all(|&top| top == outer_is_top) {
        Layer::Outer
    } else if on_top.iter().all(|&top| top != outer_is_top) {
        Layer::Inner
    } else {
        Layer::Side
    }
}

/// Whether every side wall among the boundary `faces` stands on a texture seam: there the
/// mesh's vertices are duplicated for their uvs, so the shell's faces across the seam are
/// boundary faces of the adjacency although the surface goes on, whereas an open mesh's rim
/// has walls on one side only. A wall is half of its base edge's quad (either diagonal,
/// chosen per prism by vertex index); the edge stands on a seam when walls also rise from
/// another edge of the mesh with the same ends. Seam duplicates need not be bit-equal (a
/// generated torus evaluates its seam at 0 and 2π), so the ends are compared within
/// `SEAM_TOLERANCE` of the mesh's extent. `positions` are the base mesh's (None: a shell
/// without its mesh, taken as open).
fn side_walls_on_seams(shell: &Shell, faces: &[(u32, u32)], positions: Option<&[Vec3]>) -> bool {
    // f32 rounding of a closed-form seam (~1e-7 relative), with room to spare, and far below
    // any real mesh's edge length.
    const SEAM_TOLERANCE: f32 = 1e-5;
    let Some(positions) = positions else {
        return false;
    };
    let n = shell.base_vertex_count();
    if positions.len() != n {
        return false;
    }
    let mut edges: Vec<[u32; 2]> = Vec::new();
    for &(ti, m) in faces {
        if layer(shell, (ti, m)) != Layer::Side {
            continue;
        }
        let t = &shell.tetrahedra[ti as usize];
        let mut base = FACES[m as usize].map(|k| t[k] % n as u32);
        base.sort_unstable();
        let Some(edge) = (base[0] == base[1])
            .then_some([base[1], base[2]])
            .or((base[1] == base[2]).then_some([base[0], base[1]]))
        else {
            return false;
        };
        if !edges.contains(&edge) {
            edges.push(edge);
        }
    }
    let (lo, hi) = positions
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let tolerance = SEAM_TOLERANCE * (hi - lo).length();
    let same = |a: u32, b: u32| positions[a as usize].distance(positions[b as usize]) <= tolerance;
    edges.iter().all(|&[a, b]| {
        edges.iter().any(|&[c, d]| {
            [a, b] != [c, d] && ((same(a, c) && same(b, d)) || (same(a, d) && same(b, c)))
        })
    })
}

/// The inner layer of a closed shell (one whose side walls all stand on texture seams) as
/// a closed surface, and whether the eye lies inside the volume it encloses (cached for the
/// last eye).
///
/// Why the inner layer can be left undrawn: a walk that starts on it (turned towards the eye
/// on a closed shell's far side) enters the shell from that volume. With the eye outside
/// the volume, the ray got there through the inner layer from the shell's side; it entered
/// the shell through the outer layer (a seam's walls lie inside the shell), where the
/// surface lies below it (h = top ≥ D), and left through the inner one, where the surface
/// lies above it (h = base ≤ D), so it crossed the surface in between, nearer than any walk
/// from the inner layer can hit. Drawn, those walks cost what the visible ones do: on
/// llvmpipe a fragment's walk runs, masked, until every lane of its group is done, so the
/// nearest-hit early-out saves little (docs/performance.md).
struct InnerLayer {
    triangles: Vec<[Vec3; 3]>,
    last: Option<(Vec3, bool)>,
    /// `InnerLayerDraw::Never`: undrawn whatever the eye's side (a diagnostic).
    never: bool,
}

impl InnerLayer {
    /// The inner layer among the boundary `faces`, where the shell is closed.
    fn of(shell: &Shell, faces: &[(u32, u32)], positions: Option<&[Vec3]>) -> Option<Self> {
        let inner = faces.iter().filter(|&&f| layer(shell, f) == Layer::Inner);
        let triangles: Vec<[Vec3; 3]> = inner
            .map(|&(ti, m)| face(shell, ti, m as usize).map(|v| Vec3::from(v.position)))
            .collect();
        (!triangles.is_empty() && side_walls_on_seams(shell, faces, positions)).then_some(Self {
            triangles,
            last: None,
            never: false,
        })
    }

    /// Whether a ray from `eye` crosses the inner layer an odd number of times. A crossing
    /// too near an edge or the ray's origin for the parity to be certain counts as inside
    /// (the safe answer: then the inner layer is drawn).
    fn encloses(&mut self, eye: Vec3) -> bool {
        if let Some((at, inside)) = self.last {
            if at == eye {
                return inside;
            }
        }
        // A direction no mesh axis or diagonal is likely to align with.
        let dir = Vec3::new(0.5773, 0.6149, 0.5371).normalize();
        let mut crossings = 0u32;
        let mut uncertain = false;
        for &[a, b, c] in &self.triangles {
            // Möller–Trumbore, with margins: f32 barycentrics err by ~1e-6 of the edge.
            const MARGIN: f32 = 1e-5;
            let (e1, e2) = (b - a, c - a);
            let p = dir.cross(e2);
            let det = e1.dot(p);
            let scale = e1.length() * e2.length();
            if det.abs() <= MARGIN * scale {
                // The ray runs along the triangle's plane: certain only if it misses the plane.
                if ((eye - a).dot(e1.cross(e2))).abs() <= MARGIN * scale * (eye - a).length() {
                    uncertain = true;
                }
                continue;
            }
            let s = eye - a;
            let u = s.dot(p) / det;
            let q = s.cross(e1);
            let v = dir.dot(q) / det;
            let t = e2.dot(q) / det;
            let edge_near = |w: f32| w.abs() <= MARGIN;
            if edge_near(u)
                || edge_near(v)
                || edge_near(1.0 - u - v)
                || t.abs() <= MARGIN * e1.length()
            {
                if u >= -MARGIN
                    && v >= -MARGIN
                    && u + v <= 1.0 + MARGIN
                    && t >= -MARGIN * e1.length()
                {
                    uncertain = true;
                }
                continue;
            }
            if u > 0.0 && v > 0.0 && u + v < 1.0 && t > 0.0 {
                crossings += 1;
            }
        }
        let inside = uncertain || crossings % 2 == 1;
        self.last = Some((eye, inside));
        inside
    }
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
        let not_inner = faces
            .iter()
            .filter(|&&f| layer(shell, f) != Layer::Inner)
            .count();
        let inner_layer = match inner_layer {
            InnerLayerDraw::Draw => None,
            InnerLayerDraw::Skip => InnerLayer::of(shell, &faces, positions),
            InnerLayerDraw::Never => {
                InnerLayer::of(shell, &faces, positions).map(|layer| InnerLayer {
                    never: true,
                    ..layer
                })
            }
        };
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
            .is_some_and(|inner| inner.never || (cut == 0 && !inner.encloses(eye)));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::presets;

    fn preset_shell(name: &str) -> (crate::scene::Scene, Shell, Vec<(u32, u32)>) {
        let scene = presets::scene(name).unwrap();
        let shell = Shell::for_scene(&scene, None).unwrap();
        let faces = adjacency::boundary_faces(&adjacency::neighbours(&shell));
        (scene, shell, faces)
    }

    /// Points a short step to either side of an inner-layer face: one inside the volume the
    /// layer encloses, one in the shell. The step is 1 % of the face's size, far above the
    /// parity test's margins (1e-5) and far below the shells' and the volumes' thickness.
    fn either_side(t: &[Vec3; 3]) -> (Vec3, Vec3) {
        let centroid = (t[0] + t[1] + t[2]) / 3.0;
        let normal = (t[1] - t[0]).cross(t[2] - t[0]);
        let step = 0.01 * normal.length().sqrt();
        let n = normal.normalize();
        (centroid + step * n, centroid - step * n)
    }

    #[test]
    fn a_closed_shells_inner_layer_separates_its_volume_from_the_eye() {
        for name in ["torus", "earth"] {
            let (scene, shell, faces) = preset_shell(name);
            let mut inner = InnerLayer::of(&shell, &faces, Some(&scene.mesh.positions))
                .unwrap_or_else(|| panic!("{name}: the closed shell has no inner layer"));
            assert!(
                !inner.encloses(scene.camera().eye()),
                "{name}: the preset's eye"
            );
            let step = inner.triangles.len() / 16;
            for k in (0..inner.triangles.len()).step_by(step.max(1)) {
                let (a, b) = either_side(&inner.triangles[k]);
                assert_ne!(
                    inner.encloses(a),
                    inner.encloses(b),
                    "{name}: face {k}: both sides on the same side of the inner layer"
                );
            }
        }
        // The sphere's centre lies inside.
        let (scene, shell, faces) = preset_shell("earth");
        let mut inner = InnerLayer::of(&shell, &faces, Some(&scene.mesh.positions)).unwrap();
        assert!(inner.encloses(Vec3::ZERO));
    }

    #[test]
    fn open_shells_have_no_inner_layer_to_leave_out() {
        // crater and half-donut are height fields over open grids, head has its neck open.
        for name in ["crater", "half-donut", "head"] {
            let (scene, shell, faces) = preset_shell(name);
            assert!(
                InnerLayer::of(&shell, &faces, Some(&scene.mesh.positions)).is_none(),
                "{name}"
            );
        }
        // Negative control: the torus opened at one seam vertex (moved by 1e-3 of the
        // mesh's extent, a hundred times the seam tolerance) is open.
        let (scene, shell, faces) = preset_shell("torus");
        let seam_vertex = faces
            .iter()
            .find(|&&f| layer(&shell, f) == Layer::Side)
            .map(|&(ti, m)| {
                shell.tetrahedra[ti as usize][FACES[m as usize][0]] as usize
                    % shell.base_vertex_count()
            })
            .expect("the torus has seam walls");
        let mut positions = scene.mesh.positions.clone();
        positions[seam_vertex] += Vec3::splat(1e-3 * crate::shell::mesh_extent(&scene.mesh));
        assert!(InnerLayer::of(&shell, &faces, Some(&scene.mesh.positions)).is_some());
        assert!(InnerLayer::of(&shell, &faces, Some(&positions)).is_none());
    }
}
