//! Pinhole camera (eye, target, up, vertical fov) with a reverse-Z projection.

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    pub eye: [f32; 3],
    pub target: [f32; 3],
    #[serde(default = "default_up")]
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
        if dir.length() < 1e-6 {
            return Err("camera eye and target coincide".into());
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
    pub direction: [f32; 3],
    pub color: [f32; 3],
    pub ambient: f32,
    pub diffuse: f32,
    pub specular: f32,
    pub shininess: f32,
    /// Surface colour where no colour texture is given.
    pub albedo: [f32; 3],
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
