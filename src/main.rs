//! The `tetradisp` command: parses the arguments, runs the command (`tetradisp::cli`), and
//! maps errors to exit codes (2: the user's input, 1: a failure while running).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // Rust ignores SIGPIPE, so `tetradisp compare … | head` panicked in println! once head
    // closed the pipe; the default action ends the process quietly, as a Unix tool should.
    #[cfg(unix)]
    // SAFETY: called first in main, before any thread exists; SIG_DFL is a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = tetradisp::cli::Cli::parse();
    match tetradisp::cli::run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
