//! The closed displaced sphere of the pinhole and crack tests, and the sphere its surface
//! surely encloses.

use glam::Vec3;
use tetradisp::scene::Scene;

/// The unit sphere (32 × 16) with sphere bumps, s = 0.15, 64², eye on +x.
pub fn sphere_scene(loose: bool, near: f32, mapping: &str) -> Scene {
    super::scene(&format!(
        "[mesh]\nkind = \"sphere\"\nsize = [1.0]\nsubdivisions = [32, 16]\n\
         [displacement]\nprocedural = \"sphere-bumps\"\nparam = 6.0\nresolution = 64\nscale = 0.15\nwrap = \"repeat-u\"\n\
         [camera]\neye = [3.0, 0.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\nnear = {near}\n\
         [render]\nwidth = 64\nheight = 64\n[shell]\nloose = {loose}\nmapping = \"{mapping}\"\n"
    ))
}

/// Radius of a sphere the displaced surface surely encloses: the base mesh's triangles lie
/// on chords, at least `chord` from the centre, and the surface rises from there by
/// s·D ≥ s·min D along normals within a few degrees of radial (cos ≥ 0.95 at this
/// resolution). A 1 % margin keeps silhouette-edge pixels out of the argument.
pub fn inner_radius(sc: &Scene) -> f32 {
    let m = &sc.mesh;
    let chord = m
        .triangles
        .iter()
        .map(|t| {
            let p = t.map(|i| m.positions[i as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
            n.dot(p[0]).abs()
        })
        .fold(f32::INFINITY, f32::min);
    let min_d = sc
        .heights
        .as_ref()
        .unwrap()
        .data
        .iter()
        .copied()
        .fold(f32::INFINITY, f32::min);
    (chord + sc.scale() * min_d * 0.95) * 0.99
}

/// Depth along the view axis where the ray eye + z·d enters the sphere of radius r.
pub fn sphere_entry(eye: Vec3, d: Vec3, r: f32) -> Option<f32> {
    let (a, b, c) = (d.dot(d), 2.0 * eye.dot(d), eye.dot(eye) - r * r);
    let disc = b * b - 4.0 * a * c;
    (disc > 0.0)
        .then(|| (-b - disc.sqrt()) / (2.0 * a))
        .filter(|z| *z > 0.0)
}
