//! `prism`: the paper's own §3 renderer. Each prism's eight boundary triangles (wound
//! outward, flat faces assumed) are drawn, and the fragment shader casts the ray from the
//! entry face to the prism's exit with the frame's N samples (glsl/prism.*). Its shell keeps
//! the tetrahedra that cannot hold a hit: the faces are the whole prisms'.

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::pipeline::PipelineDesc;
use crate::gpu::shaders;
use crate::layout::PrismVertex;
use crate::render::core::pipelines::RaycastVariant;
use crate::render::method::static_geometry::{StaticGeometry, Vertices};
use crate::render::method::{BuildContext, DrawMethod, MethodId, PrepareContext, Prepared};
use crate::render::FrameView;

pub struct Prism {
    geometry: StaticGeometry,
}

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    Ok(Box::new(Prism {
        geometry: StaticGeometry::for_method(ctx, MethodId::Prism, Vertices::Prisms, false)?,
    }))
}

impl Prism {
    /// Prisms whose tetrahedra were incomplete (their faces drawn as found).
    pub fn incomplete_prisms(&self) -> usize {
        self.geometry.incomplete_prisms
    }
}

impl DrawMethod for Prism {
    fn id(&self) -> MethodId {
        MethodId::Prism
    }

    fn prepare(
        &mut self,
        ctx: PrepareContext<'_>,
        _frame: &mut Frame,
        _view: &FrameView,
    ) -> crate::Result<Prepared> {
        // The ray cast's march, without the nearest-hit early-out.
        let variant = RaycastVariant {
            early_out: false,
            ..ctx.variant
        };
        let pipeline = ctx.pipelines.get("prism", variant, |name| {
            let mut d = PipelineDesc::new(name, shaders::PRISM_VERT, shaders::PRISM_FRAG)
                .vertices::<PrismVertex>();
            d.push_constant_bytes = std::mem::size_of::<crate::layout::BaselinePush>() as u32;
            // Prism faces are wound outward: the ones turned towards the eye are the entries
            // (the paper culls the others).
            d.cull_mode = vk::CullModeFlags::BACK;
            d
        })?;
        Ok(self.geometry.prepared(pipeline))
    }
}
