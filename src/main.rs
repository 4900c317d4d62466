//! The `tetradisp` command: parses the arguments, runs the command (`tetradisp::cli`), and
//! maps errors to exit codes (2: the user's input, 1: a failure while running).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = tetradisp::cli::Cli::parse();
    match tetradisp::cli::run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
