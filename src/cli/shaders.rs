//! `tetradisp shaders`: the SPIR-V the project embeds (`--dump-spirv DIR`) and what the
//! driver made of each pipeline (`--stats`: VK_KHR_pipeline_executable_properties, with the
//! internal representations where the driver offers them).

use std::ffi::CStr;
use std::path::PathBuf;

use ash::vk;

use crate::cli::{check_validation, load_scene, Cli, SceneArgs};
use crate::gpu::{shaders, Device};
use crate::render::frame_loop::FrameLoop;
use crate::render::FrameView;
use crate::render::{RenderOptions, ShellRenderer};
use crate::{Error, Result};

#[derive(clap::Args)]
pub struct ShadersArgs {
    /// Write every shader's SPIR-V (as embedded, before specialisation) to DIR/<name>.spv.
    #[arg(long, value_name = "DIR")]
    pub dump_spirv: Option<PathBuf>,
    /// Build the scene's ray-cast pipelines and print each executable's statistics.
    #[arg(long)]
    pub stats: bool,
    /// With --stats: also print the internal representations the driver offers.
    #[arg(long)]
    pub ir: bool,
    #[command(flatten)]
    pub scene: SceneArgs,
}

pub fn run(cli: &Cli, args: &ShadersArgs) -> Result<()> {
    if args.dump_spirv.is_none() && !args.stats {
        return Err(Error::input("give --dump-spirv DIR and/or --stats"));
    }
    if args.ir && !args.stats {
        return Err(Error::input("--ir prints with --stats: give both"));
    }
    // The scene first: a bad --preset must fail before the SPIR-V folder is written.
    // The scene first: a bad --preset must not leave the folder behind.
    let scene = if args.stats {
        Some(load_scene(&args.scene, "crater")?)
    } else {
        None
    };
    if let Some(dir) = &args.dump_spirv {
        crate::cli::output::folder(dir, "--dump-spirv")?;
    }
    if let Some(dir) = &args.dump_spirv {
        // All or none, as every command's outputs (`cli::output::Outputs`).
        let mut files = crate::cli::output::Outputs::default();
        for (name, spirv) in shaders::ALL {
            let path = dir.join(format!("{name}.spv"));
            std::fs::write(files.temp(&path), spirv)
                .map_err(|e| Error::file(&path, format!("writing: {e}")))?;
        }
        files.commit()?;
        crate::say!(
            "{} shaders written to {} (disassemble with spirv-dis)",
            shaders::ALL.len(),
            dir.display()
        );
    }
    if let Some(scene) = scene {
        let device = cli.device()?;
        stats(&device, &scene, args.ir)?;
        check_validation(&device)?;
    }
    Ok(())
}

fn stats(device: &std::sync::Arc<Device>, scene: &crate::scene::Scene, ir: bool) -> Result<()> {
    let Some(ext) = device.executable_properties.as_ref() else {
        crate::say!(
            "{} ({}) does not offer VK_KHR_pipeline_executable_properties: no executable \
             statistics from this driver (the SPIR-V is available with --dump-spirv)",
            device.info.name,
            device.info.driver_info
        );
        return Ok(());
    };
    device.capture_executables();
    let view = FrameView::from_scene(scene);
    let mut frames = FrameLoop::new(device, view.width, view.height)?;
    let mut renderer = ShellRenderer::for_scene(
        device,
        &frames,
        scene,
        RenderOptions::for_device(device),
        false,
    )?
    .ok_or_else(|| Error::input(format!("scene {} has no displacement", scene.name)))?;
    // One frame builds the resolve pipeline too.
    frames.render_one(&mut renderer, &view)?;
    let text = |c: &[std::ffi::c_char]| {
        // SAFETY: Vulkan's fixed-size strings are NUL-terminated.
        unsafe { CStr::from_ptr(c.as_ptr()) }
            .to_string_lossy()
            .into_owned()
    };
    for (name, pipeline) in device.captured_pipelines() {
        crate::say!("pipeline {name}");
        let info = vk::PipelineInfoKHR::default().pipeline(pipeline);
        // SAFETY: the pipeline is alive (its renderer is) and was created with the capture
        // flags on a device with the extension enabled.
        let executables = unsafe { ext.get_pipeline_executable_properties(&info) }
            .map_err(crate::gpu::GpuError::from)?;
        for (i, e) in executables.iter().enumerate() {
            crate::say!(
                "  executable {i}: {} — {} (subgroup {})",
                text(&e.name),
                text(&e.description),
                e.subgroup_size
            );
            let exe = vk::PipelineExecutableInfoKHR::default()
                .pipeline(pipeline)
                .executable_index(i as u32);
            // SAFETY: as above, for an executable index the driver listed.
            let statistics = unsafe { ext.get_pipeline_executable_statistics(&exe) }
                .map_err(crate::gpu::GpuError::from)?;
            for s in &statistics {
                // SAFETY: the union member is the one `format` names.
                let value = unsafe {
                    match s.format {
                        vk::PipelineExecutableStatisticFormatKHR::BOOL32 => {
                            (s.value.b32 != 0).to_string()
                        }
                        vk::PipelineExecutableStatisticFormatKHR::INT64 => s.value.i64.to_string(),
                        vk::PipelineExecutableStatisticFormatKHR::UINT64 => s.value.u64.to_string(),
                        vk::PipelineExecutableStatisticFormatKHR::FLOAT64 => {
                            s.value.f64.to_string()
                        }
                        _ => "?".into(),
                    }
                };
                crate::say!(
                    "    {:32} {value:>12}  {}",
                    text(&s.name),
                    text(&s.description)
                );
            }
            if ir {
                // SAFETY: as above.
                let reps = unsafe { ext.get_pipeline_executable_internal_representations(&exe) };
                match reps {
                    Ok(reps) => {
                        for r in &reps {
                            crate::say!(
                                "    -- {} ({} bytes{})",
                                text(&r.name),
                                r.data_size,
                                if r.is_text == vk::TRUE { ", text" } else { "" }
                            );
                        }
                    }
                    Err(e) => crate::say!("    internal representations: {e}"),
                }
            }
        }
    }
    Ok(())
}
