//! `tetradisp bench`: the sweep, its report files and the report printed.

use std::path::PathBuf;

use crate::bench::{report, sweep};
use crate::cli::{check_validation, parse_size, preset_scene, values, Cli};
use crate::render::method::ModeChoice;
use crate::render::UploadMode;
use crate::{Error, Result};

#[derive(clap::Args)]
pub struct BenchArgs {
    #[arg(
        long,
        default_value = "half-donut,crater,head,earth",
        value_delimiter = ','
    )]
    pub presets: Vec<String>,
    /// Ray samples per fragment: N values and/or "auto" (adaptive, see --max-step).
    #[arg(long, default_value = "2,4,8,16", value_delimiter = ',')]
    pub samples: Vec<crate::scene::Samples>,
    /// With "auto" in --samples: the longest steps between samples (texels) to sweep.
    #[arg(long, default_value = "1", value_delimiter = ',')]
    pub max_steps: Vec<f32>,
    /// With N or "auto" in --samples: the regula falsi steps after the bracket to sweep
    /// (see `render --secant-steps`; default: the scene's own).
    #[arg(long, value_delimiter = ',')]
    pub secant_steps: Vec<u32>,
    /// Base-mesh subdivisions (plane: n × n quads; cylinder/sphere: n around × n/2 along);
    /// default: each preset's own.
    #[arg(long, value_delimiter = ',')]
    pub subdivisions: Vec<u32>,
    /// Image sizes WIDTHxHEIGHT.
    #[arg(long, default_value = "320x320", value_delimiter = ',', value_parser = parse_size)]
    pub sizes: Vec<(u32, u32)>,
    /// Shells: tight and/or loose.
    #[arg(long, default_value = "tight", value_delimiter = ',')]
    pub shells: Vec<String>,
    /// Multipliers of each preset's displacement scale (thicker shells).
    #[arg(long, default_value = "1", value_delimiter = ',')]
    pub scale_factors: Vec<f32>,
    /// tetra: how its triangles reach the GPU, staged and/or direct (the methods that read
    /// no upload take the first).
    #[arg(long, default_value = "staged", value_delimiter = ',', value_parser = values::upload())]
    pub uploads: Vec<UploadMode>,
    /// Shell mappings: affine (the paper) and/or smooth.
    #[arg(long, default_value = "affine", value_delimiter = ',', value_parser = values::mapping())]
    pub mappings: Vec<crate::shell::Mapping>,
    /// The smooth mapping's hand-over to neighbouring prisms, on|off (default on; see
    /// `render --handover`).
    #[arg(long, value_parser = clap::builder::BoolishValueParser::new(), value_name = "on|off")]
    pub handover: Option<bool>,
    /// Methods compared at equal error (names as `render --mode`, all, or default: each
    /// preset's own method, what `render` draws there with no --mode: the slab on a flat
    /// base, the traversal elsewhere), each sweeping its own quality knob: the ray-casting
    /// methods and prism --samples, tess --px-per-edge, pom --pom-steps.
    #[arg(long, default_value = "default", value_delimiter = ',',
          value_parser = values::method_all_or_default())]
    pub modes: Vec<ModeChoice>,
    /// tess: target projected lengths of a generated edge (pixels) to sweep.
    #[arg(long, default_value = "16,8,4", value_delimiter = ',')]
    pub px_per_edge: Vec<f32>,
    /// pom: most linear steps (at grazing incidence; a quarter of them at normal) to sweep.
    #[arg(long, default_value = "8,16,32,64", value_delimiter = ',')]
    pub pom_steps: Vec<u32>,
    /// pom: how it refines the bracket, secant and/or binary (see `render --pom-refine`).
    #[arg(long, default_value = "secant", value_delimiter = ',', value_parser = values::pom_refine())]
    pub pom_refines: Vec<crate::render::method::PomRefine>,
    /// Base-mesh refinement tolerances in units of s ("none": the preset's own mesh), e.g.
    /// none,0.001.
    #[arg(long, default_value = "none", value_delimiter = ',', value_parser = parse_refine)]
    pub refine_to: Vec<Option<f32>>,
    /// Views on the camera orbit (or on the --camera-path, at equal steps of its time).
    #[arg(long, default_value_t = 4)]
    pub views: usize,
    /// A camera flight (JSON keyframes, as `view --record-path` writes) instead of the orbit.
    #[arg(long)]
    pub camera_path: Option<std::path::PathBuf>,
    /// Frames drawn and dropped each time a configuration is switched in, in every round
    /// (each one warms up until steady once, before the rounds).
    #[arg(long, default_value_t = 1)]
    pub warmup: usize,
    /// Rounds: every configuration of a scene is timed once per round, in an order shuffled
    /// from --seed, so the host's drift hits all of them alike.
    /// 6: the fewest whose median interval reaches 95 % (`bench::interval`).
    #[arg(long, default_value_t = 6)]
    pub rounds: usize,
    /// Timed frames per view per round (views × frames × rounds per configuration).
    #[arg(long, default_value_t = 1)]
    pub frames: usize,
    /// The seed of the rounds' order (printed with the results).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Skip the references (timing only).
    #[arg(long)]
    pub no_errors: bool,
    /// Skip the work counts (the heat-map frame per view and configuration, about 0.6 s a
    /// configuration on lavapipe): the work columns say "—".
    #[arg(long)]
    pub no_work: bool,
    #[arg(long, default_value = "bench-out")]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

