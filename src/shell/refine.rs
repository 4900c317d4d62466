//! Adaptive refinement of the base mesh (`--refine-to E`), the alternative to the smooth
//! mapping: where a base triangle's tetrahedral distortion exceeds E·s, it is split into
//! four, so the affine map's flat-faced tetrahedra follow the smooth shell more closely.
//!
//! The distortion is measured against the smooth shell (`mapping::face_deviation`: how far
//! the smooth shell's top and bottom lie off the tetrahedra's faces, in height units, i.e.
//! in units of s). New vertices lie on the original flat triangles (edge midpoints) with
//! the normalised mean of the edge's normals and the mean uv. The refined mesh's own smooth
//! shell is then close to the original's but not the same (its normals are interpolated
//! between normalised midpoints: on the torus preset's 45° triangles the two differ by
//! ~1e-3·s, measured), so refinement is compared against the original mesh's smooth
//! reference.
//!
//! Crack-free: an edge is split for every triangle that has it (edges are keyed by welded
//! ids, so uv seams split alike on both sides); a triangle with two split edges has its
//! third split too (red), repeated until stable; a triangle with one split edge is bisected
//! from the opposite corner (green).

use std::collections::{HashMap, HashSet};

use serde::Serialize;

use crate::scene::heightmap::HeightMap;
use crate::scene::Mesh;
use crate::shell::{mapping, Shell, ShellOptions};

/// Rounds of splitting at most (each can quarter a triangle: 4^8 = 65536 × the area).
pub const MAX_ROUNDS: usize = 8;

/// Triangles whose longest edge is below this fraction of the mesh's size are not split.
/// Where the uv map is singular (a sphere's pole cap: a tiny triangle spanning 1/8 of u) the
/// distortion in uv is s·h/R relative to the triangle, whatever its size, so splitting never
/// meets the tolerance there; such triangles are sub-pixel at any ordinary view.
pub const MIN_EDGE_FRACTION: f32 = 1.0 / 1024.0;

