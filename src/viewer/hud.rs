//! The viewer's overlay (HUD): per-pass GPU ms (median and p95 of the last 120 frames) and a
//! graph of the GPU frame time over those frames, the CPU scopes (median), the
//! CPU frame time and fps, the method, knob and switches, the device and driver. It is
//! drawn on the CPU with the heat map's bitmap font and copied over the presented image
//! inside the frame (GPU scope "hud", so its cost can be subtracted). A hand-written overlay
//! rather than egui: it needs no second renderer, no font atlas and no extra pipelines, and
//! its whole GPU cost is one buffer-to-image copy that the frame report names.

use std::collections::VecDeque;

use image::{Rgba, RgbaImage};

use crate::gpu::timing::FrameReport;
use crate::render::frame_loop::Overlay;

/// Frames the statistics cover.
const WINDOW: usize = 120;
/// Glyph scale: 3×5 glyphs at 2× are 8 px a character, 12 px a line.
const SCALE: u32 = 2;
const LINE: u32 = 6 * SCALE;
/// Height of the frame-time graph under the text, px.
const GRAPH_H: u32 = 32;

#[derive(Default)]
pub struct Hud {
    reports: VecDeque<FrameReport>,
    /// Wall-clock seconds between presented frames.
    frame_s: VecDeque<f64>,
    pub on: bool,
}

/// Median and p95 of `v` (nearest rank).
fn median_p95(v: &mut [f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
    (at(0.5), at(0.95))
}

impl Hud {
    pub fn new() -> Self {
        Self {
            on: true,
            ..Self::default()
        }
    }

    pub fn push(&mut self, report: FrameReport) {
        if self.reports.len() == WINDOW {
            self.reports.pop_front();
        }
        self.reports.push_back(report);
    }

    pub fn push_frame_time(&mut self, seconds: f64) {
        if self.frame_s.len() == WINDOW {
            self.frame_s.pop_front();
        }
        self.frame_s.push_back(seconds);
    }

    /// Per-pass GPU ms over the window: (pass, median, p95), in the frame's order.
    pub fn pass_stats(&self) -> Vec<(String, f64, f64)> {
        let Some(last) = self.reports.back() else {
            return Vec::new();
        };
        last.gpu
            .iter()
            .filter(|s| s.depth <= 1)
            .map(|s| {
                let mut v: Vec<f64> = self
                    .reports
                    .iter()
                    .filter_map(|r| r.gpu.iter().find(|t| t.name == s.name).map(|t| t.ms))
                    .collect();
                let (m, p) = median_p95(&mut v);
                (s.name.trim_start_matches("frame/").to_string(), m, p)
            })
            .collect()
    }

    /// Median CPU ms per scope (the frame's first level) over the window.
    pub fn cpu_stats(&self) -> Vec<(String, f64)> {
        let Some(last) = self.reports.back() else {
            return Vec::new();
        };
        last.cpu
            .iter()
            .filter(|s| s.depth == 1)
            .map(|s| {
                let mut v: Vec<f64> = self
                    .reports
                    .iter()
                    .filter_map(|r| r.cpu.iter().find(|t| t.name == s.name).map(|t| t.ms))
                    .collect();
                (
                    s.name.trim_start_matches("frame/").to_string(),
                    median_p95(&mut v).0,
                )
            })
            .collect()
    }

    /// The text lines of the overlay.
    pub fn lines(&self, status: &[String]) -> Vec<String> {
        let mut out: Vec<String> = status.to_vec();
        let mut fs: Vec<f64> = self.frame_s.iter().copied().collect();
        let (m, _) = median_p95(&mut fs);
        if m.is_finite() && m > 0.0 {
            out.push(format!("fps {:.1}  frame {:.1} ms", 1.0 / m, m * 1e3));
        }
        for (pass, med, p95) in self.pass_stats() {
            out.push(format!("gpu {pass} {med:.2} ms  p95 {p95:.2}"));
        }
        let cpu: Vec<String> = self
            .cpu_stats()
            .into_iter()
            .map(|(scope, med)| format!("{scope} {med:.2}"))
            .collect();
        if !cpu.is_empty() {
            out.push(format!("cpu ms  {}", cpu.join("  ")));
        }
        out
    }

    /// The overlay's pixels in the swapchain's byte order (`bgra`: B8G8R8A8), or None when
    /// it is off.
    pub fn overlay(&self, status: &[String], bgra: bool, max_w: u32) -> Option<Overlay> {
        if !self.on {
            return None;
        }
        let lines = self.lines(status);
        let chars = lines.iter().map(|l| l.chars().count()).max().unwrap_or(0) as u32;
        let w = (chars * 4 * SCALE + 2 * SCALE)
            .max(WINDOW as u32 * 2 + 2 * SCALE)
            .min(max_w)
            .max(1);
        let text_h = lines.len() as u32 * LINE + 2 * SCALE;
        let h = text_h + GRAPH_H + SCALE;
        let mut img = RgbaImage::from_pixel(w, h, Rgba([20, 20, 20, 255]));
        // The GPU frame time of the last 120 frames, 2 px a frame, scaled to the largest.
        let ms: Vec<f64> = self
            .reports
            .iter()
            .map(|r| r.gpu.first().map_or(0.0, |t| t.ms))
            .collect();
        let top = ms.iter().copied().fold(0.0f64, f64::max);
        if top > 0.0 {
            for (i, m) in ms.iter().enumerate() {
                let bar = ((m / top) * GRAPH_H as f64).round() as u32;
                for dy in 0..bar.min(GRAPH_H) {
                    for dx in 0..2 {
                        let (x, y) = (SCALE + 2 * i as u32 + dx, text_h + GRAPH_H - 1 - dy);
                        if x < w && y < h {
                            img.put_pixel(x, y, Rgba([90, 200, 120, 255]));
                        }
                    }
                }
            }
        }
        for (i, l) in lines.iter().enumerate() {
            crate::heatmap::draw_text(
                &mut img,
                SCALE,
                SCALE + i as u32 * LINE,
                SCALE,
                &l.to_lowercase(),
                w,
            );
        }
        let pixels = img
            .pixels()
            .map(|p| {
                let [r, g, b, a] = p.0;
                let (c0, c2) = if bgra { (b, r) } else { (r, b) };
                u32::from_le_bytes([c0, g, c2, a])
            })
            .collect();
        Some(Overlay {
            pixels,
            x: 8,
            y: 8,
            width: w,
            height: h,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_p95_by_nearest_rank() {
        let mut v: Vec<f64> = (1..=100).map(f64::from).collect();
        let (m, p) = median_p95(&mut v);
        assert_eq!((m, p), (51.0, 95.0));
        assert!(median_p95(&mut []).0.is_nan());
    }
}
