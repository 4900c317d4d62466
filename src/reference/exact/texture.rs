//! The colour texture as the GPU's resolve filters it (glsl/resolve.frag), so that the
//! reference's colour differs from the GPU's by the geometry alone: the same mip chain
//! (`gpu::texture::rgba8_mips`), the uv the G-buffer holds (fract(uv) as 16-bit unorms), its
//! screen derivatives inside each 2×2 quad (a background neighbour reads the cleared texel,
//! uv 0, as the GPU's helper lane does), the u = 0/1 seam taken out of them, and trilinear
//! filtering of texels decoded from sRGB first (Vulkan filters after the conversion). Level 0
//! alone, as the reference sampled before, left 25–220 pixels "darker" and ꟻLIP 0.04 on
//! head, earth and torus even under exact intersection: texture filtering, not geometry.

use glam::{DVec2, DVec3};

/// A colour texture's mip chain, wrapped as the GPU's sampler wraps it.
pub(super) struct ColorTexture {
    levels: Vec<(u32, u32, Vec<u8>)>,
    repeat_u: bool,
    repeat_v: bool,
}

/// What the resolve reads of one pixel: the hit's packed height-map uv, or None (cleared).
pub(super) type GbufferUv = Option<DVec2>;

/// `fract(uv)` through the G-buffer's `packUnorm2x16` and back.
pub(super) fn gbuffer_uv(tex: DVec2) -> DVec2 {
    let q = |c: f64| ((c - c.floor()).clamp(0.0, 1.0) * 65535.0).round() / 65535.0;
    DVec2::new(q(tex.x), q(tex.y))
}

impl ColorTexture {
    pub fn new(img: &image::RgbaImage, repeat_u: bool, repeat_v: bool) -> Self {
        Self {
            levels: crate::gpu::texture::rgba8_mips(img),
            repeat_u,
            repeat_v,
        }
    }

    /// The linear albedo of every covered pixel of a `w`×`h` G-buffer; `uv_transform` is the
    /// colour texture's own uv set (uv · xy + zw).
    pub fn albedo(
        &self,
        gbuffer: &[GbufferUv],
        w: u32,
        h: u32,
        uv_transform: [f32; 4],
    ) -> Vec<Option<DVec3>> {
        let [sx, sy, ox, oy] = uv_transform.map(|c| c as f64);
        let uv = |x: u32, y: u32| {
            let g = if x < w && y < h {
                gbuffer[(y * w + x) as usize].unwrap_or(DVec2::ZERO)
            } else {
                DVec2::ZERO // outside the image: no texel, read as cleared
            };
            DVec2::new(g.x * sx + ox, g.y * sy + oy)
        };
        let seam = |d: DVec2| d - d.round();
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                gbuffer[(y * w + x) as usize]?;
                // llvmpipe's dFdx/dFdy: per row and per column of the 2×2 quad.
                let (qx, qy) = (x & !1, y & !1);
                let ddx = seam(uv(qx + 1, y) - uv(qx, y));
                let ddy = seam(uv(x, qy + 1) - uv(x, qy));
                Some(self.sample_grad(uv(x, y), ddx, ddy))
            })
            .collect()
    }

    /// `textureGrad` with a trilinear sampler (LINEAR mag, min and mip filters, all levels).
    fn sample_grad(&self, uv: DVec2, ddx: DVec2, ddy: DVec2) -> DVec3 {
        let (w, h) = (self.levels[0].0 as f64, self.levels[0].1 as f64);
        let size = DVec2::new(w, h);
        let rho = (ddx * size).length().max((ddy * size).length());
        let lambda = rho.log2();
        if lambda.is_nan() || lambda <= 0.0 {
            return self.bilinear(0, uv); // magnification (or a zero footprint)
        }
        let top = (self.levels.len() - 1) as f64;
        let d = lambda.min(top);
        let lo = d.floor() as usize;
        let hi = (lo + 1).min(self.levels.len() - 1);
        let t = d - d.floor();
        self.bilinear(lo, uv) * (1.0 - t) + self.bilinear(hi, uv) * t
    }

    fn bilinear(&self, level: usize, uv: DVec2) -> DVec3 {
        let (w, h, data) = &self.levels[level];
        let (w, h) = (*w as i64, *h as i64);
        let x = uv.x * w as f64 - 0.5;
        let y = uv.y * h as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let wrap = |i: i64, n: i64, repeat: bool| {
            if repeat {
                i.rem_euclid(n)
            } else {
                i.clamp(0, n - 1)
            }
        };
        let px = |i: i64, j: i64| {
            let (xi, yj) = (wrap(i, w, self.repeat_u), wrap(j, h, self.repeat_v));
            let at = ((yj * w + xi) * 4) as usize;
            DVec3::new(
                srgb_to_linear(data[at]),
                srgb_to_linear(data[at + 1]),
                srgb_to_linear(data[at + 2]),
            )
        };
        let (i, j) = (x0 as i64, y0 as i64);
        px(i, j) * (1.0 - fx) * (1.0 - fy)
            + px(i + 1, j) * fx * (1.0 - fy)
            + px(i, j + 1) * (1.0 - fx) * fy
            + px(i + 1, j + 1) * fx * fy
    }
}

