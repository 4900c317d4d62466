//! Frustum culling before the decomposition: the shell's tetrahedra are grouped, in shell
//! order (the prisms of consecutive base triangles), into clusters with a bounding box each;
//! a frame tests the boxes against the view frustum and projects and classifies only the
//! tetrahedra of the clusters that may be visible, so a close-up view costs in proportion to
//! what it sees. Per-tetrahedron culling (classify) stays: the boxes only skip whole groups.

use std::ops::Range;

use glam::{Mat4, Vec3};

use crate::shell::Shell;

/// Tetrahedra per cluster: 16 prisms. Smaller clusters cull tighter but cost more box tests;
/// at 48 the tests are ~1/50 of the classification work they can save.
pub const CLUSTER: usize = 48;

#[derive(Clone, Debug)]
struct Cluster {
    min: Vec3,
    max: Vec3,
    tets: Range<u32>,
    /// The span of shell vertex indices its tetrahedra use.
    vertices: Range<u32>,
}

#[derive(Clone, Debug, Default)]
pub struct Clusters {
    clusters: Vec<Cluster>,
}

impl Clusters {
    /// Clusters of `shell`, their boxes grown by `inflate` times their diagonal plus 1e-6 of
    /// the largest coordinate: a box corner and a vertex on the same frustum plane are then
    /// never ordered differently by rounding (both are projected in f32, ~1e-7 relative), so
    /// a cluster is culled only where classify would cull every tetrahedron in it. A
    /// negative `inflate` shrinks the boxes (the tests' negative control).
    pub fn new(shell: &Shell, inflate: f32) -> Self {
        let clusters = shell
            .tetrahedra
            .chunks(CLUSTER)
            .enumerate()
            .map(|(c, tets)| {
                let (mut min, mut max) =
                    (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
                let (mut lo, mut hi) = (u32::MAX, 0u32);
                for &i in tets.iter().flatten() {
                    let p = shell.vertices[i as usize].position;
                    min = min.min(p);
                    max = max.max(p);
                    lo = lo.min(i);
                    hi = hi.max(i);
                }
                let grow =
                    (max - min).length() * inflate + 1e-6 * min.abs().max(max.abs()).max_element();
                let first = (c * CLUSTER) as u32;
                Cluster {
                    min: min - Vec3::splat(grow),
                    max: max + Vec3::splat(grow),
                    tets: first..first + tets.len() as u32,
                    vertices: lo..hi + 1,
                }
            })
            .collect();
        Self { clusters }
    }

    pub fn len(&self) -> usize {
        self.clusters.len()
    }

    pub fn is_empty(&self) -> bool {
        self.clusters.is_empty()
    }

    /// Writes the tetrahedra of the clusters that may be visible to `tets` (shell order) and
    /// the merged vertex spans they use to `vertices`; returns how many tetrahedra it culled.
    /// The test is classify's (all eight corners beyond one plane of the clip volume), near
    /// and far on the view depth w.
    pub fn visible(
        &self,
        view_proj: Mat4,
        near: f32,
        far: f32,
        tets: &mut Vec<u32>,
        vertices: &mut Vec<Range<u32>>,
    ) -> usize {
        tets.clear();
        vertices.clear();
        let mut culled = 0;
        for c in &self.clusters {
            let corners = (0..8).map(|k| {
                let p = Vec3::new(
                    if k & 1 == 0 { c.min.x } else { c.max.x },
                    if k & 2 == 0 { c.min.y } else { c.max.y },
                    if k & 4 == 0 { c.min.z } else { c.max.z },
                );
                view_proj * p.extend(1.0)
            });
            let mut outside = [true; 6];
            for v in corners {
                let tests = [
                    v.x > v.w,
                    v.x < -v.w,
                    v.y > v.w,
                    v.y < -v.w,
                    v.w < near,
                    v.w > far,
                ];
                for (o, t) in outside.iter_mut().zip(tests) {
                    *o &= t;
                }
            }
            if outside.iter().any(|&o| o) {
                culled += c.tets.len();
                continue;
            }
            tets.extend(c.tets.clone());
            vertices.push(c.vertices.clone());
        }
        // Neighbouring clusters share vertices: sort the spans and merge them in place.
        vertices.sort_unstable_by_key(|r| r.start);
        let mut kept = 0;
        for i in 0..vertices.len() {
            let r = vertices[i].clone();
            if kept > 0 && r.start <= vertices[kept - 1].end {
                vertices[kept - 1].end = vertices[kept - 1].end.max(r.end);
            } else {
                vertices[kept] = r;
                kept += 1;
            }
        }
        vertices.truncate(kept);
        culled
    }
}
