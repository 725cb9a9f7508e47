//! # swarmsim
//!
//! The `swarmsim` command line: clap turns the flags into the runner's plain
//! configuration types ([`swarmsim_runner::config`]), and the runner does the
//! work. A library as well as a binary, so that tests can drive it.

pub mod cli;

use std::process::ExitCode;

/// Exit code for bad input (scenario, flags, files).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for failures that are not the input's fault (disk full, ...).
pub const EXIT_FAILURE: u8 = 1;

/// Runs the command line with `args` (including the program name).
pub fn main_with(args: impl IntoIterator<Item = std::ffi::OsString>) -> ExitCode {
    let cli = match <cli::Cli as clap::Parser>::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_BAD_INPUT } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match cli::dispatch(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_bad_input() { EXIT_BAD_INPUT } else { EXIT_FAILURE })
        }
    }
}
