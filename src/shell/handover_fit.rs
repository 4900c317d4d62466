//! The ray cast's hand-over: per edge of a prism, a fitted correction from the prism's own
//! smooth map, extended past the edge, to the neighbour's.
//!
//! A point beyond edge k of prism P (its weight w_k = −ε < 0) belongs to the neighbour Q's
//! shell (`handover`). Q's (uv, h) of it is P's extended (uv, h) plus a correction that
//! vanishes on the edge, where the two shells share the ruled surface (up to a uv seam's
//! offset, affine along the edge), and grows with ε. So the correction is
//!
//!   Δ(uv, h) = seam + w·seam_slope + ε·(g0 + w·g1 + h·g2 + w·h·g3),
//!
//! w = w_i the weight of the edge's first corner i = k + 1, fitted by least squares to the
//! exact hand-over (Newton in Q, f64) over the region the prism's tetrahedra reach beyond
//! the edge. On the GPU that is a few multiply-adds per sample instead of a Newton solve in
//! the neighbour (which on llvmpipe every fragment pays, masked, whether it needs it or not).
//! Bases compared on the torus preset (max |Δf| over its 49,272 handed-over face points, a
//! probe whose grid padding differed slightly from fit_edge's; uncorrected 1.7e-2): ε alone
//! 3.0e-3, ε·(1, w, h, ε) 9.8e-4, ε·(1, w, h, w·h) 3.8e-4, nine terms to second order
//! 1.1e-4. The bilinear one is kept: four vectors, one std430 record of four vec4 with the
//! seam in their w (as built here: 4.3e-4, `tetradisp shell --mapping smooth`).

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use crate::scene::heightmap::HeightMap;
use crate::shell::handover::{hand_over_by_edge, weights};
use crate::shell::mapping::{Prism, CPU_ITERATIONS};
use crate::shell::ShellVertex;

/// The correction across one edge (see the module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EdgeFit {
    /// The neighbour's uv minus the prism's at the edge's corner j (k + 2), and its change
    /// towards corner i (k + 1): zero but across a uv seam.
    pub seam: DVec2,
    pub seam_slope: DVec2,
    /// Coefficients of ε, ε·w, ε·h, ε·w·h in (Δu, Δv, Δh).
    pub g: [DVec3; 4],
}

impl EdgeFit {
    /// Δ(uv, h) at a point whose weights beyond the edge are ε = −w_k > 0 and w = w_i, at
    /// height h.
    pub fn correction(&self, eps: f64, w: f64, h: f64) -> DVec3 {
        let g = &self.g;
        let seam = self.seam + self.seam_slope * w;
        seam.extend(0.0) + (g[0] + g[1] * w + (g[2] + g[3] * w) * h) * eps
    }

    /// The prism's own (b, h) beyond edge k, corrected: the neighbour's (uv, h).
    pub fn apply(&self, prism: &Prism, k: usize, b: DVec2, h: f64) -> (DVec2, f64) {
        let w = weights(b);
        let d = self.correction(-w[k], w[(k + 1) % 3], h);
        (prism.uv_at(b) + d.truncate(), h + d.z)
    }
}

/// What the hand-over does for one prism.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PrismHandover {
    /// Max |f_own − f_neighbour| (f = h − D(uv), height units) over the points of its
    /// tetrahedra that belong to a neighbour: what mapping them by the prism's own map errs.
    pub margin: f32,
    /// The same with the fitted correction applied (what the ray cast's hand-over errs).
    pub residual: f32,
    /// Per edge (opposite corner k), the correction; None where nothing there differs.
    pub edges: [Option<EdgeFit>; 3],
}

/// Below f32's resolution of heights in [0, 1] the two maps agree for the GPU.
const NEGLIGIBLE: f64 = 1e-6;

/// A point of a prism's tetrahedra that belongs to a neighbour: the edge it left by, its
/// own (b, h) and the neighbour's f there.
struct Crossing {
    edge: usize,
    b: DVec2,
    h: f64,
    f_next: f64,
}

