//! How a point inside a prism maps to texture space (u, v, h).
//!
//! `affine` (the paper): each tetrahedron's map is affine, interpolating its four vertices.
//! On a curved base mesh that is not the displaced surface P(b) + s·N̂(b)·D(uv(b)) (b the
//! barycentrics on the base triangle, P and N interpolated, N̂ = N/|N|): the tetrahedral
//! distortion, set by the base mesh and not by the sample count.
//!
//! `smooth`: a point x is mapped through the smooth shell of its prism,
//! X(b, h) = P(b) + s·h·N̂(b): the (b, h) with X(b, h) = x, found by Newton's method from the
//! tetrahedron's affine estimate (`Prism::invert`), so that h = D(uv(b)) is the smooth
//! surface. X agrees with the affine prism at its six corners; in between the smooth surface
//! lies outside the flat-faced tetrahedra by up to `Prism::bulge`, which the shell's bounds
//! are widened by. glsl/include/smooth.glsl is the same Newton step in f32.

use glam::{DVec2, DVec3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mapping {
    /// Affine per tetrahedron (the paper).
    #[default]
    Affine,
    /// Through the smooth shell of each prism (interpolated, normalised normals).
    Smooth,
}

impl std::fmt::Display for Mapping {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Mapping::Affine => "affine",
            Mapping::Smooth => "smooth",
        })
    }
}

/// A base triangle: positions, unit normals and uvs of its three vertices, in the order
/// barycentric b = (b0, b1) refers to (b2 = 1 − b0 − b1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prism {
    pub p: [Vec3; 3],
    pub n: [Vec3; 3],
    pub uv: [Vec2; 3],
}

/// Newton iterations the CPU allows (it converges quadratically from the affine estimate;
/// the cap only bounds failures).
pub const CPU_ITERATIONS: u32 = 30;

impl Prism {
    fn d(&self) -> ([DVec3; 3], [DVec3; 3]) {
        (self.p.map(|v| v.as_dvec3()), self.n.map(|v| v.as_dvec3()))
    }

    /// X(b, h) = P(b) + s·h·N̂(b).
    pub fn point(&self, b: DVec2, h: f64, s: f64) -> DVec3 {
        let (p, n) = self.d();
        let w = [b.x, b.y, 1.0 - b.x - b.y];
        let pb = p[0] * w[0] + p[1] * w[1] + p[2] * w[2];
        let nb = n[0] * w[0] + n[1] * w[1] + n[2] * w[2];
        pb + nb.normalize_or_zero() * (s * h)
    }

    pub fn uv_at(&self, b: DVec2) -> DVec2 {
        let uv = self.uv.map(|v| v.as_dvec2());
        uv[2] + (uv[0] - uv[2]) * b.x + (uv[1] - uv[2]) * b.y
    }

    /// b of a uv on this triangle's (affine) uv map; None for a degenerate uv triangle.
    pub fn b_of_uv(&self, uv: DVec2) -> Option<DVec2> {
        let t = self.uv.map(|v| v.as_dvec2());
        let (e0, e1) = (t[0] - t[2], t[1] - t[2]);
        let det = e0.x * e1.y - e0.y * e1.x;
        if det.abs() < 1e-300 {
            return None;
        }
        let r = uv - t[2];
        Some(DVec2::new(
            (r.x * e1.y - r.y * e1.x) / det,
            (e0.x * r.y - e0.y * r.x) / det,
        ))
    }

