//! Classification of one tetrahedron by its projection, and emission of its triangles.
//!
//! The one predicate: the sign of each outward face's projected area, computed in f64
//! from the f32 NDC positions on a canonical vertex order (sorted by shell index), so two
//! tetrahedra sharing a face always agree on which side of it faces the camera. Faces with
//! area exactly 0 count as back faces. With `F` front faces: F = 1 or 3 → class 1 (the vertex
//! opposite the odd face projects inside it: 3 triangles); F = 2 → class 2 (the edge shared
//! by the two front faces crosses the edge shared by the two back faces at S: 4 triangles).
//! Degenerate projections (a vertex on an edge, coincident vertices) fall into one of these
//! and produce zero-area triangles, never NaN: every division is guarded.

use glam::{Vec2, Vec3, Vec4};

use crate::layout::PtVertex;
use crate::shell::tetra::FACES;
use crate::shell::Shell;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TetClass {
    /// Outside the view frustum.
    Culled,
    /// A vertex lies in front of the near plane (or behind the camera): per-fragment path.
    Near,
    /// Vertex `inside` projects inside the face made of the other three; `face_front`
    /// says whether that face is the front (else the vertex is).
    One {
        inside: u8,
        face: [u8; 3],
        face_front: bool,
    },
    /// Front edge crosses back edge in projection.
    Two { front: [u8; 2], back: [u8; 2] },
}

impl TetClass {
    /// Distinct vertices written: the thin ones and the thick one.
    pub fn vertices(&self) -> usize {
        match self {
            TetClass::Culled | TetClass::Near => 0,
            TetClass::One { .. } => 4,
            TetClass::Two { .. } => 5,
        }
    }

    pub fn triangles(&self) -> usize {
        match self {
            TetClass::Culled | TetClass::Near => 0,
            TetClass::One { .. } => 3,
            TetClass::Two { .. } => 4,
        }
    }
}

fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    let (bx, by) = (b.x as f64 - a.x as f64, b.y as f64 - a.y as f64);
    let (cx, cy) = (c.x as f64 - a.x as f64, c.y as f64 - a.y as f64);
    bx * cy - by * cx
}

/// Signed projected area (×2) of the face (ids[0], ids[1], ids[2]), evaluated on the
/// vertices sorted by shell index and sign-corrected by the sorting permutation's parity,
/// so every tetrahedron computes bit-identical magnitudes for a shared face.
fn face_area(ids: [u32; 3], p: [Vec2; 3]) -> f64 {
    let mut o = [0usize, 1, 2];
    let mut odd = false;
    for (i, j) in [(0, 1), (1, 2), (0, 1)] {
        if ids[o[i]] > ids[o[j]] {
            o.swap(i, j);
            odd = !odd;
        }
    }
    let a = orient(p[o[0]], p[o[1]], p[o[2]]);
    if odd {
        -a
    } else {
        a
    }
}