fn srgb_to_linear(c: u8) -> f64 {
    let s = c as f64 / 255.0;
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2Swizzles;

    fn checker(n: u32) -> image::RgbaImage {
        image::RgbaImage::from_fn(n, n, |x, y| {
            let v = if (x + y) % 2 == 0 { 255 } else { 0 };
            image::Rgba([v, v, v, 255])
        })
    }

    /// A footprint of one texel reads level 0; of the whole texture, the 1×1 top level (the
    /// checker's mean); in between, a blend of two levels.
    #[test]
    fn the_footprint_picks_the_mip_level() {
        let t = ColorTexture::new(&checker(64), true, true);
        let uv = DVec2::new(0.5 / 64.0, 0.5 / 64.0); // texel (0, 0)'s centre: white
        let one = DVec2::new(1.0 / 64.0, 0.0);
        assert!((t.sample_grad(uv, one, one.yx()).x - 1.0).abs() < 1e-12);
        let all = DVec2::new(1.0, 0.0);
        let top = t.sample_grad(uv, all, all.yx()).x;
        // The top level is the box-filtered sRGB byte 128 (bytes averaged, then decoded).
        assert!((top - srgb_to_linear(128)).abs() < 1e-12, "{top}");
        let mid = t.sample_grad(uv, one * 1.5, one.yx() * 1.5).x;
        assert!(mid < 1.0 && mid > top, "{mid}");
    }

    /// Derivatives come from the quad: a pixel whose row partner is background takes the
    /// cleared uv's difference (a huge footprint: the top of the chain).
    #[test]
    fn a_background_neighbour_blurs_like_a_helper_lane() {
        let t = ColorTexture::new(&checker(64), true, true);
        let c = gbuffer_uv(DVec2::new(0.5 / 64.0 + 0.5, 0.5 / 64.0 + 0.5));
        let step = DVec2::new(1.0 / 64.0, 0.0);
        let full = [
            Some(c),
            Some(c + step),
            Some(c + step.yx()),
            Some(c + step + step.yx()),
        ];
        let sharp = t.albedo(&full, 2, 2, [1.0, 1.0, 0.0, 0.0]);
        let mut half = full;
        half[1] = None;
        let blurred = t.albedo(&half, 2, 2, [1.0, 1.0, 0.0, 0.0]);
        assert!(blurred[1].is_none());
        assert!(sharp[0].unwrap().x > 0.99, "{:?}", sharp[0]);
        assert!(blurred[0].unwrap().x < 0.5, "{:?}", blurred[0]);
    }
}
