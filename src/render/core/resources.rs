//! The renderer core's static resources: the gradient texture, the colour texture,
//! the height alone and the cell min–max pyramid (set 1), the prism and hand-over tables of
//! the smooth mapping (set 2), their set layouts and descriptor sets. Built once per shell
//! and shared by every method; a method's own tables (the tetrahedra of the near-plane
//! paths, the traversal's adjacency) are the method's, bound into set 2 by `bind_method`.

use std::sync::Arc;

use ash::vk;

use crate::gpu::descriptors::DescriptorSets;
use crate::gpu::memory::Buffer;
use crate::gpu::owned::Owned;
use crate::gpu::texel_buffer::{TexelBuffer, TEXEL_BYTES};
use crate::gpu::texture::{rgba8_mips, SamplerDesc, Texture};
use crate::gpu::{Device, GpuError};
use crate::layout::{HandoverEdge, PrismData, FRAME_SET, RAYCAST_SET, TEXTURE_SET};
use crate::render::method::MethodBindings;
use crate::scene::cell_pyramid::CellPyramid;
use crate::scene::heightmap::{HeightMap, Wrap};
use crate::shell::handover_fit::PrismHandover;
use crate::shell::{Prism, Shell};
use glam::Vec3;

pub fn wrap_modes(w: Wrap) -> (vk::SamplerAddressMode, vk::SamplerAddressMode) {
    let m = |r: bool| {
        if r {
            vk::SamplerAddressMode::REPEAT
        } else {
            vk::SamplerAddressMode::CLAMP_TO_EDGE
        }
    };
    (m(w.repeats_u()), m(w.repeats_v()))
}

/// The smooth mapping's table entry of one prism (see [`PrismData`]).
pub fn prism_data(p: &Prism, geometric_scale: f32) -> PrismData {
    let v4 = |v: Vec3, w: f32| [v.x, v.y, v.z, w];
    let (uv0, uv1) = (p.uv[0] - p.uv[2], p.uv[1] - p.uv[2]);
    let det = uv0.x * uv1.y - uv0.y * uv1.x;
    let inv = if det != 0.0 {
        [uv1.y / det, -uv1.x / det, -uv0.y / det, uv0.x / det]
    } else {
        [0.0; 4] // degenerate uv: the affine estimate's b falls back to vertex 2
    };
    PrismData {
        p2: v4(p.p[2], geometric_scale),
        e0: v4(p.p[0] - p.p[2], 0.0),
        e1: v4(p.p[1] - p.p[2], 0.0),
        n2: v4(p.n[2], if p.is_flat() { 1.0 } else { 0.0 }),
        f0: v4(p.n[0] - p.n[2], 0.0),
        f1: v4(p.n[1] - p.n[2], 0.0),
        uv: [p.uv[2].x, p.uv[2].y, uv0.x, uv0.y],
        uv_e1: [uv1.x, uv1.y, 0.0, 0.0],
        uv_inv: inv,
    }
}

/// The hand-over table's three records of one prism (see [`HandoverEdge`]).
pub fn handover_edges(h: &PrismHandover) -> [HandoverEdge; 3] {
    h.edges.map(|fit| {
        let Some(fit) = fit else {
            return HandoverEdge::default();
        };
        let v4 = |g: glam::DVec3, w: f64| [g.x as f32, g.y as f32, g.z as f32, w as f32];
        HandoverEdge {
            g0: v4(fit.g[0], fit.seam.x),
            g1: v4(fit.g[1], fit.seam.y),
            g2: v4(fit.g[2], fit.seam_slope.x),
            g3: v4(fit.g[3], fit.seam_slope.y),
        }
    })
}

pub struct CoreResources {
    /// The renderer's own copy of the frame set layout (identically defined, so compatible
    /// with every frame ring's sets): pipelines built later never depend on a ring's life.
    pub frame_layout: Owned<vk::DescriptorSetLayout>,
    pub texture_layout: Owned<vk::DescriptorSetLayout>,
    pub raycast_layout: Owned<vk::DescriptorSetLayout>,
    sets: DescriptorSets,
    _gradients: Texture,
    _height_only: Texture,
    _cell_pyramid: Texture,
    /// Why the exact intersection is not available for this map (its cell grid too large).
    pub exact_unavailable: Option<String>,
    pub color: Texture,
    _prism_table: TexelBuffer,
    _handover_table: TexelBuffer,
    instrument_placeholder: Buffer,
    /// One zero texel, bound at the tables' texel-buffer bindings of a method without them.
    table_placeholder: TexelBuffer,
}

