//! Face adjacency of the shell's tetrahedra, for the single-pass traversal (`--mode
//! traverse`): per tetrahedron and face (face m is opposite vertex m, `tetra::FACES`), the
//! tetrahedron on the other side and that face's index there, or none at the shell's
//! boundary.

use std::collections::HashMap;

use crate::shell::tetra::FACES;
use crate::shell::Shell;

/// No neighbour: the face is on the shell's boundary.
pub const BOUNDARY: u32 = u32::MAX;

/// Per tetrahedron, per face: `4 × neighbour + its face index`, or [`BOUNDARY`].
pub fn neighbours(shell: &Shell) -> Vec<[u32; 4]> {
    let mut open: HashMap<[u32; 3], (u32, u32)> =
        HashMap::with_capacity(shell.tetrahedra.len() * 2);
    let mut out = vec![[BOUNDARY; 4]; shell.tetrahedra.len()];
    for (ti, t) in shell.tetrahedra.iter().enumerate() {
        for (m, f) in FACES.iter().enumerate() {
            let mut key = f.map(|k| t[k]);
            key.sort_unstable();
            match open.remove(&key) {
                Some((other, om)) => {
                    out[ti][m] = 4 * other + om;
                    out[other as usize][om as usize] = 4 * ti as u32 + m as u32;
                }
                None => {
                    open.insert(key, (ti as u32, m as u32));
                }
            }
        }
    }
    out
}

/// The boundary faces (tetrahedron, face), in tetrahedron order.
pub fn boundary_faces(neighbours: &[[u32; 4]]) -> Vec<(u32, u32)> {
    neighbours
        .iter()
        .enumerate()
        .flat_map(|(ti, n)| {
            (0..4)
                .filter(move |&m| n[m] == BOUNDARY)
                .map(move |m| (ti as u32, m as u32))
        })
        .collect()
}

/// Per boundary face (in [`boundary_faces`] order), the boundary faces across its three
/// edges, as `4 × tetrahedron + face` ([`BOUNDARY`] where an edge has no second boundary
/// face, e.g. an open shell's rim). Where a ray leaves the shell and enters it again at the
/// same edge (a fold of the shell's boundary), the walk continues through these instead of
/// relying on the re-entry face owning the pixel in rasterisation.
pub fn boundary_edge_neighbours(shell: &Shell, faces: &[(u32, u32)]) -> Vec<[u32; 3]> {
    let mut by_edge: HashMap<[u32; 2], Vec<usize>> = HashMap::with_capacity(faces.len() * 3);
    let verts = |&(ti, m): &(u32, u32)| {
        let t = &shell.tetrahedra[ti as usize];
        FACES[m as usize].map(|k| t[k])
    };
    for (b, f) in faces.iter().enumerate() {
        let v = verts(f);
        for e in 0..3 {
            let mut key = [v[e], v[(e + 1) % 3]];
            key.sort_unstable();
            by_edge.entry(key).or_default().push(b);
        }
    }
    faces
        .iter()
        .enumerate()
        .map(|(b, f)| {
            let v = verts(f);
            let mut out = [BOUNDARY; 3];
            for (e, o) in out.iter_mut().enumerate() {
                let mut key = [v[e], v[(e + 1) % 3]];
                key.sort_unstable();
                if let Some(&other) = by_edge[&key].iter().find(|&&x| x != b) {
                    let (ti, m) = faces[other];
                    *o = 4 * ti + m;
                }
            }
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shell::ShellVertex;
    use glam::Vec3;

    #[test]
    fn two_tetrahedra_sharing_a_face_are_each_others_neighbours() {
        let p = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            Vec3::new(1.0, 1.0, 1.0),
        ];
        let vertices = p
            .iter()
            .map(|&position| ShellVertex {
                position,
                tex: Vec3::ZERO,
            })
            .collect();
        // Face (1, 2, 3) shared; vertex 0 and vertex 4 on either side.
        let shell = Shell::from_parts(vertices, vec![[0, 1, 2, 3], [4, 1, 3, 2]]);
        let n = neighbours(&shell);
        // Tetrahedron 0's face 0 is opposite its vertex 0: (1, 2, 3); tetrahedron 1's face 0
        // (opposite its vertex 4) is the same, so the entry is 4 × 1 + 0.
        assert_eq!(n[0][0], 4);
        assert_eq!(n[1][0], 0);
        assert_eq!(n[0].iter().filter(|&&x| x == BOUNDARY).count(), 3);
        let faces = boundary_faces(&n);
        assert_eq!(faces.len(), 6);
        // The six boundary faces form a closed surface: every edge has a second face.
        let e = boundary_edge_neighbours(&shell, &faces);
        assert!(e.iter().flatten().all(|&x| x != BOUNDARY));
    }
}
