//! The recording crate's error type.

use std::path::PathBuf;

use swarmsim_core::EngineError;

/// What can go wrong writing or reading a recording.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A file could not be created, written, renamed or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the file system said.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer refused a record.
    #[error("{}: {source}", path.display())]
    Mcap {
        /// The file being written.
        path: PathBuf,
        /// What the mcap crate said.
        #[source]
        source: mcap::McapError,
    },
    /// The MCAP writer failed part-way (a full disk, say); the file keeps what was written.
    #[error(
        "{}: writing stopped at step {step}: {source}; {}",
        path.display(),
        match flushed {
            Some(k) => format!("every step up to the keyframe at step {k} is in the file (`swarmsim recover` finalises it)"),
            None => "no keyframe had been written yet".to_owned(),
        }
    )]
    Stopped {
        /// The file being written (its `.partial` name).
        path: PathBuf,
        /// The step being written when it failed.
        step: u64,
        /// The last keyframe written through to the file.
        flushed: Option<u64>,
        /// What failed.
        #[source]
        source: Box<RecordError>,
    },
    /// The `.rrd` writer failed part-way (a full disk, say).
    #[error(
        "{}: writing stopped at step {step}: {message}; the .rrd is cut short (`swarmsim export-rerun` makes it again from the MCAP)",
        path.display()
    )]
    RerunStopped {
        /// The `.rrd` file.
        path: PathBuf,
        /// The step being logged when it failed.
        step: u64,
        /// What failed.
        message: String,
    },
    /// A message could not be encoded as CBOR.
    #[error("cannot encode a {what} message: {source}")]
    Encode {
        /// The channel's message kind.
        what: &'static str,
        /// What the CBOR encoder said.
        #[source]
        source: ciborium::ser::Error<std::io::Error>,
    },
    /// The Rerun SDK refused to start or to log.
    #[error("rerun: {0}")]
    Rerun(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// A background writer could not start, stopped early or panicked.
    #[error("the {writer} writer {what}")]
    Writer {
        /// Which writer: `MCAP` or `Rerun`.
        writer: &'static str,
        /// What happened to it.
        what: &'static str,
    },
    /// A recording could not be read from disk.
    #[error("{file}: cannot read the file: {source}")]
    Unreadable {
        /// The file, as given.
        file: String,
        /// What the file system said.
        #[source]
        source: std::io::Error,
    },
    /// A file is not a readable swarmsim recording.
    #[error("{file}: {reason}")]
    BadRecording {
        /// The file, as given.
        file: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A recording was written in a format version this build does not read.
    #[error(
        "{file}: recording format version {found}, but this build of swarmsim reads versions {oldest} to {current}; \
         replay or resume it with a swarmsim whose recording format is {found} (`swarmsim info` still describes it)"
    )]
    FormatVersion {
        /// The file, as given.
        file: String,
        /// The file's format version (0 for files from before versions were stored).
        found: u32,
        /// The oldest format version this build reads.
        oldest: u32,
        /// The format version this build writes.
        current: u32,
    },
    /// The simulation being recorded or restored failed.
    #[error(transparent)]
    Engine(#[from] EngineError),
}

impl RecordError {
    /// Whether the error is the user's input (exit code 2) rather than the machine's.
    pub fn is_bad_input(&self) -> bool {
        match self {
            RecordError::BadRecording { .. } | RecordError::FormatVersion { .. } | RecordError::Unreadable { .. } => {
                true
            }
            RecordError::Engine(e) => e.is_bad_input(),
            _ => false,
        }
    }

    /// A Rerun SDK error, kept as the source.
    pub fn rerun(e: impl std::error::Error + Send + Sync + 'static) -> Self {
        RecordError::Rerun(Box::new(e))
    }
}

/// The recording crate's result type.
pub type Result<T, E = RecordError> = std::result::Result<T, E>;
