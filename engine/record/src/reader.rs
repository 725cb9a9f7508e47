//! Reading swarmsim's MCAP recordings back: run metadata, the scenario text,
//! per-step frames and keyframes. A file that is not an MCAP, is truncated or
//! is corrupt gives an error naming the file, never a panic.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{RecordError, Result};
use crate::mcap_sink::{
    FORMAT_VERSION, KEYFRAME_TOPIC, OLDEST_READ_FORMAT, RESULT_METADATA, RUN_METADATA, SCENARIO_ATTACHMENT, STATE_TOPIC,
};
use crate::records::walk_records;
use swarmsim_core::capture::frame::StepFrame;
use swarmsim_core::capture::keyframe::Keyframe;

/// One channel's facts, for `swarmsim info`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelInfo {
    /// The channel's topic, e.g. `/world/state`.
    pub topic: String,
    /// How its messages are encoded (`cbor` or `protobuf`).
    pub message_encoding: String,
    /// Its schema's name (empty for a schemaless channel).
    pub schema: String,
    /// Number of messages on the channel.
    pub messages: u64,
}

/// A recording loaded in memory and checked.
pub struct RecordingFile {
    file: String,
    bytes: Vec<u8>,
    summary: mcap::Summary,
    unfinished: Option<Unfinished>,
}

/// How much of an unfinished recording (a killed run's) survives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Unfinished {
    /// The file's size, bytes.
    pub size: u64,
    /// Bytes in complete records: everything after is lost.
    pub kept: u64,
    /// The last complete step and its state hash, if any step survived.
    pub last_step: Option<(u64, u64)>,
}

