//! What an environment refuses.

use swarmsim_core::EngineError;

/// Why an environment cannot be built or stepped.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The scenario does not load or build.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The scenario has no robot an outside controller drives.
    #[error("{file}: no robot has `behaviour = {{ type = \"external\" }}`, so there is no agent to control")]
    NoAgents {
        /// The scenario.
        file: String,
    },
    /// Actions, ids or settings that do not fit the environment.
    #[error("{0}")]
    BadInput(String),
}

impl EnvError {
    /// Whether the error is the caller's input rather than the machine's.
    pub fn is_bad_input(&self) -> bool {
        match self {
            EnvError::Engine(e) => e.is_bad_input(),
            EnvError::NoAgents { .. } | EnvError::BadInput(_) => true,
        }
    }
}
