//! The `.rrd` file, written by our own Rerun sink: Rerun's encoder into a
//! buffered file, every write checked. Rerun's `FileSink` writes on a thread
//! of its own; on a full disk that thread logs the error and drops the file,
//! and the next `flush_blocking` waits forever. Here a failed write is kept
//! and returned by the next flush or check, so the run stops with an error
//! naming the file and the step.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Duration;

use rerun::external::re_log_encoding::{CrateVersion, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};

use crate::error::{RecordError, Result};

/// An open `.rrd` and the first write that failed.
pub(super) struct RrdFile {
    path: PathBuf,
    state: Mutex<State>,
}

struct State {
    /// `None` once finished.
    encoder: Option<Encoder<BufWriter<File>>>,
    failure: Option<String>,
}

impl RrdFile {
    /// Creates `path` and writes the stream header; `footer`: end the file
    /// with Rerun's manifest of every chunk.
    pub(super) fn create(path: &Path, footer: bool) -> Result<Arc<Self>> {
        let io = |e: &dyn std::fmt::Display| RecordError::RerunStopped {
            path: path.to_owned(),
            step: 0,
            message: e.to_string(),
        };
        let file = File::create(path).map_err(|e| io(&e))?;
        let mut encoder = Encoder::new_eager(
            CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_COMPRESSED,
            BufWriter::new(file),
        )
        .map_err(|e| io(&e))?;
        if !footer {
            encoder.do_not_emit_footer();
        }
        Ok(Arc::new(Self {
            path: path.to_owned(),
            state: Mutex::new(State {
                encoder: Some(encoder),
                failure: None,
            }),
        }))
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // A panic while holding the lock leaves a state that is still readable.
        self.state.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// The error of the first write that failed, as of step `step`.
    pub(super) fn check(&self, step: u64) -> Result<()> {
        match &self.lock().failure {
            Some(message) => Err(self.stopped(step, message.clone())),
            None => Ok(()),
        }
    }

    fn stopped(&self, step: u64, message: String) -> RecordError {
        RecordError::RerunStopped {
            path: self.path.clone(),
            step,
            message,
        }
    }

    /// Writes the footer and the end-of-stream marker and flushes the file.
    pub(super) fn finish(&self, step: u64) -> Result<()> {
        self.check(step)?;
        let mut state = self.lock();
        if let Some(mut encoder) = state.encoder.take() {
            let done = encoder.finish().and_then(|()| encoder.flush_blocking());
            if let Err(e) = done {
                return Err(self.stopped(step, e.to_string()));
            }
        }
        Ok(())
    }
}

/// The sink Rerun's recording stream sends to.
pub(super) struct RrdFileSink(pub(super) Arc<RrdFile>);

impl LogSink for RrdFileSink {
    fn send(&self, msg: LogMsg) {
        let mut state = self.0.lock();
        let State { encoder, failure } = &mut *state;
        if failure.is_some() {
            return;
        }
        if let Some(encoder) = encoder
            && let Err(e) = encoder.append(&msg)
        {
            *failure = Some(e.to_string());
        }
    }

    fn flush_blocking(&self, _timeout: Duration) -> std::result::Result<(), SinkFlushError> {
        let mut state = self.0.lock();
        let State { encoder, failure } = &mut *state;
        if failure.is_none()
            && let Some(encoder) = encoder
            && let Err(e) = encoder.flush_blocking()
        {
            *failure = Some(e.to_string());
        }
        match failure {
            Some(message) => Err(SinkFlushError::failed(message.clone())),
            None => Ok(()),
        }
    }
}
