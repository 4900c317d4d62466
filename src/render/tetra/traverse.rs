//! `--mode traverse`: the single-pass tetrahedral traversal (glsl/traverse.frag). Built
//! once per shell: the face adjacency (`shell::adjacency`) and the boundary faces as
//! triangles. Per frame only the tetrahedra the near plane cuts are found on the CPU (a
//! projection of w alone) and staged as their four faces; nothing is decomposed.

use std::sync::Arc;

use ash::vk;
use glam::Vec4;

use crate::gpu::frames::Frame;
use crate::gpu::memory::Buffer;
use crate::gpu::staging::Region;
use crate::gpu::{Device, GpuError};
use crate::layout::NearVertex;
use crate::render::FrameView;
use crate::shell::adjacency;
use crate::shell::tetra::FACES;
use crate::shell::Shell;

/// Marks a boundary face's entry in the shader's adjacency table.
const BOUNDARY_BIT: u32 = 1 << 31;

pub struct Traversal {
    boundary: Buffer,
    pub boundary_vertices: u32,
    pub neighbours: Buffer,
}

fn face_vertices(shell: &Shell, ti: u32, m: usize, out: &mut Vec<NearVertex>) {
    let t = &shell.tetrahedra[ti as usize];
    for &k in &FACES[m] {
        out.push(NearVertex {
            position: shell.vertices[t[k] as usize].position.into(),
            tet: ti,
        });
    }
}

impl Traversal {
    pub fn new(device: &Arc<Device>, shell: &Shell) -> Result<Self, GpuError> {
        let neighbours = adjacency::neighbours(shell);
        let faces = adjacency::boundary_faces(&neighbours);
        let mut verts = Vec::with_capacity(faces.len() * 3);
        for &(ti, m) in &faces {
            face_vertices(shell, ti, m as usize, &mut verts);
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
            neighbours: Buffer::with_data(
                device,
                bytemuck::cast_slice(&words),
                vk::BufferUsageFlags::STORAGE_BUFFER,
                "traversal face adjacency",
            )?,
        })
    }

    pub fn boundary(&self) -> Region {
        Region {
            buffer: self.boundary.raw(),
            offset: 0,
            size: self.boundary.size(),
        }
    }

    /// Stages the four faces of every tetrahedron with a vertex in front of the near plane
    /// (their walks start inside the shell); returns the region and the tetrahedron count.
    pub fn stage_near(
        &self,
        frame: &mut Frame,
        shell: &Shell,
        view: &FrameView,
    ) -> Result<(Region, usize), GpuError> {
        let row_w = view.view_proj().row(3);
        let near = view.camera.near;
        let w: Vec<f32> = shell
            .vertices
            .iter()
            .map(|v| row_w.dot(Vec4::from((v.position, 1.0))))
            .collect();
        // Negated on purpose, as pt::classify: a NaN w takes the near path too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        let cut: Vec<u32> = shell
            .tetrahedra
            .iter()
            .enumerate()
            .filter(|(_, t)| t.iter().any(|&k| !(w[k as usize] >= near)))
            .map(|(i, _)| i as u32)
            .collect();
        if cut.is_empty() {
            return Ok((Region::EMPTY, 0));
        }
        let mut verts = Vec::with_capacity(cut.len() * 12);
        for &ti in &cut {
            for m in 0..4 {
                face_vertices(shell, ti, m, &mut verts);
            }
        }
        let staged = frame.stage::<NearVertex>(verts.len())?;
        staged.data.copy_from_slice(&verts);
        Ok((staged.region, cut.len()))
    }
}
