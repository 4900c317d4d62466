//! The layers of a shell's boundary (outer, inner, the side walls between) and the volume
//! its inner layer closes off, for the traversal (`--mode traverse`,
//! src/render/method/traverse.rs), which leaves the inner layer undrawn where no walk from
//! it can win.

use glam::Vec3;

use super::extent;
use super::tetra::FACES;
use super::Shell;

/// Where a boundary face lies: on the shell's outer layer (the top for an outward
/// displacement, the base for an inward one), on neither (a side wall at an open mesh's rim
/// or a texture seam; every face of a shell built from parts, which has no layers), or on
/// its inner layer; in the order the boundary faces are drawn. Shell vertices are n base
/// vertices, then their n top vertices.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
pub enum Layer {
    Outer,
    Side,
    Inner,
}

pub fn layer(shell: &Shell, (ti, m): (u32, u32)) -> Layer {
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

/// The rim of the shell's inner layer, as loops of the base vertices of the side walls among
/// the boundary `faces` that do not stand on a texture seam (none for a closed shell; None
/// where a wall is not half of a base edge's quad, or without the mesh's `positions`).
/// At a seam the mesh's vertices are duplicated for their uvs, so the shell's faces across
/// it are boundary faces of the adjacency although the surface goes on; an open mesh's rim
/// has walls on one side only. A wall is half of its base edge's quad (either diagonal,
/// chosen per prism by vertex index); the edge stands on a seam when walls also rise from
/// another edge of the mesh with the same ends. Seam duplicates need not be bit-equal (a
/// generated torus evaluates its seam at 0 and 2π), so the ends are compared within
/// `SEAM_TOLERANCE` of the mesh's extent.
fn inner_rim(
    shell: &Shell,
    faces: &[(u32, u32)],
    positions: Option<&[Vec3]>,
) -> Option<Vec<Vec<u32>>> {
    // f32 rounding of a closed-form seam (~1e-7 relative), with room to spare, and far below
    // any real mesh's edge length.
    const SEAM_TOLERANCE: f32 = 1e-5;
    let positions = positions?;
    let n = shell.base_vertex_count();
    if positions.len() != n {
        return None;
    }
    let mut edges: Vec<[u32; 2]> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for &(ti, m) in faces {
        if layer(shell, (ti, m)) != Layer::Side {
            continue;
        }
        let t = &shell.tetrahedra[ti as usize];
        let mut base = FACES[m as usize].map(|k| t[k] % n as u32);
        base.sort_unstable();
        let edge = (base[0] == base[1])
            .then_some([base[1], base[2]])
            .or((base[1] == base[2]).then_some([base[0], base[1]]))?;
        if seen.insert(edge) {
            edges.push(edge);
        }
    }
    let tolerance = SEAM_TOLERANCE * extent(positions);
    let same = |a: u32, b: u32| positions[a as usize].distance(positions[b as usize]) <= tolerance;
    let x = |v: u32| positions[v as usize].x;
    let mut paired = vec![false; edges.len()];
    let keys: Vec<f32> = edges.iter().map(|&[a, b]| x(a).min(x(b))).collect();
    for (i, j) in near_pairs(&keys, tolerance, |i, j| {
        let ([a, b], [c, d]) = (edges[i], edges[j]);
        (same(a, c) && same(b, d)) || (same(a, d) && same(b, c))
    }) {
        paired[i] = true;
        paired[j] = true;
    }
    let rim: Vec<[u32; 2]> = edges
        .iter()
        .zip(&paired)
        .filter(|(_, &p)| !p)
        .map(|(&e, _)| e)
        .collect();
    // Its loops: rim vertices joined by rim edges and by position (a seam's duplicates).
    let mut vertices: Vec<u32> = rim.iter().flatten().copied().collect();
    vertices.sort_unstable();
    vertices.dedup();
    let index = |v: u32| vertices.binary_search(&v).unwrap();
    let mut parent: Vec<usize> = (0..vertices.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut join = |i: usize, j: usize| {
        let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
        parent[ri] = rj;
    };
    for &[a, b] in &rim {
        join(index(a), index(b));
    }
    let keys: Vec<f32> = vertices.iter().map(|&v| x(v)).collect();
    for (i, j) in near_pairs(&keys, tolerance, |i, j| same(vertices[i], vertices[j])) {
        join(i, j);
    }
    let mut loops: std::collections::BTreeMap<usize, Vec<u32>> = Default::default();
    for (i, &v) in vertices.iter().enumerate() {
        loops.entry(root(&mut parent, i)).or_default().push(v);
    }
    Some(loops.into_values().collect())
}

/// The pairs (i, j) of items whose sort keys lie within `tolerance` of each other and that
/// `matches`: a sweep over the sorted keys, so that a mesh's many walls are not compared
/// all with all (items that match lie within the tolerance in every coordinate, so in the
/// key's).
fn near_pairs(
    keys: &[f32],
    tolerance: f32,
    mut matches: impl FnMut(usize, usize) -> bool,
) -> Vec<(usize, usize)> {
    let mut order: Vec<usize> = (0..keys.len()).collect();
    order.sort_by(|&a, &b| keys[a].total_cmp(&keys[b]));
    let mut pairs = Vec::new();
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if keys[j] - keys[i] > tolerance {
                break;
            }
            if matches(i, j) {
                pairs.push((i, j));
            }
        }
    }
    pairs
}

