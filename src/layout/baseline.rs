//! Vertex streams of the baseline methods (`render::method`: tess, pom, prism): the base mesh
//! that tessellation and parallax occlusion mapping draw, and the prisms of the paper's §3.

use std::mem::{offset_of, size_of};

use ash::vk;
use bytemuck::{Pod, Zeroable};

use super::{attr, Attribute, VertexLayout};

/// Vertex of the base mesh with its shell bounds and shading frame (`glsl/pom.vert`,
/// `glsl/tess.vert`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct BaseVertex {
    /// The base surface point P (height 0).
    pub position: [f32; 3],
    /// The shell's lower bound at this vertex (height units).
    pub h_bottom: f32,
    /// The vertex normal N (the displacement direction).
    pub normal: [f32; 3],
    /// The shell's upper bound at this vertex (height units).
    pub h_top: f32,
    pub uv: [f32; 2],
    /// Surface gradient of u, and the orientation of N relative to ∇u × ∇v (±1).
    pub grad_u: [f32; 3],
    pub sign: f32,
    pub grad_v: [f32; 3],
}

const _: () = assert!(size_of::<BaseVertex>() == 68);
const _: () = assert!(offset_of!(BaseVertex, h_bottom) == offset_of!(BaseVertex, position) + 12);
const _: () = assert!(offset_of!(BaseVertex, h_top) == offset_of!(BaseVertex, normal) + 12);
const _: () = assert!(offset_of!(BaseVertex, sign) == offset_of!(BaseVertex, grad_u) + 12);

impl VertexLayout for BaseVertex {
    // (position, h_bottom), (normal, h_top) and (grad_u, sign) each travel as one vec4.
    const ATTRIBUTES: &'static [Attribute] = &[
        attr(
            0,
            vk::Format::R32G32B32A32_SFLOAT,
            offset_of!(BaseVertex, position),
        ),
        attr(
            1,
            vk::Format::R32G32B32A32_SFLOAT,
            offset_of!(BaseVertex, normal),
        ),
        attr(2, vk::Format::R32G32_SFLOAT, offset_of!(BaseVertex, uv)),
        attr(
            3,
            vk::Format::R32G32B32A32_SFLOAT,
            offset_of!(BaseVertex, grad_u),
        ),
        attr(
            4,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(BaseVertex, grad_v),
        ),
    ];
}

/// One corner of a prism of the paper's §3 (`glsl/prism.vert`): its world point, the local
/// bases at that corner — B_World = (f1, f2, E), B_Texture = (e1, e2, e3) and the prism-aligned
/// B_Local = (g1, g2, (0, 0, 1)) of the paper's Figure 2 — and its shading frame. The local
/// coordinates O of the corner are (a, b, level): (0, 0), (1, 0) or (0, 1), bottom 0, top 1.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct PrismVertex {
    pub position: [f32; 3],
    /// O.z: 0 on the bottom triangle, 1 on the top one.
    pub level: f32,
    /// World edges to the next two corners of the same triangle.
    pub f1: [f32; 3],
    /// O.x.
    pub local_a: f32,
    pub f2: [f32; 3],
    /// O.y.
    pub local_b: f32,
    /// World extrusion edge, bottom to top of this corner (the paper's N1, for the tight
    /// shell's per-vertex bounds).
    pub extrusion: [f32; 3],
    /// Texture coordinates (u, v, h) of this corner.
    pub tex: [f32; 3],
    /// Texture edges matching f1, f2 and the extrusion.
    pub e1: [f32; 3],
    pub e2: [f32; 3],
    pub e3: [f32; 3],
    /// Local edges (g1.xy, g2.xy) matching f1 and f2.
    pub g: [f32; 4],
    pub grad_u: [f32; 3],
    pub sign: f32,
    pub grad_v: [f32; 3],
}

