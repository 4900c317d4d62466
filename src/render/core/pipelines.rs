//! The G-buffer pipelines, cached by specialisation: what the ray cast is specialised on
//! ([`RaycastVariant`]) and the cache every method's pipelines live in ([`RaycastPipelines`]).

use std::sync::Arc;

use ash::vk;

use crate::gpu::pipeline::{Pipeline, PipelineCache, PipelineDesc};
pub use crate::gpu::switches::DriverSwitches;
use crate::gpu::{Device, GpuError};
use crate::render::core::gbuffer::GBUFFER_FORMAT;

/// What the ray cast is specialised on (specialisation constants of the fragment shaders).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RaycastVariant {
    /// Ray samples N per fragment (N < 2 acts as 2); 0: adaptive.
    pub samples: u32,
    /// Adaptive: the longest step in 1/1024 texels, and the most samples.
    pub max_step_1024: u32,
    pub max_samples: u32,
    /// Regula falsi steps inside the bracket that the samples found (0: one secant step).
    pub secant_steps: u32,
    /// Skip fragments behind the pixel's nearest hit so far (needs fragment atomics).
    pub early_out: bool,
    /// The closed-form intersection per texel cell instead of samples, and the map's address
    /// modes (its texel and cell indices wrap or clamp as the sampler does).
    pub exact: bool,
    pub repeat: (bool, bool),
    /// Bump-mapped normals; off for a constant map, whose gradients are all 0.
    pub bump: bool,
    /// The smooth mapping (each sample through its prism's smooth shell), and its hand-over
    /// to neighbouring prisms.
    pub smooth: bool,
    pub handover: bool,
    /// Heat map or probe specialisation (`instrument`), and the driver switches.
    pub instrument: InstrumentKey,
    pub switches: DriverSwitches,
    /// The hit shaded in the ray cast (the stage's FORWARD_SHADING build, drawing into the
    /// target's colour) instead of written to the G-buffer, and then the shininess as
    /// `gbuffer::shininess_constant` gives it (0 when deferred: the resolve has it).
    pub forward: bool,
    pub shininess_int: u32,
}

/// How the ray cast maps a sample to texture space: the paper's affine map, or the smooth
/// mapping with or without its hand-over to neighbouring prisms.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleMapping {
    Affine,
    Smooth { handover: bool },
}

/// The instruments' specialisation: 0 none, 1 heat map, 2 probe of pixel (x, y).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct InstrumentKey {
    pub kind: u32,
    pub probe: (i32, i32),
}

impl RaycastVariant {
    /// The variant a frame's view asks for.
    pub fn for_view(
        view: &crate::render::FrameView,
        early_out: bool,
        wrap: crate::scene::heightmap::Wrap,
        bump: bool,
        mapping: SampleMapping,
        instrument: InstrumentKey,
        switches: DriverSwitches,
    ) -> Self {
        let (samples, max_step_1024, max_samples) = match view.samples {
            crate::scene::Samples::Fixed(n) => (n.max(1), 0, 0),
            crate::scene::Samples::Exact => (0, 0, 0),
            crate::scene::Samples::Auto => (
                0,
                (view.max_step * 1024.0).round().max(1.0) as u32,
                view.max_samples,
            ),
        };
        Self {
            samples,
            max_step_1024,
            max_samples,
            secant_steps: if view.samples == crate::scene::Samples::Exact {
                0
            } else {
                view.secant_steps
            },
            early_out,
            exact: view.samples == crate::scene::Samples::Exact,
            repeat: (wrap.repeats_u(), wrap.repeats_v()),
            bump,
            smooth: mapping != SampleMapping::Affine,
            handover: mapping == SampleMapping::Smooth { handover: true },
            instrument,
            switches,
            forward: false,
            shininess_int: 0,
        }
    }

    pub fn label(&self) -> String {
        let mapping = match (self.smooth, self.handover) {
            (true, true) => ", smooth mapping with hand-over",
            (true, false) => ", smooth mapping",
            _ => "",
        };
        let instrument = match self.instrument.kind {
            1 => ", heat map".to_string(),
            2 => format!(
                ", probe {},{}",
                self.instrument.probe.0, self.instrument.probe.1
            ),
            _ => String::new(),
        };
        let switches = self.switches.names();
        let switches = if switches.is_empty() {
            String::new()
        } else {
            format!(", {}", switches.join(", "))
        };
        let shading = if self.forward {
            ", forward shading"
        } else {
            ""
        };
        format!(
            "{}{mapping}{instrument}{switches}{shading}",
            self.sampling()
        )
    }

