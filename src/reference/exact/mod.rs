//! The exact tetrahedral reference (CPU): the same shell, tetrahedra, affine maps, bilinear
//! convention and surface rule as the GPU renderer (DESIGN §1), but the first root of h − D
//! along each pixel ray is found exactly. Per pixel: a BVH gives the tetrahedra the ray
//! meets, their entry/exit come from the four face planes, and inside each the segment is cut
//! at every texel-cell boundary it crosses; in one cell the bilinear D along a line is a
//! quadratic, so h − D is one too and its first root is solved in closed form (f64).
//! The difference to the GPU renderer is therefore its sampling error alone.

use glam::{DMat4, DVec2, DVec3, DVec4};
use rayon::prelude::*;

use crate::render::FrameView;
use crate::scene::heightmap::HeightMap;
use crate::shell::{tetra, Shell};

mod sampled;
mod shading;
mod smooth;
mod texture;

pub use sampled::{SampledImage, SampledRule};

struct Tet {
    /// Outward face planes (n, w): inside where n·x ≤ w.
    planes: [DVec4; 4],
    /// World → (u, v, h).
    tex: DMat4,
    /// World → barycentrics of vertices 0..2.
    bary: DMat4,
    verts: [u32; 4],
    /// Its prism (the smooth mapping's).
    prism: usize,
    lo: DVec3,
    hi: DVec3,
}

enum Node {
    Leaf {
        lo: DVec3,
        hi: DVec3,
        first: usize,
        count: usize,
    },
    Inner {
        lo: DVec3,
        hi: DVec3,
        left: usize,
        right: usize,
    },
}

/// Output of the reference for one view.
pub struct ExactImage {
    pub width: u32,
    pub height: u32,
    /// View-axis depth of the hit, +inf where none (same convention as the GPU read-back).
    pub depth: Vec<f32>,
    /// Shaded colour, alpha 255 where hit (transparent where not), like the GPU target.
    pub color: image::RgbaImage,
}

pub struct ExactReference<'a> {
    shell: &'a Shell,
    heights: &'a HeightMap,
    gradients: Vec<[f32; 2]>,
    texture: Option<texture::ColorTexture>,
    tets: Vec<Tet>,
    order: Vec<usize>,
    nodes: Vec<Node>,
}

fn slab(o: DVec3, inv: DVec3, lo: DVec3, hi: DVec3) -> Option<(f64, f64)> {
    let (t0, t1) = ((lo - o) * inv, (hi - o) * inv);
    let (a, b) = (t0.min(t1), t0.max(t1));
    let (near, far) = (a.max_element(), b.min_element());
    (near <= far && far >= 0.0).then_some((near, far))
}

impl<'a> ExactReference<'a> {
    pub fn new(
        shell: &'a Shell,
        heights: &'a HeightMap,
        texture: Option<&'a image::RgbaImage>,
    ) -> Self {
        let tets: Vec<Tet> = shell
            .tetrahedra
            .iter()
            .zip(&shell.prism_of)
            .filter_map(|(t, &prism)| {
                let g = tetra::geometry(&shell.vertices, t)?;
                let p = t.map(|i| shell.vertices[i as usize].position.as_dvec3());
                let lo = p.iter().fold(DVec3::splat(f64::INFINITY), |a, &b| a.min(b));
                let hi = p
                    .iter()
                    .fold(DVec3::splat(f64::NEG_INFINITY), |a, &b| a.max(b));
                Some(Tet {
                    planes: g.planes,
                    tex: g.tex,
                    bary: g.bary,
                    verts: *t,
                    prism: prism as usize,
                    lo,
                    hi,
                })
            })
            .collect();
        let mut r = Self {
            shell,
            heights,
            gradients: heights.sobel_gradients(),
            texture: texture.map(|img| {
                texture::ColorTexture::new(img, heights.wrap.repeats_u(), heights.wrap.repeats_v())
            }),
            order: (0..tets.len()).collect(),
            tets,
            nodes: Vec::new(),
        };
        let n = r.tets.len();
        r.build(0, n);
        r
    }

