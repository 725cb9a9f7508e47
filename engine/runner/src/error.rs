//! The runner's error type: every crate's errors, plus what only a command
//! can get wrong.

use std::path::PathBuf;

use swarmsim_core::EngineError;
use swarmsim_optimise::OptimiseError;
use swarmsim_record::RecordError;

/// What can stop a command.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Loading, building or restoring the simulation.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// Writing or reading a recording.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// Setting up an optimiser.
    #[error(transparent)]
    Optimise(#[from] OptimiseError),
    /// An output folder or file could not be written.
    #[error("{}: {source}", path.display())]
    Output {
        /// The folder or file.
        path: PathBuf,
        /// What the file system said.
        #[source]
        source: std::io::Error,
    },
    /// A replay differs from its recording (the verdict was printed).
    #[error("the replay does not match the recording")]
    ReplayDiffers,
    /// Scenarios `validate` found problems in, each printed as it was found.
    #[error("{failed} of {checked} scenarios have problems (listed above)")]
    Invalid {
        /// Scenarios with problems.
        failed: usize,
        /// Scenarios checked.
        checked: usize,
        /// Whether the first problem was the user's input (it sets the exit code).
        bad_input: bool,
    },
    /// Bytes given as a snapshot that are not one this engine reads.
    #[error("{0}")]
    BadSnapshot(String),
    /// A chart could not be drawn.
    #[error(transparent)]
    Plot(#[from] swarmsim_plot::PlotError),
    /// A one-off system of a benchmark could not run.
    #[error("system failed: {0}")]
    System(#[from] bevy_ecs::system::RegisteredSystemError),
}

impl RunError {
    /// Whether the error is the user's input (exit code 2) rather than the machine's.
    pub fn is_bad_input(&self) -> bool {
        match self {
            RunError::Engine(e) => e.is_bad_input(),
            RunError::Record(e) => e.is_bad_input(),
            RunError::BadSnapshot(_) => true,
            RunError::Invalid { bad_input, .. } => *bad_input,
            _ => false,
        }
    }

    /// An output path that could not be written.
    pub fn output(path: &std::path::Path, source: std::io::Error) -> Self {
        RunError::Output {
            path: path.to_owned(),
            source,
        }
    }
}

/// The text a panic was raised with, when it was a string (as `panic!` makes it).
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> Option<String> {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
}

/// The runner's result type.
pub type Result<T, E = RunError> = std::result::Result<T, E>;
