//! Shells: prisms extruded along the vertex normals, split into three tetrahedra each with
//! the paper's ordering rule, stored compactly for the per-frame decomposition.

pub mod adjacency;
pub mod bounds;
pub mod frame;
pub mod handover;
pub mod handover_fit;
pub mod inner_layer;
pub mod mapping;
pub mod refine;
pub mod slab;
pub mod tetra;

pub use mapping::{Mapping, Prism};

use std::time::Instant;

use glam::Vec3;
use serde::Serialize;

use crate::scene::heightmap::{HeightMap, MinMaxPyramid};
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
    /// How points inside a prism map to texture space (see `mapping`).
    pub mapping: Mapping,
}

impl Default for ShellOptions {
    fn default() -> Self {
        Self {
            loose: false,
            min_thickness: 0.01,
            mapping: Mapping::Affine,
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
    /// Per tetrahedron: the map's constant value over its footprint where the map is flat
    /// there (every texel its bilinear support touches equal), else −1. The ray cast then
    /// solves h = D as a plane.
    pub flat: Vec<f32>,
    /// Per prism: the map's height range over its uv triangle (`prism_height_ranges`).
    pub height_ranges: Vec<(f32, f32)>,
    pub bounds: Vec<(f32, f32)>,
    /// The base triangles (one prism each) and, per tetrahedron, its prism.
    pub prisms: Vec<Prism>,
    pub prism_of: Vec<u32>,
    /// Per prism, per corner k: the prism across the edge opposite k
    /// (`handover::prism_neighbours`; all `NO_NEIGHBOUR` under the affine mapping), where the
    /// smooth mapping hands over a point that its own prism's inversion places beyond that
    /// edge.
    pub prism_neighbours: Vec<[u32; 3]>,
    /// Per prism: the ray cast's hand-over, a fitted correction per edge, and how far its
    /// own map and that correction err (`handover_fit::prism_handovers`; empty under the
    /// affine mapping).
    pub handover: Vec<handover_fit::PrismHandover>,
    /// Per tetrahedron its id, 3 × prism + its place in the prism's split (0..3): its index
    /// before empty tetrahedra were dropped, what the ray cast's vertices carry (the smooth
    /// mapping finds the prism as id / 3, the probe names the tetrahedron by it).
    pub tet_id: Vec<u32>,
    /// Per prism: how far (height units) the smooth shell can lie outside its tetrahedra
    /// (`Prism::bulge`; the bounds are widened by it under the smooth mapping).
    pub bulge: Vec<f32>,
    pub mapping: Mapping,
    /// The requested displacement scale s (shading, and σ = sign(s) of the hit rule).
    pub scale: f32,
    /// The scale the vertices were built with (= s unless |s| is below the f32 floor).
    pub geometric_scale: f32,
    pub stats: ShellStats,
}

/// Smallest |s| the shell is built with, as a fraction of the base mesh's bounding-box
/// diagonal L. With s = 0 (or a scale so small that f32 cannot separate P from P + s·N·h)
/// every tetrahedron would be flat: the near-plane path and the exact reference need their
/// face planes and affine maps. So the shell's geometry uses s_g = ±max(|s|, 2^-14·L): its
/// faces then lie ≥ 2^-14·L·min_thickness apart (≥ 14 f32 ulps of coordinates of size L at
/// the default min_thickness 0.01), and the rendered surface P + s_g·N·D sits within
/// 2^-14·L (0.04 px at the presets' views) of the requested one. Shading keeps the real s.
/// Scene files reach it only with s = 0: a non-zero scale below it is refused where it
/// enters (`scene::file`), because at a view close to a large mesh the difference shows.
pub const MIN_SCALE_FRACTION: f32 = 1.0 / 16384.0;

/// Largest bounding-box diagonal of a mesh, in world units. The near-plane table's face
/// plane offsets grow like (s·Δh)³ with s ≤ 1e4·L (`MAX_SCALE_FACTOR`): at L = 1e6 that is
/// (1e10)³ = 1e30, eight orders below f32's 3.4e38; beyond it the bound is not argued, so
/// such meshes are refused (scale them down: the renderer has no unit).
pub const MAX_MESH_EXTENT: f32 = 1e6;

/// Largest |s| accepted, as a multiple of L: the near-plane table stores face planes whose
/// offsets grow like (s·Δh)³ in f32 (max 3.4e38); 1e4·L keeps every term below 1e20 for
/// meshes up to 1e4 units, and no view of such a shell resembles a displaced mesh anyway.
pub const MAX_SCALE_FACTOR: f32 = 1e4;

/// Pads a prism's uv box by this many texels before its height range is taken: the ray cast's
/// interpolated uv leaves the triangle by rounding only (about 1e-6 of uv ≤ 1, so 0.016
/// texels on a 16384-texel map), well inside 1/16 texel.
pub const RANGE_PAD_TEXELS: f32 = 1.0 / 16.0;

/// Per prism: the range [dmin, dmax] of every value the bilinear filter returns over its uv
/// triangle (its box, padded by [`RANGE_PAD_TEXELS`]), for the ray cast's clip of a segment
/// to the heights where it can meet the map (`core::resources`, glsl/include/prism.glsl
/// `prism_height_range`). Every tetrahedron of a prism spans its three uv corners, so this
/// bounds them all; valid under the affine mapping (the smooth map's samples can leave the
/// triangle).
fn prism_height_ranges(
    prisms: &[Prism],
    pyramid: &MinMaxPyramid,
    heights: &HeightMap,
) -> Vec<(f32, f32)> {
    let (pu, pv) = (
        RANGE_PAD_TEXELS / heights.width as f32,
        RANGE_PAD_TEXELS / heights.height as f32,
    );
    prisms
        .iter()
        .map(|p| {
            let u = p.uv.map(|t| t.x);
            let v = p.uv.map(|t| t.y);
            pyramid.bilinear_bounds(
                u.iter().copied().fold(f32::INFINITY, f32::min) - pu,
                u.iter().copied().fold(f32::NEG_INFINITY, f32::max) + pu,
                v.iter().copied().fold(f32::INFINITY, f32::min) - pv,
                v.iter().copied().fold(f32::NEG_INFINITY, f32::max) + pv,
            )
        })
        .collect()
}

/// Per tetrahedron: D where the map is constant over the tetrahedron's uv box (its bilinear
/// support, as the bounds see it), else −1.
fn flat_heights(
    vertices: &[ShellVertex],
    tetrahedra: &[[u32; 4]],
    pyramid: &MinMaxPyramid,
) -> Vec<f32> {
    tetrahedra
        .iter()
        .map(|t| {
            let tex = t.map(|i| vertices[i as usize].tex);
            let (mut lo, mut hi) = (tex[0], tex[0]);
            for x in &tex[1..] {
                lo = lo.min(*x);
                hi = hi.max(*x);
            }
            let (dmin, dmax) = pyramid.bilinear_bounds(lo.x, hi.x, lo.y, hi.y);
            if dmin == dmax {
                dmin
            } else {
                -1.0
            }
        })
        .collect()
}

/// Diagonal of the points' bounding box.
pub fn extent(points: &[Vec3]) -> f32 {
    let (lo, hi) = points.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    (hi - lo).length()
}

/// Diagonal of the mesh's bounding box.
pub fn mesh_extent(mesh: &Mesh) -> f32 {
    extent(&mesh.positions).max(f32::MIN_POSITIVE)
}

/// The scale the shell's geometry uses for a requested scale (see [`MIN_SCALE_FRACTION`]).
pub fn geometric_scale(scale: f32, mesh: &Mesh) -> f32 {
    let min = MIN_SCALE_FRACTION * mesh_extent(mesh);
    if scale.abs() >= min {
        scale
    } else if scale < 0.0 {
        -min
    } else {
        min
    }
}

impl Shell {
    pub fn build(mesh: &Mesh, heights: &HeightMap, scale: f32, options: ShellOptions) -> Self {
        let start = Instant::now();
        let n = mesh.vertex_count();
        let geometric = geometric_scale(scale, mesh);
        let mut bounds = if options.loose {
            vec![(-bounds::BOUND_MARGIN, 1.0 + bounds::BOUND_MARGIN); n]
        } else {
            bounds::tight_bounds(mesh, heights, options.min_thickness)
        };
        let prisms = mapping::prisms_of(mesh);
        let shell_vertices = |bounds: &[(f32, f32)]| {
            let mut vertices = Vec::with_capacity(2 * n);
            for top in [false, true] {
                for (i, &(lo, hi)) in bounds.iter().enumerate().take(n) {
                    let h = if top { hi } else { lo };
                    let uv = mesh.uvs[i];
                    vertices.push(ShellVertex {
                        position: mesh.positions[i] + mesh.normals[i] * (geometric * h),
                        tex: Vec3::new(uv.x, uv.y, h),
                    });
                }
            }
            vertices
        };
        let mut vertices = shell_vertices(&bounds);
        let bulge: Vec<f32> = if options.mapping == Mapping::Smooth {
            let tets = tetra::split_prisms(mesh, &vertices);
            let bulge =
                mapping::measured_bulge(mesh, &prisms, &vertices, &tets, &bounds, geometric);
            bounds::widen(mesh, &mut bounds, &bulge);
            vertices = shell_vertices(&bounds);
            bulge
        } else {
            vec![0.0; prisms.len()]
        };
        let tetrahedra = tetra::split_prisms(mesh, &vertices);
        // Only the smooth mapping hands points over.
        let (prism_neighbours, handovers) = if options.mapping == Mapping::Smooth {
            let neighbours = handover::prism_neighbours(&prisms);
            let handovers = handover_fit::prism_handovers(
                &prisms,
                &neighbours,
                &vertices,
                &tetrahedra,
                heights,
                geometric,
            );
            (neighbours, handovers)
        } else {
            (vec![[handover::NO_NEIGHBOUR; 3]; prisms.len()], Vec::new())
        };
        // Three tetrahedra per prism, in triangle order.
        let prism_of: Vec<u32> = (0..tetrahedra.len() as u32).map(|k| k / 3).collect();
        let tetrahedra_len = tetrahedra.len();
        let pyramid = heights.min_max_pyramid();
        let mut flat = flat_heights(&vertices, &tetrahedra, &pyramid);
        let height_ranges = prism_height_ranges(&prisms, &pyramid, heights);
        drop(pyramid);
        if options.mapping == Mapping::Smooth {
            // Over a curved prism h = c is not a plane under the smooth map.
            for (f, &p) in flat.iter_mut().zip(&prism_of) {
                if !prisms[p as usize].is_flat() {
                    *f = -1.0;
                }
            }
        }
        let volume = tetrahedra
            .iter()
            .map(|t| tetra::signed_volume(&vertices, t) as f64)
            .sum();
        let mean_thickness = bounds
            .iter()
            .map(|(a, b)| ((b - a) * geometric.abs()) as f64)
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
            flat,
            height_ranges,
            bounds,
            prism_neighbours,
            handover: handovers,
            prisms,
            prism_of,
            tet_id: (0..tetrahedra_len as u32).collect(),
            bulge,
            mapping: options.mapping,
            scale,
            geometric_scale: geometric,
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
                mapping: s.mapping,
            },
        );
        if let Some(tol) = drop_empty {
            shell.drop_empty_tetrahedra(heights, tol);
        }
        Some(shell)
    }