    /// The (b, h) with X(b, h) = x, by Newton's method from `start`, or None when the
    /// iteration fails (singular Jacobian, a step that does not reduce the residual after
    /// halving, no convergence within `iterations`): the caller keeps the affine value.
    /// Safeguards: a step is halved until the residual falls (at most 8 times), b moves at
    /// most 0.5 per step, and nothing non-finite is ever returned.
    // The negated compares are the NaN guards: a NaN length or determinant fails them.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn invert(
        &self,
        x: DVec3,
        s: f64,
        start: (DVec2, f64),
        iterations: u32,
    ) -> Option<(DVec2, f64)> {
        let (p, n) = self.d();
        let (e0, e1) = (p[0] - p[2], p[1] - p[2]);
        let (f0, f1) = (n[0] - n[2], n[1] - n[2]);
        let scale = e0.length().max(e1.length()).max(s.abs()).max(1e-300);
        let residual = |b: DVec2, h: f64| self.point(b, h, s) - x;
        let (mut b, mut h) = start;
        let mut r = residual(b, h);
        for _ in 0..iterations {
            if r.length() <= 1e-13 * scale {
                return Some((b, h));
            }
            let nb = n[2] + f0 * b.x + f1 * b.y;
            let len = nb.length();
            if !(len > 1e-12) {
                return None;
            }
            let nh = nb / len;
            // ∂N̂/∂b_k = (F_k − N̂ (N̂·F_k)) / |N|.
            let dn = |f: DVec3| (f - nh * nh.dot(f)) / len;
            let j0 = e0 + dn(f0) * (s * h);
            let j1 = e1 + dn(f1) * (s * h);
            let j2 = nh * s;
            let (c0, c1, c2) = (j1.cross(j2), j2.cross(j0), j0.cross(j1));
            let det = j0.dot(c0);
            if !(det.abs() > 1e-14 * j0.length() * j1.length() * j2.length()) {
                return None;
            }
            let mut step = -DVec3::new(c0.dot(r), c1.dot(r), c2.dot(r)) / det;
            let db = step.truncate().length();
            if db > 0.5 {
                step *= 0.5 / db;
            }
            let mut accepted = false;
            for _ in 0..8 {
                let (nb2, nh2) = (b + step.truncate(), h + step.z);
                let r2 = residual(nb2, nh2);
                if r2.length() < r.length() {
                    (b, h, r) = (nb2, nh2, r2);
                    accepted = true;
                    break;
                }
                step *= 0.5;
            }
            if !accepted {
                return (r.length() <= 1e-9 * scale).then_some((b, h));
            }
        }
        (r.length() <= 1e-9 * scale && b.is_finite() && h.is_finite()).then_some((b, h))
    }

    /// Smallest |N(b)| over the triangle (on a grid of barycentric points, fine enough for
    /// the normals of a mesh: |N| varies smoothly and is ≥ 1 − θ²/8 for normals θ apart).
    pub fn min_normal_length(&self) -> f64 {
        let n = self.n.map(|v| v.as_dvec3());
        const K: u32 = 16;
        let mut m = f64::INFINITY;
        for i in 0..=K {
            for j in 0..=K - i {
                let (b0, b1) = (i as f64 / K as f64, j as f64 / K as f64);
                let nb = n[0] * b0 + n[1] * b1 + n[2] * (1.0 - b0 - b1);
                m = m.min(nb.length());
            }
        }
        m
    }

    /// How far, in height units, the smooth shell at heights within `lo..hi` can lie outside
    /// the prism's flat-faced tetrahedra with vertex heights `lo..hi`: the normalisation
    /// (the smooth point P + s·h·N̂ is the affine prism's point at height h/|N|, up to
    /// max(|lo|, |hi|)·(1/min|N| − 1) beyond), plus the affine split of the prism's bilinear
    /// map P(b) + s·h·N(b), whose product term deviates by at most (hi − lo)·max|Nᵢ − Nⱼ|/4
    /// (a product of two linear functions off its linear interpolation), over |N|.
    pub fn bulge(&self, lo: f64, hi: f64) -> f64 {
        let n = self.n.map(|v| v.as_dvec3());
        let spread = (n[0] - n[1])
            .length()
            .max((n[1] - n[2]).length())
            .max((n[2] - n[0]).length());
        let m = self.min_normal_length().max(1e-6);
        lo.abs().max(hi.abs()) * (1.0 / m - 1.0) + (hi - lo).abs() * spread / (4.0 * m)
    }

    /// Whether the smooth and the affine map coincide on this prism (all normals equal).
    pub fn is_flat(&self) -> bool {
        self.n[0] == self.n[1] && self.n[1] == self.n[2]
    }
}

/// Per prism: how far (height units) the smooth surface of heights between the prism's
/// bounds lies outside its top and bottom faces (see [`face_deviation`]), grown by a quarter
/// and by 1e-4 for what the grid misses: the widening the smooth mapping's bounds get (none
/// over a flat prism, whose smooth shell is its tetrahedra).
pub fn measured_bulge(
    mesh: &crate::scene::Mesh,
    prisms: &[Prism],
    vertices: &[crate::shell::ShellVertex],
    tets: &[[u32; 4]],
    bounds: &[(f32, f32)],
    s: f32,
) -> Vec<f32> {
    face_deviation(mesh, prisms, vertices, tets, bounds, s)
        .into_iter()
        .zip(prisms)
        // A flat prism's smooth shell is its tetrahedra: no widening, so the shell (and the
        // image) is the affine mapping's own there.
        .map(|(d, p)| {
            if p.is_flat() {
                0.0
            } else {
                (d.outward * 1.25 + 1e-4) as f32
            }
        })
        .collect()
}

