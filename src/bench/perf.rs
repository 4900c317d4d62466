//! The renderer's own performance figures: decomposition throughput on one core and on all
//! cores, and the frame breakdown per preset against the plain base mesh, interleaved in one
//! run so that a noisy machine affects both alike.

use std::time::Instant;

use serde::Serialize;

use crate::bench::stats::median_p95;
use crate::bench::work::WorkCounts;
use crate::gpu::timing::FrameReport;
use crate::gpu::Device;
use crate::layout::{NearVertex, PtVertex};
use crate::pt::Decomposer;
use crate::render::frame_loop::FrameLoop;
use crate::render::mesh::MeshRenderer;
use crate::render::method::MethodId;
use crate::render::Shading;
use crate::render::{FrameView, Renderer};
use crate::render::{RenderOptions, ShellRenderer};
use crate::scene::Scene;
use crate::shell::Shell;
use crate::{Error, Result};

#[derive(Clone, Debug, Serialize)]
pub struct DecomposeResult {
    pub preset: String,
    pub threads: usize,
    pub tetrahedra: usize,
    pub triangles: usize,
    /// Median over repetitions of (classify + emit) time.
    pub ms: f64,
    pub tetrahedra_per_s: f64,
    pub bytes_staged_per_tetrahedron: f64,
}

/// Times the per-frame decomposition (projection, classification, emission into a
/// preallocated buffer) of `scene`'s shell from its camera, on a rayon pool of `threads`.
pub fn decompose(scene: &Scene, threads: usize, reps: usize) -> Result<DecomposeResult> {
    let view = FrameView::from_scene(scene);
    let shell = Shell::for_scene(scene, Some(view.entry_tolerance))
        .ok_or_else(|| Error::input(format!("{} has no displacement", scene.name)))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Runtime(format!("thread pool: {e}")))?;
    let vp = view.view_proj();
    // Mesh order, as the renderer uses on CPU devices (see RenderOptions::front_to_back).
    let mut d = Decomposer::new(false);
    let counts = pool.install(|| d.classify(&shell, vp, view.camera.near, view.camera.far));
    let mut out = vec![PtVertex::default(); counts.vertices()];
    let mut indices = vec![0u32; counts.indices()];
    let mut near = vec![NearVertex::default(); counts.near_vertices()];
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t0 = Instant::now();
        pool.install(|| {
            d.classify(&shell, vp, view.camera.near, view.camera.far);
            d.emit(&shell, &mut out, &mut indices, &mut near);
        });
        times.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    let (ms, _) = median_p95(&times);
    let bytes = counts.vertices() * std::mem::size_of::<PtVertex>()
        + counts.indices() * 4
        + counts.near_vertices() * std::mem::size_of::<NearVertex>();
    Ok(DecomposeResult {
        preset: scene.name.clone(),
        threads,
        tetrahedra: shell.tetrahedra.len(),
        triangles: counts.triangles,
        ms,
        tetrahedra_per_s: shell.tetrahedra.len() as f64 / (ms * 1e-3),
        bytes_staged_per_tetrahedron: bytes as f64 / shell.tetrahedra.len().max(1) as f64,
    })
}

