//! Projected tetrahedra (Shirley & Tuchman 1990), per frame on the CPU: project the shell
//! vertices once, classify every tetrahedron by its projection, and write the triangles
//! straight into the caller's (mapped) output, in parallel with a deterministic order.

pub mod classify;
pub mod cull;

use glam::{Mat4, Vec2, Vec3, Vec4};
use rayon::prelude::*;
use serde::Serialize;

use crate::layout::{NearVertex, PtVertex};
use crate::shell::Shell;
pub use classify::{classify, TetClass};
pub use cull::Clusters;

/// Tetrahedra per parallel work item: large enough to amortise scheduling, small enough
/// to balance two cores.
const CHUNK: usize = 2048;

#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq, Eq)]
pub struct DecomposeCounts {
    pub tetrahedra: usize,
    /// Skipped whole by the cluster frustum test (never projected nor classified).
    pub frustum_culled: usize,
    /// Culled one by one by classify (outside the frustum or without projected area).
    pub culled: usize,
    pub class1: usize,
    pub class2: usize,
    /// Straddling the near plane: drawn by the per-fragment ray/tetrahedron path.
    pub near: usize,
    pub triangles: usize,
    /// Distinct vertices (4 per class-1, 5 per class-2 tetrahedron); triangles index them.
    pub vertices: usize,
}

impl DecomposeCounts {
    pub fn vertices(&self) -> usize {
        self.vertices
    }
    pub fn indices(&self) -> usize {
        3 * self.triangles
    }
    pub fn near_vertices(&self) -> usize {
        12 * self.near
    }
    fn add(mut self, o: Self) -> Self {
        self.tetrahedra += o.tetrahedra;
        self.frustum_culled += o.frustum_culled;
        self.culled += o.culled;
        self.class1 += o.class1;
        self.class2 += o.class2;
        self.near += o.near;
        self.triangles += o.triangles;
        self.vertices += o.vertices;
        self
    }
}

/// Reusable per-frame scratch (no allocation once warmed up).
#[derive(Default)]
pub struct Decomposer {
    clip: Vec<Vec4>,
    ndc: Vec<Vec2>,
    /// Tetrahedron indices in emission order.
    order: Vec<u32>,
    keys: Vec<(u32, u32)>,
    classes: Vec<TetClass>,
    chunks: Vec<DecomposeCounts>,
    /// Cluster bounds of the shell for frustum culling (None: every tetrahedron is
    /// classified), and this frame's spans of vertices to project.
    clusters: Option<Clusters>,
    vertex_spans: Vec<std::ops::Range<u32>>,
    /// Emit nearest tetrahedra first (by their nearest vertex), so that a renderer relying
    /// on early depth rejection shades hidden tetrahedra as little as possible.
    pub front_to_back: bool,
}

impl Decomposer {
    pub fn new(front_to_back: bool) -> Self {
        Self {
            front_to_back,
            ..Default::default()
        }
    }

    /// Culls clusters of `shell`'s tetrahedra against the frustum before classifying them
    /// (`cull::Clusters`); the shell passed to `classify` and `emit` must be this one.
    pub fn with_clusters(mut self, clusters: Clusters) -> Self {
        self.clusters = Some(clusters);
        self
    }

