//! # swarmsim-runner
//!
//! What the `swarmsim` command line and the Python package run: each command
//! is a function of a plain configuration type ([`config`]), with no
//! argument parsing in it.

pub mod bench;
pub mod catalogue;
pub mod config;
pub mod error;
pub mod recordings;
pub mod run;
pub mod seed_table;
pub mod snapshot;
pub mod table;
pub mod thread_cpu;
pub mod tune;

pub use error::{Result, RunError};
use swarmsim_core::sim::Engine;

/// The engine with every shipped behaviour.
pub fn engine() -> Engine {
    Engine::new(swarmsim_behaviours::all_plugins())
}
