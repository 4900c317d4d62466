//! Per-pixel cost heat maps (`tetradisp render --heatmap fragments|samples`): a count image
//! becomes a colour image with its colour-scale legend drawn into an extra strip below the data,
//! so the PNG is self-describing and no data pixel is hidden by the legend.

use image::{Rgba, RgbaImage};

/// What a heat map counts (printed in the legend's title).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeatmapKind {
    Fragments,
    Samples,
}

impl HeatmapKind {
    pub fn title(self) -> &'static str {
        match self {
            HeatmapKind::Fragments => "fragments per pixel",
            HeatmapKind::Samples => "samples per pixel",
        }
    }
}

/// Summary of a count image.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct HeatStats {
    pub total: u64,
    pub max: u32,
    /// Pixels with count > 0.
    pub covered: u64,
    /// `total / covered`, 0 when nothing is covered (background pixels would only dilute it).
    pub mean_covered: f64,
}

pub fn stats(counts: &[u32]) -> HeatStats {
    let total: u64 = counts.iter().map(|&c| u64::from(c)).sum();
    let max = counts.iter().copied().max().unwrap_or(0);
    let covered = counts.iter().filter(|&&c| c > 0).count() as u64;
    let mean_covered = total as f64 / covered.max(1) as f64; // 0/1 = 0 when nothing is covered
    HeatStats {
        total,
        max,
        covered,
        mean_covered,
    }
}

/// Matplotlib's `inferno` (van der Walt & Smith, `lib/matplotlib/_cm_listed.py`, `_inferno_data`),
/// entries 32, 47, 62, …, 255 of its 256 (step 223/15, rounded), times 255, rounded. The darkest
/// eighth is skipped on purpose: it is nearly black, and count 1 must not look like count 0.
#[rustfmt::skip]
const INFERNO: [[u8; 3]; 16] = [
    [33, 12, 74], [59, 9, 100], [84, 15, 109], [108, 24, 110],
    [130, 32, 108], [154, 40, 101], [177, 50, 90], [199, 62, 76],
    [218, 78, 60], [234, 99, 42], [245, 123, 23], [251, 150, 6],
    [252, 176, 20], [248, 205, 55], [242, 234, 105], [252, 255, 164],
];

/// Colour for value v on a scale 0..=max: 0 maps to black (nothing ran there), 1..=max along
/// [`INFERNO`], linearly interpolated in sRGB. Values above `max` are clamped to it.
pub fn color(v: u32, max: u32) -> [u8; 3] {
    if v == 0 || max == 0 {
        return [0, 0, 0];
    }
    let v = v.min(max);
    let t = if max == 1 {
        1.0
    } else {
        f64::from(v - 1) / f64::from(max - 1)
    };
    let pos = t * (INFERNO.len() - 1) as f64;
    let i = (pos.floor() as usize).min(INFERNO.len() - 2);
    let f = pos - i as f64;
    let (a, b) = (INFERNO[i], INFERNO[i + 1]);
    std::array::from_fn(|k| {
        (f64::from(a[k]) + (f64::from(b[k]) - f64::from(a[k])) * f).round() as u8
    })
}

/// Legend strip height and its rows; the vertical positions fit glyph scale 2 (10 px tall text).
const STRIP: u32 = 36;
const TITLE_Y: u32 = 2;
const BAR_Y: u32 = 14;
const BAR_H: u32 = 8;
const TICK_Y: u32 = BAR_Y + BAR_H;
const LABEL_Y: u32 = 25;
const BG: Rgba<u8> = Rgba([40, 40, 40, 255]);
const INK: Rgba<u8> = Rgba([235, 235, 235, 255]);

