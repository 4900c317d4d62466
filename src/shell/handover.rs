//! The smooth mapping's hand-over between neighbouring prisms.
//!
//! Two prisms' smooth shells meet in the ruled surface P(t) + s·h·N̂(t) over their shared
//! edge, but their tetrahedra meet in its flat two-triangle split. So between the two, a
//! point lies in one prism's tetrahedra and on the other's shell. The prism's own map
//! (`Prism::invert`), extended past its edge, places such a point a little off; on a coarse
//! mesh with strong relief that moves bumps into or out of grazing rays (the torus preset:
//! 33 pixels of 500² off by 0.3–1.5 world units). Handed over, the point is mapped through
//! the prism it belongs to. The exact reference always hands over
//! (`reference::exact::smooth`); the ray cast applies a fitted per-edge correction instead
//! (`shell::handover_fit`, glsl/include/smooth.glsl `handed_over`).

use glam::{DVec2, DVec3, Vec3};

use crate::shell::mapping::{Prism, CPU_ITERATIONS};

/// No prism across that edge (the mesh's rim, or a crease where the two sides' normals
/// differ, so their smooth shells do not meet in one surface).
pub const NO_NEIGHBOUR: u32 = u32::MAX;

/// Barycentric weights (b0, b1, b2) of b.
pub fn weights(b: DVec2) -> [f64; 3] {
    [b.x, b.y, 1.0 - b.x - b.y]
}

/// Per prism, per corner k: the prism across the base edge opposite corner k, or
/// [`NO_NEIGHBOUR`]. Two prisms are neighbours where the edge's two corners have the same
/// positions and normals on both: their smooth shells then share the ruled surface over that
/// edge. Across a uv seam the neighbour still counts: its own uvs are the surface's there.
pub fn prism_neighbours(prisms: &[Prism]) -> Vec<[u32; 3]> {
    use std::collections::HashMap;
    type Corner = ([u32; 3], [u32; 3]);
    // Adding 0.0 turns −0.0 into 0.0, which compare equal but differ in bits (an OBJ's
    // seam vertices carry both).
    let bits = |v: Vec3| v.to_array().map(|c| (c + 0.0).to_bits());
    let corner = |p: &Prism, k: usize| -> Corner { (bits(p.p[k]), bits(p.n[k])) };
    let mut by_edge: HashMap<[Corner; 2], Vec<(u32, usize)>> =
        HashMap::with_capacity(prisms.len() * 2);
    for (pi, p) in prisms.iter().enumerate() {
        for k in 0..3 {
            let mut key = [corner(p, (k + 1) % 3), corner(p, (k + 2) % 3)];
            key.sort_unstable();
            by_edge.entry(key).or_default().push((pi as u32, k));
        }
    }
    let mut out = vec![[NO_NEIGHBOUR; 3]; prisms.len()];
    for sides in by_edge.values() {
        // A non-manifold edge (three or more prisms) has no one other side.
        if let [(a, ka), (b, kb)] = sides[..] {
            if a != b {
                out[a as usize][ka] = b;
                out[b as usize][kb] = a;
            }
        }
    }
    out
}

impl Prism {
    /// The start of Newton in `next` for a point this prism's inversion placed at b: the
    /// point of their shared edge nearest b (b's weights clamped to the triangle), in
    /// `next`'s barycentrics; None where the two share no corner.
    pub(crate) fn edge_start(&self, next: &Prism, b: DVec2) -> Option<DVec2> {
        let w = weights(b);
        let mut start = [0.0f64; 3];
        let mut total = 0.0;
        for (k, &pk) in self.p.iter().enumerate() {
            if let Some(j) = next.p.iter().position(|&q| q == pk) {
                start[j] = w[k].max(0.0);
                total += start[j];
            }
        }
        (total > 0.0).then(|| DVec2::new(start[0] / total, start[1] / total))
    }

    /// Where a point x that this prism's inversion placed at (b, h) outside its triangle
    /// really belongs: the smooth shell of `next`, the prism across the edge it left by.
    /// Newton there starts from the point of the shared edge nearest b; returns `next`'s
    /// (b, h) when that converges inside `next`'s triangle, else None (the caller keeps this
    /// prism's value).
    pub fn cross_over(
        &self,
        next: &Prism,
        x: DVec3,
        s: f64,
        b: DVec2,
        h: f64,
        iterations: u32,
    ) -> Option<(DVec2, f64)> {
        let start = self.edge_start(next, b)?;
        let (nb, nh) = next.invert(x, s, (start, h), iterations)?;
        // A point left behind by more than rounding on the far side too is in neither:
        // keep this prism's value.
        let inside = weights(nb).iter().all(|&v| v >= -1e-9);
        inside.then_some((nb, nh))
    }
}

