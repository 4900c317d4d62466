//! `tetradisp probe`: what happened on one pixel. One frame of the tetrahedral renderer with
//! the probe specialisation of the ray cast (glsl/include/instrument.glsl) records every
//! fragment on the pixel's ray — tetrahedron, front and back points, each sample's h − D, the
//! secant result, the depth written — and this module orders them along the ray, marks the
//! one that won the depth test (its depth is the depth buffer's) and puts the exact CPU
//! reference's root beside them.

use std::fmt::Write as _;
use std::sync::Arc;

use serde::Serialize;

use crate::gpu::target::view_depth_from_reverse_z;
use crate::gpu::Device;
use crate::reference::exact::ExactReference;
use crate::render::core::instrument::{self, Instrument, ProbeRecord};
use crate::render::frame_loop::FrameLoop;
use crate::render::FrameView;
use crate::render::{RenderOptions, ShellRenderer};
use crate::scene::Scene;
use crate::{Error, Result};

#[derive(Clone, Debug, Serialize)]
pub struct ProbeFragment {
    #[serde(flatten)]
    pub record: ProbeRecord,
    /// Front and back points in world space (on the pixel's ray at their view depths).
    pub front_world: [f64; 3],
    pub back_world: [f64; 3],
    /// View depth of the depth written (None: nothing written).
    pub hit_view_depth: Option<f32>,
    /// Its depth is the one the depth buffer kept (the first such in submission order).
    pub won: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct ProbeReport {
    pub scene: String,
    pub pixel: (u32, u32),
    pub size: (u32, u32),
    /// The fragments in order along the ray (front point nearest first).
    pub fragments: Vec<ProbeFragment>,
    /// Fragments that reached the probe (more than `fragments` when the buffer was full).
    pub total: usize,
    /// The pixel's view depth in the depth buffer (+inf: background).
    pub pixel_depth: f32,
    /// The exact reference's root on this pixel: (view depth, prism).
    pub exact: Option<(f64, usize)>,
    /// The nearest-hit early-out was on (fragments behind a hit may skip their march).
    pub early_out: bool,
    pub samples: String,
}

/// Renders `scene` once with the probe on pixel (px, py) and gathers the report.
pub fn probe(device: &Arc<Device>, scene: &Scene, px: u32, py: u32) -> Result<ProbeReport> {
    let view = FrameView::from_scene(scene);
    if px >= view.width || py >= view.height {
        return Err(Error::input(format!(
            "--pixel {px},{py} is outside the {}×{} image",
            view.width, view.height
        )));
    }
    let mut frames = FrameLoop::new(device, view.width, view.height)?;
    // The projected tetrahedra, whatever the default method: the probe lists every
    // tetrahedron's fragment on the ray, which the traversal's one walk would hide.
    let mut renderer = ShellRenderer::for_scene(
        device,
        &frames,
        scene,
        RenderOptions::for_device(device).with_method(crate::render::MethodId::Tetra),
        false,
    )?
    .ok_or_else(|| Error::input(format!("scene {} has no displacement", scene.name)))?;
    renderer.set_instrument(
        Some(Instrument::Probe { x: px, y: py }),
        view.width,
        view.height,
    )?;
    let out = frames.render_one(&mut renderer, &view)?;
    let (records, total) = renderer
        .instrument()
        .and_then(|i| i.probe())
        .unwrap_or_default();
    let pixel_depth = out.depth[(py * view.width + px) as usize];
    let (near, far) = (view.camera.near, view.camera.far);
    let (eye, dir) = view.camera.pixel_ray(px, py, view.width, view.height);
    let at = |z: f32| -> [f64; 3] { (eye + dir * z as f64).into() };
    let mut fragments: Vec<ProbeFragment> = records
        .into_iter()
        .map(|r| {
            let hit = r.has(instrument::PROBE_HIT);
            ProbeFragment {
                front_world: at(r.front[3]),
                back_world: at(r.back[3]),
                hit_view_depth: hit.then(|| view_depth_from_reverse_z(r.depth, near, far)),
                won: false,
                record: r,
            }
        })
        .collect();
    // The winner: reverse-Z GREATER keeps the first of equal depths in submission order;
    // taken here as the order of the record slots, which is primitive order where one
    // pixel's fragments are shaded in order (lavapipe: one thread per tile).
    if let Some(w) = fragments
        .iter_mut()
        .find(|f| f.hit_view_depth == Some(pixel_depth))
    {
        w.won = true;
    }
    fragments.sort_by(|a, b| a.record.front[3].total_cmp(&b.record.front[3]));
    let shell = &renderer.shell;
    let heights = scene
        .heights
        .as_ref()
        .expect("for_scene needs a height map");
    let exact =
        ExactReference::new(shell, heights, scene.texture.as_ref()).pixel_hit(&view, px, py);
    Ok(ProbeReport {
        scene: scene.name.clone(),
        pixel: (px, py),
        size: (view.width, view.height),
        fragments,
        total,
        pixel_depth,
        exact,
        early_out: renderer.early_out(),
        samples: view.samples.to_string(),
    })
}

fn point(p: [f64; 3]) -> String {
    format!("({:.5}, {:.5}, {:.5})", p[0], p[1], p[2])
}

impl std::fmt::Display for ProbeReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (px, py) = self.pixel;
        writeln!(
            f,
            "probe {} pixel {px},{py} of {}×{} (samples {}, early-out {}): {} fragment(s) on the ray{}",
            self.scene,
            self.size.0,
            self.size.1,
            self.samples,
            if self.early_out { "on" } else { "off" },
            self.total,
            if self.total > self.fragments.len() {
                format!(", the first {} recorded", self.fragments.len())
            } else {
                String::new()
            }
        )?;
        for (k, fr) in self.fragments.iter().enumerate() {
            let r = &fr.record;
            let mut path = Vec::new();
            for (flag, name) in [
                (instrument::PROBE_FLAT, "flat plane"),
                (instrument::PROBE_SMOOTH, "smooth mapping"),
                (instrument::PROBE_NEAR, "near-plane path"),
                (instrument::PROBE_EXACT, "exact cells"),
            ] {
                if r.has(flag) {
                    path.push(name);
                }
            }
            writeln!(
                f,
                "#{k} tetrahedron {} (prism = base triangle {}, split {}){}",
                r.tetrahedron,
                r.prism(),
                r.tetrahedron % 3,
                if path.is_empty() {
                    String::new()
                } else {
                    format!(" [{}]", path.join(", "))
                }
            )?;
            if r.has(instrument::PROBE_OUTSIDE) {
                writeln!(f, "   the ray misses this tetrahedron (near path)")?;
                continue;
            }
            writeln!(
                f,
                "   front z {:.6} world {} tex ({:.5}, {:.5}, h {:.5})",
                r.front[3],
                point(fr.front_world),
                r.front[0],
                r.front[1],
                r.front[2]
            )?;
            writeln!(
                f,
                "   back  z {:.6} world {} tex ({:.5}, {:.5}, h {:.5})",
                r.back[3],
                point(fr.back_world),
                r.back[0],
                r.back[1],
                r.back[2]
            )?;
            if r.has(instrument::PROBE_EARLY_OUT) {
                writeln!(f, "   skipped: behind the pixel's nearest hit so far")?;
                continue;
            }
            let mut line = String::new();
            for s in &r.sample_values {
                let _ = write!(line, " t {:.4}: {:+.3e};", s[0], s[1]);
            }
            if r.samples as usize > r.sample_values.len() {
                let _ = write!(line, " … ({} in all)", r.samples);
            }
            let what = if r.has(instrument::PROBE_EXACT) {
                "cells (entry t: root t or −1)"
            } else {
                "samples (t: side·(h − D))"
            };
            writeln!(f, "   {} {what}:{line}", r.samples)?;
            match fr.hit_view_depth {
                Some(z) => writeln!(
                    f,
                    "   hit at t {:.6}: view depth {z:.6} (reverse-Z {:.8}){}",
                    r.t,
                    r.depth,
                    if fr.won {
                        " — won the depth test"
                    } else {
                        " — lost the depth test"
                    }
                )?,
                None => writeln!(f, "   miss")?,
            }
        }
        if self.pixel_depth.is_finite() {
            writeln!(f, "depth buffer: view depth {:.6}", self.pixel_depth)?;
        } else {
            writeln!(f, "depth buffer: background")?;
        }
        match self.exact {
            Some((z, prism)) => write!(
                f,
                "exact reference: root at view depth {z:.6} in prism {prism} (GPU − exact = {:+.3e})",
                self.pixel_depth as f64 - z
            ),
            None => write!(f, "exact reference: no root on this ray"),
        }
    }
}