    /// Pass 1: projects the shell vertices and classifies every tetrahedron. Returns how
    /// many triangles and near tetrahedra pass 2 will write (size the output from this).
    pub fn classify(
        &mut self,
        shell: &Shell,
        view_proj: Mat4,
        near: f32,
        far: f32,
    ) -> DecomposeCounts {
        let n = shell.vertices.len();
        self.clip.resize(n, Vec4::ZERO);
        self.ndc.resize(n, Vec2::ZERO);
        let count = shell.tetrahedra.len();
        self.order.clear();
        let frustum_culled = match &self.clusters {
            Some(c) => c.visible(
                view_proj,
                near,
                far,
                &mut self.order,
                &mut self.vertex_spans,
            ),
            None => {
                self.order.extend(0..count as u32);
                self.vertex_spans.clear();
                self.vertex_spans.push(0..n as u32);
                0
            }
        };
        for span in &self.vertex_spans {
            let r = span.start as usize..span.end as usize;
            self.clip[r.clone()]
                .par_iter_mut()
                .zip(self.ndc[r.clone()].par_iter_mut())
                .zip(&shell.vertices[r])
                .for_each(|((c, s), v)| {
                    *c = view_proj * v.position.extend(1.0);
                    // Only meaningful for w > 0; tetrahedra with a vertex behind the near
                    // plane never use it.
                    *s = Vec2::new(c.x / c.w, c.y / c.w);
                });
        }
        if self.front_to_back {
            let clip = &self.clip;
            self.keys.clear();
            self.keys.par_extend(self.order.par_iter().map(|&i| {
                let w = shell.tetrahedra[i as usize]
                    .iter()
                    .map(|&k| clip[k as usize].w)
                    .fold(f32::INFINITY, f32::min);
                // Non-negative floats order like their bit patterns; negatives (behind the
                // eye) clamp to 0 and go first, where the near path handles them.
                (w.max(0.0).to_bits(), i)
            }));
            self.keys.par_sort_unstable();
            self.order.clear();
            self.order.extend(self.keys.iter().map(|k| k.1));
        }
        let count = self.order.len();
        self.classes.resize(count, TetClass::Culled);
        let (clip, ndc) = (&self.clip, &self.ndc);
        let tets = &shell.tetrahedra;
        self.chunks.clear();
        self.chunks.par_extend(
            self.classes
                .par_chunks_mut(CHUNK)
                .zip(self.order.par_chunks(CHUNK))
                .map(|(classes, order)| {
                    let _span = crate::trace::span("classify chunk");
                    let mut c = DecomposeCounts {
                        tetrahedra: order.len(),
                        ..Default::default()
                    };
                    for (class, &ti) in classes.iter_mut().zip(order) {
                        *class = classify(&tets[ti as usize], clip, ndc, near, far);
                        match class {
                            TetClass::Culled => c.culled += 1,
                            TetClass::Near => c.near += 1,
                            TetClass::One { .. } => c.class1 += 1,
                            TetClass::Two { .. } => c.class2 += 1,
                        }
                        c.triangles += class.triangles();
                        c.vertices += class.vertices();
                    }
                    c
                }),
        );
        let classified = self
            .chunks
            .iter()
            .fold(DecomposeCounts::default(), |a, &b| a.add(b));
        DecomposeCounts {
            tetrahedra: classified.tetrahedra + frustum_culled,
            frustum_culled,
            ..classified
        }
    }

    /// Pass 2: writes `vertices` vertices and `3 × triangles` indices into `out` and
    /// `indices`, and `12 × near` vertices into `near_out` (sizes from [`Self::classify`]),
    /// chunk by chunk in parallel, in emission order.
    pub fn emit(
        &self,
        shell: &Shell,
        out: &mut [PtVertex],
        indices: &mut [u32],
        near_out: &mut [NearVertex],
    ) {
        let mut outs = Vec::with_capacity(self.chunks.len());
        let (mut rest, mut index_rest, mut near_rest) = (out, indices, near_out);
        let mut base = 0u32;
        for c in &self.chunks {
            let (a, b) = rest.split_at_mut(c.vertices());
            let (ia, ib) = index_rest.split_at_mut(c.indices());
            let (na, nb) = near_rest.split_at_mut(c.near_vertices());
            outs.push((a, ia, na, base));
            base += c.vertices() as u32;
            rest = b;
            index_rest = ib;
            near_rest = nb;
        }
        let (clip, ndc) = (&self.clip, &self.ndc);
        outs.into_par_iter()
            .zip(
                self.classes
                    .par_chunks(CHUNK)
                    .zip(self.order.par_chunks(CHUNK)),
            )
            .for_each(|((out, indices, near_out, base), (classes, order))| {
                let _span = crate::trace::span("emit chunk");
                let (mut o, mut io, mut no) = (0, 0, 0);
                for (class, &ti) in classes.iter().zip(order) {
                    let t = &shell.tetrahedra[ti as usize];
                    match *class {
                        TetClass::Culled => {}
                        TetClass::Near => {
                            emit_near(shell, t, ti, &mut near_out[no..no + 12]);
                            no += 12;
                        }
                        _ => {
                            let (k, ki) = (class.vertices(), 3 * class.triangles());
                            classify::emit(
                                shell,
                                ti,
                                *class,
                                clip,
                                ndc,
                                &mut out[o..o + k],
                                &mut indices[io..io + ki],
                                base + o as u32,
                            );
                            o += k;
                            io += ki;
                        }
                    }
                }
            });
    }
}

/// The four faces of a near-plane tetrahedron as plain triangles; the fragment shader
/// intersects the pixel's ray with the tetrahedron itself.
fn emit_near(shell: &Shell, t: &[u32; 4], index: u32, out: &mut [NearVertex]) {
    for (f, face) in crate::shell::tetra::FACES.iter().enumerate() {
        for (k, &v) in face.iter().enumerate() {
            let p: Vec3 = shell.vertices[t[v] as usize].position;
            out[3 * f + k] = NearVertex {
                position: p.into(),
                tet: index,
            };
        }
    }
}
