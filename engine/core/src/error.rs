//! The core's error types.

use std::fmt;

/// One problem in a scenario, located in its file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Issue {
    /// The field, as a path such as `robots[2].start`.
    pub field: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What is wrong, and what would be right.
    pub message: String,
}

impl Issue {
    /// A problem with the field at `path` of the TOML `text`, located where
    /// the text writes it (or its nearest written parent).
    pub fn at(text: &str, path: &crate::scenario::FieldPath, message: impl Into<String>) -> Self {
        let (line, column) = crate::scenario::line_col(text, crate::scenario::locate(text, path));
        Issue {
            field: path.to_string(),
            line,
            column,
            message: message.into(),
        }
    }
}

/// All problems found in one scenario file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScenarioIssues {
    /// The file (or a label for text that came from elsewhere).
    pub file: String,
    /// Every problem found, in file order.
    pub issues: Vec<Issue>,
}

impl fmt::Display for ScenarioIssues {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, issue) in self.issues.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(
                f,
                "{}:{}:{}: {}: {}",
                self.file, issue.line, issue.column, issue.field, issue.message
            )?;
        }
        Ok(())
    }
}

/// What can go wrong loading a scenario or building and restoring a simulation.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// A scenario file could not be read.
    #[error("{file}: cannot read the file: {source}")]
    Read {
        /// The file, as given.
        file: String,
        /// What the file system said.
        #[source]
        source: std::io::Error,
    },
    /// A scenario has problems, each located in its file.
    #[error("{0}")]
    Scenario(ScenarioIssues),
    /// The worker thread pool could not be started.
    #[error("cannot start {threads} worker threads: {source}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// What rayon said.
        #[source]
        source: rayon::ThreadPoolBuildError,
    },
    /// A keyframe does not fit the simulation it is restored into.
    #[error("cannot restore the keyframe: {0}")]
    Restore(#[from] crate::capture::RestoreError),
    /// A one-off system (index rebuild) could not run.
    #[error("system failed: {0}")]
    System(#[from] bevy_ecs::system::RegisteredSystemError),
    /// A robot's behaviour table no longer parses with the engine's registry
    /// (the scenario was resolved against another registry).
    #[error("robot {robot}: behaviour `{behaviour}`: {message}")]
    Behaviour {
        /// The robot's id.
        robot: u32,
        /// The behaviour's name.
        behaviour: String,
        /// What the registry said.
        message: String,
    },
}

impl EngineError {
    /// Whether the error is the user's input (exit code 2) rather than the machine's.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            EngineError::Scenario(_) | EngineError::Read { .. } | EngineError::Restore(_)
        )
    }
}

/// The core's result type.
pub type Result<T, E = EngineError> = std::result::Result<T, E>;
