//! Host ↔ GPU data layouts, in one place: every struct the CPU writes for a shader is a
//! `#[repr(C)]` mirror of its GLSL declaration (`glsl/include/*.glsl` or a vertex shader's
//! inputs), with compile-time size/offset assertions here and a test (`gpu::spirv`) that reads
//! the SPIR-V decorations (Offset, Location, DescriptorSet, Binding) and compares them with
//! the tables below. Nothing here depends on the GPU layer, so the CPU-side producers
//! (`pt/`, `shell/`) can use it without depending on Vulkan objects.

use std::mem::{offset_of, size_of};

use ash::vk;
use bytemuck::{Pod, Zeroable};

mod baseline;
pub mod spec;
pub use baseline::{
    BaseVertex, BaselinePush, PrismVertex, SlabPush, BASELINE_PUSH_MEMBERS, SLAB_PUSH_MEMBERS,
};

/// Mirror of `FrameUniforms` in `glsl/include/frame.glsl` (std140: every member is a vec4 or
/// mat4, so the `repr(C)` layout equals std140 without padding fields).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct FrameUniforms {
    pub view: [[f32; 4]; 4],
    pub proj: [[f32; 4]; 4],
    pub view_proj: [[f32; 4]; 4],
    pub eye: [f32; 4],
    pub light_dir: [f32; 4],
    pub light_color: [f32; 4],
    pub material: [f32; 4],
    pub albedo: [f32; 4],
    pub depth_params: [f32; 4],
    pub displacement: [f32; 4],
    pub texture_uv: [f32; 4],
    /// The view ray's world direction at framebuffer position (0, 0), and its change per
    /// framebuffer unit in x and y (scaled so that eye + z·d lies at view depth z).
    pub ray_origin: [f32; 4],
    pub ray_dx: [f32; 4],
    pub ray_dy: [f32; 4],
}

const _: () = assert!(size_of::<FrameUniforms>() == 3 * 64 + 11 * 16);
const _: () = assert!(offset_of!(FrameUniforms, eye) == 192);
const _: () = assert!(offset_of!(FrameUniforms, texture_uv) == 192 + 7 * 16);
const _: () = assert!(offset_of!(FrameUniforms, ray_dy) == 192 + 10 * 16);

/// (member, byte offset) of [`FrameUniforms`], compared with the SPIR-V's Offset decorations.
pub const FRAME_UNIFORMS_MEMBERS: &[(&str, usize)] = &[
    ("view", offset_of!(FrameUniforms, view)),
    ("proj", offset_of!(FrameUniforms, proj)),
    ("view_proj", offset_of!(FrameUniforms, view_proj)),
    ("eye", offset_of!(FrameUniforms, eye)),
    ("light_dir", offset_of!(FrameUniforms, light_dir)),
    ("light_color", offset_of!(FrameUniforms, light_color)),
    ("material", offset_of!(FrameUniforms, material)),
    ("albedo", offset_of!(FrameUniforms, albedo)),
    ("depth_params", offset_of!(FrameUniforms, depth_params)),
    ("displacement", offset_of!(FrameUniforms, displacement)),
    ("texture_uv", offset_of!(FrameUniforms, texture_uv)),
    ("ray_origin", offset_of!(FrameUniforms, ray_origin)),
    ("ray_dx", offset_of!(FrameUniforms, ray_dx)),
    ("ray_dy", offset_of!(FrameUniforms, ray_dy)),
];

/// One vertex attribute as the pipeline declares it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Attribute {
    pub location: u32,
    pub format: vk::Format,
    pub offset: u32,
}

pub(crate) const fn attr(location: u32, format: vk::Format, offset: usize) -> Attribute {
    Attribute {
        location,
        format,
        offset: offset as u32,
    }
}

/// A vertex stream: its stride and attributes (binding 0, per vertex).
pub trait VertexLayout: Pod {
    const ATTRIBUTES: &'static [Attribute];
    fn binding() -> vk::VertexInputBindingDescription {
        vk::VertexInputBindingDescription {
            binding: 0,
            stride: size_of::<Self>() as u32,
            input_rate: vk::VertexInputRate::VERTEX,
        }
    }
    fn attributes() -> Vec<vk::VertexInputAttributeDescription> {
        Self::ATTRIBUTES
            .iter()
            .map(|a| vk::VertexInputAttributeDescription {
                location: a.location,
                binding: 0,
                format: a.format,
                offset: a.offset,
            })
            .collect()
    }
}

