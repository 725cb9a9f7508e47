//! The engine's error type.

use std::fmt;

/// One problem in a scenario, located in its file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Issue {
    /// The field, as a path such as `robots[2].start`.
    pub field: String,
    /// 1-based line and column.
    pub line: usize,
    pub column: usize,
    pub message: String,
}

/// All problems found in one scenario file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScenarioIssues {
    pub file: String,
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

#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[error("{file}: cannot read the file: {source}")]
    Read {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Scenario(ScenarioIssues),
    #[error("cannot start {threads} worker threads: {reason}")]
    Threads { threads: usize, reason: String },
    #[error("{0}")]
    Recording(String),
    #[error("{file}: {reason}")]
    BadRecording { file: String, reason: String },
}

impl EngineError {
    /// Whether the error is the user's input (exit code 2) rather than the machine's.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            EngineError::Scenario(_) | EngineError::Read { .. } | EngineError::BadRecording { .. }
        )
    }
}

pub type Result<T, E = EngineError> = std::result::Result<T, E>;