/// Per prism, the hand-over's corrections and how well they do (see [`PrismHandover`]).
/// The points that matter lie between a tetrahedron's side face and the shells' shared
/// ruled surface, deepest on the face, so they are sought on a grid over the tetrahedra's
/// faces (K = 8 per edge). `tets` are the shell's tetrahedra before any are dropped, three
/// per prism in prism order (`tetra::split_prisms`).
pub fn prism_handovers(
    prisms: &[Prism],
    neighbours: &[[u32; 3]],
    vertices: &[ShellVertex],
    tets: &[[u32; 4]],
    heights: &HeightMap,
    s: f32,
) -> Vec<PrismHandover> {
    let s = s as f64;
    let f = |uv: DVec2, h: f64| h - heights.sample(uv.x as f32, uv.y as f32) as f64;
    prisms
        .par_iter()
        .enumerate()
        .map(|(pi, prism)| {
            if prism.is_flat() {
                return PrismHandover::default();
            }
            let crossings = crossings(prisms, neighbours, vertices, tets, pi, s, &f);
            let mut out = PrismHandover::default();
            let mut margin = [0f64; 3];
            for c in &crossings {
                let e = (f(prism.uv_at(c.b), c.h) - c.f_next).abs();
                if e.is_finite() {
                    margin[c.edge] = margin[c.edge].max(e);
                }
            }
            for k in 0..3 {
                if margin[k] < NEGLIGIBLE {
                    continue;
                }
                let next = &prisms[neighbours[pi][k] as usize];
                let on_edge = crossings.iter().filter(|c| c.edge == k);
                out.edges[k] = fit_edge(prism, next, k, s, on_edge);
            }
            let mut residual = 0f64;
            for c in &crossings {
                let (uv, h) = match out.edges[c.edge] {
                    Some(fit) => fit.apply(prism, c.edge, c.b, c.h),
                    None => (prism.uv_at(c.b), c.h),
                };
                let e = (f(uv, h) - c.f_next).abs();
                if e.is_finite() {
                    residual = residual.max(e);
                }
            }
            out.margin = margin.into_iter().fold(0.0, f64::max) as f32;
            out.residual = residual as f32;
            out
        })
        .collect()
}

/// The face-grid points of prism `pi`'s tetrahedra that its inversion places beyond an
/// edge and the neighbour there takes.
fn crossings(
    prisms: &[Prism],
    neighbours: &[[u32; 3]],
    vertices: &[ShellVertex],
    tets: &[[u32; 4]],
    pi: usize,
    s: f64,
    f: &impl Fn(DVec2, f64) -> f64,
) -> Vec<Crossing> {
    const K: u32 = 8;
    let prism = &prisms[pi];
    let mut out = Vec::new();
    for tet in tets.get(3 * pi..3 * pi + 3).unwrap_or(&[]) {
        let Some(map) = crate::shell::tetra::world_to_texture(vertices, tet) else {
            continue;
        };
        let v = tet.map(|i| vertices[i as usize].position.as_dvec3());
        for face in crate::shell::tetra::FACES {
            for i in 0..=K {
                for j in 0..=K - i {
                    let (wa, wb) = (i as f64 / K as f64, j as f64 / K as f64);
                    let x = v[face[0]] * wa + v[face[1]] * wb + v[face[2]] * (1.0 - wa - wb);
                    let tex = (map * x.extend(1.0)).truncate();
                    let Some((b, h)) = prism
                        .b_of_uv(tex.truncate())
                        .and_then(|b0| prism.invert(x, s, (b0, tex.z), CPU_ITERATIONS))
                    else {
                        continue;
                    };
                    if let Some((edge, q, nb, nh)) =
                        hand_over_by_edge(prisms, neighbours, pi, x, s, (b, h))
                    {
                        let f_next = f(prisms[q].uv_at(nb), nh);
                        out.push(Crossing { edge, b, h, f_next });
                    }
                }
            }
        }
    }
    out
}

