//! The shell of a flat base as one cell. Where the base mesh is a single plane with one normal
//! and one affine uv map whose triangles tile a uv rectangle, every prism's world → texture
//! map is the same affine map, so the shell needs no tetrahedra to be ray cast: the map's
//! box [u0, u1] × [v0, v1] × [h_lo, h_hi] is the cell, a parallelepiped in world whose six
//! planes a ray meets in closed form, and its segment inside is the whole march (`--mode
//! slab`, glsl/slab.frag). [`SlabCell::of`] says whether a shell is such a slab, and why not.

use glam::{DMat2, DMat4, DVec4, Vec3};

use super::{Prism, Shell};

/// How far, in uv, a shell vertex may lie off the one map and still count as on it: 1e-6 is
/// ~16 f32 ulps of a uv near 1 (the vertices' own rounding is 1 ulp) and under 1/256 texel
/// (the bilinear filter's weight precision) for maps up to 3,900 texels wide, so no sample
/// of the cell's map and the prisms' maps can tell the two apart.
pub const UV_TOLERANCE: f64 = 1e-6;

/// The same in h (height units): 1e-5·s in world, a tenth of the exact intersection's
/// 1e-4·s precision goal (tests/exact_intersect.rs), and far above the f32 rounding of
/// P + s·N·h (~1e-7 of the coordinates over |s|).
pub const H_TOLERANCE: f64 = 1e-5;

/// Relative agreement of areas and shading frames: f32 inputs summed in f64 err by a few
/// 1e-8 per triangle, so 1e-5 of the total leaves room for 10^3 triangles' rounding while
/// a missing triangle of a 256² grid (1.5e-5 of the area) already fails it.
pub const REL_TOLERANCE: f64 = 1e-5;

/// Margin of the drawn box beyond the cell's heights (height units): the faces only have
/// to cover the rays that meet the cell, which the shader clips exactly, and the cell's own
/// range is widened there by the entry tolerance (1e-3 by default) and 1e-5.
pub const DRAWN_MARGIN: f32 = 0.05;

/// Why a shell under the smooth mapping has no cell.
pub const SMOOTH_REFUSED: &str = "the smooth mapping bends each prism's map (on a flat base it \
                                  equals the affine one: draw it with --mapping affine)";

/// A flat shell as one affine cell.
#[derive(Clone, Debug)]
pub struct SlabCell {
    /// World → (u, v, h), the shell's one affine map (last row (0, 0, 0, 1)).
    pub world_to_tex: DMat4,
    /// (u0, v0, u1, v1): the rectangle the base's uv triangles tile.
    pub uv_rect: [f32; 4],
    /// The heights a hit can have: the map's range over the base (the union of the prisms'
    /// clip ranges), or the shell's vertex heights where there is no clip.
    pub h_range: (f32, f32),
    /// The drawn box's heights: `h_range` and the shell's vertex heights, with a margin.
    pub drawn_h: (f32, f32),
    /// The corners of the drawn box, world, index bits (u, v, h) = (1, 2, 4).
    pub corners: [Vec3; 8],
}

/// The box's six faces as corner quads (bit k of a corner index: the k-th texture axis at
/// its upper end), each wound outward in texture space: -u, +u, -v, +v, -h, +h.
const QUADS: [[usize; 4]; 6] = [
    [0, 4, 6, 2],
    [1, 3, 7, 5],
    [0, 1, 5, 4],
    [2, 6, 7, 3],
    [0, 2, 3, 1],
    [4, 5, 7, 6],
];

