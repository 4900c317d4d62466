//! The one table of methods ([`METHODS`]): each method's name on every command, its knob, the
//! options it reads, how it is built and its plot style. The CLI, the bench, the perf tables
//! and the plots read it; a new method is a file beside this one and a row here.

use super::{ceiling, pom, prism, slab, tess, tet_faces, tetra, tetra_gpu, traverse};
use super::{BuildContext, DrawMethod};

/// Every draw method, by the name it has on every command.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MethodId {
    Tetra,
    TetraGpu,
    Traverse,
    Slab,
    Tess,
    Pom,
    Prism,
    Ceiling,
    TetFaces,
    Mesh,
}

impl MethodId {
    /// What every command draws when it names no method: the single-pass traversal. At the
    /// default rule it takes 0.38–0.65× the projected tetrahedra's frame on every preset,
    /// with one fragment a covered pixel instead of 3.8–9.8 and the same zero leaks over the
    /// pinhole test's views (docs/performance.md, 2026-12-24). It needs a mesh it can walk
    /// (`scene::walkable`); [`MethodId::default_for`] picks per scene.
    pub const DEFAULT: MethodId = MethodId::Traverse;

    /// The method for a command that named none, drawing `scene`: the slab where the base is
    /// flat (one cell, no walk: 0.6× the traversal's frame on crater and half-donut at the
    /// default rule, docs/performance.md, 2026-12-24) and the rule is not the paper's fixed
    /// N (which counts samples per tetrahedron: on the slab's one long segment N samples are
    /// far sparser), else [`MethodId::DEFAULT`], or `tetra` where the traversal cannot walk
    /// the mesh, with the reason why.
    pub fn default_for(scene: &crate::scene::Scene) -> (MethodId, Option<String>) {
        let per_tetrahedron = matches!(scene.desc.render.samples, crate::scene::Samples::Fixed(_));
        if !per_tetrahedron && (MethodId::Slab.info().applies)(scene).is_ok() {
            return (MethodId::Slab, None);
        }
        match (MethodId::DEFAULT.info().applies)(scene) {
            Ok(()) => (MethodId::DEFAULT, None),
            Err(why) => (MethodId::Tetra, Some(why)),
        }
    }
}

/// One entry of a `--modes` list (`perf frames`, `bench`): a method, `all`, or `default`,
/// the scene's own method (what `render` draws there when no `--mode` is given), resolved per
/// scene since it differs between scenes (the slab on a flat base, the traversal elsewhere).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeChoice {
    One(MethodId),
    All,
    Default,
}

impl ModeChoice {
    /// The methods `choices` give `scene`, in order, each once: `all` the table's methods
    /// that `keep` accepts, in table order, `default` the scene's own
    /// ([`MethodId::default_for`]). The scene's own render settings decide its default, not
    /// the sampling rule a sweep sets per configuration: `default` names one method for all
    /// of a scene's rows.
    pub fn methods_for(
        choices: &[ModeChoice],
        scene: &crate::scene::Scene,
        keep: impl Fn(MethodId) -> bool,
    ) -> Vec<MethodId> {
        Self::expand(choices, || MethodId::default_for(scene).0, keep)
    }

    /// [`ModeChoice::methods_for`] with the default method given (asked for only where
    /// `choices` hold `default`).
    pub fn expand(
        choices: &[ModeChoice],
        default: impl Fn() -> MethodId,
        keep: impl Fn(MethodId) -> bool,
    ) -> Vec<MethodId> {
        let mut out = Vec::new();
        for choice in choices {
            match *choice {
                ModeChoice::One(m) => out.push(m),
                ModeChoice::All => out.extend(METHODS.iter().map(|i| i.id).filter(|&m| keep(m))),
                ModeChoice::Default => out.push(default()),
            }
        }
        dedup_in_order(&mut out);
        out
    }
}

/// Drops the later repeats of each method, keeping the first order.
pub fn dedup_in_order(methods: &mut Vec<MethodId>) {
    let mut seen = Vec::new();
    methods.retain(|m| {
        let new = !seen.contains(m);
        seen.push(*m);
        new
    });
}

/// A method's own quality knob: what the bench sweeps for it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KnobKind {
    /// The frame's ray sampling: N, auto or exact (`--samples`).
    Samples,
    /// tess: target projected length of a generated edge (`--px-per-edge`).
    PxPerEdge,
    /// pom: linear steps (`--pom-min`/`--pom-max`; the bench sweeps `--pom-steps`).
    PomSteps,
    /// No knob (the plain mesh).
    None,
}