/// Components and scalar kind a vertex format feeds to the shader (for the layout test).
pub fn format_shape(format: vk::Format) -> Option<(u32, ScalarKind)> {
    Some(match format {
        vk::Format::R32_SFLOAT => (1, ScalarKind::Float),
        vk::Format::R32G32_SFLOAT => (2, ScalarKind::Float),
        vk::Format::R32G32B32_SFLOAT => (3, ScalarKind::Float),
        vk::Format::R32G32B32A32_SFLOAT => (4, ScalarKind::Float),
        vk::Format::R32_UINT => (1, ScalarKind::Uint),
        _ => return None,
    })
}

/// Bytes a vertex format reads.
pub fn format_bytes(format: vk::Format) -> Option<u32> {
    format_shape(format).map(|(n, _)| 4 * n)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScalarKind {
    Float,
    Uint,
    Int,
}

/// Vertex of the plain base mesh (`glsl/mesh.vert`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MeshVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
}

const _: () = assert!(size_of::<MeshVertex>() == 32);

impl VertexLayout for MeshVertex {
    const ATTRIBUTES: &'static [Attribute] = &[
        attr(
            0,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(MeshVertex, position),
        ),
        attr(
            1,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(MeshVertex, normal),
        ),
    ];
}

/// One vertex of a projected-tetrahedron triangle (`glsl/tetra.vert`). Thin vertices have
/// front = back; the thick vertex carries both points on its screen ray.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct PtVertex {
    /// Clip position of the front point (w = its view depth).
    pub clip: [f32; 4],
    /// Texture coordinates (u, v, h) of the front point.
    pub front_tex: [f32; 3],
    /// View depth of the back point.
    pub back_w: f32,
    pub back_tex: [f32; 3],
    /// Orientation of N relative to ∇u × ∇v (±1).
    pub sign: f32,
    /// Surface gradients of u and v at the front point. The frame is affine in the
    /// tetrahedron, so with the back point's ([`PtVertex::grad_u_back`]) the ray cast has it
    /// at the hit: mix(front, back, t), as the exact reference and the traversal shade.
    pub grad_u: [f32; 3],
    pub grad_v: [f32; 3],
    /// The tetrahedron's constant height D where the map is flat over its footprint (the
    /// ray cast then intersects the plane h = D analytically), −1 elsewhere.
    pub flat: f32,
    /// The tetrahedron's id (`Shell::tet_id`: 3 × prism + its place in the split), for the
    /// smooth mapping ([`PrismData`] of prism id / 3) and the probe.
    pub tetrahedron: u32,
    /// Surface gradients of u and v at the back point (the front point's where they are one).
    pub grad_u_back: [f32; 3],
    pub grad_v_back: [f32; 3],
}

const _: () = assert!(size_of::<PtVertex>() == 104);

impl VertexLayout for PtVertex {
    // front_tex + back_w and back_tex + sign each travel as one vec4.
    const ATTRIBUTES: &'static [Attribute] = &[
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
        attr(5, vk::Format::R32_SFLOAT, offset_of!(PtVertex, flat)),
        attr(6, vk::Format::R32_UINT, offset_of!(PtVertex, tetrahedron)),
        attr(
            7,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(PtVertex, grad_u_back),
        ),
        attr(
            8,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(PtVertex, grad_v_back),
        ),
    ];
}

const _: () = assert!(offset_of!(PtVertex, back_w) == offset_of!(PtVertex, front_tex) + 12);
const _: () = assert!(offset_of!(PtVertex, sign) == offset_of!(PtVertex, back_tex) + 12);

/// Vertex of a near-plane tetrahedron's face (`glsl/tetra_near.vert`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct NearVertex {
    pub position: [f32; 3],
    /// Index into the tetrahedron table ([`TetData`]).
    pub tet: u32,
}

const _: () = assert!(size_of::<NearVertex>() == 16);

impl VertexLayout for NearVertex {
    const ATTRIBUTES: &'static [Attribute] = &[
        attr(
            0,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(NearVertex, position),
        ),
        attr(1, vk::Format::R32_UINT, offset_of!(NearVertex, tet)),
    ];
}

/// Vertex of the wireframe overlay (`glsl/wire.vert`): a shell vertex position.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct WireVertex {
    pub position: [f32; 3],
}

impl VertexLayout for WireVertex {
    const ATTRIBUTES: &'static [Attribute] = &[attr(
        0,
        vk::Format::R32G32B32_SFLOAT,
        offset_of!(WireVertex, position),
    )];
}

