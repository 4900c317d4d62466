//! Height maps: loading (8/16-bit PNG), procedural generators, bilinear sampling with the
//! project's texel convention, Sobel gradients and the min–max pyramid used for bounds.
//!
//! Convention (DESIGN §1): texel (i, j) has its centre at ((i+0.5)/W, (j+0.5)/H); row j = 0 is
//! the first row of the image file; values are normalised to [0, 1].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::scene::map_memory::MapFootprint;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Wrap {
    /// Clamp to edge in u and v (terrain).
    #[default]
    Clamp,
    /// Repeat in u and v.
    Repeat,
    /// Repeat in u, clamp in v (cylinders and spheres: u wraps around, v runs pole to pole).
    RepeatU,
}

impl Wrap {
    pub fn repeats_u(self) -> bool {
        matches!(self, Wrap::Repeat | Wrap::RepeatU)
    }
    pub fn repeats_v(self) -> bool {
        matches!(self, Wrap::Repeat)
    }
}

/// Which channel of a colour PNG holds the height.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Channel {
    R,
    G,
    B,
    A,
    Luma,
}

#[derive(Clone, Debug)]
pub struct HeightMap {
    pub width: u32,
    pub height: u32,
    /// Row-major, row 0 first, values in [0, 1].
    pub data: Vec<f32>,
    pub wrap: Wrap,
}

#[derive(Debug, thiserror::Error)]
pub enum HeightMapError {
    #[error("{path}: {message}")]
    Load { path: String, message: String },
}

fn wrap_index(i: i64, n: u32, repeat: bool) -> usize {
    if repeat {
        i.rem_euclid(n as i64) as usize
    } else {
        i.clamp(0, n as i64 - 1) as usize
    }
}

/// Largest height-map side accepted (maxImageDimension2D of lavapipe and most GPUs).
pub const MAX_MAP_SIDE: u32 = 16384;

/// A colour type in words (palette PNGs decode to RGB, so they are named as such).
fn describe(c: image::ColorType) -> String {
    let (kind, bits) = match c {
        image::ColorType::L8 => ("grey", 8),
        image::ColorType::La8 => ("grey + alpha", 8),
        image::ColorType::Rgb8 => ("RGB or palette", 8),
        image::ColorType::Rgba8 => ("RGBA", 8),
        image::ColorType::L16 => ("grey", 16),
        image::ColorType::La16 => ("grey + alpha", 16),
        image::ColorType::Rgb16 => ("RGB", 16),
        image::ColorType::Rgba16 => ("RGBA", 16),
        image::ColorType::Rgb32F => ("RGB float", 32),
        image::ColorType::Rgba32F => ("RGBA float", 32),
        _ => ("unusual", 0),
    };
    format!("{kind}, {bits}-bit")
}

impl HeightMap {
    pub fn from_fn(width: u32, height: u32, wrap: Wrap, f: impl Fn(f32, f32) -> f32) -> Self {
        let mut data = Vec::with_capacity((width * height) as usize);
        for j in 0..height {
            for i in 0..width {
                let (u, v) = (
                    (i as f32 + 0.5) / width as f32,
                    (j as f32 + 0.5) / height as f32,
                );
                data.push(f(u, v).clamp(0.0, 1.0));
            }
        }
        Self {
            width,
            height,
            data,
            wrap,
        }
    }

    /// At least 2×2 (bilinear cells) and at most `MAX_MAP_SIDE` a side.
    pub fn check_size(width: u32, height: u32) -> Result<(), String> {
        if width < 2 || height < 2 {
            return Err(format!("height map is {width}×{height}; need at least 2×2"));
        }
        if width > MAX_MAP_SIDE || height > MAX_MAP_SIDE {
            return Err(format!(
                "height map is {width}×{height}; at most {MAX_MAP_SIDE} per side (the GPU texture's limit on most devices)"
            ));
        }
        Ok(())
    }

