//! Timing in interleaved rounds (Kalibera & Jones: repeat at the level where the variance
//! is, in randomised order). Each configuration first warms up until steady; then every
//! round times every configuration once, in an order shuffled with a printed seed, so a
//! drifting host slows all of them alike. A configuration's figure is the median of its
//! rounds' medians, with the order-statistic 95 % interval over them.

use crate::bench::interval::{far_outliers, median, median_interval, SplitMix};
use crate::gpu::timing::FrameReport;
use crate::render::frame_loop::FrameLoop;
use crate::render::{FrameView, Renderer};
use crate::Result;

/// One configuration's timing.
#[derive(Clone, Debug, Default)]
pub struct Timed {
    /// Every timed frame, all rounds.
    pub frames: Vec<FrameReport>,
    /// Each round's median GPU frame, in round order.
    pub round_medians: Vec<f64>,
    pub warmup_frames: usize,
}

impl Timed {
    pub fn interval(&self) -> (f64, f64) {
        median_interval(&self.round_medians)
    }

    /// Timed frames beyond Tukey's far fence.
    pub fn outliers(&self) -> usize {
        let v: Vec<f64> = self
            .frames
            .iter()
            .filter_map(|r| r.gpu_ms("frame"))
            .collect();
        far_outliers(&v)
    }

    /// More than 5 % of the frames are far outliers.
    pub fn noisy(&self) -> bool {
        self.outliers() as f64 > 0.05 * self.frames.len() as f64
    }
}

/// What the rounds do between configurations.
#[derive(Clone, Copy, Debug)]
pub struct RoundSpec {
    pub rounds: usize,
    /// Frames per view per round.
    pub frames: usize,
    /// Frames drawn and dropped after switching a configuration in (caches, new pipelines).
    pub switch_in: usize,
    pub seed: u64,
}

/// The order of round `k`'s configurations: a Fisher–Yates shuffle from the spec's seed.
pub fn round_order(n: usize, seed: u64, k: usize) -> Vec<usize> {
    let mut rng = SplitMix(seed ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        order.swap(i, rng.below(i + 1));
    }
    order
}

/// One configuration: which renderer draws it and the views it draws (with its sampling).
#[derive(Clone)]
pub struct Config {
    pub renderer: usize,
    pub views: Vec<FrameView>,
}

/// Times `configs`: `switch_in(i, renderer)` makes configuration i current on its renderer
/// (its knob, its upload); every configuration warms up until steady first
/// (`bench::perf::warm_up`), then each round times each of them once.
pub fn interleaved<R: Renderer>(
    fl: &mut FrameLoop,
    renderers: &mut [R],
    configs: &[Config],
    spec: &RoundSpec,
    mut switch_in: impl FnMut(usize, &mut R),
) -> Result<Vec<Timed>> {
    let mut timed = vec![Timed::default(); configs.len()];
    for (i, (t, c)) in timed.iter_mut().zip(configs).enumerate() {
        let r = &mut renderers[c.renderer];
        switch_in(i, r);
        t.warmup_frames = crate::bench::perf::warm_up(fl, r, &c.views)?;
    }
    for k in 0..spec.rounds {
        for i in round_order(configs.len(), spec.seed, k) {
            let c = &configs[i];
            let r = &mut renderers[c.renderer];
            switch_in(i, r);
            let frames = c.views.len() * spec.frames;
            let reports = fl.run_views(r, &c.views, spec.switch_in, frames)?;
            let frame: Vec<f64> = reports.iter().filter_map(|r| r.gpu_ms("frame")).collect();
            timed[i].round_medians.push(median(&frame));
            timed[i].frames.extend(reports);
        }
    }
    Ok(timed)
}

#[cfg(test)]
mod tests {
    use super::round_order;

    #[test]
    fn rounds_shuffle_every_configuration_once_and_differently() {
        let orders: Vec<Vec<usize>> = (0..4).map(|k| round_order(10, 42, k)).collect();
        for o in &orders {
            let mut s = o.clone();
            s.sort();
            assert_eq!(s, (0..10).collect::<Vec<_>>());
        }
        assert!(orders.windows(2).any(|w| w[0] != w[1]), "{orders:?}");
        assert_eq!(round_order(10, 42, 1), orders[1], "seeded");
    }
}
