//! `prism`: the paper's own §3 renderer. Each prism's eight boundary triangles (wound
//! outward, flat faces assumed) are drawn, and the fragment shader casts the ray from the
//! entry face to the prism's exit with the frame's N samples (glsl/prism.*). Its shell keeps
//! the tetrahedra that cannot hold a hit: the faces are the whole prisms'.

use ash::vk;

use crate::gpu::pipeline::PipelineDesc;
use crate::gpu::shaders;
use crate::layout::PrismVertex;
use crate::render::core::pipelines::RaycastVariant;
use crate::render::method::static_geometry::{Baseline, Vertices};
use crate::render::method::{BuildContext, DrawMethod, MethodId};

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    Baseline::build(
        ctx,
        MethodId::Prism,
        Vertices::Prisms,
        false,
        describe,
        march,
    )
}

/// The ray cast's march, without the nearest-hit early-out.
fn march(variant: RaycastVariant) -> RaycastVariant {
    RaycastVariant {
        early_out: false,
        ..variant
    }
}

/// Prism faces are wound outward: the ones turned towards the eye are the entries (the paper
/// culls the others).
fn describe(name: &str) -> PipelineDesc<'_> {
    let mut d =
        PipelineDesc::new(name, shaders::PRISM_VERT, shaders::PRISM_FRAG).vertices::<PrismVertex>();
    d.cull_mode = vk::CullModeFlags::BACK;
    d
}
