//! Camera paths: timed keyframes a viewer run records (`view --record-path`) and a timing
//! study replays (`view --play`, `bench --camera-path`, `render --camera-path … --path-time`).
//!
//! The format is JSON:
//! `{"keyframes": [{"t": 0.0, "camera": {eye, target, up, fov_y_deg, near, far}}, …]}`,
//! with t in seconds, increasing. Between keyframes the eye and the target move on
//! Catmull-Rom splines through the keyframes' own (positions smooth, the first and last
//! keyframe repeated at the ends). The orientation, a look-at quaternion, is slerped and
//! gives the up vector (the roll; eye and target fix the view direction). The field of view
//! and the planes are interpolated linearly. At a keyframe's own time the path gives that
//! keyframe's camera exactly, bit for bit.

use std::path::Path;

use glam::{Mat3, Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::scene::Camera;
use crate::{Error, Result};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Keyframe {
    pub t: f64,
    pub camera: Camera,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraPath {
    pub keyframes: Vec<Keyframe>,
}

/// A look-at rotation: -Z towards the target, Y towards `up`.
fn orientation(c: &Camera) -> Quat {
    let f = (Vec3::from(c.target) - Vec3::from(c.eye)).normalize_or(Vec3::NEG_Z);
    let r = f.cross(Vec3::from(c.up)).normalize_or(Vec3::X);
    let u = r.cross(f);
    Quat::from_mat3(&Mat3::from_cols(r, u, -f))
}

fn catmull_rom(p0: Vec3, p1: Vec3, p2: Vec3, p3: Vec3, u: f32) -> Vec3 {
    let (u2, u3) = (u * u, u * u * u);
    0.5 * (2.0 * p1
        + (p2 - p0) * u
        + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * u2
        + (3.0 * p1 - p0 - 3.0 * p2 + p3) * u3)
}

impl CameraPath {
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = crate::input::read(path, crate::input::Limit::Scene)
            .map_err(|e| Error::file(path, format!("reading: {e}")))?;
        let p: CameraPath = serde_json::from_slice(&bytes)
            .map_err(|e| Error::file(path, format!("not a camera path: {e}")))?;
        p.check().map_err(|m| Error::file(path, m))?;
        Ok(p)
    }

    /// At least one keyframe, finite and strictly increasing times.
    pub fn check(&self) -> std::result::Result<(), String> {
        if self.keyframes.is_empty() {
            return Err("a camera path needs at least one keyframe".into());
        }
        for (i, k) in self.keyframes.iter().enumerate() {
            if !k.t.is_finite() || k.t < 0.0 {
                return Err(format!(
                    "keyframe {i}: t = {} is not a finite time ≥ 0",
                    k.t
                ));
            }
            if i > 0 && k.t <= self.keyframes[i - 1].t {
                return Err(format!("keyframe {i}: times must increase (t = {})", k.t));
            }
            let all = [k.camera.eye, k.camera.target, k.camera.up];
            if all.iter().flatten().any(|v| !v.is_finite()) {
                return Err(format!(
                    "keyframe {i}: the camera has a non-finite coordinate"
                ));
            }
        }
        Ok(())
    }

    pub fn duration(&self) -> f64 {
        self.keyframes.last().map_or(0.0, |k| k.t)
    }

    /// The camera at time `t` (clamped to the path). A time within 1e-9 s of a keyframe's
    /// (rounding in a caller's arithmetic: `sample` below) is that keyframe's.
    pub fn camera_at(&self, t: f64) -> Camera {
        let k = &self.keyframes;
        if let Some(f) = k.iter().find(|f| (f.t - t).abs() <= 1e-9) {
            return f.camera;
        }
        let i = k.partition_point(|f| f.t <= t);
        if i == 0 {
            return k[0].camera;
        }
        if i == k.len() || k[i - 1].t == t {
            return k[i - 1].camera;
        }
        let (a, b) = (&k[i - 1], &k[i]);
        let u = ((t - a.t) / (b.t - a.t)) as f32;
        let before = &k[i.saturating_sub(2)];
        let after = &k[(i + 1).min(k.len() - 1)];
        let eye = catmull_rom(
            before.camera.eye.into(),
            a.camera.eye.into(),
            b.camera.eye.into(),
            after.camera.eye.into(),
            u,
        );
        let target = catmull_rom(
            before.camera.target.into(),
            a.camera.target.into(),
            b.camera.target.into(),
            after.camera.target.into(),
            u,
        );
        // The roll: the up vector of the slerped orientation (eye and target fix the rest).
        let q = orientation(&a.camera).slerp(orientation(&b.camera), u);
        let lerp = |x: f32, y: f32| x + (y - x) * u;
        Camera {
            eye: eye.into(),
            target: target.into(),
            up: (q * Vec3::Y).into(),
            fov_y_deg: lerp(a.camera.fov_y_deg, b.camera.fov_y_deg),
            near: lerp(a.camera.near, b.camera.near),
            far: lerp(a.camera.far, b.camera.far),
        }
    }

    /// `n` cameras at equal steps of time from the first keyframe to the last (both
    /// included; equally spaced keyframes and n = their count give the keyframes).
    pub fn sample(&self, n: usize) -> Vec<Camera> {
        let n = n.max(1);
        let t0 = self.keyframes.first().map_or(0.0, |k| k.t);
        let d = self.duration() - t0;
        (0..n)
            .map(|i| {
                let t = if n == 1 {
                    t0
                } else {
                    t0 + d * i as f64 / (n - 1) as f64
                };
                self.camera_at(t)
            })
            .collect()
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("camera paths serialise")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(eye: [f32; 3]) -> Camera {
        Camera {
            eye,
            target: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 45.0,
            near: 0.01,
            far: 100.0,
        }
    }

    fn path() -> CameraPath {
        CameraPath {
            keyframes: vec![
                Keyframe {
                    t: 0.0,
                    camera: cam([2.0, 1.0, 0.0]),
                },
                Keyframe {
                    t: 1.0,
                    camera: cam([0.0, 1.0, 2.0]),
                },
                Keyframe {
                    t: 3.0,
                    camera: cam([-2.0, 1.5, 0.0]),
                },
            ],
        }
    }

    /// Keyframes come back exactly; between them the eye moves continuously (a step of
    /// 1e-3 s moves it under 1e-2 world units here) and a target the keyframes share stays
    /// where it is (the spline of equal points, to f32 rounding: 1e-6).
    #[test]
    fn paths_pass_through_their_keyframes_and_move_smoothly() {
        let p = path();
        for k in &p.keyframes {
            assert_eq!(p.camera_at(k.t), k.camera);
        }
        let mut prev = Vec3::from(p.camera_at(0.0).eye);
        for i in 1..=3000 {
            let c = p.camera_at(i as f64 * 1e-3);
            let e = Vec3::from(c.eye);
            assert!(
                (e - prev).length() < 1e-2,
                "jump at t = {}",
                i as f64 * 1e-3
            );
            assert!(Vec3::from(c.target).length() < 1e-6, "{:?}", c.target);
            prev = e;
        }
        assert_eq!(p.camera_at(-1.0), p.keyframes[0].camera);
        assert_eq!(p.camera_at(9.0), p.keyframes[2].camera);
        let s = p.sample(4);
        assert_eq!(s[0], p.keyframes[0].camera);
        assert_eq!(s[3], p.keyframes[2].camera);
    }

    #[test]
    fn bad_paths_are_refused() {
        assert!(CameraPath::default().check().is_err());
        let mut p = path();
        p.keyframes[1].t = 0.0;
        assert!(p.check().is_err());
        let mut p = path();
        p.keyframes[0].camera.eye[0] = f32::NAN;
        assert!(p.check().is_err());
        let back: CameraPath = serde_json::from_str(&path().to_json()).unwrap();
        assert_eq!(back, path());
    }
}
