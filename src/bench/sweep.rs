//! `tetradisp bench`: sweeps configurations over a deterministic orbit of views, times them
//! with the frame loop, and measures every configuration's error against both references.

use std::sync::Arc;

use glam::{Quat, Vec3};
use serde::Serialize;

pub use crate::bench::knob::{Knob, SampleRule};
use crate::bench::references::{references, smooth_references, summarize};
use crate::bench::stats::median_p95;
use crate::bench::work::WorkCounts;
use crate::gpu::Device;
use crate::render::frame_loop::FrameLoop;
use crate::render::method::{KnobKind, MethodId, ModeChoice, Opt};
use crate::render::FrameView;
use crate::render::{RenderOptions, ShellRenderer, UploadMode};
use crate::scene::{presets, Samples, Scene};
use crate::shell::Mapping;
use crate::{Error, Result};

#[derive(Clone, Debug)]
pub struct SweepSpec {
    pub presets: Vec<String>,
    /// A camera flight instead of the orbit: `views` cameras at equal steps of its time.
    pub camera_path: Option<crate::scene::camera_path::CameraPath>,
    pub samples: Vec<Samples>,
    /// Longest steps (texels) the adaptive entries of `samples` sweep over.
    pub max_steps: Vec<f32>,
    /// Regula falsi steps the N and auto entries of `samples` sweep over.
    pub secant_steps: Vec<u32>,
    /// Base-mesh subdivisions; empty = each preset's own.
    pub subdivisions: Vec<u32>,
    pub sizes: Vec<(u32, u32)>,
    pub loose: Vec<bool>,
    /// Multipliers of each preset's displacement scale (shell thickness).
    pub scale_factors: Vec<f32>,
    /// How tetra's triangles reach the GPU (swept for the methods that read it).
    pub uploads: Vec<UploadMode>,
    /// Mappings of the shell (affine: the paper; smooth: through each prism's smooth shell).
    pub mappings: Vec<Mapping>,
    /// The smooth mapping's hand-over (`RenderOptions::handover`); None: the default (on).
    pub handover: Option<bool>,
    /// Base-mesh refinement tolerances (units of s); None: the preset's mesh as it is.
    pub refine_to: Vec<Option<f32>>,
    /// The methods compared (`render::method::METHODS`; `all` and `default` resolved per
    /// scene, [`SweepSpec::methods`]), each sweeping its own knob: the ray-casting ones and
    /// prism `samples`, tess `px_per_edge`, pom `pom_steps`.
    pub modes: Vec<ModeChoice>,
    pub px_per_edge: Vec<f32>,
    pub pom_steps: Vec<u32>,
    /// pom's refinements of its bracket (one secant step, or bisections).
    pub pom_refines: Vec<crate::render::method::PomRefine>,
    pub views: usize,
    /// The timed rounds (`bench::rounds`).
    pub rounds: crate::bench::rounds::RoundSpec,
    /// Measure errors against the references (the costly part).
    pub errors: bool,
    /// Count each configuration's work (`bench::work`: one heat-map frame per view).
    pub work: bool,
}

