//! `tess`: hardware tessellation of the base mesh, vertices displaced along the interpolated
//! normal (glsl/tess.*), levels from the projected edge length (`--px-per-edge`). Drawn into
//! the same G-buffer and shaded by the same resolve as the ray cast.

use crate::gpu::frames::Frame;
use crate::gpu::pipeline::PipelineDesc;
use crate::gpu::{shaders, GpuError};
use crate::layout::BaseVertex;
use crate::render::method::static_geometry::{shading_only, StaticGeometry, Vertices};
use crate::render::method::{
    BaselineSettings, BuildContext, DrawMethod, MethodId, PrepareContext, Prepared,
};
use crate::render::FrameView;

pub struct Tess {
    geometry: StaticGeometry,
}

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    if !ctx.device.features.tessellation_shader {
        return Err(
            GpuError::Limit("--mode tess: the device has no tessellation shaders".into()).into(),
        );
    }
    Ok(Box::new(Tess {
        geometry: StaticGeometry::for_method(ctx, MethodId::Tess, Vertices::BaseMesh, true)?,
    }))
}

impl DrawMethod for Tess {
    fn id(&self) -> MethodId {
        MethodId::Tess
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
            .get("tess", shading_only(ctx.variant), |name| {
                let mut d = PipelineDesc::new(name, shaders::TESS_VERT, shaders::TESS_FRAG)
                    .vertices::<BaseVertex>();
                d.tessellation = Some((shaders::TESS_TESC, shaders::TESS_TESE));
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
