//! The exact tetrahedral reference (CPU): the same shell, tetrahedra, affine maps, bilinear
//! convention and surface rule as the GPU renderer (DESIGN §1), but the first root of h − D
//! along each pixel ray is found exactly. Per pixel: a BVH gives the tetrahedra the ray
//! meets, their entry/exit come from the four face planes, and inside each the segment is cut
//! at every texel-cell boundary it crosses; in one cell the bilinear D along a line is a
//! quadratic, so h − D is one too and its first root is solved in closed form (f64).
//! The difference to the GPU renderer is therefore its sampling error alone.

use glam::{DMat4, DVec2, DVec3, DVec4, Vec3};
use rayon::prelude::*;

use crate::render::FrameView;
use crate::scene::heightmap::HeightMap;
use crate::shell::{tetra, Shell};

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

/// The GPU's sampling rule, for [`ExactReference::render_sampled`].
#[derive(Clone, Copy, Debug)]
pub struct SampledRule {
    /// Ray samples per tetrahedron segment: fixed N, or adaptive with `max_step` texels
    /// between samples and at most `max_samples` (glsl/include/raycast.glsl, `sample_count`).
    pub samples: crate::scene::Samples,
    pub max_step: f32,
    pub max_samples: u32,
    /// Fractional bits of the device's bilinear weights (subTexelPrecisionBits).
    pub sub_texel_bits: u32,
}

impl SampledRule {
    /// The rule of `view` on a device with `sub_texel_bits` weight bits.
    pub fn for_view(view: &FrameView, sub_texel_bits: u32) -> Self {
        Self {
            samples: view.samples,
            max_step: view.max_step,
            max_samples: view.max_samples,
            sub_texel_bits,
        }
    }
}

/// What the GPU's rule gives per pixel.
pub struct SampledImage {
    pub width: u32,
    pub height: u32,
    /// Depth of the nearest hit by the rule (+inf where none).
    pub depth: Vec<f32>,
    /// The GPU must cover this pixel: some tetrahedron on its ray hits by the rule with
    /// every deciding sample clear of the device's rounding.
    pub must_hit: Vec<bool>,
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
    texture: Option<&'a image::RgbaImage>,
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
            texture,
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

