//! Graphics pipelines for dynamic rendering, and a cache of their specialisations.

use std::collections::HashMap;
use std::hash::Hash;
use std::sync::Arc;

use ash::vk;

use crate::gpu::owned::Owned;
use crate::gpu::target::{COLOR_FORMAT, DEPTH_FORMAT};
use crate::gpu::{Device, GpuError};
use crate::layout::VertexLayout;

/// How a pipeline is built; defaults suit an opaque, depth-tested triangle list.
pub struct PipelineDesc<'a> {
    pub name: &'a str,
    pub vertex_spirv: &'a [u8],
    pub fragment_spirv: &'a [u8],
    pub vertex_bindings: Vec<vk::VertexInputBindingDescription>,
    pub vertex_attributes: Vec<vk::VertexInputAttributeDescription>,
    pub set_layouts: Vec<vk::DescriptorSetLayout>,
    pub push_constant_bytes: u32,
    pub topology: vk::PrimitiveTopology,
    pub polygon_mode: vk::PolygonMode,
    pub cull_mode: vk::CullModeFlags,
    pub depth_test: bool,
    pub depth_write: bool,
    /// Reverse-Z: nearer is greater, so GREATER by default.
    pub depth_compare: vk::CompareOp,
    /// Specialisation constants of the vertex and fragment stages: (constant id, value).
    pub constants: Vec<(u32, u32)>,
    /// Depth bias (slope, constant) for overlays that must win against coplanar surfaces.
    pub depth_bias: Option<(f32, f32)>,
    /// Formats of the colour attachments (one blend state each).
    pub color_formats: Vec<vk::Format>,
    /// Format of the depth attachment, None for passes without one.
    pub depth_format: Option<vk::Format>,
    /// Execution modes of the fragment shader to remove and to add (SPIR-V numbers, see
    /// `spirv::execution_mode`): the driver-debugging switches.
    pub fragment_modes: (Vec<u32>, Vec<u32>),
    /// Tessellation control and evaluation stages (SPIR-V); the topology is then a list of
    /// 3-vertex patches.
    pub tessellation: Option<(&'a [u8], &'a [u8])>,
}

impl<'a> PipelineDesc<'a> {
    pub fn new(name: &'a str, vertex_spirv: &'a [u8], fragment_spirv: &'a [u8]) -> Self {
        Self {
            name,
            vertex_spirv,
            fragment_spirv,
            vertex_bindings: Vec::new(),
            vertex_attributes: Vec::new(),
            set_layouts: Vec::new(),
            push_constant_bytes: 0,
            topology: vk::PrimitiveTopology::TRIANGLE_LIST,
            polygon_mode: vk::PolygonMode::FILL,
            cull_mode: vk::CullModeFlags::NONE,
            depth_test: true,
            depth_write: true,
            depth_compare: vk::CompareOp::GREATER,
            constants: Vec::new(),
            depth_bias: None,
            color_formats: vec![COLOR_FORMAT],
            depth_format: Some(DEPTH_FORMAT),
            fragment_modes: (Vec::new(), Vec::new()),
            tessellation: None,
        }
    }

    /// Binding 0 reads vertices of type `V` (its attribute table in `layout`).
    pub fn vertices<V: VertexLayout>(mut self) -> Self {
        self.vertex_bindings = vec![V::binding()];
        self.vertex_attributes = V::attributes();
        self
    }
}

/// Owns a pipeline and its layout.
pub struct Pipeline {
    raw: Owned<vk::Pipeline>,
    layout: Owned<vk::PipelineLayout>,
}