    /// Loads a grayscale PNG (8-bit: /255, 16-bit: /65535). A colour image needs `channel`.
    pub fn load_png(
        path: &Path,
        channel: Option<Channel>,
        wrap: Wrap,
    ) -> Result<Self, HeightMapError> {
        let err = |message: String| HeightMapError::Load {
            path: path.display().to_string(),
            message,
        };
        let img = crate::input::read_image_checked(path, |w, h, color| {
            Self::check_size(w, h)?;
            let footprint = MapFootprint::new(w, h, wrap, color.bytes_per_pixel() as u64);
            match crate::scene::map_memory::host_available_bytes() {
                Some(available) => footprint.check_host(available),
                None => Ok(()),
            }
        })
        .map_err(err)?;
        Self::from_image(&img, channel, wrap).map_err(err)
    }

    /// Heights from a decoded image; 8- and 16-bit grayscale directly, colour via `channel`.
    pub fn from_image(
        img: &image::DynamicImage,
        channel: Option<Channel>,
        wrap: Wrap,
    ) -> Result<Self, String> {
        let (width, height) = (img.width(), img.height());
        Self::check_size(width, height)?;
        let color = img.color();
        let gray = matches!(
            color,
            image::ColorType::L8
                | image::ColorType::L16
                | image::ColorType::La8
                | image::ColorType::La16
        );
        if channel == Some(Channel::A) && !color.has_alpha() {
            return Err(format!(
                "channel = \"a\" but the image ({}) has no alpha channel",
                describe(color)
            ));
        }
        // 8-bit values widen exactly to 16 bits (v · 257), so /65535 equals v/255.
        let data: Vec<f32> = match (gray, channel) {
            (true, None) | (true, Some(Channel::Luma)) => img.to_luma16().into_raw().into_iter().map(|v| v as f32 / 65535.0).collect(),
            (_, Some(c)) => img
                .to_rgba16()
                .pixels()
                .map(|p| {
                    let v = match c {
                        Channel::R => p[0] as f32,
                        Channel::G => p[1] as f32,
                        Channel::B => p[2] as f32,
                        Channel::A => p[3] as f32,
                        Channel::Luma => 0.2126 * p[0] as f32 + 0.7152 * p[1] as f32 + 0.0722 * p[2] as f32,
                    };
                    v / 65535.0
                })
                .collect(),
            (false, None) => {
                return Err(format!(
                    "height map is a colour image ({}); say which channel holds the height with `channel = \"r\"` (or g, b, a, luma) in [displacement]",
                    describe(color)
                ))
            }
        };
        Ok(Self {
            width,
            height,
            data,
            wrap,
        })
    }

    pub fn texel(&self, i: i64, j: i64) -> f32 {
        let x = wrap_index(i, self.width, self.wrap.repeats_u());
        let y = wrap_index(j, self.height, self.wrap.repeats_v());
        self.data[y * self.width as usize + x]
    }

    /// Bilinear sample at (u, v), the GPU sampler's LINEAR filter with this map's address mode.
    pub fn sample(&self, u: f32, v: f32) -> f32 {
        let x = u as f64 * self.width as f64 - 0.5;
        let y = v as f64 * self.height as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let (i, j) = (x0 as i64, y0 as i64);
        let a = self.texel(i, j) * (1.0 - fx) + self.texel(i + 1, j) * fx;
        let b = self.texel(i, j + 1) * (1.0 - fx) + self.texel(i + 1, j + 1) * fx;
        a * (1.0 - fy) + b * fy
    }

    /// Sobel gradient (dD/du, dD/dv) per texel, in height per uv unit: the 3×3 Sobel sum is
    /// 8 × the central difference over one texel, i.e. 8 · (1/W) · dD/du.
    pub fn sobel_gradients(&self) -> Vec<[f32; 2]> {
        let (w, h) = (self.width as i64, self.height as i64);
        let mut out = Vec::with_capacity((w * h) as usize);
        for j in 0..h {
            for i in 0..w {
                let t = |di: i64, dj: i64| self.texel(i + di, j + dj);
                let gx =
                    (t(1, -1) + 2.0 * t(1, 0) + t(1, 1)) - (t(-1, -1) + 2.0 * t(-1, 0) + t(-1, 1));
                let gy =
                    (t(-1, 1) + 2.0 * t(0, 1) + t(1, 1)) - (t(-1, -1) + 2.0 * t(0, -1) + t(1, -1));
                out.push([gx * self.width as f32 / 8.0, gy * self.height as f32 / 8.0]);
            }
        }
        out
    }