#[derive(Clone, Debug, Serialize)]
pub struct FrameBreakdown {
    pub preset: String,
    pub width: u32,
    pub height: u32,
    pub samples: String,
    pub base_triangles: usize,
    pub tetrahedra: usize,
    /// Tetrahedra skipped by the cluster frustum test (never classified).
    pub frustum_culled: usize,
    pub pt_triangles: usize,
    pub near_tetrahedra: usize,
    /// The method (`render::method::METHODS`).
    pub method: MethodId,
    /// Where its hits were shaded: "forward" (in the ray cast) or "deferred" (the resolve).
    pub shading: &'static str,
    /// Medians over the timed frames; a frame without the scope (reused decomposition,
    /// direct upload) counts as 0.
    pub cpu_decompose_ms: f64,
    /// The compute decomposition's GPU time (0 on the CPU path).
    pub gpu_decompose_ms: f64,
    pub gpu_upload_ms: f64,
    pub gpu_draw_ms: f64,
    pub gpu_resolve_ms: f64,
    pub gpu_frame_ms: f64,
    pub gpu_frame_p95_ms: f64,
    /// Frames per second of the pipelined loop (two in flight), wall clock.
    pub wall_fps: f64,
    pub fragment_invocations: u64,
    /// The resolve's fragment invocations (depth-tested: the covered pixels, plus the
    /// helper lanes of their quads).
    pub resolve_fragment_invocations: u64,
    pub covered_pixels: usize,
    pub fragments_per_covered_pixel: f64,
    pub mesh_gpu_frame_ms: f64,
    pub mesh_wall_fps: f64,
    /// The method's GPU frame time over the plain mesh's, measured interleaved: the median of
    /// the rounds' paired ratios (each round's median frame over the same round's mesh).
    pub ratio_to_mesh: f64,
    /// The ceiling (the same ray cast over one full-screen layer, then the same
    /// resolve): its frame, draw and resolve, and the method's frame over its frame (the
    /// median of the rounds' paired ratios, as `ratio_to_mesh`).
    pub ceiling_gpu_frame_ms: f64,
    pub ceiling_gpu_draw_ms: f64,
    pub ceiling_gpu_resolve_ms: f64,
    pub ratio_to_ceiling: f64,
    /// A constant-colour full-screen pass in place of the ceiling's resolve (every
    /// pixel covered), and the resolve over it: the resolve's cost beyond a plain pass.
    pub plain_pass_ms: f64,
    pub resolve_over_plain: f64,
    /// Rounds, and the median GPU frame of each round (what `tetradisp diff` resamples).
    pub rounds: usize,
    pub gpu_frame_ms_rounds: Vec<f64>,
    /// 95 % intervals (`bench::interval`): the frame's median over the rounds' medians,
    /// and the ratios' over the rounds' paired ratios (each round's tetra frames over the
    /// same round's mesh or ceiling frames, so drift between rounds cancels).
    pub gpu_frame_ms_interval: (f64, f64),
    pub ratio_to_mesh_interval: (f64, f64),
    pub ratio_to_ceiling_interval: (f64, f64),
    /// Warm-up frames run before timing, until steady ([`warm_up`]), for the method and the
    /// plain mesh.
    pub warmup_frames: usize,
    pub mesh_warmup_frames: usize,
    /// Timed frames of the method beyond Tukey's far fence (3 IQR), and whether that makes
    /// the row noisy (more than 5 % of them).
    pub outliers: usize,
    pub noisy: bool,
    /// Work counts from the ray cast's heat-map counters, on one untimed frame of the first
    /// view (None for a method without them): fragment invocations and height samples per
    /// covered pixel, and the height-map texels those samples read (4 per bilinear sample;
    /// the hit's normal and the resolve are not counted).
    pub work: Option<WorkCounts>,
}

/// Warm-up until steady: frames in batches of [`WARM_BATCH`] until a batch's median GPU
/// frame is within [`WARM_TOLERANCE`] of the previous batch's, at most [`WARM_MAX`] frames.
/// Returns the frames run.
pub fn warm_up(fl: &mut FrameLoop, r: &mut dyn Renderer, views: &[FrameView]) -> Result<usize> {
    let mut last: Option<f64> = None;
    let mut run = 0;
    while run < WARM_MAX {
        let reports = fl.run_views(r, views, 0, WARM_BATCH)?;
        run += WARM_BATCH;
        let m = medians(&reports, |r| r.gpu_ms("frame")).0;
        if let Some(prev) = last {
            if ((m - prev) / prev).abs() <= WARM_TOLERANCE {
                break;
            }
        }
        last = Some(m);
    }
    Ok(run)
}

pub const WARM_BATCH: usize = 5;
pub const WARM_TOLERANCE: f64 = 0.05;
pub const WARM_MAX: usize = 60;

fn medians(reports: &[FrameReport], f: impl Fn(&FrameReport) -> Option<f64>) -> (f64, f64) {
    median_p95(&reports.iter().filter_map(f).collect::<Vec<_>>())
}

/// One row of `perf frames` while it is timed: the method's renderer, its ceiling probe
/// (swapped in for its frames) and what its rounds measured.
struct Row {
    options: RenderOptions,
    renderer: ShellRenderer,
    ceiling: Option<Box<dyn crate::render::method::DrawMethod>>,
    warmup_frames: usize,
    /// Every timed frame: the method's, the ceiling's, the plain pass's.
    tr: Vec<FrameReport>,
    cr: Vec<FrameReport>,
    pr: Vec<FrameReport>,
    /// Per round: the median frame of the method and of its ceiling.
    t_rounds: Vec<f64>,
    c_rounds: Vec<f64>,
    /// Per round: the same round's mesh median (pairs with `t_rounds`).
    m_rounds: Vec<f64>,
    t_wall: f64,
}

