//! The tetrahedral renderer (the paper's §4): per frame the CPU decomposes the visible
//! tetrahedra into triangles straight into this frame's mapped staging slot, the GPU copies
//! them (or draws them in place) and the fragment shader casts the ray through the height map.
//!
//! Near plane: a tetrahedron with a vertex in front of the near plane (or behind the eye)
//! cannot be projected. Those few are drawn as their four faces (clipped by the rasteriser)
//! with a per-fragment ray/tetrahedron intersection against a static table of face planes
//! and affine maps (`glsl/tetra_near.frag`), entry clamped to the near plane, so a camera
//! inside or at the shell sees no holes.

use std::sync::Arc;

use ash::vk;
use glam::Vec3;
use gpu_allocator::MemoryLocation;

use crate::gpu::frames::{Frame, FRAMES_IN_FLIGHT};
use crate::gpu::memory::{image_barrier, memory_barrier, Buffer, Image};
use crate::gpu::pipeline::{Pipeline, PipelineDesc};
use crate::gpu::shaders::{self, NearVertex, PtVertex, TetData};
use crate::gpu::target::{begin_attachments, OffscreenTarget};
use crate::gpu::texture::{rgba8_mips, SamplerDesc, Texture};
use crate::gpu::{Device, GpuError};
use crate::pt::{classify::FACES, DecomposeCounts, Decomposer};
use crate::render::frame_loop::FrameLoop;
use crate::render::{FrameView, Renderer};
use crate::scene::heightmap::{HeightMap, Wrap};
use crate::shell::{tetra, Shell};

/// G-buffer format: f32 keeps the view depth and uv exact for export and texturing.
const GBUFFER_FORMAT: vk::Format = vk::Format::R32G32B32A32_SFLOAT;

/// How triangles reach the GPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
pub enum UploadMode {
    /// Copy the host-visible slot into a device-local vertex buffer (what a discrete GPU needs).
    Staged,
    /// Draw from the host-visible slot (what a UMA device allows).
    Direct,
}

#[derive(Clone, Copy, Debug)]
pub struct TetraOptions {
    pub samples: u32,
    pub upload: UploadMode,
    pub wireframe: bool,
    /// Emit tetrahedra nearest first. It pays where early depth rejection survives a
    /// conservative gl_FragDepth (GPUs); lavapipe turns early depth off for any shader that
    /// writes depth, so there the sort (~50 ns per tetrahedron) buys nothing.
    pub front_to_back: bool,
}

impl TetraOptions {
    /// Defaults for `device`: 4 samples, staged upload, front-to-back except on CPU devices.
    pub fn for_device(device: &Device, samples: u32) -> Self {
        Self {
            samples,
            upload: UploadMode::Staged,
            wireframe: false,
            front_to_back: device.info.device_type != "cpu",
        }
    }
}

/// One frame slot's buffers; grown by whole reallocation only when a frame needs more.
#[derive(Default)]
struct Slot {
    staging: Option<Buffer>,
    device: Option<Buffer>,
    near: Option<Buffer>,
}

fn wrap_modes(w: Wrap) -> (vk::SamplerAddressMode, vk::SamplerAddressMode) {
    let m = |r: bool| {
        if r {
            vk::SamplerAddressMode::REPEAT
        } else {
            vk::SamplerAddressMode::CLAMP_TO_EDGE
        }
    };
    (m(w.repeats_u()), m(w.repeats_v()))
}

pub struct TetraRenderer {
    device: Arc<Device>,
    pub shell: Shell,
    decomposer: Decomposer,
    options: TetraOptions,
    pipeline: Pipeline,
    near_pipeline: Pipeline,
    wire_pipeline: Option<Pipeline>,
    _height: Texture,
    _color: Texture,
    texture_layout: vk::DescriptorSetLayout,
    tet_layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    texture_set: vk::DescriptorSet,
    tet_set: vk::DescriptorSet,
    _tet_table: Buffer,
    wire: Option<(Buffer, Buffer, u32)>,
    resolve_pipeline: Pipeline,
    gbuffer: Image,
    gbuffer_sampler: vk::Sampler,
    gbuffer_layout: vk::DescriptorSetLayout,
    gbuffer_set: vk::DescriptorSet,
    slots: Vec<Slot>,
    /// What the last prepared frame decomposed.
    pub counts: DecomposeCounts,
    /// Byte offset of the indices in the last prepared slot.
    index_offset: u64,
}

