//! Error metrics between two renders (colour with hit mask in alpha, depth per pixel).

use serde::Serialize;

/// Background that transparent (no-hit) pixels are composited over before image metrics:
/// mid grey, so a missing surface counts against either shade of surface.
const BACKGROUND: [f32; 3] = [0.5, 0.5, 0.5];

fn composite_rgb8(img: &image::RgbaImage) -> Vec<u8> {
    img.pixels()
        .flat_map(|p| {
            let a = p[3] as f32 / 255.0;
            [0, 1, 2].map(|c| (p[c] as f32 * a + BACKGROUND[c] * 255.0 * (1.0 - a)).round() as u8)
        })
        .collect()
}

/// Mean ꟻLIP error (0 = identical, 1 = maximal) of `test` against `reference`, both
/// composited over the grey background; with the error map when asked.
pub fn flip(
    reference: &image::RgbaImage,
    test: &image::RgbaImage,
) -> (f32, nv_flip::FlipImageFloat) {
    assert_eq!(
        reference.dimensions(),
        test.dimensions(),
        "images differ in size"
    );
    let (w, h) = reference.dimensions();
    let a = nv_flip::FlipImageRgb8::with_data(w, h, &composite_rgb8(reference));
    let b = nv_flip::FlipImageRgb8::with_data(w, h, &composite_rgb8(test));
    let map = nv_flip::flip(a, b, nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let pool = nv_flip::FlipPool::from_image(&map);
    (pool.mean(), map)
}

pub fn flip_mean(reference: &image::RgbaImage, test: &image::RgbaImage) -> f32 {
    flip(reference, test).0
}

/// Pixels covered in both images where the test is darker than the reference by more than
/// `threshold` in luminance (Rec. 709 weights on the stored 8-bit values, 0..1): the isolated
/// dark pixels that undersampling leaves on ridges, where a sample steps over the crest and
/// the hit lands on the far, shadowed flank.
pub fn darker_pixels(
    reference: &image::RgbaImage,
    test: &image::RgbaImage,
    threshold: f32,
) -> usize {
    let luma = |p: &image::Rgba<u8>| {
        (0.2126 * p[0] as f32 + 0.7152 * p[1] as f32 + 0.0722 * p[2] as f32) / 255.0
    };
    reference
        .pixels()
        .zip(test.pixels())
        .filter(|(a, b)| a[3] > 0 && b[3] > 0 && luma(b) < luma(a) - threshold)
        .count()
}

/// Peak signal-to-noise ratio in dB of the composited 8-bit images (inf when identical).
pub fn psnr(reference: &image::RgbaImage, test: &image::RgbaImage) -> f64 {
    let (a, b) = (composite_rgb8(reference), composite_rgb8(test));
    let mse = a
        .iter()
        .zip(&b)
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum::<f64>()
        / a.len() as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    }
}

/// Depth and coverage error of one frame against a reference.
#[derive(Clone, Debug, Default, Serialize)]
pub struct DepthError {
    /// Pixels hit in exactly one of the two, as a percentage of all pixels.
    pub coverage_mismatch_pct: f64,
    /// Holes: pixels the reference hits and the test leaves background although all eight
    /// neighbours are hit in the reference (interior pinholes, not silhouette pixels).
    pub holes: usize,
    /// Test pixels whose depth is NaN (counted as background above).
    pub nan: usize,
    pub hit_both: usize,
    /// |Δ view depth| over pixels hit in both: mean, 99th percentile, max (world units).
    pub mean: f64,
    pub p99: f64,
    pub max: f64,
    /// The same mean and p99 over the pixels away from depth edges (see [`OFF_EDGE`]), and
    /// how many there are: where one surface lies behind another, a silhouette shifted by a
    /// fraction of a pixel flips a pixel between the two, and a few such flips (errors of the
    /// order of the scene) can outweigh every other pixel's error in the mean.
    pub off_edge_mean: f64,
    pub off_edge_p99: f64,
    pub off_edge_pixels: usize,
    /// p99 |Δ view depth| over the pixels either image hits, a pixel hit by one only
    /// counted as an error of `miss` ([`union_p99`]; 0 until a caller that knows the shell
    /// thickness sets it).
    pub union_p99: f64,
}