/// Error of one configuration against one reference, averaged over the views (max: the
/// largest over all views).
#[derive(Clone, Debug, Default, Serialize)]
pub struct ErrorSummary {
    pub coverage_mismatch_pct: f64,
    /// Interior holes (reference hit, test background, all eight neighbours hit), summed
    /// over the views.
    pub holes: usize,
    pub depth_mean: f64,
    pub depth_p99: f64,
    /// p99 over the union of covered pixels, a miss counted as s (`metrics::union_p99`),
    /// over s.
    pub depth_p99_union_rel: f64,
    pub depth_max: f64,
    /// Mean depth error divided by the displacement scale s.
    pub depth_mean_rel: f64,
    /// Mean and p99 over the pixels away from depth edges (`metrics::OFF_EDGE`), over s.
    pub off_edge_mean_rel: f64,
    pub off_edge_p99_rel: f64,
    pub flip_mean: f64,
    pub psnr_db: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct ConfigResult {
    pub preset: String,
    /// Displacement scale s used (the preset's times the sweep's factor).
    pub scale: f32,
    /// The ray's sampling rule (tetra and prism; the frame's, unused, for tess and pom).
    pub samples: Samples,
    /// The adaptive rule's longest step (texels), when `samples` is auto.
    pub max_step: f32,
    /// Regula falsi steps after the bracket (N and auto).
    pub secant_steps: u32,
    /// The method, and its quality knob in words ("N=4", "8 px/edge", "8–32 steps").
    pub mode: MethodId,
    pub quality: String,
    pub subdivisions: String,
    pub width: u32,
    pub height: u32,
    pub shell: &'static str,
    pub upload: UploadMode,
    pub mapping: Mapping,
    /// The refinement tolerance (units of s), when the base mesh was refined.
    pub refine_to: Option<f32>,
    pub base_triangles: usize,
    pub tetrahedra: usize,
    pub pt_triangles_mean: f64,
    pub gpu_frame_ms_median: f64,
    pub gpu_frame_ms_p95: f64,
    pub gpu_upload_ms_median: f64,
    pub gpu_draw_ms_median: f64,
    pub gpu_draw_ms_p95: f64,
    /// 0 for a configuration that shades its hits in the ray cast (no resolve pass).
    pub gpu_resolve_ms_median: f64,
    pub cpu_decompose_ms_median: f64,
    pub fragment_invocations_mean: f64,
    pub fragments_per_covered_pixel: f64,
    /// The heat-map counters over one counted frame per view (None for a method without
    /// them): samples and texel fetches per covered pixel, the work the equal-error tables
    /// rank beside the time.
    pub work: Option<WorkCounts>,
    pub vs_exact: Option<ErrorSummary>,
    pub vs_smooth: Option<ErrorSummary>,
    /// Exact reference (of this row's mapping and mesh) against the smooth-shell reference
    /// of the preset's own mesh: the mapping's own distortion (independent of N; repeated
    /// per row).
    pub tetra_distortion: Option<ErrorSummary>,
    /// Rounds, each round's median GPU frame (what `tetradisp diff` resamples), and the
    /// frame's 95 % interval over them (`bench::interval::median_interval`).
    pub rounds: usize,
    pub gpu_frame_ms_rounds: Vec<f64>,
    pub gpu_frame_ms_interval: (f64, f64),
    /// Frames run before timing until steady (`bench::perf::warm_up`).
    pub warmup_frames: usize,
    /// Timed frames beyond Tukey's far fence, and whether they are more than 5 %.
    pub outliers: usize,
    pub noisy: bool,
}

impl Default for ConfigResult {
    fn default() -> Self {
        Self {
            preset: String::new(),
            scale: 0.0,
            samples: Samples::Fixed(4),
            max_step: crate::scene::file::DEFAULT_MAX_STEP,
            secant_steps: 0,
            mode: MethodId::Tetra,
            quality: String::new(),
            subdivisions: String::new(),
            width: 0,
            height: 0,
            shell: "tight",
            upload: UploadMode::Staged,
            mapping: Mapping::Affine,
            refine_to: None,
            base_triangles: 0,
            tetrahedra: 0,
            pt_triangles_mean: 0.0,
            gpu_frame_ms_median: 0.0,
            gpu_frame_ms_p95: 0.0,
            gpu_upload_ms_median: 0.0,
            gpu_draw_ms_median: 0.0,
            gpu_draw_ms_p95: 0.0,
            gpu_resolve_ms_median: 0.0,
            cpu_decompose_ms_median: 0.0,
            fragment_invocations_mean: 0.0,
            fragments_per_covered_pixel: 0.0,
            work: None,
            vs_exact: None,
            vs_smooth: None,
            tetra_distortion: None,
            rounds: 0,
            gpu_frame_ms_rounds: Vec::new(),
            gpu_frame_ms_interval: (f64::NAN, f64::NAN),
            warmup_frames: 0,
            outliers: 0,
            noisy: false,
        }
    }
}

impl ConfigResult {
    /// The quality setting in words: "4" (fixed N), "auto/1" (adaptive, max step in
    /// texels), or a baseline's own knob ("tess 8 px/edge").
    pub fn sampling(&self) -> String {
        if self.mode.info().knob != KnobKind::Samples || self.mode == MethodId::Prism {
            return format!("{} {}", self.mode, self.quality);
        }
        SampleRule {
            samples: self.samples,
            max_step: self.max_step,
            secant_steps: self.secant_steps,
        }
        .describe()
    }