fn host_buffer(
    device: &Arc<Device>,
    bytes: &[u8],
    usage: vk::BufferUsageFlags,
    name: &str,
) -> Result<Buffer, GpuError> {
    let mut b = Buffer::new(
        device,
        bytes.len().max(16) as u64,
        usage,
        MemoryLocation::CpuToGpu,
        name,
    )?;
    b.mapped_mut().expect("host visible")[..bytes.len()].copy_from_slice(bytes);
    Ok(b)
}

/// The static table for the per-fragment path: face planes and affine maps per tetrahedron.
fn tet_table(shell: &Shell) -> Vec<TetData> {
    let n = shell.base_vertex_count();
    shell
        .tetrahedra
        .iter()
        .map(|t| {
            let p: [Vec3; 4] = t.map(|i| shell.vertices[i as usize].position);
            let mut d = TetData::default();
            for (m, f) in FACES.iter().enumerate() {
                let nrm = (p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]);
                d.planes[m] = nrm.extend(nrm.dot(p[f[0]])).into();
            }
            if let Some(map) = tetra::world_to_texture(&shell.vertices, t) {
                let rows = map.transpose();
                for r in 0..3 {
                    d.tex_rows[r] = rows.col(r).as_vec4().into();
                }
            }
            // World → barycentrics: the inverse of [p0 p1 p2 p3; 1 1 1 1].
            let m = glam::DMat4::from_cols(
                p[0].as_dvec3().extend(1.0),
                p[1].as_dvec3().extend(1.0),
                p[2].as_dvec3().extend(1.0),
                p[3].as_dvec3().extend(1.0),
            );
            if m.determinant().abs() > 1e-30 {
                let rows = m.inverse().transpose();
                for r in 0..3 {
                    d.bary_rows[r] = rows.col(r).as_vec4().into();
                }
            }
            for (k, &i) in t.iter().enumerate() {
                let f = &shell.frames[i as usize % n];
                d.grad_u[k] = f.grad_u.extend(f.sign).into();
                d.grad_v[k] = f.grad_v.extend(0.0).into();
            }
            d
        })
        .collect()
}

