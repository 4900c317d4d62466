//! The ray-sampling rule of a scene (`[render] samples`): fixed N, adaptive, or exact, and
//! the one check of each value.

use serde::{Deserialize, Serialize};

/// auto's longest step, one texel, with [`DEFAULT_SECANT_STEPS`] after it: the steps make
/// the crossing's depth accurate (every preset within 1.5e-5·s off depth edges over four
/// orbit views, against 1.3e-3·s for quarter-texel steps without them), so the step only has
/// to find the crossing; one texel, not two, keeps the pixels it misses (thin ridges) at
/// 0.023 % on earth instead of 0.049 % (docs/defaults.md).
pub const DEFAULT_MAX_STEP: f32 = 1.0;
pub const DEFAULT_MAX_SAMPLES: u32 = 64;
/// Regula falsi steps after the samples bracket a crossing (`[render] secant_steps`): four
/// take the depth error to the f32 floor on the presets (two leave crater at 1.1e-3·s,
/// six gain nothing more; docs/defaults.md).
pub const DEFAULT_SECANT_STEPS: u32 = 4;
/// More steps than this buy nothing in f32: each step at least halves the bracket on the
/// bilinear map's smooth pieces, and 8 of them take a texel-long bracket below 2^-8 texel,
/// past which the f32 texture coordinate's own rounding (2^-24 of a 4096-texel map's uv)
/// is the error.
pub const MAX_SECANT_STEPS: u32 = 8;

/// How many ray samples a fragment takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Samples {
    /// The paper's fixed N per tetrahedron segment.
    Fixed(u32),
    /// From the segment's length in texels of the height map: one sample per `max_step`
    /// texels, between 2 and `max_samples`.
    Auto,
    /// No samples: the segment is walked through the height map's texel cells (skipping
    /// what the cell min–max pyramid proves empty) and the ray/bilinear-patch root is solved
    /// in closed form per cell, the exact reference's math (`--intersect exact`).
    Exact,
}

impl std::fmt::Display for Samples {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Samples::Fixed(n) => write!(f, "{n}"),
            Samples::Auto => write!(f, "auto"),
            Samples::Exact => write!(f, "exact"),
        }
    }
}

impl std::str::FromStr for Samples {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "auto" => return Ok(Samples::Auto),
            "exact" => return Ok(Samples::Exact),
            _ => {}
        }
        let n: u32 = s
            .trim()
            .parse()
            .map_err(|_| format!("samples = {s:?}: a whole number, \"auto\" or \"exact\""))?;
        check_samples(n).map(Samples::Fixed)
    }
}

impl Serialize for Samples {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Samples::Fixed(n) => s.serialize_u32(*n),
            Samples::Auto => s.serialize_str("auto"),
            Samples::Exact => s.serialize_str("exact"),
        }
    }
}

impl<'de> Deserialize<'de> for Samples {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            N(i64),
            S(String),
        }
        let bad = |m: String| serde::de::Error::custom(m);
        match Raw::deserialize(d)
            .map_err(|_| bad("samples must be a whole number, \"auto\" or \"exact\"".into()))?
        {
            Raw::N(n) => u32::try_from(n)
                .map_err(|_| format!("samples = {n} must be within 1..=1024"))
                .and_then(check_samples)
                .map(Samples::Fixed)
                .map_err(bad),
            Raw::S(s) => s.parse().map_err(bad),
        }
    }
}

/// Ray samples per fragment the renderers accept.
pub const SAMPLES: std::ops::RangeInclusive<u32> = 1..=1024;

/// The one check of a sample count (scene files, flags, sweeps).
pub fn check_samples(n: u32) -> Result<u32, String> {
    if SAMPLES.contains(&n) {
        Ok(n)
    } else {
        Err(format!(
            "samples = {n} must be within {}..={}",
            SAMPLES.start(),
            SAMPLES.end()
        ))
    }
}

/// The one check of the secant steps.
pub fn check_secant_steps(k: u32) -> Result<(), String> {
    if k > MAX_SECANT_STEPS {
        return Err(format!(
            "secant_steps = {k} must be within 0..={MAX_SECANT_STEPS}"
        ));
    }
    Ok(())
}

/// The one check of the adaptive sampling's parameters.
pub fn check_adaptive(max_step: f32, max_samples: u32) -> Result<(), String> {
    if !(max_step.is_finite() && (1.0 / 64.0..=1e4).contains(&max_step)) {
        return Err(format!(
            "max_step = {max_step} must lie within 1/64..=1e4 texels"
        ));
    }
    if !(2..=1024).contains(&max_samples) {
        return Err(format!(
            "max_samples = {max_samples} must be within 2..=1024"
        ));
    }
    Ok(())
}