    pub fn min_max_pyramid(&self) -> MinMaxPyramid {
        MinMaxPyramid::new(self)
    }
}

/// One pyramid level: its width, height and (min, max) per block.
type Level = (u32, u32, Vec<(f32, f32)>);

/// Mip-style pyramid: level k holds min and max over 2^k × 2^k texel blocks. Rectangle
/// queries descend only where a block is partly covered, so the answer is exact.
pub struct MinMaxPyramid {
    levels: Vec<Level>,
    width: u32,
    height: u32,
    wrap: Wrap,
}

impl MinMaxPyramid {
    fn new(map: &HeightMap) -> Self {
        let base: Vec<(f32, f32)> = map.data.iter().map(|&d| (d, d)).collect();
        let mut levels = vec![(map.width, map.height, base)];
        while let Some((w, h, prev)) = levels.last() {
            if *w == 1 && *h == 1 {
                break;
            }
            let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
            let mut next = vec![(f32::INFINITY, f32::NEG_INFINITY); (nw * nh) as usize];
            for y in 0..*h {
                for x in 0..*w {
                    let p = prev[(y * w + x) as usize];
                    let q = &mut next[((y / 2) * nw + x / 2) as usize];
                    q.0 = q.0.min(p.0);
                    q.1 = q.1.max(p.1);
                }
            }
            levels.push((nw, nh, next));
        }
        Self {
            levels,
            width: map.width,
            height: map.height,
            wrap: map.wrap,
        }
    }

    /// Exact (min, max) over texels i0..=i1 × j0..=j1, all inside the map.
    fn query_inside(&self, i0: u32, i1: u32, j0: u32, j1: u32) -> (f32, f32) {
        let mut acc = (f32::INFINITY, f32::NEG_INFINITY);
        self.descend(self.levels.len() - 1, 0, 0, (i0, i1, j0, j1), &mut acc);
        acc
    }

    fn descend(
        &self,
        level: usize,
        bx: u32,
        by: u32,
        r: (u32, u32, u32, u32),
        acc: &mut (f32, f32),
    ) {
        let (w, h, data) = &self.levels[level];
        if bx >= *w || by >= *h {
            return;
        }
        let size = 1u32 << level;
        let (x0, y0) = (bx * size, by * size);
        let (x1, y1) = (
            (x0 + size - 1).min(self.width - 1),
            (y0 + size - 1).min(self.height - 1),
        );
        if x1 < r.0 || x0 > r.1 || y1 < r.2 || y0 > r.3 {
            return;
        }
        if x0 >= r.0 && x1 <= r.1 && y0 >= r.2 && y1 <= r.3 {
            let v = data[(by * w + bx) as usize];
            acc.0 = acc.0.min(v.0);
            acc.1 = acc.1.max(v.1);
            return;
        }
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            self.descend(level - 1, 2 * bx + dx, 2 * by + dy, r, acc);
        }
    }

    /// Splits an integer texel range by the address mode into ranges inside the map.
    fn axis_ranges(lo: i64, hi: i64, n: u32, repeat: bool) -> Vec<(u32, u32)> {
        let n = n as i64;
        if !repeat {
            return vec![(lo.clamp(0, n - 1) as u32, hi.clamp(0, n - 1) as u32)];
        }
        if hi - lo + 1 >= n {
            return vec![(0, n as u32 - 1)];
        }
        let (a, b) = (lo.rem_euclid(n), hi.rem_euclid(n));
        if a <= b {
            vec![(a as u32, b as u32)]
        } else {
            vec![(0, b as u32), (a as u32, n as u32 - 1)]
        }
    }

    /// (min, max) of every value the bilinear filter can return for (u, v) in the box
    /// [u0, u1] × [v0, v1]: each such sample mixes the 4 texels around it, so the box's
    /// texel support is floor(u·W − 0.5) ..= floor(u·W − 0.5) + 1 per axis.
    pub fn bilinear_bounds(&self, u0: f32, u1: f32, v0: f32, v1: f32) -> (f32, f32) {
        let support = |lo: f32, hi: f32, n: u32| {
            let a = (lo as f64 * n as f64 - 0.5).floor() as i64;
            let b = (hi as f64 * n as f64 - 0.5).floor() as i64 + 1;
            (a, b)
        };
        let (i0, i1) = support(u0, u1, self.width);
        let (j0, j1) = support(v0, v1, self.height);
        let mut acc = (f32::INFINITY, f32::NEG_INFINITY);
        for (a, b) in Self::axis_ranges(i0, i1, self.width, self.wrap.repeats_u()) {
            for (c, d) in Self::axis_ranges(j0, j1, self.height, self.wrap.repeats_v()) {
                let q = self.query_inside(a, b, c, d);
                acc = (acc.0.min(q.0), acc.1.max(q.1));
            }
        }
        acc
    }
}