impl SlabCell {
    /// The cell of `shell`, or why it has none. `clip_range(p)` is the renderer's clip range
    /// of prism p (`Shell::clip_range`).
    pub fn of(
        shell: &Shell,
        clip_range: impl Fn(usize) -> Option<(f32, f32)>,
    ) -> Result<Self, String> {
        if shell.mapping != super::Mapping::Affine {
            return Err(SMOOTH_REFUSED.into());
        }
        let (world_to_tex, uv_rect) = flat_base(&shell.prisms, shell.geometric_scale)?;
        // Every shell vertex on the base's map makes every tetrahedron's map that map: each
        // is the affine interpolant of its four vertices' (u, v, h).
        for (i, v) in shell.vertices.iter().enumerate() {
            let mapped = world_to_tex * v.position.as_dvec3().extend(1.0);
            let off = (mapped.truncate() - v.tex.as_dvec3()).abs();
            if off.x > UV_TOLERANCE || off.y > UV_TOLERANCE || off.z > H_TOLERANCE {
                return Err(format!(
                    "its prisms do not share one affine map (shell vertex {i} lies off the \
                     base's by {:.1e} in uv, {:.1e} in h)",
                    off.x.max(off.y),
                    off.z
                ));
            }
        }
        let first = shell.frames.first().ok_or("the shell has no vertices")?;
        for f in &shell.frames {
            let close = |a: Vec3, b: Vec3| {
                (a - b).as_dvec3().length() <= REL_TOLERANCE * b.as_dvec3().length().max(1e-30)
            };
            if f.sign != first.sign
                || !close(f.grad_u, first.grad_u)
                || !close(f.grad_v, first.grad_v)
            {
                return Err("its shading frame varies over the base".into());
            }
        }
        let ranges: Option<Vec<(f32, f32)>> = (0..shell.prisms.len()).map(clip_range).collect();
        let (v_lo, v_hi) = shell
            .vertices
            .iter()
            .fold((f32::MAX, f32::MIN), |(lo, hi), v| {
                (lo.min(v.tex.z), hi.max(v.tex.z))
            });
        let h_range = match ranges {
            Some(r) if !r.is_empty() => r.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &(a, b)| {
                (lo.min(a), hi.max(b))
            }),
            _ => (v_lo, v_hi),
        };
        let tex_to_world = world_to_tex.inverse();
        let (h0, h1) = (
            v_lo.min(h_range.0) - DRAWN_MARGIN,
            v_hi.max(h_range.1) + DRAWN_MARGIN,
        );
        let corners = std::array::from_fn(|k| {
            let u = if k & 1 == 0 { uv_rect[0] } else { uv_rect[2] };
            let v = if k & 2 == 0 { uv_rect[1] } else { uv_rect[3] };
            let h = if k & 4 == 0 { h0 } else { h1 };
            let x = tex_to_world * DVec4::new(u as f64, v as f64, h as f64, 1.0);
            x.truncate().as_vec3()
        });
        Ok(Self {
            world_to_tex,
            uv_rect,
            h_range,
            drawn_h: (h0, h1),
            corners,
        })
    }

    /// The box's twelve triangles, wound outward in world (the rasteriser's front faces are
    /// the ones an eye outside sees).
    pub fn triangles(&self) -> Vec<[Vec3; 3]> {
        let mut out = Vec::with_capacity(12);
        for q in QUADS {
            let mut tris = [[q[0], q[1], q[2]], [q[0], q[2], q[3]]];
            // A map that turns the box inside out (det < 0) flips the faces' winding.
            if self.world_to_tex.determinant() < 0.0 {
                for t in &mut tris {
                    t.swap(1, 2);
                }
            }
            out.extend(tris.map(|t| t.map(|k| self.corners[k])));
        }
        out
    }
}

impl SlabCell {
    /// The drawn box's six face planes in world, (n, w) with n·x ≤ w inside, from the
    /// map's rows: u ≥ u0 is −r0·x ≤ r0.w − u0, and so on.
    pub fn planes(&self) -> [DVec4; 6] {
        let r = [0, 1, 2].map(|k| self.world_to_tex.row(k));
        let lo = [self.uv_rect[0], self.uv_rect[1], self.drawn_h.0].map(f64::from);
        let hi = [self.uv_rect[2], self.uv_rect[3], self.drawn_h.1].map(f64::from);
        std::array::from_fn(|k| {
            let (a, upper) = (k / 2, k % 2 == 1);
            if upper {
                r[a].truncate().extend(hi[a] - r[a].w)
            } else {
                (-r[a].truncate()).extend(r[a].w - lo[a])
            }
        })
    }

    /// Whether one face plane of the drawn box has all of `points` strictly outside it (so
    /// their convex hull misses the box).
    pub fn separated_from(&self, points: &[Vec3]) -> bool {
        self.planes().iter().any(|p| {
            let n = p.truncate();
            points.iter().all(|x| {
                let x = x.as_dvec3();
                // Past the plane by more than its rounding: 1e-9 of the terms' size.
                n.dot(x) - p.w > 1e-9 * (n.length() * x.length() + p.w.abs())
            })
        })
    }
}