/// The least-squares fit of [`EdgeFit`] across edge k of `prism` into `next`, on a grid
/// over the region the crossings span: the edge's length (9 points), their heights (5,
/// widened by a tenth of their range) and ε up to 1.1 × theirs (4). The grid, not the
/// crossings themselves, keeps the normal equations well posed (the crossings of one edge
/// can be a few points at one height). None where the two share no edge or the fit is
/// singular.
fn fit_edge<'a>(
    prism: &Prism,
    next: &Prism,
    k: usize,
    s: f64,
    crossings: impl Iterator<Item = &'a Crossing>,
) -> Option<EdgeFit> {
    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
    let corner = |c: usize| next.p.iter().position(|&q| q == prism.p[c]);
    let (qi, qj) = (corner(i)?, corner(j)?);
    let seam_at = |c: usize, q: usize| next.uv[q].as_dvec2() - prism.uv[c].as_dvec2();
    let seam = seam_at(j, qj);
    let seam_slope = seam_at(i, qi) - seam;
    let (mut eps_max, mut lo, mut hi) = (0f64, f64::INFINITY, f64::NEG_INFINITY);
    for c in crossings {
        eps_max = eps_max.max(-weights(c.b)[k]);
        (lo, hi) = (lo.min(c.h), hi.max(c.h));
    }
    if lo > hi {
        return None; // no crossings
    }
    // A floor keeps the columns of ε well scaled where the crossings hug the edge.
    let eps_max = (1.1 * eps_max).max(1e-4);
    let pad = 0.1 * (hi - lo) + 1e-3;
    let (lo, hi) = (lo - pad, hi + pad);
    // Normal equations of the four basis functions, one right-hand side per component.
    let mut ata = [[0f64; 4]; 4];
    let mut atb = [DVec3::ZERO; 4];
    for ie in 0..=8 {
        for ih in 0..=4 {
            for iq in 1..=4 {
                let e = ie as f64 / 8.0;
                let h = lo + (hi - lo) * ih as f64 / 4.0;
                let eps = eps_max * iq as f64 / 4.0;
                let mut w = [0.0; 3];
                (w[k], w[i], w[j]) = (-eps, e * (1.0 + eps), (1.0 - e) * (1.0 + eps));
                let b = DVec2::new(w[0], w[1]);
                let x = prism.point(b, h, s);
                // Newton in the neighbour, not required to land inside its triangle: the
                // fit models its map's smooth extension near the corners too.
                let Some((nb, nh)) = prism
                    .edge_start(next, b)
                    .and_then(|st| next.invert(x, s, (st, h), CPU_ITERATIONS))
                else {
                    continue;
                };
                let seam_here = seam + seam_slope * w[i];
                let d = (next.uv_at(nb) - prism.uv_at(b) - seam_here).extend(nh - h);
                let basis = [eps, eps * w[i], eps * h, eps * w[i] * h];
                for r in 0..4 {
                    for c in 0..4 {
                        ata[r][c] += basis[r] * basis[c];
                    }
                    atb[r] += d * basis[r];
                }
            }
        }
    }
    let g = solve4(ata, atb)?;
    Some(EdgeFit {
        seam,
        seam_slope,
        g,
    })
}

