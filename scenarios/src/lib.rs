//! The `swarmsim` command line, as a library so tests can drive it.

pub mod bench;
pub mod catalogue;
pub mod cli;
pub mod recordings;
pub mod run;
pub mod seed_table;
pub mod table;
pub mod tune;

use std::process::ExitCode;

use swarmsim_engine::sim::Engine;

/// The engine with every shipped behaviour.
pub fn engine() -> Engine {
    Engine::new(swarmsim_behaviours::all_plugins())
}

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