impl TetraRenderer {
    pub fn new(
        device: &Arc<Device>,
        frames: &FrameLoop,
        shell: Shell,
        heights: &HeightMap,
        color: Option<&image::RgbaImage>,
        options: TetraOptions,
    ) -> anyhow::Result<Self> {
        let ring = &frames.ring;
        let (au, av) = wrap_modes(heights.wrap);
        let mips = heights.combined_texture_mips();
        // The whole mip chain is uploaded (for renderers that filter it), but this sampler
        // reads the base level, bilinear: the ray cast must see the map the reference sees.
        let levels: Vec<(u32, u32, &[u8])> = mips
            .iter()
            .map(|(w, h, d)| (*w, *h, bytemuck::cast_slice::<[f32; 4], u8>(d)))
            .collect();
        let height = Texture::new(
            device,
            vk::Format::R32G32B32A32_SFLOAT,
            &levels,
            SamplerDesc {
                address_u: au,
                address_v: av,
                trilinear: false,
            },
            "height + gradients",
        )?;
        let fallback = image::RgbaImage::from_pixel(1, 1, image::Rgba([255, 255, 255, 255]));
        let color_levels = rgba8_mips(color.unwrap_or(&fallback));
        let levels: Vec<(u32, u32, &[u8])> = color_levels
            .iter()
            .map(|(w, h, d)| (*w, *h, d.as_slice()))
            .collect();
        let color = Texture::new(
            device,
            vk::Format::R8G8B8A8_SRGB,
            &levels,
            SamplerDesc {
                address_u: au,
                address_v: av,
                trilinear: true,
            },
            "colour texture",
        )?;

        let sampled = |binding| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(binding)
                .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT)
        };
        let texture_bindings = [sampled(0), sampled(1)];
        let tet_bindings = [vk::DescriptorSetLayoutBinding::default()
            .binding(0)
            .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
            .descriptor_count(1)
            .stage_flags(vk::ShaderStageFlags::FRAGMENT)];
        let sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                descriptor_count: 4,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_BUFFER,
                descriptor_count: 1,
            },
        ];
        let table = tet_table(&shell);
        let tet_table = host_buffer(
            device,
            bytemuck::cast_slice(&table),
            vk::BufferUsageFlags::STORAGE_BUFFER,
            "tetrahedron table",
        )?;
        // SAFETY: create infos are valid; the objects are destroyed in Drop.
        let gbuffer_bindings = [sampled(0)];
        let (texture_layout, tet_layout, gbuffer_layout, pool, sets) = unsafe {
            let tl = device.raw.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&texture_bindings),
                None,
            )?;
            let ttl = device.raw.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&tet_bindings),
                None,
            )?;
            let gl = device.raw.create_descriptor_set_layout(
                &vk::DescriptorSetLayoutCreateInfo::default().bindings(&gbuffer_bindings),
                None,
            )?;
            let pool = device.raw.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(3)
                    .pool_sizes(&sizes),
                None,
            )?;
            let sets = device.raw.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(pool)
                    .set_layouts(&[tl, ttl, gl]),
            )?;
            (tl, ttl, gl, pool, sets)
        };
        device.set_name(gbuffer_layout, "tetra g-buffer set layout");
        device.set_name(sets[2], "tetra g-buffer set");
        // The G-buffer: (octahedral normal, view depth, packed uv) per pixel.
        let gbuffer = Image::new(
            device,
            frames.target.extent,
            GBUFFER_FORMAT,
            vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::SAMPLED,
            1,
            "g-buffer",
        )?;
        let sampler_info = vk::SamplerCreateInfo::default()
            .mag_filter(vk::Filter::NEAREST)
            .min_filter(vk::Filter::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .max_lod(0.0);
        // SAFETY: valid create info; destroyed in Drop.
        let gbuffer_sampler = unsafe { device.raw.create_sampler(&sampler_info, None) }?;
        device.set_name(gbuffer_sampler, "g-buffer sampler");
        let g_info = [vk::DescriptorImageInfo {
            sampler: gbuffer_sampler,
            image_view: gbuffer.view,
            image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
        }];
        let g_writes = [vk::WriteDescriptorSet::default()
            .dst_set(sets[2])
            .dst_binding(0)
            .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
            .image_info(&g_info)];
        // SAFETY: the set is new and unused by the GPU.
        unsafe { device.raw.update_descriptor_sets(&g_writes, &[]) };
        device.set_name(texture_layout, "tetra texture set layout");
        device.set_name(tet_layout, "tetra table set layout");
        device.set_name(pool, "tetra descriptor pool");
        device.set_name(sets[0], "tetra texture set");
        device.set_name(sets[1], "tetra table set");
        let images = [
            vk::DescriptorImageInfo {
                sampler: height.sampler,
                image_view: height.image.view,
                image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            },
            vk::DescriptorImageInfo {
                sampler: color.sampler,
                image_view: color.image.view,
                image_layout: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            },
        ];
        let table_info = [vk::DescriptorBufferInfo {
            buffer: tet_table.raw,
            offset: 0,
            range: vk::WHOLE_SIZE,
        }];
        let writes = [
            vk::WriteDescriptorSet::default()
                .dst_set(sets[0])
                .dst_binding(0)
                .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                .image_info(&images[0..1]),
            vk::WriteDescriptorSet::default()
                .dst_set(sets[0])
                .dst_binding(1)
                .descriptor_type(vk::DescriptorType::COMBINED_IMAGE_SAMPLER)
                .image_info(&images[1..2]),
            vk::WriteDescriptorSet::default()
                .dst_set(sets[1])
                .dst_binding(0)
                .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                .buffer_info(&table_info),
        ];
        // SAFETY: the sets are new and unused by the GPU.
        unsafe { device.raw.update_descriptor_sets(&writes, &[]) };

        let samples = options.samples.max(1);
        let mut desc = PipelineDesc::new("tetra", shaders::TETRA_VERT, shaders::TETRA_FRAG);
        desc.vertex_bindings = vec![vk::VertexInputBindingDescription {
            binding: 0,
            stride: std::mem::size_of::<PtVertex>() as u32,
            input_rate: vk::VertexInputRate::VERTEX,
        }];
        let attr = |location, format, offset| vk::VertexInputAttributeDescription {
            location,
            binding: 0,
            format,
            offset: offset as u32,
        };
        use std::mem::offset_of;
        desc.vertex_attributes = vec![
            attr(
                0,
                vk::Format::R32G32B32A32_SFLOAT,
                offset_of!(PtVertex, clip),
            ),
            attr(
                1,
                vk::Format::R32G32B32A32_SFLOAT,
                offset_of!(PtVertex, front_tex),
            ),
            attr(
                2,
                vk::Format::R32G32B32A32_SFLOAT,
                offset_of!(PtVertex, back_tex),
            ),
            attr(
                3,
                vk::Format::R32G32B32_SFLOAT,
                offset_of!(PtVertex, grad_u),
            ),
            attr(
                4,
                vk::Format::R32G32B32_SFLOAT,
                offset_of!(PtVertex, grad_v),
            ),
        ];
        desc.set_layouts = vec![ring.frame_set_layout, texture_layout];
        desc.fragment_constants = vec![(0, samples)];
        desc.color_formats = vec![GBUFFER_FORMAT];
        let pipeline = Pipeline::new(device, &desc)?;

        let mut near = PipelineDesc::new(
            "tetra near-plane",
            shaders::TETRA_NEAR_VERT,
            shaders::TETRA_NEAR_FRAG,
        );
        near.vertex_bindings = vec![vk::VertexInputBindingDescription {
            binding: 0,
            stride: std::mem::size_of::<NearVertex>() as u32,
            input_rate: vk::VertexInputRate::VERTEX,
        }];
        near.vertex_attributes = vec![
            attr(
                0,
                vk::Format::R32G32B32_SFLOAT,
                offset_of!(NearVertex, position),
            ),
            attr(1, vk::Format::R32_UINT, offset_of!(NearVertex, tet)),
        ];
        near.set_layouts = vec![ring.frame_set_layout, texture_layout, tet_layout];
        near.fragment_constants = vec![(0, samples)];
        near.color_formats = vec![GBUFFER_FORMAT];
        // Only the faces turned away from the eye: each pixel of the tetrahedron is covered
        // by exactly one of them, also with the eye inside (culling the other set leaves
        // holes there, which the closed-sphere test shows).
        near.cull_mode = vk::CullModeFlags::FRONT;
        let near_pipeline = Pipeline::new(device, &near)?;

        let mut resolve = PipelineDesc::new(
            "tetra resolve",
            shaders::FULLSCREEN_VERT,
            shaders::RESOLVE_FRAG,
        );
        resolve.set_layouts = vec![ring.frame_set_layout, texture_layout, gbuffer_layout];
        resolve.depth_test = false;
        resolve.depth_write = false;
        resolve.depth_format = None;
        let resolve_pipeline = Pipeline::new(device, &resolve)?;

        let (wire_pipeline, wire) = if options.wireframe {
            let mut w =
                PipelineDesc::new("tetra wireframe", shaders::WIRE_VERT, shaders::WIRE_FRAG);
            w.vertex_bindings = vec![vk::VertexInputBindingDescription {
                binding: 0,
                stride: 12,
                input_rate: vk::VertexInputRate::VERTEX,
            }];
            w.vertex_attributes = vec![attr(0, vk::Format::R32G32B32_SFLOAT, 0)];
            w.set_layouts = vec![ring.frame_set_layout];
            w.topology = vk::PrimitiveTopology::LINE_LIST;
            // Drawn over the resolved image without depth (all edges, as the paper's figures).
            w.depth_test = false;
            w.depth_write = false;
            w.depth_format = None;
            let mut edges: Vec<[u32; 2]> = shell
                .tetrahedra
                .iter()
                .flat_map(|t| {
                    [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
                        .map(|(a, b)| [t[a].min(t[b]), t[a].max(t[b])])
                })
                .collect();
            edges.sort_unstable();
            edges.dedup();
            let positions: Vec<[f32; 3]> =
                shell.vertices.iter().map(|v| v.position.into()).collect();
            let vb = host_buffer(
                device,
                bytemuck::cast_slice(&positions),
                vk::BufferUsageFlags::VERTEX_BUFFER,
                "wireframe vertices",
            )?;
            let ib = host_buffer(
                device,
                bytemuck::cast_slice(&edges),
                vk::BufferUsageFlags::INDEX_BUFFER,
                "wireframe edges",
            )?;
            (
                Some(Pipeline::new(device, &w)?),
                Some((vb, ib, edges.len() as u32 * 2)),
            )
        } else {
            (None, None)
        };

        Ok(Self {
            resolve_pipeline,
            gbuffer,
            gbuffer_sampler,
            gbuffer_layout,
            gbuffer_set: sets[2],
            device: device.clone(),
            shell,
            decomposer: Decomposer::new(options.front_to_back),
            options,
            pipeline,
            near_pipeline,
            wire_pipeline,
            _height: height,
            _color: color,
            texture_layout,
            tet_layout,
            pool,
            texture_set: sets[0],
            tet_set: sets[1],
            _tet_table: tet_table,
            wire,
            slots: (0..FRAMES_IN_FLIGHT).map(|_| Slot::default()).collect(),
            counts: DecomposeCounts::default(),
            index_offset: 0,
        })
    }

    /// Builds the scene's shell (dropping empty tetrahedra unless `keep_empty`) and the
    /// renderer for it. None when the scene has no displacement.
    pub fn for_scene(
        device: &Arc<Device>,
        frames: &FrameLoop,
        scene: &crate::scene::Scene,
        options: TetraOptions,
        keep_empty: bool,
    ) -> anyhow::Result<Option<Self>> {
        let Some(heights) = &scene.heights else {
            return Ok(None);
        };
        let tol = FrameView::from_scene(scene).entry_tolerance;
        let shell =
            Shell::for_scene(scene, (!keep_empty).then_some(tol)).expect("has displacement");
        Ok(Some(Self::new(
            device,
            frames,
            shell,
            heights,
            scene.texture.as_ref(),
            options,
        )?))
    }

    /// Makes sure `buffer` holds at least `bytes`, replacing it (never mid-frame: the slot's
    /// previous frame has retired when `prepare` runs) with 50 % headroom.
    fn ensure(
        device: &Arc<Device>,
        buffer: &mut Option<Buffer>,
        bytes: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
        name: impl FnOnce() -> String,
    ) -> Result<(), GpuError> {
        if buffer.as_ref().is_some_and(|b| b.size >= bytes) {
            return Ok(());
        }
        let size = (bytes + bytes / 2).max(64 * 1024);
        *buffer = Some(Buffer::new(device, size, usage, location, &name())?);
        Ok(())
    }

    /// Bytes staged per frame for the last decomposition.
    pub fn staged_bytes(&self) -> usize {
        self.counts.vertices() * std::mem::size_of::<PtVertex>()
            + self.counts.indices() * 4
            + self.counts.near_vertices() * std::mem::size_of::<NearVertex>()
    }
}