    /// The heights the ray cast clips prism `prism`'s segments to: its range
    /// ([`Shell::height_ranges`]) grown by `inflate` on both sides (`RenderOptions::
    /// height_clip_inflate`; `None`: no clip), under the affine mapping only. `None` where
    /// there is no range to clip to (no clip, the smooth mapping, a shell from parts).
    pub fn clip_range(&self, prism: usize, inflate: Option<f32>) -> Option<(f32, f32)> {
        let inflate = inflate.filter(|_| self.mapping == Mapping::Affine)?;
        let &(dmin, dmax) = self.height_ranges.get(prism)?;
        Some((dmin - inflate, dmax + inflate))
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
            flat: vec![-1.0; tetrahedra.len()],
            height_ranges: Vec::new(),
            prisms: Vec::new(),
            prism_neighbours: Vec::new(),
            handover: Vec::new(),
            prism_of: vec![0; tetrahedra.len()],
            tet_id: (0..tetrahedra.len() as u32).collect(),
            bulge: Vec::new(),
            mapping: Mapping::Affine,
            tetrahedra,
            scale: 1.0,
            geometric_scale: 1.0,
            stats,
        }
    }

    /// Drops the tetrahedra that can never produce a hit. With σ = sign(s), a point is
    /// outside the solid where f = σ·(h − D) > 0; a hit is the first sign change of f along
    /// the ray in either direction (the surface is two-sided), or an entry within the
    /// tolerance. So a tetrahedron whose f is positive everywhere (entirely outside: every
    /// sample misses) or below −tol everywhere (entirely inside, deeper than the entry
    /// tolerance) holds none. h is affine in a tetrahedron, so its range is its vertices';
    /// D's range comes from the min–max pyramid over the uv box, which is conservative. The
    /// image is unchanged; only fragments that would be discarded are not rasterised.
    pub fn drop_empty_tetrahedra(&mut self, heights: &HeightMap, entry_tolerance: f32) -> usize {
        let pyramid = heights.min_max_pyramid();
        let before = self.tetrahedra.len();
        let vertices = &self.vertices;
        let positive = self.geometric_scale >= 0.0;
        let smooth = self.mapping == Mapping::Smooth;
        let (w, h) = (heights.width as f32, heights.height as f32);
        let keep: Vec<bool> = self
            .tetrahedra
            .iter()
            .zip(&self.prism_of)
            .map(|(t, &p)| {
                let tex = t.map(|i| vertices[i as usize].tex);
                let (mut lo, mut hi) = (tex[0], tex[0]);
                for x in &tex[1..] {
                    lo = lo.min(*x);
                    hi = hi.max(*x);
                }
                // Under the smooth map a point's h differs from the affine one by up to the
                // prism's bulge.
                let slack = if smooth { self.bulge[p as usize] } else { 0.0 };
                let (lo, hi) = (lo.z - slack, hi.z + slack);
                // And its uv moves off the affine one a little (the bulge's tangential
                // part): two texels of margin.
                let (mu, mv) = if smooth {
                    (2.0 / w, 2.0 / h)
                } else {
                    (0.0, 0.0)
                };
                let (dmin, dmax) = pyramid.bilinear_bounds(
                    tex.iter().map(|t| t.x).fold(f32::INFINITY, f32::min) - mu,
                    tex.iter().map(|t| t.x).fold(f32::NEG_INFINITY, f32::max) + mu,
                    tex.iter().map(|t| t.y).fold(f32::INFINITY, f32::min) - mv,
                    tex.iter().map(|t| t.y).fold(f32::NEG_INFINITY, f32::max) + mv,
                );
                let (outside, deep_inside) = if positive {
                    (lo > dmax, hi < dmin - entry_tolerance)
                } else {
                    (hi < dmin, lo > dmax + entry_tolerance)
                };
                !(outside || deep_inside)
            })
            .collect();
        let mut k = keep.iter();
        self.tetrahedra.retain(|_| *k.next().unwrap_or(&true));
        let mut k = keep.iter();
        self.flat.retain(|_| *k.next().unwrap_or(&true));
        let mut k = keep.iter();
        self.prism_of.retain(|_| *k.next().unwrap_or(&true));
        let mut k = keep.iter();
        self.tet_id.retain(|_| *k.next().unwrap_or(&true));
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
