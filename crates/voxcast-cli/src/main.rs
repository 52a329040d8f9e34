//! `voxcast`: render, benchmark and inspect volume scenes from the command line.

use std::process::ExitCode;

fn main() -> ExitCode {
    // Rust ignores SIGPIPE, so printing into a closed pipe (`voxcast info … | head`) would
    // panic; a command-line tool ends quietly instead, as `cat` does.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to the default before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    ExitCode::from(voxcast_cli::run_from_args(std::env::args_os()))
}
