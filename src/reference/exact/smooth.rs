//! The exact reference under the smooth mapping (`shell::mapping`): no closed form per cell,
//! so the segment is sampled through the f64 smooth map (handed over to the neighbour prism
//! where a point lies beyond its prism's edge) and its first sign change bisected.

use glam::{DVec2, DVec3};

use super::{ExactReference, Tet};

impl ExactReference<'_> {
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
    pub(super) fn smooth_root_in_tet(
        &self,
        t: &Tet,
        eye: DVec3,
        d: DVec3,
        za: f64,
        zb: f64,
        tol: f64,
    ) -> Option<f64> {
        use crate::shell::handover::hand_over;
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
                    let (prisms, next) = (&self.shell.prisms, &self.shell.prism_neighbours);
                    match hand_over(prisms, next, t.prism, x, s, (b, hh)) {
                        Some((q, nb, nh)) => (nh, prisms[q].uv_at(nb)),
                        None => (hh, prism.uv_at(b)),
                    }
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
}