/// The base's one world → texture map and the uv rectangle its triangles tile, where the
/// base (the prisms' bottom triangles, extruded by `scale` along their vertex normals) is one
/// plane with one normal and one affine uv map; why not otherwise. Every point then maps as
/// x = P(u, v) + scale·h·N with P affine, whichever prism it lies in.
pub fn flat_base(prisms: &[Prism], scale: f32) -> Result<(DMat4, [f32; 4]), String> {
    let first = prisms.first().ok_or("the base has no triangle")?;
    let n = first.n[0].as_dvec3();
    if prisms
        .iter()
        .flat_map(|p| p.n)
        .any(|m| (m.as_dvec3() - n).length() > REL_TOLERANCE * n.length())
    {
        return Err("its vertex normals differ: the base is not one plane with one normal".into());
    }
    // The map from the first triangle with a uv area: x = p0 + A·(uv − uv0) + s·h·N, where
    // A·Δuv_k = Δp_k for its two edges.
    let (p, uv) = prisms
        .iter()
        .map(|t| (t.p.map(|x| x.as_dvec3()), t.uv.map(|x| x.as_dvec2())))
        .find(|(_, uv)| (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]).abs() > 1e-12)
        .ok_or("no base triangle has a uv area")?;
    let inv = DMat2::from_cols(uv[1] - uv[0], uv[2] - uv[0]).inverse();
    let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
    let a_u = e1 * inv.col(0).x + e2 * inv.col(0).y;
    let a_v = e1 * inv.col(1).x + e2 * inv.col(1).y;
    let tex_to_world = DMat4::from_cols(
        a_u.extend(0.0),
        a_v.extend(0.0),
        (n * scale as f64).extend(0.0),
        (p[0] - a_u * uv[0].x - a_v * uv[0].y).extend(1.0),
    );
    let det = tex_to_world.determinant();
    if det == 0.0 || !det.is_finite() {
        return Err("its normal lies in its plane".into());
    }
    let world_to_tex = tex_to_world.inverse();
    for t in prisms {
        for k in 0..3 {
            let m = world_to_tex * t.p[k].as_dvec3().extend(1.0);
            let (du, dv) = (
                (m.x - t.uv[k].x as f64).abs(),
                (m.y - t.uv[k].y as f64).abs(),
            );
            if du.max(dv) > UV_TOLERANCE || m.z.abs() > H_TOLERANCE {
                return Err(format!(
                    "its triangles do not lie on one plane with one affine uv map (a vertex \
                     lies off the first triangle's by {:.1e} in uv, {:.1e} in height)",
                    du.max(dv),
                    m.z.abs()
                ));
            }
        }
    }
    Ok((world_to_tex, tiled_rectangle(prisms)?))
}

