//! Shells: prisms extruded along the vertex normals, split into three tetrahedra each with
//! the paper's ordering rule, stored compactly for the per-frame decomposition.

pub mod bounds;
pub mod frame;
pub mod tetra;

use std::time::Instant;

use glam::Vec3;
use serde::Serialize;

use crate::scene::heightmap::HeightMap;
use crate::scene::Mesh;

/// One shell vertex: world position and texture-space coordinates (u, v, h).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShellVertex {
    pub position: Vec3,
    pub tex: Vec3,
}

#[derive(Clone, Copy, Debug)]
pub struct ShellOptions {
    /// The paper's [0, 1] shell instead of tight per-vertex bounds.
    pub loose: bool,
    /// Smallest hmax − hmin per vertex, in height units.
    pub min_thickness: f32,
}

impl Default for ShellOptions {
    fn default() -> Self {
        Self {
            loose: false,
            min_thickness: 0.01,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct ShellStats {
    pub triangles: usize,
    pub prisms: usize,
    pub tetrahedra: usize,
    /// Sum of tetrahedron volumes, world units³.
    pub volume: f64,
    /// Mean of s·(hmax − hmin) over base vertices, world units.
    pub mean_thickness: f64,
    pub build_ms: f64,
    /// Tetrahedra removed by [`Shell::drop_empty_tetrahedra`].
    pub empty_dropped: usize,
}

/// The tetrahedral shell of a displaced mesh.
pub struct Shell {
    /// Bottom vertices 0..n, top vertices n..2n (top of base vertex i is n + i).
    pub vertices: Vec<ShellVertex>,
    /// Per base vertex: the shading frame (surface gradients of u and v).
    pub frames: Vec<frame::SurfaceFrame>,
    /// Four indices into `vertices`, positively oriented.
    pub tetrahedra: Vec<[u32; 4]>,
    pub bounds: Vec<(f32, f32)>,
    pub scale: f32,
    pub stats: ShellStats,
}

impl Shell {
    pub fn build(mesh: &Mesh, heights: &HeightMap, scale: f32, options: ShellOptions) -> Self {
        let start = Instant::now();
        let n = mesh.vertex_count();
        let bounds = if options.loose {
            vec![(0.0, 1.0); n]
        } else {
            bounds::tight_bounds(mesh, heights, options.min_thickness)
        };
        let mut vertices = Vec::with_capacity(2 * n);
        for top in [false, true] {
            for i in 0..n {
                let h = if top { bounds[i].1 } else { bounds[i].0 };
                let uv = mesh.uvs[i];
                vertices.push(ShellVertex {
                    position: mesh.positions[i] + mesh.normals[i] * (scale * h),
                    tex: Vec3::new(uv.x, uv.y, h),
                });
            }
        }
        let tetrahedra = tetra::split_prisms(mesh, &vertices);
        let volume = tetrahedra
            .iter()
            .map(|t| tetra::signed_volume(&vertices, t) as f64)
            .sum();
        let mean_thickness = bounds
            .iter()
            .map(|(a, b)| ((b - a) * scale.abs()) as f64)
            .sum::<f64>()
            / n.max(1) as f64;
        let stats = ShellStats {
            triangles: mesh.triangles.len(),
            prisms: mesh.triangles.len(),
            tetrahedra: tetrahedra.len(),
            volume,
            mean_thickness,
            build_ms: start.elapsed().as_secs_f64() * 1e3,
            empty_dropped: 0,
        };
        Self {
            vertices,
            frames: frame::surface_frames(mesh),
            tetrahedra,
            bounds,
            scale,
            stats,
        }
    }

    /// The shell a scene describes (its [shell] options), None without displacement. With
    /// `drop_empty = Some(tol)` the tetrahedra that cannot hold a hit are dropped (see
    /// [`Shell::drop_empty_tetrahedra`]).
    pub fn for_scene(scene: &crate::scene::Scene, drop_empty: Option<f32>) -> Option<Self> {
        let heights = scene.heights.as_ref()?;
        let s = &scene.desc.shell;
        let mut shell = Self::build(
            &scene.mesh,
            heights,
            scene.scale(),
            ShellOptions {
                loose: s.loose,
                min_thickness: s.min_thickness,
            },
        );
        if let Some(tol) = drop_empty {
            shell.drop_empty_tetrahedra(heights, tol);
        }
        Some(shell)
    }

    /// A shell from explicit vertices and tetrahedra (tests, synthetic cases): one frame
    /// per shell vertex, all flat.
    pub fn from_parts(vertices: Vec<ShellVertex>, tetrahedra: Vec<[u32; 4]>) -> Self {
        let frames = vec![
            frame::SurfaceFrame {
                grad_u: Vec3::X,
                grad_v: Vec3::Z,
                sign: -1.0
            };
            vertices.len()
        ];
        let stats = ShellStats {
            triangles: 0,
            prisms: 0,
            tetrahedra: tetrahedra.len(),
            volume: 0.0,
            mean_thickness: 0.0,
            build_ms: 0.0,
            empty_dropped: 0,
        };
        Self {
            bounds: vec![(0.0, 1.0); vertices.len()],
            vertices,
            frames,
            tetrahedra,
            scale: 1.0,
            stats,
        }
    }

    /// Drops the tetrahedra that can never produce a hit: those entirely above the height
    /// map over their uv footprint (min h > max D: every sample misses) and those entirely
    /// below it by more than the entry tolerance (max h < min D − tol: every entry is
    /// discarded). h is affine in a tetrahedron, so its range is its vertices' range; D's
    /// range comes from the min–max pyramid over the uv box, which is conservative. The
    /// image is unchanged; only fragments that would be discarded are not rasterised.
    pub fn drop_empty_tetrahedra(&mut self, heights: &HeightMap, entry_tolerance: f32) -> usize {
        let pyramid = heights.min_max_pyramid();
        let before = self.tetrahedra.len();
        let vertices = &self.vertices;
        self.tetrahedra.retain(|t| {
            let tex = t.map(|i| vertices[i as usize].tex);
            let (mut lo, mut hi) = (tex[0], tex[0]);
            for x in &tex[1..] {
                lo = lo.min(*x);
                hi = hi.max(*x);
            }
            let (dmin, dmax) = pyramid.bilinear_bounds(lo.x, hi.x, lo.y, hi.y);
            !(lo.z > dmax || hi.z < dmin - entry_tolerance)
        });
        let dropped = before - self.tetrahedra.len();
        self.stats.empty_dropped = dropped;
        dropped
    }

    /// Every tetrahedron edge once, as (lower, higher) shell vertex indices, sorted.
    pub fn edges(&self) -> Vec<[u32; 2]> {
        let mut edges: Vec<[u32; 2]> = self
            .tetrahedra
            .iter()
            .flat_map(|t| {
                [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
                    .map(|(a, b)| [t[a].min(t[b]), t[a].max(t[b])])
            })
            .collect();
        edges.sort_unstable();
        edges.dedup();
        edges
    }

    /// Base vertices (each has a bottom and a top shell vertex sharing its frame).
    pub fn base_vertex_count(&self) -> usize {
        self.frames.len()
    }

    /// The base vertex whose frame shell vertex `k` uses: top vertex n + i shares base
    /// vertex i's (n = base vertex count; a shell from parts has one frame per vertex).
    pub fn base_vertex(&self, k: u32) -> usize {
        k as usize % self.frames.len()
    }

    /// The shading frame of shell vertex `k`.
    pub fn frame_of(&self, k: u32) -> &frame::SurfaceFrame {
        &self.frames[self.base_vertex(k)]
    }
}
