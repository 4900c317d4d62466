//! What the tetrahedral renderer is built with: its options, where the decomposition runs and
//! the drawing paths the benchmarks sweep.

use crate::gpu::Device;
use crate::render::baseline::{BaselineSettings, Method};
use crate::render::tetra::emission::UploadMode;

#[derive(Clone, Copy, Debug)]
pub struct TetraOptions {
    pub upload: UploadMode,
    pub wireframe: bool,
    /// Emit tetrahedra nearest first, so that the nearest hit of a pixel tends to be found
    /// first and the fragments behind it take the early-out (glsl/include/raycast.glsl).
    pub front_to_back: bool,
    /// Fragments behind the pixel's nearest hit so far skip their march (where the device
    /// has fragment stores and atomics). Speed only; the image is the same.
    pub early_out: bool,
    /// Skip clusters of tetrahedra outside the view frustum before projecting and
    /// classifying them (`pt::cull`). Speed only; the image is the same.
    pub frustum_cull: bool,
    /// Keep the last decomposition on the device and draw it again while the view does not
    /// change (`retained`): one copy per changed frame, none for an unchanged one.
    pub reuse: bool,
    /// Where the per-frame decomposition runs (`gpu_decompose` for the GPU).
    pub decompose: Decompose,
    /// The single-pass traversal instead of projected tetrahedra (`traverse`).
    pub traverse: bool,
    /// The paper's method or a baseline drawn in its place (`render::baseline`), and the
    /// baselines' quality knobs.
    pub method: Method,
    pub baseline: BaselineSettings,
    /// Growth of the cluster boxes relative to their diagonal (0 in use; the tests shrink
    /// them to show that a wrong box changes the image).
    pub cluster_inflate: f32,
    /// Under the smooth mapping: map the samples that a prism's own map places beyond its
    /// edges through the neighbour's fitted correction (`shell::handover_fit`,
    /// glsl/include/smooth.glsl `handed_over`). Built into the ray cast only where some edge
    /// of the shell needs it (`Shell::handover`). Default on.
    pub handover: bool,
}

impl TetraOptions {
    /// Defaults for `device`: direct drawing from the staging ring where all memory is
    /// device-local and host-visible (lavapipe, integrated GPUs: the copy buys nothing),
    /// a staged copy elsewhere; front-to-back order everywhere (with the nearest-hit
    /// early-out it pays also where early depth rejection is off); the smooth mapping's
    /// hand-over everywhere (its fitted correction costs a few multiply-adds per sample:
    /// measured on llvmpipe, 1.06–1.21× the smooth frame without it on the torus preset).
    pub fn for_device(device: &Device) -> Self {
        Self {
            upload: if device.info.unified_memory {
                UploadMode::Direct
            } else {
                UploadMode::Staged
            },
            wireframe: false,
            front_to_back: true,
            early_out: false,
            frustum_cull: true,
            reuse: true,
            decompose: Decompose::Cpu,
            traverse: false,
            method: Method::Tetra,
            baseline: BaselineSettings::default(),
            cluster_inflate: 0.0,
            handover: true,
        }
    }
}

/// Where the projected-tetrahedra decomposition runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
pub enum Decompose {
    /// On the CPU every frame (the paper), staged for the GPU.
    Cpu,
    /// In a compute shader from static buffers, drawn indirectly (no per-frame upload).
    Gpu,
}

/// How the shell is drawn: the three paths of `perf frames --decompose` and `bench --paths`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum DrawPath {
    /// Projected tetrahedra decomposed on the CPU (the paper).
    Cpu,
    /// Projected tetrahedra decomposed in a compute shader, drawn indirectly.
    Gpu,
    /// The single-pass traversal from the boundary faces.
    Traverse,
}

impl DrawPath {
    pub fn apply(self, options: &mut TetraOptions) {
        options.decompose = if self == DrawPath::Gpu {
            Decompose::Gpu
        } else {
            Decompose::Cpu
        };
        options.traverse = self == DrawPath::Traverse;
    }
}

impl std::fmt::Display for DrawPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DrawPath::Cpu => "cpu",
            DrawPath::Gpu => "gpu",
            DrawPath::Traverse => "traverse",
        })
    }
}
