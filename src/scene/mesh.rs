//! Triangle meshes: positions, unit normals, uvs, tangent frames and the welded vertex ids
//! that order the tetrahedra (DESIGN §1, Seams). Validation with clear errors.

use std::collections::HashMap;

use glam::{Vec2, Vec3};

#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Unit vertex normals (computed, angle-weighted, when the source has none).
    pub normals: Vec<Vec3>,
    /// Height-map texture coordinates; empty when the source has none.
    pub uvs: Vec<Vec2>,
    /// Unit tangent along dP/du, orthonormalised against the normal.
    pub tangents: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    /// Welded position id per vertex: vertices duplicated only for their uvs share an id.
    pub weld: Vec<u32>,
}

/// What validation changed.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct MeshFixes {
    pub degenerate_triangles_dropped: usize,
    pub normals_computed: bool,
    pub tangents_computed: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("vertex {vertex}: non-finite {what} {value}")]
    NonFinite {
        vertex: usize,
        what: &'static str,
        value: String,
    },
    #[error("triangle {triangle}: index {index} out of range (mesh has {count} vertices)")]
    IndexOutOfRange {
        triangle: usize,
        index: u32,
        count: usize,
    },
    #[error("mesh has no texture coordinates, but displacement mapping needs them")]
    MissingUvs,
    #[error("{what} has {got} entries for {count} vertices")]
    AttributeCount {
        what: &'static str,
        got: usize,
        count: usize,
    },
    #[error("mesh has no triangles left (all {0} were degenerate)")]
    Empty(usize),
}

impl Mesh {
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Checks the mesh, drops degenerate triangles, welds, and fills in missing normals and
    /// tangents, so that everything downstream can rely on a clean mesh.
    pub fn validate(&mut self, needs_uvs: bool) -> Result<MeshFixes, MeshError> {
        let n = self.positions.len();
        let mut fixes = MeshFixes::default();
        for (vertex, p) in self.positions.iter().enumerate() {
            if !p.is_finite() {
                return Err(MeshError::NonFinite {
                    vertex,
                    what: "position",
                    value: format!("{p:?}"),
                });
            }
        }
        for (what, got) in [
            ("normals", self.normals.len()),
            ("uvs", self.uvs.len()),
            ("tangents", self.tangents.len()),
        ] {
            if got != 0 && got != n {
                return Err(MeshError::AttributeCount {
                    what,
                    got,
                    count: n,
                });
            }
        }
        for (vertex, uv) in self.uvs.iter().enumerate() {
            if !uv.is_finite() {
                return Err(MeshError::NonFinite {
                    vertex,
                    what: "uv",
                    value: format!("{uv:?}"),
                });
            }
        }
        if needs_uvs && self.uvs.is_empty() {
            return Err(MeshError::MissingUvs);
        }
        for (triangle, t) in self.triangles.iter().enumerate() {
            for &index in t {
                if index as usize >= n {
                    return Err(MeshError::IndexOutOfRange {
                        triangle,
                        index,
                        count: n,
                    });
                }
            }
        }
        if self.weld.len() != n {
            self.weld = weld_by_position(&self.positions);
        }
        let before = self.triangles.len();
        let (pos, weld) = (&self.positions, &self.weld);
        // Degenerate means flat for its own size: twice the area against the squared
        // longest edge (a needle or a collapsed triangle), never an absolute size, so a
        // 1e-6-sized mesh is only small. 1e-10 is far below any triangle a mesher makes
        // (an equilateral one has 0.87) and above f32 cancellation of a collinear triple.
        self.triangles.retain(|t| {
            let distinct = weld[t[0] as usize] != weld[t[1] as usize]
                && weld[t[1] as usize] != weld[t[2] as usize]
                && weld[t[0] as usize] != weld[t[2] as usize];
            let [a, b, c] = t.map(|i| pos[i as usize].as_dvec3());
            let twice_area = (b - a).cross(c - a).length();
            let longest = (b - a)
                .length_squared()
                .max((c - b).length_squared())
                .max((a - c).length_squared());
            distinct && twice_area > 1e-10 * longest
        });
        fixes.degenerate_triangles_dropped = before - self.triangles.len();
        if self.triangles.is_empty() {
            return Err(MeshError::Empty(before));
        }
        let bad_normal = self
            .normals
            .iter()
            .any(|v| !v.is_finite() || v.length() < 1e-6);
        if self.normals.is_empty() || bad_normal {
            self.normals = angle_weighted_normals(&self.positions, &self.triangles, &self.weld);
            fixes.normals_computed = true;
        } else {
            for v in &mut self.normals {
                *v = v.normalize();
            }
        }
        if self.tangents.len() != n {
            self.tangents = tangents_from_uvs(self);
            fixes.tangents_computed = true;
        }
        Ok(fixes)
    }
}

/// Number of distinct welded ids (ids are dense from 0), the size of per-id tables.
pub fn weld_count(weld: &[u32]) -> usize {
    weld.iter().copied().max().map_or(0, |m| m as usize + 1)
}

/// Welded id per vertex: vertices at bit-identical positions share an id (ids are dense and
/// ordered by first appearance).
pub fn weld_by_position(positions: &[Vec3]) -> Vec<u32> {
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    positions
        .iter()
        .map(|p| {
            let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
            let next = ids.len() as u32;
            *ids.entry(key).or_insert(next)
        })
        .collect()
}

/// Angle-weighted vertex normals, accumulated per welded id so seam duplicates agree.
pub fn angle_weighted_normals(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    weld: &[u32],
) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; weld_count(weld)];
    for t in triangles {
        let p = t.map(|i| positions[i as usize]);
        let face = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        for k in 0..3 {
            let (a, b) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
            let angle = a.angle_between(b);
            if angle.is_finite() {
                acc[weld[t[k] as usize] as usize] += face * angle;
            }
        }
    }
    weld.iter()
        .map(|&w| acc[w as usize].normalize_or(Vec3::Y))
        .collect()
}

/// The parametrisation's derivatives (dP/du, dP/dv) over triangle `t`, None where its uvs
/// are degenerate.
pub fn uv_derivatives(m: &Mesh, t: &[u32; 3]) -> Option<(Vec3, Vec3)> {
    let [a, b, c] = t.map(|i| i as usize);
    let (e1, e2) = (
        m.positions[b] - m.positions[a],
        m.positions[c] - m.positions[a],
    );
    let (d1, d2) = (m.uvs[b] - m.uvs[a], m.uvs[c] - m.uvs[a]);
    let det = d1.x * d2.y - d2.x * d1.y;
    if det.abs() < 1e-20 {
        return None;
    }
    Some(((e1 * d2.y - e2 * d1.y) / det, (e2 * d1.x - e1 * d2.x) / det))
}

/// Tangents along dP/du from the uv parametrisation, Gram–Schmidt against the normal; an
/// arbitrary perpendicular where the uvs give no direction.
pub fn tangents_from_uvs(m: &Mesh) -> Vec<Vec3> {
    let mut acc = vec![Vec3::ZERO; m.positions.len()];
    if !m.uvs.is_empty() {
        for t in &m.triangles {
            let Some((dpdu, _)) = uv_derivatives(m, t) else {
                continue;
            };
            for i in t.map(|i| i as usize) {
                acc[i] += dpdu;
            }
        }
    }
    acc.iter()
        .zip(&m.normals)
        .map(|(t, n)| {
            let t = (*t - *n * n.dot(*t)).normalize_or_zero();
            if t == Vec3::ZERO {
                n.any_orthonormal_vector()
            } else {
                t
            }
        })
        .collect()
}
