//! Device-independent work of a configuration: the ray cast's heat-map counters (fragments,
//! height samples, cell-pyramid fetches, hits per pixel) summed over counted frames. The
//! bench's equal-error tables and `perf frames` rank methods by these beside their time: a
//! GPU whose cost follows the work would rank them the same way, lavapipe need not (it
//! shades 4×4 blocks, docs/lavapipe.md).

use serde::Serialize;

use crate::render::frame_loop::FrameLoop;
use crate::render::method::Opt;
use crate::render::{FrameView, ShellRenderer};
use crate::Result;

/// Texels a bilinear height sample reads.
pub const TEXELS_PER_SAMPLE: f64 = 4.0;

/// The heat-map counters' totals over one or more frames, per covered pixel (a pixel at
/// least one fragment reached, whether it hit or not).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct WorkCounts {
    pub covered_pixels: u64,
    pub fragments_per_covered_pixel: f64,
    pub samples_per_covered_pixel: f64,
    /// Height samples' texels ([`TEXELS_PER_SAMPLE`] each) and cell-pyramid fetches.
    pub texel_fetches_per_covered_pixel: f64,
    /// Of those, the cell-pyramid nodes fetched (the exact walk, the slab's air skip).
    pub pyramid_fetches_per_covered_pixel: f64,
    /// Fragments that wrote a hit: above 1 is what shading in the ray cast shades twice.
    pub hits_per_covered_pixel: f64,
    pub fragments_total: u64,
    pub samples_total: u64,
    pub pyramid_fetches_total: u64,
    pub hits_total: u64,
}

impl WorkCounts {
    /// From the four planes' totals and the covered pixels (summed over the frames counted).
    pub fn from_totals(
        covered: u64,
        fragments: u64,
        samples: u64,
        pyramid: u64,
        hits: u64,
    ) -> Self {
        let per = |n: u64| n as f64 / covered.max(1) as f64;
        Self {
            covered_pixels: covered,
            fragments_per_covered_pixel: per(fragments),
            samples_per_covered_pixel: per(samples),
            texel_fetches_per_covered_pixel: (TEXELS_PER_SAMPLE * samples as f64 + pyramid as f64)
                / covered.max(1) as f64,
            pyramid_fetches_per_covered_pixel: per(pyramid),
            hits_per_covered_pixel: per(hits),
            fragments_total: fragments,
            samples_total: samples,
            pyramid_fetches_total: pyramid,
            hits_total: hits,
        }
    }
}

/// One counted (untimed) frame per view, summed: None for a method without the counters
/// (`Opt::Heatmap` not in its row: tess, the plain mesh). The renderer is left with no
/// instrument, as a timed frame needs it.
pub fn count(
    fl: &mut FrameLoop,
    r: &mut ShellRenderer,
    views: &[FrameView],
) -> Result<Option<WorkCounts>> {
    let Some(first) = views.first() else {
        return Ok(None);
    };
    if !r.method().info().accepts(Opt::Heatmap) {
        return Ok(None);
    }
    use crate::render::core::instrument::Instrument;
    let total =
        |plane: Option<Vec<u32>>| plane.map_or(0, |p| p.iter().map(|&c| u64::from(c)).sum());
    let (mut covered, mut fragments, mut samples, mut pyramid, mut hits) = (0, 0, 0, 0, 0);
    r.set_instrument(Some(Instrument::Heatmap), first.width, first.height)?;
    for v in views {
        // The counters are cleared at each frame's start; the views share one size.
        fl.render_one(r, v)?;
        let Some(instrument) = r.instrument() else {
            break;
        };
        if let Some((f, s)) = instrument.heatmap() {
            let f = crate::heatmap::stats(&f);
            covered += f.covered;
            fragments += f.total;
            samples += total(Some(s));
        }
        pyramid += total(instrument.pyramid_fetches());
        hits += total(instrument.hits());
    }
    r.set_instrument(None, first.width, first.height)?;
    Ok(Some(WorkCounts::from_totals(
        covered, fragments, samples, pyramid, hits,
    )))
}
