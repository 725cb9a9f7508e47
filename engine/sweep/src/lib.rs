//! # swarmsim-sweep
//!
//! Studies as sweeps: a plan ([`plan`]) names scenarios, parameter axes with
//! a design ([`design`]), seeds and measures; [`runs`] lays it out as
//! self-contained runs with ids; [`execute`] turns one run into a
//! provenance row; [`table`] keeps rows in a journal and writes CSV and
//! Parquet; [`local`] runs a plan (or one Slurm shard of it) on every core
//! and resumes where it stopped; [`merge`] joins shards; [`plot`] draws a
//! measure against the parameters. Distributed executors (Ray, in the
//! Python package) send [`runs::RunSpec`]s to workers and gather the same rows.

pub mod design;
pub mod execute;
pub mod local;
pub mod measures;
pub mod merge;
pub mod plan;
pub mod plot;
pub mod runs;
pub mod table;

use std::path::PathBuf;

use swarmsim_core::error::ScenarioIssues;

pub use execute::Row;
pub use local::{Shard, Sweep, SweepReport};
pub use runs::RunSpec;

/// What can stop a sweep, a merge or a plot.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The plan has problems, each located in its file.
    #[error("{0}")]
    Plan(ScenarioIssues),
    /// A file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What the file system said.
        #[source]
        source: std::io::Error,
    },
    /// A table or recording folder could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What the file system said.
        #[source]
        source: std::io::Error,
    },
    /// A journal line that is not a sweep row.
    #[error("{}:{line}: not a sweep row: {message}", path.display())]
    Journal {
        /// The journal.
        path: PathBuf,
        /// The 1-based line.
        line: usize,
        /// What the JSON reader said.
        message: String,
    },
    /// A flag or argument that makes no sense for this plan or table.
    #[error("{0}")]
    Argument(String),
    /// Another process holds the table's lock.
    #[error(
        "{}: another sweep or merge is writing this table; wait for it to end, or give another --out",
        .0.display()
    )]
    Busy(PathBuf),
    /// Merged shards miss runs or hold some twice (the report was printed).
    #[error("{0}")]
    Incomplete(String),
    /// The worker threads could not start.
    #[error("cannot start {threads} worker threads: {message}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// What rayon said.
        message: String,
    },
    /// A chart could not be drawn.
    #[error(transparent)]
    Plot(#[from] swarmsim_plot::PlotError),
}

impl SweepError {
    /// Whether the error is the user's input (exit code 2) rather than the machine's.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            SweepError::Plan(_) | SweepError::Journal { .. } | SweepError::Argument(_) | SweepError::Read { .. }
        ) || matches!(self, SweepError::Plot(swarmsim_plot::PlotError::Empty(_)))
    }
}

impl From<ScenarioIssues> for SweepError {
    fn from(issues: ScenarioIssues) -> Self {
        SweepError::Plan(issues)
    }
}