    /// The shell's geometry in words: "affine", "smooth", "affine, refined to 0.001".
    pub fn shape(&self) -> String {
        match self.refine_to {
            None => self.mapping.to_string(),
            Some(e) => format!("{}, refined to {e}", self.mapping),
        }
    }
}

/// The camera orbit: the preset's eye turned about the up axis through the target, in
/// `n` equal steps (view 0 is the preset's own camera).
pub fn orbit(view: &FrameView, n: usize) -> Vec<FrameView> {
    let target = Vec3::from(view.camera.target);
    let up = Vec3::from(view.camera.up).normalize();
    (0..n)
        .map(|k| {
            let q = Quat::from_axis_angle(up, std::f32::consts::TAU * k as f32 / n as f32);
            let mut v = *view;
            v.camera.eye = (target + q * (Vec3::from(view.camera.eye) - target)).into();
            v
        })
        .collect()
}

impl SweepSpec {
    /// Configurations the sweep runs (the progress total). Builds each scene variant's
    /// scene (not its shell) to resolve `default`; a variant that fails to build counts 0
    /// (`run` reports its error).
    pub fn configurations(&self) -> usize {
        let mut total = 0;
        for name in &self.presets {
            for sub in self.subdivision_list() {
                for &factor in &self.scale_factors {
                    let Ok(mut scene) = scene_variant(name, sub, self.sizes[0], false, factor)
                    else {
                        continue;
                    };
                    for &mapping in &self.mappings {
                        scene.desc.shell.mapping = mapping;
                        total += self
                            .methods(&scene)
                            .into_iter()
                            .map(|method| self.knobs(method, mapping).len())
                            .sum::<usize>();
                    }
                }
            }
        }
        total * self.sizes.len() * self.loose.len() * self.refine_to.len()
    }

    /// The methods `modes` gives `scene` (its mapping set): `all` the shell renderer's methods
    /// that render the scene (the bench's errors are against the scene's references),
    /// `default` the scene's own.
    pub fn methods(&self, scene: &Scene) -> Vec<MethodId> {
        ModeChoice::methods_for(&self.modes, scene, |m| {
            m.info().build.is_some() && m.info().renders_scene
        })
    }

    /// The subdivisions swept: each preset's own (None) where the list is empty.
    fn subdivision_list(&self) -> Vec<Option<u32>> {
        if self.subdivisions.is_empty() {
            vec![None]
        } else {
            self.subdivisions.iter().map(|&n| Some(n)).collect()
        }
    }

    /// The (upload, knob) settings `method` sweeps under `mapping`: its own knob (the
    /// sampling rules, px/edge or pom steps), and every upload where it reads the upload.
    pub fn knobs(&self, method: MethodId, mapping: Mapping) -> Vec<(UploadMode, Knob)> {
        let info = method.info();
        let knobs: Vec<Knob> = match info.knob {
            KnobKind::Samples => self
                .sample_rules()
                .into_iter()
                .filter(|rule| supported(rule.samples, mapping))
                .map(Knob::Samples)
                .collect(),
            KnobKind::PxPerEdge => self
                .px_per_edge
                .iter()
                .map(|&p| Knob::PxPerEdge(p))
                .collect(),
            KnobKind::PomSteps => self
                .pom_refines
                .iter()
                .flat_map(|&r| self.pom_steps.iter().map(move |&p| Knob::PomSteps(p, r)))
                .collect(),
            KnobKind::None => Vec::new(),
        };
        let uploads: &[UploadMode] = if info.accepts(Opt::Upload) {
            &self.uploads
        } else {
            &self.uploads[..1]
        };
        uploads
            .iter()
            .flat_map(|&u| knobs.iter().map(move |&k| (u, k)))
            .collect()
    }