/// Per-tetrahedron data of the per-fragment ray/tetrahedron path: [`TET_TEXELS`] texels of a
/// texel buffer per tetrahedron, each member at the texel offset `TET_<MEMBER>` that
/// `glsl/include/tet.glsl` reads it from (`tests/layout.rs` checks the two agree). Depends
/// only on the shell, so it is built once.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct TetData {
    /// Outward face planes: n·x = w.
    pub planes: [[f32; 4]; 4],
    /// Rows of the affine map world → (u, v, h).
    pub tex_rows: [[f32; 4]; 3],
    /// Rows of the affine map world → ∇u: the vertices' ∇u interpolated by the barycentrics
    /// of the point (the shading frame at the hit, one row per component).
    pub grad_u_rows: [[f32; 4]; 3],
    /// The same for ∇v.
    pub grad_v_rows: [[f32; 4]; 3],
    /// What the traversal reads at every step, in one texel: x: the tetrahedron's prism
    /// ([`PrismData`]); y: its constant height (f32 bits, −1 where the map is not flat over
    /// it); z, w: the height range its segments are clipped to (f32 bits; ∓[`UNBOUNDED_HEIGHT`]
    /// where there is none, `Shell::clip_range`).
    pub meta: [u32; 4],
    /// x: the shading frame's sign (f32 bits, vertex 0's: +1, or −1 where the uvs are mirrored);
    /// y: the tetrahedron's id (`Shell::tet_id`, read only by the instruments); z, w unused.
    pub sign_id: [u32; 4],
}

/// The height range's bound where a tetrahedron has none (as glsl/include/prism.glsl's
/// `prism_height_range` returns then): beyond every height, finite so that growing it by
/// the entry tolerance stays finite.
pub const UNBOUNDED_HEIGHT: f32 = 3.0e38;

const _: () = assert!(size_of::<TetData>() == TET_TEXELS * 16);
/// Texels of the tetrahedron table per tetrahedron (`TET_TEXELS` in glsl/include/tet.glsl).
pub const TET_TEXELS: usize = 15;

pub const TET_DATA_MEMBERS: &[(&str, usize)] = &[
    ("planes", offset_of!(TetData, planes)),
    ("tex_rows", offset_of!(TetData, tex_rows)),
    ("grad_u_rows", offset_of!(TetData, grad_u_rows)),
    ("grad_v_rows", offset_of!(TetData, grad_v_rows)),
    ("meta", offset_of!(TetData, meta)),
    ("sign_id", offset_of!(TetData, sign_id)),
];

/// One prism's smooth shell X(b, h) = P(b) + s·h·N̂(b) for the smooth mapping
/// ([`PRISM_TEXELS`] texels of a texel buffer per prism, each member at the texel offset
/// `PRISM_<MEMBER>` that `glsl/include/prism.glsl` reads it from; `PrismData` there):
/// positions and normals relative to vertex 2
/// (b = (b0, b1), b2 = 1 − b0 − b1), which keeps the f32 differences exact for far-off
/// meshes, and the uv triangle with its inverse (the affine estimate's b from a uv).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct PrismData {
    /// xyz: P2; w: the shell's geometric scale s.
    pub p2: [f32; 4],
    /// xyz: P0 − P2, P1 − P2. w: the map's height range over the prism's uv triangle,
    /// dmin (e0) and dmax (e1), where f0.w = 1 (`shell::prism_height_ranges`).
    pub e0: [f32; 4],
    pub e1: [f32; 4],
    /// xyz: N2; w: 1 where all three normals are equal (the smooth map is the affine one,
    /// and the ray cast takes the affine path), else 0. f0, f1: N0 − N2, N1 − N2; f0.w: 1
    /// where e0.w, e1.w hold the height range, else 0 (the ray cast then clips nothing).
    pub n2: [f32; 4],
    pub f0: [f32; 4],
    pub f1: [f32; 4],
    /// xy: uv2; zw: uv0 − uv2.
    pub uv: [f32; 4],
    /// xy: uv1 − uv2.
    pub uv_e1: [f32; 4],
    /// Rows of the inverse of [uv0 − uv2, uv1 − uv2]: b = inv · (uv − uv2).
    pub uv_inv: [f32; 4],
}

const _: () = assert!(size_of::<PrismData>() == PRISM_TEXELS * 16);
/// Texels of the prism table per prism (`PRISM_TEXELS` in glsl/include/prism.glsl).
pub const PRISM_TEXELS: usize = 9;

pub const PRISM_DATA_MEMBERS: &[(&str, usize)] = &[
    ("p2", offset_of!(PrismData, p2)),
    ("e0", offset_of!(PrismData, e0)),
    ("e1", offset_of!(PrismData, e1)),
    ("n2", offset_of!(PrismData, n2)),
    ("f0", offset_of!(PrismData, f0)),
    ("f1", offset_of!(PrismData, f1)),
    ("uv", offset_of!(PrismData, uv)),
    ("uv_e1", offset_of!(PrismData, uv_e1)),
    ("uv_inv", offset_of!(PrismData, uv_inv)),
];