impl CoreResources {
    pub fn new(
        device: &Arc<Device>,
        shell: &Shell,
        heights: &HeightMap,
        color: Option<&image::RgbaImage>,
        height_clip: Option<f32>,
    ) -> Result<Self, GpuError> {
        let (au, av) = wrap_modes(heights.wrap);
        // The paper's combined texture held (dD/du, dD/dv, 0, D) and a mip chain. The march
        // reads D from the R32F texture below, every sampler here reads level 0 (the ray cast
        // must see the map the reference sees) and the normal needs only the gradients: so
        // RG32F, one level, 8 bytes a texel instead of 16 × 4/3 (a 4096² map: 134 MB, not 358).
        let gradients = heights.sobel_gradients();
        let gradient_texture = Texture::new(
            device,
            vk::Format::R32G32_SFLOAT,
            &[(
                heights.width,
                heights.height,
                bytemuck::cast_slice::<[f32; 2], u8>(&gradients),
            )],
            SamplerDesc {
                address_u: au,
                address_v: av,
                trilinear: false,
            },
            "gradients",
        )?;
        drop(gradients);
        // The march reads the height alone: R32F (4 bytes a texel instead of the combined
        // texture's 16) measured 17 % off the ray cast on lavapipe (crater 21.6 → 17.7 ms,
        // earth 60.6 → 50.5, medians of 5 interleaved runs); R16_UNORM was slower (its
        // filtering path), so f32 it is.
        let height_only = Texture::new(
            device,
            vk::Format::R32_SFLOAT,
            &[(
                heights.width,
                heights.height,
                bytemuck::cast_slice(&heights.data),
            )],
            SamplerDesc {
                address_u: au,
                address_v: av,
                trilinear: false,
            },
            "height",
        )?;
        // The exact intersection's skipping structure; read with texelFetch (no filtering).
        // Its CPU copy is dropped once uploaded (the block's end).
        let (cell_pyramid, exact_unavailable) = {
            let (pyramid, exact_unavailable) = match CellPyramid::new(heights) {
                Ok(p) => (p, None),
                // Bound anyway (the binding is statically used): one cell that never skips.
                Err(why) => (
                    CellPyramid {
                        levels: vec![(1, 1, vec![[f32::NEG_INFINITY, f32::INFINITY]])],
                    },
                    Some(why),
                ),
            };
            let levels: Vec<(u32, u32, &[u8])> = pyramid
                .levels
                .iter()
                .map(|(w, h, d)| (*w, *h, bytemuck::cast_slice::<[f32; 2], u8>(d)))
                .collect();
            let cell_pyramid = Texture::new(
                device,
                vk::Format::R32G32_SFLOAT,
                &levels,
                SamplerDesc {
                    address_u: vk::SamplerAddressMode::CLAMP_TO_EDGE,
                    address_v: vk::SamplerAddressMode::CLAMP_TO_EDGE,
                    trilinear: false,
                },
                "cell min-max pyramid",
            )?;
            (cell_pyramid, exact_unavailable)
        };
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
        let mut prisms: Vec<PrismData> = shell
            .prisms
            .iter()
            .map(|p| prism_data(p, shell.geometric_scale))
            .collect();
        // Without a range to clip to the records say "no range" (f0.w = 0).
        for (p, data) in prisms.iter_mut().enumerate() {
            if let Some((dmin, dmax)) = shell.clip_range(p, height_clip) {
                data.e0[3] = dmin;
                data.e1[3] = dmax;
                data.f0[3] = 1.0;
            }
        }
        // A shell from parts has no prisms: one record per tetrahedron's prism index, each
        // with no height range (the ray cast reads the range per tetrahedron).
        let needed = shell
            .tet_id
            .iter()
            .max()
            .map_or(1, |&id| id as usize / 3 + 1);
        if prisms.len() < needed {
            prisms.resize(needed, PrismData::default());
        }
        // Under the affine mapping (no hand-over built) one zero record stands in.
        let mut handover: Vec<HandoverEdge> =
            shell.handover.iter().flat_map(handover_edges).collect();
        if handover.is_empty() {
            handover.push(HandoverEdge::default());
        }
        // Texel buffers (gpu::texel_buffer): the traversal reads its prism at every step.
        let handover_table =
            TexelBuffer::with_data(device, bytemuck::cast_slice(&handover), "hand-over table")?;
        let prism_table =
            TexelBuffer::with_data(device, bytemuck::cast_slice(&prisms), "prism table")?;
        let frame_layout = device.create_descriptor_set_layout(FRAME_SET, "frame set layout")?;
        let texture_layout =
            device.create_descriptor_set_layout(TEXTURE_SET, "texture set layout")?;
        let raycast_layout =
            device.create_descriptor_set_layout(RAYCAST_SET, "ray-cast set layout")?;
        let sets = DescriptorSets::new(
            device,
            &[
                (&texture_layout, TEXTURE_SET),
                (&raycast_layout, RAYCAST_SET),
            ],
            &["tetra texture set", "tetra ray-cast set"],
            "tetra descriptor pool",
        )?;
        sets.write_image(0, 0, gradient_texture.view(), gradient_texture.sampler());
        sets.write_image(0, 1, color.view(), color.sampler());
        sets.write_image(0, 2, height_only.view(), height_only.sampler());
        sets.write_image(0, 3, cell_pyramid.view(), cell_pyramid.sampler());
        sets.write_texel_buffer(1, 2, prism_table.view());
        sets.write_texel_buffer(1, 5, handover_table.view());
        // The instruments' binding is statically used by every specialisation: a small
        // placeholder until an instrument is set (never written: INSTRUMENT 0).
        let instrument_placeholder = Buffer::new(
            device,
            16,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            gpu_allocator::MemoryLocation::GpuOnly,
            "instrument placeholder",
        )?;
        sets.write_buffer(
            1,
            3,
            vk::DescriptorType::STORAGE_BUFFER,
            instrument_placeholder.raw(),
        );
        // The methods' tables (bindings 0 and 4) are bound with the method; the placeholder
        // stands in (never read) for a method without them.
        let table_placeholder =
            TexelBuffer::with_data(device, &[0; TEXEL_BYTES], "table placeholder")?;
        for binding in [0, 4] {
            sets.write_texel_buffer(1, binding, table_placeholder.view());
        }
        Ok(Self {
            frame_layout,
            texture_layout,
            raycast_layout,
            sets,
            _gradients: gradient_texture,
            _height_only: height_only,
            _cell_pyramid: cell_pyramid,
            exact_unavailable,
            color,
            _prism_table: prism_table,
            _handover_table: handover_table,
            instrument_placeholder,
            table_placeholder,
        })
    }

