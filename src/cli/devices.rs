//! `tetradisp devices`: every Vulkan device and what the project depends on.

use crate::cli::Cli;
use crate::gpu::{self, GpuError};
use crate::{Error, Result};

pub fn run(cli: &Cli, json: bool) -> Result<()> {
    let instance = gpu::instance::Instance::new(&cli.device_options().instance)?;
    let list = gpu::device::enumerate(&instance)?;
    if list.is_empty() {
        return Err(GpuError::NoDevice.into());
    }
    let chosen = gpu::device::choose(&list, cli.device).ok();
    if json {
        let infos: Vec<_> = list.iter().map(|(_, i)| i).collect();
        let text = serde_json::to_string_pretty(&infos)
            .map_err(|e| Error::Runtime(format!("device list: {e}")))?;
        crate::say!("{text}");
        return Ok(());
    }
    for (_, d) in &list {
        let mark = if Some(d.index) == chosen { "*" } else { " " };
        crate::say!(
            "{mark}[{}] {} ({}, Vulkan {})",
            d.index,
            d.name,
            d.device_type,
            d.api_version
        );
        crate::say!(
            "     driver                 {} — {}",
            d.driver_name,
            d.driver_info
        );
        crate::say!("     timestampPeriod        {} ns", d.timestamp_period);
        crate::say!("     timestampValidBits     {}", d.timestamp_valid_bits);
        crate::say!("     pipeline statistics    {}", d.pipeline_statistics);
        crate::say!("     geometry shader        {}", d.geometry_shader);
        crate::say!("     tessellation shader    {}", d.tessellation_shader);
        crate::say!("     wireframe (non-solid)  {}", d.fill_mode_non_solid);
        crate::say!(
            "     max fragment inputs    {} components",
            d.max_fragment_input_components
        );
        crate::say!(
            "     max push constants     {} bytes",
            d.max_push_constants_size
        );
        crate::say!(
            "     memory types           {} ({})",
            d.memory_types,
            if d.unified_memory {
                "unified: all device-local + host-visible"
            } else {
                "discrete"
            }
        );
        if !d.usable {
            crate::say!("     (not usable: needs Vulkan 1.3 and a graphics queue)");
        }
    }
    Ok(())
}