/// Procedural height maps (all in [0, 1]).
pub mod procedural {
    use super::{HeightMap, Wrap};

    /// Upper half of a torus lying in the uv plane: major radius 0.25, minor 0.15 (uv units),
    /// height 1 on the ring's crest; a circular cross-section when scale = 0.15 · plane size.
    pub fn half_donut(n: u32) -> HeightMap {
        HeightMap::from_fn(n, n, Wrap::Clamp, |u, v| {
            let d = ((u - 0.5).powi(2) + (v - 0.5).powi(2)).sqrt();
            let r = 0.15f32;
            let x = (d - 0.25) / r;
            if x.abs() < 1.0 {
                (1.0 - x * x).sqrt()
            } else {
                0.0
            }
        })
    }

    /// A crater: raised rim, bowl below the surrounding plain, central peak.
    pub fn crater(n: u32) -> HeightMap {
        HeightMap::from_fn(n, n, Wrap::Clamp, |u, v| {
            let d = ((u - 0.5).powi(2) + (v - 0.5).powi(2)).sqrt() / 0.35;
            let rim = (-((d - 1.0) / 0.12).powi(2)).exp();
            let bowl = if d < 1.0 { 0.35 * (1.0 - d * d) } else { 0.0 };
            let peak = 0.3 * (-(d / 0.12).powi(2)).exp();
            (0.35 + 0.55 * rim - bowl + peak).clamp(0.0, 1.0)
        })
    }

    /// 0.5 + 0.5 sin(2π f u) sin(2π f v).
    pub fn sine(n: u32, frequency: f32) -> HeightMap {
        HeightMap::from_fn(n, n, Wrap::Repeat, |u, v| {
            let t = std::f32::consts::TAU * frequency;
            0.5 + 0.5 * (t * u).sin() * (t * v).sin()
        })
    }

    /// `levels` flat terraces along u with vertical cliffs between them.
    pub fn steps(n: u32, levels: u32) -> HeightMap {
        let levels = levels.max(2);
        HeightMap::from_fn(n, n, Wrap::Clamp, |u, _| {
            ((u * levels as f32).floor() / (levels - 1) as f32).min(1.0)
        })
    }

    /// Zero everywhere except single texels of height 1 on a regular grid `spacing` apart.
    pub fn spikes(n: u32, spacing: u32) -> HeightMap {
        let spacing = spacing.max(2);
        let mut m = HeightMap::from_fn(n, n, Wrap::Clamp, |_, _| 0.0);
        for j in (spacing / 2..n).step_by(spacing as usize) {
            for i in (spacing / 2..n).step_by(spacing as usize) {
                m.data[(j * n + i) as usize] = 1.0;
            }
        }
        m
    }

    /// A function of the 3D point on the unit sphere (sphere_point convention), so the map
    /// is continuous over the whole sphere, poles and seam included:
    /// 0.5 + 0.5 sin(k x) sin(k y) sin(k z). Equirectangular, 2n × n texels.
    pub fn sphere_bumps(n: u32, k: f32) -> HeightMap {
        HeightMap::from_fn(2 * n, n, Wrap::RepeatU, |u, v| {
            let p = crate::scene::generators::sphere_point(u, v);
            0.5 + 0.5 * (k * p.x).sin() * (k * p.y).sin() * (k * p.z).sin()
        })
    }

