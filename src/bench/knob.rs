//! The bench's per-method quality knobs: what each method sweeps, set on the renderer and
//! named in the results.

use crate::render::method::{BaselineSettings, KnobKind, PomRefine};
use crate::render::FrameView;
use crate::render::ShellRenderer;
use crate::scene::Samples;

/// A ray cast's sampling rule as the bench sweeps it: N, auto with its longest step
/// (texels), or exact, and the regula falsi steps after the bracket (N and auto).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleRule {
    pub samples: Samples,
    pub max_step: f32,
    pub secant_steps: u32,
}

impl SampleRule {
    /// The rule `view` carries.
    pub fn of(view: &FrameView) -> Self {
        Self {
            samples: view.samples,
            max_step: view.max_step,
            secant_steps: view.secant_steps,
        }
    }

    /// `view` drawn by this rule.
    pub fn on(self, view: &FrameView) -> FrameView {
        FrameView {
            samples: self.samples,
            max_step: self.max_step,
            secant_steps: self.secant_steps,
            ..*view
        }
    }

    /// "4", "auto/1", "exact", with "+2s" for two secant steps.
    pub fn describe(self) -> String {
        let base = match self.samples {
            Samples::Fixed(n) => n.to_string(),
            Samples::Auto => format!("auto/{}", self.max_step),
            Samples::Exact => "exact".into(),
        };
        match (self.samples, self.secant_steps) {
            (Samples::Exact, _) | (_, 0) => base,
            (_, k) => format!("{base}+{k}s"),
        }
    }
}

/// One setting of a method's own quality knob: N (tetra, prism), pixels per generated edge
/// (tess) or the most linear steps (pom, from a quarter of them at normal incidence).
#[derive(Clone, Copy, Debug)]
pub enum Knob {
    Samples(SampleRule),
    PxPerEdge(f32),
    PomSteps(u32, PomRefine),
}

impl Knob {
    /// Sets the knob on `r`; returns the sampling rule the frame views carry.
    pub fn apply(self, r: &mut ShellRenderer, view: &FrameView) -> SampleRule {
        if let Knob::Samples(rule) = self {
            return rule;
        }
        r.set_baseline_settings(self.settings().1);
        SampleRule::of(view)
    }

    pub fn describe(self) -> String {
        match self {
            Knob::Samples(rule) if matches!(rule.samples, Samples::Fixed(_)) => {
                format!("N={}", rule.describe())
            }
            Knob::Samples(rule) => rule.describe(),
            Knob::PxPerEdge(_) | Knob::PomSteps(..) => {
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
            Knob::PomSteps(max, refine) => {
                settings.pom_max = max;
                settings.pom_refine = refine;
                // A quarter of the steps at normal incidence, at least 2 (never more than max).
                settings.pom_min = (max / 4).max(2).min(max);
                KnobKind::PomSteps
            }
        };
        (kind, settings)
    }
}