impl Pipeline {
    pub fn new(device: &Arc<Device>, desc: &PipelineDesc) -> Result<Self, GpuError> {
        let push = [vk::PushConstantRange {
            stage_flags: vk::ShaderStageFlags::ALL_GRAPHICS,
            offset: 0,
            size: desc.push_constant_bytes,
        }];
        let push: &[vk::PushConstantRange] = if desc.push_constant_bytes > 0 {
            &push
        } else {
            &[]
        };
        let layout = device.create_pipeline_layout(
            &desc.set_layouts,
            push,
            &format!("{} layout", desc.name),
        )?;
        let vs = device.create_shader_module(desc.vertex_spirv, &format!("{} vs", desc.name))?;
        let patched;
        let fragment_spirv = if desc.fragment_modes.0.is_empty() && desc.fragment_modes.1.is_empty()
        {
            desc.fragment_spirv
        } else {
            patched = crate::gpu::spirv::patch_execution_modes(
                desc.fragment_spirv,
                &desc.fragment_modes.0,
                &desc.fragment_modes.1,
            )
            .ok_or_else(|| {
                GpuError::Shader(format!("{}: cannot patch its execution modes", desc.name))
            })?;
            &patched
        };
        let fs = device.create_shader_module(fragment_spirv, &format!("{} fs", desc.name))?;
        let spec_data: Vec<u32> = desc.constants.iter().map(|c| c.1).collect();
        let spec_entries: Vec<vk::SpecializationMapEntry> = desc
            .constants
            .iter()
            .enumerate()
            .map(|(i, c)| vk::SpecializationMapEntry {
                constant_id: c.0,
                offset: i as u32 * 4,
                size: 4,
            })
            .collect();
        let spec = vk::SpecializationInfo::default()
            .map_entries(&spec_entries)
            .data(bytemuck::cast_slice(&spec_data));
        let mut stages = vec![
            // The vertex stage gets the same constants (the projected tetrahedra's reads the
            // smooth mapping's switch); a map entry whose id a module does not declare
            // "does not affect the behavior of the pipeline" (VkSpecializationMapEntry).
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::VERTEX)
                .module(vs.raw())
                .name(c"main")
                .specialization_info(&spec),
            vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::FRAGMENT)
                .module(fs.raw())
                .name(c"main")
                .specialization_info(&spec),
        ];
        let tess_modules = match desc.tessellation {
            Some((tcs, tes)) => Some((
                device.create_shader_module(tcs, &format!("{} tcs", desc.name))?,
                device.create_shader_module(tes, &format!("{} tes", desc.name))?,
            )),
            None => None,
        };
        if let Some((tcs, tes)) = &tess_modules {
            stages.push(
                vk::PipelineShaderStageCreateInfo::default()
                    .stage(vk::ShaderStageFlags::TESSELLATION_CONTROL)
                    .module(tcs.raw())
                    .name(c"main"),
            );
            stages.push(
                vk::PipelineShaderStageCreateInfo::default()
                    .stage(vk::ShaderStageFlags::TESSELLATION_EVALUATION)
                    .module(tes.raw())
                    .name(c"main"),
            );
        }
        let tessellation =
            vk::PipelineTessellationStateCreateInfo::default().patch_control_points(3);
        let vertex_input = vk::PipelineVertexInputStateCreateInfo::default()
            .vertex_binding_descriptions(&desc.vertex_bindings)
            .vertex_attribute_descriptions(&desc.vertex_attributes);
        let input_assembly = vk::PipelineInputAssemblyStateCreateInfo::default().topology(
            if desc.tessellation.is_some() {
                vk::PrimitiveTopology::PATCH_LIST
            } else {
                desc.topology
            },
        );
        let viewport = vk::PipelineViewportStateCreateInfo::default()
            .viewport_count(1)
            .scissor_count(1);
        let mut raster = vk::PipelineRasterizationStateCreateInfo::default()
            .polygon_mode(desc.polygon_mode)
            .cull_mode(desc.cull_mode)
            .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
            .line_width(1.0);
        if let Some((slope, constant)) = desc.depth_bias {
            raster = raster
                .depth_bias_enable(true)
                .depth_bias_slope_factor(slope)
                .depth_bias_constant_factor(constant);
        }
        let multisample = vk::PipelineMultisampleStateCreateInfo::default()
            .rasterization_samples(vk::SampleCountFlags::TYPE_1);
        // Reverse-Z: nearer is greater.
        let depth = vk::PipelineDepthStencilStateCreateInfo::default()
            .depth_test_enable(desc.depth_test)
            .depth_write_enable(desc.depth_write)
            .depth_compare_op(desc.depth_compare);
        let blend_attachment = vec![
            vk::PipelineColorBlendAttachmentState::default()
                .color_write_mask(vk::ColorComponentFlags::RGBA);
            desc.color_formats.len()
        ];
        let blend = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend_attachment);
        let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
        let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
        let mut rendering = vk::PipelineRenderingCreateInfo::default()
            .color_attachment_formats(&desc.color_formats)
            .depth_attachment_format(desc.depth_format.unwrap_or(vk::Format::UNDEFINED));
        let mut info = vk::GraphicsPipelineCreateInfo::default()
            .flags(device.pipeline_capture_flags())
            .stages(&stages)
            .vertex_input_state(&vertex_input)
            .input_assembly_state(&input_assembly)
            .viewport_state(&viewport)
            .rasterization_state(&raster)
            .multisample_state(&multisample)
            .depth_stencil_state(&depth)
            .color_blend_state(&blend)
            .dynamic_state(&dynamic)
            .layout(layout.raw())
            .push_next(&mut rendering);
        if desc.tessellation.is_some() {
            info = info.tessellation_state(&tessellation);
        }
        // The shader modules are dropped (destroyed) after creation returns.
        let raw = device.create_graphics_pipeline(&info, desc.name)?;
        Ok(Self { raw, layout })
    }

    pub fn raw(&self) -> vk::Pipeline {
        self.raw.raw()
    }

    pub fn layout(&self) -> vk::PipelineLayout {
        self.layout.raw()
    }
}

/// Pipelines built on demand per specialisation key and kept: a sweep over a key (N, and
/// whatever later modes add) builds each variant once and nothing else.
pub struct PipelineCache<K> {
    pipelines: HashMap<K, Pipeline>,
}

impl<K> Default for PipelineCache<K> {
    fn default() -> Self {
        Self {
            pipelines: HashMap::new(),
        }
    }
}

impl<K: Eq + Hash + Copy> PipelineCache<K> {
    /// The pipeline for `key`, built with `build` the first time.
    pub fn get_or_build(
        &mut self,
        key: K,
        build: impl FnOnce(K) -> Result<Pipeline, GpuError>,
    ) -> Result<&Pipeline, GpuError> {
        Ok(match self.pipelines.entry(key) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => e.insert(build(key)?),
        })
    }

    /// The pipeline for `key` if it was built.
    pub fn get(&self, key: &K) -> Option<&Pipeline> {
        self.pipelines.get(key)
    }

    pub fn len(&self) -> usize {
        self.pipelines.len()
    }

    pub fn keys(&self) -> impl Iterator<Item = &K> {
        self.pipelines.keys()
    }

    pub fn is_empty(&self) -> bool {
        self.pipelines.is_empty()
    }
}
