//! The viewer's camera: orbit (drag), pan, zoom (wheel) and fly (WASD) around the scene's
//! camera, and the scene-file lines that reproduce a view exactly.

use glam::Vec3;

use crate::scene::Camera;

/// A camera as a target, a distance and two angles around the scene's up axis.
#[derive(Clone, Copy, Debug)]
pub struct OrbitCamera {
    pub target: Vec3,
    pub distance: f32,
    /// Radians around `up`, and above the plane normal to it.
    pub yaw: f32,
    pub pitch: f32,
    base: Camera,
}

/// Radians per pixel of drag, zoom factor per wheel step, and the share of the distance a
/// fly step or a pan pixel moves.
const ORBIT_PER_PX: f32 = 0.005;
const ZOOM_PER_STEP: f32 = 0.9;
const FLY_STEP: f32 = 0.05;
const PAN_PER_PX: f32 = 0.0015;

impl OrbitCamera {
    pub fn new(camera: Camera) -> Self {
        let (eye, target, up) = (
            Vec3::from(camera.eye),
            Vec3::from(camera.target),
            Vec3::from(camera.up).normalize_or(Vec3::Y),
        );
        let d = eye - target;
        let distance = d.length().max(1e-6);
        let (side, fwd) = basis(up);
        let pitch = (d.dot(up) / distance).clamp(-1.0, 1.0).asin();
        let yaw = d.dot(fwd).atan2(d.dot(side));
        Self {
            target,
            distance,
            yaw,
            pitch,
            base: camera,
        }
    }

    fn up(&self) -> Vec3 {
        Vec3::from(self.base.up).normalize_or(Vec3::Y)
    }

    pub fn eye(&self) -> Vec3 {
        let up = self.up();
        let (side, fwd) = basis(up);
        let dir = (side * self.yaw.cos() + fwd * self.yaw.sin()) * self.pitch.cos()
            + up * self.pitch.sin();
        self.target + dir * self.distance
    }

    /// The scene camera of this view (same fov, planes and up).
    pub fn camera(&self) -> Camera {
        Camera {
            eye: self.eye().into(),
            target: self.target.into(),
            ..self.base
        }
    }

    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * ORBIT_PER_PX;
        // Short of the poles, where the up vector would flip.
        self.pitch = (self.pitch + dy * ORBIT_PER_PX).clamp(-1.5, 1.5);
    }

    pub fn zoom(&mut self, steps: f32) {
        self.distance = (self.distance * ZOOM_PER_STEP.powf(steps)).max(1e-4);
    }

    pub fn pan(&mut self, dx: f32, dy: f32) {
        let fwd = (self.target - self.eye()).normalize_or(Vec3::Z);
        let right = fwd.cross(self.up()).normalize_or(Vec3::X);
        let up = right.cross(fwd);
        self.target += (-right * dx + up * dy) * PAN_PER_PX * self.distance;
    }

    /// Moves eye and target together: forward/back along the view, left/right across it.
    pub fn fly(&mut self, forward: f32, right: f32) {
        let fwd = (self.target - self.eye()).normalize_or(Vec3::Z);
        let side = fwd.cross(self.up()).normalize_or(Vec3::X);
        self.target += (fwd * forward + side * right) * FLY_STEP * self.distance;
    }

    /// The `[camera]` table of a scene file for this view. f32 values print in Rust's
    /// shortest round-trip form, so `render --scene` reads back the same bits.
    pub fn scene_lines(&self) -> String {
        let c = self.camera();
        let v = |a: [f32; 3]| format!("[{:?}, {:?}, {:?}]", a[0], a[1], a[2]);
        format!(
            "[camera]\neye = {}\ntarget = {}\nup = {}\nfov_y_deg = {:?}\nnear = {:?}\nfar = {:?}\n",
            v(c.eye),
            v(c.target),
            v(c.up),
            c.fov_y_deg,
            c.near,
            c.far
        )
    }
}

/// Two unit vectors normal to `up` and to each other.
fn basis(up: Vec3) -> (Vec3, Vec3) {
    let seed = if up.x.abs() < 0.9 { Vec3::X } else { Vec3::Z };
    let side = (seed - up * seed.dot(up)).normalize();
    (side, up.cross(side))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            eye: [1.6, 1.1, 1.9],
            target: [0.1, 0.0, -0.2],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 45.0,
            near: 0.01,
            far: 100.0,
        }
    }

    /// The orbit form reproduces the scene's eye (to f32 rounding of the angles: 1e-5 of a
    /// unit distance), and orbiting there and back returns to it.
    #[test]
    fn orbit_round_trips_the_scene_camera() {
        let c = camera();
        let mut o = OrbitCamera::new(c);
        let eye = o.eye();
        assert!((eye - Vec3::from(c.eye)).length() < 1e-5, "{eye}");
        o.orbit(40.0, -25.0);
        assert!((o.eye() - eye).length() > 0.1);
        o.orbit(-40.0, 25.0);
        assert!((o.eye() - eye).length() < 1e-5);
        o.zoom(3.0);
        assert!(
            (o.distance - (Vec3::from(c.eye) - Vec3::from(c.target)).length() * 0.729).abs() < 1e-4
        );
    }

    /// The printed lines parse back to the same f32 bits.
    #[test]
    fn printed_view_reads_back_exactly() {
        let mut o = OrbitCamera::new(camera());
        o.orbit(13.0, 7.0);
        o.pan(5.0, -3.0);
        let lines = o.scene_lines();
        let t: toml::Table = toml::from_str(&lines).unwrap();
        let eye: Vec<f32> = t["camera"]["eye"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_float().unwrap() as f32)
            .collect();
        let want = o.camera().eye;
        assert_eq!(
            eye.iter().map(|e| e.to_bits()).collect::<Vec<_>>(),
            want.map(f32::to_bits)
        );
    }
}
