//! Pinhole camera (eye, target, up, vertical fov) with a reverse-Z projection.

use glam::{DVec3, Mat4, Vec3};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    #[serde(deserialize_with = "crate::scene::fixed::finite")]
    pub eye: [f32; 3],
    #[serde(deserialize_with = "crate::scene::fixed::finite")]
    pub target: [f32; 3],
    #[serde(
        default = "default_up",
        deserialize_with = "crate::scene::fixed::finite"
    )]
    pub up: [f32; 3],
    #[serde(default = "default_fov")]
    pub fov_y_deg: f32,
    #[serde(default = "default_near")]
    pub near: f32,
    #[serde(default = "default_far")]
    pub far: f32,
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn default_fov() -> f32 {
    45.0
}
fn default_near() -> f32 {
    0.01
}
fn default_far() -> f32 {
    100.0
}

impl Camera {
    pub fn eye(&self) -> Vec3 {
        Vec3::from(self.eye)
    }

    /// World → view (right-handed, looking down −z).
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.eye(), Vec3::from(self.target), Vec3::from(self.up))
    }

    /// View → Vulkan clip space: reverse-Z (near → 1, far → 0; float depth keeps ~1e-7
    /// relative precision in view depth everywhere) and y flipped so image row 0 is the top.
    pub fn proj(&self, aspect: f32) -> Mat4 {
        // glam's perspective_rh maps z_near → 0 and z_far → 1; swapping them gives reverse-Z.
        let mut p = Mat4::perspective_rh(self.fov_y_deg.to_radians(), aspect, self.far, self.near);
        p.y_axis.y = -p.y_axis.y;
        p
    }

    /// The ray through the centre of pixel (px, py) of a w × h image, in f64: (eye, d) with
    /// the point at view depth z being eye + z·d (the convention of the fragment shader's
    /// `ray_direction_world`; row 0 at the top).
    pub fn pixel_ray(&self, px: u32, py: u32, w: u32, h: u32) -> (DVec3, DVec3) {
        self.ray_through(px as f64 + 0.5, py as f64 + 0.5, w, h)
    }

    /// The ray through framebuffer position (x, y) (pixel centres at +0.5), in f64.
    pub fn ray_through(&self, x: f64, y: f64, w: u32, h: u32) -> (DVec3, DVec3) {
        let eye = DVec3::from(self.eye.map(f64::from));
        let target = DVec3::from(self.target.map(f64::from));
        let up = DVec3::from(self.up.map(f64::from));
        let forward = (target - eye).normalize();
        let right = forward.cross(up).normalize();
        let true_up = right.cross(forward);
        let f = 1.0 / (f64::from(self.fov_y_deg).to_radians() * 0.5).tan();
        let aspect = w as f64 / h as f64;
        let ndc_x = x / w as f64 * 2.0 - 1.0;
        let ndc_y = y / h as f64 * 2.0 - 1.0;
        // View space: x right, y up, looking down −z; NDC y points down (Vulkan).
        let (vx, vy) = (ndc_x * aspect / f, -ndc_y / f);
        (eye, right * vx + true_up * vy + forward)
    }

    /// A close-up of the same scene: the field of view narrowed `zoom` times around the
    /// same target, so most of the scene lies off screen (what frustum culling is for).
    pub fn zoomed(&self, zoom: f32) -> Camera {
        Camera {
            fov_y_deg: self.fov_y_deg / zoom,
            ..*self
        }
    }

    /// The eye lowered, at the same distance from the target, to `deg` of elevation over the
    /// plane through the target normal to `up` (long, grazing rays through the shell).
    pub fn grazing(&self, deg: f32) -> Camera {
        let (eye, target, up) = (
            self.eye(),
            Vec3::from(self.target),
            Vec3::from(self.up).normalize(),
        );
        let offset = eye - target;
        let flat = (offset - up * offset.dot(up)).normalize_or(up.any_orthonormal_vector());
        let (s, c) = deg.to_radians().sin_cos();
        let eye = target + (flat * c + up * s) * offset.length();
        Camera {
            eye: eye.into(),
            ..*self
        }
    }

    /// Distance along the view axis of a world point (what depth export stores).
    pub fn view_depth(&self, world: Vec3) -> f32 {
        -(self.view().transform_point3(world)).z
    }

    /// Checks the values a scene file may get wrong.
    pub fn validate(&self) -> Result<(), String> {
        let eye = self.eye();
        let dir = Vec3::from(self.target) - eye;
        if !eye.is_finite() || !dir.is_finite() || !Vec3::from(self.up).is_finite() {
            return Err("camera vectors must be finite".into());
        }
        // Lengths square the coordinates: f32 overflows beyond ~1.8e19, and the eye 1.7e20
        // from its target was then called "coincident". 1e18 leaves a factor 3 for sums.
        const MAX_COORDINATE: f32 = 1e18;
        let far_out = [self.eye, self.target]
            .iter()
            .flatten()
            .chain(&[dir.x, dir.y, dir.z])
            .any(|c| c.abs() > MAX_COORDINATE);
        if far_out {
            return Err(format!(
                "camera eye and target must lie within ±{MAX_COORDINATE:e} of the origin and of \
                 each other (f32 squares of larger coordinates overflow)"
            ));
        }
        // Relative to the coordinates' size: a scene 1e-6 across has eye and target close
        // together, which is only small; f32 must still separate them by ~16 ulps.
        let scale = eye.length().max(Vec3::from(self.target).length());
        if dir.length() <= 16.0 * f32::EPSILON * scale || dir.length() == 0.0 {
            return Err("camera eye and target coincide (closer than f32 resolves at their distance from the origin)".into());
        }
        if dir.normalize().cross(Vec3::from(self.up)).length() < 1e-6 {
            return Err("camera up is parallel to the view direction".into());
        }
        if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) {
            return Err(format!(
                "fov_y_deg = {} must lie in (0, 180)",
                self.fov_y_deg
            ));
        }
        if !(self.near > 0.0 && self.far > self.near && self.far.is_finite()) {
            return Err(format!(
                "need 0 < near < far < inf (near = {}, far = {})",
                self.near, self.far
            ));
        }
        Ok(())
    }
}