/// An option that only some methods read. A command given one that its method ignores
/// exits 2 and names both (`MethodInfo::check`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Opt {
    Upload,
    Reuse,
    Order,
    FrustumCull,
    HeightClip,
    KeepEmpty,
    Wireframe,
    Heatmap,
    Handover,
    InnerLayer,
    Samples,
    PxPerEdge,
    PomSteps,
    PomRefine,
    /// ceiling: `--ceiling-grid`, `--ceiling-texels` (`CeilingShape`); `perf frames` reads
    /// them for every ray-casting method's ceiling probe.
    CeilingShape,
}

impl Opt {
    /// The flag that sets it (as `render` spells it).
    pub fn flag(self) -> &'static str {
        match self {
            Opt::Upload => "--upload",
            Opt::Reuse => "--reuse",
            Opt::Order => "--order",
            Opt::FrustumCull => "--no-frustum-cull",
            Opt::HeightClip => "--no-height-clip",
            Opt::KeepEmpty => "--keep-empty",
            Opt::Wireframe => "--wireframe",
            Opt::Heatmap => "--heatmap",
            Opt::Handover => "--handover",
            Opt::InnerLayer => "--inner-layer",
            Opt::Samples => "--samples",
            Opt::PxPerEdge => "--px-per-edge",
            Opt::PomSteps => "--pom-min/--pom-max",
            Opt::PomRefine => "--pom-refine",
            Opt::CeilingShape => "--ceiling-grid/--ceiling-texels",
        }
    }
}

/// Marker of a method's points in the bench plots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
    Diamond,
}

/// How a method is drawn in the plots: a palette index and a marker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PlotStyle {
    pub palette: usize,
    pub marker: Marker,
}

/// What builds a method's part of the renderer.
pub type Build = fn(&BuildContext) -> crate::Result<Box<dyn DrawMethod>>;

/// One row of the table.
pub struct MethodInfo {
    pub id: MethodId,
    /// The one spelling on every command.
    pub name: &'static str,
    pub summary: &'static str,
    pub knob: KnobKind,
    /// The options it reads besides its knob's.
    pub accepts: &'static [Opt],
    /// It casts the tetrahedral ray (so it has the ray cast's instruments and a ceiling
    /// of the same shader).
    pub ray_cast: bool,
    /// Its shell keeps the tetrahedra that cannot hold a hit (prism casts through whole
    /// prisms).
    pub keeps_empty: bool,
    /// `--shading auto` shades its hits in the ray cast (`render::Shading`). True for the
    /// methods with about one fragment a covered pixel (slab, traverse, pom, ceiling: 1.00–
    /// 1.16 on the presets), where that saves the G-buffer, its barrier and the resolve pass:
    /// the median of the rounds' paired ratios to the deferred frame is 0.93–0.99 for the
    /// traversal, 0.86–0.98 for the slab and 0.86–1.02 for pom (`perf frames --shadings
    /// deferred,forward`, 500², two runs, docs/performance.md 2026-12-24). The
    /// others run 3.8–9.8 fragments a pixel: llvmpipe shades every 4×4 block in which some
    /// lane hits, so each of them pays the shading again (1.10–1.33× the deferred frame).
    pub forward: bool,
    /// The nearest-hit early-out is on (`RenderOptions::early_out`): a fragment whose front
    /// point lies behind its pixel's nearest hit so far skips its march. True for the
    /// projected tetrahedra (3.8–9.8 fragments a pixel), where whole 4×4 blocks of a
    /// tetrahedron behind a hit skip: JIT instructions per invocation −4 to −8 % on head,
    /// torus, earth and half-donut, 0 on crater; tetra-gpu −2.1 and −4.0 % on head and torus
    /// (`tools/jit-instructions`, 160², 2026-12-25;
    /// it pays only since END_FRAGMENT returns, docs/lavapipe.md). False for the traversal
    /// (the outer layer's walks start first and its inner layer is not drawn: the test and
    /// the atomic cost +1.7 % on head) and the methods without the nearest-hit image.
    pub early_out: bool,
    /// It draws the scene (the ceiling draws a synthetic layer: a cost, with no error to
    /// measure against the references; the bench's `all` leaves it out).
    pub renders_scene: bool,
    /// None: not drawn by the renderer core (the plain mesh has a renderer of its own).
    pub build: Option<Build>,
    /// Whether it can draw a scene, and why not (what its build would refuse): the bench
    /// and `perf frames` skip such a pair with that note instead of failing the sweep.
    pub applies: fn(&crate::scene::Scene) -> Result<(), String>,
    pub plot: PlotStyle,
}

/// Every scene (with displacement).
fn any_scene(_: &crate::scene::Scene) -> Result<(), String> {
    Ok(())
}