/// Times every method of `rows` on `scene`, interleaved: each round runs the plain mesh's
/// `per_round` frames once, then each method's (and its ceiling's and the plain pass's) in an
/// order shuffled from `seed` (`bench::rounds::round_order`), after a warm-up of each until
/// steady. Returns one breakdown per row, medians of its per-pass figures, its ratios paired
/// with the same round's mesh. With a `flight`, each renderer's `per_round` frames of a round
/// fly it once, at equal steps of its time, instead of repeating the scene's view; the work
/// counts (fragments per covered pixel) are then those of the flight's first camera.
pub fn frames(
    device: &std::sync::Arc<Device>,
    scene: &Scene,
    rows: &[(RenderOptions, bool)],
    rounds: usize,
    per_round: usize,
    flight: Option<&crate::scene::camera_path::CameraPath>,
    seed: u64,
) -> Result<Vec<FrameBreakdown>> {
    let base = FrameView::from_scene(scene);
    let views: Vec<FrameView> = match flight {
        Some(path) => path
            .sample(per_round)
            .into_iter()
            .map(|camera| FrameView { camera, ..base })
            .collect(),
        None => vec![base],
    };
    let view = views[0];
    let mut fl = FrameLoop::new(device, view.width, view.height)?;
    let mut mesh = MeshRenderer::new(device, &fl.ring, &scene.mesh)?;
    let mut timed = Vec::with_capacity(rows.len());
    for &(options, keep_empty) in rows {
        let mut renderer = ShellRenderer::for_scene(device, &fl, scene, options, keep_empty)?
            .ok_or_else(|| Error::input(format!("{} has no displacement", scene.name)))?;
        // The ceiling is the ray cast's: a baseline has no such layer (its columns stay
        // empty). It is built once and swapped in for its frames.
        let ceiling = if options.method.info().ray_cast && options.method != MethodId::Ceiling {
            Some(renderer.build_method(MethodId::Ceiling)?)
        } else {
            None
        };
        let warmup_frames = warm_up(&mut fl, &mut renderer, &views)?;
        timed.push(Row {
            options,
            renderer,
            ceiling,
            warmup_frames,
            tr: Vec::new(),
            cr: Vec::new(),
            pr: Vec::new(),
            t_rounds: Vec::new(),
            c_rounds: Vec::new(),
            m_rounds: Vec::new(),
            t_wall: 0.0,
        });
    }
    let mesh_warmup_frames = warm_up(&mut fl, &mut mesh, &views)?;
    let frame_median = |v: &[FrameReport]| medians(v, |r| r.gpu_ms("frame")).0;
    let (mut mr, mut m_wall) = (Vec::new(), 0.0);
    for k in 0..rounds {
        let t0 = Instant::now();
        let round = fl.run_views(&mut mesh, &views, 0, per_round)?;
        m_wall += t0.elapsed().as_secs_f64();
        let m_round = frame_median(&round);
        mr.extend(round);
        for i in crate::bench::rounds::round_order(timed.len(), seed, k) {
            let row = &mut timed[i];
            let t0 = Instant::now();
            // One frame dropped after switching the row in (its own pipelines and tables).
            let round = fl.run_views(&mut row.renderer, &views, 1, per_round)?;
            row.t_wall += t0.elapsed().as_secs_f64();
            row.t_rounds.push(frame_median(&round));
            row.m_rounds.push(m_round);
            row.tr.extend(round);
            let Some(probe) = row.ceiling.take() else {
                continue;
            };
            // The ceiling of the same shader: shaded where the row's method shades.
            let shading = Shading::resolved(row.renderer.shades_in_cast());
            let method = row.renderer.swap_method(probe)?;
            row.renderer.set_shading(shading);
            let round = fl.run_views(&mut row.renderer, &views, 1, per_round)?;
            row.c_rounds.push(frame_median(&round));
            row.cr.extend(round);
            row.renderer.set_shading(row.options.shading);
            row.renderer.set_plain_resolve(true);
            row.pr
                .extend(fl.run_views(&mut row.renderer, &views, 1, per_round)?);
            row.renderer.set_plain_resolve(false);
            row.ceiling = Some(row.renderer.swap_method(method)?);
        }
    }
    let mut out = Vec::with_capacity(timed.len());
    for row in timed {
        out.push(breakdown(
            &mut fl,
            scene,
            &view,
            row,
            (&mr, m_wall, mesh_warmup_frames),
            rounds * per_round,
        )?);
    }
    Ok(out)
}

