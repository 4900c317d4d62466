//! The GPU's sampling rule applied exactly (`render_sampled`): what the renderer must show
//! where its own rule holds, so a pixel it must hit and leaves background is a leak, not
//! undersampling (tests/pinholes.rs, the stress suite).

use glam::DVec3;
use rayon::prelude::*;

use super::{ExactReference, Tet};
use crate::render::FrameView;

/// The GPU's sampling rule, for [`ExactReference::render_sampled`].
#[derive(Clone, Copy, Debug)]
pub struct SampledRule {
    /// Ray samples per tetrahedron segment: fixed N, or adaptive with `max_step` texels
    /// between samples and at most `max_samples` (glsl/include/raycast.glsl, `sample_count`).
    pub samples: crate::scene::Samples,
    pub max_step: f32,
    pub max_samples: u32,
    /// Regula falsi steps inside the bracket (raycast.glsl, `refine_bracket`).
    pub secant_steps: u32,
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
            secant_steps: view.secant_steps,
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

/// The shader's `refine_bracket`: `steps` regula falsi steps (Illinois: the end kept twice
/// has its difference halved) on the bracket [t_out, t_in] of `f` (f(t_out) = d_out > 0 ≥
/// d_in = f(t_in)), then the last bracket's secant zero.
fn refine_bracket(
    f: impl Fn(f64) -> f64,
    steps: u32,
    mut t_out: f64,
    mut d_out: f64,
    mut t_in: f64,
    mut d_in: f64,
) -> f64 {
    // Which end the last step replaced: +1 the outer, −1 the inner, 0 none yet.
    let mut last = 0;
    for _ in 0..steps {
        let tm = t_out + (t_in - t_out) * d_out / (d_out - d_in);
        let dm = f(tm);
        if dm <= 0.0 {
            (t_in, d_in) = (tm, dm);
            if last < 0 {
                d_out *= 0.5;
            }
            last = -1;
        } else {
            (t_out, d_out) = (tm, dm);
            if last > 0 {
                d_in *= 0.5;
            }
            last = 1;
        }
    }
    t_out + (t_in - t_out) * d_out / (d_out - d_in)
}

impl ExactReference<'_> {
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
        // The rule is emulated for the affine map only: under the smooth mapping the sample
        // points are not affine in the segment, so the exact smooth root stands in and no
        // robust hit is claimed.
        if self.shell.mapping == crate::shell::Mapping::Smooth {
            return (self.root_in_tet(t, eye, d, za, zb, tol), false);
        }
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
                let root = refine_bracket(
                    |s| side * f_at(s).0,
                    rule.secant_steps,
                    s_prev,
                    d_prev,
                    s,
                    dv,
                );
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
}
