//! `tetradisp stress`: the stress suite at full size, validation on; a table of every case.

use std::path::PathBuf;

use crate::cli::Cli;
use crate::diagnose::stress;
use crate::gpu::{Device, DeviceOptions, InstanceOptions};
use crate::{Error, Result};

#[derive(clap::Args)]
pub struct StressArgs {
    /// Image side of the square cases.
    #[arg(long, default_value_t = 500)]
    pub size: u32,
    /// Folder for the cases' scene files (kept for reproduction).
    #[arg(long, default_value = "stress-out")]
    pub out: PathBuf,
}

pub fn run(cli: &Cli, args: &StressArgs) -> Result<()> {
    if !(1..=4096).contains(&args.size) {
        return Err(Error::input("--size must be within 1..=4096"));
    }
    // The cases write their scene files there: a file in its place would fail every case.
    crate::cli::output::folder(&args.out, "--out")?;
    let device = Device::new(&DeviceOptions {
        instance: InstanceOptions {
            validation: true,
            modes: cli.validate.clone().unwrap_or_default(),
            echo_messages: false,
            surface_extensions: Vec::new(),
        },
        device_index: cli.device,
        switches: cli.switches(),
        swapchain: false,
    })?;
    crate::say!("| case | expected | result | ms |");
    crate::say!("|---|---|---|---:|");
    let results = stress::run_all(&device, args.size, &args.out, |r| {
        crate::say!(
            "| {} | {:?} | {} {} | {:.0} |",
            r.name,
            r.expect,
            if r.passed { "PASS" } else { "FAIL" },
            r.outcome.replace('|', "/"),
            r.ms
        );
    });
    let failed = results.iter().filter(|r| !r.passed).count();
    crate::say!(
        "\n{} cases, {} passed, {failed} failed; scene files in {}",
        results.len(),
        results.len() - failed,
        args.out.display()
    );
    if failed > 0 {
        return Err(Error::Runtime(format!("{failed} stress cases failed")));
    }
    Ok(())
}
