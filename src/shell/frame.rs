//! Surface frames for bump shading: per vertex the surface gradients ∇u and ∇v of the uv
//! parametrisation. The displaced surface p = P + s·N·D has normal ∝ N − s(D_u ∇u + D_v ∇v)
//! (the dual basis of P_u, P_v; terms in ∂N/∂u dropped), so the shader rebuilds the normal
//! for the current scale s from the stored height gradients — a run-time change of s shades
//! correctly. N itself is sign · normalize(∇u × ∇v).

use glam::Vec3;

use crate::scene::mesh::uv_derivatives;
use crate::scene::Mesh;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceFrame {
    pub grad_u: Vec3,
    pub grad_v: Vec3,
    /// +1 if N = normalize(∇u × ∇v), −1 if the uvs are mirrored relative to N.
    pub sign: f32,
}

/// Frames per vertex, accumulated per welded id so seam duplicates shade alike.
pub fn surface_frames(mesh: &Mesh) -> Vec<SurfaceFrame> {
    let ids = crate::scene::mesh::weld_count(&mesh.weld);
    let mut pu = vec![Vec3::ZERO; ids];
    let mut pv = vec![Vec3::ZERO; ids];
    let mut weight = vec![0f32; ids];
    for t in &mesh.triangles {
        let Some((dpdu, dpdv)) = uv_derivatives(mesh, t) else {
            continue;
        };
        let [a, b, c] = t.map(|i| i as usize);
        // Area weighting: larger triangles say more about the local parametrisation.
        let area = 0.5
            * (mesh.positions[b] - mesh.positions[a])
                .cross(mesh.positions[c] - mesh.positions[a])
                .length();
        for i in [a, b, c] {
            let w = mesh.weld[i] as usize;
            pu[w] += dpdu * area;
            pv[w] += dpdv * area;
            weight[w] += area;
        }
    }
    (0..mesh.vertex_count())
        .map(|i| {
            let n = mesh.normals[i];
            let w = mesh.weld[i] as usize;
            let inv = if weight[w] > 0.0 {
                1.0 / weight[w]
            } else {
                0.0
            };
            let (pu, pv) = (pu[w] * inv, pv[w] * inv);
            let a = pu - n * n.dot(pu);
            let b = pv - n * n.dot(pv);
            let j = n.dot(a.cross(b));
            let scale = a.length() * b.length();
            if !(j.abs() > 1e-6 * scale && scale > 1e-20) {
                // No usable parametrisation (a pole): no bump, but keep N recoverable.
                let t = mesh.tangents[i];
                return SurfaceFrame {
                    grad_u: t * 1e-6,
                    grad_v: n.cross(t) * 1e-6,
                    sign: 1.0,
                };
            }
            let (gu, gv) = (b.cross(n) / j, n.cross(a) / j);
            let sign = if n.dot(gu.cross(gv)) >= 0.0 {
                1.0
            } else {
                -1.0
            };
            SurfaceFrame {
                grad_u: gu,
                grad_v: gv,
                sign,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::generators;

    #[test]
    fn plane_frames_are_exact() {
        let m = generators::plane([2.0, 4.0], 3);
        for f in surface_frames(&m) {
            // u = (x + 1)/2, v = (z + 2)/4.
            assert!(
                (f.grad_u - Vec3::new(0.5, 0.0, 0.0)).length() < 1e-5,
                "{f:?}"
            );
            assert!(
                (f.grad_v - Vec3::new(0.0, 0.0, 0.25)).length() < 1e-5,
                "{f:?}"
            );
            assert!((f.grad_u.cross(f.grad_v).normalize() * f.sign - Vec3::Y).length() < 1e-5);
        }
    }

    #[test]
    fn sphere_frames_recover_the_normal() {
        let m = generators::sphere(1.0, 24, 12);
        for (f, n) in surface_frames(&m).iter().zip(&m.normals) {
            let rebuilt = f.grad_u.cross(f.grad_v).normalize() * f.sign;
            assert!(rebuilt.dot(*n) > 0.999, "{f:?} vs {n}");
        }
    }
}
