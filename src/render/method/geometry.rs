//! The static vertex streams of the baselines, built once from the base mesh and its shell:
//! the base mesh with its shell bounds (tess, pom) and the paper's §3 prisms with their
//! per-corner bases (prism).

use std::collections::HashMap;

use glam::Vec2;

use crate::layout::{BaseVertex, PrismVertex};
use crate::scene::Mesh;
use crate::shell::{tetra::FACES, Shell};

/// The base mesh: one vertex per mesh vertex, its triangles as indices.
pub fn base_mesh(mesh: &Mesh, shell: &Shell) -> (Vec<BaseVertex>, Vec<u32>) {
    let n = mesh.vertex_count();
    let vertices = (0..n)
        .map(|i| {
            let f = shell.frame_of(i as u32);
            BaseVertex {
                position: mesh.positions[i].into(),
                h_bottom: shell.vertices[i].tex.z,
                normal: mesh.normals[i].into(),
                h_top: shell.vertices[n + i].tex.z,
                uv: mesh.uvs.get(i).copied().unwrap_or_default().into(),
                grad_u: f.grad_u.into(),
                sign: f.sign,
                grad_v: f.grad_v.into(),
            }
        })
        .collect();
    (vertices, mesh.triangles.iter().flatten().copied().collect())
}

/// Local coordinates (a, b) of the base triangle's corners in the prism-aligned system of
/// the paper's Figure 2.
const CORNERS: [Vec2; 3] = [Vec2::ZERO, Vec2::X, Vec2::Y];

/// The prisms: six corners each (bottom 0..3, top 3..6) and their eight boundary triangles,
/// taken from the prism's three tetrahedra (the faces no two of them share), so that the
/// side quads are split along the same diagonals as the tetrahedra's and every triangle is
/// wound outward. Returns the vertices, indices and the number of prisms whose tetrahedra
/// were incomplete (dropped as empty or degenerate: their faces are drawn as found).
pub fn prisms(mesh: &Mesh, shell: &Shell) -> (Vec<PrismVertex>, Vec<u32>, usize) {
    let n = mesh.vertex_count() as u32;
    let mut tets_of: Vec<Vec<usize>> = vec![Vec::new(); mesh.triangles.len()];
    for (ti, &p) in shell.prism_of.iter().enumerate() {
        tets_of[p as usize].push(ti);
    }
    let mut vertices = Vec::with_capacity(mesh.triangles.len() * 6);
    let mut indices = Vec::with_capacity(mesh.triangles.len() * 24);
    let mut incomplete = 0;
    for (p, tri) in mesh.triangles.iter().enumerate() {
        let base = vertices.len() as u32;
        let shell_index = |k: usize, level: u32| tri[k] + level * n;
        for level in 0..2u32 {
            for k in 0..3 {
                let at = |k: usize, level: u32| &shell.vertices[shell_index(k % 3, level) as usize];
                let (here, k1, k2) = (at(k, level), at(k + 1, level), at(k + 2, level));
                let (bottom, top) = (at(k, 0), at(k, 1));
                let g1 = CORNERS[(k + 1) % 3] - CORNERS[k];
                let g2 = CORNERS[(k + 2) % 3] - CORNERS[k];
                let f = shell.frame_of(tri[k]);
                vertices.push(PrismVertex {
                    position: here.position.into(),
                    level: level as f32,
                    f1: (k1.position - here.position).into(),
                    local_a: CORNERS[k].x,
                    f2: (k2.position - here.position).into(),
                    local_b: CORNERS[k].y,
                    extrusion: (top.position - bottom.position).into(),
                    tex: here.tex.into(),
                    e1: (k1.tex - here.tex).into(),
                    e2: (k2.tex - here.tex).into(),
                    e3: (top.tex - bottom.tex).into(),
                    g: [g1.x, g1.y, g2.x, g2.y],
                    grad_u: f.grad_u.into(),
                    sign: f.sign,
                    grad_v: f.grad_v.into(),
                });
            }
        }
        let local: HashMap<u32, u32> = (0..2u32)
            .flat_map(|level| (0..3).map(move |k| (level, k)))
            .map(|(level, k)| (shell_index(k, level), base + 3 * level + k as u32))
            .collect();
        let mut faces: HashMap<[u32; 3], ([u32; 3], u32)> = HashMap::new();
        for &ti in &tets_of[p] {
            let t = shell.tetrahedra[ti];
            for face in FACES {
                let f = face.map(|k| t[k]);
                let mut key = f;
                key.sort_unstable();
                faces.entry(key).or_insert((f, 0)).1 += 1;
            }
        }
        let mut boundary: Vec<[u32; 3]> = faces
            .into_values()
            .filter(|&(_, count)| count == 1)
            .map(|(f, _)| f)
            .collect();
        boundary.sort_unstable();
        if tets_of[p].len() != 3 || boundary.len() != 8 {
            incomplete += 1;
        }
        for f in boundary {
            if let (Some(a), Some(b), Some(c)) =
                (local.get(&f[0]), local.get(&f[1]), local.get(&f[2]))
            {
                indices.extend([*a, *b, *c]);
            }
        }
    }
    (vertices, indices, incomplete)
}

#[cfg(test)]
mod tests {
    use crate::scene::presets;
    use crate::shell::Shell;

    /// Every prism of a curved preset's full shell gets its eight boundary triangles, each
    /// wound outward (its normal points away from the prism's centroid, the convention the
    /// back-face culling of the prism pipeline relies on), and every index is one of the
    /// prism's own six corners.
    #[test]
    fn prisms_have_eight_outward_faces() {
        let sc = presets::scene("head").unwrap();
        let shell = Shell::for_scene(&sc, None).unwrap();
        let (vertices, indices, incomplete) = super::prisms(&sc.mesh, &shell);
        assert_eq!(incomplete, 0);
        assert_eq!(vertices.len(), 6 * sc.mesh.triangles.len());
        assert_eq!(indices.len(), 24 * sc.mesh.triangles.len());
        let p = |i: u32| glam::Vec3::from(vertices[i as usize].position);
        for (k, face) in indices.chunks(3).enumerate() {
            let prism = k / 8;
            assert!(face.iter().all(|&i| i as usize / 6 == prism), "face {k}");
            let centroid = (0..6)
                .map(|c| p((6 * prism + c) as u32))
                .sum::<glam::Vec3>()
                / 6.0;
            let (a, b, c) = (p(face[0]), p(face[1]), p(face[2]));
            let n = (b - a).cross(c - a);
            assert!(
                n.dot((a + b + c) / 3.0 - centroid) > 0.0,
                "face {k} winds inward"
            );
        }
    }
}