/// The hand-over of point x, which prism `pi`'s inversion placed at (b, h): the edge it
/// left by (opposite corner k), the index of the neighbour across it and x's (b, h) there
/// ([`Prism::cross_over`]), or None where b is inside the triangle or no neighbour takes it.
pub fn hand_over_by_edge(
    prisms: &[Prism],
    neighbours: &[[u32; 3]],
    pi: usize,
    x: DVec3,
    s: f64,
    (b, h): (DVec2, f64),
) -> Option<(usize, usize, DVec2, f64)> {
    let w = weights(b);
    let k = (0..3).min_by(|&i, &j| w[i].total_cmp(&w[j]))?;
    if w[k] >= 0.0 {
        return None;
    }
    let next = *neighbours.get(pi)?.get(k)?;
    let other = prisms.get(next as usize)?;
    let (nb, nh) = prisms[pi].cross_over(other, x, s, b, h, CPU_ITERATIONS)?;
    Some((k, next as usize, nb, nh))
}

/// [`hand_over_by_edge`] without the edge.
pub fn hand_over(
    prisms: &[Prism],
    neighbours: &[[u32; 3]],
    pi: usize,
    x: DVec3,
    s: f64,
    bh: (DVec2, f64),
) -> Option<(usize, DVec2, f64)> {
    hand_over_by_edge(prisms, neighbours, pi, x, s, bh).map(|(_, q, nb, nh)| (q, nb, nh))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    /// Two prisms of a unit sphere sharing the edge p0–p1 (normals radial, 60°–90° apart).
    fn neighbours_on_a_sphere() -> (Prism, Prism) {
        let p0 = Vec3::new(1.0, 0.0, 0.0);
        let p1 = Vec3::new(0.0, 1.0, 0.0);
        let a = Vec3::new(0.5, 0.5, std::f32::consts::FRAC_1_SQRT_2).normalize();
        let b = Vec3::new(0.5, 0.5, -std::f32::consts::FRAC_1_SQRT_2).normalize();
        let prism = |p: [Vec3; 3]| Prism {
            p,
            n: p.map(|v| v.normalize()),
            uv: [
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(0.3, 1.0),
            ],
        };
        (prism([p0, p1, a]), prism([p1, p0, b]))
    }

    /// A point on the neighbour's shell near the shared edge: its own prism's inversion
    /// places it beyond the edge (the weight of the corner opposite the edge negative), and
    /// `cross_over` recovers the neighbour's (b, h) to Newton's precision. A point on the
    /// prism's own side is in neither's other: `cross_over` refuses it.
    #[test]
    fn cross_over_finds_the_point_on_the_neighbours_shell() {
        let (a, b) = neighbours_on_a_sphere();
        assert_eq!(
            prism_neighbours(&[a, b]),
            vec![
                [NO_NEIGHBOUR, NO_NEIGHBOUR, 1],
                [NO_NEIGHBOUR, NO_NEIGHBOUR, 0]
            ]
        );
        let s = 0.3;
        for (b0, b1, h) in [(0.4, 0.55, 0.5), (0.1, 0.89, 1.0), (0.7, 0.28, 0.0)] {
            // In b's own barycentrics: corner 2 (opposite the shared edge) weighs 1 − b0 − b1.
            let bb = DVec2::new(b0, b1);
            let x = b.point(bb, h, s);
            let start = (DVec2::new(b1, b0), h); // the same edge point in a's corner order
            let (ab, ah) = a
                .invert(x, s, start, CPU_ITERATIONS)
                .expect("a's extension inverts");
            let w = weights(ab);
            assert!(w[2] < 0.0, "{bb:?} lies beyond a's edge: weights {w:?}");
            let (gb, gh) = a
                .cross_over(&b, x, s, ab, ah, CPU_ITERATIONS)
                .expect("b takes it");
            assert!(
                (gb - bb).length() < 1e-10 && (gh - h).abs() < 1e-10,
                "{gb:?} {gh} vs {bb:?} {h}"
            );
            // a's own extension puts it elsewhere in uv (what the hand-over is for).
            assert!((a.uv_at(ab) - b.uv_at(bb)).length() > 1e-3);
            // A point of a's own shell (at a's barycentrics bb): b hands it to a, while a,
            // asked to hand it to b, refuses, since b's inversion puts it outside b.
            let own = a.point(bb, h, s);
            assert!(b
                .cross_over(&a, own, s, DVec2::new(b1, b0), h, CPU_ITERATIONS)
                .is_some());
            assert!(a.cross_over(&b, own, s, bb, h, CPU_ITERATIONS).is_none());
        }
    }

    /// Every edge of a closed mesh has its neighbour, both ways, including across the uv
    /// seams of the torus asset, whose seam vertices carry both 0.0 and −0.0 (equal values,
    /// different bits).
    #[test]
    fn prism_neighbours_pair_every_edge_of_a_closed_mesh() {
        let scene = crate::scene::presets::scene("torus").unwrap();
        let mesh = &scene.mesh;
        assert!(
            mesh.positions.iter().chain(&mesh.normals).any(|v| v
                .to_array()
                .iter()
                .any(|c| c.to_bits() == (-0.0f32).to_bits())),
            "the asset has no −0.0 left to test"
        );
        let next = prism_neighbours(&crate::shell::mapping::prisms_of(mesh));
        for (pi, n) in next.iter().enumerate() {
            for &q in n {
                assert_ne!(q, NO_NEIGHBOUR, "prism {pi}: an edge without a neighbour");
                assert!(
                    next[q as usize].contains(&(pi as u32)),
                    "{pi} → {q} is one-way"
                );
            }
        }
    }
}