    /// Median-split BVH over tetrahedron boxes; returns the node index.
    fn build(&mut self, first: usize, count: usize) -> usize {
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for &i in &self.order[first..first + count] {
            lo = lo.min(self.tets[i].lo);
            hi = hi.max(self.tets[i].hi);
        }
        if count <= 4 {
            self.nodes.push(Node::Leaf {
                lo,
                hi,
                first,
                count,
            });
            return self.nodes.len() - 1;
        }
        let axis = (hi - lo).max_position();
        let tets = &self.tets;
        self.order[first..first + count].sort_unstable_by(|&a, &b| {
            let (ca, cb) = (
                (tets[a].lo + tets[a].hi)[axis],
                (tets[b].lo + tets[b].hi)[axis],
            );
            ca.total_cmp(&cb)
        });
        let idx = self.nodes.len();
        self.nodes.push(Node::Leaf {
            lo,
            hi,
            first,
            count,
        }); // placeholder
        let left = self.build(first, count / 2);
        let right = self.build(first + count / 2, count - count / 2);
        self.nodes[idx] = Node::Inner {
            lo,
            hi,
            left,
            right,
        };
        idx
    }

    /// (z_in, z_out, tet) for every tetrahedron the ray eye + z·d meets, unsorted.
    fn intersect(&self, eye: DVec3, d: DVec3, out: &mut Vec<(f64, f64, usize)>) {
        let inv = DVec3::ONE / d;
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            match &self.nodes[n] {
                Node::Inner {
                    lo,
                    hi,
                    left,
                    right,
                } => {
                    if slab(eye, inv, *lo, *hi).is_some() {
                        stack.push(*left);
                        stack.push(*right);
                    }
                }
                Node::Leaf {
                    lo,
                    hi,
                    first,
                    count,
                } => {
                    if slab(eye, inv, *lo, *hi).is_none() {
                        continue;
                    }
                    for &ti in &self.order[*first..first + count] {
                        let t = &self.tets[ti];
                        let (mut zin, mut zout) = (f64::NEG_INFINITY, f64::INFINITY);
                        let mut empty = false;
                        for p in &t.planes {
                            let (den, num) = (p.truncate().dot(d), p.w - p.truncate().dot(eye));
                            if den < 0.0 {
                                zin = zin.max(num / den);
                            } else if den > 0.0 {
                                zout = zout.min(num / den);
                            } else if num < 0.0 {
                                empty = true;
                            }
                        }
                        if !empty && zin < zout {
                            out.push((zin, zout, ti));
                        }
                    }
                }
            }
        }
    }

    fn texel(&self, i: i64, j: i64) -> f64 {
        self.heights.texel(i, j) as f64
    }

    /// Bilinear D at texel-space (x, y) = (u·W − 0.5, v·H − 0.5), and the range (max − min)
    /// of the four texels it mixes.
    fn bilinear(&self, x: f64, y: f64) -> (f64, f64) {
        let (i, j) = (x.floor(), y.floor());
        let (fx, fy) = (x - i, y - j);
        let (i, j) = (i as i64, j as i64);
        let t = [
            self.texel(i, j),
            self.texel(i + 1, j),
            self.texel(i, j + 1),
            self.texel(i + 1, j + 1),
        ];
        let v = t[0] * (1.0 - fx) * (1.0 - fy)
            + t[1] * fx * (1.0 - fy)
            + t[2] * (1.0 - fx) * fy
            + t[3] * fx * fy;
        let (lo, hi) = t
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        (v, hi - lo)
    }

    /// First z in [za, zb] where h − D goes from above to on-or-below along the tet's
    /// segment, with the entry rule; None if the tet holds no hit.
    fn root_in_tet(
        &self,
        t: &Tet,
        eye: DVec3,
        d: DVec3,
        za: f64,
        zb: f64,
        tol: f64,
    ) -> Option<f64> {
        if self.shell.mapping == crate::shell::Mapping::Smooth {
            return self.smooth_root_in_tet(t, eye, d, za, zb, tol);
        }
        self.affine_root_in_tet(t, eye, d, za, zb, tol)
    }

    fn affine_root_in_tet(
        &self,
        t: &Tet,
        eye: DVec3,
        d: DVec3,
        za: f64,
        zb: f64,
        tol: f64,
    ) -> Option<f64> {
        let tex_at = |z: f64| (t.tex * (eye + d * z).extend(1.0)).truncate();
        let (ta, tb) = (tex_at(za), tex_at(zb));
        let (w, h) = (self.heights.width as f64, self.heights.height as f64);
        // Texel-space coordinates x = u·W − 0.5, y = v·H − 0.5 (cells between integers).
        let xa = DVec3::new(ta.x * w - 0.5, ta.y * h - 0.5, ta.z);
        let xb = DVec3::new(tb.x * w - 0.5, tb.y * h - 0.5, tb.z);
        let at = |s: f64| xa + (xb - xa) * s;
        let f_of = |s: f64| {
            let p = at(s);
            let (i, j) = (p.x.floor(), p.y.floor());
            let (fx, fy) = (p.x - i, p.y - j);
            let (i, j) = (i as i64, j as i64);
            let dv = self.texel(i, j) * (1.0 - fx) * (1.0 - fy)
                + self.texel(i + 1, j) * fx * (1.0 - fy)
                + self.texel(i, j + 1) * (1.0 - fx) * fy
                + self.texel(i + 1, j + 1) * fx * fy;
            p.z - dv
        };
        // f = σ·(h − D) > 0 outside the solid; two-sided: the first sign change in either
        // direction (see glsl/include/raycast.glsl), so every value below is multiplied by
        // the side the entry is on, and the search is for the first one ≤ 0.
        let sigma = if self.shell.scale < 0.0 { -1.0 } else { 1.0 };
        let f0 = sigma * f_of(0.0);
        if f0 <= 0.0 && f0 >= -tol {
            return Some(za);
        }
        let side = if f0 > 0.0 { sigma } else { -sigma };
        // Breakpoints where the segment crosses a cell boundary.
        let mut cuts = vec![0.0, 1.0];
        for (a, b) in [(xa.x, xb.x), (xa.y, xb.y)] {
            if (b - a).abs() > 1e-300 {
                let (lo, hi) = (a.min(b), a.max(b));
                let mut k = lo.ceil();
                while k < hi {
                    cuts.push((k - a) / (b - a));
                    k += 1.0;
                }
            }
        }
        cuts.sort_by(f64::total_cmp);
        for w2 in cuts.windows(2) {
            let (s0, s1) = (w2[0], w2[1]);
            if s1 - s0 <= 0.0 {
                continue;
            }
            // One cell: f is a quadratic in s; recover it from three values (exact for a
            // quadratic up to rounding) within the cell, evaluated with the cell's texels.
            let mid = 0.5 * (s0 + s1);
            let pm = at(mid);
            let (ci, cj) = (pm.x.floor(), pm.y.floor());
            let cell = |s: f64| {
                let p = at(s);
                let (fx, fy) = (p.x - ci, p.y - cj);
                let (i, j) = (ci as i64, cj as i64);
                let dv = self.texel(i, j) * (1.0 - fx) * (1.0 - fy)
                    + self.texel(i + 1, j) * fx * (1.0 - fy)
                    + self.texel(i, j + 1) * (1.0 - fx) * fy
                    + self.texel(i + 1, j + 1) * fx * fy;
                side * (p.z - dv)
            };
            let (g0, gm, g1) = (cell(s0), cell(mid), cell(s1));
            if g0 <= 0.0 {
                return Some(za + (zb - za) * s0);
            }
            // g(τ) = a τ² + b τ + c on τ ∈ [0, 1].
            let c = g0;
            let a = 2.0 * g1 - 4.0 * gm + 2.0 * g0;
            let b = g1 - g0 - a;
            let mut best: Option<f64> = None;
            let mut consider = |tau: f64| {
                if tau > 0.0 && tau <= 1.0 && best.is_none_or(|b| tau < b) {
                    best = Some(tau);
                }
            };
            if a.abs() < 1e-14 * (b.abs() + c.abs()) {
                if b != 0.0 {
                    consider(-c / b);
                }
            } else {
                let disc = b * b - 4.0 * a * c;
                if disc >= 0.0 {
                    let q = -0.5 * (b + b.signum() * disc.sqrt());
                    consider(q / a);
                    if q != 0.0 {
                        consider(c / q);
                    }
                }
            }
            if let Some(tau) = best {
                return Some(za + (zb - za) * (s0 + (s1 - s0) * tau));
            }
            // At the tetrahedron's exit the surface may coincide with the shell's bottom face
            // (D = hmin, e.g. a flat region at the map's minimum): exactly 0 there, but h comes
            // from an f64 affine map, so allow its rounding (~1e-15 of values ≤ 1).
            if g1 <= 1e-12 {
                return Some(za + (zb - za) * s1);
            }
        }
        None
    }

    /// The first root along eye + z·d beyond `near`: (view depth, index into `tets`).
    fn first_hit(
        &self,
        eye: DVec3,
        d: DVec3,
        near: f64,
        tol: f64,
        hits: &mut Vec<(f64, f64, usize)>,
    ) -> Option<(f64, usize)> {
        hits.clear();
        self.intersect(eye, d, hits);
        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(zin, zout, ti) in hits.iter() {
            let za = zin.max(near);
            if za >= zout {
                continue;
            }
            if let Some(z) = self.root_in_tet(&self.tets[ti], eye, d, za, zout, tol) {
                return Some((z, ti));
            }
        }
        None
    }

    /// The exact hit on pixel (px, py)'s ray: its view depth and the prism it lies in.
    pub fn pixel_hit(&self, view: &FrameView, px: u32, py: u32) -> Option<(f64, usize)> {
        let (eye, d) = view.camera.pixel_ray(px, py, view.width, view.height);
        let tol = view.entry_tolerance as f64;
        self.first_hit(eye, d, view.camera.near as f64, tol, &mut Vec::new())
            .map(|(z, ti)| (z, self.tets[ti].prism))
    }

    /// The exact hit on pixel (px, py)'s ray and whether it lies on the face where the ray
    /// enters its tetrahedron (within 1e-6 of its depth): there the hit is decided by the
    /// entry rule on a value that the previous tetrahedron's exit shares, a tie at float
    /// precision between two renderers that evaluate it with different tetrahedra's maps.
    pub fn pixel_hit_on_face(&self, view: &FrameView, px: u32, py: u32) -> Option<(f64, bool)> {
        let (eye, d) = view.camera.pixel_ray(px, py, view.width, view.height);
        let tol = view.entry_tolerance as f64;
        let near = view.camera.near as f64;
        let mut hits = Vec::new();
        let (z, ti) = self.first_hit(eye, d, near, tol, &mut hits)?;
        let on_face = hits
            .iter()
            .any(|&(zin, _, t)| t == ti && zin > near && (z - zin).abs() <= 1e-6 * z);
        Some((z, on_face))
    }

    /// σ·(h − D) at view depth z on pixel (px, py)'s ray (σ = sign(s): positive on the side
    /// the surface faces), under the affine map of a tetrahedron holding that point; None
    /// where the point is outside the shell. How far a depth on that ray is from the surface
    /// in height units: two renderers' hits that differ in depth but are both within float
    /// rounding of the surface (a ray grazing along it) are equally right.
    pub fn gap_on_ray(&self, view: &FrameView, px: u32, py: u32, z: f64) -> Option<f64> {
        let (eye, d) = view.camera.pixel_ray(px, py, view.width, view.height);
        let mut hits = Vec::new();
        self.intersect(eye, d, &mut hits);
        let &(_, _, ti) = hits.iter().find(|&&(zin, zout, _)| zin <= z && z <= zout)?;
        let tex = (self.tets[ti].tex * (eye + d * z).extend(1.0)).truncate();
        let (w, h) = (self.heights.width as f64, self.heights.height as f64);
        let (dv, _) = self.bilinear(tex.x * w - 0.5, tex.y * h - 0.5);
        let sigma = if self.shell.scale < 0.0 { -1.0 } else { 1.0 };
        Some(sigma * (tex.z - dv))
    }

    /// Renders one view (rows in parallel). Rays are built in f64 from the camera
    /// (`Camera::pixel_ray`): at long range with a narrow field of view neighbouring pixels'
    /// directions differ by less than f32 resolves.
    pub fn render(&self, view: &FrameView) -> ExactImage {
        self.render_with_progress(view, &indicatif::ProgressBar::hidden())
    }

    /// Host bytes a `width`×`height` render holds at its peak: the per-pixel hit records
    /// (depth, normal, ray, uv), the colour texture's per-pixel uv and albedo, the depth and
    /// the colour image. The tables of the shell come on top (small beside this at large
    /// sizes).
    pub fn image_bytes(width: u32, height: u32) -> u64 {
        let per_pixel = std::mem::size_of::<Option<(f32, DVec3, DVec3, DVec2)>>()
            + std::mem::size_of::<Option<DVec2>>()
            + std::mem::size_of::<Option<DVec3>>()
            + 4
            + 4;
        width as u64 * height as u64 * per_pixel as u64
    }

    /// [`Self::render`], counting finished rows on `progress`.
    pub fn render_with_progress(
        &self,
        view: &FrameView,
        progress: &indicatif::ProgressBar,
    ) -> ExactImage {
        let (w, h) = (view.width, view.height);
        let cam = view.camera;
        let tol = view.entry_tolerance as f64;
        // First what the G-buffer holds (depth, normal, uv), then the resolve: the colour
        // texture's footprint needs the neighbours' uv.
        let hits: Vec<Option<(f32, DVec3, DVec3, DVec2)>> = (0..h)
            .into_par_iter()
            .flat_map_iter(|py| {
                let mut hits = Vec::new();
                let row = (0..w)
                    .map(|px| {
                        let (eye, d) = cam.pixel_ray(px, py, w, h);
                        let (z, ti) = self.first_hit(eye, d, cam.near as f64, tol, &mut hits)?;
                        let (nrm, tex) = self.surface(&self.tets[ti], eye + d * z, view);
                        Some((z as f32, nrm, d, tex))
                    })
                    .collect::<Vec<_>>();
                progress.inc(1);
                row
            })
            .collect();
        let albedo = match (&self.texture, view.texture_uv) {
            (Some(t), Some(uvt)) => {
                let gbuffer: Vec<_> = hits
                    .iter()
                    .map(|hit| hit.map(|(.., tex)| texture::gbuffer_uv(tex)))
                    .collect();
                t.albedo(&gbuffer, w, h, uvt)
            }
            _ => vec![Some(DVec3::from(view.light.albedo.map(|a| a as f64))); hits.len()],
        };
        let mut depth = Vec::with_capacity((w * h) as usize);
        let mut color = image::RgbaImage::new(w, h);
        for (i, (hit, albedo)) in hits.iter().zip(&albedo).enumerate() {
            let (px, py) = (i as u32 % w, i as u32 / w);
            match (hit, albedo) {
                (Some((z, nrm, d, _)), Some(a)) => {
                    depth.push(*z);
                    let c = shading::shade_pixel(*nrm, *d, *a, view);
                    color.put_pixel(px, py, image::Rgba(c));
                }
                _ => depth.push(f32::INFINITY),
            }
        }
        ExactImage {
            width: w,
            height: h,
            depth,
            color,
        }
    }
}
