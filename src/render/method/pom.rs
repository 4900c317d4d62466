//! `pom`: parallax occlusion mapping (Tatarchuk 2006) on the base mesh (glsl/pom.*): a linear
//! search of `--pom-min`…`--pom-max` steps (by incidence) under the shell's top, refined by
//! a secant step or bisections (`--pom-refine`). It has no silhouettes. Drawn into the same
//! G-buffer and shaded by the same resolve as the ray cast; builds no tetrahedral tables.

use crate::gpu::frames::Frame;
use crate::gpu::pipeline::PipelineDesc;
use crate::gpu::shaders;
use crate::layout::BaseVertex;
use crate::render::method::static_geometry::{shading_only, StaticGeometry, Vertices};
use crate::render::method::{
    BaselineSettings, BuildContext, DrawMethod, MethodId, PrepareContext, Prepared,
};
use crate::render::FrameView;

pub struct Pom {
    geometry: StaticGeometry,
}

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    Ok(Box::new(Pom {
        geometry: StaticGeometry::for_method(ctx, MethodId::Pom, Vertices::BaseMesh, false)?,
    }))
}

impl DrawMethod for Pom {
    fn id(&self) -> MethodId {
        MethodId::Pom
    }

    fn prepare(
        &mut self,
        ctx: PrepareContext<'_>,
        _frame: &mut Frame,
        _view: &FrameView,
    ) -> crate::Result<Prepared> {
        // The stages read only the bump and termination switches of the variant.
        let pipeline = ctx
            .pipelines
            .get("pom", shading_only(ctx.variant), |name| {
                let mut d = PipelineDesc::new(name, shaders::POM_VERT, shaders::POM_FRAG)
                    .vertices::<BaseVertex>();
                d.push_constant_bytes = std::mem::size_of::<crate::layout::BaselinePush>() as u32;
                // The base mesh is drawn from both sides (a mesh's winding is not reliable;
                // the shaders decide).
                d
            })?;
        Ok(self.geometry.prepared(pipeline))
    }

    fn set_settings(&mut self, settings: BaselineSettings) {
        self.geometry.settings = settings;
    }
}
