//! Embedded SPIR-V (compiled by build.rs) and the Rust mirrors of the GLSL shared blocks.

use bytemuck::{Pod, Zeroable};

mod spv {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}
pub use spv::*;

/// Mirror of `FrameUniforms` in `glsl/include/frame.glsl` (std140: every member here is a
/// vec4 or mat4, so the Rust `repr(C)` layout equals std140 without padding fields).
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
}

/// (member, Rust offset) of [`FrameUniforms`], for the layout test against the SPIR-V.
pub fn frame_uniforms_layout() -> Vec<(&'static str, usize)> {
    use std::mem::offset_of;
    vec![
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
    ]
}

/// Vertex of the plain base mesh (`glsl/mesh.vert` locations 0..2).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct MeshVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_uniforms_match_glsl() {
        for spirv in [
            MESH_VERT,
            MESH_FRAG,
            TETRA_NEAR_VERT,
            TETRA_FRAG,
            TETRA_NEAR_FRAG,
        ] {
            let glsl = crate::gpu::spirv::member_offsets(spirv, "FrameUniforms")
                .expect("FrameUniforms in SPIR-V");
            for (name, offset) in frame_uniforms_layout() {
                // A member the optimiser removed as unused has no offset left to compare.
                if let Some(&o) = glsl.get(name) {
                    assert_eq!(o as usize, offset, "FrameUniforms.{name}");
                }
            }
            assert!(glsl.len() >= 3, "too few members found: {glsl:?}");
        }
        assert_eq!(std::mem::size_of::<FrameUniforms>(), 3 * 64 + 8 * 16);
    }
}

/// One vertex of a projected-tetrahedron triangle (`glsl/tetra.vert` locations 0..5). Thin
/// vertices have front = back; the thick vertex carries both points on its screen ray.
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
    /// Surface gradients of u and v at the front point (the shading frame).
    pub grad_u: [f32; 3],
    pub grad_v: [f32; 3],
}

/// Vertex of a near-plane tetrahedron's face (`glsl/tetra_near.vert`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct NearVertex {
    pub position: [f32; 3],
    /// Index into the tetrahedron table (`TetData`).
    pub tet: u32,
}

/// Per-tetrahedron data for the per-fragment ray/tetrahedron path (std430, `TetData` in
/// `glsl/include/tet.glsl`). Depends only on the shell, so it is built once.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct TetData {
    /// Outward face planes: n·x = w.
    pub planes: [[f32; 4]; 4],
    /// Rows of the affine map world → (u, v, h).
    pub tex_rows: [[f32; 4]; 3],
    /// Rows of the affine map world → barycentrics of vertices 0..2 (the 4th is 1 − sum).
    pub bary_rows: [[f32; 4]; 3],
    /// Per vertex: ∇u (xyz), sign (w).
    pub grad_u: [[f32; 4]; 4],
    /// Per vertex: ∇v (xyz).
    pub grad_v: [[f32; 4]; 4],
}
