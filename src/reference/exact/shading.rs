//! The exact reference's shading: the GPU's frames, bump normal and Phong, evaluated in f64
//! at the exact hit (the colour texture's filtering is in texture.rs).

use glam::{DVec2, DVec3, Vec3};

use super::{ExactReference, Tet};
use crate::render::FrameView;

impl ExactReference<'_> {
    /// What the GPU's G-buffer holds of a hit: the bump-mapped normal (frames interpolated
    /// with the tetrahedron's barycentrics, bilinear Sobel gradients) and the height-map uv.
    pub(super) fn surface(&self, t: &Tet, x: DVec3, view: &FrameView) -> (DVec3, DVec2) {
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
        (nrm, tex.truncate())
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

/// The resolve's colour of a pixel: Phong with `albedo` (linear), sRGB-encoded.
pub(super) fn shade_pixel(nrm: DVec3, d: DVec3, albedo: DVec3, view: &FrameView) -> [u8; 4] {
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