/// Classifies tetrahedron `t` (positively oriented) from its vertices' clip and NDC positions.
pub fn classify(t: &[u32; 4], clip: &[Vec4], ndc: &[Vec2], near: f32, far: f32) -> TetClass {
    let c = t.map(|i| clip[i as usize]);
    let all = |f: &dyn Fn(&Vec4) -> bool| c.iter().all(f);
    if all(&|v| v.x > v.w)
        || all(&|v| v.x < -v.w)
        || all(&|v| v.y > v.w)
        || all(&|v| v.y < -v.w)
        || all(&|v| v.w < near)
        || all(&|v| v.w > far)
    {
        return TetClass::Culled;
    }
    // Negated on purpose: a NaN w (broken input) takes the guarded per-fragment path too.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if c.iter().any(|v| !(v.w >= near)) {
        return TetClass::Near;
    }
    let p = t.map(|i| ndc[i as usize]);
    let mut front = [false; 4];
    for (m, f) in FACES.iter().enumerate() {
        // Vulkan NDC has y down, so a face seen counter-clockwise from outside (facing the
        // camera) has negative signed area here.
        front[m] = face_area(f.map(|k| t[k]), f.map(|k| p[k])) < 0.0;
    }
    let fronts = front.iter().filter(|&&f| f).count();
    match fronts {
        1 | 3 => {
            let odd = fronts == 1;
            // One face differs from the other three (F = 1 or 3), so it exists.
            let m = front.iter().position(|&f| f == odd).unwrap_or(0);
            let f = FACES[m];
            TetClass::One {
                inside: m as u8,
                face: [f[0] as u8, f[1] as u8, f[2] as u8],
                face_front: fronts == 1,
            }
        }
        2 => {
            let mut back = [0u8; 2];
            let mut fr = [0u8; 2];
            let (mut nb, mut nf) = (0, 0);
            // The front edge joins the two vertices opposite the back faces.
            for (m, &f) in front.iter().enumerate() {
                if f {
                    back[nb] = m as u8;
                    nb += 1;
                } else {
                    fr[nf] = m as u8;
                    nf += 1;
                }
            }
            TetClass::Two { front: fr, back }
        }
        // All four faces edge-on: the projection has no area.
        _ => TetClass::Culled,
    }
}

/// A point of the tetrahedron: clip position, texture coordinates, shading frame.
#[derive(Clone, Copy)]
struct Point {
    clip: Vec4,
    tex: Vec3,
    grad_u: Vec3,
    grad_v: Vec3,
    sign: f32,
}

fn vertex_point(shell: &Shell, clip: &[Vec4], k: u32) -> Point {
    let v = &shell.vertices[k as usize];
    let f = shell.frame_of(k);
    Point {
        clip: clip[k as usize],
        tex: v.tex,
        grad_u: f.grad_u,
        grad_v: f.grad_v,
        sign: f.sign,
    }
}

fn combine(points: &[Point], weights: &[f32]) -> Point {
    let mut p = Point {
        clip: Vec4::ZERO,
        tex: Vec3::ZERO,
        grad_u: Vec3::ZERO,
        grad_v: Vec3::ZERO,
        sign: points[0].sign,
    };
    let mut best = -1.0;
    for (q, &w) in points.iter().zip(weights) {
        p.clip += q.clip * w;
        p.tex += q.tex * w;
        p.grad_u += q.grad_u * w;
        p.grad_v += q.grad_v * w;
        if w > best {
            best = w;
            p.sign = q.sign;
        }
    }
    p
}

fn thin(p: &Point) -> PtVertex {
    PtVertex {
        clip: p.clip.into(),
        front_tex: p.tex.into(),
        back_w: p.clip.w,
        back_tex: p.tex.into(),
        sign: p.sign,
        grad_u: p.grad_u.into(),
        grad_v: p.grad_v.into(),
        flat: -1.0,
        tetrahedron: 0,
        grad_u_back: p.grad_u.into(),
        grad_v_back: p.grad_v.into(),
    }
}

fn thick(front: &Point, back: &Point) -> PtVertex {
    PtVertex {
        back_w: back.clip.w,
        back_tex: back.tex.into(),
        grad_u_back: back.grad_u.into(),
        grad_v_back: back.grad_v.into(),
        ..thin(front)
    }
}

/// Screen-space parameter s along an edge → the 3D parameter t of the same point
/// (perspective): t = s·w_a / ((1 − s)·w_b + s·w_a).
fn to_3d(s: f64, wa: f32, wb: f32) -> f32 {
    let den = (1.0 - s) * wb as f64 + s * wa as f64;
    if den > 0.0 {
        (s * wa as f64 / den).clamp(0.0, 1.0) as f32
    } else {
        s as f32
    }
}