    pub fn constant(n: u32, value: f32) -> HeightMap {
        HeightMap::from_fn(n, n, Wrap::Clamp, |_, _| value)
    }

    /// D = u: rises linearly along u from 0 to 1 (texel centres at (i+0.5)/n).
    pub fn ramp(n: u32) -> HeightMap {
        HeightMap::from_fn(n, n, Wrap::Clamp, |u, _| u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sobel_matches_analytic_gradient_of_a_ramp() {
        // D = a + b·u is linear, so the Sobel estimate is exact away from the clamped border;
        // only float rounding remains (values ≤ 1, ~1e-6 relative after the ×W/8 scaling).
        let m = HeightMap::from_fn(64, 32, Wrap::Clamp, |u, v| 0.1 + 0.5 * u + 0.25 * v);
        let g = m.sobel_gradients();
        for j in 1..31 {
            for i in 1..63 {
                let [gu, gv] = g[j * 64 + i];
                assert!(
                    (gu - 0.5).abs() < 1e-4 && (gv - 0.25).abs() < 1e-4,
                    "({i},{j}): {gu} {gv}"
                );
            }
        }
    }

    #[test]
    fn sobel_matches_analytic_gradient_of_a_sine() {
        // D = 0.5 + 0.5 sin(2π f u). Sobel = central difference (smoothing along v does not
        // change a function of u alone): error = D'''·h²/6 with h = 1/W, D''' ≤ 0.5 (2π f)³.
        // f = 2, W = 256: bound 0.5·(4π)³/(6·256²) ≈ 2.5e-3, against |D'| up to 2π ≈ 6.3.
        let (w, f) = (256u32, 2.0f32);
        let m = HeightMap::from_fn(w, 16, Wrap::Repeat, |u, _| {
            0.5 + 0.5 * (std::f32::consts::TAU * f * u).sin()
        });
        let g = m.sobel_gradients();
        let t = std::f32::consts::TAU * f;
        let bound = 0.5 * t.powi(3) / (6.0 * (w * w) as f32) + 1e-4;
        for i in 0..w as usize {
            let u = (i as f32 + 0.5) / w as f32;
            let exact = 0.5 * t * (t * u).cos();
            let [gu, gv] = g[5 * w as usize + i];
            assert!(
                (gu - exact).abs() <= bound,
                "u = {u}: {gu} vs {exact} (bound {bound})"
            );
            assert!(gv.abs() < 1e-4);
        }
    }

    #[test]
    fn pyramid_query_equals_brute_force() {
        let m = HeightMap::from_fn(37, 23, Wrap::Clamp, |u, v| {
            (u * 13.0).sin() * (v * 7.0).cos() * 0.5 + 0.5
        });
        let p = m.min_max_pyramid();
        for (i0, i1, j0, j1) in [
            (0, 36, 0, 22),
            (3, 9, 4, 4),
            (10, 30, 1, 20),
            (36, 36, 22, 22),
            (5, 6, 0, 22),
        ] {
            let mut brute = (f32::INFINITY, f32::NEG_INFINITY);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let d = m.data[j * 37 + i];
                    brute = (brute.0.min(d), brute.1.max(d));
                }
            }
            assert_eq!(
                p.query_inside(i0 as u32, i1 as u32, j0 as u32, j1 as u32),
                brute
            );
        }
    }

    #[test]
    fn bilinear_sample_hits_texel_centres() {
        let m = HeightMap::from_fn(8, 4, Wrap::Clamp, |u, v| u * 0.5 + v * 0.25);
        for j in 0..4 {
            for i in 0..8 {
                let (u, v) = ((i as f32 + 0.5) / 8.0, (j as f32 + 0.5) / 4.0);
                assert!((m.sample(u, v) - m.data[j * 8 + i]).abs() < 1e-6);
            }
        }
    }
}