    pub fn texture_set(&self) -> vk::DescriptorSet {
        self.sets.set(0)
    }

    /// Points the ray-cast set's nearest-hit binding at `view` (a storage image in GENERAL).
    pub fn bind_nearest_hit(&self, view: vk::ImageView) {
        self.sets.write_storage_image(1, 1, view);
    }

    /// Points the instruments' binding at `buffer` (the renderer's `InstrumentBuffer`).
    pub fn bind_instrument(&self, buffer: vk::Buffer) {
        self.sets
            .write_buffer(1, 3, vk::DescriptorType::STORAGE_BUFFER, buffer);
    }

    /// Points the method's bindings of the ray-cast set at its tables (the placeholder where
    /// it has none). No frame may be using the set.
    pub fn bind_method(&self, bindings: MethodBindings) {
        let placeholder = self.table_placeholder.view();
        for (binding, view) in [(0, bindings.tetrahedra), (4, bindings.neighbours)] {
            self.sets
                .write_texel_buffer(1, binding, view.unwrap_or(placeholder));
        }
    }

    pub fn bind_instrument_placeholder(&self) {
        self.bind_instrument(self.instrument_placeholder.raw());
    }

    pub fn raycast_set(&self) -> vk::DescriptorSet {
        self.sets.set(1)
    }
}