/// Writes the class's `vertices()` vertices into `out` and its `3 × triangles()` indices
/// (offset by `base`, the index of `out[0]` in the whole draw) into `indices`.
// The hot path of the decomposition: the slices and the base are what the parallel writer
// hands each tetrahedron; bundling them in a struct per call would only rename them.
#[allow(clippy::too_many_arguments)]
pub fn emit(
    shell: &Shell,
    ti: u32,
    class: TetClass,
    clip: &[Vec4],
    ndc: &[Vec2],
    out: &mut [PtVertex],
    indices: &mut [u32],
    base: u32,
) {
    let t = &shell.tetrahedra[ti as usize];
    let flat = shell.flat.get(ti as usize).copied().unwrap_or(-1.0);
    let id = shell.tet_id.get(ti as usize).copied().unwrap_or(ti);
    let pts = t.map(|k| vertex_point(shell, clip, k));
    let p = t.map(|k| ndc[k as usize]);
    emit_class(class, &pts, &p, out, indices, base);
    for v in out.iter_mut().take(class.vertices()) {
        v.flat = flat;
        v.tetrahedron = id;
    }
}

fn emit_class(
    class: TetClass,
    pts: &[Point; 4],
    p: &[Vec2; 4],
    out: &mut [PtVertex],
    indices: &mut [u32],
    base: u32,
) {
    match class {
        TetClass::One {
            inside,
            face,
            face_front,
        } => {
            let (i, [j, k, l]) = (inside as usize, face.map(|x| x as usize));
            // Screen-space barycentrics of p_i in (p_j, p_k, p_l), clamped against rounding.
            let total = orient(p[j], p[k], p[l]);
            let mut lam = [
                orient(p[i], p[k], p[l]),
                orient(p[j], p[i], p[l]),
                orient(p[j], p[k], p[i]),
            ];
            if total.abs() > 0.0 {
                for x in &mut lam {
                    *x = (*x / total).max(0.0);
                }
            } else {
                lam = [1.0, 0.0, 0.0];
            }
            // Perspective: 3D barycentrics ∝ λ / w.
            let w = [pts[j].clip.w, pts[k].clip.w, pts[l].clip.w];
            let mut b = [
                lam[0] / w[0] as f64,
                lam[1] / w[1] as f64,
                lam[2] / w[2] as f64,
            ];
            let sum: f64 = b.iter().sum();
            if sum > 0.0 {
                b.iter_mut().for_each(|x| *x /= sum);
            } else {
                b = [1.0, 0.0, 0.0];
            }
            let on_face = combine(&[pts[j], pts[k], pts[l]], &b.map(|x| x as f32));
            let x = if face_front {
                thick(&on_face, &pts[i])
            } else {
                thick(&pts[i], &on_face)
            };
            let (tj, tk, tl) = (thin(&pts[j]), thin(&pts[k]), thin(&pts[l]));
            // Vertices j, k, l, thick; triangles (j k X) (k l X) (l j X).
            out[..4].copy_from_slice(&[tj, tk, tl, x]);
            let b = base;
            indices[..9].copy_from_slice(&[b, b + 1, b + 3, b + 1, b + 2, b + 3, b + 2, b, b + 3]);
        }
        TetClass::Two {
            front: [a, b],
            back: [c, d],
        } => {
            let (a, b, c, d) = (a as usize, b as usize, c as usize, d as usize);
            // p_a + s (p_b − p_a) = p_c + r (p_d − p_c).
            let (eab, ecd, eac) = (p[b] - p[a], p[d] - p[c], p[c] - p[a]);
            let cross = |u: Vec2, v: Vec2| u.x as f64 * v.y as f64 - u.y as f64 * v.x as f64;
            let den = cross(eab, ecd);
            let (s, r) = if den != 0.0 {
                (
                    (cross(eac, ecd) / den).clamp(0.0, 1.0),
                    (cross(eac, eab) / den).clamp(0.0, 1.0),
                )
            } else {
                (0.5, 0.5)
            };
            let ta = to_3d(s, pts[a].clip.w, pts[b].clip.w);
            let tc = to_3d(r, pts[c].clip.w, pts[d].clip.w);
            let f = combine(&[pts[a], pts[b]], &[1.0 - ta, ta]);
            let k = combine(&[pts[c], pts[d]], &[1.0 - tc, tc]);
            let x = thick(&f, &k);
            let (va, vb, vc, vd) = (thin(&pts[a]), thin(&pts[b]), thin(&pts[c]), thin(&pts[d]));
            // The projection is the quadrilateral a, c, b, d around S (vertex 4).
            out[..5].copy_from_slice(&[va, vc, vb, vd, x]);
            let b = base;
            indices[..12].copy_from_slice(&[
                b,
                b + 1,
                b + 4,
                b + 1,
                b + 2,
                b + 4,
                b + 2,
                b + 3,
                b + 4,
                b + 3,
                b,
                b + 4,
            ]);
        }
        TetClass::Culled | TetClass::Near => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pt::Decomposer;
    use crate::scene::Camera;
    use crate::shell::ShellVertex;
    use glam::Mat4;

    fn rng(seed: u64) -> impl FnMut() -> f32 {
        let mut s = seed | 1;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 1_000_000) as f32 / 1_000_000.0
        }
    }

    fn hull_area(mut pts: Vec<Vec2>) -> f64 {
        pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        let mut hull: Vec<Vec2> = Vec::new();
        for pass in 0..2 {
            let start = hull.len();
            let it: Vec<Vec2> = if pass == 0 {
                pts.clone()
            } else {
                pts.iter().rev().copied().collect()
            };
            for p in it {
                while hull.len() >= start + 2
                    && orient(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
                {
                    hull.pop();
                }
                hull.push(p);
            }
            hull.pop();
        }
        let mut a = 0.0;
        for i in 0..hull.len() {
            let (p, q) = (hull[i], hull[(i + 1) % hull.len()]);
            a += p.x as f64 * q.y as f64 - q.x as f64 * p.y as f64;
        }
        a.abs() / 2.0
    }

    /// Looks down −z from z = 5 at the origin (the random tetrahedra sit in [−1, 1]³).
    fn test_camera() -> Camera {
        Camera {
            eye: [0.0, 0.0, 5.0],
            target: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 60.0,
            near: 0.1,
            far: 100.0,
        }
    }

    fn single_tet_shell(p: [Vec3; 4]) -> Shell {
        let vertices = p
            .iter()
            .enumerate()
            .map(|(i, &x)| ShellVertex {
                position: x,
                tex: Vec3::new(i as f32 * 0.1, 0.5, i as f32 * 0.25),
            })
            .collect();
        let mut t = [0, 1, 2, 3];
        let vol = (p[1] - p[0]).cross(p[2] - p[0]).dot(p[3] - p[0]);
        if vol < 0.0 {
            t.swap(2, 3);
        }
        Shell::from_parts(vertices, vec![t])
    }

    /// The emitted triangles of a tetrahedron tile its projection: their areas sum to the
    /// area of the projected convex hull. Vertices are computed in f32 from NDC values of
    /// order 1, so each triangle's area carries ≲ 1e-6 absolute error; 1e-5 of the hull
    /// area plus 1e-7 absolute covers the sum of at most four.
    #[test]
    fn pieces_tile_the_projection() {
        let mut r = rng(42);
        let cam = test_camera();
        let vp = cam.proj(1.0) * cam.view();
        let (mut ones, mut twos) = (0, 0);
        for _ in 0..5000 {
            let p = [(); 4].map(|_| Vec3::new(r() * 2.0 - 1.0, r() * 2.0 - 1.0, r() * 2.0 - 1.0));
            let shell = single_tet_shell(p);
            let mut d = Decomposer::default();
            let counts = d.classify(&shell, vp, cam.near, cam.far);
            let mut out = vec![PtVertex::default(); counts.vertices()];
            let mut idx = vec![0u32; counts.indices()];
            d.emit(&shell, &mut out, &mut idx, &mut []);
            ones += counts.class1;
            twos += counts.class2;
            let ndc = |v: &PtVertex| Vec2::new(v.clip[0] / v.clip[3], v.clip[1] / v.clip[3]);
            let sum: f64 = idx
                .chunks(3)
                .map(|t| [out[t[0] as usize], out[t[1] as usize], out[t[2] as usize]])
                .map(|t| orient(ndc(&t[0]), ndc(&t[1]), ndc(&t[2])).abs() / 2.0)
                .sum();
            let hull = hull_area(
                shell
                    .vertices
                    .iter()
                    .map(|v| {
                        let c = vp * v.position.extend(1.0);
                        Vec2::new(c.x / c.w, c.y / c.w)
                    })
                    .collect(),
            );
            assert!(
                (sum - hull).abs() <= 1e-5 * hull + 1e-7,
                "pieces {sum} vs hull {hull} ({counts:?})"
            );
            for v in &out {
                assert!(v
                    .clip
                    .iter()
                    .chain(&v.front_tex)
                    .chain(&v.back_tex)
                    .all(|x| x.is_finite()));
                // Front is never behind back (view depth w).
                assert!(
                    v.clip[3] <= v.back_w * (1.0 + 1e-5),
                    "front {} behind back {}",
                    v.clip[3],
                    v.back_w
                );
            }
        }
        assert!(
            ones > 100 && twos > 100,
            "both classes exercised: {ones} / {twos}"
        );
    }

    #[test]
    fn degenerate_projections_never_give_nan() {
        let cam = test_camera();
        let vp: Mat4 = cam.proj(1.0) * cam.view();
        let cases = [
            // A vertex straight behind another (coincident projections).
            [
                Vec3::new(0.0, 0.0, 1.0),
                Vec3::new(0.0, 0.0, -1.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            // A vertex projecting onto an edge.
            [
                Vec3::new(-1.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 0.0, -1.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            // Edge-on: all four in a plane through the eye.
            [
                Vec3::new(-1.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 0.0, -1.0),
                Vec3::new(0.3, 0.0, 1.0),
            ],
        ];
        for p in cases {
            let shell = single_tet_shell(p);
            let mut d = Decomposer::default();
            let counts = d.classify(&shell, vp, cam.near, cam.far);
            let mut out = vec![PtVertex::default(); counts.vertices()];
            let mut idx = vec![0u32; counts.indices()];
            d.emit(&shell, &mut out, &mut idx, &mut []);
            assert!(idx.iter().all(|&i| (i as usize) < out.len()));
            for v in &out {
                assert!(
                    bytemuck::cast_slice::<PtVertex, f32>(std::slice::from_ref(v))
                        .iter()
                        .all(|x| x.is_finite()),
                    "{v:?}"
                );
            }
        }
    }

    #[test]
    fn near_plane_tetrahedra_take_the_ray_path() {
        let cam = Camera {
            eye: [0.0, 0.0, 0.0],
            target: [0.0, 0.0, -1.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 60.0,
            near: 0.1,
            far: 100.0,
        };
        let vp = cam.proj(1.0) * cam.view();
        // Contains the camera.
        let shell = single_tet_shell([
            Vec3::new(-1.0, -1.0, 1.0),
            Vec3::new(1.0, -1.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
            Vec3::new(0.0, 0.0, -2.0),
        ]);
        let mut d = Decomposer::default();
        let counts = d.classify(&shell, vp, cam.near, cam.far);
        assert_eq!(counts.near, 1);
        let mut near = vec![crate::layout::NearVertex::default(); counts.near_vertices()];
        d.emit(&shell, &mut [], &mut [], &mut near);
        assert!(near.iter().all(|v| v.tet == 0));
    }
}
