//! The tetrahedral renderer (the paper's §4): per frame the CPU decomposes the visible
//! tetrahedra into triangles straight into the frame's mapped staging ring, the GPU copies
//! them (or draws them in place), the fragment shader casts the ray through the height map
//! into a G-buffer, and a resolve pass shades each covered pixel once.
//!
//! Parts: `resources` (textures, tetrahedron table, descriptor sets), `pipelines` (ray-cast
//! pipelines cached per specialisation), `gbuffer` (G-buffer and resolve), `emission`
//! (per-frame decomposition and upload), `wireframe` (the edge overlay).
//!
//! Near plane: a tetrahedron with a vertex in front of the near plane (or behind the eye)
//! cannot be projected. Those few are drawn as their four faces (clipped by the rasteriser)
//! with a per-fragment ray/tetrahedron intersection against the static table of face planes
//! and affine maps (`glsl/tetra_near.frag`), entry clamped to the near plane, so a camera
//! inside or at the shell sees no holes.

pub mod emission;
pub mod gbuffer;
pub mod pipelines;
pub mod resources;
pub mod wireframe;

use std::sync::Arc;

use ash::vk;

use crate::gpu::frames::Frame;
use crate::gpu::target::OffscreenTarget;
use crate::gpu::Device;
use crate::pt::DecomposeCounts;
use crate::render::frame_loop::FrameLoop;
use crate::render::{FrameView, Renderer};
use crate::scene::heightmap::HeightMap;
use crate::shell::Shell;

pub use emission::UploadMode;
use emission::{Emission, Emitted};
use gbuffer::GBuffer;
use pipelines::{ActivePipelines, RaycastVariant, TetraPipelines};
use resources::TetraResources;
use wireframe::Wireframe;

#[derive(Clone, Copy, Debug)]
pub struct TetraOptions {
    pub upload: UploadMode,
    pub wireframe: bool,
    /// Emit tetrahedra nearest first. It pays where early depth rejection survives a
    /// conservative gl_FragDepth (GPUs); lavapipe turns early depth off for any shader that
    /// writes depth, so there the sort (~50 ns per tetrahedron) buys nothing.
    pub front_to_back: bool,
}

impl TetraOptions {
    /// Defaults for `device`: staged upload, front-to-back except on CPU devices.
    pub fn for_device(device: &Device) -> Self {
        Self {
            upload: UploadMode::Staged,
            wireframe: false,
            front_to_back: device.info.device_type != "cpu",
        }
    }
}

pub struct TetraRenderer {
    device: Arc<Device>,
    pub shell: Shell,
    /// Builds variants lazily from set layouts that `resources` owns.
    pipelines: TetraPipelines,
    gbuffer: GBuffer,
    wireframe: Option<Wireframe>,
    resources: TetraResources,
    emission: Emission,
    /// This frame's draw, between `prepare` and `record`.
    current: Option<(Emitted, ActivePipelines)>,
    /// What the last prepared frame decomposed.
    pub counts: DecomposeCounts,
}

impl TetraRenderer {
    /// The renderer for `shell`; pipelines for `samples` are built now, other sample counts
    /// on first use (a frame whose view asks for them).
    pub fn new(
        device: &Arc<Device>,
        frames: &FrameLoop,
        shell: Shell,
        heights: &HeightMap,
        color: Option<&image::RgbaImage>,
        samples: u32,
        options: TetraOptions,
    ) -> crate::Result<Self> {
        // Static: the tetrahedron table (288 B each), the height map (16 B a texel, with its
        // mips 4/3 of that); per frame in flight: at most 5 vertices of 72 B and 12 indices
        // of 4 B per tetrahedron, staged and copied (twice).
        let tets = shell.tetrahedra.len() as u64;
        let texels = heights.width as u64 * heights.height as u64;
        let frames_in_flight = frames.ring.frames_in_flight() as u64;
        device.check_budget(
            tets * 288 + texels * 16 * 4 / 3 + frames_in_flight * 2 * tets * (5 * 72 + 12 * 4),
            &format!("a shell of {tets} tetrahedra"),
        )?;
        let resources = TetraResources::new(device, &shell, heights, color)?;
        let frame_layout = resources.frame_layout.raw();
        let mut pipelines = TetraPipelines::new(
            device,
            frame_layout,
            resources.texture_layout.raw(),
            resources.tet_layout.raw(),
        );
        pipelines.get(RaycastVariant { samples })?;
        let gbuffer = GBuffer::new(
            device,
            frames.target.extent,
            frame_layout,
            resources.texture_layout.raw(),
            color.is_some(),
        )?;
        let wireframe = if options.wireframe {
            Some(Wireframe::new(device, &shell, frame_layout)?)
        } else {
            None
        };
        Ok(Self {
            device: device.clone(),
            shell,
            pipelines,
            gbuffer,
            wireframe,
            resources,
            emission: Emission::new(options.upload, options.front_to_back),
            current: None,
            counts: DecomposeCounts::default(),
        })
    }

