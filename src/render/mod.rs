//! Renderers behind one small interface: the frame loop (`render::frame_loop`) owns the
//! target, the frame contexts and the timing; a renderer only prepares and draws, and asks
//! the frame for its per-frame memory.
//!
//! The shell is drawn by the renderer core (`core::ShellRenderer`), which holds one draw
//! method (`method`, one file each, one table `method::METHODS`); the plain base mesh has a
//! renderer of its own (`mesh`).

pub mod core;
pub mod frame_loop;
pub mod mesh;
pub mod method;

pub use self::core::{CeilingShape, RenderOptions, Shading, ShellRenderer};
pub use method::{MethodId, UploadMode};

use glam::Mat4;

use crate::gpu::frames::Frame;
use crate::gpu::target::OffscreenTarget;
use crate::layout::FrameUniforms;
use crate::scene::{Camera, Light, Samples};

/// What a frame is rendered from.
#[derive(Clone, Copy, Debug)]
pub struct FrameView {
    pub camera: Camera,
    pub light: Light,
    pub width: u32,
    pub height: u32,
    /// Displacement scale s (world units at height 1.0).
    pub scale: f32,
    /// Ray samples per fragment: fixed N or adaptive.
    pub samples: Samples,
    /// Adaptive sampling: the longest step (texels) and the most samples.
    pub max_step: f32,
    pub max_samples: u32,
    /// Regula falsi steps inside the bracket of the first sign change, one sample each per
    /// hit (N and auto; 0: the paper's single secant step).
    pub secant_steps: u32,
    /// Entry tolerance in height units (DESIGN §1): an entry at most this far below the
    /// surface is a hit at the entry. 1e-3 covers the GPU's bilinear weight quantisation
    /// (Vulkan allows 4 sub-texel bits; a neighbour difference of 0.01 then errs ≤ 6e-4)
    /// and f32 interpolation (~1e-6) with margin, while staying far below visible relief.
    pub entry_tolerance: f32,
    /// The colour texture's own uv set (uv · xy + zw), when one is bound.
    pub texture_uv: Option<[f32; 4]>,
}

impl FrameView {
    /// The view a scene describes (its camera, light, size, scale and samples).
    pub fn from_scene(scene: &crate::scene::Scene) -> Self {
        let r = &scene.desc.render;
        FrameView {
            camera: scene.camera(),
            light: scene.desc.light,
            width: r.width,
            height: r.height,
            scale: scene.scale(),
            samples: r.samples,
            max_step: r.max_step,
            max_samples: r.max_samples,
            secant_steps: r.secant_steps,
            entry_tolerance: 1e-3,
            texture_uv: scene
                .desc
                .texture
                .as_ref()
                .map(|t| [t.uv_scale[0], t.uv_scale[1], t.uv_offset[0], t.uv_offset[1]]),
        }
    }

    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }
    pub fn view_proj(&self) -> Mat4 {
        self.camera.proj(self.aspect()) * self.camera.view()
    }

    pub fn uniforms(&self) -> FrameUniforms {
        let view = self.camera.view();
        let proj = self.camera.proj(self.aspect());
        let l = glam::Vec3::from(self.light.direction).normalize_or(glam::Vec3::Y);
        let e = self.camera.eye;
        // A view-space point at depth z is z · (ndc.x / P00, ndc.y / P11, −1), with ndc
        // affine in the framebuffer position; the view matrix is rigid, so its inverse
        // rotation is the transpose.
        // ray(x, y) = R⁻¹ ((2x/w − 1)/P00, (2y/h − 1)/P11, −1) is affine in (x, y): its
        // origin and per-pixel steps are taken term by term in f64. (As differences of two
        // f32 rays, ray(1, 0) − ray(0, 0), the steps lost ~1e-4 of themselves to
        // cancellation, and 1000 steps across the image moved the smooth mapping's world
        // points sideways: a depth error growing with the image size, 2e-3·s at 1000².)
        let inv_rot = glam::DMat3::from_mat4(view.as_dmat4()).transpose();
        let (w, h) = (self.width as f64, self.height as f64);
        let (p00, p11) = (proj.x_axis.x as f64, proj.y_axis.y as f64);
        let ray_origin = inv_rot * glam::DVec3::new(-1.0 / p00, -1.0 / p11, -1.0);
        let ray_dx = inv_rot * glam::DVec3::new(2.0 / (w * p00), 0.0, 0.0);
        let ray_dy = inv_rot * glam::DVec3::new(0.0, 2.0 / (h * p11), 0.0);
        FrameUniforms {
            view: view.to_cols_array_2d(),
            proj: proj.to_cols_array_2d(),
            view_proj: (proj * view).to_cols_array_2d(),
            eye: [e[0], e[1], e[2], 1.0],
            light_dir: [l.x, l.y, l.z, 0.0],
            light_color: [
                self.light.color[0],
                self.light.color[1],
                self.light.color[2],
                self.light.ambient,
            ],
            material: [
                self.light.diffuse,
                self.light.specular,
                self.light.shininess,
                0.0,
            ],
            albedo: [
                self.light.albedo[0],
                self.light.albedo[1],
                self.light.albedo[2],
                1.0,
            ],
            depth_params: [
                self.camera.near,
                self.camera.far,
                self.width as f32,
                self.height as f32,
            ],
            displacement: [
                self.scale,
                match self.samples {
                    Samples::Fixed(n) => n as f32,
                    Samples::Auto | Samples::Exact => 0.0,
                },
                self.entry_tolerance,
                self.texture_uv.map_or(0.0, |_| 1.0),
            ],
            texture_uv: self.texture_uv.unwrap_or([1.0, 1.0, 0.0, 0.0]),
            ray_origin: ray_origin.as_vec3().extend(0.0).into(),
            ray_dx: ray_dx.as_vec3().extend(0.0).into(),
            ray_dy: ray_dy.as_vec3().extend(0.0).into(),
        }
    }
}

