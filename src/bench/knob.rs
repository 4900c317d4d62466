//! The bench's per-method quality knobs: what each method sweeps, set on the renderer and
//! named in the results.

use crate::render::method::{BaselineSettings, KnobKind};
use crate::render::FrameView;
use crate::render::ShellRenderer;
use crate::scene::Samples;

/// One setting of a method's own quality knob: N (tetra, prism), pixels per generated edge
/// (tess) or the most linear steps (pom, from a quarter of them at normal incidence).
#[derive(Clone, Copy, Debug)]
pub enum Knob {
    Samples(Samples, f32),
    PxPerEdge(f32),
    PomSteps(u32),
}

impl Knob {
    /// Sets the knob on `r`; returns the sampling rule the frame views carry.
    pub fn apply(self, r: &mut ShellRenderer, view: &FrameView) -> (Samples, f32) {
        if let Knob::Samples(n, max_step) = self {
            return (n, max_step);
        }
        r.set_baseline_settings(self.settings().1);
        (view.samples, view.max_step)
    }

    pub fn describe(self) -> String {
        match self {
            Knob::Samples(Samples::Fixed(n), _) => format!("N={n}"),
            Knob::Samples(Samples::Auto, m) => format!("auto/{m}"),
            Knob::Samples(Samples::Exact, _) => "exact".into(),
            Knob::PxPerEdge(_) | Knob::PomSteps(_) => {
                let (kind, settings) = self.settings();
                settings.describe(kind).unwrap_or_default()
            }
        }
    }

    /// A baseline knob as the settings it stands for.
    fn settings(self) -> (KnobKind, BaselineSettings) {
        let mut settings = BaselineSettings::default();
        let kind = match self {
            Knob::Samples(..) => KnobKind::Samples,
            Knob::PxPerEdge(px) => {
                settings.px_per_edge = px;
                KnobKind::PxPerEdge
            }
            Knob::PomSteps(max) => {
                settings.pom_max = max;
                // A quarter of the steps at normal incidence, at least 2 (never more than max).
                settings.pom_min = (max / 4).max(2).min(max);
                KnobKind::PomSteps
            }
        };
        (kind, settings)
    }
}