    /// Builds the scene's shell (dropping empty tetrahedra unless `keep_empty`) and the
    /// renderer for it. None when the scene has no displacement.
    pub fn for_scene(
        device: &Arc<Device>,
        frames: &FrameLoop,
        scene: &crate::scene::Scene,
        options: TetraOptions,
        keep_empty: bool,
    ) -> crate::Result<Option<Self>> {
        let Some(heights) = &scene.heights else {
            return Ok(None);
        };
        let tol = FrameView::from_scene(scene).entry_tolerance;
        let Some(shell) = Shell::for_scene(scene, (!keep_empty).then_some(tol)) else {
            return Ok(None);
        };
        Ok(Some(Self::new(
            device,
            frames,
            shell,
            heights,
            scene.texture.as_ref(),
            scene.desc.render.samples,
            options,
        )?))
    }

    /// Bytes staged per frame for the last decomposition.
    pub fn staged_bytes(&self) -> usize {
        emission::staged_bytes(&self.counts)
    }

    /// Switches how the triangles reach the GPU (from the next frame on).
    pub fn set_upload(&mut self, upload: UploadMode) {
        self.emission.upload = upload;
    }

    /// Pipeline variants built so far (one per sample count used).
    pub fn pipeline_variants(&self) -> usize {
        self.pipelines.variants()
    }
}

impl Renderer for TetraRenderer {
    fn name(&self) -> &'static str {
        "tetra"
    }

    fn prepare(&mut self, frame: &mut Frame, view: &FrameView) -> crate::Result<()> {
        self.current = None;
        let pipelines = self.pipelines.get(RaycastVariant {
            samples: view.samples,
        })?;
        let emitted = self.emission.emit(frame, &self.shell, view)?;
        self.counts = emitted.counts;
        self.current = Some((emitted, pipelines));
        Ok(())
    }

    fn record(&mut self, frame: &mut Frame, target: &OffscreenTarget, _view: &FrameView) {
        let cmd = frame.cmd();
        let d = &self.device.raw;
        self.gbuffer.begin_raycast(cmd, target);
        frame.pass_begin("draw");
        if let Some((e, p)) = self.current.take() {
            let texture_set = self.resources.texture_set();
            // SAFETY: inside the ray-cast rendering; the regions are this frame's staging or
            // scratch memory (valid until it retires); pipelines and sets are owned by this
            // renderer, and dropping it defers their destruction past this frame.
            unsafe {
                if e.counts.triangles > 0 {
                    d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p.raycast.0);
                    d.cmd_bind_descriptor_sets(
                        cmd,
                        vk::PipelineBindPoint::GRAPHICS,
                        p.raycast.1,
                        0,
                        &[frame.frame_set(), texture_set],
                        &[],
                    );
                    d.cmd_bind_vertex_buffers(cmd, 0, &[e.vertices.buffer], &[e.vertices.offset]);
                    d.cmd_bind_index_buffer(
                        cmd,
                        e.indices.buffer,
                        e.indices.offset,
                        vk::IndexType::UINT32,
                    );
                    d.cmd_draw_indexed(cmd, e.counts.indices() as u32, 1, 0, 0, 0);
                }
                if e.counts.near > 0 {
                    d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, p.near.0);
                    d.cmd_bind_descriptor_sets(
                        cmd,
                        vk::PipelineBindPoint::GRAPHICS,
                        p.near.1,
                        0,
                        &[frame.frame_set(), texture_set, self.resources.tet_set()],
                        &[],
                    );
                    d.cmd_bind_vertex_buffers(cmd, 0, &[e.near.buffer], &[e.near.offset]);
                    d.cmd_draw(cmd, e.counts.near_vertices() as u32, 1, 0, 0);
                }
            }
        }
        frame.pass_end();
        self.gbuffer
            .resolve(frame, target, self.resources.texture_set());
        if let Some(w) = &self.wireframe {
            w.record(frame);
        }
        target.end_rendering(cmd);
    }
}
