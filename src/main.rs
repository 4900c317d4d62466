//! The `tetradisp` command: parses the arguments, runs the command (`tetradisp::cli`), and
//! maps errors to exit codes (2: the user's input, 1: a failure while running).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // SIGPIPE stays ignored (Rust's default): `tetradisp … | head -1` must still write the
    // files it was asked for, and the output macros (`say!`) drop what a closed stdout
    // refuses. SIGINT and SIGTERM remove unfinished outputs before the process ends.
    #[cfg(unix)]
    tetradisp::cli::output::clean_up_on_signals();
    let cli = tetradisp::cli::Cli::parse();
    match tetradisp::cli::run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
