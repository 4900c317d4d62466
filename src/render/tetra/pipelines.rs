//! The ray-cast pipelines of the tetrahedral renderer, cached by specialisation: the
//! projected-tetrahedra pass and the near-plane pass share one variant key, so a sweep over
//! N builds each N once and rebuilds nothing else.

use std::sync::Arc;

use ash::vk;

use crate::gpu::pipeline::{Pipeline, PipelineCache, PipelineDesc};
pub use crate::gpu::switches::DriverSwitches;
use crate::gpu::{shaders, Device, GpuError};
use crate::layout::{BaseVertex, BaselinePush, NearVertex, PrismVertex, PtVertex};
use crate::render::baseline::Method;
use crate::render::tetra::gbuffer::GBUFFER_FORMAT;

/// What the ray cast is specialised on (specialisation constants of the fragment shaders).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RaycastVariant {
    /// Ray samples N per fragment (N < 2 acts as 2); 0: adaptive.
    pub samples: u32,
    /// Adaptive: the longest step in 1/1024 texels, and the most samples.
    pub max_step_1024: u32,
    pub max_samples: u32,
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
            early_out,
            exact: view.samples == crate::scene::Samples::Exact,
            repeat: (wrap.repeats_u(), wrap.repeats_v()),
            bump,
            smooth: mapping != SampleMapping::Affine,
            handover: mapping == SampleMapping::Smooth { handover: true },
            instrument,
            switches,
        }
    }

    fn label(&self) -> String {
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
        format!("{}{mapping}{instrument}{switches}", self.sampling())
    }

    fn sampling(&self) -> String {
        if self.exact {
            "exact".into()
        } else if self.samples == 0 {
            format!(
                "auto (step {} texels, ≤ {} samples)",
                self.max_step_1024 as f32 / 1024.0,
                self.max_samples
            )
        } else {
            format!("N={}", self.samples)
        }
    }
}

/// Handles of one variant, for recording (the cache owns the pipelines).
#[derive(Clone, Copy, Debug)]
pub struct ActivePipelines {
    pub raycast: (vk::Pipeline, vk::PipelineLayout),
    pub near: (vk::Pipeline, vk::PipelineLayout),
}

pub struct TetraPipelines {
    device: Arc<Device>,
    /// Set layouts of the pipeline layouts: frame, textures, ray-cast set (table, nearest hit).
    frame_layout: vk::DescriptorSetLayout,
    texture_layout: vk::DescriptorSetLayout,
    raycast_layout: vk::DescriptorSetLayout,
    raycast: PipelineCache<RaycastVariant>,
    near: PipelineCache<RaycastVariant>,
    /// The traversal's two pipelines (boundary faces facing the eye; near-plane tetrahedra's
    /// back faces), built only for --mode traverse.
    traverse: PipelineCache<(RaycastVariant, bool)>,
    /// A baseline's pipeline (`render::baseline`), keyed by what its stages read of the
    /// variant (all of it for prism, which shares the ray cast's march).
    baseline: PipelineCache<(Method, RaycastVariant)>,
}

impl TetraPipelines {
    /// The set layouts must outlive this object (the renderer owns both).
    pub fn new(
        device: &Arc<Device>,
        frame_layout: vk::DescriptorSetLayout,
        texture_layout: vk::DescriptorSetLayout,
        raycast_layout: vk::DescriptorSetLayout,
    ) -> Self {
        Self {
            device: device.clone(),
            frame_layout,
            texture_layout,
            raycast_layout,
            raycast: PipelineCache::default(),
            near: PipelineCache::default(),
            traverse: PipelineCache::default(),
            baseline: PipelineCache::default(),
        }
    }

    /// The pipelines of `variant`, built on first use.
    pub fn get(&mut self, variant: RaycastVariant) -> Result<ActivePipelines, GpuError> {
        let constants = constants(&variant);
        let modes = variant.switches.fragment_modes();
        let (device, frame, texture, tet) = (
            &self.device,
            self.frame_layout,
            self.texture_layout,
            self.raycast_layout,
        );
        let raycast = self.raycast.get_or_build(variant, |v| {
            let name = format!("tetra ray cast {}", v.label());
            let mut desc = PipelineDesc::new(&name, shaders::TETRA_VERT, shaders::TETRA_FRAG)
                .vertices::<PtVertex>();
            desc.set_layouts = vec![frame, texture, tet];
            desc.constants = constants.clone();
            desc.fragment_modes = modes.clone();
            desc.color_formats = vec![GBUFFER_FORMAT];
            Pipeline::new(device, &desc)
        })?;
        let raycast = (raycast.raw(), raycast.layout());
        let near = self.near.get_or_build(variant, |v| {
            let name = format!("tetra near-plane {}", v.label());
            let mut desc =
                PipelineDesc::new(&name, shaders::TETRA_NEAR_VERT, shaders::TETRA_NEAR_FRAG)
                    .vertices::<NearVertex>();
            desc.set_layouts = vec![frame, texture, tet];
            desc.constants = constants.clone();
            desc.fragment_modes = modes.clone();
            desc.color_formats = vec![GBUFFER_FORMAT];
            // Only the faces turned away from the eye: each pixel of the tetrahedron is
            // covered by exactly one of them, also with the eye inside (culling the other set
            // leaves holes there, which the closed-sphere test shows).
            desc.cull_mode = vk::CullModeFlags::FRONT;
            Pipeline::new(device, &desc)
        })?;
        Ok(ActivePipelines {
            raycast,
            near: (near.raw(), near.layout()),
        })
    }