/// The plane (unit normal, offset) through the `rim` points, turned away from the `inner`
/// points, where every rim point lies on it and every inner point on its near side, both
/// within `tolerance` (None otherwise: then no plane closes the inner layer off).
fn rim_plane(rim: &[Vec3], inner: &[Vec3], tolerance: f32) -> Option<(Vec3, f32)> {
    let p0 = *rim.first()?;
    let farthest = |from: &dyn Fn(Vec3) -> f32| {
        rim.iter()
            .copied()
            .max_by(|a, b| from(*a).total_cmp(&from(*b)))
    };
    let p1 = farthest(&|p| p.distance(p0))?;
    let axis = (p1 - p0).normalize_or_zero();
    let p2 = farthest(&|p| (p - p0).reject_from_normalized(axis).length())?;
    let mut normal = (p1 - p0).cross(p2 - p0).normalize_or_zero();
    if normal == Vec3::ZERO {
        return None;
    }
    let offset = |p: Vec3| normal.dot(p - p0);
    if rim.iter().any(|&p| offset(p).abs() > tolerance) {
        return None;
    }
    let (below, above) = inner.iter().fold((false, false), |(b, a), &p| {
        (b || offset(p) < -tolerance, a || offset(p) > tolerance)
    });
    if below && above {
        return None;
    }
    if above {
        normal = -normal;
    }
    Some((normal, normal.dot(p0)))
}

/// The inner layer of a shell that is closed, or open only where parallel planes close it
/// off (a cylinder's open ends), as a surface, and whether the eye lies inside the volume it
/// encloses (cached for the last eye).
///
/// Why the inner layer can be left undrawn: a walk that starts on it (turned towards the eye
/// on the shell's far side) enters the shell from that volume. With the eye outside the
/// volume, the ray got there either through the inner layer from the shell's side or
/// through an open end. The first: it entered the shell through the outer layer (a seam's
/// walls lie inside the shell, and an open end's walls in its rim plane, see below), where
/// the surface lies below it (h = top ≥ D), and left through the inner layer, where the
/// surface lies above it (h = base ≤ D); so it crossed the surface in between, nearer than
/// any walk from the inner layer can hit. The second is ruled out by the rim planes: the
/// inner layer lies on one side of each and the rim's walls in it, the eye must lie on that
/// side too, and a ray crosses a plane once, away from the eye.
/// (Assumed: the inner layer does not intersect itself, as an offset of the base mesh by
/// less than its curvature radii does not.) Drawn, those walks cost what the visible ones
/// do: on llvmpipe a fragment's walk runs, masked, until every lane of its group is done,
/// so the nearest-hit early-out saves little (docs/performance.md).
pub struct InnerLayer {
    triangles: Vec<[Vec3; 3]>,
    /// Where the shell is open: per rim loop the plane through it (unit normal away from the
    /// inner layer, offset); all parallel.
    rim_planes: Vec<(Vec3, f32)>,
    /// The parity ray's direction: parallel to the rim planes, so that it never meets an open
    /// end, and aligned with no mesh axis or diagonal.
    ray: Vec3,
    /// A sphere around the inner layer (the mean of its points and its box's diagonal, which
    /// reaches every point), holding the open ends too (their rims are inner-layer points).
    centre: Vec3,
    radius: f32,
    last: Option<(Vec3, bool)>,
}