/// p99 |Δ view depth| over the union of the pixels the two images hit, where a pixel only
/// one of them hits counts as an error of `miss`. With `miss` = the shell's thickness s (the
/// largest depth error a hit inside the shell can have at normal incidence), a method that
/// loses its silhouettes cannot score better than it draws: more than 1 % of the union
/// missed puts the p99 at s.
pub fn union_p99(reference: &[f32], test: &[f32], miss: f64) -> f64 {
    let mut v: Vec<f64> = reference
        .iter()
        .zip(test)
        .filter_map(|(&a, &b)| match (a.is_finite(), b.is_finite()) {
            (true, true) => Some((a as f64 - b as f64).abs()),
            (false, false) => None,
            _ => Some(miss),
        })
        .collect();
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * 0.99).round() as usize]
}

/// A pixel is off the depth edges when its 3 × 3 neighbourhood is hit in both images and in
/// each every neighbour's depth is within 2 % of the centre's. Neighbours on one surface
/// differ by z·(pixel angle)/cos θ: at the presets' 45° field of view over 500 pixels
/// (1.6e-3 rad) that is 2 % up to cos θ = 0.08 (85° from the normal), so only jumps between
/// surfaces and the most grazing views count as edges.
pub const OFF_EDGE: f64 = 0.02;

impl DepthError {
    /// The same figures relative to a length (the displacement scale s).
    pub fn relative_to(&self, s: f64) -> (f64, f64, f64) {
        (self.mean / s, self.p99 / s, self.max / s)
    }
}

/// Pixels `reference` hits and `test` does not, with all eight neighbours hit in the
/// reference: (x, y) list.
pub fn interior_holes(reference: &[f32], test: &[f32], width: u32) -> Vec<(u32, u32)> {
    let w = width as usize;
    let h = reference.len() / w.max(1);
    let hit = |x: usize, y: usize| reference[y * w + x].is_finite();
    let mut out = Vec::new();
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            if !hit(x, y) || test[y * w + x].is_finite() {
                continue;
            }
            let all = (y - 1..=y + 1).all(|yy| (x - 1..=x + 1).all(|xx| hit(xx, yy)));
            if all {
                out.push((x as u32, y as u32));
            }
        }
    }
    out
}

/// Compares per-pixel view depths (+inf = no hit; NaN in `test` counts as no hit and is
/// reported) of two `width`-wide images.
pub fn depth_error(reference: &[f32], test: &[f32], width: u32) -> DepthError {
    assert_eq!(reference.len(), test.len(), "depth images differ in size");
    let mut diffs = Vec::new();
    let mut mismatch = 0usize;
    for (&a, &b) in reference.iter().zip(test) {
        match (a.is_finite(), b.is_finite()) {
            (true, true) => diffs.push((a as f64 - b as f64).abs()),
            (false, false) => {}
            _ => mismatch += 1,
        }
    }
    let mut e = DepthError {
        coverage_mismatch_pct: 100.0 * mismatch as f64 / reference.len().max(1) as f64,
        holes: interior_holes(reference, test, width).len(),
        nan: test.iter().filter(|v| v.is_nan()).count(),
        hit_both: diffs.len(),
        ..Default::default()
    };
    diffs.sort_by(f64::total_cmp);
    if let Some(&last) = diffs.last() {
        e.mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
        e.p99 = diffs[((diffs.len() - 1) as f64 * 0.99).round() as usize];
        e.max = last;
    }
    let w = width as usize;
    let h = reference.len() / w.max(1);
    let smooth_at = |img: &[f32], x: usize, y: usize| {
        let z = img[y * w + x] as f64;
        z.is_finite()
            && (y - 1..=y + 1).all(|j| {
                (x - 1..=x + 1).all(|i| {
                    let n = img[j * w + i] as f64;
                    n.is_finite() && (n - z).abs() <= OFF_EDGE * z.abs()
                })
            })
    };
    let mut off = Vec::new();
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            if smooth_at(reference, x, y) && smooth_at(test, x, y) {
                off.push((reference[y * w + x] as f64 - test[y * w + x] as f64).abs());
            }
        }
    }
    off.sort_by(f64::total_cmp);
    e.off_edge_pixels = off.len();
    if !off.is_empty() {
        e.off_edge_mean = off.iter().sum::<f64>() / off.len() as f64;
        e.off_edge_p99 = off[((off.len() - 1) as f64 * 0.99).round() as usize];
    }
    e
}

