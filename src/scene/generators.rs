//! Procedural base meshes: plane, open cylinder, UV sphere. Each sets welded ids itself so
//! seam duplicates (u = 0 / u = 1, poles) rank equally (DESIGN §1, Seams).

use std::f32::consts::{PI, TAU};

use glam::{Vec2, Vec3};

use crate::scene::mesh::Mesh;

/// Plane in the xz plane centred at the origin, normal +y, `n × n` quads of two triangles;
/// u = (x + sx/2)/sx along +x, v = (z + sz/2)/sz along +z (DESIGN §4).
pub fn plane(size: [f32; 2], n: u32) -> Mesh {
    let n = n.max(1);
    let mut m = Mesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
            m.positions
                .push(Vec3::new((u - 0.5) * size[0], 0.0, (v - 0.5) * size[1]));
            m.normals.push(Vec3::Y);
            m.uvs.push(Vec2::new(u, v));
            m.tangents.push(Vec3::X);
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            // Counter-clockwise seen from +y.
            m.triangles.push([id(i, j), id(i, j + 1), id(i + 1, j)]);
            m.triangles
                .push([id(i + 1, j), id(i, j + 1), id(i + 1, j + 1)]);
        }
    }
    m.weld = (0..m.positions.len() as u32).collect();
    m
}

/// Azimuth of the cylinder map: φ = 270° − 360°·u (the head scans' convention: the face, +z,
/// at u = 0.5, not mirrored seen from outside).
pub fn cylinder_phi(u: f32) -> f32 {
    1.5 * PI - TAU * u
}

/// Open cylinder around the y axis: radius r, from y = top (v = 0) down to y = top − height
/// (v = 1); `around × along` quads; the u = 0 and u = 1 columns are seam duplicates.
pub fn cylinder(radius: f32, height: f32, top: f32, around: u32, along: u32) -> Mesh {
    let (around, along) = (around.max(3), along.max(1));
    let mut m = Mesh::default();
    for j in 0..=along {
        for i in 0..=around {
            let (u, v) = (i as f32 / around as f32, j as f32 / along as f32);
            let phi = cylinder_phi(u);
            let n = Vec3::new(phi.cos(), 0.0, phi.sin());
            m.positions.push(Vec3::new(
                radius * phi.cos(),
                top - v * height,
                radius * phi.sin(),
            ));
            m.normals.push(n);
            m.uvs.push(Vec2::new(u, v));
            // dP/du ∝ dφ/du · (−sin φ, 0, cos φ), dφ/du < 0.
            m.tangents.push(Vec3::new(phi.sin(), 0.0, -phi.cos()));
            m.weld.push(j * around + (i % around));
        }
    }
    // Recompute exact seam positions: cos/sin of φ(0) and φ(1) differ in the last bit.
    for j in 0..=along {
        let (first, last) = (
            (j * (around + 1)) as usize,
            (j * (around + 1) + around) as usize,
        );
        m.positions[last] = m.positions[first];
        m.normals[last] = m.normals[first];
        m.tangents[last] = m.tangents[first];
    }
    let id = |i: u32, j: u32| j * (around + 1) + i;
    for j in 0..along {
        for i in 0..around {
            // Outward-facing (counter-clockwise seen from outside; φ falls as u grows).
            m.triangles.push([id(i, j), id(i, j + 1), id(i + 1, j)]);
            m.triangles
                .push([id(i + 1, j), id(i, j + 1), id(i + 1, j + 1)]);
        }
    }
    m
}

/// Point on the unit sphere for the equirectangular map: lon = −180° + 360°·u,
/// lat = 90° − 180°·v; north is +y, lon 0 faces +x, east runs towards −z (not mirrored).
pub fn sphere_point(u: f32, v: f32) -> Vec3 {
    let (lon, lat) = (-PI + TAU * u, 0.5 * PI - PI * v);
    Vec3::new(lat.cos() * lon.cos(), lat.sin(), -lat.cos() * lon.sin())
}

/// v of the extra ring next to each pole (see [`sphere`]).
pub const POLE_CAP_V: f32 = 1e-3;