/// Directional light and Phong material.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Light {
    /// Direction towards the light (need not be unit length).
    #[serde(deserialize_with = "crate::scene::fixed::finite")]
    pub direction: [f32; 3],
    #[serde(deserialize_with = "crate::scene::fixed::finite")]
    pub color: [f32; 3],
    pub ambient: f32,
    pub diffuse: f32,
    pub specular: f32,
    pub shininess: f32,
    /// Surface colour where no colour texture is given.
    #[serde(deserialize_with = "crate::scene::fixed::finite")]
    pub albedo: [f32; 3],
}

impl Light {
    /// Checks the values a scene file may get wrong: a direction must point somewhere, and
    /// every term must be finite (a NaN would otherwise be replaced silently).
    pub fn validate(&self) -> Result<(), String> {
        let d = Vec3::from(self.direction);
        if !d.is_finite() || d.length() < 1e-12 {
            return Err(format!(
                "direction = {:?} must be finite and non-zero",
                self.direction
            ));
        }
        let terms = [self.ambient, self.diffuse, self.specular, self.shininess];
        let finite = self
            .color
            .iter()
            .chain(&self.albedo)
            .chain(&terms)
            .all(|v| v.is_finite());
        if !finite {
            return Err(
                "color, albedo, ambient, diffuse, specular and shininess must be finite".into(),
            );
        }
        if self.shininess < 0.0 {
            return Err(format!(
                "shininess = {} must not be negative",
                self.shininess
            ));
        }
        Ok(())
    }
}

impl Default for Light {
    fn default() -> Self {
        Self {
            direction: [0.4, 1.0, 0.3],
            color: [1.0, 1.0, 1.0],
            ambient: 0.15,
            diffuse: 0.85,
            specular: 0.25,
            shininess: 32.0,
            albedo: [0.8, 0.78, 0.72],
        }
    }
}
