//! How the command line spells the library's enums. The core types (method, mapping, upload,
//! validation mode, …) carry no clap derives; each has one table of names here, read by a
//! value parser that lists the names in `--help` and in its errors.

use std::ffi::OsStr;

use clap::builder::{PossibleValue, TypedValueParser};
use clap::error::{ContextKind, ContextValue, ErrorKind};

use crate::gpu::ValidationMode;
use crate::heatmap::HeatmapKind;
use crate::render::method::{MethodId, ModeChoice, PomRefine, UploadMode, METHODS};
use crate::shell::Mapping;

/// A value parser over a table of (name, value, help).
#[derive(Clone)]
pub struct Named<T: Clone + Send + Sync + 'static>(Vec<(&'static str, T, &'static str)>);

impl<T: Clone + Send + Sync + 'static> Named<T> {
    /// The name of `value` in the table.
    pub fn name_of(&self, value: &T) -> Option<&'static str>
    where
        T: PartialEq,
    {
        self.0
            .iter()
            .find(|(_, v, _)| v == value)
            .map(|(n, _, _)| *n)
    }
}

impl<T: Clone + Send + Sync + 'static> TypedValueParser for Named<T> {
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &OsStr,
    ) -> Result<T, clap::Error> {
        let text = value.to_string_lossy();
        if let Some((_, v, _)) = self.0.iter().find(|(n, _, _)| *n == text) {
            return Ok(v.clone());
        }
        let mut err = clap::Error::new(ErrorKind::InvalidValue).with_cmd(cmd);
        if let Some(arg) = arg {
            err.insert(
                ContextKind::InvalidArg,
                ContextValue::String(arg.to_string()),
            );
        }
        err.insert(
            ContextKind::InvalidValue,
            ContextValue::String(text.into_owned()),
        );
        err.insert(
            ContextKind::ValidValue,
            ContextValue::Strings(self.0.iter().map(|(n, _, _)| n.to_string()).collect()),
        );
        Err(err)
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(
            self.0
                .iter()
                .map(|(n, _, h)| PossibleValue::new(*n).help(*h)),
        ))
    }
}

/// One method, by its name in `render::method::METHODS`.
pub fn method() -> Named<MethodId> {
    Named(METHODS.iter().map(|m| (m.name, m.id, m.summary)).collect())
}

/// One method, `all` or `default` in a `--modes` list (`ModeChoice`).
pub fn method_all_or_default() -> Named<ModeChoice> {
    let mut v: Vec<_> = METHODS
        .iter()
        .map(|m| (m.name, ModeChoice::One(m.id), m.summary))
        .collect();
    v.push(("all", ModeChoice::All, "every method of the table"));
    v.push((
        "default",
        ModeChoice::Default,
        "each preset's own default method (what render draws when no --mode is given)",
    ));
    Named(v)
}

pub fn upload() -> Named<UploadMode> {
    Named(vec![
        (
            "staged",
            UploadMode::Staged,
            "copy the host-visible staging into device-local memory (what a discrete GPU needs)",
        ),
        (
            "direct",
            UploadMode::Direct,
            "draw from the host-visible staging ring (what a UMA device allows)",
        ),
    ])
}

pub fn pom_refine() -> Named<PomRefine> {
    Named(vec![
        (
            "secant",
            PomRefine::Secant,
            "one secant step between the two bracketing samples (Tatarchuk's choice)",
        ),
        (
            "binary",
            PomRefine::Binary,
            "bisections of the bracket, to 1/256 of a step",
        ),
    ])
}

pub fn mapping() -> Named<Mapping> {
    Named(vec![
        (
            "affine",
            Mapping::Affine,
            "affine per tetrahedron (the paper)",
        ),
        (
            "smooth",
            Mapping::Smooth,
            "through the smooth shell of each prism",
        ),
    ])
}

pub fn validation_mode() -> Named<ValidationMode> {
    Named(vec![
        (
            "sync",
            ValidationMode::Sync,
            "synchronisation validation (on whenever no mode is named)",
        ),
        (
            "gpu-assisted",
            ValidationMode::GpuAssisted,
            "out-of-bounds accesses checked by instrumented shaders (slow)",
        ),
        (
            "best-practices",
            ValidationMode::BestPractices,
            "the layer's best-practices warnings",
        ),
    ])
}

pub fn heatmap_kind() -> Named<HeatmapKind> {
    Named(vec![
        (
            "fragments",
            HeatmapKind::Fragments,
            "fragment-shader invocations per pixel",
        ),
        ("samples", HeatmapKind::Samples, "ray samples per pixel"),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every method of the table parses under its own name, and `all` expands to the table.
    #[test]
    fn method_names_come_from_the_table() {
        let p = method();
        for m in METHODS {
            assert_eq!(p.name_of(&m.id), Some(m.name));
        }
        let all = ModeChoice::expand(
            &[ModeChoice::One(MethodId::Pom), ModeChoice::All],
            || unreachable!("no `default` in the list"),
            |_| true,
        );
        assert_eq!(all.len(), METHODS.len());
        assert_eq!(all[0], MethodId::Pom, "the named one first, no duplicate");
        // `default` stands for the scene's own method, once, where the list puts it.
        let listed = ModeChoice::expand(
            &[
                ModeChoice::One(MethodId::Pom),
                ModeChoice::Default,
                ModeChoice::One(MethodId::Slab),
            ],
            || MethodId::Slab,
            |_| true,
        );
        assert_eq!(listed, [MethodId::Pom, MethodId::Slab]);
    }
}