    /// The GPU's own rule (glsl/include/raycast.glsl, `march`) along one tetrahedron's
    /// segment, in f64: N samples at i/(N − 1), the first sign change of f = σ(h − D) in
    /// either direction, the secant step. Returns the hit's depth and whether the GPU must
    /// find a hit in this tetrahedron whatever its own rounding: the samples that decide it
    /// lie beyond `slack(range)` of zero, where `slack` bounds |D_gpu − D| for a sample whose
    /// four texels span `range` (bilinear weights with `sub_texel_bits` fractional bits, f32
    /// interpolation of uv and h; see `SampledRule`).
    #[allow(clippy::too_many_arguments)]
    fn sampled_in_tet(
        &self,
        t: &Tet,
        eye: DVec3,
        d: DVec3,
        za: f64,
        zb: f64,
        tol: f64,
        rule: &SampledRule,
    ) -> (Option<f64>, bool) {
        let tex_at = |z: f64| (t.tex * (eye + d * z).extend(1.0)).truncate();
        let (ta, tb) = (tex_at(za), tex_at(zb));
        let (w, h) = (self.heights.width as f64, self.heights.height as f64);
        let sigma = if self.shell.scale < 0.0 { -1.0 } else { 1.0 };
        let slack =
            |range: f64| range * (2f64.powi(-(rule.sub_texel_bits as i32)) + (w + h) * 2e-6) + 2e-6;
        let f_at = |s: f64| {
            let p = ta + (tb - ta) * s;
            let (dv, range) = self.bilinear(p.x * w - 0.5, p.y * h - 0.5);
            (sigma * (p.z - dv), slack(range))
        };
        let n = match rule.samples {
            crate::scene::Samples::Fixed(n) => n.max(2),
            crate::scene::Samples::Auto => {
                // The shader's rule, on the segment's length in texels of the map.
                let len = ((tb.x - ta.x) * w).hypot((tb.y - ta.y) * h);
                ((len / rule.max_step as f64).ceil() as u32 + 1).clamp(2, rule.max_samples.max(2))
            }
            // The GPU solves the same roots in f32: no sample decides anything, so no claim
            // of a robust hit is made (the comparison is the depth's, to float precision).
            _ if self.shell.mapping == crate::shell::Mapping::Smooth => {
                return (self.root_in_tet(t, eye, d, za, zb, tol), false);
            }
            crate::scene::Samples::Exact => {
                return (self.root_in_tet(t, eye, d, za, zb, tol), false);
            }
        };
        let (f0, e0) = f_at(0.0);
        if f0 <= 0.0 && f0 >= -tol {
            return (Some(za), f0 <= -e0 && f0 >= -tol + e0);
        }
        // The side of the entry, robust or not (near 0 the GPU may take the entry as a hit,
        // which is a hit too; near −tol it may take either side: no guarantee then).
        let inside = f0 < -tol;
        let side_robust = if inside { f0 < -tol - e0 } else { true };
        let side = if inside { -1.0 } else { 1.0 };
        let (mut s_prev, mut d_prev) = (0.0, (side * f0).abs());
        let (mut hit, mut robust) = (None, false);
        for i in 1..n {
            let s = i as f64 / (n - 1) as f64;
            let (f, e) = f_at(s);
            let dv = side * f;
            if dv < -e {
                robust = side_robust;
            }
            if dv <= 0.0 && hit.is_none() {
                let root = s_prev + (s - s_prev) * d_prev / (d_prev - dv);
                hit = Some(za + (zb - za) * root);
            }
            if hit.is_some() && (robust || dv > 0.0) {
                break;
            }
            s_prev = s;
            d_prev = dv;
        }
        (hit, robust)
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

    /// The smooth mapping's root (`shell::mapping`): each point of the segment is mapped
    /// through the prism's smooth shell by Newton in f64 (the first from the tetrahedron's
    /// affine estimate, each next one from the previous point's (b, h), so one or two steps
    /// converge; where Newton fails the affine value stands in, as on the GPU). Along the ray
    /// the map is not affine, so there is no closed form: f = σ(h − D) is sampled every 1/4
    /// texel of the segment's uv length and the first sign change is bisected to 1e-13 of
    /// the segment. Within a texel cell f is smooth (D bilinear, h and uv smooth in z), so
    /// a root can be missed only where f dips below 0 and back within 1/4 texel: a ray
    /// grazing the relief tangentially, where depth is ill-conditioned anyway. The GPU's
    /// smooth mode converges to this as its samples grow.
    fn smooth_root_in_tet(
        &self,
        t: &Tet,
        eye: DVec3,
        d: DVec3,
        za: f64,
        zb: f64,
        tol: f64,
    ) -> Option<f64> {
        use crate::shell::mapping::CPU_ITERATIONS;
        let prism = self.shell.prisms.get(t.prism)?;
        let s = self.shell.geometric_scale as f64;
        let (w, h) = (self.heights.width as f64, self.heights.height as f64);
        let sigma = if self.shell.scale < 0.0 { -1.0 } else { 1.0 };
        let affine = |z: f64| (t.tex * (eye + d * z).extend(1.0)).truncate();
        // The last converged (b, h): the next point's start.
        let mut warm: Option<(DVec2, f64)> = None;
        let f_at = |z: f64, warm: &mut Option<(DVec2, f64)>| {
            let x = eye + d * z;
            let tex = affine(z);
            let start = match *warm {
                Some(w) => Some(w),
                None => prism.b_of_uv(tex.truncate()).map(|b| (b, tex.z)),
            };
            let (hh, uv) = match start.and_then(|st| prism.invert(x, s, st, CPU_ITERATIONS)) {
                Some((b, hh)) => {
                    *warm = Some((b, hh));
                    (hh, prism.uv_at(b))
                }
                None => {
                    *warm = None;
                    (tex.z, tex.truncate())
                }
            };
            sigma * (hh - self.bilinear(uv.x * w - 0.5, uv.y * h - 0.5).0)
        };
        let f0 = f_at(za, &mut warm);
        if f0 <= 0.0 && f0 >= -tol {
            return Some(za);
        }
        let side = if f0 > 0.0 { 1.0 } else { -1.0 };
        let (ta, tb) = (affine(za), affine(zb));
        let len = ((tb.x - ta.x) * w).hypot((tb.y - ta.y) * h);
        let n = ((len * 4.0).ceil() as usize).clamp(8, 1 << 16);
        let mut z_prev = za;
        for i in 1..=n {
            let z = za + (zb - za) * i as f64 / n as f64;
            if side * f_at(z, &mut warm) <= 0.0 {
                let (mut lo, mut hi) = (z_prev, z);
                let mut bis = warm;
                // 1e-13 of the segment, or f64's own resolution of z (a short segment far
                // off), whichever comes first: 64 halvings reach either.
                for _ in 0..64 {
                    let mid = 0.5 * (lo + hi);
                    if hi - lo <= 1e-13 * (zb - za) || mid <= lo || mid >= hi {
                        break;
                    }
                    if side * f_at(mid, &mut bis) <= 0.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                return Some(hi);
            }
            z_prev = z;
        }
        None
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

    /// Renders one view (rows in parallel). Rays are built in f64 from the camera
    /// (`Camera::pixel_ray`): at long range with a narrow field of view neighbouring pixels'
    /// directions differ by less than f32 resolves.
    pub fn render(&self, view: &FrameView) -> ExactImage {
        let (w, h) = (view.width, view.height);
        let cam = view.camera;
        let tol = view.entry_tolerance as f64;
        let rows: Vec<Vec<(f32, [u8; 4])>> = (0..h)
            .into_par_iter()
            .map(|py| {
                let mut hits = Vec::new();
                (0..w)
                    .map(|px| {
                        let (eye, d) = cam.pixel_ray(px, py, w, h);
                        hits.clear();
                        self.intersect(eye, d, &mut hits);
                        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
                        for &(zin, zout, ti) in &hits {
                            let za = zin.max(cam.near as f64);
                            if za >= zout {
                                continue;
                            }
                            let t = &self.tets[ti];
                            if let Some(z) = self.root_in_tet(t, eye, d, za, zout, tol) {
                                return (z as f32, self.shade(t, eye + d * z, d, view));
                            }
                        }
                        (f32::INFINITY, [0, 0, 0, 0])
                    })
                    .collect()
            })
            .collect();
        let mut depth = Vec::with_capacity((w * h) as usize);
        let mut color = image::RgbaImage::new(w, h);
        for (py, row) in rows.into_iter().enumerate() {
            for (px, (z, c)) in row.into_iter().enumerate() {
                depth.push(z);
                color.put_pixel(px as u32, py as u32, image::Rgba(c));
            }
        }
        ExactImage {
            width: w,
            height: h,
            depth,
            color,
        }
    }

    /// The GPU's sampling rule applied exactly along every pixel's ray (see
    /// [`Self::sampled_in_tet`]): what the renderer must show where its rule holds, so a
    /// pixel it must hit and leaves background is a leak, not undersampling.
    pub fn render_sampled(&self, view: &FrameView, rule: SampledRule) -> SampledImage {
        let (w, h) = (view.width, view.height);
        let cam = view.camera;
        let tol = view.entry_tolerance as f64;
        let rows: Vec<Vec<(f32, bool)>> = (0..h)
            .into_par_iter()
            .map(|py| {
                let mut hits = Vec::new();
                (0..w)
                    .map(|px| {
                        let (eye, d) = cam.pixel_ray(px, py, w, h);
                        hits.clear();
                        self.intersect(eye, d, &mut hits);
                        let (mut nearest, mut must) = (f64::INFINITY, false);
                        for &(zin, zout, ti) in &hits {
                            let za = zin.max(cam.near as f64);
                            if za >= zout {
                                continue;
                            }
                            let (z, robust) =
                                self.sampled_in_tet(&self.tets[ti], eye, d, za, zout, tol, &rule);
                            if let Some(z) = z {
                                nearest = nearest.min(z);
                            }
                            must |= robust;
                        }
                        (nearest as f32, must)
                    })
                    .collect()
            })
            .collect();
        let (depth, must_hit) = rows.into_iter().flatten().unzip();
        SampledImage {
            width: w,
            height: h,
            depth,
            must_hit,
        }
    }

    /// Whether the rule must hit pixel (px, py) also for the rays through the pixel centre
    /// moved by ±`jitter` pixels in x and y: the rasteriser snaps vertices to a sub-pixel
    /// grid, which decides which tetrahedra cover a pixel whose centre lies within that
    /// snapping of a projected edge; a crossing that only a sliver of a tetrahedron holds at
    /// such a pixel is not guaranteed to be drawn. The strict test for a leak.
    pub fn must_hit_jittered(
        &self,
        view: &FrameView,
        px: u32,
        py: u32,
        rule: SampledRule,
        jitter: f64,
    ) -> bool {
        let cam = view.camera;
        let tol = view.entry_tolerance as f64;
        let mut hits = Vec::new();
        [-jitter, 0.0, jitter].iter().all(|&dx| {
            [-jitter, 0.0, jitter].iter().all(|&dy| {
                let (eye, d) = cam.ray_through(
                    px as f64 + 0.5 + dx,
                    py as f64 + 0.5 + dy,
                    view.width,
                    view.height,
                );
                hits.clear();
                self.intersect(eye, d, &mut hits);
                hits.iter().any(|&(zin, zout, ti)| {
                    let za = zin.max(cam.near as f64);
                    za < zout
                        && self
                            .sampled_in_tet(&self.tets[ti], eye, d, za, zout, tol, &rule)
                            .1
                })
            })
        })
    }

    /// The GPU's shading at a hit: frames interpolated with the tetrahedron's barycentrics,
    /// bump normal from the bilinear Sobel gradients, Phong, colour texture bilinear.
    fn shade(&self, t: &Tet, x: DVec3, d: DVec3, view: &FrameView) -> [u8; 4] {
        let b4 = t.bary * x.extend(1.0);
        let wts = [b4.x, b4.y, b4.z, 1.0 - b4.x - b4.y - b4.z];
        let (mut gu, mut gv) = (DVec3::ZERO, DVec3::ZERO);
        for (k, &vi) in t.verts.iter().enumerate() {
            let f = self.shell.frame_of(vi);
            gu += f.grad_u.as_dvec3() * wts[k];
            gv += f.grad_v.as_dvec3() * wts[k];
        }
        let sgn = self.shell.frame_of(t.verts[0]).sign as f64;
        let tex = (t.tex * x.extend(1.0)).truncate();
        let (du, dv) = self.bilinear_gradient(tex.x, tex.y);
        let n0 = gu.cross(gv).normalize() * sgn;
        let nrm = (n0 - (gu * du + gv * dv) * view.scale as f64).normalize();
        let albedo = match self.texture {
            Some(img) if view.texture_uv.is_some() => {
                let uvt = view.texture_uv.unwrap_or([1.0, 1.0, 0.0, 0.0]);
                sample_rgb(
                    img,
                    tex.x * uvt[0] as f64 + uvt[2] as f64,
                    tex.y * uvt[1] as f64 + uvt[3] as f64,
                    self.heights.wrap.repeats_u(),
                )
            }
            _ => view.light.albedo.map(|a| a as f64).into(),
        };
        let c = phong(nrm, -d.normalize(), albedo, view);
        let enc = |l: f64| {
            let l = l.clamp(0.0, 1.0);
            let s = if l <= 0.0031308 {
                l * 12.92
            } else {
                1.055 * l.powf(1.0 / 2.4) - 0.055
            };
            (s * 255.0).round() as u8
        };
        [enc(c.x), enc(c.y), enc(c.z), 255]
    }

    fn bilinear_gradient(&self, u: f64, v: f64) -> (f64, f64) {
        let (w, h) = (self.heights.width, self.heights.height);
        let x = u * w as f64 - 0.5;
        let y = v * h as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let g = |i: i64, j: i64| {
            let xi = if self.heights.wrap.repeats_u() {
                i.rem_euclid(w as i64)
            } else {
                i.clamp(0, w as i64 - 1)
            } as usize;
            let yj = if self.heights.wrap.repeats_v() {
                j.rem_euclid(h as i64)
            } else {
                j.clamp(0, h as i64 - 1)
            } as usize;
            self.gradients[yj * w as usize + xi]
        };
        let (i, j) = (x0 as i64, y0 as i64);
        let mut out = [0.0; 2];
        for (c, o) in out.iter_mut().enumerate() {
            *o = g(i, j)[c] as f64 * (1.0 - fx) * (1.0 - fy)
                + g(i + 1, j)[c] as f64 * fx * (1.0 - fy)
                + g(i, j + 1)[c] as f64 * (1.0 - fx) * fy
                + g(i + 1, j + 1)[c] as f64 * fx * fy;
        }
        (out[0], out[1])
    }
}

fn sample_rgb(img: &image::RgbaImage, u: f64, v: f64, repeat_u: bool) -> DVec3 {
    let (w, h) = img.dimensions();
    let x = u * w as f64 - 0.5;
    let y = v * h as f64 - 0.5;
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let lin = |c: u8| {
        let s = c as f64 / 255.0;
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    let px = |i: i64, j: i64| {
        let xi = if repeat_u {
            i.rem_euclid(w as i64)
        } else {
            i.clamp(0, w as i64 - 1)
        } as u32;
        let yj = j.clamp(0, h as i64 - 1) as u32;
        let p = img.get_pixel(xi, yj);
        DVec3::new(lin(p[0]), lin(p[1]), lin(p[2]))
    };
    let (i, j) = (x0 as i64, y0 as i64);
    px(i, j) * (1.0 - fx) * (1.0 - fy)
        + px(i + 1, j) * fx * (1.0 - fy)
        + px(i, j + 1) * (1.0 - fx) * fy
        + px(i + 1, j + 1) * fx * fy
}

fn phong(n: DVec3, v: DVec3, albedo: DVec3, view: &FrameView) -> DVec3 {
    let n = if n.dot(v) < 0.0 { -n } else { n };
    let l = Vec3::from(view.light.direction)
        .normalize_or(Vec3::Y)
        .as_dvec3();
    let ndl = n.dot(l).max(0.0);
    let r = -l - n * 2.0 * n.dot(-l);
    let spec = if ndl > 0.0 {
        r.dot(v).max(0.0).powf(view.light.shininess as f64)
    } else {
        0.0
    };
    let lc: DVec3 = view.light.color.map(|c| c as f64).into();
    lc * (albedo * (view.light.ambient as f64 + view.light.diffuse as f64 * ndl))
        + lc * (view.light.specular as f64 * spec)
}