/// The smooth mapping's hand-over across one edge of a prism (`shell::handover_fit::EdgeFit`;
/// [`HANDOVER_TEXELS`] texels of a texel buffer, at the `HANDOVER_<MEMBER>` offsets of
/// `glsl/include/prism.glsl`), three per prism, the k-th across the
/// edge opposite corner k: xyz of g0..g3 the coefficients of ε, ε·w, ε·h, ε·w·h; w of g0, g1
/// the seam, of g2, g3 its slope. All zero where the edge needs none.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct HandoverEdge {
    pub g0: [f32; 4],
    pub g1: [f32; 4],
    pub g2: [f32; 4],
    pub g3: [f32; 4],
}

const _: () = assert!(size_of::<HandoverEdge>() == HANDOVER_TEXELS * 16);
/// Texels of the hand-over table per record (`HANDOVER_TEXELS` in glsl/include/prism.glsl).
pub const HANDOVER_TEXELS: usize = 4;

pub const HANDOVER_EDGE_MEMBERS: &[(&str, usize)] = &[
    ("g0", offset_of!(HandoverEdge, g0)),
    ("g1", offset_of!(HandoverEdge, g1)),
    ("g2", offset_of!(HandoverEdge, g2)),
    ("g3", offset_of!(HandoverEdge, g3)),
];

/// One descriptor binding as the Rust side creates it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SetBinding {
    pub binding: u32,
    pub ty: vk::DescriptorType,
    pub stages: vk::ShaderStageFlags,
}

const fn binding(binding: u32, ty: vk::DescriptorType, stages: vk::ShaderStageFlags) -> SetBinding {
    SetBinding {
        binding,
        ty,
        stages,
    }
}

/// The tables the projected tetrahedra read per vertex (tetra.vert) and the other ray casts
/// per fragment. (`|` on flags is not const.)
const VERTEX_AND_FRAGMENT: vk::ShaderStageFlags = vk::ShaderStageFlags::from_raw(
    vk::ShaderStageFlags::FRAGMENT.as_raw() | vk::ShaderStageFlags::VERTEX.as_raw(),
);

/// Set 0 of every pipeline: the frame's uniforms.
pub const FRAME_SET: &[SetBinding] = &[binding(
    0,
    vk::DescriptorType::UNIFORM_BUFFER,
    vk::ShaderStageFlags::ALL_GRAPHICS,
)];
/// Set 1 of the displacement renderers: the gradients (0, RG32F), colour texture (1), the
/// height alone for the march (2: a quarter of the bytes a sample reads), the cell min–max
/// pyramid of the exact intersection (3, `scene::cell_pyramid`).
pub const TEXTURE_SET: &[SetBinding] = &[
    binding(
        0,
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        vk::ShaderStageFlags::FRAGMENT,
    ),
    binding(
        1,
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        vk::ShaderStageFlags::FRAGMENT,
    ),
    // The tessellation baseline displaces its vertices by the height in the evaluation stage.
    binding(
        2,
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        vk::ShaderStageFlags::from_raw(
            vk::ShaderStageFlags::FRAGMENT.as_raw()
                | vk::ShaderStageFlags::TESSELLATION_EVALUATION.as_raw(),
        ),
    ),
    binding(
        3,
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
        vk::ShaderStageFlags::FRAGMENT,
    ),
];
/// Set 2 of the ray-cast pipelines: the tetrahedron table of the near-plane path (0, a texel
/// buffer, `gpu::texel_buffer`), the
/// per-pixel nearest hit so far (1, R32_UINT: the early-out of hidden fragments) and the
/// prism table of the smooth mapping (2, [`PrismData`], a texel buffer) and the instruments' buffer (3:
/// heat-map counts or probe records, `render::core::instrument`), the traversal's face
/// adjacency (4, `shell::adjacency`, a texel buffer too) and the smooth mapping's hand-over table (5,
/// [`HandoverEdge`], a texel buffer).
pub const RAYCAST_SET: &[SetBinding] = &[
    binding(
        0,
        vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
        vk::ShaderStageFlags::FRAGMENT,
    ),
    binding(
        1,
        vk::DescriptorType::STORAGE_IMAGE,
        vk::ShaderStageFlags::FRAGMENT,
    ),
    binding(
        2,
        vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
        // The projected tetrahedra's vertex stage reads the prism once per vertex.
        VERTEX_AND_FRAGMENT,
    ),
    binding(
        3,
        vk::DescriptorType::STORAGE_BUFFER,
        vk::ShaderStageFlags::FRAGMENT,
    ),
    binding(
        4,
        vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
        vk::ShaderStageFlags::FRAGMENT,
    ),
    binding(
        5,
        vk::DescriptorType::UNIFORM_TEXEL_BUFFER,
        // Read like the prism table (binding 2).
        VERTEX_AND_FRAGMENT,
    ),
];
/// Set 2 of the resolve pass: the G-buffer.
pub const GBUFFER_SET: &[SetBinding] = &[binding(
    0,
    vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
    vk::ShaderStageFlags::FRAGMENT,
)];