const _: () = assert!(size_of::<PrismVertex>() == 152);
const _: () = assert!(offset_of!(PrismVertex, level) == offset_of!(PrismVertex, position) + 12);
const _: () = assert!(offset_of!(PrismVertex, local_a) == offset_of!(PrismVertex, f1) + 12);
const _: () = assert!(offset_of!(PrismVertex, local_b) == offset_of!(PrismVertex, f2) + 12);
const _: () = assert!(offset_of!(PrismVertex, sign) == offset_of!(PrismVertex, grad_u) + 12);

impl VertexLayout for PrismVertex {
    const ATTRIBUTES: &'static [Attribute] = &[
        attr(
            0,
            vk::Format::R32G32B32A32_SFLOAT,
            offset_of!(PrismVertex, position),
        ),
        attr(
            1,
            vk::Format::R32G32B32A32_SFLOAT,
            offset_of!(PrismVertex, f1),
        ),
        attr(
            2,
            vk::Format::R32G32B32A32_SFLOAT,
            offset_of!(PrismVertex, f2),
        ),
        attr(
            3,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(PrismVertex, extrusion),
        ),
        attr(
            4,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(PrismVertex, tex),
        ),
        attr(5, vk::Format::R32G32B32_SFLOAT, offset_of!(PrismVertex, e1)),
        attr(6, vk::Format::R32G32B32_SFLOAT, offset_of!(PrismVertex, e2)),
        attr(7, vk::Format::R32G32B32_SFLOAT, offset_of!(PrismVertex, e3)),
        attr(
            8,
            vk::Format::R32G32B32A32_SFLOAT,
            offset_of!(PrismVertex, g),
        ),
        attr(
            9,
            vk::Format::R32G32B32A32_SFLOAT,
            offset_of!(PrismVertex, grad_u),
        ),
        attr(
            10,
            vk::Format::R32G32B32_SFLOAT,
            offset_of!(PrismVertex, grad_v),
        ),
    ];
}

/// The baseline pipelines' push constants (`BaselinePush` in `glsl/include/baseline.glsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct BaselinePush {
    pub px_per_edge: f32,
    pub max_level: f32,
    pub pom_min: i32,
    pub pom_max: i32,
    pub pom_refine: i32,
}

pub const BASELINE_PUSH_MEMBERS: &[(&str, usize)] = &[
    ("px_per_edge", offset_of!(BaselinePush, px_per_edge)),
    ("max_level", offset_of!(BaselinePush, max_level)),
    ("pom_min", offset_of!(BaselinePush, pom_min)),
    ("pom_max", offset_of!(BaselinePush, pom_max)),
    ("pom_refine", offset_of!(BaselinePush, pom_refine)),
];

/// The slab's push constants (`SlabPush` in `glsl/slab.frag`): its one cell, constant over
/// the draw, as uniform data rather than a texel table fetched in every fragment.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct SlabPush {
    /// World → (u, v, h), rows of a 3×4 affine map.
    pub tex_rows: [[f32; 4]; 3],
    /// (u0, v0, u1, v1).
    pub uv_rect: [f32; 4],
    /// xyz: ∇u, w: the frame's sign.
    pub grad_u_sign: [f32; 4],
    /// xyz: ∇v.
    pub grad_v: [f32; 4],
    /// The heights a hit can have (before the shader widens them by the entry tolerance).
    pub h_range: [f32; 2],
    /// The air skip's slack in height units (`render::method::slab::NODE_SLACK`).
    pub node_slack: f32,
    /// 1: skip the air above the relief through the cell pyramid; 0: march from the entry.
    pub air_skip: u32,
}

pub const SLAB_PUSH_MEMBERS: &[(&str, usize)] = &[
    ("tex_rows", offset_of!(SlabPush, tex_rows)),
    ("uv_rect", offset_of!(SlabPush, uv_rect)),
    ("grad_u_sign", offset_of!(SlabPush, grad_u_sign)),
    ("grad_v", offset_of!(SlabPush, grad_v)),
    ("h_range", offset_of!(SlabPush, h_range)),
    ("node_slack", offset_of!(SlabPush, node_slack)),
    ("air_skip", offset_of!(SlabPush, air_skip)),
];