impl InnerLayer {
    /// The inner layer among the boundary `faces`, where the shell is closed or each loop of
    /// its rim lies, with its walls, in a plane that the inner layer does not cross, all
    /// planes parallel.
    pub fn of(shell: &Shell, faces: &[(u32, u32)], positions: Option<&[Vec3]>) -> Option<Self> {
        // Each face wound towards its tetrahedron's fourth vertex: outward from the volume.
        let triangles: Vec<[Vec3; 3]> = faces
            .iter()
            .filter(|&&f| layer(shell, f) == Layer::Inner)
            .map(|&(ti, m)| {
                let t = &shell.tetrahedra[ti as usize];
                let [a, b, c] = FACES[m as usize].map(|k| shell.vertices[t[k] as usize].position);
                let fourth = 6 - FACES[m as usize].iter().sum::<usize>();
                let o = shell.vertices[t[fourth] as usize].position;
                if (b - a).cross(c - a).dot(o - a) >= 0.0 {
                    [a, b, c]
                } else {
                    [a, c, b]
                }
            })
            .collect();
        if triangles.is_empty() {
            return None;
        }
        let points: Vec<Vec3> = triangles.iter().flatten().copied().collect();
        let size = extent(&points);
        // The seam tolerance's argument: f32 rounding of a closed-form rim.
        let tolerance = 1e-5 * size;
        // A rim loop's plane must hold its walls too (both layers' copies of its vertices):
        // then no ray from the eye's side can enter the shell through a wall, where it could
        // run below the surface without crossing it.
        let n = shell.base_vertex_count();
        let rim_planes = inner_rim(shell, faces, positions)?
            .iter()
            .map(|rim| {
                let walls: Vec<Vec3> = rim
                    .iter()
                    .flat_map(|&i| [i as usize, i as usize + n])
                    .map(|k| shell.vertices[k].position)
                    .collect();
                rim_plane(&walls, &points, tolerance)
            })
            .collect::<Option<Vec<_>>>()?;
        let generic = Vec3::new(0.5773, 0.6149, 0.5371).normalize();
        let ray = match rim_planes.first() {
            None => generic,
            Some(&(normal, _)) => {
                // The ends of one closed-form mesh are parallel to f32 rounding (~1e-6 in the
                // normal); a tilt left within this bound is made safe in `encloses`.
                if rim_planes
                    .iter()
                    .any(|&(m, _)| m.cross(normal).length() > 1e-4)
                {
                    return None;
                }
                generic.reject_from_normalized(normal).normalize()
            }
        };
        // The volume by the divergence theorem on the field (x·e) e, e = the ray, whose flux
        // through the planar open ends (normals ⟂ e) vanishes, so the inner layer's faces
        // alone give it. It must be positive and not flat: a layer wound the other way (the
        // volume outside it) or a flat open grid closes nothing off.
        let volume: f32 = triangles
            .iter()
            .map(|&[a, b, c]| ((a + b + c) / 3.0).dot(ray) * ray.dot((b - a).cross(c - a)) / 2.0)
            .sum();
        // Negated on purpose: a NaN volume (degenerate faces) closes nothing off either.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(volume > 1e-6 * size.powi(3)) {
            return None;
        }
        Some(Self {
            triangles,
            rim_planes,
            ray,
            centre: points.iter().fold(Vec3::ZERO, |c, &p| c + p) / points.len() as f32,
            radius: size,
            last: None,
        })
    }

    /// Whether the eye lies inside the inner layer's volume, or where it may see the inner
    /// layer through the shell's open end (beyond the rim plane): the parity of a ray's
    /// crossings with the inner layer. A crossing too near an edge or the ray's origin for
    /// the parity to be certain counts as inside (the safe answer: then the inner layer is
    /// drawn).
    pub fn encloses(&mut self, eye: Vec3) -> bool {
        if let Some((at, inside)) = self.last {
            if at == eye {
                return inside;
            }
        }
        // Beyond a rim plane, or on it, the eye may look in through that open end (the margin:
        // ten times the f32 rounding of n·eye − offset, ~1e-7 of |eye| and of the offset,
        // which is at most the mesh's size). And where the parity ray, nearly parallel to the
        // planes, reaches one before it has left the sphere around the inner layer, it may
        // pass through that end: uncertain.
        let reach = (eye - self.centre).length() + self.radius;
        if self.rim_planes.iter().any(|&(normal, offset)| {
            let gap = offset - normal.dot(eye);
            let closing = normal.dot(self.ray);
            gap <= 1e-6 * (1.0 + eye.length()) || (closing > 0.0 && gap < closing * reach)
        }) {
            self.last = Some((eye, true));
            return true;
        }
        let dir = self.ray;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::presets;
    use crate::shell::adjacency;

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
    fn the_inner_layer_separates_its_volume_from_the_eye() {
        // Closed (torus, earth) and a cylinder open at both ends (head).
        for name in ["torus", "earth", "head"] {
            let (scene, shell, faces) = preset_shell(name);
            let mut inner = InnerLayer::of(&shell, &faces, Some(&scene.mesh.positions))
                .unwrap_or_else(|| panic!("{name}: no inner layer"));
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
        // Below the head's open bottom (y = -0.1028) and above its open top (y = 0.0588) the
        // eye may look in: drawn, wherever it is outside the cylinder.
        let (scene, shell, faces) = preset_shell("head");
        let mut inner = InnerLayer::of(&shell, &faces, Some(&scene.mesh.positions)).unwrap();
        assert_eq!(inner.rim_planes.len(), 2);
        assert!(inner.encloses(Vec3::new(0.05, -0.3, 0.1)));
        assert!(inner.encloses(Vec3::new(0.05, 0.3, 0.1)));
        assert!(!inner.encloses(Vec3::new(0.3, 0.0, 0.3)));
    }

    #[test]
    fn shells_that_close_nothing_off_have_no_inner_layer_to_leave_out() {
        // crater is a height field over a flat open grid: no volume. half-donut's cut lies in
        // a plane, but the walls at its rim lean out of it (its normals there are not in the
        // plane), so a ray could enter the shell through them below the surface.
        for name in ["crater", "half-donut"] {
            let (scene, shell, faces) = preset_shell(name);
            assert!(
                InnerLayer::of(&shell, &faces, Some(&scene.mesh.positions)).is_none(),
                "{name}"
            );
        }
        // Negative control: the torus opened at one seam vertex (moved by 1e-3 of the
        // mesh's extent, a hundred times the seam tolerance) is open, with no plane to
        // close it.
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
        // Negative control: the head with one vertex of its bottom rim off the rim's plane
        // (by 1e-3 of the extent) has no plane there.
        let (scene, mut shell, faces) = preset_shell("head");
        let n = shell.base_vertex_count();
        let bottom = (0..n)
            .min_by(|&a, &b| {
                shell.vertices[a]
                    .position
                    .y
                    .total_cmp(&shell.vertices[b].position.y)
            })
            .unwrap();
        assert!(InnerLayer::of(&shell, &faces, Some(&scene.mesh.positions)).is_some());
        shell.vertices[bottom].position.y -= 1e-3 * crate::shell::mesh_extent(&scene.mesh);
        assert!(InnerLayer::of(&shell, &faces, Some(&scene.mesh.positions)).is_none());
    }
}