    /// Every sampling configuration: each fixed N once per secant step count, "auto" once
    /// per max step and secant step count, exact once.
    pub fn sample_rules(&self) -> Vec<SampleRule> {
        let default_step = crate::scene::file::DEFAULT_MAX_STEP;
        let secant: &[u32] = if self.secant_steps.is_empty() {
            &[crate::scene::samples::DEFAULT_SECANT_STEPS]
        } else {
            &self.secant_steps
        };
        let mut out = Vec::new();
        for &samples in &self.samples {
            let steps: &[f32] = match samples {
                Samples::Auto => &self.max_steps,
                _ => std::slice::from_ref(&default_step),
            };
            for &max_step in steps {
                let secant: &[u32] = if samples == Samples::Exact {
                    &[0]
                } else {
                    secant
                };
                out.extend(secant.iter().map(|&secant_steps| SampleRule {
                    samples,
                    max_step,
                    secant_steps,
                }));
            }
        }
        out
    }
}

/// The exact intersection solves the affine map's quadratic per cell; under the smooth
/// mapping there is none (the renderer refuses the pair), so the sweep skips it.
fn supported(samples: Samples, mapping: Mapping) -> bool {
    !(samples == Samples::Exact && mapping == Mapping::Smooth)
}

/// A preset as one configuration of the sweep draws it.
pub fn scene_variant(
    name: &str,
    subdivisions: Option<u32>,
    size: (u32, u32),
    loose: bool,
    scale_factor: f32,
) -> Result<Scene> {
    let mut desc = presets::lookup(name)?;
    if let Some(n) = subdivisions {
        desc = desc.with_subdivisions(n);
    }
    desc.render.width = size.0;
    desc.render.height = size.1;
    desc.shell.loose = loose;
    if let Some(d) = desc.displacement.as_mut() {
        d.scale *= scale_factor;
    }
    Ok(desc.build(name, std::path::Path::new("."))?)
}

/// Runs the sweep; `progress` is called once per finished configuration. Per scene variant
/// the shell, textures and renderer are built once; N and the upload mode change between
/// configurations without rebuilding anything but a new pipeline variant.
pub fn run(
    device: &Arc<Device>,
    spec: &SweepSpec,
    mut progress: impl FnMut(&ConfigResult),
) -> Result<Vec<ConfigResult>> {
    let mut results = Vec::new();
    for name in &spec.presets {
        for sub in spec.subdivision_list() {
            for &size in &spec.sizes {
                for (&loose, &factor) in spec
                    .loose
                    .iter()
                    .flat_map(|l| spec.scale_factors.iter().map(move |f| (l, f)))
                {
                    let preset_scene = scene_variant(name, sub, size, loose, factor)?;
                    let base = FrameView::from_scene(&preset_scene);
                    let views = match &spec.camera_path {
                        Some(path) => path
                            .sample(spec.views.max(1))
                            .into_iter()
                            .map(|camera| FrameView { camera, ..base })
                            .collect(),
                        None => orbit(&base, spec.views.max(1)),
                    };
                    // The smooth reference is the preset mesh's smooth shell, whatever
                    // mapping or refinement a row renders it with.
                    let smooth_refs = if spec.errors {
                        Some(smooth_references(device, &preset_scene, &views)?)
                    } else {
                        None
                    };
                    for (&mapping, &refine_to) in spec
                        .mappings
                        .iter()
                        .flat_map(|m| spec.refine_to.iter().map(move |e| (m, e)))
                    {
                        let mut scene = preset_scene.clone();
                        scene.desc.shell.mapping = mapping;
                        if let Some(e) = refine_to {
                            scene
                                .refine(e)
                                .map_err(|m| Error::input(format!("--refine-to {m}")))?;
                        }
                        let refs = match &smooth_refs {
                            Some(smooth) => Some(references(&scene, &views, smooth.clone())?),
                            None => None,
                        };
                        // Every method's renderer of this scene, built once; each
                        // configuration's errors measured untimed, then all of them timed
                        // in interleaved rounds (`bench::rounds`).
                        let mut fl = FrameLoop::new(device, size.0, size.1)?;
                        let mut renderers = Vec::new();
                        let mut pending = Vec::new();
                        for method in spec.methods(&scene) {
                            if let Err(why) = (method.info().applies)(&scene) {
                                eprintln!("note: bench: --mode {method} skips {name}: {why}");
                                continue;
                            }
                            // The bench times the whole frame, decomposition included, also
                            // where a view repeats over its frames.
                            let mut options = RenderOptions {
                                reuse: false,
                                method,
                                ..RenderOptions::for_device(device)
                            };
                            if let Some(h) = spec.handover {
                                options.handover = h;
                            }
                            let mut r =
                                ShellRenderer::for_scene(device, &fl, &scene, options, false)?
                                    .ok_or_else(|| {
                                        Error::input(format!("{name} has no displacement"))
                                    })?;
                            for (upload, knob) in spec.knobs(method, mapping) {
                                r.set_upload(upload);
                                let rule = knob.apply(&mut r, &views[0]);
                                let m = crate::bench::measure::measure(
                                    &mut fl,
                                    &mut r,
                                    &views,
                                    rule,
                                    refs.as_ref(),
                                    scene.scale() as f64,
                                    spec.work,
                                )?;
                                let res = ConfigResult {
                                    preset: name.clone(),
                                    scale: scene.scale(),
                                    samples: rule.samples,
                                    max_step: rule.max_step,
                                    secant_steps: rule.secant_steps,
                                    mode: method,
                                    quality: knob.describe(),
                                    subdivisions: sub.map_or("preset".into(), |s| s.to_string()),
                                    width: size.0,
                                    height: size.1,
                                    shell: if loose { "loose" } else { "tight" },
                                    upload,
                                    mapping,
                                    refine_to,
                                    base_triangles: scene.mesh.triangles.len(),
                                    tetrahedra: r.shell.tetrahedra.len(),
                                    vs_exact: refs
                                        .as_ref()
                                        .map(|_| summarize(&m.exact, scene.scale() as f64)),
                                    vs_smooth: refs
                                        .as_ref()
                                        .map(|_| summarize(&m.smooth, scene.scale() as f64)),
                                    tetra_distortion: refs.as_ref().map(|r| r.distortion.clone()),
                                    ..m.timing
                                };
                                let config_views: Vec<FrameView> =
                                    views.iter().map(|v| rule.on(v)).collect();
                                pending.push((
                                    res,
                                    (upload, knob),
                                    crate::bench::rounds::Config {
                                        renderer: renderers.len(),
                                        views: config_views,
                                    },
                                ));
                            }
                            renderers.push(r);
                        }
                        let configs: Vec<_> = pending.iter().map(|p| &p.2).cloned().collect();
                        let switches: Vec<_> = pending.iter().map(|p| p.1).collect();
                        let timed = crate::bench::rounds::interleaved(
                            &mut fl,
                            &mut renderers,
                            &configs,
                            &spec.rounds,
                            |i, r: &mut ShellRenderer| {
                                let (upload, knob) = switches[i];
                                r.set_upload(upload);
                                knob.apply(r, &configs[i].views[0]);
                            },
                        )?;
                        for ((mut res, _, _), t) in pending.into_iter().zip(timed) {
                            fill_timing(&mut res, &t);
                            progress(&res);
                            results.push(res);
                        }
                    }
                }
            }
        }
    }
    Ok(results)
}

/// The timing fields of `res` from its rounds: medians over every timed frame (p95 beside
/// them), the frame's interval over the rounds' medians.
fn fill_timing(res: &mut ConfigResult, t: &crate::bench::rounds::Timed) {
    let m = |f: &dyn Fn(&crate::gpu::timing::FrameReport) -> Option<f64>| {
        median_p95(&t.frames.iter().filter_map(f).collect::<Vec<_>>())
    };
    let (frame, frame95) = m(&|r| r.gpu_ms("frame"));
    let (draw, draw95) = m(&|r| r.gpu_ms("draw"));
    res.gpu_frame_ms_median = frame;
    res.gpu_frame_ms_p95 = frame95;
    res.gpu_upload_ms_median = m(&|r| r.gpu_ms("upload")).0;
    res.gpu_draw_ms_median = draw;
    res.gpu_draw_ms_p95 = draw95;
    // 0 where the hits were shaded in the ray cast (`--shading`): no resolve pass ran.
    res.gpu_resolve_ms_median = m(&|r| r.gpu_ms("resolve").or(Some(0.0))).0;
    res.cpu_decompose_ms_median = m(&|r| r.cpu_ms("decompose").or(Some(0.0))).0;
    res.rounds = t.round_medians.len();
    res.gpu_frame_ms_interval = t.interval();
    res.gpu_frame_ms_rounds = t.round_medians.clone();
    res.warmup_frames = t.warmup_frames;
    res.outliers = t.outliers();
    res.noisy = t.noisy();
}