/// 3×5 glyphs, one `u8` per row, bit 2 = left column.
#[rustfmt::skip]
fn glyph(c: char) -> Option<[u8; 5]> {
    Some(match c {
        '0' => [7, 5, 5, 5, 7], '1' => [2, 6, 2, 2, 7], '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 3, 1, 7], '4' => [5, 5, 7, 1, 1], '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7], '7' => [7, 1, 1, 2, 2], '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7], 'a' => [0, 3, 5, 5, 3], 'b' => [4, 6, 5, 5, 6],
        'c' => [0, 3, 4, 4, 3], 'd' => [1, 3, 5, 5, 3], 'e' => [0, 3, 7, 4, 3],
        'f' => [1, 2, 7, 2, 2], 'g' => [0, 3, 5, 3, 6], 'h' => [4, 6, 5, 5, 5],
        'i' => [2, 0, 2, 2, 2], 'j' => [1, 0, 1, 5, 2], 'k' => [4, 5, 6, 6, 5],
        'l' => [6, 2, 2, 2, 7], 'm' => [0, 7, 7, 5, 5], 'n' => [0, 6, 5, 5, 5],
        'o' => [0, 2, 5, 5, 2], 'p' => [0, 6, 5, 6, 4], 'q' => [0, 3, 5, 3, 1],
        'r' => [0, 3, 4, 4, 4], 's' => [0, 3, 6, 1, 6], 't' => [2, 7, 2, 2, 1],
        'u' => [0, 5, 5, 5, 3], 'v' => [0, 5, 5, 5, 2], 'w' => [0, 5, 5, 7, 7],
        'x' => [0, 5, 2, 2, 5], 'y' => [0, 5, 5, 3, 6], 'z' => [0, 7, 3, 6, 7],
        '.' => [0, 0, 0, 0, 2], ':' => [0, 2, 0, 2, 0], '/' => [1, 1, 2, 4, 4],
        '=' => [0, 7, 0, 7, 0], '-' => [0, 0, 7, 0, 0],
        _ => return None,
    })
}

/// Width in pixels of `n` glyphs at scale `s` (one scaled column of spacing between glyphs).
fn text_w(n: usize, s: u32) -> u32 {
    (n as u32).saturating_mul(4 * s).saturating_sub(s)
}

/// Draws `text` at scale `s`, stopping before the first glyph that would cross `limit`, so a
/// narrow image gets a truncated title rather than clipped half-glyphs.
pub(crate) fn draw_text(img: &mut RgbaImage, x: u32, y: u32, s: u32, text: &str, limit: u32) {
    for (i, c) in text.chars().enumerate() {
        let gx = x.saturating_add((i as u32).saturating_mul(4 * s));
        if gx.saturating_add(3 * s) > limit.min(img.width()) {
            break;
        }
        let Some(rows) = glyph(c) else { continue };
        for (r, col) in (0..5u32).flat_map(|r| (0..3u32).map(move |col| (r, col))) {
            if rows[r as usize] & (4 >> col) != 0 {
                fill(img, gx + col * s, y + r * s, s, s, INK);
            }
        }
    }
}

/// Fills a rectangle, clipped to the image, so callers never index out of bounds.
fn fill(img: &mut RgbaImage, x: u32, y: u32, w: u32, h: u32, c: Rgba<u8>) {
    for py in y..y.saturating_add(h).min(img.height()) {
        for px in x..x.saturating_add(w).min(img.width()) {
            img.put_pixel(px, py, c);
        }
    }
}

/// Glyph scale, bar start and bar width for an image `width` wide with this title.
fn layout(width: u32, title: &str) -> (u32, u32, u32) {
    let x0 = if width >= 16 { 4 } else { 0 };
    let fits2 = text_w(title.chars().count(), 2) + 2 * x0 <= width;
    (if fits2 { 2 } else { 1 }, x0, width - 2 * x0)
}

/// Tick positions (x) and labels (left x, text) for 0, max/2 and max along the bar; a label that
/// would leave the image or touch its left neighbour is dropped, its tick mark is still drawn.
fn ticks(max: u32, width: u32, s: u32, x0: u32, bar_w: u32) -> (Vec<u32>, Vec<(u32, String)>) {
    let (mut marks, mut labels) = (Vec::new(), Vec::new());
    let mut free_from = 0u32;
    for k in 0..3u64 {
        let value = (u64::from(max) * k).div_ceil(2); // k/2 of max, halves rounded up
        let tx = x0 + (u64::from(bar_w.saturating_sub(1)) * k / 2) as u32;
        marks.push(tx);
        let text = value.to_string();
        let w = text_w(text.len(), s);
        let lx = match k {
            0 => tx,
            1 => tx.saturating_sub(w / 2),
            _ => (tx + 1).saturating_sub(w),
        };
        if lx >= free_from && lx + w <= width {
            free_from = lx + w + 2 * s;
            labels.push((lx, text));
        }
    }
    (marks, labels)
}