/// The uv rectangle the prisms' base triangles tile: all wound alike, their areas summing
/// to the rectangle's, and every edge that only one triangle has lying on its border (so
/// no hole inside and no overlap that a hole elsewhere could balance).
fn tiled_rectangle(prisms: &[Prism]) -> Result<[f32; 4], String> {
    let mut rect = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
    for p in prisms {
        for uv in p.uv {
            rect = [
                rect[0].min(uv.x),
                rect[1].min(uv.y),
                rect[2].max(uv.x),
                rect[3].max(uv.y),
            ];
        }
    }
    let (mut signed, mut unsigned) = (0.0f64, 0.0f64);
    let mut edges = std::collections::HashMap::<[u64; 2], u32>::new();
    let key = |a: glam::Vec2| (a.x.to_bits() as u64) << 32 | a.y.to_bits() as u64;
    for p in prisms {
        let [a, b, c] = p.uv.map(|v| v.as_dvec2());
        let area = 0.5 * (b - a).perp_dot(c - a);
        signed += area;
        unsigned += area.abs();
        for k in 0..3 {
            let (e0, e1) = (key(p.uv[k]), key(p.uv[(k + 1) % 3]));
            *edges.entry([e0.min(e1), e0.max(e1)]).or_default() += 1;
        }
    }
    let rect_area = (rect[2] - rect[0]) as f64 * (rect[3] - rect[1]) as f64;
    if rect_area <= 0.0
        || rect_area.is_nan()
        || (signed.abs() - unsigned).abs() > REL_TOLERANCE * unsigned
    {
        return Err("its uv triangles are not all wound alike".into());
    }
    if (unsigned - rect_area).abs() > REL_TOLERANCE * rect_area {
        return Err(format!(
            "its uv triangles cover {:.6} of their bounding rectangle, not all of it",
            unsigned / rect_area
        ));
    }
    let on_border = |bits: u64| {
        let (u, v) = (
            f32::from_bits((bits >> 32) as u32),
            f32::from_bits(bits as u32),
        );
        [u == rect[0], u == rect[2], v == rect[1], v == rect[3]]
    };
    for (&[a, b], &n) in &edges {
        let (ea, eb) = (on_border(a), on_border(b));
        if n == 1 && !(0..4).any(|k| ea[k] && eb[k]) {
            return Err("its uv triangles leave an edge open inside their rectangle".into());
        }
    }
    Ok(rect)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::presets;
    use glam::DVec3;

    fn shell_of(name: &str) -> Shell {
        let sc = presets::scene(name).unwrap();
        Shell::for_scene(&sc, None).unwrap()
    }

    /// The flat presets are slabs; their boxes hold every shell vertex at the map's heights
    /// and their faces are wound outward. The curved ones are not, and say why.
    #[test]
    fn flat_presets_are_slabs_and_curved_ones_are_not() {
        for name in ["crater", "half-donut"] {
            let shell = shell_of(name);
            let cell = SlabCell::of(&shell, |p| shell.clip_range(p, Some(0.0))).unwrap();
            assert_eq!(cell.uv_rect, [0.0, 0.0, 1.0, 1.0], "{name}");
            for v in &shell.vertices {
                let t = cell.world_to_tex * v.position.as_dvec3().extend(1.0);
                assert!(t.x >= -UV_TOLERANCE && t.x <= 1.0 + UV_TOLERANCE, "{name}");
            }
            let centre = cell.corners.iter().map(|c| c.as_dvec3()).sum::<DVec3>() / 8.0;
            for [a, b, c] in cell.triangles() {
                let (a, b, c) = (a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
                let n = (b - a).cross(c - a);
                assert!(
                    n.dot((a + b + c) / 3.0 - centre) > 0.0,
                    "{name}: a face wound inward"
                );
            }
            // The face planes hold every corner (on them, to rounding) and the centre.
            for p in cell.planes() {
                let n = p.truncate();
                assert!(n.dot(centre) < p.w, "{name}");
                for c in cell.corners {
                    assert!(n.dot(c.as_dvec3()) - p.w < 1e-6 * n.length(), "{name}");
                }
            }
            // An eye above the box with its near plane is separated from it; one at the
            // centre, or a near plane reaching down into the box, is not.
            let above = cell.corners[7] + Vec3::new(0.0, 0.5, 0.0);
            assert!(
                cell.separated_from(&[above, above + Vec3::splat(0.01)]),
                "{name}"
            );
            let inside = centre.as_vec3();
            assert!(!cell.separated_from(&[inside]), "{name}");
            assert!(!cell.separated_from(&[above, inside]), "{name}");
        }
        for name in ["head", "torus", "earth"] {
            let shell = shell_of(name);
            let e = SlabCell::of(&shell, |p| shell.clip_range(p, Some(0.0))).unwrap_err();
            assert!(e.contains("one plane"), "{name}: {e}");
        }
    }

    /// Negative controls on a flat preset: a hole in the base, a second normal.
    #[test]
    fn a_hole_or_a_bent_vertex_is_refused() {
        let mut shell = shell_of("crater");
        let removed = shell.prisms.len() / 2 + 3;
        shell.prisms.remove(removed);
        let e = SlabCell::of(&shell, |_| None).unwrap_err();
        assert!(e.contains("cover"), "{e}");
        let mut shell = shell_of("crater");
        let n = shell.vertices.len() / 2;
        shell.vertices[n + n / 2].position.y += 1e-3;
        let e = SlabCell::of(&shell, |_| None).unwrap_err();
        assert!(e.contains("one affine map"), "{e}");
    }
}
