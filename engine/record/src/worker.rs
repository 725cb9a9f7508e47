//! The background writer both sinks run on: a thread fed through a bounded
//! queue, so the simulation never waits on compression or disk unless the
//! writer falls a whole queue behind (then it waits: memory stays bounded).

use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use crate::error::{RecordError, Result};

/// Messages queued before `send` blocks.
const QUEUE_DEPTH: usize = 32;

/// A writer thread and the queue to it.
pub(crate) struct Worker<M> {
    name: &'static str,
    sender: Option<SyncSender<M>>,
    thread: Option<JoinHandle<Result<()>>>,
}

impl<M: Send + 'static> Worker<M> {
    /// Starts `run` on a thread named after `name`; it receives every message sent.
    pub(crate) fn start(
        name: &'static str,
        run: impl FnOnce(Receiver<M>) -> Result<()> + Send + 'static,
    ) -> Result<Self> {
        let (sender, receiver) = sync_channel(QUEUE_DEPTH);
        let thread = std::thread::Builder::new()
            .name(format!("{}-writer", name.to_lowercase()))
            .spawn(move || run(receiver))
            .map_err(|_| RecordError::Writer {
                writer: name,
                what: "cannot start",
            })?;
        Ok(Self {
            name,
            sender: Some(sender),
            thread: Some(thread),
        })
    }

    /// Queues a message. If the writer has stopped, its own error is returned.
    pub(crate) fn send(&mut self, message: M) -> Result<()> {
        let delivered = self.sender.as_ref().is_some_and(|s| s.send(message).is_ok());
        if delivered {
            Ok(())
        } else {
            self.join().and(Err(RecordError::Writer {
                writer: self.name,
                what: "stopped",
            }))
        }
    }

    /// Closes the queue and waits for the writer to finish what it holds.
    pub(crate) fn join(&mut self) -> Result<()> {
        self.sender = None;
        match self.thread.take() {
            Some(thread) => thread.join().map_err(|_| RecordError::Writer {
                writer: self.name,
                what: "panicked",
            })?,
            None => Ok(()),
        }
    }
}
