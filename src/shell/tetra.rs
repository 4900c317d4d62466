//! Prism → three tetrahedra (the paper's §4.1 ordering rule) and per-tetrahedron affine maps.

use glam::{DMat4, DVec4, Vec3};

use crate::scene::Mesh;
use crate::shell::ShellVertex;

/// Outward faces of a positively oriented tetrahedron, indexed by the opposite vertex.
pub const FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// The signed volume of tetrahedron t.
pub fn signed_volume(vertices: &[ShellVertex], t: &[u32; 4]) -> f32 {
    let p = t.map(|i| vertices[i as usize].position);
    (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]) / 6.0
}

/// Splits every prism into T(v0,v1,v2,v5), T(v0,v1,v4,v5), T(v0,v3,v4,v5) after sorting the
/// base vertices so that v0 < v1 < v2 by welded id (tops follow their base vertex). Every
/// side quad is then cut along the diagonal from its lower-ranked bottom vertex to its
/// higher-ranked top vertex, in both prisms that share it. Tetrahedra are returned
/// positively oriented (two indices swapped where needed).
pub fn split_prisms(mesh: &Mesh, vertices: &[ShellVertex]) -> Vec<[u32; 4]> {
    let n = mesh.vertex_count() as u32;
    let mut out = Vec::with_capacity(mesh.triangles.len() * 3);
    for t in &mesh.triangles {
        let mut b = *t;
        // The paper's three compare-and-swaps, on welded ids (DESIGN §1, Seams).
        let rank = |i: u32| mesh.weld[i as usize];
        if rank(b[0]) > rank(b[1]) {
            b.swap(0, 1);
        }
        if rank(b[0]) > rank(b[2]) {
            b.swap(0, 2);
        }
        if rank(b[1]) > rank(b[2]) {
            b.swap(1, 2);
        }
        let [v0, v1, v2] = b;
        let [v3, v4, v5] = [v0 + n, v1 + n, v2 + n];
        for mut tet in [[v0, v1, v2, v5], [v0, v1, v4, v5], [v0, v3, v4, v5]] {
            if signed_volume(vertices, &tet) < 0.0 {
                tet.swap(2, 3);
            }
            out.push(tet);
        }
    }
    out
}

/// The affine map world → texture (u, v, h) of one tetrahedron, as a 4×4 matrix acting on
/// (x, y, z, 1). Computed in f64: thin shells make the vertex matrix badly conditioned.
pub fn world_to_texture(vertices: &[ShellVertex], t: &[u32; 4]) -> Option<DMat4> {
    let p = t.map(|i| vertices[i as usize]);
    let world = DMat4::from_cols(
        p[0].position.as_dvec3().extend(1.0),
        p[1].position.as_dvec3().extend(1.0),
        p[2].position.as_dvec3().extend(1.0),
        p[3].position.as_dvec3().extend(1.0),
    );
    if world.determinant().abs() < 1e-30 {
        return None;
    }
    let tex = DMat4::from_cols(
        p[0].tex.as_dvec3().extend(1.0),
        p[1].tex.as_dvec3().extend(1.0),
        p[2].tex.as_dvec3().extend(1.0),
        p[3].tex.as_dvec3().extend(1.0),
    );
    Some(tex * world.inverse())
}

pub fn apply(map: &DMat4, x: Vec3) -> glam::DVec3 {
    (*map * DVec4::new(x.x as f64, x.y as f64, x.z as f64, 1.0)).truncate()
}

/// One tetrahedron's geometry for ray casting, in f64: outward face planes (n, w) with
/// n·x ≤ w inside, the affine maps world → texture (u, v, h) and world → barycentrics of
/// vertices 0..2 (the 4th is 1 − their sum). None for a flat tetrahedron.
pub struct TetGeometry {
    pub planes: [DVec4; 4],
    pub tex: DMat4,
    pub bary: DMat4,
}

pub fn geometry(vertices: &[ShellVertex], t: &[u32; 4]) -> Option<TetGeometry> {
    let p = t.map(|i| vertices[i as usize].position.as_dvec3());
    let mut planes = [DVec4::ZERO; 4];
    for (m, f) in FACES.iter().enumerate() {
        let n = (p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]);
        planes[m] = n.extend(n.dot(p[f[0]]));
    }
    let tex = world_to_texture(vertices, t)?;
    let m = DMat4::from_cols(
        p[0].extend(1.0),
        p[1].extend(1.0),
        p[2].extend(1.0),
        p[3].extend(1.0),
    );
    Some(TetGeometry {
        planes,
        tex,
        bary: m.inverse(),
    })
}