    fn sampling(&self) -> String {
        let secant = match self.secant_steps {
            0 => String::new(),
            k => format!(", {k} secant steps"),
        };
        if self.exact {
            "exact".into()
        } else if self.samples == 0 {
            format!(
                "auto (step {} texels, ≤ {} samples{secant})",
                self.max_step_1024 as f32 / 1024.0,
                self.max_samples
            )
        } else {
            format!("N={}{secant}", self.samples)
        }
    }
}

/// A pipeline of the core's cache, for recording (the cache owns it and defers its
/// destruction past the frames that use it).
#[derive(Clone, Copy, Debug)]
pub struct PipelineRef {
    pub pipeline: vk::Pipeline,
    pub layout: vk::PipelineLayout,
}

impl PipelineRef {
    pub fn of(p: &Pipeline) -> Self {
        Self {
            pipeline: p.raw(),
            layout: p.layout(),
        }
    }
}

/// The G-buffer pipelines of every method, cached by (stage name, specialisation): the
/// layouts (frame, textures, ray-cast set), the specialisation constants, the driver
/// switches and the G-buffer format are the core's; what a stage draws is the method's
/// (`describe`). A sweep over N builds each N once and rebuilds nothing else.
pub struct RaycastPipelines {
    device: Arc<Device>,
    /// Set layouts of the pipeline layouts; the core's resources own them.
    layouts: [vk::DescriptorSetLayout; 3],
    cache: PipelineCache<(&'static str, RaycastVariant)>,
}

impl RaycastPipelines {
    /// The set layouts must outlive this object (the core owns both).
    pub fn new(device: &Arc<Device>, layouts: [vk::DescriptorSetLayout; 3]) -> Self {
        Self {
            device: device.clone(),
            layouts,
            cache: PipelineCache::default(),
        }
    }

    /// The pipeline `stage` of `variant`, built on first use from `describe` (given the
    /// pipeline's debug name: `<stage> <variant>`).
    pub fn get(
        &mut self,
        stage: &'static str,
        variant: RaycastVariant,
        describe: impl for<'a> FnOnce(&'a str) -> PipelineDesc<'a>,
    ) -> Result<PipelineRef, GpuError> {
        let (device, layouts) = (&self.device, self.layouts);
        let p = self.cache.get_or_build((stage, variant), |(stage, v)| {
            let name = format!("{stage} {}", v.label());
            let mut desc = describe(&name);
            desc.set_layouts = layouts.to_vec();
            desc.constants = constants(&v);
            desc.fragment_modes = v.switches.fragment_modes();
            desc.color_formats = vec![GBUFFER_FORMAT];
            if v.forward {
                desc.fragment_spirv = crate::gpu::shaders::forward_twin(desc.fragment_spirv)
                    .ok_or_else(|| {
                        GpuError::Limit(format!(
                            "{name}: its fragment stage writes no hit through \
                             glsl/include/surface.glsl, so it has no forward-shading build: \
                             use --shading deferred"
                        ))
                    })?;
                desc.color_formats = vec![crate::gpu::target::COLOR_FORMAT];
            }
            Pipeline::new(device, &desc)
        })?;
        Ok(PipelineRef::of(p))
    }

    /// Whether some stage was built for `variant` (a method's stages are built together on
    /// its first frame, so one stands for all).
    pub fn has_variant(&self, variant: &RaycastVariant) -> bool {
        self.cache.keys().any(|(_, v)| v == variant)
    }

    /// Pipelines built so far.
    pub fn len(&self) -> usize {
        self.cache.len()
    }

    pub fn is_empty(&self) -> bool {
        self.cache.is_empty()
    }
}

/// The specialisation constants of `variant` (IDs from `layout::spec`).
fn constants(variant: &RaycastVariant) -> Vec<(u32, u32)> {
    use crate::layout::spec::id;
    vec![
        (id::SAMPLES, variant.samples),
        (id::EARLY_OUT, variant.early_out as u32),
        (
            id::MAX_STEP,
            (variant.max_step_1024 as f32 / 1024.0).to_bits(),
        ),
        (id::MAX_SAMPLES, variant.max_samples),
        (id::SECANT_STEPS, variant.secant_steps),
        (id::INTERSECT_EXACT, variant.exact as u32),
        (id::REPEAT_U, variant.repeat.0 as u32),
        (id::REPEAT_V, variant.repeat.1 as u32),
        (id::BUMP, variant.bump as u32),
        (id::MAPPING_SMOOTH, variant.smooth as u32),
        (id::INSTRUMENT, variant.instrument.kind),
        (id::PROBE_X, variant.instrument.probe.0 as u32),
        (id::PROBE_Y, variant.instrument.probe.1 as u32),
        (id::TERMINATE, !variant.switches.no_terminate as u32),
        (id::SMOOTH_HANDOVER, variant.handover as u32),
        (id::SHININESS_INT, variant.shininess_int),
    ]
}