/// One way of drawing a scene.
pub trait Renderer {
    fn name(&self) -> &'static str;
    /// CPU work and transfers of this frame, recorded before the target's render pass
    /// (decomposition, staging, uploads, pipeline variants). The frame's uniforms are
    /// already written.
    fn prepare(&mut self, frame: &mut Frame, view: &FrameView) -> crate::Result<()>;
    /// The frame's rendering into `target` (colour and depth), after `prepare`: the
    /// renderer opens and closes its own passes (a deferred one needs more than one).
    fn record(&mut self, frame: &mut Frame, target: &OffscreenTarget, view: &FrameView);
}

#[cfg(test)]
mod tests {
    use super::FrameView;

    /// The shader's ray, origin + x·step_x + y·step_y from the uniforms (in f32, as the GPU
    /// evaluates it), against the f64 camera ray through the same pixel centre, over a
    /// 1000² image's corners and centre. Bound: a few f32 ulps of the unit-scale direction,
    /// 1e-6 (3 mm per km). Negative control: the steps as differences of two f32 rays (the
    /// former construction) miss the bound.
    #[test]
    fn shader_rays_match_the_camera_to_float_precision() {
        let mut sc = crate::scene::presets::scene("torus").unwrap();
        sc.desc.render.width = 1000;
        sc.desc.render.height = 1000;
        let view = FrameView::from_scene(&sc);
        let u = view.uniforms();
        let v3 = |a: [f32; 4]| glam::Vec3::new(a[0], a[1], a[2]);
        let worst = |o: glam::Vec3, dx: glam::Vec3, dy: glam::Vec3| {
            let mut worst = 0f64;
            for (px, py) in [(0, 0), (999, 0), (0, 999), (999, 999), (500, 500)] {
                let (x, y) = (px as f32 + 0.5, py as f32 + 0.5);
                let gpu = (o + dx * x + dy * y).as_dvec3();
                let (_, cpu) = view.camera.pixel_ray(px, py, 1000, 1000);
                worst = worst.max((gpu - cpu).length() / cpu.length());
            }
            worst
        };
        let now = worst(v3(u.ray_origin), v3(u.ray_dx), v3(u.ray_dy));
        assert!(now < 1e-6, "shader ray off by {now:.2e} (relative)");
        let (view_m, proj) = (view.camera.view(), view.camera.proj(view.aspect()));
        let inv_rot = glam::Mat3::from_mat4(view_m).transpose();
        let ray_at = |x: f32, y: f32| {
            let ndc = glam::Vec2::new(x / 1000.0 * 2.0 - 1.0, y / 1000.0 * 2.0 - 1.0);
            inv_rot * glam::Vec3::new(ndc.x / proj.x_axis.x, ndc.y / proj.y_axis.y, -1.0)
        };
        let o = ray_at(0.0, 0.0);
        let before = worst(o, ray_at(1.0, 0.0) - o, ray_at(0.0, 1.0) - o);
        eprintln!("shader ray error: {now:.2e} now, {before:.2e} with f32 differences");
        assert!(
            before > 1e-6,
            "the control does not see the cancellation: {before:.2e}"
        );
    }
}
