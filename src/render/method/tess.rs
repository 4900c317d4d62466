//! `tess`: hardware tessellation of the base mesh, vertices displaced along the interpolated
//! normal (glsl/tess.*), levels from the projected edge length (`--px-per-edge`). Drawn into
//! the same G-buffer and shaded by the same resolve as the ray cast.

use crate::gpu::pipeline::PipelineDesc;
use crate::gpu::{shaders, GpuError};
use crate::layout::BaseVertex;
use crate::render::method::static_geometry::{shading_only, Baseline, Vertices};
use crate::render::method::{BuildContext, DrawMethod, MethodId};

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    if !ctx.device.features.tessellation_shader {
        return Err(
            GpuError::Limit("--mode tess: the device has no tessellation shaders".into()).into(),
        );
    }
    // The stages read only the bump and termination switches of the variant.
    Baseline::build(
        ctx,
        MethodId::Tess,
        Vertices::BaseMesh,
        true,
        describe,
        shading_only,
    )
}

/// The base mesh as patches, drawn from both sides (a mesh's winding is not reliable; the
/// shaders decide).
fn describe(name: &str) -> PipelineDesc<'_> {
    let mut d =
        PipelineDesc::new(name, shaders::TESS_VERT, shaders::TESS_FRAG).vertices::<BaseVertex>();
    d.tessellation = Some((shaders::TESS_TESC, shaders::TESS_TESE));
    d
}