/// The heat map: `counts` row 0 at the top, `width`×`height`, coloured with [`color`] against the
/// image's maximum, above a [`STRIP`]-pixel legend (colour bar, ticks 0 / max/2 / max, and a title
/// "<kind> per pixel  max M  total T"). The output is `width`×(`height` + 36).
///
/// # Panics
/// If `counts.len() != width * height` (a caller bug: the count buffer does not match the image).
pub fn render(counts: &[u32], width: u32, height: u32, kind: HeatmapKind) -> RgbaImage {
    let n = (width as usize).checked_mul(height as usize);
    assert!(
        n == Some(counts.len()),
        "heatmap: {} counts for a {width}x{height} image",
        counts.len()
    );
    let st = stats(counts);
    let out_h = height
        .checked_add(STRIP)
        .expect("heatmap: too tall for a legend");
    let mut img = RgbaImage::from_pixel(width, out_h, BG);
    for (i, &c) in counts.iter().enumerate() {
        let [r, g, b] = color(c, st.max);
        img.put_pixel(i as u32 % width, i as u32 / width, Rgba([r, g, b, 255]));
    }
    let title = format!("{}  max {}  total {}", kind.title(), st.max, st.total);
    let (s, x0, bar_w) = layout(width, &title);
    let y0 = height;
    draw_text(&mut img, x0, y0 + TITLE_Y, s, &title, width - x0);
    let span = u64::from(bar_w.saturating_sub(1));
    for i in 0..bar_w {
        let v = match span {
            0 => st.max, // a 1-px bar can show one colour only: the scale's top
            _ => ((u64::from(i) * u64::from(st.max) + span / 2) / span) as u32,
        };
        let [r, g, b] = color(v, st.max);
        fill(&mut img, x0 + i, y0 + BAR_Y, 1, BAR_H, Rgba([r, g, b, 255]));
    }
    let (marks, labels) = ticks(st.max, width, s, x0, bar_w);
    for tx in marks {
        fill(&mut img, tx, y0 + TICK_Y, 1, 2, INK);
    }
    for (lx, text) in labels {
        draw_text(&mut img, lx, y0 + LABEL_Y, s, &text, width);
    }
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    fn luma(c: [u8; 3]) -> f64 {
        0.2126 * f64::from(c[0]) + 0.7152 * f64::from(c[1]) + 0.0722 * f64::from(c[2])
    }

    #[test]
    fn color_black_at_zero_monotone_luma_and_ends_on_table() {
        for m in [0, 1, 5, 1000] {
            assert_eq!(color(0, m), [0, 0, 0]);
        }
        assert!(INFERNO.windows(2).all(|w| luma(w[0]) < luma(w[1])));
        // Per-channel rounding moves luma by at most 0.5, so two neighbours may invert by < 1.
        let mut prev = luma(color(1, 1000));
        for v in (1..=1000).step_by(3).chain([1000]) {
            let l = luma(color(v, 1000));
            assert!(l >= prev - 1.0, "luma drops at {v}: {prev} -> {l}");
            prev = l;
        }
        assert!(luma(color(1000, 1000)) - luma(color(1, 1000)) > 200.0);
        assert!(
            luma(color(1, 1000)) > 15.0,
            "count 1 must be distinguishable from 0"
        );
        assert_eq!(color(1000, 1000), INFERNO[15]);
        assert_eq!(color(1, 1000), INFERNO[0]);
        assert_eq!(color(7, 7), INFERNO[15]);
        assert_eq!(color(9, 7), INFERNO[15]);
    }

    fn has_ink(img: &RgbaImage, x: u32, y: u32, w: u32, h: u32) -> bool {
        (y..y + h).any(|py| (x..x + w).any(|px| *img.get_pixel(px, py) != BG))
    }

    #[test]
    fn render_keeps_data_and_draws_legend() {
        for (w, h) in [(48u32, 7u32), (160, 5), (420, 3)] {
            let counts: Vec<u32> = (0..w * h).map(|i| (i * 7 + i / w) % 41).collect();
            let st = stats(&counts);
            let img = render(&counts, w, h, HeatmapKind::Samples);
            assert_eq!(img.dimensions(), (w, h + STRIP));
            for (i, &c) in counts.iter().enumerate() {
                let [r, g, b] = color(c, st.max);
                assert_eq!(
                    *img.get_pixel(i as u32 % w, i as u32 / w),
                    Rgba([r, g, b, 255])
                );
            }
            let title = format!("samples per pixel  max {}  total {}", st.max, st.total);
            let (s, x0, bar_w) = layout(w, &title);
            assert_eq!(s, if w == 420 { 2 } else { 1 });
            assert!(has_ink(&img, x0, h + TITLE_Y, w - x0, 5 * s), "title drawn");
            let (_, labels) = ticks(st.max, w, s, x0, bar_w);
            assert_eq!(labels.len(), 3, "all tick labels fit at width {w}");
            for (lx, text) in &labels {
                assert!(
                    has_ink(&img, *lx, h + LABEL_Y, text_w(text.len(), s), 5 * s),
                    "label {text}"
                );
            }
            let texts: Vec<_> = labels.iter().map(|l| l.1.as_str()).collect();
            assert_eq!(texts, ["0", "20", "40"]);
        }
    }

    #[test]
    fn blank_and_unknown_glyphs_draw_nothing() {
        let mut img = RgbaImage::from_pixel(40, 12, BG);
        draw_text(&mut img, 0, 0, 2, " #?€A", 40);
        assert!(img.pixels().all(|p| *p == BG));
        draw_text(&mut img, 0, 0, 2, "8", 40);
        assert!(img.pixels().any(|p| *p != BG));
    }

    #[test]
    fn stats_of_hand_made_counts() {
        let st = stats(&[0, 3, 0, 1, 5, 0]);
        assert_eq!(
            (st.total, st.max, st.covered, st.mean_covered),
            (9, 5, 3, 3.0)
        );
        let zero = stats(&[0; 4]);
        assert_eq!(
            (zero.total, zero.max, zero.covered, zero.mean_covered),
            (0, 0, 0, 0.0)
        );
        assert_eq!(stats(&[u32::MAX, u32::MAX]).total, 2 * u64::from(u32::MAX));
    }

    #[test]
    fn degenerate_sizes_do_not_panic() {
        for (w, h, v) in [
            (1u32, 1u32, 7u32),
            (1, 1, 0),
            (3, 200, 2),
            (500, 1, 9),
            (0, 0, 0),
            (2, 0, 0),
        ] {
            let img = render(&vec![v; (w * h) as usize], w, h, HeatmapKind::Fragments);
            assert_eq!(img.dimensions(), (w, h + STRIP));
        }
        let img = render(&[0; 200], 20, 10, HeatmapKind::Fragments);
        assert!((0..10).all(|y| (0..20).all(|x| *img.get_pixel(x, y) == Rgba([0, 0, 0, 255]))));
        assert!(
            has_ink(&img, 4, 10 + TITLE_Y, 12, 5),
            "legend title still drawn for max 0"
        );
        let wide = render(&[0; 400], 400, 1, HeatmapKind::Fragments);
        assert!(has_ink(&wide, 4, 1 + TITLE_Y, 392, 10));
        let (_, labels) = ticks(0, 400, 2, 4, 392);
        assert!(labels.iter().all(|(_, t)| t == "0") && labels.len() == 3);
        for (lx, _) in labels {
            assert!(
                has_ink(&wide, lx, 1 + LABEL_Y, 6, 10),
                "tick label 0 at {lx}"
            );
        }
        assert_eq!(
            *render(&[3], 1, 1, HeatmapKind::Samples).get_pixel(0, BAR_Y + 1),
            {
                let [r, g, b] = color(3, 3);
                Rgba([r, g, b, 255])
            }
        );
    }

    #[test]
    #[should_panic(expected = "counts for a")]
    fn size_mismatch_panics() {
        render(&[1, 2, 3], 2, 2, HeatmapKind::Fragments);
    }
}