    /// The traversal's pipelines of `variant`: (boundary faces, near-plane tetrahedra).
    pub fn get_traverse(
        &mut self,
        variant: RaycastVariant,
    ) -> Result<[(vk::Pipeline, vk::PipelineLayout); 2], GpuError> {
        let constants = constants(&variant);
        let modes = variant.switches.fragment_modes();
        let (device, frame, texture, tet) = (
            &self.device,
            self.frame_layout,
            self.texture_layout,
            self.raycast_layout,
        );
        let mut out = [(vk::Pipeline::null(), vk::PipelineLayout::null()); 2];
        for (k, near) in [false, true].into_iter().enumerate() {
            let p = self.traverse.get_or_build((variant, near), |(v, near)| {
                let name = format!(
                    "tetra traverse {} {}",
                    if near { "near-plane" } else { "boundary" },
                    v.label()
                );
                let mut desc =
                    PipelineDesc::new(&name, shaders::TETRA_NEAR_VERT, shaders::TRAVERSE_FRAG)
                        .vertices::<NearVertex>();
                desc.set_layouts = vec![frame, texture, tet];
                desc.constants = constants.clone();
                desc.fragment_modes = modes.clone();
                desc.color_formats = vec![GBUFFER_FORMAT];
                // Boundary faces turned towards the eye start the walks from outside; the
                // cut tetrahedra's faces turned away (one per pixel of each) from inside.
                desc.cull_mode = if near {
                    vk::CullModeFlags::FRONT
                } else {
                    vk::CullModeFlags::BACK
                };
                Pipeline::new(device, &desc)
            })?;
            out[k] = (p.raw(), p.layout());
        }
        Ok(out)
    }

    /// The pipeline of baseline `method` for `variant`, built on first use.
    pub fn get_baseline(
        &mut self,
        method: Method,
        variant: RaycastVariant,
    ) -> Result<(vk::Pipeline, vk::PipelineLayout), GpuError> {
        // tess and pom read only the bump and termination switches of the variant: the rest
        // is normalised away so that an N sweep does not rebuild them.
        let key = if method == Method::Prism {
            RaycastVariant {
                early_out: false,
                ..variant
            }
        } else {
            RaycastVariant {
                samples: 0,
                max_step_1024: 0,
                max_samples: 0,
                early_out: false,
                exact: false,
                smooth: false,
                handover: false,
                instrument: InstrumentKey::default(),
                ..variant
            }
        };
        let (device, frame, texture, tet) = (
            &self.device,
            self.frame_layout,
            self.texture_layout,
            self.raycast_layout,
        );
        let p = self.baseline.get_or_build((method, key), |(m, v)| {
            let name = format!("{m} {}", v.label());
            let mut desc = match m {
                Method::Tess => {
                    let mut d = PipelineDesc::new(&name, shaders::TESS_VERT, shaders::TESS_FRAG)
                        .vertices::<BaseVertex>();
                    d.tessellation = Some((shaders::TESS_TESC, shaders::TESS_TESE));
                    d
                }
                Method::Pom => PipelineDesc::new(&name, shaders::POM_VERT, shaders::POM_FRAG)
                    .vertices::<BaseVertex>(),
                Method::Prism | Method::Tetra => {
                    PipelineDesc::new(&name, shaders::PRISM_VERT, shaders::PRISM_FRAG)
                        .vertices::<PrismVertex>()
                }
            };
            desc.set_layouts = vec![frame, texture, tet];
            desc.push_constant_bytes = std::mem::size_of::<BaselinePush>() as u32;
            desc.constants = constants(&v);
            desc.fragment_modes = v.switches.fragment_modes();
            desc.color_formats = vec![GBUFFER_FORMAT];
            // Prism faces are wound outward: the ones turned towards the eye are the entries
            // (the paper culls the others). The base mesh and the shell's top are drawn from
            // both sides (a mesh's winding is not reliable; the shaders decide).
            if m == Method::Prism {
                desc.cull_mode = vk::CullModeFlags::BACK;
            }
            Pipeline::new(device, &desc)
        })?;
        Ok((p.raw(), p.layout()))
    }

    /// Variants built so far.
    pub fn variants(&self) -> usize {
        self.raycast.len()
    }
}

/// The fragment stages' specialisation constants of `variant`.
fn constants(variant: &RaycastVariant) -> Vec<(u32, u32)> {
    vec![
        (0, variant.samples),
        (1, variant.early_out as u32),
        (2, (variant.max_step_1024 as f32 / 1024.0).to_bits()),
        (3, variant.max_samples),
        (4, variant.exact as u32),
        (5, variant.repeat.0 as u32),
        (6, variant.repeat.1 as u32),
        (7, variant.bump as u32),
        (9, variant.smooth as u32),
        (10, variant.instrument.kind),
        (11, variant.instrument.probe.0 as u32),
        (12, variant.instrument.probe.1 as u32),
        (13, !variant.switches.no_terminate as u32),
        (14, variant.handover as u32),
    ]
}