/// A 4×4 symmetric positive system by Gaussian elimination with partial pivoting; None
/// where it is singular to f64's precision.
fn solve4(mut a: [[f64; 4]; 4], mut b: [DVec3; 4]) -> Option<[DVec3; 4]> {
    let scale = a.iter().flatten().fold(0f64, |m, v| m.max(v.abs()));
    for c in 0..4 {
        let p = (c..4).max_by(|&x, &y| a[x][c].abs().total_cmp(&a[y][c].abs()))?;
        let pivot = a[p][c];
        if !pivot.is_finite() || pivot.abs() <= 1e-14 * scale {
            return None;
        }
        a.swap(c, p);
        b.swap(c, p);
        for r in (0..4).filter(|&r| r != c) {
            let m = a[r][c] / a[c][c];
            let row = a[c];
            for (x, y) in a[r].iter_mut().zip(row).skip(c) {
                *x -= m * y;
            }
            b[r] -= b[c] * m;
        }
    }
    let x = [0, 1, 2, 3].map(|r| b[r] / a[r][r]);
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shell::mapping::Mapping;
    use crate::shell::{Shell, ShellOptions};

    fn smooth_shell(preset: &str) -> Shell {
        let scene = crate::scene::presets::scene(preset).unwrap();
        let heights = scene.heights.as_ref().unwrap();
        let options = ShellOptions {
            loose: scene.desc.shell.loose,
            min_thickness: scene.desc.shell.min_thickness,
            mapping: Mapping::Smooth,
        };
        Shell::build(&scene.mesh, heights, scene.scale(), options)
    }

    /// On the torus preset (a coarse mesh, thick shell) the prism's own map errs by more
    /// than 1e-2 in f = h − D beyond its edges; corrected it must err by at most 1e-3: an
    /// error δ in f moves a hit along the normal by δ·s, and 1e-3·s is the goal for
    /// the mean depth error, which the correction must not eat on its own. Measured: 4.3e-4.
    #[test]
    fn the_fitted_handover_is_within_the_depth_goal_where_the_own_map_is_not() {
        let shell = smooth_shell("torus");
        let margin = shell.handover.iter().map(|h| h.margin).fold(0.0, f32::max);
        let residual = shell
            .handover
            .iter()
            .map(|h| h.residual)
            .fold(0.0, f32::max);
        let fitted: usize = shell
            .handover
            .iter()
            .map(|h| h.edges.iter().flatten().count())
            .sum();
        eprintln!("torus: {fitted} edges fitted, own map errs {margin:.2e}, fit {residual:.2e}");
        assert!(
            margin > 1e-2,
            "the case does not need the hand-over: {margin}"
        );
        assert!(residual <= 1e-3, "the fit errs by {residual}");
        assert!(fitted > 0);
        for h in &shell.handover {
            assert!(h.residual.is_finite() && h.residual <= h.margin.max(1e-6));
        }
    }

    /// On the edge the correction is the seam alone: at ε = 0 it gives the neighbour's uv,
    /// exactly (the two shells share the ruled surface there). The earth preset has uv
    /// seams among its fitted edges (the date line, a whole period in u, and the poles,
    /// where each triangle has its own u at the pole).
    #[test]
    fn the_correction_vanishes_on_the_edge_but_for_the_seam() {
        let shell = smooth_shell("earth");
        let mut seams = 0;
        for (pi, h) in shell.handover.iter().enumerate() {
            for (k, fit) in h.edges.iter().enumerate() {
                let Some(fit) = fit else { continue };
                let (p, q) = (
                    &shell.prisms[pi],
                    &shell.prisms[shell.prism_neighbours[pi][k] as usize],
                );
                let (i, j) = ((k + 1) % 3, (k + 2) % 3);
                for e in [0.0, 0.3, 1.0] {
                    let mut w = [0.0; 3];
                    (w[i], w[j]) = (e, 1.0 - e);
                    let b = DVec2::new(w[0], w[1]);
                    // The same edge point in the neighbour's corners.
                    let qb = p.edge_start(q, b).unwrap();
                    let (uv, hh) = fit.apply(p, k, b, 0.5);
                    assert!((uv - q.uv_at(qb)).length() < 1e-12, "prism {pi} edge {k}");
                    assert_eq!(hh, 0.5);
                }
                seams += (fit.seam.length() > 0.0 || fit.seam_slope.length() > 0.0) as usize;
            }
        }
        assert!(seams > 0, "no seam edge among the fitted ones");
    }
}