/// A timed row's breakdown: its medians and intervals, and the counts of one untimed frame
/// (pipeline statistics) and one counted frame (the heat map).
fn breakdown(
    fl: &mut FrameLoop,
    scene: &Scene,
    view: &FrameView,
    row: Row,
    (mr, m_wall, mesh_warmup_frames): (&[FrameReport], f64, usize),
    timed_frames: usize,
) -> Result<FrameBreakdown> {
    let Row {
        options,
        renderer: mut tetra,
        tr,
        cr,
        pr,
        t_rounds,
        c_rounds,
        m_rounds,
        t_wall,
        warmup_frames,
        ..
    } = row;
    let rounds = t_rounds.len();
    let forward = tetra.shades_in_cast();
    let last = fl.render_one(&mut tetra, view)?;
    let work = crate::bench::work::count(fl, &mut tetra, std::slice::from_ref(view))?;
    let paired =
        |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x / y).collect() };
    let tetra_frames: Vec<f64> = tr.iter().filter_map(|r| r.gpu_ms("frame")).collect();
    let outliers = crate::bench::interval::far_outliers(&tetra_frames);
    let covered = last.color.pixels().filter(|p| p[3] > 0).count();
    let fs = last
        .report
        .pass_stats("draw")
        .map_or(0, |s| s.fragment_shader_invocations);
    let (frame, frame_p95) = medians(&tr, |r| r.gpu_ms("frame"));
    let (mesh_frame, _) = medians(mr, |r| r.gpu_ms("frame"));
    let (ceiling_frame, _) = medians(&cr, |r| r.gpu_ms("frame"));
    let ceiling_resolve = medians(&cr, |r| r.gpu_ms("resolve")).0;
    let plain = medians(&pr, |r| r.gpu_ms("resolve")).0;
    let n = timed_frames as f64;
    Ok(FrameBreakdown {
        preset: scene.name.clone(),
        width: view.width,
        height: view.height,
        samples: options
            .settings
            .describe(options.method.info().knob)
            .unwrap_or_else(|| view.samples.to_string()),
        base_triangles: scene.mesh.triangles.len(),
        tetrahedra: tetra.shell.tetrahedra.len(),
        frustum_culled: tetra.counts().frustum_culled,
        // The GPU path's count is on the GPU: the draw pass's input-assembly primitives.
        pt_triangles: if options.method == MethodId::TetraGpu {
            last.report
                .pass_stats("draw")
                .map_or(0, |s| s.input_assembly_primitives as usize)
        } else {
            tetra.counts().triangles
        },
        near_tetrahedra: tetra.counts().near,
        method: options.method,
        shading: Shading::resolved(forward).name(),
        cpu_decompose_ms: medians(&tr, |r| r.cpu_ms("decompose").or(Some(0.0))).0,
        gpu_decompose_ms: medians(&tr, |r| r.gpu_ms("decompose").or(Some(0.0))).0,
        gpu_upload_ms: medians(&tr, |r| r.gpu_ms("upload").or(Some(0.0))).0,
        gpu_draw_ms: medians(&tr, |r| r.gpu_ms("draw")).0,
        gpu_resolve_ms: medians(&tr, |r| r.gpu_ms("resolve")).0,
        gpu_frame_ms: frame,
        gpu_frame_p95_ms: frame_p95,
        wall_fps: n / t_wall,
        fragment_invocations: fs,
        resolve_fragment_invocations: last
            .report
            .pass_stats("resolve")
            .map_or(0, |s| s.fragment_shader_invocations),
        covered_pixels: covered,
        fragments_per_covered_pixel: fs as f64 / covered.max(1) as f64,
        mesh_gpu_frame_ms: mesh_frame,
        mesh_wall_fps: n / m_wall,
        // The ratios are the median of the rounds' paired ratios, the statistic their
        // intervals are for (the ratio of the medians over all frames need not lie inside).
        ratio_to_mesh: crate::bench::interval::median(&paired(&t_rounds, &m_rounds)),
        ceiling_gpu_frame_ms: ceiling_frame,
        ceiling_gpu_draw_ms: medians(&cr, |r| r.gpu_ms("draw")).0,
        ceiling_gpu_resolve_ms: ceiling_resolve,
        ratio_to_ceiling: crate::bench::interval::median(&paired(&t_rounds, &c_rounds)),
        plain_pass_ms: plain,
        resolve_over_plain: ceiling_resolve / plain,
        rounds,
        gpu_frame_ms_interval: crate::bench::interval::median_interval(&t_rounds),
        ratio_to_mesh_interval: crate::bench::interval::median_interval(&paired(
            &t_rounds, &m_rounds,
        )),
        ratio_to_ceiling_interval: crate::bench::interval::median_interval(&paired(
            &t_rounds, &c_rounds,
        )),
        gpu_frame_ms_rounds: t_rounds,
        warmup_frames,
        mesh_warmup_frames,
        outliers,
        noisy: outliers as f64 > 0.05 * tetra_frames.len() as f64,
        work,
    })
}
