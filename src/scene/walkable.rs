//! Whether a mesh is one the single-pass traversal (`--mode traverse`) can walk: it steps
//! from tetrahedron to tetrahedron across shared faces, and two prisms share their side faces
//! exactly only where their base triangles share an edge once each way. A duplicated
//! triangle, one flipped against its neighbours, or an edge of more than two triangles gives
//! faces that pair wrongly or not at all, and the walk leaves the surface there (issue 26:
//! 21.8 %, 10.8 % and 2.2 % coverage lost at 128²). The projected tetrahedra draw every
//! prism on its own and need none of this.

use std::collections::HashMap;

use crate::scene::Mesh;

/// The first reason `mesh` cannot be walked, in words naming the triangles and vertices
/// (indices as in the mesh after loading), or None for an oriented 2-manifold (with
/// boundary). Edges are keyed by vertex index: vertices split only for their uvs make a
/// seam, which the walk treats as the boundary it is in the shell.
pub fn defect(mesh: &Mesh) -> Option<String> {
    let mut seen: HashMap<[u32; 3], usize> = HashMap::with_capacity(mesh.triangles.len());
    for (i, t) in mesh.triangles.iter().enumerate() {
        let mut key = *t;
        key.sort_unstable();
        if let Some(j) = seen.insert(key, i) {
            return Some(format!(
                "triangles {j} and {i} are the same triangle (vertices {}, {}, {})",
                key[0], key[1], key[2]
            ));
        }
    }
    // Per undirected edge: the triangles using it and the direction each runs it.
    let mut edges: HashMap<[u32; 2], Vec<(usize, bool)>> =
        HashMap::with_capacity(mesh.triangles.len() * 3);
    for (i, t) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges
                .entry([a.min(b), a.max(b)])
                .or_default()
                .push((i, a < b));
        }
    }
    let mut keys: Vec<&[u32; 2]> = edges.keys().collect();
    keys.sort_unstable(); // the first defect in a stable order, not the hash's
    for e in keys {
        let uses = &edges[e];
        if uses.len() > 2 {
            let tris: Vec<String> = uses.iter().map(|(t, _)| t.to_string()).collect();
            return Some(format!(
                "edge ({}, {}) is shared by {} triangles ({}): not a manifold",
                e[0],
                e[1],
                uses.len(),
                tris.join(", ")
            ));
        }
        if let [(t0, d0), (t1, d1)] = uses[..] {
            if d0 == d1 {
                return Some(format!(
                    "triangles {t0} and {t1} both run edge ({}, {}) the same way: one is flipped against the other",
                    e[0], e[1]
                ));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::defect;
    use crate::scene::presets;

    fn quad(triangles: Vec<[u32; 3]>) -> crate::scene::Mesh {
        let mut m = presets::scene("plane").unwrap().mesh;
        m.triangles = triangles;
        m
    }

    #[test]
    fn every_preset_mesh_is_walkable() {
        for (name, _) in presets::PRESETS {
            let sc = presets::scene(name).unwrap();
            assert_eq!(defect(&sc.mesh), None, "{name}");
        }
    }

    /// The three defects, each on a mesh that is fine without it (the control).
    #[test]
    fn duplicates_flips_and_fins_are_named() {
        let good = vec![[0, 1, 2], [0, 2, 3]];
        assert_eq!(defect(&quad(good.clone())), None);
        let d = defect(&quad(vec![[0, 1, 2], [0, 2, 3], [2, 0, 1]])).unwrap();
        assert!(d.contains("triangles 0 and 2 are the same"), "{d}");
        let d = defect(&quad(vec![[0, 1, 2], [0, 3, 2]])).unwrap();
        assert!(d.contains("edge (0, 2)") && d.contains("flipped"), "{d}");
        let d = defect(&quad(vec![[0, 1, 2], [0, 2, 3], [2, 0, 4]])).unwrap();
        assert!(d.contains("edge (0, 2) is shared by 3 triangles"), "{d}");
    }
}