impl Renderer for TetraRenderer {
    fn name(&self) -> &'static str {
        "tetra"
    }

    fn prepare(&mut self, frame: &mut Frame, view: &FrameView) -> anyhow::Result<()> {
        frame.cpu().begin("decompose");
        let counts = self.decomposer.classify(
            &self.shell,
            view.view_proj(),
            view.camera.near,
            view.camera.far,
        );
        // One slot holds the vertices, then the indices (u32, so 4-byte aligned after them).
        let vertex_bytes = (counts.vertices() * std::mem::size_of::<PtVertex>()) as u64;
        let bytes = vertex_bytes + (counts.indices() * 4) as u64;
        self.index_offset = vertex_bytes;
        let near_bytes = (counts.near_vertices() * std::mem::size_of::<NearVertex>()) as u64;
        let i = frame.slot_index();
        let slot = &mut self.slots[i];
        let staged = self.options.upload == UploadMode::Staged;
        let mut usage = vk::BufferUsageFlags::TRANSFER_SRC;
        if !staged {
            usage |= vk::BufferUsageFlags::VERTEX_BUFFER | vk::BufferUsageFlags::INDEX_BUFFER;
        }
        Self::ensure(
            &self.device,
            &mut slot.staging,
            bytes,
            usage,
            MemoryLocation::CpuToGpu,
            || format!("pt staging slot {i}"),
        )?;
        if staged {
            Self::ensure(
                &self.device,
                &mut slot.device,
                bytes,
                vk::BufferUsageFlags::TRANSFER_DST
                    | vk::BufferUsageFlags::VERTEX_BUFFER
                    | vk::BufferUsageFlags::INDEX_BUFFER,
                MemoryLocation::GpuOnly,
                || format!("pt vertices slot {i}"),
            )?;
        }
        Self::ensure(
            &self.device,
            &mut slot.near,
            near_bytes,
            vk::BufferUsageFlags::VERTEX_BUFFER,
            MemoryLocation::CpuToGpu,
            || format!("near faces slot {i}"),
        )?;
        {
            let staging = slot
                .staging
                .as_mut()
                .unwrap()
                .mapped_mut()
                .expect("staging is host visible");
            let (vertex_part, index_part) =
                staging[..bytes as usize].split_at_mut(vertex_bytes as usize);
            let out: &mut [PtVertex] = bytemuck::cast_slice_mut(vertex_part);
            let indices: &mut [u32] = bytemuck::cast_slice_mut(index_part);
            let near_buf = slot
                .near
                .as_mut()
                .unwrap()
                .mapped_mut()
                .expect("host visible");
            let near_out: &mut [NearVertex] =
                bytemuck::cast_slice_mut(&mut near_buf[..near_bytes as usize]);
            self.decomposer.emit(&self.shell, out, indices, near_out);
        }
        frame.cpu().end();
        self.counts = counts;
        if staged && bytes > 0 {
            frame.gpu_begin("upload");
            let region = [vk::BufferCopy {
                src_offset: 0,
                dst_offset: 0,
                size: bytes,
            }];
            // SAFETY: both buffers are at least `bytes` long; the slot's previous draw from
            // the device buffer retired before this frame began.
            unsafe {
                self.device.raw.cmd_copy_buffer(
                    frame.cmd(),
                    slot.staging.as_ref().unwrap().raw,
                    slot.device.as_ref().unwrap().raw,
                    &region,
                )
            };
            memory_barrier(
                &self.device,
                frame.cmd(),
                (
                    vk::PipelineStageFlags2::COPY,
                    vk::AccessFlags2::TRANSFER_WRITE,
                ),
                (
                    vk::PipelineStageFlags2::VERTEX_ATTRIBUTE_INPUT
                        | vk::PipelineStageFlags2::INDEX_INPUT,
                    vk::AccessFlags2::VERTEX_ATTRIBUTE_READ | vk::AccessFlags2::INDEX_READ,
                ),
            );
            frame.gpu_end();
        }
        Ok(())
    }

    fn record(&mut self, frame: &mut Frame, target: &OffscreenTarget, _view: &FrameView) {
        let cmd = frame.cmd();
        let d = &self.device.raw;
        let slot = &self.slots[frame.slot_index()];
        let gb = &self.gbuffer;
        begin_attachments(
            &self.device,
            cmd,
            target.extent,
            &[(gb, [0.0; 4])],
            Some(&target.depth),
        );
        frame.pass_begin("draw");
        // SAFETY: inside the G-buffer pass; every bound object lives until this frame
        // retires (the renderer outlives the frame loop; slots are only replaced after
        // their frame retired).
        unsafe {
            if self.counts.triangles > 0 {
                let vb = if self.options.upload == UploadMode::Staged {
                    slot.device.as_ref()
                } else {
                    slot.staging.as_ref()
                };
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.pipeline.raw);
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    self.pipeline.layout,
                    0,
                    &[frame.frame_set(), self.texture_set],
                    &[],
                );
                let vb = vb.unwrap().raw;
                d.cmd_bind_vertex_buffers(cmd, 0, &[vb], &[0]);
                d.cmd_bind_index_buffer(cmd, vb, self.index_offset, vk::IndexType::UINT32);
                d.cmd_draw_indexed(cmd, self.counts.indices() as u32, 1, 0, 0, 0);
            }
            if self.counts.near > 0 {
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.near_pipeline.raw);
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    self.near_pipeline.layout,
                    0,
                    &[frame.frame_set(), self.texture_set, self.tet_set],
                    &[],
                );
                d.cmd_bind_vertex_buffers(cmd, 0, &[slot.near.as_ref().unwrap().raw], &[0]);
                d.cmd_draw(cmd, self.counts.near_vertices() as u32, 1, 0, 0);
            }
        }
        frame.pass_end();
        target.end_rendering(cmd);
        image_barrier(
            &self.device,
            cmd,
            gb.raw,
            gb.full_range(),
            (
                vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            ),
            (
                vk::PipelineStageFlags2::FRAGMENT_SHADER,
                vk::AccessFlags2::SHADER_SAMPLED_READ,
                vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
            ),
        );
        target.begin_color_only(cmd);
        frame.pass_begin("resolve");
        // SAFETY: inside the resolve pass; the G-buffer is in SHADER_READ_ONLY_OPTIMAL.
        unsafe {
            d.cmd_bind_pipeline(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.resolve_pipeline.raw,
            );
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.resolve_pipeline.layout,
                0,
                &[frame.frame_set(), self.texture_set, self.gbuffer_set],
                &[],
            );
            d.cmd_draw(cmd, 3, 1, 0, 0);
        }
        frame.pass_end();
        if let (Some(p), Some((vb, ib, n))) = (&self.wire_pipeline, &self.wire) {
            frame.gpu_begin("wireframe");
            // SAFETY: as above; static buffers.
            unsafe {
                d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p.raw);
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::GRAPHICS,
                    p.layout,
                    0,
                    &[frame.frame_set()],
                    &[],
                );
                d.cmd_bind_vertex_buffers(cmd, 0, &[vb.raw], &[0]);
                d.cmd_bind_index_buffer(cmd, ib.raw, 0, vk::IndexType::UINT32);
                d.cmd_draw_indexed(cmd, *n, 1, 0, 0, 0);
            }
            frame.gpu_end();
        }
        target.end_rendering(cmd);
    }
}

impl Drop for TetraRenderer {
    fn drop(&mut self) {
        // SAFETY: the frame loop finished (all frames retired) before renderers drop.
        unsafe {
            self.device.raw.destroy_descriptor_pool(self.pool, None);
            self.device
                .raw
                .destroy_descriptor_set_layout(self.texture_layout, None);
            self.device
                .raw
                .destroy_descriptor_set_layout(self.tet_layout, None);
            self.device
                .raw
                .destroy_descriptor_set_layout(self.gbuffer_layout, None);
            self.device.raw.destroy_sampler(self.gbuffer_sampler, None);
        }
    }
}