fn parse_refine(s: &str) -> std::result::Result<Option<f32>, String> {
    if s == "none" {
        return Ok(None);
    }
    match s.parse::<f32>() {
        Ok(e) if e.is_finite() && e > 0.0 => Ok(Some(e)),
        _ => Err(format!(
            "{s:?}: expected \"none\" or a positive number (units of s)"
        )),
    }
}

/// The sweep `a` describes, every value checked.
pub fn spec(a: &BenchArgs) -> Result<sweep::SweepSpec> {
    for p in &a.presets {
        preset_scene(p)?;
    }
    let loose = a
        .shells
        .iter()
        .map(|s| match s.as_str() {
            "tight" => Ok(false),
            "loose" => Ok(true),
            other => Err(Error::input(format!(
                "--shells {other:?}: expected tight or loose"
            ))),
        })
        .collect::<Result<Vec<_>>>()?;
    for &m in &a.max_steps {
        crate::scene::file::check_adaptive(m, crate::scene::file::DEFAULT_MAX_SAMPLES)
            .map_err(|e| Error::input(format!("--max-steps: {e}")))?;
    }
    for &k in &a.secant_steps {
        crate::scene::samples::check_secant_steps(k)
            .map_err(|e| Error::input(format!("--secant-steps: {e}")))?;
    }
    if a.subdivisions.contains(&0) {
        return Err(Error::input("--subdivisions must be positive"));
    }
    if let Some(f) = a
        .scale_factors
        .iter()
        .find(|f| !(f.is_finite() && **f != 0.0))
    {
        return Err(Error::input(format!(
            "--scale-factors {f}: factors must be finite and non-zero"
        )));
    }
    if let Some(p) = a.px_per_edge.iter().find(|p| !(p.is_finite() && **p > 0.0)) {
        return Err(Error::input(format!(
            "--px-per-edge {p}: must be a positive number of pixels"
        )));
    }
    if let Some(n) = a
        .pom_steps
        .iter()
        .find(|&&n| n == 0 || n > crate::render::method::POM_MAX_STEPS)
    {
        return Err(Error::input(format!(
            "--pom-steps {n}: must be within 1..={} (one step per texel along the largest \
             map's diagonal)",
            crate::render::method::POM_MAX_STEPS
        )));
    }
    if a.views == 0 {
        return Err(Error::input("--views must be at least 1"));
    }
    if a.frames == 0 || a.rounds == 0 {
        return Err(Error::input(
            "--frames and --rounds must be at least 1 (the timings are medians over the rounds' timed frames)",
        ));
    }
    for (what, empty) in [
        ("--presets", a.presets.is_empty()),
        ("--samples", a.samples.is_empty()),
        ("--sizes", a.sizes.is_empty()),
        ("--shells", loose.is_empty()),
        ("--scale-factors", a.scale_factors.is_empty()),
        ("--uploads", a.uploads.is_empty()),
        ("--mappings", a.mappings.is_empty()),
        ("--refine-to", a.refine_to.is_empty()),
        ("--modes", a.modes.is_empty()),
        ("--px-per-edge", a.px_per_edge.is_empty()),
        ("--pom-steps", a.pom_steps.is_empty()),
        ("--pom-refines", a.pom_refines.is_empty()),
    ] {
        if empty {
            return Err(Error::input(format!("{what} needs at least one value")));
        }
    }
    // Every scene variant the flags make must build, before any work: an error names the
    // flags that made it (a scale factor's scene error would otherwise name only the scene
    // key, after the configurations before it ran).
    let subdivisions: Vec<Option<u32>> = if a.subdivisions.is_empty() {
        vec![None]
    } else {
        a.subdivisions.iter().map(|&n| Some(n)).collect()
    };
    for p in &a.presets {
        for &sub in &subdivisions {
            for &f in &a.scale_factors {
                sweep::scene_variant(p, sub, a.sizes[0], false, f).map_err(|e| {
                    let sub = sub.map_or(String::new(), |n| format!(" --subdivisions {n}"));
                    Error::input(format!("--presets {p}{sub} --scale-factors {f}: {e}"))
                })?;
            }
        }
    }
    if let Some(m) = a.modes.iter().find_map(|m| match m {
        ModeChoice::One(m) if m.info().build.is_none() => Some(m),
        _ => None,
    }) {
        return Err(Error::input(format!(
            "--modes {m}: the bench sweeps the shell renderer's methods"
        )));
    }
    Ok(sweep::SweepSpec {
        camera_path: a
            .camera_path
            .as_deref()
            .map(crate::scene::camera_path::CameraPath::load)
            .transpose()?,
        presets: a.presets.clone(),
        samples: a.samples.clone(),
        max_steps: a.max_steps.clone(),
        secant_steps: a.secant_steps.clone(),
        subdivisions: a.subdivisions.clone(),
        sizes: a.sizes.clone(),
        loose,
        scale_factors: a.scale_factors.clone(),
        uploads: a.uploads.clone(),
        mappings: a.mappings.clone(),
        handover: a.handover,
        refine_to: a.refine_to.clone(),
        modes: a.modes.clone(),
        px_per_edge: a.px_per_edge.clone(),
        pom_steps: a.pom_steps.clone(),
        pom_refines: a.pom_refines.clone(),
        views: a.views,
        rounds: crate::bench::rounds::RoundSpec {
            rounds: a.rounds,
            frames: a.frames,
            switch_in: a.warmup,
            seed: a.seed,
        },
        errors: !a.no_errors,
        work: !a.no_work,
    })
}

pub fn run(cli: &Cli, a: &BenchArgs) -> Result<()> {
    let spec = spec(a)?;
    crate::cli::output::folder(&a.out, "--out")?;
    let device = cli.device()?;
    let environment = crate::bench::environment::Environment::of(&device);
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(spec.configurations() as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let t0 = std::time::Instant::now();
    let results = sweep::run(&device, &spec, |r| {
        bar.set_message(format!(
            "{} {} {:.1} ms",
            r.preset,
            r.sampling(),
            r.gpu_frame_ms_median
        ));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    check_validation(&device)?;
    let wall = t0.elapsed().as_secs_f64();
    report::write_all(&a.out, &spec, &device.info, &environment, &results, wall)?;
    let md = a.out.join("report.md");
    crate::say_inline!(
        "{}",
        std::fs::read_to_string(&md).map_err(|e| Error::file(&md, e))?
    );
    crate::say!(
        "\nwrote {}/results.json, results.csv, report.md, plot.{{svg,png}}, plot_smooth.{{svg,png}} in {wall:.0} s",
        a.out.display()
    );
    Ok(())
}
