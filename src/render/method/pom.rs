//! `pom`: parallax occlusion mapping (Tatarchuk 2006) on the base mesh (glsl/pom.*): a linear
//! search of `--pom-min`…`--pom-max` steps (by incidence) under the shell's top, refined by
//! a secant step or bisections (`--pom-refine`). It has no silhouettes. Drawn into the same
//! G-buffer and shaded by the same resolve as the ray cast; builds no tetrahedral tables.

use crate::gpu::pipeline::PipelineDesc;
use crate::gpu::shaders;
use crate::layout::BaseVertex;
use crate::render::method::static_geometry::{shading_only, Baseline, Vertices};
use crate::render::method::{BuildContext, DrawMethod, MethodId, RaycastVariant};

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    // The stages read the bump and termination switches of the variant, and its instrument
    // (the heat map counts pom's steps as samples).
    Baseline::build(
        ctx,
        MethodId::Pom,
        Vertices::BaseMesh,
        false,
        describe,
        shading_and_instrument,
    )
}

fn shading_and_instrument(variant: RaycastVariant) -> RaycastVariant {
    RaycastVariant {
        instrument: variant.instrument,
        ..shading_only(variant)
    }
}

/// The base mesh, drawn from both sides (a mesh's winding is not reliable; the shaders
/// decide).
fn describe(name: &str) -> PipelineDesc<'_> {
    PipelineDesc::new(name, shaders::POM_VERT, shaders::POM_FRAG).vertices::<BaseVertex>()
}