/// Set 0 of the GPU decomposition (glsl/decompose.comp): the shell's vertices (0,
/// [`DecomposeVertex`]) and tetrahedra (1, [`DecomposeTet`]), the projected vertices (2), the
/// emitted PT vertices (3, [`PtVertex`] as 20 words), indices (4), near-path vertices (5,
/// [`NearVertex`]) and the counters with the two indirect draws (6, [`DECOMPOSE_COUNTERS`]).
pub const DECOMPOSE_SET: &[SetBinding] = &[
    binding(
        0,
        vk::DescriptorType::STORAGE_BUFFER,
        vk::ShaderStageFlags::COMPUTE,
    ),
    binding(
        1,
        vk::DescriptorType::STORAGE_BUFFER,
        vk::ShaderStageFlags::COMPUTE,
    ),
    binding(
        2,
        vk::DescriptorType::STORAGE_BUFFER,
        vk::ShaderStageFlags::COMPUTE,
    ),
    binding(
        3,
        vk::DescriptorType::STORAGE_BUFFER,
        vk::ShaderStageFlags::COMPUTE,
    ),
    binding(
        4,
        vk::DescriptorType::STORAGE_BUFFER,
        vk::ShaderStageFlags::COMPUTE,
    ),
    binding(
        5,
        vk::DescriptorType::STORAGE_BUFFER,
        vk::ShaderStageFlags::COMPUTE,
    ),
    binding(
        6,
        vk::DescriptorType::STORAGE_BUFFER,
        vk::ShaderStageFlags::COMPUTE,
    ),
];

/// One shell vertex for the GPU decomposition (std430).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct DecomposeVertex {
    pub position: [f32; 4],
    pub tex: [f32; 4],
    /// ∇u and the frame's sign.
    pub grad_u_sign: [f32; 4],
    pub grad_v: [f32; 4],
}

/// One tetrahedron for the GPU decomposition (std430).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct DecomposeTet {
    pub vertices: [u32; 4],
    /// x: the constant height (f32 bits, −1 where not flat), y: `Shell::tet_id`, z: its index
    /// in the shell (the near path's table), w: 0.
    pub meta: [u32; 4],
}

/// Words of the counter buffer: a VkDrawIndexedIndirectCommand (0..5), a VkDrawIndirectCommand
/// for the near path (5..9), vertices written (9), then class 1, class 2, near and culled
/// tetrahedra (10..14).
pub const DECOMPOSE_COUNTERS: usize = 14;

/// Push constants of the decomposition: view-projection, near, far, the item count.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct DecomposePush {
    pub view_proj: [[f32; 4]; 4],
    pub near: f32,
    pub far: f32,
    pub count: u32,
    pub pad: u32,
}

/// Member offsets of [`DecomposeVertex`], [`DecomposeTet`] and [`DecomposePush`] (the layout
/// test compares them with glsl/decompose.comp).
pub const DECOMPOSE_VERTEX_MEMBERS: &[(&str, usize)] = &[
    ("position", offset_of!(DecomposeVertex, position)),
    ("tex", offset_of!(DecomposeVertex, tex)),
    ("grad_u_sign", offset_of!(DecomposeVertex, grad_u_sign)),
    ("grad_v", offset_of!(DecomposeVertex, grad_v)),
];
pub const DECOMPOSE_TET_MEMBERS: &[(&str, usize)] = &[
    ("vertices", offset_of!(DecomposeTet, vertices)),
    ("meta", offset_of!(DecomposeTet, meta)),
];
pub const DECOMPOSE_PUSH_MEMBERS: &[(&str, usize)] = &[
    ("view_proj", offset_of!(DecomposePush, view_proj)),
    ("near", offset_of!(DecomposePush, near)),
    ("far", offset_of!(DecomposePush, far)),
    ("count", offset_of!(DecomposePush, count)),
    ("pad", offset_of!(DecomposePush, pad)),
];