/// UV sphere of radius r with `around × along` cells; the seam column is duplicated and each
/// pole is one vertex per segment (u at the segment centre), all sharing one welded id.
///
/// A pole is a singularity of the uv map: its duplicates carry different u, so the pole
/// fan's neighbouring tetrahedra disagree on u along their shared faces and the surface can
/// crack there. An extra ring at v = POLE_CAP_V (0.18° from the pole; under a pixel at any
/// ordinary view) confines that fan to a tiny cap where D barely varies with u; every other
/// face is continuous in u.
pub fn sphere(radius: f32, around: u32, along: u32) -> Mesh {
    let (around, along) = (around.max(3), along.max(2));
    let mut ring_v: Vec<f32> = vec![POLE_CAP_V];
    ring_v.extend((1..along).map(|j| j as f32 / along as f32));
    ring_v.push(1.0 - POLE_CAP_V);
    let rings = ring_v.len() as u32;
    let mut m = Mesh::default();
    let ring_start = |r: u32| around + r * (around + 1);
    let tangent_at = |u: f32| {
        let lon = -PI + TAU * u;
        Vec3::new(-lon.sin(), 0.0, -lon.cos())
    };
    let pole = |m: &mut Mesh, y: f32, v: f32, weld: u32| {
        for i in 0..around {
            let u = (i as f32 + 0.5) / around as f32;
            m.positions.push(Vec3::Y * (y * radius));
            m.normals.push(Vec3::Y * y);
            m.uvs.push(Vec2::new(u, v));
            m.tangents.push(tangent_at(u));
            m.weld.push(weld);
        }
    };
    pole(&mut m, 1.0, 0.0, 0);
    for (r, &v) in ring_v.iter().enumerate() {
        for i in 0..=around {
            let u = i as f32 / around as f32;
            let p = sphere_point(if i == around { 0.0 } else { u }, v);
            m.positions.push(p * radius);
            m.normals.push(p);
            m.uvs.push(Vec2::new(u, v));
            m.tangents
                .push(tangent_at(if i == around { 0.0 } else { u }));
            m.weld.push(1 + r as u32 * around + (i % around));
        }
    }
    let south_start = m.positions.len() as u32;
    pole(&mut m, -1.0, 1.0, 1 + rings * around);
    for i in 0..around {
        let r = ring_start(0);
        m.triangles.push([i, r + i, r + i + 1]);
    }
    for j in 0..rings - 1 {
        let (a, b) = (ring_start(j), ring_start(j + 1));
        for i in 0..around {
            m.triangles.push([a + i, b + i, a + i + 1]);
            m.triangles.push([a + i + 1, b + i, b + i + 1]);
        }
    }
    let last = ring_start(rings - 1);
    for i in 0..around {
        m.triangles.push([last + i, south_start + i, last + i + 1]);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_outward_and_welded(m: &Mesh) {
        for t in &m.triangles {
            let p = t.map(|i| m.positions[i as usize]);
            let face = (p[1] - p[0]).cross(p[2] - p[0]);
            let centre = (p[0] + p[1] + p[2]) / 3.0;
            let n = m.normals[t[0] as usize] + m.normals[t[1] as usize] + m.normals[t[2] as usize];
            assert!(
                face.dot(n) > 0.0,
                "triangle {t:?} faces inwards (centre {centre})"
            );
        }
        for a in 0..m.positions.len() {
            for b in 0..m.positions.len() {
                if m.weld[a] == m.weld[b] {
                    assert_eq!(
                        m.positions[a], m.positions[b],
                        "welded {a},{b} differ in position"
                    );
                    assert_eq!(
                        m.normals[a], m.normals[b],
                        "welded {a},{b} differ in normal"
                    );
                }
            }
        }
        for (n, t) in m.normals.iter().zip(&m.tangents) {
            assert!(
                (n.length() - 1.0).abs() < 1e-5
                    && (t.length() - 1.0).abs() < 1e-5
                    && n.dot(*t).abs() < 1e-5
            );
        }
    }

    #[test]
    fn generators_face_outwards_and_weld_their_seams() {
        check_outward_and_welded(&plane([2.0, 1.0], 4));
        check_outward_and_welded(&cylinder(0.5, 1.0, 0.5, 12, 3));
        check_outward_and_welded(&sphere(1.0, 12, 6));
    }

    #[test]
    fn tangents_follow_dp_du() {
        for m in [cylinder(0.5, 1.0, 0.5, 16, 2), sphere(1.0, 16, 8)] {
            for t in &m.triangles {
                let a = t[0] as usize;
                let dpdu = crate::scene::mesh::uv_derivatives(&m, t)
                    .unwrap()
                    .0
                    .normalize();
                assert!(
                    dpdu.dot(m.tangents[a]) > 0.8,
                    "tangent disagrees with dP/du"
                );
            }
        }
    }
}