/// How the smooth shell departs from a prism's flat-faced tetrahedra, in height units.
#[derive(Clone, Copy, Debug, Default)]
pub struct FaceDeviation {
    /// Largest excess outside the top or bottom face (0 when it lies inside).
    pub outward: f64,
    /// Largest |h_smooth − h_face| in either direction: the tetrahedral distortion at the
    /// shell's faces, which bounds it between them (h interpolates linearly in between on
    /// both maps).
    pub largest: f64,
}

/// Per prism, measured on a grid of base points: the smooth points X(b, hi(b)) and
/// X(b, lo(b)) (hi, lo interpolated from the vertex bounds) are mapped with the affine map of
/// the tetrahedron holding the top (bottom) face, where that face is h = hi(b') exactly, and
/// their offset from it is taken. The offset is a smooth (quadratic) function of b, so a
/// 12-step grid finds its extremes to a few per cent. `tets` is the shell's split (three per
/// prism, bottom face in the first, top face in the third).
pub fn face_deviation(
    mesh: &crate::scene::Mesh,
    prisms: &[Prism],
    vertices: &[crate::shell::ShellVertex],
    tets: &[[u32; 4]],
    bounds: &[(f32, f32)],
    s: f32,
) -> Vec<FaceDeviation> {
    use rayon::prelude::*;
    const K: u32 = 12;
    prisms
        .par_iter()
        .enumerate()
        .map(|(p, prism)| {
            let t = mesh.triangles[p];
            let lo = t.map(|i| bounds[i as usize].0 as f64);
            let hi = t.map(|i| bounds[i as usize].1 as f64);
            let at = |w: [f64; 3], v: [f64; 3]| w[0] * v[0] + w[1] * v[1] + w[2] * v[2];
            let maps = [tets[3 * p], tets[3 * p + 2]]
                .map(|tet| crate::shell::tetra::world_to_texture(vertices, &tet));
            let mut d = FaceDeviation::default();
            for i in 0..=K {
                for j in 0..=K - i {
                    let b = DVec2::new(i as f64 / K as f64, j as f64 / K as f64);
                    let w = [b.x, b.y, 1.0 - b.x - b.y];
                    for (top, map) in [(false, &maps[0]), (true, &maps[1])] {
                        let Some(m) = map else { continue };
                        let h = if top { at(w, hi) } else { at(w, lo) };
                        let tex = (*m * prism.point(b, h, s as f64).extend(1.0)).truncate();
                        let Some(b2) = prism.b_of_uv(tex.truncate()) else {
                            continue;
                        };
                        let w2 = [b2.x, b2.y, 1.0 - b2.x - b2.y];
                        let e = if top {
                            tex.z - at(w2, hi)
                        } else {
                            at(w2, lo) - tex.z
                        };
                        if e.is_finite() {
                            d.outward = d.outward.max(e);
                            d.largest = d.largest.max(e.abs());
                        }
                    }
                }
            }
            d
        })
        .collect()
}