fn longest_edge(m: &Mesh, t: &[u32; 3]) -> f32 {
    let p = t.map(|i| m.positions[i as usize]);
    (p[1] - p[0])
        .length()
        .max((p[2] - p[1]).length())
        .max((p[0] - p[2]).length())
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct RefineStats {
    pub tolerance: f32,
    pub triangles_before: usize,
    pub triangles_after: usize,
    pub rounds: usize,
    /// Largest distortion left (units of s), triangles below the size floor included.
    pub worst: f64,
    /// Triangles left above the tolerance because they are below the size floor
    /// ([`MIN_EDGE_FRACTION`]).
    pub below_floor: usize,
    /// Every triangle above the size floor meets the tolerance.
    pub converged: bool,
}

/// Per base triangle: its tetrahedral distortion in units of s (height units).
pub fn distortion(mesh: &Mesh, heights: &HeightMap, scale: f32, options: ShellOptions) -> Vec<f64> {
    let shell = Shell::build(
        mesh,
        heights,
        scale,
        ShellOptions {
            mapping: mapping::Mapping::Affine,
            ..options
        },
    );
    mapping::face_deviation(
        mesh,
        &shell.prisms,
        &shell.vertices,
        &shell.tetrahedra,
        &shell.bounds,
        shell.geometric_scale,
    )
    .into_iter()
    .map(|d| d.largest)
    .collect()
}

/// Splits the triangles whose distortion exceeds `tolerance` until none does, the
/// triangle count would pass `max_triangles`, or [`MAX_ROUNDS`] have run. The result is
/// validated again (welds, tangents).
pub fn refine(
    mesh: &Mesh,
    heights: &HeightMap,
    scale: f32,
    options: ShellOptions,
    tolerance: f32,
    max_triangles: usize,
) -> (Mesh, RefineStats) {
    let mut m = mesh.clone();
    let mut stats = RefineStats {
        tolerance,
        triangles_before: mesh.triangles.len(),
        ..Default::default()
    };
    loop {
        let d = distortion(&m, heights, scale, options);
        stats.worst = d.iter().copied().fold(0.0, f64::max);
        let floor = MIN_EDGE_FRACTION * crate::shell::mesh_extent(&m);
        let over: Vec<bool> = d.iter().map(|&x| x > tolerance as f64).collect();
        let marked: Vec<bool> = over
            .iter()
            .zip(&m.triangles)
            .map(|(&o, t)| o && longest_edge(&m, t) >= floor)
            .collect();
        stats.below_floor = over
            .iter()
            .zip(&marked)
            .filter(|(o, k)| **o && !**k)
            .count();
        let count = marked.iter().filter(|&&x| x).count();
        if count == 0 {
            stats.converged = true;
            break;
        }
        if stats.rounds == MAX_ROUNDS || m.triangles.len() + 3 * count > max_triangles {
            break;
        }
        m = split(&m, &marked);
        stats.rounds += 1;
    }
    stats.triangles_after = m.triangles.len();
    (m, stats)
}

/// One round: the marked triangles are split into four, their neighbours closed as above.
fn split(m: &Mesh, marked: &[bool]) -> Mesh {
    let key = |a: u32, b: u32| {
        let (wa, wb) = (m.weld[a as usize], m.weld[b as usize]);
        (wa.min(wb), wa.max(wb))
    };
    let edges = |t: &[u32; 3]| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])];
    let mut cut: HashSet<(u32, u32)> = HashSet::new();
    for (t, _) in m.triangles.iter().zip(marked).filter(|(_, &k)| k) {
        cut.extend(edges(t).map(|(a, b)| key(a, b)));
    }
    // Closure: two cut edges make the third one cut.
    loop {
        let mut grew = false;
        for t in &m.triangles {
            let e = edges(t).map(|(a, b)| key(a, b));
            if e.iter().filter(|k| cut.contains(k)).count() == 2 {
                cut.extend(e);
                grew = true;
            }
        }
        if !grew {
            break;
        }
    }
    let mut out = Mesh {
        positions: m.positions.clone(),
        normals: m.normals.clone(),
        uvs: m.uvs.clone(),
        tangents: Vec::new(),
        triangles: Vec::with_capacity(m.triangles.len() * 2),
        weld: Vec::new(),
    };
    // Midpoints per vertex pair (not per welded edge): the two sides of a uv seam keep
    // their own uvs; their positions and normals are computed alike (sums commute), so
    // welding finds them again.
    let mut midpoints: HashMap<(u32, u32), u32> = HashMap::new();
    let mut midpoint = |out: &mut Mesh, a: u32, b: u32| -> u32 {
        *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
            let (a, b) = (a as usize, b as usize);
            let n = out.normals[a] + out.normals[b];
            out.positions
                .push((out.positions[a] + out.positions[b]) * 0.5);
            out.normals.push(if n.length() > 1e-6 {
                n.normalize()
            } else {
                out.normals[a]
            });
            if !out.uvs.is_empty() {
                out.uvs.push((out.uvs[a] + out.uvs[b]) * 0.5);
            }
            (out.positions.len() - 1) as u32
        })
    };
    for t in &m.triangles {
        let is_cut = edges(t).map(|(a, b)| cut.contains(&key(a, b)));
        match is_cut.iter().filter(|&&c| c).count() {
            0 => out.triangles.push(*t),
            3 => {
                let [a, b, c] = *t;
                let (ab, bc, ca) = (
                    midpoint(&mut out, a, b),
                    midpoint(&mut out, b, c),
                    midpoint(&mut out, c, a),
                );
                out.triangles
                    .extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
            }
            _ => {
                // One cut edge (two never survive the closure): rotate it to (a, b).
                let k = is_cut.iter().position(|&c| c).unwrap_or(0);
                let [a, b, c] = [t[k], t[(k + 1) % 3], t[(k + 2) % 3]];
                let ab = midpoint(&mut out, a, b);
                out.triangles.extend([[a, ab, c], [ab, b, c]]);
            }
        }
    }
    // Welds and tangents for the new vertices (every input was valid, so this cannot fail
    // but for a split producing a degenerate triangle, which validation drops).
    let _ = out.validate(!out.uvs.is_empty());
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn unit(v: Vec3) -> bool {
        (v.length() - 1.0).abs() < 1e-5
    }
    use crate::scene::generators;
    use crate::scene::heightmap::Wrap;

    fn edge_use(m: &Mesh) -> HashMap<(u32, u32), usize> {
        let mut uses = HashMap::new();
        for t in &m.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let (wa, wb) = (m.weld[a as usize], m.weld[b as usize]);
                *uses.entry((wa.min(wb), wa.max(wb))).or_insert(0) += 1;
            }
        }
        uses
    }

    /// Refining a closed sphere keeps it closed (every welded edge in exactly two
    /// triangles: no T-junction, no crack) and lowers the distortion below the tolerance.
    #[test]
    fn refinement_is_crack_free_and_meets_its_tolerance() {
        let mut sphere = generators::sphere(1.0, 8, 4);
        sphere.validate(true).unwrap();
        let heights = HeightMap::from_fn(16, 16, Wrap::RepeatU, |u, v| {
            0.5 + 0.3 * (u * 9.0).sin() * v
        });
        let options = ShellOptions::default();
        let before = distortion(&sphere, &heights, 0.3, options);
        let worst_before = before.iter().copied().fold(0.0, f64::max);
        let tolerance = (worst_before / 8.0) as f32;
        let (refined, stats) = refine(&sphere, &heights, 0.3, options, tolerance, 1 << 20);
        assert!(stats.converged, "{stats:?}");
        // What is left above the tolerance is the pole caps' few tiny triangles.
        let floor = MIN_EDGE_FRACTION * crate::shell::mesh_extent(&refined);
        let after = distortion(&refined, &heights, 0.3, options);
        for (t, &d) in refined.triangles.iter().zip(&after) {
            assert!(
                d <= tolerance as f64 || longest_edge(&refined, t) < floor,
                "{d} left on {t:?}"
            );
        }
        assert!(stats.below_floor <= 16, "{stats:?}");
        assert!(refined.triangles.len() > sphere.triangles.len());
        assert!(refined.normals.iter().all(|&n| unit(n)));
        // Only the poles' fan may hold edges used once in the generator's own mesh; the
        // refinement must not add any.
        let open = |m: &Mesh| edge_use(m).values().filter(|&&u| u != 2).count();
        assert_eq!(open(&refined), open(&sphere), "refinement opened edges");
        // New vertices lie on the original triangles: within the sphere.
        assert!(refined.positions.iter().all(|p| p.length() <= 1.0 + 1e-6));
    }
}