impl RecordingFile {
    /// Reads the file at `path` into memory and checks its records and summary.
    pub fn open(path: &Path) -> Result<Self> {
        let file = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| RecordError::Unreadable {
            file: file.clone(),
            source,
        })?;
        Self::from_bytes(file, bytes)
    }

    /// Checks a recording already in memory; `file` names it in errors.
    pub fn from_bytes(file: String, bytes: Vec<u8>) -> Result<Self> {
        let bad = |reason: String| RecordError::BadRecording {
            file: file.clone(),
            reason,
        };
        if !bytes.starts_with(mcap::MAGIC) {
            return Err(bad(
                "not an MCAP file (it does not start with the MCAP magic bytes)".into()
            ));
        }
        // One walk over the records: a finalised file goes on to the mcap
        // crate as it is; a killed run's file is read as far as its complete
        // records go, rebuilt into a finalised one.
        let walk = walk_records(&bytes);
        let (bytes, unfinished) = match walk.stopped {
            None => (bytes, None),
            Some(_) => {
                let size = bytes.len() as u64;
                let salvaged = crate::salvage::rebuild(&bytes, walk.end, false).map_err(|reason| {
                    bad(format!(
                        "unfinished MCAP, and its complete records do not read: {reason}"
                    ))
                })?;
                let unfinished = Unfinished {
                    size,
                    kept: salvaged.kept,
                    last_step: salvaged.last_step,
                };
                (salvaged.bytes, Some(unfinished))
            }
        };
        let summary = match mcap::Summary::read(&bytes) {
            Ok(Some(summary)) => summary,
            Ok(None) => return Err(bad("the MCAP has no summary section".into())),
            Err(e) => return Err(bad(format!("truncated or corrupt MCAP: {e}"))),
        };
        Ok(Self {
            file,
            bytes,
            summary,
            unfinished,
        })
    }

    /// Set when the file was never finalised (its run was killed): how much survives.
    pub fn unfinished(&self) -> Option<Unfinished> {
        self.unfinished
    }

    /// The step of the last keyframe in the file, if any.
    pub fn last_keyframe_step(&self) -> Result<Option<u64>> {
        Ok(self.keyframe_at_or_before(u64::MAX)?.map(|k| k.step))
    }

    /// The file's path, as given when opened.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The file's size, bytes.
    pub fn size(&self) -> u64 {
        self.bytes.len() as u64
    }

    /// The mcap crate slices `offset..offset + length` unchecked: check it first.
    fn check_span(&self, offset: u64, length: u64, what: &str) -> Result<()> {
        match offset.checked_add(length) {
            Some(end) if offset >= 8 && end <= self.size() => Ok(()),
            _ => Err(self.bad(format!("{what} points outside the file"))),
        }
    }

    fn bad(&self, reason: impl Into<String>) -> RecordError {
        RecordError::BadRecording {
            file: self.file.clone(),
            reason: reason.into(),
        }
    }

    fn metadata(&self, name: &str) -> Result<Option<BTreeMap<String, String>>> {
        for index in &self.summary.metadata_indexes {
            if index.name == name {
                self.check_span(index.offset, index.length, "metadata index")?;
                let record = mcap::read::metadata(&self.bytes, index)
                    .map_err(|e| self.bad(format!("metadata `{name}`: {e}")))?;
                return Ok(Some(record.metadata));
            }
        }
        Ok(None)
    }

    /// The `swarmsim.run` record: engine version, scenario, seed, max_steps, dt.
    pub fn run_metadata(&self) -> Result<BTreeMap<String, String>> {
        self.metadata(RUN_METADATA)?
            .ok_or_else(|| self.bad("not a swarmsim recording (no `swarmsim.run` metadata)"))
    }

    /// The `swarmsim.result` record, absent when the writer never finished.
    pub fn result_metadata(&self) -> Result<Option<BTreeMap<String, String>>> {
        self.metadata(RESULT_METADATA)
    }

    /// The recording format the file was written in (0 when it names none:
    /// files from before the format was versioned).
    pub fn format_version(&self) -> Result<u32> {
        match self.run_metadata()?.get("format_version") {
            None => Ok(0),
            Some(v) => v
                .parse()
                .map_err(|_| self.bad(format!("metadata field `format_version` is not a number: `{v}`"))),
        }
    }

    /// Refuses a file of a format version this build does not read, before
    /// any replay or resume could mistake the difference for a divergence.
    pub fn require_readable_format(&self) -> Result<()> {
        let found = self.format_version()?;
        if (OLDEST_READ_FORMAT..=FORMAT_VERSION).contains(&found) {
            Ok(())
        } else {
            Err(RecordError::FormatVersion {
                file: self.file.clone(),
                found,
                oldest: OLDEST_READ_FORMAT,
                current: FORMAT_VERSION,
            })
        }
    }

    /// A numeric field of the run metadata.
    pub fn run_number(&self, key: &str) -> Result<u64> {
        let meta = self.run_metadata()?;
        meta.get(key)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| self.bad(format!("metadata field `{key}` is missing or not a number")))
    }

    /// The exact scenario text the run was made from.
    pub fn scenario_text(&self) -> Result<String> {
        for index in &self.summary.attachment_indexes {
            if index.name == SCENARIO_ATTACHMENT {
                self.check_span(index.offset, index.length, "attachment index")?;
                let a = mcap::read::attachment(&self.bytes, index).map_err(|e| self.bad(format!("attachment: {e}")))?;
                return String::from_utf8(a.data.into_owned())
                    .map_err(|_| self.bad("the scenario attachment is not UTF-8"));
            }
        }
        Err(self.bad("no scenario attachment"))
    }

    fn messages_on(&self, topic: &'static str) -> impl Iterator<Item = Result<Vec<u8>>> + '_ {
        let stream = mcap::MessageStream::new(&self.bytes);
        let file = self.file.clone();
        let bad = move |e: mcap::McapError| RecordError::BadRecording {
            file: file.clone(),
            reason: format!("reading messages: {e}"),
        };
        let (first_error, stream) = match stream {
            Ok(s) => (None, Some(s)),
            Err(e) => (Some(Err(bad.clone()(e))), None),
        };
        first_error
            .into_iter()
            .chain(stream.into_iter().flatten().filter_map(move |m| match m {
                Ok(m) if m.channel.topic == topic => Some(Ok(m.data.into_owned())),
                Ok(_) => None,
                Err(e) => Some(Err(bad(e))),
            }))
    }

    /// Every recorded step, in order, with stored differences undone
    /// (see [`StepFrame::xor_base`]).
    pub fn frames(&self) -> impl Iterator<Item = Result<StepFrame>> + '_ {
        let mut previous: Option<(u64, swarmsim_core::capture::frame::RobotColumns)> = None;
        self.messages_on(STATE_TOPIC).map(move |data| {
            let mut frame: StepFrame = ciborium::from_reader(data?.as_slice())
                .map_err(|e| self.bad(format!("a state message does not decode: {e}")))?;
            if let Some(base) = frame.xor_base.take() {
                let restored = match &previous {
                    Some((step, robots)) if *step == base => robots.with_difference(&frame.robots),
                    _ => Err("which is not the state message before it".into()),
                };
                frame.robots = restored.map_err(|reason| {
                    self.bad(format!(
                        "the state at step {} is stored as a difference from step {base}, {reason}",
                        frame.step
                    ))
                })?;
            }
            previous = Some((frame.step, frame.robots.clone()));
            Ok(frame)
        })
    }

    /// The latest keyframe at or before `step`.
    pub fn keyframe_at_or_before(&self, step: u64) -> Result<Option<Keyframe>> {
        let mut best: Option<Keyframe> = None;
        for data in self.messages_on(KEYFRAME_TOPIC) {
            let data = data?;
            let k: Keyframe = ciborium::from_reader(data.as_slice())
                .map_err(|e| self.bad(format!("a keyframe does not decode: {e}")))?;
            if k.step <= step && best.as_ref().is_none_or(|b| k.step > b.step) {
                best = Some(k);
            }
        }
        Ok(best)
    }

    /// Channels with their message counts, by topic.
    pub fn channels(&self) -> Vec<ChannelInfo> {
        let counts = self
            .summary
            .stats
            .as_ref()
            .map(|s| s.channel_message_counts.clone())
            .unwrap_or_default();
        let mut out: Vec<ChannelInfo> = self
            .summary
            .channels
            .values()
            .map(|c| ChannelInfo {
                topic: c.topic.clone(),
                message_encoding: c.message_encoding.clone(),
                schema: c.schema.as_ref().map_or(String::new(), |s| s.name.clone()),
                messages: counts.get(&c.id).copied().unwrap_or(0),
            })
            .collect();
        out.sort_by(|a, b| a.topic.cmp(&b.topic));
        out
    }

    /// Total messages in the file.
    pub fn message_count(&self) -> u64 {
        self.summary.stats.as_ref().map_or(0, |s| s.message_count)
    }
}