/// The base triangles of `mesh` as prisms, in triangle order.
pub fn prisms_of(mesh: &crate::scene::Mesh) -> Vec<Prism> {
    mesh.triangles
        .iter()
        .map(|t| Prism {
            p: t.map(|i| mesh.positions[i as usize]),
            n: t.map(|i| mesh.normals[i as usize]),
            uv: t.map(|i| mesh.uvs[i as usize]),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curved(thick: f64) -> (Prism, f64) {
        // A patch of a unit sphere: normals radial, strongly curved (60° to 90° apart).
        let p = [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(0.5, 0.5, std::f32::consts::FRAC_1_SQRT_2).normalize(),
        ];
        (
            Prism {
                p,
                n: p.map(|v| v.normalize()),
                uv: [
                    Vec2::new(0.0, 0.0),
                    Vec2::new(1.0, 0.0),
                    Vec2::new(0.3, 1.0),
                ],
            },
            thick,
        )
    }

    /// Newton recovers (b, h) of points of the smooth shell to ~1e-12 from a start as far
    /// off as the affine estimate can be, on a thick shell (s·h up to 0.6 of the radius).
    #[test]
    fn newton_inverts_the_smooth_map_on_thick_shells() {
        for thick in [0.05, 0.3, 0.6] {
            let (prism, s) = curved(thick);
            for (b0, b1, h) in [
                (0.2, 0.3, 0.5),
                (0.01, 0.01, 1.0),
                (0.9, 0.05, 0.0),
                (0.33, 0.33, 0.99),
            ] {
                let b = DVec2::new(b0, b1);
                let x = prism.point(b, h, s);
                let start = (b + DVec2::new(0.08, -0.06), h * 0.8 + 0.05);
                let (gb, gh) = prism
                    .invert(x, s, start, CPU_ITERATIONS)
                    .expect("converges");
                assert!(
                    (gb - b).length() < 1e-10 && (gh - h).abs() < 1e-10,
                    "thick {thick}: {gb:?} {gh} vs {b:?} {h}"
                );
            }
        }
    }

    /// Near-degenerate prisms: a sliver base triangle, and normals that nearly cancel (the
    /// interpolated normal almost zero). Newton either converges to the true point or says
    /// it failed; it never returns a wrong or non-finite answer.
    #[test]
    fn newton_is_safe_on_near_degenerate_prisms() {
        let sliver = Prism {
            p: [
                Vec3::ZERO,
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.5, 1e-5, 0.0),
            ],
            n: [Vec3::Z, Vec3::new(0.1, 0.0, 1.0).normalize(), Vec3::Z],
            uv: [Vec2::ZERO, Vec2::X, Vec2::new(0.5, 1e-5)],
        };
        let folded = Prism {
            p: [Vec3::ZERO, Vec3::X, Vec3::Y],
            n: [Vec3::Z, -Vec3::Z, Vec3::new(0.0, 0.01, 1.0).normalize()],
            uv: [Vec2::ZERO, Vec2::X, Vec2::Y],
        };
        for prism in [sliver, folded] {
            for (b0, b1, h) in [(0.3, 0.3, 0.5), (0.5, 0.49, 0.2), (0.1, 0.1, 0.9)] {
                let b = DVec2::new(b0, b1);
                let x = prism.point(b, h, 0.1);
                // None (Newton refused) is an allowed answer; a Some must be right.
                if let Some((gb, gh)) =
                    prism.invert(x, 0.1, (b + DVec2::splat(0.05), h), CPU_ITERATIONS)
                {
                    assert!(gb.is_finite() && gh.is_finite());
                    let back = prism.point(gb, gh, 0.1);
                    assert!(
                        (back - x).length() < 1e-8,
                        "{prism:?}: residual {}",
                        (back - x).length()
                    );
                }
            }
            // A start far outside the prism never produces a non-finite value.
            let r = prism.invert(
                DVec3::new(1e3, -1e3, 5.0),
                0.1,
                (DVec2::new(5.0, -4.0), 100.0),
                CPU_ITERATIONS,
            );
            assert!(r.is_none_or(|(b, h)| b.is_finite() && h.is_finite()));
        }
    }

    /// The bulge bound holds: the smooth surface at height h (in [lo, hi]) lies within the
    /// affine prism widened by `bulge` — measured as the affine prism height (along the
    /// interpolated, unnormalised normal) of smooth points on a grid.
    #[test]
    fn the_smooth_shell_bulges_no_more_than_the_bound() {
        let (prism, s) = curved(0.3);
        let (lo, hi) = (0.0, 1.0);
        let bound = prism.bulge(lo, hi);
        let (p, n) = prism.d();
        let mut worst = 0f64;
        for i in 0..=10 {
            for j in 0..=10 - i {
                let b = DVec2::new(i as f64 / 10.0, j as f64 / 10.0);
                let w = [b.x, b.y, 1.0 - b.x - b.y];
                let pb = p[0] * w[0] + p[1] * w[1] + p[2] * w[2];
                let nb = n[0] * w[0] + n[1] * w[1] + n[2] * w[2];
                for h in [lo, 0.5, hi] {
                    let x = prism.point(b, h, s);
                    // Affine-prism height of x along N(b) at the same b.
                    let h_aff = (x - pb).dot(nb) / (s * nb.length_squared());
                    worst = worst.max(h_aff - hi).max(lo - h_aff);
                    assert!(
                        h_aff <= hi + bound + 1e-12 && h_aff >= lo - bound - 1e-12,
                        "h {h} → {h_aff}, bound {bound}"
                    );
                }
            }
        }
        // Not vacuous: within a small factor of what the grid finds (normals 90° apart here,
        // so both terms of the bound are large; the factor is the bound's slack, not noise).
        eprintln!("bulge bound {bound:.4}, largest excess on the grid {worst:.4}");
        assert!(
            worst > 0.0 && bound <= 4.0 * worst,
            "bound {bound} against {worst}"
        );
    }
}
