//! What the renderer core is built with: the method it draws and the options the methods
//! read (each method's row of `render::method::METHODS` says which).

use crate::gpu::Device;
use crate::render::method::{BaselineSettings, MethodId, UploadMode};

#[derive(Clone, Copy, Debug)]
pub struct RenderOptions {
    /// The draw method (`render::method`).
    pub method: MethodId,
    /// tetra: how the CPU's triangles reach the GPU.
    pub upload: UploadMode,
    pub wireframe: bool,
    /// tetra: emit tetrahedra nearest first, so that the nearest hit of a pixel tends to be
    /// found first and the fragments behind it take the early-out (glsl/include/raycast.glsl).
    pub front_to_back: bool,
    /// Fragments behind the pixel's nearest hit so far skip their march, for the methods
    /// where that pays (`MethodInfo::early_out`: the projected tetrahedra) and where the
    /// device has fragment stores and atomics; false turns it off for every method. Speed
    /// only; the image is the same.
    pub early_out: bool,
    /// tetra: skip clusters of tetrahedra outside the view frustum before projecting and
    /// classifying them (`pt::cull`). Speed only; the image is the same.
    pub frustum_cull: bool,
    /// tetra: keep the last decomposition on the device and draw it again while the view
    /// does not change (`method::retained`): one copy per changed frame, none for an
    /// unchanged one.
    pub reuse: bool,
    /// The baselines' quality knobs (tess, pom).
    pub settings: BaselineSettings,
    /// tetra, tetra-gpu, traverse: clip each segment to its prism's height range before the
    /// march (`shell::prism_height_ranges`, affine mapping); slab: skip the air above the
    /// relief through the cell pyramid first (glsl/slab.frag). Speed only; the samples
    /// taken are the whole march's that can matter, so the image is the same.
    pub height_clip: bool,
    /// Growth of each prism's height range, in height units (0 in use; the tests narrow the
    /// ranges to show that a wrong range changes the image).
    pub height_range_inflate: f32,
    /// Growth of the cluster boxes relative to their diagonal (0 in use; the tests shrink
    /// them to show that a wrong box changes the image).
    pub cluster_inflate: f32,
    /// Under the smooth mapping: map the samples that a prism's own map places beyond its
    /// edges through the neighbour's fitted correction (`shell::handover_fit`,
    /// glsl/include/smooth.glsl `handed_over`). Built into the ray cast only where some edge
    /// of the shell needs it (`Shell::handover`). Default on.
    pub handover: bool,
    /// traverse: when the shell's inner layer is drawn (`InnerLayerDraw`).
    pub inner_layer: InnerLayerDraw,
    /// Where a hit is shaded (`Shading`).
    pub shading: Shading,
    /// ceiling: the layer's triangles and segment (`CeilingShape`).
    pub ceiling: CeilingShape,
}

/// The ceiling probe's layer (`render::method::ceiling`): the full screen as a grid of
/// `grid` × `grid` squares, two triangles each (1: the two triangles of the plain probe), and
/// the segment every pixel marches, `texels` of the map's width long. More triangles price
/// what a method drawn on small faces pays the rasteriser for its partial 4×4 blocks; a
/// longer segment, a method's samples a pixel; the same shader does the same work per pixel
/// either way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CeilingShape {
    pub grid: u32,
    pub texels: f32,
}

impl CeilingShape {
    /// The plain probe: two triangles, a 4-texel segment (a 45° ray through the presets'
    /// tetrahedra).
    pub const PLAIN: CeilingShape = CeilingShape {
        grid: 1,
        texels: 4.0,
    };
    /// The finest grid: at 500² its squares are 4 pixels wide, with 4.8× the plain probe's
    /// fragment-shader invocations (docs/performance.md); 129² vertices stage 1.7 MB a frame.
    pub const MAX_GRID: u32 = 128;
    /// The longest segment: a 4096-texel map's width.
    pub const MAX_TEXELS: f32 = 4096.0;

