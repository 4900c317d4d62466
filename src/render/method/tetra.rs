//! `tetra`: the paper's §4. Every frame the CPU classifies the visible tetrahedra (clusters
//! outside the frustum skipped first, `pt::cull`) and writes their triangles straight into
//! the frame's mapped staging ring (`emission`); the GPU copies them or draws them in place.
//! An unchanged view draws the retained decomposition again (`retained`: no decomposition,
//! no upload).
//!
//! Near plane: a tetrahedron with a vertex in front of the near plane (or behind the eye)
//! cannot be projected. Those few are drawn as their four faces (clipped by the rasteriser)
//! with a per-fragment ray/tetrahedron intersection against the static table of face planes
//! and affine maps (`tet_table`, glsl/tetra_near.frag), entry clamped to the near plane, so
//! a camera inside or at the shell sees no holes.

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::pipeline::PipelineDesc;
use crate::gpu::shaders;
use crate::layout::{NearVertex, PtVertex};
use crate::render::core::pipelines::{PipelineRef, RaycastPipelines, RaycastVariant};
use crate::render::method::emission::{Emission, Emitted, UploadMode};
use crate::render::method::retained::{Retained, ViewKey};
use crate::render::method::tet_table::TetTable;
use crate::render::method::{
    BuildContext, Draw, DrawCount, DrawMethod, Draws, MethodBindings, MethodId, PrepareContext,
    Prepared,
};
use crate::render::FrameView;

pub struct ProjectedTetrahedra {
    emission: Emission,
    /// The last decomposition, for frames whose view is unchanged (None: reuse off).
    retained: Option<Retained>,
    table: TetTable,
}

pub fn build(ctx: &BuildContext) -> crate::Result<Box<dyn DrawMethod>> {
    let o = ctx.options;
    // Per frame in flight: at most 5 vertices of 80 B and 12 indices of 4 B per tetrahedron,
    // staged and copied (twice); and the tetrahedron table.
    let tets = ctx.shell.tetrahedra.len() as u64;
    ctx.device.check_budget(
        TetTable::bytes(ctx.shell.tetrahedra.len())
            + ctx.frames_in_flight as u64
                * 2
                * tets
                * (5 * std::mem::size_of::<PtVertex>() as u64 + 12 * 4),
        &format!("the projected tetrahedra of a shell of {tets} tetrahedra"),
    )?;
    Ok(Box::new(ProjectedTetrahedra {
        emission: Emission::new(
            o.upload,
            o.front_to_back,
            o.frustum_cull.then(|| {
                let _span = crate::trace::span("build: cluster cull");
                crate::pt::Clusters::new(ctx.shell, o.cluster_inflate)
            }),
        ),
        retained: o.reuse.then(|| Retained::new(ctx.device)),
        table: TetTable::new(ctx.device, ctx.shell, ctx.options.height_clip_inflate())?,
    }))
}

/// The ray cast of projected triangles (shared with `tetra-gpu` and the ceiling).
pub fn raycast_pipeline(
    cache: &mut RaycastPipelines,
    variant: RaycastVariant,
) -> crate::Result<PipelineRef> {
    // The smooth mapping's build carries the prism records as flat varyings; the affine
    // one leaves them out (glsl/include/tetra_vert.glsl says what that saves).
    let (vs, fs) = if variant.smooth {
        (shaders::TETRA_SMOOTH_VERT, shaders::TETRA_SMOOTH_FRAG)
    } else {
        (shaders::TETRA_VERT, shaders::TETRA_FRAG)
    };
    Ok(cache.get("tetra ray cast", variant, |name| {
        PipelineDesc::new(name, vs, fs).vertices::<PtVertex>()
    })?)
}

/// The two pipelines of the projected tetrahedra: the emitted triangles, and the near-plane
/// tetrahedra's faces (shared with `tetra-gpu`).
pub fn pipelines(
    cache: &mut RaycastPipelines,
    variant: RaycastVariant,
) -> crate::Result<(PipelineRef, PipelineRef)> {
    let raycast = raycast_pipeline(cache, variant)?;
    let near = cache.get("tetra near-plane", variant, |name| {
        let mut desc = PipelineDesc::new(name, shaders::TETRA_NEAR_VERT, shaders::TETRA_NEAR_FRAG)
            .vertices::<NearVertex>();
        // Only the faces turned away from the eye: each pixel of the tetrahedron is covered
        // by exactly one of them, also with the eye inside (culling the other set leaves
        // holes there, which the closed-sphere test shows).
        desc.cull_mode = vk::CullModeFlags::FRONT;
        desc
    })?;
    Ok((raycast, near))
}

/// The draws of a decomposition: its triangles (indexed), then its near-plane faces.
pub fn draws(e: &Emitted, (raycast, near): (PipelineRef, PipelineRef)) -> Draws {
    let mut out = Draws::default();
    if e.counts.triangles > 0 || e.indirect.is_some() {
        out.push(Draw {
            pipeline: raycast,
            vertices: e.vertices,
            indices: Some(e.indices),
            count: match e.indirect {
                Some(buffer) => DrawCount::IndexedIndirect { buffer, offset: 0 },
                None => DrawCount::Indexed {
                    count: e.counts.indices() as u32,
                    chunk: u32::MAX,
                },
            },
            push: None,
        });
    }
    if e.counts.near > 0 || e.indirect.is_some() {
        out.push(Draw {
            pipeline: near,
            vertices: e.near,
            indices: None,
            count: match e.indirect {
                Some(buffer) => DrawCount::Indirect { buffer, offset: 20 },
                None => DrawCount::Vertices(e.counts.near_vertices() as u32),
            },
            push: None,
        });
    }
    out
}

impl DrawMethod for ProjectedTetrahedra {
    fn id(&self) -> MethodId {
        MethodId::Tetra
    }

    fn prepare(
        &mut self,
        ctx: PrepareContext<'_>,
        frame: &mut Frame,
        view: &FrameView,
    ) -> crate::Result<Prepared> {
        let pipelines = pipelines(ctx.pipelines, ctx.variant)?;
        let mut reused = false;
        let emitted = if let Some(retained) = &mut self.retained {
            // The check is a scope of its own, so a reused frame's report says so (and
            // lists no decompose and no upload).
            frame.cpu().begin("reuse check");
            let key = ViewKey::of(view);
            let kept = retained.get(key);
            frame.cpu().end();
            match kept {
                Some(e) => {
                    reused = true;
                    e
                }
                None => {
                    let staged = self.emission.decompose(frame, ctx.shell, view)?;
                    retained.store(frame, key, staged)?
                }
            }
        } else {
            self.emission.emit(frame, ctx.shell, view)?
        };
        Ok(Prepared {
            counts: emitted.counts,
            reused,
            draws: draws(&emitted, pipelines),
        })
    }

    fn bindings(&self) -> MethodBindings {
        MethodBindings::tetrahedra(&self.table)
    }

    fn set_upload(&mut self, upload: UploadMode) {
        self.emission.upload = upload;
    }
}