/// Heat map of |Δ depth| (magma, scaled to `max`), magenta where coverage differs.
pub fn depth_error_image(
    reference: &[f32],
    test: &[f32],
    width: u32,
    height: u32,
    max: f32,
) -> image::RgbImage {
    let lut = nv_flip::magma_lut();
    let lut = lut.to_vec();
    image::RgbImage::from_fn(width, height, |x, y| {
        let i = (y * width + x) as usize;
        let (a, b) = (reference[i], test[i]);
        match (a.is_finite(), b.is_finite()) {
            (false, false) => image::Rgb([0, 0, 0]),
            (true, true) => {
                let t = ((a - b).abs() / max.max(1e-30)).clamp(0.0, 1.0);
                let k = (t * 255.0) as usize * 3;
                image::Rgb([lut[k], lut[k + 1], lut[k + 2]])
            }
            _ => image::Rgb([255, 0, 255]),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_identical_and_different_inputs() {
        let a = image::RgbaImage::from_pixel(16, 16, image::Rgba([200, 100, 50, 255]));
        assert_eq!(flip_mean(&a, &a), 0.0);
        assert!(psnr(&a, &a).is_infinite());
        let mut b = a.clone();
        b.put_pixel(3, 3, image::Rgba([0, 0, 0, 0]));
        assert!(flip_mean(&a, &b) > 0.0);
        assert!(psnr(&a, &b) < 60.0);
        let d = depth_error(
            &[1.0, 2.0, f32::INFINITY, 4.0],
            &[1.5, 2.0, 3.0, f32::INFINITY],
            2,
        );
        assert_eq!(d.hit_both, 2);
        assert_eq!(d.coverage_mismatch_pct, 50.0);
        assert!((d.mean - 0.25).abs() < 1e-12 && (d.max - 0.5).abs() < 1e-12);
    }

    /// A depth edge (a near square over a far plane) shifted by one pixel: the pixels it
    /// flips dominate the mean but not the off-edge mean, which still sees the small error
    /// everywhere else.
    #[test]
    fn off_edge_error_leaves_out_flipped_silhouette_pixels() {
        let (w, h) = (16usize, 16usize);
        let img = |edge: usize, bias: f32| -> Vec<f32> {
            (0..w * h)
                .map(|i| if i % w < edge { 1.0 + bias } else { 5.0 + bias })
                .collect()
        };
        let d = depth_error(&img(8, 0.0), &img(9, 1e-3), w as u32);
        assert!(
            d.mean > 0.2,
            "the flipped column dominates the mean: {}",
            d.mean
        );
        assert!((d.off_edge_mean - 1e-3).abs() < 1e-6, "{}", d.off_edge_mean);
        // Columns 7..=9 touch an edge in one image or the other, and the border is left out.
        assert_eq!(d.off_edge_pixels, (w - 2 - 3) * (h - 2));
    }

    #[test]
    fn darker_pixels_counts_only_covered_pixels_past_the_threshold() {
        let grey = |v: u8, a: u8| image::Rgba([v, v, v, a]);
        let a = image::RgbaImage::from_pixel(4, 1, grey(200, 255));
        let mut b = a.clone();
        b.put_pixel(0, 0, grey(100, 255)); // 0.39 darker: counted
        b.put_pixel(1, 0, grey(150, 255)); // 0.20 darker: not
        b.put_pixel(2, 0, grey(0, 0)); // not covered: coverage, not shading
        b.put_pixel(3, 0, grey(255, 255)); // brighter: not
        assert_eq!(darker_pixels(&a, &b, 0.25), 1);
        assert_eq!(darker_pixels(&a, &a, 0.25), 0);
    }
}

#[cfg(test)]
mod hole_tests {
    use super::*;

    #[test]
    fn holes_are_interior_misses_only() {
        // 4×4 all hit in the reference; the test misses (1,1) (interior: a hole), (0,0)
        // (border: not one) and NaN at (2,2) (interior: a hole, and counted as NaN).
        let reference = vec![1.0f32; 16];
        let mut test = vec![1.0f32; 16];
        test[5] = f32::INFINITY;
        test[0] = f32::INFINITY;
        test[10] = f32::NAN;
        let e = depth_error(&reference, &test, 4);
        assert_eq!(interior_holes(&reference, &test, 4), vec![(1, 1), (2, 2)]);
        assert_eq!((e.holes, e.nan), (2, 1));
        // A miss next to a reference miss is a silhouette pixel, not a hole.
        let mut r2 = reference.clone();
        r2[4] = f32::INFINITY;
        assert_eq!(interior_holes(&r2, &test, 4), vec![(2, 2)]);
    }
}