/// The methods. The order is the order of the tables and of `--modes all`.
pub const METHODS: &[MethodInfo] = &[
    MethodInfo {
        id: MethodId::Tetra,
        name: "tetra",
        summary: "projected tetrahedra decomposed on the CPU every frame (the paper's §4)",
        knob: KnobKind::Samples,
        accepts: &[
            Opt::Samples,
            Opt::Handover,
            Opt::Wireframe,
            Opt::KeepEmpty,
            Opt::Upload,
            Opt::Reuse,
            Opt::Order,
            Opt::FrustumCull,
            Opt::HeightClip,
            Opt::Heatmap,
        ],
        ray_cast: true,
        keeps_empty: false,
        forward: false,
        early_out: true,
        renders_scene: true,
        build: Some(tetra::build),
        applies: any_scene,
        plot: PlotStyle {
            palette: 0,
            marker: Marker::Circle,
        },
    },
    MethodInfo {
        id: MethodId::TetraGpu,
        name: "tetra-gpu",
        summary: "projected tetrahedra decomposed in a compute shader, drawn indirectly",
        knob: KnobKind::Samples,
        accepts: &[
            Opt::Samples,
            Opt::Handover,
            Opt::Wireframe,
            Opt::KeepEmpty,
            Opt::HeightClip,
            Opt::Heatmap,
        ],
        ray_cast: true,
        keeps_empty: false,
        forward: false,
        early_out: true,
        renders_scene: true,
        build: Some(tetra_gpu::build),
        applies: any_scene,
        plot: PlotStyle {
            palette: 4,
            marker: Marker::Circle,
        },
    },
    MethodInfo {
        id: MethodId::Traverse,
        name: "traverse",
        summary: "the shell's tetrahedra walked per pixel from its boundary faces",
        knob: KnobKind::Samples,
        accepts: &[
            Opt::Samples,
            Opt::Handover,
            Opt::Wireframe,
            Opt::KeepEmpty,
            Opt::HeightClip,
            Opt::Heatmap,
            Opt::InnerLayer,
        ],
        ray_cast: true,
        keeps_empty: false,
        forward: true,
        early_out: false,
        renders_scene: true,
        build: Some(traverse::build),
        applies: traverse::applies,
        plot: PlotStyle {
            palette: 5,
            marker: Marker::Diamond,
        },
    },
    MethodInfo {
        id: MethodId::Slab,
        name: "slab",
        summary: "a flat base's shell as one affine cell: one segment per pixel, no walk",
        knob: KnobKind::Samples,
        accepts: &[Opt::Samples, Opt::Wireframe, Opt::HeightClip, Opt::Heatmap],
        ray_cast: true,
        keeps_empty: false,
        forward: true,
        early_out: false,
        renders_scene: true,
        build: Some(slab::build),
        applies: slab::applies,
        plot: PlotStyle {
            palette: 9,
            marker: Marker::Circle,
        },
    },
    MethodInfo {
        id: MethodId::Tess,
        name: "tess",
        summary: "hardware tessellation of the base mesh, displaced along the normals",
        knob: KnobKind::PxPerEdge,
        accepts: &[Opt::PxPerEdge, Opt::Wireframe],
        ray_cast: false,
        keeps_empty: false,
        forward: false,
        early_out: false,
        renders_scene: true,
        build: Some(tess::build),
        applies: any_scene,
        plot: PlotStyle {
            palette: 1,
            marker: Marker::Triangle,
        },
    },
    MethodInfo {
        id: MethodId::Pom,
        name: "pom",
        summary: "parallax occlusion mapping on the shell's top (no silhouettes)",
        knob: KnobKind::PomSteps,
        accepts: &[Opt::PomSteps, Opt::PomRefine, Opt::Wireframe, Opt::Heatmap],
        ray_cast: false,
        keeps_empty: false,
        forward: true,
        early_out: false,
        renders_scene: true,
        build: Some(pom::build),
        applies: any_scene,
        plot: PlotStyle {
            palette: 2,
            marker: Marker::Square,
        },
    },
    MethodInfo {
        id: MethodId::Prism,
        name: "prism",
        summary: "the paper's §3: each prism's eight boundary faces, flat faces assumed",
        knob: KnobKind::Samples,
        accepts: &[Opt::Samples, Opt::Handover, Opt::Wireframe],
        ray_cast: false,
        keeps_empty: true,
        forward: false,
        early_out: false,
        renders_scene: true,
        build: Some(prism::build),
        applies: any_scene,
        plot: PlotStyle {
            palette: 3,
            marker: Marker::Cross,
        },
    },
    MethodInfo {
        id: MethodId::Ceiling,
        name: "ceiling",
        summary: "ceiling: one full-screen layer of the same ray cast, one fragment a pixel",
        knob: KnobKind::Samples,
        accepts: &[
            Opt::Samples,
            Opt::Handover,
            Opt::Wireframe,
            Opt::KeepEmpty,
            Opt::Heatmap,
            Opt::CeilingShape,
        ],
        ray_cast: true,
        keeps_empty: false,
        forward: true,
        early_out: false,
        renders_scene: false,
        build: Some(ceiling::build),
        applies: any_scene,
        plot: PlotStyle {
            palette: 6,
            marker: Marker::Diamond,
        },
    },
    MethodInfo {
        id: MethodId::TetFaces,
        name: "tet-faces",
        summary: "every tetrahedron's faces, clipped per fragment; no per-frame work",
        knob: KnobKind::Samples,
        accepts: &[
            Opt::Samples,
            Opt::Handover,
            Opt::Wireframe,
            Opt::KeepEmpty,
            Opt::Heatmap,
        ],
        ray_cast: true,
        keeps_empty: false,
        forward: false,
        early_out: false,
        renders_scene: true,
        build: Some(tet_faces::build),
        applies: any_scene,
        plot: PlotStyle {
            palette: 8,
            marker: Marker::Triangle,
        },
    },
    MethodInfo {
        id: MethodId::Mesh,
        name: "mesh",
        summary: "the plain base mesh, Phong lit (no displacement)",
        knob: KnobKind::None,
        accepts: &[],
        ray_cast: false,
        keeps_empty: false,
        forward: false,
        early_out: false,
        renders_scene: true,
        build: None,
        applies: any_scene,
        plot: PlotStyle {
            palette: 7,
            marker: Marker::Square,
        },
    },
];