    /// The shape, or why not.
    pub fn new(grid: u32, texels: f32) -> Result<Self, String> {
        if !(1..=Self::MAX_GRID).contains(&grid) {
            return Err(format!(
                "--ceiling-grid {grid}: the grid has 1 to {} squares a side",
                Self::MAX_GRID
            ));
        }
        if !(texels > 0.0 && texels <= Self::MAX_TEXELS) {
            return Err(format!(
                "--ceiling-texels {texels}: the segment is longer than 0 and at most {} texels",
                Self::MAX_TEXELS
            ));
        }
        Ok(Self { grid, texels })
    }
}

/// Where a hit is shaded: in a resolve pass over the G-buffer, once a pixel, or in the ray
/// cast itself, once a hit (on llvmpipe once for every 4×4 block of a triangle in which some
/// lane hits). The depth test keeps the nearest hit's colour either way, so the image is the
/// same up to the G-buffer's 16-bit normal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Shading {
    /// In the ray cast for the methods with about one fragment a covered pixel
    /// (`MethodInfo::forward`, measured against the heat map's fragments and hits), deferred
    /// for the others and wherever a colour texture is bound.
    Auto,
    /// The G-buffer and the resolve pass, for every method.
    Deferred,
    /// Every hit shaded in the ray cast, no G-buffer and no resolve. Not with a colour
    /// texture, whose screen derivatives would be taken across lanes that ended their march.
    Forward,
}

/// traverse: whether the walks that start on the shell's inner layer are drawn
/// (`shell::inner_layer::InnerLayer`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum InnerLayerDraw {
    /// Left undrawn where none of its walks can win: the eye outside the volume it encloses
    /// and in no tetrahedron (the default; same image, fewer fragments).
    Skip,
    /// Drawn every frame.
    Draw,
    /// Diagnostic: never drawn, even with the eye inside the volume, where the image then
    /// lacks what the inner layer's walks see.
    Never,
}

impl Shading {
    /// As the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Shading::Auto => "auto",
            Shading::Deferred => "deferred",
            Shading::Forward => "forward",
        }
    }

    /// What `forward` (shading in the cast or not) resolved to: the shading a frame ran.
    pub fn resolved(forward: bool) -> Self {
        if forward {
            Shading::Forward
        } else {
            Shading::Deferred
        }
    }
}

impl RenderOptions {
    /// Defaults for `device`, drawing `tetra`: direct drawing from the staging ring where
    /// all memory is device-local and host-visible (lavapipe, integrated GPUs: the copy buys
    /// nothing), a staged copy elsewhere; front-to-back order everywhere (with the
    /// nearest-hit early-out it pays also where early depth rejection is off); the early-out
    /// allowed (each method's row says whether it is on); the smooth
    /// mapping's hand-over everywhere (its fitted correction costs a few multiply-adds per
    /// sample: measured on llvmpipe, 1.06–1.21× the smooth frame without it on the torus
    /// preset).
    pub fn for_device(device: &Device) -> Self {
        Self {
            method: MethodId::DEFAULT,
            upload: if device.info.unified_memory {
                UploadMode::Direct
            } else {
                UploadMode::Staged
            },
            wireframe: false,
            front_to_back: true,
            early_out: true,
            frustum_cull: true,
            reuse: true,
            settings: BaselineSettings::default(),
            cluster_inflate: 0.0,
            height_clip: true,
            height_range_inflate: 0.0,
            handover: true,
            inner_layer: InnerLayerDraw::Skip,
            shading: Shading::Auto,
            ceiling: CeilingShape::PLAIN,
        }
    }

    /// The growth of the prism height ranges that the ray cast clips to, None for no clip
    /// (`Shell::clip_range`).
    pub fn height_clip_inflate(&self) -> Option<f32> {
        self.height_clip.then_some(self.height_range_inflate)
    }

    /// The same options drawing `method`.
    pub fn with_method(self, method: MethodId) -> Self {
        Self { method, ..self }
    }
}