impl MethodId {
    /// Its row of [`METHODS`].
    pub fn info(self) -> &'static MethodInfo {
        METHODS
            .iter()
            .find(|m| m.id == self)
            .expect("every method has a row")
    }

    pub fn name(self) -> &'static str {
        self.info().name
    }

    /// The method spelled `name` on the command line.
    pub fn parse(name: &str) -> Result<Self, String> {
        METHODS
            .iter()
            .find(|m| m.name == name)
            .map(|m| m.id)
            .ok_or_else(|| {
                let names: Vec<&str> = METHODS.iter().map(|m| m.name).collect();
                format!("unknown method {name:?}: one of {}", names.join(", "))
            })
    }

    /// Every method's name, in table order.
    pub fn names() -> Vec<&'static str> {
        METHODS.iter().map(|m| m.name).collect()
    }
}

impl MethodInfo {
    /// Whether it reads `opt` (its knob's options included).
    pub fn accepts(&self, opt: Opt) -> bool {
        self.accepts.contains(&opt)
    }

    /// The first of `given` (options the user set) that this method ignores, as the message
    /// a command exits 2 with: both flags named.
    pub fn check(&self, given: &[Opt]) -> Result<(), String> {
        match given.iter().find(|o| !self.accepts(**o)) {
            None => Ok(()),
            Some(o) => Err(format!(
                "{} has no effect with --mode {}: it is read only by {}",
                o.flag(),
                self.name,
                readers(*o)
            )),
        }
    }
}

/// The methods that read `opt`, in words.
fn readers(opt: Opt) -> String {
    let names: Vec<&str> = METHODS
        .iter()
        .filter(|m| m.accepts(opt))
        .map(|m| m.name)
        .collect();
    if names.is_empty() {
        "no method".into()
    } else {
        names.join(", ")
    }
}

impl std::fmt::Display for MethodId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl serde::Serialize for MethodId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table is well formed: ids and names unique, every name parses back to its row,
    /// and only the plain mesh lacks a build (it has a renderer of its own).
    #[test]
    fn one_row_per_method() {
        for (k, a) in METHODS.iter().enumerate() {
            for b in &METHODS[k + 1..] {
                assert!(a.id != b.id && a.name != b.name, "{} twice", a.name);
            }
            assert_eq!(MethodId::parse(a.name), Ok(a.id));
            assert_eq!(a.id.info().name, a.name);
            assert_eq!(a.build.is_none(), a.id == MethodId::Mesh, "{}", a.name);
        }
        assert!(MethodId::parse("cpu").is_err());
    }

    /// An option a method ignores is refused with both flags named; one it reads passes.
    #[test]
    fn ignored_options_name_both_flags() {
        let pom = MethodId::Pom.info();
        let e = pom.check(&[Opt::PomSteps, Opt::Upload]).unwrap_err();
        assert!(e.contains("--upload") && e.contains("--mode pom"), "{e}");
        assert!(e.contains("tetra"), "says who reads it: {e}");
        assert!(pom.check(&[Opt::PomSteps, Opt::PomRefine]).is_ok());
        assert!(MethodId::Traverse.info().check(&[Opt::Upload]).is_err());
        assert!(MethodId::Tetra
            .info()
            .check(&[Opt::Upload, Opt::Reuse])
            .is_ok());
    }
}
